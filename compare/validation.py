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

from dataclasses import dataclass
from pathlib import Path

from .mitsuba_scene import compile_scene
from .phong_renderer import PhongOptions, emitter_coverage, render_phong
from .references import render_mitsuba
from .scene import Scene, load_scene
from .statistics import HypothesisTest, rgb_to_xyz, z_test

__all__ = ["ValidationResult", "validate_scene", "validation_setup", "default_validation_scenes",
           "ALPHA"]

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

    @property
    def passed(self) -> bool:
        return self.test.passed

    def row(self) -> dict:
        t = self.test
        tested = t.n_tests + t.n_exact
        return {"scene": self.scene, "model": self.model, "reference": f"mitsuba direct, {self.materials}",
                "spp": self.spp, "pixels": t.n_pixels, "tests": tested,
                "max_abs_z": t.max_abs_statistic, "rejected": t.fraction_rejected,
                "verdict": "pass" if t.passed else "FAIL"}


def validation_setup(scene: Scene) -> tuple[str, str]:
    """(Phong model, Mitsuba materials) for a validation scene (see module doc)."""
    specular = any(max(m.ks) > 0 for m in scene.materials.values())
    return ("normalized", "phong") if specular else ("phong", "diffuse")


def validate_scene(scene: Scene, *, spp: int | None = None, seed: int | None = None,
                   alpha: float = ALPHA, phong_options: PhongOptions | None = None,
                   progress: bool = False) -> ValidationResult:
    """Render ``scene`` both ways and run the per-pixel z-test.

    ``phong_options`` overrides the Phong side (tests use it to prove that a
    wrong model is rejected); by default shadows ``hard``, ambient ``off``,
    area lights ``center``, the model from :func:`validation_setup`.
    """
    spp = spp or scene.render.spp
    seed = scene.render.seed if seed is None else seed
    model, materials = validation_setup(scene)
    options = phong_options or PhongOptions(model=model, shadows="hard", area_lights="center",
                                            ambient="off")
    compiled = compile_scene(scene, materials=materials, area_lights="center")
    reference = render_mitsuba(compiled, integrator={"type": "direct"}, spp=spp, seed=seed,
                               progress=progress, label=f"{scene.name} reference")
    phong = render_phong(scene, options, spp=spp, seed=seed)
    mask = emitter_coverage(scene, spp=spp, seed=seed) == 0.0
    test = z_test(rgb_to_xyz(reference.image), reference.variance_of_mean_xyz(),
                  rgb_to_xyz(phong.image), mask=mask, alpha=alpha)
    return ValidationResult(scene.name, options.model, materials, spp, test)


def default_validation_scenes(root: Path = Path("scenes")) -> list[Path]:
    """The Lambertian suite scenes plus everything in ``scenes/validation/``."""
    paths = [root / "lambert_plane.toml", root / "lambert_sphere.toml"]
    paths += sorted((root / "validation").glob("*.toml"))
    return [p for p in paths if p.exists()]


def validate_files(paths, **kw) -> list[ValidationResult]:
    return [validate_scene(load_scene(p), **kw) for p in paths]


def format_table(results) -> str:
    """The `lighting-compare validate` table, one row per scene."""
    head = f"{'scene':<22} {'model':<11} {'reference':<24} {'spp':>5} {'pixels':>7} " \
           f"{'max |z|':>8} {'rejected':>9}  verdict"
    lines = [head, "-" * len(head)]
    for r in results:
        row = r.row()
        lines.append(f"{row['scene']:<22} {row['model']:<11} {row['reference']:<24} {row['spp']:>5} "
                     f"{row['pixels']:>7} {row['max_abs_z']:>8.2f} {row['rejected']:>9.2%}  "
                     f"{row['verdict']}")
    return "\n".join(lines)
