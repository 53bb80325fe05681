"""Mitsuba's exception text as one line of a message: the one cleaner.

Mitsuba's loaders nest their reasons in prefixes that name its own source
(``[parser.cpp:444]``, ``[OBJMesh]``), the dictionary node and the plugin
being built; a user needs the reason. :func:`mitsuba_error_text` strips the
prefixes in :data:`NOISE` and joins the lines (an unreferenced property's
``  - float "radiuss": 1`` list included). Used by the scene checks
(:mod:`compare.scene.assets`: meshes, BSDFs) and the XML importer
(:mod:`compare.scene.import_xml`).
"""

from __future__ import annotations

import re

__all__ = ["NOISE", "mitsuba_error_text"]

#: What :func:`mitsuba_error_text` removes, in order.
NOISE = (
    re.compile(r"\[[\w.]+:\d+\]\s*"),  # [parser.cpp:444]
    re.compile(r'(?:At|While loading) dictionary node "[^"]*":\s*'),
    re.compile(r'failed to instantiate \w+ plugin of type "\w+":\s*'),
    re.compile(r'Error while loading (?:\w+ file "[^"]*"|[^:]*):\s*'),  # ... OBJ file "x.obj":
    re.compile(r"\[[A-Z]\w*\]\s*"),  # [PLYMesh]
)

_BULLET = re.compile(r"^-\s+")  # "  - float ..." list items


def mitsuba_error_text(exc: BaseException) -> str:
    """The reason in Mitsuba's exception ``exc``, one line, without its source
    locations, node and plugin prefixes or a closing ``!``/``.``; the
    exception's type name when nothing is left (or its text cannot be read)."""
    try:
        text = str(exc)
    except Exception:  # noqa: BLE001 - a message that is not text
        text = ""
    for noise in NOISE:
        text = noise.sub("", text)
    lines = [_BULLET.sub("", line.strip()) for line in text.splitlines()]
    return " ".join(line for line in lines if line).rstrip("!.") or type(exc).__name__
