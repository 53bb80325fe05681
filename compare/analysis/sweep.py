"""Parameter sweeps: the comparison across a range of one scene parameter.

``--set FIELD=START:STOP:COUNT`` sets ``FIELD`` (a field path into the scene
file, as the error messages print them: ``lights[0].shape.size``,
``materials.ball.shininess``) to COUNT evenly spaced values from START to
STOP inclusive (``--set FIELD=V1,V2,V3`` lists values instead; ``--log``
spaces them geometrically). Every value gives a modified scene, validated
like a file, then the full comparison (ladder, Phong variants, attribution);
the table has one row per value: soft-shadow error against light size,
specular error against shininess.
"""

from __future__ import annotations

import copy
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from compare.analysis.attribution import STEPS
from compare.analysis.comparison import compare_scene
from compare.scene import SceneError, field_path, read_document

__all__ = ["SweepSpec", "parse_sweep", "sweep_values", "set_field", "SweepResult", "run_sweep",
           "STEP_KEYS", "MAX_POINTS", "point_scene",
           "sweep_estimate"]

#: The attribution steps, in the order of the tables: the registry's keys
#: (:data:`compare.analysis.attribution.STEPS`).
STEP_KEYS = tuple(step.key for step in STEPS)

#: The most values one sweep takes: each is a full comparison (ladder, Phong
#: pass, metrics), seconds to minutes apiece.
MAX_POINTS = 1000

_FORMS = "expected FIELD=START:STOP:COUNT or FIELD=V1,V2,..."


@dataclass(frozen=True)
class SweepSpec:
    """A field path and the values it takes."""

    field: str
    values: tuple


def _finite(text: str, what: str) -> float:
    """``text`` as a finite float; ValueError naming ``what`` (START, STOP, value 2)."""
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"--set: {what}: found {text.strip()!r}, expected a number") from None
    if not math.isfinite(value):
        raise ValueError(f"--set: {what}: found {text.strip()!r}, expected a finite number")
    return value


def _count(text: str) -> int:
    """COUNT as an integer from 2 to :data:`MAX_POINTS`, checked before any
    value is made (a COUNT of 10^9 must not allocate 10^9 values)."""
    bound = f"expected an integer from 2 to {MAX_POINTS} (each value is a full comparison)"
    try:
        count = int(text)
    except ValueError:
        raise ValueError(f"--set: COUNT: found {text.strip()!r}, {bound}") from None
    if not 2 <= count <= MAX_POINTS:
        raise ValueError(f"--set: COUNT: found {count}, {bound}")
    return count


def parse_sweep(text: str, *, log: bool = False) -> SweepSpec:
    """``"lights[0].shape.size=0.1:2.0:8"`` or ``"materials.m.shininess=5,50,500"``.

    START, STOP and every listed value must be finite numbers, COUNT an
    integer from 2 to :data:`MAX_POINTS` (a list holds at most as many
    values), and with ``log`` START and STOP > 0. Raises ValueError with one
    line naming ``--set`` and the part at fault; nothing is allocated for a
    COUNT out of range.
    """
    if "=" not in text:
        raise ValueError(f"--set: found {text!r}, {_FORMS}")
    field, spec = (part.strip() for part in text.split("=", 1))
    if not re.fullmatch(r"[A-Za-z_][\w]*(\[\d+\])*(\.[A-Za-z_][\w]*(\[\d+\])*)*", field):
        raise ValueError(f"--set: {field!r} is not a field path like lights[0].shape.size")
    if ":" in spec:
        parts = spec.split(":")
        if len(parts) != 3:
            raise ValueError(f"--set: found {spec!r}, expected START:STOP:COUNT (numbers, "
                             "COUNT >= 2) or a comma-separated list of numbers")
        start, stop = _finite(parts[0], "START"), _finite(parts[1], "STOP")
        count = _count(parts[2])
        if log and (start <= 0 or stop <= 0):
            raise ValueError(f"--set: --log needs START and STOP > 0 (geometric spacing), found "
                             f"START {start:g} and STOP {stop:g}")
        values = sweep_values(start, stop, count, log=log)
    else:
        if spec.count(",") + 1 > MAX_POINTS:
            raise ValueError(f"--set: found {spec.count(',') + 1} values, expected at most "
                             f"{MAX_POINTS} (each value is a full comparison)")
        items = spec.split(",")
        if not spec or any(not v.strip() for v in items):
            raise ValueError(f"--set: found {spec!r}, expected START:STOP:COUNT (numbers, "
                             "COUNT >= 2) or a comma-separated list of numbers")
        values = tuple(_finite(v, f"value {i}") for i, v in enumerate(items, start=1))
        if log and any(v <= 0 for v in values):
            raise ValueError("--set: --log needs every value > 0 (a logarithmic axis), found "
                             f"{min(values):g}")
    return SweepSpec(field, values)


def sweep_values(start: float, stop: float, count: int, *, log: bool = False) -> tuple:
    """COUNT values from START to STOP inclusive, evenly (or geometrically) spaced.

    START and STOP must be finite (and > 0 with ``log``), COUNT from 2 to
    :data:`MAX_POINTS`; ValueError with the specific reason otherwise."""
    if not (math.isfinite(start) and math.isfinite(stop)):
        raise ValueError(f"START and STOP must be finite, got {start} and {stop}")
    if not 2 <= count <= MAX_POINTS:
        raise ValueError(f"COUNT must be from 2 to {MAX_POINTS}, got {count}")
    if log:
        if start <= 0 or stop <= 0:
            raise ValueError("--log needs START and STOP > 0")
        return tuple(float(v) for v in np.geomspace(start, stop, count))
    return tuple(float(v) for v in np.linspace(start, stop, count))


def _tokens(field: str):
    out = []
    for token in field.split("."):
        name, _, rest = token.partition("[")
        out.append(name)
        out += [int(i) for i in re.findall(r"(\d+)\]", "[" + rest)] if rest else []
    return out


def set_field(data: dict, field: str, value) -> dict:
    """A deep copy of raw scene ``data`` with ``field`` set to ``value``.

    The field must exist already (a sweep changes a value, it does not add
    keys): a ``KeyError`` names the first missing part otherwise. An integer
    value replaces integer fields (width, spp) as int.
    """
    out = copy.deepcopy(data)
    parts = _tokens(field)
    node = out
    for i, part in enumerate(parts[:-1]):
        try:
            node = node[part]
        except (KeyError, IndexError, TypeError):
            raise KeyError(f"{field}: the scene has no field {field_path(parts[:i + 1])}") from None
    last = parts[-1]
    try:
        old = node[last]
    except (KeyError, IndexError, TypeError):
        raise KeyError(f"{field}: no such field in the scene file (a sweep changes an existing "
                       "value)") from None
    if isinstance(old, bool):
        raise KeyError(f"{field}: is a boolean, not a number")
    node[last] = int(round(value)) if isinstance(old, int) else value
    return out


@dataclass(frozen=True)
class SweepResult:
    """One row per value: the value and that comparison's headline numbers
    and attribution steps (RMSE and energy per step)."""

    scene: str
    field: str
    rows: tuple

    def to_dict(self) -> dict:
        return {"scene": self.scene, "field": self.field, "rows": list(self.rows)}


def _raw_scene(path: Path, options=None):
    """The scene document of file ``path`` (its raw data, any file format),
    once the file has passed :func:`compare.scene.load_scene` (a missing file
    or bad content: SceneError)."""
    document = read_document(path, options)
    document.parse()
    return document


def point_scene(document, path: Path, field: str, value):
    """The scene of one sweep point: the scene ``document`` (from ``path``)
    with ``field`` set to ``value``, validated like a file; SceneError naming
    the field and value otherwise."""
    try:
        changed = set_field(document.data, field, value)
    except KeyError as exc:
        raise SceneError(path, [str(exc.args[0])]) from None
    try:
        return document.parse(changed)
    except SceneError as exc:
        raise SceneError(path, [f"with {field} = {value:g}: {p}" for p in exc.problems]) \
            from None


def sweep_estimate(path, spec: SweepSpec, *, quality="preview", options=None):
    """The estimated peak memory of :func:`run_sweep` (a
    :class:`compare.analysis.budget.Estimate`, bytes), from the points at the
    smallest and the largest value: a swept number changes the memory of a
    comparison, if at all, monotonically (resolution, spp), and the sweep
    keeps only one row of numbers per point. Raises SceneError for a value
    the scene format refuses, before any rendering."""
    from compare.analysis.budget import estimate_comparison_bytes, estimate_sweep_bytes

    path = Path(path)
    data = _raw_scene(path, options)
    ends = dict.fromkeys((min(spec.values), max(spec.values)))
    estimates = {v: estimate_comparison_bytes(point_scene(data, path, spec.field, v), quality)
                 for v in ends}
    return estimate_sweep_bytes(estimates, points=len(spec.values), field=spec.field)


def run_sweep(path, spec: SweepSpec, *, quality="preview", cache=None, log=None,
              options=None) -> SweepResult:
    """Compare the scene at every value of ``spec``; raises SceneError for a
    value the scene format refuses (the message names field and value).
    Only each point's row of numbers is kept, never its comparison."""
    path = Path(path)
    data = _raw_scene(path, options)
    rows = []
    for value in spec.values:
        scene = point_scene(data, path, spec.field, value)
        if log:
            log(f"[{scene.name}] {spec.field} = {value:g}")
        c = compare_scene(scene, quality=quality, cache=cache, log=log)
        row = {"value": value, **c.headline()}
        for step in c.attribution.steps:
            row[f"{step.key}_rmse"] = step.rmse
            row[f"{step.key}_energy"] = step.energy
        row["total_rmse"] = c.attribution.total_rmse
        row["total_energy"] = c.attribution.total_energy
        rows.append(row)
        del c
    return SweepResult(path.stem, spec.field, tuple(rows))
