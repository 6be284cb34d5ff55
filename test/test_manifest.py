"""package.xml declares what the package imports, under keys that rosdep resolves, so that
``rosdep install --from-paths src`` on a real Jazzy machine installs everything the nodes need."""
import ast
import sys
import xml.etree.ElementTree as ET

import pytest

from graph_harness import ROOT

# Python modules that are not ROS packages -> their rosdep keys (ros/rosdistro rosdep/python.yaml;
# pybullet has no Ubuntu package key there, only the pip one)
THIRD_PARTY = {'numpy': 'python3-numpy', 'yaml': 'python3-yaml', 'matplotlib': 'python3-matplotlib',
               'PIL': 'python3-pil', 'pybullet': 'python3-pybullet-pip'}


def imported_modules():
    """Top-level modules imported anywhere in the package or its launch file, except the standard
    library and the package itself."""
    names = set()
    for path in [*(ROOT / 'hexapod_hormone').rglob('*.py'), *(ROOT / 'launch').glob('*.launch.py')]:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names.update(alias.name.split('.')[0] for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                names.add(node.module.split('.')[0])
    return names - set(sys.stdlib_module_names) - {'hexapod_hormone'}


def exec_depends():
    return {e.text for e in ET.parse(ROOT / 'package.xml').getroot().iter('exec_depend')}


@pytest.mark.parametrize('module', sorted(imported_modules()))
def test_every_import_is_an_exec_depend(module):
    key = THIRD_PARTY.get(module, module)   # a ROS package's key is its own name
    assert key in exec_depends(), f'{module} is imported but package.xml has no <exec_depend>{key}</exec_depend>'


def test_no_exec_depend_is_unused():
    used = {THIRD_PARTY.get(module, module) for module in imported_modules()}
    assert exec_depends() - used == set()


def test_the_imports_are_the_expected_ones():
    """A new third-party import needs its rosdep key in THIRD_PARTY (and package.xml)."""
    ros = {'rclpy', 'launch', 'launch_ros', 'ament_index_python', 'builtin_interfaces', 'rcl_interfaces', 'std_msgs', 'std_srvs',
           'sensor_msgs', 'nav_msgs', 'rosgraph_msgs'}
    assert imported_modules() - ros <= set(THIRD_PARTY), imported_modules() - ros - set(THIRD_PARTY)
