"""Compiling a validated :class:`~compare.scene.model.Scene` into a Mitsuba scene.

The same camera, film (box filter) and geometry serve both renderers; what
changes between uses is the material model and how area lights appear.
Every render, R3 included, uses the box filter: each sample then counts in
its own pixel only, so pixels are independent and a pixel's variance follows
from its moments, as the per-pixel tests assume. Mitsuba's default gaussian
filter spreads each sample over its neighbours: on a path-traced diffuse
plane neighbouring pixels correlate 0.37 and the moment-based variance of a
pixel's mean is 3.2x its spread over seeds (tent: 0.26 and 2.3x; box: 0.00
and 1.00; tests/render/test_compile.py). A scene file's other filter is an
import approximation (:mod:`compare.scene.import_xml`), refused unless
accepted.

``materials``
    ``"phong"`` - the project's normalized Phong BSDF (:mod:`compare.shading.bsdf`),
    the Phong renderer's exact material (rungs R0-R2);
    ``"diffuse"`` - Mitsuba's own Lambertian ``diffuse`` with kd, ks ignored
    (an independent check of the Phong diffuse term);
    ``"physical"`` - rung R3: ``diffuse`` where ks = 0, else GGX ``roughplastic``
    with alpha = sqrt(2 / (n + 2)) and IOR 1.5, or the material's own override;
    ``"dielectric"`` - rung R2T: ``"phong"``, except that each transparent
    material's kt part is R3's dielectric (below).

Transparent materials (``transmission`` kt > 0): in ``"phong"`` and
``"diffuse"`` the BSDF is Mitsuba's ``mask`` with opacity 1 - kt over the
two-sided BSDF: a fraction kt of the light passes straight through, as the
Phong renderer's ``alpha`` mode, traced physically (shadows scaled by kt).
In ``"physical"`` and ``"dielectric"`` it is ``blendbsdf`` with weight kt
between the two-sided opaque BSDF and a dielectric of index ``ior``
(outside 1): ``dielectric`` when the shininess rule gives GGX alpha <
:data:`SMOOTH_ALPHA`, else ``roughdielectric`` with that alpha. That is
refraction, Fresnel and caustics; the twosided adapter cannot hold a
transmitting BSDF, so the dielectric part is one BSDF for both sides.
``spectral``
    rung R4 (inside :func:`compare.backend.spectral`): every colour the scene
    file gives as a spectrum is that spectrum; the rest their RGB.
``area_lights``
    ``"area"`` - true area emitters (one-sided, radiance Le);
    ``"center"`` - rungs R0 and R0E: each flat area light becomes a tiny emitter of
    the same power just in front of its centroid, facing the same way (its
    intensity is the ``center`` lobe Le A max(0, ne.w)); the original
    rectangle / disk stays as black, non-emitting geometry. A sphere light
    becomes a point emitter of intensity Le pi R^2 (isotropic) at its centre,
    its shell kept as black geometry; the matched integrator
    (:mod:`compare.render.matched`) stops that light's shadow rays at the
    shell, as the Phong renderer does.

The Phong BSDF (``materials="phong"``) takes ks as the energy-conserving
BRDF uses it, min(ks, 1 - kd) per channel (:attr:`Material.conserving_ks`).

Every material is wrapped in Mitsuba's ``twosided`` adapter: both faces of a
surface shade alike, the face towards the viewer acting as the front. The
Phong renderer does the same by flipping the normal towards the eye. The
exception is a :attr:`~compare.scene.model.Material.one_sided` material (an
imported scene's own BSDF that reflects on its front side only, as Mitsuba's
``diffuse`` does when not inside ``twosided``): R3 renders it one-sided, so
every rung leaves its BSDF unwrapped (the Phong BSDF is one-sided too,
:mod:`compare.shading.bsdf`) and the Phong renderer shades its back face
black (:mod:`compare.render.phong_integrator`). A surface seen from behind
is then black in every render, and the material step does not carry it.

Textures reach every render alike: a kd texture is Mitsuba's own ``bitmap``
or ``checkerboard`` plugin made from the material's table by
:func:`~compare.scene.assets.texture_plugin` (``wrap_mode``, ``filter_type``,
``to_uv`` and every other setting the table holds), in rungs R0-R2 and the
Phong renderer (which evaluates the same plugin at its hits, ``Texture.eval``)
as in R3, whose imported BSDF names the same plugin with the same settings.

``mi.load_dict(..., optimize=False)`` keeps every shape
(docs/design.md#loading-keeps-every-shape): each
Mitsuba shape maps to a :class:`ShapeRecord` through its per-load integer id.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from compare import backend
from compare.render.environment import environment_lights, envmap_emitter
from compare.registry import resolve
from compare.scene.assets import mitsuba_dict, texture_plugin
from compare.scene.emitters import TRIANGLE_EMITTERS, center_lobes, center_point, emitter_geometry
from compare.scene import Material, Scene, Shape
from compare.scene.spectra import mitsuba_spectrum

__all__ = [
    "ShapeRecord",
    "CompiledScene",
    "compile_scene",
    "physical_bsdf",
    "ggx_alpha",
    "dielectric_bsdf",
    "SMOOTH_ALPHA",
    "own_shells",
    "kd_spec",
    "MATERIAL_MODES",
    "AREA_LIGHT_MODES",
    "sphere_shells",
    "ENVMAP_LIGHT_SUFFIX",
    "CENTER_SUFFIX",
    "spot_emitter",
]

MATERIAL_MODES = ("phong", "diffuse", "physical", "dielectric")

#: Below this GGX alpha (shininess n > 798) a transparent material's dielectric is smooth.
SMOOTH_ALPHA = 0.05
AREA_LIGHT_MODES = ("area", "center")

#: R0: the tiny emitter is this fraction of the original's size, centred on
#: :func:`compare.scene.emitters.center_point` (just in front of the black original).
CENTER_SHRINK = 1e-5
#: Key suffix of an area light's R0 stand-in (its id in the Mitsuba scene).
CENTER_SUFFIX = "_center"
#: Suffix (then a two-digit index) of an environment map's median-cut
#: directional lights in a ``center`` compile (rungs R0 and R0E).
ENVMAP_LIGHT_SUFFIX = "_envlight"


@dataclass(frozen=True)
class ShapeRecord:
    """What the project knows about one Mitsuba shape.

    ``role``: ``"surface"`` (scene shape with ``material``), ``"emitter"`` (an
    area light's shape, radiance ``radiance`` on its front side) or
    ``"proxy"`` (R0's tiny emitter / black original). ``index`` is the position
    in ``scene.shapes`` (surface) or ``scene.lights`` (emitter / proxy).
    """

    shape_id: int
    key: str
    role: str
    index: int
    material: Material | None = None
    radiance: tuple | None = None


@dataclass
class CompiledScene:
    """A Mitsuba scene plus the records to look up a ray hit's material.

    ``records`` maps the per-load shape id (``dr.reinterpret_array(mi.UInt32,
    si.shape)``) to its :class:`ShapeRecord`; ids change from load to load.
    """

    scene: Scene
    mi_scene: object
    records: dict
    materials: str
    area_lights: str

    def table(self, field: str, *, default=0.0) -> np.ndarray:
        """Per-shape-id table, shape (max_id + 1, 3) float32 (scalars: (max_id + 1,)).

        ``field`` is a Material attribute (kd, ks, ka, shininess, transmission, ior,
        one_sided (1.0 where true); the last four scalar) or
        ``radiance`` (emitted Le of emitter shapes). Id 0 (no hit) and shapes
        without the field hold ``default``.
        """
        size = max(self.records, default=0) + 1
        scalar = field in ("shininess", "transmission", "ior", "one_sided")
        out = np.full((size,) if scalar else (size, 3), default, dtype=np.float32)
        for sid, rec in self.records.items():
            if field == "radiance":
                if rec.radiance is not None and rec.role == "emitter":
                    out[sid] = rec.radiance
            elif rec.material is not None:
                out[sid] = getattr(rec.material, field)
        return out


def ggx_alpha(shininess: float) -> float:
    """Beckmann-style roughness matching a Phong exponent n: alpha = sqrt(2 / (n + 2))
    (Walter et al. 2007, eq. 30's correspondence), clamped to Mitsuba's (0, 1]."""
    return float(min(1.0, math.sqrt(2.0 / (shininess + 2.0))))


def physical_bsdf(material: Material, *, spectral: bool = False) -> dict:
    """Rung R3's physically based BSDF for a Phong material (Mitsuba dict): the
    material's own override (an imported scene's BSDF, kept as the user wrote
    it), else ``diffuse`` where ks = 0, else GGX ``roughplastic``; with
    ``spectral`` (rung R4) its kd is the scene file's spectrum where it gives one."""
    if material.physical is not None:
        return mitsuba_dict(material.physical)
    if max(material.ks) == 0.0:
        return {"type": "diffuse", "reflectance": kd_spec(material, spectral=spectral)}
    return {
        "type": "roughplastic",
        "distribution": "ggx",
        "alpha": ggx_alpha(material.shininess),
        "int_ior": 1.5,
        "diffuse_reflectance": kd_spec(material, spectral=spectral),
    }


def kd_spec(material: Material, *, spectral: bool = False) -> dict:
    """kd as a Mitsuba texture: its texture plugin where kd is textured, else an
    RGB (its spectrum in a spectral compile where the scene file gives one)."""
    if material.textured:
        return texture_plugin(material.kd_texture)
    return colour_spec(material.kd, material.spectra.get("kd"), spectral)


def colour_spec(rgb, spectrum, spectral: bool) -> dict:
    """A colour as Mitsuba takes it: the scene file's spectrum in a spectral
    compile (rung R4, :func:`compare.scene.spectra.mitsuba_spectrum`), else
    its RGB (a spectrum's one RGB meaning)."""
    if spectral and spectrum is not None:
        return mitsuba_spectrum(spectrum)
    return _rgb_spec(rgb)


def _rgb_spec(value):
    if isinstance(value, (int, float)):
        value = (float(value),) * 3
    return {"type": "rgb", "value": [float(v) for v in value]}


def dielectric_bsdf(material: Material) -> dict:
    """The transmitting part of a transparent material in rungs R2T and R3:
    a smooth or GGX-rough dielectric (module docstring), int_ior = ``ior``, ext_ior = 1."""
    alpha = ggx_alpha(material.shininess)
    out = {"type": "dielectric", "int_ior": float(material.ior), "ext_ior": 1.0}
    if alpha >= SMOOTH_ALPHA:
        out |= {"type": "roughdielectric", "distribution": "ggx", "alpha": alpha}
    return out


def _bsdf(material: Material, mode: str, spectral: bool = False) -> dict:
    if mode in ("phong", "dielectric"):
        from compare.shading.bsdf import register  # noqa: PLC0415 - shading.bsdf loads Mitsuba at import (~0.3 s); every command's parser loads this module

        inner = {
            "type": register(),
            "kd": kd_spec(material),
            "ks": _rgb_spec(material.conserving_ks),
            "shininess": float(material.shininess),
        }
    elif mode == "diffuse":
        inner = {"type": "diffuse", "reflectance": kd_spec(material)}
    else:
        inner = physical_bsdf(material, spectral=spectral)
        if material.physical is not None and not material.twosided:
            return inner  # the user's own BSDF, exactly as they wrote it
    if material.one_sided:
        return inner  # one-sided as R3's BSDF (module docstring); never transparent
    opaque = {"type": "twosided", "bsdf": inner}
    if not material.transparent:
        return opaque
    if mode in ("phong", "diffuse"):
        return {"type": "mask", "opacity": 1.0 - float(material.transmission), "bsdf": opaque}
    return {
        "type": "blendbsdf",
        "weight": float(material.transmission),
        "bsdf_0": opaque,
        "bsdf_1": dielectric_bsdf(material),
    }


_BLACK = {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.0, 0.0, 0.0]}}


def _size_matrix(shape: Shape) -> np.ndarray | None:
    """The matrix of a shape's own size parameters (sphere: center and radius;
    rectangle, disk, cube: their size), applied before its transform; None
    for a shape without them."""
    p = shape.params
    if shape.type == "sphere":
        s = np.diag([p["radius"]] * 3 + [1.0])
        s[:3, 3] = p["center"]
        return s
    if shape.type == "rectangle":
        return np.diag([p["size"][0] / 2, p["size"][1] / 2, 1.0, 1.0])
    if shape.type == "disk":
        return np.diag([p["radius"], p["radius"], 1.0, 1.0])
    if shape.type == "cube":
        return np.diag([p["size"] / 2] * 3 + [1.0])
    return None


def _object_matrix(shape: Shape) -> np.ndarray:
    """Object-to-world matrix including the shape's own size parameters."""
    size = _size_matrix(shape)
    return shape.to_world() if size is None else shape.to_world() @ size


def _transform4f(mi, t):
    """A ``ScalarTransform4d``'s matrix and inverse transpose, each rounded to
    float32 once, as ``mi.ScalarTransform4f`` (what Mitsuba's XML parser does)."""
    import drjit as dr  # noqa: PLC0415 - drjit loads only after backend.mitsuba() has set libLLVM's path

    matrix = np.asarray(t.matrix, dtype=np.float64).reshape(4, 4)
    inverse_transpose = np.asarray(t.inverse_transpose, dtype=np.float64).reshape(4, 4)
    return mi.ScalarTransform4f(
        dr.scalar.Matrix4f(matrix.astype(np.float32).tolist()),
        dr.scalar.Matrix4f(inverse_transpose.astype(np.float32).tolist()),
    )


def _look_at(mi, *, origin, target, up):
    """``look_at`` in double precision, rounded once (as an XML ``<lookat>``)."""
    return _transform4f(
        mi,
        mi.ScalarTransform4d().look_at(
            origin=[float(x) for x in origin],
            target=[float(x) for x in target],
            up=[float(x) for x in up],
        ),
    )


def shape_transform(mi, shape: Shape):
    """``mi.ScalarTransform4f`` of a shape's object-to-world transform, built
    as Mitsuba's XML parser builds a ``<transform>``: each step a
    ``ScalarTransform4d`` (matrix and inverse transpose in double precision,
    a rotation's inverse its transpose), composed in order, then the shape's
    size, and both matrices rounded to float32 once. A transform read from
    an XML file then becomes the very float32 matrix and inverse that
    Mitsuba builds, signed zeros included (they choose the tangent frame
    ``coordinate_system`` makes for a normal); ``ScalarTransform4f(matrix)``
    would invert the rounded matrix in float32 instead."""
    t = mi.ScalarTransform4d()
    for op, value in shape.transform:
        if op == "translate":
            step = mi.ScalarTransform4d().translate([float(v) for v in value])
        elif op == "scale":
            v = value if isinstance(value, (list, tuple)) else [value] * 3
            step = mi.ScalarTransform4d().scale([float(x) for x in v])
        elif op == "rotate":
            # A rotation about the axis's direction, as the scene model means it
            # (compare.scene.model.rotation_matrix): Mitsuba's rotate() does not
            # normalise the axis (0 0 2 at 90 degrees scales x and y by 2, z by
            # 4). A unit axis is passed as given, keeping an XML file's bits.
            axis = np.asarray(value["axis"], dtype=np.float64)
            norm = float(np.linalg.norm(axis))
            if norm != 1.0:
                axis = axis / norm
            step = mi.ScalarTransform4d().rotate(
                axis=[float(a) for a in axis], angle=float(value["angle"])
            )
        else:  # "matrix" (the schema allows no other)
            step = mi.ScalarTransform4d(np.asarray(value, dtype=np.float64).reshape(4, 4).tolist())
        t = step @ t
    size = _size_matrix(shape)
    if size is not None and not np.array_equal(size, np.eye(4)):  # Mitsuba's own shapes: none
        t = t @ mi.ScalarTransform4d(size.tolist())
    return _transform4f(mi, t)


def _shape_dict(mi, shape: Shape, matrix=None, key: str = "") -> dict:
    """The Mitsuba dict of ``shape``; ``matrix``: another object-to-world
    matrix than the shape's own (an R0 proxy's)."""
    own = matrix is None
    matrix = _object_matrix(shape) if own else matrix
    if own and shape.type == "sphere" and not shape.transform:
        # Mitsuba's sphere builds its transform from center and radius itself
        # (in float32): given them, it is the sphere an XML file makes.
        p = shape.params
        return {
            "type": "sphere",
            "center": [float(c) for c in p["center"]],
            "radius": float(p["radius"]),
        }
    to_world = shape_transform(mi, shape) if own else mi.ScalarTransform4f(matrix.tolist())
    if shape.type == "mesh" and "arrays" in shape.params:
        return {"__mesh__": _array_mesh(mi, shape, matrix, key)}
    if shape.type == "mesh":
        kind = "obj" if shape.params["file"].lower().endswith(".obj") else "ply"
        return {
            "type": kind,
            "filename": shape.params["file"],
            "to_world": to_world,
            "face_normals": bool(shape.params.get("face_normals", False)),
        }
    if shape.type == "cylinder":
        p = shape.params
        return {
            "type": "cylinder",
            "to_world": to_world,
            "radius": float(p["radius"]),
            "p0": [float(x) for x in p["p0"]],
            "p1": [float(x) for x in p["p1"]],
        }
    return {"type": shape.type, "to_world": to_world}


def _array_mesh(mi, shape: Shape, matrix, key: str):
    """An importer's in-memory mesh (``params["arrays"]``) as a Mitsuba mesh
    named ``key``: vertices moved to world space by ``matrix`` (normals by its
    inverse transpose), its normals dropped with ``face_normals``. The BSDF and
    emitter are attached by :func:`_instantiate`."""
    a = shape.params["arrays"]
    pos = np.asarray(a.positions, dtype=np.float64) @ matrix[:3, :3].T + matrix[:3, 3]
    normals = None
    if a.normals is not None and not shape.params.get("face_normals", False):
        normals = np.asarray(a.normals, dtype=np.float64) @ np.linalg.inv(matrix[:3, :3])
        normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-30)
    return {
        "key": key,
        "positions": pos.astype(np.float32),
        "indices": np.asarray(a.indices, dtype=np.uint32),
        "normals": normals,
        "uvs": None if a.uvs is None else np.asarray(a.uvs, dtype=np.float32),
    }


def _instantiate(mi, entry: dict):
    """A scene-dict entry made into a Mitsuba object where it is an in-memory
    mesh (``{"__mesh__": ..., "bsdf": ..., "emitter": ...}``), else unchanged."""
    if "__mesh__" not in entry:
        return entry
    m = entry["__mesh__"]
    props = mi.Properties()
    if "bsdf" in entry:
        props["bsdf"] = mi.load_dict(entry["bsdf"])
    if "emitter" in entry:
        props["emitter"] = mi.load_dict(entry["emitter"])
    mesh = mi.Mesh(
        m["key"],
        len(m["positions"]),
        len(m["indices"]),
        props=props,
        has_vertex_normals=m["normals"] is not None,
        has_vertex_texcoords=m["uvs"] is not None,
    )
    params = mi.traverse(mesh)
    params["vertex_positions"] = mi.Float(m["positions"].ravel())
    params["faces"] = mi.UInt32(m["indices"].ravel())
    if m["normals"] is not None:
        params["vertex_normals"] = mi.Float(m["normals"].astype(np.float32).ravel())
    if m["uvs"] is not None:
        params["vertex_texcoords"] = mi.Float(m["uvs"].ravel())
    params.update()
    return mesh


def _center_proxy(mi, light, matrix) -> dict:
    """R0's stand-in for an area light. Flat: a tiny emitter, the light shrunk
    by CENTER_SHRINK about its centroid, nudged along its normal, radiance
    raised by 1 / k^2 (same power). Sphere: a point emitter of intensity
    Le pi R^2 at the centre (a tiny sphere would be too small for Mitsuba's
    cone sampling of spheres, and its own shell would hide it)."""
    geo = emitter_geometry(light.shape)
    if geo.kind == "sphere":
        return {
            "type": "point",
            "position": [float(x) for x in geo.centroid],
            "intensity": _rgb_spec([c * math.pi * geo.radius**2 for c in light.radiance]),
        }
    k = CENTER_SHRINK
    shrink = np.eye(4)
    shrink[:3, :3] *= k
    shrink[:3, 3] = center_point(geo) - k * geo.centroid
    d = _shape_dict(mi, light.shape, shrink @ matrix)
    d["emitter"] = {"type": "area", "radiance": _rgb_spec([c / k**2 for c in light.radiance])}
    d["bsdf"] = _BLACK
    return d


def _lobe_proxies(mi, light) -> list:
    """R0's stand-ins for a triangle emitter's ``center`` lobes
    (:func:`compare.scene.emitters.center_lobes`): per lobe (n_g, A_g) a tiny
    square of area CENTER_SHRINK^2 A_g at the lobe's point, facing n_g, of
    radiance Le / CENTER_SHRINK^2 (the lobe's power)."""
    geo = emitter_geometry(light.shape)
    out = []
    for position, normal, area in center_lobes(geo):
        side = CENTER_SHRINK * math.sqrt(area)
        up = [0.0, 1.0, 0.0] if abs(normal[1]) < 0.9 else [1.0, 0.0, 0.0]
        frame = np.asarray(
            mi.ScalarTransform4f()
            .look_at(
                origin=[float(x) for x in position],
                target=[float(x) for x in position + normal],
                up=up,
            )
            .matrix,
            dtype=np.float64,
        )
        matrix = frame @ np.diag([side / 2, side / 2, 1.0, 1.0])
        out.append(
            {
                "type": "rectangle",
                "to_world": mi.ScalarTransform4f(matrix.tolist()),
                "bsdf": _BLACK,
                "emitter": {
                    "type": "area",
                    "radiance": _rgb_spec([c / CENTER_SHRINK**2 for c in light.radiance]),
                },
            }
        )
    return out


def own_shells(scene: Scene) -> dict:
    """{R0 proxy emitter id: the id of its triangle emitter's black original}: a
    ``center`` compile's lobe proxies sit inside (or on) their mesh, whose own
    shell must not shadow them (:mod:`compare.render.matched`)."""
    out = {}
    for i, light in enumerate(scene.lights):
        if light.type == "area" and light.shape.type in TRIANGLE_EMITTERS:
            for j in range(len(emitter_geometry(light.shape).lobes)):
                out[f"light_{i:03d}{CENTER_SUFFIX}{j:02d}"] = f"light_{i:03d}"
    return out


def spot_emitter(mi, light, spectral: bool = False) -> dict:
    """Mitsuba's own ``spot`` for a :class:`~compare.scene.model.SpotLight`.

    Mitsuba's spot sits at the origin of its ``to_world`` and points along
    its +z; ``look_at(position, position + direction, up)`` maps +z to the
    axis (``up`` is any vector off the axis: the profile is symmetric about
    it). Mitsuba always renders its own profile (the scene's ``falloff`` is
    the Phong renderer's choice) and the inverse square (``attenuation`` is
    Phong's only)."""
    pos = np.asarray(light.position, dtype=np.float64)
    axis = np.asarray(light.direction, dtype=np.float64)
    up = [0.0, 1.0, 0.0] if abs(axis[1]) < 0.9 else [1.0, 0.0, 0.0]
    to_world = _look_at(mi, origin=pos.tolist(), target=(pos + axis).tolist(), up=up)
    return {
        "type": "spot",
        "to_world": to_world,
        "intensity": colour_spec(light.intensity, light.spectrum, spectral),
        "cutoff_angle": float(light.cutoff_angle),
        "beam_width": float(light.beam_width),
    }


def compile_scene(
    scene: Scene, *, materials: str = "phong", area_lights: str = "area", spectral: bool = False
) -> CompiledScene:
    """Build the Mitsuba scene for ``scene`` (module docstring for the modes).

    The sensor is a perspective camera with the scene's film (box filter,
    float32 RGB); integrators are given at render time
    (:func:`compare.render.passes.run_moment`). Raises ``ValueError`` for
    an unknown mode.
    """
    resolve(MATERIAL_MODES, materials, what="materials")
    resolve(AREA_LIGHT_MODES, area_lights, what="area_lights")
    mi = backend.mitsuba()
    cam = scene.camera
    d = {
        "type": "scene",
        "sensor": {
            "type": "perspective",
            "fov": cam.fov,
            "fov_axis": cam.fov_axis,
            "to_world": _look_at(mi, origin=cam.origin, target=cam.target, up=cam.up),
            "sampler": {"type": "independent", "sample_count": scene.render.spp},
            "film": {
                "type": "hdrfilm",
                "width": cam.width,
                "height": cam.height,
                "rfilter": {"type": "box"},
                "pixel_format": "rgb",
                "component_format": "float32",
            },
        },
    }
    meta = {}
    bsdfs = {}
    for i, shape in enumerate(scene.shapes):
        key = f"shape_{i:03d}"
        if shape.material not in bsdfs:
            bsdfs[shape.material] = _bsdf(scene.materials[shape.material], materials, spectral)
        d[key] = _shape_dict(mi, shape, key=key) | {"bsdf": bsdfs[shape.material]}
        meta[key] = ("surface", i, scene.materials[shape.material], None)
    for i, light in enumerate(scene.lights):
        key = f"light_{i:03d}"
        if light.type == "point":
            d[key] = {
                "type": "point",
                "position": list(light.position),
                "intensity": colour_spec(light.intensity, light.spectrum, spectral),
            }
        elif light.type == "spot":
            d[key] = spot_emitter(mi, light, spectral)
        elif light.type == "directional":
            d[key] = {
                "type": "directional",
                "direction": list(light.direction),
                "irradiance": colour_spec(light.irradiance, light.spectrum, spectral),
            }
        elif light.type == "area":
            matrix = _object_matrix(light.shape)
            if area_lights == "area":
                d[key] = _shape_dict(mi, light.shape, key=key) | {
                    "bsdf": _BLACK,
                    "emitter": {
                        "type": "area",
                        "radiance": colour_spec(light.radiance, light.spectrum, spectral),
                    },
                }
                meta[key] = ("emitter", i, None, light.radiance)
            else:
                d[key] = _shape_dict(mi, light.shape, key=key) | {"bsdf": _BLACK}
                meta[key] = ("proxy", i, None, None)
                if light.shape.type in TRIANGLE_EMITTERS:
                    for j, proxy in enumerate(_lobe_proxies(mi, light)):
                        d[f"{key}{CENTER_SUFFIX}{j:02d}"] = proxy
                        meta[f"{key}{CENTER_SUFFIX}{j:02d}"] = ("proxy", i, None, light.radiance)
                    continue
                d[key + CENTER_SUFFIX] = _center_proxy(mi, light, matrix)
                if light.shape.type != "sphere":
                    meta[key + CENTER_SUFFIX] = ("proxy", i, None, light.radiance)
        elif light.type == "constant" and area_lights == "area":
            # R1-R4 light with the environment as Mitsuba's emitter; the center
            # compile (R0, R0E) has none: R0E's matched integrator lights with it
            # itself (sky_light), R0 not at all (the Phong side's ambient)
            d[key] = {
                "type": "constant",
                "radiance": colour_spec(light.radiance, light.spectrum, spectral),
            }
        elif light.type == "envmap":
            # Every compile has the map itself, so that a ray that misses sees it
            # in every render; R1-R4 light with it (Mitsuba's importance-sampled
            # envmap), R0E's matched integrator samples it itself, R0 skips it
            # (compare.render.matched). The center compile (R0, R0E) also has
            # its median-cut lights: R0 lights with them, as the Phong
            # renderer's chain variants do (docs/design.md#environment-maps).
            d[key] = envmap_emitter(mi, light)
            if area_lights == "center":
                for j, source in enumerate(environment_lights(light)):
                    d[f"{key}{ENVMAP_LIGHT_SUFFIX}{j:02d}"] = {
                        "type": "directional",
                        "direction": list(source.direction),
                        "irradiance": colour_spec(source.irradiance, None, spectral),
                    }
        # ambient lights have no Mitsuba counterpart: ambient is Phong's stand-in
        # for the indirect light that the path tracer computes.
    d = {k: _instantiate(mi, v) if isinstance(v, dict) else v for k, v in d.items()}
    mi_scene = mi.load_dict(d, optimize=False)

    import drjit as dr  # noqa: PLC0415 - drjit loads only after backend.mitsuba() has set libLLVM's path

    records = {}
    for position, shape in enumerate(mi_scene.shapes()):
        # Scalar variants have no shape pointers to gather with (and no Phong
        # renderer): number the records in load order there.
        sid = (
            int(dr.reinterpret_array(mi.UInt32, mi.ShapePtr(shape))[0])
            if hasattr(mi, "ShapePtr")
            else position + 1
        )
        role, index, material, radiance = meta[shape.id()]
        records[sid] = ShapeRecord(sid, shape.id(), role, index, material, radiance)
    return CompiledScene(scene, mi_scene, records, materials, area_lights)


def sphere_shells(scene: Scene) -> dict:
    """{Mitsuba emitter id: shell radius R} of the sphere lights' point
    emitters in a ``center`` compile: their shadow rays stop at the shell."""
    out = {}
    for i, light in enumerate(scene.lights):
        if light.type == "area" and light.shape.type == "sphere":
            out[f"light_{i:03d}{CENTER_SUFFIX}"] = float(emitter_geometry(light.shape).radius)
    return out
