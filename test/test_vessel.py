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
Vessel models, rudder actuator and simulator: sanity figures, Jacobians, RK4, current, noise.

The expected numbers of the 1:50 OSV are the sanity figures of reconstruction "A" of the
paper's Table 2 (obtained independently by simulation and quoted to two significant
digits: "near" is read as half a unit of the last quoted digit, widened where the quoted
figure depends on I_z or on how a manoeuvre is sampled, as noted at each test).
"""

from dataclasses import replace
import math

from hypothesis import given, settings, strategies as st
import numpy as np
import pytest
from scipy.optimize import fsolve
from ship_los_mpc.core.settings import SimulatorConfig, VESSEL_MODELS
from ship_los_mpc.core.vessel import (
    available_vessels, DATA_DIR, load_vessel, MarinerModel, PaperAbkowitzModel,
    RudderActuator, VesselSimulator, VesselState)
import yaml

DEG = math.pi / 180.0


@pytest.fixture(scope='module')
def osv():
    return load_vessel('osv_1to50')


@pytest.fixture(scope='module')
def mariner():
    return load_vessel('mariner')


def osv_data(**changes):
    with open(DATA_DIR / 'osv_1to50.yaml', encoding='utf-8') as stream:
        data = yaml.safe_load(stream)
    data.update(changes)
    return data


def steady_turn(model, delta, guess):
    """Return the steady (u, v, r) at a constant rudder, solved with the analytic Jacobian."""
    nu, info, ok, message = fsolve(lambda x: model.nu_dot(x, delta), guess, xtol=1e-12,
                                   fprime=lambda x: model.jacobian(x, delta)[0],
                                   full_output=True)
    assert ok == 1, message
    return nu


def diameter(nu):
    """Return the steady turning diameter 2 U / |r| in m."""
    return 2.0 * math.hypot(nu[0], nu[1]) / abs(nu[2])


def zigzag_overshoot(model, amplitude, rate, period=0.1):
    """Return the first overshoot angle (rad) of a zigzag amplitude/amplitude manoeuvre."""
    config = SimulatorConfig(rudder_max_angle=40 * DEG, rudder_max_rate=rate,
                             integration_substeps=2)
    sim = VesselSimulator(model, config, period)
    command = amplitude
    worst = 0.0
    while sim.time < 200.0:
        psi = sim.step(command).psi
        if command > 0.0 and psi <= -amplitude:
            command = -amplitude
        elif command < 0.0:
            worst = max(worst, -psi - amplitude)
            if psi >= amplitude:
                return worst
    raise AssertionError('zigzag did not complete')


def test_available_vessels_match_the_configuration_choices():
    assert set(available_vessels()) == set(VESSEL_MODELS)
    for name in available_vessels():
        model = load_vessel(name)
        assert model.name == name
        assert model.length > 0.0 and model.nominal_speed > 0.0
    assert isinstance(load_vessel('osv_1to50'), PaperAbkowitzModel)
    assert isinstance(load_vessel('mariner'), MarinerModel)
    assert load_vessel('osv_1to50').reconstruction
    assert not load_vessel('mariner').reconstruction


def test_unknown_vessel_name_lists_the_choices():
    with pytest.raises(ValueError) as error:
        load_vessel('titanic')
    for name in ('osv_1to50', 'mariner'):
        assert name in str(error.value)


def test_osv_rudder_coefficients_are_converted_per_radian(osv):
    assert osv.Y_delta == pytest.approx(0.022 * 180.0 / math.pi)
    assert osv.N_delta == pytest.approx(-0.01 * 180.0 / math.pi)
    # The constant thrust that holds the nominal speed (0.679 N in the vessel notes).
    assert osv.thrust == pytest.approx(0.679, abs=0.001)


@pytest.mark.parametrize('yaw_inertia, expected', [(0.3, -0.60 + 0.42j),
                                                   (1.8902, -0.41 + 0.32j)])
def test_osv_straight_line_stability(yaw_inertia, expected):
    model = PaperAbkowitzModel(osv_data(yaw_inertia=yaw_inertia))
    j_nu, _ = model.jacobian([0.4, 0.0, 0.0], 0.0)
    eigenvalues = np.linalg.eigvals(j_nu[1:, 1:])
    assert np.all(eigenvalues.real < 0.0)
    upper = eigenvalues[np.argmax(eigenvalues.imag)]
    # Quoted to two digits: within half a unit of the last digit.
    assert abs(upper.real - expected.real) <= 0.005 + 1e-9
    assert abs(upper.imag - expected.imag) <= 0.005 + 1e-9
    assert j_nu[0, 0] < 0.0


def test_osv_steady_surge_at_constant_thrust(osv):
    sim = VesselSimulator(osv, SimulatorConfig(initial_surge=0.2), 0.5)
    for _ in range(300):
        state = sim.step(0.0)
    assert state.u == pytest.approx(0.40, abs=0.005)
    assert abs(state.v) < 1e-9 and abs(state.r) < 1e-9
    assert abs(state.east) < 1e-6 and abs(state.psi) < 1e-9


def test_osv_steady_turn_at_30_degrees(osv):
    u, v, r = steady_turn(osv, 30 * DEG, [0.35, 0.05, -0.1])
    assert u == pytest.approx(0.32, abs=0.005)
    assert v == pytest.approx(0.10, abs=0.005)
    assert r == pytest.approx(-0.148, abs=0.0005)
    # "about 4.5 m" and "about 17 deg": half a unit of the last digit.
    assert diameter((u, v, r)) == pytest.approx(4.5, abs=0.05)
    assert math.degrees(math.atan2(v, u)) == pytest.approx(17.0, abs=0.5)


@pytest.mark.parametrize('rudder_deg, diameter_in_lengths', [(10.0, 10.7), (20.0, 4.9)])
def test_osv_turning_diameters(osv, rudder_deg, diameter_in_lengths):
    nu = steady_turn(osv, rudder_deg * DEG, [0.38, 0.05, -0.05])
    assert nu[2] < 0.0
    assert diameter(nu) / osv.length == pytest.approx(diameter_in_lengths, abs=0.05)


def test_osv_simulated_turning_circle_matches_the_steady_turn(osv):
    config = SimulatorConfig(rudder_max_rate=10 * DEG, integration_substeps=5)
    sim = VesselSimulator(osv, config, 0.5)
    for _ in range(240):
        sim.step(30 * DEG)
    north, east = [], []
    for _ in range(90):
        state = sim.step(30 * DEG)
        north.append(state.north)
        east.append(state.east)
    # 45 s of the steady turn cover more than one full circle (period 2 pi / 0.148 s).
    track = max(np.ptp(north), np.ptp(east))
    assert track == pytest.approx(diameter((state.u, state.v, state.r)), rel=0.01)
    assert track == pytest.approx(4.5, abs=0.1)


@pytest.mark.parametrize('name', ['osv_1to50', 'mariner'])
def test_positive_rudder_turns_to_port(name):
    model = load_vessel(name)
    assert model.jacobian([model.nominal_speed, 0.0, 0.0], 0.0)[1][2] < 0.0
    for sign in (1.0, -1.0):
        config = SimulatorConfig(rudder_max_angle=30 * DEG, rudder_max_rate=10 * DEG)
        sim = VesselSimulator(model, config, 1.0)
        for _ in range(30):
            state = sim.step(sign * 20 * DEG)
        assert state.delta == pytest.approx(sign * 20 * DEG)
        assert sign * state.r < 0.0
        assert sign * state.psi < 0.0


def test_osv_zigzag_20_20_overshoot():
    # "About 11 deg" is the figure for I_z = 1.8902 (the alternative reading of the
    # inertia); the printed I_z = 0.3 turns faster and so overshoots less.
    heavy = PaperAbkowitzModel(osv_data(yaw_inertia=1.8902))
    overshoot_heavy = zigzag_overshoot(heavy, 20 * DEG, 10 * DEG)
    assert math.degrees(overshoot_heavy) == pytest.approx(11.0, abs=1.0)
    overshoot = zigzag_overshoot(load_vessel('osv_1to50'), 20 * DEG, 10 * DEG)
    assert 6 * DEG < overshoot < overshoot_heavy


def random_states(model, rng, count):
    if isinstance(model, PaperAbkowitzModel):
        # Includes the blended low-speed region of the surge guard and astern motion.
        low = np.array([-0.5, -0.3, -0.4, -0.6])
        high = np.array([1.2, 0.3, 0.4, 0.6])
    else:
        # Includes speeds below the normalisation clamp.
        low = np.array([0.3, -1.5, -0.03, -0.7])
        high = np.array([10.0, 1.5, 0.03, 0.7])
    return rng.uniform(low, high, size=(count, 4))


@pytest.mark.parametrize('name', ['osv_1to50', 'mariner'])
def test_jacobian_matches_central_differences(name):
    model = load_vessel(name)
    rng = np.random.default_rng(7)
    for *nu, delta in random_states(model, rng, 40):
        nu = np.array(nu)
        j_nu, j_delta = model.jacobian(nu, delta)
        assert j_nu.shape == (3, 3) and j_delta.shape == (3,)
        step = 1e-6 * np.maximum(1.0, np.abs(nu))
        numeric = np.empty((3, 3))
        for k in range(3):
            e = np.zeros(3)
            e[k] = step[k]
            numeric[:, k] = (model.nu_dot(nu + e, delta)
                             - model.nu_dot(nu - e, delta)) / (2.0 * step[k])
        numeric_delta = (model.nu_dot(nu, delta + 1e-6)
                         - model.nu_dot(nu, delta - 1e-6)) / 2e-6
        scale = max(np.max(np.abs(numeric)), 1e-12)
        np.testing.assert_allclose(j_nu, numeric, rtol=1e-5, atol=1e-6 * scale)
        np.testing.assert_allclose(j_delta, numeric_delta, rtol=1e-5,
                                   atol=1e-6 * np.max(np.abs(numeric_delta)))


@pytest.mark.parametrize('name, period, state, substeps', [
    ('osv_1to50', 8.0, VesselState(0.0, 0.0, 0.3, 0.4, 0.03, -0.03, 25 * DEG), 16),
    ('mariner', 60.0, VesselState(0.0, 0.0, 0.3, 7.7, 0.3, -0.003, 30 * DEG), 64),
])
def test_rk4_converges_with_order_four(name, period, state, substeps):
    model = load_vessel(name)

    def run(n):
        config = SimulatorConfig(integration_substeps=n, rudder_max_angle=40 * DEG,
                                 current_speed=0.1, current_variation=0.05,
                                 current_period=20.0)
        sim = VesselSimulator(model, config, period)
        sim.reset(state)
        s = sim.step(state.delta)
        return np.array([s.north, s.east, s.psi, s.u, s.v, s.r])

    x1, x2, x4 = run(substeps), run(2 * substeps), run(4 * substeps)
    ratio = np.max(np.abs(x1 - x2)) / np.max(np.abs(x2 - x4))
    assert math.log2(ratio) == pytest.approx(4.0, abs=0.3)


def test_actuator_limits_rate_and_angle():
    actuator = RudderActuator(max_angle=30 * DEG, max_rate=10 * DEG)
    assert actuator.update(1.0, 0.5) == pytest.approx(5 * DEG)
    assert actuator.rate == pytest.approx(10 * DEG)
    for _ in range(10):
        angle = actuator.update(1.0, 0.5)
    assert angle == pytest.approx(30 * DEG)
    assert actuator.rate == 0.0
    assert actuator.update(-1.0, 0.5) == pytest.approx(25 * DEG)
    assert actuator.rate == pytest.approx(-10 * DEG)
    assert actuator.update(24.5 * DEG, 0.5) == pytest.approx(24.5 * DEG)
    for command in (math.nan, math.inf, -math.inf, None):
        assert actuator.update(command, 0.5) == pytest.approx(24.5 * DEG)
        assert actuator.rate == 0.0
    actuator.reset(2.0)
    assert actuator.angle == pytest.approx(30 * DEG)
    with pytest.raises(ValueError):
        actuator.update(0.0, 0.0)
    with pytest.raises(ValueError):
        RudderActuator(max_angle=0.0, max_rate=1.0)


def test_simulator_rudder_follows_the_rate_limit(osv):
    config = SimulatorConfig(rudder_max_angle=10 * DEG, rudder_max_rate=10 * DEG)
    sim = VesselSimulator(osv, config, 0.5)
    state = sim.step(30 * DEG)
    assert state.delta == pytest.approx(5 * DEG)
    assert state.delta_rate == pytest.approx(10 * DEG)
    state = sim.step(30 * DEG)
    assert state.delta == pytest.approx(10 * DEG)
    state = sim.step(math.nan)
    assert state.delta == pytest.approx(10 * DEG)
    assert state.delta_rate == 0.0
    assert sim.time == pytest.approx(1.5)


def test_initial_state_and_reset(osv):
    config = SimulatorConfig(initial_north=3.0, initial_east=-2.0, initial_heading=1.0,
                             initial_sway=0.01)
    sim = VesselSimulator(osv, config, 0.5)
    assert sim.state == VesselState(3.0, -2.0, 1.0, osv.nominal_speed, 0.01, 0.0, 0.0)
    first = [sim.step(0.2) for _ in range(5)]
    sim.reset()
    assert sim.time == 0.0
    assert [sim.step(0.2) for _ in range(5)] == first
    explicit = VesselSimulator(osv, replace(config, initial_surge=0.25), 0.5)
    assert explicit.state.u == 0.25
    start = VesselState(0.0, 0.0, 7.0, 0.4, 0.0, 0.0, 0.1)
    state = sim.reset(start)
    assert state.psi == pytest.approx(7.0 - 2.0 * math.pi)
    assert state.delta == pytest.approx(0.1)


def test_heading_stays_wrapped_in_a_long_turn(osv):
    sim = VesselSimulator(osv, SimulatorConfig(), 0.5)
    for _ in range(400):
        state = sim.step(30 * DEG)
        assert -math.pi <= state.psi < math.pi


@pytest.mark.parametrize('rudder', [0.0, 20 * DEG])
def test_current_drifts_the_ground_track_by_the_current_velocity(osv, rudder):
    direction = 60 * DEG
    calm = VesselSimulator(osv, SimulatorConfig(), 0.5)
    current = SimulatorConfig(current_speed=0.1, current_direction=direction)
    drifting = VesselSimulator(osv, current, 0.5)
    for _ in range(100):
        a = calm.step(rudder)
        b = drifting.step(rudder)
    # The hydrodynamics see only the relative velocity: same motion through the water.
    assert (b.u, b.v, b.r, b.psi) == pytest.approx((a.u, a.v, a.r, a.psi), abs=1e-12)
    offset = np.array([b.north - a.north, b.east - a.east])
    expected = 0.1 * 50.0 * np.array([math.cos(direction), math.sin(direction)])
    np.testing.assert_allclose(offset, expected, atol=1e-9)
    rotation = np.array([[math.cos(b.psi), -math.sin(b.psi)],
                         [math.sin(b.psi), math.cos(b.psi)]])
    np.testing.assert_allclose(drifting.ground_velocity(),
                               rotation @ [b.u, b.v] + drifting.current_velocity(),
                               atol=1e-12)


def test_slowly_varying_current_displacement_is_its_time_integral(osv):
    speed, amplitude, period, duration = 0.1, 0.04, 30.0, 50.0
    config = SimulatorConfig(current_speed=speed, current_variation=amplitude,
                             current_period=period, current_direction=-90 * DEG)
    sim = VesselSimulator(osv, config, 0.5)
    calm = VesselSimulator(osv, SimulatorConfig(), 0.5)
    for _ in range(int(duration / 0.5)):
        a = calm.step(0.0)
        b = sim.step(0.0)
    integral = (speed * duration + amplitude * period / (2.0 * math.pi)
                * (1.0 - math.cos(2.0 * math.pi * duration / period)))
    assert b.east - a.east == pytest.approx(-integral, abs=1e-8)
    assert b.north - a.north == pytest.approx(0.0, abs=1e-8)


def test_measurement_noise_is_seeded_and_has_the_configured_spread(osv):
    noisy = SimulatorConfig(noise_position_std=0.5, noise_heading_std=0.02,
                            noise_velocity_std=0.01, noise_yaw_rate_std=0.005,
                            noise_seed=42)
    first = VesselSimulator(osv, noisy, 0.5)
    second = VesselSimulator(osv, noisy, 0.5)
    other = VesselSimulator(osv, replace(noisy, noise_seed=43), 0.5)
    a = [first.measure() for _ in range(2000)]
    assert a == [second.measure() for _ in range(2000)]
    assert a[:10] != [other.measure() for _ in range(10)]
    truth = first.state
    errors = np.array([[m.north - truth.north, m.east - truth.east, m.psi - truth.psi,
                        m.u - truth.u, m.v - truth.v, m.r - truth.r] for m in a])
    # 2000 samples: the sample std is within about 3 standard errors (1.6 %) of sigma.
    np.testing.assert_allclose(errors.std(axis=0), [0.5, 0.5, 0.02, 0.01, 0.01, 0.005],
                               rtol=0.05)
    assert all(m.delta == truth.delta for m in a)
    first.reset()
    assert first.measure() == a[0]


def test_zero_noise_returns_the_true_state(osv):
    sim = VesselSimulator(osv, SimulatorConfig(initial_heading=3.14159), 0.5)
    sim.step(0.1)
    assert sim.measure() == sim.state


def test_surge_guard_keeps_the_resistance_physical(osv):
    speeds = np.linspace(0.005, 5.0, 1000)
    values = np.array([osv.surge_resistance(u)[0] for u in speeds])
    assert np.all(values < 0.0)
    assert osv.surge_resistance(-0.2)[0] == pytest.approx(-osv.surge_resistance(0.2)[0])
    # C1 across the blend boundaries (0.25, 0.30, 1.00, 1.05 m/s).
    for u in (0.25, 0.3, 1.0, 1.05, 0.27, 1.02):
        for side in (-1e-7, 1e-7):
            x = u + side
            numeric = (osv.surge_resistance(x + 1e-8)[0]
                       - osv.surge_resistance(x - 1e-8)[0]) / 2e-8
            assert osv.surge_resistance(x)[1] == pytest.approx(numeric, rel=1e-5)
    # The raw polynomial would push a slow vessel without thrust forward; guarded, it stops.
    drifting = PaperAbkowitzModel(osv_data(propeller_speed=0.0))
    assert drifting.nu_dot([0.1, 0.0, 0.0], 0.0)[0] < 0.0
    sim = VesselSimulator(osv, SimulatorConfig(initial_surge=0.02), 0.5)
    surge = [sim.step(0.0).u for _ in range(200)]
    assert np.all(np.diff(surge) > 0.0) and surge[-1] == pytest.approx(0.4, abs=0.005)


def test_surge_guard_that_leaves_thrust_in_the_resistance_is_rejected():
    with pytest.raises(ValueError, match='surge_guard'):
        PaperAbkowitzModel(osv_data(surge_guard={'low_speed': 0.2, 'high_speed': 1.0,
                                                 'blend_width': 0.05}))


def test_mariner_linear_derivatives_follow_the_prime_system(mariner):
    with open(DATA_DIR / 'mariner.yaml', encoding='utf-8') as stream:
        data = yaml.safe_load(stream)
    k = data['coefficient_scale']
    sway, yaw = data['sway'], data['yaw']
    m, iz, xg = data['mass'] * k, data['yaw_inertia'] * k, data['xG'] * k
    mass = np.array([[m - sway['Yvdot'] * k, m * xg - sway['Yrdot'] * k],
                     [m * xg - yaw['Nvdot'] * k, iz - yaw['Nrdot'] * k]])
    length, speed = mariner.length, mariner.nominal_speed
    scale = np.diag([speed ** 2 / length, speed ** 2 / length ** 2])
    linear = np.array([[sway['Yv'], sway['Yr']], [yaw['Nv'], yaw['Nr']]]) * k
    expected = scale @ np.linalg.solve(mass, linear) @ np.diag([1 / speed, length / speed])
    rudder = scale @ np.linalg.solve(mass, np.array([sway['Yd'], yaw['Nd']]) * k)
    j_nu, j_delta = mariner.jacobian([speed, 0.0, 0.0], 0.0)
    np.testing.assert_allclose(j_nu[1:, 1:], expected, rtol=1e-12)
    np.testing.assert_allclose(j_delta[1:], rudder, rtol=1e-12)
    # Perturbation about U0 at constant propeller speed: no surge acceleration there.
    assert mariner.nu_dot([speed, 0.0, 0.0], 0.0)[0] == 0.0


def test_mariner_is_course_stable_and_turns_plausibly(mariner):
    j_nu, _ = mariner.jacobian([mariner.nominal_speed, 0.0, 0.0], 0.0)
    assert np.all(np.linalg.eigvals(j_nu).real < 0.0)
    nu = steady_turn(mariner, 35 * DEG, [6.0, 0.7, -0.01])
    assert nu[2] < 0.0 and nu[0] < mariner.nominal_speed
    # No published steady-turn figure of this model was found; merchant ships turn in 3-5 L
    # at hard rudder, and this model's strong v^2 r terms widen the circle to about 7 L.
    assert 3.0 < diameter(nu) / mariner.length < 9.0
    nu_small = steady_turn(mariner, 10 * DEG, [7.0, 0.6, -0.008])
    assert diameter(nu_small) > diameter(nu)


vessel_names = st.sampled_from(['osv_1to50', 'mariner'])
commands = st.one_of(st.floats(-2.0, 2.0), st.sampled_from([math.nan, math.inf, -math.inf]))


@settings(max_examples=25, deadline=None, derandomize=True)
@given(name=vessel_names, surge=st.floats(-1.0, 50.0), sway=st.floats(-20.0, 20.0),
       yaw_rate=st.floats(-5.0, 5.0), period=st.floats(0.01, 10.0),
       substeps=st.integers(1, 3), command_list=st.lists(commands, min_size=1, max_size=4))
def test_simulator_stays_finite_for_finite_inputs(name, surge, sway, yaw_rate, period,
                                                  substeps, command_list):
    config = SimulatorConfig(initial_surge=surge, initial_sway=sway,
                             initial_yaw_rate=yaw_rate, integration_substeps=substeps,
                             rudder_max_angle=60 * DEG, rudder_max_rate=100.0,
                             current_speed=2.0, current_variation=1.0)
    sim = VesselSimulator(load_vessel(name), config, period)
    for command in command_list:
        state = sim.step(command)
        values = (state.north, state.east, state.psi, state.u, state.v, state.r,
                  state.delta, state.delta_rate)
        assert all(math.isfinite(x) for x in values), state
        assert abs(state.delta) <= 60 * DEG + 1e-12


def test_every_vessel_file_is_a_parameter_choice_and_loads():
    from ship_los_mpc.core.settings import VESSEL_MODELS
    from ship_los_mpc.core.vessel import available_vessels
    assert sorted(VESSEL_MODELS) == sorted(available_vessels())
    readings = {name: load_vessel(name) for name in ('osv_1to50', 'osv_1to50_b',
                                                     'osv_1to50_heavy')}
    nu = np.array([0.4, 0.05, -0.1])
    # The readings differ exactly where the garbled table is ambiguous (yaw equation).
    a, b, heavy = (readings[n].nu_dot(nu, 0.2) for n in ('osv_1to50', 'osv_1to50_b',
                                                         'osv_1to50_heavy'))
    assert a[:2] == pytest.approx(b[:2]) and a[2] != pytest.approx(b[2])
    assert a[:2] == pytest.approx(heavy[:2]) and abs(heavy[2]) < abs(a[2])
