"""compare.shading.phong: hand-computed values, clamping, units, energy, numpy = Dr.Jit.

Every expected value below is worked out in the comment next to it from the
formulas of docs/design.md#radiometric-conventions; vectors point away from
the surface (l to the light, v to the eye), the normal is +z.
"""

import math

import numpy as np
import pytest

from compare.shading import phong as pm

Z = np.array([0.0, 0.0, 1.0])


def unit(*xyz):
    v = np.array(xyz, dtype=float)
    return v / np.linalg.norm(v)


def one(x):
    """The single value of a result of shape (), (1,) or (1, 1)."""
    return np.asarray(x).item()


def at(theta_deg, phi_deg=0.0):
    t, p = math.radians(theta_deg), math.radians(phi_deg)
    return np.array([math.sin(t) * math.cos(p), math.sin(t) * math.sin(p), math.cos(t)])


# ---------------------------------------------------------------- geometry


def test01_reflect_hand_values():
    np.testing.assert_allclose(pm.reflect(Z, Z), Z)  # normal incidence
    np.testing.assert_allclose(pm.reflect(at(30), Z), at(30, 180), atol=1e-15)
    np.testing.assert_allclose(pm.reflect([1.0, 0, 0], Z), [-1.0, 0, 0])  # grazing
    # below the horizon: 2 (-0.8) z - (0.6, 0, -0.8) = (-0.6, 0, -0.8), no clamping
    np.testing.assert_allclose(pm.reflect([0.6, 0, -0.8], Z), [-0.6, 0, -0.8], atol=1e-15)
    # reflect(l).v == reflect(v).l (the symmetry the BSDF relies on)
    l, v, n = unit(0.3, -0.2, 1.0), unit(-0.5, 0.1, 0.7), unit(0.1, 0.2, 1.0)
    assert np.dot(pm.reflect(l, n), v) == pytest.approx(np.dot(pm.reflect(v, n), l), abs=1e-15)


def test02_halfway_hand_values():
    np.testing.assert_allclose(pm.halfway([1.0, 0, 0], Z), unit(1, 0, 1))
    np.testing.assert_allclose(pm.halfway(Z, Z), Z)
    np.testing.assert_array_equal(pm.halfway(at(40), -at(40)), [0.0, 0.0, 0.0])  # l = -v
    # h bisects l and v: n.h = cos(30 deg) for l at 60 deg, v = n
    assert float(pm.halfway(at(60), Z) @ Z) == pytest.approx(math.cos(math.radians(30)))


# ---------------------------------------------------------------- terms


@pytest.mark.parametrize("cos, expected", [(1.0, 0.6), (0.5, 0.3), (0.0, 0.0), (-0.4, 0.0)])
def test03_lambert_clamps(cos, expected):
    assert one(pm.lambert(0.6, cos)) == pytest.approx(expected)
    assert pm.lambert_brdf(0.6) == pytest.approx(0.6 / math.pi)


@pytest.mark.parametrize("n", [0.0, 1.0, 10.0, 1000.0])
def test04_specular_terms(n):
    assert one(pm.phong_specular(0.4, 1.0, n)) == pytest.approx(0.4)  # mirror
    assert one(pm.phong_specular(0.4, 0.5, n)) == pytest.approx(0.4 * 0.5**n, rel=1e-12)
    for below in (0.0, -0.5):  # clamped, also for n = 0 (no 0^0 = 1)
        assert one(pm.phong_specular(0.4, below, n)) == 0.0
        assert one(pm.blinn_specular(0.4, below, n)) == 0.0
    # lobe: ks (n + 2) / (2 pi) at the mirror direction
    assert one(pm.normalized_phong_lobe(0.4, 1.0, n)) == pytest.approx(
        0.4 * (n + 2) / (2 * math.pi)
    )


def test05_specular_n1000_is_tiny_but_not_nan():
    # 0.5^1000 = 9.33e-302: representable in float64, must not become 0 or NaN
    assert one(pm.phong_specular(1.0, 0.5, 1000.0)) == pytest.approx(0.5**1000, rel=1e-9)
    assert one(pm.phong_specular(1.0, 0.999, 1000.0)) == pytest.approx(0.999**1000, rel=1e-12)


def test06_ambient_and_lights():
    np.testing.assert_allclose(pm.ambient(np.array([0.1, 0.2, 0.4]), 0.5), [0.05, 0.1, 0.2])
    # I = 4 W/sr at r = 2 m: I_i = 4 / (pi 4) = 1/pi W/(m^2 sr); E = 4 cos / 4
    assert pm.point_light_term(4.0, 2.0) == pytest.approx(1.0 / math.pi)
    assert one(pm.point_irradiance(4.0, 0.5, 2.0)) == pytest.approx(0.5)
    assert one(pm.point_irradiance(4.0, -0.3, 2.0)) == 0.0  # below horizon
    assert pm.directional_light_term(math.pi) == pytest.approx(1.0)


# ---------------------------------------------------------------- classic model


def test07_classic_normal_incidence():
    # l = v = n, I = 2 pi W/sr at r = 2: I_i = 2 pi / (4 pi) = 0.5;
    # L = 0.5 (0.5 * 1 + 0.3 * 1) = 0.4 for any n, Blinn too (h = n)
    li = pm.point_light_term(2 * math.pi, 2.0)
    for f in (pm.classic_phong, pm.blinn_phong):
        for n in (1.0, 1000.0):
            assert one(f(0.5, 0.3, n, Z, Z, Z, li)) == pytest.approx(0.4)


@pytest.mark.parametrize("n", [1.0, 10.0, 1000.0])
def test08_classic_60_degrees(n):
    kd, ks, li = 0.5, 0.3, 2.0
    l = at(60)
    # eye at the mirror direction: r.v = 1 -> L = 2 (0.5 cos60 + 0.3) = 1.1
    assert one(pm.classic_phong(kd, ks, n, Z, l, at(60, 180), li)) == pytest.approx(1.1)
    # eye on the normal: r.v = cos 60 = 0.5 -> L = 2 (0.25 + 0.3 * 0.5^n)
    assert one(pm.classic_phong(kd, ks, n, Z, l, Z, li)) == pytest.approx(2 * (0.25 + 0.3 * 0.5**n))
    # Blinn, eye on the normal: n.h = cos 30 -> L = 2 (0.25 + 0.3 cos30^n)
    assert one(pm.blinn_phong(kd, ks, n, Z, l, Z, li)) == pytest.approx(
        2 * (0.25 + 0.3 * math.cos(math.radians(30)) ** n)
    )


@pytest.mark.parametrize("f", [pm.classic_phong, pm.blinn_phong])
def test09_no_light_from_grazing_or_below(f):
    # grazing l: n.l = 0, the eye sits exactly at the mirror direction (r.v = 1) yet
    # no specular term is allowed (docs/design.md#phongs-light-term: no specular where n.l <= 0)
    assert one(f(0.5, 0.5, 1.0, Z, np.array([1.0, 0, 0]), np.array([-1.0, 0, 0]), 1.0)) == 0.0
    # light below the horizon, eye at its (below-horizon) mirror direction
    l = np.array([0.6, 0.0, -0.8])
    assert one(f(0.5, 0.5, 1.0, Z, l, pm.reflect(l, Z), 1.0)) == 0.0
    assert one(f(0.5, 0.5, 1.0, Z, l, Z, 1.0)) == 0.0


def test10_classic_negative_rv_clamps():
    # l at 45 deg, eye at grazing on the light's side: r.v = -sin45 < 0 -> diffuse only
    l = at(45)
    expected = 1.0 * 0.5 * math.cos(math.radians(45))
    for n in (0.0, 1.0):
        assert one(
            pm.classic_phong(0.5, 0.5, n, Z, l, np.array([1.0, 0, 0]), 1.0)
        ) == pytest.approx(expected)


def test11_classic_diffuse_is_lambert():
    # docs/design.md#phongs-light-term:
    # kd (n.l) I / (pi r^2) must equal (kd / pi) E exactly, E = I (n.l) / r^2
    rng = np.random.default_rng(1)
    l = rng.normal(size=(500, 3))
    l /= np.linalg.norm(l, axis=-1, keepdims=True)
    kd, intensity = np.array([0.2, 0.5, 0.9]), np.array([3.0, 1.0, 0.5])
    r = rng.uniform(0.5, 5.0, size=(500, 1))
    cos = l @ Z
    phong = pm.classic_phong(kd, 0.0, 10.0, Z, l, Z, pm.point_light_term(intensity, r))
    lam = pm.lambert_brdf(kd) * pm.point_irradiance(intensity, cos[:, None], r)
    np.testing.assert_allclose(phong, lam, rtol=1e-12, atol=1e-15)
    # directional light: E0 (n.l) kd / pi both ways
    np.testing.assert_allclose(
        pm.classic_phong(kd, 0.0, 1.0, Z, l, Z, pm.directional_light_term(2.0)),
        pm.lambert_brdf(kd) * 2.0 * np.maximum(cos, 0)[:, None],
        rtol=1e-12,
    )


# ---------------------------------------------------------------- normalized BRDF


@pytest.mark.parametrize("n", [1.0, 1000.0])
def test12_normalized_brdf_hand_values(n):
    kd, ks = 0.4, 0.5
    # mirror configuration: f = kd / pi + ks (n + 2) / (2 pi)
    mirror = kd / math.pi + ks * (n + 2) / (2 * math.pi)
    assert one(pm.normalized_phong_brdf(kd, ks, n, Z, Z, Z)) == pytest.approx(mirror)
    assert one(pm.normalized_phong_brdf(kd, ks, n, Z, at(50), at(50, 180))) == pytest.approx(mirror)
    # l at 60, v = n: r.v = 0.5
    assert one(pm.normalized_phong_brdf(kd, ks, n, Z, at(60), Z)) == pytest.approx(
        kd / math.pi + ks * (n + 2) / (2 * math.pi) * 0.5**n, rel=1e-12
    )
    # one-sided: 0 when l or v is at or below the horizon
    for l, v in ((np.array([1.0, 0, 0]), Z), (Z, np.array([0.6, 0, -0.8])), (-Z, Z)):
        assert one(pm.normalized_phong_brdf(kd, ks, n, Z, l, v)) == 0.0


def test13_normalized_brdf_is_reciprocal():
    rng = np.random.default_rng(2)
    a, b = rng.normal(size=(2, 200, 3))
    a[:, 2], b[:, 2] = np.abs(a[:, 2]), np.abs(b[:, 2])
    a /= np.linalg.norm(a, axis=-1, keepdims=True)
    b /= np.linalg.norm(b, axis=-1, keepdims=True)
    kd, ks = np.array([0.1, 0.2, 0.3]), np.array([0.5, 0.4, 0.3])
    np.testing.assert_allclose(
        pm.normalized_phong_brdf(kd, ks, 20.0, Z, a, b),
        pm.normalized_phong_brdf(kd, ks, 20.0, Z, b, a),
        rtol=1e-12,
    )


@pytest.mark.parametrize("n", [1.0, 10.0, 1000.0])
def test14_albedo_at_normal_incidence_is_exactly_kd_plus_ks(n):
    # the (n + 2) / (2 pi) normalization makes the lobe integrate to ks at normal incidence
    assert pm.directional_albedo(0.0, 1.0, n, 1.0) == pytest.approx(1.0, abs=3e-4)
    assert pm.directional_albedo(1.0, 0.0, n, 1.0) == pytest.approx(1.0, abs=1e-6)


def _check_energy_conservation(n):
    """kd + ks <= 1  =>  albedo <= 1 at every incident angle; lobe cut off below the horizon
    loses energy away from normal incidence.  3e-4 = quadrature error bound at n = 1000.
    The three "channels" are three (kd, ks) pairs: (0, 1), (0.5, 0.5), (0.9, 0.1)."""
    kd, ks = np.array([0.0, 0.5, 0.9]), np.array([1.0, 0.5, 0.1])
    for cos_v in (1.0, 0.8, 0.5, 0.2, 0.05):
        rho = pm.directional_albedo(kd, ks, n, cos_v, n_alpha=1000 if n < 200 else 2000)
        assert rho.shape == (3,) and np.all(rho <= 1.0 + 3e-4), (cos_v, rho)
        if cos_v < 1.0:
            assert rho[0] < 1.0 - 1e-3  # off normal incidence the lobe reflects less (cos, horizon)


@pytest.mark.parametrize("n", [1.0, 10.0, 200.0, 1000.0])
def test15_energy_conservation(n):
    _check_energy_conservation(n)


@pytest.mark.parametrize("n", [1.0, 10.0, 1000.0])
def test16_wrong_normalization_breaks_energy(monkeypatch, n):
    """The check above has teeth: run it on a BRDF whose lobe is normalized with
    (n + 3) / (2 pi) instead of (n + 2) / (2 pi) (patched into the module, so
    directional_albedo integrates the wrong lobe): the check must fail. Its
    albedo at normal incidence is (n + 3) / (n + 2) > 1 + 3e-4 for every n here
    (1003 / 1002 at n = 1000)."""
    right = pm.normalized_phong_brdf

    def wrong(kd, ks, shininess, n_, l, v):
        diffuse = right(kd, 0.0, shininess, n_, l, v)
        lobe = right(0.0, ks, shininess, n_, l, v)
        return diffuse + lobe * (shininess + 3.0) / (shininess + 2.0)

    monkeypatch.setattr(pm, "normalized_phong_brdf", wrong)
    assert pm.directional_albedo(0.0, 1.0, n, 1.0) == pytest.approx((n + 3) / (n + 2), rel=1e-3)
    with pytest.raises(AssertionError):
        _check_energy_conservation(n)


def test17_check_normalized_coefficients():
    pm.check_normalized_coefficients([0.5, 0.2, 0.0], [0.5, 0.8, 1.0], 10.0)
    with pytest.raises(ValueError, match="exceeds 1"):
        pm.check_normalized_coefficients(0.6, 0.5, 10.0)
    with pytest.raises(ValueError, match="kd"):
        pm.check_normalized_coefficients(-0.1, 0.5, 10.0)
    with pytest.raises(ValueError, match="shininess"):
        pm.check_normalized_coefficients(0.5, 0.5, -1.0)


# ---------------------------------------------------------------- arrays, NaN, Dr.Jit


def _random_config(rng, count):
    def dirs():
        d = rng.normal(size=(count, 3))
        d[:, 2] = np.abs(d[:, 2]) * rng.choice([1.0, 1.0, 1.0, -1.0], size=count)
        return d / np.linalg.norm(d, axis=-1, keepdims=True)

    n = rng.normal(size=(count, 3)) * 0.2 + Z
    return n / np.linalg.norm(n, axis=-1, keepdims=True), dirs(), dirs()


def test18_image_shaped_input_matches_per_pixel():
    rng = np.random.default_rng(3)
    n, l, v = (a.reshape(4, 5, 3) for a in _random_config(rng, 20))
    kd, ks = np.array([0.2, 0.4, 0.6]), np.array([0.3, 0.3, 0.3])
    image = pm.classic_phong(kd, ks, 12.0, n, l, v, 1.5)
    assert image.shape == (4, 5, 3)
    for i, j in [(0, 0), (3, 4), (2, 1)]:
        np.testing.assert_allclose(
            image[i, j], pm.classic_phong(kd, ks, 12.0, n[i, j], l[i, j], v[i, j], 1.5)
        )


def test19_nan_input_propagates_without_crashing():
    """A NaN in a direction, the normal or the light term must come out as NaN
    (no crash, and no fake finite radiance); finite pixels beside it stay exact."""
    nan_l = np.array([np.nan, 0, 1])
    with np.errstate(invalid="ignore"):
        for f in (pm.classic_phong, pm.blinn_phong):
            assert np.isnan(f(0.5, 0.5, 10.0, Z, nan_l, Z, 1.0)).all(), f.__name__
            assert np.isnan(f(0.5, 0.5, 10.0, nan_l, Z, Z, 1.0)).all(), f.__name__
            assert np.isnan(f(0.5, 0.5, 10.0, Z, Z, Z, np.nan)).all(), f.__name__
        # per pixel: the NaN stays in its pixel
        l = np.stack([Z, nan_l, at(60)])
        out = pm.classic_phong(np.array([0.5, 0.4, 0.3]), 0.3, 10.0, Z, l, Z, 2.0)
    assert out.shape == (3, 3)
    assert np.isnan(out[1]).all() and np.isfinite(out[[0, 2]]).all()
    np.testing.assert_allclose(out[0], 2.0 * (np.array([0.5, 0.4, 0.3]) + 0.3))  # l = v = n
    np.testing.assert_allclose(out[2], 2.0 * (np.array([0.5, 0.4, 0.3]) * 0.5 + 0.3 * 0.5**10))


def test19_nan_input_propagates_through_the_normalized_brdf():
    with np.errstate(invalid="ignore"):
        f = pm.normalized_phong_brdf(0.5, 0.5, 10.0, Z, Z, np.array([np.inf, 0, 1]))
        g = pm.normalized_phong_brdf(0.5, 0.5, 10.0, Z, np.array([np.nan, 0, 1]), Z)
    assert f.shape == (1,) and g.shape == (1,)
    assert np.isnan(f).all() and np.isnan(g).all()


def test20_drjit_inputs_give_the_numpy_answer():
    """The renderer calls these on Dr.Jit types: same numbers (float32) as numpy."""
    from compare.backend import mitsuba

    mi = mitsuba()
    import drjit as dr

    rng = np.random.default_rng(4)
    n, l, v = _random_config(rng, 1000)
    kd, ks, shin = np.array([0.2, 0.4, 0.6]), np.array([0.5, 0.3, 0.1]), 15.0
    li = rng.uniform(0.1, 2.0, size=(1000, 1))
    N, L, V = (mi.Vector3f(*a.T.astype(np.float32)) for a in (n, l, v))
    KD, KS = mi.Color3f(*kd.tolist()), mi.Color3f(*ks.tolist())
    LI = mi.Float(li[:, 0].astype(np.float32))

    def close(dr_value, np_value, **kw):
        got = np.array(dr_value)
        got = got.T if got.ndim == 2 else got[:, None]
        np.testing.assert_allclose(got, np.broadcast_to(np_value, got.shape), **kw)

    tol = dict(rtol=2e-4, atol=2e-5)
    close(pm.reflect(L, N), pm.reflect(l, n), **tol)
    close(pm.halfway(L, V), pm.halfway(l, v), **tol)
    close(
        pm.classic_phong(KD, KS, shin, N, L, V, LI),
        pm.classic_phong(kd, ks, shin, n, l, v, li),
        **tol,
    )
    close(
        pm.blinn_phong(KD, KS, shin, N, L, V, LI), pm.blinn_phong(kd, ks, shin, n, l, v, li), **tol
    )
    close(
        pm.normalized_phong_brdf(KD, KS, shin, N, L, V),
        pm.normalized_phong_brdf(kd, ks, shin, n, l, v),
        **tol,
    )
    close(
        pm.point_irradiance(3.0, dr.dot(N, L), LI),
        pm.point_irradiance(3.0, np.sum(n * l, -1, keepdims=True), li),
        **tol,
    )
    # clamped power on Dr.Jit: 0 below the horizon also for n = 0 (dr.power(0, 0) is NaN)
    assert np.array(pm.phong_specular(1.0, mi.Float([-0.5, 0.0, 0.5]), 0.0)).tolist() == [
        0.0,
        0.0,
        1.0,
    ]
    assert np.array(pm.phong_specular(1.0, mi.Float([0.0, 0.5]), mi.Float(0.0))).tolist() == [
        0.0,
        1.0,
    ]
    h = pm.halfway(mi.Vector3f(0, 0, 1), mi.Vector3f(0, 0, -1))
    assert np.array(h).ravel().tolist() == [0.0, 0.0, 0.0]


# ---------------------------------------------------------- spots, attenuation


def test21_spot_falloffs_closed_forms():
    """opengl: cos(gamma)^e inside the cutoff, 0 outside; mitsuba: 1 in the beam,
    linear in gamma to 0 at the cutoff (Mitsuba's falloff_curve)."""
    gamma = np.radians(np.linspace(0.0, 89.0, 891))[:, None]
    cos = np.cos(gamma)
    cut, beam = math.radians(40.0), math.radians(25.0)
    for e in (0.0, 1.0, 7.5, 100.0):
        f = pm.spot_falloff_opengl(cos, cut, e)
        expected = np.where(gamma < cut - 1e-12, np.cos(gamma) ** e, 0.0)
        np.testing.assert_allclose(f, expected, rtol=1e-12, atol=0)
    f = pm.spot_falloff_mitsuba(cos, cut, beam)
    expected = np.clip((cut - gamma) / (cut - beam), 0.0, 1.0)
    np.testing.assert_allclose(f, expected, rtol=0, atol=1e-12)
    assert f.shape == cos.shape and (f[gamma <= beam] == 1).all() and (f[gamma >= cut] == 0).all()
    # no band (beam = cutoff): a hard edge, finite everywhere
    hard = pm.spot_falloff_mitsuba(cos, cut, cut)
    np.testing.assert_array_equal(hard, np.where(gamma < cut - 1e-12, 1.0, 0.0))
    # the two differ: the band is linear in the angle, not a power of the cosine
    assert np.abs(pm.spot_falloff_opengl(cos, cut, 4.0) - f).max() > 0.2


def test22_attenuated_terms():
    """I / (pi (kc + kl d + kq d^2)) and I cos / (kc + kl d + kq d^2); (0, 0, 1)
    is the inverse square bit for bit."""
    d = np.array([[0.3], [1.0], [2.7]])
    cos = np.array([[0.5], [-0.2], [1.0]])
    k = (0.5, 0.25, 2.0)
    denom = 0.5 + 0.25 * d + 2.0 * d * d
    np.testing.assert_allclose(
        pm.attenuated_light_term(6.0, d, k), 6.0 / (math.pi * denom), rtol=1e-14
    )
    np.testing.assert_allclose(
        pm.attenuated_irradiance(6.0, cos, d, k), 6.0 * np.maximum(cos, 0) / denom, rtol=1e-14
    )
    assert (pm.attenuated_light_term(6.0, d, (0, 0, 1)) == pm.point_light_term(6.0, d)).all()
    assert (
        pm.attenuated_irradiance(6.0, cos, d, (0, 0, 1)) == pm.point_irradiance(6.0, cos, d)
    ).all()


def test23_spot_and_attenuation_drjit_match_numpy():
    from compare.backend import mitsuba

    mi = mitsuba()
    cos = np.cos(np.radians(np.linspace(0.0, 50.0, 101)))
    cut, beam = math.radians(40.0), math.radians(25.0)
    c32 = mi.Float(cos.astype(np.float32))
    np.testing.assert_allclose(
        np.array(pm.spot_falloff_mitsuba(c32, cut, beam)),
        pm.spot_falloff_mitsuba(cos, cut, beam),
        atol=2e-5,
    )
    np.testing.assert_allclose(
        np.array(pm.spot_falloff_opengl(c32, cut, 5.0)),
        pm.spot_falloff_opengl(cos, cut, 5.0),
        atol=2e-6,
    )
    d = mi.Float([0.5, 1.0, 3.0])
    np.testing.assert_allclose(
        np.array(pm.attenuated_light_term(2.0, d, (1, 0.5, 0.25))),
        pm.attenuated_light_term(2.0, np.array([0.5, 1.0, 3.0]), (1, 0.5, 0.25)),
        rtol=1e-6,
    )


# ---------------------------------------------------------------- refraction


@pytest.mark.parametrize(
    "ior, theta_deg", [(1.5, 0.0), (1.5, 30.0), (1.33, 60.0), (2.4, 85.0), (0.8, 20.0)]
)
def test_refract_obeys_snells_law(ior, theta_deg):
    """sin(theta_i) = ior sin(theta_t) entering the front face; the ray stays in
    the plane of d and n; leaving through a parallel face restores d."""
    theta = math.radians(theta_deg)
    n = np.array([0.0, 1.0, 0.0])
    d = np.array([math.sin(theta), -math.cos(theta), 0.0])
    t, tir = pm.refract(d, n, ior)
    assert not tir
    assert np.linalg.norm(t) == pytest.approx(1.0)
    assert t[1] < 0 and t[2] == 0.0
    assert math.sin(theta) == pytest.approx(ior * t[0], abs=1e-12)
    back, tir = pm.refract(t, -n, ior)  # the far face of a slab: its normal points down
    np.testing.assert_allclose(back, d, atol=1e-12)
    assert not tir


def test_refract_total_internal_reflection_mirrors():
    """Leaving glass (n = 1.5) beyond the critical angle asin(1 / 1.5) = 41.8
    degrees the ray is mirrored; just inside it, it grazes out."""
    n = np.array([0.0, 1.0, 0.0])
    for deg, expect_tir in [(41.0, False), (42.5, True), (80.0, True)]:
        th = math.radians(deg)
        d = np.array([math.sin(th), math.cos(th), 0.0])  # going up, leaving the front
        t, tir = pm.refract(d, n, 1.5)
        assert bool(tir) == expect_tir, deg
        if expect_tir:
            np.testing.assert_allclose(t, [d[0], -d[1], 0.0], atol=1e-12)
        else:
            assert t[1] > 0 and 1.5 * math.sin(th) == pytest.approx(t[0], abs=1e-12)


def test_refract_matches_between_numpy_and_drjit():
    from compare.backend import mitsuba

    mi = mitsuba()
    rng = np.random.default_rng(4)
    d = rng.normal(size=(50, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    n = rng.normal(size=(50, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    ior = rng.uniform(1.0, 2.5, 50)
    t_np, tir_np = pm.refract(d, n, ior[:, None])
    vec = lambda a: mi.Vector3f(*[mi.Float(a[:, k].astype(np.float32)) for k in range(3)])
    t_dr, tir_dr = pm.refract(vec(d), vec(n), mi.Float(ior.astype(np.float32)))
    np.testing.assert_allclose(np.asarray(t_dr).T, t_np, atol=2e-5)
    np.testing.assert_array_equal(np.asarray(tir_dr), tir_np)
