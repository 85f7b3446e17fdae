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

"""Angle helpers shared by the core."""

import math

import numpy as np

_TWO_PI = 2.0 * math.pi


def wrap_to_pi(angle):
    """
    Wrap an angle to [-pi, pi).

    Parameters
    ----------
    angle : float or numpy.ndarray
        Angle(s), rad.

    Returns
    -------
    float or numpy.ndarray
        The same angle(s) in [-pi, pi), rad.

    """
    if type(angle) is float:
        # A plain float without numpy: Python's % rounds as np.mod does (fmod, then the
        # divisor's sign), so both paths give the same float.
        wrapped = (angle + math.pi) % _TWO_PI - math.pi
        return wrapped - _TWO_PI if wrapped >= math.pi else wrapped
    wrapped = np.mod(np.asarray(angle, dtype=float) + np.pi, 2.0 * np.pi) - np.pi
    # np.mod can round up to 2 pi itself, which would give +pi: fold it back.
    wrapped = np.where(wrapped >= np.pi, wrapped - 2.0 * np.pi, wrapped)
    return float(wrapped) if np.ndim(wrapped) == 0 else wrapped
