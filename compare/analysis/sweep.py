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
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from compare.analysis.comparison import compare_scene
from compare.scene import SceneError, field_path, parse_scene

__all__ = ["SweepSpec", "parse_sweep", "sweep_values", "set_field", "SweepResult", "run_sweep",
           "format_sweep", "plot_sweep", "STEP_KEYS"]

#: The attribution steps, in the order of the tables.
STEP_KEYS = ("model", "area", "indirect", "material", "ambient")


@dataclass(frozen=True)
class SweepSpec:
    """A field path and the values it takes."""

    field: str
    values: tuple


def parse_sweep(text: str, *, log: bool = False) -> SweepSpec:
    """``"lights[0].shape.size=0.1:2.0:8"`` or ``"materials.m.shininess=5,50,500"``."""
    if "=" not in text:
        raise ValueError(f"--set: found {text!r}, expected FIELD=START:STOP:COUNT or FIELD=V1,V2,...")
    field, spec = (part.strip() for part in text.split("=", 1))
    if not re.fullmatch(r"[A-Za-z_][\w]*(\[\d+\])*(\.[A-Za-z_][\w]*(\[\d+\])*)*", field):
        raise ValueError(f"--set: {field!r} is not a field path like lights[0].shape.size")
    try:
        if ":" in spec:
            start, stop, count = spec.split(":")
            values = sweep_values(float(start), float(stop), int(count), log=log)
        else:
            values = tuple(float(v) for v in spec.split(","))
    except ValueError:
        raise ValueError(f"--set: found {spec!r}, expected START:STOP:COUNT (numbers, COUNT >= 2) "
                         "or a comma-separated list of numbers") from None
    if not values:
        raise ValueError("--set: no values")
    return SweepSpec(field, values)


def sweep_values(start: float, stop: float, count: int, *, log: bool = False) -> tuple:
    """COUNT values from START to STOP inclusive, evenly (or geometrically) spaced."""
    if count < 2:
        raise ValueError(f"COUNT must be >= 2, got {count}")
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


def run_sweep(path, spec: SweepSpec, *, quality="preview", cache=None, log=None) -> SweepResult:
    """Compare the scene at every value of ``spec``; raises SceneError for a
    value the scene format refuses (the message names field and value)."""
    path = Path(path)
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    rows = []
    for value in spec.values:
        try:
            changed = set_field(data, spec.field, value)
        except KeyError as exc:
            raise SceneError(path, [str(exc.args[0])]) from None
        try:
            scene = parse_scene(changed, path=path)
        except SceneError as exc:
            raise SceneError(path, [f"with {spec.field} = {value:g}: {p}" for p in exc.problems]) \
                from None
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
    return SweepResult(path.stem, spec.field, tuple(rows))


def format_sweep(result: SweepResult) -> str:
    """A text table: value, total RMSE, and RMSE of each attribution step."""
    keys = STEP_KEYS
    head = f"{result.field:>24} {'total':>9} " + " ".join(f"{k:>9}" for k in keys)
    lines = [f"sweep of {result.scene}: RMSE (W m^-2 sr^-1) of the classic Phong image vs R3, "
             "and of each attribution step", head, "-" * len(head)]
    for row in result.rows:
        lines.append(f"{row['value']:>24.4g} {row['total_rmse']:>9.4f} "
                     + " ".join(f"{row[k + '_rmse']:>9.4f}" for k in keys))
    return "\n".join(lines)


def plot_sweep(result: SweepResult, path, *, logx: bool = False):
    """Line plot of the total and per-step RMSE against the swept value (PNG)."""
    from compare.report.plots import sweep_lines

    rows = [{"value": r["value"], "total": r["total_rmse"],
             **{k: r[f"{k}_rmse"] for k in STEP_KEYS}} for r in result.rows]
    return sweep_lines(rows, path, xlabel=result.field, ylabel="RMSE (W m^-2 sr^-1)",
                       title=f"{result.scene}: classic Phong vs R3, by attribution step",
                       logx=logx)
