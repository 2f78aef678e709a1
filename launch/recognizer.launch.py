"""Launch the recognizer with config/recognizer.yaml; `robot:=dvrk` remaps it onto a dVRK graph."""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

# DESK's dVRK convention: PSM1 is the right arm, PSM2 the left.
DVRK_REMAPPINGS = [
    ('/desk/left/pose', '/PSM2/measured_cp'),
    ('/desk/left/gripper', '/PSM2/jaw/measured_js'),
    ('/desk/right/pose', '/PSM1/measured_cp'),
    ('/desk/right/gripper', '/PSM1/jaw/measured_js'),
]


def _recognizer(context):
    params = [os.path.join(get_package_share_directory('desk_ros'), 'config', 'recognizer.yaml')]
    model = LaunchConfiguration('model').perform(context)
    if model:
        params.append({'model': model})
    robot = LaunchConfiguration('robot').perform(context)
    return [Node(package='desk_ros', executable='recognizer', name='recognizer', parameters=params,
                 remappings=DVRK_REMAPPINGS if robot == 'dvrk' else [], output='screen')]


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument('model', default_value='', description='model bundle (default: shipped YuMi model)'),
        DeclareLaunchArgument('robot', default_value='desk', description="'desk' topics or 'dvrk' remappings"),
        OpaqueFunction(function=_recognizer),
    ])
