"""Shared fixtures: small scenes built inline, paths to the suite."""

import copy
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SCENES = ROOT / "scenes"


@pytest.fixture
def lambert_plane_data():
    """The raw TOML of scenes/lambert_plane.toml as a dict (a fresh copy)."""
    return copy.deepcopy(tomllib.loads((SCENES / "lambert_plane.toml").read_text()))
