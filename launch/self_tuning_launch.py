"""Bring up the self-tuning loop as four nodes with one parameter file.

    ros2 launch blockroots_ros self_tuning_launch.py plant:=two_link_robot steps:=3000

Arguments: ``plant`` (picks ``config/<plant>.yaml``), ``params_file`` (overrides
it), ``namespace``, ``steps`` (0 runs forever) and ``mode`` (lockstep or
realtime). In lockstep the plant publishes /clock and the other nodes use it.
The nodes run with one OpenBLAS thread unless ``OPENBLAS_NUM_THREADS`` is set: their
matrices are small, and BLAS threads would only compete with the executors' for the
cores.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction, SetEnvironmentVariable
from launch.substitutions import EnvironmentVariable, LaunchConfiguration
from launch_ros.actions import Node


def _nodes(context):
    share = get_package_share_directory('blockroots_ros')
    plant = LaunchConfiguration('plant').perform(context)
    params_file = LaunchConfiguration('params_file').perform(context) or os.path.join(
        share, 'config', f'{plant}.yaml')
    namespace = LaunchConfiguration('namespace').perform(context)
    mode = LaunchConfiguration('mode').perform(context)
    sim_time = mode == 'lockstep'
    common = dict(package='blockroots_ros', namespace=namespace, output='screen')
    return [
        Node(executable='plant_simulator', name='plant_simulator',
             parameters=[params_file, {'mode': mode,
                                       'steps': int(LaunchConfiguration('steps').perform(
                                           context))}], **common),
        Node(executable='ml_identifier', name='ml_identifier',
             parameters=[params_file, {'use_sim_time': sim_time}], **common),
        Node(executable='block_observer', name='block_observer',
             parameters=[params_file, {'use_sim_time': sim_time}], **common),
        Node(executable='block_root_controller', name='block_root_controller',
             parameters=[params_file, {'use_sim_time': sim_time}], **common),
    ]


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
        SetEnvironmentVariable('OPENBLAS_NUM_THREADS',
                               EnvironmentVariable('OPENBLAS_NUM_THREADS', default_value='1')),
        OpaqueFunction(function=_nodes),
    ])
