from setuptools import setup

package_name = 'usv_common'

setup(
    name=package_name,
    version='0.1.0',
    packages=[package_name],
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/dds', ['dds/fastdds_loopback.xml', 'dds/fastdds_network.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='USV stack maintainers',
    maintainer_email='maintainers@usv-stack.org',
    description='ROS-side helpers shared by the USV nodes: QoS profiles, declared parameters, message conversions, the node main loop and the node container, the DDS transport profiles.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'container = usv_common.container:main',
        ],
    },
)
