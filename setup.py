# catkin_python_setup() installs these packages (and relays them into the devel space): every Python
# package under src/, so a new subpackage is installed without a line here.
import os

from setuptools import find_packages, setup
from catkin_pkg.python_setup import generate_distutils_setup

setup(**generate_distutils_setup(
    packages=find_packages(os.path.join(os.path.dirname(os.path.abspath(__file__)), 'src')),
    package_dir={'': 'src'},
))
