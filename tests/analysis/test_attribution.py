"""Attribution, regions and the fitted ambient on hand-made images."""

import dataclasses

import numpy as np
import pytest

from compare.analysis import attribution as A
from compare.analysis.attribution import (
    IMAGE_KEYS,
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
    return {n: rng.uniform(0.0, 2.0, shape) for n in IMAGE_KEYS}


def test01_energies_sum_to_total_exactly():
    images = _images()
    a = attribute(images)
    total = sum(s.energy for s in a.steps)
    assert total == pytest.approx(a.total_energy, rel=1e-12, abs=1e-14)
    assert sum(s.energy_share for s in a.steps) == pytest.approx(1.0, rel=1e-9)
    # the signed projections on the total error add up to 1 exactly
    assert sum(s.share for s in a.steps) == pytest.approx(1.0, rel=1e-12)
    assert [s.key for s in a.steps] == [spec.key for spec in STEPS]
    assert not hasattr(a.steps[0], "mse_share")


def test02_known_steps():
    shape = (4, 4, 3)
    r3 = np.full(shape, 1.0)
    r2t = r3 + 0.1  # material step: R2T - R3 = +0.1
    r2 = r2t - 0.02  # transparency: R2 - R2T = -0.02
    r1 = r2 - 0.4  # indirect: R1 - R2 = -0.4
    r0 = r1 + 0.05  # area: R0 - R1 = +0.05
    p0 = r0.copy()  # model: 0
    p = p0 + 0.3  # ambient: +0.3
    a = attribute(
        {"P": p, "P0": p0, "R0": r0, "R0E": r0, "R1": r1, "R2": r2, "R2T": r2t, "R3": r3, "R4": r3}
    )
    got = {s.key: s.energy for s in a.steps}
    assert got == pytest.approx(
        {
            "model": 0.0,
            "environment": 0.0,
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


def _batched(images, noise, rng, batches=8, center=True):
    """Batch means around ``images``: {key: (B, H, W, 3)} whose mean over the
    batches is the image (``center``; else the image plus noise);
    ``noise[key]`` = (sigma, group): the per-batch noise sigma (grey),
    keys in the same ``group`` share their noise (a shared sub-path)."""
    out = {}
    shared = {}
    for k, img in images.items():
        sigma, group = noise.get(k, (0.0, None))
        if group not in shared:
            z = rng.normal(0.0, 1.0, (batches,) + img.shape[:2])
            shared[group] = ((z - z.mean(axis=0)) if center else z)[..., None]
        out[k] = img[None] + sigma * shared[group] if sigma else np.repeat(img[None], batches, 0)
    return out


def test06_noise_aware_steps():
    """A step that is pure noise between rungs is not beyond noise; a real
    offset is; the noise comes from the batches (the spread of the per-batch
    step images), so a step between identical rungs has noise 0 exactly."""
    rng = np.random.default_rng(3)
    shape = (32, 32, 3)
    base = np.full(shape, 0.5)
    sigma = 0.03  # of one batch mean: the pixel mean has sigma / sqrt(8)
    noisy = base + rng.normal(0.0, sigma / np.sqrt(8), shape[:2])[..., None]
    low = ("R2", "R2T", "R3", "R4")
    images = {k: (noisy if k in low else base) for k in IMAGE_KEYS}
    noise = {k: (sigma, "path") for k in low}
    a = attribute(images, batches=_batched(images, noise, rng))
    ind = a.step("indirect")
    assert not ind.beyond_noise  # R1 - R2: noise only
    # the pixel mean's noise is sigma / sqrt(B) (luminance of a grey step)
    assert ind.noise_rmse == pytest.approx(sigma / np.sqrt(8), rel=0.15)
    assert ind.batches == 8 and set(ind.intervals) == {"energy", "rmse", "share"}
    # steps between rungs that share all their noise (R2 .. R4) are 0 with noise 0
    for key in ("transparency", "material", "spectra", "environment"):
        st = a.step(key)
        assert st.is_zero and st.noise_rmse == 0.0 and st.energy_stderr == 0.0
        assert not st.beyond_noise
    shifted = {k: (v + 0.05 if k in low else v) for k, v in images.items()}
    assert attribute(shifted, batches=_batched(shifted, noise, rng)).step("indirect").beyond_noise
    # no batches: no noise known, and any non-zero step is beyond noise
    plain = attribute(dict(images, P=base + 0.01))
    assert plain.step("ambient").noise_rmse is None and plain.step("ambient").beyond_noise
    assert plain.total_rmse_interval is None and plain.step("indirect").intervals == {}


def test06_correlated_rungs_have_small_step_noise():
    """Two rungs that share their noise (the same samples) differ by little;
    the batch noise of their step must see that correlation. Treating them as
    independent (the old rule, sqrt(var_a + var_b)) overstated it."""
    rng = np.random.default_rng(5)
    shape = (24, 24, 3)
    base = np.full(shape, 0.5)
    # R1 and R2 share a common noise of 0.05 per batch; R2 adds 0.005 of its own
    common = rng.normal(0.0, 0.05, (8,) + shape[:2])[..., None]
    own = rng.normal(0.0, 0.005, (8,) + shape[:2])[..., None]
    batches = {k: np.repeat(base[None], 8, 0) for k in IMAGE_KEYS}
    batches["R1"] = base[None] + common
    for k in ("R2", "R2T", "R3", "R4"):
        batches[k] = base[None] + common + own
    means = {k: v.mean(axis=0) for k, v in batches.items()}
    st = attribute(means, batches=batches).step("indirect")
    assert st.noise_rmse == pytest.approx(0.005 / np.sqrt(8), rel=0.2)
    independent = np.sqrt(2 * 0.05**2 / 8)
    assert st.noise_rmse < independent / 5


def test07_an_exactly_zero_step_is_never_beyond_noise():
    """Issue 9, 3.4: a step whose RMSE and energy are exactly 0 was flagged
    "beyond noise" whenever no noise was known (the ambient step of a scene
    without ambient, P - P0 = 0). It must not be, with or without noise; where
    noise is exactly 0, any non-zero step is beyond noise."""

    def step(**kw):
        base = dict(
            key="ambient",
            label="ambient term",
            definition="P - P0",
            rmse=0.0,
            energy=0.0,
            energy_share=None,
            share=0.0,
            error_if_modelled=1.0,
            rmse_luminance=0.0,
        )
        return Step(**{**base, **kw})

    assert not step().beyond_noise  # no noise known
    assert not step(noise_rmse=0.0, energy_stderr=0.0, batches=8).beyond_noise
    assert not step(noise_rmse=0.01, energy_stderr=1e-4, batches=8).beyond_noise
    assert step(rmse=1e-6, energy=1e-6).beyond_noise  # unknown noise, non-zero
    # noise exactly 0 and a chromatic step of zero luminance: still a real difference
    assert step(rmse=0.1, noise_rmse=0.0, energy_stderr=0.0, batches=8).beyond_noise
    assert step().to_dict()["beyond_noise"] is False
    # through attribute(): a rung that repeats the one below (R1 is R0) gives a
    # zero area step, noisy references or not
    shape = (6, 5, 3)
    rng = np.random.default_rng(7)
    im = {k: rng.uniform(0.2, 1.0, shape) for k in IMAGE_KEYS}
    im["R0E"] = im["R1"] = im["R0"]
    im["R2T"] = im["R2"]
    im["R4"] = im["R3"]
    noise = {k: (0.01, k) for k in IMAGE_KEYS}
    noise.update({"R0E": (0.01, "R0"), "R1": (0.01, "R0"), "R2T": (0.01, "R2"), "R4": (0.01, "R3")})
    for batches in (None, _batched(im, noise, rng)):
        area = attribute(im, batches=batches).step("area")
        assert area.rmse == 0.0 and area.energy == 0.0 and not area.beyond_noise


def test07_shares_are_projections_on_the_total_error():
    """Hand-made steps: e = d_indirect + d_ambient + d_material with
    d_indirect = -0.4, d_ambient = +0.5 everywhere, d_material = +0.1 on half
    of the pixels. <d, e> / <e, e> and MSE(e - d) / MSE(e) by hand."""
    shape = (4, 4, 3)
    r4 = np.full(shape, 1.0)
    half = np.zeros(shape)
    half[:2] = 0.1
    r2t = r4 + half  # material step R2T - R3 (R3 = R4): +0.1 on half
    r1 = r2t - 0.4  # indirect R1 - R2: -0.4
    p0 = r1.copy()  # model, environment, area: 0
    p = p0 + 0.5  # ambient: +0.5
    images = {"P": p, "P0": p0, "R0": r1, "R0E": r1, "R1": r1, "R2": r2t, "R2T": r2t}
    images.update({"R3": r4, "R4": r4})
    a = attribute(images)
    # e = 0.1 + 0.1 = 0.2 on the top half, 0.1 on the bottom half
    ee = 8 * 3 * 0.2**2 + 8 * 3 * 0.1**2
    want = {
        "indirect": (-0.4 * (8 * 3 * 0.2 + 8 * 3 * 0.1)) / ee,
        "ambient": (0.5 * (8 * 3 * 0.2 + 8 * 3 * 0.1)) / ee,
        "material": (0.1 * 8 * 3 * 0.2) / ee,
    }
    for key, share in want.items():
        assert a.step(key).share == pytest.approx(share, rel=1e-12)
    assert sum(s.share for s in a.steps) == pytest.approx(1.0, rel=1e-12)
    # modelling the material alone: e - d = 0.1 everywhere
    assert a.step("material").error_if_modelled == pytest.approx((48 * 0.01) / ee)
    # modelling indirect alone: e - d = 0.6 / 0.5
    assert a.step("indirect").error_if_modelled == pytest.approx((24 * 0.6**2 + 24 * 0.5**2) / ee)
    assert a.step("material").reduction == pytest.approx(1 - 0.48 / ee)
    # the headline's criterion: the largest reduction (no noise known: all real)
    assert a.largest().key == "material"
    # indirect and ambient cancel (cosine -1); the later step cancels the earlier
    (pair,) = [c for c in a.cancellations if {c.a, c.b} == {"indirect", "ambient"}]
    assert (pair.a, pair.b) == ("indirect", "ambient")
    assert pair.cosine == pytest.approx(-1.0)
    assert pair.energy_cancelled == pytest.approx(0.5 / 0.4)
    assert pair.left == pytest.approx(0.1 / 0.4)
    assert (
        "the step “ambient term” cancels 125 % of the energy of the step “indirect light”"
        in pair.sentence()
    )
    assert a.ambient_recovers == pytest.approx(1.25) and a.ambient_recovers_reason is None


def test07_ambient_recovers_is_undefined_within_noise():
    """The fraction "ambient recovers" divides by the indirect energy: within
    its noise of 0, it is undefined, with the reason."""
    rng = np.random.default_rng(11)
    shape = (16, 16, 3)
    base = np.full(shape, 0.5)
    images = {k: base for k in IMAGE_KEYS}
    images["P"] = base + 0.1
    low = ("R2", "R2T", "R3", "R4")
    noise = {k: (0.05, "path") for k in low}
    batches = _batched(images, noise, rng, center=False)
    # the images are the batch means: R2 differs from R1 by noise only
    images = {k: v.mean(axis=0) for k, v in batches.items()}
    a = attribute(images, batches=batches)
    assert a.ambient_recovers is None
    assert "within its noise" in a.ambient_recovers_reason
    assert "summed energy of the indirect and environment steps" in a.ambient_recovers_reason


def test07_ambient_stands_for_indirect_and_environment_light():
    """Phong's ambient stands for the indirect light and the sky's light on
    surfaces: "ambient recovers" divides by both steps' missing energy."""
    shape = (4, 4, 3)
    r4 = np.full(shape, 1.0)
    r1 = r4 - 0.3  # indirect: -0.3
    r0 = r1 - 0.1  # environment R0 - R0E: -0.1 (R0E = R1: no area light)
    images = {"P0": r0, "P": r0 + 0.2, "R0": r0, "R0E": r1, "R1": r1}
    images.update({k: r4 for k in ("R2", "R2T", "R3", "R4")})
    a = attribute(images)
    assert a.ambient_recovers == pytest.approx(0.2 / 0.4)


def test07_shares_sum_to_one_on_random_images():
    for seed in range(20):
        a = attribute(_images(seed, (5, 7, 3)))
        assert sum(s.share for s in a.steps) == pytest.approx(1.0, rel=1e-10)
        # the steps' images add up to the total error, so the projections must too
        e2 = a.total_rmse**2
        assert all(s.error_if_modelled >= 0 for s in a.steps) and e2 > 0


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
        ("environment", "R0 - R0E"),
        ("area", "R0E - R1"),
        ("indirect", "R1 - R2"),
        ("transparency", "R2 - R2T"),
        ("material", "R2T - R3"),
        ("spectra", "R3 - R4"),
        ("ambient", "P - P0"),
    ]
    assert [s.label for s in STEPS] == [
        "model mismatch",
        "environment light",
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
        "R0E": r3 + 0.5,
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


def _suite():
    from compare.cli import suite_paths

    root = __import__("pathlib").Path(__file__).resolve().parents[2] / "scenes"
    return suite_paths(root)


@pytest.mark.slow
@pytest.mark.parametrize("path", _suite(), ids=lambda p: p.stem)
def test11_shares_sum_to_one_on_every_suite_scene(path):
    """On real renders of every suite scene (8 x 8 px, 2-3 spp, as many batches): the
    signed shares of the error sum to 1, every step's noise comes from its
    batches, and a step between rungs that are one render is 0 with noise 0."""
    from compare.analysis.quality import Quality, scaled_scene
    from compare.render.ladder import rung_specs
    from compare.scene import load_scene
    from tests.helpers import attribution_of

    scene = scaled_scene(load_scene(path), Quality("micro", 0.01, 0.01, 4, "8 x 8, 2-3 spp"))
    a = attribution_of(scene)
    assert sum(s.share for s in a.steps) == pytest.approx(1.0, rel=1e-9)
    b = min(8, scene.render.spp)
    assert a.batches == b and all(s.batches == b for s in a.steps)
    same = {spec.name: spec.same_as for spec in rung_specs(scene)}
    for spec in STEPS:
        if same.get(spec.subtrahend) == spec.minuend:
            st = a.step(spec.key)
            assert st.is_zero and st.noise_rmse == 0.0 and not st.beyond_noise, spec.key


def test07_float_round_off_is_never_beyond_noise():
    """Two renders of the same light that differ by float32 round-off (a few
    eps32 of the image's scale) are not an effect, even where the batches show
    next to no noise; a difference of 1e-4 of the scale is."""
    rng = np.random.default_rng(9)
    shape = (8, 8, 3)
    base = rng.uniform(0.1, 1.0, shape)
    eps = float(np.finfo(np.float32).eps)
    images = {k: base for k in IMAGE_KEYS}
    images["P0"] = base * (1 + 2 * eps * rng.choice([-1.0, 1.0], shape))
    images["P"] = images["P0"]
    batches = {k: np.repeat(v[None], 8, 0) for k, v in images.items()}
    st = attribute(images, batches=batches).step("model")
    assert st.rmse > 0 and st.noise_rmse < 1e-15 and not st.beyond_noise
    assert st.float_floor == pytest.approx(A.FLOAT_RESOLUTION * np.max(images["P0"]))
    images["P0"] = images["P"] = base * (1 + 1e-4)
    batches = {k: np.repeat(v[None], 8, 0) for k, v in images.items()}
    assert attribute(images, batches=batches).step("model").beyond_noise


def test07_a_pair_whose_energies_add_is_not_said_to_cancel_a_negative_share():
    """Two steps whose images oppose pixel by pixel but whose energies go the
    same way (a mirror's highlight moved by a light's extent): the sentence
    says they oppose and that no energy cancels, never "cancels -37 %"."""
    pair = A.Cancellation("model", "area", "model mismatch", "soft shadows", -0.9, -0.37, 0.3)
    said = pair.sentence()
    assert "-37" not in said and "cancels none of its energy" in said
    assert "the step “soft shadows” opposes the step “model mismatch” pixel by pixel" in said
    assert "cosine -0.90; 30 % of its RMSE is left" in said
    # the energies cancel: the earlier sentence, unchanged
    assert A.Cancellation("a", "b", "x", "y", -0.9, 0.5, 0.3).sentence() == (
        "the step “y” cancels 50 % of the energy of the step “x”, and pixel by pixel"
    )
