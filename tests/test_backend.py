"""The variant choice: pure logic, then the live set-up on this machine."""

import pytest

from compare import backend
from compare.backend import BackendError, choose_variant

ALL = ["scalar_rgb", "llvm_ad_rgb", "cuda_ad_rgb"]


def test01_prefers_cuda_then_llvm_then_scalar():
    assert choose_variant(cuda=True, llvm_ok=True, available=ALL)[0] == "cuda_ad_rgb"
    assert choose_variant(cuda=False, llvm_ok=True, available=ALL)[0] == "llvm_ad_rgb"
    variant, reason = choose_variant(cuda=False, llvm_ok=False, available=ALL)
    assert variant == "scalar_rgb" and "slower" in reason


def test02_forced_variant():
    assert choose_variant(cuda=False, llvm_ok=True, available=ALL, requested="scalar_rgb") == (
        "scalar_rgb",
        f"forced by {backend.VARIANT_ENV}",
    )
    with pytest.raises(BackendError, match="not a variant"):
        choose_variant(cuda=False, llvm_ok=True, available=ALL, requested="llvm_rgb_typo")
    with pytest.raises(BackendError, match="CUDA"):
        choose_variant(cuda=False, llvm_ok=True, available=ALL, requested="cuda_ad_rgb")
    with pytest.raises(BackendError, match="libLLVM"):
        choose_variant(cuda=False, llvm_ok=False, available=ALL, requested="llvm_ad_rgb")


def test03_nothing_usable():
    with pytest.raises(BackendError):
        choose_variant(cuda=False, llvm_ok=False, available=["llvm_ad_mono"])


def test04_live_choice_is_vectorized_here():
    # This machine kind has libLLVM 19 installed by the set-up.
    choice = backend.current()
    assert choice.variant in ("llvm_ad_rgb", "cuda_ad_rgb")
    assert backend.require_vectorized("test") is backend.mitsuba()
    items = dict(backend.doctor_report())
    assert {"variant", "libLLVM", "Mitsuba", "Dr.Jit", "numpy"} <= set(items)


def test05_scalar_refused_for_vectorized_work(monkeypatch):
    backend.mitsuba()
    monkeypatch.setitem(
        backend._STATE, "choice", backend.VariantChoice("scalar_rgb", "no libLLVM found")
    )
    with pytest.raises(BackendError, match="Phong renderer needs a vectorised"):
        backend.require_vectorized("the Phong renderer")


def test06_scalar_variant_path_traces_and_phong_refuses(tmp_path):
    """In scalar_rgb (no libLLVM) Mitsuba renders, with the Phong BSDF plugin
    too, and the Phong renderer stops with the message."""
    import subprocess
    import sys

    from tests.conftest import ROOT, SCENES

    env = {**__import__("os").environ, backend.VARIANT_ENV: "scalar_rgb"}
    cmd = [
        sys.executable,
        "-m",
        "compare",
        "render",
        str(SCENES / "validation/specular_spheres.toml"),
        "--spp",
        "1",
        "--quiet",
    ]
    ok = subprocess.run(
        cmd + ["--out", str(tmp_path / "m.exr")], capture_output=True, text=True, cwd=ROOT, env=env
    )
    assert ok.returncode == 0, ok.stderr
    assert "scalar_rgb" in ok.stderr  # the slow-variant warning
    bad = subprocess.run(
        cmd + ["--renderer", "phong", "--out", str(tmp_path / "p.exr")],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env=env,
    )
    assert bad.returncode == 1 and "needs a vectorised Mitsuba variant" in bad.stderr
