"""The public Python API of lighting-compare, in one module.

Everything a script or a notebook needs; ``import compare.api`` is quick (the
numerical modules load on first use) and never imports Mitsuba. Paths are
relative to the working directory (the examples assume the repository root).

Load a scene (TOML, Mitsuba XML or OBJ), validated::

    import compare.api as lc
    scene = lc.load_scene("scenes/soft_shadows.toml")

Compare it: the Mitsuba reference ladder, the Phong variants, the metrics, the
attribution and the validation, as values (a
:class:`~compare.analysis.comparison.SceneComparison`; in Jupyter it shows as
the images and tables, ``c.to_dataframe()`` gives the metrics as a pandas
DataFrame)::

    c = lc.compare_scene(scene, quality="preview")    # or a path; see QUALITIES
    c.headline()["rmse"], c.attribution.step("area").rmse

Sweep one (or two) scene fields, each value a full comparison; the result has
one row of numbers per value (:class:`~compare.analysis.sweep.SweepResult`)::

    result = lc.sweep("scenes/glossy_spheres.toml",
                      {"materials.ball.shininess": [5, 50, 500]}, quality="preview")
    result = lc.sweep("scenes/soft_shadows.toml", "lights[0].shape.size=0.2:2.0:5")

Write the HTML report (one page per scene, an index, summary tables)::

    lc.build_report(["scenes/soft_shadows.toml"], out_dir="reports", quality="preview")

The quality presets (resolution and spp relative to the scene file)::

    lc.QUALITIES["tiny"]        # preview, final, tiny

Arguments are checked at the door, before any file is read or rendered, with
the command line's words: a ``quality`` that is not a preset's name is a
ValueError (``quality: found 'ultra', expected one of preview, final,
tiny``), one of the wrong type (None, a number) a TypeError; so is a
``cache`` that is not a :class:`~compare.render.cache.Cache` or None, a
``log`` that is not callable, a scene that is neither a Scene nor a path. A
scene file the format refuses is a :class:`compare.scene.SceneError`
(a ValueError) naming the file and the field.

:func:`load_scene`, :func:`compare_scene`, :func:`build_report` and
:data:`QUALITIES` are the project's own objects (``compare.api.compare_scene
is compare.analysis.comparison.compare_scene``, ``build_report`` is
:func:`compare.pipeline.build_report`); :func:`sweep` and :func:`sweep_specs`
are defined here, over :mod:`compare.analysis.sweep` and
:func:`compare.pipeline.run_sweep`.
"""

from __future__ import annotations

import importlib
import numbers
import os
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, Protocol

__all__ = ["load_scene", "compare_scene", "sweep", "sweep_specs", "build_report", "QUALITIES"]

if TYPE_CHECKING:  # for type checkers and IDEs; at run time these load on first use
    from compare.analysis.comparison import compare_scene
    from compare.analysis.quality import QUALITIES, Quality
    from compare.analysis.sweep import SweepResult, SweepSpec
    from compare.pipeline import build_report
    from compare.render.cache import Cache
    from compare.scene import LoadOptions, load_scene


class Executor(Protocol):
    """Where tasks run (:mod:`compare.pipeline.executors`): ``SerialExecutor``,
    ``DaskExecutor`` or anything with their ``in_process`` and ``map``."""

    in_process: bool

    def map(
        self, fn: Callable[..., Any], items: list[dict[str, Any]], labels: list[str], **kwargs: Any
    ) -> list[Any]: ...


#: The re-exported names and the modules they come from, imported on first
#: access (PEP 562) so that ``import compare.api`` stays light.
_LAZY = {
    "load_scene": "compare.scene",
    "compare_scene": "compare.analysis.comparison",
    "build_report": "compare.pipeline",
    "QUALITIES": "compare.analysis.quality",
}

#: The results of these carry a notebook display, which the report stage registers.
_DISPLAYED = ("compare_scene", "build_report")


def __getattr__(name: str) -> Any:
    # Looked up in its module each time (not cached here): ``compare.api.X`` is
    # always the module's current X, so that a test's monkeypatch of the real
    # function is seen, and undone, in both places.
    if name in _LAZY:
        if name in _DISPLAYED:
            importlib.import_module("compare.report.notebook")
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


def _spec_error(exc: ValueError) -> ValueError:
    """The sweep parser's message without the CLI's ``--set`` prefix."""
    text = str(exc)
    return ValueError("sweep: " + (text[len("--set: ") :] if text.startswith("--set: ") else text))


def _field_spec(field: object, values: object, *, geometric: bool) -> SweepSpec:
    """One :class:`~compare.analysis.sweep.SweepSpec` from a field path and values."""
    from compare.analysis.sweep import parse_sweep

    if not isinstance(field, str):
        raise TypeError(
            f"sweep: a field path is a string like 'lights[0].shape.size', found {field!r}"
        )
    if isinstance(values, str):
        text = values
    else:
        try:
            items = list(values)  # type: ignore[call-overload]
        except TypeError:
            raise TypeError(
                f"sweep: {field}: expected a list of numbers or a string "
                f"'START:STOP:COUNT' / 'V1,V2,...', found {values!r}"
            ) from None
        bad = [v for v in items if isinstance(v, bool) or not isinstance(v, numbers.Real)]
        if bad:
            raise TypeError(f"sweep: {field}: every value must be a number, found {bad[0]!r}")
        if not items:
            raise ValueError(f"sweep: {field}: no values")
        text = ",".join(repr(float(v)) for v in items)
    try:
        return parse_sweep(f"{field}={text}", log=geometric)
    except ValueError as exc:
        raise _spec_error(exc) from None


def sweep_specs(*specs: object, geometric: bool = False) -> list[SweepSpec]:
    """The :class:`~compare.analysis.sweep.SweepSpec` list that :func:`sweep` runs.

    Each of ``specs`` is one of

    - a mapping ``{field path: values}`` (one or two fields), ``values`` a
      sequence of numbers (``[5, 50, 500]``, ``numpy.linspace(...)``) or a
      string as the CLI's ``--set`` takes it (``"0.2:2.0:5"``, ``"5,50,500"``);
    - a string ``"FIELD=START:STOP:COUNT"`` or ``"FIELD=V1,V2,..."`` (the CLI's
      ``--set``);
    - a :class:`~compare.analysis.sweep.SweepSpec`, taken as it is.

    ``geometric``: ``START:STOP:COUNT`` ranges are spaced geometrically (the
    CLI's ``--log``; every value must then be > 0). Values become floats (an
    integer scene field gets them rounded, as from the CLI). One or two
    different fields in all; ValueError or TypeError, naming the field,
    otherwise (and for what ``--set`` refuses: a non-finite value, a COUNT
    out of range, a malformed field path).
    """
    from compare.analysis.sweep import SweepSpec, parse_sweep

    out = []
    for spec in specs:
        if isinstance(spec, SweepSpec):
            out.append(spec)
        elif isinstance(spec, str):
            try:
                out.append(parse_sweep(spec, log=geometric))
            except ValueError as exc:
                raise _spec_error(exc) from None
        elif hasattr(spec, "items"):
            out += [_field_spec(f, v, geometric=geometric) for f, v in spec.items()]
        else:
            raise TypeError(
                "sweep: a spec is a {field: values} mapping, a 'FIELD=...' string or "
                f"a SweepSpec, found {type(spec).__name__}"
            )
    if not 1 <= len(out) <= 2:
        raise ValueError(f"sweep: one or two fields to sweep, found {len(out)}")
    names = [s.field for s in out]
    if len(set(names)) != len(names):
        raise ValueError(f"sweep: field {names[0]} is given twice")
    return out


def sweep(
    scene: str | os.PathLike[str],
    *specs: object,
    quality: str | Quality = "preview",
    cache: Cache | None = None,
    log: Callable[[str], None] | None = None,
    options: LoadOptions | None = None,
    geometric: bool = False,
    executor: Executor | None = None,
    shared_cache: bool = False,
) -> SweepResult:
    """Compare a scene file at every value of one or two fields.

    ``scene``: the scene file's path (a sweep changes values of the file's own
    fields, so it reads the file; :attr:`Scene.path <compare.scene.Scene>` of a
    loaded scene). ``specs``: what to change, as :func:`sweep_specs` takes it::

        sweep("scenes/glossy_spheres.toml", {"materials.ball.shininess": [5, 50, 500]})
        sweep("scenes/soft_shadows.toml", "lights[0].shape.size=0.2:2.0:5", quality="tiny")

    ``quality``, ``cache``, ``log(line)``: as for :func:`compare_scene`;
    ``options``: :class:`compare.scene.LoadOptions` (``-D`` defines,
    ``--allow-outside``); ``geometric``: ranges spaced geometrically;
    ``executor``: where the points run (:func:`compare.pipeline.open_executor`;
    None: in this process); ``shared_cache``: the workers read and fill
    ``cache``'s folder themselves (:func:`compare.pipeline.run_tasks`).
    Returns :func:`compare.pipeline.run_sweep`'s
    :class:`~compare.analysis.sweep.SweepResult`: one row per value (its
    headline numbers, ``<step>_rmse``, ``<step>_energy``, ``total_rmse``).
    Raises :class:`compare.scene.SceneError` for a value the scene format
    refuses, before anything is rendered for it.
    """
    from compare.pipeline import run_sweep

    if not isinstance(scene, (str, os.PathLike)):
        raise TypeError(
            "sweep: pass the scene file's path (a sweep changes the file's fields), "
            f"found {type(scene).__name__}; a loaded Scene has it as scene.path"
        )
    built = sweep_specs(*specs, geometric=geometric)
    return run_sweep(
        scene,
        built[0] if len(built) == 1 else built,
        quality=quality,
        cache=cache,
        log=log,
        options=options,
        executor=executor,
        shared_cache=shared_cache,
    )
