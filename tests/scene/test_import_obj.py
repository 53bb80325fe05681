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
    SIDES,
    apply_overlay,
    default_camera,
    import_obj,
    open_side,
    overlay_path,
    read_obj,
    read_overlay,
    side_coverage,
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
            "illum 3: dropped the ray-traced mirror reflection Ks Ir (Ks 0.7 of the radiance",
        ),
        # illum 4 is the specification's "fake windshield": a dissolve, no bending (ior 1)
        (
            "glass",
            {"kd": [0.1] * 3, "ks": [0.5] * 3, "shininess": 300.0, "transmission": 0.7, "ior": 1.0},
            "approximated",
            "a dissolve (kt = 1 - d): ior 1, it does not bend light; Ni unused",
        ),
        # illum 7 without Tf: no light refracts (Tf 0 assumed), Tr stays a dissolve
        (
            "refractive",
            {
                "kd": [0.1] * 3,
                "ks": [0.5] * 3,
                "shininess": 300.0,
                "transmission": 0.25,
                "ior": 1.0,
            },
            "approximated",
            "assumed: no Tf though illum 7 refracts: Tf 0",
        ),
        # illum 2 without Ks: ks 0 assumed; its Tf is unused (illum 2 has no transmitted term)
        ("extended", {"kd": [0.5] * 3}, "approximated", "assumed: no Ks though illum 2"),
        # the specification's "real windshield": everything but Tf black, illum 6: exact
        (
            "windshield",
            {
                "kd": [0.0] * 3,
                "ka": [0.0] * 3,
                "ks": [0.0] * 3,
                "shininess": 200.0,
                "transmission": 1.0,
                "ior": 1.2,
            },
            "exact",
            "illum 6's mirror term Ks Ir is 0 (Ks 0)",
        ),
        (
            "opaque_tf",
            {"kd": [0.4] * 3, "ks": [0.1] * 3, "shininess": 20.0},
            "exact",
            "Tf unused: illum 2 has no transmitted term",
        ),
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
    assert dropped == {"Pr", "sharpness"}  # Tf is not dropped: illum 2 does not use it
    assert "Tf unused" in rows_about(result, "newmtl extended ")[0].note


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
    assert same(
        result.document["materials"]["m"], {"kd": [1.0, 0.5, 0.0], "transmission": 0.4, "ior": 1.0}
    )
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
# MTL defaults: what a missing statement becomes, and "exact" only where nothing was assumed
# ----------------------------------------------------------------------------


def one_material(tmp_path, mtl: str, overlay=None, name="m"):
    """Import one triangle of material ``name`` from the MTL text ``mtl``: (its material
    dict, its row, the result)."""
    write(tmp_path, "x.mtl", mtl)
    path = write(tmp_path, "x.obj", "mtllib x.mtl\n" + TRIANGLE + f"usemtl {name}\nf 1 2 3\n")
    result = import_obj(path, overlay)
    return result.document["materials"][name], rows_about(result, f"newmtl {name} ")[0], result


def test_a_material_without_kd_is_black_and_assumed(tmp_path):
    """tinyobjloader's Kd 0, not a made-up grey: McGuire's mirror sphere (Ks 1, Ns 1000,
    illum 5, no Kd) is a black ball with a highlight, and its row says kd was assumed."""
    material, row, _ = one_material(tmp_path, "newmtl m\nKs 1\nNs 1000\nillum 5\n")
    assert same(material, {"kd": [0.0] * 3, "ks": [1.0] * 3, "shininess": 1000.0})
    assert row.status == "approximated" and "assumed: no Kd: kd 0" in row.note
    assert "illum 5: dropped the Fresnel mirror reflection" in row.note and "Ks 1 " in row.note
    # Kd given: nothing assumed about it
    material, row, _ = one_material(tmp_path, "newmtl m\nKd 0.3\n")
    assert material == {"kd": [0.3] * 3} and row.status == "exact" and "assumed" not in row.note


def test_a_spectral_kd_falls_back_to_the_default_and_says_so(tmp_path):
    material, row, result = one_material(tmp_path, "newmtl m\nKd spectral tin.rfl\n")
    assert material == {"kd": [0.0] * 3}
    assert row.status == "approximated" and "no Kd (its spectral curve dropped): kd 0" in row.note
    assert rows_about(result, "Kd of newmtl m")[0].status == "dropped"


@pytest.mark.parametrize(
    "mtl, expected, status, note",
    [
        # no Ks, no illum: nothing specular was asked for
        ("newmtl m\nKd 0.3\n", {"kd": [0.3] * 3}, "exact", ""),
        # illum 2 asks for a highlight but gives no Ks
        ("newmtl m\nKd 0.3\nillum 2\n", {"kd": [0.3] * 3}, "approximated", "no Ks though illum 2"),
        # illum 1 has no highlight: no Ks is no assumption
        ("newmtl m\nKd 0.3\nillum 1\n", {"kd": [0.3] * 3}, "exact", ""),
        # a highlight without Ns: the project's (and tinyobjloader's) shininess 1
        (
            "newmtl m\nKd 0.3\nKs 0.2\n",
            {"kd": [0.3] * 3, "ks": [0.2] * 3},
            "approximated",
            "no Ns: shininess 1",
        ),
        # no highlight (Ks 0): Ns does not matter
        ("newmtl m\nKd 0.3\nKs 0\n", {"kd": [0.3] * 3, "ks": [0.0] * 3}, "exact", ""),
    ],
)
def test_missing_ks_and_ns_are_assumed_only_where_the_model_uses_them(
    tmp_path, mtl, expected, status, note
):
    material, row, _ = one_material(tmp_path, mtl)
    assert same(material, expected), material
    assert row.status == status and note in row.note, row
    assert (status == "approximated") == ("assumed: " in row.note)


def test_ka_absent_is_kd_and_assumed_only_under_an_ambient_light(tmp_path):
    """No Ka: no ka key (the loader's ka = kd); exact without an ambient light, assumed with
    one; an overlay that gives ka leaves nothing assumed."""
    from compare.scene.load import parse_scene  # noqa: PLC0415 - the loader, as in the tests above

    material, row, result = one_material(tmp_path, "newmtl m\nKd 0.3 0.2 0.1\n")
    assert "ka" not in material and row.status == "exact" and "no Ka: ka = kd" in row.note
    scene = parse_scene(result.document, meshes=result.meshes)
    assert scene.materials["m"].ka == (0.3, 0.2, 0.1)  # the project's default: ka = kd
    for kind, light in (
        ("ambient", {"type": "ambient", "Ia": 0.1}),
        ("constant", {"type": "constant", "radiance": 0.1}),
    ):
        _, row, _ = one_material(tmp_path, "newmtl m\nKd 0.3 0.2 0.1\n", {"lights": [light]})
        assert row.status == "approximated", kind
        assert "assumed: no Ka: ka = kd" in row.note and f"{kind} light" in row.note
    # other assumptions join the same list
    _, row, _ = one_material(tmp_path, "newmtl m\nKs 0.5\nNs 9\n", {"lights": [light]})
    assert "assumed: no Ka: ka = kd, " in row.note and "reaches it; no Kd: kd 0" in row.note
    _, row, _ = one_material(
        tmp_path,
        "newmtl m\nKd 0.3\n",
        {"lights": [light], "materials": {"m": {"ka": 0.2}}},
    )
    assert row.status == "exact"
    # a material that gives Ka: exact under an ambient light too
    _, row, _ = one_material(tmp_path, "newmtl m\nKd 0.3\nKa 0.1\n", {"lights": [light]})
    assert row.status == "exact" and "Ka" not in row.note


def test_faces_without_a_material_keep_the_grey_default(tmp_path):
    result = import_obj(write(tmp_path, "x.obj", TRIANGLE + "f 1 2 3\n"))
    assert result.document["materials"] == {"default": {"kd": [DEFAULT_KD] * 3}}
    row = rows_about(result, "faces before any usemtl")[0]
    assert row.status == "approximated" and f"kd {DEFAULT_KD}" in row.became


# ----------------------------------------------------------------------------
# Transmission: d, Tr, Tf, illum 6 and 7
# ----------------------------------------------------------------------------


def test_grey_tf_with_illum_7_is_transmission_with_ni_and_exact(tmp_path):
    """Black surface, grey Tf, Ks 0: kt = (1 - Ks) Tf = 0.9 with ior Ni, nothing assumed
    or dropped (the Fresnel factor is the physical rungs' dielectric)."""
    material, row, _ = one_material(
        tmp_path, "newmtl m\nKa 0\nKd 0\nKs 0\nTf 0.9\nNs 100\nNi 1.45\nillum 7\n"
    )
    assert same(
        material,
        {
            "kd": [0.0] * 3,
            "ka": [0.0] * 3,
            "ks": [0.0] * 3,
            "shininess": 100.0,
            "transmission": 0.9,
            "ior": 1.45,
        },
    ), material
    assert row.status == "exact", row


def test_the_surface_is_weighted_as_the_specification_weights_it(tmp_path):
    """illum 6, Kd 0.2, Ks 0.25, Tf 0.8: T = (1 - 0.25) 0.8 = 0.6 = kt, and kd, ks divided
    by 1 - T = 0.4 (0.5, 0.625), so that (1 - kt) kd = 0.2 = Kd, the specification's
    weight of the diffuse term; the mirror term Ks Ir is dropped."""
    material, row, _ = one_material(
        tmp_path, "newmtl m\nKd 0.2\nKs 0.25\nTf 0.8\nNs 50\nNi 1.3\nillum 6\n"
    )
    assert same(
        material,
        {"kd": [0.5] * 3, "ks": [0.625] * 3, "shininess": 50.0, "transmission": 0.6, "ior": 1.3},
    ), material
    assert (1 - material["transmission"]) * np.array(material["kd"]) == pytest.approx([0.2] * 3)
    assert row.status == "approximated" and "dropped the ray-traced mirror reflection" in row.note
    assert "kd, ks divided by 1 - T = 0.4" in row.note


def test_a_coloured_tf_takes_its_luminance(tmp_path):
    """(1 - Ks) Tf = 0.8 (0.5, 1, 0.5) = (0.4, 0.8, 0.4): kt its Rec.709 luminance
    0.212671 0.4 + 0.715160 0.8 + 0.072169 0.4 = 0.686064, approximated with the colour."""
    material, row, _ = one_material(
        tmp_path, "newmtl m\nKd 0\nKs 0.2\nTf 0.5 1 0.5\nNs 100\nNi 1.5\nillum 7\n"
    )
    assert material["transmission"] == pytest.approx(0.686064, abs=1e-6)
    assert material["ior"] == 1.5 and material["ks"] == pytest.approx([0.2 / 0.313936] * 3)
    assert row.status == "approximated" and "takes its luminance 0.6861" in row.note


def test_tf_and_the_dissolve_together(tmp_path):
    """d 0.5 and T = Tf 0.5 (Ks 0): kt = 1 - d (1 - T) = 0.75; the dissolved half refracts
    with Ni too (one fraction, one ior): approximated."""
    material, row, _ = one_material(tmp_path, "newmtl m\nKd 0\nTf 0.5\nd 0.5\nNi 1.5\nillum 6\n")
    assert material["transmission"] == pytest.approx(0.75) and material["ior"] == 1.5
    assert row.status == "approximated" and "the dissolved part 1 - d = 0.5 refracts" in row.note


def test_tr_is_one_minus_d_and_d_wins(tmp_path):
    """tinyobjloader's rule (its tr-and-d-issue-43 model): Tr = 1 - d where d is absent."""
    material, _, _ = one_material(tmp_path, "newmtl m\nKd 0.5\nTr 0.3\n")
    assert material["transmission"] == pytest.approx(0.3) and material["ior"] == 1.0
    material, _, result = one_material(tmp_path, "newmtl m\nKd 0.5\nTr 0.3\nd 0.9\n")
    assert material["transmission"] == pytest.approx(0.1)
    assert rows_about(result, "Tr of newmtl m")[0].status == "dropped"


@pytest.mark.parametrize(
    "mtl, status, note",
    [
        # no illum: illum 2, which does not use Tf; illum 6 or 7 would: assumed
        ("newmtl m\nKd 0.5\nTf 1 1 1\n", "approximated", "assumed: no illum: illum 2"),
        # Kt is tinyobjloader's other name for Tf
        ("newmtl m\nKd 0.5\nKt 0.1 0.2 0.3\n", "approximated", "so Kt [0.1, 0.2, 0.3] is unused"),
        ("newmtl m\nKd 0.5\nTf 1 1 1\nillum 1\n", "exact", "Tf unused: illum 1"),
    ],
)
def test_tf_without_a_refracting_model_is_unused(tmp_path, mtl, status, note):
    material, row, _ = one_material(tmp_path, mtl)
    assert material == {"kd": [0.5] * 3}
    assert row.status == status and note in row.note, row


def test_kt_is_tf_with_illum_7(tmp_path):
    material, _, _ = one_material(tmp_path, "newmtl m\nKd 0\nKt 0.4\nNi 1.2\nillum 7\n")
    assert material["transmission"] == pytest.approx(0.4) and material["ior"] == 1.2


def test_illum_7_without_ni_refracts_with_tinyobjloaders_ior(tmp_path):
    material, row, _ = one_material(tmp_path, "newmtl m\nKd 0\nTf 1\nillum 7\n")
    assert material["transmission"] == 1.0 and material["ior"] == 1.0
    assert row.status == "approximated" and "no Ni though illum 7 refracts: ior 1" in row.note


@pytest.mark.parametrize("illum", [3, 5, 8])
def test_a_mirror_with_ks_0_drops_nothing(tmp_path, illum):
    material, row, _ = one_material(tmp_path, f"newmtl m\nKd 0.5\nKs 0\nNs 10\nillum {illum}\n")
    assert row.status == "exact" and f"illum {illum}'s mirror term Ks Ir is 0" in row.note


# ----------------------------------------------------------------------------
# Texture statements: map_Kd's options, and the maps no renderer reads
# ----------------------------------------------------------------------------

CHECKER = DATA / "textured" / "textures" / "checker.png"


def test_map_kd_options_are_parsed_colorspace_included(tmp_path):
    """``-colorspace`` (tinyobjloader's option) is read as an option, not as part of the
    file name (the corpus's colorspace-issue-184.mtl); sRGB on an 8-bit image is how
    Mitsuba reads it, linear is not."""
    write(tmp_path, "checker.png", CHECKER.read_bytes())
    material, _, result = one_material(
        tmp_path, "newmtl m\nKd 1 1 1\nmap_Kd -colorspace sRGB -o 0.1 checker.png\n"
    )
    assert material["kd"] == {"texture": "bitmap", "filename": "checker.png"}
    rows = rows_about(result, "map_Kd of newmtl m")
    assert [(r.status, r.note.split(":")[0]) for r in rows] == [
        ("exact", "texture option -colorspace sRGB"),
        ("dropped", "texture options -o 0.1 are not applied"),
    ]
    _, _, result = one_material(tmp_path, "newmtl m\nKd 1\nmap_Kd -colorspace linear checker.png\n")
    [row] = rows_about(result, "map_Kd of newmtl m")
    assert row.status == "approximated" and "reads an 8-bit image as sRGB" in row.note


def test_an_unknown_map_option_is_an_error_naming_it(tmp_path):
    write(tmp_path, "checker.png", CHECKER.read_bytes())
    with pytest.raises(SceneError) as exc:
        one_material(tmp_path, "newmtl m\nmap_Kd -sharp 2 checker.png\n")
    assert problem(exc).startswith("line 2: map_Kd -sharp 2 checker.png: unknown texture option")
    assert "'-sharp'" in problem(exc)


@pytest.mark.parametrize(
    "kd, status, where",
    [
        ("Kd 1 1 1\n", "exact", None),
        ("Kd 0.8 0.8 0.8\n", "approximated", "Kd of newmtl m"),  # MTL multiplies them
        ("", "approximated", "newmtl m "),  # no Kd: the texture alone, assumed
    ],
)
def test_map_kd_times_kd(tmp_path, kd, status, where):
    write(tmp_path, "checker.png", CHECKER.read_bytes())
    material, row, result = one_material(tmp_path, f"newmtl m\n{kd}map_Kd checker.png\n")
    assert material["kd"] == {"texture": "bitmap", "filename": "checker.png"}
    if where is None:
        assert row.status == "exact" and "map_Kd times Kd 1 1 1" in row.note
    else:
        found = rows_about(result, where)[0]
        assert found.status == status
        assert ("multiplies map_Kd by Kd" in found.note) or ("the texture alone" in found.note)


def test_maps_no_renderer_reads_each_have_a_row_naming_the_file(tmp_path):
    _, _, result = one_material(
        tmp_path,
        "newmtl m\nKd 0.5\nKs 0.4\nNs 30\nmap_Ks -s 2 2 spec.png\nmap_Ns gloss.png\n"
        "bump -bm 0.5 height.png\nmap_Bump height2.png\nnorm normals.png\ndisp d.png\n",
    )  # none of these files exists: a dropped map is not read
    rows = {r.source.split()[0]: r for r in result.rows if "of newmtl m" in r.source}
    assert {"map_Ks", "map_Ns", "bump", "map_Bump", "norm", "disp"} <= set(rows)
    assert all(rows[k].status == "dropped" for k in ("map_Ks", "map_Ns", "bump", "map_Bump"))
    assert "'spec.png' (-s 2 2) is not used, ks stays [0.4, 0.4, 0.4]" in rows["map_Ks"].note
    assert "'gloss.png' is not used, shininess stays 30.0" in rows["map_Ns"].note
    for k, file in (("bump", "'height.png' (-bm 0.5)"), ("map_Bump", "'height2.png'")):
        assert f"the bump map {file} is not used" in rows[k].note
        assert "unperturbed" in rows[k].note and "bumpmap" in rows[k].note


def test_the_corpus_colorspace_file_reads_its_texture_name(tmp_path):
    """tinyobjloader's colorspace-issue-184: the texture name is diffuse.jpg (which the
    repository does not hold), not '-colorspace sRGB -o 0.1 diffuse.jpg'."""
    corpus = Path(__file__).resolve().parents[2] / "examples" / "foreign" / "tinyobjloader"
    with pytest.raises(SceneError) as exc:
        import_obj(corpus / "models" / "colorspace-issue-184.obj")
    assert "texture file 'diffuse.jpg' not found" in problem(exc)


# ----------------------------------------------------------------------------
# The default framing: into a box from its open side, a closed one from outside
# ----------------------------------------------------------------------------


def box_obj(open_side: str | None, block: bool = True) -> str:
    """The walls of the cube [-1, 1]^3 without the one on ``open_side`` (None: closed),
    and a block [-0.3, 0.3] x [-1, -0.4] x [-0.3, 0.3] on the floor, as OBJ text."""
    lines, n = [], 0
    quads = [(side, "xyz".index(side[1]), 1.0 if side[0] == "+" else -1.0) for side in SIDES]
    for side, axis, sign in quads:
        if side == open_side:
            continue
        u, v = [a for a in range(3) if a != axis]
        for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
            p = [0.0, 0.0, 0.0]
            p[axis], p[u], p[v] = sign, a, b
            lines.append("v {} {} {}".format(*p))
        lines.append(f"f {n + 1} {n + 2} {n + 3} {n + 4}")
        n += 4
    if block:
        lo, hi = (-0.3, -1.0, -0.3), (0.3, -0.4, 0.3)
        for axis in range(3):
            u, v = [a for a in range(3) if a != axis]
            for bound in (lo, hi):
                for a, b in ((0, 0), (1, 0), (1, 1), (0, 1)):
                    p = [0.0, 0.0, 0.0]
                    p[axis] = bound[axis]
                    p[u], p[v] = (lo, hi)[a][u], (lo, hi)[b][v]
                    lines.append("v {} {} {}".format(*p))
                lines.append(f"f {n + 1} {n + 2} {n + 3} {n + 4}")
                n += 4
    return "\n".join(lines) + "\n"


def test_side_coverage_of_a_box_open_at_plus_z():
    """The block's front face (z = 0.3, beyond the mid-plane z = 0) covers the samples
    x in [-0.3, 0.3], y in [-1, -0.4] of the open +z side: sample centres (i + 0.5) / 8 - 1,
    i = 6..9 in x and j = 0..4 in y, 20 of 256; every wall covers its side whole."""
    obj = read_obj_text(box_obj("+z"))
    coverage = side_coverage(obj.positions, obj.corner_v[obj.triangles], [-1] * 3, [1] * 3)
    assert coverage["+z"] == 20 / 256
    assert all(coverage[s] == 1.0 for s in SIDES if s != "+z")
    assert open_side(coverage) == "+z"


def test_side_coverage_by_hand():
    """A square at z = 1 over x, y in [0, 1], a triangle at z = -1 with legs 0.5: the +z side
    is covered whole; the -z side where (i + 0.5) + (j + 0.5) <= 8, i + j <= 7: 36 of 256
    samples; x and y see both edge-on: nothing."""
    positions = np.array(
        [[0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1], [0, 0, -1], [0.5, 0, -1], [0, 0.5, -1]], float
    )
    triangles = np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6]])
    coverage = side_coverage(positions, triangles, [0, 0, -1], [1, 1, 1])
    assert coverage == {"+z": 1.0, "-z": 36 / 256, "+x": 0.0, "-x": 0.0, "+y": 0.0, "-y": 0.0}
    assert open_side(coverage) == "-z"
    assert open_side({s: 1.0 for s in SIDES}) is None


def read_obj_text(text: str):
    """:func:`read_obj` of ``text`` (through a temporary file)."""
    import tempfile  # noqa: PLC0415 - only these tests need it

    with tempfile.TemporaryDirectory() as folder:
        return read_obj(write(Path(folder), "x.obj", text))


@pytest.mark.parametrize(
    "open_at, seen_from, outward",
    [
        ("+z", "+z", (0, 0, 1)),
        ("-z", "-z", (0, 0, -1)),  # the original Cornell box's measurements: open at -z
        ("+x", "+x", (1, 0, 0)),
        ("-x", "-x", (-1, 0, 0)),
        ("+y", "+y", (0, 1, 0)),
    ],
)
def test_the_default_camera_looks_into_a_box_from_its_open_side(
    tmp_path, open_at, seen_from, outward
):
    result = import_obj(write(tmp_path, "box.obj", box_obj(open_at)))
    camera = result.document["camera"]
    view = np.subtract(camera["origin"], camera["target"])
    assert camera["target"] == pytest.approx([0, 0, 0])
    distance = np.linalg.norm(view)
    assert distance == pytest.approx(math.sqrt(3) / math.sin(math.radians(20)), rel=1e-6)
    along = np.dot(view / distance, outward)
    if seen_from in ("+y", "-y"):
        assert along == pytest.approx(1.0) and camera["up"] == [0.0, 0.0, -1.0]
    else:  # the outward axis raised FRAMING_ELEVATION towards +y
        assert math.degrees(math.acos(along)) == pytest.approx(FRAMING_ELEVATION, abs=1e-4)
        assert view[1] > 0 and camera["up"] == [0.0, 1.0, 0.0]
    row = rows_about(result, "camera (")[0]
    assert f"looking into the bounding box from {seen_from}," in row.note


def test_a_closed_box_is_framed_from_outside(tmp_path):
    result = import_obj(write(tmp_path, "cube.obj", box_obj(None)))
    camera = result.document["camera"]
    view = np.subtract(camera["origin"], camera["target"])
    assert np.linalg.norm(view) > math.sqrt(3)  # outside the bounding sphere, so outside the box
    assert math.degrees(math.atan2(view[1], view[2])) == pytest.approx(FRAMING_ELEVATION)
    assert view[0] == pytest.approx(0.0)
    row = rows_about(result, "camera (")[0]
    assert "no side of the bounding box is open: framed from outside, from +z" in row.note


def test_the_tinyobjloader_cornell_box_is_seen_from_minus_z():
    """The original Cornell box data (tinyobjloader's cornell_box.obj) is open at -z: the
    camera is in front of it, looking +z, not behind its back wall."""
    corpus = Path(__file__).resolve().parents[2] / "examples" / "foreign" / "tinyobjloader"
    result = import_obj(corpus / "models" / "cornell_box.obj")
    camera = result.document["camera"]
    assert camera["origin"][2] < 0.0 < camera["target"][2]
    # McGuire's box is open at +z: seen from +z as before
    mcguire = corpus.parent / "mcguire_cornellbox" / "CornellBox-Original.obj"
    camera = import_obj(mcguire).document["camera"]
    assert camera["origin"][2] > camera["target"][2]


def test_default_camera_from_below():
    camera = default_camera([-1, -1, -1], [1, 1, 1], "-y")
    assert camera["up"] == [0.0, 0.0, 1.0]
    assert camera["origin"][1] < -1 and camera["origin"][0] == camera["origin"][2] == 0.0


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
