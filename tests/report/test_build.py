"""compare.report.build: the HTML report of a tiny suite, its files, numbers, escaping and atomicity.

Two scenes at quality "tiny" (lambert_plane: R1 and R3 are aliases; soft_shadows:
all four rungs) are built once per module with a private cache; tests read
that report. The browser test drives Debian's headless Chromium.
"""

import csv
import hashlib
import json
import os
import re
import shutil
import tempfile
import tomllib
from html import unescape
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlparse

import pytest

from compare.pipeline import folder as pipeline_folder, tasks as pipeline_tasks
from compare.report import build as report_mod
from compare.render.cache import Cache
from compare.io.images import read_exr, read_png
from compare.analysis.attribution import Attribution
from compare.analysis.metrics import compute_all
from compare.io.jsonable import to_jsonable
from compare.analysis.comparison import compare_scene
from compare.pipeline import build_report
from compare.pipeline.folder import MANIFEST_NAME
from compare.report.build import EV_OFFSETS, SECTIONS, fmt, render_index, render_scene_page
from compare.report.format import pct, signed_pct

ROOT = Path(__file__).resolve().parents[2]
SCENES = ROOT / "scenes"
SUITE = [SCENES / "lambert_plane.toml", SCENES / "soft_shadows.toml"]
XSS = "<script>alert(1)</script>"


class _Page(HTMLParser):
    """Ids, links (href / src) and tags of an HTML page."""

    def __init__(self):
        super().__init__()
        self.ids, self.links, self.tags, self.scripts = set(), [], [], []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.tags.append((tag, a))
        if "id" in a:
            self.ids.add(a["id"])
        for key in ("href", "src"):
            if a.get(key):
                self.links.append(a[key])


def parse(path) -> _Page:
    p = _Page()
    p.feed(Path(path).read_text(encoding="utf-8"))
    return p


def local_targets(page_path):
    """(link, resolved path) for the page's relative links to files."""
    page = parse(page_path)
    out = []
    for link in page.links:
        if link.startswith(("#", "data:")):
            continue
        u = urlparse(link)
        assert not u.scheme and not u.netloc, f"{page_path.name}: non-relative link {link!r}"
        out.append((link, (page_path.parent / unquote(u.path)).resolve()))
    return out


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return Cache(tmp_path_factory.mktemp("cache"))


@pytest.fixture(scope="module")
def built(tmp_path_factory, cache):
    """build_report of the tiny suite; the comparisons it made are captured by a spy."""
    out = tmp_path_factory.mktemp("report")
    made, lines = [], []
    real = pipeline_tasks.compare_scaled_scene

    def spy(*a, **kw):
        c = real(*a, **kw)
        made.append(c)
        return c

    mp = pytest.MonkeyPatch()
    mp.setattr(pipeline_tasks, "compare_scaled_scene", spy)
    try:
        index = build_report(SUITE, out_dir=out, quality="tiny", cache=cache, log=lines.append)
    finally:
        mp.undo()
    return {"out": out, "index": index, "comparisons": made, "lines": lines}


def _tree_digest(folder: Path) -> dict:
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


# ----------------------------------------------------------------------------


def test01_layout_and_sections(built):
    out = built["out"]
    assert built["index"] == out / "index.html"
    for name in ("index.html", "summary.csv", "summary.json", "summary.md"):
        assert (out / name).is_file()
    index = parse(out / "index.html")
    assert {"overview", "scenes", "scene-table"} <= index.ids
    for slug in ("lambert_plane", "soft_shadows"):
        page = parse(out / slug / "index.html")
        missing = [sid for sid, _ in SECTIONS if sid not in page.ids]
        assert not missing, f"{slug}: sections missing: {missing}"
        for control in (
            "cmp-a",
            "cmp-b",
            "cmp-slider",
            "cmp-flip",
            "cmp-exposure",
            "cmp-top",
            "cmp-bottom",
            "map-variant",
            "metrics-table",
            "attribution-table",
            "regions-table",
            "ambient-table",
            "validation-table",
            "noise-table",
        ):
            assert control in page.ids, f"{slug}: #{control} missing"
        assert f"{slug}/index.html" in index.links
    assert [p.name for p in out.glob(".*")] == [MANIFEST_NAME], (
        "no staging or trash folders are left"
    )


def test02_every_link_exists_and_page_is_self_contained(built):
    out = built["out"]
    pages = [out / "index.html"] + sorted(out.glob("*/index.html"))
    assert len(pages) == 3
    for page in pages:
        for link, target in local_targets(page):
            assert target.is_file(), f"{page.relative_to(out)} links to missing {link}"
        tags = parse(page).tags
        assert not [a for t, a in tags if t == "script" and a.get("src")], "external script"
        assert not [a for t, a in tags if t == "link" and a.get("rel") == "stylesheet"]
    # Every render has its EXR and one PNG per exposure; aliases are not duplicated.
    for c, slug in zip(built["comparisons"], ("lambert_plane", "soft_shadows")):
        html = (out / slug / "index.html").read_text()
        for key, entry in c.images.items():
            exr = out / slug / "images" / f"{key}.exr"
            if entry.same_as:
                assert not exr.exists(), f"{key} = {entry.same_as} written twice"
                assert f"identical to {entry.same_as}" in html
                continue
            assert f'href="images/{key}.exr"' in html
            meta = read_exr(exr).metadata
            assert meta["scene"] == c.scene.name and meta["image"] == key
            assert meta["spp"] == entry.render.spp and meta["seed"] == entry.render.seed
            for off in EV_OFFSETS:
                png = out / slug / "images" / f"{key}{'' if off == 0 else f'_ev{off:+d}'}.png"
                assert png.is_file(), png
            assert (
                read_png(out / slug / "images" / f"{key}.png").shape[:2]
                == entry.render.image.shape[:2]
            )
        for v in c.metrics:
            for kind in ("absolute", "relative", "delta_e", "flip"):
                assert (out / slug / "maps" / f"{v}_{kind}.png").is_file()


def test03_summary_numbers_equal_the_metrics_module(built):
    out = built["out"]
    comps = {c.scene.name: c for c in built["comparisons"]}
    with open(out / "summary.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == sum(len(c.metrics) for c in comps.values())
    data = json.loads((out / "summary.json").read_text())
    for row in rows:
        c = comps[row["scene"]]
        m = c.metrics[row["variant"]]
        for key, result in m.items():
            assert float(row[key]) == result.value, (row["scene"], row["variant"], key)
        ci = c.intervals[row["variant"]]["rmse"]
        assert float(row["rmse_ci_low"]) == ci.low and float(row["rmse_ci_high"]) == ci.high
    # ... and equal to an independent call of the metrics module on the same images.
    for c in comps.values():
        again = compute_all(c.reference, c.image("classic"), mask=c.mask, exposure=c.exposure)
        row = next(r for r in rows if r["scene"] == c.scene.name and r["variant"] == "classic")
        for key, result in again.items():
            assert float(row[key]) == result.value, key
    for scene in data["scenes"]:
        c = comps[scene["scene"]]
        assert scene["metrics"] == to_jsonable(c.metrics)
        assert scene["attribution"] == to_jsonable(c.attribution)
        assert scene["page"] == f"{scene['slug']}/index.html"
    for r in data["rows"]:
        assert r["rmse"] == comps[r["scene"]].metrics[r["variant"]]["rmse"].value
    # Markdown: a pipe table whose cells are the same numbers to 4 significant digits.
    md = (out / "summary.md").read_text()
    table = [ln for ln in md.splitlines() if ln.startswith("| ")]
    header = [h.strip() for h in table[0].strip("|").split("|")]
    body = [[x.strip() for x in ln.strip("|").split("|")] for ln in table[1 : 1 + len(rows)]]
    for cells in body:
        c = comps[cells[0]]
        v = next(k for k in c.metrics if c.images[k].label == cells[1])
        assert cells[header.index("RMSE")] == fmt(c.metrics[v]["rmse"].value)
        assert cells[header.index("FLIP")] == fmt(c.metrics[v]["flip"].value)


def _md_table(lines, start):
    """The rows (lists of cell texts) of the first pipe table at or after ``start``."""
    i = next(k for k in range(start, len(lines)) if lines[k].startswith("| "))
    out = []
    while i < len(lines) and lines[i].startswith("|"):
        if not lines[i].startswith("|:") and not lines[i].startswith("|-"):
            out.append([x.strip() for x in lines[i].strip().strip("|").split("|")])
        i += 1
    return out, i


def test03_summaries_carry_the_attribution(built):
    """summary.csv / .json / .md: per step the signed share of the error and the
    error if modelled (never an "MSE share"), the largest effect, its
    reduction and the criterion; the cancellations and an undefined ambient
    fraction in words."""
    out = built["out"]
    comps = {c.scene.name: c for c in built["comparisons"]}
    with open(out / "summary.csv", newline="") as f:
        reader = csv.DictReader(f)
        head, rows = reader.fieldnames, list(reader)
    assert set(report_mod.ATTRIBUTION_COLUMNS) <= set(head)
    assert not [h for h in head if "mse_share" in h or ("step_share" in h and "error" not in h)]
    data = json.loads((out / "summary.json").read_text())
    assert data["attribution_criterion"] == Attribution.criterion
    for row, jrow in zip(rows, data["rows"]):
        c = comps[row["scene"]]
        if row["variant"] != "classic":
            assert all(row[k] == "" for k in report_mod.ATTRIBUTION_COLUMNS), row["variant"]
            assert all(jrow[k] is None for k in report_mod.ATTRIBUTION_COLUMNS)
            continue
        h = c.headline()
        assert row["largest_step"] == jrow["largest_step"] == h["largest_step"]
        for k, hk in (
            ("largest_step_share_of_error", "largest_step_share"),
            ("largest_step_reduction", "largest_step_reduction"),
        ):
            assert row[k] == "" if h[hk] is None else float(row[k]) == h[hk], k
            assert jrow[k] == h[hk]
        for s in c.attribution.steps:
            assert (
                float(row[f"{s.key}_share_of_error"]) == s.share == jrow[f"{s.key}_share_of_error"]
            )
            assert float(row[f"{s.key}_error_if_modelled"]) == s.error_if_modelled
        assert sum(float(row[f"{s.key}_share_of_error"]) for s in c.attribution.steps) == (
            pytest.approx(1.0, abs=1e-9)
        )
    for scene in data["scenes"]:
        h = comps[scene["scene"]].headline()
        assert scene["headline"]["criterion"] == Attribution.criterion
        assert scene["headline"]["largest_step_reduction"] == h["largest_step_reduction"]
        assert scene["attribution"]["criterion"] == Attribution.criterion
    md = (out / "summary.md").read_text()
    assert "MSE share" not in md and "summed step MSE" not in md
    lines = md.splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.startswith("## Attribution"))
    assert "share of the error" in lines[start]
    assert f"Largest effect: {Attribution.criterion}." in md
    shares, end = _md_table(lines, start)
    lefts, _ = _md_table(lines, end)
    assert shares[0][:2] == ["scene", "total RMSE"] and lefts[0][:3] == [
        "scene",
        "largest effect",
        "cuts the total MSE by",
    ]
    for cells, left in zip(shares[1:], lefts[1:]):
        c = comps[cells[0]]
        assert cells[1] == fmt(c.attribution.total_rmse) and left[0] == cells[0]
        assert cells[2:] == [signed_pct(s.share) for s in c.attribution.steps]
        assert left[3:] == [pct(s.error_if_modelled) for s in c.attribution.steps]
        h = c.headline()
        assert left[1] == h["largest_step"] and left[2] == pct(h["largest_step_reduction"])
    soft, plane = comps["soft_shadows"].attribution, comps["lambert_plane"].attribution
    assert soft.cancellations, "soft_shadows has cancelling steps"
    for pair in soft.cancellations:
        assert f"- soft_shadows: {pair.sentence()[0].upper()}{pair.sentence()[1:]}." in md
    assert plane.ambient_recovers is None and plane.ambient_recovers_reason
    said = next(ln for ln in md.splitlines() if ln.startswith("- lambert_plane: What the ambient"))
    assert said.endswith(f" is undefined: {plane.ambient_recovers_reason}.")


def test04_page_shows_the_numbers(built):
    c = built["comparisons"][1]
    html = (built["out"] / "soft_shadows" / "index.html").read_text()
    m = c.metrics["classic"]
    for key in ("rmse", "mae", "psnr", "ssim", "delta_e_p95", "hdr_flip"):
        assert fmt(m[key].value) in html, key
    assert fmt(m["flip"].params["flip"]["ppd"]) in html  # FLIP ppd in the note
    assert c.validation.verdict in html
    for step in c.attribution.steps:
        assert step.label in html and fmt(step.rmse) in html
    for r in c.regions:
        assert fmt(r.rmse) in html
    assert fmt(c.fitted_ambient.rmse_fitted) in html
    assert "Predicted, not measured" in html


def _attribution_rows(html: str) -> dict:
    """{step label: [cell texts]} of the page's attribution table."""
    table = html[html.index('id="attribution-table"') :]
    table = table[: table.index("</table>")]
    rows = {}
    for row in re.findall(r"<tr[^>]*>(.*?)</tr>", table, re.S)[1:]:
        cells = [
            re.sub(r"\s+", " ", re.sub(r"<[^>]+>", " ", x)).strip()
            for x in re.findall(r"<t[hd][^>]*>(.*?)</t[hd]>", row, re.S)
        ]
        rows[unescape(cells[0])] = [unescape(x) for x in cells[1:]]
    return rows


def test04_page_shows_the_attribution(built):
    """The attribution table: each step's signed share of the error (with its
    interval), its error if modelled; the criterion of the headline on the
    card and the page; the cancellation sentences; what ambient puts back."""
    c = built["comparisons"][1]
    a = c.attribution
    html = (built["out"] / "soft_shadows" / "index.html").read_text()
    text = unescape(html)
    assert "MSE share" not in text and "of the step MSE" not in text
    head = text[text.index('id="attribution-table"') :]
    head = head[: head.index("</thead>")]
    for column in ("share of the error", "error if modelled", "energy share", "noise RMS"):
        assert f">{column}<" in head, column
    rows = _attribution_rows(html)
    header = ["definition", "RMSE", "energy", "energy share", "share", "if modelled", "noise"]
    assert set(rows) == {s.label for s in a.steps} | {"total"}
    for s in a.steps:
        cells = dict(zip(header, rows[s.label]))
        assert cells["share"].startswith(signed_pct(s.share)), (s.key, cells["share"])
        if s.share > 0:
            assert cells["share"].startswith("+"), s.key
        ci = s.intervals.get("share")
        if ci and not s.is_zero:
            assert f"[{signed_pct(ci[0])}, {signed_pct(ci[1])}]" in cells["share"], s.key
        assert cells["if modelled"] == pct(s.error_if_modelled), s.key
        assert cells["energy share"] == signed_pct(s.energy_share), s.key
    assert dict(zip(header, rows["total"]))["share"] == "+100.0 %"
    assert sum(s.share for s in a.steps) == pytest.approx(1.0, abs=1e-9)
    assert any(s.share < 0 for s in a.steps), "soft_shadows has a cancelling step"
    # the headline's rule, on the card and in the attribution section
    assert text.count(a.criterion) >= 2
    h = c.headline()
    card = text[text.index('<div class="headline">') : text.index('<div class="cols">')]
    assert f'largest effect</span><span class="v small">{h["largest_step"]}<' in card
    assert (
        f"modelling it alone would cut the total MSE by {pct(h['largest_step_reduction'])}" in card
    )
    assert f"{signed_pct(h['largest_step_share'])} of the error" in card
    for pair in a.cancellations:
        sentence = pair.sentence()
        assert sentence[0].upper() + sentence[1:] + "." in text, sentence
    assert a.ambient_recovers is not None
    assert f"The ambient term puts back {pct(a.ambient_recovers)}" in text
    assert f"{a.batches} batches" in text and f"{a.batches - 1} degrees of freedom" in text
    # lambert_plane: no indirect light, so no fraction of it for ambient to put back
    plane = built["comparisons"][0].attribution
    text = unescape((built["out"] / "lambert_plane" / "index.html").read_text())
    assert plane.ambient_recovers is None
    said = re.search(r"What the ambient term puts back of the energy [^<]*", text).group(0)
    assert f"is undefined: {plane.ambient_recovers_reason}." in said, said
    assert "The ambient term puts back" not in text and "puts back —" not in text
    assert (
        "here: <strong>none beyond the reference noise</strong> (classic Phong agrees with R4 "
        "to float precision: the total RMSE is at most 1e-05 times the reference's mean "
        "luminance)." in text
    )


def test04_index_states_the_largest_effect_and_its_criterion(built):
    text = unescape((built["out"] / "index.html").read_text())
    assert f"Largest effect: {Attribution.criterion}." in text
    assert "share of step MSE" not in text
    for c in built["comparisons"]:
        h = c.headline()
        assert h["largest_step"] in text
        if h["largest_step_reduction"] is not None:
            assert (
                f"modelling it alone would cut the total MSE by {pct(h['largest_step_reduction'])}; "
                f"{signed_pct(h['largest_step_share'])} of the error" in text
            )


def test05_progress_log(built):
    lines = built["lines"]
    assert any(ln.startswith("[1/2] [lambert_plane] R0: ") and "spp" in ln for ln in lines)
    assert any(ln.startswith("[1/2] lambert_plane: done") and "s left" in ln for ln in lines)
    assert any(ln.startswith("[2/2] soft_shadows:") and "spp" in ln for ln in lines)
    assert any("error maps" in ln for ln in lines) and any("plots" in ln for ln in lines)
    assert lines[-1] == str(built["index"].resolve())


def test06_names_are_escaped(tmp_path, cache):
    data = tomllib.loads((SCENES / "lambert_plane.toml").read_text())
    src = (SCENES / "lambert_plane.toml").read_text()
    src = f'name = "{XSS}"\n' + src.replace(
        'description = """', f'description = """{XSS} & <b>bold</b>\n', 1
    )
    assert "description" in data
    path = tmp_path / "evil.toml"
    path.write_text(src)
    c = compare_scene(path, quality="tiny", cache=cache)
    assert c.scene.name == XSS
    out = tmp_path / "report"
    slug = report_mod.scene_slug(c.scene.name)
    assert "<" not in slug and "/" not in slug
    page = render_scene_page(c, out / slug)
    index = render_index([c], out)
    for f in (page, index):
        html = f.read_text()
        assert XSS not in html and "<b>bold" not in html
        assert "&lt;script&gt;alert(1)&lt;/script&gt;" in html
        assert html.count("<script") == (2 if f == page else 1)  # the page's own JSON + JS only
    assert "\\<script\\>" in (out / "summary.md").read_text()
    assert json.loads((out / "summary.json").read_text())["scenes"][0]["scene"] == XSS


def test07_render_index_needs_the_pages(tmp_path, built):
    with pytest.raises(FileNotFoundError, match="render_scene_page"):
        render_index(built["comparisons"], tmp_path)
    assert not (tmp_path / "index.html").exists()


def test08_scene_page_replaces_an_old_one(tmp_path, built):
    c = built["comparisons"][0]
    target = tmp_path / "lambert_plane"
    target.mkdir()
    (target / "stale.txt").write_text("old")
    render_scene_page(c, target)
    assert (target / "index.html").is_file() and not (target / "stale.txt").exists()
    assert [p.name for p in tmp_path.iterdir()] == ["lambert_plane"]


def _interrupt_second(monkeypatch):
    real = pipeline_tasks.compare_scaled_scene
    calls = []

    def flaky(*a, **kw):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(*a, **kw)

    monkeypatch.setattr(pipeline_tasks, "compare_scaled_scene", flaky)
    return calls


def test09_interrupted_build_keeps_the_previous_report(tmp_path, built, cache, monkeypatch):
    out = tmp_path / "report"
    shutil.copytree(built["out"], out)
    before = _tree_digest(out)
    _interrupt_second(monkeypatch)
    lines = []
    with pytest.raises(KeyboardInterrupt):
        build_report(SUITE, out_dir=out, quality="tiny", cache=cache, log=lines.append)
    assert _tree_digest(out) == before, "the previous report changed"
    assert [p.name for p in out.glob(".*")] == [MANIFEST_NAME], "staging folders left behind"
    assert "nothing was replaced" in lines[-1]
    for link, target in local_targets(out / "index.html"):
        assert target.is_file(), link


def test10_interrupted_first_build_leaves_no_report(tmp_path, cache, monkeypatch):
    out = tmp_path / "report"
    _interrupt_second(monkeypatch)
    with pytest.raises(KeyboardInterrupt):
        build_report(SUITE, out_dir=out, quality="tiny", cache=cache, log=None)
    assert list(out.iterdir()) == [], "a half-built report was left"


def test11_leftovers_of_a_killed_run_are_removed(tmp_path, built):
    """A staging folder the manifest lists is a killed run's and goes; one
    that merely looks like it (the user's) stays, byte for byte."""
    out = tmp_path / "report"
    shutil.copytree(built["out"], out)
    (out / ".soft_shadows.tmp-deadbeef" / "images").mkdir(parents=True)
    (out / ".thesis.tmp-0badf00d").mkdir()
    (out / ".thesis.tmp-0badf00d" / "keep.txt").write_text("mine")
    manifest = json.loads((out / MANIFEST_NAME).read_text())
    manifest["pending"] = [".soft_shadows.tmp-deadbeef"]
    (out / MANIFEST_NAME).write_text(json.dumps(manifest))
    lines = []
    with pipeline_folder.ReportFolder(out, lines.append):
        pass
    assert not (out / ".soft_shadows.tmp-deadbeef").exists() and "left over" in lines[0]
    assert (out / ".thesis.tmp-0badf00d" / "keep.txt").read_text() == "mine"
    assert json.loads((out / MANIFEST_NAME).read_text())["pending"] == []


# ----------------------------------------------------------------------------
# Browser


CHROMIUM, CHROMEDRIVER = "/usr/bin/chromium", "/usr/bin/chromedriver"


@pytest.fixture
def driver():
    missing = [p for p in (CHROMIUM, CHROMEDRIVER) if not os.access(p, os.X_OK)]
    if missing:
        pytest.skip(
            f"headless browser test needs {' and '.join(missing)} "
            "(Debian: apt-get install chromium chromium-driver, or scripts/setup.sh --test)"
        )
    webdriver = pytest.importorskip("selenium.webdriver", reason="selenium is not installed")
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    profile = tempfile.mkdtemp(prefix="lc-chromium-")
    opts = Options()
    opts.binary_location = CHROMIUM
    for arg in (
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-dev-shm-usage",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={profile}",
        "--window-size=1400,1000",
        "--hide-scrollbars",
    ):
        opts.add_argument(arg)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    d = webdriver.Chrome(options=opts, service=Service(CHROMEDRIVER))
    try:
        yield d
    finally:
        d.quit()
        shutil.rmtree(profile, ignore_errors=True)


def full_page_screenshot(d, path: Path):
    """The whole page at the window's width, the viewport unchanged (Chrome DevTools)."""
    import base64

    path.parent.mkdir(parents=True, exist_ok=True)
    width = d.execute_script("return document.documentElement.scrollWidth")
    height = d.execute_script("return document.documentElement.scrollHeight")
    shot = d.execute_cdp_cmd(
        "Page.captureScreenshot",
        {
            "format": "png",
            "captureBeyondViewport": True,
            "clip": {"x": 0, "y": 0, "width": width, "height": min(height, 16000), "scale": 1},
        },
    )
    path.write_bytes(base64.b64decode(shot["data"]))


def _severe(d):
    return [e for e in d.get_log("browser") if e.get("level") == "SEVERE"]


@pytest.mark.browser
def test12_browser_scene_page(driver, built):
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys
    from selenium.webdriver.support.ui import Select

    page = built["out"] / "soft_shadows" / "index.html"
    driver.get(page.as_uri())
    assert driver.execute_script("return document.readyState") == "complete"
    broken = driver.execute_script(
        "return Array.from(document.images).filter(i => !(i.complete && i.naturalWidth > 0))"
        ".map(i => i.getAttribute('src'))"
    )
    assert broken == [], f"images that did not load: {broken}"
    top = driver.find_element(By.ID, "cmp-top")
    clip0 = top.value_of_css_property("clip-path")
    src_a = top.get_attribute("src")
    src_b = driver.find_element(By.ID, "cmp-bottom").get_attribute("src")
    assert src_a.endswith("/classic.png") and src_b.endswith("/R3.png")
    slider = driver.find_element(By.ID, "cmp-slider")
    slider.send_keys(Keys.HOME)  # a real keyboard move fires the input event
    clip1 = top.value_of_css_property("clip-path")
    assert clip1 != clip0 and "100%" in clip1, (clip0, clip1)
    driver.find_element(By.ID, "cmp-flip").click()
    assert top.get_attribute("src") == src_b  # flipped: A shows what B showed
    assert driver.find_element(By.ID, "cmp-bottom").get_attribute("src") == src_a
    Select(driver.find_element(By.ID, "cmp-exposure")).select_by_value("1")
    assert top.get_attribute("src").endswith("_ev+1.png")
    gallery = driver.find_element(By.CSS_SELECTOR, "img.tonemapped[data-key='classic']")
    assert gallery.get_attribute("src").endswith("classic_ev+1.png")
    Select(driver.find_element(By.ID, "map-variant")).select_by_value("normalized")
    shown = driver.execute_script(
        "return Array.from(document.querySelectorAll('.map-row'))"
        ".filter(r => r.offsetParent !== null).map(r => r.dataset.variant)"
    )
    assert shown == ["normalized"]
    slider.send_keys(Keys.END)
    for _ in range(5):  # PageDown moves a range by a tenth: back to the middle for the screenshot
        slider.send_keys(Keys.PAGE_DOWN)
    Select(driver.find_element(By.ID, "cmp-exposure")).select_by_value("0")
    assert _severe(driver) == []
    full_page_screenshot(driver, ROOT / "test-artifacts" / "report_scene.png")

    driver.get((built["out"] / "index.html").as_uri())
    links = [a.get_attribute("href") for a in driver.find_elements(By.CSS_SELECTOR, "a.scene-link")]
    assert len(links) == 2
    assert driver.execute_script(
        "return Array.from(document.images).every(i => i.complete && i.naturalWidth > 0)"
    )
    assert _severe(driver) == []
    full_page_screenshot(driver, ROOT / "test-artifacts" / "report_index.png")
    assert (ROOT / "test-artifacts" / "report_index.png").stat().st_size > 10_000
