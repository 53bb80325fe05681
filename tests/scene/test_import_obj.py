"""The OBJ + MTL importer (compare.scene.import_obj): geometry, the MTL rule table,
the overlay, the defaults, and every bad input named with its file and line.

Fixtures are under tests/scene/data/obj/ (box/ is a Cornell-like scene for the
suite); bad inputs are written inline into tmp_path.
"""

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from compare.scene.import_obj import (
    DEFAULT_KD,
    FRAMING_ELEVATION,
    FRAMING_FOV,
    OVERLAY_SUFFIX,
    apply_overlay,
    default_camera,
    import_obj,
    overlay_path,
    read_obj,
    read_overlay,
)
from compare.scene.schema import SceneError

DATA = Path(__file__).parent / "data" / "obj"
BOX = DATA / "box" / "box.obj"


def write(folder: Path, name: str, text) -> Path:
    """Write ``text`` (str or bytes) to folder/name, creating folders; returns the path."""
    path = folder / name
    path.parent.mkdir(parents=True, exist_ok=True)
    (path.write_bytes if isinstance(text, bytes) else path.write_text)(text)
    return path


def triangles(mesh) -> np.ndarray:
    """(F, 3, 3) corner positions of a MeshArrays, in order."""
    return mesh.positions[mesh.indices]


def face_normals(mesh) -> np.ndarray:
    """Unit geometric normals of a MeshArrays' triangles (counter-clockwise front)."""
    t = triangles(mesh).astype(float)
    n = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def same(found: dict, expected: dict) -> bool:
    """Two material dicts with the same keys and values equal to float precision."""
    return found.keys() == expected.keys() and all(
        np.allclose(found[k], expected[k])
        if not isinstance(expected[k], dict)
        else found[k] == expected[k]
        for k in expected
    )


def rows_about(result, text: str) -> list:
    return [r for r in result.rows if text in r.source]


def problem(exc) -> str:
    assert len(exc.value.problems) == 1
    return exc.value.problems[0]


# ----------------------------------------------------------------------------
# The box: emissive ceiling light, coefficients as written
# ----------------------------------------------------------------------------


def test_box_coefficients_equal_the_files_and_the_light_is_an_area_light():
    result = import_obj(BOX)
    doc = result.document
    assert result.format == "obj" and result.source == str(BOX)
    assert result.files == (str(BOX), str(BOX.with_suffix(".mtl")))
    assert doc["materials"] == {
        "white": {"kd": [0.885809, 0.698859, 0.666422], "ka": [0.885809, 0.698859, 0.666422]},
        "red": {"kd": [0.570068, 0.043014, 0.044371], "ka": [0.570068, 0.043014, 0.044371]},
        "green": {"kd": [0.105421, 0.37798, 0.076425], "ka": [0.105421, 0.37798, 0.076425]},
        "block": {
            "kd": [0.7, 0.68, 0.66],
            "ks": [0.2, 0.2, 0.2],
            "ka": [0.7, 0.68, 0.66],
            "shininess": 20.0,
        },
    }
    # the emissive material is a light, not a shape or a material
    assert doc["lights"] == [
        {
            "type": "area",
            "radiance": [18.387, 13.9873, 6.75357],
            "shape": {"type": "mesh", "file": "meshes/light.ply", "face_normals": True},
        }
    ]
    assert [s["material"] for s in doc["shapes"]] == ["white", "red", "green", "block"]
    assert all(
        s["type"] == "mesh" and s["file"] == f"meshes/{s['material']}.ply" for s in doc["shapes"]
    )
    assert set(result.meshes) == {
        "meshes/white.ply",
        "meshes/red.ply",
        "meshes/green.ply",
        "meshes/light.ply",
        "meshes/block.ply",
    }
    counts = {k: m.triangle_count for k, m in result.meshes.items()}
    assert counts == {
        "meshes/white.ply": 6,
        "meshes/red.ply": 2,
        "meshes/green.ply": 2,
        "meshes/light.ply": 2,
        "meshes/block.ply": 24,
    }
    for mesh in result.meshes.values():
        assert mesh.positions.dtype == np.float32 and mesh.indices.dtype == np.uint32
        assert mesh.normals is None and mesh.uvs is None  # the file has neither
    # one-sided emitter: its faces' front looks down; the walls face into the box
    assert np.allclose(face_normals(result.meshes["meshes/light.ply"]), [0, -1, 0])
    assert np.allclose(face_normals(result.meshes["meshes/red.ply"]), [1, 0, 0])
    assert np.allclose(face_normals(result.meshes["meshes/green.ply"]), [-1, 0, 0])
    light = result.meshes["meshes/light.ply"].positions
    assert np.allclose(light[:, 1], 0.99) and np.allclose(np.ptp(light, axis=0), [0.47, 0, 0.38])
    # blocks are closed and wound outward: normals point away from each block's centre
    block = result.meshes["meshes/block.ply"]
    t = triangles(block).astype(float)
    for half in (slice(0, 12), slice(12, 24)):
        centre = t[half].reshape(-1, 3).mean(axis=0)
        outward = np.einsum("ij,ij->i", face_normals(block)[half], t[half].mean(axis=1) - centre)
        assert (outward > 0).all()
    light_row = rows_about(result, "newmtl light")[0]
    assert light_row.status == "exact" and "area light" in light_row.became
    assert not any("lights (" in r.source for r in result.rows)  # no default light: the file emits


def test_box_overlay_sets_what_the_obj_cannot_say():
    overlay = read_overlay(BOX)
    assert overlay_path(BOX) == BOX.with_name("box" + OVERLAY_SUFFIX)
    result = import_obj(BOX, overlay)
    doc = result.document
    assert doc["camera"] == {
        "origin": [0.0, 0.0, 3.9],
        "target": [0.0, 0.0, 0.0],
        "up": [0.0, 1.0, 0.0],
        "fov": 39.3,
        "fov_axis": "x",
        "width": 112,
        "height": 112,
    }
    assert doc["render"] == {"spp": 256, "seed": 5, "max_depth": 8, "exposure": 0.5}
    assert [l["type"] for l in doc["lights"]] == ["area", "ambient"]
    assert doc["description"].strip().startswith("The Cornell box, imported")
    assert rows_about(result, "camera")[0].status == "exact"


def test_box_agrees_with_trimesh_where_trimesh_is_right():
    """Positive indices, vertices before faces: trimesh reads this file right."""
    trimesh = pytest.importorskip("trimesh")
    scene = trimesh.load(BOX, process=False, force="scene")
    result = import_obj(BOX)

    def canonical(tris):
        """Each triangle's corners rotated to start at its smallest (winding kept), sorted."""
        out = []
        for t in tris:
            corners = [bytes(c) for c in t]
            k = corners.index(min(corners))
            out.append(b"".join(corners[k:] + corners[:k]))
        return sorted(out)

    assert set(scene.geometry) == {k[len("meshes/") : -len(".ply")] for k in result.meshes}
    for name, geometry in scene.geometry.items():
        theirs = np.asarray(geometry.vertices, np.float32)[np.asarray(geometry.faces)]
        assert canonical(theirs) == canonical(triangles(result.meshes[f"meshes/{name}.ply"])), name


# ----------------------------------------------------------------------------
# Geometry
# ----------------------------------------------------------------------------


def test_negative_indices_count_back_from_the_vertices_read_so_far():
    result = import_obj(DATA / "negative.obj")
    meshes = result.meshes
    assert np.array_equal(
        triangles(meshes["meshes/with_normals.ply"]), [[[0, 0, 0], [1, 0, 0], [0, 1, 0]]]
    )
    assert np.array_equal(
        triangles(meshes["meshes/with_uvs.ply"]), [[[2, 0, 0], [3, 0, 0], [2, 1, 0]]]
    )
    assert np.array_equal(
        triangles(meshes["meshes/plain.ply"]),
        [
            [[4, 0, 0], [5, 0, 0], [5, 1, 0]],
            [[4, 0, 0], [5, 1, 0], [4, 1, 0]],
            [[0, 0, 0], [3, 0, 0], [4, 1, 0]],
        ],
    )  # f 1 5 -1
    # vn 0 0 2 normalized; vt (u, v) -> Mitsuba's (u, 1 - v)
    assert np.array_equal(meshes["meshes/with_normals.ply"].normals, [[0, 0, 1]] * 3)
    assert np.allclose(meshes["meshes/with_uvs.ply"].uvs, [[0, 1], [1, 1], [0, 0.25]])
    shapes = {s["material"]: s for s in result.document["shapes"]}
    assert "face_normals" not in shapes["with_normals"]  # the file's normals are used
    assert shapes["plain"]["face_normals"] is True  # no vn, no smoothing group: flat


def test_polygons_become_fans():
    result = import_obj(DATA / "polygons.obj")
    mesh = result.meshes["meshes/default.ply"]
    assert mesh.triangle_count == 1 + 2 + 3 + 4
    v = np.array(
        [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [-0.5, 0.5, 0], [0.5, -0.5, 0]], np.float32
    )
    fan = [[5, 1, 2], [5, 2, 3], [5, 3, 4], [5, 4, 0]]  # f 6 2 3 4 5 1
    assert np.array_equal(triangles(mesh)[-4:], v[fan])
    assert "4 faces" not in result.rows[0].note and "3 polygons" in result.rows[0].note


def test_groups_with_per_face_materials():
    result = import_obj(DATA / "groups.obj")
    red, blue = result.meshes["meshes/red.ply"], result.meshes["meshes/blue.ply"]
    assert np.array_equal(
        triangles(red), [[[0, 0, 0], [1, 0, 0], [1, 1, 0]], [[2, 0, 0], [3, 1, 0], [2, 1, 0]]]
    )
    assert np.array_equal(
        triangles(blue), [[[0, 0, 0], [1, 1, 0], [0, 1, 0]], [[2, 0, 0], [3, 0, 0], [3, 1, 0]]]
    )
    left, right = rows_about(result, "g left")[0], rows_about(result, "g right")[0]
    assert "2 triangles" in left.became and "red, blue" in left.became
    assert "2 triangles" in right.became and "red, blue" in right.became  # in order of first usemtl
    unused = rows_about(result, "newmtl unused")[0]
    assert unused.status == "dropped" and "no face uses it" in unused.note
    assert "unused" not in result.document["materials"]


def test_vertices_are_not_merged_or_reordered():
    """Two vertices at one position stay two; vertices come in the file's v order."""
    obj = read_obj(DATA / "polygons.obj")
    assert len(obj.positions) == 6
    path = DATA / "negative.obj"
    mesh = import_obj(path).meshes["meshes/plain.ply"]
    assert np.array_equal(
        mesh.positions, [[0, 0, 0], [3, 0, 0], [4, 0, 0], [5, 0, 0], [5, 1, 0], [4, 1, 0]]
    )


def test_comments_crlf_tabs_and_continuations(tmp_path):
    text = b"# header\r\nv 0 0 0 # a comment\r\nv\t1 0 0\r\nv 0 \\\r\n 1 0\r\n  f 1 2 3 # done\r\n"
    mesh = import_obj(write(tmp_path, "x.obj", text)).meshes["meshes/default.ply"]
    assert np.array_equal(triangles(mesh), [[[0, 0, 0], [1, 0, 0], [0, 1, 0]]])
    # a continuation joins two lines; messages still give the file's line numbers
    path = write(tmp_path, "y.obj", text + b"f 1 2 4")  # no newline at the end either
    with pytest.raises(SceneError) as exc:
        import_obj(path)
    assert problem(exc).startswith("line 7: 'f 1 2 4'") and "vertex 4" in problem(exc)
    mac = write(tmp_path, "z.obj", b"v 0 0 0\rv 1 0 0\rv 0 1 0\rf 1 2 3\r")  # classic Mac line ends
    assert import_obj(mac).meshes["meshes/default.ply"].triangle_count == 1


def test_dropped_statements_and_smoothing(tmp_path):
    path = write(
        tmp_path,
        "x.obj",
        "v 0 0 0 1 0 0\nv 1 0 0 1 0 0\nv 0 1 0 1 0 0\nv 0 0 1 1 0 0\n"
        "s 1\nf 1 2 3\nf 1 3 4\nl 1 2\np 3\ncurv 0 1 1 2\n",
    )
    result = import_obj(path)
    dropped = {r.source.split()[0]: r for r in result.rows if r.status == "dropped"}
    assert {"l", "p", "curv", "vertex"} <= set(dropped)
    assert "polylines" in dropped["l"].note and "colours" in dropped["vertex"].note
    assert "face_normals" not in result.document["shapes"][0]  # s 1: Mitsuba smooths
    smooth = rows_about(result, "smoothing groups")[0]
    assert smooth.status == "approximated"


def test_material_names_become_safe_keys(tmp_path):
    write(tmp_path, "x.mtl", "newmtl my mat.1\nKd 0.5\n")
    path = write(
        tmp_path, "x.obj", "mtllib x.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl my mat.1\nf 1 2 3\n"
    )
    result = import_obj(path)
    assert result.document["materials"] == {"my_mat_1": {"kd": [0.5, 0.5, 0.5]}}
    assert set(result.meshes) == {"meshes/my_mat_1.ply"}
    assert "renamed from 'my mat.1'" in rows_about(result, "newmtl my mat.1")[0].became


# ----------------------------------------------------------------------------
# MTL rules: textures and illumination models
# ----------------------------------------------------------------------------


def test_map_kd_becomes_a_bitmap_texture_relative_to_the_obj():
    path = DATA / "textured" / "textured.obj"
    result = import_obj(path)
    materials = result.document["materials"]
    # the MTL is in materials/ and names ../textures/checker.png: relative to the OBJ's folder
    assert materials["checker"] == {"kd": {"texture": "bitmap", "filename": "textures/checker.png"}}
    assert (path.parent / materials["checker"]["kd"]["filename"]).is_file()
    assert materials["bumpy"] == {"kd": [0.5, 0.4, 0.3]}
    assert str(path.parent / "textures" / "checker.png") in result.files
    options = rows_about(result, "map_Kd of newmtl checker")[0]
    assert (
        options.status == "dropped" and "-s 2 2 1" in options.note and "-clamp on" in options.note
    )
    assert {
        r.source.split()[0] for r in result.rows if "bumpy" in r.source and r.status == "dropped"
    } == {"map_Ks", "map_Bump"}  # dropped maps are not read, so the missing bump map is no error
    mesh = result.meshes["meshes/checker.ply"]
    assert np.allclose(mesh.uvs, [[0, 1], [1, 1], [1, 0], [0, 0]]) and np.allclose(
        mesh.normals, [0, 0, 1]
    )


@pytest.mark.parametrize(
    "name, expected, status, note",
    [
        ("constant", {"kd": [0.6, 0.5, 0.4]}, "approximated", "illum 0"),
        ("diffuse", {"kd": [0.6, 0.5, 0.4]}, "exact", "Ks [0.3, 0.3, 0.3] ignored"),
        (
            "phong",
            {
                "kd": [0.6, 0.5, 0.4],
                "ks": [0.3, 0.3, 0.3],
                "ka": [0.1, 0.1, 0.1],
                "shininess": 50.0,
            },
            "exact",
            "",
        ),
        (
            "mirror",
            {"kd": [0.2] * 3, "ks": [0.7] * 3, "shininess": 200.0},
            "approximated",
            "mirror reflection",
        ),
        (
            "glass",
            {"kd": [0.1] * 3, "ks": [0.5] * 3, "shininess": 300.0, "transmission": 0.7, "ior": 1.5},
            "approximated",
            "illum 4",
        ),
        (
            "refractive",
            {
                "kd": [0.1] * 3,
                "ks": [0.5] * 3,
                "shininess": 300.0,
                "transmission": 0.25,
                "ior": 1.33,
            },
            "approximated",
            "refraction rays",
        ),
        ("extended", {"kd": [0.5] * 3}, "exact", ""),
    ],
)
def test_illumination_models(name, expected, status, note):
    result = import_obj(DATA / "illum.obj")
    material = result.document["materials"][name]
    assert same(material, expected), material
    row = rows_about(result, f"newmtl {name} ")[0]
    assert row.status == status and note in row.note


def test_dropped_mtl_statements():
    result = import_obj(DATA / "illum.obj")
    dropped = {
        r.source.split()[0] for r in result.rows if "extended" in r.source and r.status == "dropped"
    }
    assert dropped == {"Pr", "Tf", "sharpness"}


def test_a_material_defined_twice(tmp_path):
    write(tmp_path, "x.mtl", "newmtl m\nKd 0.1\n\nnewmtl m\nKd 0.2\n")
    path = write(tmp_path, "x.obj", "mtllib x.mtl\n" + TRIANGLE + "usemtl m\nf 1 2 3\n")
    result = import_obj(path)
    assert result.document["materials"]["m"] == {"kd": [0.2] * 3}
    [again] = [r for r in result.rows if "defined again" in r.note]
    assert again.source == "newmtl m (x.mtl:4)" and "first at line 1" in again.note


def test_clamped_coefficients_and_tr_against_d(tmp_path):
    write(tmp_path, "x.mtl", "newmtl m\nKd 1.2 0.5 -0.1\nd 0.6\nTr 0.1\n")
    path = write(tmp_path, "x.obj", "mtllib x.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl m\nf 1 2 3\n")
    result = import_obj(path)
    assert same(result.document["materials"]["m"], {"kd": [1.0, 0.5, 0.0], "transmission": 0.4})
    statuses = {r.source.split()[0]: r.status for r in result.rows if "newmtl m " in r.source}
    assert statuses["Kd"] == "approximated" and statuses["Tr"] == "dropped"


def test_xyz_colours_take_the_bt709_matrix_of_the_spectra(tmp_path):
    """``Kd xyz`` goes to linear Rec.709 by colour-science's BT.709 matrix, the one
    a spectrum's RGB meaning uses, not a second matrix (Lindbloom's sRGB one was
    used before: 5e-4 apart)."""
    import colour

    xyz = np.array([0.2, 0.21, 0.18])
    write(tmp_path, "x.mtl", "newmtl m\nKd xyz 0.2 0.21 0.18\n")
    path = write(tmp_path, "x.obj", "mtllib x.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl m\nf 1 2 3\n")
    kd = np.array(import_obj(path).document["materials"]["m"]["kd"])
    m709 = colour.RGB_COLOURSPACES["ITU-R BT.709"].matrix_XYZ_to_RGB
    np.testing.assert_allclose(kd, m709 @ xyz, rtol=1e-12, atol=0)
    lindbloom = np.array(
        [
            [3.2404542, -1.5371385, -0.4985314],
            [-0.9692660, 1.8760108, 0.0415560],
            [0.0556434, -0.2040259, 1.0572252],
        ]
    )
    assert np.abs(kd - lindbloom @ xyz).max() > 1e-5


# ----------------------------------------------------------------------------
# Defaults and the overlay
# ----------------------------------------------------------------------------


def test_default_framing_and_light():
    result = import_obj(DATA / "polygons.obj")
    doc = result.document
    lo, hi = np.array([-0.5, -0.5, 0.0]), np.array([1.0, 1.0, 0.0])
    centre, radius = (lo + hi) / 2, np.linalg.norm(hi - lo) / 2
    camera = doc["camera"]
    origin = np.array(camera["origin"])
    assert camera["target"] == pytest.approx(list(centre))
    assert (camera["fov"], camera["fov_axis"], camera["width"], camera["height"]) == (
        40.0,
        "y",
        320,
        240,
    )
    view = origin - centre
    distance = np.linalg.norm(view)
    # the bounding sphere just fits the vertical fov, seen from +z raised FRAMING_ELEVATION degrees
    assert math.degrees(math.asin(radius / distance)) == pytest.approx(FRAMING_FOV / 2, abs=1e-4)
    assert math.degrees(math.atan2(view[1], view[2])) == pytest.approx(FRAMING_ELEVATION, abs=1e-4)
    assert view[0] == pytest.approx(0.0)
    assert doc["render"] == {"spp": 64, "max_depth": 8}
    [light] = doc["lights"]
    assert light["type"] == "point"
    position = np.array(light["position"])
    assert position - origin == pytest.approx(
        [0, distance / 4, 0], abs=1e-5
    )  # near the camera, above it
    irradiance = light["intensity"] / np.sum((position - centre) ** 2)
    assert irradiance == pytest.approx(1.0, rel=1e-5)  # 1 W/m^2 at the bounding-box centre
    row = rows_about(result, "lights (")[0]
    assert row.status == "approximated" and "default light" in row.note
    assert doc["materials"] == {"default": {"kd": [DEFAULT_KD] * 3}}


def test_the_document_is_a_scene_the_loader_accepts():
    """Without the loader's new extensions (mesh keys, textures, mesh lights) the
    document is a valid scene today (mesh files are not looked up without a path)."""
    from compare.scene.load import parse_scene  # here: the loader is being extended alongside

    for name in ("polygons.obj", "groups.obj", "negative.obj"):
        scene = parse_scene(import_obj(DATA / name).document)
        assert scene.shapes and scene.lights


def test_the_extended_loader_accepts_the_documents_with_their_meshes():
    """With the meshes in memory: mesh keys, mesh area lights, transmission and ior."""
    from compare.scene.load import parse_scene

    for path, overlay in (
        (BOX, read_overlay(BOX)),
        (DATA / "illum.obj", None),
        (DATA / "negative.obj", None),
    ):
        result = import_obj(path, overlay)
        scene = parse_scene(result.document, path=path, meshes=result.meshes)
        assert len(scene.shapes) == len(result.document["shapes"])
    assert [
        light.type
        for light in parse_scene(
            import_obj(BOX).document, path=BOX, meshes=import_obj(BOX).meshes
        ).lights
    ] == ["area"]


def test_overlay_replaces_camera_adds_lights_overrides_materials():
    overlay = {
        "description": "Two groups.",
        "camera": {"origin": [0, 0, 5], "target": [1.5, 0.5, 0], "width": 64},
        "render": {"spp": 16},
        "lights": [{"type": "point", "position": [0, 3, 3], "intensity": 2.0}],
        "materials": {"red": {"ks": 0.4, "shininess": 30}},
    }
    doc = import_obj(DATA / "groups.obj", overlay).document
    assert doc["description"] == "Two groups."
    assert doc["camera"]["origin"] == [0, 0, 5] and doc["camera"]["width"] == 64
    assert doc["camera"]["height"] == 240  # keys the overlay does not give stay derived
    assert doc["render"] == {"spp": 16, "max_depth": 8}
    assert doc["lights"] == [
        {"type": "point", "position": [0, 3, 3], "intensity": 2.0}
    ]  # no default light
    assert doc["materials"]["red"] == {"kd": [0.8, 0.1, 0.1], "ks": 0.4, "shininess": 30}
    from compare.scene.load import parse_scene

    assert parse_scene(doc).materials["red"].ks == (0.4, 0.4, 0.4)


def test_overlay_lights_come_after_the_area_lights():
    overlay = {"lights": [{"type": "ambient", "Ia": 0.1}]}
    assert [l["type"] for l in import_obj(BOX, overlay).document["lights"]] == ["area", "ambient"]


@pytest.mark.parametrize(
    "overlay, message",
    [
        ({"camera": {"fov": 30}, "integrator": "path"}, "unknown key 'integrator'"),
        ({"camera": {"fovv": 30}}, "unknown key 'fovv' at camera"),
        ({"render": {"samples": 4}}, "unknown key 'samples' at render"),
        ({"materials": {"green": {"kd": 0.5}}}, "unknown material 'green'"),
        ({"materials": {"red": {"roughness": 0.5}}}, "unknown key 'roughness' at materials.red"),
        ({"lights": {"type": "point"}}, "lights: expected an array of tables"),
        ({"camera": 3}, "camera: found 3, expected a table"),
    ],
)
def test_overlay_errors_name_the_key_and_the_overlay(overlay, message):
    with pytest.raises(SceneError) as exc:
        import_obj(DATA / "groups.obj", overlay)
    assert exc.value.path == str(DATA / "groups.overlay.toml")
    assert message in problem(exc)


def test_apply_overlay_does_not_change_the_document():
    doc = import_obj(DATA / "groups.obj").document
    before = repr(doc)
    apply_overlay(
        doc, {"materials": {"red": {"kd": 0.1}}, "camera": {"fov": 10}}, where="x.overlay.toml"
    )
    assert repr(doc) == before


def test_read_overlay(tmp_path):
    obj = write(tmp_path, "s.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    assert read_overlay(obj) is None
    write(tmp_path, "s.overlay.toml", "[camera\n")
    with pytest.raises(SceneError) as exc:
        read_overlay(obj)
    assert exc.value.path == str(tmp_path / "s.overlay.toml") and "not valid TOML" in problem(exc)


def test_default_camera_of_a_point():
    camera = default_camera([1, 2, 3], [1, 2, 3])
    assert np.linalg.norm(np.subtract(camera["origin"], camera["target"])) == pytest.approx(
        1 / math.sin(math.radians(20)), rel=1e-6
    )  # r = 1 for a point


# ----------------------------------------------------------------------------
# Bad input: each a SceneError naming the file and the element
# ----------------------------------------------------------------------------

TRIANGLE = "v 0 0 0\nv 1 0 0\nv 0 1 0\n"


def test_missing_mtl_is_dropped_and_its_materials_grey(tmp_path):
    path = write(tmp_path, "x.obj", "mtllib gone.mtl\n" + TRIANGLE + "usemtl paint\nf 1 2 3\n")
    result = import_obj(path)
    assert result.document["materials"] == {"paint": {"kd": [DEFAULT_KD] * 3}}
    mtl = rows_about(result, "mtllib gone.mtl")[0]
    assert mtl.status == "dropped" and "does not exist" in mtl.note and "(x.obj:1)" in mtl.source
    assert rows_about(result, "usemtl paint")[0].status == "approximated"
    assert result.files == (str(path),)


def test_missing_texture_names_the_mtl_its_line_and_the_texture(tmp_path):
    mtl = write(tmp_path, "x.mtl", "newmtl m\nKd 0.5\nmap_Kd wood.png\n")
    path = write(tmp_path, "x.obj", "mtllib x.mtl\n" + TRIANGLE + "usemtl m\nf 1 2 3\n")
    with pytest.raises(SceneError) as exc:
        import_obj(path)
    assert exc.value.path == str(mtl)
    assert problem(exc).startswith(
        "line 3: map_Kd wood.png:"
    ) and "'wood.png' not found" in problem(exc)


@pytest.mark.parametrize(
    "text, line, message",
    [
        (TRIANGLE.replace("v 1 0 0", "v nan 0 0") + "f 1 2 3\n", 2, "not finite"),
        (TRIANGLE.replace("v 1 0 0", "v 1 inf 0") + "f 1 2 3\n", 2, "not finite"),
        (TRIANGLE.replace("v 1 0 0", "v 1 0 1e39") + "f 1 2 3\n", 2, "not finite in float32"),
        (
            TRIANGLE + "f 1 2 4\n",
            4,
            "vertex 4 refers to a missing vertex (3 defined before this line)",
        ),
        (TRIANGLE + "f 1 2 -4\n", 4, "vertex -4 refers to a missing vertex"),
        (TRIANGLE + "f 1 2 0\n", 4, "vertex index 0"),
        (
            "v 0 0 0\nv 1 0 0\nf 1 2 3\nv 0 1 0\n",
            3,
            "vertex 3 refers to a missing vertex (2 defined",
        ),
        (
            TRIANGLE + "vt 0 0\nf 1/1 2/2 3/1\n",
            5,
            "texture coordinate 2 refers to a missing texture coordinate",
        ),
        (TRIANGLE + "vn 0 0 1\nf 1//1 2//1 3//-2\n", 5, "normal -2 refers to a missing normal"),
        (TRIANGLE + "f 1 2\n", 4, "at least 3 vertices"),
        (TRIANGLE + "f 1 2 3.5\n", 4, "'3.5' is not an integer"),
        ("v 0 0 0\nv 1 zero 0\nv 0 1 0\nf 1 2 3\n", 2, "'zero' is not a number"),
        ("v 0 0\n", 1, "three coordinates"),
        (TRIANGLE + "vn 0 0 0\nf 1//1 2//1 3//1\n", 4, "the normal is zero"),
        (TRIANGLE + "f 1/1/1/1 2 3\n", 4, "more than v/vt/vn"),
        (TRIANGLE + "f /1 2 3\n", 4, "without its vertex index"),
    ],
)
def test_bad_geometry_names_the_line(tmp_path, text, line, message):
    path = write(tmp_path, "x.obj", text)
    with pytest.raises(SceneError) as exc:
        import_obj(path)
    assert exc.value.path == str(path)
    assert problem(exc).startswith(f"line {line}: ") and message in problem(exc)


@pytest.mark.parametrize("text", ["", "# only a comment\n\n", TRIANGLE, "g nothing\nusemtl x\n"])
def test_an_obj_without_faces(tmp_path, text):
    path = write(tmp_path, "x.obj", text)
    with pytest.raises(SceneError) as exc:
        import_obj(path)
    assert exc.value.path == str(path) and "no faces" in problem(exc)


def test_a_file_that_is_not_text(tmp_path):
    path = write(tmp_path, "x.obj", (DATA / "textured" / "textures" / "checker.png").read_bytes())
    with pytest.raises(SceneError) as exc:
        import_obj(path)
    assert exc.value.path == str(path) and "not a text file" in problem(exc)
    mtl = write(tmp_path, "y.mtl", b"newmtl m\nKd \x00\x01\x02\n")
    obj = write(tmp_path, "y.obj", "mtllib y.mtl\n" + TRIANGLE + "usemtl m\nf 1 2 3\n")
    with pytest.raises(SceneError) as exc:
        import_obj(obj)
    assert exc.value.path == str(mtl) and "not a text file" in problem(exc)


def test_a_missing_obj(tmp_path):
    with pytest.raises(SceneError) as exc:
        import_obj(tmp_path / "nothing.obj")
    assert "no such OBJ file" in problem(exc)


def test_paths_outside_the_objs_folder(tmp_path):
    write(tmp_path, "shared/x.mtl", "newmtl m\nKd 0.5\n")
    write(
        tmp_path, "shared/wood.png", (DATA / "textured" / "textures" / "checker.png").read_bytes()
    )
    obj = write(
        tmp_path, "scene/x.obj", "mtllib ../shared/x.mtl\n" + TRIANGLE + "usemtl m\nf 1 2 3\n"
    )
    with pytest.raises(SceneError) as exc:
        import_obj(obj)
    assert exc.value.path == str(obj)
    assert problem(exc).startswith("line 1: mtllib '../shared/x.mtl': the MTL file is outside")
    assert import_obj(obj, allow_outside=True).document["materials"]["m"] == {"kd": [0.5] * 3}

    mtl = write(tmp_path, "scene/y.mtl", "newmtl m\nmap_Kd ../shared/wood.png\n")
    obj = write(tmp_path, "scene/y.obj", "mtllib y.mtl\n" + TRIANGLE + "usemtl m\nf 1 2 3\n")
    with pytest.raises(SceneError) as exc:
        import_obj(obj)
    assert exc.value.path == str(mtl)
    assert problem(exc).startswith(
        "line 2: map_Kd ../shared/wood.png: the texture"
    ) and "outside" in problem(exc)
    kd = import_obj(obj, allow_outside=True).document["materials"]["m"]["kd"]
    assert kd == {"texture": "bitmap", "filename": "../shared/wood.png"}


def test_absolute_mtllib_is_outside(tmp_path):
    mtl = write(tmp_path, "lib/x.mtl", "newmtl m\nKd 0.5\n")
    obj = write(tmp_path, "scene/x.obj", f"mtllib {mtl}\n" + TRIANGLE + "usemtl m\nf 1 2 3\n")
    with pytest.raises(SceneError) as exc:
        import_obj(obj)
    assert "outside the OBJ's folder" in problem(exc)


@pytest.mark.parametrize(
    "mtl, line, message",
    [
        ("newmtl m\nKd 0.5 0.5\n", 2, "expected 1 (grey) or 3"),
        ("newmtl m\nKs red\n", 2, "'red' is not a number"),
        ("newmtl m\nNs nan\n", 2, "not a finite number"),
        ("newmtl m\nillum 2.5\n", 2, "illumination model"),
        ("newmtl m\nmap_Kd notes.txt\n", 2, "not an image format"),
        ("newmtl\n", 1, "newmtl without a name"),
    ],
)
def test_bad_mtl_names_the_mtl_and_its_line(tmp_path, mtl, line, message):
    write(tmp_path, "notes.txt", "not an image")
    mtl_path = write(tmp_path, "x.mtl", mtl)
    path = write(tmp_path, "x.obj", "mtllib x.mtl\n" + TRIANGLE + "usemtl m\nf 1 2 3\n")
    with pytest.raises(SceneError) as exc:
        import_obj(path)
    assert exc.value.path == str(mtl_path)
    assert problem(exc).startswith(f"line {line}: ") and message in problem(exc)


def test_only_emitters(tmp_path):
    write(tmp_path, "x.mtl", "newmtl lamp\nKe 1 1 1\n")
    path = write(tmp_path, "x.obj", "mtllib x.mtl\n" + TRIANGLE + "usemtl lamp\nf 1 2 3\n")
    with pytest.raises(SceneError) as exc:
        import_obj(path)
    assert "emissive" in problem(exc)


# ----------------------------------------------------------------------------
# Property: random small meshes, random index forms
# ----------------------------------------------------------------------------

coordinate = st.floats(-1e3, 1e3, allow_nan=False, width=32)


@st.composite
def obj_files(draw):
    """A random OBJ: chunks of vertices, each followed by faces (polygons of 3 to 6 vertices)
    over the vertices read so far, every index written positive or negative at random,
    faces spread over two materials. Returns (text, {material: expected triangles})."""
    lines, positions, expected = [], [], {"a": [], "b": []}
    for _ in range(draw(st.integers(1, 3))):
        for _ in range(draw(st.integers(3, 6))):
            p = [draw(coordinate) for _ in range(3)]
            positions.append(p)
            lines.append("v " + draw(st.sampled_from([" ", "\t", "  "])).join(repr(x) for x in p))
        for _ in range(draw(st.integers(1, 3))):
            k = draw(st.integers(3, 6))
            idx = draw(st.lists(st.integers(0, len(positions) - 1), min_size=k, max_size=k))
            forms = draw(st.lists(st.booleans(), min_size=k, max_size=k))
            material = draw(st.sampled_from(["a", "b"]))
            tokens = [
                str(i + 1) if positive else str(i - len(positions))
                for i, positive in zip(idx, forms)
            ]
            lines += [f"usemtl {material}", "f " + " ".join(tokens)]
            expected[material] += [
                [positions[idx[0]], positions[idx[j]], positions[idx[j + 1]]]
                for j in range(1, k - 1)
            ]
    return "\n".join(lines) + "\n", expected


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(case=obj_files())
def test_random_meshes_keep_every_triangle(tmp_path, case):
    text, expected = case
    path = write(tmp_path, "random.obj", text)
    result = import_obj(path)
    for material, tris in expected.items():
        key = f"meshes/{material}.ply"
        if not tris:
            assert key not in result.meshes
            continue
        mesh = result.meshes[key]
        assert mesh.triangle_count == len(tris)
        assert np.array_equal(triangles(mesh), np.array(tris, np.float32))


def test_a_material_named_default_and_faces_without_usemtl(tmp_path):
    write(tmp_path, "x.mtl", "newmtl default\nKd 0.25\n")
    path = write(
        tmp_path, "x.obj", "mtllib x.mtl\n" + TRIANGLE + "f 1 2 3\nusemtl default\nf 1 3 2\n"
    )
    result = import_obj(path)
    assert result.document["materials"] == {
        "default": {"kd": [0.8] * 3},
        "default_2": {"kd": [0.25] * 3},
    }
    assert {k: m.triangle_count for k, m in result.meshes.items()} == {
        "meshes/default.ply": 1,
        "meshes/default_2.ply": 1,
    }
    assert not any(r.status == "dropped" for r in result.rows)


def test_many_materials_and_groups(tmp_path):
    """One usemtl and one g per face (some exporters write that): every face keeps its material."""
    lines = [TRIANGLE]
    for i in range(300):
        lines.append(f"g part{i}\nusemtl m{i % 120}\nf 1 2 3")
    result = import_obj(write(tmp_path, "x.obj", "\n".join(lines) + "\n"))
    assert len(result.meshes) == 120
    assert sum(m.triangle_count for m in result.meshes.values()) == 300
    assert result.meshes["meshes/m7.ply"].triangle_count == 3  # faces 7, 127, 247
    assert rows_about(result, "distinct g names")[0].became == "merged into the per-material meshes"
