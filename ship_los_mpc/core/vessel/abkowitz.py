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
The dimensional Abkowitz model of Oh & Sun (2010), eqs. 1 and 26-28.

Used for the 1:50 offshore supply vessel (``osv_1to50``, a *reconstruction* of the paper's
OCR-garbled Table 2, see its data file).
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np
from ship_los_mpc.core.vessel.model import DEG, number, VesselModel


def _smoothstep(x: float) -> tuple[float, float]:
    """Return the C1 smoothstep 3x^2 - 2x^3 clipped to [0, 1] and its derivative in x."""
    if x <= 0.0:
        return 0.0, 0.0
    if x >= 1.0:
        return 1.0, 0.0
    return x * x * (3.0 - 2.0 * x), 6.0 * x * (1.0 - x)


class PaperAbkowitzModel(VesselModel):
    """
    Dimensional Abkowitz model of Oh & Sun (2010), eqs. 1 and 26-28.

    ``(m - X_udot) u_dot = m v r + X(u) + tau_x`` with the surge resistance
    ``X(u) = X_u u + X_|u|u |u| u + X_uuu u^3`` (low/high-speed guarded, see
    :meth:`surge_resistance`) and the constant thrust ``tau_x = k_T n^2``;
    ``M [v_dot, r_dot] = [-m u r + Y(v, r) + Y_delta delta, N(v, r) + N_delta delta]``
    with ``M = [[m - Y_vdot, -Y_rdot], [-N_vdot, I_z - N_rdot]]``.

    Parameters
    ----------
    data : Mapping[str, Any]
        The content of a vessel data file of form ``abkowitz_paper`` (SI units; rudder
        coefficients per degree under ``Y_delta_per_deg`` / ``N_delta_per_deg``).

    """

    _HYDRO = ('X_udot', 'X_u', 'X_uu', 'X_uuu', 'Y_vdot', 'Y_rdot', 'Y_v', 'Y_r', 'Y_vv',
              'Y_vr', 'Y_rv', 'Y_rr', 'N_vdot', 'N_rdot', 'N_v', 'N_r', 'N_vv', 'N_vr',
              'N_rv', 'N_rr')

    def __init__(self, data: Mapping[str, Any]) -> None:
        where = self._read_particulars(data)
        self.mass = number(data, 'mass', where)
        self.yaw_inertia = number(data, 'yaw_inertia', where)
        c = {key: number(data, key, where) for key in self._HYDRO}
        self.coefficients = c
        # Table 2 prints the rudder derivatives per degree of rudder.
        self.Y_delta = number(data, 'Y_delta_per_deg', where) / DEG
        self.N_delta = number(data, 'N_delta_per_deg', where) / DEG
        self.thrust = (number(data, 'thrust_coefficient', where)
                       * number(data, 'propeller_speed', where) ** 2)

        self._m11 = self.mass - c['X_udot']
        m22 = self.mass - c['Y_vdot']
        m23 = -c['Y_rdot']
        m32 = -c['N_vdot']
        m33 = self.yaw_inertia - c['N_rdot']
        det = m22 * m33 - m23 * m32
        if self._m11 <= 0.0 or m22 <= 0.0 or m33 <= 0.0 or det <= 0.0:
            raise ValueError(f'{where}: the mass matrix is not positive definite')
        # Inverse of the sway-yaw mass matrix, kept as scalars for the fast path.
        self._i22, self._i23 = m33 / det, -m23 / det
        self._i32, self._i33 = -m32 / det, m22 / det

        guard = data.get('surge_guard')
        if not isinstance(guard, Mapping):
            raise ValueError(f"{where}: missing mapping 'surge_guard'")
        self._u_low = number(guard, 'low_speed', where + ' surge_guard')
        self._u_high = number(guard, 'high_speed', where + ' surge_guard')
        self._blend = number(guard, 'blend_width', where + ' surge_guard')
        if not 0.0 < self._blend < self._u_low < self._u_high:
            raise ValueError(f'{where}: surge_guard needs 0 < blend_width < low_speed < '
                             'high_speed')
        self._c_low = self._polynomial(self._u_low)[0] / self._u_low ** 2
        self._c_high = self._polynomial(self._u_high)[0] / self._u_high ** 2
        # The coefficients of the force sums as one tuple: the simulator's inner loop reads
        # them without dictionary look-ups (same products, same order: same floats).
        self._force_terms = tuple(c[k] for k in (
            'Y_v', 'Y_r', 'Y_vv', 'Y_vr', 'Y_rv', 'Y_rr', 'N_v', 'N_r', 'N_vv', 'N_vr', 'N_rv',
            'N_rr', 'X_u', 'X_uu', 'X_uuu'))
        self._check_resistance(where)

    def _polynomial(self, a: float) -> tuple[float, float]:
        """Return the fitted surge polynomial at speed a >= 0 and its derivative."""
        c = self.coefficients
        value = c['X_u'] * a + c['X_uu'] * a * a + c['X_uuu'] * a ** 3
        slope = c['X_u'] + 2.0 * c['X_uu'] * a + 3.0 * c['X_uuu'] * a * a
        return value, slope

    def surge_resistance(self, u: float) -> tuple[float, float]:
        """
        Return the guarded surge resistance X(u) and dX/du.

        Parameters
        ----------
        u : float
            Surge speed relative to the water, m/s.

        Returns
        -------
        tuple of float
            X(u) in N (opposes u) and dX/du in N s/m. Between the guard speeds this is the
            paper's polynomial; outside them quadratic drag matched to it (C1 blend).

        """
        a = abs(u)
        sign = 1.0 if u >= 0.0 else -1.0
        p, dp = self._polynomial(a)
        if a < self._u_low:
            q, dq = self._c_low * a * a, 2.0 * self._c_low * a
            w, dw = _smoothstep((a - (self._u_low - self._blend)) / self._blend)
            dw /= self._blend
        elif a > self._u_high:
            q, dq = self._c_high * a * a, 2.0 * self._c_high * a
            w, dw = _smoothstep(1.0 - (a - self._u_high) / self._blend)
            dw /= -self._blend
        else:
            return sign * p, dp
        value = q + w * (p - q)
        slope = dq + dw * (p - q) + w * (dp - dq)
        # X is odd in u, so its derivative is even: the sign cancels in the slope.
        return sign * value, slope

    def _check_resistance(self, where: str) -> None:
        """Raise ValueError unless the guarded resistance opposes motion at all speeds."""
        for a in np.linspace(1e-3, 10.0 * max(self._u_high, self.nominal_speed), 2001):
            if self.surge_resistance(float(a))[0] >= 0.0:
                raise ValueError(f'{where}: guarded surge resistance is not resistive at '
                                 f'{a:.3f} m/s; adjust surge_guard')

    def force_acceleration(self, force):
        """Return (u_dot, v_dot, r_dot) of an external (X, Y, N), see VesselModel."""
        fx, fy, fn = force
        return (fx / self._m11, self._i22 * fy + self._i23 * fn,
                self._i32 * fy + self._i33 * fn)

    def accelerations(self, u, v, r, delta):
        """Return (u_dot, v_dot, r_dot), m/s^2, m/s^2, rad/s^2 (see VesselModel)."""
        # The simulator's inner loop, written out: no dictionary look-up, no nested call.
        (y_v, y_r, y_vv, y_vr, y_rv, y_rr, n_v, n_r, n_vv, n_vr, n_rv, n_rr, x_u, x_uu,
         x_uuu) = self._force_terms
        m = self.mass
        av, ar = abs(v), abs(r)
        a = abs(u)
        if self._u_low <= a <= self._u_high:
            resistance = x_u * a + x_uu * a * a + x_uuu * a ** 3
            if u < 0.0:
                resistance = -resistance
        else:
            resistance = self.surge_resistance(u)[0]
        fx = m * v * r + resistance + self.thrust
        fy = (-m * u * r + y_v * v + y_r * r + y_vv * av * v + y_vr * av * r + y_rv * ar * v
              + y_rr * ar * r + self.Y_delta * delta)
        fn = (n_v * v + n_r * r + n_vv * av * v + n_vr * av * r + n_rv * ar * v
              + n_rr * ar * r + self.N_delta * delta)
        return (fx / self._m11, self._i22 * fy + self._i23 * fn,
                self._i32 * fy + self._i33 * fn)

    def _force_jacobian(self, u: float, v: float, r: float) -> tuple:
        """Return the rows of d(forces) / d nu as three 3-tuples."""
        (y_v, y_r, y_vv, y_vr, y_rv, y_rr, n_v, n_r, n_vv, n_vr, n_rv,
         n_rr) = self._force_terms[:12]
        m = self.mass
        av, ar = abs(v), abs(r)
        sv = math.copysign(1.0, v) if v != 0.0 else 0.0
        sr = math.copysign(1.0, r) if r != 0.0 else 0.0
        # d(|v| v)/dv = 2|v|, d(|v| r)/dv = sign(v) r, d(|r| v)/dr = sign(r) v.
        dfy_dv = y_v + 2.0 * y_vv * av + y_vr * sv * r + y_rv * ar
        dfy_dr = -m * u + y_r + y_vr * av + y_rv * sr * v + 2.0 * y_rr * ar
        dfn_dv = n_v + 2.0 * n_vv * av + n_vr * sv * r + n_rv * ar
        dfn_dr = n_r + n_vr * av + n_rv * sr * v + 2.0 * n_rr * ar
        return ((self.surge_resistance(u)[1], m * r, m * v), (-m * r, dfy_dv, dfy_dr),
                (0.0, dfn_dv, dfn_dr))

    def stiffness_bound(self, u, v, r, delta):
        """Return the row-sum norm of d nu_dot / d nu, 1/s (see VesselModel)."""
        (y_v, y_r, y_vv, y_vr, y_rv, y_rr, n_v, n_r, n_vv, n_vr, n_rv, n_rr, x_u, x_uu,
         x_uuu) = self._force_terms
        m = self.mass
        av, ar = abs(v), abs(r)
        sv = math.copysign(1.0, v) if v != 0.0 else 0.0
        sr = math.copysign(1.0, r) if r != 0.0 else 0.0
        a = abs(u)
        if self._u_low <= a <= self._u_high:
            f00 = x_u + 2.0 * x_uu * a + 3.0 * x_uuu * a * a
        else:
            f00 = self.surge_resistance(u)[1]
        # _force_jacobian written out (the simulator asks at every sub-step).
        f01, f02, f10, f20 = m * r, m * v, -m * r, 0.0
        f11 = y_v + 2.0 * y_vv * av + y_vr * sv * r + y_rv * ar
        f12 = -m * u + y_r + y_vr * av + y_rv * sr * v + 2.0 * y_rr * ar
        f21 = n_v + 2.0 * n_vv * av + n_vr * sv * r + n_rv * ar
        f22 = n_r + n_vr * av + n_rv * sr * v + 2.0 * n_rr * ar
        inv = 1.0 / self._m11
        i22, i23, i32, i33 = self._i22, self._i23, self._i32, self._i33
        return max(abs(inv * f00) + abs(inv * f01) + abs(inv * f02),
                   abs(i22 * f10 + i23 * f20) + abs(i22 * f11 + i23 * f21)
                   + abs(i22 * f12 + i23 * f22),
                   abs(i32 * f10 + i33 * f20) + abs(i32 * f11 + i33 * f21)
                   + abs(i32 * f12 + i33 * f22))

    def jacobian(self, nu, delta):
        """Return (d nu_dot / d nu (3, 3), d nu_dot / d delta (3,)) (see VesselModel)."""
        u, v, r = (float(x) for x in nu)
        forces = np.array(self._force_jacobian(u, v, r))
        inverse = np.array([[1.0 / self._m11, 0.0, 0.0],
                            [0.0, self._i22, self._i23],
                            [0.0, self._i32, self._i33]])
        j_nu = inverse @ forces
        j_delta = inverse @ np.array([0.0, self.Y_delta, self.N_delta])
        return j_nu, j_delta


__all__ = ['PaperAbkowitzModel']
