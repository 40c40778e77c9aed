"""Bring up the self-tuning loop as four nodes with one parameter file.

    ros2 launch blockroots_ros self_tuning_launch.py plant:=two_link_robot steps:=3000

Arguments: ``plant`` (picks ``config/<plant>.yaml``), ``params_file`` (overrides
it), ``namespace``, ``steps`` (0 runs forever), ``mode`` (lockstep or
realtime) and ``record`` (an MCAP file: ``mcap_logger`` records every topic to it,
and the plant waits for the logger before its first sample). In lockstep the
plant publishes /clock and the other nodes use it. The nodes and their parameters
come from ``blockroots_ros.launch_plan.loop_plan``, which the tests start as
processes (``launch`` cannot be installed on the CI machine). Every node is required:
when one exits (a start-up error, or a loop that diverged until its numbers overflowed),
launch shuts the others down.
The nodes run with one OpenBLAS thread unless ``OPENBLAS_NUM_THREADS`` is set: their
matrices are small, and BLAS threads would only compete with the executors' for the
cores.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import (DeclareLaunchArgument, OpaqueFunction, SetEnvironmentVariable,
                            Shutdown)
from launch.substitutions import EnvironmentVariable, LaunchConfiguration
from launch_ros.actions import Node

from blockroots_ros.launch_plan import loop_plan


def _nodes(context):
    share = get_package_share_directory('blockroots_ros')
    plant = LaunchConfiguration('plant').perform(context)
    params_file = LaunchConfiguration('params_file').perform(context) or os.path.join(
        share, 'config', f'{plant}.yaml')
    namespace = LaunchConfiguration('namespace').perform(context)
    # the same plan the tests start as processes: which nodes, and their parameters
    plan = loop_plan(params_file, mode=LaunchConfiguration('mode').perform(context),
                     steps=int(LaunchConfiguration('steps').perform(context)),
                     record=LaunchConfiguration('record').perform(context))
    # each node is required: a loop without one of them is no loop (a node exits on a
    # start-up error, or with status 1 when its numbers overflowed), so launch ends
    return [Node(package='blockroots_ros', executable=node.executable, name=node.executable,
                 namespace=namespace, output='screen',
                 parameters=[node.params_file, node.overrides],
                 on_exit=Shutdown(reason=f'{node.executable} exited; the loop needs it'))
            for node in plan]


def generate_launch_description():
    """The launch description ``ros2 launch`` calls."""
    return LaunchDescription([
        DeclareLaunchArgument('plant', default_value='two_link_robot',
                              description='two_link_robot, jet, armax_example, two_link_arm '
                                          'or quadruple_tank'),
        DeclareLaunchArgument('params_file', default_value='',
                              description='parameter file; default config/<plant>.yaml'),
        DeclareLaunchArgument('namespace', default_value='blockroots'),
        DeclareLaunchArgument('steps', default_value='0',
                              description='samples to run; 0 runs forever'),
        DeclareLaunchArgument('mode', default_value='lockstep',
                              description='lockstep (simulated time) or realtime'),
        DeclareLaunchArgument('record', default_value='',
                              description='an MCAP file to record every topic to from the '
                                          'first sample (refused if it exists); empty: none'),
        SetEnvironmentVariable('OPENBLAS_NUM_THREADS',
                               EnvironmentVariable('OPENBLAS_NUM_THREADS', default_value='1')),
        OpaqueFunction(function=_nodes),
    ])
