"""compare.report.tables: the attribution as ``lighting-compare compare`` prints it."""

import dataclasses

import numpy as np
import pytest

from compare.analysis.attribution import AMBIENT_STANDS_FOR, Attribution, attribute
from compare.report.format import fmt, pct, signed_pct
from compare.report.tables import attribution_table


def _images():
    """A hand-made ladder (16 x 16) whose steps have shares of both signs."""
    rng = np.random.default_rng(3)
    base = rng.random((16, 16, 3)) * 0.5
    return {
        "R4": base,
        "R3": base * 0.99,
        "R2T": base * 1.02,
        "R2": base * 1.05,
        "R1": base * 0.9,
        "R0E": base * 0.88,
        "R0": base * 0.85,
        "P0": base * 0.8,
        "P": base * 0.8 + 0.02,
    }, rng


@pytest.fixture(scope="module")
def batched():
    images, rng = _images()
    batches = {}
    for k, im in images.items():
        noise = rng.normal(0.0, 1e-3, (4,) + im.shape)
        batches[k] = im + noise - noise.mean(axis=0)
    return attribute(images, batches=batches)


def _line(text, label):
    return next(ln for ln in text.splitlines() if ln.startswith(label))


def test01_signed_shares_error_if_modelled_and_intervals(batched):
    a = batched
    text = attribution_table(a)
    assert "MSE share" not in text
    assert "share of error" in text and "if modelled" in text
    assert sum(s.share for s in a.steps) == pytest.approx(1.0, abs=1e-12)
    assert any(s.share < 0 for s in a.steps) and any(s.share > 0 for s in a.steps)
    for s in a.steps:
        line = _line(text, s.label)
        assert f" {signed_pct(s.share)} " in line, s.key
        assert f" {pct(s.error_if_modelled)} " in line, s.key
        lo, hi = s.intervals["share"]
        assert f"[{signed_pct(lo)}, {signed_pct(hi)}]" in line, s.key
    lo, hi = a.total_rmse_interval
    assert f"RMSE 95% interval [{fmt(lo)}, {fmt(hi)}]" in _line(text, "total (P - R4)")
    # the headline's step, by the stated criterion
    largest = a.largest()
    assert largest is not None
    line = _line(text, "largest effect:")
    assert line.startswith(f"largest effect: {largest.label} (modelling it alone would cut")
    assert pct(largest.reduction) in line and Attribution.criterion in line
    assert f"{a.batches} batches" in text and f"({a.batches - 1} degrees of freedom" in text


def test02_cancellations_and_ambient_in_words(batched):
    a = batched
    assert a.cancellations, "steps proportional to one image of opposite signs cancel"
    text = attribution_table(a)
    for pair in a.cancellations:
        s = pair.sentence()
        assert f"{s[0].upper()}{s[1:]}." in text.splitlines(), s
    # what ambient stands for is named by the steps' labels
    labels = {st.key: st.label for st in a.steps}
    words = ", ".join(labels[k] for k in AMBIENT_STANDS_FOR)
    assert a.ambient_recovers is not None
    assert (
        f"The ambient term puts back {pct(a.ambient_recovers)} of the energy that Phong misses "
        f"in the steps it stands for ({words})." in text
    )
    undefined = dataclasses.replace(
        a,
        ambient_recovers=None,
        ambient_recovers_reason="the indirect step's energy is within its noise of 0",
    )
    text = attribution_table(undefined)
    assert (
        f"What the ambient term puts back of the energy that Phong misses in the steps it "
        f"stands for ({words}) is undefined: the indirect step's energy is within its noise "
        "of 0." in text
    )
    assert "puts back —" not in text and "puts back None" not in text


def test03_without_batches_no_noise_is_claimed():
    images, _ = _images()
    a = attribute(images)
    assert a.batches == 0 and all(not s.intervals for s in a.steps)
    text = attribution_table(a)
    assert "no batches: no noise is known" in text and "degrees of freedom" not in text
    for s in a.steps:
        assert f" {signed_pct(s.share)} " in _line(text, s.label), s.key


def test04_no_largest_effect_is_said_so(batched):
    """When no step beyond noise would cut the error, the line says so (not a dash)."""
    steps = tuple(dataclasses.replace(s, error_if_modelled=1.5) for s in batched.steps)
    text = attribution_table(dataclasses.replace(batched, steps=steps))
    assert _line(text, "largest effect:").startswith("largest effect: none (no step beyond noise")


def test05_the_headline_names_the_largest_effect(batched):
    """With the comparison's headline, the line names its largest effect (none
    where Phong agrees with the reference), not a second choice of its own."""
    agree = {"largest_step": "none beyond the reference noise", "largest_step_share": None}
    text = attribution_table(batched, {**agree, "largest_step_reduction": None})
    assert _line(text, "largest effect:").startswith(
        "largest effect: none beyond the reference noise; criterion: "
    )
    s = batched.steps[0]
    head = {"largest_step": s.label, "largest_step_share": -0.2506, "largest_step_reduction": 0.07}
    line = _line(attribution_table(batched, head), "largest effect:")
    assert line.startswith(f"largest effect: {s.label} (modelling it alone would cut the total ")
    assert "by 7 %; -25.1 % of the error)" in line
