"""Type-check the pure core with mypy (configuration: the [mypy] section of setup.cfg)."""

from pathlib import Path
import subprocess
import sys

import pytest

REPO = Path(__file__).resolve().parent.parent


@pytest.mark.linter
def test_mypy_finds_no_type_errors_in_the_core():
    result = subprocess.run([sys.executable, '-m', 'mypy', '--config-file',
                             str(REPO / 'setup.cfg')], cwd=REPO, capture_output=True,
                            text=True)
    assert result.returncode == 0, result.stdout + result.stderr
    assert 'Success: no issues found' in result.stdout
