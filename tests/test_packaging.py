# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""package.xml declares what the code imports, so rosdep installs it on a system ROS 2 Jazzy."""

import ast
import sys
import xml.etree.ElementTree as ElementTree

from conftest import ROOT
import pytest

pytestmark = pytest.mark.runtime
# import name -> rosdep key, for modules whose key is not their own name
ROSDEP_KEYS = {
    'numpy': 'python3-numpy',
    'onnxruntime': 'python3-onnxruntime-pip',
    'rosbags': 'python3-rosbags-pip',
    'sklearn': 'python3-sklearn',
    'matplotlib': 'python3-matplotlib',
    'yaml': 'python3-yaml',
    'joblib': 'python3-joblib',
    'pytest': 'python3-pytest',
    'tqdm': 'python3-tqdm',
}
# the training side's ONNX export and gradient-boosted trees: pip, as the README says; and Dask's
# cluster backend (train --backend dask), imported only when asked for
NO_ROSDEP_KEY = {'skl2onnx', 'onnx', 'lightgbm', 'onnxmltools', 'distributed'}
# CPython's own SHA-256 module of 3.12 and later / of 3.11 (core/digest imports either)
VERSIONED_STDLIB = {'_sha2', '_sha256'}


def third_party_imports(files) -> set:
    names = set()
    for path in files:
        for node in ast.walk(ast.parse(path.read_text(encoding='utf-8'))):
            if isinstance(node, ast.Import):
                names |= {alias.name.split('.')[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                names.add(node.module.split('.')[0])
    return names - sys.stdlib_module_names - VERSIONED_STDLIB - {'desk_ros'}


def declared(*tags) -> set:
    root = ElementTree.parse(ROOT / 'package.xml').getroot()
    return {element.text for tag in tags for element in root.iter(tag)}


def test_every_import_of_the_package_and_its_launch_file_is_an_exec_depend():
    imports = third_party_imports(
        list((ROOT / 'desk_ros').rglob('*.py')) + list((ROOT / 'launch').glob('*.py'))
    )
    assert {'rclpy', 'numpy', 'onnxruntime', 'rosbags', 'launch_ros'} <= imports
    missing = {ROSDEP_KEYS.get(n, n) for n in imports - NO_ROSDEP_KEY} - declared(
        'exec_depend', 'depend'
    )
    assert not missing


def test_every_import_of_the_tests_is_declared():
    helpers = {
        path.stem for path in (ROOT / 'tests').glob('*.py')
    }  # rosgraph, model_files, conftest
    imports = third_party_imports((ROOT / 'tests').glob('*.py')) - helpers
    missing = {ROSDEP_KEYS.get(n, n) for n in imports - NO_ROSDEP_KEY} - declared(
        'exec_depend', 'depend', 'test_depend'
    )
    assert not missing


def launch_file():
    """Parse the launch file (launch and launch_ros are not on PyPI, so it is read, not run)."""
    return ast.parse((ROOT / 'launch' / 'recognizer.launch.py').read_text(encoding='utf-8'))


def test_the_launch_file_offers_each_robot_as_a_choice_a_namespace_and_a_model():
    tree = launch_file()
    arguments = {
        call.args[0].value: {k.arg: k.value for k in call.keywords}
        for call in ast.walk(tree)
        if isinstance(call, ast.Call) and getattr(call.func, 'id', '') == 'DeclareLaunchArgument'
    }
    assert set(arguments) == {'robot', 'namespace', 'model', 'params_file'}
    assert ast.unparse(arguments['robot']['choices']) == 'list(REMAPPINGS)'
    # ros2 launch -p
    assert not any(isinstance(n, ast.Name) and n.id == 'OpaqueFunction' for n in ast.walk(tree))


def test_the_launch_files_remappings_start_from_the_nodes_own_relative_input_names():
    from desk_ros.core.inputs import ROBOTS
    from desk_ros.core.inputs import remappings as rules
    from desk_ros.ros.parameters import PARAMETERS

    (built,) = [
        ast.unparse(n.value)
        for n in launch_file().body
        if isinstance(n, ast.Assign) and getattr(n.targets[0], 'id', '') == 'REMAPPINGS'
    ]
    assert built == '{robot: remappings(mapping) for robot, mapping in ROBOTS.items()}'
    remappings = {robot: rules(mapping) for robot, mapping in ROBOTS.items()}
    inputs = {s.default for s in PARAMETERS if s.name.endswith('_topic')}
    assert all(not name.startswith('/') for name in inputs)
    assert remappings['desk'] == [] and {source for source, _ in remappings['dvrk']} == inputs
    # resolved in the namespace
    assert all(not target.startswith('/') for _, target in remappings['dvrk'])
