"""Imported Mitsuba XML renders as Mitsuba renders the file itself.

Every scene in ``data/xml_render/`` (tiny: 32 x 24 pixels, box filter) is
rendered twice through :func:`~compare.render.passes.run_moment`, with the
same integrator (``path``, or ``volpath`` where a material lets light
through, as the ladder does), spp and seed:

ours    ``load_scene(xml)`` -> ``compile_scene(scene, materials="physical")``:
        rung R3's Mitsuba scene, the user's BSDFs exactly as written;
theirs  ``mi.load_file(xml, **params)``.

The scenes avoid what the importer documents as a difference (its mapping
table): emitter shapes carry a black BSDF (the project's area lights are
black), every film has a box filter and an ``rgb`` pixel format.

Kinds of case (:class:`Case`):

``identical``  both scenes hold the same numbers and Mitsuba draws its
               random numbers in the same order: the images (and their XYZ
               moments) are bit-identical.
``rounding``   the same sample order, but some number of our scene differs
               from Mitsuba's in its last bit (each case names why, one
               cause per :data:`CAUSES` entry): Welch's test must pass, and
               a strict xfail asserts the identity the cause prevents.
``order``      Mitsuba draws other random numbers (its emitter order, the
               sampler's own seed, a light's surface parametrised otherwise):
               Welch's test must pass.

Welch's test is the project's (:func:`~compare.analysis.statistics.welch_test`)
as ``validate``'s ``independent`` test calls it: per pixel and XYZ channel,
variances no smaller than the moments' float32 resolution
(:func:`~compare.analysis.validation.resolved_variance`), Sidak-corrected to a
family-wise alpha of 0.01, passed when at most 0.25 % of the tests reject.
Every case also passes it against Mitsuba's render at an independent seed
(uncorrelated noise, where the test is calibrated). Deliberately wrong imports
(:data:`FAULTS`: the imported document edited, then ``parse_scene`` with the
import's meshes) must fail the same test at the same spp and seed (marked
``slow``: up to 256 spp; the whole file takes about 40 s on 2 cores).

An import approximation (compare.scene.import_xml) is refused without
``approximate=True``; accepted, R3 renders what the approximation says
(test09: bit for bit Mitsuba's render of the file so rewritten, and told
apart from the file as written), as every other render does.

Mitsuba's data repository's Cornell box (``examples/foreign/mitsuba_data_cbox``,
its area emitter attached by ``<ref>``, in RGB and with spectra) is test10:
R3 against Mitsuba's render of the file as its one approximation renders it,
and told apart from the file as written and from a wrong import.

Two importer bugs are strict xfails: a ``rotate`` about a non-unit axis
(Mitsuba's normals then differ from the project's) and a cylinder area light
(imported, then refused by the loader).
"""

from __future__ import annotations

import copy
import functools
import json
import shutil
import struct
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import pytest

from compare import backend
from compare.analysis.validation import (
    INDEPENDENT_MAX_REJECTED,
    independent_seed,
    independent_test,
    resolved_variance,
)
from compare.render.compile import compile_scene
from compare.render.integrators import mitsuba_integrator
from compare.render.passes import run_moment
from compare.scene.import_xml import import_xml
from compare.scene.load import LoadOptions, load_scene, parse_scene

DATA = Path(__file__).resolve().parent / "data" / "xml_render"
SPP = 64
SEED = 11

# Why a ``rounding`` case is not bit-identical (each checked by experiment:
# with the named step done Mitsuba's way the case renders bit-identically).
NORMALS_RENORMALISED = (
    "import_xml re-normalises the vertex normals Mitsuba loaded (float32) and "
    "compile_scene's in-memory mesh re-normalises them again (float64): "
    "1-ulp changes to Mitsuba's normals"
)
DIRECTION_NORMALISED = (
    "the project normalises a directional light's direction in double; "
    "Mitsuba's directional normalises the file's vector in float32 "
    "(1-ulp difference)"
)
CAUSES = (NORMALS_RENORMALISED, DIRECTION_NORMALISED)


@dataclass(frozen=True)
class Case:
    """One render comparison: ``file`` in :data:`DATA` with ``params``
    (``$name`` values, strings); ``kind`` and ``why`` (module docstring)."""

    name: str
    file: str
    params: tuple = ()
    kind: str = "identical"
    why: str = ""

    def param(self):
        return pytest.param(self, id=self.name)


CASES = (
    # include, default + $param, ref (bare and named), nested objects
    Case("structure", "structure.xml"),
    Case(
        "structure-params",
        "structure.xml",
        (("reflectance", "0.2 0.8 0.3"), ("intensity", "20"), ("radius", "0.5")),
    ),
    # every fov_axis on a landscape and a portrait film, and focal_length
    *(
        Case(
            f"fov-{axis}-{w}x{h}",
            "fov.xml",
            (("axis", axis), ("width", str(w)), ("height", str(h))),
        )
        for axis in ("x", "y", "smaller", "larger", "diagonal")
        for w, h in ((32, 24), (24, 32))
    ),
    Case("focal-35mm", "focal.xml", (("focal", "35mm"),)),
    Case(
        "focal-20mm-portrait", "focal.xml", (("focal", "20mm"), ("width", "24"), ("height", "32"))
    ),
    # emitters
    Case("point", "emit_point.xml"),
    Case("point-to_world", "emit_point_to_world.xml"),
    Case("area-rectangle", "emit_area_rectangle.xml"),
    Case("constant", "emit_constant.xml"),
    # BSDFs: opaque (path) and transparent (volpath)
    Case("bsdfs", "bsdfs.xml"),
    Case("glass", "glass.xml"),
    # to_world from each step, the analytic shapes, the meshes
    Case("transforms", "transforms.xml"),
    Case("shapes", "shapes.xml"),
    Case("sphere-center-radius", "sphere_center.xml"),
    Case("meshes", "meshes.xml", kind="rounding", why=NORMALS_RENORMALISED),
    Case("area-mesh", "emit_area_mesh.xml", kind="rounding", why=NORMALS_RENORMALISED),
    Case("camera-lookat", "camera.xml"),
    Case("spot", "emit_spot.xml"),
    Case("envmap", "emit_envmap.xml"),
    Case("directional", "emit_directional.xml", kind="rounding", why=DIRECTION_NORMALISED),
    # other random numbers, by construction
    Case(
        "camera-sampler-seed",
        "camera.xml",
        (("seed", "5"),),
        kind="order",
        why="Mitsuba adds the sampler's own seed (5) to the seed it renders with; compile_scene's "
        "sampler has none (the project passes render.seed to run_moment instead)",
    ),
    Case(
        "all-emitters",
        "emit_all.xml",
        kind="order",
        why="mi.load_file lists a shape's area emitter after the standalone emitters, "
        "compile_scene keeps the document's order: emitter sampling picks other lights",
    ),
    Case(
        "area-turned",
        "emit_area_turned.xml",
        kind="order",
        why="the flipped rectangle and the mirrored disk are imported as turned surfaces (a half "
        "turn, a v flip): the same lights, their points sampled from other (u, v)",
    ),
)
assert all((c.kind == "identical") == (not c.why) for c in CASES)
assert all(c.why in CAUSES for c in CASES if c.kind == "rounding")


# ----------------------------------------------------------------------------
# Rendering both ways (cached: every render is used by several tests)
# ----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def mi():
    return backend.mitsuba()


def _integrator(scene) -> dict:
    return mitsuba_integrator("path", scene)  # rung R3's, for both renders


def _render(mi_scene, integrator: dict, spp: int, seed: int):
    return run_moment(mi_scene, integrator, spp=spp, seed=seed).render({"integrator": integrator})


@functools.lru_cache(maxsize=None)
def _scene(file: str, params: tuple):
    return load_scene(DATA / file, LoadOptions(params=params))


@functools.lru_cache(maxsize=None)
def _ours(file: str, params: tuple, spp: int, seed: int):
    scene = _scene(file, params)
    return _render(
        compile_scene(scene, materials="physical").mi_scene, _integrator(scene), spp, seed
    )


@functools.lru_cache(maxsize=None)
def _mitsuba_scene(file: str, params: tuple):
    return backend.mitsuba().load_file(str(DATA / file), **dict(params))


@functools.lru_cache(maxsize=None)
def _theirs(file: str, params: tuple, spp: int, seed: int, integrator: str):
    return _render(_mitsuba_scene(file, params), json.loads(integrator), spp, seed)


def _pair(case: Case, *, spp: int = SPP, seed: int = SEED, their_seed: int | None = None):
    """(ours, theirs) renders of ``case``; Mitsuba's at ``their_seed`` if given."""
    ours = _ours(case.file, case.params, spp, seed)
    integrator = json.dumps(_integrator(_scene(case.file, case.params)))
    theirs = _theirs(
        case.file, case.params, spp, seed if their_seed is None else their_seed, integrator
    )
    return ours, theirs


def _welch(theirs, ours):
    """``validate``'s ``independent`` test of ``ours`` against ``theirs``."""
    return independent_test(theirs, ours)


def _identical(a, b) -> bool:
    return (
        np.array_equal(a.image, b.image)
        and np.array_equal(a.m1_xyz, b.m1_xyz)
        and np.array_equal(a.m2_xyz, b.m2_xyz)
    )


def _difference(a, b) -> str:
    d = np.abs(a.image.astype(np.float64) - b.image)
    return (
        f"{int((d > 0).any(axis=-1).sum())} of {d.shape[0] * d.shape[1]} pixels differ, "
        f"by at most {d.max():.3g} (means {a.image.mean():.6g} / {b.image.mean():.6g})"
    )


# ----------------------------------------------------------------------------
# The imported scene renders as Mitsuba renders the file
# ----------------------------------------------------------------------------


@pytest.mark.parametrize("case", [c.param() for c in CASES])
def test01_same_spp_and_seed_as_mitsuba(case):
    ours, theirs = _pair(case)
    assert np.isfinite(ours.image).all() and ours.image.max() > 0
    if case.kind == "identical":
        assert _identical(ours, theirs), _difference(ours, theirs)
    else:
        test = _welch(theirs, ours)
        assert test.passed, f"{case.why}: {test.verdict}"


@pytest.mark.parametrize("case", [c.param() for c in CASES])
def test02_welch_against_mitsuba_at_an_independent_seed(case):
    ours, theirs = _pair(case, their_seed=independent_seed(SEED))
    test = _welch(theirs, ours)
    assert test.passed and test.n_tests > 0, test.verdict


@pytest.mark.parametrize(
    "case",
    [
        pytest.param(c, id=c.name, marks=pytest.mark.xfail(strict=True, reason=c.why))
        for c in CASES
        if c.kind == "rounding"
    ],
)
def test03_rounding_cases_would_be_bit_identical(case):
    ours, theirs = _pair(case)
    assert _identical(ours, theirs), f"{case.why}: {_difference(ours, theirs)}"


def test04_parameters_reach_both_renderers(mi):
    """``$name`` parameters win over ``<default>``s on both sides (the
    identical renders above say they agree; here: they took effect)."""
    default, given = CASES[0], CASES[1]
    assert default.file == given.file and not default.params
    for side in (0, 1):
        assert not np.array_equal(_pair(default)[side].image, _pair(given)[side].image)
    scene = _scene(given.file, given.params)
    assert scene.lights[0].intensity == (20.0, 20.0, 20.0)
    spheres = [s for s in scene.shapes if s.type == "sphere"]
    assert [s.params["radius"] for s in spheres] == [0.5]
    # the default <reflectance> reaches an included file's BSDF, used by <ref> twice
    terracotta = scene.materials["terracotta"].physical["reflectance"]["value"]
    assert terracotta == [0.2, 0.8, 0.3]
    assert sum(s.material == "terracotta" for s in scene.shapes) == 2


# ----------------------------------------------------------------------------
# Deliberately wrong imports fail the same test
# ----------------------------------------------------------------------------


def _scale_radiance(doc):
    light = doc["lights"][0]
    assert light["type"] == "area"
    if isinstance(light["radiance"], dict):  # a spectrum table: its values and its RGB
        for key in ("values", "rgb"):
            light["radiance"][key] = (np.asarray(light["radiance"][key], float) * 1.1).tolist()
    else:
        light["radiance"] = (np.asarray(light["radiance"], dtype=float) * 1.1).tolist()


def _drop_lookat(doc):
    (shape,) = [s for s in doc["shapes"] if s["material"] == "looking"]
    del shape["transform"]


def _physical(material: str, key: str, value):
    def edit(doc):
        physical = doc["materials"][material]["physical"]
        assert key in physical
        physical[key] = value

    return edit


def _fov_axis_as_x(doc):
    assert doc["camera"]["fov_axis"] == "y"  # `smaller` on a landscape film
    doc["camera"]["fov_axis"] = "x"


def _spot_without_falloff(doc):
    light = doc["lights"][0]
    assert light["type"] == "spot" and light["beam_width"] < light["cutoff_angle"]
    light["beam_width"] = light["cutoff_angle"]


@dataclass(frozen=True)
class Fault:
    """A wrong import of ``file``: ``edit`` applied to the imported document."""

    name: str
    file: str
    edit: Callable
    params: tuple = ()
    spp: int = SPP


FAULTS = (
    Fault("area-radiance-x1.1", "emit_area_rectangle.xml", _scale_radiance, spp=256),
    Fault("lookat-step-dropped", "transforms.xml", _drop_lookat),
    Fault("conductor-Au-as-Ag", "bsdfs.xml", _physical("conductor", "material", "Ag"), spp=256),
    Fault(
        "roughplastic-alpha-0.25-as-0.6",
        "bsdfs.xml",
        _physical("roughplastic", "alpha", 0.6),
        spp=256,
    ),
    Fault("fov_axis-smaller-as-x", "fov.xml", _fov_axis_as_x, (("axis", "smaller"),)),
    Fault("spot-beam_width-as-cutoff", "emit_spot.xml", _spot_without_falloff),
)


@pytest.mark.slow
@pytest.mark.parametrize("fault", [pytest.param(f, id=f.name) for f in FAULTS])
def test05_a_wrong_import_fails_the_test(fault):
    case = Case(fault.name, fault.file, fault.params, kind="order", why="-")
    ours, theirs = _pair(case, spp=fault.spp)
    assert _welch(theirs, ours).passed, "the correct import must pass first"

    path = DATA / fault.file
    result = import_xml(path, dict(fault.params))
    doc = copy.deepcopy(result.document)
    fault.edit(doc)
    wrong = parse_scene(doc, path=path, meshes=result.meshes)
    assert _integrator(wrong) == _integrator(_scene(fault.file, fault.params))
    render = _render(
        compile_scene(wrong, materials="physical").mi_scene, _integrator(wrong), fault.spp, SEED
    )
    test = _welch(theirs, render)
    assert not test.passed, test.verdict
    assert test.fraction_rejected > 2 * INDEPENDENT_MAX_REJECTED, test.verdict


# ----------------------------------------------------------------------------
# Importer bugs found by rendering
# ----------------------------------------------------------------------------


@pytest.mark.xfail(
    strict=True,
    reason=(
        "import_xml keeps only the 4x4 matrix of <rotate> about a non-unit axis (row 'exact'); "
        "Mitsuba's rotate() stores the matrix's transpose as its inverse (a rotation's), so its "
        "cube normals differ from compile_scene's true inverse transpose: the shading differs"
    ),
)
def test06_rotation_about_a_non_unit_axis():
    case = Case(
        "rotate-unnormalised",
        "rotate_unnormalised.xml",
        kind="rounding",
        why="Mitsuba's rotate() about a non-unit axis",
    )
    ours, theirs = _pair(case)
    test = _welch(theirs, ours)
    assert test.passed, test.verdict


def test07_cylinder_area_light():
    """A cylinder light (found failing here: the project had no cylinder emitter;
    now its center lobes and samples come from a 64-facet side)."""
    case = Case("area-cylinder", "emit_area_cylinder.xml", kind="order", why="-")
    ours, theirs = _pair(case)
    test = _welch(theirs, ours)
    assert test.passed, test.verdict


# ----------------------------------------------------------------------------
# The serialized fixture (Mitsuba 3 reads .serialized but cannot write it)
# ----------------------------------------------------------------------------

TETRA_POSITIONS = np.array(
    [[0, 0.9, 0], [-0.7, -0.4, 0.5], [0.7, -0.4, 0.5], [0, -0.4, -0.7]], dtype="<f4"
)
TETRA_FACES = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 1], [1, 3, 2]], dtype="<u4")


def tetra_serialized() -> bytes:
    """How ``meshes/tetra.serialized`` was written: Mitsuba's format version 4,
    one single-precision mesh (flags 0x1000, no normals: Mitsuba computes
    them), its zlib stream, then the dictionary of offsets and the count."""
    body = (
        struct.pack("<I", 0x1000)
        + b"tetra\0"
        + struct.pack("<QQ", len(TETRA_POSITIONS), len(TETRA_FACES))
        + TETRA_POSITIONS.tobytes()
        + TETRA_FACES.tobytes()
    )
    return (
        struct.pack("<HH", 0x041C, 4)
        + zlib.compress(body, 9)
        + struct.pack("<Q", 0)
        + struct.pack("<I", 1)
    )


def test08_serialized_fixture_is_the_tetrahedron(mi):
    data = (DATA / "meshes" / "tetra.serialized").read_bytes()
    made = tetra_serialized()
    assert data[:4] == made[:4] and data[-12:] == made[-12:]
    assert zlib.decompress(data[4:-12]) == zlib.decompress(made[4:-12])
    mesh = mi.load_dict(
        {"type": "serialized", "filename": str(DATA / "meshes" / "tetra.serialized")}
    )
    params = mi.traverse(mesh)
    np.testing.assert_array_equal(
        np.asarray(params["vertex_positions"]).reshape(-1, 3), TETRA_POSITIONS
    )
    np.testing.assert_array_equal(np.asarray(params["faces"]).reshape(-1, 3), TETRA_FACES)


# ----------------------------------------------------------------------------
# Import approximations: R3 renders what every render does, not the file
# ----------------------------------------------------------------------------

APPROX = Path(__file__).resolve().parent / "data" / "xml_approx"


def _approximated(path: Path, spp: int = SPP, seed: int = SEED):
    """R3 of ``path`` imported with its approximations accepted."""
    result = import_xml(path, approximate=True)
    assert result.approximations, "the file must hold an import approximation"
    scene = parse_scene(result.document, path=path, meshes=result.meshes)
    return _render(
        compile_scene(scene, materials="physical").mi_scene, _integrator(scene), spp, seed
    )


@pytest.mark.parametrize(
    "file, as_rendered",
    [
        # a twosided of two faces: the front's BSDF on both (the back is seen)
        (DATA / "twosided_faces.xml", DATA / "twosided_front.xml"),
        # Mitsuba's default gaussian filter: the box filter
        (APPROX / "tiles_gaussian.xml", APPROX / "tiles.xml"),
    ],
    ids=["twosided-faces", "gaussian-filter"],
)
def test09_an_accepted_approximation_renders_as_it_says(file, as_rendered):
    """R3 of an accepted approximation is Mitsuba's render of the file as the
    approximation says it is rendered (bit for bit), and Welch's test tells it
    from Mitsuba's render of the file as written: the approximation is real,
    and it is the same in every render (R3 included), so no step carries it."""
    ours = _approximated(file)
    said = _render(
        backend.mitsuba().load_file(str(as_rendered)),
        _integrator(load_scene(as_rendered)),
        SPP,
        SEED,
    )
    assert _identical(ours, said), _difference(ours, said)
    written = _render(
        backend.mitsuba().load_file(str(file)),
        _integrator(load_scene(as_rendered)),
        SPP,
        independent_seed(SEED),
    )
    # (a gaussian-filtered render's moment variance is ~3x its true variance,
    # compare.render.compile: Welch's test is then conservative, and still rejects)
    test = _welch(written, ours)
    assert not test.passed, test.verdict


# ----------------------------------------------------------------------------
# Mitsuba's data repository's Cornell box (examples/foreign/mitsuba_data_cbox):
# the area emitter attached by <ref>, meshes found beside the top file
# ----------------------------------------------------------------------------

DATA_CBOX = Path(__file__).resolve().parents[2] / "examples" / "foreign" / "mitsuba_data_cbox"
#: 32 x 32 pixels (its `$res`); 256 spp, where the light's surface shows
CBOX_PARAMS = (("res", "32"), ("spp", "256"))
#: the luminaire's BSDF ('light') as each file writes it, and black
CBOX_LIGHT_BSDF = {
    "cbox-rgb.xml": ("bsdfs-rgb.xml", 'value="0.936461, 0.740433, 0.705267"', 'value="0"'),
    "cbox-spectral.xml": (
        "bsdfs-spectral.xml",
        'value="400:0.78, 500:0.78, 600:0.78, 700:0.78"',
        'value="0"',
    ),
}


def _cbox_as_rendered(tmp_path: Path, file: str) -> Path:
    """A copy of the data repository's Cornell box as its one import
    approximation renders it: the luminaire's surface black, only emitting."""
    copy_dir = tmp_path / "cbox"
    shutil.copytree(DATA_CBOX, copy_dir)
    fragment, written, black = CBOX_LIGHT_BSDF[file]
    bsdfs = copy_dir / "fragments" / fragment
    text = bsdfs.read_text()
    assert text.count(written) == 1
    bsdfs.write_text(text.replace(written, black))
    return copy_dir / file


@pytest.mark.slow
@pytest.mark.parametrize("file", sorted(CBOX_LIGHT_BSDF))
def test10_mitsuba_data_cornell_box(tmp_path, file):
    """R3 of the imported file (its approximation accepted) equals, within
    noise, Mitsuba's own render of the file as the approximation renders it
    (the luminaire black), at an independent seed; Welch's test tells it from
    Mitsuba's render of the file as written (what the approximation changes:
    the luminaire's own reflection, at the pixels that see it) and from a
    wrong import (the emission 10 % too bright). Spectra are read as
    Mitsuba's RGB of them (``llvm_ad_rgb``), so ``cbox-spectral.xml`` too."""
    path, params, spp = DATA_CBOX / file, dict(CBOX_PARAMS), int(dict(CBOX_PARAMS)["spp"])
    result = import_xml(path, params, approximate=True)
    assert len(result.approximations) == 1
    scene = parse_scene(result.document, path=path, meshes=result.meshes)
    integrator = _integrator(scene)
    ours = _render(compile_scene(scene, materials="physical").mi_scene, integrator, spp, SEED)
    mi = backend.mitsuba()
    other_seed = independent_seed(SEED)
    said = _render(
        mi.load_file(str(_cbox_as_rendered(tmp_path, file)), **params), integrator, spp, other_seed
    )
    test = _welch(said, ours)
    assert test.passed and test.n_tests == 32 * 32 * 3, test.verdict

    written = _render(mi.load_file(str(path), **params), integrator, spp, other_seed)
    test = _welch(written, ours)
    assert not test.passed, test.verdict
    # the pixels that see nothing but the luminaire: its emission alone in R3,
    # emission and its reflection of the room in the file as written
    luminance = ours.image.sum(axis=-1)
    luminaire = luminance == luminance.max()
    assert 0 < luminaire.sum() < 12 and np.ptp(ours.image[luminaire], axis=0).max() == 0
    assert (written.image[luminaire] > ours.image[luminaire]).all()

    doc = copy.deepcopy(result.document)
    _scale_radiance(doc)
    wrong = parse_scene(doc, path=path, meshes=result.meshes)
    render = _render(compile_scene(wrong, materials="physical").mi_scene, integrator, spp, SEED)
    test = _welch(said, render)
    assert not test.passed and test.fraction_rejected > 2 * INDEPENDENT_MAX_REJECTED, test.verdict


# ----------------------------------------------------------------------------
# Mitsuba's material-preview scene (examples/foreign/mitsuba_matpreview): an
# environment map with a rotation that Mitsuba composes from two steps
# ----------------------------------------------------------------------------

DATA_MATPREVIEW = (
    Path(__file__).resolve().parents[2] / "examples" / "foreign" / "mitsuba_matpreview"
)
#: 48 x 36 pixels, 64 spp, paths capped where the import caps them
MATPREVIEW_PARAMS = (("width", "48"), ("height", "36"), ("spp", "64"), ("max_depth", "64"))


@pytest.mark.slow
def test11_mitsuba_matpreview_under_its_environment_map(tmp_path):
    """R3 of the imported matpreview scene (its gaussian filter accepted as the
    box filter) equals, within noise, Mitsuba's render of a copy of the file
    with a box filter, at an independent seed: the environment map, its
    ``scale`` 3 and its two-step ``to_world`` reach the physical rung as
    Mitsuba reads them. A map 10 % too bright is rejected."""
    path, params = DATA_MATPREVIEW / "matpreview.xml", dict(MATPREVIEW_PARAMS)
    result = import_xml(path, params, approximate=True)
    assert [a.feature for a in result.approximations] == ["a gaussian reconstruction filter"]
    scene = parse_scene(result.document, path=path, meshes=result.meshes)
    (light,) = scene.lights_of("envmap")
    assert light.scale == 3.0
    integrator = _integrator(scene)
    spp = int(params["spp"])
    ours = _render(compile_scene(scene, materials="physical").mi_scene, integrator, spp, SEED)
    copy_dir = tmp_path / "matpreview"
    shutil.copytree(DATA_MATPREVIEW, copy_dir)
    xml = copy_dir / "matpreview.xml"
    text = xml.read_text()
    assert text.count('<rfilter type="gaussian" />') == 1
    xml.write_text(text.replace('<rfilter type="gaussian" />', '<rfilter type="box" />'))
    mi = backend.mitsuba()
    said = _render(mi.load_file(str(xml), **params), integrator, spp, independent_seed(SEED))
    test = _welch(said, ours)
    assert test.passed and test.n_tests > 0, test.verdict
    diff, se = _mean_luminance_difference(ours, said)
    assert abs(diff) < 4 * se, (diff, se)

    # per pixel, 64 spp cannot see 10 %; the image's mean luminance can
    doc = copy.deepcopy(result.document)
    doc["lights"][0]["scale"] *= 1.1
    wrong = parse_scene(doc, path=path, meshes=result.meshes)
    render = _render(compile_scene(wrong, materials="physical").mi_scene, integrator, spp, SEED)
    diff, se = _mean_luminance_difference(render, said)
    assert abs(diff) > 4 * se, (diff, se)


def _mean_luminance_difference(a, b):
    """(mean luminance of a - b over the image, its standard error from both
    renders' pixel variances: independent seeds)."""
    diff = a.m1_xyz[..., 1].astype(np.float64) - b.m1_xyz[..., 1]
    var = resolved_variance(a)[..., 1].astype(np.float64) + resolved_variance(b)[..., 1]
    return float(diff.mean()), float(np.sqrt(var.sum()) / diff.size)
