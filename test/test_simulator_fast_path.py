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
The simulator's scalar fast path against the array forms it replaced.

The RK4 integration, the stiffness bound and the angle wrap run on plain floats for speed
(studies multiply every run); each must give what the array form gives: the same floats.
"""

import math

import numpy as np
import pytest
from ship_los_mpc.core.angles import wrap_to_pi
from ship_los_mpc.core.settings import SimulatorConfig
from ship_los_mpc.core.vessel import load_vessel, VesselSimulator
from ship_los_mpc.core.vessel.model import VesselModel


def array_rk4(model, current, x, h, delta):
    """Return one RK4 step of the state (north, east, psi, u, v, r) in numpy arrays."""
    def derivative(y):
        psi, nu = y[2], y[3:]
        c, s = math.cos(psi), math.sin(psi)
        return np.concatenate(([c * nu[0] - s * nu[1] + current[0],
                                s * nu[0] + c * nu[1] + current[1], nu[2]],
                               model.nu_dot(nu, delta)))
    k1 = derivative(x)
    k2 = derivative(x + 0.5 * h * k1)
    k3 = derivative(x + 0.5 * h * k2)
    k4 = derivative(x + h * k3)
    return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


@pytest.mark.parametrize('name', ['osv_1to50', 'mariner'])
def test_scalar_rk4_equals_the_array_form(name):
    model = load_vessel(name)
    config = SimulatorConfig(initial_east=2.0, initial_surge=-1.0, current_speed=0.05,
                             current_direction=1.0, integration_substeps=5)
    sim = VesselSimulator(model, config, 0.5)
    rng = np.random.default_rng(4)
    h = 0.5 / 5
    current = (0.05 * math.cos(1.0), 0.05 * math.sin(1.0))
    for _ in range(20):
        speed = model.nominal_speed
        x = np.array([rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-3, 3),
                      speed * rng.uniform(0.5, 1.2), speed * rng.uniform(-0.2, 0.2),
                      rng.uniform(-0.1, 0.1)])
        delta = float(rng.uniform(-0.5, 0.5))
        fast = sim._rk4(tuple(float(v) for v in x), 0.0, h, delta)
        np.testing.assert_allclose(fast, array_rk4(model, current, x, h, delta), rtol=1e-13,
                                   atol=1e-13)


@pytest.mark.parametrize('name', ['osv_1to50', 'osv_1to50_b', 'mariner'])
def test_stiffness_bound_is_the_row_sum_norm_of_the_jacobian(name):
    model = load_vessel(name)
    rng = np.random.default_rng(5)
    for _ in range(50):
        nu = model.nominal_speed * np.array([rng.uniform(-0.1, 2.5), rng.uniform(-0.5, 0.5),
                                             rng.uniform(-0.5, 0.5)])
        delta = float(rng.uniform(-0.6, 0.6))
        j_nu, _ = model.jacobian(nu, delta)
        expected = float(np.max(np.sum(np.abs(j_nu), axis=1)))
        assert model.stiffness_bound(*map(float, nu), delta) == pytest.approx(expected,
                                                                              rel=1e-12)
        assert VesselModel.stiffness_bound(model, *map(float, nu), delta) == pytest.approx(
            expected, rel=1e-15)


def test_scalar_wrap_equals_the_array_wrap():
    rng = np.random.default_rng(6)
    special = [math.pi, -math.pi, 0.0, -0.0, 3 * math.pi, 1e-300, 7.0]
    angles = np.concatenate((rng.uniform(-50.0, 50.0, 2000), special))
    wrapped = wrap_to_pi(angles)
    for angle, expected in zip(angles, wrapped):
        assert wrap_to_pi(float(angle)) == expected
    assert math.isnan(wrap_to_pi(math.inf)) and math.isnan(wrap_to_pi(math.nan))
