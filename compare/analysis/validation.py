"""Validating the Phong renderer against Mitsuba where the two models coincide.

Lambertian surfaces, point lights (area lights as ``center`` lobes), direct
light only: there the lecture's Phong diffuse term with I_i = I / (pi r^2)
*is* Lambert's law, and the normalized Phong model *is* the Phong BSDF
plugin. The Phong image (hard shadows, no ambient) must then equal the
path-traced one within its Monte Carlo noise.

The test (as in Mitsuba's own render tests): both images in CIE XYZ (the
Phong image through Mitsuba's RGB -> XYZ matrix, so that both sides use one
conversion), a per-pixel z-test with the reference's variance of the mean
from the ``moment`` integrator, Sidak-corrected to a family-wise alpha of
0.01 over all tested pixels and channels; zero-variance pixels must agree to
float precision. Pixels that see an emitter directly are left out.

Diffuse scenes are checked against Mitsuba's own ``diffuse`` BSDF (an
implementation independent of ours) with the classic ``phong`` model;
scenes with specular materials against the Phong BSDF plugin with the
``normalized`` model.
"""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from compare.render.cache import Cache, render_key
from compare.render.phong import PhongOptions, emitter_coverage, render_phong
from compare.render.passes import one_spp_per_pass, render_direct_per_light
from compare.scene import Scene, load_scene
from compare.analysis.statistics import HypothesisTest, rgb_to_xyz, z_test

__all__ = ["ValidationResult", "validate_scene", "validation_setup", "default_validation_scenes",
           "validate_files", "check_against", "format_table", "injected_fault", "FAULTS", "ALPHA"]

#: Family-wise significance of the per-pixel test (Mitsuba's render tests use 0.01).
ALPHA = 0.01


@dataclass(frozen=True)
class ValidationResult:
    """One scene's verdict: what was compared and the test's outcome."""

    scene: str
    model: str
    materials: str
    spp: int
    test: HypothesisTest
    fault: str | None = None

    @property
    def passed(self) -> bool:
        return self.test.passed

    def row(self) -> dict:
        t = self.test
        tested = t.n_tests + t.n_exact
        model = self.model + (f" [{self.fault}]" if self.fault else "")
        return {"scene": self.scene, "model": model, "reference": f"mitsuba direct, {self.materials}",
                "spp": self.spp, "pixels": t.n_pixels, "tests": tested,
                "max_abs_z": t.max_abs_statistic, "rejected": t.fraction_rejected,
                "verdict": "pass" if t.passed else "FAIL"}


def validation_setup(scene: Scene) -> tuple[str, str]:
    """(Phong model, Mitsuba materials) for a validation scene (see module doc)."""
    specular = any(max(m.ks) > 0 for m in scene.materials.values())
    return ("normalized", "phong") if specular else ("phong", "diffuse")


def _faults():
    """Deliberately wrong Phong models, to show that the test rejects them.

    Each maps a function of :mod:`compare.shading.phong` (which the renderer
    looks up at call time) to a wrong version:
    ``no-pi``: kd without the 1/pi (I_i = I / r^2, f_d = kd);
    ``no-cos``: cos(theta) left out of the diffuse term and the irradiance;
    ``light+2%``: every light 2 % too bright.
    """
    from compare.shading import phong as pm

    return {
        "no-pi": {"point_light_term": lambda i, r: i / (r * r),
                  "directional_light_term": lambda e: e,
                  "lambert_brdf": lambda kd: kd},
        "no-cos": {"lambert": lambda kd, c: kd,
                   "point_irradiance": lambda i, c, r: i / (r * r)},
        "light+2%": {name: (lambda f: lambda *a: 1.02 * f(*a))(getattr(pm, name))
                     for name in ("point_light_term", "directional_light_term",
                                  "point_irradiance")},
    }


FAULTS = ("no-pi", "no-cos", "light+2%")


@contextmanager
def injected_fault(kind: str | None):
    """Within the block the Phong model is wrong as ``kind`` says (None: no fault)."""
    if kind is None:
        yield
        return
    from compare.shading import phong as pm

    table = _faults()
    if kind not in table:
        raise ValueError(f"unknown fault {kind!r}; expected one of {', '.join(FAULTS)}")
    saved = {name: getattr(pm, name) for name in table[kind]}
    try:
        for name, fn in table[kind].items():
            setattr(pm, name, fn)
        yield
    finally:
        for name, fn in saved.items():
            setattr(pm, name, fn)


def validate_scene(scene: Scene, *, spp: int | None = None, seed: int | None = None,
                   alpha: float = ALPHA, phong_options: PhongOptions | None = None,
                   materials: str | None = None, fault: str | None = None,
                   cache: Cache | None = None, progress: bool = False) -> ValidationResult:
    """Render ``scene`` both ways and run the per-pixel z-test.

    ``phong_options`` overrides the Phong side; by default shadows ``hard``,
    ambient ``off``, area lights ``center``, the model from
    :func:`validation_setup` (``materials`` overrides its Mitsuba side).
    ``fault`` (one of :data:`FAULTS`) renders the Phong side with a
    deliberately wrong model: the test must then fail. ``cache`` keeps the
    reference between runs (it is stored in float32, as every reference).
    """
    spp = spp or scene.render.spp
    seed = scene.render.seed if seed is None else seed
    model, default_materials = validation_setup(scene)
    materials = materials or default_materials
    options = phong_options or PhongOptions(model=model, shadows="hard", area_lights="center",
                                            ambient="off")
    key = render_key("validation", scene, spp=spp, seed=seed, materials=materials)
    reference, _ = (cache or Cache(enabled=False)).get_or_render(
        key, lambda: render_direct_per_light(scene, materials=materials, spp=spp, seed=seed,
                                             progress=progress, label=f"{scene.name} reference"))
    test = check_against(scene, reference, options, alpha=alpha, fault=fault)
    return ValidationResult(scene.name, options.model, materials, spp, test, fault)


def check_against(scene: Scene, reference, options: PhongOptions, *, alpha: float = ALPHA,
                 fault: str | None = None) -> HypothesisTest:
    """The per-pixel z-test of a Phong render against a per-light reference.

    ``reference``: a :class:`~compare.render.passes.Render` from
    :func:`~compare.render.passes.render_direct_per_light` (its spp and seed
    are used, so that both renderers trace the same camera samples).
    """
    spp, seed, shared = reference.spp, reference.seed, one_spp_per_pass(scene)
    with injected_fault(fault):  # the reference is rendered with the true model
        phong = render_phong(scene, options, spp=spp, seed=seed, max_samples_per_pass=shared)
    mask = emitter_coverage(scene, spp=spp, seed=seed, max_samples_per_pass=shared) == 0.0
    return z_test(rgb_to_xyz(reference.image), reference.variance_of_mean_xyz(),
                  rgb_to_xyz(phong.image), mask=mask, alpha=alpha)


def default_validation_scenes(root: Path = Path("scenes")) -> list[Path]:
    """The Lambertian suite scenes plus everything in ``scenes/validation/``."""
    paths = [root / "lambert_plane.toml", root / "lambert_sphere.toml"]
    paths += sorted((root / "validation").glob("*.toml"))
    return [p for p in paths if p.exists()]


def validate_files(paths, **kw) -> list[ValidationResult]:
    return [validate_scene(load_scene(p), **kw) for p in paths]


def format_table(results) -> str:
    """The `lighting-compare validate` table, one row per scene."""
    head = f"{'scene':<22} {'model':<20} {'reference':<24} {'spp':>5} {'pixels':>7} " \
           f"{'max |z|':>8} {'rejected':>9}  verdict"
    lines = [head, "-" * len(head)]
    for r in results:
        row = r.row()
        lines.append(f"{row['scene']:<22} {row['model']:<20} {row['reference']:<24} {row['spp']:>5} "
                     f"{row['pixels']:>7} {row['max_abs_z']:>8.2f} {row['rejected']:>9.2%}  "
                     f"{row['verdict']}")
    return "\n".join(lines)
