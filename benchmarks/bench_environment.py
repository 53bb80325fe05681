"""Environment-map precomputation of the Phong side: SH projection and Phong prefiltering.

On a generated 1024 x 512 lat-long map (a sky gradient, a dim ground and a
small bright sun, :func:`sky_with_sun`; no downloaded data), in one process,
the median of ``--repeats`` runs after one untimed warm-up (the first run's
time is printed too):

``sh9``        :func:`compare.shading.environment.sh9_project` of the map;
``prefilter``  :func:`compare.shading.environment.prefilter_phong` for 8 Phong
               exponents log-spaced from 1 to 1000, to 128 x 64 maps;
``median_cut`` :func:`compare.shading.environment.median_cut`, 16 lights
               (printed, no target).

Target (issue 21, "Speed"): sh9 + prefilter under 1 s together on the
project's 2-core machines. Exits 1 when it is missed.

``--accuracy`` also measures the prefiltering's worst error for the hardest
case, a single bright texel (:func:`single_texel_errors`: four seeded random
texels of the 1024 x 512 map, every node of the 128 x 64 outputs, against the
exact integral of the texel's tent times the lobe), and exits 1 above the 1 %
of the largest S_n that ``prefilter_phong`` states (about 10 s more).

Run: ``.venv/bin/python benchmarks/bench_environment.py [--repeats 5] [--accuracy] [--json FILE]``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from compare.shading import environment as env  # noqa: E402 - after the path set-up

TARGET_S = 1.0
SIZE = (512, 1024)  # H, W
OUT_SHAPE = (64, 128)
EXPONENTS = np.geomspace(1.0, 1000.0, 8)
SUN = np.array([0.3, 0.8, -0.5]) / np.linalg.norm([0.3, 0.8, -0.5])


def sky_with_sun(H: int, W: int) -> np.ndarray:
    """Radiance (W/(m^2 sr)): a sky brightening and bluing toward +y (up),
    a ground of 0.1, and a sun of radius 0.02 rad (about 1.1 degrees, a few
    texels across) 2e4 brighter than the sky, toward SUN."""
    d = env.texel_directions(H, W)
    up = np.clip(d[..., 1], 0.0, 1.0)
    L = (0.2 + 0.8 * up)[..., None] * np.array([0.4, 0.6, 1.0])
    L[d[..., 1] < 0] = 0.1
    L[np.arccos(np.clip(d @ SUN, -1.0, 1.0)) < 0.02] += 2e4
    return L


def texel_lobe_integral(H, W, j, i, directions, n, q=16):
    """S_n at ``directions`` of a map that is 0 but for texel (j, i) = 1: the
    integral of that node's tent times (n + 1) / (2 pi) max(0, r.w)^n, by
    Gauss-Legendre on the tent's four linear pieces (exact to 1e-9 here)."""
    x, w = np.polynomial.legendre.leggauss(q)
    t = (x + 1.0) / 2.0
    a, D = np.pi / (H - 1), 2.0 * np.pi / W
    thetas, w_theta = [], []
    for lo in (j - 1, j):
        if 0 <= lo < H - 1:
            th = (lo + t) * a
            thetas.append(th)
            w_theta.append(w * a / 2.0 * np.sin(th) * (1.0 - np.abs(th - j * a) / a))
    theta, w_theta = np.concatenate(thetas), np.concatenate(w_theta)
    centre = (i + 0.5) * D
    phi = np.concatenate([centre - D + t * D, centre + t * D])
    w_phi = np.concatenate([w, w]) * D / 2.0 * (1.0 - np.abs(phi - centre) / D)
    T, P = np.meshgrid(theta, phi, indexing="ij")
    omega = np.stack([np.sin(P) * np.sin(T), np.cos(T), -np.cos(P) * np.sin(T)], -1).reshape(-1, 3)
    dot = omega @ np.asarray(directions).T
    lobe = np.where(dot > 0.0, np.maximum(dot, 0.0) ** n, 0.0) * (n + 1.0) / (2.0 * np.pi)
    return (w_theta[:, None] * w_phi[None, :]).reshape(-1) @ lobe


def single_texel_errors(trials: int = 4, seed: int = 5) -> np.ndarray:
    """Worst |S_n - exact| / max(exact) over the output nodes, per exponent."""
    H, W = SIZE
    rng = np.random.default_rng(seed)
    nodes = env.texel_directions(*OUT_SHAPE).reshape(-1, 3)
    worst = np.zeros(len(EXPONENTS))
    for _ in range(trials):
        j, i = int(rng.integers(40, H - 40)), int(rng.integers(0, W))
        L = np.zeros((H, W, 3))
        L[j, i] = 1.0
        S = env.prefilter_phong(L, EXPONENTS, OUT_SHAPE)
        for k, n in enumerate(EXPONENTS):
            exact = texel_lobe_integral(H, W, j, i, nodes, n)
            err = np.abs(S[k].reshape(-1, 3)[:, 0] - exact).max() / exact.max()
            worst[k] = max(worst[k], err)
    return worst


def timed(fn, repeats: int) -> tuple[float, float, list[float]]:
    """(first run, median of the next ``repeats``, all of them) in seconds."""
    start = time.perf_counter()
    fn()
    first = time.perf_counter() - start
    runs = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        runs.append(time.perf_counter() - start)
    return first, statistics.median(runs), runs


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument(
        "--accuracy", action="store_true", help="also measure the single-texel error (~10 s)"
    )
    p.add_argument("--json", help="also write the figures to this file")
    args = p.parse_args(argv)
    L = sky_with_sun(*SIZE)
    print(
        f"map {SIZE[1]} x {SIZE[0]}, prefiltered to {OUT_SHAPE[1]} x {OUT_SHAPE[0]} for "
        f"{len(EXPONENTS)} exponents ({', '.join(f'{n:.3g}' for n in EXPONENTS)}); "
        f"median of {args.repeats} after one warm-up"
    )
    rows = {
        "sh9": timed(lambda: env.sh9_project(L), args.repeats),
        "prefilter": timed(lambda: env.prefilter_phong(L, EXPONENTS, OUT_SHAPE), args.repeats),
        "median_cut": timed(lambda: env.median_cut(L, 16), args.repeats),
    }
    print(f"  {'step':<12}{'first s':>10}{'median s':>10}")
    for name, (first, median, _) in rows.items():
        print(f"  {name:<12}{first:10.3f}{median:10.3f}")
    total = rows["sh9"][1] + rows["prefilter"][1]
    ok = total < TARGET_S
    print(f"  sh9 + prefilter = {total:.3f} s (target < {TARGET_S} s) {'ok' if ok else 'MISSED'}")
    lights = env.median_cut(L, 16)
    print(
        f"  median cut: strongest light {np.degrees(np.arccos(min(1.0, lights.directions[0] @ SUN))):.2f}"
        f" deg from the sun; power kept to "
        f"{abs(lights.irradiance.sum() / env.environment_power(L).sum() - 1):.1e}"
    )
    errors = None
    if args.accuracy:
        errors = single_texel_errors()
        worst = float(errors.max())
        print("  single bright texel, worst |S_n - exact| / max S_n over the output nodes:")
        print("    " + "  ".join(f"n={n:.3g}: {e:.2%}" for n, e in zip(EXPONENTS, errors)))
        accurate = worst <= 0.01
        print(f"  worst {worst:.2%} (stated <= 1 %) {'ok' if accurate else 'MISSED'}")
        ok = ok and accurate
    if args.json:
        out = {
            name: {"first_s": f, "median_s": m, "all_s": [round(t, 4) for t in runs]}
            for name, (f, m, runs) in rows.items()
        }
        out["sh9_plus_prefilter_s"] = total
        out["target_s"] = TARGET_S
        if errors is not None:
            out["single_texel_error"] = dict(zip((f"{n:.6g}" for n in EXPONENTS), errors.tolist()))
        Path(args.json).write_text(json.dumps(out, indent=2))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
