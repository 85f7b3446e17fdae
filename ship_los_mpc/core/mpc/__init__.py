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
LOS-based linear time-varying MPC of Oh and Sun (2010), Section 3, solved with OSQP.

Prediction model
----------------
State x = [e, psi_bar, v, r] (m, rad, m/s, rad/s; e positive to starboard of the path,
psi_bar = psi - psi_path clockwise, v to starboard, r clockwise), input delta (rad,
positive turns the ship to port). The continuous error model (eqs. 1-2, 7) is::

    e_dot       = u sin(psi_bar) + v cos(psi_bar)
    psi_bar_dot = r
    (v_dot, r_dot) = model.nu_dot((u, v, r), delta)[1:]

with the surge speed u a measured, time-varying parameter. Its Jacobian (eq. 10 derived
anew) has d e_dot / d psi_bar = u cos(psi_bar) - v sin(psi_bar), d e_dot / d v = cos(psi_bar)
(eq. 10 prints -sin) and the sway/yaw rows taken from ``model.jacobian``, so B carries the
inverse of the mass matrix (eq. 10 prints bare Y_delta T, N_delta T).

The reference is x_r = (0, psi_r, 0, 0) held over the horizon with
psi_r = (1 + l_bar) psi_bar_LOS - crab_angle (eq. 16; l_bar = 0 unless ``variable_los``;
``non_los``: x_r = 0). The model is linearised about (x_r, delta = 0) at the measured u and
discretised with forward Euler (eq. 9) or an exact zero-order hold. With the deviation
x~ = x - x_r(l_bar)::

    x~_{j+1} = A x~_j + B u_j + g + h l_bar,     x~_0 = x_0 - x_r(l_bar)

``linearisation='paper'`` drops the drift, g = h = 0 (eqs. 8-9: x_r is treated as an
equilibrium although e_dot = u sin(psi_r) there). ``'affine'`` keeps it: the continuous
drift w = f(x_lin, 0) + A_c (x_r(l_bar) - x_lin) about x_lin = x_r(l_lin), integrated over
the step (T w for Euler, int_0^T exp(A_c s) ds w for the zero-order hold).

Variable LOS (eqs. 16-17, derived anew since eqs. 18-20 do not type-check): x_r is affine
in the extra decision variable l_bar, x_r(l_bar) = x_r(0) + c psi_bar_LOS l_bar with
c = [0, 1, 0, 0]. Written in the deviation x~ the cost of eq. 17 stays diagonal,
sum_j x~_j' Q x~_j + R u_{j-1}^2 + L l_bar^2, and l_bar enters the dynamics through x~_0
(and, in the affine reading, through the drift). A and B are evaluated at
l_lin = the l_bar applied at the previous step.

QP (sparse, OSQP): z = [x~_1 .. x~_N, u_0 .. u_{N-1}, (l_bar)]. The sparsity pattern is
fixed at setup (dense 4x4 blocks for A, structural zeros kept), so each step only updates
values by precomputed index maps and warm-starts from the previous plan shifted by one step.
Constraints (eq. 12 and the variable-LOS bounds): |u_j| <= delta_max,
|u_0 - delta_applied| <= delta_rate_max T, |u_j - u_{j-1}| <= delta_rate_max T,
l_bar_min <= l_bar <= l_bar_max, |l_bar - l_bar_prev| <= l_bar_rate_max. The first input and
l_bar each get one row holding the intersection of their bounds (:func:`bounded_step`), so
the QP stays feasible even after a live tightening of the limits.

When the solve fails (iteration limit, infeasible, non-finite data or solution) the
controller uses the previous plan shifted by one step if its next input is still
admissible from the applied rudder, else holds the applied rudder clipped to the limits.
"""

from ship_los_mpc.core.control_types import bounded_step, ControlInput, ControlResult, \
    hold_delta
from ship_los_mpc.core.mpc.los_mpc import admissible_plan, INACCURATE_TOLERANCE, LosMpc, \
    MPC_MODES, PLAN_TOLERANCE
from ship_los_mpc.core.mpc.prediction import discretise, error_dynamics, error_jacobian, \
    prediction_model, PredictionModel

__all__ = ['MPC_MODES', 'ControlInput', 'ControlResult', 'LosMpc', 'PredictionModel',
           'bounded_step', 'discretise', 'error_dynamics', 'error_jacobian', 'hold_delta',
           'prediction_model', 'admissible_plan', 'INACCURATE_TOLERANCE', 'PLAN_TOLERANCE']
