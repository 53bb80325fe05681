"""Validating the Phong renderer against Mitsuba where the two models coincide.

Lambertian surfaces, point lights (area lights as ``center`` lobes), direct
light only: there the lecture's Phong diffuse term with I_i = I / (pi r^2)
*is* Lambert's law, and the normalized Phong model *is* the Phong BSDF
plugin. The Phong image (hard shadows, no ambient) must then equal the
matched reference R0 (:mod:`compare.render.matched`) within its Monte Carlo
noise.

Two tests, both per pixel and channel in CIE XYZ (both renderers' XYZ come
from Mitsuba's ``srgb_to_xyz`` inside ``moment``), Sidak-corrected to a
family-wise alpha of 0.01 over all tested pixels and channels, as in
Mitsuba's own render tests; pixels that see an emitter directly are left out:

``shared``       the Phong render with the reference's seed: both trace the
                 same camera samples, so their difference is nearly noise
                 free; a z-test with the reference's variance of the mean
                 (zero-variance pixels must agree to float precision).
``independent``  the Phong render with its own seed (uncorrelated samples):
                 Welch's t-test with both renders' variances (Jung, Hanika
                 and Dachsbacher, JCGT 2020), passed when at least 99.75 %
                 of the tests survive (Mitsuba's render tests' rule).

Diffuse scenes are checked against Mitsuba's own ``diffuse`` BSDF (an
implementation independent of ours) with the classic ``phong`` model;
scenes with specular materials against the Phong BSDF plugin with the
``normalized`` model. ``fault`` renders the Phong side with a deliberately
wrong :class:`~compare.shading.model.ShadingModel` (:data:`FAULTS`): both
tests must then fail. Lights with a Phong-only choice (distance
attenuation, the ``opengl`` spot falloff) are refused with exit 2
(:func:`phong_only_problems`): Mitsuba has neither.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from compare.render.cache import Cache
from compare.render.ladder import render_matched
from compare.render.phong import PhongOptions, render_phong_pass
from compare.scene import Scene, SceneError, load_scene
from compare.shading.model import FAULTS as FAULT_MODELS, fault_model
from compare.analysis.statistics import HypothesisTest, welch_test, z_test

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

#: The two tests (module docstring), in the order they are reported.
MODES = ("shared", "independent")
#: Deliberately wrong models that ``--inject-fault`` can choose.
FAULTS = tuple(FAULT_MODELS)


def independent_seed(seed: int) -> int:
    """The Phong renderer's own seed for the ``independent`` test: another
    32-bit seed, fixed by ``seed`` (its pass seeds share none with ``seed``'s)."""
    return (int(seed) + 0x632BE5AB) & 0xFFFFFFFF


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
        """Every test passed and tested something (0 of 0 tests is no evidence)."""
        return bool(self.tests) and all(
            t.passed and t.n_tests + t.n_exact > 0 for t in self.tests.values()
        )

    @property
    def verdict(self) -> str:
        if not self.tests:
            return f"FAIL: {NOTHING_TO_TEST}"
        return "; ".join(f"{mode}: {t.verdict}" for mode, t in self.tests.items())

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
                    "verdict": "pass"
                    if t.passed and tested
                    else ("FAIL" if tested else "FAIL (nothing tested)"),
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
) -> ValidationResult:
    """Render ``scene`` both ways and run the tests of ``modes``.

    ``phong_options`` overrides the Phong side; by default shadows ``hard``,
    ambient ``off``, area lights ``center``, the model from
    :func:`validation_setup` (``materials`` overrides its Mitsuba side).
    ``fault`` (one of :data:`FAULTS`) renders the Phong side with a
    deliberately wrong model: the tests must then fail. ``cache`` keeps the
    reference between runs (it is stored in float32, as every reference).
    """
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
    tests = check_against(scene, reference, options, alpha=alpha, fault=fault, modes=modes)
    return ValidationResult(scene.name, options.model, materials, spp, tests, fault)


def check_against(
    scene: Scene,
    reference,
    options: PhongOptions,
    *,
    alpha: float = ALPHA,
    fault: str | None = None,
    modes=MODES,
    compiled=None,
) -> dict:
    """{mode: HypothesisTest} of Phong renders against the matched reference R0
    ({} when no pixel is left to test: :data:`NOTHING_TO_TEST`).

    ``reference``: rung R0 of ``scene`` (a :class:`~compare.render.passes.Render`
    with moments); its spp and seed are used, so that the ``shared`` test's
    Phong render traces the same camera samples. ``compiled``: the scene
    compiled with area emitters, to reuse.
    """
    unknown = [m for m in modes if m not in MODES]
    if unknown:
        raise ValueError(f"unknown validation mode(s) {unknown}; expected some of {MODES}")
    spp, seed = reference.spp, reference.seed
    shading = fault_model(fault)  # the reference is rendered with the true model

    def phong(own_seed):
        return render_phong_pass(
            scene,
            {"phong": options},
            spp=spp,
            seed=own_seed,
            masks=("emitter",),
            shading=shading,
            compiled=compiled,
        )

    # The shared pass traces R0's camera samples: its emitter mask is R0's too.
    shared = phong(seed)
    mask = shared.masks["emitter"] == 0.0
    if not mask.any():
        return {}  # every pixel sees an emitter: NOTHING_TO_TEST
    out = {}
    if "shared" in modes:
        out["shared"] = shared_test(reference, shared.renders["phong"], mask=mask, alpha=alpha)
    if "independent" in modes:
        own = phong(independent_seed(seed))
        both = mask & (own.masks["emitter"] == 0.0)  # no emitter in either sample set
        render = own.renders["phong"]
        out["independent"] = welch_test(
            reference.m1_xyz,
            resolved_variance(reference),
            render.m1_xyz,
            resolved_variance(render),
            spp_reference=spp,
            spp_test=spp,
            mask=both,
            alpha=alpha,
            max_rejected_fraction=INDEPENDENT_MAX_REJECTED,
        )
    return {mode: out[mode] for mode in modes}


def shared_test(reference, render, *, mask=None, alpha: float = ALPHA) -> HypothesisTest:
    """The ``shared`` test: a per-pixel z-test of ``render`` (a Phong render
    on ``reference``'s camera samples) against R0 ``reference``, in XYZ with
    the reference's variance of the mean; ``mask`` (H, W) the pixels tested."""
    return z_test(
        reference.m1_xyz, reference.variance_of_mean_xyz(), render.m1_xyz, mask=mask, alpha=alpha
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
        f"{'scene':<22} {'model':<20} {'test':<12} {'reference':<22} {'spp':>5} {'pixels':>7} "
        f"{'max |z|,|t|':>11} {'rejected':>9}  verdict"
    )
    lines = [head, "-" * len(head)]
    for r in results:
        for row in r.rows():
            lines.append(
                f"{row['scene']:<22} {row['model']:<20} {row['mode']:<12} "
                f"{row['reference']:<22} {row['spp']:>5} {row['pixels']:>7} "
                f"{row['max_abs_stat']:>11.2f} {row['rejected']:>9.2%}  {row['verdict']}"
            )
    return "\n".join(lines)
