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
The short soak of CI: realtime at a high factor, live changes, recorder on, then checked.

The long one (two simulated hours) is ``ship-los-mpc soak`` (README, docs/reliability.md).
"""

from pathlib import Path

import pytest
from ship_los_mpc.runner.soak import check_recording, run_soak, survey_route
from test_reliability_faults import marker  # noqa: F401 - the fixture

REPO = Path(__file__).resolve().parent.parent


def test_survey_route_alternates_lines():
    north, east = survey_route(100.0, 20.0, 3)
    assert north == [0.0, 100.0, 100.0, 0.0, 0.0, 100.0]
    assert east == [0.0, 0.0, 20.0, 20.0, 40.0, 40.0]


@pytest.mark.ros
@pytest.mark.slow
def test_short_soak_keeps_every_step_and_command(marker, tmp_path):  # noqa: F811
    out = tmp_path / 'soak'
    result = run_soak(str(REPO / 'config' / 'mariner_los.yaml'), out, hours=0.025,
                      real_time_factor=10.0, change_period=0.5)
    assert result.problems == []
    assert result.exit_code == 1 and result.steps == 46  # 90 s at T = 2 s, and step 0
    assert result.parameter_changes >= 4
    assert set(result.memory_mb) >= {'vessel_simulator', 'los_guidance', 'mpc_controller',
                                     'mcap_recorder'}
    # The checker finds a step that is not in the recording (control: it can fail).
    figures, problems = check_recording(out / 'soak.mcap', result.steps + 1, 2.0)
    assert figures['odometry_steps'] == result.steps
    assert problems and 'the run had' in problems[0]
