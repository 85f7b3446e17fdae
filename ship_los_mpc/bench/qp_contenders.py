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
Other ways to solve the QP of one MPC step, for benchmark 1 (``bench mpc`` / ``horizon``).

Each contender solves the problem :class:`~ship_los_mpc.core.mpc.LosMpc` solves at one
step, built from the same :func:`~ship_los_mpc.core.mpc.prediction_model`::

    min  sum_j x~_j' Q x~_j + R u_{j-1}^2 (+ L l_bar^2)
    s.t. x~_{j+1} = A x~_j + B u_j + g + h l_bar,  x~_0 = x_0 - x_ref - x_ref_l l_bar,
         u_0 in bounded_step(delta_applied), |u_j| <= delta_max,
         |u_j - u_{j-1}| <= delta_rate_max T, l_bar in bounded_step(l_bar_prev)

- :class:`RebuiltOsqp`: the sparse QP assembled with scipy.sparse and set up in OSQP from
  scratch at every step (the naive way: no index maps, no warm start).
- :class:`CvxpyQp`: the same problem written in cvxpy with parameters (built once,
  compiled once; each step sets parameter values and solves).
- :class:`CondensedQp`: the condensed problem in the inputs only (states eliminated,
  x~ = s + Gamma w), solved by a dense active-set solver: daqp or quadprog.

``solve(inp, l_prev)`` returns the planned inputs u_0 .. u_{N-1} (rad) and l_bar.
"""

from __future__ import annotations

import numpy as np
import osqp
import scipy.sparse as sparse

from ship_los_mpc.core.mpc import bounded_step, ControlInput, prediction_model
from ship_los_mpc.core.settings import ControllerConfig


class _Problem:
    """What every contender needs of one step: the prediction model and the bounds."""

    def __init__(self, model, config: ControllerConfig, control_period: float) -> None:
        self.model = model
        self.config = config
        self.period = control_period
        self.horizon = config.horizon
        self.has_l = config.mode == 'variable_los'
        self.max_step = config.delta_rate_max * control_period

    def model_and_bounds(self, inp: ControlInput, l_prev: float) -> tuple:
        """Return (PredictionModel, u_0 interval, l_bar interval) of this step."""
        config = self.config
        l_lin = l_prev if self.has_l else 0.0
        pm = prediction_model(self.model, config, self.period, inp, l_lin)
        u0 = bounded_step(inp.delta_applied, -config.delta_max, config.delta_max,
                          self.max_step)
        lb = bounded_step(l_prev, config.l_bar_min, config.l_bar_max, config.l_bar_rate_max)
        return pm, u0, lb


class RebuiltOsqp(_Problem):
    """Assemble the sparse QP with scipy.sparse and set up a new OSQP solver every step."""

    name = 'OSQP, QP rebuilt and set up every step'

    def solve(self, inp: ControlInput, l_prev: float) -> tuple:
        """Return (inputs, l_bar) of this step."""
        config, n_steps, has_l = self.config, self.horizon, self.has_l
        pm, u0, lb = self.model_and_bounds(inp, l_prev)
        a_d, b_d = pm.a_d, pm.b_d.reshape(4, 1)
        eye = sparse.identity(n_steps, format='csc')
        # Dynamics: x~_{j+1} - A x~_j - B u_j - h l = g (+ A x~_0 in the first block row).
        dynamics = [sparse.kron(eye, sparse.identity(4)) - sparse.kron(
            sparse.eye(n_steps, k=-1), a_d), sparse.kron(eye, -b_d)]
        rhs = np.tile(pm.g, n_steps)
        rhs[:4] += pm.a_d @ pm.initial_deviation()
        if has_l:
            column = np.tile(-pm.h, n_steps)
            column[:4] += pm.a_d @ pm.x_ref_l
            dynamics.append(sparse.csc_matrix(column.reshape(-1, 1)))
        n_var = 5 * n_steps + int(has_l)
        rows = [sparse.hstack(dynamics)]
        lower, upper = [rhs], [rhs]
        # Inputs: u_0 within its interval, the others within the angle limit.
        selector = sparse.hstack([sparse.csc_matrix((n_steps, 4 * n_steps)), eye]
                                 + ([sparse.csc_matrix((n_steps, 1))] if has_l else []))
        rows.append(selector)
        lower.append(np.r_[u0[0], np.full(n_steps - 1, -config.delta_max)])
        upper.append(np.r_[u0[1], np.full(n_steps - 1, config.delta_max)])
        if n_steps > 1:
            difference = (sparse.eye(n_steps - 1, n_steps, k=1)
                          - sparse.eye(n_steps - 1, n_steps))
            rows.append(sparse.hstack([sparse.csc_matrix((n_steps - 1, 4 * n_steps)),
                                       difference]
                                      + ([sparse.csc_matrix((n_steps - 1, 1))] if has_l
                                         else [])))
            lower.append(np.full(n_steps - 1, -self.max_step))
            upper.append(np.full(n_steps - 1, self.max_step))
        if has_l:
            rows.append(sparse.csc_matrix(([1.0], ([0], [n_var - 1])), shape=(1, n_var)))
            lower.append(np.array([lb[0]]))
            upper.append(np.array([lb[1]]))
        weights = [np.tile(config.q, n_steps), np.full(n_steps, config.r)]
        if has_l:
            weights.append([config.los_weight])
        p_matrix = sparse.diags(2.0 * np.concatenate(weights), format='csc')
        solver = osqp.OSQP()
        solver.setup(P=p_matrix, q=np.zeros(n_var), A=sparse.vstack(rows, format='csc'),
                     l=np.concatenate(lower), u=np.concatenate(upper), verbose=False,
                     polishing=False, eps_abs=config.solver_eps_abs,
                     eps_rel=config.solver_eps_rel, max_iter=config.solver_max_iter)
        result = solver.solve(raise_error=False)
        x = result.x
        return x[4 * n_steps:5 * n_steps], (float(x[-1]) if has_l else 0.0)


class CvxpyQp(_Problem):
    """The same QP in cvxpy: parameters set at each step, the problem compiled once."""

    name = 'cvxpy (parameters, OSQP)'

    def __init__(self, model, config: ControllerConfig, control_period: float) -> None:
        import cvxpy as cp
        super().__init__(model, config, control_period)
        self._cp = cp
        n_steps = self.horizon
        self.a = cp.Parameter((4, 4))
        self.b = cp.Parameter(4)
        self.g = cp.Parameter(4)
        self.h = cp.Parameter(4)
        self.first = cp.Parameter(4)      # A x~_0 at l_bar = 0, plus g
        self.first_l = cp.Parameter(4)    # d x~_1 / d l_bar = h - A x_ref_l
        self.u0_bounds = cp.Parameter(2)
        self.l_bounds = cp.Parameter(2)
        self.x = cp.Variable((n_steps, 4))
        self.u = cp.Variable(n_steps)
        self.l_bar = cp.Variable() if self.has_l else None
        l_term = self.l_bar if self.has_l else 0.0
        constraints = [self.x[0] == self.first + self.b * self.u[0] + self.first_l * l_term]
        for j in range(1, n_steps):
            constraints.append(self.x[j] == self.a @ self.x[j - 1] + self.b * self.u[j]
                               + self.g + self.h * l_term)
        constraints += [self.u[0] >= self.u0_bounds[0], self.u[0] <= self.u0_bounds[1],
                        cp.abs(self.u) <= config.delta_max]
        if n_steps > 1:
            constraints.append(cp.abs(cp.diff(self.u)) <= self.max_step)
        cost = (cp.sum(cp.square(self.x) @ np.asarray(config.q, dtype=float))
                + config.r * cp.sum_squares(self.u))
        if self.has_l:
            cost += config.los_weight * cp.square(self.l_bar)
            constraints += [self.l_bar >= self.l_bounds[0], self.l_bar <= self.l_bounds[1]]
        self.problem = cp.Problem(cp.Minimize(cost), constraints)

    def solve(self, inp: ControlInput, l_prev: float) -> tuple:
        """Return (inputs, l_bar) of this step."""
        pm, u0, lb = self.model_and_bounds(inp, l_prev)
        self.a.value = pm.a_d
        self.b.value = pm.b_d
        self.g.value = pm.g
        self.h.value = pm.h
        self.first.value = pm.a_d @ pm.initial_deviation() + pm.g
        self.first_l.value = pm.h - pm.a_d @ pm.x_ref_l
        self.u0_bounds.value = np.array(u0)
        self.l_bounds.value = np.array(lb)
        config = self.config
        self.problem.solve(solver=self._cp.OSQP, warm_start=True, eps_abs=config.solver_eps_abs,
                           eps_rel=config.solver_eps_rel, max_iter=config.solver_max_iter,
                           polishing=False)
        return self.u.value, (float(self.l_bar.value) if self.has_l else 0.0)


class CondensedQp(_Problem):
    """
    The condensed QP in w = [u_0 .. u_{N-1}, (l_bar)] solved by a dense active-set solver.

    Parameters
    ----------
    model, config, control_period
        As :class:`~ship_los_mpc.core.mpc.LosMpc`.
    solver : str
        'daqp' or 'quadprog'.

    """

    def __init__(self, model, config: ControllerConfig, control_period: float,
                 solver: str = 'daqp') -> None:
        super().__init__(model, config, control_period)
        if solver not in ('daqp', 'quadprog'):
            raise ValueError(f'unknown dense solver {solver!r}')
        self.solver = solver
        self.name = f'condensed, dense active set ({solver})'
        n_steps = self.horizon
        n_w = n_steps + int(self.has_l)
        # Gamma_u block (j, k) = A^(j-k) B for k <= j: an index into [0, B, AB, A^2 B, ...].
        j, k = np.meshgrid(np.arange(n_steps), np.arange(n_steps), indexing='ij')
        self._toeplitz = np.where(k <= j, j - k + 1, 0)
        self._q_bar = np.tile(np.asarray(config.q, dtype=float), n_steps)
        weights = [config.r] * n_steps + ([config.los_weight] if self.has_l else [])
        self._r_bar = 2.0 * np.diag(weights)
        self._difference = np.zeros((max(n_steps - 1, 0), n_w))
        for row in range(n_steps - 1):
            self._difference[row, row], self._difference[row, row + 1] = -1.0, 1.0
        self._n_w = n_w
        if solver == 'daqp':
            import daqp
            self._daqp = daqp
        else:
            import quadprog
            self._quadprog = quadprog

    def condense(self, pm) -> tuple:
        """Return (Gamma (4N, n_w), s (4N,)) with x~_1..N = s + Gamma w."""
        n_steps = self.horizon
        powers = np.empty((n_steps + 1, 4, 4))
        powers[0] = np.eye(4)
        for i in range(1, n_steps + 1):
            powers[i] = pm.a_d @ powers[i - 1]
        steps = np.vstack([np.zeros(4), powers[:n_steps] @ pm.b_d])
        gamma_u = steps[self._toeplitz].transpose(0, 2, 1).reshape(4 * n_steps, n_steps)
        drift = np.cumsum(powers[:n_steps] @ pm.g, axis=0)
        s = (powers[1:] @ pm.initial_deviation() + drift).ravel()
        if not self.has_l:
            return gamma_u, s
        gamma_l = np.cumsum(powers[:n_steps] @ pm.h, axis=0) - powers[1:] @ pm.x_ref_l
        return np.hstack([gamma_u, gamma_l.reshape(-1, 1)]), s

    def solve(self, inp: ControlInput, l_prev: float) -> tuple:
        """Return (inputs, l_bar) of this step."""
        config, n_steps = self.config, self.horizon
        pm, u0, lb = self.model_and_bounds(inp, l_prev)
        gamma, s = self.condense(pm)
        weighted = gamma.T * self._q_bar
        hessian = 2.0 * weighted @ gamma + self._r_bar
        gradient = 2.0 * weighted @ s
        low = np.r_[u0[0], np.full(n_steps - 1, -config.delta_max)]
        high = np.r_[u0[1], np.full(n_steps - 1, config.delta_max)]
        if self.has_l:
            low, high = np.r_[low, lb[0]], np.r_[high, lb[1]]
        rate = np.full(n_steps - 1, self.max_step)
        if self.solver == 'daqp':
            # The first n_w bounds are simple bounds, the rest bound the rows of A.
            w, _, exitflag, _ = self._daqp.solve(
                hessian, gradient, self._difference, np.r_[high, rate], np.r_[low, -rate],
                np.zeros(self._n_w + n_steps - 1, dtype=np.int32))
            if exitflag < 1:
                raise RuntimeError(f'daqp failed with exit flag {exitflag}')
        else:
            # quadprog: min 1/2 w' G w - a' w  s.t.  C' w >= b.
            eye = np.eye(self._n_w)
            constraints = np.vstack([eye, -eye, self._difference, -self._difference]).T
            bounds = np.r_[low, -high, -rate, -rate]
            w = self._quadprog.solve_qp(hessian, -gradient, constraints, bounds)[0]
        return w[:n_steps], (float(w[n_steps]) if self.has_l else 0.0)
