from glob import glob

from setuptools import find_packages, setup

package_name = 'qt_planner'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='qt-stack maintainers',
    maintainer_email='maintainers@qt-stack.invalid',
    description='Reference generators (set-point sequences) and the MPC trajectory replanner.',
    license='Apache-2.0',
    entry_points={'console_scripts': ['reference = qt_planner.nodes.reference:main',
                                     'replanner = qt_planner.nodes.replanner:main',
                                     'operator = qt_planner.nodes.operator:main',
                                     'teleop = qt_planner.nodes.teleop:main']},
)
