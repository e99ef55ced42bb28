"""Session fixtures for the tests of the three tvc-cosim FMUs: built once per session."""

import zipfile
from pathlib import Path
from xml.etree import ElementTree

import pytest

from cosim.tools.fmu_build import build_fmus


@pytest.fixture(scope="session")
def fmus(tmp_path_factory) -> dict[str, Path]:
    """The spacecraft, gimbal_motor and controller FMUs built with the default scripts."""
    return build_fmus(tmp_path_factory.mktemp("tvc_fmus"))


@pytest.fixture(scope="session")
def model_descriptions(fmus) -> dict[str, ElementTree.Element]:
    """Parsed modelDescription.xml of each built FMU."""
    descriptions = {}
    for name, path in fmus.items():
        with zipfile.ZipFile(path) as archive:
            descriptions[name] = ElementTree.fromstring(archive.read("modelDescription.xml"))
    return descriptions
