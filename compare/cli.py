"""The ``lighting-compare`` command line.

Exit codes: 0 success, 2 bad input (scene file, image, option), 1 failure.
Errors go to stderr as one clear message; set ``LIGHTING_COMPARE_DEBUG=1``
for the traceback.
"""

from __future__ import annotations

import argparse
import os
import sys
import traceback
from pathlib import Path

from . import __version__

EXIT_OK, EXIT_FAILURE, EXIT_BAD_INPUT = 0, 1, 2
DEFAULT_SUITE_DIR = Path("scenes")
DEFAULT_RENDER_DIR = Path("reports") / "renders"


class UsageError(ValueError):
    """Bad command-line input (exit code 2)."""


def _scene_paths(args_scenes) -> list[Path]:
    if args_scenes:
        return [Path(p) for p in args_scenes]
    paths = sorted(DEFAULT_SUITE_DIR.glob("*.toml"))
    if not paths:
        raise UsageError(f"no scene files given and none found in {DEFAULT_SUITE_DIR}/")
    return paths


# ----------------------------------------------------------------------------
# Commands
# ----------------------------------------------------------------------------

def cmd_doctor(args) -> int:
    from . import backend

    rows = backend.doctor_report()
    width = max(len(k) for k, _ in rows)
    for key, value in rows:
        print(f"{key:<{width}}  {value}")
    return EXIT_OK


def cmd_check(args) -> int:
    from .scene import SceneError, load_scene

    failed = 0
    for path in _scene_paths(args.scenes):
        try:
            scene = load_scene(path)
        except SceneError as exc:
            failed += 1
            print(str(exc), file=sys.stderr)
            continue
        print(f"ok  {path}  ({scene.name}: {len(scene.shapes)} shapes, {len(scene.lights)} lights, "
              f"{scene.camera.width}x{scene.camera.height})")
        for warning in scene.warnings:
            print(f"    warning: {warning}")
    return EXIT_BAD_INPUT if failed else EXIT_OK


def _render_metadata(scene, render, extra=None) -> dict:
    from . import backend

    import drjit
    import mitsuba

    meta = {
        "scene": scene.name,
        "scene_file": str(scene.path),
        "scene_hash": scene.source_hash,
        "renderer": render.settings.get("renderer", "?"),
        "settings": render.settings,
        "spp": render.spp,
        "seed": render.seed,
        "seconds": round(render.seconds, 4),
        "versions": {"lighting-compare": __version__, "mitsuba": mitsuba.__version__,
                     "drjit": drjit.__version__, "variant": backend.current().variant},
    }
    meta.update(extra or {})
    return meta


def write_render(path: Path, scene, render, *, exposure: float = 0.0) -> tuple[Path, Path]:
    """Write ``render`` as EXR (with moment layers and metadata) plus a display PNG."""
    from .imageio import write_exr, write_png

    path.parent.mkdir(parents=True, exist_ok=True)
    write_exr(path, render.image, layers=render.layers(), metadata=_render_metadata(scene, render))
    png = path.with_suffix(".png")
    write_png(png, render.image, exposure=exposure)
    return path, png


def cmd_render(args) -> int:
    from .scene import load_scene

    if args.out and not args.out.lower().endswith(".exr"):
        raise UsageError(f"--out: found {args.out}, expected a path ending in .exr")
    scene = load_scene(args.scene)
    spp = args.spp or scene.render.spp
    seed = scene.render.seed if args.seed is None else args.seed
    if args.renderer == "mitsuba":
        from .mitsuba_scene import compile_scene
        from .references import render_mitsuba

        compiled = compile_scene(scene, materials=args.materials)
        integrator = {"type": args.integrator, "max_depth": scene.render.max_depth} \
            if args.integrator == "path" else {"type": args.integrator}
        render = render_mitsuba(compiled, integrator=integrator, spp=spp, seed=seed,
                                progress=not args.quiet, label=f"{scene.name} mitsuba")
    else:
        from .phong_renderer import PhongOptions, render_phong

        options = PhongOptions.from_strings(model=args.model, shadows=args.shadows,
                                            area_lights=args.area_lights, ambient=args.ambient)
        render = render_phong(scene, options, spp=spp, seed=seed, progress=not args.quiet)
    out = Path(args.out) if args.out else DEFAULT_RENDER_DIR / f"{scene.name}_{args.renderer}.exr"
    exposure = scene.render.exposure if args.exposure is None else args.exposure
    exr, png = write_render(out, scene, render, exposure=exposure)
    print(f"{scene.name}: {args.renderer}, {render.spp} spp, seed {render.seed}, "
          f"{render.seconds:.2f} s -> {exr} and {png}")
    return EXIT_OK


# ----------------------------------------------------------------------------
# Parser and entry point
# ----------------------------------------------------------------------------

def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="lighting-compare",
        description="Compare the Phong / Blinn-Phong lighting models with Mitsuba 3 path tracing.")
    parser.add_argument("--version", action="version", version=f"lighting-compare {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    p = sub.add_parser("doctor", help="show the Mitsuba variant, libLLVM and versions, and why")
    p.set_defaults(func=cmd_doctor)

    p = sub.add_parser("check", help="validate scene files without rendering")
    p.add_argument("scenes", nargs="*", metavar="SCENE", help="scene files (default: scenes/*.toml)")
    p.set_defaults(func=cmd_check)

    p = sub.add_parser("render", help="render one scene with Mitsuba or the Phong renderer")
    p.add_argument("scene", metavar="SCENE")
    p.add_argument("--renderer", choices=["mitsuba", "phong"], default="mitsuba")
    p.add_argument("--spp", type=_positive_int, help="samples per pixel (default: the scene's)")
    p.add_argument("--seed", type=_nonnegative_int, help="random seed (default: the scene's)")
    p.add_argument("--out", metavar="FILE.exr", help=f"output EXR (default: {DEFAULT_RENDER_DIR}/"
                   "<scene>_<renderer>.exr); a PNG is written beside it")
    p.add_argument("--exposure", type=float, help="PNG exposure in stops (default: the scene's)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    g = p.add_argument_group("mitsuba options")
    g.add_argument("--integrator", choices=["path", "direct"], default="path")
    g.add_argument("--materials", choices=["phong", "diffuse", "physical"], default="phong",
                   help="the normalized Phong BSDF plugin (default), Lambertian kd, or rung R3's")
    g = p.add_argument_group("phong options")
    g.add_argument("--model", choices=["phong", "blinn", "normalized"], default="phong")
    g.add_argument("--shadows", choices=["none", "hard"], default="hard")
    g.add_argument("--area-lights", default="center", metavar="center|samples:N")
    g.add_argument("--ambient", default="scene", metavar="scene|off|R,G,B",
                   help="ambient Ia: the scene's, off, or a value (scalar or r,g,b)")
    p.set_defaults(func=cmd_render)

    return parser


def _positive_int(text):
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text}")
    return value


def _nonnegative_int(text):
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text}")
    return value


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)  # argparse exits 2 on bad options
    from .backend import BackendError
    from .scene import SceneError

    try:
        return args.func(args)
    except (SceneError, UsageError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("interrupted: nothing half-written was kept", file=sys.stderr)
        return 130
    except BackendError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    except Exception as exc:  # noqa: BLE001 - the CLI's last line of defence
        if os.environ.get("LIGHTING_COMPARE_DEBUG"):
            traceback.print_exc()
        bad_input = isinstance(exc, ValueError) and getattr(exc, "bad_input", False)
        print(f"error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT if bad_input else EXIT_FAILURE


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
