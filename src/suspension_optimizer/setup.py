from setuptools import find_packages, setup

package_name = 'suspension_optimizer'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    # `colcon test` runs pytest on test/ (the Jazzy ament_python template's marker)
    extras_require={'test': ['pytest']},
    maintainer='Ride comfort toolkit maintainers',
    maintainer_email='ridecomfort@example.com',
    description='Constrained suspension optimisation of the half-car, quarter-car comparison, optimiser node.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'suspension_optimizer_node = suspension_optimizer.optimizer_node:main',
        ],
    },
)
