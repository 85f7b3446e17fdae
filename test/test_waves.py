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

"""The wave model against its own spectrum: variance, drift mean, long-wave limit, seeds."""

import math

import numpy as np
import pytest
from scipy.integrate import quad
from ship_los_mpc.core.waves import froude_scale, GRAVITY, reflection_coefficient, \
    WATER_DENSITY, wave_spectrum, WaveField

HULL = {'length': 1.6, 'breadth': 0.38, 'draft': 0.07}


def field(hs=0.04, tp=1.2, direction=0.5 * math.pi, kind='jonswap', seed=3, components=100,
          **hull):
    dims = dict(HULL, **hull)
    return WaveField(hs, tp, direction, kind, 3.3, components, seed, **dims)


def spectrum_integral(hs, tp, kind, weight=lambda w: 1.0):
    value, _ = quad(lambda w: weight(w) * wave_spectrum(w, hs, tp, kind), 0.05, 60.0,
                    limit=400, points=[2 * math.pi / tp])
    return value


@pytest.mark.parametrize('kind', ['jonswap', 'pierson_moskowitz'])
def test_spectrum_integral_gives_the_significant_height(kind):
    for hs, tp in ((0.02, 0.99), (0.07, 1.41), (3.5, 10.0)):
        assert 4.0 * math.sqrt(spectrum_integral(hs, tp, kind)) == pytest.approx(hs, rel=0.02)


def test_froude_scaling_of_a_full_scale_sea_state():
    assert froude_scale(2.0, 8.5, 50.0) == pytest.approx((0.04, 8.5 / math.sqrt(50.0)))


@pytest.mark.parametrize('kind', ['jonswap', 'pierson_moskowitz'])
def test_simulated_elevation_variance_is_the_spectrum_integral(kind):
    waves = field(kind=kind)
    t = np.arange(0.0, 3000.0, 0.05)
    # elevation() at every sample, vectorised over time the same way.
    zeta = np.array([waves.elevation(float(ti), 1.0, -2.0) for ti in t])
    assert np.var(zeta) == pytest.approx(spectrum_integral(0.04, 1.2, kind), rel=0.03)
    assert abs(np.mean(zeta)) < 0.02 * np.std(zeta)


def test_mean_drift_force_is_the_spectral_drift_integral():
    waves = field(direction=0.5 * math.pi)   # beam sea on a ship heading north
    t = np.arange(0.0, 3000.0, 0.1)
    forces = np.array([waves.drift_force(float(ti), 0.0, 0.0, 0.0) for ti in t])
    expected = WATER_DENSITY * GRAVITY * HULL['length'] * spectrum_integral(
        0.04, 1.2, 'jonswap',
        lambda w: float(reflection_coefficient(w * w / GRAVITY, HULL['draft'])) ** 2)
    assert np.mean(forces[:, 1]) == pytest.approx(expected, rel=0.05)
    assert waves.mean_drift_force(0.0)[1] == pytest.approx(expected, rel=0.03)
    # Beam sea from port pushes to starboard; no surge force, no yaw moment.
    assert np.all(forces[:, 1] >= 0.0) and np.allclose(forces[:, [0, 2]], 0.0, atol=1e-12)
    # It varies slowly: far less power near the wave frequency than at zero frequency.
    assert np.std(forces[:, 1]) > 0.1 * np.mean(forces[:, 1])


def test_long_waves_move_the_hull_with_the_water():
    # Waves 100 hull lengths long: sway RAO 1, so the sway excursion has the elevation's
    # variance; the velocity is the time derivative of the displacement.
    waves = field(tp=11.0, direction=0.5 * math.pi, components=60)
    t = np.arange(0.0, 6000.0, 0.25)
    motions = [waves.motion(float(ti), 0.0, 0.0, 0.0) for ti in t]
    east = np.array([m.position[1] for m in motions])
    zeta = np.array([waves.elevation(float(ti)) for ti in t])
    assert np.var(east) == pytest.approx(np.var(zeta), rel=0.03)
    t = np.arange(0.0, 100.0, 0.01)
    motions = [waves.motion(float(ti), 0.0, 0.0, 0.0) for ti in t]
    east = np.array([m.position[1] for m in motions])
    sway_rate = np.array([m.velocity[1] for m in motions])
    np.testing.assert_allclose(np.gradient(east, t)[1:-1], sway_rate[1:-1],
                               atol=0.01 * np.max(np.abs(sway_rate)))
    # Beam sea: no surge, no yaw.
    assert max(abs(m.position[0]) + abs(m.heading) for m in motions) < 1e-12


def test_oblique_short_waves_yaw_the_hull_and_the_yaw_rate_is_its_derivative():
    waves = field(direction=0.25 * math.pi)
    t = np.arange(0.0, 200.0, 0.01)
    motions = [waves.motion(float(ti), 0.0, 0.0, 0.0) for ti in t]
    yaw = np.array([m.heading for m in motions])
    rate = np.array([m.velocity[2] for m in motions])
    assert np.std(yaw) > 1e-4
    np.testing.assert_allclose(np.gradient(yaw, t)[1:-1], rate[1:-1],
                               atol=0.01 * np.max(np.abs(rate)))


def test_same_seed_same_sea_other_seed_other_sea():
    a, b, c = field(seed=7), field(seed=7), field(seed=8)
    for ti in (0.0, 13.7, 250.0):
        assert a.elevation(ti, 3.0, 1.0) == b.elevation(ti, 3.0, 1.0)
        assert a.drift_force(ti, 3.0, 1.0, 0.2) == b.drift_force(ti, 3.0, 1.0, 0.2)
    assert a.elevation(13.7) != c.elevation(13.7)


def test_calm_sea_is_zero_and_bad_values_are_refused():
    calm = field(hs=0.0)
    assert calm.elevation(3.0) == 0.0 and calm.drift_force(3.0, 0, 0, 0) == (0.0, 0.0, 0.0)
    assert calm.motion(3.0, 0, 0, 0).position == (0.0, 0.0)
    for bad in ({'hs': -1.0}, {'tp': 0.0}, {'hs': math.nan}, {'components': 0},
                {'draft': -0.1}):
        with pytest.raises(ValueError):
            field(**bad)
    with pytest.raises(ValueError):
        wave_spectrum(1.0, 1.0, 5.0, 'bretschneider')
