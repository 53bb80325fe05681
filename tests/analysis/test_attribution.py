"""Attribution, regions and the fitted ambient on hand-made images."""

import numpy as np
import pytest

from compare.analysis.attribution import (STEPS, attribute, energy, fit_ambient, region_masks,
                                 region_table, rmse_of)


def _images(seed=0, shape=(12, 10, 3)):
    rng = np.random.default_rng(seed)
    names = ("P", "P0", "R0", "R1", "R2", "R3")
    return {n: rng.uniform(0.0, 2.0, shape) for n in names}


def test01_energies_sum_to_total_exactly():
    images = _images()
    a = attribute(images)
    total = sum(s.energy for s in a.steps)
    assert total == pytest.approx(a.total_energy, rel=1e-12, abs=1e-14)
    assert sum(s.energy_share for s in a.steps) == pytest.approx(1.0, rel=1e-9)
    assert sum(s.mse_share for s in a.steps) == pytest.approx(1.0, rel=1e-12)
    assert [s.key for s in a.steps] == [k for k, _, _ in STEPS]


def test02_known_steps():
    shape = (4, 4, 3)
    r3 = np.full(shape, 1.0)
    r2 = r3 + 0.1            # material step: R2 - R3 = +0.1
    r1 = r2 - 0.4            # indirect: R1 - R2 = -0.4
    r0 = r1 + 0.05           # area: R0 - R1 = +0.05
    p0 = r0.copy()           # model: 0
    p = p0 + 0.3             # ambient: +0.3
    a = attribute({"P": p, "P0": p0, "R0": r0, "R1": r1, "R2": r2, "R3": r3})
    got = {s.key: s.energy for s in a.steps}
    assert got == pytest.approx({"model": 0.0, "area": 0.05, "indirect": -0.4, "material": 0.1,
                                 "ambient": 0.3}, abs=1e-12)
    assert a.step("indirect").rmse == pytest.approx(0.4)
    assert a.ambient_recovers == pytest.approx(0.75)
    assert a.indirect_rmse_after_ambient == pytest.approx(0.1)
    assert a.total_energy == pytest.approx(0.05)


def test03_mask_and_empty_mask():
    images = _images(1)
    mask = np.zeros((12, 10), bool)
    mask[2:5, 3:7] = True
    a = attribute(images, mask=mask)
    assert a.pixels == 12
    assert a.total_energy == pytest.approx(energy((images["P"] - images["R3"])[2:5, 3:7]))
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
    noisy = base + rng.normal(0.0, sigma, shape[:2])[..., None]   # grey noise: same in Y
    images = {"P": base, "P0": base, "R0": base, "R1": base, "R2": noisy, "R3": noisy}
    var = {k: np.full(shape[:2], sigma ** 2 if k in ("R2", "R3") else 0.0)
           for k in ("R0", "R1", "R2", "R3")}
    a = attribute(images, variances=var)
    assert not a.step("indirect").beyond_noise            # R1 - R2: noise only
    assert a.step("indirect").noise_rmse == pytest.approx(sigma)
    shifted = dict(images, R2=noisy + 0.05, R3=noisy + 0.05)
    assert attribute(shifted, variances=var).step("indirect").beyond_noise
    assert a.step("ambient").beyond_noise                 # Phong - Phong: no noise known
