"""Packaging for aaco_planner (ament_python; also installs with plain pip)."""

from glob import glob

from setuptools import find_packages
from setuptools import setup

package_name = 'aaco_planner'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*', 'benchmarks', 'benchmarks.*']),
    package_data={package_name: ['py.typed', 'maps/*.yaml', 'maps/*.pgm', 'maps/LICENSE*']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/scripts', glob('scripts/*.sh')),
    ],
    install_requires=['setuptools', 'numpy', 'numba', 'PyYAML', 'Pillow'],
    extras_require={
        'test': ['pytest', 'pytest-xdist', 'hypothesis', 'flake8', 'pydocstyle'],
        'plot': ['matplotlib'],
        'bench': ['matplotlib', 'pyastar2d', 'scikit-image', 'pathfinding', 'elkai', 'ortools'],
    },
    zip_safe=True,
    maintainer='aaco_planner maintainers',
    maintainer_email='maintainers@aaco-planner.org',
    description='A*-guided ant colony optimisation global planner for ROS 2 Jazzy',
    license='Apache-2.0',
    python_requires='>=3.11',
    entry_points={
        'console_scripts': [
            'planner_node = aaco_planner.ros.planner_node:main',
            'map_publisher = aaco_planner.ros.map_publisher:main',
            'send_goal = aaco_planner.ros.send_goal:main',
            'aaco_plan = aaco_planner.cli:main',
        ],
    },
)
