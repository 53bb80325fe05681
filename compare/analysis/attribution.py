"""Effect attribution: which physical effect the classic Phong image misses, and by how much.

With P the classic Phong image (hard shadows, scene ambient), P0 the same
without ambient, and R0..R3 the reference ladder (:mod:`compare.render.ladder`),
the total error against the physical reference telescopes into steps::

    P - R4 = (P0 - R0)    model mismatch      (empirical model vs the BRDF, matched lights)
           + (R0 - R0E)   environment light   (the constant environment's light on
                                               surfaces, occluded; 0 without one: R0E is R0)
           + (R0E - R1)   soft shadows and light extent
           + (R1 - R2)    indirect light
           + (R2 - R2T)   transparency: refraction, Fresnel, caustics (0 in an opaque scene)
           + (R2T - R3)   material model
           + (R3 - R4)    spectra vs RGB (0 in a scene without spectra: R4 is R3)
           + (P - P0)     the ambient term

Every step is "what Phong would gain by ignoring this effect": a negative
indirect step means the missing indirect light darkens Phong. Per step d_i,
with e = P - R4 the total error (sums over the compared pixels and the three
channels, in float64):

- its RMSE and its energy (signed mean luminance, W/(m^2 sr)), and the
  energy's share of the total energy (the energies add up to the total
  exactly; undefined when the total is ~0, see :data:`ENERGY_ATOL`);
- its **share of the error**, the signed projection ``<d_i, e> / <e, e>``:
  the steps sum to e, so these shares sum to 1 exactly. A negative share is a
  step that cancels part of the others' error (on cornell_box the missing
  indirect light cancels the ambient term's excess);
- its **error if modelled**, ``MSE(e - d_i) / MSE(e)``: the total error left,
  relative to today's, if Phong got this one effect right and nothing else.
  The headline's "largest effect" (:meth:`Attribution.largest`) is the
  step whose modelling would cut the total MSE the most
  (``1 - error_if_modelled`` largest), among the steps beyond noise;
- the pairs of steps that **cancel** (:class:`Cancellation`): a strongly
  negative ``<d_i, d_j>`` (cosine below :data:`CANCEL_COSINE`).

Noise comes from the renders' batches (:mod:`compare.analysis.batch_stats`):
per-batch step images carry the correlation between rungs, so a step that
repeats a rung has noise 0 exactly; energies have batch-means standard
errors, RMSEs and shares jackknife ones, with Student-t intervals. All sums
run over a mask (pixels that see an emitter directly are excluded); region
fractions are shares of that mask.

The steps are one registry, :data:`STEPS`, of :class:`StepSpec` records (key,
label, minuend, subtrahend); :func:`attribute` and :func:`step_images` read it.

Images are (H, W, 3) linear RGB radiance; luminance is the project's one
luminance, :func:`compare.analysis.metrics.luminance`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from compare.analysis.batch_stats import (
    LEVEL,
    batch_mean_se,
    jackknife_se,
    masked_batches,
    nonnegative,
    t_interval,
    t_quantile,
)
from compare.analysis.metrics import LUMINANCE_WEIGHTS, luminance
from compare.analysis.statistics import ZERO_TOLERANCE

__all__ = [
    "StepSpec",
    "STEPS",
    "TOTAL",
    "IMPORT_STEP",
    "RENDERER_STEP",
    "ALL_STEPS",
    "REFERENCES",
    "chain",
    "image_keys",
    "IMAGE_KEYS",
    "ENERGY_ATOL",
    "ENERGY_RTOL",
    "step_images",
    "Step",
    "Attribution",
    "Cancellation",
    "CANCEL_COSINE",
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
    StepSpec("environment", "environment light", "R0", "R0E"),
    StepSpec("area", "soft shadows and light extent", "R0E", "R1"),
    StepSpec("indirect", "indirect light", "R1", "R2"),
    StepSpec("transparency", "transparency (dielectric)", "R2", "R2T"),
    StepSpec("material", "material model", "R2T", "R3"),
    StepSpec("spectra", "spectra vs RGB", "R3", "R4"),
    StepSpec("ambient", "ambient term", "P", "P0"),
)

#: The difference the steps split: classic Phong against the physical reference.
TOTAL = StepSpec("total", "total", "P", "R4")

#: The step of an imported file's approximations: R4 (the scene as imported)
#: against RF (Mitsuba's own render of the file as written,
#: :mod:`compare.render.file_reference`). It exists only where RF is rendered:
#: the chain then ends at RF, and the total is P - RF.
IMPORT_STEP = StepSpec("import", "import approximation", "R4", "RF")

#: Every step a comparison may have, in table order: the summaries' columns
#: (a step a comparison lacks is empty there).
ALL_STEPS = STEPS[:-1] + (IMPORT_STEP,) + STEPS[-1:]

#: The rungs a comparison's total may end at: R4, or RF where it is rendered.
REFERENCES = ("R4", "RF")


#: The first step of an outside renderer's image X (an external variant):
#: what its renderer does otherwise than the lecture's classic Phong P.
RENDERER_STEP = StepSpec("renderer", "renderer vs classic Phong", "X", "P")


def chain(reference: str = "R4", *, external: bool = False) -> tuple:
    """(steps, total) of a comparison whose reference is ``reference``
    (:data:`REFERENCES`): the registry :data:`STEPS` and P - R4, or with RF
    the import step too (:data:`ALL_STEPS`) and P - RF, so that the steps
    still add up to the total pixel by pixel. ``external``: the chain of an
    outside renderer's image X: :data:`RENDERER_STEP` (X - P) first, then
    the classic image's steps, and the total X - the reference."""
    if reference == "R4":
        steps, total = STEPS, TOTAL
    elif reference == "RF":
        steps, total = ALL_STEPS, StepSpec("total", "total", "P", "RF")
    else:
        raise ValueError(f"reference must be one of {REFERENCES}, got {reference!r}")
    if external:
        return (RENDERER_STEP,) + steps, StepSpec("total", "total", "X", total.subtrahend)
    return steps, total


def image_keys(reference: str = "R4", *, external: bool = False) -> tuple:
    """Every image the steps and the total of :func:`chain` (``reference``) read."""
    steps, total = chain(reference, external=external)
    return tuple(dict.fromkeys(k for s in steps + (total,) for k in (s.minuend, s.subtrahend)))


#: Every image the steps and the total read (reference R4).
IMAGE_KEYS = image_keys("R4")

#: Absolute tolerance on an energy (a mean luminance of a difference image), in
#: radiance units, W/(m^2 sr): a total energy within it (plus :data:`ENERGY_RTOL`
#: of the steps' energies) is "~0" and the energy shares are undefined, and an
#: indirect (and environment) energy within it has no "ambient recovers" fraction.
ENERGY_ATOL = 1e-12

#: Relative tolerance, dimensionless: a total energy below ``ENERGY_RTOL`` times
#: the sum of the steps' absolute energies is cancellation round-off, not a total.
ENERGY_RTOL = 1e-9


def step_images(images: dict, reference: str = "R4", *, external: bool = False) -> dict:
    """``{step key: minuend - subtrahend}`` for every step of :func:`chain`
    (``reference``; :data:`STEPS` for R4).

    ``images``: {"P", "P0", "R0", "R1", "R2", "R2T", "R3", "R4"} (and "RF")
    -> (H, W, 3) radiance (extra keys are ignored). Returns float64 (H, W, 3)
    difference images, W/(m^2 sr), in the registry's order; a missing image
    raises ``KeyError`` naming the step.
    """
    return {spec.key: spec.image(images) for spec in chain(reference, external=external)[0]}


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


#: Float32 epsilons of a step's two images' peak below which the step's RMSE is
#: round-off, not an effect: the renders accumulate in float32, and two
#: renderers computing the same light in a different order differ by a few
#: eps32 of the terms summed into a pixel (the validation's zero-variance
#: tolerance, compare.analysis.statistics.ZERO_TOLERANCE, is the same rule).
FLOAT_RESOLUTION = ZERO_TOLERANCE * float(np.finfo(np.float32).eps)

#: Two steps "cancel" when the cosine of their images, <d_i, d_j> / (|d_i| |d_j|),
#: is below this: each undoes much of the other, pixel by pixel.
CANCEL_COSINE = -0.5


@dataclass(frozen=True)
class Step:
    """One attribution step (module docstring). Radiances in W/(m^2 sr).

    ``rmse``: RMSE of the step image over pixels and channels; ``energy``:
    its signed mean luminance; ``energy_share``: energy / total energy (None
    when the total is ~0); ``share``: the signed projection <d, e> / <e, e>
    on the total error (the steps' shares sum to 1; None when e is 0);
    ``error_if_modelled``: MSE(e - d) / MSE(e) (None when e is 0);
    ``rmse_luminance``: the step's RMSE in luminance. From the batches (None
    without them): ``energy_stderr`` (batch means), ``noise_rmse`` (RMS over
    pixels of the noise of the step's luminance, from the spread of its
    per-batch images), ``intervals`` {"energy", "rmse", "share":
    (low, high)} at :data:`~compare.analysis.batch_stats.LEVEL`, and
    ``batches`` (B). ``float_floor``: the RMSE below which the step is float32
    round-off of its two images (:data:`FLOAT_RESOLUTION` of their peak), never
    beyond noise."""

    key: str
    label: str
    definition: str
    rmse: float
    energy: float
    energy_share: float | None
    share: float | None
    error_if_modelled: float | None
    rmse_luminance: float
    energy_stderr: float | None = None
    noise_rmse: float | None = None
    intervals: dict = field(default_factory=dict)
    batches: int = 0
    float_floor: float = 0.0

    @property
    def is_zero(self) -> bool:
        """The step image is exactly 0 over the mask (RMSE and energy both 0)."""
        return self.rmse == 0.0 and self.energy == 0.0

    @property
    def reduction(self) -> float | None:
        """1 - error_if_modelled: the fraction of the total MSE that modelling
        this effect alone would remove (negative: it would add error)."""
        return None if self.error_if_modelled is None else 1.0 - self.error_if_modelled

    @property
    def beyond_noise(self) -> bool:
        """The step is more than the renders' noise: its luminance RMSE
        exceeds twice its noise RMS (its MSE four times what noise alone
        gives), or its energy's 99.9 % t-interval over the batches excludes 0
        (a small error everywhere, in one direction). A step that is exactly 0,
        or whose RMSE is within float32 round-off (``float_floor``), is never
        beyond noise; where no noise is known (no batches), or the
        batches show none, any non-zero step is. RMSEs and energies in W/(m^2 sr)."""
        if self.is_zero or self.rmse <= self.float_floor:
            return False
        if self.noise_rmse is None or self.energy_stderr is None:
            return True
        if self.noise_rmse == 0.0 and self.energy_stderr == 0.0:
            return True  # a non-zero step between noise-free batches is real
        if abs(self.energy) > t_quantile(self.batches, 0.999) * self.energy_stderr:
            return True
        return self.rmse_luminance > 2.0 * self.noise_rmse

    def to_dict(self) -> dict:
        out = {k: v for k, v in self.__dict__.items() if k != "intervals"}
        out["intervals"] = {k: list(v) for k, v in self.intervals.items()}
        return {**out, "reduction": self.reduction, "beyond_noise": self.beyond_noise}


@dataclass(frozen=True)
class Cancellation:
    """Two steps that undo each other (cosine of their images below
    :data:`CANCEL_COSINE`). ``cosine``: <d_a, d_b> / (|d_a| |d_b|);
    ``energy_cancelled``: -energy_b / energy_a, the fraction of a's energy
    that b puts back (None when a's energy is ~0); ``left``: RMSE(d_a + d_b)
    / RMSE(d_a), what remains of a pixel by pixel once b is added (0: b
    cancels a everywhere; near 1: the energies cancel, the images do not)."""

    a: str
    b: str
    a_label: str
    b_label: str
    cosine: float
    energy_cancelled: float | None
    left: float

    def sentence(self) -> str:
        """The pair in words, for the page and the tables. Where b's energy
        goes the same way as a's (``energy_cancelled`` <= 0) the images still
        oppose each other pixel by pixel, but no energy cancels: said so,
        never as a negative percentage cancelled."""
        a, b = f"the step “{self.a_label}”", f"the step “{self.b_label}”"
        left = f"{100 * self.left:.0f} % of its RMSE is left"
        if self.energy_cancelled is not None and self.energy_cancelled <= 0.0:
            return (
                f"{b} opposes {a} pixel by pixel (cosine {self.cosine:.2f}; {left} once "
                "it is added), but cancels none of its energy: their energies add up"
            )
        if self.energy_cancelled is None:
            amount = "cancels much of"
        else:
            amount = f"cancels {100 * self.energy_cancelled:.0f} % of the energy of"
        how = "and pixel by pixel" if self.left < 0.5 else f"but not pixel by pixel ({left})"
        return f"{b} {amount} {a}, {how}"

    def to_dict(self) -> dict:
        return {**self.__dict__, "sentence": self.sentence()}


@dataclass(frozen=True)
class Attribution:
    """The steps, the total (P - R4, or P - RF: ``reference``), the cancelling
    pairs, and what ambient recovers of the indirect step.

    ``ambient_recovers``: energy(P - P0) / -(energy(R1 - R2) + energy(R0 -
    R0E)), the fraction of the missing indirect and environment energy that
    the ambient term puts back (:data:`AMBIENT_STANDS_FOR`); None with
    ``ambient_recovers_reason`` when it is undefined (no indirect or ambient
    step, the missing energy ~0 (:data:`ENERGY_ATOL`) or within its noise
    of 0). ``indirect_rmse_after_ambient``: RMSE of (R1 - R2) + (P - P0),
    the indirect error left once ambient is added (W/(m^2 sr)).
    ``total_rmse_interval``: (low, high) from the batches (None without).
    ``criterion``: the words of the headline's rule (:meth:`largest`).
    """

    steps: tuple
    total_rmse: float
    total_energy: float
    ambient_recovers: float | None
    indirect_rmse_after_ambient: float | None
    pixels: int
    params: dict = field(default_factory=dict)
    total_rmse_interval: tuple | None = None
    total_energy_interval: tuple | None = None
    cancellations: tuple = ()
    ambient_recovers_reason: str | None = None
    batches: int = 0
    reference: str = "R4"
    split: str = "P"  # the image whose error is split: P, or X (an outside renderer's)

    criterion = (
        "the effect whose modelling alone would cut the total MSE the most "
        "(largest 1 - MSE(e - d) / MSE(e)), among the steps beyond noise"
    )

    def step(self, key: str) -> Step:
        return next(s for s in self.steps if s.key == key)

    def largest(self) -> Step | None:
        """The headline's largest effect (:attr:`criterion`): the step beyond
        noise with the largest positive reduction of the total MSE, or None
        when no step beyond noise would reduce it."""
        real = [s for s in self.steps if s.beyond_noise and (s.reduction or 0.0) > 0.0]
        return max(real, key=lambda s: s.reduction) if real else None

    def to_dict(self) -> dict:
        out = {k: v for k, v in self.__dict__.items() if k not in ("steps", "cancellations")}
        out["steps"] = [s.to_dict() for s in self.steps]
        out["cancellations"] = [c.to_dict() for c in self.cancellations]
        out["criterion"] = self.criterion
        largest = self.largest()
        out["largest"] = largest.key if largest else None
        for k in ("total_rmse_interval", "total_energy_interval"):
            out[k] = None if out[k] is None else list(out[k])
        return out


def _dot(a, b) -> float:
    return float(np.sum(a * b))


def attribute(
    images: dict,
    *,
    mask=None,
    batches: dict | None = None,
    reference: str = "R4",
    external: bool = False,
) -> Attribution:
    """Split P - R4 (:data:`TOTAL`) into the steps of the registry :data:`STEPS`;
    with ``reference`` "RF" (an imported file's own render), P - RF into them
    and the import step (:func:`chain`).

    ``images``: {"P", "P0", "R0", ...} -> (H, W, 3) radiance, W/(m^2 sr)
    (:func:`image_keys`); energies and RMSEs come out in W/(m^2 sr), shares
    dimensionless. ``batches``: optional {same keys: (B, H, W, 3) RGB batch
    means} (:func:`compare.analysis.batch_stats.batch_rgb`), every key with the
    same B >= 2, for the noise, standard errors and intervals (module docstring).
    ``external``: split an outside renderer's image ``images["X"]`` instead
    (:func:`chain`; its batches: X itself in every batch, as it has no noise).
    """
    specs, total_spec = chain(reference, external=external)
    keys = image_keys(reference, external=external)
    missing = [k for k in keys if k not in images]
    if missing:
        raise KeyError(f"attribution needs images {', '.join(keys)}; missing {', '.join(missing)}")
    im = {k: np.asarray(images[k], np.float64) for k in keys}
    m = _mask(im[total_spec.minuend].shape, mask)
    n = int(m.sum())
    if n == 0:
        raise ValueError("attribution mask is empty: no pixel left to compare")
    diffs = {k: d[m] for k, d in step_images(im, reference, external=external).items()}
    total = total_spec.image(im)[m]
    total_energy = float(np.mean(luminance(total)))
    ee = _dot(total, total)
    energies = {k: float(np.mean(luminance(d))) for k, d in diffs.items()}
    # the energy shares are undefined when the total is ~0: below round-off of
    # the steps' energies (ENERGY_RTOL) or ENERGY_ATOL in radiance units
    share_defined = abs(total_energy) > (
        ENERGY_RTOL * sum(abs(e) for e in energies.values()) + ENERGY_ATOL
    )
    noise = _batch_noise(batches, m, reference, external) if batches else None
    peaks = {k: float(np.max(np.abs(v[m]))) for k, v in im.items()}
    steps = []
    for spec in specs:
        d = diffs[spec.key]
        e = energies[spec.key]
        left = total - d
        rmse = float(np.sqrt(np.mean(d * d)))
        share = _dot(d, total) / ee if ee > 0 else None
        peak = max(peaks[spec.minuend], peaks[spec.subtrahend])
        dy = luminance(d)
        extra = {}
        if noise:
            ns = noise[spec.key]
            values = {"energy": e, "rmse": rmse, "share": share}
            intervals = {
                k: t_interval(v, ns["se"][k], ns["batches"])
                for k, v in values.items()
                if v is not None and np.isfinite(ns["se"][k])
            }
            if "rmse" in intervals:
                intervals["rmse"] = nonnegative(intervals["rmse"])
            extra = {
                "energy_stderr": ns["energy_stderr"],
                "noise_rmse": ns["noise_rmse"],
                "batches": ns["batches"],
                "intervals": intervals,
            }
        steps.append(
            Step(
                spec.key,
                spec.label,
                spec.definition,
                rmse,
                e,
                e / total_energy if share_defined else None,
                share,
                _dot(left, left) / ee if ee > 0 else None,
                float(np.sqrt(np.mean(dy * dy))),
                **extra,
                float_floor=FLOAT_RESOLUTION * peak,
            )
        )
    recovers, reason = _ambient_recovers(energies, noise)
    both = "indirect" in diffs and "ambient" in diffs
    total_rmse = float(np.sqrt(ee / total.size))
    return Attribution(
        steps=tuple(steps),
        total_rmse=total_rmse,
        total_energy=total_energy,
        ambient_recovers=recovers,
        indirect_rmse_after_ambient=(
            float(np.sqrt(np.mean((diffs["indirect"] + diffs["ambient"]) ** 2))) if both else None
        ),
        pixels=n,
        params={"luminance_weights": list(LUMINANCE_WEIGHTS), "mask_pixels": n, "level": LEVEL},
        total_rmse_interval=(
            nonnegative(
                t_interval(total_rmse, noise["total"]["se"]["rmse"], noise["total"]["batches"])
            )
            if noise
            else None
        ),
        total_energy_interval=(
            t_interval(total_energy, noise["total"]["se"]["energy"], noise["total"]["batches"])
            if noise
            else None
        ),
        cancellations=_cancellations(steps, diffs, energies),
        ambient_recovers_reason=reason,
        batches=noise["total"]["batches"] if noise else 0,
        reference=reference,
        split=total_spec.minuend,
    )


#: The steps whose light Phong's ambient term stands for: the indirect light and
#: the environment's light on surfaces (a constant sky, R0 -> R0E).
AMBIENT_STANDS_FOR = ("indirect", "environment")


def _ambient_recovers(energies, noise) -> tuple:
    """(fraction, None) or (None, reason): energy(ambient) / -(sum of the
    energies of :data:`AMBIENT_STANDS_FOR`), undefined when that sum is ~0
    or within its noise of 0 (its 95 % t-interval over the batches holds 0)."""
    keys = [k for k in AMBIENT_STANDS_FOR if k in energies]
    if "indirect" not in energies or "ambient" not in energies:
        return None, "the registry has no indirect or no ambient step"
    missing = sum(energies[k] for k in keys)
    what = f"the summed energy of the {' and '.join(keys)} steps"
    if abs(missing) <= ENERGY_ATOL:
        return None, f"{what} is 0"
    if noise:
        per_batch = sum(noise[k]["energy_batches"] for k in keys)
        se = batch_mean_se(per_batch)
        if abs(missing) <= t_quantile(per_batch.size, LEVEL) * se:
            return None, f"{what} is within its noise of 0"
    return energies["ambient"] / -missing, None


def _cancellations(steps, diffs, energies) -> tuple:
    """The pairs of steps whose images have a cosine below :data:`CANCEL_COSINE`,
    in registry order: the later step (the ambient term is last) is said to
    cancel the earlier one."""
    out = []
    keys = [s for s in steps if not s.is_zero]
    for i, a in enumerate(keys):
        for b in keys[i + 1 :]:
            da, db = diffs[a.key], diffs[b.key]
            norm = float(np.sqrt(_dot(da, da) * _dot(db, db)))
            if norm == 0.0:
                continue
            cosine = _dot(da, db) / norm
            if cosine >= CANCEL_COSINE:
                continue
            ea = energies[a.key]
            s_ab = da + db
            out.append(
                Cancellation(
                    a.key,
                    b.key,
                    a.label,
                    b.label,
                    cosine,
                    -energies[b.key] / ea if abs(ea) > ENERGY_ATOL else None,
                    float(np.sqrt(_dot(s_ab, s_ab) / _dot(da, da))),
                )
            )
    return tuple(out)


def _batch_noise(batches: dict, m, reference: str = "R4", external: bool = False) -> dict:
    """{step key: {"energy_batches", "energy_stderr", "noise_rmse", "se":
    {"energy", "rmse", "share": standard errors}, "batches"}, "total": {"se":
    {"rmse", "energy"}, "batches"}} from the batch means (module docstring).

    The jackknife's leave-one-out sums come from per-batch dot products
    instead of B leave-one-out images: with S = sum_b x_b the mean of the
    other batches is (S - x_b) / (B - 1), so for two step images d and e
    ``<d_(b), e_(b)> = (<S_d, S_e> - <d_b, S_e> - <S_d, e_b> + <d_b, e_b>) / (B - 1)^2``
    (float64)."""
    specs, total_spec = chain(reference, external=external)
    keys = image_keys(reference, external=external)
    missing = [k for k in keys if k not in batches]
    if missing:
        raise KeyError(f"attribution batches need {', '.join(keys)}; missing {missing}")
    counts = {np.shape(batches[k])[0] for k in keys}
    if len(counts) != 1 or min(counts) < 2:
        raise ValueError(f"attribution batches: every image needs the same B >= 2, got {counts}")
    nb = counts.pop()
    where = np.flatnonzero(np.asarray(m, bool).ravel())
    x, done = {}, {}
    for k in keys:  # a rung that repeats another is the same array: gathered once
        v = batches[k]
        if id(v) not in done:
            done[id(v)] = masked_batches(v, where)
        x[k] = done[id(v)]  # (B, n, 3)
    weights = np.asarray(LUMINANCE_WEIGHTS, np.float64)

    def flat(spec):
        return (x[spec.minuend] - x[spec.subtrahend]).reshape(nb, -1)  # (B, N), N = n * 3

    # Dot products by numpy's own loops (einsum, np.sum), never BLAS: a BLAS
    # dot splits a long sum over threads, so its last bits change with the
    # thread count (a cluster worker runs with one), and the numbers must be
    # the same wherever the comparison runs.
    def loo_dot(a, sa, b, sb):
        """(B,) <a_(b), b_(b)>: dot products of the leave-one-out means."""
        cross = np.einsum("bn,bn->b", a, b)
        return (
            np.sum(sa * sb) - np.einsum("bn,n->b", a, sb) - np.einsum("bn,n->b", b, sa) + cross
        ) / (nb - 1) ** 2

    def luminance_of(v):  # (B, N) -> (B, n)
        return np.einsum("bnc,c->bn", v.reshape(nb, -1, 3), weights)

    e = flat(total_spec)
    s_e = e.sum(axis=0)
    size = e.shape[1]
    ee_l = loo_dot(e, s_e, e, s_e)
    out = {}
    zero = np.zeros(nb)
    for spec in specs:
        if x[spec.minuend] is x[spec.subtrahend]:  # one render: 0 in every batch
            out[spec.key] = {
                "energy_batches": zero,
                "energy_stderr": 0.0,
                "noise_rmse": 0.0,
                "se": {"energy": 0.0, "rmse": 0.0, "share": 0.0},
                "batches": nb,
            }
            continue
        d = flat(spec)
        s_d = d.sum(axis=0)
        y = luminance_of(d)  # (B, n): the step's luminance per batch
        per_batch = y.mean(axis=1)
        energy_se = batch_mean_se(per_batch)
        rmse_l = np.sqrt(np.maximum(loo_dot(d, s_d, d, s_d), 0.0) / size)
        with np.errstate(divide="ignore", invalid="ignore"):
            share_l = loo_dot(d, s_d, e, s_e) / ee_l
        out[spec.key] = {
            "energy_batches": per_batch,  # (B,) the step's energy per batch
            "energy_stderr": energy_se,
            "noise_rmse": float(np.sqrt(np.mean(np.var(y, axis=0, ddof=1) / nb))),
            "se": {
                "energy": energy_se,
                "rmse": jackknife_se(rmse_l),
                "share": jackknife_se(share_l),
            },
            "batches": nb,
        }
    y_total = luminance_of(e)
    out["total"] = {
        "se": {
            "rmse": jackknife_se(np.sqrt(np.maximum(ee_l, 0.0) / size)),
            "energy": batch_mean_se(y_total.mean(axis=1)),
        },
        "batches": nb,
    }
    return out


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
