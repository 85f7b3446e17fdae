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

"""Tests of the PID heading autopilot: rudder sign, limits, anti-windup, live changes."""

from dataclasses import replace
import math

from hypothesis import given, settings, strategies as st
import numpy as np
import pytest

from ship_los_mpc.core.mpc import ControlInput
from ship_los_mpc.core.pid import PidHeadingAutopilot
from ship_los_mpc.core.settings import ControllerConfig, DEG
from ship_los_mpc.core.vessel import load_vessel

PERIOD = 0.5


def heading_input(psi_bar=0.0, psi_los_bar=0.0, r=0.0, delta_applied=0.0, crab_angle=0.0,
                  u=0.4, v=0.0):
    """Return a controller input; only the heading terms matter to the PID."""
    return ControlInput(e=0.0, psi_bar=psi_bar, psi_los_bar=psi_los_bar,
                        crab_angle=crab_angle, u=u, v=v, r=r, delta_applied=delta_applied)


def pd_config(**changes):
    """Return a PD configuration with no rate limit to speak of."""
    values = {'mode': 'pid', 'pid_kp': 2.0, 'pid_ki': 0.0, 'pid_kd': 4.0,
              'delta_rate_max': 100.0}
    values.update(changes)
    return ControllerConfig(**values)


def test_heading_too_far_to_starboard_gives_positive_rudder():
    pid = PidHeadingAutopilot(pd_config(), PERIOD)
    # psi_bar above the reference: the bow points to starboard of the wanted heading and a
    # positive (port-turning) rudder corrects it.
    result = pid.step(heading_input(psi_bar=0.1, psi_los_bar=0.0))
    assert result.delta == pytest.approx(2.0 * 0.1)
    assert (result.status, result.fallback, result.predicted, result.inputs) == (
        'pid', 'none', None, None)
    assert pid.step(heading_input(psi_bar=0.0, psi_los_bar=0.1)).delta == pytest.approx(-0.2)


def test_yaw_rate_to_starboard_is_damped_with_positive_rudder():
    pid = PidHeadingAutopilot(pd_config(), PERIOD)
    assert pid.step(heading_input(r=0.02)).delta == pytest.approx(4.0 * 0.02)


def test_reference_is_los_angle_minus_crab_angle():
    pid = PidHeadingAutopilot(pd_config(pid_kd=0.0), PERIOD)
    # psi_bar = psi_los_bar - crab: on the reference, no rudder.
    assert pid.step(heading_input(psi_bar=0.25, psi_los_bar=0.3, crab_angle=0.05)).delta == \
        pytest.approx(0.0, abs=1e-12)


def test_heading_error_is_wrapped():
    pid = PidHeadingAutopilot(pd_config(pid_kd=0.0), PERIOD)
    result = pid.step(heading_input(psi_bar=math.pi - 0.05, psi_los_bar=-math.pi + 0.05))
    assert result.delta == pytest.approx(2.0 * -0.1)


@settings(max_examples=60, deadline=None)
@given(psi_bar=st.floats(-3.1, 3.1), r=st.floats(-0.3, 0.3),
       applied=st.floats(-40 * DEG, 40 * DEG), rate=st.floats(1 * DEG, 20 * DEG))
def test_command_respects_angle_and_rate_limits(psi_bar, r, applied, rate):
    config = pd_config(pid_ki=0.5, delta_max=30 * DEG, delta_rate_max=rate)
    pid = PidHeadingAutopilot(config, PERIOD)
    for _ in range(3):
        delta = pid.step(heading_input(psi_bar=psi_bar, r=r, delta_applied=applied)).delta
        assert abs(delta) <= config.delta_max
        if abs(applied) <= config.delta_max:
            assert abs(delta - applied) <= rate * PERIOD + 1e-12
        applied = delta


def test_no_integration_while_saturated_and_integral_clamped():
    config = pd_config(pid_ki=0.1, pid_kd=0.0, delta_max=10 * DEG,
                       pid_integral_limit=5 * DEG)
    pid = PidHeadingAutopilot(config, PERIOD)
    # A large error pins the rudder at its limit: the integral must not wind up.
    for _ in range(50):
        assert pid.step(heading_input(psi_bar=1.0)).delta == pytest.approx(10 * DEG)
    assert pid.integral_term == 0.0
    # Unsaturated, it integrates ki * err * T per step, up to the clamp.
    pid.step(heading_input(psi_bar=0.02))
    assert pid.integral_term == pytest.approx(0.1 * 0.02 * PERIOD)
    for _ in range(2000):
        pid.step(heading_input(psi_bar=0.02))
    assert pid.integral_term == pytest.approx(5 * DEG)
    assert pid.step(heading_input()).delta == pytest.approx(5 * DEG)


def test_saturated_integral_still_unwinds_when_the_error_reverses():
    config = pd_config(pid_ki=0.2, pid_kd=0.0, delta_max=10 * DEG)
    pid = PidHeadingAutopilot(config, PERIOD)
    for _ in range(20):
        pid.step(heading_input(psi_bar=0.05))
    wound = pid.integral_term
    assert wound > 0.0
    pid.step(heading_input(psi_bar=-0.01))
    assert pid.integral_term < wound


def test_rate_limit_is_measured_from_the_applied_rudder():
    config = pd_config(delta_rate_max=4 * DEG)
    pid = PidHeadingAutopilot(config, PERIOD)
    result = pid.step(heading_input(psi_bar=0.5, delta_applied=-10 * DEG))
    assert result.delta == pytest.approx(-8 * DEG)


def test_non_finite_input_holds_the_rudder():
    pid = PidHeadingAutopilot(pd_config(delta_max=10 * DEG), PERIOD)
    result = pid.step(heading_input(psi_bar=math.nan, delta_applied=20 * DEG))
    assert (result.status, result.fallback, result.delta) == ('invalid_input', 'hold',
                                                              pytest.approx(10 * DEG))
    result = pid.step(heading_input(delta_applied=math.nan))
    assert result.delta == pytest.approx(10 * DEG)
    assert math.isfinite(result.delta)


def test_configure_applies_at_next_step_without_bump():
    config = pd_config(pid_ki=0.1, pid_kd=0.0)
    pid = PidHeadingAutopilot(config, PERIOD)
    for _ in range(10):
        pid.step(heading_input(psi_bar=0.01))
    integral = pid.integral_term
    before = pid.step(heading_input()).delta
    pid.configure(replace(config, pid_ki=1.0))
    assert pid.config.pid_ki == 0.1
    # The integral term is stored in rad: a new ki changes its growth, not its value.
    assert pid.step(heading_input()).delta == pytest.approx(before)
    assert pid.config.pid_ki == 1.0
    assert pid.integral_term == pytest.approx(integral)
    pid.configure(replace(config, pid_integral_limit=integral / 2))
    pid.step(heading_input())
    assert pid.integral_term == pytest.approx(integral / 2)
    pid.reset()
    assert pid.integral_term == 0.0


def simulate_heading_step(config, step, seconds=90.0):
    """Return heading over time of the real model under the autopilot; RK4, thrust constant."""
    model = load_vessel('osv_1to50')
    pid = PidHeadingAutopilot(config, PERIOD)
    psi, nu, delta = 0.0, np.array([model.nominal_speed, 0.0, 0.0]), 0.0
    headings = []
    for _ in range(int(seconds / PERIOD)):
        delta = pid.step(heading_input(psi_bar=psi, psi_los_bar=step, r=nu[2], u=nu[0],
                                       v=nu[1], delta_applied=delta)).delta
        headings.append(psi)
        h = PERIOD / 10
        for _ in range(10):
            def f(s):
                return np.concatenate([[s[3]], model.nu_dot(s[1:], delta)])
            s = np.concatenate([[psi], nu])
            k1 = f(s)
            k2 = f(s + h / 2 * k1)
            k3 = f(s + h / 2 * k2)
            k4 = f(s + h * k3)
            s = s + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            psi, nu = s[0], s[1:]
    return np.array(headings)


@pytest.mark.parametrize('step_deg', [5.0, -20.0, 60.0])
def test_default_gains_give_a_well_damped_heading_response(step_deg):
    step = step_deg * DEG
    headings = simulate_heading_step(ControllerConfig(mode='pid'), step) / step
    times = np.arange(headings.size) * PERIOD
    outside = np.nonzero(np.abs(headings - 1.0) > 0.05)[0]
    assert headings.max() < 1.05
    assert times[outside[-1] + 1] < 15.0
    assert abs(headings[-1] - 1.0) < 0.01
