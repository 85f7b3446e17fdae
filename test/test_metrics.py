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

"""The run metrics the paper's verdicts rest on, against hand-computed logs."""

import math

import numpy as np
import pytest
from ship_los_mpc.core.metrics import compute_metrics, overshoot, SATURATION_TOLERANCE, \
    segment_periods, settling_time


def test_segment_periods_are_the_runs_of_one_segment_index():
    assert segment_periods(np.array([], dtype=int)) == []
    assert segment_periods(np.array([0, 0, 0])) == [(0, 3)]
    assert segment_periods(np.array([0, 0, 1, 1, 1, 2])) == [(0, 2), (2, 5), (5, 6)]
    # A segment sailed again later is a period of its own.
    assert segment_periods(np.array([1, 0, 0, 1])) == [(0, 1), (1, 3), (3, 4)]


def test_overshoot_is_the_largest_excursion_to_the_far_side():
    # Starting 2 m to starboard, crossing to 0.3 m to port, back to 0.1 m port.
    assert overshoot(np.array([2.0, 1.0, 0.0, -0.3, -0.1, 0.05])) == pytest.approx(0.3)
    # Starting to port: the far side is starboard.
    assert overshoot(np.array([-1.5, -0.2, 0.4, 0.1])) == pytest.approx(0.4)
    # An approach that never crosses has none.
    assert overshoot(np.array([2.0, 1.0, 0.5, 0.01])) == 0.0
    # Starting on the path, every excursion counts, either side.
    assert overshoot(np.array([0.0, 0.2, -0.5, 0.1])) == pytest.approx(0.5)
    assert overshoot(np.array([])) == 0.0


def test_settling_time_is_when_the_error_stays_in_its_band():
    t = np.arange(8) * 0.5
    e = np.array([2.0, 1.0, 0.5, 0.2, 0.09, 0.12, 0.05, 0.01])
    # Band 5 % of 2 m = 0.1 m; the last sample outside is index 5 (0.12), so the error
    # stays inside from index 6, t = 3.0 s.
    assert settling_time(t, e) == pytest.approx(3.0)
    assert settling_time(t, e, band=0.15) == pytest.approx(2.0)
    # Still outside at the last sample: not settled.
    assert settling_time(t, np.array([2.0, 1.0, 0.5, 0.2, 0.2, 0.2, 0.2, 0.5])) is None
    # Starting on the path: the band is SETTLING_BAND (0.1 m).
    assert settling_time(t, np.array([0.0, 0.05, 0.2, 0.0, 0.0, 0.0, 0.0, 0.0])) == \
        pytest.approx(1.5)
    assert settling_time(t, np.zeros(8)) == 0.0


def test_compute_metrics_of_a_hand_made_run():
    period = 0.5
    t = np.arange(10) * period
    e = np.array([2.0, 1.0, -0.2, 0.05, 0.0, 0.3, -0.1, 0.0, 0.02, 0.0])
    segment = np.array([0, 0, 0, 0, 0, 1, 1, 1, 2, 2])
    limit = 0.5
    delta = np.array([0.5, 0.5 - SATURATION_TOLERANCE / 2, 0.2, -0.1, 0.0, 0.0, -0.5, 0.1,
                      0.0, 0.0])
    finished = np.zeros(10, dtype=bool)
    finished[-1] = True
    solve = np.array([1e-4, 2e-4, 3e-4, 4e-4, np.nan, 5e-4, 6e-4, 7e-4, 8e-4, np.nan])
    metrics = compute_metrics({'t': t, 'e': e, 'delta': delta, 'segment': segment,
                               'finished': finished, 'solve_time': solve}, limit, period)
    assert metrics['samples'] == 10
    assert metrics['duration_s'] == pytest.approx(4.5)
    assert metrics['arrival_time_s'] == pytest.approx(4.5)
    assert metrics['cross_track_rms_m'] == pytest.approx(math.sqrt(np.sum(e ** 2) / 10))
    assert metrics['cross_track_max_m'] == pytest.approx(2.0)
    # Segment 0 starts at +2 m and reaches -0.2 m; segment 1 starts at +0.3 m and reaches
    # -0.1 m; segment 2 starts at +0.02 m and never crosses.
    assert metrics['overshoot_initial_m'] == pytest.approx(0.2)
    assert metrics['overshoot_after_switch_m'] == pytest.approx([0.1, 0.0])
    assert metrics['overshoot_max_m'] == pytest.approx(0.2)
    # On segment 0 (t 0 .. 2 s) |e| <= 0.1 m from index 3 on: settled at 1.5 s.
    assert metrics['settling_time_s'] == pytest.approx(1.5)
    # Three samples within the tolerance of the limit, 0.5 s each.
    assert metrics['rudder_saturated_s'] == pytest.approx(1.5)
    assert metrics['rudder_total_variation_rad'] == pytest.approx(
        np.sum(np.abs(np.diff(delta))))
    assert metrics['rudder_max_rad'] == pytest.approx(0.5)
    # Finite solve times 0.1 .. 0.8 ms: median 0.45 ms, 99th percentile by linear
    # interpolation 0.7 + 0.93 * 0.1 ms.
    assert metrics['solve_time_p50_ms'] == pytest.approx(0.45)
    assert metrics['solve_time_p99_ms'] == pytest.approx(0.793)


def test_compute_metrics_of_an_unfinished_run_without_solver():
    t = np.arange(4) * 1.0
    metrics = compute_metrics({'t': t, 'e': np.array([1.0, 0.5, 0.2, 0.1]),
                               'delta': np.zeros(4), 'segment': np.zeros(4, dtype=int)},
                              0.5, 1.0)
    assert metrics['arrival_time_s'] is None
    assert metrics['solve_time_p50_ms'] is None and metrics['solve_time_p99_ms'] is None
    assert metrics['settling_time_s'] is None
    assert metrics['rudder_saturated_s'] == 0.0
    assert metrics['overshoot_after_switch_m'] == []
