from glob import glob

from setuptools import find_packages, setup

package_name = 'qt_bringup'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/scenarios', glob('scenarios/*.yaml')),
        ('share/' + package_name + '/presets', glob('presets/*.yaml')),
        ('share/' + package_name + '/sweeps', glob('sweeps/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='qt-stack maintainers',
    maintainer_email='maintainers@qt-stack.invalid',
    description='Launch-free scripted bring-up: scenario files, the MCAP recorder node, bag reading and replay, run summaries and benchmarks.',
    license='Apache-2.0',
    entry_points={'console_scripts': [
        'recorder = qt_bringup.nodes.recorder:main',
        'relay = qt_bringup.nodes.relay:main',
    ]},
)
