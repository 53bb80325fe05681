"""The one converter of the project's values to JSON: results, metadata, settings.

Everything that leaves the program as JSON (``--json`` output, summary.json,
comparison.json, EXR metadata, the cache's records) goes through
:func:`to_jsonable`, so that a value reads back the same way wherever it was
written.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

import numpy as np

__all__ = ["to_jsonable"]


def to_jsonable(obj):
    """A plain JSON-able copy of ``obj``.

    Objects with a ``to_dict`` method are converted with it; other dataclasses
    field by field; mappings with ``str`` keys; lists and tuples as lists;
    numpy arrays as nested lists and numpy scalars as Python numbers;
    non-finite floats as the strings ``"nan"``, ``"inf"``, ``"-inf"`` (JSON has
    no such numbers); None, str, bool, int and float as themselves; anything
    else (a path, say) as its ``str``.
    """
    if hasattr(obj, "to_dict") and callable(obj.to_dict):
        return to_jsonable(obj.to_dict())
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_jsonable(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, Mapping):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if obj is None or isinstance(obj, str):
        return obj
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        x = float(obj)
        if math.isnan(x):
            return "nan"
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        return x
    return str(obj)
