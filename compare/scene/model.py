"""The validated scene: immutable records, and the transforms that place shapes.

Conventions: positions in scene units (metres), angles in degrees, colours
as linear RGB (Rec.709 primaries), each an (r, g, b) tuple of floats;
point-light intensity in W/sr, directional irradiance in W/m^2, area-light
radiance in W/(m^2 sr). :mod:`compare.scene.load` builds these records from a
scene file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "Camera",
    "Material",
    "Shape",
    "PointLight",
    "SpotLight",
    "DirectionalLight",
    "AreaLight",
    "AmbientLight",
    "ConstantLight",
    "EnvmapLight",
    "RenderSettings",
    "Scene",
    "rotation_matrix",
    "transform_matrix",
    "rgb3",
    "emission_key",
    "peak_emission",
    "likely_culprit",
    "DEFAULT_SHININESS",
    "ONE_SIDED_BSDFS",
    "Approximation",
]

#: The Phong exponent n of a material that gives none: a scene file's material
#: (:mod:`compare.scene.load`) and the ``lc_phong`` plugin (:mod:`compare.shading.bsdf`).
DEFAULT_SHININESS = 1.0

#: Mitsuba BSDF plugins that reflect on their front side only: black where the
#: viewer or the light is behind the surface (cos(theta) <= 0 in the shading
#: frame), unless wrapped in ``twosided``. Checked by rendering each from both
#: sides (tests/render/test_compile.py); the transmitting ones (dielectrics,
#: a principled BSDF with spec_trans > 0) shade both sides.
ONE_SIDED_BSDFS = (
    "diffuse",
    "plastic",
    "roughplastic",
    "conductor",
    "roughconductor",
    "principled",
)


# ----------------------------------------------------------------------------
# Records
# ----------------------------------------------------------------------------

RGB = tuple  # (r, g, b) floats


def rgb3(value) -> RGB:
    if isinstance(value, (int, float)):
        return (float(value),) * 3
    return tuple(float(x) for x in value)


@dataclass(frozen=True)
class Camera:
    """A pinhole camera looking from ``origin`` at ``target``; fov in degrees
    along ``fov_axis`` ('x' horizontal, 'y' vertical)."""

    origin: tuple
    target: tuple
    up: tuple
    fov: float
    fov_axis: str
    width: int
    height: int


@dataclass(frozen=True)
class Material:
    """Phong coefficients, each a linear RGB triple in [0, 1].

    ``shininess`` is the Phong exponent n; ``ka`` defaults to ``kd``;
    ``physical`` is an optional physically based override for the R3 rung
    (a dict with a Mitsuba BSDF ``type`` and its parameters).

    ``transmission`` kt in [0, 1] is the fraction of light that passes through
    the surface (the lecture's transparency), ``ior`` its index of refraction
    (relative to the outside, > 0). The Phong renderer blends the surface's
    own colour, weighted 1 - kt, over the kt-weighted light from behind
    (``alpha``: straight through; ``refract``: along Snell's refracted ray);
    rungs R0-R2 trace the alpha model (Mitsuba's ``mask``, opacity 1 - kt), the
    physical rungs a dielectric with the ``ior`` (:mod:`compare.render.compile`).

    kd + ks > 1 in a channel is allowed (the scene warns): the classic and
    Blinn models use ``ks`` as given; everything built on the energy-conserving
    BRDF (the normalized variant, the Phong BSDF of rungs R0-R2, validation)
    uses :attr:`conserving_ks`.
    """

    name: str
    kd: RGB
    ks: RGB
    ka: RGB
    shininess: float
    physical: dict | None = None
    transmission: float = 0.0
    ior: float = 1.5
    kd_texture: dict | None = None
    kd_max: RGB | None = None
    ka_texture: bool = False
    twosided: bool = True
    spectra: dict = field(default_factory=dict)

    # ``spectra``: {"kd" | "ks" | "ka": Spectrum} where the scene file gives a
    # spectrum (compare.scene.spectra); the field itself is then its RGB meaning.
    # ``twosided`` False: the ``physical`` BSDF is rendered as given (an imported
    # scene's own BSDF, one-sided where the user's is), not wrapped in twosided
    # nor blended with a dielectric; where it is one-sided (:attr:`one_sided`),
    # every other render is one-sided too.

    @property
    def one_sided(self) -> bool:
        """The material reflects on its front side only, in every render: its
        ``physical`` BSDF is rendered as given (``twosided`` False) and is an
        opaque one of :data:`ONE_SIDED_BSDFS`. Rungs R0-R2 then leave the Phong
        BSDF unwrapped (one-sided too) and the Phong renderer shades the back
        face black, as R3 does (:mod:`compare.render.compile`)."""
        return (
            self.physical is not None
            and not self.twosided
            and not self.transparent
            and self.physical.get("type") in ONE_SIDED_BSDFS
        )

    @property
    def textured(self) -> bool:
        """kd is a texture (``kd_texture``: the scene file's table, its file
        resolved), evaluated at the hit's uv by both renderers; ``kd`` is then
        the texture's mean, ``kd_max`` its per-channel maximum, and
        ``ka_texture`` says ka is the same texture (ka not given)."""
        return self.kd_texture is not None

    @property
    def transparent(self) -> bool:
        """kt > 0: light passes through the surface."""
        return self.transmission > 0.0

    @property
    def energy_conserving(self) -> bool:
        """kd + ks <= 1 in every channel (the normalized BRDF requires it)."""
        return all(d + s <= 1.0 + 1e-9 for d, s in zip(self.kd_max or self.kd, self.ks))

    @property
    def conserving_ks(self) -> RGB:
        """ks as the energy-conserving BRDF uses it (the normalized variant and the
        Phong BSDF of rungs R0-R2; the classic and Blinn models use ks as given):
        min(ks, 1 - kd) per channel, never negative; ``ks`` itself when
        :attr:`energy_conserving`."""
        return tuple(max(0.0, min(s, 1.0 - d)) for d, s in zip(self.kd_max or self.kd, self.ks))


@dataclass(frozen=True)
class Shape:
    """One piece of geometry in object space, placed by ``transform``.

    Object-space definitions (Mitsuba's): sphere of ``radius`` at ``center``;
    rectangle [-w/2, w/2] x [-h/2, h/2] in z = 0, normal +z; disk of ``radius``
    in z = 0, normal +z; cube [-s/2, s/2]^3; cylinder of ``radius`` from
    ``p0`` to ``p1`` (no caps); mesh from ``file`` (absolute, resolved), or,
    for an imported scene, from arrays (``params["arrays"]``, a
    :class:`~compare.scene.imported.MeshArrays`). ``transform`` is a tuple of
    ("translate" | "rotate" | "scale" | "matrix", value) applied in the listed
    order (a matrix: 4 x 4, row-major, column vectors).
    """

    type: str
    material: str | None
    params: dict
    transform: tuple = ()

    def to_world(self) -> np.ndarray:
        """4 x 4 object-to-world matrix (column vectors: p_world = M @ p)."""
        return transform_matrix(self.transform)


@dataclass(frozen=True)
class PointLight:
    """Isotropic point light: ``intensity`` I in W/sr (RGB) at ``position``.

    ``attenuation``: None (the physical inverse square 1 / d^2) or OpenGL's
    (kc, kl, kq), 1 / (kc + kl d + kq d^2) in its place: the Phong renderer
    only (Mitsuba and validation keep the inverse square)."""

    position: tuple
    intensity: RGB
    attenuation: tuple | None = None
    type: str = "point"
    spectrum: object = None  # the colour's Spectrum where the file gives one (RGB: its meaning)


@dataclass(frozen=True)
class SpotLight:
    """Spot light at ``position`` pointing along ``direction`` (unit, world).

    ``intensity`` I (W/sr, RGB) is the peak, on the axis: I f(gamma) toward a
    receiver at angle gamma off the axis. ``cutoff_angle`` and ``beam_width``
    (degrees, 0 < beam_width <= cutoff_angle <= 90): f is 0 beyond the cutoff.
    ``falloff``: ``"mitsuba"`` (Mitsuba's ``spot``: 1 inside the beam, linear
    in gamma to 0 at the cutoff) or ``"opengl"`` (cos(gamma)^``spot_exponent``
    inside the cutoff), the Phong renderer's choice; Mitsuba always renders
    its own profile. ``attenuation`` as :class:`PointLight`.
    """

    position: tuple
    direction: tuple
    intensity: RGB
    cutoff_angle: float = 20.0
    beam_width: float = 15.0
    falloff: str = "mitsuba"
    spot_exponent: float = 0.0
    attenuation: tuple | None = None
    type: str = "spot"
    spectrum: object = None  # the colour's Spectrum where the file gives one (RGB: its meaning)


@dataclass(frozen=True)
class DirectionalLight:
    """Distant light travelling along ``direction`` (unit, from the light into
    the scene); ``irradiance`` E0 in W/m^2 on a surface facing it."""

    direction: tuple
    irradiance: RGB
    type: str = "directional"
    spectrum: object = None  # the colour's Spectrum where the file gives one (RGB: its meaning)


@dataclass(frozen=True)
class AreaLight:
    """One-sided emitting ``shape`` of uniform ``radiance`` Le, W/(m^2 sr),
    emitting on the side its normal points to (both sides for a sphere: outward)."""

    shape: Shape
    radiance: RGB
    type: str = "area"
    spectrum: object = None  # the colour's Spectrum where the file gives one (RGB: its meaning)


@dataclass(frozen=True)
class AmbientLight:
    """The Phong ambient intensity Ia (RGB, radiance units): L_a = Ia ka."""

    ia: RGB
    type: str = "ambient"
    spectrum: object = None  # the colour's Spectrum where the file gives one (RGB: its meaning)


@dataclass(frozen=True)
class ConstantLight:
    """A uniform environment of radiance Le (RGB, W/(m^2 sr)) from every
    direction (Mitsuba's ``constant``). Rungs R0E-R4 light the surfaces with
    it (R0E as shadowed direct light, :mod:`compare.render.matched`; R1-R4 as
    Mitsuba's ``constant`` emitter); the Phong renderer takes it as the
    ambient term Ia = Le (with ka = kd, Ia ka is a diffuse surface's response
    to the unoccluded sky: ambient plus the environment step shows the sky's
    occlusion); R0 lights no surface with it. A ray that misses sees Le in
    every render (docs/design.md#r0e-the-environment-rung)."""

    radiance: RGB
    type: str = "constant"
    spectrum: object = None  # the colour's Spectrum where the file gives one (RGB: its meaning)


@dataclass(frozen=True)
class EnvmapLight:
    """An environment map (Mitsuba's ``envmap``): the radiance L(w) seen in
    each direction w, from a lat-long image ``filename`` (an absolute path:
    OpenEXR or Radiance HDR) of linear Rec.709 RGB in W/(m^2 sr), times
    ``scale``, in Mitsuba's convention (+y up in the map's frame;
    :mod:`compare.shading.environment`) turned into the world by the rotation
    ``transform`` (as a shape's: a list of steps). Rungs R0E-R4 light the
    surfaces with the whole map (R0E as shadowed direct light; R1-R4 with
    Mitsuba's importance-sampled ``envmap``); R0 and the Phong renderer's
    chain variants with its ``lights:N`` median-cut directional lights (hard
    shadows), so that the environment step is the whole map against them. A ray
    that misses sees L in every render (docs/design.md#environment-maps)."""

    filename: str
    scale: float = 1.0
    transform: tuple = ()
    type: str = "envmap"
    spectrum: object = None  # always None: a map is RGB

    def to_world(self) -> np.ndarray:
        """4 x 4 map-to-world matrix (a rotation; column vectors: w_world = M @ w)."""
        return transform_matrix(self.transform)


@dataclass(frozen=True)
class Approximation:
    """Something a scene file asks for that the comparison cannot render as
    written (an import approximation), accepted with ``--approximate``.

    ``where`` (``FILE:LINE``) and ``element`` (``<rfilter type='gaussian'>``)
    name the source element, ``feature`` what it asks for, ``instead`` what
    every render does in its place. Every render does the same, the Phong
    pass and every rung, R3 included, so no step of the ladder carries it;
    what the comparison then lacks is the difference between the scene as
    written and the scene as rendered (docs/design.md, "Import approximations").
    """

    where: str
    element: str
    feature: str
    instead: str

    @property
    def source(self) -> str:
        """The element and its place, as a mapping row names it."""
        return f"{self.element} ({self.where})"

    def __str__(self) -> str:
        return f"{self.source}: {self.feature}: {self.instead}"


@dataclass(frozen=True)
class RenderSettings:
    """Defaults: samples per pixel, seed, the path tracer's max depth, and the
    display exposure (stops) used for the scene's PNGs and display metrics."""

    spp: int = 64
    seed: int = 0
    max_depth: int = 8
    exposure: float = 0.0


@dataclass(frozen=True)
class Scene:
    """A validated scene. ``path`` is the source file (None if parsed from a dict);
    ``source_hash`` is the SHA-256 of its content and meshes; ``warnings``
    lists allowed-but-suspicious settings (kd + ks > 1, see :class:`Material`) and
    an import's approximations; ``origin`` is the
    :class:`~compare.scene.imported.ImportResult` of a scene read from Mitsuba
    XML or OBJ (None for the project's TOML)."""

    name: str
    description: str
    camera: Camera
    materials: dict
    shapes: tuple
    lights: tuple
    render: RenderSettings
    path: str | None = None
    source_hash: str = ""
    warnings: tuple = field(default=())
    origin: object = None

    def lights_of(self, kind: str) -> list:
        return [light for light in self.lights if light.type == kind]

    @property
    def approximations(self) -> tuple:
        """The import approximations of the scene (:class:`Approximation`, each
        accepted with ``--approximate``; empty for the project's TOML): an
        importer's result lists them (``origin.approximations``)."""
        return tuple(getattr(self.origin, "approximations", ()) or ())

    @property
    def own_exposure(self) -> bool:
        """Whether the scene file gives its display exposure: always for the
        project's TOML (default 0), for an imported scene only where its
        document sets ``render.exposure`` (an OBJ overlay); otherwise the
        comparison chooses one from the reference (compare.analysis.exposure)."""
        if self.origin is None:
            return True
        document = getattr(self.origin, "document", None) or {}
        return "exposure" in (document.get("render") or {})

    @property
    def ambient(self) -> RGB:
        """Sum of the scene's ambient lights' Ia and constant lights' Le (zero if none)."""
        total = np.zeros(3)
        for light in self.lights_of("ambient"):
            total += light.ia
        for light in self.lights_of("constant"):
            total += light.radiance
        return tuple(float(x) for x in total)


# ----------------------------------------------------------------------------
# What a light delivers
# ----------------------------------------------------------------------------

#: The scene-file key of each light type's emission.
_EMISSION_KEYS = {
    "point": "intensity",
    "spot": "intensity",
    "directional": "irradiance",
    "area": "radiance",
    "ambient": "Ia",
    "constant": "radiance",
    "envmap": "scale",  # the pixels' radiance times this (its file's values are checked on reading)
}


def emission_key(light) -> str:
    """The scene-file key of ``light``'s emission (``intensity``, ``radiance``, ...)."""
    return _EMISSION_KEYS[light.type]


def _emission(light) -> RGB:
    if light.type == "envmap":
        return (float(light.scale),) * 3
    return light.ia if light.type == "ambient" else getattr(light, emission_key(light))


def peak_emission(light, *, attenuated: bool = True) -> float:
    """The largest value ``light`` puts into a render per unit of geometry and
    BRDF, in its emission's units: the largest channel of its emission (RGB;
    for a spectrum also its largest spectral value), and for a point or spot
    light with OpenGL attenuation (kc, kl, kq) the largest of
    I / (kc + kl d + kq d^2), which is I / kc (at d -> 0) when kc > 0.

    With kc = 0 the attenuated term grows without bound as d -> 0, as the
    physical inverse square I / d^2 does: the bound then depends on the
    distance to the nearest surface, which this does not know (it returns
    max I, the value at d = 1 m of the inverse square).

    ``attenuated=False``: the emission alone (without I / kc).

    Example: intensity 1e17 W/sr with attenuation (1e-30, 0, 0) delivers
    1e17 / 1e-30 = 1e47.
    """
    peak = max(_emission(light))
    spectrum = getattr(light, "spectrum", None)
    if spectrum is not None:
        peak = max(peak, float(np.max(spectrum.values)))
    attenuation = getattr(light, "attenuation", None) if attenuated else None
    if attenuation is not None and attenuation[0] > 0.0:
        peak = peak / attenuation[0]
    return float(peak)


def likely_culprit(scene) -> str:
    """The scene-file field most likely responsible for a render that holds
    non-finite values: the emission of the light that delivers the most
    (:func:`peak_emission`), with its value; its attenuation's kc when that
    is what makes it large. One phrase, for an error message."""
    if not scene.lights:
        return "no light (nothing in the scene file explains it)"
    i, light = max(enumerate(scene.lights), key=lambda item: peak_emission(item[1]))
    peak = peak_emission(light)
    attenuation = getattr(light, "attenuation", None)
    if attenuation is not None and 0.0 < attenuation[0] < 1.0:
        return (
            f"lights[{i}].attenuation[0] (kc = {attenuation[0]:g} with "
            f"{emission_key(light)} up to {max(_emission(light)):g}: I / kc = {peak:g}, "
            "the brightest light)"
        )
    return f"lights[{i}].{emission_key(light)} (up to {peak:g}, the brightest light)"


# ----------------------------------------------------------------------------
# Transforms
# ----------------------------------------------------------------------------


def rotation_matrix(axis, angle_deg) -> np.ndarray:
    """3 x 3 right-handed rotation by ``angle_deg`` about ``axis`` (Rodrigues)."""
    a = np.asarray(axis, dtype=np.float64)
    a = a / np.linalg.norm(a)
    t = math.radians(angle_deg)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(t) * k + (1 - math.cos(t)) * (k @ k)


def transform_matrix(steps) -> np.ndarray:
    """4 x 4 matrix of a list of (op, value) steps, the first applied first."""
    m = np.eye(4)
    for op, value in steps:
        step = np.eye(4)
        if op == "translate":
            step[:3, 3] = value
        elif op == "scale":
            step[:3, :3] = np.diag(rgb3(value))
        elif op == "rotate":
            step[:3, :3] = rotation_matrix(value["axis"], value["angle"])
        elif op == "matrix":
            step = np.asarray(value, dtype=np.float64).reshape(4, 4)
        else:  # pragma: no cover - the schema forbids it
            raise ValueError(f"unknown transform {op!r}")
        m = step @ m
    return m
