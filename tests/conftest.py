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


@pytest.fixture(autouse=True, scope="session")
def _isolated_cache(tmp_path_factory):
    """Tests never read or fill the user's reference cache."""
    import os

    os.environ["LIGHTING_COMPARE_CACHE"] = str(tmp_path_factory.mktemp("lc-cache"))
    yield
