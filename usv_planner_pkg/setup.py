from setuptools import setup

package_name = 'usv_planner_pkg'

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
    description='Map / ECDIS loader, kinodynamic RRT*-smart planner and mission manager nodes.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'map_loader = usv_planner_pkg.map_loader_node:main',
            'planner = usv_planner_pkg.planner_node:main',
            'mission_manager = usv_planner_pkg.mission_manager_node:main',
        ],
    },
)
