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

"""Tests of the LOS guidance core: route validation, geometry, switching and the LOS law."""

import math

from hypothesis import given, settings, strategies as st
import numpy as np
import pytest

from ship_los_mpc.core.angles import wrap_to_pi
from ship_los_mpc.core.guidance import GuidanceOutput, LosGuidance, Route, RouteError

PAPER_WAYPOINTS = [(0.0, 0.0), (50.0, 0.0), (70.0, 2.0), (130.0, 2.0)]
PAPER_RADIUS = 3.2
PAPER_LOOKAHEAD = 4.8


def paper_guidance(law='paper'):
    """Return guidance on the paper's route (Section 4)."""
    return LosGuidance(Route(PAPER_WAYPOINTS, PAPER_RADIUS), PAPER_LOOKAHEAD, law=law)


def signed_distance(start, end, point):
    """Return the signed distance of a point to a line, positive to starboard (NED)."""
    d_north, d_east = end[0] - start[0], end[1] - start[1]
    p_north, p_east = point[0] - start[0], point[1] - start[1]
    return (d_north * p_east - d_east * p_north) / math.hypot(d_north, d_east)


# Route validation


def test_route_properties_of_paper_route():
    route = Route.from_arrays([0.0, 50.0, 70.0, 130.0], [0.0, 0.0, 2.0, 2.0], 3.2)
    assert route.segment_count == 3
    np.testing.assert_array_equal(route.waypoints, np.array(PAPER_WAYPOINTS))
    assert route.acceptance_radius == 3.2
    assert route.segment_angle(0) == pytest.approx(0.0)
    assert route.segment_angle(1) == pytest.approx(math.atan2(2.0, 20.0))
    assert route.segment_length(1) == pytest.approx(math.hypot(20.0, 2.0))
    assert route.segment_length(2) == pytest.approx(60.0)
    with pytest.raises(IndexError, match='out of range'):
        route.segment_angle(3)
    with pytest.raises(IndexError):
        route.segment_length(-1)


def test_route_waypoints_are_read_only_copy():
    source = np.array(PAPER_WAYPOINTS)
    route = Route(source, PAPER_RADIUS)
    source[1, 0] = 999.0
    assert route.waypoints[1, 0] == 50.0
    with pytest.raises(ValueError):
        route.waypoints[0, 0] = 1.0


@pytest.mark.parametrize('angle_deg, end', [
    (0.0, (10.0, 0.0)), (90.0, (0.0, 10.0)), (180.0, (-10.0, 0.0)), (-90.0, (0.0, -10.0)),
    (45.0, (10.0, 10.0)), (-135.0, (-10.0, -10.0)),
])
def test_segment_angle_is_ned_clockwise_from_north(angle_deg, end):
    route = Route([(0.0, 0.0), end], 1.0)
    assert math.cos(route.segment_angle(0)) == pytest.approx(math.cos(math.radians(angle_deg)))
    assert math.sin(route.segment_angle(0)) == pytest.approx(math.sin(math.radians(angle_deg)))


@pytest.mark.parametrize('waypoints, radius, pattern', [
    ([(0.0, 0.0)], 1.0, 'at least two waypoints'),
    (np.zeros((0, 2)), 1.0, 'at least two waypoints'),
    ([0.0, 1.0, 2.0], 1.0, r'shape \(n, 2\)'),
    ([(0.0, 0.0, 0.0), (1.0, 1.0, 1.0)], 1.0, r'shape \(n, 2\)'),
    (np.zeros((2, 2, 2)), 1.0, r'shape \(n, 2\)'),
    ([(0.0, 0.0), ('a', 1.0)], 1.0, 'must be numbers'),
    ([(0.0, 0.0), (10.0, math.nan)], 1.0, 'waypoint 1 is not finite'),
    ([(0.0, 0.0), (10.0, 0.0), (math.inf, 0.0)], 1.0, 'waypoint 2 is not finite'),
    ([(0.0, 0.0), (10.0, 0.0), (10.0, 0.0), (20.0, 0.0)], 1.0,
     'waypoints 1 and 2 coincide.*segment 1 has zero length'),
    (PAPER_WAYPOINTS, 0.0, r'acceptance radius must be finite and > 0'),
    (PAPER_WAYPOINTS, -1.0, r'acceptance radius must be finite and > 0'),
    (PAPER_WAYPOINTS, math.nan, r'acceptance radius must be finite and > 0'),
    (PAPER_WAYPOINTS, math.inf, r'acceptance radius must be finite and > 0'),
    (PAPER_WAYPOINTS, 'big', 'acceptance radius must be a number'),
    (PAPER_WAYPOINTS, 25.0, r'not smaller than segment 1 \(waypoint 1 to 2\).*20.0998 m'),
    ([(0.0, 0.0), (5.0, 0.0)], 5.0, r'not smaller than segment 0.* 5 m long'),
])
def test_bad_routes_are_rejected_with_the_reason(waypoints, radius, pattern):
    with pytest.raises(RouteError, match=pattern):
        Route(waypoints, radius)


def test_route_error_is_a_value_error():
    assert issubclass(RouteError, ValueError)


@pytest.mark.parametrize('north, east, pattern', [
    ([0.0, 1.0, 2.0], [0.0, 1.0], 'north has 3 values but east has 2'),
    ([[0.0, 1.0]], [[0.0, 1.0]], 'one-dimensional'),
    ([0.0, 'x'], [0.0, 1.0], 'must be numbers'),
])
def test_from_arrays_rejects_mismatched_arrays(north, east, pattern):
    with pytest.raises(RouteError, match=pattern):
        Route.from_arrays(north, east, 0.5)


# Geometry of one update


def test_paper_initial_condition():
    out = paper_guidance().update(0.0, 2.0, 0.0)
    assert isinstance(out, GuidanceOutput)
    assert out.segment == 0
    assert out.e == pytest.approx(2.0)
    assert out.psi_los_bar == pytest.approx(-2.0 / math.sqrt(4.0 + 4.8 ** 2))
    assert out.psi_los_bar == pytest.approx(-0.3846, abs=1e-4)
    assert out.psi_bar_ref == out.psi_los_bar
    assert out.psi_ref == pytest.approx(out.psi_los_bar)
    assert out.crab_angle == 0.0
    assert out.along_track == pytest.approx(0.0)
    assert out.distance_to_waypoint == pytest.approx(math.hypot(50.0, 2.0))
    assert out.los_point == pytest.approx((4.8, 0.0))
    assert not out.finished and not out.switched


@pytest.mark.parametrize('end, starboard_point, distance', [
    ((10.0, 0.0), (3.0, 1.5), 1.5),                 # north-going: starboard is east
    ((0.0, 10.0), (-1.5, 3.0), 1.5),                # east-going: starboard is south
    ((-10.0, 0.0), (-3.0, -1.5), 1.5),              # south-going: starboard is west
    ((0.0, -10.0), (1.5, -3.0), 1.5),               # west-going: starboard is north
    ((10.0, 10.0), (2.0, 4.0), math.sqrt(2.0)),     # north-east going: starboard is SE
    ((-10.0, -10.0), (-2.0, -4.0), math.sqrt(2.0)),  # south-west going: starboard is NW
])
def test_cross_track_error_is_positive_to_starboard(end, starboard_point, distance):
    route = Route([(0.0, 0.0), end], 1.0)
    psi_path = route.segment_angle(0)
    tangent = np.array((math.cos(psi_path), math.sin(psi_path)))
    point = np.array(starboard_point)
    mirrored = 2.0 * np.dot(point, tangent) * tangent - point   # reflection in the path
    right = LosGuidance(route, 2.0).update(*point, psi_path)
    left = LosGuidance(route, 2.0).update(*mirrored, psi_path)
    assert right.e == pytest.approx(distance)
    assert left.e == pytest.approx(-distance)
    # Steering towards the path: a ship to starboard is told to turn to port.
    assert right.psi_los_bar < 0.0 < left.psi_los_bar
    assert wrap_to_pi(right.psi_ref - psi_path) < 0.0 < wrap_to_pi(left.psi_ref - psi_path)
    assert right.psi_path == pytest.approx(psi_path)


def test_cross_track_error_sign_matches_kinematics_of_eq_2():
    route = Route([(0.0, 0.0), (30.0, 40.0)], 1.0)
    guidance = LosGuidance(route, 5.0)
    north, east, psi, u, v, dt = 3.0, 8.0, 0.3, 1.2, 0.4, 1e-3
    before = guidance.update(north, east, psi, u, v)
    d_north = u * math.cos(psi) - v * math.sin(psi)
    d_east = u * math.sin(psi) + v * math.cos(psi)
    after = guidance.update(north + d_north * dt, east + d_east * dt, psi, u, v)
    e_dot = (after.e - before.e) / dt
    expected = u * math.sin(before.psi_bar) + v * math.cos(before.psi_bar)
    assert e_dot == pytest.approx(expected, rel=1e-6)


def test_relative_heading_and_absolute_reference():
    route = Route([(0.0, 0.0), (0.0, 100.0)], 1.0)   # east-going, psi_path = pi / 2
    out = LosGuidance(route, 4.0).update(3.0, 10.0, math.pi / 2 + 0.2)
    assert out.e == pytest.approx(-3.0)
    assert out.psi_bar == pytest.approx(0.2)
    assert out.psi_los_bar == pytest.approx(3.0 / 5.0)
    assert out.psi_ref == pytest.approx(math.pi / 2 + 0.6)
    assert out.los_point == pytest.approx((0.0, 14.0))
    assert out.along_track == pytest.approx(10.0)
    assert out.distance_to_waypoint == pytest.approx(math.hypot(3.0, 90.0))


@pytest.mark.parametrize('e', [-1e6, -50.0, -1.0, 0.0, 1e-9, 4.8, 1e6])
def test_los_angle_is_bounded_and_odd(e):
    route = Route([(0.0, 0.0), (1e7, 0.0)], 1.0)
    out = LosGuidance(route, 4.8).update(10.0, e, 0.0)
    assert abs(out.psi_los_bar) < 1.0
    assert out.psi_los_bar == pytest.approx(-e / math.sqrt(e * e + 4.8 ** 2))
    mirrored = LosGuidance(route, 4.8).update(10.0, -e, 0.0)
    assert mirrored.psi_los_bar == pytest.approx(-out.psi_los_bar)


def test_crab_law_subtracts_sideslip():
    u, v = 0.4, 0.05
    paper = paper_guidance('paper').update(10.0, 2.0, 0.1, u, v)
    crab = paper_guidance('crab').update(10.0, 2.0, 0.1, u, v)
    assert paper.crab_angle == 0.0
    assert crab.crab_angle == pytest.approx(math.atan2(v, u))
    assert crab.psi_los_bar == pytest.approx(paper.psi_los_bar)
    # Eq. 5: psi_bar + atan(v / u) = psi_bar_LOS when psi_bar = psi_bar_ref.
    assert crab.psi_bar_ref + math.atan(v / u) == pytest.approx(crab.psi_los_bar)
    assert crab.psi_ref == pytest.approx(crab.psi_path + crab.psi_bar_ref)
    still = paper_guidance('crab').update(10.0, 2.0, 0.1)
    assert still.crab_angle == 0.0


@pytest.mark.parametrize('psi_path_end', [(10.0, 0.0), (-10.0, 0.0)])
def test_heading_wraps_at_180_degrees(psi_path_end):
    route = Route([(0.0, 0.0), psi_path_end], 1.0)
    guidance = LosGuidance(route, 4.0)
    psi_path = route.segment_angle(0)
    opposite = psi_path + math.pi
    at_plus = guidance.update(1.0 * np.sign(psi_path_end[0]), 0.0, opposite).psi_bar
    at_minus = guidance.update(1.0 * np.sign(psi_path_end[0]), 0.0, opposite - 2 * math.pi)
    assert abs(at_plus) == pytest.approx(math.pi)
    assert at_plus == at_minus.psi_bar
    near_plus = guidance.update(0.5, 0.0, math.pi - 1e-6).psi_bar
    near_minus = guidance.update(0.5, 0.0, -math.pi + 1e-6).psi_bar
    assert abs(abs(near_plus) - abs(near_minus)) < 1e-5
    assert -math.pi <= near_plus < math.pi and -math.pi <= near_minus < math.pi


def test_heading_of_pi_on_north_going_path():
    guidance = LosGuidance(Route([(0.0, 0.0), (10.0, 0.0)], 1.0), 4.0)
    assert guidance.update(1.0, 0.0, math.pi).psi_bar == pytest.approx(-math.pi)
    assert guidance.update(1.0, 0.0, -math.pi).psi_bar == pytest.approx(-math.pi)
    # A heading of many turns is the same heading.
    assert guidance.update(1.0, 0.0, 0.3 + 6 * math.pi).psi_bar == pytest.approx(0.3)


def test_reference_heading_wraps_for_south_going_path():
    route = Route([(0.0, 0.0), (-100.0, 0.0)], 1.0)   # psi_path = pi
    guidance = LosGuidance(route, 4.0)
    west = guidance.update(-10.0, -3.0, math.pi)     # west of a south-going path: starboard
    east = guidance.update(-10.0, 3.0, math.pi)
    assert west.e == pytest.approx(3.0) and east.e == pytest.approx(-3.0)
    assert -math.pi <= west.psi_ref < math.pi and -math.pi <= east.psi_ref < math.pi
    # Starboard ship turns to port: heading a bit east of south (less than pi).
    assert west.psi_ref == pytest.approx(math.pi - 0.6)
    assert east.psi_ref == pytest.approx(-math.pi + 0.6)


@pytest.mark.parametrize('bad', ['north', 'east', 'psi', 'u', 'v'])
@pytest.mark.parametrize('value', [math.nan, math.inf, -math.inf, None])
def test_non_finite_inputs_raise_and_keep_state(bad, value):
    guidance = paper_guidance()
    args = {'north': 49.0, 'east': 0.0, 'psi': 0.0, 'u': 0.4, 'v': 0.0}
    args[bad] = value
    with pytest.raises(ValueError, match=bad):
        guidance.update(**args)
    assert guidance.segment == 0


# Switching


def test_switch_by_circle_of_acceptance():
    guidance = paper_guidance()
    before = guidance.update(50.0 - 3.3, 0.0, 0.0)
    assert before.segment == 0 and not before.switched
    inside = guidance.update(50.0 - 3.1, 0.0, 0.0)
    assert inside.segment == 1 and inside.switched
    assert inside.psi_path == pytest.approx(math.atan2(2.0, 20.0))
    again = guidance.update(50.0 - 3.0, 0.0, 0.0)
    assert again.segment == 1 and not again.switched


def test_switch_when_passing_segment_end_outside_circle():
    guidance = paper_guidance()
    # 10 m to port of waypoint 1, short of it: no switch.
    assert guidance.update(49.9, -10.0, 0.0).segment == 0
    passed = guidance.update(50.1, -10.0, 0.0)
    assert passed.switched and passed.segment == 1
    # The ship never turns back to waypoint 1: segment 1's geometry is used.
    assert passed.psi_path == pytest.approx(math.atan2(2.0, 20.0))


def test_segment_index_never_goes_back():
    guidance = paper_guidance()
    guidance.update(60.0, 1.0, 0.0)
    assert guidance.segment == 1
    out = guidance.update(0.0, 0.0, 0.0)
    assert out.segment == 1 and not out.switched


def test_several_switches_in_one_update():
    guidance = paper_guidance()
    out = guidance.update(100.0, 2.0, 0.0)
    assert out.segment == 2 and out.switched and not out.finished
    assert out.e == pytest.approx(0.0)
    assert out.along_track == pytest.approx(30.0)


def test_last_waypoint_finishes_and_latches():
    guidance = paper_guidance()
    near_end = guidance.update(126.0, 2.0, 0.0)
    assert near_end.segment == 2 and not near_end.finished
    done = guidance.update(127.5, 2.0, 0.0)
    assert done.finished and done.segment == 2 and not done.switched
    back = guidance.update(80.0, 5.0, 0.0)
    assert back.finished and back.segment == 2
    # Geometry of the last segment is still computed.
    assert back.e == pytest.approx(3.0)
    assert back.psi_path == pytest.approx(0.0)
    assert guidance.finished


def test_finishing_past_the_end_and_in_the_same_update_as_switches():
    guidance = paper_guidance()
    out = guidance.update(200.0, -40.0, 0.0)
    assert out.finished and out.switched and out.segment == 2
    assert out.along_track == pytest.approx(200.0 - 70.0)


def test_reset_restarts_and_accepts_new_route():
    guidance = paper_guidance()
    guidance.update(200.0, 0.0, 0.0)
    assert guidance.finished
    guidance.reset()
    assert guidance.segment == 0 and not guidance.finished
    out = guidance.update(0.0, 2.0, 0.0)
    assert out.segment == 0 and not out.finished and out.e == pytest.approx(2.0)
    new_route = Route([(0.0, 0.0), (0.0, 100.0)], 2.0)
    guidance.reset(new_route)
    assert guidance.route is new_route
    assert guidance.update(0.0, 2.0, 0.0).psi_path == pytest.approx(math.pi / 2)
    with pytest.raises(TypeError):
        guidance.reset(PAPER_WAYPOINTS)


def test_live_lookahead_and_law_changes():
    guidance = paper_guidance()
    assert guidance.update(10.0, 2.0, 0.0).psi_los_bar == pytest.approx(-2.0 / 5.2)
    guidance.set_lookahead(2.0)
    assert guidance.lookahead == 2.0
    out = guidance.update(10.0, 2.0, 0.0)
    assert out.psi_los_bar == pytest.approx(-2.0 / math.sqrt(8.0))
    assert out.los_point == pytest.approx((12.0, 0.0))
    guidance.set_law('crab')
    assert guidance.update(10.0, 2.0, 0.0, 1.0, 1.0).crab_angle == pytest.approx(math.pi / 4)
    for bad in (0.0, -1.0, math.nan, math.inf, 'x', None):
        with pytest.raises(ValueError, match='lookahead'):
            guidance.set_lookahead(bad)
    assert guidance.lookahead == 2.0
    with pytest.raises(ValueError, match='LOS law'):
        guidance.set_law('pure_pursuit')
    assert guidance.law == 'crab'


def test_constructor_validates_arguments():
    route = Route(PAPER_WAYPOINTS, PAPER_RADIUS)
    with pytest.raises(ValueError, match='lookahead'):
        LosGuidance(route, 0.0)
    with pytest.raises(ValueError, match='LOS law'):
        LosGuidance(route, 4.8, law='Paper')
    with pytest.raises(TypeError, match='Route'):
        LosGuidance(PAPER_WAYPOINTS, 4.8)


def test_kinematic_ship_on_los_heading_follows_the_paper_route():
    """A ship that holds psi_ref exactly converges to the path and visits every segment."""
    guidance = paper_guidance()
    north, east, speed, dt = 0.0, 2.0, 0.4, 0.5
    visited, errors = [], []
    for _ in range(2000):
        out = guidance.update(north, east, 0.0)
        if out.finished:
            break
        if not visited or visited[-1] != out.segment:
            visited.append(out.segment)
        errors.append((out.segment, out.along_track, abs(out.e)))
        north += speed * dt * math.cos(out.psi_ref)
        east += speed * dt * math.sin(out.psi_ref)
    assert out.finished
    assert visited == [0, 1, 2]
    assert math.hypot(north - 130.0, east - 2.0) <= PAPER_RADIUS + speed * dt
    # |e| decays monotonically on the first leg and is small late on each leg.
    first_leg = [err for seg, _, err in errors if seg == 0]
    assert all(b <= a + 1e-12 for a, b in zip(first_leg, first_leg[1:]))
    assert first_leg[-1] < 0.05
    assert max(err for seg, along, err in errors if seg == 2 and along > 30.0) < 0.05


# Properties over random routes


@st.composite
def routes(draw):
    """Draw a valid route and return it with its waypoints."""
    count = draw(st.integers(min_value=2, max_value=6))
    start = draw(st.tuples(st.floats(-1e4, 1e4), st.floats(-1e4, 1e4)))
    lengths = draw(st.lists(st.floats(1.0, 500.0), min_size=count - 1, max_size=count - 1))
    angles = draw(st.lists(st.floats(-math.pi, math.pi), min_size=count - 1,
                           max_size=count - 1))
    points = [start]
    for length, angle in zip(lengths, angles):
        points.append((points[-1][0] + length * math.cos(angle),
                       points[-1][1] + length * math.sin(angle)))
    actual = np.hypot(*np.diff(np.array(points), axis=0).T)
    radius = draw(st.floats(0.01, 0.9)) * float(actual.min())
    return Route(points, radius), points


positions = st.tuples(st.floats(-2e4, 2e4), st.floats(-2e4, 2e4))
headings = st.floats(-20.0, 20.0)
speeds = st.floats(-5.0, 5.0)


@settings(max_examples=150, deadline=None)
@given(routes(), st.lists(st.tuples(positions, headings, speeds, speeds), min_size=1,
                          max_size=6),
       st.floats(0.1, 100.0), st.sampled_from(['paper', 'crab']))
def test_outputs_are_consistent_on_random_routes(route_points, states, lookahead, law):
    route, points = route_points
    guidance = LosGuidance(route, lookahead, law=law)
    previous_segment = 0
    finished = False
    for (north, east), psi, u, v in states:
        out = guidance.update(north, east, psi, u, v)
        k = out.segment
        assert 0 <= k < route.segment_count and k >= previous_segment
        assert out.switched == (k > previous_segment)
        previous_segment = k
        values = (out.e, out.psi_path, out.psi_bar, out.psi_los_bar, out.crab_angle,
                  out.psi_bar_ref, out.psi_ref, out.along_track, out.distance_to_waypoint,
                  *out.los_point)
        assert all(math.isfinite(x) for x in values)
        assert abs(out.psi_los_bar) < 1.0
        scale = 1.0 + math.hypot(north - points[k][0], east - points[k][1])
        assert out.e == pytest.approx(signed_distance(points[k], points[k + 1], (north, east)),
                                      abs=1e-9 * scale)
        d_north, d_east = points[k + 1][0] - points[k][0], points[k + 1][1] - points[k][1]
        length = math.hypot(d_north, d_east)
        along = ((north - points[k][0]) * d_north + (east - points[k][1]) * d_east) / length
        assert out.along_track == pytest.approx(along, abs=1e-9 * scale)
        distance = math.hypot(north - points[k + 1][0], east - points[k + 1][1])
        assert out.distance_to_waypoint == pytest.approx(distance, abs=1e-9 * scale)
        # The LOS point lies on the segment line, Delta ahead of the projection.
        assert signed_distance(points[k], points[k + 1], out.los_point) == pytest.approx(
            0.0, abs=1e-9 * scale)
        assert out.psi_los_bar == pytest.approx(-out.e / math.hypot(out.e, lookahead))
        assert -math.pi <= out.psi_bar < math.pi and -math.pi <= out.psi_ref < math.pi
        assert math.cos(out.psi_bar - (psi - out.psi_path)) == pytest.approx(1.0)
        assert math.cos(out.psi_ref - out.psi_path - out.psi_bar_ref) == pytest.approx(1.0)
        expected_crab = math.atan2(v, u) if law == 'crab' else 0.0
        assert out.crab_angle == pytest.approx(expected_crab)
        assert math.cos(out.psi_bar_ref - (out.psi_los_bar - expected_crab)) == \
            pytest.approx(1.0)
        # An unfinished active segment has not been reached yet.
        if not out.finished:
            assert distance > route.acceptance_radius and along < length
        assert out.finished or not finished
        finished = out.finished
        if finished:
            assert k == route.segment_count - 1
