"""ROS 2 nodes: thin translators between messages, parameters, time and the core."""
