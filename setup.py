# Generated-style catkin setup: catkin_python_setup() installs these packages.
from setuptools import setup
from catkin_pkg.python_setup import generate_distutils_setup

setup(**generate_distutils_setup(
    packages=['laser_node', 'laser_node.sim', 'laser_node_ros'],
    package_dir={'': 'src'},
))
