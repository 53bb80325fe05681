"""The Phong renderer as a Mitsuba integrator (``lc_phong_renderer``).

A ``mi.SamplingIntegrator`` in the pattern of Mitsuba's own Python
integrators (``direct_py``): Mitsuba's sensor, sampler and film make the
camera rays and accumulate the samples; :meth:`PhongIntegrator.sample` holds
only the shading of one wavefront of camera rays. What it shades and how is
in :mod:`compare.render.phong` (options, lights) and :mod:`compare.shading`
(the formulas, through a :class:`~compare.shading.model.ShadingModel`).

One integrator renders several variants at once: per camera ray it
intersects the scene once, casts each light's shadow ray once (shared by
every variant with hard shadows that uses that light), evaluates each
distinct illumination model once per light. The first variant is the
integrator's own colour (``moment`` adds its XYZ moments); every further
variant's colour is written as AOVs ``<key>.R/G/B`` plus its CIE XYZ
``<key>.X/Y/Z`` (Mitsuba's ``srgb_to_xyz``, as ``moment`` converts its nested
colour), so that ``moment`` returns per-pixel first and second moments of
each variant. The masks of :data:`compare.render.phong.MASKS` are further
AOVs of the same pass.

Shading modes (:class:`~compare.render.phong.PhongOptions` ``shading``):
``phong`` variants shade the hit with its interpolated shading normal,
``flat`` variants the same hit with its face normal ``si.n``, ``gouraud``
variants the hit triangle's three vertices (:func:`_vertex_hits`, buffers
from :func:`_mesh_tables`), interpolated with the hit's barycentrics; off
scene meshes ``gouraud`` is ``phong``. Each mode group shares the camera
ray; shadow rays are shared within a group.

Shape lookups: ``dr.reinterpret_array(mi.UInt32, si.shape)`` is the per-load
shape id that indexes the material tables of the
:class:`~compare.render.compile.CompiledScene`
(docs/design.md#loading-keeps-every-shape); the tables are
built in :meth:`PhongIntegrator.bind` for that one load.

Importing this module sets Mitsuba up (through :mod:`compare.backend`).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import numpy as np

from compare.backend import mitsuba, register_plugin
from compare.render.compile import kd_spec
from compare.render import phong_options
from compare.render.phong_options import (
    MASKS,
    DirectionalSource,
    Spot,
    area_sources,
    environment_sources,
    scene_sources,
)
from compare.render.rays import continue_ray
from compare.render.rays import transmittance as through_surfaces
from compare.scene.emitters import TRIANGLE_EMITTERS, parse_strategy
from compare.shading.model import TRUE
from compare.shading.phong import refract

__all__ = ["PhongIntegrator", "PLUGIN_NAME"]

PLUGIN_NAME = "lc_phong_renderer"

mi = mitsuba()
import drjit as dr  # noqa: E402  (after the backend has set the variant)


@dataclass(frozen=True)
class _Variant:
    """One image of the pass: ``key`` (its AOV prefix), the model, shadows,
    area-light strategy, and the ambient Ia (r, g, b) it adds."""

    key: str
    model: str
    shadows: str
    strategy: str
    ia: tuple
    shading: str = "phong"
    transparency: str = "alpha"
    transparent_shadows: str = "scaled"
    depth: int = phong_options.TRANSPARENCY_DEPTH
    environment: str = "ambient"  # how an environment map lights it (PhongOptions.environment)

    @property
    def has_ambient(self) -> bool:
        return any(c != 0.0 for c in self.ia)

    @property
    def scaled_shadows(self) -> bool:
        """Hard shadows that a transparent surface scales by its kt (never in
        ``opaque`` mode, where every surface is opaque)."""
        return (
            self.shadows == "hard"
            and self.transparent_shadows == "scaled"
            and self.transparency != "opaque"
        )


@dataclass(frozen=True)
class _Setup:
    """Everything the kernel reads, fixed for one compiled scene."""

    variants: tuple
    masks: tuple
    fixed: tuple  # the scene's point and directional lights
    area: dict  # strategy -> tuple of PointSource
    visibility_strategy: str | None
    shading: object
    tables: dict
    need_ka: bool
    need_conserving: bool
    aov_names: tuple
    meshes: dict | None = None  # Gouraud's vertex buffers (:func:`_mesh_tables`), None if unused
    transparent: bool = False  # some surface has kt > 0 (tables["kt"], tables["ior"] are set)
    owners: dict | None = None  # scene light index -> shape id of a triangle emitter
    sky: tuple | None = None  # the constant lights' summed radiance, seen by rays that miss
    sees_map: bool = False  # rays that miss see the environment map (Mitsuba's envmap emitter)
    environment: dict | None = None  # lights:N strategy -> its median-cut DirectionalSources
    ibl: dict | None = None  # the ibl stand-in's kernel data (:func:`_ibl_tables`), None if unused
    textures: tuple = ()  # (texture plugin, its ka too) per kd texture, index in tables["texture"]
    glass: object = None  # a Mitsuba scene of the transparent surfaces alone (:func:`_glass_scene`)


def _same_image(v: _Variant, scene, meshes: bool, transparent: bool) -> tuple:
    """What makes variant ``v``'s image in ``scene``: two variants with the same
    tuple compute the same values bit for bit. The area-light strategy matters
    only with area lights, Gouraud shading only on meshes (elsewhere it is
    ``phong``), the transparency options only with transparent surfaces."""
    strategy = v.strategy if scene.lights_of("area") else "center"
    shading = "phong" if v.shading == "gouraud" and not meshes else v.shading
    see_through = (v.transparency, v.transparent_shadows, v.depth) if transparent else ("opaque",)
    environment = v.environment if scene.lights_of("envmap") else "ambient"
    return (v.model, v.shadows, strategy, v.ia, shading, see_through, environment)


def _textures(compiled) -> tuple:
    """The scene's kd textures as Mitsuba texture objects, one per textured
    material, and the per-shape-id table of which one a shape uses (-1:
    none), as (textures, table or None). ``textures[k]`` is (texture, ka_too)."""
    size = max(compiled.records, default=0) + 1
    index = np.full(size, -1, dtype=np.int32)
    found = {}
    for sid, rec in compiled.records.items():
        m = rec.material
        if rec.role == "surface" and m is not None and m.textured:
            if m.name not in found:
                found[m.name] = (len(found), mi.load_dict(kd_spec(m)), m.ka_texture)
            index[sid] = found[m.name][0]
    textures = tuple((tex, ka) for _, tex, ka in sorted(found.values(), key=lambda t: t[0]))
    return textures, (mi.Int32(index) if textures else None)


def _glass_scene(compiled, kt):
    """A Mitsuba scene of the compiled scene's transparent surfaces alone (kt > 0,
    ``kt`` the per-shape-id table), None when there are none: the shadow rays
    that the whole scene blocks ask it whether a transparent surface is in their
    way at all. It holds the compiled scene's own shape objects (the same shape
    ids; each keyed by its own id, which loading sets again)."""
    shapes = {shape.id(): shape for shape in compiled.mi_scene.shapes()}
    clear = {
        rec.key: shapes[rec.key]
        for sid, rec in compiled.records.items()
        if rec.role == "surface" and kt[sid] > 0.0
    }
    return mi.load_dict({"type": "scene", **clear}) if clear else None


def _tables(compiled, *, need_conserving: bool) -> dict:
    """Per-shape-id tables as flat Dr.Jit arrays; ``radiance`` / ``surface`` are
    None when the scene has no emitter shape / nothing but surfaces, ``kt`` /
    ``ior`` None when no surface is transparent."""
    surface = np.zeros(max(compiled.records, default=0) + 1, dtype=bool)
    for sid, rec in compiled.records.items():
        surface[sid] = rec.role == "surface"
    radiance = compiled.table("radiance")
    only_surfaces = all(rec.role == "surface" for rec in compiled.records.values())
    kt = compiled.table("transmission")
    one_sided = compiled.table("one_sided") > 0.0
    return {
        "one_sided": mi.Bool(one_sided) if one_sided.any() else None,
        "kt": mi.Float(kt) if kt.any() else None,
        "ior": mi.Float(compiled.table("ior", default=1.0)) if kt.any() else None,
        "kd": mi.Float(compiled.table("kd").ravel()),
        "ks": mi.Float(compiled.table("ks").ravel()),
        "ks_conserving": (
            mi.Float(compiled.table("conserving_ks").ravel()) if need_conserving else None
        ),
        "ka": mi.Float(compiled.table("ka").ravel()),
        "shininess": mi.Float(compiled.table("shininess")),
        "radiance": mi.Float(radiance.ravel()) if radiance.any() else None,
        "surface": None if only_surfaces else mi.Bool(surface),
    }


def _ibl_tables(compiled) -> dict:
    """The ``ibl`` stand-in's kernel data for the scene's environment map: its
    world-space irradiance forms (3 x 4 x 4 Python floats), its prefiltered
    maps for the exponents of the scene's surfaces (one flat Float array of
    (E, rows, columns, 3)), the world -> map rotation, and per shape id the
    index of its exponent's map (:func:`compare.render.environment.image_based_light`)."""
    from compare.render.environment import image_based_light  # noqa: PLC0415 - with the renderer only

    (light,) = compiled.scene.lights_of("envmap")  # the loader allows one environment
    shininess = compiled.table("shininess")
    ks = compiled.table("ks")
    glossy = [
        sid
        for sid, rec in compiled.records.items()
        if rec.role == "surface" and float(ks[sid].max()) > 0.0
    ]
    data = image_based_light(light, [float(shininess[sid]) for sid in glossy])
    index = np.zeros(shininess.shape[0], dtype=np.uint32)  # ks = 0 elsewhere: any map
    for sid in glossy:
        index[sid] = data.exponents.index(float(shininess[sid]))
    return {
        "irradiance": [[[float(x) for x in row] for row in m] for m in data.irradiance],
        "maps": mi.Float(np.ascontiguousarray(data.maps, dtype=np.float32).ravel()),
        "rows": int(data.maps.shape[1]),
        "columns": int(data.maps.shape[2]),
        "to_map": [[float(x) for x in row] for row in data.to_map],
        "index": mi.UInt32(index),
    }


def _lat_long_bilinear(maps, which, rows: int, columns: int, d):
    """Bilinear lookup of lat-long maps stored flat as (E, rows, columns, 3), map
    ``which`` (UInt32 per lane), at unit directions ``d`` (three Floats, the
    map's frame), in Mitsuba's ``envmap`` convention as
    :func:`compare.shading.environment.sample_prefiltered` reads it: u =
    atan2(x, -z) / (2 pi) periodic with texel-centred columns, v = acos(y) / pi
    with row j at v = j / (rows - 1), clamped."""
    u = dr.atan2(d[0], -d[2]) * (0.5 / math.pi)
    u = u - dr.floor(u)
    v = dr.safe_acos(dr.clip(d[1], -1.0, 1.0)) * (1.0 / math.pi)
    x = u * columns - 0.5
    y = dr.clip(v, 0.0, 1.0) * (rows - 1)
    x0 = dr.floor(x)
    fx = x - x0
    i0 = mi.UInt32(mi.Int32(x0) + columns) % columns
    i1 = (i0 + 1) % columns
    j0 = dr.minimum(mi.UInt32(dr.floor(y)), rows - 2)
    fy = y - mi.Float(j0)
    base = which * (rows * columns)

    def texel(j, i):
        return dr.gather(mi.Color3f, maps, base + j * columns + i)

    top = texel(j0, i0) * (1.0 - fx) + texel(j0, i1) * fx
    bottom = texel(j0 + 1, i0) * (1.0 - fx) + texel(j0 + 1, i1) * fx
    return top * (1.0 - fy) + bottom * fy


def _mesh_tables(compiled) -> dict | None:
    """The scene meshes' triangles as flat Dr.Jit buffers for Gouraud shading,
    None when the scene has no mesh shape.

    ``positions`` / ``normals``: every mesh's world-space vertex positions (m)
    and unit vertex normals, concatenated (3 floats a vertex); ``faces``: 3
    indices a triangle into those buffers (each mesh's indices offset by its
    first vertex); per shape id: ``face_offset`` (the shape's first triangle
    in ``faces``), ``is_mesh`` (a scene ``mesh`` shape: Mitsuba's cube is a
    mesh too but shades as ``phong``) and ``vertex_normals`` (False where the
    mesh has none, ``face_normals = true``: its vertices then take the face
    normal ``si.n``)."""
    size = max(compiled.records, default=0) + 1
    face_offset = np.zeros(size, dtype=np.uint32)
    is_mesh = np.zeros(size, dtype=bool)
    has_vn = np.zeros(size, dtype=bool)
    positions, normals, faces = [], [], []
    vertices = triangles = 0
    by_id = {shape.id(): shape for shape in compiled.mi_scene.shapes()}
    for sid, rec in compiled.records.items():
        if rec.role != "surface" or compiled.scene.shapes[rec.index].type != "mesh":
            continue
        params = mi.traverse(by_id[rec.key])
        pos = np.asarray(params["vertex_positions"], dtype=np.float32).reshape(-1, 3)
        fac = np.asarray(params["faces"], dtype=np.uint32).reshape(-1, 3)
        vn = (
            np.asarray(params["vertex_normals"], dtype=np.float32).reshape(-1, 3)
            if "vertex_normals" in params
            else np.zeros((0, 3), np.float32)
        )
        has_vn[sid] = len(vn) == len(pos)
        if not has_vn[sid]:
            vn = np.zeros_like(pos)
        is_mesh[sid] = True
        face_offset[sid] = triangles
        positions.append(pos)
        normals.append(vn)
        faces.append(fac + vertices)
        vertices += len(pos)
        triangles += len(fac)
    if not positions:
        return None
    return {
        "positions": mi.Float(np.concatenate(positions).ravel()),
        "normals": mi.Float(np.concatenate(normals).ravel()),
        "faces": mi.UInt32(np.concatenate(faces).ravel()),
        "face_offset": mi.UInt32(face_offset),
        "is_mesh": mi.Bool(is_mesh),
        "vertex_normals": mi.Bool(has_vn),
    }


def _barycentric(p, p0, p1, p2):
    """Barycentric coordinates (b0, b1, b2) of ``p`` in the triangle p0 p1 p2
    (all world, m): p = b0 p0 + b1 p1 + b2 p2 for p in the triangle's plane,
    solved by Cramer's rule on the edges e1 = p1 - p0, e2 = p2 - p0; clamped
    to [0, 1] and renormalised so that they sum to 1 despite float error."""
    e1, e2, d = p1 - p0, p2 - p0, p - p0
    d00, d01, d11 = dr.dot(e1, e1), dr.dot(e1, e2), dr.dot(e2, e2)
    d20, d21 = dr.dot(d, e1), dr.dot(d, e2)
    denom = d00 * d11 - d01 * d01
    inv = dr.select(denom > 0.0, dr.rcp(denom), 0.0)
    b1 = dr.clip((d11 * d20 - d01 * d21) * inv, 0.0, 1.0)
    b2 = dr.clip((d00 * d21 - d01 * d20) * inv, 0.0, 1.0)
    b0 = dr.maximum(1.0 - b1 - b2, 0.0)
    total = b0 + b1 + b2
    return b0 / total, b1 / total, b2 / total


def _flat_hit(hit):
    """``hit`` with the geometric (face) normal si.n, flipped toward the eye."""
    out = copy.copy(hit)
    ng = mi.Vector3f(hit.si.n)
    out.n = dr.select(dr.dot(ng, hit.v) > 0.0, ng, -ng)
    return out


def _vertex_hits(hit, ray, meshes):
    """Gouraud: ``vertex(k)``, vertex k of the hit triangle as a hit of its own
    (k 0, 1, 2: a Python int or a mi.UInt32), the hit's barycentrics
    (b0, b1, b2) and whether it is on a mesh.

    Vertex k: p = its position (world, m), n = its vertex normal flipped to the
    side the eye sees at the hit (the face normal where the mesh has none),
    v = (o - p) / |o - p| toward the camera ray's origin o; its shadow rays
    leave from p, offset by ``spawn_ray``'s epsilon along the triangle's face
    normal as the hit's own are (so that at a vertex Gouraud is Phong, shadow
    terminator included). Material and ``surface`` are the hit's."""
    si = hit.si
    sid = dr.reinterpret_array(mi.UInt32, si.shape)
    on_mesh = si.is_valid() & dr.gather(mi.Bool, meshes["is_mesh"], sid)
    has_vn = dr.gather(mi.Bool, meshes["vertex_normals"], sid, on_mesh)
    face = dr.gather(mi.UInt32, meshes["face_offset"], sid, on_mesh) + si.prim_index
    ng = mi.Vector3f(si.n)

    def index(k):
        return dr.gather(mi.UInt32, meshes["faces"], face * 3 + k, on_mesh)

    def vertex(k):
        idx = index(k)
        p = dr.gather(mi.Point3f, meshes["positions"], idx, on_mesh)
        n = dr.select(
            has_vn, dr.normalize(dr.gather(mi.Vector3f, meshes["normals"], idx, on_mesh)), ng
        )
        n = dr.select(hit.front, n, -n)  # the side the eye sees, as the hit's own normal
        v = dr.normalize(ray.o - p)
        vsi = dr.zeros(mi.SurfaceInteraction3f, dr.width(si.p))
        vsi.p = dr.select(on_mesh, p, si.p)
        vsi.n = si.n  # shadow rays offset along the triangle's face normal, as the hit's
        vsi.time = si.time
        vsi.wavelengths = si.wavelengths
        vh = copy.copy(hit)
        vh.si, vh.p, vh.n, vh.v = (
            vsi,
            vsi.p,
            dr.select(on_mesh, n, hit.n),
            dr.select(on_mesh, v, hit.v),
        )
        vh.surface = hit.surface & on_mesh
        return vh

    points = [dr.gather(mi.Point3f, meshes["positions"], index(k), on_mesh) for k in range(3)]
    return vertex, _barycentric(si.p, *points), on_mesh


class _Hit:
    """What the shading of one surface hit needs (Dr.Jit values, world space)."""

    def __init__(self, si, ray, tables, *, need_ka, need_conserving, textures=()):
        self.si = si
        self.p = si.p  # hit point, world
        self.v = -ray.d  # toward the eye, unit
        n = si.sh_frame.n  # shading normal, world
        self.front = dr.dot(n, self.v) > 0.0  # the viewer sees the front face
        self.n = dr.select(self.front, n, -n)  # two-sided: flipped toward the eye
        sid = dr.reinterpret_array(mi.UInt32, si.shape)
        self.sid = sid
        self.kd = dr.gather(mi.Color3f, tables["kd"], sid)
        self.ks = dr.gather(mi.Color3f, tables["ks"], sid)
        self.ks_conserving = (
            dr.gather(mi.Color3f, tables["ks_conserving"], sid) if need_conserving else None
        )
        self.shininess = dr.gather(mi.Float, tables["shininess"], sid)
        self.ka = dr.gather(mi.Color3f, tables["ka"], sid) if need_ka else None
        self.radiance = (
            dr.gather(mi.Color3f, tables["radiance"], sid)
            if tables["radiance"] is not None
            else None
        )
        self.surface = si.is_valid()
        if tables["surface"] is not None:
            self.surface &= dr.gather(mi.Bool, tables["surface"], sid)
        if textures:  # kd(uv) through Mitsuba's texture plugins
            which = dr.gather(mi.Int32, tables["texture"], sid)
            for k, (tex, ka_too) in enumerate(textures):
                on = self.surface & (which == k)
                kd = tex.eval(si, on)
                self.kd = dr.select(on, kd, self.kd)
                if ka_too and self.ka is not None:
                    self.ka = dr.select(on, kd, self.ka)
        if tables.get("one_sided") is not None:
            # a one-sided material seen from behind is black, as R3's BSDF
            # (compare.render.compile): no diffuse, specular or ambient term
            back = ~self.front & dr.gather(mi.Bool, tables["one_sided"], sid)
            self.kd = dr.select(back, 0.0, self.kd)
            self.ks = dr.select(back, 0.0, self.ks)
            if self.ks_conserving is not None:
                self.ks_conserving = dr.select(back, 0.0, self.ks_conserving)
            if self.ka is not None:
                self.ka = dr.select(back, 0.0, self.ka)
        # kt (0 off surfaces and on emitters) and the index of refraction
        self.kt = dr.gather(mi.Float, tables["kt"], sid) if tables["kt"] is not None else None
        self.ior = dr.gather(mi.Float, tables["ior"], sid) if tables["ior"] is not None else None


class PhongIntegrator(mi.SamplingIntegrator):
    """The Phong renderer (module docstring). Make one with :meth:`for_scene`."""

    def __init__(self, props=None):
        super().__init__(props if props is not None else mi.Properties())
        self._setup = None
        self._sources = {}

    @classmethod
    def for_scene(
        cls, compiled, variants: dict, *, masks=(), visibility_samples: int = 16, shading=TRUE
    ) -> "PhongIntegrator":
        """A bound integrator for ``compiled`` rendering ``variants``
        ({key: :class:`~compare.render.phong.PhongOptions`}) and ``masks``."""
        register_plugin("integrator", PLUGIN_NAME, lambda props: PhongIntegrator(props))
        integrator = mi.load_dict({"type": PLUGIN_NAME})
        integrator.bind(
            compiled, variants, masks=masks, visibility_samples=visibility_samples, shading=shading
        )
        return integrator

    def bind(
        self, compiled, variants: dict, *, masks=(), visibility_samples: int = 16, shading=TRUE
    ):
        """Build the kernel's tables and light lists for ``compiled`` (one load).

        Variants that this scene renders alike (:func:`_same_image`) are
        rendered once: :meth:`source` names the variant whose image another's is."""
        scene = compiled.scene
        given = tuple(
            _Variant(
                key,
                o.model,
                o.shadows,
                o.area_lights,
                o.ambient_ia(scene),
                o.shading,
                o.transparency,
                o.transparent_shadows,
                o.depth,
                o.environment,
            )
            for key, o in variants.items()
        )
        tables = _tables(compiled, need_conserving=any(v.model == "normalized" for v in given))
        meshes = _mesh_tables(compiled) if any(v.shading == "gouraud" for v in given) else None
        first = {}
        for v in given:
            first.setdefault(
                _same_image(v, scene, meshes is not None, tables["kt"] is not None), v.key
            )
        self._sources = {
            v.key: first[_same_image(v, scene, meshes is not None, tables["kt"] is not None)]
            for v in given
        }
        chosen = tuple(v for v in given if self._sources[v.key] == v.key)
        visibility = f"samples:{int(visibility_samples)}" if "visibility" in masks else None
        if visibility is not None:
            parse_strategy(visibility)
        strategies = list(
            dict.fromkeys([v.strategy for v in chosen] + ([visibility] if visibility else []))
        )
        need_conserving = any(v.model == "normalized" for v in chosen)
        need_ka = "ka" in masks or any(v.has_ambient for v in chosen)
        names = []
        for v in chosen[1:]:  # the first variant is the integrator's own colour
            names += [f"{v.key}.{c}" for c in "RGBXYZ"]
        for m in masks:
            names += list(MASKS[m])
        textures, tables["texture"] = _textures(compiled)
        owners = {
            rec.index: sid
            for sid, rec in compiled.records.items()
            if rec.role == "emitter"
            and compiled.scene.lights[rec.index].shape.type in TRIANGLE_EMITTERS
        }
        self._setup = _Setup(
            variants=chosen,
            masks=tuple(masks),
            fixed=tuple(scene_sources(scene)),
            area={s: tuple(area_sources(scene, s)) for s in strategies},
            visibility_strategy=visibility,
            shading=shading,
            tables=tables,
            transparent=tables["kt"] is not None,
            owners=owners,
            sky=(
                tuple(
                    float(c)
                    for c in np.sum([l.radiance for l in scene.lights_of("constant")], axis=0)
                )
                if scene.lights_of("constant")
                else None
            ),
            sees_map=bool(scene.lights_of("envmap")),
            ibl=(
                _ibl_tables(compiled)
                if scene.lights_of("envmap") and any(v.environment == "ibl" for v in chosen)
                else None
            ),
            environment={
                e: sources
                for e in dict.fromkeys(v.environment for v in chosen)
                if (sources := environment_sources(scene, e))
            },
            textures=textures,
            glass=(
                _glass_scene(compiled, compiled.table("transmission"))
                if tables["kt"] is not None
                else None
            ),
            need_ka=need_ka,
            need_conserving=need_conserving,
            aov_names=tuple(names),
            meshes=meshes if any(v.shading == "gouraud" for v in chosen) else None,
        )

    def source(self, key: str) -> str:
        """The variant whose image (AOVs, or the integrator's own colour for the
        first variant) is variant ``key``'s: ``key`` itself, or an earlier
        variant that renders alike in this scene."""
        return self._sources[key]

    # -- Mitsuba's integrator interface -------------------------------------

    def aov_names(self):
        return list(self._setup.aov_names) if self._setup else []

    def sample(self, scene, sampler, ray, medium=None, active=True):
        """Per camera ray: the first variant's radiance (mi.Color3f), whether
        the ray hit anything, and the AOVs (module docstring)."""
        colors, masks, valid = self._shade(scene, ray, active)
        aovs = []
        for v in self._setup.variants[1:]:
            c = colors[v.key]
            xyz = mi.srgb_to_xyz(c)
            aovs += [c[0], c[1], c[2], xyz[0], xyz[1], xyz[2]]
        aovs += masks
        return colors[self._setup.variants[0].key], valid, aovs

    def to_string(self):
        keys = ", ".join(v.key for v in self._setup.variants) if self._setup else "unbound"
        return f"PhongIntegrator[variants = {keys}]"

    # -- the shading --------------------------------------------------------

    def radiance(self, scene, ray, active=True) -> dict:
        """{variant key: mi.Color3f radiance} along ``ray`` (no AOVs)."""
        colors = self._shade(scene, ray, active)[0]
        return {key: colors[source] for key, source in self._sources.items()}

    def _shade(self, scene, ray, active):
        s = self._setup
        if s is None:
            raise RuntimeError("PhongIntegrator.bind() must be called before rendering")
        # Camera rays are coherent (Mitsuba's integrators say so too): Embree's hint.
        si = scene.ray_intersect(ray, mi.RayFlags.All, True, active)
        hit = _Hit(
            si,
            ray,
            s.tables,
            need_ka=s.need_ka,
            need_conserving=s.need_conserving,
            textures=s.textures,
        )
        width = dr.width(hit.p)
        acc = {v.key: dr.zeros(mi.Color3f, width) for v in s.variants}
        stats = [dr.zeros(mi.Float, width), dr.zeros(mi.Float, width)]  # visible, facing
        # Shading modes: "phong" variants (and "gouraud" off meshes) shade the hit
        # itself; "flat" the hit with its face normal; "gouraud" on meshes the
        # three vertices, whose colours are interpolated at the hit.
        base = tuple(v for v in s.variants if v.shading != "flat")
        flat = tuple(v for v in s.variants if v.shading == "flat")
        gouraud = tuple(v for v in s.variants if v.shading == "gouraud") if s.meshes else ()
        self._lights(scene, hit, base, acc, stats)
        if flat:
            self._lights(scene, _flat_hit(hit), flat, acc, None)
        if gouraud:
            # sum_k b_k L(vertex k), in a symbolic loop over k: one vertex's
            # shading in the kernel, not three; lanes off meshes skip it
            vertex, (b0, b1, b2), on_mesh = _vertex_hits(hit, ray, s.meshes)
            keys = [v.key for v in gouraud]

            def corner(k, *sums):
                part = {key: dr.zeros(mi.Color3f, width) for key in keys}
                self._lights(scene, vertex(k), gouraud, part, None)
                b = dr.select(k == 0, b0, dr.select(k == 1, b1, b2))
                return (k + 1, *[total + b * part[key] for total, key in zip(sums, keys)])

            inside = dr.while_loop(
                state=(dr.zeros(mi.UInt32, width), *[dr.zeros(mi.Color3f, width) for _ in keys]),
                cond=lambda k, *sums: (k < 3) & on_mesh,
                body=corner,
            )[1:]
            for key, value in zip(keys, inside):
                acc[key] = dr.select(on_mesh, value, acc[key])
        self._emitted_and_ambient(scene, hit, s.variants, acc)
        if s.transparent:
            self._transparency(scene, ray, hit, acc)
        masks = []
        for name in s.masks:
            if name == "emitter":  # an emitter's shape, or the sky (or map) of a miss
                sees = (si.is_valid() & ~hit.surface) | (
                    ~si.is_valid() if s.sky is not None or s.sees_map else False
                )
                masks.append(dr.select(sees, 1.0, 0.0))
            elif name == "ka":
                ka = dr.select(hit.surface, hit.ka, 0.0)
                masks += [ka[0], ka[1], ka[2]]
            elif name == "visibility":
                faces = stats[1] > 0.0
                masks += [
                    dr.select(faces, stats[0] / dr.maximum(stats[1], 1.0), 0.0),
                    dr.select(faces, 1.0, 0.0),
                ]
            elif name == "ray":
                masks += [ray.d.x, ray.d.y, ray.d.z]
        return acc, masks, si.is_valid()

    def _emitted_and_ambient(self, scene, hit, variants, acc):
        """Add what a hit shows besides its lights: an emitter's front its Le,
        a surface Ia ka for variants with ambient."""
        seen = (
            dr.select(hit.si.is_valid() & hit.front, hit.radiance, 0.0)
            if hit.radiance is not None
            else None
        )
        if self._setup.sky is not None:  # a miss sees the uniform environment
            sky = dr.select(hit.si.is_valid(), 0.0, mi.Color3f(self._setup.sky))
            seen = sky if seen is None else seen + sky
        if self._setup.sees_map:  # ... or the environment map: Mitsuba's envmap.eval(-si.wi)
            missed = ~hit.si.is_valid()
            sky = dr.select(missed, scene.environment().eval(hit.si, missed), 0.0)
            seen = sky if seen is None else seen + sky
        for v in variants:
            if seen is not None:  # camera rays hitting an emitter's front see Le
                acc[v.key] = acc[v.key] + seen
            if v.has_ambient:
                acc[v.key] = acc[v.key] + dr.select(hit.surface, mi.Color3f(v.ia) * hit.ka, 0.0)
        users = [v for v in variants if v.environment == "ibl"]
        if users and self._setup.ibl is not None:
            for model in dict.fromkeys(v.model for v in users):
                value = dr.select(hit.surface, self._image_based(hit, model), 0.0)
                for v in users:
                    if v.model == model:
                        acc[v.key] = acc[v.key] + value

    def _image_based(self, hit, model):
        """The ``ibl`` stand-in at ``hit`` (unshadowed, as games do; conventions
        in :func:`compare.shading.environment.prefilter_phong`): the diffuse
        term kd E(n) / pi with E the nine-coefficient irradiance (W/m^2) at the
        shading normal, plus the specular term at the mirror direction
        r = 2 (n.v) n - v of the prefiltered radiance S_n(r): classic Phong
        ks 2 / (n + 1) S_n(r) (its ks (r.v)^n E0 / pi summed over the map's
        directions), normalized Phong ks (n + 2) / (n + 1) S_n(r) (n.r), the
        surface's cosine taken at the lobe's centre. Both drop the n.l > 0
        cut-off that a light has."""
        t = self._setup.ibl
        n = hit.n
        e = []
        for m in t["irradiance"]:  # E_c(n) = [n 1] M_c [n 1]^T, per channel
            row = [m[i][0] * n.x + m[i][1] * n.y + m[i][2] * n.z + m[i][3] for i in range(4)]
            e.append(row[0] * n.x + row[1] * n.y + row[2] * n.z + row[3])
        diffuse = hit.kd * mi.Color3f(e[0], e[1], e[2]) * (1.0 / math.pi)
        r = 2.0 * dr.dot(n, hit.v) * n - hit.v
        to_map = t["to_map"]
        d = [to_map[i][0] * r.x + to_map[i][1] * r.y + to_map[i][2] * r.z for i in range(3)]
        prefiltered = _lat_long_bilinear(
            t["maps"], dr.gather(mi.UInt32, t["index"], hit.sid), t["rows"], t["columns"], d
        )
        ns = hit.shininess
        if model == "normalized":
            specular = hit.ks_conserving * prefiltered * ((ns + 2.0) / (ns + 1.0))
            specular = specular * dr.maximum(dr.dot(n, r), 0.0)
        else:
            specular = hit.ks * prefiltered * (2.0 / (ns + 1.0))
        return diffuse + specular

    def _transparency(self, scene, ray, hit, acc):
        """Blend what lies behind transparent surfaces into the ``alpha`` and
        ``refract`` variants (:class:`~compare.render.phong.PhongOptions`):
        L = sum_k T_k (1 - kt_k) L_local,k with T_0 = 1, T_k+1 = T_k kt_k over the
        hits k = 0..depth along the chain of rays (straight on, or refracted by
        :func:`~compare.shading.phong.refract` at the shading normal). ``acc``
        holds L_local,0 on entry. Variants with one (mode, depth) share a chain.

        The chain is a symbolic loop over k whose lanes stop where the chain
        ends (no surface, or T_k = 0): the kernel holds one step, not
        ``depth``, and a wavefront packet in which no ray meets a transparent
        surface skips it. Its state is what the next step needs of hit k: the
        point and both normals (``continue_ray`` offsets along the geometric
        one, ``refract`` bends at the shading one) and the index of refraction."""
        s = self._setup
        chains = {}
        for v in s.variants:
            if v.transparency != "opaque":
                chains.setdefault((v.transparency, v.depth), []).append(v)
        width = dr.width(hit.p)
        for (mode, depth), users in chains.items():
            users = tuple(users)
            keys = [v.key for v in users]
            for v in users:
                acc[v.key] = acc[v.key] * (1.0 - hit.kt)

            def step(
                k,
                p,
                ng,
                ns,
                ior,
                surface,
                direction,
                throughput,
                *colors,
                users=users,
                keys=keys,
                mode=mode,
            ):
                alive = surface & (throughput > 0.0)
                if mode == "refract":
                    direction, _tir = refract(direction, ns, ior)
                here = dr.zeros(mi.SurfaceInteraction3f, width)  # hit k, as continue_ray reads it
                here.p, here.n = p, ng
                here.time, here.wavelengths = hit.si.time, hit.si.wavelengths
                next_ray = continue_ray(here, direction)
                si = scene.ray_intersect(next_ray, mi.RayFlags.All, False, alive)
                nxt = _Hit(
                    si,
                    next_ray,
                    s.tables,
                    need_ka=s.need_ka,
                    need_conserving=s.need_conserving,
                    textures=s.textures,
                )
                part = {key: dr.zeros(mi.Color3f, width) for key in keys}
                # behind a transparent surface, many-point strategies loop (a smaller kernel)
                self._lights(scene, nxt, users, part, None, unroll_limit=1)
                self._emitted_and_ambient(scene, nxt, users, part)
                colors = [
                    c + dr.select(alive, throughput * (1.0 - nxt.kt) * part[key], 0.0)
                    for c, key in zip(colors, keys)
                ]
                throughput = dr.select(alive, throughput * nxt.kt, 0.0)
                return (
                    k + 1,
                    mi.Point3f(si.p),
                    mi.Normal3f(si.n),
                    mi.Normal3f(si.sh_frame.n),
                    mi.Float(nxt.ior),
                    mi.Bool(nxt.surface),
                    mi.Vector3f(direction),
                    throughput,
                    *colors,
                )

            start = (
                dr.zeros(mi.UInt32, width),
                mi.Point3f(hit.p),
                mi.Normal3f(hit.si.n),
                mi.Normal3f(hit.si.sh_frame.n),
                mi.Float(hit.ior),
                mi.Bool(hit.surface),
                mi.Vector3f(ray.d),
                mi.Float(hit.kt),
                *[acc[key] for key in keys],
            )
            out = dr.while_loop(
                state=start,
                body=step,
                cond=lambda k, p, ng, ns, ior, surface, direction, throughput, *colors, depth=depth: (
                    (k < depth) & surface & (throughput > 0.0)
                ),
            )
            for key, value in zip(keys, out[8:]):
                acc[key] = value

    def _lights(self, scene, hit, variants, acc, stats, unroll_limit=None):
        """Every light's contribution at ``hit`` to ``variants`` (into ``acc``);
        ``stats`` counts the visibility mask's sources (or None). A strategy
        no variant uses (and no mask counts) is skipped; more of its sources
        than ``unroll_limit`` (default
        :data:`~compare.render.phong_options.UNROLL_LIMIT`, or
        ``UNROLL_LIMIT_TRANSPARENT`` in a scene with transparent surfaces) run
        in a symbolic loop. The scene's own lights go by kind
        (:func:`_light_kinds`): a kind with more than ``UNROLL_LIMIT`` lights
        runs in a loop of its own, the others are unrolled in the scene's order."""
        s = self._setup
        fixed_limit = phong_options.UNROLL_LIMIT  # read at trace time (tests change it)
        limit = (
            unroll_limit
            if unroll_limit is not None
            else (phong_options.UNROLL_LIMIT_TRANSPARENT if s.transparent else fixed_limit)
        )
        unrolled, looped = _light_kinds(s.fixed, fixed_limit)
        for source in unrolled:
            if isinstance(source, DirectionalSource):
                self._directional(scene, hit, source, variants, acc)
            else:
                self._point(
                    scene,
                    hit,
                    source.position,
                    source.intensity,
                    source.normal,
                    source.radius,
                    variants,
                    acc,
                    None,
                    spot=source.spot,
                    attenuation=source.attenuation,
                )
        for kind, sources in looped:
            if kind[0] == "directional":
                self._directional_loop(scene, hit, sources, variants, acc)
            else:
                self._point_loop(
                    scene, hit, sources, variants, acc, None, spot=kind[1], attenuation=kind[2]
                )
        for strategy, sources in (s.environment or {}).items():
            users = tuple(v for v in variants if v.environment == strategy)
            if not users:
                continue
            if len(sources) > fixed_limit:
                self._directional_loop(scene, hit, sources, users, acc)
            else:
                for source in sources:
                    self._directional(scene, hit, source, users, acc)
        for strategy, sources in s.area.items():
            users = tuple(v for v in variants if v.strategy == strategy)
            counted = stats if strategy == s.visibility_strategy else None
            if not users and counted is None:
                continue
            if len(sources) > limit:
                self._point_loop(scene, hit, sources, users, acc, counted)
            else:
                for p in sources:
                    self._point(
                        scene,
                        hit,
                        p.position,
                        p.intensity,
                        p.normal,
                        p.radius,
                        users,
                        acc,
                        counted,
                        owner=s.owners.get(p.owner),
                    )

    def _reflected(self, model, hit, l, n_dot_l, intensity, dist, directional, attenuation=None):
        """Radiance reflected toward the eye from one light (no visibility);
        ``attenuation`` (kc, kl, kq) replaces a point light's inverse square in
        the classic and Blinn models (the normalized model is never given one)."""
        sh = self._setup.shading
        if model == "normalized":
            f = sh.normalized_brdf(hit.kd, hit.ks_conserving, hit.shininess, hit.n, l, hit.v)
            e = (
                sh.directional_irradiance(intensity, n_dot_l)
                if directional
                else sh.point_irradiance(intensity, n_dot_l, dist)
            )
            return f * e
        if directional:
            term = sh.directional_light_term(intensity)
        elif attenuation is not None:
            term = sh.attenuated_light_term(intensity, dist, attenuation)
        else:
            term = sh.point_light_term(intensity, dist)
        return sh.classic(
            hit.kd, hit.ks, hit.shininess, hit.n, l, hit.v, term, blinn=model == "blinn"
        )

    def _add(self, users, acc, facing, visible, values, transmittance=None):
        """Add each variant's ``values[model]`` where it is lit: ``facing``
        without shadows, ``visible`` with hard shadows, or, for scaled shadows
        in a scene with transparent surfaces, ``facing`` times the shadow
        ray's ``transmittance``."""
        for v in users:
            if transmittance is not None and v.scaled_shadows:
                acc[v.key] = acc[v.key] + dr.select(facing, transmittance * values[v.model], 0.0)
                continue
            lit = visible if v.shadows == "hard" else facing
            acc[v.key] = acc[v.key] + dr.select(lit, values[v.model], 0.0)

    def _shadow(self, scene, ray, facing, users, stats, owner=None):
        """(visible, transmittance) of one shadow ray: ``visible`` (Bool) where
        nothing blocks it (None if no variant or mask needs it); in a scene with
        transparent surfaces, for variants with scaled shadows, the product of
        the kt of the surfaces it passes (0 once it meets an opaque one, or
        after :data:`~compare.render.phong.SHADOW_CROSSINGS` transparent ones).
        ``owner``: a triangle emitter's shape id, which does not block the ray.

        Most shadow rays meet nothing: an any-hit ``ray_test`` finds them
        (visible, T = 1), and only the others do more, where they need it (a
        wavefront packet without such a ray skips that work). For scaled
        shadows without ``owner``, the blocked rays ask the transparent shapes
        alone (:func:`_glass_scene`, a few shapes) whether one is in the way
        (if not, only opaque ones are: T = 0); those that meet one walk through
        the surfaces, multiplying their kt (:meth:`_transmittance`).
        With ``owner``, blocked rays walk through the whole scene, or take
        their first intersection, which may be the owner's. The results are
        those of walking or intersecting every ray through the whole scene."""
        s = self._setup
        scaled = s.transparent and any(v.scaled_shadows for v in users)
        blocked = stats is not None or any(
            v.shadows == "hard" and not (s.transparent and v.scaled_shadows) for v in users
        )
        if not (scaled or blocked):
            return None, None
        occluded = scene.ray_test(ray, facing)
        if owner is None:
            visible = facing & ~occluded
            if not scaled:
                return visible, None
            blocked_here = facing & occluded
            glassy = s.glass.ray_test(ray, blocked_here) if s.glass is not None else blocked_here
            through = self._transmittance(scene, ray, glassy)
            transmittance = dr.select(visible, 1.0, dr.select(glassy, through, 0.0))
            return (visible if blocked else None), transmittance
        if scaled:  # its own mesh does not shadow it: walk past it
            through, clear = self._transmittance(scene, ray, facing & occluded, owner, clear=True)
            return (facing & clear if blocked else None), dr.select(
                facing & ~occluded, 1.0, through
            )
        first = scene.ray_intersect(ray, mi.RayFlags.Minimal, False, facing & occluded)
        own = dr.reinterpret_array(mi.UInt32, first.shape) == owner
        return facing & (~first.is_valid() | (own & (owner != 0))), None

    def _transmittance(self, scene, ray, active, owner=None, clear=False):
        """Product of kt over the surfaces ``ray`` meets before its maxt
        (mi.Float; 1 where it meets none, 0 once it meets an opaque one or
        passes SHADOW_CROSSINGS transparent ones); ``owner`` (a shape id) ends
        the ray where it meets that shape (:func:`compare.render.rays.transmittance`).
        ``clear``: return (product, Bool where the ray met no surface)."""
        kt_table = self._setup.tables["kt"]
        return through_surfaces(
            scene,
            ray,
            active,
            lambda si, r, hit: dr.gather(
                mi.Float, kt_table, dr.reinterpret_array(mi.UInt32, si.shape), hit
            ),
            cap=phong_options.SHADOW_CROSSINGS,
            owner=owner,
            clear=clear,
        )

    def _point(
        self,
        scene,
        hit,
        position,
        intensity,
        normal,
        radius,
        users,
        acc,
        stats,
        has_normal=None,
        spot=None,
        attenuation=None,
        owner=None,
    ):
        """One point source's contribution to every variant in ``users``.
        ``position`` / ``intensity`` / ``normal`` / ``radius`` are Python
        constants (unrolled) or Dr.Jit arrays (loop; then ``has_normal``, if
        given, masks the lobe, and a ``radius`` array's 0 means no sphere);
        ``normal`` None: isotropic. ``stats`` (visible,
        facing) counts the source for the visibility mask. ``spot`` (a
        :class:`~compare.render.phong_options.Spot`; in a loop its ``axis`` is
        an array, its angles and falloff the kind's constants): I f(gamma),
        cos(gamma) = axis.w with w = -l from the light toward the hit, nothing
        beyond the cutoff. ``owner``: the shape id (int, or a UInt32 array in
        the loop, 0 for none) of the triangle emitter this ``center`` lobe
        belongs to: the shadow ray is not stopped by that shape (it may sit
        inside it). ``attenuation``: (kc, kl, kq) or None. The spot's
        ``falloff`` and the attenuation apply to the classic and Blinn models;
        the normalized model always takes Mitsuba's profile and 1 / r^2."""
        sh = self._setup.shading
        light = mi.Point3f(position)
        to_light = light - hit.p  # world, hit -> light
        dist2 = dr.squared_norm(to_light)
        dist = dr.sqrt(dist2)
        l = to_light / dist  # unit, toward the light
        n_dot_l = dr.dot(hit.n, l)
        emitted = mi.Color3f(intensity)
        facing = hit.surface & (dist2 > 0.0) & (n_dot_l > 0.0)
        if normal is not None:  # I(w) = I max(0, ne.w), w = -l
            cos_e = dr.dot(mi.Vector3f(normal), -l)
            lobe = sh.emitter_lobe(cos_e)
            front = cos_e > 0.0
            if has_normal is not None:  # loop: a lobe where a normal is given
                lobe = dr.select(has_normal, lobe, 1.0)
                front = front | ~has_normal
            emitted = emitted * lobe
            facing &= front
        physical = emitted  # what the normalized model sees
        if spot is not None:  # I f(gamma), cos(gamma) = a.w, w = -l
            cos_g = dr.dot(mi.Vector3f(spot.axis), -l)
            physical = emitted * sh.spot_mitsuba(cos_g, spot.cutoff, spot.beam)
            emitted = (
                emitted * sh.spot_opengl(cos_g, spot.cutoff, spot.exponent)
                if spot.falloff == "opengl"
                else physical
            )
            facing &= cos_g > math.cos(spot.cutoff)  # both falloffs: 0 beyond the cutoff
        visible, transmittance = facing, None
        if stats is not None or any(v.shadows == "hard" for v in users):
            ray = hit.si.spawn_ray_to(light)  # maxt = |light - o| (1 - eps)
            if not isinstance(radius, (int, float)) or radius > 0.0:
                # A sphere light's centre: stop at the sphere's surface, |light - o| - R
                # along the ray, short by the same relative epsilon as spawn_ray_to.
                to_sphere = (dr.norm(light - ray.o) - radius) * (1.0 - mi.math.ShadowEpsilon)
                ray.maxt = dr.select(radius > 0.0, to_sphere, ray.maxt)
            visible, transmittance = self._shadow(scene, ray, facing, users, stats, owner)
            visible = facing if visible is None else visible
        # The scene's Phong-only choices (the opengl falloff, distance attenuation)
        # shape the classic and Blinn models; the normalized model is the physical
        # one, Mitsuba's spot profile and the inverse square (R0's, for validation).
        values = {
            m: (
                self._reflected(m, hit, l, n_dot_l, physical, dist, False)
                if m == "normalized"
                else self._reflected(m, hit, l, n_dot_l, emitted, dist, False, attenuation)
            )
            for m in dict.fromkeys(v.model for v in users)
        }
        self._add(users, acc, facing, visible, values, transmittance)
        if stats is not None:
            stats[0] = stats[0] + dr.select(visible, 1.0, 0.0)
            stats[1] = stats[1] + dr.select(facing, 1.0, 0.0)

    def _directional(self, scene, hit, source, users, acc):
        l = -mi.Vector3f(source.direction)  # world, toward the light
        n_dot_l = dr.dot(hit.n, l)
        facing = hit.surface & (n_dot_l > 0.0)
        visible, transmittance = facing, None
        if any(v.shadows == "hard" for v in users):
            visible, transmittance = self._shadow(scene, hit.si.spawn_ray(l), facing, users, None)
            visible = facing if visible is None else visible
        values = {
            m: self._reflected(m, hit, l, n_dot_l, mi.Color3f(source.irradiance), None, True)
            for m in dict.fromkeys(v.model for v in users)
        }
        self._add(users, acc, facing, visible, values, transmittance)

    def _point_loop(self, scene, hit, sources, users, acc, stats, spot=None, attenuation=None):
        """Point sources in one symbolic loop over arrays of their parameters:
        one strategy's points (``samples:N`` with large N), or the scene's
        point lights of one kind (``spot``: the kind's (cutoff, beam,
        exponent, falloff) or None; ``attenuation``: its (kc, kl, kq) or None;
        each light's spot axis is gathered). A parameter that no source has
        (a lobe normal, a sphere radius, an owner) stays out of the kernel.
        Lanes off surfaces do not enter the loop (they receive no light)."""

        def flat(rows):
            return mi.Float(np.asarray(rows, dtype=np.float32).ravel())

        with_normal = [p.normal is not None for p in sources]
        normals = (
            flat([p.normal if p.normal is not None else (0.0, 0.0, 0.0) for p in sources])
            if any(with_normal)
            else None
        )
        has_normal = (
            mi.Bool(np.array(with_normal)) if any(with_normal) and not all(with_normal) else None
        )
        owned = any(p.owner is not None for p in sources)
        owners = (
            mi.UInt32(
                np.array(
                    [
                        self._setup.owners.get(p.owner, 0) if p.owner is not None else 0
                        for p in sources
                    ],
                    dtype=np.uint32,
                )
            )
            if owned
            else None
        )
        spheres = any(p.radius > 0.0 for p in sources)
        radius = (
            mi.Float(np.array([p.radius for p in sources], dtype=np.float32)) if spheres else None
        )
        pos = flat([p.position for p in sources])
        inten = flat([p.intensity for p in sources])
        axes = flat([p.spot.axis for p in sources]) if spot is not None else None
        count = len(sources)
        keys = [v.key for v in users]
        width = dr.width(hit.p)
        counts = (
            stats if stats is not None else [dr.zeros(mi.Float, width), dr.zeros(mi.Float, width)]
        )

        def body(i, *state):
            local = dict(zip(keys, state[: len(keys)]))
            local_counts = list(state[len(keys) :])
            shape = (
                None
                if spot is None
                else Spot(dr.gather(mi.Vector3f, axes, i), spot[0], spot[1], spot[2], spot[3])
            )
            self._point(
                scene,
                hit,
                dr.gather(mi.Point3f, pos, i),
                dr.gather(mi.Color3f, inten, i),
                None if normals is None else dr.gather(mi.Vector3f, normals, i),
                0.0 if radius is None else dr.gather(mi.Float, radius, i),
                users,
                local,
                local_counts if stats is not None else None,
                has_normal=None if has_normal is None else dr.gather(mi.Bool, has_normal, i),
                spot=shape,
                attenuation=attenuation,
                owner=dr.gather(mi.UInt32, owners, i) if owned else None,
            )
            return (i + 1, *[local[k] for k in keys], *local_counts)

        start = (dr.zeros(mi.UInt32, width), *[acc[k] for k in keys], *counts)
        out = dr.while_loop(
            state=start, body=body, cond=lambda i, *state: (i < count) & hit.surface
        )
        for k, value in zip(keys, out[1 : 1 + len(keys)]):
            acc[k] = value
        if stats is not None:
            stats[0], stats[1] = out[1 + len(keys)], out[2 + len(keys)]

    def _directional_loop(self, scene, hit, sources, users, acc):
        """The scene's directional lights in one symbolic loop over arrays of
        their directions and irradiances (more than ``UNROLL_LIMIT`` of them)."""

        def flat(rows):
            return mi.Float(np.asarray(rows, dtype=np.float32).ravel())

        directions = flat([d.direction for d in sources])
        irradiances = flat([d.irradiance for d in sources])
        count = len(sources)
        keys = [v.key for v in users]

        def body(i, *colors):
            local = dict(zip(keys, colors))
            light = DirectionalSource(
                dr.gather(mi.Vector3f, directions, i), dr.gather(mi.Color3f, irradiances, i)
            )
            self._directional(scene, hit, light, users, local)
            return (i + 1, *[local[k] for k in keys])

        start = (dr.zeros(mi.UInt32, dr.width(hit.p)), *[acc[k] for k in keys])
        out = dr.while_loop(
            state=start, body=body, cond=lambda i, *colors: (i < count) & hit.surface
        )
        for k, value in zip(keys, out[1:]):
            acc[k] = value


def _light_kinds(sources, limit: int):
    """The scene's own lights (:func:`~compare.render.phong_options.scene_sources`)
    as (unrolled, looped): ``looped`` lists (kind, sources) for each kind with
    more than ``limit`` lights, ``unrolled`` the other lights in the scene's
    order. A kind is what the kernel must know as a constant: directional, or
    a point light's spot (cutoff, beam, exponent, falloff; None for none) and
    attenuation (kc, kl, kq; None for none); positions, intensities and spot
    axes vary along a loop."""

    def kind(source):
        if isinstance(source, DirectionalSource):
            return ("directional",)
        spot = source.spot
        return (
            "point",
            None if spot is None else (spot.cutoff, spot.beam, spot.exponent, spot.falloff),
            None if source.attenuation is None else tuple(float(k) for k in source.attenuation),
        )

    groups = {}
    for source in sources:
        groups.setdefault(kind(source), []).append(source)
    looped = [(k, tuple(g)) for k, g in groups.items() if len(g) > limit]
    many = {k for k, _ in looped}
    return tuple(s for s in sources if kind(s) not in many), looped
