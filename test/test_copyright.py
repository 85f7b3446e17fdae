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

"""Run ament_copyright on the package (license headers, beside flake8 and pep257)."""

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent

# ament_copyright is not on PyPI (a ROS installation has it: ros-jazzy-ament-copyright).
ament_copyright = pytest.importorskip(
    'ament_copyright.main', reason='ament_copyright comes with a ROS installation only')


@pytest.mark.copyright
@pytest.mark.linter
def test_copyright(monkeypatch):
    # The source folders rather than '.': at a repository root ament_copyright also asks
    # for LICENSE and CONTRIBUTING.md files, which this repository does not carry (the
    # license is named in package.xml and in every file's header).
    monkeypatch.chdir(REPO)
    rc = ament_copyright.main(argv=['ship_los_mpc', 'launch', 'test'])
    assert rc == 0, 'Found errors'
