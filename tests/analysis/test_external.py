"""Images rendered elsewhere, validated against R0 at the pixel centres
(compare.analysis.external, ``validate --test-image`` / ``--external``).

The three.js cases run the harness (tests/external: Node.js, Chromium and the
pinned npm packages, installed by ``scripts/setup.sh --test``); they fail with
the harness's reason where it cannot run, never skip.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest

from compare.analysis.external import (
    ExternalValidation,
    external_reference,
    not_applicable,
    snapping_bound,
    validate_external,
    validate_image,
)
from compare.io.exr import write_exr
from compare.render.ladder import r0_at_pixel_centres
from compare.render.phong import PhongOptions, render_phong
from compare.scene import load_scene, parse_scene
from tests.conftest import SCENES
from tests.helpers import run_cli


def _write_pfm(path, image):
    """A PFM (little-endian, rows from the bottom) of ``image`` (H, W, 3)."""
    h, w, _ = image.shape
    data = np.ascontiguousarray(np.asarray(image, "<f4")[::-1]).tobytes()
    path.write_bytes(f"PF\n{w} {h}\n-1.0\n".encode() + data)


@pytest.fixture(scope="module")
def plane():
    return load_scene(SCENES / "lambert_plane.toml")


@pytest.fixture(scope="module")
def plane_reference(plane):
    return external_reference(plane)[0]


def test_snapping_bound_of_a_ramp_and_a_spike():
    """A ramp of slope s per pixel: s / 32 everywhere (the 1/32 pixel of a
    4-bit sub-pixel grid); a spike of 1: 1/32 per axis where the pixel's 3 x 3
    neighbourhood holds a step."""
    ramp = np.tile(np.arange(7.0) * 0.5, (5, 1))[..., None]
    np.testing.assert_allclose(snapping_bound(ramp), 0.5 / 32)
    spike = np.zeros((5, 5, 1))
    spike[2, 2] = 1.0
    b = snapping_bound(spike)[..., 0] * 32
    assert b[2, 2] == 2.0 and b[0, 0] == 0.0 and b[1, 1] == 2.0


def test_r0_at_pixel_centres_is_the_normalized_phong_there(plane):
    """R0 evaluated once per pixel centre draws no random number on a scene of
    point lights (the same bits twice), and equals the Phong renderer's
    normalized variant at the same rays to float precision."""
    a = r0_at_pixel_centres(plane).image
    assert np.array_equal(a, r0_at_pixel_centres(plane).image)
    options = PhongOptions(model="normalized", shadows="hard", area_lights="center", ambient="off")
    b = render_phong(plane, options, pixel_centers=True).image
    np.testing.assert_allclose(a, b, rtol=2e-6, atol=1e-7)


def test_the_reference_passes_and_two_percent_fails(plane, plane_reference):
    """R0's own image passes with every lit pixel compared; 1.02 times it fails
    at nearly every unit, and the worst is named (pixel, channel, values)."""
    ok = validate_image(plane, plane_reference, renderer="R0 itself")
    assert ok.passed and ok.failing == 0 and ok.compared > 5000, ok.verdict
    assert set(ok.left_out) == {"see no surface or an emitter", "lie on a silhouette"}
    bad = validate_image(plane, 1.02 * plane_reference, renderer="2 % bright")
    assert bad.passed is False and bad.failing > 0.9 * 3 * bad.compared
    assert "worst at pixel" in bad.verdict and bad.worst["test"] > bad.worst["reference"]
    # and by a little less than the relative tolerance: still a pass
    near = validate_image(plane, plane_reference * (1 + 5e-6), renderer="float rounding")
    assert near.passed, near.verdict


def test_bad_images_are_refused(plane, plane_reference):
    with pytest.raises(ValueError, match="the scene needs"):
        validate_image(plane, plane_reference[:-1], renderer="short")
    broken = plane_reference.copy()
    broken[3, 4, 1] = np.nan
    with pytest.raises(ValueError, match="NaN or inf in 1 pixel"):
        validate_image(plane, broken, renderer="nan")


@pytest.mark.parametrize(
    "scene, model, expected",
    [
        ("validation/alpha_sphere.toml", "lambert", "transparent"),
        ("validation/specular_spheres.toml", "lambert", "specular lobe"),
        ("validation/specular_spheres.toml", "phong", None),
        ("spot_light.toml", "phong", "ambient"),
        ("lambert_plane.toml", "lambert", None),
    ],
)
def test_what_a_scene_can_validate(scene, model, expected):
    why = not_applicable(load_scene(SCENES / scene), model=model)
    assert (why is None) if expected is None else (expected in why), why


def test_validate_test_image_on_the_command_line(tmp_path, plane_reference):
    """``validate SCENE --test-image FILE``: exit 0 on R0's image (EXR and
    PFM), 1 on a 2 % brighter one, 2 on an image of the wrong size or kind."""
    scene = SCENES / "lambert_plane.toml"
    good = tmp_path / "good.exr"
    write_exr(good, plane_reference)
    rc, out, err = run_cli(["validate", scene, "--test-image", good])
    assert rc == 0 and "PASS" in out, err
    pfm = tmp_path / "good.pfm"
    _write_pfm(pfm, plane_reference)
    assert run_cli(["validate", scene, "--test-image", pfm])[0] == 0
    bright = tmp_path / "bright.pfm"
    _write_pfm(bright, 1.02 * plane_reference)
    rc, out, err = run_cli(["validate", scene, "--test-image", bright])
    assert rc == 1 and "FAIL" in out and "validation FAILED for: lambert_plane" in err
    small = tmp_path / "small.pfm"
    _write_pfm(small, plane_reference[:10, :10])
    rc, _, err = run_cli(["validate", scene, "--test-image", small])
    assert rc == 2 and "the scene needs (96, 96, 3)" in err and "Traceback" not in err
    png = tmp_path / "image.tif"
    png.write_bytes(b"II*\x00")
    rc, _, err = run_cli(["validate", scene, "--test-image", png])
    assert rc == 2 and "OpenEXR (.exr), PFM (.pfm) or a 16-bit PNG" in err


def _write_png16(path, image, scale):
    import png

    codes = np.clip(np.rint(np.asarray(image, np.float64) / scale * 65535), 0, 65535)
    h, w, _ = image.shape
    rows = codes.astype(np.uint16).reshape(h, w * 3)
    with open(path, "wb") as f:
        png.Writer(w, h, greyscale=False, bitdepth=16).write(f, rows.tolist())


def test_a_16_bit_png_is_linear_at_its_stated_scale(tmp_path, plane_reference):
    """A 16-bit PNG holds linear radiance at ``--png-scale`` (code 65535); its
    rounding (half a step) enters the tolerance: R0 quantised passes, 2 %
    brighter fails, the same image read at the wrong scale fails, and an 8-bit
    PNG is refused (exit 2)."""
    from PIL import Image

    scene = SCENES / "lambert_plane.toml"
    scale = 1.25 * float(plane_reference.max())
    good = tmp_path / "good.png"
    _write_png16(good, plane_reference, scale)
    rc, out, err = run_cli(["validate", scene, "--test-image", good, "--png-scale", repr(scale)])
    assert rc == 0 and "half the image's quantum" in out, out + err
    bright = tmp_path / "bright.png"
    _write_png16(bright, 1.02 * plane_reference, scale)
    assert run_cli(["validate", scene, "--test-image", bright, "--png-scale", repr(scale)])[0] == 1
    assert run_cli(["validate", scene, "--test-image", good])[0] == 1  # read at scale 1
    eight = tmp_path / "eight.png"
    Image.fromarray(np.zeros((96, 96, 3), np.uint8)).save(eight)
    rc, _, err = run_cli(["validate", scene, "--test-image", eight])
    assert rc == 2 and "a 8-bit PNG with 3 channel(s)" in err, err


def _script(tmp_path, body: str):
    path = tmp_path / "renderer.py"
    path.write_text(body)
    return f"{sys.executable} {path} {{scene}} {{out}}.pfm"


def test_validate_external_command_faults(tmp_path):
    """A renderer command's wrong output is bad input (exit 2, the reason):
    an image of the wrong size, a failing command, one that runs too long."""
    scene = SCENES / "lambert_plane.toml"
    small = _script(
        tmp_path,
        "import sys\nopen(sys.argv[2], 'wb').write(b'PF\\n2 2\\n-1.0\\n' + bytes(48))\n",
    )
    rc, _, err = run_cli(["validate", scene, "--external", small])
    assert rc == 2 and "2 x 2 pixels; the scene's camera is 96 x 96" in err, err
    failing = _script(tmp_path, "import sys\nsys.exit('no GPU here')\n")
    rc, _, err = run_cli(["validate", scene, "--external", failing])
    assert rc == 2 and "exited with status 1: no GPU here" in err, err
    slow = _script(tmp_path, "import time\ntime.sleep(30)\n")
    rc, _, err = run_cli(["validate", scene, "--external", slow, "--timeout", "1"])
    assert rc == 2 and "no image after 1 s" in err, err
    rc, _, err = run_cli(["validate", scene, "--external", "true {scene}"])
    assert rc == 2 and "must name {scene} and {out}" in err


@pytest.mark.slow
def test_threejs_lambert_passes_and_its_faults_fail():
    """three.js's MeshLambertMaterial equals R0 at the pixel centres on the
    Lambertian validation scenes it can take (within the stated tolerance);
    the harness with its lights 2 % too bright, or without BRDF_Lambert's 1/pi,
    is rejected."""
    scenes = [
        load_scene(SCENES / n) for n in ("lambert_plane.toml", "validation/sphere_light.toml")
    ]
    results = validate_external(scenes, "threejs-lambert")
    assert all(r.passed for r in results), [r.verdict for r in results]
    for fault in ("intensity+2%", "no-1/pi"):
        wrong = validate_external(scenes[:1], "threejs-lambert", fault=fault)[0]
        assert wrong.passed is False and wrong.failing > 0.5 * 3 * wrong.compared, wrong.verdict


_SPOT = """
description = "A Lambertian floor under a spot light with a wide band (beam 15, cutoff 40 degrees)."
[camera]
origin = [0.0, 3.0, 3.0]
target = [0.0, 0.0, 0.0]
fov = 60
width = 64
height = 48
[render]
spp = 4
[materials.floor]
kd = 0.7
[[shapes]]
type = "rectangle"
material = "floor"
size = 8.0
transform = [{ rotate = { axis = [1, 0, 0], angle = -90 } }]
[[lights]]
type = "spot"
position = [0.0, 2.0, 0.0]
target = [0.0, 0.0, 0.0]
intensity = 10.0
cutoff_angle = 40
beam_width = 15
"""


@pytest.mark.slow
def test_threejs_spot_differs_in_the_band_only(tmp_path):
    """three.js's spot falls off as a smoothstep in cos(angle), the project's
    (Mitsuba's) linearly in the angle: the validation fails, and the worst
    pixel lies in the band between the beam width and the cutoff."""
    import tomllib

    path = tmp_path / "spot.toml"
    path.write_text(_SPOT)
    scene = parse_scene(tomllib.loads(_SPOT), path=path)
    result = validate_external([scene], "threejs-lambert")[0]
    assert isinstance(result, ExternalValidation) and result.passed is False, result.verdict
    # the worst pixel's point on the floor, seen from the spot: inside the band
    w = result.worst
    cam = scene.camera
    aspect = cam.width / cam.height
    assert cam.fov_axis == "y"  # the scene format's default
    tan_y = np.tan(np.radians(cam.fov) / 2)
    # (the scene is symmetric about x = 0: the sign of x does not change the angle)
    x = (2 * (w["x"] + 0.5) / cam.width - 1) * tan_y * aspect
    y = (1 - 2 * (w["y"] + 0.5) / cam.height) * tan_y
    origin, target = np.array(cam.origin), np.array(cam.target)
    forward = (target - origin) / np.linalg.norm(target - origin)
    right = np.cross(forward, [0.0, 1.0, 0.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    d = forward + x * right + y * up
    hit = origin + d * (-origin[1] / d[1])  # the floor y = 0
    to_hit = hit - np.array([0.0, 2.0, 0.0])
    angle = np.degrees(np.arccos(-to_hit[1] / np.linalg.norm(to_hit)))
    assert 15.0 < angle < 40.0, angle


# ----------------------------------------------------------------------------
# An outside image as a variant of the comparison (compare --test / --external)


def test_an_outside_image_is_a_variant_with_its_own_attribution(tmp_path):
    """An image rendered elsewhere gets every metric and an attribution of its
    own error X - R4: X - P (its renderer against the classic image) first,
    then P's steps; the shares add up to 1."""
    from compare.analysis.comparison import compare_scaled_scene
    from compare.analysis.quality import resolve_quality, scaled_scene
    from compare.render.cache import Cache

    q = resolve_quality("tiny")
    scene = scaled_scene(load_scene(SCENES / "lambert_plane.toml"), q)
    options = PhongOptions()
    x = 1.1 * render_phong(scene, options, pixel_centers=True).image  # a renderer 10 % bright
    c = compare_scaled_scene(scene, q, cache=Cache(enabled=False), external={"mine": x})
    key = "external-mine"
    assert key in c.metrics and c.metrics[key]["energy_ratio"].value > 1.05
    a = c.external_attributions[key]
    assert a.split == "X" and a.steps[0].key == "renderer" and a.steps[0].definition == "X - P"
    assert sum(s.share for s in a.steps) == pytest.approx(1.0, abs=1e-9)
    assert a.largest().key == "renderer"
    with pytest.raises(ValueError, match="needs"):
        compare_scaled_scene(scene, q, cache=Cache(enabled=False), external={"bad": x[:-1]})


def test_compare_test_and_external_on_the_command_line(tmp_path):
    """``compare SCENE --test NAME=FILE`` and ``--external``: the variant's row
    and its attribution in the printout; a wrong size or a second scene is
    exit 2 with the reason."""
    from compare.analysis.quality import resolve_quality, scaled_scene

    scene_path = SCENES / "lambert_plane.toml"
    scene = scaled_scene(load_scene(scene_path), resolve_quality("tiny"))
    image = render_phong(scene, PhongOptions(), pixel_centers=True).image
    good = tmp_path / "mine.pfm"
    _write_pfm(good, image)
    base = ["compare", scene_path, "--quality", "tiny", "--quiet"]
    rc, out, err = run_cli([*base, "--test", f"mine={good}"])
    assert rc == 0, err
    assert "mine (rendered elsewhere)" in out and "total (X - R4)" in out
    _write_pfm(tmp_path / "small.pfm", image[:-2])
    rc, _, err = run_cli([*base, "--test", f"mine={tmp_path / 'small.pfm'}"])
    assert rc == 2 and "the scene's camera is 24 x 24" in err, err
    two = ["compare", scene_path, SCENES / "lambert_sphere.toml", "--quality", "tiny"]
    rc, _, err = run_cli([*two, "--quiet", "--test", f"mine={good}"])
    assert rc == 2 and "exactly one scene" in err
    rc, _, err = run_cli([*base, "--test", "no equals sign"])
    assert rc == 2 and "NAME=FILE" in err


@pytest.mark.slow
def test_compare_external_threejs_phong():
    """three.js's Phong against the path tracer, next to the lecture's: the
    variant row and its attribution, whose first step is its renderer."""
    rc, out, err = run_cli(
        ["compare", SCENES / "lambert_plane.toml", "--quality", "tiny", "--quiet"]
        + ["--external", "threejs-phong"]
    )
    assert rc == 0, err
    assert "threejs-phong (rendered elsewhere)" in out and "renderer vs classic Phong" in out


@pytest.mark.slow
def test_report_external_puts_the_variant_on_the_page(tmp_path, monkeypatch):
    """``report --external``: the page shows the outside image among the
    variants and its own attribution table (X - P first)."""
    monkeypatch.setenv("LIGHTING_COMPARE_CACHE", str(tmp_path / "cache"))
    out = tmp_path / "report"
    rc, _, err = run_cli(
        ["report", SCENES / "lambert_plane.toml", "--quality", "tiny", "--quiet"]
        + ["--external", "threejs-lambert", "--out", out]
    )
    assert rc == 0, err
    page = (out / "lambert_plane" / "index.html").read_text()
    assert "threejs-lambert (rendered elsewhere)" in page and "<code>X - P</code>" in page
    assert (out / "lambert_plane" / "images" / "external-threejs-lambert.exr").exists()


def test_an_environment_map_is_exported_as_its_lights():
    """An outside renderer gets an environment map as the classic Phong image
    has it: its 16 median-cut directional lights, whose irradiances add up to
    the map's (the median cut keeps the power); other scenes are unchanged."""
    from compare.analysis.external import lights_for_export
    from compare.render.environment import environment_lights

    studio = load_scene(SCENES / "studio_spheres.toml")
    out = lights_for_export(studio)
    assert not out.lights_of("envmap") and len(out.lights_of("directional")) == 16
    total = np.sum([d.irradiance for d in out.lights_of("directional")], axis=0)
    expected = np.sum(
        [s.irradiance for s in environment_lights(studio.lights_of("envmap")[0])], axis=0
    )
    np.testing.assert_allclose(total, expected, rtol=1e-12)
    plane = load_scene(SCENES / "lambert_plane.toml")
    assert lights_for_export(plane) is plane


@pytest.mark.slow
def test_threejs_ambient_on_a_textured_floor_with_ka_zero():
    """obj_table's checker floor has a kd texture and Ka 0: three.js's
    AmbientLight would add Ia times the texel; the harness drops it for that
    material, so its mean radiance equals the Phong renderer's (normalized,
    no shadows, the scene's ambient) on the floor's pixels."""
    from compare.analysis.external import ExternalRenderer
    from compare.render.compile import compile_scene
    from compare.render.probe import shape_at_pixels
    from compare.scene.export_gltf import tessellated_scene

    scene = load_scene(SCENES / "obj_table" / "obj_table.obj")
    with ExternalRenderer("threejs-lambert") as outside:
        x = outside.render(scene)
    t = tessellated_scene(scene)
    options = PhongOptions(model="normalized", shadows="none")
    p = render_phong(t, options, pixel_centers=True).image
    ids = shape_at_pixels(compile_scene(t, materials="phong", area_lights="center"))
    floor = ids == next(k for k, s in enumerate(t.shapes) if s.material == "checker")
    assert float(x[floor].mean()) == pytest.approx(float(p[floor].mean()), rel=2e-3)


def test_no_shadows_leaves_the_shadowed_pixels_out(tmp_path):
    """``validate --test-image FILE --no-shadows``: R0 drawn without shadows
    (the Phong renderer's normalized variant, shadows none, at the pixel
    centres) fails without the option, where the sphere shadows the floor, and
    passes with it: those pixels are left out and counted."""
    scene_path = SCENES / "lambert_sphere.toml"
    scene = load_scene(scene_path)
    from compare.scene.export_gltf import tessellated_scene

    options = PhongOptions(model="normalized", shadows="none", area_lights="center", ambient="off")
    image = render_phong(tessellated_scene(scene), options, pixel_centers=True).image
    path = tmp_path / "unshadowed.pfm"
    _write_pfm(path, image)
    rc, out, _ = run_cli(["validate", scene_path, "--test-image", path])
    assert rc == 1 and "FAIL" in out
    rc, out, err = run_cli(["validate", scene_path, "--test-image", path, "--no-shadows"])
    assert rc == 0 and "are in a shadow (the renderer draws none)" in out, out + err


@pytest.mark.slow
def test_validate_external_on_the_command_line():
    """``validate --external threejs-lambert`` passes on lambert_plane and,
    with ``--harness-fault intensity+2%``, exits 1; ``--external threejs-phong``
    fails on lambert_sphere (three.js's Fresnel term reflects at grazing angles
    even with a black specular)."""
    plane = SCENES / "lambert_plane.toml"
    rc, out, err = run_cli(["validate", plane, "--external", "threejs-lambert"])
    assert rc == 0 and "lambert_plane (threejs-lambert): PASS" in out, out + err
    rc, out, _ = run_cli(
        ["validate", plane, "--external", "threejs-lambert", "--harness-fault", "intensity+2%"]
    )
    assert rc == 1 and "FAIL" in out
    rc, out, _ = run_cli(
        ["validate", SCENES / "lambert_sphere.toml", "--external", "threejs-phong"]
    )
    assert rc == 1 and "lambert_sphere (threejs-phong): FAIL" in out
    rc, _, err = run_cli(["validate", plane, "--harness-fault", "no-1/pi"])
    assert rc == 2 and "--harness-fault needs --external" in err
    rc, _, err = run_cli(["validate", plane, "--no-shadows"])
    assert rc == 2 and "--no-shadows needs --test-image" in err
