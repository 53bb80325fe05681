"""One way to turn an option's name into its value: quality presets, Phong options, rungs.

Each concept with named choices keeps them in one registry (a mapping from
name to value, as colour-science keeps its methods), and every caller that
takes a name, the command line, the Python API, the pipeline, resolves it
here, at the door, with the same message. Past the door only values travel.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TypeVar, overload

__all__ = ["resolve"]

T = TypeVar("T")


@overload
def resolve(
    registry: Mapping[str, T],
    value: object,
    *,
    what: str,
    kind: type | tuple[type, ...] | None = None,
) -> T: ...
@overload
def resolve(
    registry: tuple[str, ...],
    value: object,
    *,
    what: str,
    kind: type | tuple[type, ...] | None = None,
) -> str: ...
def resolve(
    registry: Mapping[str, T] | tuple[str, ...],
    value: object,
    *,
    what: str,
    kind: type | tuple[type, ...] | None = None,
) -> T | str:
    """The registry's value for ``value``: a name of ``registry`` (a mapping
    from names to values, or a tuple of names, each its own value), or
    (when ``kind`` is given) already a ``kind`` instance, returned as it is.

    Raises ValueError for an unknown name and TypeError for anything else,
    each naming ``what`` and the choices:

    >>> resolve({"a": 1, "b": 2}, "b", what="letter")
    2
    >>> resolve(("none", "hard"), "hard", what="shadows")
    'hard'
    >>> resolve({"a": 1, "b": 2}, "c", what="letter")
    Traceback (most recent call last):
    ...
    ValueError: letter: found 'c', expected one of a, b
    """
    if kind is not None and isinstance(value, kind):
        return value  # type: ignore[return-value]
    choices = ", ".join(registry)
    if isinstance(value, str):
        if value in registry:
            return registry[value] if isinstance(registry, Mapping) else value
        raise ValueError(f"{what}: found {value!r}, expected one of {choices}")
    raise TypeError(f"{what}: found {value!r} ({type(value).__name__}), expected one of {choices}")
