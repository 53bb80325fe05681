"""Parameter sweeps: the comparison across a range of one or two scene parameters.

``--set FIELD=START:STOP:COUNT`` sets ``FIELD`` (a field path into the scene
file, as the error messages print them: ``lights[0].shape.size``,
``materials.ball.shininess``) to COUNT evenly spaced values from START to
STOP inclusive (``--set FIELD=V1,V2,V3`` lists values instead; ``--log``
spaces them geometrically). Every value gives a modified scene, validated
like a file, then the full comparison (ladder, Phong variants, attribution);
the table has one row per value: soft-shadow error against light size,
specular error against shininess.

Two ``--set`` make a grid: every (a, b) combination, the first field slowest
(:func:`sweep_grid`), one row per point. This module holds what a sweep
means (the specs, the grid, each point's scene, its row of numbers, the
result); :func:`compare.pipeline.run_sweep` runs the points, as tasks on an
executor like every other comparison, and keeps only each point's row
(:func:`sweep_row`).
"""

from __future__ import annotations

import copy
import csv
import io
import itertools
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from compare.analysis import budget
from compare.analysis.attribution import ALL_STEPS, STEPS
from compare.io.atomic import atomic_write_text
from compare.scene import SceneError, field_path, read_document

__all__ = [
    "SweepSpec",
    "parse_sweep",
    "sweep_values",
    "set_field",
    "SweepResult",
    "STEP_KEYS",
    "step_keys",
    "MAX_POINTS",
    "MAX_FIELDS",
    "MAX_GRID_POINTS",
    "point_scene",
    "point_scene_at",
    "sweep_row",
    "sweep_grid",
    "sweep_estimate",
    "read_sweep_document",
    "spec_list",
    "point_label",
]

#: The attribution steps, in the order of the tables: the registry's keys
#: (:data:`compare.analysis.attribution.STEPS`).
STEP_KEYS = tuple(step.key for step in STEPS)


def step_keys(rows) -> tuple:
    """The attribution steps that sweep ``rows`` carry (``<key>_rmse``), in
    table order: :data:`STEP_KEYS`, and the import step where the scene's
    reference is an imported file's own render (rung RF)."""
    return tuple(
        s.key for s in ALL_STEPS if s.key in STEP_KEYS or any(f"{s.key}_rmse" in r for r in rows)
    )


#: The most values one sweep takes: each is a full comparison (ladder, Phong
#: pass, metrics), seconds to minutes apiece.
MAX_POINTS = 1000

#: The most fields one sweep varies at once: a line (1) or a grid (2).
MAX_FIELDS = 2

#: The most points of a grid (the product of the fields' value counts).
MAX_GRID_POINTS = MAX_POINTS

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
            raise ValueError(
                f"--set: found {spec!r}, expected START:STOP:COUNT (numbers, "
                "COUNT >= 2) or a comma-separated list of numbers"
            )
        start, stop = _finite(parts[0], "START"), _finite(parts[1], "STOP")
        count = _count(parts[2])
        if log and (start <= 0 or stop <= 0):
            raise ValueError(
                f"--set: --log needs START and STOP > 0 (geometric spacing), found "
                f"START {start:g} and STOP {stop:g}"
            )
        values = sweep_values(start, stop, count, log=log)
    else:
        if spec.count(",") + 1 > MAX_POINTS:
            raise ValueError(
                f"--set: found {spec.count(',') + 1} values, expected at most "
                f"{MAX_POINTS} (each value is a full comparison)"
            )
        items = spec.split(",")
        if not spec or any(not v.strip() for v in items):
            raise ValueError(
                f"--set: found {spec!r}, expected START:STOP:COUNT (numbers, "
                "COUNT >= 2) or a comma-separated list of numbers"
            )
        values = tuple(_finite(v, f"value {i}") for i, v in enumerate(items, start=1))
        if log and any(v <= 0 for v in values):
            raise ValueError(
                f"--set: --log needs every value > 0 (a logarithmic axis), found {min(values):g}"
            )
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
            raise KeyError(
                f"{field}: the scene has no field {field_path(parts[: i + 1])}"
            ) from None
    last = parts[-1]
    try:
        old = node[last]
    except (KeyError, IndexError, TypeError):
        raise KeyError(
            f"{field}: no such field in the scene file (a sweep changes an existing value)"
        ) from None
    if isinstance(old, bool):
        raise KeyError(f"{field}: is a boolean, not a number")
    node[last] = int(round(value)) if isinstance(old, int) else value
    return out


def spec_list(specs) -> tuple:
    """``specs`` (one :class:`SweepSpec` or a sequence of one or two) as a
    tuple of specs; ValueError, one line naming ``--set``, otherwise."""
    if isinstance(specs, SweepSpec):
        return (specs,)
    try:
        specs = tuple(specs)
    except TypeError:
        raise ValueError(
            f"--set: expected a SweepSpec or a sequence of 1 or 2, found {type(specs).__name__}"
        ) from None
    if not all(isinstance(s, SweepSpec) for s in specs):
        raise ValueError(
            "--set: expected SweepSpec values (parse_sweep's), found "
            + ", ".join(sorted({type(s).__name__ for s in specs if not isinstance(s, SweepSpec)}))
        )
    if not 1 <= len(specs) <= MAX_FIELDS:
        names = ", ".join(s.field for s in specs)
        raise ValueError(
            f"--set: found {len(specs)} fields{f' ({names})' if names else ''}, "
            f"expected 1 or {MAX_FIELDS} (a line or a grid of sweep points)"
        )
    fields = [s.field for s in specs]
    if len(set(fields)) != len(fields):
        raise ValueError(f"--set: found {fields[0]} twice, expected each field at most once")
    return specs


def sweep_grid(specs) -> list:
    """The sweep points of ``specs`` (one :class:`SweepSpec` or a sequence of
    one or two): a list of assignments ``((field, value), ...)``, the
    Cartesian product of the values, the first field slowest. ValueError
    (one line naming ``--set``) for no spec, more than :data:`MAX_FIELDS`,
    a field twice, or more than :data:`MAX_GRID_POINTS` points in all;
    nothing is allocated for a grid out of range."""
    specs = spec_list(specs)
    points = math.prod(len(s.values) for s in specs)
    if points > MAX_GRID_POINTS:
        sizes = " x ".join(str(len(s.values)) for s in specs)
        raise ValueError(
            f"--set: found a grid of {sizes} = {points} points, expected at most "
            f"{MAX_GRID_POINTS} (each point is a full comparison)"
        )
    return [
        tuple(zip((s.field for s in specs), values))
        for values in itertools.product(*(s.values for s in specs))
    ]


def point_label(assignments) -> str:
    """``"lights[0].shape.size = 0.4, materials.ball.shininess = 5"``."""
    return ", ".join(f"{field} = {value:g}" for field, value in assignments)


def point_scene_at(document, path: Path, assignments):
    """The scene of one sweep point: the scene ``document`` (a
    :class:`compare.scene.SceneDocument`, from ``path``) with every
    ``(field, value)`` of ``assignments`` set, validated like a file;
    SceneError naming the fields and values otherwise."""
    data = document.data
    try:
        for field, value in assignments:
            data = set_field(data, field, value)
    except KeyError as exc:
        raise SceneError(path, [str(exc.args[0])]) from None
    try:
        return document.parse(data)
    except SceneError as exc:
        raise SceneError(
            path, [f"with {point_label(assignments)}: {p}" for p in exc.problems]
        ) from None


def point_scene(document, path: Path, field: str, value):
    """The scene of one point of a sweep of one field: :func:`point_scene_at`
    with ``((field, value),)``."""
    return point_scene_at(document, path, ((field, value),))


def _plain(value):
    """A numpy scalar as the Python number it holds; anything else unchanged."""
    return value.item() if isinstance(value, np.generic) else value


#: Headline keys that a sweep row (and its CSV) names otherwise.
_HEADLINE_COLUMNS = {"largest_step_share": "largest_step_share_of_error"}


def sweep_row(comparison, assignments: tuple) -> dict:
    """The row of one sweep point: a dict of plain Python values, one column
    per assigned field (its value), the comparison's headline numbers
    (:meth:`SceneComparison.headline`: the largest effect by its criterion,
    ``largest_step_reduction`` the fraction of the total MSE its modelling
    would remove, and its signed share of the error <d, e> / <e, e> as
    ``largest_step_share_of_error``, the summaries' name, so that it cannot
    be read as the old share of the summed step MSE), ``<key>_rmse`` and
    ``<key>_energy`` of every attribution step (:data:`STEP_KEYS`),
    ``total_rmse`` and ``total_energy``."""
    row = {str(f): v for f, v in assignments}
    row.update({_HEADLINE_COLUMNS.get(k, k): _plain(v) for k, v in comparison.headline().items()})
    for step in comparison.attribution.steps:
        row[f"{step.key}_rmse"] = _plain(step.rmse)
        row[f"{step.key}_energy"] = _plain(step.energy)
    row["total_rmse"] = _plain(comparison.attribution.total_rmse)
    row["total_energy"] = _plain(comparison.attribution.total_energy)
    return row


def _is_number(value) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)


def _csv_number(value) -> str:
    if value is None:
        return ""
    value = _plain(value)
    return repr(float(value)) if isinstance(value, float) else str(value)


@dataclass(frozen=True)
class SweepResult:
    """One row per sweep point, in sweep order (the first field slowest):
    the point's values and that comparison's headline numbers and
    attribution steps (RMSE and energy per step).

    ``fields``: the one or two swept field paths (``field`` is the first,
    for the one-field code); ``values``: the values of each field, in sweep
    order (default: each field's distinct values in the rows, in first-seen
    order). A row has a column per field; a one-field sweep's rows also have
    ``value`` (the field's value), first, as before."""

    scene: str
    field: str
    rows: tuple
    fields: tuple = ()
    values: tuple = ()

    def __post_init__(self):
        fields = tuple(self.fields) or (self.field,)
        if fields[0] != self.field:
            raise ValueError(
                f"SweepResult: field {self.field!r} is not the first of fields {fields!r}"
            )
        object.__setattr__(self, "fields", fields)
        object.__setattr__(self, "rows", tuple(self.rows))
        if self.values:
            values = tuple(tuple(v) for v in self.values)
        else:
            values = tuple(
                tuple(
                    dict.fromkeys(
                        r.get(f, r.get("value")) if len(fields) == 1 else r[f] for r in self.rows
                    )
                )
                for f in fields
            )
        if len(values) != len(fields):
            raise ValueError(f"SweepResult: {len(values)} value lists for {len(fields)} fields")
        object.__setattr__(self, "values", values)

    @property
    def shape(self) -> tuple:
        """The number of values of each field: ``(n,)`` or ``(n1, n2)``."""
        return tuple(len(v) for v in self.values)

    def to_dict(self) -> dict:
        return {
            "scene": self.scene,
            "field": self.field,
            "fields": list(self.fields),
            "rows": list(self.rows),
        }

    def numeric_columns(self) -> list:
        """The columns of the rows, other than the fields (and ``value``), whose
        every entry is a number or None (undefined), in first-seen order."""
        skip = set(self.fields) | {"value"}
        keys = [k for k in dict.fromkeys(k for r in self.rows for k in r) if k not in skip]
        return [k for k in keys if all(r.get(k) is None or _is_number(r.get(k)) for r in self.rows)]

    def to_csv(self, path) -> Path:
        """Write every point as a CSV row (atomically): one column per field,
        then every numeric column (:meth:`numeric_columns`; an undefined value
        is an empty cell, floats are written exactly). Returns the path."""
        columns = self.numeric_columns()
        out = io.StringIO()
        writer = csv.writer(out, lineterminator="\n")
        writer.writerow(list(self.fields) + columns)
        for r in self.rows:
            writer.writerow(
                [_csv_number(r.get(f, r.get("value"))) for f in self.fields]
                + [_csv_number(r.get(k)) for k in columns]
            )
        return atomic_write_text(path, out.getvalue())

    # ``_repr_html_`` and ``to_dataframe`` are registered by compare.report.notebook.


def read_sweep_document(path: Path, options=None):
    """The scene document of file ``path`` (its raw data, any file format),
    once the file has passed :func:`compare.scene.load_scene` (a missing file
    or bad content: SceneError)."""
    document = read_document(path, options)
    document.parse()
    return document


def sweep_estimate(path, specs, *, quality="preview", options=None):
    """The estimated peak memory of :func:`run_sweep` (a
    :class:`compare.analysis.budget.Estimate`, bytes), from the points at the
    smallest and the largest value of each field (the corners of a grid): a
    swept number changes the memory of a comparison, if at all,
    monotonically (resolution, spp), and the sweep keeps only one row of
    numbers per point. ``specs``: as :func:`run_sweep`'s (ValueError
    likewise). Raises SceneError for a corner the scene format refuses,
    before any rendering."""
    specs = spec_list(specs)
    sweep_grid(specs)  # the grid's bounds, before any file is read
    path = Path(path)
    document = read_sweep_document(path, options)
    if len(specs) == 1:
        spec = specs[0]
        ends = dict.fromkeys((min(spec.values), max(spec.values)))
        estimates = {
            v: budget.estimate_comparison_bytes(point_scene(document, path, spec.field, v), quality)
            for v in ends
        }
        return budget.estimate_sweep_bytes(estimates, points=len(spec.values), field=spec.field)
    corners = sweep_grid(
        [SweepSpec(s.field, tuple(dict.fromkeys((min(s.values), max(s.values))))) for s in specs]
    )
    estimates = {
        a: budget.estimate_comparison_bytes(point_scene_at(document, path, a), quality)
        for a in corners
    }
    worst_at, worst = max(estimates.items(), key=lambda kv: kv[1].total)
    sizes = " x ".join(str(len(s.values)) for s in specs)
    points = math.prod(len(s.values) for s in specs)
    fields = " and ".join(s.field for s in specs)
    return budget.Estimate(
        f"{points} points ({sizes}) of {fields}, at most at "
        f"{point_label(worst_at)}: {worst.subject}",
        dict(worst.parts),
    )
