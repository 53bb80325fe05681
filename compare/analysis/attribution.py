"""Effect attribution: which physical effect the classic Phong image misses, and by how much.

With P the classic Phong image (hard shadows, scene ambient), P0 the same
without ambient, and R0..R3 the reference ladder (:mod:`compare.render.ladder`),
the total error against the physical reference telescopes into steps::

    P - R3 = (P0 - R0)    model mismatch      (empirical model vs the BRDF, matched lights)
           + (R0 - R1)    soft shadows and light extent
           + (R1 - R2)    indirect light
           + (R2 - R3)    material model
           + (P - P0)     the ambient term

Every step is "what Phong would gain by ignoring this effect": a negative
indirect step means the missing indirect light darkens Phong. Per step:
RMSE of the step image, its energy (signed mean luminance, W/(m^2 sr)), the
energy's share of the total (the energies add up to the total exactly, so
the shares add up to 1; undefined when the total is ~0) and the MSE share
(MSE_step / sum of the step MSEs). All sums run over a mask (pixels that
see an emitter directly are excluded) in float64.

Images are (H, W, 3) linear RGB radiance; luminance uses Rec.709 weights.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from compare.analysis.metrics import luminance

__all__ = ["STEPS", "Step", "Attribution", "attribute", "FittedAmbient", "fit_ambient",
           "region_masks", "RegionRow", "region_table", "energy", "rmse_of"]

#: (key, label, what the step image is)
STEPS = (
    ("model", "model mismatch", "P0 - R0"),
    ("area", "soft shadows and light extent", "R0 - R1"),
    ("indirect", "indirect light", "R1 - R2"),
    ("material", "material model", "R2 - R3"),
    ("ambient", "ambient term", "P - P0"),
)


def _mask(shape, mask):
    return np.ones(shape[:2], bool) if mask is None else np.asarray(mask, bool)


def energy(diff, mask=None) -> float:
    """Signed mean luminance of a difference image over ``mask`` (W/(m^2 sr))."""
    m = _mask(diff.shape, mask)
    return float(np.mean(luminance(np.asarray(diff, np.float64))[m]))


def rmse_of(diff, mask=None) -> float:
    """Root mean square of a difference image over ``mask`` and the 3 channels."""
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
    def beyond_noise(self) -> bool:
        """The step is more than the references' noise: its luminance RMSE
        exceeds twice its noise RMS (its MSE four times what noise alone gives),
        or its energy is more than 4 standard errors from 0 (a small error
        everywhere, in one direction). True where no noise is known."""
        if self.noise_rmse is None or self.rmse_luminance is None:
            return True
        if self.energy_stderr and abs(self.energy) > 4.0 * self.energy_stderr:
            return True
        return self.rmse_luminance > 2.0 * self.noise_rmse

    def to_dict(self) -> dict:
        return {**self.__dict__, "beyond_noise": self.beyond_noise}


@dataclass(frozen=True)
class Attribution:
    """The steps, the total (P - R3), and what ambient recovers of the indirect step.

    ``ambient_recovers``: energy(P - P0) / -energy(R1 - R2), the fraction of
    the missing indirect energy that the ambient term puts back (None when
    there is no indirect step); ``indirect_rmse_after_ambient``: RMSE of
    (R1 - R2) + (P - P0), the indirect error left once ambient is added.
    """

    steps: tuple
    total_rmse: float
    total_energy: float
    ambient_recovers: float | None
    indirect_rmse_after_ambient: float
    pixels: int
    params: dict = field(default_factory=dict)

    def step(self, key: str) -> Step:
        return next(s for s in self.steps if s.key == key)

    def to_dict(self) -> dict:
        out = {k: v for k, v in self.__dict__.items() if k != "steps"}
        out["steps"] = [s.to_dict() for s in self.steps]
        return out


def attribute(images: dict, *, mask=None, variances: dict | None = None) -> Attribution:
    """Split P - R3 into the steps of :data:`STEPS`.

    ``images``: {"P", "P0", "R0", "R1", "R2", "R3"} -> (H, W, 3) radiance.
    ``variances``: optional {name: (H, W) variance of each pixel's mean
    luminance} (Y of the moment integrator) for the energies' standard errors.
    """
    im = {k: np.asarray(images[k], np.float64) for k in ("P", "P0", "R0", "R1", "R2", "R3")}
    m = _mask(im["P"].shape, mask)
    n = int(m.sum())
    if n == 0:
        raise ValueError("attribution mask is empty: no pixel left to compare")
    diffs = {}
    for key, _, definition in STEPS:
        a, b = definition.split(" - ")
        diffs[key] = (im[a] - im[b], a, b)
    total = im["P"] - im["R3"]
    total_energy = energy(total, m)
    mses = {k: rmse_of(d, m) ** 2 for k, (d, _, _) in diffs.items()}
    mse_sum = sum(mses.values())

    def summed_variance(a, b):
        if not variances or a not in variances and b not in variances:
            return None
        zero = np.zeros(m.shape)
        return (np.asarray(variances.get(a, zero), np.float64)[m]
                + np.asarray(variances.get(b, zero), np.float64)[m])

    steps = []
    scale = max(abs(total_energy), 1e-12)
    for key, label, definition in STEPS:
        d, a, b = diffs[key]
        e = energy(d, m)
        v = summed_variance(a, b)
        dy = luminance(d)[m]
        steps.append(Step(key, label, definition, float(np.sqrt(mses[key])), e,
                          e / total_energy if abs(total_energy) > 1e-9 * scale + 1e-12 else None,
                          mses[key] / mse_sum if mse_sum > 0 else 0.0,
                          None if v is None else float(np.sqrt(v.sum()) / n),
                          float(np.sqrt(np.mean(dy * dy))),
                          None if v is None else float(np.sqrt(v.mean()))))
    indirect = energy(diffs["indirect"][0], m)
    ambient_e = energy(diffs["ambient"][0], m)
    return Attribution(
        steps=tuple(steps),
        total_rmse=rmse_of(total, m),
        total_energy=total_energy,
        ambient_recovers=(ambient_e / -indirect) if abs(indirect) > 1e-12 else None,
        indirect_rmse_after_ambient=rmse_of(diffs["indirect"][0] + diffs["ambient"][0], m),
        pixels=n,
        params={"luminance": "Rec.709 Y", "mask_pixels": n},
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
    the indirect light that no constant can model.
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
        ia=tuple(float(x) for x in ia), scene_ia=tuple(float(x) for x in scene),
        rmse_none=rmse_of(p0 - t, m), rmse_scene=rmse_of(with_scene - t, m),
        rmse_fitted=rmse_of(fitted - t, m),
        energy_none=energy(p0 - t, m), energy_scene=energy(with_scene - t, m),
        energy_fitted=energy(fitted - t, m))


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


def region_table(reference, test, regions: dict, *, step_images: dict | None = None) -> list:
    """One :class:`RegionRow` per non-empty region.

    ``bias``: signed mean luminance of test - reference; ``relative_bias``:
    bias / mean reference luminance in the region. ``step_images``: optional
    {step key: difference image}, whose energies per region go into
    ``step_energy``.
    """
    r = np.asarray(reference, np.float64)
    t = np.asarray(test, np.float64)
    total = next(iter(regions.values())).size
    rows = []
    for name, m in regions.items():
        n = int(m.sum())
        if n == 0:
            continue
        d = t - r
        ref_y = float(np.mean(luminance(r)[m]))
        b = energy(d, m)
        rows.append(RegionRow(
            region=name, pixels=n, fraction=n / total, rmse=rmse_of(d, m),
            mae=float(np.mean(np.abs(d[m]))), bias=b,
            relative_bias=b / ref_y if ref_y > 0 else None,
            step_energy={k: energy(img, m) for k, img in (step_images or {}).items()}))
    return rows
