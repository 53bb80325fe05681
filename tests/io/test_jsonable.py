"""compare.io.jsonable: the one JSON converter."""

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from compare.io.jsonable import to_jsonable


@dataclass
class _Point:
    x: float
    tags: tuple


class _WithDict:
    def to_dict(self):
        return {"value": np.float32(0.5), "nested": [np.int64(3), None]}


def test01_every_kind_of_value_becomes_plain_json():
    value = {
        1: _Point(np.float64(2.0), ("a", np.bool_(True))),
        "arr": np.arange(3),
        "obj": _WithDict(),
        "path": Path("/x/y.exr"),
        "nan": float("nan"),
        "inf": np.float32("inf"),
        "ninf": -math.inf,
        "none": None,
    }
    out = to_jsonable(value)
    assert out == {
        "1": {"x": 2.0, "tags": ["a", True]},
        "arr": [0, 1, 2],
        "obj": {"value": 0.5, "nested": [3, None]},
        "path": "/x/y.exr",
        "nan": "nan",
        "inf": "inf",
        "ninf": "-inf",
        "none": None,
    }
    assert json.loads(json.dumps(out, allow_nan=False)) == out  # strict JSON
    assert type(out["arr"][0]) is int and type(out["obj"]["value"]) is float
