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

"""Tests of the LOS-MPC core: error model, discretisation, QP, constraints, fallback, configure."""

from dataclasses import replace
import math

from conftest import needs
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest
import scipy.linalg

from ship_los_mpc.core.controller import Controller, make_controller
from ship_los_mpc.core.mpc import (bounded_step, ControlInput, discretise, error_dynamics,
                                   error_jacobian, LosMpc, prediction_model)
from ship_los_mpc.core.pid import PidHeadingAutopilot
from ship_los_mpc.core.settings import ControllerConfig, DEG
from ship_los_mpc.core.vessel import load_vessel

PERIOD = 0.5
LOOKAHEAD = 4.8
TIGHT = {'delta_max': 10 * DEG, 'delta_rate_max': 10 * DEG}


class StandInModel:
    """
    Sway-yaw model shaped like the 1:50 supply vessel, with its own exact Jacobian.

    Used next to the real model so the MPC is checked against the interface, not against
    one implementation of it.
    """

    name = 'stand_in'
    length = 1.6
    nominal_speed = 0.4

    def __init__(self):
        self.mass = 30.0
        self.inverse = np.linalg.inv(np.array([[47.5, 0.3], [0.2, 1.5522]]))
        self.y = {'v': -20.5, 'r': -0.835, 'vv': -24.2, 'rr': -0.63, 'd': 1.26}
        self.n = {'v': 1.1965, 'r': -1.2, 'vv': 0.0016, 'rr': -0.3302, 'd': -0.573}

    def nu_dot(self, nu, delta):
        """Return (u_dot, v_dot, r_dot) for nu = (u, v, r) in m/s, rad/s, rudder in rad."""
        u, v, r = nu
        y, n = self.y, self.n
        sway = (y['v'] * v + y['r'] * r + y['vv'] * abs(v) * v + y['rr'] * abs(r) * r
                + y['d'] * delta - self.mass * u * r)
        yaw = (n['v'] * v + n['r'] * r + n['vv'] * abs(v) * v + n['rr'] * abs(r) * r
               + n['d'] * delta)
        v_dot, r_dot = self.inverse @ np.array([sway, yaw])
        return np.array([(0.679 - 3.0 * u * u + self.mass * v * r) / 36.86, v_dot, r_dot])

    def jacobian(self, nu, delta):
        """Return (d nu_dot / d nu, d nu_dot / d delta)."""
        u, v, r = nu
        y, n = self.y, self.n
        d_sway = [-self.mass * r, y['v'] + 2 * y['vv'] * abs(v),
                  y['r'] + 2 * y['rr'] * abs(r) - self.mass * u]
        d_yaw = [0.0, n['v'] + 2 * n['vv'] * abs(v), n['r'] + 2 * n['rr'] * abs(r)]
        j_nu = np.zeros((3, 3))
        j_nu[0] = np.array([-6.0 * u, self.mass * r, self.mass * v]) / 36.86
        j_nu[1:] = self.inverse @ np.array([d_sway, d_yaw])
        j_delta = np.concatenate([[0.0], self.inverse @ np.array([y['d'], n['d']])])
        return j_nu, j_delta


class PoisonedModel:
    """Wrap a model and return NaN derivatives while ``poisoned`` is set."""

    def __init__(self, model):
        self.model = model
        self.poisoned = False

    def nu_dot(self, nu, delta):
        """Return the wrapped model's nu_dot, or NaN."""
        out = self.model.nu_dot(nu, delta)
        return out * np.nan if self.poisoned else out

    def jacobian(self, nu, delta):
        """Return the wrapped model's Jacobian, or NaN."""
        j_nu, j_delta = self.model.jacobian(nu, delta)
        return (j_nu * np.nan, j_delta) if self.poisoned else (j_nu, j_delta)


MODELS = {'stand_in': StandInModel(), 'osv_1to50': load_vessel('osv_1to50')}


@pytest.fixture(params=sorted(MODELS))
def model(request):
    return MODELS[request.param]


def los_input(e=2.0, psi_bar=0.0, v=0.0, r=0.0, u=0.4, delta_applied=0.0, crab_angle=0.0):
    """Return a controller input with the LOS angle of eq. 3 for the paper's lookahead."""
    return ControlInput(e=e, psi_bar=psi_bar, psi_los_bar=-e / math.hypot(e, LOOKAHEAD),
                        crab_angle=crab_angle, u=u, v=v, r=r, delta_applied=delta_applied)


def random_input(rng, delta_max=30 * DEG, saturated=False):
    """Return a random input near the path; rudder at a limit if ``saturated``."""
    delta = rng.choice([-delta_max, delta_max]) if saturated else rng.uniform(-delta_max,
                                                                              delta_max)
    return los_input(e=rng.uniform(-3, 3), psi_bar=rng.uniform(-0.6, 0.6),
                     v=rng.uniform(-0.05, 0.05), r=rng.uniform(-0.1, 0.1),
                     u=rng.uniform(0.25, 0.5), delta_applied=float(delta),
                     crab_angle=rng.uniform(-0.1, 0.1))


def central_jacobian(fun, x, step=1e-6):
    """Return the central finite-difference Jacobian of fun at x."""
    x = np.asarray(x, dtype=float)
    columns = []
    for i in range(x.size):
        dx = np.zeros_like(x)
        dx[i] = step
        columns.append((fun(x + dx) - fun(x - dx)) / (2 * step))
    return np.column_stack(columns)


def rk4_flow(model, x, u, delta, period, substeps=200):
    """Integrate the nonlinear error model over one period with the rudder held."""
    h = period / substeps
    x = np.array(x, dtype=float)
    for _ in range(substeps):
        k1 = error_dynamics(model, x, u, delta)
        k2 = error_dynamics(model, x + h / 2 * k1, u, delta)
        k3 = error_dynamics(model, x + h / 2 * k2, u, delta)
        k4 = error_dynamics(model, x + h * k3, u, delta)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


# Error model and discretisation


def test_error_dynamics_is_eq_2_with_the_model_sway_and_yaw():
    m = MODELS['osv_1to50']
    x = np.array([1.0, 0.3, 0.02, -0.05])
    f = error_dynamics(m, x, 0.4, 0.1)
    nu_dot = m.nu_dot(np.array([0.4, 0.02, -0.05]), 0.1)
    assert f[0] == pytest.approx(0.4 * math.sin(0.3) + 0.02 * math.cos(0.3))
    assert f[1] == pytest.approx(-0.05)
    np.testing.assert_allclose(f[2:], nu_dot[1:])


def test_error_jacobian_matches_central_differences(model):
    rng = np.random.default_rng(1)
    for _ in range(20):
        x = np.array([rng.uniform(-3, 3), rng.uniform(-1.5, 1.5), rng.uniform(-0.1, 0.1),
                      rng.uniform(-0.2, 0.2)])
        u, delta = rng.uniform(0.2, 0.6), rng.uniform(-0.5, 0.5)
        a_c, b_c = error_jacobian(model, x, u, delta)
        a_fd = central_jacobian(lambda xx: error_dynamics(model, xx, u, delta), x)
        b_fd = central_jacobian(lambda d: error_dynamics(model, x, u, d[0]), [delta])[:, 0]
        np.testing.assert_allclose(a_c, a_fd, rtol=1e-5, atol=1e-7)
        np.testing.assert_allclose(b_c, b_fd, rtol=1e-5, atol=1e-7)
        # The traps of eq. 10: d e_dot / d v is cos(psi_bar), and B is not bare Y_delta.
        assert a_c[0, 2] == pytest.approx(math.cos(x[1]))


def test_euler_discretisation_is_the_jacobian_of_the_euler_map(model):
    rng = np.random.default_rng(2)
    for _ in range(10):
        x = np.array([rng.uniform(-3, 3), rng.uniform(-1, 1), rng.uniform(-0.1, 0.1),
                      rng.uniform(-0.2, 0.2)])
        u, delta = rng.uniform(0.2, 0.6), rng.uniform(-0.5, 0.5)
        a_d, b_d, g_d = discretise(*error_jacobian(model, x, u, delta), PERIOD, 'euler')
        euler = (lambda xx, d: xx + PERIOD * error_dynamics(model, xx, u, d))
        np.testing.assert_allclose(a_d, central_jacobian(lambda xx: euler(xx, delta), x),
                                   rtol=1e-5, atol=1e-7)
        np.testing.assert_allclose(b_d, central_jacobian(lambda d: euler(x, d[0]), [delta])[:, 0],
                                   rtol=1e-5, atol=1e-7)
        np.testing.assert_allclose(g_d, PERIOD * np.eye(4))


@pytest.mark.parametrize('e', [0.0, 2.5])
def test_zoh_discretisation_is_the_jacobian_of_the_flow_at_an_equilibrium(model, e):
    # On the path with zero heading, sway and yaw rate the ship is at rest in the error
    # coordinates, where the flow's Jacobian is exactly exp(A_c T).
    x_eq = np.array([e, 0.0, 0.0, 0.0])
    u = 0.4
    a_d, b_d, _ = discretise(*error_jacobian(model, x_eq, u, 0.0), PERIOD, 'zoh')
    flow_a = central_jacobian(lambda xx: rk4_flow(model, xx, u, 0.0, PERIOD), x_eq, step=1e-5)
    flow_b = central_jacobian(lambda d: rk4_flow(model, x_eq, u, d[0], PERIOD), [0.0],
                              step=1e-5)[:, 0]
    np.testing.assert_allclose(a_d, flow_a, rtol=1e-5, atol=1e-8)
    np.testing.assert_allclose(b_d, flow_b, rtol=1e-5, atol=1e-8)
    a_euler, b_euler, _ = discretise(*error_jacobian(model, x_eq, u, 0.0), PERIOD, 'euler')
    assert not np.allclose(a_d, a_euler, atol=1e-4)


def test_zoh_matches_integration_of_the_linear_system_with_drift(model):
    rng = np.random.default_rng(3)
    x_lin = np.array([0.0, 0.3, 0.0, 0.0])
    a_c, b_c = error_jacobian(model, x_lin, 0.45, 0.0)
    a_d, b_d, g_d = discretise(a_c, b_c, PERIOD, 'zoh')
    np.testing.assert_allclose(a_d, scipy.linalg.expm(a_c * PERIOD), rtol=1e-12, atol=1e-14)
    x0, delta, w = rng.normal(size=4), 0.2, rng.normal(size=4)
    h = PERIOD / 2000
    x = x0.copy()
    for _ in range(2000):
        def f(xx):
            return a_c @ xx + b_c * delta + w
        k1 = f(x)
        k2 = f(x + h / 2 * k1)
        k3 = f(x + h / 2 * k2)
        k4 = f(x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    np.testing.assert_allclose(a_d @ x0 + b_d * delta + g_d @ w, x, rtol=1e-9, atol=1e-11)


def test_zoh_and_euler_agree_to_first_order_in_the_period(model):
    a_c, b_c = error_jacobian(model, np.array([0.0, 0.2, 0.0, 0.0]), 0.4, 0.0)
    errors = []
    for period in (0.1, 0.05):
        zoh = discretise(a_c, b_c, period, 'zoh')
        euler = discretise(a_c, b_c, period, 'euler')
        errors.append(max(np.max(np.abs(z - e)) for z, e in zip(zoh, euler)))
    assert errors[1] < 0.3 * errors[0]


def test_discretise_rejects_unknown_method():
    with pytest.raises(ValueError, match='discretisation'):
        discretise(np.zeros((4, 4)), np.zeros(4), PERIOD, 'tustin')


def test_prediction_model_reference_and_drift():
    m = MODELS['osv_1to50']
    inp = los_input(e=2.0, psi_bar=0.1, crab_angle=0.05)
    los = ControllerConfig(mode='los')
    pm = prediction_model(m, los, PERIOD, inp)
    np.testing.assert_allclose(pm.x_ref, [0.0, inp.psi_los_bar - 0.05, 0.0, 0.0])
    np.testing.assert_array_equal(pm.g, np.zeros(4))
    non_los = prediction_model(m, replace(los, mode='non_los'), PERIOD, inp)
    np.testing.assert_array_equal(non_los.x_ref, np.zeros(4))
    affine = prediction_model(m, replace(los, linearisation='affine'), PERIOD, inp)
    # The drift of the affine reading is T f(x_r, 0): e_dot = u sin(psi_r) at the reference.
    assert affine.g[0] == pytest.approx(PERIOD * 0.4 * math.sin(pm.x_ref[1]))
    variable = prediction_model(m, replace(los, mode='variable_los'), PERIOD, inp, 0.2)
    np.testing.assert_allclose(variable.reference(0.2)[1], 1.2 * inp.psi_los_bar - 0.05)


# The QP against an independent transcription solved by an interior-point method


def reference_plan(model, config, inp, l_prev):
    """Solve eqs. 9, 11-12, 16-17 as written, with cvxpy and Clarabel."""
    import cvxpy as cp
    n_steps = config.horizon
    has_l = config.mode == 'variable_los'
    psi_los = 0.0 if config.mode == 'non_los' else inp.psi_los_bar
    crab = 0.0 if config.mode == 'non_los' else inp.crab_angle
    c = np.array([0.0, 1.0, 0.0, 0.0])
    l_lin = l_prev if has_l else 0.0
    x_lin = c * ((1 + l_lin) * psi_los - crab)
    a_c, b_c = error_jacobian(model, x_lin, inp.u, 0.0)
    if config.discretisation == 'euler':
        a_d, b_d, g_d = np.eye(4) + PERIOD * a_c, PERIOD * b_c, PERIOD * np.eye(4)
    else:
        aug = np.zeros((5, 5))
        aug[:4, :4], aug[:4, 4] = a_c, b_c
        ex = scipy.linalg.expm(aug * PERIOD)
        a_d, b_d = ex[:4, :4], ex[:4, 4]
        aug = np.zeros((8, 8))
        aug[:4, :4], aug[:4, 4:] = a_c, np.eye(4)
        g_d = scipy.linalg.expm(aug * PERIOD)[:4, 4:]
    x = cp.Variable((n_steps + 1, 4))
    u = cp.Variable(n_steps)
    lb = cp.Variable() if has_l else 0.0
    x_r = c * ((1 + lb) * psi_los - crab) if has_l else c * (psi_los - crab)
    if config.linearisation == 'affine':
        drift = g_d @ (error_dynamics(model, x_lin, inp.u, 0.0) + a_c @ (x_r - x_lin))
    else:
        drift = np.zeros(4)
    max_step = config.delta_rate_max * PERIOD
    q = np.asarray(config.q)
    constraints = [x[0] == np.array([inp.e, inp.psi_bar, inp.v, inp.r]),
                   cp.abs(u) <= config.delta_max, cp.abs(u[0] - inp.delta_applied) <= max_step]
    if n_steps > 1:
        constraints.append(cp.abs(cp.diff(u)) <= max_step)
    cost = config.r * cp.sum_squares(u)
    for j in range(n_steps):
        constraints.append(x[j + 1] - x_r == a_d @ (x[j] - x_r) + b_d * u[j] + drift)
        cost += cp.sum(cp.multiply(q, cp.square(x[j + 1] - x_r)))
    if has_l:
        cost += config.los_weight * cp.square(lb)
        constraints += [lb >= config.l_bar_min, lb <= config.l_bar_max,
                        cp.abs(lb - l_prev) <= config.l_bar_rate_max]
    problem = cp.Problem(cp.Minimize(cost), constraints)
    problem.solve(solver=cp.CLARABEL, tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10)
    assert problem.status == cp.OPTIMAL
    return u.value, (float(lb.value) if has_l else 0.0), x.value


@needs('cvxpy')
@pytest.mark.parametrize('mode', ['los', 'non_los', 'variable_los'])
@pytest.mark.parametrize('linearisation, discretisation', [
    ('paper', 'euler'), ('affine', 'zoh'), ('affine', 'euler'), ('paper', 'zoh')])
def test_qp_solution_matches_independent_solver(model, mode, linearisation, discretisation):
    rng = np.random.default_rng(hash((mode, linearisation, discretisation)) % 2**32)
    for tight in (False, True):
        config = ControllerConfig(mode=mode, linearisation=linearisation,
                                  discretisation=discretisation,
                                  **(TIGHT if tight else {}))
        mpc = LosMpc(model, config, PERIOD)
        for _ in range(2):
            # The first step sets l_bar_prev and the warm start the second one uses.
            mpc.step(random_input(rng, config.delta_max))
            inp = random_input(rng, config.delta_max, saturated=rng.random() < 0.3)
            l_prev = mpc.l_bar
            result = mpc.step(inp)
            u_ref, l_ref, x_ref = reference_plan(model, config, inp, l_prev)
            assert result.status == 'solved' and result.fallback == 'none'
            np.testing.assert_allclose(result.inputs, u_ref, atol=1e-4)
            assert result.l_bar == pytest.approx(l_ref, abs=1e-4)
            np.testing.assert_allclose(result.predicted, x_ref, atol=1e-4)


def test_unconstrained_solution_is_minus_h_inverse_f(model):
    # Limits far from binding: the QP minimiser is the condensed problem's -H^-1 f.
    wide = {'delta_max': 60 * DEG, 'delta_rate_max': 100.0, 'l_bar_min': -1.0,
            'l_bar_max': 10.0, 'l_bar_rate_max': 10.0, 'q': (1.0, 2.0, 0.5, 0.3), 'r': 2.0,
            'los_weight': 0.5}
    for mode in ('los', 'variable_los'):
        config = ControllerConfig(mode=mode, linearisation='affine', **wide)
        inp = los_input(e=0.4, psi_bar=0.05, v=0.01, r=-0.01, u=0.38, crab_angle=0.02)
        pm = prediction_model(model, config, PERIOD, inp, 0.0)
        n_steps, has_l = config.horizon, mode == 'variable_los'
        n_dec = n_steps + has_l
        # x~_j = s_j + gamma_j w with w = [u_0 .. u_{N-1}, (l_bar)].
        s, gamma = [], []
        s_j = pm.initial_deviation()
        gamma_j = np.zeros((4, n_dec))
        if has_l:
            gamma_j[:, -1] = -pm.x_ref_l
        for j in range(n_steps):
            s_j = pm.a_d @ s_j + pm.g
            gamma_j = pm.a_d @ gamma_j
            gamma_j[:, j] += pm.b_d
            if has_l:
                gamma_j[:, -1] += pm.h
            s.append(s_j)
            gamma.append(gamma_j.copy())
        q_bar = np.kron(np.eye(n_steps), np.diag(config.q))
        gamma_bar, s_bar = np.vstack(gamma), np.concatenate(s)
        r_bar = np.diag([config.r] * n_steps + ([config.los_weight] if has_l else []))
        hessian = 2 * (gamma_bar.T @ q_bar @ gamma_bar + r_bar)
        f = 2 * gamma_bar.T @ q_bar @ s_bar
        w_star = -np.linalg.solve(hessian, f)
        result = LosMpc(model, config, PERIOD).step(inp)
        assert np.max(np.abs(w_star[:n_steps])) < 0.8 * config.delta_max
        np.testing.assert_allclose(result.inputs, w_star[:n_steps], atol=1e-5)
        if has_l:
            assert abs(w_star[-1]) > 1e-3
            assert result.l_bar == pytest.approx(w_star[-1], abs=1e-5)


# Constraints


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), saturated=st.booleans(),
       mode=st.sampled_from(['los', 'non_los', 'variable_los']),
       model_name=st.sampled_from(sorted(MODELS)))
def test_constraints_hold_for_random_states(seed, saturated, mode, model_name):
    rng = np.random.default_rng(seed)
    config = ControllerConfig(mode=mode, **TIGHT)
    mpc = LosMpc(MODELS[model_name], config, PERIOD)
    max_step = config.delta_rate_max * PERIOD
    tol = 1e-5
    for _ in range(3):
        l_prev = mpc.l_bar
        inp = random_input(rng, config.delta_max, saturated)
        result = mpc.step(inp)
        assert result.fallback == 'none'
        assert math.isfinite(result.delta)
        assert abs(result.delta) <= config.delta_max + 1e-12
        assert abs(result.delta - inp.delta_applied) <= max_step + 1e-12
        assert result.delta == result.inputs[0]
        assert np.all(np.abs(result.inputs) <= config.delta_max)
        assert np.all(np.abs(np.diff(result.inputs)) <= max_step + tol)
        assert result.predicted.shape == (config.horizon + 1, 4)
        np.testing.assert_array_equal(result.predicted[0],
                                      [inp.e, inp.psi_bar, inp.v, inp.r])
        if mode == 'variable_los':
            assert config.l_bar_min <= result.l_bar <= config.l_bar_max
            assert abs(result.l_bar - l_prev) <= config.l_bar_rate_max + 1e-12
        else:
            assert result.l_bar == 0.0


def test_bounded_step_prefers_the_bounds_when_the_rate_cannot_reach_them():
    assert bounded_step(0.0, -0.5, 0.5, 0.1) == (-0.1, 0.1)
    assert bounded_step(0.45, -0.5, 0.5, 0.1) == (0.35, 0.5)
    assert bounded_step(0.9, -0.5, 0.5, 0.1) == (0.5, 0.5)
    assert bounded_step(-0.9, -0.5, 0.5, 0.1) == (-0.5, -0.5)


def test_rudder_beyond_a_tightened_limit_is_brought_inside():
    config = ControllerConfig(mode='los', delta_max=5 * DEG, delta_rate_max=2 * DEG)
    result = LosMpc(MODELS['osv_1to50'], config, PERIOD).step(
        los_input(e=-2.0, delta_applied=20 * DEG))
    assert result.status == 'solved'
    assert result.delta == pytest.approx(5 * DEG)


def test_heading_is_treated_as_an_angle():
    # psi_bar and psi_bar - 2 pi are the same heading: the deviation from psi_r is wrapped.
    mpc = LosMpc(MODELS['osv_1to50'], ControllerConfig(mode='los'), PERIOD)
    a = mpc.step(los_input(e=1.0, psi_bar=3.0))
    mpc.reset()
    b = mpc.step(los_input(e=1.0, psi_bar=3.0 - 2 * math.pi))
    np.testing.assert_allclose(a.inputs, b.inputs, atol=1e-4)
    np.testing.assert_allclose(a.predicted[1:, [0, 2, 3]], b.predicted[1:, [0, 2, 3]],
                               atol=1e-4)


def test_large_cross_track_error_saturates_the_rudder_with_the_correct_sign():
    # Ship to starboard of the path (e > 0) must turn to port: positive rudder.
    mpc = LosMpc(MODELS['osv_1to50'], ControllerConfig(mode='los'), PERIOD)
    assert mpc.step(los_input(e=3.0)).delta == pytest.approx(30 * DEG)
    mpc.reset()
    assert mpc.step(los_input(e=-3.0)).delta == pytest.approx(-30 * DEG)


# Fallback


def test_iteration_limit_falls_back_to_shifted_plan_then_hold_then_recovers():
    m = MODELS['osv_1to50']
    config = ControllerConfig(mode='los', **TIGHT)
    mpc = LosMpc(m, config, PERIOD)
    inp = los_input(e=1.0)
    good = mpc.step(inp)
    assert good.fallback == 'none'
    mpc.configure(replace(config, solver_max_iter=10))
    applied = good.delta
    for k in range(1, config.horizon):
        result = mpc.step(replace(inp, delta_applied=applied))
        assert result.status == 'max_iter_reached'
        assert result.fallback == 'shifted_plan'
        assert result.delta == pytest.approx(good.inputs[k])
        np.testing.assert_allclose(result.predicted[0], good.predicted[k])
        assert result.predicted.shape == good.predicted.shape
        applied = result.delta
    result = mpc.step(replace(inp, delta_applied=applied))
    assert (result.fallback, result.delta, result.predicted) == ('hold', applied, None)
    mpc.configure(config)
    recovered = mpc.step(replace(inp, delta_applied=applied))
    fresh = LosMpc(m, config, PERIOD).step(replace(inp, delta_applied=applied))
    assert (recovered.status, recovered.fallback) == ('solved', 'none')
    assert recovered.delta == pytest.approx(fresh.delta, abs=1e-5)


def test_shifted_plan_beyond_the_rate_limit_is_not_used():
    config = ControllerConfig(mode='los', solver_max_iter=4000, **TIGHT)
    model = PoisonedModel(MODELS['osv_1to50'])
    mpc = LosMpc(model, config, PERIOD)
    good = mpc.step(los_input(e=2.0))
    model.poisoned = True
    # The actuator did not follow: the plan's next value is two rate steps away.
    applied = good.inputs[1] - 2 * config.delta_rate_max * PERIOD
    result = mpc.step(los_input(e=2.0, delta_applied=applied))
    assert (result.status, result.fallback) == ('non_finite_model', 'hold')
    assert result.delta == pytest.approx(applied)


def test_non_finite_model_uses_shifted_plan_and_never_nan():
    model = PoisonedModel(MODELS['osv_1to50'])
    mpc = LosMpc(model, ControllerConfig(mode='variable_los', **TIGHT), PERIOD)
    good = mpc.step(los_input(e=2.0))
    model.poisoned = True
    result = mpc.step(los_input(e=2.0, delta_applied=good.delta))
    assert (result.status, result.fallback) == ('non_finite_model', 'shifted_plan')
    assert result.delta == pytest.approx(good.inputs[1])
    assert result.l_bar == good.l_bar
    model.poisoned = False
    assert mpc.step(los_input(e=2.0, delta_applied=result.delta)).fallback == 'none'


@pytest.mark.parametrize('field', ['e', 'psi_bar', 'psi_los_bar', 'u', 'v', 'r'])
def test_non_finite_input_holds_the_applied_rudder(field):
    mpc = LosMpc(MODELS['osv_1to50'], ControllerConfig(mode='los', **TIGHT), PERIOD)
    mpc.step(los_input(e=2.0))
    result = mpc.step(replace(los_input(e=2.0, delta_applied=0.1), **{field: math.nan}))
    assert (result.status, result.fallback, result.delta) == ('invalid_input', 'hold', 0.1)
    assert mpc.step(los_input(e=2.0, delta_applied=0.1)).fallback == 'none'


def test_non_finite_applied_rudder_holds_the_last_command_within_limits():
    config = ControllerConfig(mode='los', **TIGHT)
    mpc = LosMpc(MODELS['osv_1to50'], config, PERIOD)
    last = mpc.step(los_input(e=2.0)).delta
    for value in (math.nan, math.inf):
        result = mpc.step(los_input(e=2.0, delta_applied=value))
        assert (result.fallback, result.delta) == ('hold', last)
    held = LosMpc(MODELS['osv_1to50'], config, PERIOD).step(
        los_input(e=2.0, delta_applied=math.inf))
    assert held.delta == 0.0


# Live configuration


def assert_same_result(a, b, tol=1e-5):
    """Assert two ControlResults plan the same within the solver tolerance."""
    assert (a.status, a.fallback) == (b.status, b.fallback) == ('solved', 'none')
    np.testing.assert_allclose(a.inputs, b.inputs, atol=tol)
    np.testing.assert_allclose(a.predicted, b.predicted, atol=tol)
    assert a.l_bar == pytest.approx(b.l_bar, abs=tol)


@pytest.mark.parametrize('change', [
    {'q': (2.0, 0.5, 1.0, 0.0), 'r': 0.3},
    {'horizon': 4},
    {'horizon': 25, 'los_weight': 3.0},
    {'mode': 'non_los'},
    {'mode': 'variable_los'},
    {'mode': 'variable_los', 'horizon': 7, 'l_bar_rate_max': 0.3},
    {'discretisation': 'zoh', 'linearisation': 'affine'},
    {'delta_max': 5 * DEG, 'delta_rate_max': 4 * DEG},
    {'solver_eps_abs': 1e-8, 'solver_eps_rel': 1e-8, 'solver_max_iter': 20000},
])
@pytest.mark.parametrize('start_mode', ['los', 'variable_los'])
def test_configure_equals_a_fresh_controller(change, start_mode):
    m = MODELS['osv_1to50']
    old = ControllerConfig(mode=start_mode, **TIGHT)
    new = replace(old, **change)
    live = LosMpc(m, old, PERIOD)
    # On the path the LOS angle is 0, so l_bar stays 0 and both start from the same l_bar.
    live.step(los_input(e=0.0, psi_bar=0.02))
    assert live.l_bar == pytest.approx(0.0, abs=1e-9)
    live.configure(new)
    assert live.config == old
    inp = los_input(e=1.5, psi_bar=-0.1, r=0.01, delta_applied=3 * DEG)
    result = live.step(inp)
    assert live.config == new
    assert_same_result(result, LosMpc(m, new, PERIOD).step(inp))


def test_configure_rebuilds_only_for_structural_changes():
    mpc = LosMpc(MODELS['osv_1to50'], ControllerConfig(mode='los'), PERIOD)
    mpc.step(los_input())
    solver = mpc._solver
    mpc.configure(replace(mpc.config, q=(3.0, 1.0, 1.0, 1.0), mode='non_los'))
    mpc.step(los_input())
    assert mpc._solver is solver
    mpc.configure(replace(mpc.config, mode='variable_los'))
    mpc.step(los_input())
    assert mpc._solver is not solver


def test_configure_rejects_pid_mode():
    mpc = LosMpc(MODELS['osv_1to50'], ControllerConfig(mode='los'), PERIOD)
    with pytest.raises(ValueError, match='Controller'):
        mpc.configure(ControllerConfig(mode='pid'))
    with pytest.raises(ValueError):
        LosMpc(MODELS['osv_1to50'], ControllerConfig(mode='pid'), PERIOD)


@pytest.mark.parametrize('mode', ['los', 'variable_los'])
def test_values_that_start_at_zero_stay_structural(mode):
    # On the path with u = 0 many matrix entries are zero; a later step must still be able
    # to fill them (the sparsity pattern is fixed at setup).
    m = MODELS['osv_1to50']
    config = ControllerConfig(mode=mode)
    mpc = LosMpc(m, config, PERIOD)
    mpc.step(los_input(e=0.0, u=0.0))
    mpc.reset()
    inp = los_input(e=2.0, psi_bar=0.3, u=0.4)
    assert_same_result(mpc.step(inp), LosMpc(m, config, PERIOD).step(inp))


def test_variable_los_lowers_the_los_parameter_at_saturation():
    mpc = LosMpc(MODELS['osv_1to50'], ControllerConfig(mode='variable_los', **TIGHT), PERIOD)
    values = [mpc.step(los_input(e=2.0, delta_applied=10 * DEG)).l_bar for _ in range(3)]
    # A smaller LOS angle asks less of a saturated rudder: l_bar goes down at its rate.
    np.testing.assert_allclose(values, [-0.1, -0.2, -0.3], atol=1e-4)
    mpc.reset()
    assert mpc.l_bar == 0.0


# One interface over MPC and PID


def test_make_controller_picks_the_implementation_by_mode():
    m = MODELS['osv_1to50']
    for mode in ('los', 'non_los', 'variable_los'):
        assert isinstance(make_controller(m, ControllerConfig(mode=mode), PERIOD), LosMpc)
    assert isinstance(make_controller(m, ControllerConfig(mode='pid'), PERIOD),
                      PidHeadingAutopilot)


def test_controller_switches_between_mpc_and_pid_keeping_rate_continuity():
    m = MODELS['osv_1to50']
    config = ControllerConfig(mode='los', **TIGHT)
    controller = Controller(m, config, PERIOD)
    max_step = config.delta_rate_max * PERIOD
    applied = 0.0
    statuses = []
    for mode in ('los', 'pid', 'pid', 'variable_los', 'pid', 'non_los'):
        controller.configure(replace(config, mode=mode))
        assert isinstance(controller.implementation,
                          PidHeadingAutopilot if controller.config.mode == 'pid' else LosMpc)
        result = controller.step(los_input(e=-2.5, delta_applied=applied))
        assert controller.config.mode == mode
        assert abs(result.delta - applied) <= max_step + 1e-12
        assert abs(result.delta) <= config.delta_max
        statuses.append(result.status)
        applied = result.delta
    assert statuses == ['solved', 'pid', 'pid', 'solved', 'pid', 'solved']
    with pytest.raises(ValueError):
        controller.configure(replace(config, mode='bang_bang'))


# Closed loop


def closed_loop(controller, model, steps, e0=2.0):
    """
    Follow a straight path from a cross-track offset; RK4 of eqs. 1-2 with the real model.

    Returns the cross-track error and the rudder command at each step.
    """
    state = np.array([e0, 0.0, model.nominal_speed, 0.0, 0.0])  # e, psi_bar, u, v, r
    delta = 0.0
    errors, commands = [], []

    def derivative(s, d):
        e, psi_bar, u, v, r = s
        nu_dot = model.nu_dot(np.array([u, v, r]), d)
        return np.array([u * math.sin(psi_bar) + v * math.cos(psi_bar), r, *nu_dot])

    for _ in range(steps):
        e, psi_bar, u, v, r = state
        result = controller.step(ControlInput(
            e=e, psi_bar=psi_bar, psi_los_bar=-e / math.hypot(e, LOOKAHEAD), crab_angle=0.0,
            u=u, v=v, r=r, delta_applied=delta))
        delta = result.delta
        errors.append(e)
        commands.append(delta)
        h = PERIOD / 10
        for _ in range(10):
            k1 = derivative(state, delta)
            k2 = derivative(state + h / 2 * k1, delta)
            k3 = derivative(state + h / 2 * k2, delta)
            k4 = derivative(state + h * k3, delta)
            state = state + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return np.array(errors), np.array(commands)


@pytest.mark.parametrize('mode', ['los', 'non_los', 'variable_los', 'pid'])
def test_closed_loop_converges_to_the_path(mode):
    m = MODELS['osv_1to50']
    config = ControllerConfig(mode=mode)
    errors, commands = closed_loop(make_controller(m, config, PERIOD), m, steps=160)
    assert np.all(np.abs(commands) <= config.delta_max + 1e-12)
    assert abs(errors[-1]) < 0.02
    # Approach from starboard; at most a small overshoot to port.
    assert errors.min() > -0.2
