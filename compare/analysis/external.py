"""An image rendered elsewhere, validated against R0 at the pixel centres.

Someone else's Phong renderer (a course's rasterizer, a WebGL shader, three.js)
renders the scene that ``lighting-compare export`` wrote. A deterministic
rasterizer samples each pixel once, at its centre, so its reference is rung R0
evaluated on the ray through each pixel centre
(:func:`compare.render.ladder.r0_at_pixel_centres`), on the triangles the
export wrote (:func:`compare.scene.export_gltf.tessellated_scene`): the two
images then differ by the renderer alone, not by the tessellation. With point,
spot and directional lights (area lights as their ``center`` point lights)
that reference has no noise, so every pixel and channel is compared, against
a tolerance, stated with the result:

``|test - R0| <= RELATIVE_TOLERANCE * R0 + subpixel + FLOAT_FLOOR * peak``

- :data:`RELATIVE_TOLERANCE` (1e-5): GLSL's ``pow`` and ``normalize`` are not
  correctly rounded (the largest error seen in three.js's Lambert and Phong
  terms against their closed forms: 3.1e-6);
- ``subpixel``: a rasterizer snaps each projected vertex to a sub-pixel grid
  (WebGL2 under SwiftShader: 1/16 pixel), so an attribute at a pixel centre
  belongs to a point up to 1/32 pixel away. By the mean value theorem the
  radiance there differs by at most 1/32 times the largest gradient over
  that displacement: :func:`snapping_bound` takes R0's one-sided differences
  in each direction and their largest over the pixel's 3 x 3 neighbourhood
  (the gradient at the centre alone, :func:`compare.external.threejs.subpixel_bound`,
  was exceeded by up to 1.4 times on a sphere's grazing rim and its
  terminator, where the gradient changes within a pixel);
- :data:`FLOAT_FLOOR` times the image's peak: float32 rounding of what is
  summed into a pixel, as the validation's zero-variance units
  (docs/design.md, "Validation: highlights and independent formulas").

Pixels left out, each counted with its reason: those whose centre sees no
surface or an emitter; those whose footprint crosses a silhouette (the shape
hit at a corner of the pixel is not the one hit at its centre), where a
1/32-pixel shift changes the surface; and, for a renderer that draws no
shadows (three.js here), those in a shadow of any light.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from scipy.ndimage import maximum_filter

from compare.external.threejs import SUBPIXEL_BITS
from compare.render.ladder import Compiles, r0_at_pixel_centres
from compare.render.phong import PhongOptions, render_phong
from compare.render.probe import shape_at_pixels
from compare.scene.export_gltf import DEFAULT_TESSELLATION, tessellated_scene
from compare.scene.model import DirectionalLight, Scene

__all__ = [
    "RELATIVE_TOLERANCE",
    "FLOAT_FLOOR",
    "snapping_bound",
    "ExternalValidation",
    "not_applicable",
    "external_reference",
    "validate_image",
    "RENDERERS",
    "ExternalRenderer",
    "lights_for_export",
    "validate_external",
]

#: Relative tolerance of an outside image against R0 (module docstring).
RELATIVE_TOLERANCE = 1e-5

#: Float32 rounding of a pixel's sum, as a fraction of the image's peak (the
#: validation's zero-variance units use the same 16 eps32).
FLOAT_FLOOR = 16 * float(np.finfo(np.float32).eps)

#: The corners of a pixel, as film offsets from its top-left corner.
_CORNERS = ((0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0))


@dataclass(frozen=True)
class ExternalValidation:
    """The verdict on one outside image of one scene.

    ``passed``: True, False, or None when the scene is not applicable to the
    renderer (``reason`` says why; nothing was compared). ``compared``: the
    pixels compared (each on its three channels); ``left_out``: {reason:
    pixels}; ``failing``: pixel x channel units beyond the tolerance;
    ``worst``: the unit furthest beyond it (``x``, ``y``, ``channel``,
    ``test``, ``reference``, ``tolerance``), None when none fails."""

    scene: str
    renderer: str
    passed: bool | None
    compared: int = 0
    left_out: dict = field(default_factory=dict)
    failing: int = 0
    worst: dict | None = None
    tolerance: str = ""
    reason: str = ""

    @property
    def verdict(self) -> str:
        if self.passed is None:
            return f"NOT APPLICABLE: {self.reason}"
        out = ", ".join(f"{n} {why}" for why, n in self.left_out.items() if n)
        left = f"; left out: {out}" if out else ""
        if self.compared == 0:
            return f"FAIL (nothing tested): every pixel was left out{left}"
        if self.passed:
            return f"PASS: {self.compared} pixels x 3 channels within {self.tolerance}{left}"
        w = self.worst
        return (
            f"FAIL: {self.failing} of {3 * self.compared} pixel x channel units beyond "
            f"{self.tolerance}; worst at pixel ({w['x']}, {w['y']}) channel {w['channel']}: "
            f"{w['test']:.7g} against R0's {w['reference']:.7g} (tolerance {w['tolerance']:.3g})"
            f"{left}"
        )


def snapping_bound(radiance, *, bits: int = SUBPIXEL_BITS) -> np.ndarray:
    """(H, W, C) bound on |L(snapped point) - L(pixel centre)| for a
    rasterizer with ``bits`` sub-pixel bits: 2^-(bits+1) pixel per axis times
    the largest one-sided difference of ``radiance`` along that axis over the
    pixel's 3 x 3 neighbourhood (module docstring), W/(m^2 sr)."""
    r = np.asarray(radiance, np.float64)
    shift = 2.0 ** -(bits + 1)
    total = np.zeros_like(r)
    for axis in (0, 1):
        d = np.abs(np.diff(r, axis=axis))
        pad = [(0, 0)] * r.ndim
        pad[axis] = (1, 1)
        d = np.pad(d, pad, mode="edge")  # the differences on each side of a pixel
        size = [1] * r.ndim
        size[axis] = 2
        both = maximum_filter(d, size=size, origin=[0] * r.ndim)
        both = both[tuple(slice(1, None) if a == axis else slice(None) for a in range(r.ndim))]
        total += maximum_filter(both, size=(3, 3) + (1,) * (r.ndim - 2))
    return shift * total


def not_applicable(scene: Scene, *, model: str = "lambert") -> str | None:
    """Why ``scene`` cannot validate an outside renderer of ``model``
    (``"lambert"``: Lambert's law only), or None when it can. R0 is the
    normalized Phong BSDF with hard shadows under point, spot, directional and
    ``center`` area lights; a Lambert renderer matches it where ks = 0."""
    if any(m.transparent for m in scene.materials.values()):
        return "a transparent material (R0 traces a mask; a rasterizer blends in draw order)"
    if scene.lights_of("constant") or scene.lights_of("envmap"):
        return "an environment light (R0 has none; a rasterizer's would be an ambient term)"
    if scene.lights_of("ambient"):
        return "an ambient light (R0 has none)"
    if model == "lambert" and any(max(m.ks) > 0.0 for m in scene.materials.values()):
        return "a specular lobe (ks > 0), which a Lambert renderer does not have"
    if any(m.textured for m in scene.materials.values()):
        return "a texture (its filtering differs between renderers)"
    return None


def external_reference(scene: Scene, *, tessellation: int = DEFAULT_TESSELLATION) -> tuple:
    """(R0 image (H, W, 3), {reason: (H, W) bool left out}, the exported
    triangles' :class:`~compare.render.ladder.Compiles`) of ``scene`` for an
    outside image: R0 at the pixel centres of the exported triangles, and the
    pixels left out (module docstring) but for shadows."""
    tessellated = tessellated_scene(scene, tessellation)
    compiles = Compiles(tessellated)  # each mode compiled once, for R0, the probes and shadows
    compiled = compiles.get("phong", "center")
    centre = shape_at_pixels(compiled)
    edge = np.zeros(centre.shape, bool)
    for corner in _CORNERS:
        edge |= shape_at_pixels(compiled, corner) != centre
    reference = r0_at_pixel_centres(tessellated, compiles=compiles).image
    left = {
        "see no surface or an emitter": centre < 0,
        "lie on a silhouette": (centre >= 0) & edge,
    }
    return reference, left, compiles


def _shadowed(compiles: Compiles) -> np.ndarray:
    """(H, W) bool: the pixel centre's point is in a shadow of some light: the
    Phong renderer's hard shadows change its radiance there."""
    scene, compiled = compiles.scene, compiles.get("phong", "area")  # the Phong renderer's compile
    options = dict(model="normalized", area_lights="center", ambient="off")
    hard = render_phong(
        scene, PhongOptions(shadows="hard", **options), pixel_centers=True, compiled=compiled
    )
    none = render_phong(
        scene, PhongOptions(shadows="none", **options), pixel_centers=True, compiled=compiled
    )
    return (np.asarray(hard.image) != np.asarray(none.image)).any(axis=-1)


def validate_image(
    scene: Scene,
    image,
    *,
    renderer: str,
    model: str = "lambert",
    shadows: bool = True,
    tessellation: int = DEFAULT_TESSELLATION,
    quantum: float = 0.0,
) -> ExternalValidation:
    """The verdict on ``image`` ((H, W, 3) linear radiance, rendered elsewhere
    from the export of ``scene`` at its resolution, one sample at each pixel
    centre) against R0 at the pixel centres (module docstring). ``shadows``:
    False for a renderer that draws none (its shadowed pixels are left out).
    ``quantum``: the image's radiance step where it was quantised (a 16-bit
    PNG: :func:`compare.external.command.png_quantum`): half of it is added
    to the tolerance. Raises ValueError for an image of the wrong shape or
    with NaN or inf."""
    why = not_applicable(scene, model=model)
    if why is not None:
        return ExternalValidation(scene.name, renderer, None, reason=why)
    w, h = scene.camera.width, scene.camera.height
    test = np.asarray(image, np.float64)
    if test.shape != (h, w, 3):
        raise ValueError(
            f"{renderer}: the image is {test.shape}, the scene needs ({h}, {w}, 3): render the "
            "export at the scene's width and height"
        )
    if not np.isfinite(test).all():
        bad = int((~np.isfinite(test)).any(axis=-1).sum())
        raise ValueError(f"{renderer}: the image has NaN or inf in {bad} pixel(s)")
    reference, left, compiles = external_reference(scene, tessellation=tessellation)
    if not shadows:
        left["are in a shadow (the renderer draws none)"] = _shadowed(compiles)
    out = np.zeros((h, w), bool)
    counts = {}
    for reason, where in left.items():
        counts[reason] = int((where & ~out).sum())
        out |= where
    mask = ~out
    r = reference.astype(np.float64)
    peak = float(r.max()) if r.size else 0.0
    tolerance = (
        RELATIVE_TOLERANCE * np.abs(r) + snapping_bound(r) + FLOAT_FLOOR * peak + 0.5 * quantum
    )
    excess = np.abs(test - r) - tolerance  # > 0: beyond the tolerance
    units = excess[mask]
    failing = int((units > 0).sum())
    worst = None
    if failing:
        flat = np.where(mask[..., None], excess, -np.inf)
        y, x, c = np.unravel_index(int(np.argmax(flat)), flat.shape)
        worst = {
            "x": int(x),
            "y": int(y),
            "channel": "RGB"[c],
            "test": float(test[y, x, c]),
            "reference": float(r[y, x, c]),
            "tolerance": float(tolerance[y, x, c]),
        }
    words = (
        f"{RELATIVE_TOLERANCE:g} x R0 + the vertex snapping of 1/32 pixel "
        f"+ {FLOAT_FLOOR:.3g} x peak"
        + (f" + half the image's quantum {quantum:.3g}" if quantum else "")
    )
    compared = int(mask.sum())
    return ExternalValidation(
        scene.name,
        renderer,
        compared > 0 and failing == 0,
        compared,
        counts,
        failing,
        worst,
        words,
    )


#: The outside renderers the project can run itself, by name: (the lighting
#: model a scene must have to validate it, whether it draws shadows, the
#: three.js harness's material).
RENDERERS = {
    "threejs-lambert": ("lambert", False, "lambert"),
    "threejs-phong": ("lambert", False, "phong"),
}


def lights_for_export(scene: Scene) -> Scene:
    """``scene`` as an outside renderer gets it: an environment map replaced
    by its :data:`~compare.render.environment.DEFAULT_LIGHTS` median-cut
    directional lights (:func:`compare.render.environment.environment_lights`),
    the lights the classic Phong image has for it, so that a renderer without
    image-based lighting (three.js's harness) is lit as the lecture's Phong is
    and one with it does not count the map twice."""
    maps = scene.lights_of("envmap")
    if not maps:
        return scene
    from compare.render.environment import environment_lights  # noqa: PLC0415 - reads the map, only for a scene with one

    lights = [light for light in scene.lights if light.type != "envmap"]
    for source in environment_lights(maps[0]):
        lights.append(
            DirectionalLight(tuple(source.direction), tuple(float(v) for v in source.irradiance))
        )
    return replace(scene, lights=tuple(lights))


class ExternalRenderer:
    """Renders scenes elsewhere, one call per scene: ``renderer`` a name of
    :data:`RENDERERS` (the three.js harness: one browser for all of a run's
    scenes) or a command template with ``{scene}`` and ``{out}``
    (:mod:`compare.external.command`). Each scene is exported to glTF in a
    scratch folder first. Use as a context manager (the browser and the folder
    are closed after it). ``fault``: the harness's deliberate fault, for tests."""

    def __init__(self, renderer: str, *, timeout_s: float = 120.0, fault: str | None = None):
        self.renderer = renderer
        self.named = RENDERERS.get(renderer)
        self.model, self.shadows = (self.named[0], self.named[1]) if self.named else ("phong", True)
        self.timeout_s = timeout_s
        self.fault = fault
        self._harness = None
        self._folder = None
        self._count = 0

    def __enter__(self) -> "ExternalRenderer":
        import tempfile  # noqa: PLC0415 - only an external render needs a scratch folder

        self._folder = tempfile.TemporaryDirectory(prefix="lc-external-")
        return self

    def __exit__(self, *exc) -> None:
        if self._harness is not None:
            self._harness.__exit__(None, None, None)
            self._harness = None
        if self._folder is not None:
            self._folder.cleanup()
            self._folder = None

    def render(self, scene: Scene) -> np.ndarray:
        """(H, W, 3) float32: ``scene`` exported (:func:`lights_for_export`)
        and rendered by the renderer."""
        from compare.scene.export_gltf import write_export  # noqa: PLC0415 - the exporter, for external runs only

        folder = Path(self._folder.name) / f"{self._count:03d}"
        self._count += 1
        written = write_export(lights_for_export(scene), folder, fmt="gltf")
        gltf = next(p for p in written if str(p).endswith(".gltf"))
        if self.named:
            if self._harness is None:
                from compare.external.threejs import ThreejsHarness  # noqa: PLC0415 - starts Node and Chromium

                self._harness = ThreejsHarness(timeout_s=self.timeout_s).__enter__()
            return self._harness.render(gltf, material=self.named[2], fault=self.fault).image
        from compare.external.command import run_command  # noqa: PLC0415 - a command runs only here

        width, height = scene.camera.width, scene.camera.height
        return run_command(self.renderer, gltf, folder, width, height, timeout_s=self.timeout_s)


def validate_external(
    scenes, renderer: str, *, timeout_s: float = 120.0, fault: str | None = None
) -> list[ExternalValidation]:
    """Render each scene with ``renderer`` (:class:`ExternalRenderer`) and
    validate the image (:func:`validate_image`). A command must draw shadows
    and implement Lambert's law or the normalized Phong BRDF (scenes with a
    specular lobe are compared too); three.js's renderers are validated on
    the Lambertian scenes. A scene the renderer cannot take is NOT
    APPLICABLE, nothing rendered."""
    results = []
    with ExternalRenderer(renderer, timeout_s=timeout_s, fault=fault) as outside:
        for scene in scenes:
            why = not_applicable(scene, model=outside.model)
            if why is not None:
                results.append(ExternalValidation(scene.name, renderer, None, reason=why))
                continue
            image = outside.render(scene)
            results.append(
                validate_image(
                    scene, image, renderer=renderer, model=outside.model, shadows=outside.shadows
                )
            )
    return results
