from glob import glob

from setuptools import find_packages, setup

package_name = 'dualarm_control'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/urdf', glob('urdf/*')),
        ('share/' + package_name + '/scenarios', glob('scenarios/*')),
        ('share/' + package_name + '/config', glob('config/*')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Dual-arm cell developers',
    maintainer_email='dualarm-cell@example.com',
    description='Control, load estimation and force compensation for two coordinated arms.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'leader_position_controller = '
            'dualarm_control.nodes.leader_position_controller:main',
            'follower_force_controller = '
            'dualarm_control.nodes.follower_force_controller:main',
            'compensation_supervisor = '
            'dualarm_control.nodes.compensation_supervisor:main',
            'load_estimator = dualarm_control.nodes.load_estimator:main',
            'ros2_control_adapter = dualarm_control.nodes.ros2_control_adapter:main',
        ],
    },
)
