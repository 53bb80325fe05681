"""Helpers that only the tests use (moved out of the package)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from compare.io.images import write_exr


def same_arrays(a, b) -> bool:
    """Two :class:`~compare.render.passes.Render` s with bit-identical images and
    moments (NaN equal to NaN)."""
    return (
        np.array_equal(a.image, b.image, equal_nan=True)
        and np.array_equal(a.m1_xyz, b.m1_xyz, equal_nan=True)
        and np.array_equal(a.m2_xyz, b.m2_xyz, equal_nan=True)
    )


def write_evidence(result_tests: dict, reference, folder, *, name: str) -> list[Path]:
    """Write what a failed validation needs for diagnosis, as Mitsuba's render
    tests do: per mode, the reference's XYZ and variance, and the test's
    statistic and p-value images (EXR) into ``folder``. Returns the paths."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = [
        write_exr(folder / f"{name}_reference_xyz.exr", reference.m1_xyz),
        write_exr(folder / f"{name}_reference_variance.exr", reference.variance_of_mean_xyz()),
    ]
    for mode, t in result_tests.items():
        stat = np.nan_to_num(np.asarray(t.statistic, dtype=np.float32), nan=0.0)
        pval = np.nan_to_num(np.asarray(t.p_values, dtype=np.float32), nan=1.0)
        paths.append(write_exr(folder / f"{name}_{mode}_statistic.exr", stat))
        paths.append(write_exr(folder / f"{name}_{mode}_p_value.exr", pval))
    return paths
