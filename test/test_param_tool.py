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

"""``ship-los-mpc param``: live tuning through the parameter services, as ``ros2 param``."""

import subprocess
import sys
import time

from conftest import installed_command
import pytest
import yaml

pytestmark = pytest.mark.ros


def param(*args, timeout=20.0):
    return subprocess.run([sys.executable, '-m', 'ship_los_mpc.tools.cli', 'param', *args],
                          capture_output=True, text=True, timeout=timeout)


@pytest.fixture
def controller_process(ros_domain, tmp_path):
    params = tmp_path / 'p.yaml'
    params.write_text(yaml.safe_dump({
        '/**': {'ros__parameters': {'vessel_model': 'osv_1to50', 'control_period': 0.5}},
        'mpc_controller': {'ros__parameters': {'mode': 'los', 'horizon': 10}}}))
    process = subprocess.Popen(installed_command('mpc_controller') + [
        '--ros-args', '--params-file', str(params), '-p', 'use_sim_time:=true'],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 20.0
    while param('list', 'mpc_controller', '--timeout', '2').returncode != 0:
        assert time.monotonic() < deadline, 'mpc_controller did not come up'
    yield process
    process.terminate()
    process.wait(timeout=10)


def test_param_tool_lists_gets_describes_and_sets(controller_process):
    listed = param('list', 'mpc_controller')
    assert listed.returncode == 0
    assert {'horizon', 'q', 'r', 'mode', 'vessel_model'} <= set(listed.stdout.split())
    assert param('get', 'mpc_controller', 'horizon').stdout.strip() == '10'
    described = param('describe', 'mpc_controller', 'r')
    assert '1/rad^2' in described.stdout and 'read only: False' in described.stdout
    assert param('set', 'mpc_controller', 'horizon', '20').returncode == 0
    assert param('get', 'mpc_controller', 'horizon').stdout.strip() == '20'
    assert param('set', 'mpc_controller', 'q', '[2.0, 1.0, 0.5, 0.1]').returncode == 0
    assert param('get', 'mpc_controller', 'q').stdout.strip() == '[2.0, 1.0, 0.5, 0.1]'


REJECTED = [('r', '0.0', '0.1'), ('horizon', '0', '20'), ('horizon', 'ten', '20'),
            ('mode', 'lqr', "'los'"), ('vessel_model', 'mariner', "'osv_1to50'")]


def test_param_tool_reports_rejection_with_exit_code_and_keeps_value(controller_process):
    assert param('set', 'mpc_controller', 'horizon', '20').returncode == 0
    for name, value, kept in REJECTED:
        result = param('set', 'mpc_controller', name, value)
        assert result.returncode == 1, (name, value)
        assert result.stderr.startswith('rejected'), (name, value)
        assert param('get', 'mpc_controller', name).stdout.strip() == kept


def test_param_tool_says_when_the_node_is_absent(ros_domain):
    result = param('list', 'no_such_node', '--timeout', '1')
    assert result.returncode == 3
    assert 'not found' in result.stderr
