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
The interface of a 3-DOF manoeuvring model and what every vessel data file has.

Conventions (see ``docs/architecture.md``): body frame x forward, y starboard; nu = (u, v, r)
in m/s, m/s, rad/s with r > 0 turning to starboard; the rudder angle delta in rad, positive
turns the ship to port.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
import math
from typing import Any, Mapping

import numpy as np

DEG = math.pi / 180.0


def number(data: Mapping[str, Any], key: str, where: str) -> float:
    """Return ``data[key]`` as a finite float or raise ValueError naming the vessel file."""
    if key not in data:
        raise ValueError(f'{where}: missing {key!r}')
    value = data[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f'{where}: {key!r} must be a number, got {value!r}')
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f'{where}: {key!r} is not finite')
    return value


class VesselModel(ABC):
    """
    Interface of a 3-DOF manoeuvring model (surge, sway, yaw).

    Attributes
    ----------
    name : str
        Identifier (the data file name without ``.yaml``).
    length : float
        Ship length L, m.
    nominal_speed : float
        Nominal (service) surge speed, m/s.
    rudder_max_angle, rudder_max_rate : float
        Published rudder limits of the vessel, rad and rad/s (informative: the simulator
        applies the limits of its ``SimulatorConfig``).
    description : str
        One line for users.
    reconstruction : bool
        True where the coefficients are a reconstruction, not a verified published table.

    """

    name: str
    length: float
    nominal_speed: float
    rudder_max_angle: float
    rudder_max_rate: float
    description: str
    reconstruction: bool

    def _read_particulars(self, data: Mapping[str, Any]) -> str:
        """Set the attributes every vessel file has; return the name used in errors."""
        where = f'vessel {data.get("name", "?")!r}'
        self.name = str(data.get('name', 'unnamed'))
        self.description = str(data.get('description', ''))
        self.reconstruction = bool(data.get('reconstruction', False))
        self.length = number(data, 'length', where)
        self.nominal_speed = number(data, 'nominal_speed', where)
        self.rudder_max_angle = number(data, 'rudder_max_angle_deg', where) * DEG
        self.rudder_max_rate = number(data, 'rudder_max_rate_deg', where) * DEG
        return where

    @abstractmethod
    def accelerations(self, u: float, v: float, r: float,
                      delta: float) -> tuple[float, float, float]:
        """
        Return the body accelerations d nu / dt as three floats (the simulator's fast path).

        Parameters
        ----------
        u, v : float
            Surge and sway speed relative to the water, m/s, body frame (x forward,
            y starboard).
        r : float
            Yaw rate, rad/s, clockwise seen from above.
        delta : float
            Rudder angle, rad; positive turns the ship to port.

        Returns
        -------
        tuple of float
            (u_dot, v_dot, r_dot): m/s^2, m/s^2, rad/s^2, added mass included.

        """

    @abstractmethod
    def force_acceleration(self, force) -> tuple[float, float, float]:
        """
        Return the accelerations an external force and moment give the hull.

        Parameters
        ----------
        force : tuple of float
            (X in N, Y in N, N in N m), body axes (x forward, y starboard, z down).

        Returns
        -------
        tuple of float
            (u_dot, v_dot, r_dot), m/s^2, m/s^2, rad/s^2: the inverse of the mass matrix
            (added mass included) times the force.

        """

    def nu_dot(self, nu, delta: float) -> np.ndarray:
        """
        Return the body accelerations d nu / dt (:meth:`accelerations` as an array).

        Parameters
        ----------
        nu : array_like, shape (3,)
            (u, v, r) relative to the water: m/s, m/s, rad/s, body frame (x forward,
            y starboard, r clockwise seen from above).
        delta : float
            Rudder angle, rad; positive turns the ship to port.

        Returns
        -------
        numpy.ndarray, shape (3,)
            (u_dot, v_dot, r_dot): m/s^2, m/s^2, rad/s^2, added mass included.

        """
        u, v, r = (float(x) for x in nu)
        return np.array(self.accelerations(u, v, r, float(delta)))

    @abstractmethod
    def jacobian(self, nu, delta: float) -> tuple[np.ndarray, np.ndarray]:
        """
        Return the analytic Jacobian of :meth:`nu_dot`.

        Parameters
        ----------
        nu : array_like, shape (3,)
            (u, v, r) relative to the water, m/s, m/s, rad/s (body frame).
        delta : float
            Rudder angle, rad.

        Returns
        -------
        J_nu : numpy.ndarray, shape (3, 3)
            d nu_dot / d nu, SI (rows u_dot, v_dot, r_dot; columns u, v, r).
        J_delta : numpy.ndarray, shape (3,)
            d nu_dot / d delta, (m/s^2, m/s^2, rad/s^2) per rad.

        """

    def stiffness_bound(self, u: float, v: float, r: float, delta: float) -> float:
        """
        Return the row-sum norm of d nu_dot / d nu: a bound on its spectral radius, 1/s.

        The simulator shortens an RK4 sub-step only where this bound says it might be
        unstable. This default reads :meth:`jacobian`; a model may give a scalar fast path
        with the same value.

        Parameters
        ----------
        u, v : float
            Surge and sway speed relative to the water, m/s (body frame).
        r : float
            Yaw rate, rad/s.
        delta : float
            Rudder angle, rad.

        """
        j_nu, _ = self.jacobian(np.array([u, v, r], dtype=float), delta)
        return float(np.max(np.sum(np.abs(j_nu), axis=1)))

    def __repr__(self) -> str:
        return (f'{type(self).__name__}(name={self.name!r}, length={self.length}, '
                f'nominal_speed={self.nominal_speed})')


__all__ = ['DEG', 'VesselModel', 'number']
