"""Effect attribution: which physical effect the classic Phong image misses, and by how much.

With P the classic Phong image (hard shadows, scene ambient), P0 the same
without ambient, and R0..R3 the reference ladder (:mod:`compare.render.ladder`),
the total error against the physical reference telescopes into steps::

    P - R4 = (P0 - R0)    model mismatch      (empirical model vs the BRDF, matched lights)
           + (R0 - R1)    soft shadows and light extent
           + (R1 - R2)    indirect light
           + (R2 - R2T)   transparency: refraction, Fresnel, caustics (0 in an opaque scene)
           + (R2T - R3)   material model
           + (R3 - R4)    spectra vs RGB (0 in a scene without spectra: R4 is R3)
           + (P - P0)     the ambient term

Every step is "what Phong would gain by ignoring this effect": a negative
indirect step means the missing indirect light darkens Phong. Per step:
RMSE of the step image, its energy (signed mean luminance, W/(m^2 sr)), the
energy's share of the total (the energies add up to the total exactly, so
the shares add up to 1; undefined when the total is ~0, see
:data:`ENERGY_ATOL`) and the MSE share (MSE_step / sum of the step MSEs,
dimensionless). All sums run over a mask (pixels that see an emitter directly
are excluded) in float64; region fractions are shares of that mask.

The steps are one registry, :data:`STEPS`, of :class:`StepSpec` records (key,
label, minuend, subtrahend); :func:`attribute` and :func:`step_images` read it.

Images are (H, W, 3) linear RGB radiance; luminance is the project's one
luminance, :func:`compare.analysis.metrics.luminance`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from compare.analysis.metrics import LUMINANCE_WEIGHTS, luminance

__all__ = [
    "StepSpec",
    "STEPS",
    "TOTAL",
    "IMAGE_KEYS",
    "ENERGY_ATOL",
    "ENERGY_RTOL",
    "step_images",
    "Step",
    "Attribution",
    "attribute",
    "FittedAmbient",
    "fit_ambient",
    "region_masks",
    "RegionRow",
    "region_table",
    "energy",
    "rmse_of",
]


@dataclass(frozen=True)
class StepSpec:
    """One attribution step of the registry: the step image is ``minuend - subtrahend``.

    ``key``: the step's name in tables, JSON and the CLI (``"model"``, ...);
    ``label``: its words for people; ``minuend``, ``subtrahend``: keys of the
    images (``"P"``, ``"P0"``, ``"R0"`` .. ``"R3"``). The step image is a
    radiance difference, W/(m^2 sr), (H, W, 3).
    """

    key: str
    label: str
    minuend: str
    subtrahend: str

    @property
    def definition(self) -> str:
        """``"minuend - subtrahend"``, as the tables print it."""
        return f"{self.minuend} - {self.subtrahend}"

    def image(self, images: dict) -> np.ndarray:
        """``images[minuend] - images[subtrahend]`` in float64 (radiance, W/(m^2 sr))."""
        missing = [k for k in (self.minuend, self.subtrahend) if k not in images]
        if missing:
            raise KeyError(
                f"step {self.key!r} ({self.definition}) needs image(s) "
                f"{', '.join(missing)}; got {sorted(images)}"
            )
        return np.asarray(images[self.minuend], np.float64) - np.asarray(
            images[self.subtrahend], np.float64
        )


#: The registry of attribution steps, in table order. :func:`attribute` and
#: :func:`step_images` read it; tables and the report get each step's key, label
#: and definition from the :class:`Step` values that :func:`attribute` returns.
STEPS = (
    StepSpec("model", "model mismatch", "P0", "R0"),
    StepSpec("area", "soft shadows and light extent", "R0", "R1"),
    StepSpec("indirect", "indirect light", "R1", "R2"),
    StepSpec("transparency", "transparency (dielectric)", "R2", "R2T"),
    StepSpec("material", "material model", "R2T", "R3"),
    StepSpec("spectra", "spectra vs RGB", "R3", "R4"),
    StepSpec("ambient", "ambient term", "P", "P0"),
)

#: The difference the steps split: classic Phong against the physical reference.
TOTAL = StepSpec("total", "total", "P", "R4")

#: Every image the steps and the total read.
IMAGE_KEYS = tuple(dict.fromkeys(k for s in STEPS + (TOTAL,) for k in (s.minuend, s.subtrahend)))

#: Absolute tolerance on an energy (a mean luminance of a difference image), in
#: radiance units, W/(m^2 sr): a total energy within it (plus :data:`ENERGY_RTOL`
#: of the steps' energies) is "~0" and the energy shares are undefined, and an
#: indirect step within it has no "ambient recovers" fraction.
ENERGY_ATOL = 1e-12

#: Relative tolerance, dimensionless: a total energy below ``ENERGY_RTOL`` times
#: the sum of the steps' absolute energies is cancellation round-off, not a total.
ENERGY_RTOL = 1e-9


def step_images(images: dict) -> dict:
    """``{step key: minuend - subtrahend}`` for every step of :data:`STEPS`.

    ``images``: {"P", "P0", "R0", "R1", "R2", "R2T", "R3", "R4"} -> (H, W, 3) radiance
    (extra keys are ignored). Returns float64 (H, W, 3) difference images,
    W/(m^2 sr), in the registry's order; a missing image raises ``KeyError``
    naming the step.
    """
    return {spec.key: spec.image(images) for spec in STEPS}


def _mask(shape, mask):
    return np.ones(shape[:2], bool) if mask is None else np.asarray(mask, bool)


def energy(diff, mask=None) -> float:
    """Signed mean luminance of a difference image over ``mask`` (W/(m^2 sr))."""
    m = _mask(diff.shape, mask)
    return float(np.mean(luminance(np.asarray(diff, np.float64))[m]))


def rmse_of(diff, mask=None) -> float:
    """Root mean square of a difference image over ``mask`` and the 3 channels
    (radiance, W/(m^2 sr))."""
    m = _mask(diff.shape, mask)
    d = np.asarray(diff, np.float64)[m]
    return float(np.sqrt(np.mean(d * d)))


@dataclass(frozen=True)
class Step:
    """One attribution step. ``energy_stderr``: standard error of ``energy``
    from the rungs' per-pixel variances; ``noise_rmse``: the RMS noise of the
    step image's luminance, sqrt(mean(var_a + var_b)) (both assume the two
    images' noise independent; None for Phong-only steps, which are noise
    free against each other); ``rmse_luminance``: the step's RMSE in luminance."""

    key: str
    label: str
    definition: str
    rmse: float
    energy: float
    energy_share: float | None
    mse_share: float
    energy_stderr: float | None = None
    rmse_luminance: float | None = None
    noise_rmse: float | None = None

    @property
    def is_zero(self) -> bool:
        """The step image is exactly 0 over the mask (RMSE and energy both 0)."""
        return self.rmse == 0.0 and self.energy == 0.0

    @property
    def beyond_noise(self) -> bool:
        """The step is more than the references' noise: its luminance RMSE
        exceeds twice its noise RMS (its MSE four times what noise alone gives),
        or its energy is more than 4 standard errors from 0 (a small error
        everywhere, in one direction). A step that is exactly 0 is never beyond
        noise. Where no noise is known (or the noise is exactly 0), any
        non-zero step is beyond noise. RMSEs and energies in W/(m^2 sr)."""
        if self.is_zero:
            return False
        if self.noise_rmse is None or self.rmse_luminance is None:
            return True
        if self.energy_stderr and abs(self.energy) > 4.0 * self.energy_stderr:
            return True
        if self.noise_rmse == 0.0:
            return True
        return self.rmse_luminance > 2.0 * self.noise_rmse

    def to_dict(self) -> dict:
        return {**self.__dict__, "beyond_noise": self.beyond_noise}


@dataclass(frozen=True)
class Attribution:
    """The steps, the total (P - R3), and what ambient recovers of the indirect step.

    ``ambient_recovers``: energy(P - P0) / -energy(R1 - R2), the fraction of
    the missing indirect energy that the ambient term puts back (None when
    the indirect step's energy is ~0, :data:`ENERGY_ATOL`); ``indirect_rmse_after_ambient``:
    RMSE of (R1 - R2) + (P - P0), the indirect error left once ambient is added
    (W/(m^2 sr)). Both None when the registry has no "indirect" or no "ambient" step.
    """

    steps: tuple
    total_rmse: float
    total_energy: float
    ambient_recovers: float | None
    indirect_rmse_after_ambient: float | None
    pixels: int
    params: dict = field(default_factory=dict)

    def step(self, key: str) -> Step:
        return next(s for s in self.steps if s.key == key)

    def to_dict(self) -> dict:
        out = {k: v for k, v in self.__dict__.items() if k != "steps"}
        out["steps"] = [s.to_dict() for s in self.steps]
        return out


def attribute(images: dict, *, mask=None, variances: dict | None = None) -> Attribution:
    """Split P - R3 (:data:`TOTAL`) into the steps of the registry :data:`STEPS`.

    ``images``: {"P", "P0", "R0", "R1", "R2", "R2T", "R3", "R4"} -> (H, W, 3) radiance,
    W/(m^2 sr); energies and RMSEs come out in W/(m^2 sr), shares dimensionless.
    ``variances``: optional {name: (H, W) variance of each pixel's mean
    luminance} (Y of the moment integrator) for the energies' standard errors.
    """
    missing = [k for k in IMAGE_KEYS if k not in images]
    if missing:
        raise KeyError(
            f"attribution needs images {', '.join(IMAGE_KEYS)}; missing {', '.join(missing)}"
        )
    im = {k: np.asarray(images[k], np.float64) for k in IMAGE_KEYS}
    m = _mask(im[TOTAL.minuend].shape, mask)
    n = int(m.sum())
    if n == 0:
        raise ValueError("attribution mask is empty: no pixel left to compare")
    diffs = step_images(im)
    total = TOTAL.image(im)
    total_energy = energy(total, m)
    mses = {k: rmse_of(d, m) ** 2 for k, d in diffs.items()}
    mse_sum = sum(mses.values())

    def summed_variance(a, b):
        if not variances or a not in variances and b not in variances:
            return None
        zero = np.zeros(m.shape)
        return (
            np.asarray(variances.get(a, zero), np.float64)[m]
            + np.asarray(variances.get(b, zero), np.float64)[m]
        )

    energies = {spec.key: energy(diffs[spec.key], m) for spec in STEPS}
    # the shares are undefined when the total is ~0: below round-off of the
    # steps' energies (ENERGY_RTOL) or ENERGY_ATOL in radiance units
    share_defined = abs(total_energy) > (
        ENERGY_RTOL * sum(abs(e) for e in energies.values()) + ENERGY_ATOL
    )
    steps = []
    for spec in STEPS:
        d = diffs[spec.key]
        e = energies[spec.key]
        v = summed_variance(spec.minuend, spec.subtrahend)
        dy = luminance(d)[m]
        steps.append(
            Step(
                spec.key,
                spec.label,
                spec.definition,
                float(np.sqrt(mses[spec.key])),
                e,
                e / total_energy if share_defined else None,
                mses[spec.key] / mse_sum if mse_sum > 0 else 0.0,
                None if v is None else float(np.sqrt(v.sum()) / n),
                float(np.sqrt(np.mean(dy * dy))),
                None if v is None else float(np.sqrt(v.mean())),
            )
        )
    indirect = energies.get("indirect", 0.0)
    ambient_e = energies.get("ambient", 0.0)
    both = "indirect" in diffs and "ambient" in diffs
    return Attribution(
        steps=tuple(steps),
        total_rmse=rmse_of(total, m),
        total_energy=total_energy,
        ambient_recovers=(ambient_e / -indirect) if both and abs(indirect) > ENERGY_ATOL else None,
        indirect_rmse_after_ambient=(
            rmse_of(diffs["indirect"] + diffs["ambient"], m) if both else None
        ),
        pixels=n,
        params={"luminance_weights": list(LUMINANCE_WEIGHTS), "mask_pixels": n},
    )


@dataclass(frozen=True)
class FittedAmbient:
    """Least-squares ambient ``ia`` (RGB) for classic Phong against R2, and the
    RMSE / energy error against R2 with no ambient, the scene's, and the fit."""

    ia: tuple
    scene_ia: tuple
    rmse_none: float
    rmse_scene: float
    rmse_fitted: float
    energy_none: float
    energy_scene: float
    energy_fitted: float

    def to_dict(self) -> dict:
        return dict(self.__dict__)


def fit_ambient(phong_no_ambient, ka_image, target, *, mask=None, scene_ia=(0.0, 0.0, 0.0)):
    """Fit Ia per channel: min over Ia of sum_p (P0 + Ia ka - target)^2.

    ``phong_no_ambient`` P0, ``target`` (R2): (H, W, 3) radiance;
    ``ka_image``: (H, W, 3) the ambient coefficient seen at each pixel
    (the pixel mean of ka over its samples; 0 where nothing was hit).
    Closed form Ia_c = sum ka_c (target_c - P0_c) / sum ka_c^2, clamped at 0
    (a negative ambient light is not a light). What remains is the part of
    the indirect light that no constant can model. Units: ka dimensionless,
    so Ia (``ia``, ``scene_ia``) is a radiance, W/(m^2 sr), like the RMSEs
    and energies of the result.
    """
    p0 = np.asarray(phong_no_ambient, np.float64)
    ka = np.asarray(ka_image, np.float64)
    t = np.asarray(target, np.float64)
    m = _mask(p0.shape, mask)
    num = np.sum((ka * (t - p0))[m], axis=0)
    den = np.sum((ka * ka)[m], axis=0)
    ia = np.where(den > 0, num / np.where(den > 0, den, 1.0), 0.0)
    ia = np.maximum(ia, 0.0)
    scene = np.asarray(scene_ia, np.float64)
    with_scene = p0 + scene * ka
    fitted = p0 + ia * ka
    return FittedAmbient(
        ia=tuple(float(x) for x in ia),
        scene_ia=tuple(float(x) for x in scene),
        rmse_none=rmse_of(p0 - t, m),
        rmse_scene=rmse_of(with_scene - t, m),
        rmse_fitted=rmse_of(fitted - t, m),
        energy_none=energy(p0 - t, m),
        energy_scene=energy(with_scene - t, m),
        energy_fitted=energy(fitted - t, m),
    )


def region_masks(visibility, *, r1=None, r2=None, mask=None, lit=0.98, umbra=0.02) -> dict:
    """Lit / penumbra / umbra / indirect-dominated masks, (H, W) bool each.

    ``visibility``: (H, W) fraction of the area lights' ``samples:N`` shadow
    rays that reach the light, among those the surface faces (NaN where no
    area light faces it: such pixels belong to no shadow region).
    lit: visibility >= ``lit``; umbra: <= ``umbra``; penumbra: in between.
    Indirect-dominated (needs ``r1``, ``r2``): luminance(R2 - R1) > luminance(R1).
    """
    v = np.asarray(visibility, np.float64)
    base = _mask(v.shape, mask)
    valid = base & np.isfinite(v)
    out = {"all": base.copy()}
    if valid.any():
        out["lit"] = valid & (v >= lit)
        out["penumbra"] = valid & (v > umbra) & (v < lit)
        out["umbra"] = valid & (v <= umbra)
    if r1 is not None and r2 is not None:
        y1 = luminance(np.asarray(r1, np.float64))
        y2 = luminance(np.asarray(r2, np.float64))
        out["indirect"] = base & ((y2 - y1) > y1)
    return out


@dataclass(frozen=True)
class RegionRow:
    """Error of a test image against a reference inside one region."""

    region: str
    pixels: int
    fraction: float
    rmse: float
    mae: float
    bias: float
    relative_bias: float | None
    step_energy: dict

    def to_dict(self) -> dict:
        return dict(self.__dict__)


def region_table(
    reference, test, regions: dict, *, step_images: dict | None = None, mask=None
) -> list:
    """One :class:`RegionRow` per non-empty region.

    ``fraction``: the region's share of the *compared* pixels, n_region / n_mask
    (dimensionless; the "all" region has fraction 1). The compared pixels are
    ``mask`` when given, else the ``"all"`` region (what :func:`region_masks`
    returns: its ``mask``, emitter pixels left out), else the whole image.
    Regions are cut to those pixels. ``rmse``, ``mae``: radiance over the
    region's pixels and the 3 channels, W/(m^2 sr); ``bias``: signed mean
    luminance of test - reference, W/(m^2 sr); ``relative_bias``: bias / mean
    reference luminance in the region (dimensionless). ``step_images``:
    optional {step key: difference image} (:func:`step_images`), whose
    energies per region (W/(m^2 sr)) go into ``step_energy``.
    """
    r = np.asarray(reference, np.float64)
    t = np.asarray(test, np.float64)
    if mask is not None:
        compared = np.asarray(mask, bool)
    elif "all" in regions:
        compared = np.asarray(regions["all"], bool)
    else:
        compared = np.ones(r.shape[:2], bool)
    total = int(compared.sum())
    d = t - r
    ref_lum = luminance(r)
    rows = []
    for name, region in regions.items():
        m = np.asarray(region, bool) & compared
        n = int(m.sum())
        if n == 0:
            continue
        ref_y = float(np.mean(ref_lum[m]))
        b = energy(d, m)
        rows.append(
            RegionRow(
                region=name,
                pixels=n,
                fraction=n / total,
                rmse=rmse_of(d, m),
                mae=float(np.mean(np.abs(d[m]))),
                bias=b,
                relative_bias=b / ref_y if ref_y > 0 else None,
                step_energy={k: energy(img, m) for k, img in (step_images or {}).items()},
            )
        )
    return rows
