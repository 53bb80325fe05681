"""Spectra in a Mitsuba XML file reach rung R4 (compare.scene.import_xml,
compare.scene.spectra's "Mitsuba's XML spectra").

A ``<spectrum>`` property (``wavelength:value`` pairs, one value, an ``.spd``
file) of a material's reflectance or an emitter's radiance / intensity /
irradiance becomes the scene file's sampled spectrum table, with Mitsuba's
RGB of it as its ``rgb``: the RGB rungs render what Mitsuba's ``llvm_ad_rgb``
renders from the file (tests/scene/test_import_xml_render.py, test10), and
R4, in Mitsuba's spectral variant, what ``llvm_ad_spectral`` renders from it.

The end-to-end test takes Mitsuba's data repository's measured Cornell box
(``examples/foreign/mitsuba_data_cbox/cbox-spectral.xml``, its one import
approximation accepted: the luminaire's surface black) at 32 x 32 pixels and
256 spp: the project's R4 against Mitsuba's spectral render of the file as
the approximation renders it, at an independent seed, with Welch's test as
test10 calls it; wrong mappings (the light's spectrum 10 % too bright or
20 nm too red, the red wall's reflectance 20 nm too red) must fail it.
"""

from __future__ import annotations

import copy
import shutil
from pathlib import Path

import numpy as np
import pytest

from compare import backend
from compare.analysis.validation import (
    INDEPENDENT_MAX_REJECTED,
    independent_seed,
    independent_test,
    resolved_variance,
)
from compare.render.integrators import mitsuba_integrator
from compare.render.ladder import has_spectra, render_ladder, rung_specs
from compare.render.passes import run_moment
from compare.scene.import_xml import import_xml
from compare.scene.load import parse_scene
from compare.scene.spectra import parse_spectrum, rgb_meaning, spectrum_rgb

ROOT = Path(__file__).resolve().parents[2]
DATA_CBOX = ROOT / "examples" / "foreign" / "mitsuba_data_cbox"
CBOX = DATA_CBOX / "cbox-spectral.xml"
PARAMS = {"res": "32", "spp": "256"}
SEED = 11
LIGHT_BSDF = 'value="400:0.78, 500:0.78, 600:0.78, 700:0.78"'


@pytest.fixture(scope="module")
def mi():
    return backend.mitsuba()


def _import(path=CBOX, params=PARAMS):
    result = import_xml(path, params, approximate=True)
    return result, parse_scene(result.document, path=path, meshes=result.meshes)


def _cbox_as_rendered(tmp_path: Path) -> Path:
    """A copy of the Cornell box with the luminaire's BSDF black (the import
    approximation, as tests/scene/test_import_xml_render.py's test10 does)."""
    copy_dir = tmp_path / "cbox"
    shutil.copytree(DATA_CBOX, copy_dir)
    bsdfs = copy_dir / "fragments" / "bsdfs-spectral.xml"
    text = bsdfs.read_text()
    assert text.count(LIGHT_BSDF) == 1
    bsdfs.write_text(text.replace(LIGHT_BSDF, 'value="0"'))
    return copy_dir / CBOX.name


def _welch(reference, test):
    """``validate``'s ``independent`` test of ``test`` against ``reference``."""
    return independent_test(reference, test)


def _xml_scene(tmp_path, body: str, files=()) -> Path:
    for name, text in files:
        (tmp_path / name).write_text(text)
    path = tmp_path / "scene.xml"
    path.write_text(
        f"""<scene version="3.0.0">
  <sensor type="perspective"><float name="fov" value="40"/>
    <transform name="to_world"><lookat origin="0,0,4" target="0,0,0" up="0,1,0"/></transform>
    <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="6"/>
      <rfilter type="box"/></film></sensor>
  {body}
</scene>"""
    )
    return path


# ----------------------------------------------------------------------------
# The mapping
# ----------------------------------------------------------------------------


def test01_the_cbox_spectra_become_spectrum_tables_with_mitsubas_rgb(mi):
    """Every reflectance and the emission of cbox-spectral.xml are sampled
    tables (the file's pairs, 400-700 nm) whose ``rgb`` is Mitsuba's RGB of
    the file's spectrum, so the scene has spectra (R4 renders) and its RGB
    colours are what llvm_ad_rgb renders. Mitsuba's RGB of a reflectance is
    taken under D65, the RGB meaning under E: they differ, most on the walls."""
    result, scene = _import()
    assert has_spectra(scene)
    assert {s.name: s.same_as for s in rung_specs(scene)}["R4"] is None
    for key, mat in result.document["materials"].items():
        kd = mat["kd"]
        assert set(kd) == {"wavelengths", "values", "rgb"}, key
        assert kd["wavelengths"][0] == 400 and kd["wavelengths"][-1] == 700
        assert len(kd["values"]) == 76  # the file's 4 nm samples
        theirs = np.asarray(mi.traverse(mi.load_dict(mat["physical"]))["reflectance.value"])
        np.testing.assert_array_equal(np.asarray(kd["rgb"], np.float32), theirs.ravel())
        material = scene.materials[key]
        assert material.kd == tuple(kd["rgb"]) and material.spectra["kd"].rgb == material.kd
    red = scene.materials["red"].spectra["kd"]
    ratio = np.asarray(rgb_meaning(red)) / np.asarray(spectrum_rgb(red))
    assert 0.90 < ratio.min() < 0.97 and ratio.max() < 1.0  # the E meaning is 4-8 % darker
    green = scene.materials["green"].spectra["kd"]
    assert rgb_meaning(green)[0] / spectrum_rgb(green)[0] > 1.2
    (light,) = scene.lights
    assert light.spectrum is not None
    np.testing.assert_array_equal(light.spectrum.values, [0.0, 8.0, 15.6, 18.4])
    # an emission: Mitsuba's RGB is the RGB meaning to 0.1 %
    np.testing.assert_allclose(light.radiance, rgb_meaning(light.spectrum), rtol=1e-3)


def test02_one_value_and_an_spd_file_map_as_mitsuba_reads_them(mi, tmp_path):
    """One value: [360, 830] x [v, v] (Mitsuba's uniform on the range it
    samples); an emitter's one value is the equal-energy spectrum, whose RGB
    meaning is Mitsuba's RGB of it (to 0.2 %). An ``.spd`` file (comments,
    blank lines): the file's samples, whose RGB in Mitsuba equals that of the
    same pairs written inline."""
    spd = "# a test spectrum\n\n420 0.2\n550 0.6\n  680 0.4\n"
    path = _xml_scene(
        tmp_path,
        """<shape type="rectangle"><bsdf type="diffuse">
             <spectrum name="reflectance" filename="r.spd"/></bsdf></shape>
           <shape type="sphere"><point name="center" x="0" y="0" z="-2"/><bsdf type="diffuse">
             <spectrum name="reflectance" value="0.3"/></bsdf></shape>
           <emitter type="constant"><spectrum name="radiance" value="0.5"/></emitter>
           <emitter type="point"><point name="position" x="0" y="1" z="2"/>
             <spectrum name="intensity" value="400:1, 600:3, 700:2"/></emitter>""",
        files=[("r.spd", spd)],
    )
    result = import_xml(path)
    doc = result.document
    kd = [m["kd"] for m in doc["materials"].values()]
    by_first = {k["values"][0]: k for k in kd}
    from_file = by_first[0.2]
    assert from_file["wavelengths"] == [420.0, 550.0, 680.0]
    assert from_file["values"] == [0.2, 0.6, 0.4]
    inline = mi.load_dict(
        {
            "type": "diffuse",
            "reflectance": {"type": "spectrum", "value": [(420, 0.2), (550, 0.6), (680, 0.4)]},
        }
    )
    np.testing.assert_array_equal(
        np.asarray(from_file["rgb"], np.float32),
        np.asarray(mi.traverse(inline)["reflectance.value"]).ravel(),
    )
    grey = by_first[0.3]
    assert grey["wavelengths"] == [360.0, 830.0] and grey["values"] == [0.3, 0.3]
    assert grey["rgb"] == [0.3, 0.3, 0.3]
    constant = next(l for l in doc["lights"] if l["type"] == "constant")["radiance"]
    assert constant["wavelengths"] == [360.0, 830.0] and constant["values"] == [0.5, 0.5]
    e = parse_spectrum(constant, "emission")
    np.testing.assert_allclose(e.rgb, rgb_meaning(e), rtol=2e-3)
    point = next(l for l in doc["lights"] if l["type"] == "point")["intensity"]
    assert point["wavelengths"] == [400.0, 600.0, 700.0] and point["values"] == [1.0, 3.0, 2.0]
    scene = parse_scene(doc, path=path, meshes=result.meshes)
    assert has_spectra(scene)
    assert sum(l.spectrum is not None for l in scene.lights) == 2


def test03_a_spectrum_the_scene_format_cannot_hold_stays_rgb_with_a_note(tmp_path):
    """A reflectance spectrum with a value above 1 (Mitsuba takes it, clamping
    its RGB) is no reflectance spectrum of the scene format: the row says it
    stays Mitsuba's RGB, in R4 too."""
    path = _xml_scene(
        tmp_path,
        """<shape type="rectangle"><bsdf type="diffuse">
             <spectrum name="reflectance" value="400:0.2, 700:1.5"/></bsdf></shape>
           <emitter type="point"><point name="position" x="0" y="1" z="2"/>
             <rgb name="intensity" value="1, 1, 1"/></emitter>""",
    )
    result = import_xml(path, approximate=True)
    (mat,) = result.document["materials"].values()
    assert not isinstance(mat["kd"], dict)
    assert not has_spectra(parse_scene(result.document, path=path, meshes=result.meshes))


# ----------------------------------------------------------------------------
# R4 against Mitsuba's spectral render of the file
# ----------------------------------------------------------------------------


def _shift_light(doc):
    doc["lights"][0]["radiance"]["wavelengths"] = [
        w + 20.0 for w in doc["lights"][0]["radiance"]["wavelengths"]
    ]


def _scale_light(doc):
    doc["lights"][0]["radiance"]["values"] = [
        1.1 * v for v in doc["lights"][0]["radiance"]["values"]
    ]


def _shift_red_wall(doc):
    reflectance = doc["materials"]["red"]["physical"]["reflectance"]
    reflectance["value"] = [[w + 20.0, v] for w, v in reflectance["value"]]


FAULTS = {
    "light-spectrum-x1.1": _scale_light,
    "light-spectrum+20nm": _shift_light,
    "red-wall-reflectance+20nm": _shift_red_wall,
}


@pytest.mark.slow
def test04_r4_of_the_measured_cornell_box_is_mitsubas_spectral_render(tmp_path):
    """R4 of the imported cbox-spectral.xml equals, within noise, Mitsuba's
    llvm_ad_spectral render of the file as its approximation renders it (at
    an independent seed); each wrong mapping of FAULTS (the RGB rungs are
    unchanged by them: only the spectra move) is rejected by the same test."""
    result, scene = _import()
    spp = int(PARAMS["spp"])
    ours = render_ladder(scene, rungs=("R4",), seed=SEED).renders["R4"]
    integrator = mitsuba_integrator("path", scene)
    with backend.spectral() as mi:
        said = run_moment(
            mi.load_file(str(_cbox_as_rendered(tmp_path)), **PARAMS),
            integrator,
            spp=spp,
            seed=independent_seed(SEED),
        ).render({})
    test = _welch(said, ours)
    assert test.passed and test.n_tests == 32 * 32 * 3, test.verdict
    diff, se = _mean_luminance_difference(ours, said)
    assert abs(diff) < 4 * se, (diff, se)
    # R4 is needed: R3 (Mitsuba's RGB of the spectra) is told from the spectral render
    r3 = render_ladder(scene, rungs=("R3",), seed=SEED).renders["R3"]
    assert not _welch(said, r3).passed

    for name, fault in FAULTS.items():
        doc = copy.deepcopy(result.document)
        fault(doc)
        wrong = parse_scene(doc, path=CBOX, meshes=result.meshes)
        assert [m.kd for m in wrong.materials.values()] == [m.kd for m in scene.materials.values()]
        render = render_ladder(wrong, rungs=("R4",), seed=SEED).renders["R4"]
        test = _welch(said, render)
        assert not test.passed and test.fraction_rejected > 2 * INDEPENDENT_MAX_REJECTED, (
            name,
            test.verdict,
        )
        if (
            name == "light-spectrum-x1.1"
        ):  # per pixel a 10 % gain is near the limit; the mean is not
            diff, se = _mean_luminance_difference(render, said)
            assert abs(diff) > 4 * se, (name, diff, se)


def _mean_luminance_difference(a, b):
    """(mean luminance of a - b over the image, its standard error from both
    renders' pixel variances: independent seeds)."""
    diff = a.m1_xyz[..., 1].astype(np.float64) - b.m1_xyz[..., 1]
    var = resolved_variance(a)[..., 1].astype(np.float64) + resolved_variance(b)[..., 1]
    return float(diff.mean()), float(np.sqrt(var.sum()) / diff.size)
