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

"""
The private APIs behind their adapters, checked against the installed versions.

Each test names the private API it probes, so an osqp or rclpy release that moves or
changes one fails here loudly, not as a wrong rudder command or a silent default.
"""

import importlib.metadata
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sparse
from ship_los_mpc.core.mpc.osqp_solver import CHECKED_OSQP_VERSIONS, osqp_settings, \
    osqp_setup, SOLVED, STATUS_NAMES
from ship_los_mpc.core.settings import ControllerConfig

REPO = Path(__file__).resolve().parent.parent


def pinned(requirements: str, package: str) -> str:
    """Return the version ``package`` is pinned to in a requirements file."""
    for line in (REPO / requirements).read_text().splitlines():
        name, _, version = line.split('#')[0].strip().partition('==')
        if name.split('[')[0] == package:
            return version
    raise AssertionError(f'{package} is not pinned in {requirements}')


def test_osqp_ext_builtin_is_the_version_the_adapter_was_checked_with():
    installed = importlib.metadata.version('osqp')
    assert pinned('requirements.txt', 'osqp') in CHECKED_OSQP_VERSIONS
    assert installed in CHECKED_OSQP_VERSIONS, (
        f'osqp {installed}: core/mpc/osqp_solver.py drives the private osqp.ext_builtin, '
        f'checked with {CHECKED_OSQP_VERSIONS}; re-check it and this test')


def test_osqp_ext_builtin_solves_updates_and_reports_as_the_controller_expects():
    # min x1^2 + x2^2 subject to 1 <= x1 <= 2 and -1 <= a x2 <= 1: x = (1, 0).
    p_matrix = sparse.csc_matrix(np.diag([2.0, 2.0]))
    a_matrix = sparse.csc_matrix(np.eye(2))
    settings = osqp_settings(ControllerConfig())
    solver = osqp_setup(p_matrix, a_matrix, np.array([1.0, -1.0]), np.array([2.0, 1.0]),
                        settings)
    solver.warm_start(np.zeros(2), np.zeros(2))
    solver.solve()
    info = solver.info
    assert info.status_val == SOLVED and STATUS_NAMES[info.status_val] == 'solved'
    assert int(info.iter) > 0 and float(info.run_time) >= 0.0
    np.testing.assert_allclose(solver.solution.x, [1.0, 0.0], atol=1e-4)
    assert solver.solution.y.shape == (2,)
    # New bounds (q untouched), then new constraint values in the same pattern: a = 2 and
    # 2 <= 2 x2 <= 2, so x = (-1, 1).
    assert solver.update_data_vec(None, np.array([-2.0, 2.0]), np.array([-1.0, 2.0])) == 0
    assert solver.update_data_mat(None, None, np.array([1.0, 2.0]), None) == 0
    solver.solve()
    np.testing.assert_allclose(solver.solution.x, [-1.0, 1.0], atol=1e-4)
    # Settings are read and written as one object.
    options = solver.get_settings()
    assert options.max_iter == settings['max_iter']
    options.max_iter = 7
    solver.update_settings(options)
    assert solver.get_settings().max_iter == 7


@pytest.mark.ros
def test_rclpy_private_apis_behave_as_the_nodes_expect(ros_domain, tmp_path):
    import rclpy
    from rclpy.node import Node
    from ship_los_mpc.nodes.rclpy_private import CHECKED_RCLPY_VERSIONS, events_executor, \
        parameter_overrides, RCLError
    try:
        installed = importlib.metadata.version('ros-jazzy-rclpy')
    except importlib.metadata.PackageNotFoundError:  # a ROS installation, not the wheels
        installed = None
    if installed is not None:
        assert installed in CHECKED_RCLPY_VERSIONS, (
            f'rclpy {installed}: nodes/rclpy_private.py uses private rclpy APIs checked '
            f'with {CHECKED_RCLPY_VERSIONS}; re-check them and this test')
    # implementation_singleton: rcl's refusal of a parameter file is RCLError.
    context = rclpy.Context()
    with pytest.raises(RCLError):
        rclpy.init(context=context, args=['--ros-args', '--params-file',
                                          str(tmp_path / 'missing.yaml')])
    rclpy.try_shutdown(context=context)
    # Node._parameter_overrides: the -p values, declared or not.
    context = rclpy.Context()
    rclpy.init(context=context, args=['--ros-args', '-p', 'undeclared_name:=3'])
    try:
        node = Node('private_api_probe', context=context, start_parameter_services=False)
        overrides = parameter_overrides(node)
        assert set(overrides) == {'undeclared_name'}
        assert overrides['undeclared_name'].value == 3
        # rclpy.experimental.EventsExecutor: spin_once with a timeout runs one callback.
        executor = events_executor(context)
        assert executor is not None, 'rclpy.experimental.EventsExecutor is gone'
        fired = []
        node.create_timer(0.01, lambda: fired.append(True))
        executor.add_node(node)
        for _ in range(200):
            executor.spin_once(timeout_sec=0.05)
            if fired:
                break
        assert fired
        executor.shutdown()
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
