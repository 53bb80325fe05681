"""Import approximations: shared with every render, or refused.

An imported scene's rung R3 renders the file's own BSDFs; the rungs below it
and the Phong renderer must share everything else the file says, or the
ladder blames the difference on physics (compare.scene.import_xml, "Import
approximations"). ``data/xml_approx/tiles.xml`` is six Lambertian quads,
each textured by one 4 x 4 bitmap over uv in [-0.75, 1.75]^2 with every
``wrap_mode`` and ``filter_type`` (and the defaults), under a directional
light: before the importer kept those settings for every render, its
material step (R2T - R3) was the whole error (RMSE 0.206, "material model,
100 %"); now it is 0 within noise and the Phong image equals R0 within noise.
The same scene with the settings dropped on the Phong side (the old import)
must fail both.

What cannot reach every render is refused, one line per approximation
naming the file, the line, the element and the feature; accepted, it is
applied to every render alike (R3's BSDF dicts changed to match) and listed
in ``Scene.approximations``.
"""

from __future__ import annotations

import copy
import shutil
from pathlib import Path

import numpy as np
import pytest

from compare.analysis.validation import (
    INDEPENDENT_MAX_REJECTED,
    independent_seed,
    independent_test,
    resolved_variance,
)
from compare.render.ladder import render_ladder
from compare.render.phong import PhongOptions, render_phong
from compare.scene import LoadOptions, SceneError, parse_scene
from compare.scene.import_xml import BITMAP_SETTINGS, ApproximationError, import_xml
from compare.scene.model import Approximation

DATA = Path(__file__).resolve().parent / "data" / "xml_approx"
TILES = DATA / "tiles.xml"
SPP = 16
SEED = 5
#: (wrap_mode, filter_type) of the six quads of data/xml_approx/parts/quads.xml, in order
SETTINGS = (
    ("clamp", None),
    ("mirror", None),
    (None, None),
    ("clamp", "nearest"),
    ("mirror", "nearest"),
    ("repeat", "nearest"),
)
NORMALIZED = PhongOptions("normalized", "hard", "center", "off")


def _scene(result, edit=None):
    """The scene of an import (its document edited by ``edit``, if given)."""
    doc = copy.deepcopy(result.document)
    if edit is not None:
        edit(doc)
    return parse_scene(doc, path=result.source, meshes=result.meshes)


def _drop_settings(doc):
    """The old import: the kd textures without their settings (R3 keeps them)."""
    for mat in doc["materials"].values():
        for key in ("wrap_mode", "filter_type"):
            mat["kd"].pop(key, None)


def _welch(reference, test):
    """``validate``'s ``independent`` test of ``test`` against ``reference``."""
    return independent_test(reference, test)


def _step(upper, lower) -> dict:
    """A ladder step ``upper - lower`` in luminance (Y) with the comparison's
    rule for "within noise": RMSE below twice the noise RMS and the energy
    (mean) within 4 standard errors of 0, the noise from both renders'
    per-pixel variances (independent: an upper bound for renders that share
    seeds, whose noise partly cancels in the difference)."""
    d = upper.m1_xyz[..., 1].astype(np.float64) - lower.m1_xyz[..., 1]
    var = resolved_variance(upper)[..., 1] + resolved_variance(lower)[..., 1]
    rmse, noise = float(np.sqrt(np.mean(d**2))), float(np.sqrt(np.mean(var)))
    energy, se = float(d.mean()), float(np.sqrt(var.sum()) / d.size)
    return {
        "rmse": rmse,
        "noise": noise,
        "energy": energy,
        "se": se,
        "within": rmse < 2.0 * noise and abs(energy) < 4.0 * se,
    }


@pytest.fixture(scope="module")
def tiles():
    return import_xml(TILES)


@pytest.fixture(scope="module")
def renders(tiles):
    """R0, R2, R3, the normalized Phong image of the import and of the old
    import (settings dropped), and independent-seed renders for Welch's test."""
    scene, old = _scene(tiles), _scene(tiles, _drop_settings)
    out = {}
    ladder = render_ladder(scene, spp=SPP, seed=SEED, rungs=("R0", "R2", "R3"))
    out.update({name: ladder.renders[name] for name in ("R0", "R2", "R3")})
    out["R3'"] = render_ladder(scene, spp=SPP, seed=independent_seed(SEED), rungs=("R3",)).renders[
        "R3"
    ]
    out["old R2"] = render_ladder(old, spp=SPP, seed=SEED, rungs=("R2",)).renders["R2"]
    for key, s, seed in (
        ("P", scene, independent_seed(SEED)),
        ("old P", old, independent_seed(SEED)),
    ):
        out[key] = render_phong(s, NORMALIZED, spp=SPP, seed=seed)
    return out


# ----------------------------------------------------------------------------
# Texture settings reach every render
# ----------------------------------------------------------------------------


def test01_bitmap_settings_are_kept_for_every_render(tiles):
    assert tiles.approximations == ()
    kds = [tiles.document["materials"][s["material"]]["kd"] for s in tiles.document["shapes"]]
    assert [(kd.get("wrap_mode"), kd.get("filter_type")) for kd in kds] == list(SETTINGS)
    for kd, shape in zip(kds, tiles.document["shapes"]):
        physical = tiles.document["materials"][shape["material"]]["physical"]["reflectance"]
        # the Phong side's table holds what R3's bitmap says (to_uv: 3 x 3 vs 4 x 4 rows)
        for key in ("wrap_mode", "filter_type"):
            assert kd.get(key) == physical.get(key)
    rows = [r for r in tiles.rows if r.source.startswith("<texture type='bitmap'")]
    assert len(rows) == 6 and all(r.status == "exact" for r in rows)
    assert "wrap_mode clamp, filter_type nearest" in rows[3].became
    # the settings the table holds are what the scene format's bitmap table accepts
    base = {"texture": "bitmap", "filename": "textures/tiles.png"}
    doc = copy.deepcopy(tiles.document)
    doc["materials"]["clamp_bilinear"]["kd"] = base | {
        "wrap_mode": "clamp",
        "filter_type": "nearest",
        "to_uv": [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
    }
    parse_scene(doc, path=TILES, meshes=tiles.meshes)
    assert set(base) | {"wrap_mode", "filter_type", "to_uv"} == set(BITMAP_SETTINGS) | {"texture"}
    doc["materials"]["clamp_bilinear"]["kd"] = base | {"raw": True}
    with pytest.raises(SceneError):
        parse_scene(doc, path=TILES, meshes=tiles.meshes)


def test02_material_step_is_zero_within_noise(renders):
    step = _step(renders["R2"], renders["R3"])
    print(f"material step R2 - R3 (luminance): {step}")
    assert step["within"], step
    assert _welch(renders["R3'"], renders["R2"]).passed
    # the old import: the settings dropped below R3 make a material step far beyond noise
    old = _step(renders["old R2"], renders["R3"])
    print(f"material step of the old import: {old}")
    assert not old["within"] and old["rmse"] > 3 * old["noise"], old
    test = _welch(renders["R3'"], renders["old R2"])
    assert not test.passed and test.fraction_rejected > 10 * INDEPENDENT_MAX_REJECTED, test.verdict


def test03_phong_image_equals_r0_within_noise(renders):
    test = _welch(renders["R0"], renders["P"])
    assert test.passed and test.n_tests > 1000, test.verdict
    assert _step(renders["P"], renders["R0"])["within"]
    wrong = _welch(renders["R0"], renders["old P"])
    assert not wrong.passed and wrong.fraction_rejected > 10 * INDEPENDENT_MAX_REJECTED
    # and the quads differ from each other: each setting changes the image
    y = renders["R3"].m1_xyz[..., 1]
    h, w = y.shape
    quads = [
        y[r * h // 2 + 4 : (r + 1) * h // 2 - 4, c * w // 3 + 4 : (c + 1) * w // 3 - 4]
        for r in (0, 1)
        for c in (0, 1, 2)
    ]
    assert len({round(float(q.mean()), 3) for q in quads}) == 6


# ----------------------------------------------------------------------------
# The film filter: every render uses the box filter; any other is refused
# ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "file, element, feature",
    [
        ("tiles_gaussian.xml", "<film type='hdrfilm'>", "Mitsuba's default gaussian"),
        ("tiles_tent.xml", "<rfilter type='tent'>", "a tent reconstruction filter"),
    ],
)
def test04_a_film_filter_other_than_box_is_refused_then_shared(tiles, file, element, feature):
    with pytest.raises(ApproximationError) as info:
        import_xml(DATA / file)
    text = str(info.value)
    assert text.startswith(f"{DATA / file}:") and element in text and feature in text
    assert "--approximate" in text and "\n" not in text
    (approximation,) = info.value.approximations
    result = import_xml(DATA / file, approximate=True)
    assert result.approximations == (approximation,)
    assert isinstance(approximation, Approximation) and "box filter" in approximation.instead
    scene = _scene(result)
    # what every render is given is the box-filtered scene's, to the last number
    same = copy.deepcopy(result.document)
    for key in ("name", "description"):
        same[key] = tiles.document[key]
    assert same == tiles.document
    (row,) = [r for r in result.rows if "import approximation" in r.note]
    assert row.source == approximation.source and row.status == "approximated"
    assert scene.approximations == () and result.approximations  # parse_scene alone: no origin


# ----------------------------------------------------------------------------
# Every other kind of approximation: refused, then accepted and shared
# ----------------------------------------------------------------------------

_SENSOR = """
    <sensor type="{sensor}">{lens}
        <transform name="to_world"><lookat origin="0 0 5" target="0 0 0" up="0 1 0"/></transform>
        <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/>
            <rfilter type="box"/></film>
    </sensor>
"""
_LIGHT = '<emitter type="point"><point name="position" value="0 3 3"/></emitter>'
_TEX = '<texture type="bitmap" name="{name}"><string name="filename" value="tiles.png"/>{extra}</texture>'


def _bitmap(name, extra=""):
    return _TEX.format(name=name, extra=extra)


def _sphere(bsdf, inner):
    return f'<shape type="sphere"><bsdf type="{bsdf}">{inner}</bsdf></shape>'


# (id, scene body, the feature's words, a check of the accepted import's document or None)
KINDS = [
    (
        "bitmap-raw",
        _sphere("diffuse", _bitmap("reflectance", "<boolean name='raw' value='true'/>")),
        "raw True",
        lambda m: "raw" not in m["kd"] and "raw" not in m["physical"]["reflectance"],
    ),
    (
        "bitmap-format",
        _sphere("diffuse", _bitmap("reflectance", "<string name='format' value='variant'/>")),
        "format 'variant'",
        lambda m: "format" not in m["physical"]["reflectance"],
    ),
    (
        "texture-in-alpha",
        _sphere("roughconductor", _bitmap("alpha")),
        "alpha is a bitmap texture",
        lambda m: isinstance(m["physical"]["alpha"], float),
    ),
    (
        "texture-in-checkerboard",
        '<shape type="sphere"><bsdf type="diffuse"><texture type="checkerboard" name="reflectance">'
        f"{_bitmap('color0')}</texture></bsdf></shape>",
        "color0 is a bitmap texture",
        lambda m: m["physical"]["reflectance"]["color0"]["type"] == "rgb",
    ),
    (
        "reflectance-above-1",
        # Mitsuba refuses an RGB reflectance above 1 but takes a float or a spectrum
        _sphere("diffuse", '<float name="reflectance" value="1.2"/>'),
        "reflectance 1.2 outside [0, 1]",
        lambda m: (
            m["kd"] == 1.0
            and m["physical"]["reflectance"] == {"type": "rgb", "value": [1.0, 1.0, 1.0]}
        ),
    ),
    (
        "coloured-transmittance",
        '<shape type="sphere"><bsdf type="dielectric">'
        '<rgb name="specular_transmittance" value="0.9 0.6 0.3"/></bsdf></shape>',
        "a coloured specular_transmittance",
        lambda m: m["physical"]["specular_transmittance"]["value"] == [pytest.approx(0.6)] * 3,
    ),
    (
        "reflecting-area-light",
        '<shape type="rectangle"><emitter type="area"/>'
        '<bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf></shape>',
        "an area light whose surface also reflects light",
        None,
    ),
    (
        "area-light-without-bsdf",
        '<shape type="rectangle"><emitter type="area"/></shape>',
        "an area light without a <bsdf>",
        None,
    ),
    (
        "textured-emission",
        f'<shape type="rectangle"><emitter type="area">{_bitmap("radiance")}</emitter>'
        '<bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf></shape>',
        "radiance is a bitmap texture",
        None,
    ),
    (
        "spot-cutoff-above-90",
        '<emitter type="spot"><float name="cutoff_angle" value="120"/></emitter>',
        "cutoff_angle 120",
        None,
    ),
    (
        "inward-sphere-light",
        '<shape type="sphere"><boolean name="flip_normals" value="true"/><emitter type="area"/>'
        '<bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf></shape>',
        "a sphere light that emits inward",
        None,
    ),
    (
        "hide-emitters",
        '<integrator type="path"><boolean name="hide_emitters" value="true"/></integrator>',
        "hide_emitters",
        None,
    ),
    ("other-integrator", '<integrator type="ptracer"/>', "a ptracer integrator", None),
]


def _kind_scene(tmp_path, body, sensor="perspective", lens='<float name="fov" value="40"/>'):
    shutil.copy(DATA / "textures" / "tiles.png", tmp_path / "tiles.png")
    path = tmp_path / "scene.xml"
    path.write_text(
        f'<scene version="3.0.0">{_SENSOR.format(sensor=sensor, lens=lens)}{_LIGHT}{body}</scene>'
    )
    return path


@pytest.mark.parametrize("body, feature, check", [pytest.param(*k[1:], id=k[0]) for k in KINDS])
def test05_each_approximation_is_refused_then_shared(tmp_path, body, feature, check):
    path = _kind_scene(tmp_path, body)
    with pytest.raises(ApproximationError) as info:
        import_xml(path)
    assert feature in str(info.value) and str(path) in str(info.value)
    result = import_xml(path, approximate=True)
    assert [a.feature for a in result.approximations] == [
        a.feature for a in info.value.approximations
    ]
    if check is not None:
        (material,) = [m for m in result.document["materials"].values()]
        assert check(material), material
    parse_scene(result.document, path=path, meshes=result.meshes)  # the loader accepts it


@pytest.mark.parametrize(
    "sensor, lens, feature",
    [
        (
            "thinlens",
            '<float name="fov" value="40"/><float name="aperture_radius" value="0.1"/>',
            "a thin lens",
        ),
        (
            "perspective",
            '<float name="fov" value="40"/><float name="principal_point_offset_x" value="0.1"/>',
            "principal_point_offset_x",
        ),
    ],
)
def test06_camera_approximations(tmp_path, sensor, lens, feature):
    path = _kind_scene(tmp_path, "", sensor=sensor, lens=lens)
    with pytest.raises(ApproximationError, match=feature):
        import_xml(path)
    assert import_xml(path, approximate=True).approximations[0].feature.startswith(feature)


def test07_what_changes_only_the_noise_is_a_warning(tmp_path):
    """Another sampler, rr_depth, a volumetric path tracer: the same expected image."""
    path = _kind_scene(
        tmp_path, '<integrator type="volpath"><integer name="rr_depth" value="3"/></integrator>'
    )
    result = import_xml(path)
    assert result.approximations == ()
    warnings = " ".join(result.warnings)
    assert "volpath" in warnings and "rr_depth 3" in warnings


# ----------------------------------------------------------------------------
# The scene lists what was accepted; the command line says --approximate
# ----------------------------------------------------------------------------


def test08_scene_lists_the_accepted_approximations():
    from compare.scene import load_scene, read_document

    path = DATA / "tiles_tent.xml"
    with pytest.raises(SceneError, match="a tent reconstruction filter"):
        load_scene(path)
    scene = read_document(path, LoadOptions(approximate=True)).parse()
    (approximation,) = scene.approximations
    assert approximation.element == "<rfilter type='tent'>"
    assert str(approximation) in scene.warnings[0] or any(
        approximation.feature in w for w in scene.warnings
    )
    assert load_scene(TILES).approximations == ()


def test09_command_line(capsys):
    from compare.cli import main

    path = str(DATA / "tiles_gaussian.xml")
    assert main(["check", path]) == 2
    err = capsys.readouterr().err
    assert "tiles_gaussian.xml:15: <film type='hdrfilm'>: import approximation" in err
    assert main(["check", path, "--approximate"]) == 0
    out = capsys.readouterr().out
    assert "ok" in out and "import approximation" in out
