from glob import glob

from setuptools import find_packages, setup

package_name = 'blockroots_ros'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml') + glob('config/*.xml')),
        ('share/' + package_name + '/launch', glob('launch/*.py')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='blockroots_ros maintainers',
    maintainer_email='maintainers@blockroots.invalid',
    description='Self-tuning MIMO control by block-root (solvent) assignment.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'paper_tables = blockroots_ros.paper_tables:main',
            'plant_simulator = blockroots_ros.nodes.plant_simulator:main',
            'ml_identifier = blockroots_ros.nodes.ml_identifier:main',
            'block_observer = blockroots_ros.nodes.block_observer:main',
            'block_root_controller = blockroots_ros.nodes.block_root_controller:main',
            'self_tuning_system = blockroots_ros.nodes.self_tuning_system:main',
            'mcap_logger = blockroots_ros.nodes.mcap_logger:main',
            'mcap_replay = blockroots_ros.nodes.mcap_replay:main',
            'demo = blockroots_ros.demo:main',
        ],
    },
)
