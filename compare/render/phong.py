"""The project's Phong / Blinn-Phong renderer, on Mitsuba's rays and Dr.Jit arrays.

The camera, the geometry and the sub-pixel sample positions are Mitsuba's
(DESIGN.md, "Identical scenes, identical pixels"): camera rays come from the
sensor of ``compile_scene(scene, materials="phong", area_lights="area")``
(emitter shapes included), hits from ``scene.ray_intersect`` and shadow
tests from ``scene.ray_test``. Shading is :mod:`compare.shading.phong`'s.

Models (:class:`PhongOptions` ``model``), per surface hit, all vectors world
space and pointing away from the surface (``n`` shading normal, ``l`` toward
the light, ``v = -ray.d`` toward the eye):

``"phong"``       L = Ia ka + sum_i I_i [kd max(0, n.l) + ks max(0, r.v)^n]
``"blinn"``       as ``phong`` with (r.v) replaced by (n.h)
``"normalized"``  L = Ia ka + sum_i f(l, v) E_i,
                  f = kd / pi + ks (n + 2) / (2 pi) max(0, r.v)^n

with Phong's light term I_i = I / (pi r^2) (point light of intensity I in
W/sr at distance r) or E0 / pi (directional light, irradiance E0), and the
irradiance E_i = I max(0, n.l) / r^2 or E0 max(0, n.l). No specular term
where n.l <= 0. The normalized model refuses materials with kd + ks > 1.
Ambient Ia ka is added at every surface hit in every model (``ambient="off"``
removes it, as rung R0's comparison needs).

Lights: any number of point, directional and area lights. An area light is
turned into point lights by the ``area_lights`` strategy of
:mod:`compare.scene.emitters`: ``center`` (one lobe Le A max(0, ne.w) at the
centroid; a sphere: isotropic Le pi R^2 at its centre, its shadow rays
stopping at the sphere's surface) or ``samples:N`` (N lobes Le (A / N)
max(0, ne_k.w) at stratified points). With ``shadows="hard"`` each point
light gets one shadow ray (``si.spawn_ray_to``), each directional light an
infinite one; emitter shapes occlude like any geometry.

Back faces: every material is two-sided, as Mitsuba's ``twosided`` adapter
that :mod:`compare.render.compile` wraps around every BSDF: the shading normal
(``si.sh_frame.n``: interpolated vertex normals where a mesh has them) is
flipped toward the viewer when n.v < 0, so the face the camera sees shades as
the front. Emitters are one-sided: a camera ray hitting an emitter's front
(n.v > 0 with its unflipped normal; a sphere's outside) returns its radiance
Le, the back returns 0 (Mitsuba's ``area`` emitter on a black BSDF). A ray
that hits nothing returns 0.

Sampling: pixel ``p`` of a pass with ``n`` spp is covered by samples
``p n .. p n + n - 1`` of a wavefront, each at ``p + sampler.next_2d()``
exactly as Mitsuba's ``SamplingIntegrator::render`` places them (same
sampler, seeded with ``(pass_seed(seed, pass), width * height * n)``, same
calls in the same order), with the passes and seeds of
:func:`compare.render.passes.render_mitsuba`. So for one seed and spp both
renderers trace the same camera rays and their noise is correlated. The
samples are averaged per pixel (box filter) on the Dr.Jit side; each pass is
one fused kernel (camera ray, hit, every light's shadow ray and shading,
accumulation), and numpy sees only the finished (H, W, 3) float32 image.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from compare.shading import phong as pm
from compare.render import passes as references
from compare.progress import progress as show_progress
from compare.scene.emitters import center_point, emitter_geometry, parse_strategy, stratified_points
from compare.render.passes import Render, pass_plan, pass_seed
from compare.scene import Scene

__all__ = ["PhongOptions", "PointSource", "DirectionalSource", "light_sources", "render_phong",
           "emitter_coverage", "area_light_visibility", "ambient_coefficient", "MaterialError", "MODELS", "SHADOWS", "UNROLL_LIMIT"]

MODELS = ("phong", "blinn", "normalized")
SHADOWS = ("none", "hard")
AMBIENT_MODES = ("scene", "off")

#: Up to this many point sources are unrolled into the kernel; more run in a
#: symbolic Dr.Jit loop over arrays of sources (samples:N with large N).
UNROLL_LIMIT = 8


# ----------------------------------------------------------------------------
# Options
# ----------------------------------------------------------------------------

@dataclass(frozen=True)
class PhongOptions:
    """How the Phong renderer shades.

    ``model``: ``"phong"`` (classic), ``"blinn"`` or ``"normalized"`` (the
    energy-normalized BRDF). ``shadows``: ``"none"`` or ``"hard"``.
    ``area_lights``: ``"center"`` or ``"samples:N"``. ``ambient``:
    ``"scene"`` (the scene's total Ia), ``"off"`` or an (r, g, b) tuple of Ia
    in radiance units.
    """

    model: str = "phong"
    shadows: str = "hard"
    area_lights: str = "center"
    ambient: str | tuple = "scene"

    def __post_init__(self):
        if self.model not in MODELS:
            raise ValueError(f"model must be one of {', '.join(MODELS)}, got {self.model!r}")
        if self.shadows not in SHADOWS:
            raise ValueError(f"shadows must be one of {', '.join(SHADOWS)}, got {self.shadows!r}")
        parse_strategy(self.area_lights)  # raises ValueError with its own message
        a = self.ambient
        if isinstance(a, str):
            if a not in AMBIENT_MODES:
                raise ValueError(f"ambient must be 'scene', 'off' or an (r, g, b) tuple, got {a!r}")
        else:
            try:
                values = tuple(float(x) for x in a)
            except (TypeError, ValueError):
                raise ValueError(f"ambient must be 'scene', 'off' or an (r, g, b) tuple, "
                                 f"got {a!r}") from None
            if len(values) != 3 or not all(math.isfinite(x) and x >= 0.0 for x in values):
                raise ValueError(f"ambient Ia must be 3 finite values >= 0, got {a!r}")
            object.__setattr__(self, "ambient", values)

    @classmethod
    def from_strings(cls, *, model: str = "phong", shadows: str = "hard",
                     area_lights: str = "center", ambient: str = "scene") -> "PhongOptions":
        """Options from command-line strings; ``ambient`` is ``scene``, ``off``,
        one value (``"0.1"``: grey) or three (``"0.1,0.2,0.3"``).
        Raises ``ValueError`` naming the bad value."""
        text = ambient.strip()
        if text in AMBIENT_MODES:
            value = text
        else:
            parts = [p.strip() for p in text.split(",")]
            try:
                numbers = [float(p) for p in parts]
            except ValueError:
                raise ValueError(f"--ambient: found {ambient!r}, expected 'scene', 'off', a number "
                                 "or three comma-separated numbers (r,g,b)") from None
            if len(numbers) not in (1, 3):
                raise ValueError(f"--ambient: found {len(numbers)} numbers in {ambient!r}, "
                                 "expected 1 or 3 (r,g,b)")
            value = tuple(numbers * 3 if len(numbers) == 1 else numbers)
        return cls(model=model, shadows=shadows, area_lights=area_lights, ambient=value)

    def ambient_ia(self, scene: Scene) -> tuple:
        """The ambient Ia (r, g, b) these options give for ``scene``."""
        if self.ambient == "scene":
            return tuple(float(x) for x in scene.ambient)
        if self.ambient == "off":
            return (0.0, 0.0, 0.0)
        return tuple(self.ambient)

    def as_dict(self) -> dict:
        return {"model": self.model, "shadows": self.shadows, "area_lights": self.area_lights,
                "ambient": self.ambient if isinstance(self.ambient, str) else list(self.ambient)}


# ----------------------------------------------------------------------------
# Lights as the renderer sees them
# ----------------------------------------------------------------------------

@dataclass(frozen=True)
class PointSource:
    """A point light at ``position`` (world, m).

    ``intensity`` (RGB, W/sr): isotropic, or with ``normal`` (unit, the side
    that emits) the peak of the lobe I(w) = intensity max(0, normal.w), w the
    unit direction from the light toward the receiver. ``radius`` > 0: the
    light is a sphere light's centre and shadow rays stop at the sphere.
    """

    position: tuple
    intensity: tuple
    normal: tuple | None = None
    radius: float = 0.0


@dataclass(frozen=True)
class DirectionalSource:
    """A distant light travelling along ``direction`` (unit), irradiance E0 (RGB, W/m^2)."""

    direction: tuple
    irradiance: tuple


def _t(x) -> tuple:
    return tuple(float(v) for v in np.asarray(x, dtype=np.float64).ravel())


def light_sources(scene: Scene, area_lights: str = "center") -> list:
    """The scene's point, directional and area lights as :class:`PointSource` /
    :class:`DirectionalSource` records (area lights by ``area_lights``
    strategy); ambient lights are left out."""
    kind, count = parse_strategy(area_lights)
    out = []
    for light in scene.lights:
        if light.type == "point":
            out.append(PointSource(_t(light.position), _t(light.intensity)))
        elif light.type == "directional":
            out.append(DirectionalSource(_t(light.direction), _t(light.irradiance)))
        elif light.type == "area":
            le = np.asarray(light.radiance, dtype=np.float64)
            geo = emitter_geometry(light.shape)
            if kind == "center":
                if geo.kind == "sphere":
                    out.append(PointSource(_t(geo.centroid), _t(le * math.pi * geo.radius ** 2),
                                           None, float(geo.radius)))
                else:
                    out.append(PointSource(_t(center_point(geo)), _t(le * geo.area),
                                           _t(geo.normal)))
            else:
                pos, normals, area = stratified_points(light.shape, count)
                out.extend(PointSource(_t(p), _t(le * area), _t(nk)) for p, nk in zip(pos, normals))
    return out


# ----------------------------------------------------------------------------
# The kernel
# ----------------------------------------------------------------------------

def _irradiance_directional(dr, e0, n_dot_l):
    """E = E0 max(0, n.l) of a directional light (DESIGN.md)."""
    return e0 * dr.maximum(n_dot_l, 0.0)


class _Hit:
    """What the shading of one surface hit needs (Dr.Jit values, world space).

    Table gathers the scene cannot need are left out of the kernel (no
    emitter shapes: no radiance; no ambient: no ka; only surfaces: no role).
    """

    def __init__(self, mi, dr, si, ray, tables, *, need_ka):
        self.si = si
        self.p = si.p                                   # hit point, world
        self.v = -ray.d                                 # toward the eye, unit
        n = si.sh_frame.n                               # shading normal, world
        self.front = dr.dot(n, self.v) > 0.0            # the viewer sees the front face
        self.n = dr.select(self.front, n, -n)           # two-sided: flipped toward the eye
        sid = dr.reinterpret_array(mi.UInt32, si.shape)
        self.kd = dr.gather(mi.Color3f, tables["kd"], sid)
        self.ks = dr.gather(mi.Color3f, tables["ks"], sid)
        self.shininess = dr.gather(mi.Float, tables["shininess"], sid)
        self.ka = dr.gather(mi.Color3f, tables["ka"], sid) if need_ka else None
        self.radiance = (dr.gather(mi.Color3f, tables["radiance"], sid)
                         if tables["radiance"] is not None else None)
        self.surface = si.is_valid()
        if tables["surface"] is not None:
            self.surface &= dr.gather(mi.Bool, tables["surface"], sid)


def _reflected(mi, dr, model, hit, l, n_dot_l, intensity, dist, directional):
    """Radiance reflected toward the eye from one light (no visibility)."""
    if model == "normalized":
        f = pm.normalized_phong_brdf(hit.kd, hit.ks, hit.shininess, hit.n, l, hit.v)
        e = (_irradiance_directional(dr, intensity, n_dot_l) if directional
             else pm.point_irradiance(intensity, n_dot_l, dist))
        return f * e
    term = pm.directional_light_term(intensity) if directional else pm.point_light_term(intensity, dist)
    shade = pm.blinn_phong if model == "blinn" else pm.classic_phong
    return shade(hit.kd, hit.ks, hit.shininess, hit.n, l, hit.v, term)


def _point_light(mi, dr, scene, options, hit, position, intensity, normal, radius,
                 has_normal=None):
    """One point source's contribution. ``position`` / ``intensity`` /
    ``normal`` / ``radius`` are Python constants (unrolled) or Dr.Jit arrays
    (loop; then ``has_normal`` masks the lobe, ``radius`` 0 = no sphere)."""
    to_light = mi.Point3f(position) - hit.p             # world, hit -> light
    dist2 = dr.squared_norm(to_light)
    dist = dr.sqrt(dist2)
    l = to_light / dist                                 # unit, toward the light
    n_dot_l = dr.dot(hit.n, l)
    intensity = mi.Color3f(intensity)
    active = hit.surface & (dist2 > 0.0) & (n_dot_l > 0.0)
    if has_normal is not None:                          # loop: lobe where a normal is given
        lobe = dr.select(has_normal, dr.maximum(dr.dot(mi.Vector3f(normal), -l), 0.0), 1.0)
        intensity = intensity * lobe
        active &= lobe > 0.0
    elif normal is not None:                            # I(w) = I max(0, ne.w), w = -l
        lobe = dr.maximum(dr.dot(mi.Vector3f(normal), -l), 0.0)
        intensity = intensity * lobe
        active &= lobe > 0.0
    value = _reflected(mi, dr, options.model, hit, l, n_dot_l, intensity, dist, False)
    if options.shadows == "hard":
        ray = hit.si.spawn_ray_to(mi.Point3f(position))   # maxt = |light - o| (1 - eps)
        if has_normal is not None or radius > 0.0:
            # A sphere light's centre: stop at the sphere's surface, |light - o| - R
            # along the ray, short by the same relative epsilon as spawn_ray_to.
            to_sphere = (dr.norm(mi.Point3f(position) - ray.o) - radius) \
                * (1.0 - mi.math.ShadowEpsilon)
            ray.maxt = dr.select(radius > 0.0, to_sphere, ray.maxt)
        active &= ~scene.ray_test(ray, active)
    return dr.select(active, value, 0.0)


def _directional_light(mi, dr, scene, options, hit, source):
    l = -mi.Vector3f(source.direction)                  # world, toward the light
    n_dot_l = dr.dot(hit.n, l)
    active = hit.surface & (n_dot_l > 0.0)
    value = _reflected(mi, dr, options.model, hit, l, n_dot_l, mi.Color3f(source.irradiance),
                       None, True)
    if options.shadows == "hard":
        active &= ~scene.ray_test(hit.si.spawn_ray(l), active)
    return dr.select(active, value, 0.0)


def _point_loop(mi, dr, scene, options, hit, sources, result):
    """All point sources in one symbolic loop over arrays of their parameters."""
    def flat(rows):
        return mi.Float(np.asarray(rows, dtype=np.float32).ravel())

    pos = flat([s.position for s in sources])
    inten = flat([s.intensity for s in sources])
    normals = flat([s.normal if s.normal is not None else (0.0, 0.0, 0.0) for s in sources])
    has_normal = mi.Bool(np.array([s.normal is not None for s in sources]))
    radius = mi.Float(np.array([s.radius for s in sources], dtype=np.float32))
    count = len(sources)
    i = dr.zeros(mi.UInt32, dr.width(hit.p))

    def body(i, result):
        contrib = _point_light(
            mi, dr, scene, options, hit,
            dr.gather(mi.Point3f, pos, i), dr.gather(mi.Color3f, inten, i),
            dr.gather(mi.Vector3f, normals, i), dr.gather(mi.Float, radius, i),
            has_normal=dr.gather(mi.Bool, has_normal, i))
        return i + 1, result + contrib

    _, result = dr.while_loop(state=(i, result), cond=lambda i, result: i < count, body=body)
    return result


def _radiance(mi, dr, compiled, options, ray, tables, ia, sources):
    """Per-sample radiance (mi.Color3f) along camera rays ``ray``."""
    scene = compiled.mi_scene
    # Camera rays are coherent (Mitsuba's integrators say so too): Embree's hint.
    si = scene.ray_intersect(ray, mi.RayFlags.All, True)
    need_ka = any(c != 0.0 for c in ia)
    hit = _Hit(mi, dr, si, ray, tables, need_ka=need_ka)
    result = dr.zeros(mi.Color3f, dr.width(hit.p))
    if hit.radiance is not None:
        # Camera rays hitting an emitter's front side see its radiance Le.
        result += dr.select(si.is_valid() & hit.front, hit.radiance, 0.0)
    if need_ka:
        result += dr.select(hit.surface, pm.ambient(mi.Color3f(ia), hit.ka), 0.0)
    points = [s for s in sources if isinstance(s, PointSource)]
    if len(points) > UNROLL_LIMIT:
        result = _point_loop(mi, dr, scene, options, hit, points, result)
    else:
        for s in points:
            result += _point_light(mi, dr, scene, options, hit, s.position, s.intensity,
                                   s.normal, s.radius)
    for s in sources:
        if isinstance(s, DirectionalSource):
            result += _directional_light(mi, dr, scene, options, hit, s)
    return result


def _camera_rays(mi, dr, sensor, width, height, spp, seed, pixel_centers):
    """Camera rays of one pass and each sample's pixel index.

    Mirrors Mitsuba 3's ``SamplingIntegrator::render`` / ``render_sample``
    (src/render/integrator.cpp, JIT branch): sampler seeded with
    ``(seed, width * height * spp)``, sample ``k`` in pixel ``k // spp``
    (row-major), film position ``pixel + next_2d()`` scaled by 1 / film size,
    then an aperture ``next_2d`` only if the sensor needs one, a time
    ``next_1d`` only if the shutter is open for a while, no wavelength sample
    in RGB variants, and ``sensor.sample_ray_differential``.
    """
    count = width * height * spp
    idx = dr.arange(mi.UInt32, count)
    if spp > 1:
        idx = idx // spp
    pix_y = idx // width
    pix_x = idx - pix_y * width
    pos = mi.Vector2f(mi.Float(pix_x), mi.Float(pix_y))
    if pixel_centers:
        sample_pos = pos + 0.5
        aperture = mi.Point2f(0.5)
        time_ = mi.Float(sensor.shutter_open())
    else:
        sampler = sensor.sampler().clone()
        sampler.set_sample_count(spp)
        sampler.set_samples_per_wavefront(spp)
        sampler.seed(seed, count)
        sample_pos = pos + sampler.next_2d()
        aperture = sampler.next_2d() if sensor.needs_aperture_sample() else mi.Point2f(0.5)
        time_ = mi.Float(sensor.shutter_open())
        if sensor.shutter_open_time() > 0.0:
            time_ += sampler.next_1d() * sensor.shutter_open_time()
    scale = mi.ScalarVector2f(float(np.float32(1.0) / np.float32(width)),
                              float(np.float32(1.0) / np.float32(height)))
    adjusted = dr.fma(sample_pos, scale, 0.0)
    ray, _weight = sensor.sample_ray_differential(time_, mi.Float(0.0), adjusted, aperture)
    return ray, idx


class MaterialError(ValueError):
    """A scene's material does not suit the chosen model (bad input)."""


def _check_materials(scene: Scene, options: PhongOptions):
    if options.model != "normalized":
        return
    used = sorted({s.material for s in scene.shapes})
    bad = [m for m in used if not scene.materials[m].energy_conserving]
    if bad:
        details = "; ".join(
            f"{m}: kd + ks = {[round(d + s, 6) for d, s in zip(scene.materials[m].kd, scene.materials[m].ks)]}"
            for m in bad)
        raise MaterialError(f"the normalized Phong BRDF needs kd + ks <= 1 per channel "
                         f"(energy conservation); refused material(s) {details}. "
                         "Use model 'phong' or 'blinn', or lower kd / ks.")


def _tables(mi, compiled) -> dict:
    """Per-shape-id tables as flat Dr.Jit arrays; ``radiance`` / ``surface`` are
    None when the scene has no emitter shape / nothing but surfaces."""
    surface = np.zeros(max(compiled.records, default=0) + 1, dtype=bool)
    for sid, rec in compiled.records.items():
        surface[sid] = rec.role == "surface"
    radiance = compiled.table("radiance")
    only_surfaces = all(rec.role == "surface" for rec in compiled.records.values())
    return {
        "kd": mi.Float(compiled.table("kd").ravel()),
        "ks": mi.Float(compiled.table("ks").ravel()),
        "ka": mi.Float(compiled.table("ka").ravel()),
        "shininess": mi.Float(compiled.table("shininess")),
        "radiance": mi.Float(radiance.ravel()) if radiance.any() else None,
        "surface": None if only_surfaces else mi.Bool(surface),
    }


def render_phong(scene: Scene, options: PhongOptions = PhongOptions(), *, spp: int | None = None,
                 seed: int | None = None, progress: bool = False, compiled=None,
                 max_samples_per_pass: int = references.MAX_SAMPLES_PER_PASS,
                 pixel_centers: bool = False) -> Render:
    """Render ``scene`` with the Phong renderer (module docstring).

    ``spp`` / ``seed`` default to the scene's render settings; the passes and
    their seeds are :func:`compare.render.passes.pass_plan` /
    :func:`~compare.render.passes.pass_seed`'s, as for the Mitsuba references.
    ``compiled``: a :class:`~compare.render.compile.CompiledScene` of this
    scene with ``area_lights="area"`` to reuse (any ``materials``: only its
    camera and geometry are used). ``pixel_centers``: one ray through each
    pixel's centre (spp = 1, no sampler; for analytic tests).

    Returns a :class:`~compare.render.passes.Render`: ``image`` (H, W, 3)
    float32 linear-RGB radiance, no moments, ``settings`` recording
    ``renderer="phong"`` and every option. Raises ``ValueError`` for the
    normalized model on a material with kd + ks > 1.
    """
    from compare.backend import current

    mi = _vectorized_mitsuba()
    import drjit as dr

    if not isinstance(options, PhongOptions):
        raise TypeError(f"options must be a PhongOptions, got {type(options).__name__}")
    _check_materials(scene, options)
    spp = 1 if pixel_centers else int(spp or scene.render.spp)
    seed = int(scene.render.seed if seed is None else seed)
    if spp < 1:
        raise ValueError(f"spp must be >= 1, got {spp}")
    if compiled is None:
        from compare.render.compile import compile_scene

        conserving = all(m.energy_conserving for m in scene.materials.values())
        # The lc_phong plugin refuses kd + ks > 1; its geometry equals 'diffuse''s.
        compiled = compile_scene(scene, materials="phong" if conserving else "diffuse",
                                 area_lights="area")
    elif compiled.area_lights != "area":
        raise ValueError("render_phong needs a scene compiled with area_lights='area' "
                         f"(emitter shapes present), got {compiled.area_lights!r}")

    width, height = scene.camera.width, scene.camera.height
    sensor = compiled.mi_scene.sensors()[0]
    tables = _tables(mi, compiled)
    ia = options.ambient_ia(scene)
    sources = light_sources(scene, options.area_lights)
    plan = pass_plan(width, height, spp, max_samples=max_samples_per_pass)

    start = time.perf_counter()
    # Interleaved (H * W * 3) accumulator: numpy reads it without a transpose.
    image = dr.zeros(mi.Float, width * height * 3)
    with show_progress(spp, f"{scene.name} phong", enabled=progress) as advance:
        for index, n in enumerate(plan):
            ray, pixel = _camera_rays(mi, dr, sensor, width, height, n, pass_seed(seed, index),
                                      pixel_centers)
            value = _radiance(mi, dr, compiled, options, ray, tables, ia, sources)
            # Box filter: each sample added into its pixel (the n consecutive
            # samples of a pixel; the LLVM backend pre-reduces equal indices).
            base = pixel * 3
            for channel in range(3):
                dr.scatter_reduce(dr.ReduceOp.Add, image, value[channel] * (1.0 / spp),
                                  base + channel)
            dr.eval(image)
            advance(n)
    out = np.array(image.numpy(), dtype=np.float32).reshape(height, width, 3)
    seconds = time.perf_counter() - start
    settings = {
        "renderer": "phong",
        **options.as_dict(),
        "ambient_ia": list(ia),
        "pixel_centers": bool(pixel_centers),
        "materials": compiled.materials,
        "lights": len(sources),
        "variant": current().variant,
        "passes": len(plan),
    }
    return Render(out, spp, seed, seconds, settings)


# ----------------------------------------------------------------------------
# Per-pixel masks for comparisons (same rays as the renders)
# ----------------------------------------------------------------------------

def _pixel_sums(mi, dr, scene: Scene, spp, seed, compiled, per_sample, channels: int,
                max_samples_per_pass=references.MAX_SAMPLES_PER_PASS, need_ka: bool = False):
    """Sum over each pixel's samples of ``per_sample(hit, ray)`` -> list of
    ``channels`` mi.Float; returns an (H, W, channels) float64 array. Uses the
    renders' camera rays, passes and seeds."""
    if compiled is None:
        from compare.render.compile import compile_scene

        compiled = compile_scene(scene, materials="diffuse", area_lights="area")
    width, height = scene.camera.width, scene.camera.height
    sensor = compiled.mi_scene.sensors()[0]
    tables = _tables(mi, compiled)
    sums = dr.zeros(mi.Float, width * height * channels)
    for index, n in enumerate(pass_plan(width, height, spp, max_samples=max_samples_per_pass)):
        ray, pixel = _camera_rays(mi, dr, sensor, width, height, n, pass_seed(seed, index), False)
        si = compiled.mi_scene.ray_intersect(ray, mi.RayFlags.All, True)
        hit = _Hit(mi, dr, si, ray, tables, need_ka=need_ka)
        values = per_sample(compiled, hit)
        for c in range(channels):
            dr.scatter_reduce(dr.ReduceOp.Add, sums, values[c], pixel * channels + c)
        dr.eval(sums)
    return np.array(sums.numpy(), dtype=np.float64).reshape(height, width, channels)


def emitter_coverage(scene: Scene, *, spp: int | None = None, seed: int | None = None,
                     compiled=None,
                     max_samples_per_pass: int = references.MAX_SAMPLES_PER_PASS) -> np.ndarray:
    """(H, W) fraction of each pixel's camera samples that hit an area light's
    shape (either side). Comparisons leave out pixels where it is > 0: they
    show the emitter, which rung R0 replaces by a tiny proxy. Pass the
    renders' ``max_samples_per_pass`` so that the samples are theirs."""
    mi = _vectorized_mitsuba()
    import drjit as dr

    spp = int(spp or scene.render.spp)
    seed = int(scene.render.seed if seed is None else seed)

    def per_sample(compiled, hit):
        return [dr.select(hit.si.is_valid() & ~hit.surface, 1.0, 0.0)]

    return _pixel_sums(mi, dr, scene, spp, seed, compiled, per_sample, 1,
                       max_samples_per_pass)[..., 0] / spp


def ambient_coefficient(scene: Scene, *, spp: int | None = None, seed: int | None = None,
                        compiled=None,
                        max_samples_per_pass: int = references.MAX_SAMPLES_PER_PASS) -> np.ndarray:
    """(H, W, 3) mean over each pixel's camera samples of the ka they hit (0 for
    samples that hit no surface): what the ambient term Ia ka is multiplied
    by, for fitting Ia (:func:`compare.analysis.attribution.fit_ambient`)."""
    mi = _vectorized_mitsuba()
    import drjit as dr

    spp = int(spp or scene.render.spp)
    seed = int(scene.render.seed if seed is None else seed)

    def per_sample(compiled, hit):
        ka = dr.select(hit.surface, hit.ka, 0.0)
        return [ka[0], ka[1], ka[2]]

    return _pixel_sums(mi, dr, scene, spp, seed, compiled, per_sample, 3, max_samples_per_pass,
                       need_ka=True) / spp


def area_light_visibility(scene: Scene, *, samples: int = 16, spp: int | None = None,
                          seed: int | None = None, compiled=None,
                          max_samples_per_pass: int = references.MAX_SAMPLES_PER_PASS) -> np.ndarray:
    """(H, W) visibility fraction of the scene's area lights.

    For every camera sample on a surface, the ``samples:N`` points of all area
    lights that the surface faces (n.l > 0) and that face it (ne.w > 0) each
    cast one shadow ray; the sample's visibility is the unoccluded fraction,
    and the pixel's the mean over its samples that face at least one point.
    NaN where no sample faces any area light (or there is none). Lit,
    penumbra and umbra masks are cut from this (:func:`compare.analysis.attribution.region_masks`).
    """
    mi = _vectorized_mitsuba()
    import drjit as dr

    spp = int(spp or scene.render.spp)
    seed = int(scene.render.seed if seed is None else seed)
    from dataclasses import replace

    area_only = replace(scene, lights=tuple(l for l in scene.lights if l.type == "area"))
    points = [s for s in light_sources(area_only, f"samples:{samples}") if isinstance(s, PointSource)]
    h, w = scene.camera.height, scene.camera.width
    if not points:
        return np.full((h, w), np.nan)

    def per_sample(compiled, hit):
        facing = dr.zeros(mi.Float, dr.width(hit.p))
        visible = dr.zeros(mi.Float, dr.width(hit.p))
        for s in points:
            to_light = mi.Point3f(s.position) - hit.p
            l = dr.normalize(to_light)
            ok = hit.surface & (dr.dot(hit.n, l) > 0.0)
            if s.normal is not None:
                ok &= dr.dot(mi.Vector3f(s.normal), -l) > 0.0
            ray = hit.si.spawn_ray_to(mi.Point3f(s.position))
            seen = ok & ~compiled.mi_scene.ray_test(ray, ok)
            facing += dr.select(ok, 1.0, 0.0)
            visible += dr.select(seen, 1.0, 0.0)
        valid = facing > 0.0
        return [dr.select(valid, visible / dr.maximum(facing, 1.0), 0.0),
                dr.select(valid, 1.0, 0.0)]

    sums = _pixel_sums(mi, dr, scene, spp, seed, compiled, per_sample, 2, max_samples_per_pass)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(sums[..., 1] > 0, sums[..., 0] / np.maximum(sums[..., 1], 1.0), np.nan)


def _vectorized_mitsuba():
    """Mitsuba, or a BackendError saying the Phong renderer needs a vectorised variant."""
    from compare.backend import require_vectorized

    return require_vectorized("the Phong renderer")
