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

"""ILOS and ALOS: the laws' own dynamics, anti-windup, and their configuration items."""

import math

import pytest
from ship_los_mpc.core import config as cfg
from ship_los_mpc.core.guidance import LosGuidance, Route
from ship_los_mpc.core.settings import GuidanceConfig

ROUTE = Route([(0.0, 0.0), (100.0, 0.0)], 3.2)
DELTA = 4.8


def guidance(law, **gains):
    values = {'ilos_gain': 0.0, 'ilos_integral_limit': 0.0, 'alos_gain': 0.0,
              'alos_crab_limit': 0.0}
    values.update(gains)
    return LosGuidance(ROUTE, DELTA, law, **values)


@pytest.mark.parametrize('law', ['ilos', 'alos'])
def test_zero_gain_is_the_paper_law(law):
    plain, other = guidance('paper'), guidance(law, ilos_integral_limit=5.0,
                                               alos_crab_limit=0.5)
    for k, e in enumerate((1.0, 0.5, -0.3, 0.0)):
        a = plain.update(10.0 + k, e, 0.1, 0.4, 0.02, time=0.5 * k)
        b = other.update(10.0 + k, e, 0.1, 0.4, 0.02, time=0.5 * k)
        assert a.psi_bar_ref == b.psi_bar_ref


def test_ilos_integrates_borhaugs_law_with_forward_euler():
    sigma, e, dt = 0.2, 0.6, 0.5
    g = guidance('ilos', ilos_gain=sigma, ilos_integral_limit=10.0)
    q = 0.0
    for k in range(20):
        out = g.update(20.0, e, 0.0, 0.4, 0.0, time=dt * k)
        assert out.integral == pytest.approx(q, abs=1e-15)
        assert out.psi_los_bar == pytest.approx(-(e + q) / math.hypot(e + q, DELTA))
        q += dt * sigma * DELTA * e / ((e + q) ** 2 + DELTA ** 2)
    # Held while no time is given; the clamp bounds it.
    assert g.update(20.0, e, 0.0, time=None).integral == out.integral
    tight = guidance('ilos', ilos_gain=50.0, ilos_integral_limit=0.3)
    for k in range(30):
        out = tight.update(20.0, 2.0, 0.0, time=0.5 * k)
    assert out.integral == 0.3


def test_alos_adapts_the_crab_angle_and_projects_it():
    gamma, e, dt = 0.01, -0.8, 0.5
    g = guidance('alos', alos_gain=gamma, alos_crab_limit=0.5)
    beta = 0.0
    for k in range(20):
        out = g.update(20.0, e, 0.0, time=dt * k)
        assert out.crab_angle == pytest.approx(beta, abs=1e-15)
        assert out.psi_bar_ref == pytest.approx(-e / math.hypot(e, DELTA) - beta)
        beta += dt * gamma * DELTA * e / math.hypot(DELTA, e)
    assert g.crab_estimate == out.crab_angle < 0.0
    g.set_gains(ilos_gain=0.0, ilos_integral_limit=0.0, alos_gain=gamma,
                alos_crab_limit=0.01)
    assert g.crab_estimate == -0.01
    for k in range(20, 60):
        assert abs(g.update(20.0, e, 0.0, time=dt * k).crab_angle) <= 0.01


def test_states_survive_a_switch_but_not_a_reset_or_a_change_of_law():
    route = Route([(0.0, 0.0), (50.0, 0.0), (100.0, 5.0)], 3.2)
    g = LosGuidance(route, DELTA, 'ilos', ilos_gain=0.5, ilos_integral_limit=5.0,
                    alos_gain=0.0, alos_crab_limit=0.0)
    for k in range(10):
        g.update(40.0, 0.5, 0.0, time=0.5 * k)
    before = g.integral
    assert before > 0.0
    out = g.update(49.0, 0.5, 0.0, time=5.0)
    assert out.switched and g.integral > before
    g.set_law('alos')
    assert g.integral == 0.0 and g.crab_estimate == 0.0
    g.set_law('ilos')
    g.update(60.0, 0.5, 0.0, time=6.0)
    g.update(60.0, 0.5, 0.0, time=6.5)
    assert g.integral != 0.0
    g.reset()
    assert g.integral == 0.0 and g.segment == 0


def test_bad_gains_are_refused():
    with pytest.raises(ValueError, match='alos_gain'):
        guidance('alos', alos_gain=-1.0)
    with pytest.raises(ValueError, match='ilos_gain'):
        guidance('ilos', ilos_gain=math.inf)
    with pytest.raises(ValueError, match='LOS law'):
        guidance('integral')


@pytest.mark.parametrize('name, value', [
    ('los_law', 'integral'), ('ilos_gain', -0.1), ('ilos_gain', 101.0),
    ('ilos_integral_limit', -1.0), ('alos_gain', 11.0), ('alos_crab_limit', 1.6),
    ('alos_crab_limit', math.nan)])
def test_configuration_refuses_bad_law_items(name, value):
    with pytest.raises(cfg.ConfigError, match=name):
        cfg.build(GuidanceConfig, {name: value}, prefix='los_guidance.')


def test_law_items_are_live_with_units():
    specs = {name: spec for name, _, _, spec in cfg.iter_items(GuidanceConfig)}
    for name, unit in (('ilos_gain', 'm/s'), ('ilos_integral_limit', 'm'),
                       ('alos_gain', 'rad/(m s)'), ('alos_crab_limit', 'rad')):
        assert specs[name].unit == unit and not specs[name].read_only
    assert set(specs['los_law'].choices) == {'paper', 'crab', 'ilos', 'alos'}
