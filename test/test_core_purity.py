# Copyright 2026 ship_los_mpc maintainers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""The core stays free of ROS and of clocks."""

import ast
from pathlib import Path
import subprocess
import sys

CORE = Path(__file__).resolve().parent.parent / 'ship_los_mpc' / 'core'
FORBIDDEN_MODULES = ('rclpy', 'std_msgs', 'nav_msgs', 'geometry_msgs', 'sensor_msgs',
                     'visualization_msgs', 'diagnostic_msgs', 'rosgraph_msgs',
                     'builtin_interfaces', 'rcl_interfaces', 'time', 'datetime')


def test_core_sources_import_no_ros_and_no_clock():
    for path in sorted(CORE.rglob('*.py')):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            for name in names:
                assert name.split('.')[0] not in FORBIDDEN_MODULES, f'{path}: {name}'


def test_importing_the_core_loads_no_ros_module():
    code = ('import sys, importlib, pkgutil, ship_los_mpc.core as c\n'
            'for m in pkgutil.walk_packages(c.__path__, "ship_los_mpc.core."):\n'
            '    importlib.import_module(m.name)\n'
            'bad = [m for m in sys.modules if m.split(".")[0] in ("rclpy", "rosidl_runtime_py",'
            ' "nav_msgs", "std_msgs")]\n'
            'assert not bad, bad\n')
    subprocess.run([sys.executable, '-c', code], check=True)
