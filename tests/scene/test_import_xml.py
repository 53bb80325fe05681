"""Mitsuba 3 XML: read as Mitsuba reads it (:mod:`compare.scene.mitsuba_xml`)
and mapped onto the project's scene document (:mod:`compare.scene.import_xml`).

Geometry and cameras are checked against Mitsuba itself: the same XML loaded
with ``mi.load_file`` gives the world transforms, fields of view and bounding
boxes the mapped document must reproduce. The fixture scene
(``tests/scene/data/xml/scene.xml``) holds every supported element once; the
bad inputs are written per test into a temporary folder.
"""

import math
import struct
import time
import zlib
from pathlib import Path

import numpy as np
import pytest

from compare import backend
from compare.scene.import_xml import (
    SMOOTH_SHININESS,
    conductor_f0,
    dielectric_f0,
    import_xml,
    mitsuba_x_fov,
    physical_to_mitsuba,
    shininess_from_alpha,
)
from compare.scene.imported import ImportResult, MeshArrays
from compare.scene.mitsuba_xml import Reference, read_xml
from compare.scene.schema import SceneError

DATA = Path(__file__).resolve().parent / "data" / "xml"
SCENE = DATA / "scene.xml"

_CAMERA = """
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world"><lookat origin="0 0 5" target="0 0 0" up="0 1 0"/></transform>
        <film type="hdrfilm"><integer name="width" value="32"/><integer name="height" value="24"/>
            <rfilter type="box"/></film>
    </sensor>
    <emitter type="point"><point name="position" value="0 3 3"/></emitter>
"""


@pytest.fixture(scope="module")
def mi():
    return backend.mitsuba()


@pytest.fixture(scope="module")
def fixture_scene() -> ImportResult:
    # its lamp has no <bsdf>: an import approximation (Mitsuba's default diffuse
    # reflects light, the project's area lights are black), accepted here
    return import_xml(SCENE, approximate=True)


def _write(folder: Path, text: str, name: str = "scene.xml") -> Path:
    path = folder / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def _scene(folder: Path, body: str, *, camera: bool = True, name: str = "scene.xml") -> Path:
    """A scene file: ``body`` inside ``<scene>``, with a camera and a point light."""
    return _write(
        folder, f'<scene version="3.0.0">\n{_CAMERA if camera else ""}{body}\n</scene>\n', name
    )


def _error(path, params=None, **kwargs) -> str:
    with pytest.raises(SceneError) as info:
        import_xml(path, params, **kwargs)
    text = str(info.value)
    assert "\n" not in text, text
    return text


def _material(result: ImportResult, shape_index: int = 0) -> dict:
    return result.document["materials"][result.document["shapes"][shape_index]["material"]]


def _bsdf_scene(tmp_path, bsdf: str) -> ImportResult:
    return import_xml(_scene(tmp_path, f'<shape type="sphere">{bsdf}</shape>'))


def _ply(path: Path, positions, faces):
    """A small ASCII PLY file."""
    lines = [
        "ply",
        "format ascii 1.0",
        f"element vertex {len(positions)}",
        "property float x",
        "property float y",
        "property float z",
        f"element face {len(faces)}",
        "property list uchar int vertex_indices",
        "end_header",
    ]
    lines += [" ".join(map(str, p)) for p in positions]
    lines += [f"{len(f)} " + " ".join(map(str, f)) for f in faces]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")


def _binary_ply(path: Path, positions, faces):
    """A little-endian binary PLY file of float32 positions and int32 triangles."""
    pos = np.asarray(positions, "<f4")
    tri = np.empty(len(faces), dtype=[("n", "u1"), ("i", "<i4", (3,))])
    tri["n"], tri["i"] = 3, faces
    header = (
        f"ply\nformat binary_little_endian 1.0\nelement vertex {len(pos)}\nproperty float x\n"
        f"property float y\nproperty float z\nelement face {len(tri)}\n"
        "property list uchar int vertex_indices\nend_header\n"
    ).encode()
    path.write_bytes(header + pos.tobytes() + tri.tobytes())


def _serialized(path: Path, meshes):
    """A Mitsuba ``.serialized`` file (version 4, single precision) of
    ``[(positions (V, 3), faces (F, 3)), ...]``: header, a zlib stream per
    mesh, then the end-of-file dictionary of offsets."""
    out, offsets = b"", []
    for positions, faces in meshes:
        offsets.append(len(out))
        body = (
            struct.pack("<I", 0x1000) + b"mesh\0" + struct.pack("<QQ", len(positions), len(faces))
        )
        body += np.asarray(positions, "<f4").tobytes() + np.asarray(faces, "<u4").tobytes()
        out += struct.pack("<HH", 0x041C, 4) + zlib.compress(body)
    out += b"".join(struct.pack("<Q", o) for o in offsets) + struct.pack("<I", len(meshes))
    path.write_bytes(out)


# ----------------------------------------------------------------------------
# Reading XML as Mitsuba does
# ----------------------------------------------------------------------------


def test01_tree_of_typed_properties(tmp_path):
    path = _write(
        tmp_path,
        """<scene version="3.0.0">
  <shape type="sphere" id="s">
    <float name="radius" value="2.5"/>
    <integer name="n" value=" 7 "/>
    <boolean name="flip_normals" value="TRUE"/>
    <string name="label" value="a b"/>
    <rgb name="c1" value="0.5"/>
    <rgb name="c3" value="0.1, 0.2 0.3"/>
    <spectrum name="sp" value="400:0.1, 500:0.5"/>
    <spectrum name="k" value="0.25"/>
    <point name="center" value="1 2 3"/>
    <vector name="v" x="1" y="0" z="-1"/>
    <bsdf type="diffuse" name="inner"/>
  </shape>
</scene>""",
    )
    doc = read_xml(path)
    ((slot, shape, ref),) = doc.root.objects()
    assert (shape.tag, shape.type, shape.id, shape.line) == ("shape", "sphere", "s", 2)
    got = {name: (p.kind, p.value) for name, p in shape.properties.items()}
    assert got == {
        "radius": ("float", 2.5),
        "n": ("integer", 7),
        "flip_normals": ("boolean", True),
        "label": ("string", "a b"),
        "c1": ("rgb", (0.5, 0.5, 0.5)),
        "c3": ("rgb", (0.1, 0.2, 0.3)),
        "sp": ("spectrum", ((400.0, 0.1), (500.0, 0.5))),
        "k": ("spectrum", 0.25),
        "center": ("point", (1.0, 2.0, 3.0)),
        "v": ("vector", (1.0, 0.0, -1.0)),
    }
    inner = shape.child("inner")
    assert (inner.tag, inner.type, inner.name, inner.line, inner.file) == (
        "bsdf",
        "diffuse",
        "inner",
        13,
        str(path),
    )
    assert shape.properties["radius"].line == 3 and ref is None and slot is None


def test02_include_relative_to_the_including_file(tmp_path):
    _write(
        tmp_path,
        """<scene version="3.0.0">
  <bsdf type="diffuse" id="red"><rgb name="reflectance" value="0.8 0.1 0.1"/></bsdf>
  <include filename="deeper/more.xml"/>
</scene>""",
        "parts/mats.xml",
    )
    _write(tmp_path, '<bsdf version="3.0.0" type="diffuse" id="blue"/>', "parts/deeper/more.xml")
    _write(tmp_path, '<bsdf version="3.0.0" type="conductor"/>', "single.xml")
    path = _scene(
        tmp_path,
        """<include filename="parts/mats.xml"/>
    <shape type="sphere"><ref id="red"/></shape>
    <shape type="sphere"><include filename="single.xml" name="bsdf"/></shape>""",
    )
    doc = read_xml(path)
    assert doc.files == [
        str(path),
        f"{tmp_path}/parts/mats.xml",
        f"{tmp_path}/parts/deeper/more.xml",
        f"{tmp_path}/single.xml",
    ]
    ids = [n.id for _, n, _ in doc.root.objects() if n.tag == "bsdf"]
    assert ids == ["red", "blue"]  # an included scene's objects join the including element
    second = doc.root.children_of("shape")[1]
    assert second.child("bsdf").type == "conductor"  # a non-scene root: one child, named
    result = import_xml(path)
    assert result.document["materials"]["red"]["kd"] == [0.8, 0.1, 0.1]
    assert any(r.source.startswith("<include filename='parts/mats.xml'>") for r in result.rows)
    assert f"{tmp_path}/parts/mats.xml" in result.files


def test03_defaults_and_command_line_parameters(tmp_path):
    path = _scene(
        tmp_path,
        """
    <default name="r" value="0.5"/>
    <default name="radius" value="2"/>
    <default name="r" value="9"/>
    <shape type="sphere"><float name="radius" value="$radius"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="$r, $r, 0.25"/></bsdf></shape>""",
    )
    doc = read_xml(path)
    first = doc.root.children_of("shape")[0]
    assert first.get("radius") == 2.0  # $radius before $r: longest name first
    assert first.children_of("bsdf")[0].get("reflectance") == (0.5, 0.5, 0.25)
    escaped = _write(
        tmp_path,
        """<scene version="3.0.0"><default name="x" value="1"/>
        <shape type="sphere"><string name="note" value="costs \\$5 or $x"/></shape></scene>""",
        "e.xml",
    )
    assert read_xml(escaped).root.children_of("shape")[0].get("note") == "costs $5 or 1"
    over = read_xml(path, {"r": "0.75", "unused": "1"})
    assert over.root.children_of("shape")[0].children_of("bsdf")[0].get("reflectance") == (
        0.75,
        0.75,
        0.25,
    )
    assert over.unused_params == {"unused": "1"}
    rows = import_xml(path, {"r": "0.75", "unused": "1"}).rows
    assert any(r.became == "$r = '0.75' (from the command line)" for r in rows)
    assert any(r.source.startswith("parameter unused") and r.status == "dropped" for r in rows)


def test04_references_named_unnamed_and_forward(tmp_path):
    path = _scene(
        tmp_path,
        """
    <shape type="sphere"><ref id="later"/></shape>
    <shape type="sphere"><ref name="bsdf" id="later"/></shape>
    <bsdf type="diffuse" id="later"/>
    <bsdf type="diffuse" id="first"/><alias id="first" as="second"/>
    <shape type="sphere"><ref id="second"/></shape>""",
    )
    doc = read_xml(path)
    shapes = doc.root.children_of("shape")
    ((slot0, t0, r0),) = shapes[0].objects()
    ((slot1, t1, r1),) = shapes[1].objects()
    assert isinstance(r0, Reference) and slot0 is None and slot1 == "bsdf" and t0 is t1
    assert t0.id == "later" and r0.line == 11
    assert shapes[2].children_of("bsdf")[0].id == "first"
    result = import_xml(path)
    keys = [s["material"] for s in result.document["shapes"]]
    assert keys == ["later", "later", "first"]


# ----------------------------------------------------------------------------
# Transforms: bit for bit what Mitsuba computes
# ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "ops",
    [
        '<translate x="0.1" y="-2" z="3.3"/>',
        '<translate value="0.1 0.2 0.3"/>',
        '<translate y="1.5"/>',
        '<rotate x="1" angle="-90"/>',
        '<rotate y="1" angle="33.3"/>',
        '<rotate value="0.3, 0.5, 0.7" angle="17.9"/>',
        '<scale value="0.7"/>',
        '<scale x="2" z="-1"/>',
        '<scale value="1 2 3"/>',
        '<matrix value="1 2 0 0.5  0 1 0 -1  0.3 0 1 2  0 0 0 1"/>',
        '<matrix value="0 1 0  -1 0 0  0 0 1"/>',
        '<lookat origin="1, 2, 3" target="0 0 0" up="0 1 0"/>',
        '<lookat origin="1 2 3" target="0 0.5 -1"/>',
        '<scale value="1.3"/><rotate x="0.6" z="0.8" angle="31.7"/><translate x="1" y="2"/>'
        '<lookat origin="0.3 1.7 4.1" target="0.1 0.2 -0.3" up="0 1 0"/><rotate z="1" angle="12"/>',
    ],
)
def test05_transform_matches_mitsuba(tmp_path, mi, ops):
    path = _write(
        tmp_path,
        f"""<scene version="3.0.0"><shape type="rectangle" id="r">
        <transform name="to_world">{ops}</transform></shape></scene>""",
    )
    ours = read_xml(path).root.children_of("shape")[0].get("to_world")
    theirs = np.array(mi.traverse(mi.load_file(str(path)))["r.to_world"].matrix).reshape(4, 4)
    assert ours.dtype == np.float64 and ours.shape == (4, 4)
    np.testing.assert_array_equal(ours.astype(np.float32), theirs)


def test06_sensor_camera_and_fov_match_mitsuba(tmp_path, mi, fixture_scene):
    scene = mi.load_file(str(SCENE), optimize=False)
    cam = fixture_scene.document["camera"]
    theirs = np.array(scene.sensors()[0].world_transform().matrix).reshape(4, 4)
    ours = np.array(mi.ScalarTransform4f().look_at(cam["origin"], cam["target"], cam["up"]).matrix)
    np.testing.assert_allclose(ours, theirs, atol=1e-6)
    assert (cam["width"], cam["height"], cam["fov_axis"]) == (64, 48, "y")  # smaller of 64 x 48
    x_fov = float(mi.traverse(scene)["camera.x_fov"][0])
    assert mitsuba_x_fov(cam["fov"], cam["fov_axis"], 64 / 48) == pytest.approx(x_fov, rel=1e-6)


@pytest.mark.parametrize("width, height", [(64, 48), (30, 60)])
@pytest.mark.parametrize(
    "lens",
    [
        '<float name="fov" value="40"/>',
        '<float name="fov" value="40"/><string name="fov_axis" value="x"/>',
        '<float name="fov" value="40"/><string name="fov_axis" value="y"/>',
        '<float name="fov" value="40"/><string name="fov_axis" value="Diagonal"/>',
        '<float name="fov" value="40"/><string name="fov_axis" value="smaller"/>',
        '<float name="fov" value="40"/><string name="fov_axis" value="larger"/>',
        '<string name="focal_length" value="35mm"/>',
        "",  # Mitsuba's default: a 50 mm lens
    ],
)
def test07_every_fov_axis_and_focal_length(tmp_path, mi, lens, width, height):
    path = _write(
        tmp_path,
        f"""<scene version="3.0.0">
      <sensor type="perspective" id="cam">{lens}
        <film type="hdrfilm"><integer name="width" value="{width}"/>
          <integer name="height" value="{height}"/><rfilter type="box"/></film></sensor>
      <emitter type="constant"/></scene>""",
    )
    cam = import_xml(path).document["camera"]
    assert cam["fov_axis"] in ("x", "y")
    theirs = float(mi.traverse(mi.load_file(str(path)))["cam.x_fov"][0])
    # the project's camera given to Mitsuba the way the compile step does
    ours = mi.load_dict(
        {
            "type": "perspective",
            "fov": cam["fov"],
            "fov_axis": cam["fov_axis"],
            "film": {"type": "hdrfilm", "width": width, "height": height},
        }
    )
    assert float(mi.traverse(ours)["x_fov"][0]) == theirs


def test08_focal_length_rule_and_design_figure():
    # docs/design.md#mitsubas-focal-length: a 50 mm lens on a square film has an
    # x fov of 34.0221 degrees (measured)
    diagonal = 2 * math.degrees(math.atan(math.sqrt(36**2 + 24**2) / 100))
    assert mitsuba_x_fov(diagonal, "diagonal", 1.0) == pytest.approx(34.0221, abs=1e-4)
    assert mitsuba_x_fov(30, "y", 2.0) == pytest.approx(
        2 * math.degrees(math.atan(2 * math.tan(math.radians(15))))
    )
    assert mitsuba_x_fov(30, "smaller", 0.5) == 30 and mitsuba_x_fov(30, "larger", 0.5) != 30


def test09_shapes_match_mitsubas_bounding_boxes(mi, fixture_scene):
    """Each mapped shape, given back to Mitsuba the way the document says,
    has the bounding box Mitsuba gives the original XML shape."""
    theirs = {s.id(): s.bbox() for s in mi.load_file(str(SCENE), optimize=False).shapes()}
    doc = fixture_scene.document
    ids = ["triangle", "quad", "floor", "ball", "box", "pillar"]
    for shape_id, shape in zip(ids, doc["shapes"]):
        _assert_same_bbox(mi, shape, fixture_scene.meshes, theirs[shape_id], shape_id)
    _assert_same_bbox(mi, doc["lights"][0]["shape"], fixture_scene.meshes, theirs["lamp"], "lamp")


def _assert_same_bbox(mi, shape, meshes, bbox, label):
    matrix = np.eye(4)
    for step in shape.get("transform", []):
        matrix = np.asarray(step["matrix"]) @ matrix
    kind = shape["type"]
    if kind == "mesh":
        positions = meshes[shape["file"]].positions
        lo, hi = positions.min(axis=0), positions.max(axis=0)
    else:
        size = {
            "rectangle": np.diag([shape.get("size", 2) / 2] * 2 + [1, 1]),
            "disk": np.diag([shape.get("radius", 1)] * 2 + [1, 1]),
            "cube": np.diag([shape.get("size", 2) / 2] * 3 + [1]),
        }.get(kind, np.eye(4))
        d = {"type": kind, "to_world": mi.ScalarTransform4f((matrix @ size).tolist())}
        if kind == "sphere":
            d |= {"center": shape["center"], "radius": shape["radius"]}
        if kind == "cylinder":
            d |= {"radius": shape["radius"], "p0": shape["p0"], "p1": shape["p1"]}
        box = mi.load_dict(d).bbox()
        lo, hi = np.array(box.min), np.array(box.max)
    np.testing.assert_allclose(lo, np.array(bbox.min), atol=1e-5, err_msg=label)
    np.testing.assert_allclose(hi, np.array(bbox.max), atol=1e-5, err_msg=label)


def test10_meshes_world_space_normals_and_uvs(mi, fixture_scene):
    tri = fixture_scene.meshes["meshes/triangle.ply"]
    quad = fixture_scene.meshes["meshes/quad.ply"]
    assert isinstance(tri, MeshArrays) and tri.positions.dtype == np.float32
    assert tri.indices.dtype == np.uint32 and tri.triangle_count == 1 and quad.triangle_count == 2
    theirs = mi.traverse(mi.load_file(str(SCENE), optimize=False))
    np.testing.assert_array_equal(
        tri.positions.ravel(), np.array(theirs["triangle.vertex_positions"])
    )
    # no normals in the OBJ: Mitsuba's computed vertex normals, unit length; uvs kept
    np.testing.assert_allclose(np.linalg.norm(tri.normals, axis=1), 1, atol=1e-6)
    assert tri.uvs.shape == (3, 2)
    shapes = fixture_scene.document["shapes"]
    assert shapes[0] == {
        "type": "mesh",
        "file": "meshes/triangle.ply",
        "face_normals": False,
        "material": "plastic",
    }
    assert shapes[1]["face_normals"] is True and quad.normals is None  # face_normals = true


def test11_flip_normals_reverses_the_winding(tmp_path):
    mesh = tmp_path / "m.ply"
    _ply(mesh, [(0, 0, 0), (1, 0, 0), (0, 1, 0)], [(0, 1, 2)])
    body = '<shape type="ply"><string name="filename" value="m.ply"/>{}</shape>'
    plain = import_xml(_scene(tmp_path, body.format(""))).meshes["meshes/m.ply"]
    flipped = import_xml(
        _scene(tmp_path, body.format('<boolean name="flip_normals" value="true"/>'))
    ).meshes["meshes/m.ply"]
    np.testing.assert_array_equal(flipped.indices, plain.indices[:, [0, 2, 1]])
    np.testing.assert_array_equal(flipped.normals, -plain.normals)


def test12_emitting_rectangle_turned_over_keeps_its_surface(tmp_path, mi):
    path = _scene(
        tmp_path,
        """<shape type="rectangle" id="l"><boolean name="flip_normals" value="true"/>
        <transform name="to_world"><rotate x="1" angle="90"/><translate y="2"/></transform>
        <emitter type="area"><rgb name="radiance" value="1"/></emitter></shape>""",
    )
    light = import_xml(path, approximate=True).document["lights"][-1]  # a light without <bsdf>
    m = np.asarray(light["shape"]["transform"][0]["matrix"])
    original = read_xml(path).root.children_of("shape")[0].get("to_world")
    corners = np.array([[x, y, 0, 1] for x in (-1, 1) for y in (-1, 1)])
    same = {tuple(np.round(p, 9)) for p in (corners @ original.T)}
    assert {tuple(np.round(p, 9)) for p in (corners @ m.T)} == same
    # the normal the project derives (cross of the edges) is Mitsuba's flipped normal
    ours = np.cross(m[:3, 0], m[:3, 1])
    scene = mi.load_file(str(path))
    si = scene.ray_intersect(mi.Ray3f(mi.Point3f(0.1, 3, 0.1), mi.Vector3f(0, -1, 0)))
    np.testing.assert_allclose(ours / np.linalg.norm(ours), np.array(si.n).ravel(), atol=1e-6)


def test13_light_orientation_matches_mitsuba(tmp_path, mi):
    """Lights keep the side Mitsuba emits from: a mirrored disk gets a
    to_world whose edge cross product is Mitsuba's normal, a flipped cube
    becomes a mesh with its triangles facing in; a spot keeps Mitsuba's axis."""
    path = _scene(
        tmp_path,
        """
    <shape type="disk"><transform name="to_world"><scale x="-1"/><translate z="2"/></transform>
        <emitter type="area"><rgb name="radiance" value="1"/></emitter></shape>
    <shape type="cube"><boolean name="flip_normals" value="true"/>
        <transform name="to_world"><translate x="5"/></transform>
        <emitter type="area"><rgb name="radiance" value="1"/></emitter></shape>
    <emitter type="spot" id="spot"><transform name="to_world">
        <lookat origin="1 2 3" target="0 -1 0"/></transform></emitter>""",
    )
    result = import_xml(path, approximate=True)  # lights without <bsdf>
    disk, cube, spot = result.document["lights"][1:]
    m = np.asarray(disk["shape"]["transform"][0]["matrix"])
    ours = np.cross(m[:3, 0], m[:3, 1])
    scene = mi.load_file(str(path))
    si = scene.ray_intersect(mi.Ray3f(mi.Point3f(0.3, 0.2, 5), mi.Vector3f(0, 0, -1)))
    np.testing.assert_allclose(ours / np.linalg.norm(ours), np.array(si.n).ravel(), atol=1e-6)
    mesh = result.meshes[cube["shape"]["file"]]
    tri = mesh.positions[mesh.indices]
    facing = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    assert (np.sum(facing * (tri.mean(axis=1) - [5, 0, 0]), axis=1) < 0).all()
    emitter = next(e for e in scene.emitters() if e.id() == "spot")
    world = np.array(emitter.world_transform().matrix).reshape(4, 4)
    np.testing.assert_allclose(spot["position"], world[:3, 3], atol=1e-6)
    np.testing.assert_allclose(spot["direction"], world[:3, 2], atol=1e-6)


def test14_serialized_mesh(tmp_path):
    _serialized(
        tmp_path / "two.serialized",
        [
            ([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [(0, 1, 2)]),
            ([(0, 0, 1), (2, 0, 1), (0, 2, 1), (2, 2, 1)], [(0, 1, 2), (1, 3, 2)]),
        ],
    )
    path = _scene(
        tmp_path,
        """<shape type="serialized"><string name="filename" value="two.serialized"/>
        <integer name="shape_index" value="1"/></shape>""",
    )
    result = import_xml(path)
    ((file, mesh),) = result.meshes.items()
    assert file == "meshes/two_1.ply" and mesh.triangle_count == 2
    assert mesh.positions[:, 2].tolist() == [1.0] * 4
    _serialized(tmp_path / "bad.serialized", [([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [(0, 1, 5)])])
    path = _scene(
        tmp_path,
        '<shape type="serialized"><string name="filename" value="bad.serialized"/></shape>',
    )
    assert "has face index 5, expected indices from 0 to 2 (its 3 vertices)" in _error(path)


def test15_a_million_triangles_in_seconds(tmp_path):
    n = 708  # 2 n^2 = 1.0e6 triangles
    xs, ys = np.meshgrid(np.linspace(0, 1, n + 1), np.linspace(0, 1, n + 1))
    pos = np.stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)], 1).astype("<f4")
    a = (np.arange(n)[None, :] + (n + 1) * np.arange(n)[:, None]).ravel()
    tri = np.concatenate(
        [np.stack([a, a + 1, a + n + 2], 1), np.stack([a, a + n + 2, a + n + 1], 1)]
    )
    _binary_ply(tmp_path / "big.ply", pos, tri)
    path = _scene(tmp_path, '<shape type="ply"><string name="filename" value="big.ply"/></shape>')
    start = time.perf_counter()
    result = import_xml(path)
    assert result.meshes["meshes/big.ply"].triangle_count == len(tri) > 1_000_000
    assert time.perf_counter() - start < 10.0


# ----------------------------------------------------------------------------
# BSDFs: one rule each
# ----------------------------------------------------------------------------


def test16_rule_functions():
    assert shininess_from_alpha(math.sqrt(2 / (40 + 2))) == pytest.approx(40)
    assert shininess_from_alpha(1.0) == 0 and shininess_from_alpha(2.0) == 0
    assert shininess_from_alpha(0.0) == SMOOTH_SHININESS == shininess_from_alpha(1e-4)
    assert dielectric_f0(1.5) == pytest.approx(0.04)
    assert conductor_f0(0.0, 1.0) == (1.0, 1.0, 1.0)  # a perfect mirror
    assert conductor_f0([1.5] * 3, [0.0] * 3) == pytest.approx((0.04,) * 3)  # k = 0: a dielectric


def test17_diffuse_is_exact(tmp_path):
    result = _bsdf_scene(
        tmp_path, '<bsdf type="diffuse"><rgb name="reflectance" value="0.2 0.4 0.6"/></bsdf>'
    )
    mat = _material(result)
    assert mat["kd"] == [0.2, 0.4, 0.6] and mat["ks"] == 0
    assert mat["physical"] == {
        "type": "diffuse",
        "reflectance": {"type": "rgb", "value": [0.2, 0.4, 0.6]},
    }
    row = next(r for r in result.rows if r.source.startswith("<bsdf"))
    assert row.status == "exact"


def test18_plastic_and_roughplastic(tmp_path, mi):
    smooth = _material(_bsdf_scene(tmp_path, '<bsdf type="plastic"/>'))
    eta = 1.49 / 1.000277  # Mitsuba's polypropylene / air
    assert smooth["kd"] == 0.5 and smooth["ks"] == pytest.approx(dielectric_f0(eta), rel=1e-5)
    assert smooth["shininess"] == SMOOTH_SHININESS
    rough = _material(
        _bsdf_scene(
            tmp_path,
            """<bsdf type="roughplastic">
        <float name="alpha" value="0.25"/><float name="int_ior" value="1.5"/><float name="ext_ior" value="1"/>
        <rgb name="diffuse_reflectance" value="0.3 0.2 0.1"/>
        <rgb name="specular_reflectance" value="0.5"/></bsdf>""",
        )
    )
    assert rough["kd"] == [0.3, 0.2, 0.1] and rough["ks"] == pytest.approx(0.02)
    assert rough["shininess"] == pytest.approx(2 / 0.25**2 - 2)


def test19_conductors_from_named_data_and_eta_k(tmp_path, mi):
    gold = _material(
        _bsdf_scene(
            tmp_path,
            """<bsdf type="roughconductor">
        <string name="material" value="Au"/><float name="alpha" value="0.2"/></bsdf>""",
        )
    )
    params = mi.traverse(mi.load_dict({"type": "conductor", "material": "Au"}))
    expected = conductor_f0(
        np.array(params["eta.value"]).ravel(), np.array(params["k.value"]).ravel()
    )
    assert gold["kd"] == 0 and gold["ks"] == pytest.approx(list(expected), rel=1e-6)
    assert gold["shininess"] == pytest.approx(48)
    mirror = _material(_bsdf_scene(tmp_path, '<bsdf type="conductor"/>'))  # Mitsuba's "none"
    assert mirror["ks"] == 1.0 and mirror["shininess"] == SMOOTH_SHININESS
    given = _material(
        _bsdf_scene(
            tmp_path,
            """<bsdf type="roughconductor">
        <rgb name="eta" value="0.2 0.9 1.1"/><rgb name="k" value="3 2.5 2"/>
        <float name="alpha_u" value="0.1"/><float name="alpha_v" value="0.4"/></bsdf>""",
        )
    )
    assert given["ks"] == pytest.approx(list(conductor_f0([0.2, 0.9, 1.1], [3, 2.5, 2])), rel=1e-6)
    assert given["shininess"] == pytest.approx(2 / 0.04 - 2)  # sqrt(0.1 * 0.4) = 0.2


def test20_dielectrics(tmp_path):
    glass = _material(_bsdf_scene(tmp_path, '<bsdf type="dielectric"/>'))
    eta = 1.5046 / 1.000277  # Mitsuba's bk7 / air
    f0 = dielectric_f0(eta)
    assert glass["kd"] == 0 and glass["ks"] == pytest.approx(f0, rel=1e-5)
    assert glass["transmission"] == pytest.approx(1 - f0, rel=1e-6)
    assert glass["ior"] == pytest.approx(eta, rel=1e-6) and glass["shininess"] == SMOOTH_SHININESS
    water = _material(
        _bsdf_scene(
            tmp_path,
            """<bsdf type="roughdielectric">
        <string name="int_ior" value="water"/><float name="ext_ior" value="1"/>
        <float name="alpha" value="0.1"/></bsdf>""",
        )
    )
    assert water["ior"] == pytest.approx(1.333, abs=1e-4) and water["shininess"] == pytest.approx(
        198
    )
    thin = _material(
        _bsdf_scene(
            tmp_path,
            """<bsdf type="thindielectric">
        <float name="int_ior" value="1.5"/><float name="ext_ior" value="1"/></bsdf>""",
        )
    )
    assert thin["ks"] == pytest.approx(2 * 0.04 / 1.04) and thin["transmission"] == pytest.approx(
        1 - 0.08 / 1.04
    )


def test21_principled(tmp_path):
    metal = _material(
        _bsdf_scene(
            tmp_path,
            """<bsdf type="principled">
        <rgb name="base_color" value="0.9 0.6 0.2"/><float name="metallic" value="1"/>
        <float name="roughness" value="0.3"/></bsdf>""",
        )
    )
    assert metal["kd"] == 0 and metal["ks"] == pytest.approx([0.9, 0.6, 0.2])
    assert metal["shininess"] == pytest.approx(2 / 0.09**2 - 2)
    plastic = _material(_bsdf_scene(tmp_path, '<bsdf type="principled"/>'))  # Mitsuba's defaults
    assert plastic["kd"] == 0.5 and plastic["ks"] == pytest.approx(0.04)  # specular 0.5: F0 0.04
    glassy = _material(
        _bsdf_scene(
            tmp_path,
            """<bsdf type="principled">
        <float name="spec_trans" value="0.5"/><float name="eta" value="1.33"/></bsdf>""",
        )
    )
    assert (
        glassy["kd"] == 0.25
        and glassy["transmission"] == 0.5
        and glassy["ior"] == pytest.approx(1.33)
    )


def test22_twosided_and_the_user_bsdf_kept(tmp_path):
    result = _bsdf_scene(
        tmp_path,
        """<bsdf type="twosided"><bsdf type="roughplastic">
        <spectrum name="diffuse_reflectance" value="400:0.5, 700:0.5"/></bsdf></bsdf>""",
    )
    mat = _material(result)
    assert mat["physical"] == {
        "type": "twosided",
        "bsdf": {
            "type": "roughplastic",
            "diffuse_reflectance": {"type": "spectrum", "value": [[400.0, 0.5], [700.0, 0.5]]},
        },
    }
    assert mat["kd"]["rgb"] == pytest.approx([0.4977, 0.4999, 0.4975], abs=1e-3)  # Mitsuba's RGB
    assert backend.mitsuba().load_dict(mat["physical"]) is not None  # a valid Mitsuba dict


def test23_physical_dicts_load_in_mitsuba(mi, fixture_scene):
    """Every material's ``physical`` is a Mitsuba dict (relative file names,
    transforms as lists) that loads once made absolute."""
    for key, mat in fixture_scene.document["materials"].items():
        bsdf = mi.load_dict(physical_to_mitsuba(mat["physical"], DATA))
        assert bsdf is not None, key
    floor = mi.traverse(
        mi.load_dict(
            physical_to_mitsuba(fixture_scene.document["materials"]["floor"]["physical"], DATA)
        )
    )
    assert np.array(floor["reflectance.to_uv"].matrix)[0, 0] == 4.0


def test24_textures(tmp_path, fixture_scene):
    mats = fixture_scene.document["materials"]
    assert mats["floor"]["kd"] == {
        "texture": "checkerboard",
        "color0": 0.8,
        "color1": [0.2, 0.3, 0.4],
        "to_uv": [[4.0, 0.0, 0.0], [0.0, 4.0, 0.0], [0.0, 0.0, 1.0]],
    }
    assert mats["wood"]["kd"] == {"texture": "bitmap", "filename": "textures/grid.png"}
    assert mats["wood"]["physical"]["reflectance"]["filename"] == "textures/grid.png"
    # a texture where Phong takes a number: its mean, approximated
    (tmp_path / "textures").mkdir()
    (tmp_path / "textures" / "g.png").write_bytes((DATA / "textures" / "grid.png").read_bytes())
    bsdf = """<bsdf type="roughplastic">
        <texture type="checkerboard" name="specular_reflectance">
            <rgb name="color0" value="1"/><rgb name="color1" value="0"/></texture></bsdf>"""
    path = _scene(tmp_path, f'<shape type="sphere">{bsdf}</shape>')
    # an import approximation (Phong's ks is one colour): refused, then accepted
    assert "specular_reflectance is a checkerboard texture" in _error(path)
    result = import_xml(path, approximate=True)
    assert _material(result)["ks"] == pytest.approx(0.5 * dielectric_f0(1.49 / 1.000277), rel=1e-4)
    tex_row = next(r for r in result.rows if r.source.startswith("<texture"))
    assert tex_row.status == "approximated" and "mean" in tex_row.became
    # R3 takes the mean too: the same ks in every render
    assert _material(result)["physical"]["specular_reflectance"] == {
        "type": "rgb",
        "value": [0.5, 0.5, 0.5],
    }


def test25_default_bsdf_and_description(tmp_path, fixture_scene):
    doc = fixture_scene.document
    assert doc["materials"]["default"] == {
        "kd": 0.5,
        "ks": 0.0,
        "twosided": False,
        "physical": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.5, 0.5, 0.5]}},
    }
    assert doc["shapes"][5]["material"] == "default"
    assert doc["name"] == "scene"
    assert doc["description"] == (
        "A small test scene: every supported element once, in Mitsuba 3's "
        "own XML. Imported from scene.xml (Mitsuba 3 XML)."
    )


# ----------------------------------------------------------------------------
# Emitters, sensor settings
# ----------------------------------------------------------------------------


def test26_emitters(fixture_scene):
    lights = fixture_scene.document["lights"]
    area, point, spot, directional, constant = lights
    assert (
        area["type"] == "area"
        and area["radiance"] == [5.0, 4.5, 4.0]
        and area["shape"]["type"] == "disk"
    )
    assert point == {"type": "point", "position": [2.0, 3.0, 1.0], "intensity": 3.0}
    direction = np.array([2, -3, -2]) / math.sqrt(17)
    assert spot["position"] == [-2.0, 3.0, 2.0] and spot["direction"] == pytest.approx(
        direction.tolist()
    )
    assert (spot["cutoff_angle"], spot["beam_width"], spot["falloff"]) == (30.0, 22.5, "mitsuba")
    assert directional["direction"] == pytest.approx([0, -math.sqrt(0.5), -math.sqrt(0.5)])
    assert constant == {"type": "constant", "radiance": 0.05}


def test27_point_from_to_world_and_render_settings(tmp_path):
    path = _write(
        tmp_path,
        """<scene version="3.0.0">
      <sensor type="perspective"><sampler type="stratified"><integer name="sample_count" value="9"/></sampler></sensor>
      <integrator type="path"/>
      <emitter type="point"><transform name="to_world"><translate value="1 2 3"/></transform></emitter>
    </scene>""",
    )
    assert "default hdrfilm and its gaussian reconstruction filter" in _error(path)
    result = import_xml(path, approximate=True)
    doc = result.document
    assert doc["lights"][0]["position"] == [1.0, 2.0, 3.0] and doc["lights"][0]["intensity"] == 1.0
    assert (doc["camera"]["width"], doc["camera"]["height"]) == (768, 576)  # Mitsuba's default film
    assert doc["render"] == {"spp": 9, "seed": 0, "max_depth": 64}
    warnings = " ".join(result.warnings)
    assert "capped at 64" in warnings and "stratified" in warnings and "gaussian" in warnings


def test28_mirrored_camera_is_approximated(tmp_path):
    path = _write(
        tmp_path,
        """<scene version="3.0.0"><sensor type="perspective">
        <transform name="to_world"><scale x="-1"/><lookat origin="0 0 5" target="0 0 0"/></transform>
        </sensor><emitter type="constant"/></scene>""",
    )
    with pytest.raises(SceneError) as info:  # and Mitsuba's default film: one line each
        import_xml(path)
    lines = str(info.value).splitlines()
    assert len(lines) == 2 and "a mirrored to_world" in lines[0] and "gaussian" in lines[1]
    row = next(r for r in import_xml(path, approximate=True).rows if r.source.startswith("<sensor"))
    assert row.status == "approximated" and "flipped left to right" in row.note


# ----------------------------------------------------------------------------
# Bad input: one line, naming the file, the line and the element
# ----------------------------------------------------------------------------


def test29_malformed_xml_names_its_line(tmp_path):
    path = _write(tmp_path, '<scene version="3.0.0">\n  <shape type="sphere">\n</scene>\n')
    assert _error(path) == f"{path}:3: malformed XML: mismatched tag (column 3)"


def test30_unknown_plugin(tmp_path):
    path = _scene(
        tmp_path, '<emitter type="projector"><string name="filename" value="sky.exr"/></emitter>'
    )
    assert _error(path) == (
        f"{path}:10: <emitter type='projector'>: unsupported emitter plugin "
        "'projector', expected one of point, directional, spot, area, constant, envmap"
    )
    path = _scene(tmp_path, '<shape type="instance"/>')
    assert (
        "<shape type='instance'>: unsupported shape plugin 'instance', expected one of obj"
        in _error(path)
    )
    path = _scene(tmp_path, '<shape type="sphere"><bsdf type="hair"/></shape>')
    assert (
        ":10: <bsdf type='hair'>: unsupported bsdf plugin 'hair', expected one of diffuse"
        in _error(path)
    )
    path = _scene(tmp_path, '<shape type="sphere"><flaot name="radius" value="1"/></shape>')
    assert ":10: <flaot name='radius'>: unsupported XML element" in _error(path)


def test31_missing_include_and_include_cycle(tmp_path):
    path = _scene(tmp_path, '<include filename="nope.xml"/>')
    assert _error(path) == f"{path}:10: <include>: included file 'nope.xml' not found"
    _write(tmp_path, '<scene version="3.0.0"><include filename="a.xml"/></scene>', "b.xml")
    _write(tmp_path, '<scene version="3.0.0">\n<include filename="b.xml"/></scene>', "a.xml")
    path = _scene(tmp_path, '<include filename="a.xml"/>')
    text = _error(path)
    assert text == (
        f"{tmp_path}/b.xml:1: <include>: include cycle: {path} -> {tmp_path}/a.xml -> "
        f"{tmp_path}/b.xml -> {tmp_path}/a.xml"
    )


def test32_missing_mesh_and_nan_vertices(tmp_path):
    path = _scene(
        tmp_path, '<shape type="obj" id="bunny"><string name="filename" value="bunny.obj"/></shape>'
    )
    assert (
        _error(path) == f"{path}:10: <shape type='obj' id='bunny'>: mesh file 'bunny.obj' not found"
    )
    _binary_ply(tmp_path / "nan.ply", [(0, 0, 0), (1, math.nan, 0), (0, 1, 0)], [(0, 1, 2)])
    path = _scene(tmp_path, '<shape type="ply"><string name="filename" value="nan.ply"/></shape>')
    assert _error(path) == (
        f"{path}:10: <shape type='ply'>: mesh file '{tmp_path}/nan.ply' has "
        "non-finite vertex positions (NaN or inf)"
    )
    (tmp_path / "nan.obj").write_text("v 0 0 0\nv 1 nan 0\nv 0 1 0\nf 1 2 3\n")
    path = _scene(tmp_path, '<shape type="obj"><string name="filename" value="nan.obj"/></shape>')
    text = _error(path)
    assert text.startswith(f"{path}:10: <shape type='obj'>: ") and "nan.obj" in text
    _ply(tmp_path / "bad.ply", [(0, 0, 0), (1, 0, 0), (0, 1, 0)], [(0, 1, 7)])
    path = _scene(tmp_path, '<shape type="ply"><string name="filename" value="bad.ply"/></shape>')
    assert "has face index 7, expected indices from 0 to 2" in _error(path)


def test33_parameter_without_default_or_value(tmp_path):
    path = _scene(tmp_path, '<shape type="sphere"><float name="radius" value="$size"/></shape>')
    assert _error(path) == (
        f"{path}:10: <float name='radius'>: undefined parameter $size "
        "(no <default> for it and no value given)"
    )
    assert import_xml(path, {"size": "2"}).document["shapes"][0]["radius"] == 2.0


def test34_paths_may_not_escape_the_folder(tmp_path):
    inner = tmp_path / "inner"
    _ply(tmp_path / "outside.ply", [(0, 0, 0), (1, 0, 0), (0, 1, 0)], [(0, 1, 2)])
    _write(tmp_path, '<scene version="3.0.0"><bsdf type="diffuse" id="x"/></scene>', "shared.xml")
    path = _scene(
        inner, '<shape type="ply"><string name="filename" value="../outside.ply"/></shape>'
    )
    assert _error(path) == (
        f"{path}:10: <shape type='ply'>: mesh file '../outside.ply' is outside "
        f"the scene's folder {inner} (--allow-outside reads it; allow_outside=True in Python)"
    )
    assert import_xml(path, allow_outside=True).meshes["meshes/outside.ply"].triangle_count == 1
    path = _scene(inner, '<include filename="../shared.xml"/>')
    assert "<include>: included file '../shared.xml' is outside the scene's folder" in _error(path)
    path = _scene(inner, '<shape type="ply"><string name="filename" value="/etc/passwd"/></shape>')
    assert "is outside the scene's folder" in _error(path)
    (inner / "link.ply").symlink_to(tmp_path / "outside.ply")
    path = _scene(inner, '<shape type="ply"><string name="filename" value="link.ply"/></shape>')
    assert "is outside the scene's folder" in _error(path)


@pytest.mark.parametrize(
    "body, expected",
    [
        ('<ref id="ghost"/>', "<ref id='ghost'>: unresolved reference: no object has id='ghost'"),
        (
            '<bsdf type="diffuse" id="a"/><bsdf type="diffuse" id="a"/>',
            "duplicate id 'a' (first at",
        ),
        (
            '<shape type="sphere"><float name="radius" value="1"/><float name="radius" value="2"/></shape>',
            "<float name='radius'>: property 'radius' is given twice (first at line 10)",
        ),
        (
            '<shape type="sphere"><float name="radius" value="big"/></shape>',
            "<float name='radius'>: could not parse floating point value 'big'",
        ),
        (
            '<shape type="sphere"><point name="center" x="1"/></shape>',
            "missing required attribute 'y'",
        ),
        (
            '<shape type="sphere"><transform name="to_world"><rotate angle="3"/></transform></shape>',
            "<rotate>: rotation axis cannot be zero",
        ),
        (
            '<shape type="sphere"><transform name="to_world"><matrix value="1 2 3"/></transform></shape>',
            "a matrix needs 9 or 16 values, got 3",
        ),
        ('<shape type="sphere"><translate x="1"/></shape>', "can only appear inside a <transform>"),
        (
            '<shape type="sphere"><float name="radiuss" value="1"/></shape>',
            "<shape type='sphere'>: Mitsuba refuses it: Found 1 unreferenced property",
        ),
        (
            '<shape type="sphere"><bsdf type="dielectric"><string name="int_ior" value="unobtainium"/></bsdf></shape>',
            'Unable to find an IOR value for "unobtainium"',
        ),
        (
            '<shape type="sphere"><shape type="sphere"/><shape type="disk"/></shape>',
            "Mitsuba refuses it",
        ),
        (
            '<bsdf type="diffuse" id="a"><ref id="b"/></bsdf><bsdf type="diffuse" id="b"><ref id="a"/></bsdf>'
            '<shape type="sphere"><ref id="a"/></shape>',
            "circular reference",
        ),
    ],
)
def test35_more_bad_input(tmp_path, body, expected):
    text = _error(_scene(tmp_path, body))
    assert text.startswith(f"{tmp_path}/scene.xml:1") and expected in text, text


def test36_version_and_root(tmp_path):
    path = _write(tmp_path, '<scene><shape type="sphere"/></scene>')
    assert "missing version attribute" in _error(path)
    path = _write(tmp_path, '<scene version="3.0"><shape type="sphere"/></scene>')
    assert "invalid version number '3.0'" in _error(path)
    path = _write(tmp_path, '<shape version="3.0.0" type="sphere"/>')
    assert "the root element must be <scene>" in _error(path)
    assert _error(tmp_path / "absent.xml") == f"{tmp_path}/absent.xml: no such scene file"


def test37_old_files_are_upgraded(tmp_path):
    path = _write(
        tmp_path,
        """<scene version="0.6.0">
      <shape type="sphere"><bsdf type="diffuse"><rgb name="diffuseReflectance" value="0.3"/></bsdf></shape>
      <shape type="sphere"><bsdf type="roughplastic"><float name="intIOR" value="1.5"/></bsdf></shape>
    </scene>""",
    )
    shapes = read_xml(path).root.children_of("shape")
    assert shapes[0].children_of("bsdf")[0].get("reflectance") == (0.3, 0.3, 0.3)
    assert shapes[1].children_of("bsdf")[0].get("int_ior") == 1.5


def test38_rows_cover_every_element(fixture_scene):
    sources = [r.source for r in fixture_scene.rows]
    for element in (
        "<sensor type='perspective' id='camera'>",
        "<film type='hdrfilm'>",
        "<rfilter type='box'>",
        "<sampler type='independent'>",
        "<integrator type='path'>",
        "<shape type='obj' id='triangle'>",
        "<bsdf type='twosided' id='gold'>",
        "<texture type='bitmap' name='reflectance'>",
        "<emitter type='spot'>",
        "<emitter type='area'>",
        "<shape type='disk' id='lamp'>",
    ):
        assert any(s.startswith(element) for s in sources), element
    assert all(r.status in ("exact", "approximated", "dropped") for r in fixture_scene.rows)
    assert all(r.note for r in fixture_scene.rows if r.status != "exact")
    assert fixture_scene.format == "xml" and fixture_scene.source == str(SCENE)
    assert len(fixture_scene.files) == 5


def test39_the_loader_accepts_the_document(fixture_scene):
    from compare.scene.load import parse_scene

    scene = parse_scene(fixture_scene.document, path=SCENE, meshes=fixture_scene.meshes)
    assert scene.materials and scene.lights


# ----------------------------------------------------------------------------
# Files Mitsuba loads that were refused (issue 21): an area emitter attached by
# <ref>, a <path> in an include, files outside the folder with --allow-outside
# ----------------------------------------------------------------------------

FOREIGN = Path(__file__).resolve().parents[2] / "examples" / "foreign"
DATA_CBOX = FOREIGN / "mitsuba_data_cbox"
DOCS_SPOT = FOREIGN / "mitsuba_data_docs" / "docs" / "scenes" / "emitter_spot_no_texture.xml"
_AREA = '<emitter type="area" id="lamp"><rgb name="radiance" value="4, 3, 2"/></emitter>'
_BLACK = '<bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf>'


def test40_area_emitter_declared_at_the_top_and_attached_by_ref(tmp_path, mi):
    """Mitsuba's rule, checked on Mitsuba: a top-level area emitter with an id
    is the light of the shape that refers to it (by a bare or a named
    ``<ref>``); one that no shape refers to is loaded without light; one that
    two shapes refer to is refused."""
    for ref in ('<ref id="lamp"/>', '<ref name="light" id="lamp"/>'):
        path = _scene(tmp_path, f'{_AREA}<shape type="rectangle">{_BLACK}{ref}</shape>')
        assert len(mi.load_file(str(path)).emitters()) == 2  # the point light and the area
        result = import_xml(path)
        area = [light for light in result.document["lights"] if light["type"] == "area"]
        assert area == [{"type": "area", "radiance": [4.0, 3.0, 2.0], "shape": area[0]["shape"]}]
        assert area[0]["shape"]["type"] == "rectangle" and not result.document["shapes"]
        row = next(r for r in result.rows if r.source.startswith("<emitter type='area'"))
        assert row.became.startswith("lights[1].radiance") and row.status == "exact"

    path = _scene(tmp_path, f'{_AREA}<shape type="sphere"/>')
    assert len(mi.load_file(str(path)).emitters()) == 1  # the point light alone
    result = import_xml(path)
    assert [light["type"] for light in result.document["lights"]] == ["point"]
    row = next(r for r in result.rows if r.source.startswith("<emitter type='area'"))
    assert row.status == "dropped" and "attached to no shape" in row.note

    path = _scene(
        tmp_path,
        f'{_AREA}<shape type="sphere">{_BLACK}<ref id="lamp"/></shape>'
        f'<shape type="disk">{_BLACK}<ref id="lamp"/></shape>',
    )
    with pytest.raises(Exception, match="only be attached to a single shape"):
        mi.load_file(str(path))
    text = _error(path)
    assert text.startswith(f"{path}:10: <emitter type='area' id='lamp'>: ") and (
        "attached to one shape only" in text and "<shape type='disk'>" in text
    ), text


def test41_the_data_repositorys_cornell_box(mi):
    """``cbox-rgb.xml`` with its fragments (Mitsuba's data repository): the
    emitter by reference, the meshes named relative to the top file from an
    included fragment; its one import approximation is the luminaire's
    reflecting BSDF. ``cbox-spectral.xml``: its spectra read as Mitsuba's RGB
    of them, the values ``mi.load_file`` gives its BSDFs."""
    path = DATA_CBOX / "cbox-rgb.xml"
    with pytest.raises(SceneError, match="area light whose surface also reflects light"):
        import_xml(path)
    result = import_xml(path, approximate=True)
    assert [a.element for a in result.approximations] == ["<shape type='obj'>"]
    doc = result.document
    assert [light["type"] for light in doc["lights"]] == ["area"]
    assert doc["lights"][0]["radiance"] == [18.387, 10.9873, 2.75357]
    assert len(doc["shapes"]) == 7 and len(result.meshes) == 8
    assert (doc["camera"]["width"], doc["render"]["spp"], doc["render"]["max_depth"]) == (
        256,
        256,
        6,
    )
    assert {s["material"] for s in doc["shapes"]} == {"white", "green", "red", "box"}
    assert f"{DATA_CBOX}/fragments/shapes.xml" in result.files

    spectral = import_xml(DATA_CBOX / "cbox-spectral.xml", approximate=True)
    theirs = {
        shape.bsdf().id(): np.asarray(mi.traverse(shape.bsdf())["reflectance.value"]).ravel()
        for shape in mi.load_file(str(DATA_CBOX / "cbox-spectral.xml"), optimize=False).shapes()
    }
    for key in ("white", "red", "green", "box"):
        kd = spectral.document["materials"][key]["kd"]
        kd = kd["rgb"] if isinstance(kd, dict) else kd
        np.testing.assert_array_equal(
            np.broadcast_to(np.float32(kd), (3,)), theirs[key].astype(np.float32)
        )
        assert spectral.document["materials"][key]["physical"]["reflectance"]["type"] == "spectrum"
    assert spectral.document["materials"]["red"]["kd"] != result.document["materials"]["red"]["kd"]


def _obj(path: Path, x: float):
    """A one-triangle OBJ file whose first vertex is at (x, 0, 0): which file
    was read shows in the vertices."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(f"v {x} 0 0\nv {x + 1} 0 0\nv {x} 1 0\nf 1 2 3\n")


def _mesh_scene(tmp_path) -> Path:
    """Files that only Mitsuba's resolver rule tells apart (module docstring of
    compare.scene.mitsuba_xml): a mesh named in an include is looked for beside
    the top file, not the include; the top file's <path> reaches the include's
    meshes even when written after the include; an include's own <path> (its
    folder, or found through the resolver) finds its includes and spectrum
    files, but no mesh; an include's include is looked for in its folder first."""
    top = tmp_path / "top"
    _obj(top / "m.obj", 1)
    _obj(top / "inc" / "m.obj", 2)
    _obj(top / "p1" / "m2.obj", 3)
    (top / "inc" / "q").mkdir(parents=True)
    (top / "inc" / "q" / "s.spd").write_text("400 0.1\n700 0.1\n")
    (top / "s.spd").write_text("400 0.9\n700 0.9\n")
    (top / "shared").mkdir()
    (top / "shared" / "t.spd").write_text("400 0.3\n700 0.3\n")
    _write(
        top,
        """<scene version="3.0.0">
 <path value="q"/>
 <path value="shared"/>
 <shape type="obj" id="A_m"><string name="filename" value="m.obj"/></shape>
 <shape type="obj" id="A_m2"><string name="filename" value="m2.obj"/></shape>
 <include filename="b.xml"/>
 <include filename="c.xml"/>
 <shape type="sphere" id="A_s"><bsdf type="diffuse" id="S_s">
   <spectrum name="reflectance" filename="s.spd"/></bsdf></shape>
 <shape type="sphere" id="A_t"><bsdf type="diffuse" id="S_t">
   <spectrum name="reflectance" filename="t.spd"/></bsdf></shape>
</scene>""",
        "inc/a.xml",
    )
    _write(
        top,
        '<scene version="3.0.0"><shape type="obj" id="B_inc">'
        '<string name="filename" value="m.obj"/></shape></scene>',
        "inc/b.xml",
    )
    _write(
        top,
        '<scene version="3.0.0"><shape type="obj" id="B_top">'
        '<string name="filename" value="m.obj"/></shape></scene>',
        "b.xml",
    )
    _write(
        top,
        '<scene version="3.0.0"><shape type="obj" id="C_q">'
        '<string name="filename" value="m2.obj"/></shape></scene>',
        "inc/q/c.xml",
    )
    return _scene(
        top,
        '<include filename="inc/a.xml"/>\n<path value="p1"/>\n'
        '<shape type="obj" id="T_m2"><string name="filename" value="m2.obj"/></shape>',
    )


def _same_files_as_mitsuba(mi, result, path, **kwargs):
    """Every mesh of ``result`` holds the world-space vertices of the shape of
    the same id that ``mi.load_file`` builds (no merging), and every shape
    Mitsuba builds is in ``result``."""
    theirs = {
        s.id(): np.asarray(mi.traverse(s)["vertex_positions"]).reshape(-1, 3)
        for s in mi.load_file(str(path), optimize=False, **kwargs).shapes()
        if s.is_mesh()
    }
    ours = {Path(f).stem: m.positions for f, m in result.meshes.items()}
    assert set(ours) == set(theirs), (sorted(ours), sorted(theirs))
    for key, positions in theirs.items():
        np.testing.assert_array_equal(ours[key], positions, err_msg=key)
    return ours


def test42_files_are_found_as_mi_load_file_finds_them(tmp_path, mi):
    path = _mesh_scene(tmp_path)
    result = import_xml(path)
    ours = _same_files_as_mitsuba(mi, result, path)
    firsts = {key: float(p[0, 0]) for key, p in ours.items()}
    assert firsts == {"A_m": 1.0, "A_m2": 3.0, "B_inc": 1.0, "C_q": 3.0, "T_m2": 3.0}
    theirs = {
        s.bsdf().id(): np.float32(np.asarray(mi.traverse(s.bsdf())["reflectance.value"]).ravel())
        for s in mi.load_file(str(path), optimize=False).shapes()
        if not s.is_mesh()
    }
    assert set(theirs) == {"S_s", "S_t"}
    for key, value in theirs.items():
        kd = result.document["materials"][key]["kd"]
        kd = kd["rgb"] if isinstance(kd, dict) else kd
        np.testing.assert_array_equal(np.broadcast_to(np.float32(kd), (3,)), value)
    # s.spd from the include's <path value="q"/> (not the top's 0.9), t.spd from shared/
    assert theirs["S_s"].max() < 0.2 and 0.2 < theirs["S_t"].min() < 0.4
    # an include's <path> finds no mesh, in Mitsuba as here
    (path.parent / "inc" / "q" / "only_q.obj").write_text((path.parent / "m.obj").read_text())
    lonely = _write(
        path.parent,
        '<scene version="3.0.0"><path value="q"/><shape type="obj">'
        '<string name="filename" value="only_q.obj"/></shape></scene>',
        "inc/lonely.xml",
    )
    refusing = _scene(
        path.parent, f'<include filename="{lonely.relative_to(path.parent)}"/>', name="r.xml"
    )
    with pytest.raises(Exception, match="file not found"):
        mi.load_file(str(refusing))
    assert _error(refusing).endswith("<shape type='obj'>: mesh file 'only_q.obj' not found")


def test43_a_path_in_an_include_as_mitsubas_docs_scene_has_it(mi):
    """Mitsuba's documentation scene ``emitter_spot_no_texture.xml``: its
    include's ``<path value="../../common"/>`` does not exist beside the
    include and is found through the resolver; the plane's mesh comes from
    ``common/``, outside the scene's folder: refused, naming the command
    line's flag, and read with it, as ``mi.load_file`` reads it."""
    text = _error(DOCS_SPOT)
    assert text.startswith(f"{DOCS_SPOT.parent}/include/emitter_scene.xml:49: ") and (
        "mesh file 'meshes/matpreview.serialized' is outside the scene's folder" in text
    )
    assert "--allow-outside reads it" in text and "pass allow_outside" not in text
    result = import_xml(DOCS_SPOT, allow_outside=True)
    ours = _same_files_as_mitsuba(mi, result, DOCS_SPOT)
    assert set(ours) == {"shape-plane"} and len(ours["shape-plane"]) == 289
    assert [light["type"] for light in result.document["lights"]] == ["constant", "spot", "spot"]


def test44_textures_outside_the_folder_with_allow_outside(tmp_path):
    """A bitmap outside the scene's folder: refused at its XML element, naming
    the command line's flag; read with ``allow_outside``, its document names
    it relative to the scene's folder."""
    (tmp_path / "tex").mkdir()
    (tmp_path / "tex" / "grid.png").write_bytes((DATA / "textures" / "grid.png").read_bytes())
    bitmap = (
        '<shape type="rectangle"><bsdf type="diffuse"><texture type="bitmap" name="reflectance">'
        '<string name="filename" value="../tex/grid.png"/></texture></bsdf></shape>'
    )
    path = _scene(tmp_path / "scene", bitmap)
    assert _error(path) == (
        f"{path}:10: <texture type='bitmap' name='reflectance'>: texture '../tex/grid.png' is "
        f"outside the scene's folder {path.parent} (--allow-outside reads it; "
        "allow_outside=True in Python)"
    )
    result = import_xml(path, allow_outside=True)
    assert _material(result)["kd"] == {"texture": "bitmap", "filename": "../tex/grid.png"}
    assert f"{tmp_path}/tex/grid.png" in result.files


def test_envmap_is_imported_with_its_rotation_and_a_scaled_one_is_refused(tmp_path):
    """``<emitter type='envmap'>`` becomes an ``envmap`` light (its file, scale
    and to_world's rotation; the render matches Mitsuba's bit for bit:
    tests/scene/test_import_xml_render.py, case ``envmap``); a to_world that
    scales or mirrors the map is refused at its element."""
    from compare.io.exr import write_exr  # noqa: PLC0415 - only this test writes a map

    write_exr(tmp_path / "sky.exr", np.full((9, 16, 3), 0.5, np.float32))
    path = _scene(
        tmp_path,
        '<emitter type="envmap"><string name="filename" value="sky.exr"/>'
        '<float name="scale" value="2"/><transform name="to_world">'
        '<rotate y="1" angle="90"/></transform></emitter>',
    )
    (light,) = [l for l in import_xml(path).document["lights"] if l["type"] == "envmap"]
    assert light["filename"] == "sky.exr" and light["scale"] == 2.0
    np.testing.assert_allclose(
        np.asarray(light["transform"][0]["matrix"])[:3, :3] @ [0, 0, -1], [-1, 0, 0], atol=1e-12
    )
    path = _scene(
        tmp_path,
        '<emitter type="envmap"><string name="filename" value="sky.exr"/>'
        '<transform name="to_world"><scale value="2"/></transform></emitter>',
    )
    assert "<emitter type='envmap'>: its to_world is not a rotation" in _error(path)
