"""The scene export (issue 22, item 1): glTF 2.0 read back by an independent
reader (trimesh), and checked against the project's own definitions.

Every suite and validation scene is exported at a tiny tessellation and read
back with trimesh, not with the writer: the same triangle count; vertices on
the true surface (the shape's own object space, compare/render/compile.py's
``_object_matrix``) or equal to the mesh file as the project's loader reads
it; normals and uvs equal to what Mitsuba's own shape reports at those points
(a ray cast at each vertex); the camera reproducing the harness's ray through
pixel centres (Mitsuba's sensor, as ``render_phong(..., pixel_centers=True)``
casts it) to 1e-6; every light as the Phong renderer's records
(compare/render/phong_options.py) have it. The sphere's stated tessellation
error is checked against a closed form per ring and falls as 1 / N^2; the
JSON format holds the very numbers of the glTF.
"""

from __future__ import annotations

import dataclasses
import json
import math
import tomllib

import numpy as np
import pytest
import trimesh

from compare.analysis.validation import default_validation_scenes
from compare.cli import suite_paths
from compare.scene import load_scene, parse_scene
from compare.scene.export_gltf import (
    DEFAULT_TESSELLATION,
    build_export,
    sphere_error,
    tessellate,
    write_export,
)

from tests.conftest import ROOT, SCENES

N = 8  # tiny: every check below holds at any N
SCENE_PATHS = sorted(
    {p.resolve() for p in suite_paths(SCENES)}
    | {(ROOT / p).resolve() for p in default_validation_scenes(SCENES)}
)


def _id(path):
    return path.relative_to(SCENES).as_posix()


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """{scene path: (scene, folder)}: each scene exported as glTF and JSON at N."""
    out = {}
    for path in SCENE_PATHS:
        scene = load_scene(path)
        folder = tmp_path_factory.mktemp(path.stem)
        write_export(scene, folder, fmt="gltf", tessellation=N)
        write_export(scene, folder, fmt="json", tessellation=N)
        out[path] = (scene, folder)
    return out


def _read(folder, scene):
    """(the glTF JSON, trimesh's scene of it)."""
    path = folder / f"{scene.name}.gltf"
    return json.loads(path.read_text()), trimesh.load(path, process=False, force="scene")


def _node(tm, name):
    """(positions, faces, normals, uvs or None) of node ``name`` as trimesh reads it;
    its world transform must be the identity (vertices in world space)."""
    transform, geometry = tm.graph[name]
    assert np.array_equal(transform, np.eye(4)), name
    mesh = tm.geometry[geometry]
    uv = getattr(mesh.visual, "uv", None)
    if uv is not None:  # trimesh keeps uvs with v up: it reads glTF's v as 1 - v
        uv = np.asarray(uv, dtype=np.float64) * [1.0, -1.0] + [0.0, 1.0]
    return (
        np.asarray(mesh.vertices, dtype=np.float64),
        np.asarray(mesh.faces, dtype=np.int64),
        np.asarray(mesh.vertex_normals, dtype=np.float64),
        uv,
    )


def _exported_shapes(scene):
    """[(node name, shape)]: the scene's shapes, then its area lights' shapes."""
    out = [(f"shape_{i:03d}", s) for i, s in enumerate(scene.shapes)]
    out += [(f"light_{i:03d}", l.shape) for i, l in enumerate(scene.lights) if l.type == "area"]
    return out


def _triangle_count(shape, n):
    """Triangles of ``shape`` at N, counted from the shape's own definition."""
    if shape.type == "mesh":
        if "arrays" in shape.params:
            return len(np.asarray(shape.params["arrays"].indices).reshape(-1, 3))
        from compare.scene.assets import mesh_buffers

        return len(mesh_buffers(shape.params["file"])[1])
    return {"sphere": 2 * n * (n // 2 - 1), "disk": n, "cylinder": 2 * n}.get(
        shape.type, {"rectangle": 2, "cube": 12}.get(shape.type)
    )


def _scale(scene):
    """A length for tolerances: the camera's distance to its target."""
    c = scene.camera
    return float(np.linalg.norm(np.subtract(c.target, c.origin)))


# ----------------------------------------------------------------------------
# Geometry
# ----------------------------------------------------------------------------


def _local(shape, positions):
    """The vertices in the Mitsuba shape's object space, by the project's own
    matrix (compile.py ``_object_matrix``, not the exporter's)."""
    from compare.render.compile import _object_matrix

    m = _object_matrix(shape)
    return (positions - m[:3, 3]) @ np.linalg.inv(m[:3, :3]).T


@pytest.mark.parametrize("path", SCENE_PATHS, ids=_id)
def test01_triangles_and_vertices_are_the_scenes_surfaces(path, exported):
    scene, folder = exported[path]
    _, tm = _read(folder, scene)
    for name, shape in _exported_shapes(scene):
        positions, faces, normals, _ = _node(tm, name)
        assert len(faces) == _triangle_count(shape, N), name
        assert np.allclose(np.linalg.norm(normals, axis=1), 1.0, rtol=0, atol=1e-6), name
        tol = 2e-6 * max(1.0, float(np.abs(positions).max()))  # float32 rounding of a vertex
        if shape.type == "mesh":
            # the triangles are the file's, as the project's loader reads it, moved to world
            from compare.scene.assets import mesh_buffers

            if "arrays" in shape.params:
                local = np.asarray(shape.params["arrays"].positions, dtype=np.float64)
                own = np.asarray(shape.params["arrays"].indices, dtype=np.int64).reshape(-1, 3)
            else:
                local, own = mesh_buffers(shape.params["file"])
            m = shape.to_world()
            world = local @ m[:3, :3].T + m[:3, 3]
            ours, theirs = positions[faces], world[own]
            same = np.isclose(ours, theirs, rtol=0, atol=tol).all((1, 2))
            turned = np.isclose(ours, theirs[:, ::-1], rtol=0, atol=tol).all((1, 2))
            assert (same | turned).all(), name  # turned: to face its vertex normals' side
        else:
            _check_surface(shape, positions, tol, name)
        # every triangle faces the way its vertex normals do (glTF's front face)
        tri = positions[faces]
        cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        assert (np.sum(cross * normals[faces].sum(1), 1) > 0).all(), name


def _check_surface(shape, positions, tol, name):
    """Each vertex of an analytic shape on its true surface, in its object space."""
    q = _local(shape, positions)
    if shape.type == "sphere":
        assert np.allclose(np.linalg.norm(q, axis=1), 1.0, rtol=0, atol=tol), name
    elif shape.type in ("rectangle", "disk"):
        assert np.allclose(q[:, 2], 0.0, rtol=0, atol=tol), name
        reach = np.abs(q[:, :2]).max(1) if shape.type == "rectangle" else np.hypot(*q[:, :2].T)
        assert reach.max() == pytest.approx(1.0, abs=tol) and (reach <= 1 + tol).all(), name
    elif shape.type == "cube":
        assert np.allclose(np.abs(q).max(1), 1.0, rtol=0, atol=tol), name


def _mitsuba_hits(shape, points, normals):
    """Mitsuba's own intersection of ``shape`` alone (the project's shape
    dict, compile.py) with rays toward each point along -normal from 1e-4
    outside it: (valid, t, shading normal, uv, the triangle hit)."""
    from compare import backend
    from compare.render.compile import _instantiate, _shape_dict

    mi = backend.mitsuba()
    import drjit as dr

    entry = _instantiate(mi, _shape_dict(mi, shape, key="probe"))
    mi_scene = mi.load_dict({"type": "scene", "probe": entry})
    start = points + 1e-4 * normals
    ray = mi.Ray3f(
        mi.Point3f(*[mi.Float(start[:, k].astype(np.float32)) for k in range(3)]),
        mi.Vector3f(*[mi.Float((-normals[:, k]).astype(np.float32)) for k in range(3)]),
    )
    si = mi_scene.ray_intersect(ray)
    dr.eval(si)
    n = np.stack([np.asarray(si.sh_frame.n[k]) for k in range(3)], 1)
    uv = np.stack([np.asarray(si.uv[k]) for k in range(2)], 1)
    valid, t, prim = np.asarray(si.is_valid()), np.asarray(si.t), np.asarray(si.prim_index)
    return valid, t, n.astype(np.float64), uv.astype(np.float64), prim


def _probe_points(shape, positions, faces, normals, uvs):
    """(points, normals, uvs, check_uv) where Mitsuba is asked: for a mesh
    (and the flat rectangle, disk and cube, whose triangles lie on the
    surface) the triangles' centroids with their interpolated normals and
    uvs; for a sphere or cylinder the vertices themselves, a cylinder's rims
    moved 1e-6 inside. uvs are compared where the interpolation is exact
    (not on a disk, whose uv is polar; not at a sphere's poles)."""
    if shape.type in ("mesh", "rectangle", "disk", "cube"):
        p = positions[faces].mean(1)
        n = normals[faces].sum(1)
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        uv = None if uvs is None else uvs[faces].mean(1)
        triangles = np.arange(len(p)) if shape.type in ("mesh", "cube") else None  # Mitsuba's too
        return p, n, uv, np.full(len(p), shape.type != "disk"), triangles
    p = positions.copy()
    check = np.ones(len(p), dtype=bool)
    if shape.type == "sphere":
        check = np.abs(_local(shape, p)[:, 2]) < 1 - 1e-6  # not a pole (u is free there)
    return p, normals, uvs, check, None


@pytest.mark.parametrize("path", SCENE_PATHS, ids=_id)
def test02_normals_and_uvs_are_what_mitsuba_sees_there(path, exported):
    scene, folder = exported[path]
    _, tm = _read(folder, scene)
    for name, shape in _exported_shapes(scene):
        positions, faces, normals, uvs = _node(tm, name)
        points, expected_n, expected_uv, check_uv, triangle = _probe_points(
            shape, positions, faces, normals, uvs
        )
        valid, t, n, uv, prim = _mitsuba_hits(shape, points, expected_n)
        assert valid.all(), name
        # the point lies on Mitsuba's surface (to float32), so the ray travels its 1e-4
        assert np.allclose(t, 1e-4, rtol=0, atol=2e-6 * max(1.0, _scale(scene))), name
        own = np.ones(len(points), dtype=bool)
        if triangle is not None:
            # a triangle coplanar with another of the same mesh (obj_table's leg tops
            # under its top) may give the hit to the other: the same point, its normal
            own = prim == triangle
            assert own.mean() > 0.8, name
        assert np.allclose(np.sum(n * expected_n, 1)[own], 1.0, rtol=0, atol=2e-5), name
        if expected_uv is not None:
            du = np.abs(uv - expected_uv)
            du[:, 0] = np.minimum(du[:, 0], 1.0 - du[:, 0])  # u wraps at a seam
            assert du[check_uv & own].max(initial=0.0) < 1e-4, name


# ----------------------------------------------------------------------------
# Camera
# ----------------------------------------------------------------------------


def _gltf_ray(doc, tm, i, j):
    """The ray through pixel (i, j) by the interface's rule, from the glTF
    camera alone: yfov, aspectRatio and the node's world matrix."""
    cam = doc["cameras"][0]["perspective"]
    extras = doc["cameras"][0]["extras"]
    w, h = extras["width"], extras["height"]
    t = math.tan(cam["yfov"] / 2)
    d = np.array(
        [(2 * (i + 0.5) / w - 1) * t * cam["aspectRatio"], (1 - 2 * (j + 0.5) / h) * t, -1.0]
    )
    world = tm.graph["camera"][0]
    d = world[:3, :3] @ (d / np.linalg.norm(d))
    return world[:3, 3], d


@pytest.mark.parametrize("path", SCENE_PATHS, ids=_id)
def test03_the_camera_casts_the_harness_rays(path, exported):
    scene, folder = exported[path]
    doc, tm = _read(folder, scene)
    cam = doc["cameras"][0]
    w, h = scene.camera.width, scene.camera.height
    assert cam["perspective"]["aspectRatio"] == w / h
    assert (cam["extras"]["width"], cam["extras"]["height"]) == (w, h)
    assert cam["extras"]["fov_axis"] == scene.camera.fov_axis

    from compare import backend
    from compare.render.compile import compile_scene

    mi = backend.mitsuba()
    sensor = compile_scene(scene).mi_scene.sensors()[0]
    # the far and near planes are the sensor's own
    params = mi.traverse(sensor)
    assert cam["perspective"]["znear"] == pytest.approx(params["near_clip"], rel=1e-6)
    assert cam["perspective"]["zfar"] == pytest.approx(params["far_clip"], rel=1e-6)
    pixels = [(0, 0), (w - 1, 0), (0, h - 1), (w - 1, h - 1), (w // 2, h // 3), (3, h - 5)]
    film = mi.Point2f(
        mi.Float([(i + 0.5) / w for i, _ in pixels]), mi.Float([(j + 0.5) / h for _, j in pixels])
    )
    ray, _ = sensor.sample_ray(0.0, 0.0, film, mi.Point2f(0.5))  # render_phong(pixel_centers=True)
    harness_o = np.stack([np.asarray(ray.o[k]) for k in range(3)], 1).astype(np.float64)
    harness_d = np.stack([np.asarray(ray.d[k]) for k in range(3)], 1).astype(np.float64)
    for k, (i, j) in enumerate(pixels):
        o, d = _gltf_ray(doc, tm, i, j)
        assert np.abs(d - harness_d[k]).max() < 1e-6, (i, j)
        # the harness's ray starts on the same line, at the near plane in front of the pinhole
        along = float((harness_o[k] - o) @ d)
        assert along > 0
        assert np.linalg.norm(harness_o[k] - o - along * d) < 1e-6 * max(1.0, _scale(scene))


def test04_a_horizontal_fov_becomes_the_vertical_one():
    data = tomllib.loads((SCENES / "lambert_plane.toml").read_text())
    data["camera"] |= {"fov_axis": "x", "fov": 60.0, "width": 200, "height": 100}
    scene = parse_scene(data, path=SCENES / "lambert_plane.toml")
    yfov = build_export(scene, N).camera["yfov"]
    assert math.tan(yfov / 2) * 2.0 == pytest.approx(math.tan(math.radians(30.0)), rel=1e-12)


# ----------------------------------------------------------------------------
# Lights and materials
# ----------------------------------------------------------------------------


@pytest.mark.parametrize("path", SCENE_PATHS, ids=_id)
def test05_lights_are_the_phong_renderers(path, exported):
    from compare.render.phong import PhongOptions
    from compare.render.phong_options import DirectionalSource, area_sources, scene_sources
    from compare.scene.emitters import emitter_geometry

    scene, folder = exported[path]
    doc, tm = _read(folder, scene)
    lights = doc.get("extensions", {}).get("KHR_lights_punctual", {}).get("lights", [])
    punctual = [l for l in scene.lights if l.type in ("point", "spot", "directional")]
    sources = scene_sources(scene)
    assert len(lights) == len(sources) == len(punctual)
    nodes = {n["name"]: n for n in doc["nodes"]}
    for gl, source, light in zip(lights, sources, punctual):
        world = tm.graph[gl["name"]][0]
        assert nodes[gl["name"]]["extensions"]["KHR_lights_punctual"]["light"] == lights.index(gl)
        rgb = np.multiply(gl["color"], gl["intensity"])
        assert max(gl["color"]) == 1.0 and min(gl["color"]) >= 0.0
        shines = world[:3, :3] @ [0.0, 0.0, -1.0]  # glTF lights point down their -Z
        if isinstance(source, DirectionalSource):
            assert np.allclose(rgb, source.irradiance, rtol=1e-12, atol=0)
            assert np.allclose(shines, source.direction, rtol=0, atol=1e-12)
            assert gl["extras"]["irradiance"] == list(source.irradiance)
            continue
        assert np.allclose(rgb, source.intensity, rtol=1e-12, atol=0)
        assert np.allclose(world[:3, 3], source.position, rtol=0, atol=1e-12)
        assert gl["extras"]["intensity"] == list(source.intensity)
        assert gl["extras"]["attenuation"] == (
            None if source.attenuation is None else list(source.attenuation)
        )
        assert "range" not in gl
        if source.spot is None:
            assert gl["type"] == "point"
            continue
        assert gl["type"] == "spot"
        assert np.allclose(shines, source.spot.axis, rtol=0, atol=1e-12)
        assert gl["spot"]["outerConeAngle"] == source.spot.cutoff
        assert gl["spot"]["innerConeAngle"] == (
            source.spot.beam
            if source.spot.beam < source.spot.cutoff
            else pytest.approx(source.spot.cutoff)
        )
        assert gl["extras"]["falloff"] == source.spot.falloff
        assert gl["extras"]["spot_exponent"] == source.spot.exponent
        assert gl["extras"]["cutoff_angle"] == light.cutoff_angle
        assert gl["extras"]["beam_width"] == light.beam_width

    # area lights: the emission, the geometry and the center mode's point lights
    materials = doc["materials"]
    for i, light in enumerate(scene.lights):
        if light.type != "area":
            continue
        node = nodes[f"light_{i:03d}"]
        record = node["extras"]["area_light"]
        geo = emitter_geometry(light.shape)
        assert record["radiance"] == list(light.radiance)
        assert record["area"] == pytest.approx(geo.area, rel=1e-12)
        material = materials[doc["meshes"][node["mesh"]]["primitives"][0]["material"]]
        strength = material["extensions"]["KHR_materials_emissive_strength"]["emissiveStrength"]
        assert np.allclose(
            np.multiply(material["emissiveFactor"], strength), light.radiance, rtol=1e-12
        )
        if light.shape.type in ("rectangle", "cube", "mesh"):  # triangles exactly the emitter
            positions, faces, normals, _ = _node(tm, f"light_{i:03d}")
            tri = positions[faces]
            area = 0.5 * np.linalg.norm(
                np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1
            )
            assert area.sum() == pytest.approx(geo.area, rel=1e-5)
        if geo.normal is not None:
            assert np.allclose(record["normal"], geo.normal, rtol=0, atol=1e-12)
            assert np.allclose(_node(tm, f"light_{i:03d}")[2], geo.normal, rtol=0, atol=1e-6)
        alone = dataclasses.replace(scene, lights=(light,))
        expected = area_sources(alone, "center")
        assert len(record["center_lights"]) == len(expected)
        for got, src in zip(record["center_lights"], expected):
            assert got["position"] == list(src.position)
            assert got["intensity"] == list(src.intensity)
            assert got["cosine_lobe"] == (src.normal is not None)
            assert got["normal"] == (None if src.normal is None else list(src.normal))
            assert got["shell_radius"] == src.radius
            assert got["ignores_own_shape"] == (src.owner is not None)

    ambient = doc["scenes"][0]["extras"]["ambient"]
    assert ambient["ia"] == list(PhongOptions().ambient_ia(scene))
    kinds = [e["type"] for e in doc["scenes"][0]["extras"]["environment"]]
    assert kinds == [l.type for l in scene.lights if l.type in ("constant", "envmap")]


@pytest.mark.parametrize("path", SCENE_PATHS, ids=_id)
def test06_materials_hold_the_phong_coefficients(path, exported):
    scene, folder = exported[path]
    doc, _ = _read(folder, scene)
    by_name = {m["name"]: m for m in doc["materials"]}
    for i, shape in enumerate(scene.shapes):
        node = next(n for n in doc["nodes"] if n["name"] == f"shape_{i:03d}")
        gm = doc["materials"][doc["meshes"][node["mesh"]]["primitives"][0]["material"]]
        assert gm is by_name[shape.material]
        mat = scene.materials[shape.material]
        phong = gm["extras"]["phong"]
        assert (phong["kd"], phong["ks"], phong["ka"]) == (list(mat.kd), list(mat.ks), list(mat.ka))
        assert (phong["shininess"], phong["kt"], phong["ior"]) == (
            mat.shininess,
            mat.transmission,
            mat.ior,
        )
        pbr = gm["pbrMetallicRoughness"]
        assert (pbr["metallicFactor"], pbr["roughnessFactor"]) == (0.0, 1.0)
        assert pbr["baseColorFactor"][3] == 1.0 - mat.transmission
        assert gm["alphaMode"] == ("BLEND" if mat.transmission > 0 else "OPAQUE")
        if "baseColorTexture" in pbr:  # kd is the texture: glTF multiplies it by the factor
            assert pbr["baseColorFactor"][:3] == [1.0, 1.0, 1.0]
            image = doc["images"][doc["textures"][pbr["baseColorTexture"]["index"]]["source"]]
            assert image["uri"] == phong["kd_texture"]
            copied = (folder / image["uri"]).read_bytes()
            assert copied == open(mat.kd_texture["filename"], "rb").read()
        else:
            assert pbr["baseColorFactor"][:3] == list(mat.kd)
        assert (phong["kd_texture"] is not None) == (
            mat.textured and mat.kd_texture["texture"] == "bitmap"
        )


# ----------------------------------------------------------------------------
# Tessellation error
# ----------------------------------------------------------------------------


def _segment_distance_2d(a, b):
    d = b - a
    t = min(1.0, max(0.0, -float(a @ d) / float(d @ d)))
    return float(np.linalg.norm(a + t * d))


def _analytic_sphere_error(n):
    """1 - the least distance from the centre of the unit sphere to its
    latitude-longitude tessellation, N segments, N // 2 rings: each ring's
    cells (and the poles' fans) are symmetric about their middle meridian,
    whose plane cuts them in the segment between the points (sin(theta)
    cos(pi / N), cos(theta)) of the ring's two latitudes; the nearest point
    of a planar cell to the centre lies on that segment."""
    rings = n // 2
    h = math.pi / n

    def cut(theta):
        return np.array([math.sin(theta) * math.cos(h), math.cos(theta)])

    theta = [k * math.pi / rings for k in range(rings + 1)]
    return 1.0 - min(_segment_distance_2d(cut(a), cut(b)) for a, b in zip(theta, theta[1:]))


def _sphere_scene(n_radius=0.7):
    data = tomllib.loads((SCENES / "lambert_sphere.toml").read_text())
    data["shapes"][0] |= {"radius": n_radius, "center": [0.1, -0.2, 0.3]}
    return parse_scene(data, path=SCENES / "lambert_sphere.toml")


def test07_a_spheres_stated_error_is_its_true_distance_and_falls_as_one_over_n2():
    scene = _sphere_scene(0.7)
    errors = {}
    for n in (8, 16, 32, 64, 128):
        mesh = build_export(scene, n).meshes[0]
        assert mesh.extras["tessellation_error_exact"] is True
        errors[n] = mesh.extras["tessellation_error"]
        assert errors[n] == pytest.approx(0.7 * _analytic_sphere_error(n), rel=1e-9), n
    for n in (32, 64):
        assert errors[n] / errors[2 * n] == pytest.approx(4.0, abs=0.05)
    assert 128**2 * errors[128] / 0.7 == pytest.approx(math.pi**2, rel=0.01)
    # the points of the triangles themselves (a fine barycentric grid on each)
    tess = tessellate(scene.shapes[0], 16)
    tri = tess.positions[tess.indices] - np.array([0.1, -0.2, 0.3])
    k = 24
    bary = np.array([(a, b, k - a - b) for a in range(k + 1) for b in range(k + 1 - a)]) / k
    points = np.einsum("sv,fvx->fsx", bary, tri)
    gap = 0.7 - np.linalg.norm(points, axis=-1)
    assert gap.min() > -1e-12  # inscribed: no point outside the sphere
    assert gap.max() <= build_export(scene, 16).meshes[0].extras["tessellation_error"] * (1 + 1e-9)
    assert gap.max() >= 0.99 * errors[16]
    assert DEFAULT_TESSELLATION**2 * sphere_error(DEFAULT_TESSELLATION) < 10.0


def test08_a_disks_error_is_its_sagitta_exact_only_when_not_stretched():
    data = tomllib.loads((SCENES / "validation" / "disk_light.toml").read_text())
    scene = parse_scene(data, path=SCENES / "validation" / "disk_light.toml")
    light = next(l for l in scene.lights if l.type == "area")
    r = light.shape.params["radius"]
    for n in (8, 32):
        tess = tessellate(light.shape, n)
        assert tess.exact and tess.error == pytest.approx(
            r * (1 - math.cos(math.pi / n)), rel=1e-12
        )
        # the fan's triangles lie in the disk; the true rim's distance to their outer edges
        q = _local(light.shape, tess.positions)[:, :2] * r
        tri = q[tess.indices]
        outer = tri[:, 1:]  # (centre, rim, rim): the edge on the rim
        phi = np.linspace(0.0, 2.0 * math.pi, 64 * n + 1)  # holds every edge's middle
        rim = r * np.stack([np.cos(phi), np.sin(phi)], 1)
        a, b = outer[:, 0][None], outer[:, 1][None]
        d = b - a
        t = np.clip(np.sum((rim[:, None] - a) * d, -1) / np.sum(d * d, -1), 0.0, 1.0)
        gap = np.linalg.norm(rim[:, None] - a - t[..., None] * d, axis=-1).min(1)
        assert gap.max() == pytest.approx(tess.error, rel=1e-9)
        assert (np.hypot(*tri.reshape(-1, 2).T) <= r * (1 + 1e-12)).all()
    stretched = dataclasses.replace(light.shape, transform=(("scale", [2.0, 1.0, 1.0]),))
    tess = tessellate(stretched, 8)
    assert not tess.exact and tess.error == pytest.approx(2 * r * (1 - math.cos(math.pi / 8)))


# ----------------------------------------------------------------------------
# Shapes no suite scene has, Mitsuba's own definitions
# ----------------------------------------------------------------------------


def _scene_with(shape_table):
    data = tomllib.loads((SCENES / "lambert_plane.toml").read_text())
    data["shapes"].append(shape_table | {"material": "grey"})
    return parse_scene(data, path=SCENES / "lambert_plane.toml")


def test09_a_cylinder_is_mitsubas_with_its_uvs():
    from compare import backend
    from compare.render.compile import _shape_dict

    scene = _scene_with(
        {
            "type": "cylinder",
            "radius": 0.3,
            "p0": [0.1, 0.2, -0.3],
            "p1": [-0.4, 1.2, 0.5],
            "transform": [
                {"rotate": {"axis": [0.0, 0.6, 0.8], "angle": 30}},
                {"translate": [0, 0.5, 0]},
            ],
        }
    )
    shape = scene.shapes[-1]
    mi = backend.mitsuba()
    own = mi.load_dict(_shape_dict(mi, shape))
    mitsuba_matrix = np.asarray(mi.traverse(own)["to_world"].matrix, dtype=np.float64).reshape(4, 4)
    from compare.scene.export_gltf import object_matrix

    assert np.allclose(object_matrix(shape), mitsuba_matrix, rtol=0, atol=1e-6)
    tess = tessellate(shape, 16)
    assert len(tess.indices) == 32 and tess.exact
    assert tess.error == pytest.approx(0.3 * (1 - math.cos(math.pi / 16)), rel=1e-9)
    # rims moved 1e-6 along the axis into the band, so that every ray meets the surface
    q = np.linalg.solve(mitsuba_matrix[:3, :3], (tess.positions - mitsuba_matrix[:3, 3]).T).T
    q[:, 2] = np.clip(q[:, 2], 1e-6, 1 - 1e-6)
    points = q @ mitsuba_matrix[:3, :3].T + mitsuba_matrix[:3, 3]
    valid, _, n, uv, _ = _mitsuba_hits(shape, points, tess.normals)
    assert valid.all()
    assert np.allclose(np.sum(n * tess.normals, 1), 1.0, atol=2e-5)
    du = np.abs(uv - tess.uvs)
    du[:, 0] = np.minimum(du[:, 0], 1 - du[:, 0])
    assert du.max() < 1e-4


def test10_the_cube_is_mitsubas_own_mesh():
    from compare import backend
    from compare.scene.export_gltf import _CUBE_FACES, _CUBE_NORMALS, _CUBE_POSITIONS, _CUBE_UVS

    mi = backend.mitsuba()
    cube = mi.load_dict({"type": "cube"})
    assert np.array_equal(
        np.asarray(cube.vertex_positions_buffer()).reshape(-1, 3), _CUBE_POSITIONS
    )
    assert np.array_equal(np.asarray(cube.vertex_normals_buffer()).reshape(-1, 3), _CUBE_NORMALS)
    assert np.array_equal(np.asarray(cube.vertex_texcoords_buffer()).reshape(-1, 2), _CUBE_UVS)
    assert np.array_equal(np.asarray(cube.faces_buffer()).reshape(-1, 3), _CUBE_FACES)


def test11_a_face_normal_mesh_splits_its_vertices_and_a_mirror_keeps_the_front():
    data = tomllib.loads((SCENES / "low_poly_sphere.toml").read_text())
    data["shapes"][1]["face_normals"] = True
    mirror = [[-1.0, 0, 0, 0], [0, 1.0, 0, 0], [0, 0, 1.0, 0], [0, 0, 0, 1.0]]
    data["shapes"][1]["transform"].insert(0, {"matrix": mirror})
    scene = parse_scene(data, path=SCENES / "low_poly_sphere.toml")
    tess = tessellate(scene.shapes[1])
    assert len(tess.positions) == 3 * len(tess.indices) == 3 * 320
    tri = tess.positions[tess.indices]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    face = cross / np.linalg.norm(cross, axis=1, keepdims=True)
    assert np.allclose(tess.normals[tess.indices], face[:, None, :], atol=1e-12)
    centre = np.array([0.0, 0.6, 0.0])
    assert (np.sum(face * (tri.mean(1) - centre), 1) > 0).all()  # still outward


# ----------------------------------------------------------------------------
# The JSON format
# ----------------------------------------------------------------------------


def _accessor(doc, blob, index):
    acc = doc["accessors"][index]
    view = doc["bufferViews"][acc["bufferView"]]
    width = {"SCALAR": 1, "VEC2": 2, "VEC3": 3}[acc["type"]]
    dtype = {5126: "<f4", 5125: "<u4"}[acc["componentType"]]
    data = np.frombuffer(blob, dtype=dtype, count=acc["count"] * width, offset=view["byteOffset"])
    return data


@pytest.mark.parametrize("path", SCENE_PATHS, ids=_id)
def test12_the_json_holds_the_gltfs_numbers(path, exported):
    scene, folder = exported[path]
    doc = json.loads((folder / f"{scene.name}.gltf").read_text())
    blob = (folder / f"{scene.name}.bin").read_bytes()
    plain = json.loads((folder / f"{scene.name}.json").read_text())
    sidecar = json.loads((folder / f"{scene.name}.conventions.json").read_text())
    assert sidecar == doc["asset"]["extras"]["conventions"] == plain["asset"]["conventions"]
    assert plain["asset"] == doc["asset"]["extras"]
    assert plain["scene_extras"] == doc["scenes"][0]["extras"]
    cam, gcam = plain["camera"], doc["cameras"][0]
    assert {k: cam[k] for k in ("yfov", "aspectRatio", "znear", "zfar")} == gcam["perspective"]
    assert cam["extras"] == gcam["extras"]
    node = next(n for n in doc["nodes"] if n["name"] == "camera")
    assert np.array_equal(
        np.asarray(cam["matrix"]).T.ravel(), node["matrix"]
    )  # row- vs column-major
    mesh_nodes = [n for n in doc["nodes"] if "mesh" in n]
    assert [m["name"] for m in plain["meshes"]] == [n["name"] for n in mesh_nodes]
    for mesh, node in zip(plain["meshes"], mesh_nodes):
        primitive = doc["meshes"][node["mesh"]]["primitives"][0]
        assert mesh["extras"] == node["extras"] and mesh["material"] == primitive["material"]
        attributes = primitive["attributes"]
        for key, attribute in (
            ("positions", "POSITION"),
            ("normals", "NORMAL"),
            ("uvs", "TEXCOORD_0"),
        ):
            if mesh[key] is None:
                assert attribute not in attributes
                continue
            ours = np.asarray(mesh[key], dtype=np.float64).astype(np.float32)
            assert np.array_equal(ours, _accessor(doc, blob, attributes[attribute])), key
        assert np.array_equal(mesh["indices"], _accessor(doc, blob, primitive["indices"]))
    lights = doc.get("extensions", {}).get("KHR_lights_punctual", {}).get("lights", [])
    assert len(plain["lights"]) == len(lights)
    nodes = {n["name"]: n for n in doc["nodes"]}
    for ours, theirs in zip(plain["lights"], lights):
        assert {k: ours[k] for k in ("name", "type", "color", "intensity", "extras")} == {
            k: theirs[k] for k in ("name", "type", "color", "intensity", "extras")
        }
        assert ours.get("spot") == theirs.get("spot")
        for key in ("translation", "rotation"):
            assert ours.get(key) == nodes[ours["name"]].get(key)
    assert len(plain["materials"]) == len(doc["materials"])
    for ours, theirs in zip(plain["materials"], doc["materials"]):
        pbr = theirs["pbrMetallicRoughness"]
        assert ours["extras"] == theirs["extras"] and ours["name"] == theirs["name"]
        assert ours["baseColorFactor"] == pbr["baseColorFactor"]
        assert (ours["alphaMode"], ours["doubleSided"]) == (
            theirs["alphaMode"],
            theirs["doubleSided"],
        )
        assert ours["emissiveFactor"] == theirs.get("emissiveFactor", [0.0, 0.0, 0.0])
        strength = theirs.get("extensions", {}).get("KHR_materials_emissive_strength", {})
        assert ours["emissiveStrength"] == strength.get("emissiveStrength", 1.0)
        texture = ours["baseColorTexture"]
        if texture is None:
            assert "baseColorTexture" not in pbr
        else:
            image = doc["images"][doc["textures"][pbr["baseColorTexture"]["index"]]["source"]]
            assert image["uri"] == texture["uri"]


def _stretched_scene():
    """Shapes no suite scene has: a mesh scaled unevenly, a sheared rectangle
    and disk, an in-memory mesh with a triangle wound against its normals."""
    from compare.scene.imported import MeshArrays

    data = tomllib.loads((SCENES / "low_poly_sphere.toml").read_text())
    data["shapes"][1]["transform"].insert(0, {"scale": [1.5, 0.7, 1.0]})
    shear = [[1.0, 0.4, 0, 0.2], [0, 1.0, 0.3, 0.5], [0.2, 0, 0.8, 0], [0, 0, 0, 1.0]]
    data["shapes"].append(
        {"type": "rectangle", "material": "floor", "transform": [{"matrix": shear}]}
    )
    data["shapes"].append(
        {"type": "disk", "material": "floor", "radius": 0.4, "transform": [{"matrix": shear}]}
    )
    data["shapes"].append({"type": "mesh", "material": "floor", "file": "quad"})
    quad = MeshArrays(
        positions=np.array([[0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], dtype=np.float32),
        indices=np.array([[0, 1, 2], [0, 3, 2]], dtype=np.uint32),  # the second wound to -z
        normals=np.tile(np.array([0, 0, 1], dtype=np.float32), (4, 1)),
        uvs=np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=np.float32),
    )
    return parse_scene(data, path=SCENES / "low_poly_sphere.toml", meshes={"quad": quad})


def test13_stretched_and_miswound_shapes_keep_mitsubas_normals_and_face_them():
    scene = _stretched_scene()
    for shape in scene.shapes[1:]:
        tess = tessellate(shape, 16)
        tri = tess.positions[tess.indices]
        cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        assert (np.sum(cross * tess.normals[tess.indices].sum(1), 1) > 0).all(), shape.type
        points, normals, uvs, check_uv, triangle = _probe_points(
            shape, tess.positions, tess.indices, tess.normals, tess.uvs
        )
        valid, t, n, uv, prim = _mitsuba_hits(shape, points, normals)
        assert valid.all() and np.allclose(t, 1e-4, rtol=0, atol=2e-6), shape.type
        # Mitsuba's shading normal up to its sign (a miswound triangle's is its winding's)
        assert np.allclose(np.abs(np.sum(n * normals, 1)), 1.0, rtol=0, atol=2e-5), shape.type
        if uvs is not None:
            assert np.abs(uv - uvs)[check_uv].max(initial=0.0) < 1e-4, shape.type
    sheared = tessellate(scene.shapes[3], 16)
    assert not sheared.exact and sheared.error > 0.4 * (1 - math.cos(math.pi / 16))
