"""Install mtmb_ros (ament_python layout: works with pip in the venv and with colcon on a ROS install)."""

import glob
import importlib.util
import os

from setuptools import find_packages, setup

PACKAGE = 'mtmb_ros'
HERE = os.path.dirname(os.path.abspath(__file__))


def _node_registry():
    # Load mtmb_ros/cli/nodes.py by path: the single list of nodes, without importing the package.
    spec = importlib.util.spec_from_file_location('_mtmb_nodes', os.path.join(HERE, PACKAGE, 'cli', 'nodes.py'))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(include=[PACKAGE, PACKAGE + '.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', sorted(f for f in glob.glob('config/*') if os.path.isfile(f))),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='mtmb_ros maintainers',
    maintainer_email='maintainers@example.com',
    description='MTMB-MAP-Elites fall-avoidance reflexes for a damaged Talos humanoid in MuJoCo, on ROS 2.',
    license='BSD-3-Clause',
    python_requires='>=3.10',
    entry_points={'console_scripts': _node_registry().console_scripts()},
)
