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

"""Configuration items: coercion, bounds, strictness and atomic updates."""

import math

import pytest

from ship_los_mpc.core import config as cfg
from ship_los_mpc.core.settings import (ControllerConfig, GuidanceConfig, SharedConfig,
                                        SimulatorConfig)

GROUPS = (SharedConfig, SimulatorConfig, GuidanceConfig, ControllerConfig)


@pytest.mark.parametrize('group', GROUPS)
def test_every_item_has_unit_description_and_valid_default(group):
    items = list(cfg.iter_items(group))
    assert items
    for name, kind, default, spec in items:
        assert spec.unit and spec.description, name
        cfg.check(name, kind, cfg.coerce(name, kind, default), spec)
    cfg.build(group, {})


def test_build_coerces_integers_to_float_and_keeps_values():
    c = cfg.build(ControllerConfig, {'r': 1, 'q': [1, 2, 3, 4], 'horizon': 12})
    assert c.r == 1.0 and isinstance(c.r, float)
    assert c.q == (1.0, 2.0, 3.0, 4.0)
    assert c.horizon == 12


@pytest.mark.parametrize('values, name, words', [
    ({'horizon': 0}, 'mpc.horizon', 'below the minimum'),
    ({'horizon': 2.5}, 'mpc.horizon', 'integer'),
    ({'horizon': True}, 'mpc.horizon', 'integer'),
    ({'r': 0.0}, 'mpc.r', 'greater than'),
    ({'r': -1.0}, 'mpc.r', 'greater than'),
    ({'q': [1.0, -1.0, 0.5, 0.1]}, 'mpc.q', 'below the minimum'),
    ({'q': [1.0, 1.0]}, 'mpc.q', 'expected 4 values'),
    ({'q': [1.0, 'a', 0.5, 0.1]}, 'mpc.q', 'list of numbers'),
    ({'r': math.nan}, 'mpc.r', 'not finite'),
    ({'mode': 'fuzzy'}, 'mpc.mode', 'not one of'),
    ({'delta_max': 2.0}, 'mpc.delta_max', 'above the maximum'),
    ({'typo_weight': 1.0}, 'mpc.typo_weight', 'unknown parameter'),
    ({'l_bar_min': -0.1, 'l_bar_max': 0.0, 'l_bar_rate_max': 0.0}, 'mpc.l_bar_rate_max',
     'greater than'),
])
def test_bad_values_name_the_parameter(values, name, words):
    with pytest.raises(cfg.ConfigError) as info:
        cfg.build(ControllerConfig, values, prefix='mpc.')
    assert info.value.name == name
    assert words in str(info.value)


def test_cross_item_validation():
    with pytest.raises(cfg.ConfigError, match='route_east'):
        cfg.build(GuidanceConfig, {'route_north': [0.0, 1.0, 2.0], 'route_east': [0.0, 1.0]})
    with pytest.raises(cfg.ConfigError, match='current_variation'):
        cfg.build(SimulatorConfig, {'current_speed': 0.1, 'current_variation': 0.2})


def test_updated_is_atomic_and_leaves_original():
    base = cfg.build(ControllerConfig, {})
    new = cfg.updated(base, {'r': 0.5, 'horizon': 20})
    assert (new.r, new.horizon) == (0.5, 20)
    assert (base.r, base.horizon) == (0.1, 10)
    with pytest.raises(cfg.ConfigError):
        cfg.updated(base, {'r': 0.5, 'horizon': -3})
    assert base.r == 0.1


def test_as_dict_round_trips():
    base = cfg.build(GuidanceConfig, {'lookahead': 6.0})
    assert cfg.build(GuidanceConfig, cfg.as_dict(base)) == base
