"""Hostile Mitsuba XML (issue 20, class 7, and the XML part of its property
test): a bad number, attribute, nesting or include is refused in the XML's
words, once, on one line: ``FILE:LINE: <element>: what is wrong``; never a
scene-format field (``shapes[1].transform[0].matrix[0][3]``), never a numpy
``RuntimeWarning``, never a traceback or exit 1.

The mechanisms: :mod:`compare.scene.mitsuba_xml` refuses every number that
is not finite or leaves float32's range at the element that writes it (a
transform after each step), an integer past 64 bits before converting it, a
nesting deeper than :data:`~compare.scene.mitsuba_xml.MAX_NESTING` (references
followed); :mod:`compare.scene.import_xml` runs the scene format's checks on
its document and tells each problem at the XML element its field came from
(``ImportedDocumentError``). The property test at the end mutates valid XML
scenes (numbers, attributes, nesting, includes, ``<path>``) and runs
``check`` in-process: exit 0 or 2, no traceback, no warning, no file
changed, and what ``check`` accepts, ``import`` writes as a scene that loads.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import re
import shutil
import tempfile
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from compare import cli
from compare.scene import load_scene
from compare.scene.mitsuba_xml import MAX_NESTING

DATA = Path(__file__).resolve().parent / "data" / "xml"


def run_cli(argv) -> tuple[int, str, str, list]:
    """``lighting-compare ARGV`` in-process: (exit code, stdout, stderr, the
    warnings raised meanwhile)."""
    out, err = io.StringIO(), io.StringIO()
    with (
        warnings.catch_warnings(record=True) as caught,
        contextlib.redirect_stdout(out),
        contextlib.redirect_stderr(err),
    ):
        warnings.simplefilter("always")
        try:
            rc = cli.main([str(a) for a in argv])
        except SystemExit as exc:  # argparse
            rc = exc.code
    return rc, out.getvalue(), err.getvalue(), [str(w.message) for w in caught]


@pytest.fixture(autouse=True)
def _cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("LIGHTING_COMPARE_CACHE", str(tmp_path_factory.mktemp("cache")))


_CAMERA = """  <sensor type="perspective">
    <transform name="to_world"><lookat origin="0, 0, 4" target="0, 0, 0" up="0, 1, 0"/></transform>
    <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="6"/>
      <rfilter type="box"/></film>
  </sensor>
  <emitter type="point"><point name="position" value="0, 0, 3"/></emitter>
"""


def _scene(folder: Path, body: str, name: str = "scene.xml") -> Path:
    """A scene file: a camera and a point light (lines 2 to 7), then ``body`` from line 8."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    path.write_text(f'<scene version="3.0.0">\n{_CAMERA}{body}\n</scene>\n')
    return path


def refused_once(path: Path, line: int, element: str, *words, argv=()) -> str:
    """``check PATH`` exits 2 with one line, ``PATH:LINE: ELEMENT: ...``, that
    holds ``words`` and no scene-format field, and no warning was raised."""
    rc, out, err, caught = run_cli(["check", *argv, path])
    lines = err.strip().splitlines()
    assert rc == 2 and len(lines) == 1, (rc, out, err)
    assert lines[0].startswith(f"{path}:{line}: {element}: "), lines[0]
    assert all(w in lines[0] for w in words), lines[0]
    assert not re.search(
        r"(shapes|lights|materials)\[?\d*\]?\.", lines[0].split(" (the imported")[0]
    )
    assert not caught, caught
    return lines[0]


# ----------------------------------------------------------------------------
# Class 7: the examples, then every kind of number attribute
# ----------------------------------------------------------------------------


def _sphere(transform: str = "", rgb: str = "0.5") -> str:
    return (
        f'  <shape type="sphere">\n    <transform name="to_world">{transform}</transform>\n'
        f'    <bsdf type="diffuse"><rgb name="reflectance" value="{rgb}"/></bsdf>\n  </shape>'
    )


@pytest.mark.parametrize(
    "transform, element, words",
    [
        ('<translate x="nan"/>', "<translate>", ("x = nan is not a finite number",)),
        ('<scale value="inf"/>', "<scale>", ("value = inf is not a finite number",)),
        ('<rotate y="1" angle="nan"/>', "<rotate>", ("angle = nan is not a finite number",)),
    ],
    ids=["translate-nan", "scale-inf", "rotate-nan"],
)
def test_class7_a_non_finite_transform_is_one_line_at_its_step(tmp_path, transform, element, words):
    path = _scene(tmp_path, _sphere(transform))
    refused_once(path, 9, element, *words, "Mitsuba renders in float32")


def test_class7_a_non_finite_colour_is_one_line_at_its_rgb(tmp_path):
    path = _scene(tmp_path, _sphere(rgb="1, nan, 0"))
    refused_once(
        path, 10, "<rgb name='reflectance'>", "value '1, nan, 0': nan is not a finite number"
    )


@pytest.mark.parametrize(
    "body, line, element, words",
    [
        ('<shape type="sphere"><float name="radius" value="1e39"/></shape>', 8,
         "<float name='radius'>", ("value = 1e39 is out of range",)),
        ('<shape type="sphere"><float name="radius" value="-inf"/></shape>', 8,
         "<float name='radius'>", ("value = -inf is not a finite number",)),
        ('<shape type="sphere"><point name="center" x="0" y="NaN" z="0"/></shape>', 8,
         "<point name='center'>", ("y = NaN",)),
        ('<shape type="sphere"><point name="center" value="1, 2, 1e400"/></shape>', 8,
         "<point name='center'>", ("value '1, 2, 1e400': 1e400 is out of range",)),
        ('<shape type="sphere">\n<transform name="to_world">\n'
         '<matrix value="1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 nan"/></transform></shape>', 10,
         "<matrix>", ("nan is not a finite number",)),
        ('<shape type="sphere"><transform name="to_world"><lookat origin="0, 0, inf" '
         'target="0, 0, 0"/></transform></shape>', 8, "<lookat>", ("origin '0, 0, inf'",)),
        ('<shape type="sphere"><transform name="to_world">\n<scale value="1e20"/>\n'
         '<scale value="1e20"/></transform></shape>', 10, "<scale>",
         ("leaves float32's range at this step", "1e+40")),
        ('<shape type="sphere"><bsdf type="diffuse"><spectrum name="reflectance" '
         'value="400:0.5, 700:nan"/></bsdf></shape>', 8, "<spectrum name='reflectance'>",
         ("'700:nan': nan",)),
        ('<shape type="sphere"><integer name="n" value="99999999999999999999"/></shape>', 8,
         "<integer name='n'>", ("out of range", "64 bits")),
    ],
    ids=["float-1e39", "float-inf", "point-nan", "point-1e400", "matrix", "lookat", "overflow",
         "spectrum", "integer"],
)  # fmt: skip
def test_class7_any_bad_number_is_told_at_its_element(tmp_path, body, line, element, words):
    refused_once(_scene(tmp_path, body), line, element, *words)


def test_class7_a_number_of_a_million_digits(tmp_path):
    """A million digits in the file, or thousands through ``-D`` (whose values
    reach attributes), is refused at the attribute, its value shortened."""
    path = _scene(
        tmp_path,
        f'<shape type="sphere"><float name="radius" value="{"7" * 10**6}"/></shape>\n'
        f'<shape type="sphere"><integer name="n" value="{"9" * 10**6}"/></shape>',
    )
    text = refused_once(path, 8, "<float name='radius'>", "out of range", "(1000000 characters)")
    assert len(text) < 400
    path = _scene(
        tmp_path,
        '<shape type="sphere"><float name="radius" value="1"/></shape>\n'
        '<shape type="sphere"><integer name="n" value="$n"/></shape>',
    )
    text = refused_once(
        path, 9, "<integer name='n'>", "out of range", "64 bits", argv=["-D", "n=" + "9" * 4000]
    )
    assert len(text) < 400


def test_class7_what_the_scene_format_refuses_is_told_at_the_xml_element(tmp_path):
    """A number the reader lets through but the scene format refuses (a light
    brighter than the moments can carry, a zero scale that leaves a sphere no
    radius) names the XML element and line, the imported field in brackets."""
    path = _scene(
        tmp_path,
        '<emitter type="point"><point name="position" value="0, 1, 3"/>\n'
        '<rgb name="intensity" value="1e30"/></emitter>',
    )
    text = refused_once(
        path, 8, "<emitter type='point'>", "1e+30", "(the imported lights[1].intensity)"
    )
    assert "1e+18" in text
    path = _scene(tmp_path, _sphere('<scale value="0"/>'))
    refused_once(path, 8, "<shape type='sphere'>", "(the imported shapes[0].radius)")


def test_class6_nesting_3000_deep_is_refused_before_the_recursion_limit(tmp_path):
    body = '<shape type="sphere">' * 3000 + "</shape>" * 3000
    refused_once(_scene(tmp_path, body), 8, "<shape type='sphere'>", f"deeper than {MAX_NESTING}")
    chain = "\n".join(
        f'<bsdf type="twosided" id="b{i}"><ref id="b{i + 1}"/></bsdf>' for i in range(3000)
    )
    path = _scene(
        tmp_path,
        f'{chain}\n<bsdf type="diffuse" id="b3000"/>\n<shape type="sphere"><ref id="b0"/></shape>',
    )
    rc, _, err, _ = run_cli(["check", path])
    assert rc == 2 and err.count("\n") == 1 and "through references" in err, err


def test_a_file_name_too_long_for_the_file_system_is_not_found(tmp_path):
    name = "m" * 5000 + ".obj"
    path = _scene(tmp_path, f'<shape type="obj"><string name="filename" value="{name}"/></shape>')
    refused_once(path, 8, "<shape type='obj'>", "not found", "(5004 characters)")


# ----------------------------------------------------------------------------
# --allow-outside on the command line (issue 21)
# ----------------------------------------------------------------------------


def _outside_texture(tmp_path) -> Path:
    (tmp_path / "tex").mkdir()
    shutil.copy(DATA / "textures" / "grid.png", tmp_path / "tex" / "grid.png")
    return _scene(
        tmp_path / "scene",
        '<shape type="rectangle"><bsdf type="diffuse">\n<texture type="bitmap" '
        'name="reflectance"><string name="filename" value="../tex/grid.png"/></texture>'
        "</bsdf></shape>",
    )


def test_a_texture_outside_the_folder_names_the_flag(tmp_path):
    path = _outside_texture(tmp_path)
    refused_once(
        path, 9, "<texture type='bitmap' name='reflectance'>", "is outside the scene's folder",
        "(--allow-outside reads it; allow_outside=True in Python)",
    )  # fmt: skip


def test_allow_outside_reaches_a_texture_on_the_command_line(tmp_path):
    path = _outside_texture(tmp_path)
    rc, out, err, _ = run_cli(["check", "--allow-outside", path])
    assert rc == 0 and out.startswith(f"ok  {path}"), err


# ----------------------------------------------------------------------------
# Property test: random mutants of valid XML scenes
# ----------------------------------------------------------------------------

_MATERIALS = """<scene version="3.0.0">
  <bsdf type="diffuse" id="white"><rgb name="reflectance" value="0.7, 0.6, 0.5"/></bsdf>
  <bsdf type="roughplastic" id="shiny"><float name="alpha" value="0.2"/>
    <rgb name="diffuse_reflectance" value="0.2, 0.3, 0.4"/></bsdf>
  <bsdf type="diffuse" id="wood"><texture type="bitmap" name="reflectance">
    <string name="filename" value="textures/grid.png"/></texture></bsdf>
  <emitter type="area" id="lamp"><rgb name="radiance" value="4, 3, 2"/></emitter>
</scene>
"""
_TOP = """<scene version="3.0.0">
  <default name="spp" value="2"/>
  <include filename="parts/materials.xml"/>
  <sensor type="perspective">
    <float name="fov" value="40"/>
    <transform name="to_world"><lookat origin="0, 1, 5" target="0, 0, 0" up="0, 1, 0"/></transform>
    <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
    <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="6"/>
      <rfilter type="box"/></film>
  </sensor>
  <integrator type="path"><integer name="max_depth" value="4"/></integrator>
  <shape type="ply" id="floor"><string name="filename" value="meshes/quad.ply"/>
    <transform name="to_world"><rotate x="1" angle="-90"/><scale value="3"/></transform>
    <ref id="wood"/></shape>
  <shape type="sphere"><point name="center" value="0.5, 0.6, 0"/>
    <float name="radius" value="0.6"/><ref id="shiny"/></shape>
  <shape type="cube"><transform name="to_world"><scale value="0.3"/>
    <translate x="-1" y="0.3" z="0.5"/></transform><ref name="bsdf" id="white"/></shape>
  <shape type="rectangle"><transform name="to_world"><rotate x="1" angle="90"/>
    <translate y="2.5"/></transform>
    <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><ref id="lamp"/></shape>
  <emitter type="point"><point name="position" value="1, 3, 2"/>
    <rgb name="intensity" value="5"/></emitter>
</scene>
"""
_FILES = {"scene.xml": _TOP, "parts/materials.xml": _MATERIALS}
_NUMBERS = [
    "nan", "inf", "-inf", "1e39", "-3.5e38", "1e308", "1e-45", "0", "-0", "-1", "2",
    "4294967296", "9" * 30, "1" * 400, "", " ", "x", "1e", "0x10", "1,2", "$spp", "$undefined",
]  # fmt: skip
_TAGS = ["shape", "bsdf", "emitter", "float", "rgb", "transform", "scale", "ref",
         "include", "path", "scene", "texture", "film", "integer", "spectrum", "unknown"]  # fmt: skip
_INCLUDES = ["scene.xml", "parts/materials.xml", "missing.xml", "../outside.xml", "parts",
             "/etc/hostname", "m" * 3000]  # fmt: skip
_PATHS = ["parts", "..", "../..", "missing", "meshes", "/", "textures"]


def _elements(root: ET.Element) -> list:
    return list(root.iter())


@st.composite
def xml_mutants(draw):
    """(file, mutations, command-line flags): 1 to 3 changes to one of the two
    files, each on an element picked by its index in document order."""
    file = draw(st.sampled_from(sorted(_FILES)))
    count = len(_elements(ET.fromstring(_FILES[file])))
    element = st.integers(0, count - 1)
    ops = st.one_of(
        st.tuples(st.just("number"), element, st.integers(0, 5), st.sampled_from(_NUMBERS)),
        st.tuples(st.just("drop-attribute"), element, st.integers(0, 5)),
        st.tuples(st.just("add-attribute"), element, st.sampled_from(["x", "value", "id", "type", "name", "angle"]), st.sampled_from(_NUMBERS + ["white", "lamp"])),
        st.tuples(st.just("rename"), element, st.sampled_from(_TAGS)),
        st.tuples(st.just("move"), element, element),
        st.tuples(st.just("duplicate"), element),
        st.tuples(st.just("nest"), element, st.sampled_from([2, 50, MAX_NESTING + 1])),
        st.tuples(st.just("drop"), element),
        st.tuples(st.just("include"), element, st.sampled_from(_INCLUDES)),
        st.tuples(st.just("path"), element, st.sampled_from(_PATHS)),
    )  # fmt: skip
    flags = draw(st.sets(st.sampled_from(["--approximate", "--allow-outside"])))
    return file, tuple(draw(st.lists(ops, min_size=1, max_size=3))), tuple(sorted(flags))


def mutate(text: str, mutations) -> str:
    """``text`` (XML) with ``mutations`` applied, each skipped where an earlier
    one removed what it names."""
    root = ET.fromstring(text)
    for op, index, *args in mutations:
        elements = _elements(root)
        if index >= len(elements):
            continue
        el = elements[index]
        parents = {child: parent for parent in root.iter() for child in parent}
        parent = parents.get(el)
        if op == "number":
            keys = sorted(el.attrib)
            if keys:
                key = keys[args[0] % len(keys)]
                tokens = re.split(r"([,\s]+)", el.attrib[key])
                numeric = [i for i, t in enumerate(tokens) if re.fullmatch(r"[-+.\deE]+", t)]
                if numeric:
                    tokens[numeric[args[0] % len(numeric)]] = args[1]
                    el.attrib[key] = "".join(tokens)
        elif op == "drop-attribute":
            keys = sorted(el.attrib)
            if keys:
                del el.attrib[keys[args[0] % len(keys)]]
        elif op == "add-attribute":
            el.attrib[args[0]] = args[1]
        elif op == "rename":
            el.tag = args[0]
        elif op == "move" and parent is not None:
            target = elements[args[0]] if args[0] < len(elements) else root
            if target not in el.iter():  # not into itself
                parent.remove(el)
                target.append(el)
        elif op == "duplicate" and parent is not None:
            parent.insert(list(parent).index(el), ET.fromstring(ET.tostring(el)))
        elif op == "nest":
            inner = el
            for _ in range(args[0]):
                wrapper = ET.Element(el.tag, dict(el.attrib))
                wrapper.append(inner)
                inner = wrapper
            if parent is not None:
                parent.insert(list(parent).index(el), inner)
        elif op == "drop" and parent is not None:
            parent.remove(el)
        elif op == "include":
            el.append(ET.Element("include", {"filename": args[0]}))
        elif op == "path":
            el.insert(0, ET.Element("path", {"value": args[0]}))
    return ET.tostring(root, encoding="unicode")


def _digest(root: Path) -> dict:
    """sha256 of every file under ``root``, by its relative path."""
    return {
        str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


@pytest.fixture(scope="module")
def xml_mutant_root(tmp_path_factory):
    return tmp_path_factory.mktemp("xml-mutants")


@settings(
    max_examples=25,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(mutant=xml_mutants())
# kept examples: the non-finite transform, a nesting past the limit, an
# include of the scene itself (a cycle), a <path> out of the folder
@example(mutant=("scene.xml", (("number", 18, 0, "nan"),), ()))
@example(mutant=("scene.xml", (("nest", 21, MAX_NESTING + 1),), ()))
@example(mutant=("parts/materials.xml", (("include", 0, "../scene.xml"),), ()))
@example(mutant=("scene.xml", (("path", 0, ".."),), ("--allow-outside",)))
def test_property_check_exits_0_or_2_and_what_it_accepts_imports(xml_mutant_root, mutant):
    """``check`` on a mutant: exit 0 or 2, no traceback, no warning, no file
    changed (the scene's folder and a file beside it, hashed); exit 2 names a
    file on every line; what it accepts, ``import`` writes as a scene file
    that loads."""
    file, mutations, flags = mutant
    case = Path(tempfile.mkdtemp(dir=xml_mutant_root))
    try:
        folder = case / "scene"
        for rel, text in _FILES.items():
            (folder / rel).parent.mkdir(parents=True, exist_ok=True)
            (folder / rel).write_text(mutate(text, mutations) if rel == file else text)
        (folder / "meshes").mkdir()
        shutil.copy(DATA / "meshes" / "quad.ply", folder / "meshes" / "quad.ply")
        (folder / "textures").mkdir()
        shutil.copy(DATA / "textures" / "grid.png", folder / "textures" / "grid.png")
        (case / "outside.xml").write_text('<scene version="3.0.0"><bsdf type="diffuse"/></scene>')
        path = folder / "scene.xml"
        before = _digest(case)
        with contextlib.chdir(folder):
            rc, out, err, caught = run_cli(["check", *flags, path])
        assert _digest(case) == before, "check changed a file"
        assert rc in (0, 2), (rc, err)
        assert "Traceback" not in err + out and not caught, (err, caught)
        if rc == 2:
            lines = err.strip().splitlines()
            assert lines and all(line.startswith(str(folder)) for line in lines), err
            return
        assert out.startswith(f"ok  {path}"), (out, err)
        target = case / "out" / "imported.toml"
        rc, out, err, caught = run_cli(["import", *flags, path, "-o", target])
        assert rc == 0 and not caught, (rc, err, caught)
        written = _digest(case)
        assert {k: v for k, v in written.items() if not k.startswith("out/")} == before
        assert load_scene(target).lights
    finally:
        shutil.rmtree(case, ignore_errors=True)
