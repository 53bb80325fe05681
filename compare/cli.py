"""The ``lighting-compare`` command line.

Exit codes: 0 success, 2 bad input (scene file, image, option), 1 failure.
Errors go to stderr as one clear message; set ``LIGHTING_COMPARE_DEBUG=1``
for the traceback.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import traceback
from pathlib import Path

from compare import __version__

EXIT_OK, EXIT_FAILURE, EXIT_BAD_INPUT = 0, 1, 2
DEFAULT_SUITE_DIR = Path("scenes")
DEFAULT_RENDER_DIR = Path("reports") / "renders"


class UsageError(ValueError):
    """Bad command-line input (exit code 2)."""


def suite_paths(folder: Path = DEFAULT_SUITE_DIR) -> list[Path]:
    """The default suite: ``scenes/*.toml`` (not an OBJ's ``*.overlay.toml``) and
    every imported scene ``scenes/NAME/NAME.xml`` or ``scenes/NAME/NAME.obj``
    (a folder of its own, so that its includes, meshes and textures stay with it)."""
    from compare.scene.import_obj import OVERLAY_SUFFIX

    paths = [p for p in folder.glob("*.toml") if not p.name.endswith(OVERLAY_SUFFIX)]
    for sub in folder.iterdir() if folder.is_dir() else ():
        paths += [f for f in (sub / f"{sub.name}.xml", sub / f"{sub.name}.obj") if f.is_file()]
    return sorted(paths)


def _scene_paths(args_scenes) -> list[Path]:
    if args_scenes:
        return [Path(p) for p in args_scenes]
    paths = suite_paths()
    if not paths:
        raise UsageError(f"no scene files given and none found in {DEFAULT_SUITE_DIR}/")
    return paths


def _load_options(args):
    """The scene-reading options of the command line (``-D``, ``--allow-outside``,
    ``--approximate``, and ``--memory-limit``: a texture or mesh file that would
    not fit is refused before it is decoded)."""
    from compare.scene import LoadOptions

    params = []
    for text in getattr(args, "define", None) or ():
        name, sep, value = text.partition("=")
        if not sep or not name.strip():
            raise UsageError(
                f"-D: found {text!r}, expected NAME=VALUE (a $NAME parameter of a "
                "Mitsuba XML scene)"
            )
        params.append((name.strip(), value))
    try:
        return LoadOptions(
            tuple(params),
            bool(getattr(args, "allow_outside", False)),
            bool(getattr(args, "approximate", False)),
            getattr(args, "memory_limit", None),
        )
    except ValueError as exc:  # a -D value too long to be a number, a name or a path
        raise UsageError(str(exc)) from None


def _load(args, path, *, warn: bool = True):
    """The scene at ``path`` read with the command line's options; its warnings
    (suspicious settings, an import's approximations and drops) on stderr."""
    from compare.api import load_scene

    scene = load_scene(path, _load_options(args))
    if warn:
        for warning in scene.warnings:
            print(f"{path}: warning: {warning}", file=sys.stderr)
    return scene


# ----------------------------------------------------------------------------
# Commands
# ----------------------------------------------------------------------------


def cmd_doctor(args) -> int:
    from compare import backend

    rows = backend.doctor_report()
    width = max(len(k) for k, _ in rows)
    for key, value in rows:
        print(f"{key:<{width}}  {value}")
    return EXIT_OK


def cmd_import(args) -> int:
    from compare.scene import read_document
    from compare.scene.export import (
        ExportError,
        check_import_target,
        mapping_table,
        write_import,
    )

    source = Path(args.scene)
    if source.suffix.lower() not in (".xml", ".obj"):
        raise UsageError(f"import: found {source}, expected a .xml (Mitsuba 3) or .obj scene file")
    out = Path(args.out) if args.out else source.with_suffix(".toml")
    if out.suffix.lower() != ".toml":
        raise UsageError(f"-o: found {out}, expected a path ending in .toml")
    what = "-o" if args.out else "output"
    check_import_target(out, what=what)  # a folder, an unwritable place: before reading
    if out.exists() and not args.force:
        raise UsageError(f"-o: {out} exists; pass --force to replace it")
    document = read_document(source, _load_options(args))
    document.parse()  # the imported scene must validate before anything is written
    try:
        written = write_import(document.imported, out, force=args.force, what=what)
    except ExportError as exc:
        raise UsageError(f"import: {exc}") from None
    print(mapping_table(document.imported.rows, base=[source.parent, source.resolve().parent]))
    print(
        f"{source} -> {out} ({len(written) - 1} more file(s): "
        f"{', '.join(str(p) for p in written[1:]) or 'none'})"
    )
    return EXIT_OK


def cmd_export(args) -> int:
    from compare.scene.export import ExportError
    from compare.scene.export_gltf import check_export_target, write_export

    out = Path(args.out)
    check_export_target(out, what="-o")  # a file where the folder should be: before reading
    scene = _load(args, Path(args.scene))  # the scene must validate before anything is written
    try:
        written = write_export(
            scene,
            out,
            fmt=args.format,
            force=args.force,
            tessellation=args.tessellation,
            what="-o",
        )
    except ExportError as exc:
        raise UsageError(f"export: {exc}") from None
    print(
        f"{args.scene} -> {written[0]} ({len(written) - 1} more file(s): "
        f"{', '.join(str(p) for p in written[1:]) or 'none'})"
    )
    return EXIT_OK


def cmd_check(args) -> int:
    from compare.scene import SceneError

    failed = 0
    for path in _scene_paths(args.scenes):
        try:
            scene = _load(args, path, warn=False)
        except SceneError as exc:
            failed += 1
            print(str(exc), file=sys.stderr)
            continue
        print(
            f"ok  {path}  ({scene.name}: {len(scene.shapes)} shapes, {len(scene.lights)} lights, "
            f"{scene.camera.width}x{scene.camera.height})"
        )
        for warning in scene.warnings:
            print(f"    warning: {warning}")
    return EXIT_BAD_INPUT if failed else EXIT_OK


def _render_metadata(scene, render, extra=None) -> dict:
    from compare.provenance import versions

    meta = {
        "scene": scene.name,
        "scene_file": str(scene.path),
        "scene_hash": scene.source_hash,
        "renderer": render.settings.get("renderer", "?"),
        "settings": render.settings,
        "spp": render.spp,
        "seed": render.seed,
        "seconds": round(render.seconds, 4),
        "versions": versions(),
    }
    meta.update(extra or {})
    return meta


def write_render(path: Path, scene, render, *, exposure: float = 0.0) -> tuple[Path, Path]:
    """Write ``render`` as EXR (with moment layers and metadata) plus a display PNG
    beside it, as a pair: both files are replaced or neither is
    (:func:`compare.io.images.write_exr_and_png`)."""
    from compare.io.images import write_exr_and_png
    from compare.io.paths import OutputPathError

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputPathError(path, f"cannot create its folder: {exc.strerror or exc}") from None
    return write_exr_and_png(
        path,
        render.image,
        layers=render.layers(),
        metadata=_render_metadata(scene, render),
        exposure=exposure,
    )


def render_output_path(args, scene) -> Path:
    """Where ``render`` writes, checked before any rendering: ``--out`` as the
    user gave it, or ``reports/renders/<safe scene name>_<renderer>.exr`` (a
    scene's name never leaves that folder: :func:`compare.io.paths.safe_name`).
    Raises OutputPathError (exit 2) naming that path."""
    from compare.io.paths import check_writable_file, safe_name

    if args.out:
        out, what = Path(args.out), "--out"
    else:
        out, what = DEFAULT_RENDER_DIR / f"{safe_name(scene.name)}_{args.renderer}.exr", "output"
    check_writable_file(out, what=what)
    check_writable_file(out.with_suffix(".png"), what=what)
    return out


def cmd_render(args) -> int:
    if args.out and not args.out.lower().endswith(".exr"):
        raise UsageError(f"--out: found {args.out}, expected a path ending in .exr")
    scene = _load(args, args.scene)
    out = render_output_path(args, scene)  # before the render: an unwritable path fails now
    spp = args.spp or scene.render.spp
    seed = scene.render.seed if args.seed is None else args.seed
    if args.renderer == "mitsuba":
        from compare.analysis.budget import estimate_scene_render
        from compare.render.compile import compile_scene
        from compare.render.passes import render_mitsuba

        _check_memory(
            args, "render", lambda: estimate_scene_render(scene, renderer="mitsuba", spp=spp)
        )
        from compare.render.integrators import mitsuba_integrator

        compiled = compile_scene(scene, materials=args.materials)
        integrator = mitsuba_integrator(args.integrator or "path", scene)  # the rungs' rule
        render = render_mitsuba(
            compiled,
            integrator=integrator,
            spp=spp,
            seed=seed,
            progress=not args.quiet,
            label=f"{scene.name} mitsuba",
        )
    else:
        from compare.render.phong import PhongOptions, render_phong

        try:
            options = PhongOptions.from_strings(
                model=args.model,
                shadows=args.shadows,
                area_lights=args.area_lights,
                ambient=args.ambient,
                shading=args.shading,
                transparency=args.transparency,
                transparent_shadows=args.transparent_shadows,
                depth=args.depth,
            )
        except ValueError as exc:
            raise UsageError(str(exc)) from None
        from compare.analysis.budget import estimate_scene_render

        _check_memory(
            args,
            "render",
            lambda: estimate_scene_render(
                scene, renderer="phong", spp=spp, area_lights=options.area_lights
            ),
        )
        render = render_phong(scene, options, spp=spp, seed=seed, progress=not args.quiet)
    from compare.pipeline.tasks import check_finite

    # never written as a result: a render with NaN or inf pixels is exit 2,
    # naming the field most likely responsible
    check_finite(render, scene, doing=f"rendering with {args.renderer}")
    exposure = scene.render.exposure if args.exposure is None else args.exposure
    exr, png = write_render(out, scene, render, exposure=exposure)
    print(
        f"{scene.name}: {args.renderer}, {render.spp} spp, seed {render.seed}, "
        f"{render.seconds:.2f} s -> {exr} and {png}"
    )
    return EXIT_OK


def cmd_validate(args) -> int:
    from compare.analysis.validation import default_validation_scenes, format_table, validate_files

    paths = [Path(p) for p in args.scenes] if args.scenes else default_validation_scenes()
    if not paths:
        raise UsageError("no validation scenes given and none found under scenes/")
    if args.harness_fault and not args.external:
        raise UsageError("validate: --harness-fault needs --external threejs-lambert|threejs-phong")
    if args.no_shadows and not args.test_image:
        raise UsageError("validate: --no-shadows needs --test-image")
    if args.external or args.test_image:
        return _validate_external(args, paths)
    _cache(args)  # the cache location is checked before any rendering

    def estimate():
        from compare.analysis.budget import estimate_validate_bytes

        return estimate_validate_bytes([_load(args, p, warn=False) for p in paths], spp=args.spp)

    _check_memory(args, "validate", estimate)
    results = validate_files(
        paths,
        spp=args.spp,
        seed=args.seed,
        fault=args.inject_fault,
        progress=not args.quiet,
        options=_load_options(args),
    )
    if args.json:
        from compare.io.jsonable import to_jsonable

        print(
            json.dumps(
                to_jsonable(
                    [
                        {
                            **row,
                            "test": r.tests[row["mode"]].to_dict()
                            if row["mode"] in r.tests
                            else None,
                        }
                        for r in results
                        for row in r.rows()
                    ]
                ),
                indent=2,
            )
        )
    else:
        print(format_table(results))
        for r in results:
            for mode, t in r.tests.items():
                print(f"  {r.scene} ({mode}): {t.verdict}")
            if not r.tests:
                print(f"  {r.scene}: {r.verdict}")
    failed = [r.scene for r in results if not r.passed]
    if failed and not args.json:
        print(f"validation FAILED for: {', '.join(failed)}", file=sys.stderr)
    return EXIT_FAILURE if failed else EXIT_OK


def _validate_external(args, paths) -> int:
    """``validate --external RENDERER`` / ``--test-image FILE``: images rendered
    elsewhere against R0 at the pixel centres (compare.analysis.external)."""
    from compare.analysis.external import validate_external, validate_image
    from compare.external.command import png_quantum, read_image

    if args.external and args.test_image:
        raise UsageError("validate: give --external or --test-image, not both")
    scenes = [_load(args, p, warn=False) for p in paths]
    try:
        if args.test_image:
            if len(scenes) != 1:
                raise UsageError("validate --test-image: give exactly one scene, the one rendered")
            image = read_image(
                args.test_image, renderer=str(args.test_image), png_scale=args.png_scale
            )
            png = str(args.test_image).lower().endswith(".png")
            results = [
                validate_image(
                    scenes[0],
                    image,
                    renderer=str(args.test_image),
                    shadows=not args.no_shadows,
                    quantum=png_quantum(args.png_scale) if png else 0.0,
                )
            ]
        else:
            results = validate_external(
                scenes, args.external, timeout_s=args.timeout, fault=args.harness_fault
            )
    except ValueError as exc:  # an ExternalRendererError, or the image's shape or values
        raise UsageError(str(exc)) from None
    for r in results:
        print(f"{r.scene} ({r.renderer}): {r.verdict}")
    failed = [r.scene for r in results if r.passed is False]
    if failed:
        print(f"validation FAILED for: {', '.join(failed)}", file=sys.stderr)
    return EXIT_FAILURE if failed else EXIT_OK


def _read_image(path, what):
    from compare.io.images import ImageIOError, read_exr

    try:
        return read_exr(path)
    except ImageIOError as exc:
        raise UsageError(f"{what}: {exc}") from None


def diff_images(ref, test, *, mask=None, exposure=0.0) -> dict:
    """Every metric of a test EXR against a reference EXR (see ``lighting-compare diff``).

    ``ref`` / ``test``: :class:`compare.io.images.ExrImage`. With the
    reference's moment layers (and its spp in the metadata) the noise is
    accounted for: luminance debiased MSE and a per-pixel z-test in XYZ
    (Welch's t-test when the test image carries moments too).
    """
    from compare.io.images import MOMENT_M1_LAYER, MOMENT_M2_LAYER
    from compare.analysis.metrics import compute_all
    from compare.analysis.statistics import (
        confidence_intervals,
        luminance_noise,
        rgb_to_xyz,
        variance_of_mean,
        welch_test,
        z_test,
    )

    metrics = compute_all(ref.image, test.image, mask=mask, exposure=exposure)
    intervals = confidence_intervals(ref.image, test.image, mask=mask)
    out = {"metrics": metrics, "intervals": intervals, "noise": None, "test": None}

    def moments(img):
        if (
            MOMENT_M1_LAYER in img.layers
            and MOMENT_M2_LAYER in img.layers
            and "spp" in img.metadata
        ):
            spp = int(img.metadata["spp"])
            return variance_of_mean(
                img.layers[MOMENT_M1_LAYER], img.layers[MOMENT_M2_LAYER], spp
            ), spp
        return None, None

    var_ref, spp_ref = moments(ref)
    if var_ref is not None:
        var_test, spp_test = moments(test)
        out["noise"] = luminance_noise(
            ref.image,
            test.image,
            var_ref[..., 1],
            mask=mask,
            var_test=None if var_test is None else var_test[..., 1],
        )
        out["noise"].update(reference_spp=spp_ref, test_noise_included=var_test is not None)
        if var_test is not None and spp_ref > 1 and spp_test > 1:
            out["test"] = welch_test(
                rgb_to_xyz(ref.image),
                var_ref,
                rgb_to_xyz(test.image),
                var_test,
                spp_reference=spp_ref,
                spp_test=spp_test,
                mask=mask,
            )
        else:
            out["test"] = z_test(rgb_to_xyz(ref.image), var_ref, rgb_to_xyz(test.image), mask=mask)
    return out


def cmd_diff(args) -> int:
    from compare.io.images import ImageIOError, read_mask
    from compare.analysis.metrics import results_to_json
    from compare.io.jsonable import to_jsonable
    from compare.report.tables import metrics_table

    if args.maps:  # an unusable --maps folder fails before any work
        from compare.io.paths import check_writable_folder

        check_writable_folder(args.maps, what="--maps")
    ref = _read_image(args.reference, "REF")
    test = _read_image(args.test, "TEST")
    mask = None
    if args.mask:
        try:
            mask = read_mask(args.mask, shape=ref.image.shape[:2])
        except ImageIOError as exc:
            raise UsageError(f"--mask: {exc}") from None
    try:
        result = diff_images(ref, test, mask=mask, exposure=args.exposure)
    except ValueError as exc:  # shapes, NaN / Inf, negative radiance, empty mask
        raise UsageError(str(exc)) from None
    if args.maps:
        from compare.analysis.metrics import error_maps
        from compare.report.plots import false_colour

        folder = Path(args.maps)
        folder.mkdir(parents=True, exist_ok=True)
        for name, emap in error_maps(ref.image, test.image, exposure=args.exposure).items():
            false_colour(emap, folder / f"{name}.png", label=name)
    if args.json:
        payload = {
            "reference": str(args.reference),
            "test": str(args.test),
            "exposure": args.exposure,
            "mask": args.mask,
            "metrics": results_to_json(result["metrics"]),
            "intervals": {k: v.to_dict() for k, v in result["intervals"].items()},
            "noise": result["noise"],
            "hypothesis_test": (result["test"].to_dict() if result["test"] is not None else None),
        }
        print(json.dumps(to_jsonable(payload), indent=2))
        return EXIT_OK
    h, w = ref.image.shape[:2]
    print(
        f"reference {args.reference} vs test {args.test}: {w}x{h}"
        + (f", mask {args.mask} ({int(mask.sum())} pixels)" if mask is not None else "")
    )
    print(metrics_table(result["metrics"], result["intervals"]))
    if result["noise"] is not None:
        n = result["noise"]
        whose = "reference + test" if n["test_noise_included"] else "reference"
        print(
            f"noise ({whose}; reference {n['reference_spp']} spp): luminance MSE "
            f"{n['mse_luminance']:.4g}, of which noise {n['noise_luminance']:.4g}; "
            f"debiased {n['debiased_mse_luminance']:.4g}"
        )
        print(f"same converged image? {result['test'].verdict}")
    else:
        print("the reference has no moment layers: no noise estimate, no hypothesis test")
    if args.maps:
        print(f"error maps written to {args.maps}/")
    return EXIT_OK


def _cache(args):
    """The reference cache of a command, its location checked before any work
    (a file, or an unwritable folder: CacheError, exit 2, naming the path)."""
    from compare.render.cache import Cache

    return Cache(enabled=not getattr(args, "no_cache", False)).check()


def _check_memory(args, what: str, estimate) -> None:
    """Refuse, before any work, what would not fit in memory: ``estimate()``
    (a :class:`compare.analysis.budget.Estimate`) against ``--memory-limit``,
    else ``$LIGHTING_COMPARE_MEMORY_LIMIT``, else the memory available now.
    Too much: UsageError (exit 2), one line with the estimate and the limit."""
    from compare.analysis.budget import BudgetError, check_budget

    found = estimate()
    if found is None:  # nothing to estimate (every scene fails on its own)
        return
    try:
        check_budget(found, what=what, limit=getattr(args, "memory_limit", None))
    except BudgetError as exc:
        raise UsageError(str(exc)) from None


def _progress_log(args):
    """Progress lines on stderr, or None with ``--quiet``."""
    return None if args.quiet else (lambda m: print(m, file=sys.stderr))


def _executor(args, log):
    """The executor the cluster flags ask for (:func:`compare.pipeline.open_executor`)."""
    from compare.pipeline import open_executor

    return open_executor(
        workers=args.workers,
        scheduler=args.scheduler,
        progress=not args.quiet,
        log=log,
        timeout=args.connect_timeout,
    )


def _plan(args, paths, *, refuse_alone: bool):
    """The scenes of ``paths`` read once for the pipeline, their warnings on stderr."""
    from compare.pipeline import plan_scenes

    plan = plan_scenes(paths, args.quality, options=_load_options(args), refuse_alone=refuse_alone)
    for line in plan.warnings():
        print(line, file=sys.stderr)
    return plan


def cmd_compare(args) -> int:
    from compare.pipeline import compare_scenes
    from compare.report.tables import comparison_text

    log = _progress_log(args)
    cache = _cache(args)
    plan = _plan(args, [Path(p) for p in args.scenes], refuse_alone=False)

    def estimate():
        from compare.analysis.budget import estimate_comparison_bytes

        return max(
            (estimate_comparison_bytes(t.scene, t.quality, scaled=True) for t in plan.tasks),
            key=lambda e: e.total,
        )

    _check_memory(args, "compare", estimate)
    if args.test or args.external:
        plan = _with_external(args, plan)
    with _executor(args, log) as executor:
        comparisons = compare_scenes(
            plan, cache=cache, executor=executor, shared_cache=args.shared_cache, log=log
        )
    if args.json:
        from compare.report.build import comparison_json

        out = [comparison_json(c) for c in comparisons]
        print(json.dumps(out[0] if len(out) == 1 else out, indent=2))
    else:
        print("\n\n".join(comparison_text(c) for c in comparisons))
    return EXIT_OK


def _png_scale(text):
    """An argparse type: a 16-bit PNG's linear scale, W m^-2 sr^-1 at code 65535 (> 0, finite)."""
    import math

    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and 0.0 < value <= 1e18):
        raise argparse.ArgumentTypeError(f"found {text!r}, expected a radiance > 0 and <= 1e18")
    return value


#: ``--external`` of compare and report: one more variant per scene.
_EXTERNAL_VARIANT = dict(
    metavar="RENDERER",
    help="one more variant per scene, rendered elsewhere: threejs-phong, threejs-lambert, "
    "or a command 'PROGRAM {scene} {out}' run per scene on its glTF export",
)

_PNG_SCALE = dict(
    type=_png_scale,
    default=1.0,
    metavar="S",
    help="a 16-bit PNG's linear scale: code c is the radiance c / 65535 * S (default 1)",
)


def _with_external(args, plan):
    """``plan`` with the images of ``--test NAME=FILE`` and ``--external``
    (compare.pipeline.external)."""
    from compare.pipeline.external import parse_test, with_external

    try:
        return with_external(
            plan,
            tests=[parse_test(t) for t in getattr(args, "test", None) or ()],
            renderer=args.external,
            timeout_s=args.timeout,
            png_scale=getattr(args, "png_scale", 1.0),
        )
    except ValueError as exc:  # an ExternalRendererError (a ValueError), or a usage error
        raise UsageError(str(exc)) from None


def cmd_sweep(args) -> int:
    from compare.analysis.sweep import parse_sweep, sweep_grid
    from compare.api import sweep
    from compare.io.paths import check_writable_file
    from compare.report.plots import plot_sweep, plot_sweep_heatmaps
    from compare.report.tables import format_sweep_grid

    if len(args.set) > 2:
        raise UsageError(
            f"--set: found {len(args.set)}, expected one field (a line) or two (a grid)"
        )
    try:
        specs = [parse_sweep(text, log=args.log) for text in args.set]
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    if args.csv and not args.csv.lower().endswith(".csv"):
        raise UsageError(f"--csv: found {args.csv}, expected a path ending in .csv")
    log = _progress_log(args)
    cache = _cache(args)
    try:
        sweep_grid(specs)  # the grid's size and repeated fields, before any file
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    for option, path in (("--plot", args.plot), ("--csv", args.csv)):
        if path:  # an output that cannot be written fails now
            check_writable_file(path, what=option)

    def estimate():
        from compare.analysis.sweep import sweep_estimate

        return sweep_estimate(args.scene, specs, quality=args.quality, options=_load_options(args))

    _check_memory(args, "sweep", estimate)
    with _executor(args, log) as executor:
        result = sweep(
            args.scene,
            *specs,
            quality=args.quality,
            cache=cache,
            log=log,
            options=_load_options(args),
            executor=executor,
            shared_cache=args.shared_cache,
        )
    if args.plot:
        if len(specs) == 2:
            plot_sweep_heatmaps(result, Path(args.plot))
        else:
            plot_sweep(result, Path(args.plot), logx=args.log)
    if args.csv:
        result.to_csv(Path(args.csv))
    if args.json:
        from compare.io.jsonable import to_jsonable

        print(json.dumps(to_jsonable(result.to_dict()), indent=2))
    else:
        print(format_sweep_grid(result))
        for what, path in (("plot", args.plot), ("csv", args.csv)):
            if path:
                print(f"{what}: {path}")
    return EXIT_OK


def cmd_cache(args) -> int:
    from compare.render.cache import Cache

    cache = Cache().check(write=args.action == "clear")  # a file there: exit 2, naming it
    if args.action == "clear":
        removed = cache.clear()
        others = _other_files(cache)
        print(
            f"removed {removed} cached render(s) from {cache.folder}"
            + (f"; left {len(others)} other file(s) there alone" if others else "")
        )
    else:
        entries = cache.entries()
        size = sum(p.stat().st_size for p in entries)
        others = _other_files(cache)
        print(
            f"{cache.folder}: {len(entries)} cached render(s), {size / 2**20:.1f} MiB"
            + (f"; {len(others)} other file(s), not the cache's" if others else "")
        )
    return EXIT_OK


def _other_files(cache) -> list:
    """Visible files in the cache folder that are not its entries (a user's own)."""
    if not cache.folder.is_dir():
        return []
    own = set(cache.entries())
    return [p for p in cache.folder.iterdir() if not p.name.startswith(".") and p not in own]


def cmd_report(args) -> int:
    from compare.pipeline import build_report

    log = _progress_log(args)
    cache = _cache(args)
    # A scene file that does not validate fails alone: the others' pages are written.
    plan = _plan(args, _scene_paths(args.scenes), refuse_alone=True)

    def estimate():
        from compare.analysis.budget import estimate_report_bytes

        quality = plan.tasks[0].quality if plan.tasks else args.quality
        return estimate_report_bytes(plan.scenes, quality, scaled=True) if plan.tasks else None

    _check_memory(args, "report", estimate)
    if args.external:
        plan = _with_external(args, plan)
    with _executor(args, log) as executor:
        index = build_report(
            plan,
            out_dir=Path(args.out),
            cache=cache,
            executor=executor,
            shared_cache=args.shared_cache,
            log=log,
            force=args.force,
        )
    if args.quiet:  # otherwise build_report's last log line names it
        print(index)
    return EXIT_OK


# ----------------------------------------------------------------------------
# Parser and entry point
# ----------------------------------------------------------------------------


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors: ``PROG: error: MESSAGE (see PROG --help)``
    and exit 2, instead of the usage block before the message. Subcommands
    inherit it (add_subparsers makes parsers of the parent's class)."""

    def error(self, message):
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    # The choices come from the registries (light modules: no Mitsuba, no colour science).
    from compare.analysis.quality import QUALITIES
    from compare.render.compile import MATERIAL_MODES
    from compare.render.integrators import INTEGRATORS
    from compare.scene.export_gltf import DEFAULT_TESSELLATION, FORMATS as EXPORT_FORMATS
    from compare.render.phong import (
        MODELS,
        SHADOWS,
        TRANSPARENCY_DEPTH,
        TRANSPARENCY_MODES,
        TRANSPARENT_SHADOWS,
    )
    from compare.shading.model import FAULTS

    parser = _Parser(
        prog="lighting-compare",
        description="Compare the Phong / Blinn-Phong lighting models with Mitsuba 3 path tracing.",
    )
    parser.add_argument("--version", action="version", version=f"lighting-compare {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    reading = _Parser(add_help=False)
    g = reading.add_argument_group("scene files (.toml, Mitsuba .xml, .obj + .mtl)")
    g.add_argument(
        "-D",
        dest="define",
        action="append",
        metavar="NAME=VALUE",
        help="a $NAME parameter of a Mitsuba XML scene (wins over its <default>)",
    )
    g.add_argument(
        "--allow-outside", action="store_true", help="let a scene name files outside its own folder"
    )
    g.add_argument(
        "--approximate",
        action="store_true",
        help="accept an imported scene's import approximations (what the comparison cannot "
        "render as the file says: a gaussian film filter, a texture as its mean, ...): every "
        "render, R3 included, then does the same, and the comparison lists them",
    )
    cluster = _Parser(add_help=False)
    g = cluster.add_argument_group("where the work runs (default: this process)")
    g.add_argument(
        "--workers",
        type=_positive_int,
        metavar="N",
        help="a local Dask cluster of N worker processes (needs the 'cluster' extra)",
    )
    g.add_argument(
        "--scheduler", metavar="ADDRESS", help="an existing Dask cluster, e.g. tcp://10.0.0.5:8786"
    )
    g.add_argument(
        "--connect-timeout",
        type=_seconds,
        metavar="SECONDS",
        help="--scheduler: the connect and handshake time-out (default: "
        "$LIGHTING_COMPARE_CONNECT_TIMEOUT, else 10)",
    )
    g.add_argument(
        "--shared-cache",
        action="store_true",
        help="the cache folder is visible to every worker: they read and fill it "
        "themselves (default: the client looks up and stores every reference)",
    )

    p = sub.add_parser("doctor", help="show the Mitsuba variant, libLLVM and versions, and why")
    p.set_defaults(func=cmd_doctor)

    p = sub.add_parser("check", parents=[reading], help="validate scene files without rendering")
    p.add_argument(
        "scenes",
        nargs="*",
        metavar="SCENE",
        help="scene files (default: the suite, scenes/*.toml and the imported "
        "scenes/NAME/NAME.xml or .obj)",
    )
    p.add_argument("--memory-limit", **_MEMORY_LIMIT)
    p.set_defaults(func=cmd_check)

    p = sub.add_parser(
        "render", parents=[reading], help="render one scene with Mitsuba or the Phong renderer"
    )
    p.add_argument("scene", metavar="SCENE")
    p.add_argument("--renderer", choices=["mitsuba", "phong"], default="mitsuba")
    p.add_argument("--spp", type=_positive_int, help="samples per pixel (default: the scene's)")
    p.add_argument("--seed", type=_nonnegative_int, help="random seed (default: the scene's)")
    p.add_argument(
        "--out",
        metavar="FILE.exr",
        help=f"output EXR (default: {DEFAULT_RENDER_DIR}/"
        "<scene>_<renderer>.exr); a PNG is written beside it",
    )
    p.add_argument(
        "--exposure", type=_exposure, help="PNG exposure in stops (default: the scene's)"
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    g = p.add_argument_group("mitsuba options")
    g.add_argument(
        "--integrator",
        choices=INTEGRATORS,
        help="path (default; R2's), direct (R1's) or volpath; in a scene with a "
        "transparent material path and direct run as volpath, as the rungs do "
        "(their shadow rays would stop at a mask surface)",
    )
    g.add_argument(
        "--materials",
        choices=MATERIAL_MODES,
        default="phong",
        help="the normalized Phong BSDF plugin (default), Lambertian kd, or rung R3's",
    )
    g = p.add_argument_group("phong options")
    g.add_argument("--model", choices=MODELS, default="phong")
    g.add_argument("--shadows", choices=SHADOWS, default="hard")
    g.add_argument("--area-lights", default="center", metavar="center|samples:N")
    g.add_argument(
        "--ambient",
        default="scene",
        metavar="scene|off|R,G,B",
        help="ambient Ia: the scene's, off, or a value (scalar or r,g,b)",
    )
    g.add_argument(
        "--shading",
        default="phong",
        metavar="phong|flat|gouraud",
        help="phong: interpolated normals (default); flat: face normals; gouraud: "
        "the model at a mesh's vertices, colours interpolated",
    )
    g.add_argument(
        "--transparency",
        choices=TRANSPARENCY_MODES,
        default="alpha",
        help="surfaces with transmission kt > 0: opaque (kt ignored), alpha (default: "
        "blended over what lies straight behind) or refract (Snell's law, no Fresnel)",
    )
    g.add_argument(
        "--transparent-shadows",
        choices=TRANSPARENT_SHADOWS,
        default="scaled",
        help="shadow rays through a transparent surface: scaled by its kt (default, "
        "what rungs R0-R2 trace) or blocked (a shadow map)",
    )
    g.add_argument(
        "--depth",
        type=_positive_int,
        default=TRANSPARENCY_DEPTH,
        help=f"transparent surfaces / refractions per camera ray (default {TRANSPARENCY_DEPTH})",
    )
    p.add_argument("--memory-limit", **_MEMORY_LIMIT)
    p.set_defaults(func=cmd_render)

    p = sub.add_parser(
        "validate",
        parents=[reading],
        help="test the Phong renderer against Mitsuba where both must agree",
    )
    p.add_argument(
        "scenes",
        nargs="*",
        metavar="SCENE",
        help="scene files (default: lambert_plane, lambert_sphere, scenes/validation/*)",
    )
    p.add_argument("--spp", type=_validation_spp)
    p.add_argument("--seed", type=_nonnegative_int)
    p.add_argument(
        "--inject-fault",
        choices=tuple(FAULTS),
        help="render Phong with a deliberately wrong model (the test must fail)",
    )
    p.add_argument(
        "--external",
        metavar="RENDERER",
        help="validate another renderer instead: threejs-lambert (the three.js harness), or "
        "a command 'PROGRAM ... {scene} ... {out}' run per scene on its glTF export, writing "
        "{out} (.exr or .pfm: linear radiance, one sample at each pixel centre)",
    )
    p.add_argument(
        "--test-image",
        metavar="FILE",
        help="validate one image (.exr, .pfm or 16-bit linear .png) rendered elsewhere from "
        "SCENE's export",
    )
    p.add_argument(
        "--no-shadows",
        action="store_true",
        help="with --test-image: the renderer draws no shadows (shadowed pixels are left out)",
    )
    p.add_argument("--png-scale", **_PNG_SCALE)
    p.add_argument("--timeout", **_EXTERNAL_TIMEOUT)
    p.add_argument(
        "--harness-fault",
        choices=("intensity+2%", "no-1/pi"),
        help="with --external threejs-lambert: a deliberately wrong harness (the test must fail)",
    )
    p.add_argument("--json", action="store_true")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--memory-limit", **_MEMORY_LIMIT)
    p.set_defaults(func=cmd_validate)

    p = sub.add_parser("diff", help="every metric of TEST.exr against REF.exr")
    p.add_argument("reference", metavar="REF.exr")
    p.add_argument("test", metavar="TEST.exr")
    p.add_argument("--mask", metavar="MASK.png", help="compare only where the mask is non-zero")
    p.add_argument(
        "--exposure",
        type=_exposure,
        default=0.0,
        help="stops, for the display-referred metrics (default 0)",
    )
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.add_argument("--maps", metavar="DIR", help="write false-colour error maps (PNG) into DIR")
    p.set_defaults(func=cmd_diff)

    quality = dict(
        choices=tuple(QUALITIES),
        default="preview",
        help="preview: the scene files' size and spp; final: 2x size, 4x spp; "
        "tiny: 1/4 size and spp, for tests and quick looks",
    )
    p = sub.add_parser(
        "compare",
        parents=[reading, cluster],
        help="ladder, Phong variants, attribution and regions for scenes",
    )
    p.add_argument("scenes", nargs="+", metavar="SCENE")
    p.add_argument("--quality", **quality)
    p.add_argument("--no-cache", action="store_true", help="render every rung anew")
    p.add_argument("--json", action="store_true")
    p.add_argument("--quiet", action="store_true")
    p.add_argument("--memory-limit", **_MEMORY_LIMIT)
    p.add_argument(
        "--test",
        action="append",
        metavar="NAME=FILE",
        help="an image rendered elsewhere from the scene's export (.exr, .pfm or 16-bit .png, "
        "at the scene's size at this quality, one sample at each pixel centre) as a variant; "
        "repeatable",
    )
    p.add_argument("--png-scale", **_PNG_SCALE)
    p.add_argument("--external", **_EXTERNAL_VARIANT)
    p.add_argument("--timeout", **_EXTERNAL_TIMEOUT)
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser(
        "sweep",
        parents=[reading, cluster],
        help="the comparison across a range of one scene parameter",
    )
    p.add_argument("scene", metavar="SCENE")
    p.add_argument(
        "--set",
        required=True,
        action="append",
        metavar="FIELD=START:STOP:COUNT",
        help="e.g. lights[0].shape.size=0.2:2.0:5 or materials.ball.shininess=5,50,500; "
        "twice for a grid of both fields",
    )
    p.add_argument("--log", action="store_true", help="geometric spacing of START:STOP:COUNT")
    p.add_argument(
        "--plot",
        metavar="FILE.png",
        help="also draw the table: a line plot, or for a grid a heatmap per step",
    )
    p.add_argument("--csv", metavar="FILE.csv", help="also write every point as CSV")
    p.add_argument("--quality", **quality)
    p.add_argument("--no-cache", action="store_true")
    p.add_argument("--json", action="store_true")
    p.add_argument("--quiet", action="store_true")
    p.add_argument("--memory-limit", **_MEMORY_LIMIT)
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser(
        "report",
        parents=[reading, cluster],
        help="HTML comparison report for scenes (default: the suite)",
    )
    p.add_argument("scenes", nargs="*", metavar="SCENE")
    p.add_argument(
        "--out",
        default="reports",
        metavar="DIR",
        help="the report folder (default: reports); files there that the report did "
        "not write are never deleted",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="replace files the report must write that exist and were not written "
        "by a report into DIR (nothing else is ever touched)",
    )
    p.add_argument("--quality", **quality)
    p.add_argument("--no-cache", action="store_true")
    p.add_argument("--quiet", action="store_true")
    p.add_argument("--memory-limit", **_MEMORY_LIMIT)
    p.add_argument("--external", **_EXTERNAL_VARIANT)
    p.add_argument("--timeout", **_EXTERNAL_TIMEOUT)
    p.set_defaults(func=cmd_report)

    p = sub.add_parser(
        "import",
        parents=[reading],
        help="write a Mitsuba XML or OBJ scene as a project scene file, with its mapping",
    )
    p.add_argument("scene", metavar="FILE", help="a .xml (Mitsuba 3) or .obj (with its .mtl) scene")
    p.add_argument(
        "-o",
        "--out",
        metavar="SCENE.toml",
        help="the scene file to write (default: FILE's name with .toml, beside it); "
        "its meshes go to a meshes/ folder beside it, its textures are copied there",
    )
    p.add_argument("--force", action="store_true", help="replace an existing scene file")
    p.add_argument("--memory-limit", **_MEMORY_LIMIT)
    p.set_defaults(func=cmd_import)

    p = sub.add_parser(
        "export",
        parents=[reading],
        help="write a scene as glTF 2.0 (or one plain JSON document) for another renderer",
    )
    p.add_argument("scene", metavar="SCENE", help="a scene file (.toml, Mitsuba .xml, .obj)")
    p.add_argument(
        "-o",
        "--out",
        required=True,
        metavar="DIR",
        help="the folder to write <scene>.gltf, .bin and .conventions.json (or <scene>.json) "
        "into, textures in DIR/textures/",
    )
    p.add_argument("--format", choices=EXPORT_FORMATS, default="gltf")
    p.add_argument(
        "--tessellation",
        type=_tessellation,
        default=DEFAULT_TESSELLATION,
        metavar="N",
        help=f"segments around each sphere, disk and cylinder (default {DEFAULT_TESSELLATION}: "
        "a sphere within about pi^2 / N^2 of its radius; each node states its error)",
    )
    p.add_argument("--force", action="store_true", help="replace the files an earlier export wrote")
    p.add_argument("--memory-limit", **_MEMORY_LIMIT)
    p.set_defaults(func=cmd_export)

    p = sub.add_parser("cache", help="the reference cache: info or clear")
    p.add_argument("action", choices=["info", "clear"])
    p.set_defaults(func=cmd_cache)

    return parser


def _bounded_int(minimum, why=""):
    """An argparse type: an integer from ``minimum`` to 2^32 - 1 (spp and seed:
    Mitsuba's sampler takes 32-bit unsigned values, as the scene's render.spp /
    seed); ``why`` explains the lower bound."""

    def parse(text):
        from compare.scene.schema import UINT32_MAX

        try:
            value = int(text)
        except ValueError:
            value = None
        if value is None or not minimum <= value <= UINT32_MAX:
            raise argparse.ArgumentTypeError(
                f"found {text!r}, expected an integer >= {minimum} "
                f"and <= {UINT32_MAX} (2^32 - 1){why}"
            )
        return value

    return parse


_positive_int = _bounded_int(1)
_nonnegative_int = _bounded_int(0)
#: validate's spp: the variance of a pixel's mean, (m2 - m1^2) / (spp - 1), needs two samples.
_validation_spp = _bounded_int(2, "; the z-test's variance needs two samples per pixel")


def _tessellation(text):
    """An argparse type: ``export --tessellation N``, an integer in the exporter's range."""
    from compare.scene.export_gltf import parse_tessellation

    try:
        return parse_tessellation(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _exposure(text):
    """An argparse type: display exposure in stops, finite, within the scene's range."""
    import math

    from compare.scene.schema import EXPOSURE_RANGE

    lo, hi = EXPOSURE_RANGE
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and lo <= value <= hi):
        raise argparse.ArgumentTypeError(
            f"found {text!r}, expected a number of stops from {lo:g} to {hi:g}"
        )
    return value


def _seconds(text):
    """An argparse type: a number of seconds > 0 and at most
    :data:`compare.pipeline.executors.MAX_CONNECT_TIMEOUT`."""
    import math

    from compare.pipeline.executors import MAX_CONNECT_TIMEOUT  # noqa: PLC0415 - only a --connect-timeout loads the executors

    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and 0 < value <= MAX_CONNECT_TIMEOUT):
        raise argparse.ArgumentTypeError(
            f"found {text!r}, expected a number of seconds > 0 and at most {MAX_CONNECT_TIMEOUT:g}"
        )
    return value


#: ``--timeout`` of the commands that render elsewhere (validate, compare, report).
_EXTERNAL_TIMEOUT = dict(
    type=_seconds,
    default=120.0,
    metavar="S",
    help="with --external: the time limit of each render (default 120 s)",
)


def _memory_limit(text):
    """An argparse type: ``--memory-limit`` in GiB (2^30 B), a finite number > 0, as bytes."""
    from compare.analysis.budget import BudgetError, parse_gib

    try:
        return parse_gib(text, what=None)
    except BudgetError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


_MEMORY_LIMIT = dict(
    type=_memory_limit,
    metavar="GIB",
    help="refuse work estimated to need more memory than GIB (2^30 bytes); default: "
    "$LIGHTING_COMPARE_MEMORY_LIMIT, else the memory available now",
)


def _flush_c_stdio() -> None:
    """Flush C's stdio buffers (where OpenEXR's C++ warnings wait on a pipe)."""
    try:
        import ctypes

        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):  # pragma: no cover - no libc symbols
        pass


class _LibraryOutputToStderr:
    """While a command runs, file descriptor 1 is a copy of stderr, so whatever
    a library writes to stdout from C / C++ (OpenEXR's "Warning: Exception
    raised reading pixel data ...", Mitsuba's and Dr.Jit's log lines) lands
    on stderr; the command's own output goes through Python's ``sys.stdout``,
    which is re-pointed at the real stdout. So stdout holds only what the
    command prints: ``--json`` stays valid JSON."""

    def __enter__(self):
        import io

        self.saved = self.original = None
        try:
            sys.stdout.flush()
            _flush_c_stdio()
            self.saved = os.dup(1)
            os.dup2(2, 1)
        except (OSError, ValueError, AttributeError):  # no fd 1 or 2: nothing to keep apart
            if self.saved is not None:
                os.close(self.saved)
            self.saved = None
            return self
        try:
            uses_fd1 = sys.stdout.fileno() == 1
        except (OSError, ValueError, AttributeError, io.UnsupportedOperation):
            uses_fd1 = False  # captured or replaced (pytest, a notebook): leave it
        if uses_fd1:
            self.original = sys.stdout
            sys.stdout = io.TextIOWrapper(
                io.FileIO(self.saved, "w", closefd=False),
                encoding=self.original.encoding,
                errors=self.original.errors,
                line_buffering=self.original.line_buffering,
            )
        return self

    def __exit__(self, *exc):
        if self.saved is None:
            return False
        _flush_c_stdio()  # buffered library chatter goes to stderr, not to stdout later
        try:
            if self.original is not None:
                sys.stdout.flush()
        finally:
            os.dup2(self.saved, 1)
            os.close(self.saved)
            if self.original is not None:
                sys.stdout = self.original
        return False


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)  # argparse exits 2 on bad options
    with _LibraryOutputToStderr():
        return _run(args)


def _run(args) -> int:
    from compare.io.paths import OutputPathError
    from compare.scene import SceneError

    try:
        return args.func(args)
    except (SceneError, UsageError, OutputPathError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as exc:
        from compare.pipeline.executors import ClusterUnavailable, TaskFailed

        if isinstance(exc, TaskFailed):  # the other scenes' pages were written
            for label, error in exc.failures:
                named = isinstance(error, SceneError) or str(error).startswith("scene ")
                print(
                    f"error: {error if named else f'{label}: {type(error).__name__}: {error}'}",
                    file=sys.stderr,
                )
            bad = all(
                isinstance(e, (SceneError, ValueError)) or getattr(e, "bad_input", False)
                for _, e in exc.failures
            )
            return EXIT_BAD_INPUT if bad else EXIT_FAILURE
        if isinstance(exc, ClusterUnavailable):
            print(f"error: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
        return _last_resort(exc)
    except KeyboardInterrupt:
        print("interrupted: nothing half-written was kept", file=sys.stderr)
        return 130


def _last_resort(exc) -> int:
    """The exit code and one line for an exception no command handled."""
    from compare.backend import BackendError
    from compare.io.lock import FolderBusyError

    if isinstance(exc, (FolderBusyError, BackendError)):
        print(f"error: {exc}", file=sys.stderr)
        # an unknown LIGHTING_COMPARE_VARIANT is the user's input; a missing libLLVM is not
        return EXIT_BAD_INPUT if getattr(exc, "bad_input", False) else EXIT_FAILURE
    if os.environ.get("LIGHTING_COMPARE_DEBUG"):
        traceback.print_exc()
    if isinstance(exc, ValueError) and getattr(exc, "bad_input", False):
        # the user's input (a memory limit in the environment, a non-finite
        # result): in their words, without Python's class name
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(f"error: {type(exc).__name__}: {exc}", file=sys.stderr)
    return EXIT_FAILURE


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
