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

"""LOS guidance and LTV model predictive control for ship path following (ROS 2 Jazzy)."""

from typing import Any


def _version() -> str:
    """Return the version of package.xml, as installed (or read from the source tree)."""
    from importlib.metadata import PackageNotFoundError, version
    try:
        return version('ship_los_mpc')
    except PackageNotFoundError:  # a source tree on sys.path, not installed
        from pathlib import Path
        from xml.etree import ElementTree
        source = Path(__file__).resolve().parent.parent / 'package.xml'
        return ElementTree.parse(source).findtext('version') or 'unknown'


def __getattr__(name: str) -> Any:
    # __version__ is looked up when asked for: reading the installed metadata costs every
    # process that imports the package (each node) tens of milliseconds.
    if name == '__version__':
        return _version()
    raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
