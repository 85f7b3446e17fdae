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
