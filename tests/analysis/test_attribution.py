"""Attribution, regions and the fitted ambient on hand-made images."""

import dataclasses

import numpy as np
import pytest

from compare.analysis import attribution as A
from compare.analysis.attribution import (
    STEPS,
    Step,
    StepSpec,
    attribute,
    energy,
    fit_ambient,
    region_masks,
    region_table,
    rmse_of,
    step_images,
)


def _images(seed=0, shape=(12, 10, 3)):
    rng = np.random.default_rng(seed)
    names = ("P", "P0", "R0", "R1", "R2", "R2T", "R3", "R4")
    return {n: rng.uniform(0.0, 2.0, shape) for n in names}


def test01_energies_sum_to_total_exactly():
    images = _images()
    a = attribute(images)
    total = sum(s.energy for s in a.steps)
    assert total == pytest.approx(a.total_energy, rel=1e-12, abs=1e-14)
    assert sum(s.energy_share for s in a.steps) == pytest.approx(1.0, rel=1e-9)
    assert sum(s.mse_share for s in a.steps) == pytest.approx(1.0, rel=1e-12)
    assert [s.key for s in a.steps] == [spec.key for spec in STEPS]


def test02_known_steps():
    shape = (4, 4, 3)
    r3 = np.full(shape, 1.0)
    r2t = r3 + 0.1  # material step: R2T - R3 = +0.1
    r2 = r2t - 0.02  # transparency: R2 - R2T = -0.02
    r1 = r2 - 0.4  # indirect: R1 - R2 = -0.4
    r0 = r1 + 0.05  # area: R0 - R1 = +0.05
    p0 = r0.copy()  # model: 0
    p = p0 + 0.3  # ambient: +0.3
    a = attribute({"P": p, "P0": p0, "R0": r0, "R1": r1, "R2": r2, "R2T": r2t, "R3": r3, "R4": r3})
    got = {s.key: s.energy for s in a.steps}
    assert got == pytest.approx(
        {
            "model": 0.0,
            "area": 0.05,
            "indirect": -0.4,
            "transparency": -0.02,
            "material": 0.1,
            "spectra": 0.0,
            "ambient": 0.3,
        },
        abs=1e-12,
    )
    assert a.step("indirect").rmse == pytest.approx(0.4)
    assert a.ambient_recovers == pytest.approx(0.75)
    assert a.indirect_rmse_after_ambient == pytest.approx(0.1)
    assert a.total_energy == pytest.approx(0.03)


def test03_mask_and_empty_mask():
    images = _images(1)
    mask = np.zeros((12, 10), bool)
    mask[2:5, 3:7] = True
    a = attribute(images, mask=mask)
    assert a.pixels == 12
    assert a.total_energy == pytest.approx(energy((images["P"] - images["R4"])[2:5, 3:7]))
    with pytest.raises(ValueError, match="empty"):
        attribute(images, mask=np.zeros((12, 10), bool))


def test04_fit_ambient_recovers_a_constant():
    rng = np.random.default_rng(2)
    p0 = rng.uniform(0, 1, (8, 8, 3))
    ka = rng.uniform(0.2, 0.9, (8, 8, 3))
    ia = np.array([0.1, 0.2, 0.05])
    fit = fit_ambient(p0, ka, p0 + ia * ka)
    assert fit.ia == pytest.approx(tuple(ia), rel=1e-12)
    assert fit.rmse_fitted == pytest.approx(0.0, abs=1e-12) and fit.rmse_none > 0
    # a target darker than Phong would ask for a negative light: clamped at 0
    assert fit_ambient(p0, ka, p0 - 0.1 * ka).ia == (0.0, 0.0, 0.0)


def test04_fit_ambient_is_the_least_squares_solution():
    """A target that no constant ambient reproduces (indirect light varying over
    the image, plus noise): the fit must be numpy's least-squares solution per
    channel, inside the mask only, and its RMSE the minimum. On an exact
    ``p0 + ia ka`` target every sensible estimator returns ia, so that case alone
    cannot tell least squares from, say, sum(t - p0) / sum(ka) or
    mean((t - p0) / ka); here they differ from the fit by far more than the
    tolerance (checked below), so a wrong formula fails."""
    rng = np.random.default_rng(4)
    shape = (12, 10, 3)
    p0 = rng.uniform(0.0, 1.0, shape)
    ka = rng.uniform(0.1, 0.9, shape)
    yy = np.linspace(0.0, 1.0, shape[0])[:, None, None]
    target = p0 + ka * (0.05 + 0.3 * yy) + 0.02 * yy**2 + rng.normal(0.0, 0.01, shape)
    mask = np.ones(shape[:2], bool)
    mask[:3] = False
    target[:3] += 5.0  # outside the mask: must not pull the fit
    fit = fit_ambient(p0, ka, target, mask=mask, scene_ia=(0.1, 0.1, 0.1))
    want = [
        np.linalg.lstsq(ka[mask][:, c : c + 1], (target - p0)[mask][:, c], rcond=None)[0][0]
        for c in range(3)
    ]
    assert fit.ia == pytest.approx(want, rel=1e-10)
    wrong = [np.sum((target - p0)[mask][:, c]) / np.sum(ka[mask][:, c]) for c in range(3)]
    assert not np.allclose(wrong, want, rtol=1e-3)
    ia = np.array(fit.ia)

    def rmse(x):
        return rmse_of(p0 + x * ka - target, mask)

    assert fit.rmse_fitted == pytest.approx(rmse(ia), rel=1e-12)
    for c in range(3):
        for step in (-1e-3, 1e-3):
            assert rmse(ia + step * np.eye(3)[c]) > fit.rmse_fitted
    assert fit.rmse_fitted < fit.rmse_scene and fit.rmse_fitted < fit.rmse_none
    assert fit.energy_none == pytest.approx(energy(p0 - target, mask), rel=1e-12)


def test05_regions_from_visibility():
    vis = np.array([[1.0, 0.5, 0.0, np.nan]])
    masks = region_masks(vis)
    assert masks["lit"].tolist() == [[True, False, False, False]]
    assert masks["penumbra"].tolist() == [[False, True, False, False]]
    assert masks["umbra"].tolist() == [[False, False, True, False]]
    r1 = np.ones((1, 4, 3))
    r2 = np.array([[[1.5] * 3, [3.0] * 3, [1.0] * 3, [2.5] * 3]])
    masks = region_masks(vis, r1=r1, r2=r2)
    assert masks["indirect"].tolist() == [[False, True, False, True]]
    rows = region_table(r1, r1 + 0.2, masks)
    by = {r.region: r for r in rows}
    assert by["penumbra"].pixels == 1 and by["penumbra"].bias == pytest.approx(0.2)
    assert by["all"].rmse == pytest.approx(rmse_of(np.full((1, 4, 3), 0.2)))


def test06_noise_aware_steps():
    """A step that is pure reference noise is flagged; a real offset is not."""
    rng = np.random.default_rng(3)
    shape = (32, 32, 3)
    base = np.full(shape, 0.5)
    sigma = 0.01
    noisy = base + rng.normal(0.0, sigma, shape[:2])[..., None]  # grey noise: same in Y
    images = {
        "P": base,
        "P0": base,
        "R0": base,
        "R1": base,
        "R2": noisy,
        "R2T": noisy,
        "R3": noisy,
        "R4": noisy,
    }
    var = {
        k: np.full(shape[:2], sigma**2 if k in ("R2", "R2T", "R3", "R4") else 0.0)
        for k in ("R0", "R1", "R2", "R2T", "R3", "R4")
    }
    a = attribute(images, variances=var)
    assert not a.step("indirect").beyond_noise  # R1 - R2: noise only
    assert a.step("indirect").noise_rmse == pytest.approx(sigma)
    shifted = dict(images, R2=noisy + 0.05, R2T=noisy + 0.05, R3=noisy + 0.05, R4=noisy + 0.05)
    assert attribute(shifted, variances=var).step("indirect").beyond_noise
    # Phong - Phong: no noise known; P == P0 here, so the step is exactly 0
    assert a.step("ambient").noise_rmse is None and a.step("ambient").rmse == 0.0
    assert not a.step("ambient").beyond_noise
    lifted = attribute(dict(images, P=base + 0.01), variances=var)
    assert lifted.step("ambient").beyond_noise  # non-zero, noise unknown


def test07_an_exactly_zero_step_is_never_beyond_noise():
    """Issue 9, 3.4: a step whose RMSE and energy are exactly 0 was flagged
    "beyond noise" whenever no noise was known (the ambient step of a scene
    without ambient, P - P0 = 0). It must not be, with or without noise; where
    noise is unknown or exactly 0, any non-zero step is beyond noise."""

    def step(**kw):
        base = dict(
            key="ambient",
            label="ambient term",
            definition="P - P0",
            rmse=0.0,
            energy=0.0,
            energy_share=None,
            mse_share=0.0,
        )
        return Step(**{**base, **kw})

    assert not step().beyond_noise  # no noise known
    assert not step(rmse_luminance=0.0, noise_rmse=0.0, energy_stderr=0.0).beyond_noise
    assert not step(rmse_luminance=0.0, noise_rmse=0.01, energy_stderr=1e-4).beyond_noise
    assert step(rmse=1e-6, energy=1e-6).beyond_noise  # unknown noise, non-zero
    # noise exactly 0 and a chromatic step of zero luminance: still a real difference
    assert step(rmse=0.1, rmse_luminance=0.0, noise_rmse=0.0, energy_stderr=0.0).beyond_noise
    assert step().to_dict()["beyond_noise"] is False
    # through attribute(): a rung that repeats the one below (R1 is R0) gives a
    # zero area step, noisy references or not
    shape = (6, 5, 3)
    rng = np.random.default_rng(7)
    im = {k: rng.uniform(0.2, 1.0, shape) for k in ("P", "P0", "R0", "R2", "R3")}
    im["R1"] = im["R0"]
    im["R2T"] = im["R2"]
    im["R4"] = im["R3"]
    for variances in (
        None,
        {k: np.full(shape[:2], 1e-4) for k in ("R0", "R1", "R2", "R2T", "R3", "R4")},
    ):
        area = attribute(im, variances=variances).step("area")
        assert area.rmse == 0.0 and area.energy == 0.0 and not area.beyond_noise


def test08_region_fractions_are_over_the_compared_pixels():
    """Issue 9, 3.4: region fractions were n_region / (H W), emitter pixels
    included. They are shares of the mask: "all" is 1, and lit + penumbra +
    umbra add up to 1 when every compared pixel faces a light."""
    vis = np.array([[1.0, 1.0, 0.5, 0.0], [1.0, 0.5, 0.0, 0.0]])
    mask = np.ones(vis.shape, bool)
    mask[0, :2] = False  # two emitter pixels: not compared
    ref = np.full(vis.shape + (3,), 0.4)
    masks = region_masks(vis, mask=mask)
    by = {r.region: r for r in region_table(ref, ref + 0.1, masks)}
    assert by["all"].pixels == 6 and by["all"].fraction == 1.0
    assert by["lit"].fraction == pytest.approx(1 / 6)
    assert by["penumbra"].fraction == pytest.approx(2 / 6)
    assert by["umbra"].fraction == pytest.approx(3 / 6)
    assert sum(by[k].fraction for k in ("lit", "penumbra", "umbra")) == pytest.approx(1.0)
    # an explicit mask cuts regions that were not cut to it
    raw = {"all": np.ones(vis.shape, bool), "lit": vis >= 0.98}
    rows = {r.region: r for r in region_table(ref, ref + 0.1, raw, mask=mask)}
    assert rows["all"].pixels == 6 and rows["lit"].pixels == 1
    assert rows["lit"].fraction == pytest.approx(1 / 6)
    # no "all" region and no mask: the whole image
    rows = region_table(ref, ref + 0.1, {"lit": vis >= 0.98})
    assert rows[0].fraction == pytest.approx(3 / 8)


def test09_steps_are_a_registry_of_step_specs():
    """Issue 9, 2: one registry of (key, label, minuend, subtrahend) records;
    attribute() and step_images() read it, the definitions stay as printed."""
    assert all(isinstance(spec, StepSpec) for spec in STEPS)
    assert [(s.key, s.definition) for s in STEPS] == [
        ("model", "P0 - R0"),
        ("area", "R0 - R1"),
        ("indirect", "R1 - R2"),
        ("transparency", "R2 - R2T"),
        ("material", "R2T - R3"),
        ("spectra", "R3 - R4"),
        ("ambient", "P - P0"),
    ]
    assert [s.label for s in STEPS] == [
        "model mismatch",
        "soft shadows and light extent",
        "indirect light",
        "transparency (dielectric)",
        "material model",
        "spectra vs RGB",
        "ambient term",
    ]
    assert [f.name for f in dataclasses.fields(StepSpec)] == [
        "key",
        "label",
        "minuend",
        "subtrahend",
    ]
    with pytest.raises(dataclasses.FrozenInstanceError):
        STEPS[0].minuend = "P"
    images = _images(5)
    diffs = step_images(images)
    assert list(diffs) == [s.key for s in STEPS]
    np.testing.assert_array_equal(diffs["model"], images["P0"] - images["R0"])
    np.testing.assert_array_equal(diffs["ambient"], images["P"] - images["P0"])
    assert all(d.dtype == np.float64 for d in diffs.values())
    # the telescoping sum: the steps add up to the total P - R4
    np.testing.assert_allclose(sum(diffs.values()), images["P"] - images["R4"], rtol=0, atol=1e-12)
    a = attribute(images)
    for spec in STEPS:
        assert a.step(spec.key).rmse == pytest.approx(rmse_of(diffs[spec.key]), rel=1e-12)
        assert a.step(spec.key).definition == spec.definition
    with pytest.raises(KeyError, match="step 'model' .*P0 - R0.* needs image"):
        step_images({k: v for k, v in images.items() if k != "P0"})


def test09_attribute_reads_the_registry(monkeypatch):
    images = _images(6)
    monkeypatch.setattr(
        A,
        "STEPS",
        (
            StepSpec("indirect", "indirect light", "R1", "R2"),
            StepSpec("ambient", "ambient term", "P", "P0"),
            StepSpec("rest", "everything else", "P0", "R1"),
            StepSpec("material", "material model", "R2", "R4"),
        ),
    )
    a = attribute(images)
    assert [s.key for s in a.steps] == ["indirect", "ambient", "rest", "material"]
    assert a.step("rest").definition == "P0 - R1"
    assert sum(s.energy for s in a.steps) == pytest.approx(a.total_energy, rel=1e-12)
    assert a.ambient_recovers is not None
    monkeypatch.setattr(A, "STEPS", (StepSpec("all", "everything", "P", "R4"),))
    one = attribute(images)
    assert [s.key for s in one.steps] == ["all"] and one.step("all").energy_share == pytest.approx(
        1.0
    )
    assert one.ambient_recovers is None and one.indirect_rmse_after_ambient is None


def test10_energy_share_undefined_when_the_total_cancels():
    """Big steps that cancel leave a total of round-off size: shares undefined
    (None), not 1e10; a small but real total keeps its shares."""
    shape = (4, 4, 3)
    r3 = np.full(shape, 1.0)
    im = {
        "R4": r3,
        "R3": r3,
        "R2T": r3 + 0.5,
        "R2": r3 + 0.5,
        "R1": r3 + 0.5,
        "R0": r3 + 0.5,
        "P0": r3 + 0.5,
        "P": r3 + 0.0,
    }
    a = attribute(im)
    assert abs(a.total_energy) < 1e-15
    assert all(s.energy_share is None for s in a.steps)
    # a total 1e-11 against steps of 0.5: below ENERGY_RTOL of the steps' energies
    tiny = attribute(dict(im, P=r3 + 1e-11))
    assert 0 < tiny.total_energy < 1e-10
    assert all(s.energy_share is None for s in tiny.steps)
    im["P"] = r3 + 1e-3
    b = attribute(im)
    assert b.step("ambient").energy_share == pytest.approx((1e-3 - 0.5) / 1e-3, rel=1e-9)
