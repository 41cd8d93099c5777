from setuptools import setup

package_name = 'usv_sim_pkg'

setup(
    name=package_name,
    version='0.1.0',
    packages=[package_name],
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='USV stack maintainers',
    maintainer_email='maintainers@usv-stack.org',
    description='Plant simulator, fault injector, MCAP recorder, bag player and Foxglove bridge.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'plant_simulator = usv_sim_pkg.plant_simulator_node:main',
            'fault_injector = usv_sim_pkg.fault_injector_node:main',
            'recorder = usv_sim_pkg.recorder_node:main',
            'bag_player = usv_sim_pkg.bag_player_node:main',
            'foxglove_bridge = usv_sim_pkg.foxglove_bridge_node:main',
        ],
    },
)
