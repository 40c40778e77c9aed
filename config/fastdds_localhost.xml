<?xml version="1.0" encoding="UTF-8"?>
<!-- Fast DDS profile for many ROS 2 processes on one host with
     ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST. Discovery then uses unicast to 127.0.0.1 and
     by default probes only the first few participant ports there, so beyond about five
     processes some never find each other. This profile widens that range to 32, keeps
     UDP on the loopback interface only, and carries data between local processes over
     shared memory (the SHM transport). -->
<profiles xmlns="http://www.eprosima.com">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>udp_loopback</transport_id>
      <type>UDPv4</type>
      <maxInitialPeersRange>32</maxInitialPeersRange>
      <interfaceWhiteList>
        <address>127.0.0.1</address>
      </interfaceWhiteList>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>shm_local</transport_id>
      <type>SHM</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="blockroots_localhost" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>shm_local</transport_id>
        <transport_id>udp_loopback</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
