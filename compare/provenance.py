"""Where a number came from: the versions and the machine, in one place.

Every result that leaves the program (EXR metadata, the comparison's
provenance, the report, the cache key) records :func:`versions`;
:func:`machine` says what it ran on. Asking sets Mitsuba up (the variant is
part of the answer).
"""

from __future__ import annotations

import platform

import numpy as np

from compare import __version__, backend

__all__ = ["versions", "machine"]


def versions() -> dict:
    """{"lighting-compare", "mitsuba", "drjit", "numpy": version strings, "variant": name}."""
    backend.mitsuba()
    import drjit  # noqa: PLC0415 - drjit loads only after backend.mitsuba() has set libLLVM's path
    import mitsuba  # noqa: PLC0415 - mitsuba loads only after backend.mitsuba() has set libLLVM's path and the variant

    return {
        "lighting-compare": __version__,
        "mitsuba": mitsuba.__version__,
        "drjit": drjit.__version__,
        "numpy": np.__version__,
        "variant": backend.current().variant,
    }


def machine() -> str:
    """One line: processor architecture, operating system, Python version."""
    return (
        f"{platform.machine()}, {platform.system()} {platform.release()}, "
        f"Python {platform.python_version()}"
    )
