"""Images rendered elsewhere, joined to a plan's tasks (``--test``, ``--external``).

An outside image becomes one more variant of a comparison
(:func:`compare.analysis.comparison.compare_scaled_scene`, ``external``). The
images travel in the task (:attr:`~compare.pipeline.tasks.SceneTask.external`)
as values, so every executor runs the same comparison. They are made on the
client, before any task runs: a file is read and checked against the task's
scene (its size at the plan's quality), a named renderer or a command renders
each task's scaled scene from its export (:class:`~compare.analysis.external.ExternalRenderer`).
A wrong image is an :class:`~compare.external.ExternalRendererError` (bad
input, exit 2), raised before any comparison starts.
"""

from __future__ import annotations

import contextlib
import re
from dataclasses import replace

from compare.analysis.external import RENDERERS, ExternalRenderer
from compare.external import check_external_image
from compare.external.command import read_image

__all__ = ["parse_test", "external_name", "with_external"]

#: A variant's name: what its key and files are made of.
NAME = re.compile(r"[A-Za-z0-9_-]{1,40}")


def parse_test(text: str) -> tuple[str, str]:
    """(name, file) of ``--test NAME=FILE``; ValueError with the option's words."""
    name, sep, file = text.partition("=")
    if not sep or not NAME.fullmatch(name) or not file:
        raise ValueError(
            f"--test: found {text!r}, expected NAME=FILE (NAME: letters, digits, _ or -)"
        )
    return name, file


def external_name(renderer: str) -> str:
    """The variant name of ``--external RENDERER``: its own name, or
    ``external`` for a command."""
    return renderer if renderer in RENDERERS else "external"


def with_external(
    plan,
    *,
    tests=(),
    renderer: str | None = None,
    timeout_s: float = 120.0,
    png_scale: float = 1.0,
):
    """``plan`` with each task's outside images: ``tests`` ((name, file), ...;
    one scene only) and ``renderer`` (rendered for every task). ValueError for
    a usage error; :class:`~compare.external.ExternalRendererError` for an
    image that is missing or wrong."""
    tests = list(tests)
    if tests and len(plan.tasks) != 1:
        raise ValueError("--test: give exactly one scene, the one the image was rendered from")
    names = [n for n, _ in tests] + ([external_name(renderer)] if renderer else [])
    if len(set(names)) != len(names):
        raise ValueError(f"--test / --external: a name given twice among {names}")
    tasks = []
    outside = ExternalRenderer(renderer, timeout_s=timeout_s) if renderer else None
    with outside or contextlib.nullcontext():
        for task in plan.tasks:
            cam = task.scene.camera
            images = [
                (
                    name,
                    check_external_image(
                        read_image(file, renderer=name, png_scale=png_scale),
                        cam.width,
                        cam.height,
                        renderer=name,
                        source=file,
                    ),
                )
                for name, file in tests
            ]
            if outside is not None:
                images.append((external_name(renderer), outside.render(task.scene)))
            tasks.append(replace(task, external=tuple(images)))
    return replace(plan, tasks=tasks)
