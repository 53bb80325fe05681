"""Rung RF (compare.render.file_reference): an imported Mitsuba file rendered
as written, and the step "import approximation" (R4 - RF) it makes.

Each scene is a small XML file written here: a floor and a sphere under a
point light, 32 x 24 at 32 spp, with one import approximation (Mitsuba's
default gaussian film filter, a thin lens) or none.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from compare import backend
from compare.analysis.comparison import compare_scene
from compare.colorimetry import LUMINANCE_WEIGHTS
from compare.render.batches import batch_count
from compare.render.cache import Cache
from compare.render.file_reference import file_source, render_file
from compare.scene import LoadOptions, load_scene
from tests.helpers import run_cli

pytestmark = pytest.mark.slow

_SCENE = """<scene version="3.0.0">
    <default name="spp" value="32"/>
    <integrator type="path"><integer name="max_depth" value="3"/></integrator>
    <sensor type="{sensor}">
        <float name="fov" value="45"/>
        {lens}
        <transform name="to_world"><lookat origin="0 1 4" target="0 0 0" up="0 1 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="32"/><integer name="height" value="24"/>
            {rfilter}
        </film>
    </sensor>
    <shape type="rectangle">
        <transform name="to_world"><rotate x="1" angle="-90"/><scale value="{floor}"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.6 0.5 0.4"/></bsdf>
    </shape>
    {sphere}
    <emitter type="{light}">{light_params}</emitter>
</scene>
"""

_SPHERE = """<shape type="sphere"><point name="center" value="0 0.5 0"/>
        <float name="radius" value="0.5"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.3 0.6 0.3"/></bsdf></shape>"""

_POINT = '<point name="position" value="1 3 2"/><rgb name="intensity" value="20"/>'


def _write(tmp_path, name, *, sensor="perspective", lens="", rfilter='<rfilter type="box"/>',
           floor=3, sphere=_SPHERE, light="point", light_params=_POINT):  # fmt: skip
    path = tmp_path / f"{name}.xml"
    path.write_text(
        _SCENE.format(
            sensor=sensor,
            lens=lens,
            rfilter=rfilter,
            floor=floor,
            sphere=sphere,
            light=light,
            light_params=light_params,
        )
    )
    return path


def _gaussian(tmp_path, **kw):
    return _write(tmp_path, "gaussian", rfilter="", **kw)  # no <rfilter>: Mitsuba's gaussian


def _load(path, **params):
    options = LoadOptions(params=tuple((k, str(v)) for k, v in params.items()), approximate=True)
    return load_scene(path, options)


def _mean_luminance(rgb) -> np.ndarray:
    return np.asarray(rgb, np.float64) @ np.asarray(LUMINANCE_WEIGHTS)


def test_only_an_approximated_xml_file_has_rf(tmp_path):
    """RF is rendered for a Mitsuba file whose import approximated something,
    with the -D values it was read with; a file read exactly, or the
    project's own TOML, has none (RF repeats R4)."""
    scene = _load(_gaussian(tmp_path), spp=16)
    source = file_source(scene)
    assert source is not None and source.params == (("spp", "16"),)
    assert file_source(_load(_write(tmp_path, "box"))) is None
    assert file_source(load_scene("scenes/lambert_plane.toml")) is None


def test_a_sweep_point_is_not_the_file_as_written(tmp_path):
    """A sweep point sets fields after the import: its scene is no longer the
    file, so it has no RF (the file's render would carry the swept change
    into the import step)."""
    from compare.analysis.sweep import point_scene_at
    from compare.scene import read_document

    path = _gaussian(tmp_path)
    document = read_document(path, LoadOptions(approximate=True))
    assert file_source(document.parse()) is not None
    point = point_scene_at(document, path, (("camera.fov", 40.0),))
    assert file_source(point) is None and point.approximations


def test_rf_is_mitsubas_render_of_the_file(tmp_path):
    """RF equals Mitsuba's own ``mi.load_file`` render of the file (gaussian
    filter and all): the image mean of each of RF's batches against a
    render of the file at 32 times the samples, by a t-test over the batches;
    the same test rejects RF scaled by 1.03."""
    path = _gaussian(tmp_path)
    scene = _load(path)
    rf = render_file(scene, file_source(scene), spp=32, seed=5, spectral=False)
    assert rf.image.shape == (24, 32, 3) and rf.batches == batch_count(32)
    mi = backend.mitsuba()
    truth = np.asarray(mi.render(mi.load_file(str(path)), spp=1024, seed=77), np.float64)
    target = float(_mean_luminance(truth).mean())
    means = _mean_luminance(rf.batch_xyz @ np.linalg.inv(_RGB_TO_XYZ).T).mean(axis=(1, 2))

    def t(values):
        return (values.mean() - target) / (values.std(ddof=1) / np.sqrt(len(values)))

    assert abs(t(means)) < 5.4  # t with 7 degrees of freedom, two-sided 0.001
    assert abs(t(1.03 * means)) > 5.4


_RGB_TO_XYZ = np.asarray(
    [[0.412453, 0.357580, 0.180423], [0.212671, 0.715160, 0.072169], [0.019334, 0.119193, 0.950227]]
)


def test_rf_variance_is_the_batches(tmp_path):
    """A gaussian filter spreads samples over neighbours, so RF's variance of a
    pixel's mean comes from its separate batches: its moments give exactly
    var(batch means, ddof=1) / B, and its image is the batches' mean."""
    scene = _load(_gaussian(tmp_path))
    rf = render_file(scene, file_source(scene), spp=32, seed=1, spectral=False)
    b = rf.batch_xyz.astype(np.float64)
    # moments are float32, as every render's: m2 - m1^2 keeps m2's rounding
    rounding = 4 * np.finfo(np.float32).eps * rf.m2_xyz.astype(np.float64) / (rf.spp - 1)
    difference = np.abs(rf.variance_of_mean_xyz() - b.var(axis=0, ddof=1) / len(b))
    assert (difference <= rounding + 1e-15).all(), float((difference - rounding).max())
    np.testing.assert_allclose(rf.m1_xyz, b.mean(axis=0), rtol=1e-6, atol=1e-9)


def test_no_import_step_without_an_approximation(tmp_path):
    """A file the import reads exactly: R4 is the reference, RF repeats it, and
    the chain has no import step."""
    c = compare_scene(_load(_write(tmp_path, "box")), cache=Cache(enabled=False))
    assert c.reference_key == "R4" and c.images["RF"].same_as == "R4"
    assert "import" not in [s.key for s in c.attribution.steps]
    assert c.attribution.reference == "R4"


def test_the_import_step_closes_the_chain(tmp_path):
    """With RF, the steps (the import step among them) add up to P - RF pixel by
    pixel: their shares sum to 1 and the total RMSE is that of P - RF."""
    c = compare_scene(_load(_gaussian(tmp_path)), cache=Cache(enabled=False))
    assert c.reference_key == "RF" and c.images["RF"].same_as is None
    keys = [s.key for s in c.attribution.steps]
    assert keys.index("import") == keys.index("spectra") + 1
    assert sum(s.share for s in c.attribution.steps) == pytest.approx(1.0, abs=1e-9)
    e = (c.image("classic").astype(np.float64) - c.image("RF"))[c.mask]
    assert c.attribution.total_rmse == pytest.approx(float(np.sqrt(np.mean(e * e))), rel=1e-9)
    assert c.attribution.step("import").definition == "R4 - RF"


def test_a_thin_lens_is_named_the_largest_effect(tmp_path):
    """A strong depth of field the import drops (a pinhole stands for the thin
    lens) is beyond noise and, here, the largest effect: never folded into a
    physical step."""
    lens = '<float name="aperture_radius" value="0.6"/><float name="focus_distance" value="10"/>'
    scene = _load(_write(tmp_path, "lens", sensor="thinlens", lens=lens))
    c = compare_scene(scene, cache=Cache(enabled=False))
    step = c.attribution.step("import")
    assert step.beyond_noise
    assert c.headline()["largest_step"] == "import approximation"


@pytest.mark.parametrize("seed", range(5))
def test_an_approximation_that_changes_nothing_is_within_noise(tmp_path, seed):
    """A gaussian filter over a uniform image (a floor filling the frame under a
    directional light) changes no pixel's expectation, only the noise's
    correlation between neighbours: the import step is within noise, seed
    after seed (its noise from RF's separate batches)."""
    light = '<vector name="direction" value="0 -1 0"/><rgb name="irradiance" value="2"/>'
    path = _gaussian(tmp_path, floor=1000, sphere="", light="directional", light_params=light)
    scene = _load(path)
    scene = dataclasses.replace(scene, render=dataclasses.replace(scene.render, seed=seed))
    c = compare_scene(scene, cache=Cache(enabled=False))
    step = c.attribution.step("import")
    assert not step.is_zero and not step.beyond_noise, step


def test_compare_and_report_name_rf(tmp_path, monkeypatch):
    """The command line says what the reference is: "variant vs RF", the
    total P - RF and the import step; the report's page and summary too."""
    monkeypatch.setenv("LIGHTING_COMPARE_CACHE", str(tmp_path / "cache"))
    path = _gaussian(tmp_path)
    rc, out, err = run_cli(["compare", path, "--approximate", "--quality", "tiny", "--quiet"])
    assert rc == 0, err
    assert "variant vs RF" in out and "total (P - RF)" in out and "R4 - RF" in out
    rc, _, err = run_cli(
        ["report", path, "--approximate", "--quality", "tiny", "--quiet", "--out", tmp_path / "r"]
    )
    assert rc == 0, err
    page = (tmp_path / "r" / "gaussian" / "index.html").read_text()
    assert "P - RF" in page and "import approximation" in page
    assert "measured against RF, Mitsuba's own render of the" in page  # the approximations box
    summary = (tmp_path / "r" / "summary.csv").read_text().splitlines()
    head = summary[0].split(",")
    classic = next(line.split(",") for line in summary[1:] if ",classic," in line)
    assert classic[head.index("import_share_of_error")] != ""
