from setuptools import find_packages, setup

package_name = 'ridecomfort_ros'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['data/fastdds_loopback.xml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml', package_name + '/data/fastdds_loopback.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    # `colcon test` runs pytest on test/ (the Jazzy ament_python template's marker)
    extras_require={'test': ['pytest']},
    maintainer='Ride comfort toolkit maintainers',
    maintainer_email='ridecomfort@example.com',
    description=("The suite's shared ROS 2 runtime: the node entry point, queued takes, stamp "
                 'conversion, the loopback DDS transport, and the message contract (topic, '
                 'joint and frame names, QoS profiles).'),
    license='Apache-2.0',
)
