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

"""The version has one source, package.xml."""

from importlib.metadata import version
from pathlib import Path
from xml.etree import ElementTree

import ship_los_mpc

REPO = Path(__file__).resolve().parent.parent


def test_the_version_comes_from_package_xml_only():
    declared = ElementTree.parse(REPO / 'package.xml').findtext('version')
    assert declared and declared.count('.') == 2
    assert ship_los_mpc.__version__ == declared
    assert version('ship_los_mpc') == declared
    setup = (REPO / 'setup.py').read_text()
    assert declared not in setup and 'version=VERSION' in setup
