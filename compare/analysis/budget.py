"""Memory budgets: estimate what a render, comparison, sweep or report needs,
and refuse it before any work when it cannot fit.

Units: every size here is in bytes (B); messages and ``--memory-limit``
speak GiB, 1 GiB = 2^30 B. An :class:`Estimate` is the estimated *peak
resident memory of the whole process* (the Python process with Mitsuba and
Dr.Jit loaded, plus the work), compared by :func:`check_budget` with a limit:
``--memory-limit GIB`` / ``$LIGHTING_COMPARE_MEMORY_LIMIT`` when given, else
what the machine has now (:func:`available_bytes`, /proc/meminfo's
``MemAvailable``). Too much: :class:`BudgetError`, one line naming the
command, the estimate, what dominates it, the limit and how to override it;
the CLI turns it into exit 2.

How a render uses memory (:mod:`compare.render.passes`), measured
--------------------------------------------------------------------
Every render is ``moment`` around an integrator, in passes; the film holds C
float32 channels per pixel, C = 3 + 2 (A + 3) for a nested integrator with A
AOV channels (:func:`moment_channels`). The figures below were measured with
``ru_maxrss`` of fresh processes (one render each; Mitsuba 3.9.1, Dr.Jit
1.5.0, ``llvm_ad_rgb``, 2 cores), on ``scenes/soft_shadows.toml`` at sizes
from 256 x 256 to 4096 x 4096, 1 to 64 spp:

- **Film** (:data:`FILM_BYTES`): 8 B per channel and pixel with one pass
  (Mitsuba's image block plus the developed tensor, both float32; e.g. the
  comparison's 81-channel Phong pass at 2048 x 2048, 1 spp: 2920 MiB peak =
  250 MiB process + 2.06 x the 1296 MiB film). With more than one pass,
  16 B more (:data:`ACCUMULATOR_BYTES`): the float64 accumulator of
  :func:`~compare.render.passes.run_moment` and the float64 temporary of
  ``(n / spp) * out`` (the same pass at 2 spp, two passes: 8041 MiB measured,
  250 + 24 x 81 x 4 Mi px = 8026 MiB predicted).
- **Wavefront** (:data:`SAMPLE_BYTES`): Dr.Jit fuses each pass into kernels
  that call Embree from inside, so no per-sample arrays are kept: at a fixed
  resolution the peak did not grow with the samples of a pass (256 x 256:
  257 MiB at 1 spp, 238 MiB at 64 spp = 4 Mi samples; the 81-channel pass at
  512 x 512: 441 MiB at 1 spp, 414 MiB at 16 spp; ``path``: 270 / 250 MiB),
  i.e. under ~7 B a sample, within the noise. 8 B a sample is counted as a
  margin. A pass has at most ``MAX_SAMPLES_PER_PASS`` (2^22) samples, or
  one sample per pixel when the film has more pixels than that.
- **Area lights as points** (:data:`AREA_POINT_BYTES`): ``samples:N`` makes N
  point sources per area light, as Python records, numpy float64 and Dr.Jit
  float32 arrays: 651 B a point (``render --renderer phong --area-lights
  samples:1000000`` at 8 x 8, 1 spp: 868 MiB peak against 247 MiB at
  samples:1000).
- **Writing** (:data:`WRITE_BYTES_PER_PIXEL`): the EXR (image and XYZ
  moments) and the display PNG of one render: 183 B a pixel (2048 x 2048:
  533 -> 1267 MiB; 4096 x 4096: 1463 -> 4393 MiB).
- **The process** (:data:`PROCESS_BYTES`): Python, numpy, Mitsuba and Dr.Jit
  with a compiled kernel: 246-250 MiB for an 8 x 8 render.

A comparison (:func:`estimate_comparison_bytes`) renders the ladder (up to
four rungs of 9 channels, each kept as image and moments: 36 B a pixel),
then one Phong pass of every variant and mask, then the metrics. Measured at
1024 x 1024, 4 spp (one pass): 1682 MiB peak (estimate 1764 MiB); 512 x 512,
64 spp (four passes): 934 MiB (estimate 1026 MiB); the analysis after the
pass (FLIP, SSIM, Delta E, attribution) peaks about 500 B a pixel above what
the pass leaves (:data:`ANALYSIS_BYTES_PER_PIXEL` counts 600). Dr.Jit keeps
freed blocks for reuse, so what the renders used stays resident: the parts
add up rather than overlap.

A sweep keeps one row of numbers per point, so its peak is the largest
point's (:func:`estimate_sweep_bytes`). A report keeps every scene's
comparison until the index is written (540 B a pixel measured at one pass,
400 B with several), so its peak is the sum of the scenes kept so far plus
the current one (:func:`estimate_report_bytes`; two 512 x 512 scenes: 796
MiB measured, 853 MiB estimated). Validation keeps its per-pixel tests.
"""

from __future__ import annotations

from dataclasses import dataclass, field


# The limit itself (the option, the environment, the memory available) is the
# scene stage's, which reads texture and mesh files within it; re-exported here.
from compare.scene.assets import (
    GIB,
    MEMORY_LIMIT_ENV,
    BudgetError,
    available_bytes,
    image_header,
    mesh_render_bytes,
    parse_gib,
    texture_render_bytes,
)
from compare.scene.assets import gib_text as _gib
from compare.scene.assets import memory_limit as _memory_limit
from compare.scene.assets import over_limit as _over_limit
from compare.scene.emitters import parse_strategy

from compare.analysis.quality import resolve_quality, scaled_scene

__all__ = [
    "GIB",
    "MIB",
    "BudgetError",
    "Estimate",
    "moment_channels",
    "phong_pass_channels",
    "pass_layout",
    "estimate_render_bytes",
    "estimate_scene_render",
    "area_points",
    "estimate_comparison_bytes",
    "estimate_sweep_bytes",
    "estimate_report_bytes",
    "estimate_validate_bytes",
    "available_bytes",
    "parse_gib",
    "check_budget",
    "MEMORY_LIMIT_ENV",
    "PROCESS_BYTES",
    "COMPARISON_PROCESS_BYTES",
    "FILM_BYTES",
    "ACCUMULATOR_BYTES",
    "SAMPLE_BYTES",
    "AREA_POINT_BYTES",
    "WRITE_BYTES_PER_PIXEL",
    "RENDER_KEPT_BYTES",
    "ANALYSIS_BYTES_PER_PIXEL",
    "memory_limit",
    "over_limit",
    "texture_bytes",
]

MIB = 1 << 20

# The measured figures (module docstring), in bytes.
#: The process itself: Python, numpy, Mitsuba, Dr.Jit and a compiled kernel (measured 250 MiB).
PROCESS_BYTES = 256 * MIB
#: The process of a comparison: three compiles of the scene, a dozen kernels,
#: the analysis modules (measured 280 MiB for a 128 x 96 comparison at 128 spp).
COMPARISON_PROCESS_BYTES = 320 * MIB
#: Per film channel and pixel, one pass: the image block and the developed tensor (float32).
FILM_BYTES = 8
#: Per film channel and pixel, more than one pass: float64 accumulator and temporary.
ACCUMULATOR_BYTES = 16
#: Per sample of one pass: the wavefront (measured: no growth; a margin).
SAMPLE_BYTES = 8
#: Per point source of ``samples:N`` (measured 651 B).
AREA_POINT_BYTES = 650
#: Writing one render's EXR (image and XYZ moments) and PNG, per pixel (measured 183 B).
WRITE_BYTES_PER_PIXEL = 184
#: A finished render kept in memory, per pixel: image, m1 and m2 (float32 RGB / XYZ).
RENDER_KEPT_BYTES = 36
#: The comparison's analysis after the renders, per pixel (measured ~500 B).
ANALYSIS_BYTES_PER_PIXEL = 600
#: Masks, region masks and metric maps a finished comparison keeps, per pixel (measured 57-93 B).
COMPARISON_EXTRA_KEPT_BYTES = 96
#: Validation's tests kept per scene (statistic and p-values, float64 XYZ, two modes), per pixel.
VALIDATION_KEPT_BYTES = 96
#: A mesh in memory (Mitsuba's buffers and Embree's BVH) per byte of its file, per compile
#: (measured: a 36.9 MB OBJ of 1 M triangles added 106 MiB, 2.9 B a byte, to an 8 x 8 render);
#: kept for an importer's in-memory mesh (its arrays' bytes); a mesh file is estimated
#: from its PLY header's counts or its OBJ size (:func:`compare.scene.assets.mesh_render_bytes`).
MESH_BYTES_PER_FILE_BYTE = 4
#: The compiles of a scene a comparison keeps (the Phong BSDF, Lambertian, R3's
#: physical materials): each holds its own meshes and textures.
COMPARISON_COMPILES = 3


def __getattr__(name):
    # Re-exported from the render stage, imported only when asked for: parsing
    # --memory-limit and reading a scene's textures import this module, and
    # compare.render.passes takes about 1.5 s to import.
    if name == "MAX_SAMPLES_PER_PASS":
        from compare.render.passes import MAX_SAMPLES_PER_PASS  # noqa: PLC0415 - ~1.5 s; see above

        return MAX_SAMPLES_PER_PASS
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


@dataclass(frozen=True)
class Estimate:
    """An estimated peak resident memory of the process, in bytes.

    ``subject``: the work in words, for the message ("16384 x 16384 with 9
    channels"); ``parts``: {part: bytes}, adding up to :attr:`total`;
    ``kept``: bytes still held once the work is done (what a report keeps of
    each scene's comparison until its index is written).
    """

    subject: str
    parts: dict = field(default_factory=dict)
    kept: int = 0

    @property
    def total(self) -> int:
        """The estimate in bytes."""
        return int(sum(self.parts.values()))

    @property
    def gib(self) -> float:
        """The estimate in GiB (2^30 B)."""
        return self.total / GIB

    def largest(self) -> tuple[str, int]:
        """(name, bytes) of the largest part."""
        return max(self.parts.items(), key=lambda kv: kv[1])


# ----------------------------------------------------------------------------
# Channels and passes
# ----------------------------------------------------------------------------


def moment_channels(aovs: int) -> int:
    """Film channels of ``moment`` around an integrator with ``aovs`` AOV
    channels: its RGB, then first and second moments of the AOVs and XYZ."""
    return 3 + 2 * (int(aovs) + 3)


def phong_pass_channels(variants: int, masks=()) -> int:
    """Film channels of a Phong pass of ``variants`` images and ``masks``
    (names of :data:`compare.render.phong.MASKS`): 6 AOV channels (RGB, XYZ)
    per variant after the first, plus each mask's channels."""
    from compare.render.phong import MASKS  # noqa: PLC0415 - ~1.5 s; this module is imported to parse --memory-limit

    return moment_channels(6 * (int(variants) - 1) + sum(len(MASKS[m]) for m in masks))


def pass_layout(width: int, height: int, spp: int) -> tuple[int, int]:
    """(samples of the largest pass, number of passes) of a render: its
    :func:`compare.render.passes.pass_plan` (at least 1 spp)."""
    from compare.render.passes import pass_plan  # noqa: PLC0415 - ~1.5 s; this module is imported to parse --memory-limit

    plan = pass_plan(int(width), int(height), max(1, int(spp)))
    return plan.per_pass * max(1, int(width) * int(height)), len(plan)


def _film_parts(width, height, spp, channels, *, label) -> dict:
    """The film (and accumulator) of one render and its wavefront, in bytes."""
    pixels = int(width) * int(height)
    samples, passes = pass_layout(width, height, spp)
    per_channel = FILM_BYTES + (ACCUMULATOR_BYTES if passes > 1 else 0)
    parts = {
        f"{label} film": pixels * channels * per_channel,
        f"{label} wavefront": samples * SAMPLE_BYTES,
    }
    return parts


def estimate_render_bytes(
    width: int,
    height: int,
    *,
    spp: int,
    channels: int,
    area_points: int = 0,
    write: bool = True,
    mesh_bytes: int = 0,
    texture_bytes: int = 0,
    process: int = PROCESS_BYTES,
) -> Estimate:
    """The peak memory (bytes) of one render of ``width`` x ``height`` at ``spp``
    with ``channels`` film channels (:func:`moment_channels`), ``area_points``
    point sources from ``samples:N``, ``mesh_bytes`` of a compile's meshes
    (:func:`_mesh_bytes`), ``texture_bytes`` of its textures (:func:`texture_bytes`), and
    (``write``) its EXR and PNG written afterwards. See the module docstring
    for the measured figures."""
    pixels = int(width) * int(height)
    parts = {"process": process}
    parts.update(_film_parts(width, height, spp, channels, label="render"))
    if area_points:
        parts["area-light points"] = int(area_points) * AREA_POINT_BYTES
    if mesh_bytes:
        parts["meshes"] = int(mesh_bytes)
    if texture_bytes:
        parts["textures"] = int(texture_bytes)
    if write:
        parts["writing the EXR and PNG"] = pixels * WRITE_BYTES_PER_PIXEL
    return Estimate(f"{width} x {height} with {channels} channels", parts)


def area_points(scene, strategy: str) -> int:
    """Point sources the area lights of ``scene`` become under ``strategy``
    (``center``: one per light; ``samples:N``: N per light)."""
    _, count = parse_strategy(strategy)
    return len(scene.lights_of("area")) * count


def _mesh_bytes(scene) -> int:
    """What one compiled scene holds of its meshes (bytes): a mesh file's from
    its PLY header's counts or its OBJ size (:func:`compare.scene.assets.mesh_render_bytes`),
    an importer's in-memory mesh from its arrays' bytes."""
    total = 0
    shapes = list(scene.shapes) + [light.shape for light in scene.lights_of("area")]
    for shape in shapes:
        if shape.type != "mesh":
            continue
        arrays = shape.params.get("arrays")
        if arrays is not None:
            total += MESH_BYTES_PER_FILE_BYTE * sum(
                int(getattr(buf, "nbytes", 0))
                for buf in (arrays.positions, arrays.indices, arrays.normals, arrays.uvs)
                if buf is not None
            )
            continue
        try:
            total += mesh_render_bytes(shape.params["file"])
        except (OSError, KeyError, TypeError):
            pass
    return total


def _texture_files(value):
    """Every ``filename`` string in a (nested) Mitsuba plugin table."""
    if isinstance(value, dict):
        for key, item in value.items():
            if key == "filename" and isinstance(item, str):
                yield item
            else:
                yield from _texture_files(item)
    elif isinstance(value, (list, tuple)):
        for item in value:
            yield from _texture_files(item)


def texture_bytes(scene) -> int:
    """What one compiled scene holds of its image textures (bytes), from each
    file's header (:func:`compare.scene.assets.image_header`, nothing
    decoded): width x height x Mitsuba's float32 channels
    (:func:`compare.scene.assets.texture_render_bytes`), each file once;
    kd textures and the files a ``physical`` BSDF names."""
    files = set()
    for material in scene.materials.values():
        if material.kd_texture is not None and material.kd_texture.get("filename"):
            files.add(material.kd_texture["filename"])
        files.update(_texture_files(material.physical or {}))
    total = 0
    for name in sorted(files):
        try:
            header = image_header(name)
        except ValueError:
            continue  # not an image the header reader knows: Mitsuba's loader decides
        if header is not None:
            total += texture_render_bytes(header)
    return total


def estimate_scene_render(
    scene, *, renderer: str, spp: int | None = None, area_lights: str = "center", write: bool = True
) -> Estimate:
    """:func:`estimate_render_bytes` of ``lighting-compare render``: ``scene``
    at its resolution with ``renderer`` ``"mitsuba"`` or ``"phong"`` (one
    variant, no masks: 9 channels, like ``path`` and ``direct``), ``spp``
    (default the scene's) and, for Phong, the ``area_lights`` strategy."""
    cam = scene.camera
    points = area_points(scene, area_lights) if renderer == "phong" else 0
    return estimate_render_bytes(
        cam.width,
        cam.height,
        spp=int(spp or scene.render.spp),
        channels=moment_channels(0),
        area_points=points,
        write=write,
        mesh_bytes=_mesh_bytes(scene),
        texture_bytes=texture_bytes(scene),
    )


# ----------------------------------------------------------------------------
# Comparisons, sweeps, reports, validation
# ----------------------------------------------------------------------------


def estimate_comparison_bytes(scene, quality="preview", *, scaled: bool = False) -> Estimate:
    """The peak memory (bytes) of :func:`compare.analysis.comparison.compare_scene`
    for ``scene`` at ``quality`` (a name or a ``Quality``): the ladder, the
    Phong pass of every variant and mask, the analysis. ``kept``: what the
    finished comparison holds (a report keeps it until its index is written).
    ``scaled``: ``scene`` is at the quality's size already (a pipeline task's).

    The comparison's variants, masks and rungs are read from their registries
    (``variant_specs``, :func:`compare.render.ladder.rung_specs`: the rungs
    rendered for this scene); the analysis
    layer is imported here lazily, as the one place that needs its shape.
    """
    from compare.analysis.comparison import BATCHED_VARIANTS, scene_variant_specs  # noqa: PLC0415 - ~1.8 s (colour-science, scipy); --memory-limit's parsing imports this module
    from compare.render.batches import batch_count, sum_bytes  # noqa: PLC0415 - with the ladder below: the render stage, which --memory-limit's parsing must not load
    from compare.render.ladder import rung_specs  # noqa: PLC0415 - ~1.4 s (image I/O, colour-science); --memory-limit's parsing imports this module

    q = resolve_quality(quality)
    sc = scene if scaled else scaled_scene(scene, q)
    w, h, spp = sc.camera.width, sc.camera.height, sc.render.spp
    pixels = w * h
    has_area = bool(sc.lights_of("area"))
    variants = len(scene_variant_specs(sc, q.samples)) + 1  # + the classic image without ambient
    masks = ("emitter", "ka") + (("visibility",) if has_area else ())
    channels = phong_pass_channels(variants, masks)
    rungs = sum(s.same_as is None for s in rung_specs(sc))  # a repeated rung is not rendered
    _, passes = pass_layout(w, h, spp)
    # batch means (compare.render.batches): float32 XYZ per batch and pixel, kept
    # with each rung and each batched Phong colour while the comparison runs
    batch_bytes = batch_count(spp) * 3 * 4

    parts = {"process": COMPARISON_PROCESS_BYTES}
    # The ladder: one rung's film at a time (Dr.Jit reuses the blocks), every rung kept.
    parts.update(_film_parts(w, h, spp, moment_channels(0), label="ladder"))
    parts["ladder renders"] = rungs * pixels * (RENDER_KEPT_BYTES + batch_bytes)
    parts["batch means"] = len(BATCHED_VARIANTS) * pixels * batch_bytes  # the Phong pass's
    # while the Phong pass runs, its sums (the largest of any render's)
    parts["batch sums"] = sum_bytes(pixels, spp, len(BATCHED_VARIANTS))
    parts.update(_film_parts(w, h, spp, channels, label="Phong pass"))
    # ``center`` and ``samples:N`` (the area_samples variant and the visibility mask share it).
    points = area_points(sc, "center") + area_points(sc, f"samples:{q.samples}")
    if points:
        parts["area-light points"] = points * AREA_POINT_BYTES
    mesh = _mesh_bytes(sc)
    if mesh:
        parts["meshes"] = COMPARISON_COMPILES * mesh
    textures = texture_bytes(sc)
    if textures:
        parts["textures"] = COMPARISON_COMPILES * textures
    parts["analysis"] = pixels * ANALYSIS_BYTES_PER_PIXEL
    # Kept: the rungs; the variants (one pass: views of the film's channels;
    # several: float32 copies); masks, regions and maps.
    variant_kept = channels * 4 if passes == 1 else variants * RENDER_KEPT_BYTES
    # (the finished comparison drops the batches: its numbers are made)
    kept = pixels * (rungs * RENDER_KEPT_BYTES + variant_kept + COMPARISON_EXTRA_KEPT_BYTES)
    return Estimate(
        f"{w} x {h} at {spp} spp (quality {q.name}, Phong pass of {channels} channels)", parts, kept
    )


def estimate_sweep_bytes(estimates: dict, *, points: int, field: str) -> Estimate:
    """The peak memory (bytes) of a sweep of ``points`` values of ``field``,
    from {value: comparison :class:`Estimate`} of the values that may need
    the most (:func:`compare.analysis.sweep.sweep_estimate` passes the
    smallest and the largest). A sweep keeps one row of numbers per point,
    not its comparison, so its peak is the largest point's, not a sum."""
    if not estimates:
        raise ValueError("estimate_sweep_bytes needs at least one point's estimate")
    value, worst = max(estimates.items(), key=lambda kv: kv[1].total)
    return Estimate(
        f"{points} values of {field}, at most at {field} = {value:g}: {worst.subject}",
        dict(worst.parts),
    )


def estimate_report_bytes(scenes, quality="preview", *, scaled: bool = False) -> Estimate:
    """The peak memory (bytes) of ``lighting-compare report`` over ``scenes``
    (``scaled``: as for :func:`estimate_comparison_bytes`).

    The report keeps every scene's comparison until the index is written and
    writes each page (images one at a time) after its comparison, so the
    peak is at some scene k: what scenes 1..k-1 keep, plus scene k's
    comparison and the writing of its page."""
    q = resolve_quality(quality)
    kept = 0
    worst, worst_parts, subject, count = -1, {}, "", 0
    for scene in scenes:
        count += 1
        e = estimate_comparison_bytes(scene, q, scaled=scaled)
        sc = scene if scaled else scaled_scene(scene, q)
        parts = dict(e.parts)
        if kept:
            parts["earlier scenes' comparisons"] = kept
        parts["writing the page"] = sc.camera.width * sc.camera.height * WRITE_BYTES_PER_PIXEL
        total = sum(parts.values())
        if total > worst:
            worst, worst_parts, subject = total, parts, f"{scene.name}: {e.subject}"
        kept += e.kept
    if not count:
        raise ValueError("estimate_report_bytes needs at least one scene")
    return Estimate(f"{_scenes(count)}, at most at {subject}", worst_parts, kept)


def _scenes(count: int) -> str:
    return f"{count} scene" + ("" if count == 1 else "s")


def estimate_validate_bytes(scenes, *, spp: int | None = None) -> Estimate:
    """The peak memory (bytes) of ``lighting-compare validate`` over ``scenes``:
    per scene rung R0 (9 channels) and two Phong passes with the emitter mask,
    one after another; every scene's per-pixel tests are kept until the table
    is printed."""
    kept = 0
    worst, worst_parts, subject, count = -1, {}, "", 0
    for scene in scenes:
        count += 1
        w, h = scene.camera.width, scene.camera.height
        n = int(spp or scene.render.spp)
        pixels = w * h
        parts = {"process": COMPARISON_PROCESS_BYTES}
        parts.update(_film_parts(w, h, n, moment_channels(0), label="R0"))
        parts.update(_film_parts(w, h, n, phong_pass_channels(1, ("emitter",)), label="Phong pass"))
        parts["renders"] = 3 * pixels * RENDER_KEPT_BYTES
        parts["tests"] = pixels * (ANALYSIS_BYTES_PER_PIXEL // 2)
        points = 2 * area_points(scene, "center")
        if points:
            parts["area-light points"] = points * AREA_POINT_BYTES
        # R0 and the Phong pass compile the scene each: its meshes and textures twice
        for name, size in (("meshes", _mesh_bytes(scene)), ("textures", texture_bytes(scene))):
            if size:
                parts[name] = 2 * size
        if kept:
            parts["earlier scenes' tests"] = kept
        total = sum(parts.values())
        if total > worst:
            worst, worst_parts, subject = total, parts, f"{scene.name}: {w} x {h} at {n} spp"
        kept += pixels * VALIDATION_KEPT_BYTES
    if not count:
        raise ValueError("estimate_validate_bytes needs at least one scene")
    return Estimate(f"{_scenes(count)}, at most at {subject}", worst_parts, kept)


# ----------------------------------------------------------------------------
# The limit and the check
# ----------------------------------------------------------------------------


def memory_limit(limit: int | None = None, *, source: str | None = None) -> tuple:
    """(the limit in bytes or None, how a message names it): ``limit`` (bytes,
    ``--memory-limit``; ``source`` names it otherwise), else
    ``$LIGHTING_COMPARE_MEMORY_LIMIT`` in GiB, else :func:`available_bytes`
    (:func:`compare.scene.assets.memory_limit`, with this module's
    ``available_bytes``)."""
    return _memory_limit(limit, source=source, available=lambda: available_bytes())


def over_limit(nbytes: int, limit: int | None = None, *, source: str | None = None) -> str | None:
    """None when ``nbytes`` fits the limit (:func:`memory_limit`), else the
    words of a refusal (:func:`compare.scene.assets.over_limit`)."""
    return _over_limit(nbytes, limit, source=source, available=lambda: available_bytes())


def check_budget(
    estimate: Estimate, *, what: str, limit: int | None = None, source: str | None = None
) -> Estimate:
    """Raise :class:`BudgetError` if ``estimate`` (bytes) exceeds ``limit``
    (bytes; default: :func:`available_bytes`, or ``$LIGHTING_COMPARE_MEMORY_LIMIT``
    in GiB when set: :func:`memory_limit`). ``what`` names the command in the
    message; ``source`` says where an explicit limit came from (default
    ``--memory-limit``). Returns the estimate when it fits (or when no limit
    is known)."""
    bound, words = memory_limit(limit, source=source)
    if bound is not None and estimate.total > bound:
        name, size = estimate.largest()
        raise BudgetError(
            f"{what}: estimated {_gib(estimate.total)} for {estimate.subject}, "
            f"{name} {_gib(size)} of it, more than {words}"
        )
    return estimate
