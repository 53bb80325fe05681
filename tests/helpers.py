"""Helpers that only the tests use (moved out of the package)."""

from __future__ import annotations

import contextlib
import io
import os
from pathlib import Path

import numpy as np

from compare.io.images import write_exr


def run_cli(argv) -> tuple[int, str, str]:
    """``lighting-compare ARGV`` in-process: (exit code, stdout, stderr)."""
    from compare import cli  # noqa: PLC0415 - the command line's imports, for the tests that use it

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = cli.main([str(a) for a in argv])
        except SystemExit as exc:  # argparse
            rc = exc.code
    return rc, out.getvalue(), err.getvalue()


def all_miss_pixels(scene) -> np.ndarray:
    """(H, W) bool: the pixels of ``scene`` whose camera rays all miss every
    shape: their 3 x 3 neighbourhood of pixel centres sees nothing (a convex
    silhouette cannot reach inside a pixel without reaching a centre nearby)."""
    from compare.render.compile import compile_scene  # noqa: PLC0415 - loads Mitsuba
    from compare.render.probe import shape_at_pixels  # noqa: PLC0415 - loads Mitsuba

    seen = shape_at_pixels(compile_scene(scene, area_lights="area")) >= 0
    padded = np.pad(seen, 1, constant_values=False)
    near = np.zeros_like(seen)
    for dy in range(3):
        for dx in range(3):
            near |= padded[dy : dy + seen.shape[0], dx : dx + seen.shape[1]]
    return ~near


def same_arrays(a, b) -> bool:
    """Two :class:`~compare.render.passes.Render` s with bit-identical images and
    moments (NaN equal to NaN)."""
    return (
        np.array_equal(a.image, b.image, equal_nan=True)
        and np.array_equal(a.m1_xyz, b.m1_xyz, equal_nan=True)
        and np.array_equal(a.m2_xyz, b.m2_xyz, equal_nan=True)
        and (a.batch_xyz is None) == (b.batch_xyz is None)
        and (a.batch_xyz is None or np.array_equal(a.batch_xyz, b.batch_xyz, equal_nan=True))
    )


def attribution_of(scene, seed=None):
    """The attribution of ``scene`` (already scaled) at ``seed`` (default the
    scene's): the ladder and the Phong pass of P and P0 with their batches,
    what compare_scene computes it from, without the metrics."""
    import dataclasses

    from compare.analysis.attribution import attribute
    from compare.analysis.batch_stats import batch_rgb
    from compare.analysis.comparison import NO_AMBIENT
    from compare.render.cache import Cache
    from compare.render.ladder import RUNG_NAMES, Compiles, render_ladder
    from compare.render.phong import PhongOptions, render_phong_pass

    if seed is not None:
        scene = dataclasses.replace(scene, render=dataclasses.replace(scene.render, seed=seed))
    compiles = Compiles(scene)
    ladder = render_ladder(scene, compiles=compiles, cache=Cache(enabled=False))
    phong = render_phong_pass(
        scene,
        {
            "classic": PhongOptions("phong", "hard", "center", "scene"),
            NO_AMBIENT: PhongOptions("phong", "hard", "center", "off"),
        },
        masks=("emitter",),
        compiled=compiles.get("phong", "area"),
    )
    renders = {"P": phong.renders["classic"], "P0": phong.renders[NO_AMBIENT]}
    renders.update({n: ladder.renders[n] for n in RUNG_NAMES})
    return attribute(
        {k: r.image for k, r in renders.items()},
        mask=phong.masks["emitter"] == 0,
        batches={k: batch_rgb(r.batch_xyz) for k, r in renders.items()},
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


def refuse_write_probes(monkeypatch) -> None:
    """Make every folder read-only to ``compare.io.paths``'s write probe (root
    writes into mode 0o500 folders, so the refusal is simulated): its
    ``os.open`` of a ``.lc-probe-`` file raises EACCES."""
    from compare.io import paths

    real_open = os.open

    def refuse(path, flags, *args):
        if ".lc-probe-" in str(path):
            raise PermissionError(13, "Permission denied", str(path))
        return real_open(path, flags, *args)

    monkeypatch.setattr(paths.os, "open", refuse)
