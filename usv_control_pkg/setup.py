from setuptools import setup

package_name = 'usv_control_pkg'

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
    description='RBF-MPC path-tracking controller with the fault-tolerant strategy, the traditional MPC baseline, and the thruster fault estimator.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'controller = usv_control_pkg.controller_node:main',
            'fault_estimator = usv_control_pkg.fault_estimator_node:main',
        ],
    },
)
