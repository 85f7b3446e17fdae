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

"""The odometry Kalman filter: noise reduction on a known track, repeats, configuration."""

import math

import numpy as np
import pytest
from ship_los_mpc.core import config as cfg
from ship_los_mpc.core.estimator import OdometryFilter
from ship_los_mpc.core.settings import EstimatorConfig


def truth(t):
    """Return the state (north, east, psi, u, v, r) of a steady turn at time t."""
    u, v, r = 0.4, 0.02, 0.01
    psi = 0.1 + r * t
    speed, drift = math.hypot(u, v), math.atan2(v, u)
    radius = speed / r
    north = radius * (math.sin(psi + drift) - math.sin(0.1 + drift))
    east = -radius * (math.cos(psi + drift) - math.cos(0.1 + drift))
    return np.array([north, east, psi, u, v, r])


def test_filter_reduces_white_noise_on_a_steady_turn():
    config = EstimatorConfig()
    stds = np.array([config.position_std, config.position_std, config.heading_std,
                     config.velocity_std, config.velocity_std, config.yaw_rate_std])
    rng = np.random.default_rng(5)
    kf = OdometryFilter(config)
    errors, raw = [], []
    for k in range(600):
        t = 0.5 * k
        z = truth(t) + stds * rng.standard_normal(6)
        x = kf.update(t, z)
        if k >= 100:
            errors.append(x - truth(t))
            raw.append(z - truth(t))
    errors, raw = np.array(errors), np.array(raw)
    ratio = np.std(errors, axis=0) / np.std(raw, axis=0)
    assert np.all(ratio < 0.6), ratio
    assert np.all(np.abs(np.mean(errors, axis=0)) < 0.5 * stds)


def test_first_measurement_initialises_and_a_repeat_is_not_filtered_twice():
    kf = OdometryFilter(EstimatorConfig())
    first = kf.update(0.0, truth(0.0) + 0.01)
    np.testing.assert_allclose(first, truth(0.0) + 0.01, rtol=0, atol=1e-15)
    second = kf.update(0.5, truth(0.5))
    again = kf.update(0.5, truth(0.5) + 1.0)
    np.testing.assert_array_equal(second, again)
    assert np.all(np.linalg.eigvalsh(kf.covariance) > 0.0)
    held = kf.update(1.0, [math.nan] * 6)
    np.testing.assert_array_equal(held, again)


@pytest.mark.parametrize('name, value', [('position_std', 0.0), ('heading_std', -1.0),
                                         ('acceleration_std', math.inf),
                                         ('enabled', 'yes')])
def test_bad_estimator_items_are_refused(name, value):
    with pytest.raises(cfg.ConfigError, match=name):
        cfg.build(EstimatorConfig, {name: value}, prefix='state_estimator.')
