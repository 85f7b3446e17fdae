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
