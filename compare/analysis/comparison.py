"""One scene, compared end to end: ladder, Phong variants, metrics, attribution, regions.

:func:`compare_scene` is what ``lighting-compare compare SCENE`` runs and
what the report is made from; it returns a :class:`SceneComparison` value
(use it from a notebook as well). Data flows one way: scene -> renders
(ladder from the cache where possible, Phong variants) -> numbers.

Every metric compares a Phong variant (test) with rung R4 (reference, the
physically based path tracer) over the pixels that do not see an emitter
directly.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field, replace

import numpy as np

from compare.analysis.attribution import (
    attribute,
    fit_ambient,
    region_masks,
    region_table,
    step_images,
)
from compare.analysis.batch_stats import batch_rgb, metric_intervals
from compare.analysis.exposure import RULE as EXPOSURE_RULE
from compare.analysis.exposure import key_exposure
from compare.analysis.metrics import compute_all, luminance
from compare.analysis.patches import patch_table
from compare.analysis.statistics import confidence_intervals, luminance_noise
from compare.analysis.validation import shared_test
from compare.render.cache import Cache, resolve_cache
from compare.render.ladder import RUNG_NAMES, Compiles, has_spectra, has_transparency, render_ladder
from compare.render.phong import PhongOptions, render_phong_pass
from compare.render.probe import shape_at_pixels
from compare.render.passes import Render
from compare.provenance import machine, versions
from compare.analysis.quality import QUALITIES, Quality, resolve_quality, scaled_scene
from compare.scene import Scene, load_scene

__all__ = [
    "Quality",
    "QUALITIES",
    "VariantSpec",
    "variant_specs",
    "has_mesh",
    "ImageEntry",
    "SceneComparison",
    "compare_scene",
    "compare_scaled_scene",
    "scaled_scene",
    "REFERENCE",
]

#: The rung every Phong variant is measured against.
REFERENCE = "R4"
#: The headline's largest effect when no step is beyond the reference noise.
NO_EFFECT = "none beyond the reference noise"
#: ... and when steps are, but modelling any one of them alone would make the
#: total error larger: their errors cancel (the page names the pairs).
NO_SINGLE_EFFECT = "none alone: modelling any one effect by itself would increase the total error"
#: The key of the classic variant without its ambient term (P0 of the attribution).
NO_AMBIENT = "classic_no_ambient"
#: Below this RMSE, relative to the reference's mean luminance, the headline
#: names no "largest effect": the images agree to float precision.
AGREEMENT = 1e-5


@dataclass(frozen=True)
class VariantSpec:
    key: str
    label: str
    options: PhongOptions
    description: str


def has_mesh(scene) -> bool:
    """Whether ``scene`` has a ``mesh`` shape (where the Gouraud variant differs)."""
    return any(shape.type == "mesh" for shape in scene.shapes)


def variant_specs(
    samples: int = 16,
    *,
    meshes: bool = False,
    transparent: bool = False,
    environment_map: bool = False,
) -> list[VariantSpec]:
    """The Phong variants of every comparison; ``classic`` is the headline one.
    ``meshes`` (:func:`has_mesh` of the scene) adds the Gouraud variant,
    ``transparent`` (:func:`~compare.render.ladder.has_transparency`) the
    refracting one, ``environment_map`` (an ``envmap`` light) the one that
    takes the map as an ambient term. Every variant without its own
    ``transparency`` blends transparent surfaces in ``alpha`` mode (what R0-R2
    trace); every variant without its own ``environment`` takes a map as its
    median-cut directional lights (what R0 renders)."""
    specs = [
        VariantSpec(
            "classic",
            "Phong, hard shadows",
            PhongOptions("phong", "hard", "center", "scene"),
            "the lecture's model: one point light per area light, shadow rays, ambient",
        ),
        VariantSpec(
            "fixed_function",
            "Phong, no shadows",
            PhongOptions("phong", "none", "center", "scene"),
            "the fixed-function pipeline: no shadows at all",
        ),
        VariantSpec(
            "blinn",
            "Blinn-Phong, hard shadows",
            PhongOptions("blinn", "hard", "center", "scene"),
            "(n.h)^n instead of (r.v)^n",
        ),
        VariantSpec(
            "normalized",
            "normalized Phong, no ambient",
            PhongOptions("normalized", "hard", "center", "off"),
            "the energy-conserving BRDF of the path tracer's rungs R0-R2",
        ),
        VariantSpec(
            "area_samples",
            f"Phong, samples:{samples}",
            PhongOptions("phong", "hard", f"samples:{samples}", "scene"),
            f"each area light as {samples} stratified point lights",
        ),
    ]
    if meshes:
        specs.append(
            VariantSpec(
                "gouraud",
                "Phong, Gouraud shading",
                PhongOptions("phong", "hard", "center", "scene", shading="gouraud"),
                "the model at each mesh vertex (vertex normals, shadows at the vertices), "
                "colours interpolated across the triangle",
            )
        )
    if transparent:
        specs.append(
            VariantSpec(
                "refract",
                "Phong, refraction",
                PhongOptions("phong", "hard", "center", "scene", transparency="refract"),
                "view rays refracted by Snell's law through transparent surfaces (Whitted, no "
                "Fresnel); shadow rays still straight",
            )
        )
    if environment_map:
        specs.append(
            VariantSpec(
                "envmap_ambient",
                "Phong, map as ambient",
                PhongOptions("phong", "hard", "center", "scene", environment="ambient"),
                "the environment map as an ambient term, its mean radiance, instead of its "
                "median-cut lights: no highlight, no shadow from it",
            )
        )
        specs.append(
            VariantSpec(
                "envmap_ibl",
                "Phong, image-based light",
                PhongOptions("phong", "hard", "center", "scene", environment="ibl"),
                "the map as games light with it, unshadowed: nine spherical-harmonic "
                "coefficients' irradiance for the diffuse term, Phong-lobe prefiltered maps for "
                "the highlight",
            )
        )
    return specs


def scene_variant_specs(scene: Scene, samples: int) -> list[VariantSpec]:
    """:func:`variant_specs` for ``scene``: its meshes, transparent materials and
    environment maps choose the extra variants."""
    return variant_specs(
        samples,
        meshes=has_mesh(scene),
        transparent=has_transparency(scene),
        environment_map=bool(scene.lights_of("envmap")),
    )


@dataclass(frozen=True)
class ImageEntry:
    """A render in the comparison: ``kind`` "rung" or "variant"; ``same_as``
    names the rung it repeats (not rendered twice)."""

    key: str
    label: str
    kind: str
    description: str
    render: object
    same_as: str | None = None


@dataclass
class SceneComparison:
    """The comparison of one scene, as values (see the module doc).

    ``images[key]``: an :class:`ImageEntry` per Phong variant and rung (each
    render with its per-pixel XYZ moments); ``metrics[v]`` / ``intervals[v]``: {name: MetricResult} / {name: Interval}
    of variant ``v`` against R4; ``noise[v]``: luminance MSE, the reference's
    noise term and their difference; ``maps[v]``: {"absolute", "relative",
    "delta_e", "flip": (H, W) float64} error maps against R4, computed once
    with the metrics and reused by the report; ``mask``: (H, W) pixels compared;
    ``validation``: the shared-sample z-test of the normalized variant
    against R0; ``exposure``: the display exposure (stops) of the PNGs and
    display metrics, the scene's, or chosen by ``exposure_rule``
    (:mod:`compare.analysis.exposure`) for an imported scene that gives none;
    ``skipped``: variants not rendered and why (none since every
    variant renders every valid scene; kept for the report's format).
    """

    scene: Scene
    quality: Quality
    images: dict
    mask: np.ndarray
    metrics: dict
    intervals: dict
    noise: dict
    attribution: object
    regions: list
    region_masks: dict
    fitted_ambient: object
    validation: object
    skipped: dict
    provenance: dict
    timings: dict = field(default_factory=dict)
    exposure: float = 0.0
    maps: dict = field(default_factory=dict)
    patches: list = field(default_factory=list)
    exposure_rule: str = ""  # how the exposure was chosen, "" where the scene file gives it
    #: the rung everything is compared with: R4, or RF (an imported file's own
    #: render) where the import approximated something (compare.render.file_reference)
    reference_key: str = REFERENCE
    #: {variant key: Attribution} of each image rendered elsewhere (an external
    #: variant): X - the reference split into X - P and P's steps
    external_attributions: dict = field(default_factory=dict)

    def image(self, key: str) -> np.ndarray:
        return self.images[key].render.image

    @property
    def reference(self) -> np.ndarray:
        return self.image(self.reference_key)

    def agrees(self) -> bool:
        """Classic Phong equals R4 to float precision: its total RMSE is at most
        :data:`AGREEMENT` times the reference's mean luminance (Lambertian
        surfaces, point lights): no effect to name."""
        ref_y = float(np.mean(luminance(self.reference.astype(np.float64))[self.mask]))
        return self.attribution.total_rmse <= AGREEMENT * max(ref_y, 1e-12)

    def _no_largest(self) -> str:
        """Why the headline names no largest effect: the images agree, no step is
        beyond the reference noise, or every step beyond it would, modelled
        alone, leave the total error larger (the steps cancel one another)."""
        if self.agrees() or not any(s.beyond_noise for s in self.attribution.steps):
            return NO_EFFECT
        return NO_SINGLE_EFFECT

    def headline(self) -> dict:
        """The index page's numbers for the classic variant."""
        m = self.metrics.get("classic", {})
        a = self.attribution
        biggest = None if self.agrees() else a.largest()
        return {
            "rmse": m["rmse"].value if "rmse" in m else None,
            "energy_ratio": m["energy_ratio"].value if "energy_ratio" in m else None,
            "flip": m["flip"].value if "flip" in m else None,
            "delta_e_mean": m["delta_e_mean"].value if "delta_e_mean" in m else None,
            "largest_step": biggest.label if biggest else self._no_largest(),
            # its signed share of the total error, <d, e> / <e, e>, and what
            # modelling it alone would remove of the total MSE (the criterion)
            "largest_step_share": biggest.share if biggest else None,
            "largest_step_reduction": biggest.reduction if biggest else None,
            "criterion": a.criterion,
            "validation": "pass" if self.validation is None or self.validation.passed else "FAIL",
        }

    def __repr__(self) -> str:
        """One line (the default dataclass repr would print every image)."""
        h = self.headline()
        return (
            f"SceneComparison({self.scene.name!r}, quality {self.quality.name!r}, "
            f"{len(self.images)} images, RMSE {h.get('rmse')}, "
            f"validation {h.get('validation')!r})"
        )

    # ``_repr_html_`` (Jupyter's display) and ``to_dataframe`` are registered on
    # this class by compare.report.notebook: the display belongs to the report
    # stage, and analysis never imports it.


def external_key(name: str) -> str:
    """The variant key of an image named ``name`` rendered elsewhere."""
    return f"external-{name}"


def external_render(image, scene: Scene, name: str) -> Render:
    """An image rendered elsewhere as a :class:`~compare.render.passes.Render`
    of the comparison: (H, W, 3) float32 at the scene's size, one sample at
    each pixel centre, no moments (ValueError naming ``name`` otherwise)."""
    picture = np.asarray(image, np.float32)
    want = (scene.camera.height, scene.camera.width, 3)
    if picture.shape != want:
        raise ValueError(
            f"{name}: the image is {picture.shape}, the scene at this quality needs {want}"
        )
    if not np.isfinite(picture).all() or (picture < 0).any():
        raise ValueError(f"{name}: the image has NaN, inf or negative values")
    settings = {"renderer": "external", "name": name, "pixel_centres": True}
    return Render(picture, 1, 0, 0.0, settings)


def _rung_variances(render) -> np.ndarray:
    """(H, W) variance of each pixel's mean luminance (Y of the XYZ moments)."""
    return render.variance_of_mean_xyz()[..., 1]


#: The Phong variants whose renders carry batch means: the two the attribution
#: reads (P and P0) and the normalized one, whose region test against R0 pairs
#: their batches (compare.analysis.validation.shared_test). Each batched colour
#: costs one packet add per sample (compare.render.batches).
BATCHED_VARIANTS = ("classic", NO_AMBIENT, "normalized")


def phong_pass_request(scene: Scene, quality: Quality) -> dict:
    """What a comparison asks of its one Phong pass, as keyword arguments of
    :func:`~compare.render.phong.render_phong_pass`: every variant of
    :func:`variant_specs` plus the no-ambient classic image P0 (key
    :data:`NO_AMBIENT`), the masks (emitter coverage, ka, and with area
    lights the visibility of their ``samples:N`` points), N, and the colours
    in batches (:data:`BATCHED_VARIANTS`). The speed benchmark times the same
    request."""
    specs = scene_variant_specs(scene, quality.samples)
    classic = next(s for s in specs if s.key == "classic").options
    variants = {s.key: s.options for s in specs}
    variants[NO_AMBIENT] = PhongOptions(classic.model, classic.shadows, classic.area_lights, "off")
    has_area = bool(scene.lights_of("area"))
    return {
        "variants": variants,
        "masks": ("emitter", "ka") + (("visibility",) if has_area else ()),
        "visibility_samples": quality.samples,
        "batched": BATCHED_VARIANTS,
    }


def check_log(log) -> None:
    """TypeError unless ``log`` is a function of one line (str) or None (the
    API's door, for every function that takes a ``log``)."""
    if log is not None and not callable(log):
        raise TypeError(f"log: found {log!r}, expected a function of one line (str) or None")


def compare_scene(
    scene,
    *,
    quality: str | Quality = "preview",
    cache: Cache | None = None,
    progress: bool = False,
    log=None,
) -> SceneComparison:
    """Run the whole comparison for a scene (a :class:`Scene` or a path), in this process.

    Renders (or reads from ``cache``) the ladder, then every Phong variant,
    the no-ambient image P0 and the masks (emitter coverage, ka, area-light
    visibility) in one Phong pass on the same camera samples; then metrics,
    attribution, regions, the fitted ambient and the shared-sample
    validation of the normalized variant against R0. ``quality``: a
    :data:`~compare.analysis.quality.QUALITIES` name or value (ValueError /
    TypeError otherwise). ``log(message)`` receives one line per finished
    step; ``progress`` adds progress bars. ``cache``: where references are
    kept (default: the project's cache folder; ``Cache(enabled=False)``
    renders everything anew). Several scenes, or a cluster: the pipeline
    (:func:`compare.pipeline.compare_scenes`) runs this same comparison as
    tasks.
    """
    q = resolve_quality(quality)
    cache = resolve_cache(cache)
    check_log(log)
    if not isinstance(scene, (Scene, str, os.PathLike)):
        raise TypeError(
            f"compare_scene: found {type(scene).__name__}, expected a Scene "
            "(compare.api.load_scene) or a scene file's path"
        )
    if not isinstance(scene, Scene):
        scene = load_scene(scene)
    return compare_scaled_scene(scaled_scene(scene, q), q, cache=cache, progress=progress, log=log)


def compare_scaled_scene(
    scene: Scene,
    quality: Quality,
    *,
    cache,
    progress: bool = False,
    log=None,
    external: dict | None = None,
) -> SceneComparison:
    """:func:`compare_scene` of a scene already scaled to ``quality``
    (:func:`~compare.analysis.quality.scaled_scene`): what a pipeline task
    runs, so that the client scales each scene once. ``external``: {name:
    (H, W, 3) image} rendered elsewhere from the scene's export at its size
    (one sample at each pixel centre): each becomes a variant ``external-NAME``
    with every metric, its error maps, and its own attribution
    (``external_attributions``)."""
    q = quality
    spp, seed = scene.render.spp, scene.render.seed
    say = log or (lambda msg: None)
    timings = {}

    def timed(name, fn):
        start = time.perf_counter()
        out = fn()
        timings[name] = timings.get(name, 0.0) + time.perf_counter() - start
        return out

    def on_rung(name, cached, seconds):
        say(f"[{scene.name}] {name}: {'cached' if cached else f'{spp} spp, {seconds:.1f} s'}")

    start = time.perf_counter()
    compiles = Compiles(scene)
    ladder = timed(
        "ladder",
        lambda: render_ladder(
            scene,
            spp=spp,
            seed=seed,
            cache=cache,
            progress=progress,
            on_rung=on_rung,
            compiles=compiles,
        ),
    )

    specs = scene_variant_specs(scene, q.samples)
    has_area = bool(scene.lights_of("area"))
    request = phong_pass_request(scene, q)
    phong = timed(
        "phong",
        lambda: render_phong_pass(
            scene,
            **request,
            spp=spp,
            seed=seed,
            compiled=compiles.get("phong", "area"),
            progress=progress,
            label=f"{scene.name} phong",
        ),
    )
    say(f"[{scene.name}] Phong variants and masks: one pass, {phong.seconds:.1f} s")

    images = {
        s.key: ImageEntry(s.key, s.label, "variant", s.description, phong.renders[s.key])
        for s in specs
    }
    for name, picture in (external or {}).items():
        images[external_key(name)] = ImageEntry(
            external_key(name),
            f"{name} (rendered elsewhere)",
            "variant",
            "an image rendered outside the project from the scene's export, one sample at "
            "each pixel centre",
            external_render(picture, scene, name),
        )
    for s in ladder.specs:
        images[s.name] = ImageEntry(
            s.name, s.label, "rung", s.adds, ladder.renders[s.name], s.same_as
        )
    p0 = phong.renders[NO_AMBIENT].image
    # The compared pixels: no sample sees an emitter or the sky, and the ray
    # through the pixel's centre meets a surface (a background of nothing is
    # the same black in every render). The centre's ray, not the samples': the
    # set must not change with the seed (the batch intervals' coverage). Where
    # no pixel qualifies, the whole frame (the metrics then say why they are
    # undefined).
    centres = shape_at_pixels(compiles.get("phong", "area"))  # the shape at each pixel's centre
    mask = (phong.masks["emitter"] == 0.0) & (centres >= 0)
    if not mask.any():
        mask = np.ones_like(mask)
    visibility = phong.masks["visibility"] if has_area else np.full(mask.shape, np.nan)

    rungs = {name: ladder.renders[name].image for name in RUNG_NAMES}
    # RF, Mitsuba's render of an imported file as written, where it is rendered
    reference_key = "RF" if ladder.spec("RF").same_as is None else REFERENCE
    reference = rungs[reference_key]
    # the scene's own display exposure, or one metered from the reference
    exposure = scene.render.exposure if scene.own_exposure else key_exposure(reference, mask)
    exposure_rule = "" if scene.own_exposure else EXPOSURE_RULE
    ref_var_y = _rung_variances(ladder.renders[reference_key])
    rgb_batches = {}  # id(render) -> (B, H, W, 3) RGB batch means, each converted once

    def batches_of(render):
        if render.batch_xyz is None:
            return None
        if id(render) not in rgb_batches:
            rgb_batches[id(render)] = batch_rgb(render.batch_xyz)
        return rgb_batches[id(render)]

    reference_batches = batches_of(ladder.renders[reference_key])
    metrics, intervals, noise, maps = {}, {}, {}, {}
    for key, entry in images.items():
        if entry.kind != "variant":
            continue
        img = entry.render.image
        metrics[key], maps[key] = timed(
            f"metrics {key}",
            lambda: compute_all(reference, img, mask=mask, exposure=exposure, return_maps=True),
        )
        start_intervals = time.perf_counter()
        if entry.render.batch_xyz is not None and reference_batches is not None:
            # from the spread of the paired batches (compare.analysis.batch_stats)
            intervals[key] = metric_intervals(
                reference, img, reference_batches, batches_of(entry.render), mask=mask
            )
        else:  # a variant without batches: the normal model over pixels
            intervals[key] = confidence_intervals(reference, img, mask=mask)
        noise[key] = luminance_noise(reference, img, ref_var_y, mask=mask)
        timings[f"intervals {key}"] = time.perf_counter() - start_intervals

    classic_image = images["classic"].render.image
    batches = {"P": images["classic"].render, "P0": phong.renders[NO_AMBIENT]}
    batches.update({name: ladder.renders[name] for name in RUNG_NAMES})
    step_batches = (
        {k: batches_of(r) for k, r in batches.items()}
        if all(r.batch_xyz is not None for r in batches.values())
        else None
    )
    attribution = attribute(
        {"P": classic_image, "P0": p0, **rungs},
        mask=mask,
        batches=step_batches,
        reference=reference_key,
    )
    external_attributions = {}
    for name in external or {}:
        x = images[external_key(name)].render.image
        external_attributions[external_key(name)] = timed(
            f"attribution {external_key(name)}",
            lambda: attribute(
                {"X": x, "P": classic_image, "P0": p0, **rungs},
                mask=mask,
                # X has no noise: the same image in every batch
                batches=(
                    {**step_batches, "X": np.broadcast_to(x, step_batches["P"].shape)}
                    if step_batches
                    else None
                ),
                reference=reference_key,
                external=True,
            ),
        )
    masks = region_masks(visibility, r1=rungs["R1"], r2=rungs["R2"], mask=mask)
    regions = region_table(
        reference,
        classic_image,
        masks,
        mask=mask,
        step_images=step_images({"P": classic_image, "P0": p0, **rungs}, reference_key),
    )
    fitted = fit_ambient(p0, phong.masks["ka"], rungs["R2"], mask=mask, scene_ia=scene.ambient)

    # The normalized variant was rendered on R0's camera samples: the
    # shared-sample validation test (compare.analysis.validation).
    validation = timed(
        "validation",
        lambda: shared_test(
            ladder.renders["R0"],
            images["normalized"].render,
            mask=mask,
            scene=scene,
            options=request["variants"]["normalized"],
            compiled=compiles.get("phong", "area"),
        ),
    )
    say(f"[{scene.name}] validation (normalized vs R0): {validation.verdict}")

    provenance = {
        **versions(),
        "quality": q.name,
        "width": scene.camera.width,
        "height": scene.camera.height,
        "spp": spp,
        "seed": seed,
        "max_depth": scene.render.max_depth,
        "samples": q.samples,
        "scene_file": str(scene.path),
        "scene_hash": scene.source_hash,
        # import approximations the user accepted (--approximate): every render does the same
        "approximations": [str(a) for a in scene.approximations],
        "cached_rungs": [n for n, c in ladder.cached.items() if c],
        "machine": machine(),
    }
    patches = []
    if has_spectra(scene) and not ladder.spec("R4").same_as:
        patches = patch_table(
            scene,
            centres,
            rungs["R3"],
            rungs["R4"],
            exposure=exposure,
        )
    timings["total"] = time.perf_counter() - start
    # The batches made the numbers above; the comparison does not keep them
    # (they would triple what a report holds per scene, and every EXR it writes).
    images = {
        k: replace(e, render=replace(e.render, batch_xyz=None))
        if e.render.batch_xyz is not None
        else e
        for k, e in images.items()
    }
    return SceneComparison(
        scene,
        q,
        images,
        mask,
        metrics,
        intervals,
        noise,
        attribution,
        regions,
        masks,
        fitted,
        validation,
        {},
        provenance,
        timings,
        exposure,
        maps,
        patches,
        exposure_rule,
        reference_key,
        external_attributions,
    )
