"""The one module that chooses and sets the Mitsuba variant.

Order of preference (docs/design.md#mitsuba-variants): ``cuda_ad_rgb`` where a CUDA GPU works,
``llvm_ad_rgb`` where a compatible libLLVM is found, else ``scalar_rgb``,
which path-traces about 3x slower and has no vector ray queries, so the Phong
renderer refuses it (:func:`require_vectorized`). ``LIGHTING_COMPARE_VARIANT``
forces a variant.

Every other module gets Mitsuba through :func:`mitsuba`; nobody else calls
``mi.set_variant``.
"""

from __future__ import annotations

import contextlib
import os
import sys
import warnings
from dataclasses import dataclass

from compare import llvm

__all__ = [
    "VARIANT_ENV",
    "VariantRequestError",
    "SPECTRAL_VARIANTS",
    "spectral",
    "PREFERENCE",
    "VariantChoice",
    "BackendError",
    "choose_variant",
    "mitsuba",
    "current",
    "require_vectorized",
    "doctor_report",
    "register_plugin",
]

VARIANT_ENV = "LIGHTING_COMPARE_VARIANT"
PREFERENCE = ("cuda_ad_rgb", "llvm_ad_rgb", "scalar_rgb")


class BackendError(RuntimeError):
    """Mitsuba cannot be set up as the project needs (message says how to fix)."""


class VariantRequestError(BackendError):
    """:data:`VARIANT_ENV` names a variant this Mitsuba build does not have:
    the user's input (exit 2 on the command line), not the machine's fault."""

    bad_input = True


@dataclass(frozen=True)
class VariantChoice:
    variant: str
    reason: str
    llvm: llvm.LLVMChoice | None = None
    cuda: bool = False

    @property
    def vectorized(self) -> bool:
        return not self.variant.startswith("scalar")


def choose_variant(*, cuda: bool, llvm_ok: bool, available, requested: str | None = None):
    """Pure choice of a variant name and the reason for it.

    ``cuda`` / ``llvm_ok``: whether Dr.Jit's CUDA / LLVM backends work;
    ``available``: Mitsuba's compiled variants; ``requested``: a forced name.
    Returns ``(variant, reason)``; raises :class:`BackendError` if nothing fits.
    """
    available = list(available)
    if requested:
        if requested not in available:
            raise VariantRequestError(
                f"{VARIANT_ENV}={requested!r} is not a variant of this Mitsuba build "
                f"(available: {', '.join(available)})"
            )
        if requested.startswith("cuda") and not cuda:
            raise BackendError(f"{VARIANT_ENV}={requested!r} but no working CUDA GPU was found")
        if requested.startswith("llvm") and not llvm_ok:
            raise BackendError(
                f"{VARIANT_ENV}={requested!r} but no compatible libLLVM was found.\n"
                + llvm.install_hint()
            )
        return requested, f"forced by {VARIANT_ENV}"
    if cuda and "cuda_ad_rgb" in available:
        return "cuda_ad_rgb", "a CUDA GPU works"
    if llvm_ok and "llvm_ad_rgb" in available:
        why = "no working CUDA GPU" if not cuda else "cuda_ad_rgb not in this build"
        return "llvm_ad_rgb", f"{why}; a compatible libLLVM was found"
    if "scalar_rgb" in available:
        return "scalar_rgb", (
            "neither a CUDA GPU nor a compatible libLLVM: falling back to the "
            "scalar variant (path tracing ~3x slower, no Phong renderer)"
        )
    raise BackendError("this Mitsuba build has none of " + ", ".join(PREFERENCE))


_STATE: dict = {}


def mitsuba():
    """Import Mitsuba with the chosen variant set, once; returns the module."""
    if "mi" in _STATE:
        return _STATE["mi"]
    llvm_choice = llvm.configure()
    try:
        import drjit as dr  # noqa: PLC0415 - only after llvm.configure() has set libLLVM's path
        import mitsuba as mi  # noqa: PLC0415 - the same: Dr.Jit loads libLLVM as it is imported
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise BackendError(
            f"cannot import Mitsuba / Dr.Jit ({exc}); run the README's set-up"
        ) from exc
    cuda = bool(dr.has_backend(dr.JitBackend.CUDA))
    llvm_ok = bool(dr.has_backend(dr.JitBackend.LLVM))
    variant, reason = choose_variant(
        cuda=cuda,
        llvm_ok=llvm_ok,
        available=mi.variants(),
        requested=os.environ.get(VARIANT_ENV) or None,
    )
    mi.set_variant(variant)
    if variant.startswith("scalar"):
        warnings.warn(f"Mitsuba runs in scalar_rgb: {reason}.\n{llvm.install_hint()}", stacklevel=2)
    _STATE["mi"] = mi
    _STATE["choice"] = VariantChoice(variant, reason, llvm_choice, cuda)
    return mi


#: The spectral variant of each RGB variant (rung R4, :func:`spectral`).
SPECTRAL_VARIANTS = {
    "llvm_ad_rgb": "llvm_ad_spectral",
    "cuda_ad_rgb": "cuda_ad_spectral",
    "scalar_rgb": "scalar_spectral",
}


@contextlib.contextmanager
def spectral():
    """Run a block in the spectral variant of the variant in force (rung R4:
    Mitsuba renders spectra themselves, then develops the film to the same
    linear Rec.709 as the RGB variants), and set the RGB variant back after
    it, however the block ends. Mitsuba objects made inside belong to the
    spectral variant: make them and call Python-side Mitsuba functions on
    them there; their own C++ methods (an integrator's ``render`` of a scene
    made with it) run from any variant, which is how rung R4 renders without
    a switch of variant per render (each switch costs about 0.09 s: Mitsuba
    reloads its Python integrators; :meth:`compare.render.ladder.Compiles.spectral`).
    Yields the Mitsuba module."""
    mi = mitsuba()
    rgb = mi.variant()
    target = SPECTRAL_VARIANTS.get(rgb)
    if target is None or target not in mi.variants():
        raise BackendError(
            f"rung R4 needs Mitsuba's {target or 'spectral'} variant, which this "
            f"Mitsuba build does not have (variants: {', '.join(mi.variants())})"
        )
    mi.set_variant(target)
    try:
        yield mi
    finally:
        mi.set_variant(rgb)


def register_plugin(kind: str, name: str, factory) -> str:
    """Register the project's Python plugin ``name`` with Mitsuba once per process
    (``kind``: ``"bsdf"`` or ``"integrator"``; ``factory(props)`` makes one);
    returns ``name``. Mitsuba's plugins are per variant: this module sets it."""
    key = ("plugin", kind, name)
    if key not in _STATE:
        mi = mitsuba()
        {"bsdf": mi.register_bsdf, "integrator": mi.register_integrator}[kind](name, factory)
        _STATE[key] = True
    return name


def current() -> VariantChoice:
    """The variant choice in force (sets Mitsuba up if needed)."""
    mitsuba()
    return _STATE["choice"]


def require_vectorized(what: str):
    """Stop with a clear message when ``what`` needs a vectorised variant."""
    choice = current()
    if not choice.vectorized:
        raise BackendError(
            f"{what} needs a vectorised Mitsuba variant (llvm_ad_rgb or cuda_ad_rgb), but "
            f"{choice.variant} is in use: {choice.reason}.\n{llvm.install_hint()}"
        )
    return _STATE["mi"]


def doctor_report() -> list[tuple[str, str]]:
    """(item, value and why) rows for ``lighting-compare doctor``."""
    import numpy as np  # noqa: PLC0415 - doctor only; this module stays light for every command's start

    choice = current()
    mi = _STATE["mi"]
    import drjit as dr  # noqa: PLC0415 - after current() has set libLLVM's path

    ll = choice.llvm
    rows = [
        ("variant", f"{choice.variant} ({choice.reason})"),
        ("CUDA", "working GPU found" if choice.cuda else "no working CUDA GPU"),
        (
            "libLLVM",
            f"{ll.path} ({ll.reason})"
            if ll and ll.path
            else f"none ({ll.reason if ll else 'not searched'})",
        ),
        ("libLLVM version", str(ll.major) if ll and ll.major else "unknown"),
    ]
    if ll and ll.rejected:
        rows.append(("libLLVM skipped", "; ".join(ll.rejected)))
    rows += [
        ("Mitsuba", mi.__version__),
        ("Dr.Jit", dr.__version__),
        ("numpy", np.__version__),
        ("Python", sys.version.split()[0]),
    ]
    return rows
