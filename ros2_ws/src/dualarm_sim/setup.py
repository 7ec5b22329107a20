from glob import glob

from setuptools import find_packages, setup

package_name = 'dualarm_sim'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['timing_models/*.json']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Dual-arm cell developers',
    maintainer_email='dualarm-cell@example.com',
    description='The simulated dual-arm cell: its plant (pinocchio or MuJoCo), the twin, and '
                'the bringup that starts, records and replays it.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'plant_simulator = dualarm_sim.nodes.plant_simulator:main',
            'bag_recorder = dualarm_sim.bringup.bag_recorder:main',
            'live_view = dualarm_sim.bringup.live_view:main',
        ],
    },
)
