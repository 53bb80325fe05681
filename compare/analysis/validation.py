"""Validating the Phong renderer against Mitsuba where the two models coincide.

Lambertian surfaces, point lights (area lights as ``center`` lobes), direct
light only: there the lecture's Phong diffuse term with I_i = I / (pi r^2)
*is* Lambert's law, and the normalized Phong model *is* the Phong BSDF
plugin (whose formulas are written independently of the renderer's,
:mod:`compare.shading.bsdf`). The Phong image (hard shadows, no ambient)
must then equal the matched reference R0 (:mod:`compare.render.matched`)
within its Monte Carlo noise.

Four tests (:data:`MODES`), in CIE XYZ (both renderers' XYZ come from
Mitsuba's ``srgb_to_xyz`` inside ``moment``); pixels that see an emitter
directly are left out:

``shared``       per pixel and channel: the Phong render with the reference's
                 seed (the same camera samples, so their difference is nearly
                 noise free); a z-test with the reference's variance of the
                 mean, zero-variance pixels to float precision
                 (:data:`~compare.analysis.statistics.ZERO_TOLERANCE`).
``independent``  per pixel and channel: the Phong render with its own seed
                 (uncorrelated samples): Welch's t-test with both renders'
                 variances (Jung, Hanika and Dachsbacher, JCGT 2020), passed
                 when at least 99.75 % of the tests survive (Mitsuba's render
                 tests' rule).
``shared regions``  per region (:func:`validation_regions`: the highlight,
                 where the specular term carries more than
                 :data:`HIGHLIGHT_SHARE` of the image, the shadow edge, the
                 shadow, the lit rest) and channel: a paired t-test over the
                 B batch means of the region's mean difference, batch b of R0
                 and of the Phong render on the same samples
                 (:func:`~compare.analysis.statistics.paired_region_test`).
                 The pairing cancels the noise both share, so a highlight a
                 few percent too bright is hundreds of standard errors off.
``independent regions``  Welch's test on the regions' means of the
                 independent renders (the pixels' variances summed;
                 :func:`~compare.analysis.statistics.region_test`).

Each per-pixel test is Sidak-corrected to a family-wise alpha of 0.01 over its
pixels and channels, as in Mitsuba's own render tests; the two region tests
share that alpha (0.005 each over their regions and channels). A correct
renderer then fails a scene with probability at most 3 % (three families at
1 %, union bound); ``tests/analysis/test_validation.py`` measures the rate
over 20 seeds.

Diffuse scenes are checked against Mitsuba's own ``diffuse`` BSDF (an
implementation independent of ours) with the classic ``phong`` model;
scenes with specular materials against the Phong BSDF plugin with the
``normalized`` model. ``fault`` renders the Phong side with a deliberately
wrong :class:`~compare.shading.model.ShadingModel` (:data:`FAULTS`): the
validation must then fail (the lobe faults only where a scene has a specular
lobe). Lights with a Phong-only choice (distance attenuation, the ``opengl``
spot falloff) are refused with exit 2 (:func:`phong_only_problems`): Mitsuba
has neither. A validation with nothing to test is ``FAIL (nothing tested)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from scipy.ndimage import binary_dilation

from compare.render.batches import batch_count, separate_batch_seeds
from compare.render.cache import Cache
from compare.render.finite import check_render
from compare.render.ladder import render_matched
from compare.render.phong import PhongOptions, render_phong_pass
from compare.scene import Scene, SceneError, load_scene
from compare.shading.model import FAULTS as FAULT_MODELS, TRUE, ShadingModel, fault_model
from compare.analysis.statistics import (
    EPS32,
    HypothesisTest,
    paired_region_test,
    region_test,
    welch_test,
    z_test,
)

__all__ = [
    "ValidationResult",
    "validate_scene",
    "validation_setup",
    "default_validation_scenes",
    "validate_files",
    "phong_only_problems",
    "check_against",
    "format_table",
    "FAULTS",
    "ALPHA",
    "MODES",
    "independent_seed",
    "resolved_variance",
    "shared_test",
    "combine_tests",
    "validation_regions",
    "paired_resolution",
    "specular_only",
    "REGIONS",
    "HIGHLIGHT_SHARE",
]

#: Family-wise significance of the per-pixel test (Mitsuba's render tests use 0.01).
ALPHA = 0.01


#: The ``independent`` test passes when at most this fraction of its tests
#: reject, as Mitsuba's own render tests do (99.75 % must survive): with
#: uncorrelated samples a pixel's mean at a few spp is far from normal at
#: edges (a sample hits the object or not), and Welch's t is only
#: approximately calibrated there. The ``shared`` test allows none.
INDEPENDENT_MAX_REJECTED = 0.0025

#: Why a scene has no test: no pixel is left once emitter pixels are masked.
NOTHING_TO_TEST = "no pixel to test (every pixel sees an emitter directly)"

#: The tests (module docstring), in the order they are reported.
MODES = ("shared", "independent", "shared regions", "independent regions")
#: The region tests; they share the family-wise alpha (alpha / 2 each).
REGION_MODES = ("shared regions", "independent regions")
XYZ_NAMES = ("X", "Y", "Z")

#: The regions of :func:`validation_regions`, disjoint, in this order of precedence.
REGIONS = ("highlight", "shadow edge", "shadow", "lit")
#: A pixel belongs to the highlight where the specular term carries more than
#: this fraction of the Phong image's luminance Y (the validation scenes'
#: highlights hold 12 to 160 pixels at preview size with it).
HIGHLIGHT_SHARE = 0.2
#: A pixel is shadowed where the hard shadows take more than this fraction of
#: its unshadowed luminance (a light blocked for part of its samples).
SHADOW_SHARE = 1e-3
#: Samples per pixel of the region renders (their camera samples are their own:
#: the regions are fixed before, and apart from, the tested renders' noise).
REGION_SPP = 4
#: Float32 epsilons of the ``shared regions`` resolution besides the lobe's
#: exponent (:func:`paired_resolution`).
RESOLUTION_EPS = 64.0
#: Deliberately wrong models that ``--inject-fault`` can choose.
FAULTS = tuple(FAULT_MODELS)


def independent_test(reference, render, *, mask=None, alpha: float = ALPHA) -> HypothesisTest:
    """The ``independent`` test: Welch's per-pixel t-test of two renders made
    from independent samples (``reference`` and ``render``: Render values with
    XYZ moments, any spp), at family-wise ``alpha``, allowing
    :data:`INDEPENDENT_MAX_REJECTED` of the tests to reject; ``mask`` (H, W)
    the pixels tested (None: all). Also what the tests use to compare an
    imported scene's rung with Mitsuba's own render of the file."""
    return welch_test(
        reference.m1_xyz,
        resolved_variance(reference),
        render.m1_xyz,
        resolved_variance(render),
        spp_reference=reference.spp,
        spp_test=render.spp,
        mask=mask,
        alpha=alpha,
        max_rejected_fraction=INDEPENDENT_MAX_REJECTED,
        channel_names=XYZ_NAMES,
    )


def independent_seed(seed: int) -> int:
    """The Phong renderer's own seed for the ``independent`` test: another
    32-bit seed, fixed by ``seed`` (its pass seeds share none with ``seed``'s)."""
    return (int(seed) + 0x632BE5AB) & 0xFFFFFFFF


def _region_seed(seed: int) -> int:
    """The region renders' seed (:func:`validation_regions`): neither ``seed`` nor
    :func:`independent_seed`'s."""
    return (int(seed) + 0x3C6EF372) & 0xFFFFFFFF


@dataclass(frozen=True)
class ValidationResult:
    """One scene's verdict: what was compared and each test's outcome
    (``tests[mode]`` for the modes that ran; ``test`` is the first)."""

    scene: str
    model: str
    materials: str
    spp: int
    tests: dict = field(default_factory=dict)
    fault: str | None = None

    @property
    def test(self) -> HypothesisTest | None:
        return next(iter(self.tests.values()), None)

    @property
    def passed(self) -> bool:
        """Every test passed, and each tested something (a test with nothing to
        test fails: :attr:`HypothesisTest.nothing_tested`)."""
        return bool(self.tests) and all(t.passed for t in self.tests.values())

    @property
    def nothing_tested(self) -> bool:
        """No test had anything to test (every pixel masked, or all black)."""
        return not self.tests or all(t.nothing_tested for t in self.tests.values())

    @property
    def verdict(self) -> str:
        if not self.tests:
            return f"FAIL (nothing tested): {NOTHING_TO_TEST}"
        text = "; ".join(f"{mode}: {t.verdict}" for mode, t in self.tests.items())
        return f"FAIL (nothing tested): {text}" if self.nothing_tested else text

    def rows(self) -> list[dict]:
        """One table row per test (one row saying so when nothing could be tested)."""
        if not self.tests:
            model = self.model + (f" [{self.fault}]" if self.fault else "")
            return [
                {
                    "scene": self.scene,
                    "model": model,
                    "mode": "-",
                    "reference": f"R0 matched, {self.materials}",
                    "spp": self.spp,
                    "pixels": 0,
                    "tests": 0,
                    "max_abs_stat": 0.0,
                    "rejected": 0.0,
                    "verdict": "FAIL (nothing tested)",
                }
            ]
        out = []
        for mode, t in self.tests.items():
            tested = t.n_tests + t.n_exact
            model = self.model + (f" [{self.fault}]" if self.fault else "")
            if t.nothing_tested:
                word = "FAIL (nothing tested)"
            else:
                word = "pass" if t.passed else "FAIL"
            out.append(
                {
                    "scene": self.scene,
                    "model": model,
                    "mode": mode,
                    "reference": f"R0 matched, {self.materials}",
                    "spp": self.spp,
                    "pixels": t.n_pixels,
                    "tests": tested,
                    "max_abs_stat": t.max_abs_statistic,
                    "rejected": t.fraction_rejected,
                    "verdict": word,
                }
            )
        return out


def phong_only_problems(scene: Scene) -> list[str]:
    """Why ``scene`` cannot be validated: one message per light that carries a
    Phong-only choice (distance ``attenuation``, the ``opengl`` spot falloff).
    Mitsuba has neither (R0 keeps the inverse square and its own spot
    profile), so the two renderers are not meant to agree there: validation
    refuses such a scene rather than skip the light (which would test another scene)."""
    out = []
    for i, light in enumerate(scene.lights):
        if getattr(light, "attenuation", None) is not None:
            out.append(
                f"lights[{i}].attenuation: found {list(light.attenuation)}, expected none "
                "for validate (distance attenuation is the Phong renderer's only; R0 keeps "
                "the inverse square)"
            )
        if getattr(light, "falloff", "mitsuba") != "mitsuba":
            out.append(
                f"lights[{i}].falloff: found {light.falloff!r}, expected 'mitsuba' for "
                "validate (R0 renders Mitsuba's spot profile)"
            )
    return out


def _refuse_phong_only(scene: Scene):
    problems = phong_only_problems(scene)
    if problems:
        raise SceneError(scene.path or scene.name, problems)


def validation_setup(scene: Scene) -> tuple[str, str]:
    """(Phong model, Mitsuba materials) for a validation scene (see module doc)."""
    specular = any(max(m.ks) > 0 for m in scene.materials.values())
    return ("normalized", "phong") if specular else ("phong", "diffuse")


def specular_only(model: ShadingModel = TRUE) -> ShadingModel:
    """``model`` with its diffuse terms zero (the classic factor kd max(0, n.l)
    and the normalized BRDF's kd / pi): a render with it is the specular term
    alone, light, shadows and transparency as in ``model`` (the highlight map of
    :func:`validation_regions`)."""
    return replace(
        model,
        name=f"{model.name} (specular only)",
        diffuse=lambda kd, cos_theta: 0.0 * kd,
        diffuse_brdf=lambda kd: 0.0 * kd,
    )


def validation_regions(
    scene: Scene,
    options: PhongOptions | None = None,
    *,
    mask=None,
    seed: int | None = None,
    compiled=None,
) -> dict:
    """{name: bool (H, W)}: the regions of the region tests, disjoint, in the
    order of :data:`REGIONS` (empty ones left out); each inside ``mask``.

    ``highlight``    the specular term carries more than :data:`HIGHLIGHT_SHARE`
                     of the pixel's luminance Y;
    ``shadow edge``  a shadowed pixel next to an unshadowed one or the reverse
                     (3 x 3 neighbourhood): where a hard shadow's edge crosses
                     the pixel (the penumbra of the matched reference's tiny lights);
    ``shadow``       the rest of the shadowed pixels (hard shadows take more than
                     :data:`SHADOW_SHARE` of the unshadowed Y);
    ``lit``          every other pixel some light reaches.
    Pixels no light reaches even without shadows (background, outside a
    spot's cone) are in none: they are black in both renders.

    How, at the cost of two small Phong renders (:data:`REGION_SPP` spp, a seed
    of their own, so the regions do not depend on the tested renders' noise):
    the true model with ``options`` and with ``shadows="none"`` in one pass,
    and :func:`specular_only` (kd = 0 in every formula) with ``options``. The
    true model, not a fault's: the regions are the scene's, the same whatever
    renderer is tested. ``options`` default: the normalized model, hard
    shadows, ``center`` area lights, no ambient.
    """
    options = options or PhongOptions(
        model="normalized", shadows="hard", area_lights="center", ambient="off"
    )
    seed = _region_seed(scene.render.seed if seed is None else seed)
    both = render_phong_pass(
        scene,
        {"full": options, "unshadowed": replace(options, shadows="none")},
        spp=REGION_SPP,
        seed=seed,
        compiled=compiled,
        label=f"{scene.name} regions",
    )
    specular = render_phong_pass(
        scene,
        {"full": options},
        spp=REGION_SPP,
        seed=seed,
        shading=specular_only(TRUE),
        compiled=compiled,
        label=f"{scene.name} highlights",
    )
    y_full = np.asarray(both.renders["full"].m1_xyz, np.float64)[..., 1]
    y_free = np.asarray(both.renders["unshadowed"].m1_xyz, np.float64)[..., 1]
    y_spec = np.asarray(specular.renders["full"].m1_xyz, np.float64)[..., 1]
    inside = np.ones(y_full.shape, bool) if mask is None else np.asarray(mask, bool)
    reached = y_free > 0.0
    highlight = reached & (y_spec > HIGHLIGHT_SHARE * y_full) & (y_full > 0.0)
    shadowed = reached & (y_free - y_full > SHADOW_SHARE * y_free)
    unshadowed = reached & ~shadowed
    ring = np.ones((3, 3), bool)
    edge = (shadowed & binary_dilation(unshadowed, ring)) | (
        unshadowed & binary_dilation(shadowed, ring)
    )
    taken = np.zeros(y_full.shape, bool)
    out = {}
    for name, region in (
        ("highlight", highlight),
        ("shadow edge", edge),
        ("shadow", shadowed),
        ("lit", reached),
    ):
        region = region & ~taken & inside
        taken |= region
        if region.any():
            out[name] = region
    return out


def paired_resolution(scene: Scene) -> float:
    """The relative float precision of the ``shared regions`` test for ``scene``:
    (n_max + :data:`RESOLUTION_EPS`) eps32, n_max the largest Phong exponent
    of a material with a specular lobe (0 without one).

    Why: the Phong renderer and R0 compute the same radiance in float32 by
    different routes (world frame and products in one order here, the BSDF's
    local frame and Mitsuba's emitter weights there); their values differ by
    a few eps32, systematically, the same in every batch. A power cos^n
    multiplies the cosine's relative error by n, so a lobe adds about n eps32
    (measured on the validation scenes: up to 1e-6 relative, 8 eps32, in the
    highlights; 64 + n eps32 is 1.5e-5 at n = 60). Any error worth finding is
    far above it (a lobe 5 % too bright moves a highlight's mean by 3-4 %).
    """
    n_max = max(
        (float(m.shininess) for m in scene.materials.values() if max(m.ks) > 0.0), default=0.0
    )
    return (n_max + RESOLUTION_EPS) * EPS32


def validate_scene(
    scene: Scene,
    *,
    spp: int | None = None,
    seed: int | None = None,
    alpha: float = ALPHA,
    phong_options: PhongOptions | None = None,
    materials: str | None = None,
    fault: str | None = None,
    cache: Cache | None = None,
    progress: bool = False,
    modes=MODES,
    batches: str = "auto",
) -> ValidationResult:
    """Render ``scene`` both ways and run the tests of ``modes``.

    ``phong_options`` overrides the Phong side; by default shadows ``hard``,
    ambient ``off``, area lights ``center``, the model from
    :func:`validation_setup` (``materials`` overrides its Mitsuba side).
    ``fault`` (one of :data:`FAULTS`) renders the Phong side with a
    deliberately wrong model: the tests must then fail. ``cache`` keeps the
    reference between runs (it is stored in float32, as every reference).
    ``batches``: where the ``shared regions`` test's paired batches come from:
    ``"auto"`` the renders' own batch means when R0 carries them
    (:attr:`~compare.render.passes.Render.batch_xyz`), else ``"separate"``:
    :func:`~compare.render.batches.batch_count` (spp) separate R0 and Phong renders of spp // B
    samples, R0 and Phong alike seeded per batch.
    """
    if batches not in ("auto", "separate"):
        raise ValueError(f"batches must be 'auto' or 'separate', got {batches!r}")
    _refuse_phong_only(scene)
    spp = int(spp or scene.render.spp)
    seed = int(scene.render.seed if seed is None else seed)
    model, default_materials = validation_setup(scene)
    materials = materials or default_materials
    options = phong_options or PhongOptions(
        model=model, shadows="hard", area_lights="center", ambient="off"
    )
    reference, _ = render_matched(
        scene, materials=materials, spp=spp, seed=seed, cache=cache, progress=progress
    )
    check_render(reference, scene, doing="rendering the reference R0", name="R0")
    reference_batches = None
    if "shared regions" in modes and (batches == "separate" or _batch_means(reference) is None):
        count = batch_count(spp)
        reference_batches = [
            render_matched(
                scene, materials=materials, spp=spp // count, seed=s, cache=cache, progress=False
            )[0]
            for s in separate_batch_seeds(seed, count)
        ]
        for r in reference_batches:
            check_render(r, scene, doing="rendering the reference R0", name=f"R0 (seed {r.seed})")
    tests = check_against(
        scene,
        reference,
        options,
        alpha=alpha,
        fault=fault,
        modes=modes,
        reference_batches=reference_batches,
    )
    return ValidationResult(scene.name, options.model, materials, spp, tests, fault)


def _batch_means(render):
    """(B, H, W, 3) XYZ batch means of ``render``, or None (none, or B < 2)."""
    b = getattr(render, "batch_xyz", None)
    return None if b is None or len(b) < 2 else np.asarray(b)


def check_against(
    scene: Scene,
    reference,
    options: PhongOptions,
    *,
    alpha: float = ALPHA,
    fault: str | None = None,
    modes=MODES,
    compiled=None,
    reference_batches=None,
) -> dict:
    """{mode: HypothesisTest} of Phong renders against the matched reference R0
    ({} when no pixel is left to test: :data:`NOTHING_TO_TEST`).

    ``reference``: rung R0 of ``scene`` (a :class:`~compare.render.passes.Render`
    with moments); its spp and seed are used, so that the ``shared`` test's
    Phong render traces the same camera samples. ``compiled``: the scene
    compiled with area emitters, to reuse. ``reference_batches``: R0 renders
    (each with its own spp and seed) to pair with Phong renders of the same
    spp and seed for the ``shared regions`` test; None: the batch means of
    ``reference`` and of the shared Phong render (without them, the test falls
    back to a z-test of the region means with R0's variance, far weaker).
    """
    unknown = [m for m in modes if m not in MODES]
    if unknown:
        raise ValueError(f"unknown validation mode(s) {unknown}; expected some of {MODES}")
    spp, seed = reference.spp, reference.seed
    shading = fault_model(fault)  # the reference is rendered with the true model

    def phong(own_seed, own_spp=spp):
        made = render_phong_pass(
            scene,
            {"phong": options},
            spp=own_spp,
            seed=own_seed,
            masks=("emitter",),
            shading=shading,
            compiled=compiled,
        )
        # the last guard, as every pipeline render passes it (compare.render.finite)
        check_render(made.renders["phong"], scene, doing="rendering the Phong side", name="Phong")
        return made

    # The shared pass traces R0's camera samples: its emitter mask is R0's too.
    shared = phong(seed)
    mask = shared.masks["emitter"] == 0.0
    if not mask.any():
        return {}  # every pixel sees an emitter: NOTHING_TO_TEST
    out = {}
    if "shared" in modes:
        out["shared"] = shared_test(reference, shared.renders["phong"], mask=mask, alpha=alpha)
    own = None
    if "independent" in modes or "independent regions" in modes:
        own = phong(independent_seed(seed))
        both = mask & (own.masks["emitter"] == 0.0)  # no emitter in either sample set
        render = own.renders["phong"]
    if "independent" in modes:
        out["independent"] = independent_test(reference, render, mask=both, alpha=alpha)
    region_alpha = alpha / sum(1 for m in modes if m in REGION_MODES) if modes else alpha
    regions = None
    if any(m in modes for m in REGION_MODES):
        regions = validation_regions(scene, options, mask=mask, seed=seed, compiled=compiled)
    if "shared regions" in modes:
        paired_mask = mask
        if reference_batches is not None:
            pairs = [(r, phong(r.seed, r.spp)) for r in reference_batches]
            ref_b = np.stack([np.asarray(r.m1_xyz, np.float64) for r, _ in pairs])
            phong_b = np.stack(
                [np.asarray(p.renders["phong"].m1_xyz, np.float64) for _, p in pairs]
            )
            for _, p in pairs:  # other camera samples: their own emitter pixels are left out too
                paired_mask = paired_mask & (p.masks["emitter"] == 0.0)
            source = f"{len(pairs)} separate paired renders of {reference_batches[0].spp} spp"
        else:
            ref_b, phong_b = _batch_means(reference), _batch_means(shared.renders["phong"])
            source = "the renders' batch means"
        out["shared regions"] = _shared_regions(
            reference,
            shared.renders["phong"],
            regions,
            mask=paired_mask,
            alpha=region_alpha,
            resolution=paired_resolution(scene),
            batches=(ref_b, phong_b),
            source=source,
        )
    if "independent regions" in modes:
        out["independent regions"] = (
            region_test(
                reference.m1_xyz,
                resolved_variance(reference),
                render.m1_xyz,
                resolved_variance(render),
                regions=regions,
                spp_reference=spp,
                spp_test=spp,
                mask=both,
                alpha=region_alpha,
                channel_names=XYZ_NAMES,
            )
            if regions
            else _nothing(both)
        )
    return {mode: out[mode] for mode in modes}


def _nothing(mask) -> HypothesisTest:
    """The test of a region mode with no region to test (none holds a pixel
    inside ``mask``): FAIL (nothing tested)."""
    shape = np.shape(mask) + (3,)
    return region_test(
        np.zeros(shape),
        np.zeros(shape),
        np.zeros(shape),
        regions={"none": np.zeros(np.shape(mask), bool)},
        channel_names=XYZ_NAMES,
    )


def _shared_regions(
    reference, render, regions, *, mask, alpha, resolution, batches=(None, None), source=""
) -> HypothesisTest:
    """The ``shared regions`` test: :func:`paired_region_test` on paired batch
    means when both are given and match, else :func:`region_test`'s z-test of
    the region means with R0's variance (no batches: far weaker)."""
    if not regions:
        return _nothing(mask)
    ref_b, test_b = batches
    if ref_b is not None and test_b is not None and ref_b.shape == test_b.shape:
        result = paired_region_test(
            ref_b,
            test_b,
            regions=regions,
            mask=mask,
            resolution=resolution,
            alpha=alpha,
            channel_names=XYZ_NAMES,
        )
        return replace(result, params={**result.params, "batch_source": source})
    result = region_test(
        reference.m1_xyz,
        reference.variance_of_mean_xyz(),
        render.m1_xyz,
        regions=regions,
        mask=mask,
        alpha=alpha,
        channel_names=XYZ_NAMES,
    )
    return replace(
        result,
        params={**result.params, "batch_source": "none: z-test of the region means"},
    )


def shared_test(
    reference,
    render,
    *,
    mask=None,
    alpha: float = ALPHA,
    scene: Scene | None = None,
    options: PhongOptions | None = None,
    compiled=None,
) -> HypothesisTest:
    """The ``shared`` test: a per-pixel z-test of ``render`` (a Phong render
    on ``reference``'s camera samples) against R0 ``reference``, in XYZ with
    the reference's variance of the mean; ``mask`` (H, W) the pixels tested.

    With ``scene`` (and ``options``, the render's Phong options; default the
    normalized model, hard shadows, ``center``, no ambient) the ``shared
    regions`` test runs too (:func:`validation_regions`, two small Phong
    renders): on the two renders' batch means when both carry them (paired
    batches, :func:`~compare.analysis.statistics.paired_region_test`), else a
    z-test of the region means. The result is then the per-pixel test's, with
    ``passed`` both tests' and the verdict ``per pixel: ...; regions: ...``;
    ``params["regions"]`` holds the region test's :meth:`~HypothesisTest.to_dict`.
    Each of the two at family-wise ``alpha``. ``compiled``: the scene compiled
    with ``area_lights="area"`` for those renders to reuse (the comparison's).
    """
    pixel = z_test(
        reference.m1_xyz,
        reference.variance_of_mean_xyz(),
        render.m1_xyz,
        mask=mask,
        alpha=alpha,
        channel_names=XYZ_NAMES,
    )
    if scene is None:
        return pixel
    inside = np.ones(np.shape(render.m1_xyz)[:2], bool) if mask is None else np.asarray(mask, bool)
    regions = validation_regions(scene, options, mask=inside, compiled=compiled)
    regional = _shared_regions(
        reference,
        render,
        regions,
        mask=inside,
        alpha=alpha,
        resolution=paired_resolution(scene),
        batches=(_batch_means(reference), _batch_means(render)),
        source="the renders' batch means",
    )
    return combine_tests(pixel, regional)


def combine_tests(pixel: HypothesisTest, regional: HypothesisTest) -> HypothesisTest:
    """``pixel`` with ``regional`` folded in: passed when both passed, the
    verdict ``per pixel: ...; regions: ...`` (led by the worse word), nothing
    tested when the per-pixel test tested nothing; ``params["regions"]`` the
    region test's :meth:`~HypothesisTest.to_dict`."""
    passed = pixel.passed and regional.passed
    if pixel.nothing_tested:
        head = "FAIL (nothing tested)"
    else:
        head = "PASS" if passed else "FAIL"
    verdict = f"{head}: per pixel: {pixel.verdict}; regions: {regional.verdict}"
    return replace(
        pixel,
        passed=passed,
        verdict=verdict,
        params={**pixel.params, "regions": regional.to_dict()},
    )


def resolved_variance(render) -> np.ndarray:
    """(H, W, 3) variance of each pixel's XYZ mean, no smaller than the float32
    resolution of the moments it comes from: eps32 m2 / (spp - 1).

    ``moment`` accumulates m1 and m2 in float32, so m2 - m1^2 is known only to
    about eps32 m2: a smooth pixel's true per-sample variance (1e-10 of m2,
    say) comes out as exactly 0, and the ``independent`` test would demand
    two different sample sets to agree to float precision. Below this
    resolution the variance is taken to be the resolution itself.
    """
    m2 = np.asarray(render.m2_xyz, dtype=np.float64)
    floor = np.finfo(np.float32).eps * m2 / max(render.spp - 1, 1)
    return np.maximum(render.variance_of_mean_xyz(), floor)


def default_validation_scenes(root: Path = Path("scenes")) -> list[Path]:
    """The Lambertian suite scenes plus everything in ``scenes/validation/``."""
    paths = [root / "lambert_plane.toml", root / "lambert_sphere.toml"]
    paths += sorted((root / "validation").glob("*.toml"))
    return [p for p in paths if p.exists()]


def validate_files(paths, *, options=None, **kw) -> list[ValidationResult]:
    """Every scene loaded (``options``: :class:`~compare.scene.load.LoadOptions`) and
    checked (:func:`phong_only_problems`) before the first render."""
    scenes = [load_scene(p, options) for p in paths]
    for scene in scenes:
        _refuse_phong_only(scene)
    return [validate_scene(scene, **kw) for scene in scenes]


def format_table(results) -> str:
    """The `lighting-compare validate` table, one row per scene and test."""
    head = (
        f"{'scene':<22} {'model':<20} {'test':<19} {'reference':<22} {'spp':>5} {'pixels':>7} "
        f"{'max |z|,|t|':>11} {'rejected':>9}  verdict"
    )
    lines = [head, "-" * len(head)]
    for r in results:
        for row in r.rows():
            lines.append(
                f"{row['scene']:<22} {row['model']:<20} {row['mode']:<19} "
                f"{row['reference']:<22} {row['spp']:>5} {row['pixels']:>7} "
                f"{row['max_abs_stat']:>11.2f} {row['rejected']:>9.2%}  {row['verdict']}"
            )
    return "\n".join(lines)
