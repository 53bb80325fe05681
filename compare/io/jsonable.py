"""Values that a JSON-encoded file attribute stores and reads back as themselves."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import numpy as np

__all__ = ["as_metadata"]


def as_metadata(obj):
    """A copy of ``obj`` that :func:`compare.io.exr.write_exr` stores and reads back as itself:
    dataclasses as dicts, tuples as lists, numpy scalars as Python numbers,
    dict keys as str, anything else as its ``str``."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: as_metadata(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, Mapping):
        return {str(k): as_metadata(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [as_metadata(v) for v in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    if obj is None or isinstance(obj, (str, bool, int, float)):
        return obj
    return str(obj)
