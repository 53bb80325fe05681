"""The report of a scene where no light reaches the camera (issue 10, class 4).

The scene is lambert_plane with its only light at zero intensity, built with
``parse_scene``. Its energy ratio (and HDR-FLIP) are undefined: the page must
still be written, with a dash and the reason where the number would be;
CSV / JSON carry null and the reason; a scene that really fails is named in
the error. Also here: the page reuses the maps a comparison carries.
"""

import copy
import csv
import dataclasses
import json
import re
import tomllib
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from compare.analysis.comparison import compare_scene
from compare.analysis.metrics import compute_all, error_maps
from compare.render.cache import Cache
from compare.report import build as report_mod
from compare.pipeline import TaskFailed, build_report, tasks as pipeline_tasks
from compare.report.build import render_index, render_scene_page
from compare.report.format import NO_VALUE
from compare.scene import parse_scene

ROOT = Path(__file__).resolve().parents[2]


def _dark_scene():
    data = copy.deepcopy(tomllib.loads((ROOT / "scenes" / "lambert_plane.toml").read_text()))
    data["lights"][0]["intensity"] = 0.0
    data["name"] = "dark"
    return parse_scene(data)


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return Cache(tmp_path_factory.mktemp("cache"))


@pytest.fixture(scope="module")
def lit(cache):
    """A real tiny comparison of lambert_plane (for the page-level tests)."""
    return compare_scene(ROOT / "scenes" / "lambert_plane.toml", quality="tiny", cache=cache)


@pytest.fixture(scope="module")
def dark_by_hand(lit):
    """lambert_plane's comparison with the dark scene's description and the metrics
    of its black images: the inputs the page gets when no light reaches the camera,
    made by hand so that this test does not depend on the whole pipeline."""
    scene = _dark_scene()
    black = np.zeros_like(lit.reference, dtype=np.float64)
    metrics = {
        v: compute_all(black, black, mask=lit.mask, exposure=lit.exposure) for v in lit.metrics
    }
    intervals = {
        v: {k: i for k, i in iv.items() if k != "energy_ratio"} for v, iv in lit.intervals.items()
    }
    return dataclasses.replace(lit, scene=scene, metrics=metrics, intervals=intervals)


class _Cells(HTMLParser):
    """The metrics table's cells: (row label, td attributes, td text)."""

    def __init__(self):
        super().__init__()
        self.rows, self._in, self._row, self._cell, self._label = [], False, None, None, None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "table" and a.get("id") == "metrics-table":
            self._in = True
        elif self._in and tag == "th" and a.get("scope") == "row":
            self._label = ""
        elif self._in and tag == "td" and "unit" not in a.get("class", ""):
            self._cell = (a, [])

    def handle_endtag(self, tag):
        if tag == "table":
            self._in = False
        elif self._in and tag == "th" and self._label is not None:
            self._row, self._label = self._label, None
        elif self._in and tag == "td" and self._cell is not None:
            self.rows.append((self._row, self._cell[0], "".join(self._cell[1]).strip()))
            self._cell = None

    def handle_data(self, data):
        if self._label is not None:
            self._label += data
        if self._cell is not None:
            self._cell[1].append(data)


# ----------------------------------------------------------------------------


def test01_page_shows_a_dash_and_the_reason(tmp_path, dark_by_hand):
    c = dark_by_hand
    reason = c.metrics["classic"]["energy_ratio"].reason
    assert c.metrics["classic"]["energy_ratio"].value is None and "mean luminance is 0" in reason
    page = render_scene_page(c, tmp_path / "dark")
    html = page.read_text()
    p = _Cells()
    p.feed(html)
    energy = [(a, t) for row, a, t in p.rows if row == "energy ratio"]
    assert len(energy) == len(c.metrics)
    for attrs, text in energy:
        assert text.startswith(NO_VALUE), text
        assert attrs.get("class") == "undefined" and reason in attrs.get("title", "")
    rmse = [t for row, a, t in p.rows if row == "RMSE"]
    assert rmse and all(t.startswith("0") for t in rmse)  # the defined numbers stay
    # the reason is written out once, in a note the dashes link to
    notes = re.findall(r'<li id="undefined-(\d+)"[^>]*>([^<]*)</li>', html)
    assert any(
        "energy ratio undefined: " in text and reason.replace("'", "&#39;") in text
        for _, text in notes
    ), notes
    assert 'href="#undefined-1"' in html
    # the light is described in the scene's words
    assert "point light at (0.5, 1.5, 0.3), 0 W/sr" in html
    # the numbers file carries null and the reason
    data = json.loads((tmp_path / "dark" / "comparison.json").read_text())
    er = data["metrics"]["classic"]["energy_ratio"]
    assert er["value"] is None and er["reason"] == reason
    assert data["headline"]["energy_ratio"] is None


def test02_summaries_carry_null_and_the_reason(tmp_path, dark_by_hand):
    c = dark_by_hand
    reason = c.metrics["classic"]["energy_ratio"].reason
    out = tmp_path / "report"
    render_scene_page(c, out / "dark")
    index = render_index([c], out, slugs=["dark"])
    with open(out / "summary.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert rows and all(r["energy_ratio"] == "" for r in rows)
    assert all(f"energy_ratio: {reason}" in r["undefined"] for r in rows)
    assert all(float(r["rmse"]) == 0.0 for r in rows)
    data = json.loads((out / "summary.json").read_text())
    assert all(
        r["energy_ratio"] is None and r["undefined"]["energy_ratio"] == reason for r in data["rows"]
    )
    md = (out / "summary.md").read_text()
    assert f"{NO_VALUE} [1]" in md and "[1] undefined: energy ratio: " in md
    # the index: a dash whose title says why
    html = index.read_text()
    assert re.search(
        r'<td class="undefined" title="undefined: [^"]*mean luminance is 0[^"]*">'
        + NO_VALUE
        + "</td>",
        html,
    ), "index cell without its reason"


def test03_the_whole_pipeline_on_the_dark_scene(tmp_path, cache):
    c = compare_scene(_dark_scene(), quality="tiny", cache=cache)
    assert c.metrics["classic"]["energy_ratio"].value is None
    page = render_scene_page(c, tmp_path / "dark")
    assert NO_VALUE in page.read_text()
    render_index([c], tmp_path, slugs=["dark"])


def test04_a_failing_scene_is_named(tmp_path, cache, monkeypatch):
    def broken(scene, quality, **kw):
        raise ValueError("energy_ratio: the denominator sums to 0 over the compared pixels")

    monkeypatch.setattr(pipeline_tasks, "compare_scaled_scene", broken)
    lines = []
    path = ROOT / "scenes" / "lambert_plane.toml"
    with pytest.raises(TaskFailed) as info:  # it fails alone, once every other scene is done
        build_report([path], out_dir=tmp_path / "r", quality="tiny", cache=cache, log=lines.append)
    [(label, error)] = info.value.failures
    assert label == "lambert_plane" and type(error) is ValueError  # its type: the CLI's exit code
    msg = str(error)
    assert msg.startswith(f"scene 'lambert_plane' ({path}) failed while comparing: "), msg
    assert msg.endswith("the denominator sums to 0 over the compared pixels")
    assert any(ln.startswith("[1/1] lambert_plane: failed") for ln in lines), lines


def test05_the_page_reuses_the_comparison_s_maps(tmp_path, lit, monkeypatch):
    c = dataclasses.replace(lit)
    assert set(c.maps) == set(c.metrics)  # compare_scene keeps the maps it computed

    def no_recompute(*a, **kw):
        raise AssertionError("the page computed error maps the comparison already had")

    monkeypatch.setattr(report_mod, "error_maps", no_recompute)
    lines = []
    render_scene_page(c, tmp_path / "page", log=lines.append)
    assert any("the comparison's" in ln for ln in lines), lines
    # without them, the page computes each variant's maps once
    calls = []

    def counted(*a, **kw):
        calls.append(1)
        return error_maps(*a, **kw)

    monkeypatch.setattr(report_mod, "error_maps", counted)
    render_scene_page(dataclasses.replace(lit, maps={}), tmp_path / "page2")
    assert len(calls) == len([k for k, e in lit.images.items() if e.kind == "variant"])
