"""Progress bars for long renders: one helper, so every stage looks alike."""

from __future__ import annotations

from contextlib import contextmanager

__all__ = ["progress"]


@contextmanager
def progress(total: int, label: str, *, enabled: bool = True, unit: str = "spp"):
    """Yield ``update(n)``; with ``enabled`` a tqdm bar on stderr (cleared when
    done), otherwise a no-op. The bar is closed however the block ends."""
    if not enabled:
        yield lambda n=1: None
        return
    from tqdm import tqdm  # noqa: PLC0415 - ~20 ms; every command's parser loads this module, only a shown bar needs tqdm

    bar = tqdm(total=total, desc=label, unit=unit, leave=False)
    try:
        yield bar.update
    finally:
        bar.close()
