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
Parameters derived from the configuration dataclasses: descriptors, start-up, live changes.

These tests declare the parameters on plain rclpy nodes (no DDS traffic needed); the
parameter services of the real nodes are exercised in test_nodes.py.
"""

import math

import pytest
from rcl_interfaces.msg import ParameterType
from rclpy.parameter import Parameter
from ship_los_mpc.core.config import build, ConfigError, iter_items
from ship_los_mpc.core.settings import ControllerConfig, GuidanceConfig, SharedConfig, \
    SimulatorConfig
from ship_los_mpc.nodes.parameters import descriptor_for, NodeParameters

GROUPS = (SharedConfig, SimulatorConfig, GuidanceConfig, ControllerConfig)


def make_node(ros, name, overrides=None, params_file=None):
    import rclpy
    cli_args = ['--ros-args', '--params-file', str(params_file)] if params_file else None
    return rclpy.create_node(name, context=ros.context, cli_args=cli_args,
                             parameter_overrides=overrides or [])


@pytest.mark.parametrize('cls', GROUPS)
def test_descriptors_carry_unit_range_and_read_only(cls):
    for name, kind, _, spec in iter_items(cls):
        descriptor = descriptor_for(name, kind, spec)
        assert descriptor.description.endswith(f'[{spec.unit}]')
        assert descriptor.read_only == spec.read_only
        if kind is float and spec.low is not None:
            (fp_range,) = descriptor.floating_point_range
            assert (fp_range.from_value, fp_range.to_value) == (spec.low, spec.high)
            assert not descriptor.integer_range
        elif kind is int and spec.low is not None:
            (int_range,) = descriptor.integer_range
            assert (int_range.from_value, int_range.to_value) == (spec.low, spec.high)
        else:
            assert not descriptor.floating_point_range and not descriptor.integer_range
        if spec.choices:
            for choice in spec.choices:
                assert choice in descriptor.additional_constraints
        if kind is tuple and spec.length:
            assert f'{spec.length} values' in descriptor.additional_constraints


def test_exclusive_bound_is_stated():
    spec = {n: s for n, _, _, s in iter_items(GuidanceConfig)}['lookahead']
    assert descriptor_for('lookahead', float, spec).additional_constraints.startswith('in (0')


def test_declared_values_match_the_offline_build(ros, tmp_path):
    params = tmp_path / 'p.yaml'
    params.write_text(
        '/**:\n  ros__parameters:\n    control_period: 0.25\n'
        'mpc_controller:\n  ros__parameters:\n    horizon: 12\n    r: 1\n'
        '    q: [1, 2, 3, 4]\n    mode: variable_los\n')
    node = make_node(ros, 'mpc_controller', params_file=params)
    try:
        parameters = NodeParameters(node, (SharedConfig, ControllerConfig))
        # Integers written for floats are accepted, as the offline loader accepts them.
        assert parameters.get(ControllerConfig) == build(ControllerConfig, {
            'horizon': 12, 'r': 1.0, 'q': (1.0, 2.0, 3.0, 4.0), 'mode': 'variable_los'})
        assert parameters.get(SharedConfig).control_period == 0.25
        assert node.get_parameter('r').type_ == Parameter.Type.DOUBLE
        assert node.get_parameter('q').type_ == Parameter.Type.DOUBLE_ARRAY
        described = node.describe_parameters(['horizon', 'vessel_model'])
        assert described[0].type == ParameterType.PARAMETER_INTEGER
        assert described[1].read_only
    finally:
        node.destroy_node()


@pytest.mark.parametrize('group, override, name, words', [
    (ControllerConfig, Parameter('horizon', value=0), 'horizon', 'below the minimum'),
    (ControllerConfig, Parameter('r', value='heavy'), 'r', 'expected a number'),
    (ControllerConfig, Parameter('q', value=[1.0, 2.0]), 'q', 'expected 4 values'),
    (ControllerConfig, Parameter('mode', value='fast'), 'mode', 'not one of'),
    (ControllerConfig, Parameter('delta_max', value=math.nan), 'delta_max', 'not finite'),
    (ControllerConfig, Parameter('horizon', value=2.5), 'horizon', 'expected an integer'),
    (SimulatorConfig, Parameter('current_variation', value=0.2), 'current_variation',
     'must not exceed current_speed'),
    (GuidanceConfig, Parameter('route_east', value=[0.0, 1.0]), 'route_east',
     'route_north has 4'),
])
def test_bad_start_up_value_names_the_parameter(ros, group, override, name, words):
    node = make_node(ros, 'some_node', overrides=[override])
    try:
        with pytest.raises(ConfigError) as error:
            NodeParameters(node, (SharedConfig, group))
        assert error.value.name == name
        assert words in error.value.reason
    finally:
        node.destroy_node()


def test_cross_group_check_runs_at_start_up(ros):
    def check(configs):
        if configs[ControllerConfig].stale_timeout <= configs[SharedConfig].control_period:
            raise ConfigError('stale_timeout', 'must exceed control_period')

    node = make_node(ros, 'some_node', overrides=[Parameter('stale_timeout', value=0.5)])
    try:
        with pytest.raises(ConfigError, match='stale_timeout'):
            NodeParameters(node, (SharedConfig, ControllerConfig), check_function=check)
    finally:
        node.destroy_node()


@pytest.fixture
def controller_parameters(ros):
    node = make_node(ros, 'mpc_controller')
    changes = []
    parameters = NodeParameters(node, (SharedConfig, ControllerConfig),
                                on_change=lambda: changes.append(parameters.version))
    yield node, parameters, changes
    node.destroy_node()


def test_live_change_is_validated_and_swapped_whole(controller_parameters):
    node, parameters, changes = controller_parameters
    before = parameters.get(ControllerConfig)
    (result,) = node.set_parameters([Parameter('horizon', value=20)])
    assert result.successful
    after = parameters.get(ControllerConfig)
    assert after.horizon == 20 and before.horizon == 10
    assert after is not before and changes == [1]
    assert node.get_parameter('horizon').value == 20


@pytest.mark.parametrize('parameter, reason', [
    (Parameter('horizon', value=0), 'out of range'),
    (Parameter('r', value=0.0), 'must be greater than'),
    (Parameter('q', value=[1.0, 2.0, 3.0]), 'expected 4 values'),
    (Parameter('q', value=[1.0, math.nan, 1.0, 1.0]), 'not finite'),
    (Parameter('mode', value='fast'), 'not one of'),
    (Parameter('r', value=1), 'Wrong parameter type'),
    (Parameter('vessel_model', value='mariner'), 'read-only'),
    (Parameter('control_period', value=0.1), 'read-only'),
])
def test_bad_live_change_is_refused_and_old_value_kept(controller_parameters, parameter,
                                                       reason):
    node, parameters, changes = controller_parameters
    before = parameters.get(ControllerConfig), parameters.get(SharedConfig)
    old = node.get_parameter(parameter.name).value
    (result,) = node.set_parameters([parameter])
    assert not result.successful
    assert reason in result.reason
    assert (parameters.get(ControllerConfig), parameters.get(SharedConfig)) == before
    assert node.get_parameter(parameter.name).value == old
    assert changes == [] and parameters.version == 0


def test_atomic_change_is_judged_as_a_whole(ros):
    node = make_node(ros, 'los_guidance')
    try:
        parameters = NodeParameters(node, (GuidanceConfig,))
        # One array alone would not pair up with the other: refused, both kept.
        (result,) = node.set_parameters([Parameter('route_north', value=[0.0, 10.0])])
        assert not result.successful and 'route_east' in result.reason
        result = node.set_parameters_atomically([
            Parameter('route_north', value=[0.0, 10.0]),
            Parameter('route_east', value=[0.0, 5.0])])
        assert result.successful
        config = parameters.get(GuidanceConfig)
        assert config.route_north == (0.0, 10.0) and config.route_east == (0.0, 5.0)
        assert parameters.version == 1
    finally:
        node.destroy_node()


def test_parameters_outside_the_groups_pass_through(controller_parameters):
    node, parameters, changes = controller_parameters
    (result,) = node.set_parameters([Parameter('use_sim_time', value=True)])
    assert result.successful
    assert parameters.version == 0 and changes == []
