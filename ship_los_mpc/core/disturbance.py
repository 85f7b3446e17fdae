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
Disturbance estimate and steady-state target of the offset-free LOS-MPC.

Offset-free MPC (Pannocchia and Rawlings 2003; Maeder, Borrelli and Morari 2009) augments
the prediction model with a constant disturbance, estimates it from the measurements and
shifts the MPC's target to the steady state the disturbed model has on the path. Here the
disturbance is an unknown constant acceleration on sway and yaw, the rows of the error
model that carry hydrodynamics (the e and psi_bar rows are kinematics, exact with the
measured velocity over ground)::

    x = [e, psi_bar, v, r],   x_dot = f(x, delta) + G d,   G = [0 0; 0 0; 1 0; 0 1],
    d_dot = 0

A current, the mean wave drift and a wrong prediction model all look like this in steady
state (for the current: the model's hydrodynamics act on the measured velocity over
ground, the plant's on the velocity through the water).

Observer. The state is measured, so the Kalman filter of the augmented model reduces to a
filter on d driven by the one-step residual of the sway-yaw rows: with the model the MPC
predicts with, linearised about (u, 0, 0) at zero rudder (``A_nu``, ``b``),
``z_k = (nu_k - nu_{k-1}) / T - A_nu (nu_k + nu_{k-1}) / 2 - b (delta_k + delta_{k-1}) / 2``
(trapezoidal rule, nu = (v, r)), and ``d_k = d_{k-1} + K (z_k - d_{k-1})``. A random-walk d
seen through white residual noise has exactly this steady-state Kalman filter; the gain is
given as a time constant, ``K = 1 - exp(-T / tau)``.

Target. On the path (e = 0, r = 0) the disturbed linear model is at rest when
``A_nu (v_s, 0) + b delta_s = -d``, and e stays constant when
``u sin(psi_s) + v_s cos(psi_s) = 0``. The MPC then weighs x - x_r - x_s with
``x_s = (0, psi_s, v_s, 0)`` and the rudder as delta - delta_s, so that zero cost is the
disturbed steady state on the path and the closed loop keeps no offset.
"""

from __future__ import annotations

import math

import numpy as np


def sway_yaw_model(model, u: float) -> tuple[np.ndarray, np.ndarray]:
    """
    Return the sway-yaw rows of the model linearised about (u, 0, 0) at zero rudder.

    Parameters
    ----------
    model : VesselModel
        Prediction model (``jacobian``).
    u : float
        Surge speed, m/s.

    Returns
    -------
    a_nu : numpy.ndarray, shape (2, 2)
        d (v_dot, r_dot) / d (v, r), SI.
    b : numpy.ndarray, shape (2,)
        d (v_dot, r_dot) / d delta, SI per rad.

    """
    j_nu, j_delta = model.jacobian(np.array([u, 0.0, 0.0]), 0.0)
    return np.asarray(j_nu, dtype=float)[1:, 1:], np.asarray(j_delta, dtype=float)[1:]


def steady_target(a_nu: np.ndarray, b: np.ndarray, d: np.ndarray, u: float,
                  delta_max: float) -> tuple[np.ndarray, float]:
    """
    Return the steady state on the path of the disturbed model.

    Parameters
    ----------
    a_nu, b : numpy.ndarray
        Sway-yaw model of :func:`sway_yaw_model`.
    d : numpy.ndarray, shape (2,)
        Disturbance (sway m/s^2, yaw rad/s^2), body axes (y starboard, r clockwise).
    u : float
        Surge speed, m/s.
    delta_max : float
        Rudder limit, rad: the target rudder is clipped to it.

    Returns
    -------
    x_s : numpy.ndarray, shape (4,)
        (0, psi_s, v_s, 0): m, rad, m/s, rad/s.
    delta_s : float
        Rudder angle that holds it, rad (positive turns to port).

    """
    matrix = np.array([[a_nu[0, 0], b[0]], [a_nu[1, 0], b[1]]])
    try:
        v_s, delta_s = np.linalg.solve(matrix, -np.asarray(d, dtype=float))
    except np.linalg.LinAlgError:
        return np.zeros(4), 0.0
    if abs(delta_s) > delta_max:
        # Beyond the rudder's reach: hold the limit and balance sway with v alone.
        delta_s = math.copysign(delta_max, delta_s)
        v_s = -(d[0] + b[0] * delta_s) / a_nu[0, 0] if a_nu[0, 0] != 0.0 else 0.0
    psi_s = -math.atan2(v_s, u) if u > 0.0 else 0.0
    return np.array([0.0, psi_s, float(v_s), 0.0]), float(delta_s)


class DisturbanceObserver:
    """
    Estimate the constant sway-yaw disturbance of the error model (see the module).

    Parameters
    ----------
    model : VesselModel
        The prediction model of the MPC.
    control_period : float
        Sampling time T, s.
    time_constant : float
        Time constant tau of the estimate, s (> 0).

    """

    def __init__(self, model, control_period: float, time_constant: float) -> None:
        self._model = model
        self._period = float(control_period)
        self.set_time_constant(time_constant)
        self.reset()

    @property
    def estimate(self) -> np.ndarray:
        """Return d = (sway m/s^2, yaw rad/s^2), body axes (a copy)."""
        return self._d.copy()

    def set_time_constant(self, time_constant: float) -> None:
        """Change tau (s, > 0) from the next update on."""
        if not (math.isfinite(time_constant) and time_constant > 0.0):
            raise ValueError(f'time_constant must be finite and > 0 s, got {time_constant!r}')
        self._gain = 1.0 - math.exp(-self._period / time_constant)

    def reset(self) -> None:
        """Forget the estimate and the previous measurement."""
        self._d = np.zeros(2)
        self._previous: tuple | None = None

    def update(self, u: float, v: float, r: float, delta: float) -> np.ndarray:
        """
        Take the measurement of this step and return the new estimate.

        Parameters
        ----------
        u, v, r : float
            Measured surge (m/s), sway (m/s, starboard) and yaw rate (rad/s, clockwise),
            the velocities the MPC predicts from.
        delta : float
            Rudder angle applied now, rad.

        Returns
        -------
        numpy.ndarray, shape (2,)
            d, sway m/s^2 and yaw rad/s^2.

        """
        values = (u, v, r, delta)
        if not all(math.isfinite(x) for x in values):
            return self.estimate
        previous, self._previous = self._previous, values
        if previous is None:
            return self.estimate
        a_nu, b = sway_yaw_model(self._model, 0.5 * (u + previous[0]))
        now = np.array([v, r])
        before = np.array([previous[1], previous[2]])
        residual = ((now - before) / self._period - a_nu @ (0.5 * (now + before))
                    - b * (0.5 * (delta + previous[3])))
        if np.all(np.isfinite(residual)):
            self._d += self._gain * (residual - self._d)
        return self.estimate


__all__ = ['DisturbanceObserver', 'steady_target', 'sway_yaw_model']
