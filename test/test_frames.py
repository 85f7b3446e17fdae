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

"""NED/FRD <-> ENU/FLU conversions: round trips, REP 103 directions and sign conventions."""

import math

from hypothesis import given, strategies as st
import numpy as np
import pytest
from ship_los_mpc import frames
from ship_los_mpc.core.angles import wrap_to_pi

finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False)
angles = st.floats(min_value=-20.0, max_value=20.0, allow_nan=False)


def angle_difference(a: float, b: float) -> float:
    return abs(wrap_to_pi(a - b))


@given(finite, finite)
def test_position_round_trip_is_exact(north, east):
    x, y = frames.ned_to_enu_position(north, east)
    assert (x, y) == (east, north)
    assert frames.enu_to_ned_position(x, y) == (north, east)


@given(angles)
def test_heading_yaw_round_trip(psi):
    assert angle_difference(frames.yaw_to_heading(frames.heading_to_yaw(psi)), psi) < 1e-12


@given(angles)
def test_heading_quaternion_round_trip(psi):
    q = frames.heading_to_quaternion(psi)
    assert math.isclose(sum(c * c for c in q), 1.0, rel_tol=1e-12)
    assert q[3] >= 0.0
    assert angle_difference(frames.quaternion_to_heading(*q), psi) < 1e-12


@pytest.mark.parametrize('psi, yaw', [(0.0, math.pi / 2), (math.pi / 2, 0.0),
                                      (math.pi, -math.pi / 2), (-math.pi / 2, -math.pi)])
def test_cardinal_headings_follow_rep_103(psi, yaw):
    # North is +y and east is +x in map; the yaw counts counter-clockwise from east.
    assert angle_difference(frames.heading_to_yaw(psi), yaw) < 1e-15


@given(angles, st.floats(min_value=0.01, max_value=20.0))
def test_forward_motion_points_along_the_yaw(psi, speed):
    north_rate, east_rate = frames.body_to_ned_velocity(speed, 0.0, psi)
    x_rate, y_rate = frames.ned_to_enu_position(north_rate, east_rate)
    yaw = frames.heading_to_yaw(psi)
    assert x_rate == pytest.approx(speed * math.cos(yaw), abs=1e-9)
    assert y_rate == pytest.approx(speed * math.sin(yaw), abs=1e-9)


@given(finite, finite, finite)
def test_body_velocity_round_trip_and_signs(u, v, r):
    linear_x, linear_y, angular_z = frames.frd_to_flu_velocity(u, v, r)
    assert (linear_x, linear_y, angular_z) == (u, -v, -r)
    assert frames.flu_to_frd_velocity(linear_x, linear_y, angular_z) == (u, v, r)


@given(angles, st.floats(min_value=0.01, max_value=1.0))
def test_starboard_turn_is_negative_enu_yaw_rate(psi, r):
    # r > 0 turns to starboard (clockwise from above): the ENU yaw must decrease.
    dt = 0.1
    yaw_before = frames.heading_to_yaw(psi)
    yaw_after = frames.heading_to_yaw(psi + r * dt)
    _, _, angular_z = frames.frd_to_flu_velocity(0.0, 0.0, r)
    assert angular_z < 0.0
    assert wrap_to_pi(yaw_after - yaw_before) == pytest.approx(angular_z * dt, abs=1e-12)


@given(finite, finite, angles)
def test_ned_body_velocity_round_trip(vn, ve, psi):
    forward, starboard = frames.ned_to_body_velocity(vn, ve, psi)
    back = frames.body_to_ned_velocity(forward, starboard, psi)
    assert back[0] == pytest.approx(vn, abs=1e-6)
    assert back[1] == pytest.approx(ve, abs=1e-6)


def test_current_from_the_west_is_on_the_port_side_of_a_northbound_ship():
    # Water flowing east pushes a north-heading ship to starboard (+y body, FRD).
    forward, starboard = frames.ned_to_body_velocity(0.0, 1.0, 0.0)
    assert forward == pytest.approx(0.0, abs=1e-15)
    assert starboard == pytest.approx(1.0)


def test_quaternion_to_yaw_ignores_scale_and_tilt():
    yaw = 0.7
    x, y, z, w = frames.yaw_to_quaternion(yaw)
    assert frames.quaternion_to_yaw(3 * x, 3 * y, 3 * z, 3 * w) == pytest.approx(yaw)
    # Yaw then a small roll about the rotated x axis: q = q_yaw * q_roll.
    roll = 0.2
    qr = (math.sin(roll / 2), 0.0, 0.0, math.cos(roll / 2))
    qx = w * qr[0] + x * qr[3] + y * qr[2] - z * qr[1]
    qy = w * qr[1] - x * qr[2] + y * qr[3] + z * qr[0]
    qz = w * qr[2] + x * qr[1] - y * qr[0] + z * qr[3]
    qw = w * qr[3] - x * qr[0] - y * qr[1] - z * qr[2]
    assert frames.quaternion_to_yaw(qx, qy, qz, qw) == pytest.approx(yaw, abs=1e-12)


@pytest.mark.parametrize('q', [(0.0, 0.0, 0.0, 0.0), (0.0, 0.0, math.nan, 1.0),
                               (0.0, 0.0, math.inf, 1.0)])
def test_invalid_quaternion_raises(q):
    with pytest.raises(ValueError):
        frames.quaternion_to_yaw(*q)


def test_point_arrays_swap_axes_and_round_trip():
    ned = np.array([[0.0, 2.0], [50.0, -3.0], [70.0, 2.5]])
    enu = frames.ned_to_enu_points(ned)
    np.testing.assert_array_equal(enu, [[2.0, 0.0], [-3.0, 50.0], [2.5, 70.0]])
    np.testing.assert_array_equal(frames.enu_to_ned_points(enu), ned)
    assert frames.ned_to_enu_points([]).shape == (0, 2)
