"""Shading modes of the Phong renderer (issue 12, item 4): ``phong`` (normals
interpolated, today's images bit for bit), ``flat`` (face normals) and
``gouraud`` (the model at a mesh triangle's vertices, colours interpolated).

Renders are at pixel centres (``render_phong(..., pixel_centers=True)``) or
on hand-made rays through :meth:`PhongIntegrator.radiance`, small and fast.
"""

import tomllib

import numpy as np
import pytest

from compare.cli import main
from compare.render.compile import compile_scene
from compare.render.phong import PhongOptions, render_phong, render_phong_pass
from compare.scene import load_scene, parse_scene

from tests.conftest import SCENES

LOW_POLY = SCENES / "low_poly_sphere.toml"


def _mi():
    from compare.backend import mitsuba

    import drjit as dr

    return mitsuba(), dr


def _low_poly_data(**camera):
    data = tomllib.loads(LOW_POLY.read_text())
    data["camera"].update(camera)
    return data


def _directional_low_poly(ks=0.0):
    """low_poly_sphere under one directional light from above the camera side,
    the ball's ks set (0: the colour is the same everywhere a face's normal is)."""
    data = _low_poly_data(width=64, height=48)
    data["materials"]["ball"]["ks"] = ks
    data["lights"] = [
        {"type": "directional", "direction": [-0.3, -1.0, -0.4], "irradiance": 3.0},
        {"type": "ambient", "Ia": 0.03},
    ]
    return parse_scene(data, path=LOW_POLY)


def _pixel_hits(scene, compiled):
    """Per pixel centre (H, W): the shape id and triangle index the camera ray hits, and
    whether it hits (the rays of ``render_phong(..., pixel_centers=True)``)."""
    mi, dr = _mi()
    w, h = scene.camera.width, scene.camera.height
    idx = dr.arange(mi.UInt32, w * h)
    y = idx // w
    x = idx - y * w
    film = mi.Point2f((mi.Float(x) + 0.5) / w, (mi.Float(y) + 0.5) / h)
    ray, _ = compiled.mi_scene.sensors()[0].sample_ray(0.0, 0.0, film, mi.Point2f(0.5))
    si = compiled.mi_scene.ray_intersect(ray)
    sid = np.asarray(dr.reinterpret_array(mi.UInt32, si.shape)).reshape(h, w)
    prim = np.asarray(si.prim_index).reshape(h, w)
    return sid, prim, np.asarray(si.is_valid()).reshape(h, w)


def _mesh_id(compiled):
    return next(
        sid
        for sid, rec in compiled.records.items()
        if rec.role == "surface" and compiled.scene.shapes[rec.index].type == "mesh"
    )


# ----------------------------------------------------------------------------
# Options and command line
# ----------------------------------------------------------------------------


def test01_options_validate_and_parse():
    assert PhongOptions().shading == "phong"
    assert PhongOptions.from_strings(shading="gouraud").shading == "gouraud"
    assert PhongOptions.from_strings(shading=" flat ").shading == "flat"
    with pytest.raises(ValueError, match="shading: found .*, expected one of phong, flat, gouraud"):
        PhongOptions(shading="gourand")
    assert PhongOptions(shading="flat").as_dict()["shading_mode"] == "flat"


def test02_unknown_shading_mode_exits_2(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert (
        main(
            [
                "render",
                str(LOW_POLY),
                "--renderer",
                "phong",
                "--shading",
                "gourand",
                "--out",
                "x.exr",
                "--quiet",
            ]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert err.startswith("error:") and "gourand" in err and "Traceback" not in err
    assert not (tmp_path / "x.exr").exists()


# ----------------------------------------------------------------------------
# phong: today's images, bit for bit
# ----------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["low_poly_sphere", "mesh_torus"])
def test03_phong_mode_is_bit_identical_to_no_option(name):
    data = tomllib.loads((SCENES / f"{name}.toml").read_text())
    data["camera"].update(width=48, height=36)
    scene = parse_scene(data, path=SCENES / f"{name}.toml")
    today = render_phong(scene, spp=4)
    explicit = render_phong(scene, PhongOptions(shading="phong"), spp=4)
    assert np.array_equal(today.image, explicit.image)
    # and in a pass with the other modes beside it (the comparison's)
    both = render_phong_pass(
        scene,
        {
            "p": PhongOptions(),
            "g": PhongOptions(shading="gouraud"),
            "f": PhongOptions(shading="flat"),
        },
        spp=4,
    )
    assert np.array_equal(today.image, both.renders["p"].image)
    assert not np.array_equal(today.image, both.renders["g"].image)
    assert not np.array_equal(today.image, both.renders["f"].image)


# ----------------------------------------------------------------------------
# a flat-lit plane: every mode agrees
# ----------------------------------------------------------------------------

PLANE_OBJ = """\
v -8 0 -8
v 8 0 -8
v 8 0 8
v -8 0 8
vn 0 1 0
f 1//1 3//1 2//1
f 1//1 4//1 3//1
"""


def test04_flat_lit_mesh_plane_all_modes_agree(tmp_path):
    """A two-triangle mesh plane (vertex normals = the face normal) under a
    directional light, Lambertian: n.l and the light term are the same
    everywhere, so flat, Gouraud and Phong shading give the same pixels."""
    (tmp_path / "plane.obj").write_text(PLANE_OBJ)
    scene = parse_scene(
        {
            "description": "a two-triangle mesh plane",
            "camera": {
                "origin": [0.0, 2.0, 3.0],
                "target": [0.0, 0.0, 0.0],
                "fov": 40,
                "width": 40,
                "height": 30,
            },
            "materials": {"grey": {"kd": [0.7, 0.6, 0.5]}},
            "shapes": [{"type": "mesh", "material": "grey", "file": "plane.obj"}],
            "lights": [
                {"type": "directional", "direction": [0.3, -1.0, -0.2], "irradiance": 2.0},
                {"type": "ambient", "Ia": 0.05},
            ],
        },
        path=tmp_path / "plane.toml",
    )
    images = {
        m: render_phong(scene, PhongOptions(shading=m), pixel_centers=True).image
        for m in ("phong", "flat", "gouraud")
    }
    lit = images["phong"][..., 0] > 0.06
    assert lit.mean() > 0.9  # the plane fills the view, lit
    for m in ("flat", "gouraud"):
        np.testing.assert_allclose(images[m], images["phong"], rtol=2e-6, atol=1e-7)


# ----------------------------------------------------------------------------
# low_poly_sphere: flat is constant per face, Gouraud is Phong at the vertices
# ----------------------------------------------------------------------------


def test05_flat_colours_constant_within_each_face():
    """Directional light, ks = 0 (the specular term depends on the view vector,
    which varies across a face even with one normal): every pixel whose
    camera ray hits one triangle has that triangle's colour, while Phong
    shading's interpolated normals vary within the same faces."""
    scene = _directional_low_poly(ks=0.0)
    compiled = compile_scene(scene, materials="phong", area_lights="area")
    sid, prim, valid = _pixel_hits(scene, compiled)
    on_ball = valid & (sid == _mesh_id(compiled))
    flat = render_phong(
        scene, PhongOptions(shading="flat"), pixel_centers=True, compiled=compiled
    ).image
    smooth = render_phong(scene, PhongOptions(), pixel_centers=True, compiled=compiled).image
    faces = [f for f in np.unique(prim[on_ball]) if np.count_nonzero(on_ball & (prim == f)) >= 4]
    assert len(faces) >= 30
    flat_spread, smooth_spread = [], []
    for f in faces:
        px = on_ball & (prim == f)
        for img, out in ((flat, flat_spread), (smooth, smooth_spread)):
            c = img[px]
            out.append(float((c.max(axis=0) - c.min(axis=0)).max() / max(c.max(), 1e-6)))
    assert max(flat_spread) < 1e-5
    assert np.median(smooth_spread) > 1e-3  # the test can tell a non-flat mode


def _vertex_rays(scene, compiled):
    """Rays from the camera origin aimed exactly at the ball's vertices, and the
    vertices they hit (within 1e-4 m of the vertex: the ones the camera sees)."""
    mi, dr = _mi()
    mesh = next(
        s for s in compiled.mi_scene.shapes() if s.id() == compiled.records[_mesh_id(compiled)].key
    )
    verts = np.asarray(mi.traverse(mesh)["vertex_positions"], dtype=np.float64).reshape(-1, 3)
    o = np.asarray(scene.camera.origin, dtype=np.float64)
    d = verts - o
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    ray = mi.Ray3f(
        mi.Point3f(*[mi.Float(np.full(len(d), c, np.float32)) for c in o]),
        mi.Vector3f(*[mi.Float(d[:, k].astype(np.float32)) for k in range(3)]),
    )
    si = compiled.mi_scene.ray_intersect(ray)
    p = np.stack([np.asarray(si.p[k]) for k in range(3)], axis=1)
    seen = np.asarray(si.is_valid()) & (np.linalg.norm(p - verts, axis=1) < 1e-4)
    return ray, seen


def test06_gouraud_equals_phong_at_the_vertices():
    """On a ray aimed at a vertex the hit's barycentrics are (1, 0, 0) up to
    float error: Gouraud's colour is that vertex's evaluation, which is Phong
    shading's there (same point, vertex normal, view vector, shadow ray).
    Point light, shininess 200, hard shadows: the scene as it is."""
    from compare.render.phong_integrator import PhongIntegrator

    scene = load_scene(LOW_POLY)
    compiled = compile_scene(scene, materials="phong", area_lights="area")
    ray, seen = _vertex_rays(scene, compiled)
    assert seen.sum() >= 40
    integrator = PhongIntegrator.for_scene(
        compiled, {"p": PhongOptions(), "g": PhongOptions(shading="gouraud")}
    )
    out = integrator.radiance(compiled.mi_scene, ray)
    p, g = (np.stack([np.asarray(out[k][c]) for c in range(3)], axis=1)[seen] for k in ("p", "g"))
    assert p.max() > 0.2  # some vertex carries the highlight
    np.testing.assert_allclose(g, p, rtol=1e-4, atol=1e-6)

    # between the vertices Gouraud is not Phong: the highlight is lost / smeared
    full = {
        m: render_phong(scene, PhongOptions(shading=m), pixel_centers=True, compiled=compiled).image
        for m in ("phong", "gouraud")
    }
    assert full["gouraud"].max() < 0.8 * full["phong"].max()


def test07_gouraud_off_meshes_is_phong():
    """Shapes that are not scene meshes (the floor rectangle) shade as Phong."""
    scene = _directional_low_poly(ks=0.5)
    compiled = compile_scene(scene, materials="phong", area_lights="area")
    sid, _, valid = _pixel_hits(scene, compiled)
    off = valid & (sid != _mesh_id(compiled))
    assert off.sum() > 100
    g = render_phong(
        scene, PhongOptions(shading="gouraud"), pixel_centers=True, compiled=compiled
    ).image
    p = render_phong(scene, PhongOptions(), pixel_centers=True, compiled=compiled).image
    assert np.array_equal(g[off], p[off])


def test08_barycentrics_sum_to_one_in_range():
    mi, dr = _mi()
    from compare.render.phong_integrator import _barycentric

    rng = np.random.default_rng(3)
    tri = rng.normal(size=(3, 3))
    w = rng.dirichlet([1, 1, 1], size=200)
    pts = w @ tri
    P = lambda a: mi.Point3f(*[mi.Float(a[:, k].astype(np.float32)) for k in range(3)])
    rep = lambda v: np.repeat(v[None], len(pts), axis=0)
    b = _barycentric(P(pts), P(rep(tri[0])), P(rep(tri[1])), P(rep(tri[2])))
    b = np.stack([np.asarray(x) for x in b], axis=1)
    assert np.all((b >= 0) & (b <= 1))
    np.testing.assert_allclose(b.sum(axis=1), 1.0, atol=1e-6)
    np.testing.assert_allclose(b, w, atol=1e-4)


def test09_comparison_lists_gouraud_only_on_mesh_scenes():
    from compare.analysis.comparison import has_mesh, variant_specs

    assert has_mesh(load_scene(LOW_POLY)) and not has_mesh(load_scene(SCENES / "soft_shadows.toml"))
    keys = [s.key for s in variant_specs(16, meshes=True)]
    assert "gouraud" in keys and "gouraud" not in [s.key for s in variant_specs(16)]
    g = next(s for s in variant_specs(16, meshes=True) if s.key == "gouraud")
    assert g.options.shading == "gouraud"
