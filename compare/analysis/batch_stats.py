"""Uncertainty from batches: standard errors and intervals from the spread of batch means.

Every render of a comparison comes with B batch means per pixel
(:mod:`compare.render.batches`): batch ``b`` of every render holds the same
camera samples and random numbers, so a statistic computed batch by batch
carries the correlation between renders (two rungs that compute alike have
nearly equal batch means; a step between identical rungs is 0 in every
batch). Two estimators, both over the B batches, never over pixels:

- a **linear** statistic (a mean over pixels of a difference: an energy)
  has the batch-means standard error ``s_b / sqrt(B)`` (``s_b`` the sample
  standard deviation of its B per-batch values);
- a **non-linear** one (an RMSE, a share, a ratio) has the delete-one
  **jackknife** standard error over batches (Efron and Stein 1981; Efron and
  Tibshirani, *An Introduction to the Bootstrap*, 1993, ch. 11):
  ``SE^2 = (B - 1) / B * sum_b (theta_(b) - mean theta_(.))^2``, theta_(b)
  the statistic of the mean of the other B - 1 batches. For a linear
  statistic the two coincide.

Intervals are Student-t with B - 1 degrees of freedom around the estimate
from all samples: ``value +- t_{B-1}(1/2 + level/2) SE``. Fireflies make
some batches far from the others, which widens the intervals as it should;
a normal model over pixels cannot see that.

Arrays: batches (B, H, W, 3) linear RGB radiance (float64), from a render's
(B, H, W, 3) XYZ batch means by :func:`batch_rgb`.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from scipy import stats as _st

from compare.analysis.metrics import luminance
from compare.analysis.statistics import Interval
from compare.colorimetry import MITSUBA_RGB_TO_XYZ

__all__ = [
    "LEVEL",
    "batch_rgb",
    "leave_one_out",
    "jackknife_se",
    "batch_mean_se",
    "t_interval",
    "t_quantile",
    "nonnegative",
    "masked_batches",
    "metric_intervals",
]

#: Confidence level of every batch interval.
LEVEL = 0.95

_XYZ_TO_RGB = np.linalg.inv(np.asarray(MITSUBA_RGB_TO_XYZ, np.float64))


def batch_rgb(batch_xyz) -> np.ndarray:
    """(B, H, W, 3) linear Rec.709 RGB of (B, H, W, 3) CIE XYZ batch means,
    with the inverse of Mitsuba's ``srgb_to_xyz`` (the matrix ``moment`` used
    to make them), float64. Radiance in, radiance out."""
    xyz = np.asarray(batch_xyz, np.float64)
    if xyz.ndim != 4 or xyz.shape[-1] != 3:
        raise ValueError(f"batch means must be (B, H, W, 3), got shape {xyz.shape}")
    # three multiply-adds per channel, in a fixed order (no BLAS: the same bits everywhere)
    x, y, z = xyz[..., 0], xyz[..., 1], xyz[..., 2]
    return np.stack([m[0] * x + m[1] * y + m[2] * z for m in _XYZ_TO_RGB], axis=-1)


def leave_one_out(batches) -> np.ndarray:
    """(B, ...) the mean of the other B - 1 batches, for each batch b:
    ``(sum - x_b) / (B - 1)``; ``batches`` (B, ...) with B >= 2."""
    x = np.asarray(batches, np.float64)
    n = x.shape[0]
    if n < 2:
        raise ValueError(f"a jackknife needs at least 2 batches, got {n}")
    return (x.sum(axis=0, keepdims=True) - x) / (n - 1)


def jackknife_se(replicates) -> float:
    """Jackknife standard error from the B leave-one-out values of a
    statistic: ``sqrt((B - 1) / B * sum (theta_b - mean)^2)`` (module
    docstring); units of the statistic. NaN when a replicate is not finite.

    >>> round(jackknife_se([1.0, 2.0, 3.0, 4.0]), 6)   # 3/4 * 5 = 3.75
    1.936492
    """
    t = np.asarray(replicates, np.float64)
    n = t.size
    if n < 2:
        raise ValueError(f"a jackknife needs at least 2 replicates, got {n}")
    if not np.isfinite(t).all():
        return math.nan
    return float(math.sqrt((n - 1) / n * float(np.sum((t - t.mean()) ** 2))))


def batch_mean_se(values) -> float:
    """Standard error of the mean of B per-batch values: ``std(ddof=1) / sqrt(B)``.

    >>> round(batch_mean_se([1.0, 2.0, 3.0, 4.0]), 6)  # s = 1.290994, / 2
    0.645497
    """
    v = np.asarray(values, np.float64)
    if v.size < 2:
        raise ValueError(f"a batch standard error needs at least 2 batches, got {v.size}")
    return float(np.std(v, ddof=1) / math.sqrt(v.size))


@functools.lru_cache(maxsize=64)
def t_quantile(batches: int, level: float = LEVEL) -> float:
    """Two-sided Student-t quantile with ``batches - 1`` degrees of freedom
    (cached: scipy's ``ppf`` costs ~0.2 ms a call, and a comparison asks for a few)."""
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must be in (0, 1), got {level!r}")
    return float(_st.t.ppf(0.5 + level / 2.0, int(batches) - 1))


def t_interval(value: float, se: float, batches: int, level: float = LEVEL) -> tuple:
    """(low, high) = value -+ t_{B-1} SE (module docstring)."""
    half = t_quantile(batches, level) * se
    return (float(value - half), float(value + half))


def nonnegative(interval: tuple) -> tuple:
    """An interval of a quantity that is never negative (an RMSE) cut at 0."""
    return (max(0.0, interval[0]), interval[1])


def masked_batches(batches, where) -> np.ndarray:
    """(B, n, 3) float64: the pixels ``where`` (flat indices into H x W) of
    (B, H, W, 3) batch means, the form every batch statistic sums over."""
    v = np.asarray(batches)
    return v.reshape(v.shape[0], -1, 3)[:, where].astype(np.float64)


def metric_intervals(reference, test, reference_batches, test_batches, *, mask=None, level=LEVEL):
    """Batch intervals of the linear metrics of a test image against a
    reference: ``mse``, ``rmse``, ``mae``, ``bias`` (radiance units) and
    ``energy_ratio`` (Y(test) / Y(reference), dimensionless), as
    :class:`~compare.analysis.statistics.Interval` values with method
    ``"batch jackknife"``: each value from the images, its standard error by the
    jackknife over the B batches (module docstring), a t-interval with B - 1
    degrees of freedom. ``reference``, ``test``: (H, W, 3) RGB; the batches
    (B, H, W, 3) RGB with one B; ``mask`` (H, W) bool or None. A test
    image without noise of its own (no batches) passes ``test_batches=None``:
    its image is used in every replicate.
    """
    r = np.asarray(reference, np.float64)
    t = np.asarray(test, np.float64)
    m = np.ones(r.shape[:2], bool) if mask is None else np.asarray(mask, bool)
    where = np.flatnonzero(m.ravel())
    rb = masked_batches(reference_batches, where)
    nb = rb.shape[0]
    if test_batches is None:
        tb = np.broadcast_to(t.reshape(-1, 3)[where], rb.shape)
    else:
        if np.shape(test_batches) != np.shape(reference_batches):
            raise ValueError(
                f"batches of {np.shape(reference_batches)} and {np.shape(test_batches)} do not match"
            )
        tb = masked_batches(test_batches, where)
    db = (tb - rb).reshape(nb, -1)  # (B, N): the difference in each batch
    size = db.shape[1]
    loo = leave_one_out(db)
    y_t, y_r = luminance(tb).sum(axis=1), luminance(rb).sum(axis=1)
    d = (t - r).reshape(-1, 3)[where].ravel()
    with np.errstate(divide="ignore", invalid="ignore"):
        full = {
            "mse": float(np.sum(d * d)) / size,  # np.sum, not BLAS: the same bits everywhere
            "mae": float(np.abs(d).mean()),
            "bias": float(d.mean()),
            "energy_ratio": float(
                luminance(t.reshape(-1, 3)[where]).sum() / luminance(r.reshape(-1, 3)[where]).sum()
            ),
        }
        reps = {
            "mse": np.einsum("bn,bn->b", loo, loo) / size,
            "mae": np.abs(loo).mean(axis=1),
            "bias": loo.mean(axis=1),
            "energy_ratio": (y_t.sum() - y_t) / (y_r.sum() - y_r),
        }
    out = {}
    params = {"batches": nb, "pixels": int(m.sum()), "dof": nb - 1}
    for name in ("mse", "mae", "bias", "energy_ratio"):
        value = float(full[name])
        if not np.isfinite(value):
            continue
        se = jackknife_se(reps[name])
        low, high = t_interval(value, se, nb, level)
        out[name] = Interval(
            name, value, low, high, level, "batch jackknife", {**params, "standard_error": se}
        )
    mse = out["mse"]
    rmse_reps = np.sqrt(reps["mse"])
    se = jackknife_se(rmse_reps)
    value = math.sqrt(mse.value)
    low, high = t_interval(value, se, nb, level)
    low, high = nonnegative((low, high))
    out["rmse"] = Interval(
        "rmse",
        value,
        low,
        high,
        level,
        "batch jackknife",
        {**params, "standard_error": se},
    )
    return {k: out[k] for k in ("mse", "rmse", "mae", "bias", "energy_ratio") if k in out}
