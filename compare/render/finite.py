"""The last guard on a render: no NaN or inf leaves the render stage.

Every scene that validates is meant to render finite (the bounds at parse
time, :data:`compare.scene.schema.MAX_EMISSION`); a render that still holds a
non-finite value is refused as bad input (:class:`NonFiniteResult`, exit 2),
naming what held it and the scene-file field most likely responsible
(:func:`compare.scene.model.likely_culprit`). This module checks one
:class:`~compare.render.passes.Render`, so that every stage above it can use
the same check: ``validate`` on its R0 and Phong renders
(:mod:`compare.analysis.validation`), the pipeline's tasks on every render
they store and on whole comparisons (:mod:`compare.pipeline.tasks`), and
``render`` before it writes its EXR.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from typing import Any

import numpy as np

from compare.arrays import NonFiniteImage
from compare.scene.model import likely_culprit

__all__ = ["NonFiniteResult", "render_parts", "check_render", "many", "nonfinite_image_result"]


class NonFiniteResult(ValueError):
    """A render or metric came out NaN or inf: bad input (exit 2).

    ``doing``: what made it (``"rendering with phong"``); ``parts``:
    [(what, how many: "3 values", "1 pixel")]; ``culprit``: the field most
    likely responsible, in words."""

    bad_input = True

    def __init__(self, doing: str, parts: Iterable[tuple[str, str]], culprit: str) -> None:
        self.doing = doing
        self.parts = list(parts)
        self.culprit = culprit
        listed = ", ".join(f"{what} ({count})" for what, count in self.parts[:3])
        more = f" and {len(self.parts) - 3} more" if len(self.parts) > 3 else ""
        super().__init__(
            f"{doing} gave NaN or inf values: {listed}{more}; nothing was written "
            f"or cached from it. The field most likely responsible: {culprit}"
        )

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:  # from a worker: rebuilt from its fields
        return NonFiniteResult, (self.doing, self.parts, self.culprit)


def _count(array: Any) -> int:
    """Non-finite values of a float array (0 for anything else)."""
    if array is None:
        return 0
    a = np.asarray(array)
    if a.dtype.kind not in "fc":
        return 0
    return int(a.size - np.count_nonzero(np.isfinite(a)))


def many(count: int, noun: str) -> str:
    """``"1 pixel"``, ``"3 pixels"``."""
    return f"{count} {noun}" + ("" if count == 1 else "s")


def render_parts(render: Any, name: str) -> Iterator[tuple[str, str]]:
    """(what, count) of every array of a Render that holds a non-finite value:
    its image, first and second moments, batch means."""
    for what, array in (
        ("image", render.image),
        ("first moments", getattr(render, "m1_xyz", None)),
        ("second moments", getattr(render, "m2_xyz", None)),
        ("batch means", getattr(render, "batch_xyz", None)),
    ):
        count = _count(array)
        if count:
            yield f"{name} {what}", many(count, "value")


def check_render(render: Any, scene: Any, *, doing: str, name: str = "render") -> None:
    """Raise :class:`NonFiniteResult` if ``render`` (a
    :class:`~compare.render.passes.Render`) holds a NaN or inf, naming it
    ``name`` and the field of ``scene`` most likely responsible."""
    parts = list(render_parts(render, name))
    if parts:
        raise NonFiniteResult(doing, parts, likely_culprit(scene))


def nonfinite_image_result(
    exc: NonFiniteImage, scene: Any, *, doing: str, names: dict[str, str] | None = None
) -> NonFiniteResult:
    """The :class:`NonFiniteResult` for a computation's own refusal of a
    non-finite image (:class:`~compare.arrays.NonFiniteImage`), for a render
    no guard saw before (the Phong pass, which no cache stores). ``names``
    maps the computation's image names (``"test"``) to the user's words."""
    what = (names or {}).get(exc.name, exc.name)
    return NonFiniteResult(doing, [(what, many(exc.pixels, "pixel"))], likely_culprit(scene))
