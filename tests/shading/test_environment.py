"""compare.shading.environment: Mitsuba's lat-long map, SH irradiance, Phong
prefiltering and median cut, against Mitsuba and closed forms.

Directions are unit vectors in the map's local frame pointing from the scene
toward the sky; y is up. "The map" is the continuous radiance Mitsuba renders
from the texels (bilinear between nodes at u = (i + 0.5) / W, v = j / (H - 1)),
checked against Mitsuba first (test01-test03); every brute-force reference
below integrates that function with Gauss-Legendre points on each piece
between nodes (exact for it, up to the smoothness of the other factor).
"""

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from compare.colorimetry import LUMINANCE_WEIGHTS
from compare.shading import environment as env

RNG_SEED = 20260521


def unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def random_directions(n, seed=0):
    return unit(np.random.default_rng(seed).normal(size=(n, 3)))


def map_quadrature(H, W, q=6):
    """Points (N, 3) and weights (N,) (sr) integrating the bilinear map of an
    (H, W) grid times a smooth function: q Gauss-Legendre points on each piece
    between nodes, in theta (with sin theta) and in phi."""
    x, w = np.polynomial.legendre.leggauss(q)
    t = (x + 1.0) / 2.0
    a, D = math.pi / (H - 1), 2.0 * math.pi / W
    theta = ((np.arange(H - 1)[:, None] + t) * a).ravel()
    w_theta = np.tile(w * a / 2.0, H - 1) * np.sin(theta)
    phi = ((np.arange(W)[:, None] + 0.5 + t) * D).ravel()
    w_phi = np.tile(w * D / 2.0, W)
    T, P = np.meshgrid(theta, phi, indexing="ij")
    d = np.stack([np.sin(P) * np.sin(T), np.cos(T), -np.cos(P) * np.sin(T)], axis=-1)
    return d.reshape(-1, 3), (w_theta[:, None] * w_phi[None, :]).ravel()


def brute_irradiance(L, normals, q=6):
    """E(n) = integral of L(w) max(0, n.w) dw, brute force over the map."""
    d, w = map_quadrature(*L.shape[:2], q)
    values = env.environment_radiance(L, d)
    return np.maximum(0.0, np.asarray(normals) @ d.T) @ (values * w[:, None])


def brute_prefiltered(L, directions, n, q=6):
    """S_n(r) = (n + 1) / (2 pi) integral of L(w) max(0, r.w)^n dw, brute force."""
    d, w = map_quadrature(*L.shape[:2], q)
    values = env.environment_radiance(L, d) * w[:, None]
    out = []
    for r in np.atleast_2d(directions):
        dot = d @ r
        lobe = np.zeros_like(dot)
        lobe[dot > 0] = dot[dot > 0] ** n
        out.append((n + 1) / (2 * math.pi) * (lobe @ values))
    return np.array(out)


def sky_map(H, W, sun=None, sun_radiance=0.0, sun_radius=0.0):
    """A smooth sky: brighter and bluer toward +y, a dim ground; optionally a
    disc of radiance ``sun_radiance`` within ``sun_radius`` rad of ``sun``."""
    d = env.texel_directions(H, W)
    up = np.clip(d[..., 1], 0.0, 1.0)
    L = (0.3 + 0.7 * up)[..., None] * np.array([0.5, 0.7, 1.0]) + 0.05
    if sun is not None:
        L[np.arccos(np.clip(d @ unit(sun), -1, 1)) <= sun_radius] += sun_radiance
    return L


# ----------------------------------------------------------------------------
# The mapping, against Mitsuba


@pytest.fixture(scope="module")
def mitsuba_envmap():
    """A small map with random texels and one bright texel, W not a power of
    two, loaded as Mitsuba's envmap (float32 values Mitsuba keeps as given:
    a float32 RGB bitmap is not gamma-converted in the RGB variants)."""
    from compare.backend import mitsuba  # noqa: PLC0415 - Mitsuba only for the tests that need it

    mi = mitsuba()
    import drjit as dr  # noqa: PLC0415 - after the backend has set the variant

    rng = np.random.default_rng(RNG_SEED)
    L = rng.uniform(0.1, 2.0, size=(7, 12, 3)).astype(np.float32)
    L[3, 5] = [50.0, 40.0, 30.0]
    emitter = mi.load_dict({"type": "envmap", "bitmap": mi.Bitmap(L)})

    def evaluate(directions):
        d = np.asarray(directions, dtype=np.float32)
        si = dr.zeros(mi.SurfaceInteraction3f, len(d))
        si.wi = mi.Vector3f(*(-d.T))  # wi points back along the escaping ray
        return np.asarray(emitter.eval(si), dtype=np.float64).T

    return mi, dr, emitter, L.astype(np.float64), evaluate


def test01_radiance_lookup_is_mitsubas(mitsuba_envmap):
    """environment_radiance equals Mitsuba's envmap eval in 20000 random
    directions, to float32 rounding (1e-5 relative); the texel nodes (rows
    1 .. H - 2: the pole rows are one direction each) give the texel value.
    The alternatives one might guess are rejected: rows at v = (j + 0.5) / H,
    or columns at u = i / W, miss by far more than that."""
    _, _, _, L, evaluate = mitsuba_envmap
    d = random_directions(20000, seed=1)
    ours, theirs = env.environment_radiance(L, d), evaluate(d)
    scale = np.abs(theirs).max()
    assert np.abs(ours - theirs).max() <= 1e-5 * scale
    nodes = env.texel_directions(*L.shape[:2])[1:-1].reshape(-1, 3)
    assert np.abs(evaluate(nodes) - L[1:-1].reshape(-1, 3)).max() <= 1e-5 * scale

    H, W = L.shape[:2]
    uv = env.direction_to_uv(d)
    for wrong in (
        np.stack(
            [uv[:, 0], np.clip((uv[:, 1] * H - 0.5) / (H - 1), 0, 1)], -1
        ),  # (j + 0.5) / H rows
        np.stack([uv[:, 0] + 0.5 / W, uv[:, 1]], -1),  # columns at i / W
    ):
        assert np.abs(env._bilinear(L, wrong) - theirs).max() > 100 * 1e-5 * scale


def test02_uv_and_directions_are_mitsubas(mitsuba_envmap):
    """Mitsuba's sample_direction returns (uv, d) pairs: uv_to_direction(uv)
    is its d and direction_to_uv(d) its uv (u modulo 1), to float32 rounding."""
    mi, dr, emitter, _, _ = mitsuba_envmap
    rng = np.random.default_rng(2)
    n = 5000
    sample = mi.Point2f(*rng.uniform(size=(2, n)).astype(np.float32))
    ds, _ = emitter.sample_direction(dr.zeros(mi.Interaction3f, n), sample)
    uv = np.asarray(ds.uv, dtype=np.float64).T
    d = np.asarray(ds.d, dtype=np.float64).T
    np.testing.assert_allclose(env.uv_to_direction(uv), d, atol=2e-6)
    got = env.direction_to_uv(unit(d))
    du = (got[:, 0] - uv[:, 0] + 0.5) % 1.0 - 0.5
    assert np.abs(du).max() < 2e-6 and np.abs(got[:, 1] - uv[:, 1]).max() < 2e-5


def test03_texel_solid_angles_integrate_mitsubas_map(mitsuba_envmap):
    """sum(L * texel_solid_angles) is the integral of Mitsuba's radiance over
    the sphere: Gauss-Legendre of Mitsuba's own eval agrees to 1e-6 (float32
    texels); the weights sum to 4 pi to float rounding and match their closed
    form (1 - sin a / a at the poles, 2 sin(theta) (1 - cos a) / a inside)."""
    _, _, _, L, evaluate = mitsuba_envmap
    d, w = map_quadrature(*L.shape[:2], q=8)
    mitsuba_power = (evaluate(d) * w[:, None]).sum(0)
    np.testing.assert_allclose(env.environment_power(L), mitsuba_power, rtol=1e-6)
    for H, W in ((3, 2), (7, 12), (512, 1024)):
        omega = env.texel_solid_angles(H, W)
        assert omega.shape == (H, W)
        assert omega.sum() == pytest.approx(4 * math.pi, rel=1e-13)
        a = math.pi / (H - 1)
        assert omega[0, 0] == pytest.approx(2 * math.pi / W * (1 - math.sin(a) / a), rel=1e-13)
    # The theta weights are the tents' integrals against sin: Gauss-Legendre agrees.
    pts, wts = env._row_quadrature(9)
    np.testing.assert_allclose(wts.sum(1), env._row_weights(9), rtol=1e-13)


def test04_mapping_round_trip_and_axes():
    """u = 0 looks along -z, u = 1/4 along +x, v = 0 is +y (up); uv -> d -> uv
    is the identity; texel_directions are unit vectors at the nodes."""
    np.testing.assert_allclose(env.uv_to_direction([0.0, 0.5]), [0, 0, -1], atol=1e-15)
    np.testing.assert_allclose(env.uv_to_direction([0.25, 0.5]), [1, 0, 0], atol=1e-15)
    np.testing.assert_allclose(env.uv_to_direction([0.3, 0.0]), [0, 1, 0], atol=1e-15)
    rng = np.random.default_rng(3)
    uv = np.stack([rng.uniform(0, 1, 1000), rng.uniform(0.001, 0.999, 1000)], -1)
    np.testing.assert_allclose(env.direction_to_uv(env.uv_to_direction(uv)), uv, atol=1e-12)
    d = env.texel_directions(5, 8)
    np.testing.assert_allclose(np.linalg.norm(d, axis=-1), 1.0, rtol=1e-15)
    np.testing.assert_allclose(env.direction_to_uv(d[2, 3])[0], 3.5 / 8, rtol=1e-14)
    np.testing.assert_allclose(env.direction_to_uv(d[2, 3])[1], 0.5, rtol=1e-14)


# ----------------------------------------------------------------------------
# Spherical harmonics


def test05_sh_basis_is_orthonormal():
    """The Gram matrix of sh9_basis under an exact quadrature (Gauss-Legendre in
    cos(theta), uniform in phi: exact for degree-4 polynomials) is the identity."""
    x, w = np.polynomial.legendre.leggauss(8)
    phi = (np.arange(16) + 0.5) * (2 * math.pi / 16)
    C, P = np.meshgrid(x, phi, indexing="ij")
    S = np.sqrt(1 - C * C)
    d = np.stack([S * np.cos(P), S * np.sin(P), C], -1).reshape(-1, 3)
    weights = np.repeat(w, 16) * (2 * math.pi / 16)
    Y = env.sh9_basis(d)
    np.testing.assert_allclose((Y * weights[:, None]).T @ Y, np.eye(9), atol=1e-13)


@pytest.mark.parametrize("H, W", [(3, 2), (8, 16), (33, 50)])
def test06_constant_map_gives_pi_L0(H, W):
    """A constant map L0: c00 = 2 sqrt(pi) L0, the rest 0, and E = pi L0 at
    every normal, to float rounding (the projection is exact for the bilinear map)."""
    L0 = np.array([0.3, 1.0, 2.5])
    c = env.sh9_project(np.broadcast_to(L0, (H, W, 3)))
    np.testing.assert_allclose(c[0], 2 * math.sqrt(math.pi) * L0, rtol=1e-13)
    assert np.abs(c[1:]).max() < 1e-13
    E = env.sh9_irradiance(c, random_directions(500))
    np.testing.assert_allclose(E, np.broadcast_to(math.pi * L0, E.shape), rtol=1e-13)


def test07_projection_of_a_basis_function():
    """A map sampled from 1 + Y_k / 2 projects onto 2 sqrt(pi) e_0 + e_k / 2
    within the map's interpolation error: |L_map - L| <= (h_t^2 + h_p^2) / 8
    max|d2 Y| with max|d2 Y| <= 4 * 1.0925 (the largest band-2 constant), and
    |delta c| <= sqrt(4 pi) max|L_map - L| (Cauchy-Schwarz)."""
    H, W = 32, 64
    d = env.texel_directions(H, W)
    Y = env.sh9_basis(d.reshape(-1, 3)).reshape(H, W, 9)
    tol = (
        math.sqrt(4 * math.pi)
        * ((math.pi / (H - 1)) ** 2 + (2 * math.pi / W) ** 2)
        / 8
        * 4
        * 1.0925
    )
    for k in range(9):
        L = np.repeat((1.0 + 0.5 * Y[..., k] / np.abs(Y[..., k]).max() * 0.9)[..., None], 3, -1)
        scale = 0.5 * 0.9 / np.abs(Y[..., k]).max()
        want = np.zeros(9)
        want[0] += 2 * math.sqrt(math.pi)
        want[k] += scale
        np.testing.assert_allclose(env.sh9_project(L)[:, 1], want, atol=tol * scale)


def clamped_cosine_exact(gamma):
    """E for L(w) = max(0, w.a) at a normal gamma away from a: the integral of
    two clamped cosines, over the lune where both are positive,
    (2/3) ((pi - gamma) cos gamma + sin gamma): 2 pi / 3 at 0 (= integral of
    cos^2 over the hemisphere), 2/3 at pi / 2, 0 at pi."""
    return (2.0 / 3.0) * ((math.pi - gamma) * np.cos(gamma) + np.sin(gamma))


def clamped_cosine_order2(x):
    """Its order-2 SH irradiance by Funk-Hecke: sum_l (2l + 1) / (4 pi) A_l^2 P_l(x)
    = pi / 4 + (pi / 3) x + (5 pi / 64) P2(x), x = cos gamma."""
    return math.pi / 4 + math.pi / 3 * x + 5 * math.pi / 64 * 0.5 * (3 * x * x - 1)


def test08_clamped_cosine_map():
    """L(w) = max(0, w.a), a generic axis. The hand-derived irradiance is itself
    checked by brute force (1e-5). The SH irradiance is its order-2 truncation
    within the map's interpolation error pi (h_t^2 + h_p^2) / 8 (|d2 L| <= 1;
    measured: a third of it), and differs from the exact irradiance by at most
    the truncated tail sum_{l >= 3} (2l + 1) / (4 pi) A_l^2 = 0.01636 (plus the
    same interpolation error). A wrong band weight A2 = pi / 2 is rejected."""
    a = unit([0.3, 0.5, 0.8])
    normals = random_directions(400, seed=4)
    x = normals @ a
    gamma = np.arccos(np.clip(x, -1, 1))
    # The closed form against the node rule on the true function (error ~ h^2).
    fine = env.texel_directions(401, 800).reshape(-1, 3)
    weight = env.texel_solid_angles(401, 800).ravel() * np.maximum(0, fine @ a)
    check = np.maximum(0, normals[:20] @ fine.T) @ weight
    np.testing.assert_allclose(check, clamped_cosine_exact(gamma[:20]), atol=1e-4)

    H, W = 64, 128
    L = np.repeat(np.maximum(0, env.texel_directions(H, W) @ a)[..., None], 3, -1)
    c = env.sh9_project(L)
    E = env.sh9_irradiance(c, normals)[:, 0]
    interp = math.pi * ((math.pi / (H - 1)) ** 2 + (2 * math.pi / W) ** 2) / 8
    assert np.abs(E - clamped_cosine_order2(x)).max() <= interp
    assert np.abs(E - clamped_cosine_exact(gamma)).max() <= 0.01636 + interp
    band = np.repeat([math.pi, 2 * math.pi / 3, math.pi / 2], [1, 3, 5])
    wrong = (env.sh9_basis(normals) * band) @ c[:, 0]
    assert np.abs(wrong - clamped_cosine_order2(x)).max() > 10 * interp


def test09_single_texel_rings_as_the_order2_delta():
    """One bright texel of power P at node direction d: the SH irradiance is
    the order-2 delta P (1/4 + x/2 + (5/16) P2(x)), x = n.d, within P sigma^2,
    sigma^2 = (h_t^2 + h_p^2 sin^2 theta) / 6 the tent's spread (the bands
    shrink by l (l + 1) sigma^2 / 4; measured 0.75 P sigma^2). Against brute
    force of the true irradiance (about P max(0, x)): 17/16 P facing the
    texel (6 % above), -19/480 P at x = -8/15 and P / 16 at x = -1, where the
    truth is 0: the known ringing."""
    H, W, j, i = 32, 64, 10, 13
    L = np.zeros((H, W, 3))
    L[j, i] = 1000.0
    P = env.environment_power(L)[0]
    d = env.texel_directions(H, W)[j, i]
    c = env.sh9_project(L)
    normals = random_directions(2000, seed=5)
    x = normals @ d
    E = env.sh9_irradiance(c, normals)[:, 0]
    delta = P * (0.25 + x / 2 + 5 / 16 * 0.5 * (3 * x * x - 1))
    theta = math.pi * j / (H - 1)
    sigma2 = ((math.pi / (H - 1)) ** 2 + (2 * math.pi / W * math.sin(theta)) ** 2) / 6
    assert np.abs(E - delta).max() <= P * sigma2

    # Facing the texel, opposite it, and at the minimum of the order-2 kernel.
    perp = unit(np.cross(d, [0.0, 0.0, 1.0]))
    probes = np.array([d, -d, -8 / 15 * d + math.sqrt(1 - (8 / 15) ** 2) * perp])
    sh = env.sh9_irradiance(c, probes)[:, 0] / P
    truth = brute_irradiance(L, probes, q=8)[:, 0] / P
    np.testing.assert_allclose(truth, [1.0, 0.0, 0.0], atol=2 * sigma2)
    np.testing.assert_allclose(sh, [17 / 16, 1 / 16, -19 / 480], atol=sigma2)
    assert sh[0] / truth[0] == pytest.approx(17 / 16, abs=2 * sigma2)


def test10_irradiance_matrix_is_the_same_irradiance():
    """R&H's quadratic form gives sh9_irradiance's numbers (1e-12), and its
    constants are the paper's (0.429043, 0.511664, 0.743125, 0.886227, 0.247708;
    its c3 is 3 (pi / 4) 0.315392 = 0.7431239 rounded up by 1e-6)."""
    L = sky_map(16, 32, sun=[0.2, 0.9, 0.1], sun_radiance=50.0, sun_radius=0.3)
    c = env.sh9_project(L)
    M = env.sh9_irradiance_matrix(c)
    n = random_directions(300, seed=6)
    h = np.concatenate([n, np.ones((len(n), 1))], axis=1)
    E = np.einsum("ni,cij,nj->nc", h, M, h)
    np.testing.assert_allclose(E, env.sh9_irradiance(c, n), rtol=1e-12, atol=1e-12)
    unit_l22 = np.zeros((9, 3))
    unit_l22[8] = 1.0
    unit_l00 = np.zeros((9, 3))
    unit_l00[0] = 1.0
    unit_l20 = np.zeros((9, 3))
    unit_l20[6] = 1.0
    unit_l11 = np.zeros((9, 3))
    unit_l11[3] = 1.0
    assert env.sh9_irradiance_matrix(unit_l22)[0, 0, 0] == pytest.approx(0.429043, abs=1e-6)
    assert env.sh9_irradiance_matrix(unit_l11)[0, 0, 3] == pytest.approx(0.511664, abs=1e-6)
    unit_l2m2 = np.zeros((9, 3))
    unit_l2m2[4] = 1.0
    assert env.sh9_irradiance_matrix(unit_l2m2)[0, 0, 1] == pytest.approx(0.429043, abs=1e-6)
    assert env.sh9_irradiance_matrix(unit_l20)[0, 2, 2] == pytest.approx(0.743125, abs=2e-6)
    assert env.sh9_irradiance_matrix(unit_l00)[0, 3, 3] == pytest.approx(0.886227, abs=1e-6)
    assert -env.sh9_irradiance_matrix(unit_l20)[0, 3, 3] == pytest.approx(0.247708, abs=1e-6)


def test11_sh_irradiance_of_a_sky_against_brute_force():
    """On a smooth sky the nine coefficients give the brute-force irradiance
    within the truncation error R&H report (under 3 % of the mean here)."""
    L = sky_map(32, 64)
    c = env.sh9_project(L)
    n = random_directions(200, seed=7)
    E, truth = env.sh9_irradiance(c, n), brute_irradiance(L, n, q=4)
    assert np.abs(E - truth).max() <= 0.03 * truth.mean()


# ----------------------------------------------------------------------------
# Phong prefiltering

EXPONENTS = (1.0, 10.0, 100.0, 1000.0)


def test12_prefiltered_constant_map_is_the_constant():
    """S_n of a constant map is the constant for every n (the lobe integrates
    to 1), also n = 0 and beyond the working grid's cap (n = 1e5); 1e-10 is the
    FFT's rounding on a lobe that peaked."""
    L0 = np.array([0.2, 0.5, 3.0])
    S = env.prefilter_phong(np.broadcast_to(L0, (6, 10, 3)), [0, 1, 37.5, 1000, 1e5], (5, 8))
    assert S.shape == (5, 5, 8, 3)
    np.testing.assert_allclose(S, np.broadcast_to(L0, S.shape), rtol=1e-10)


def polynomial_map(H, W):
    """L(w) = c0 + c1.w + w^T Q w per channel scale, positive everywhere."""
    c0, c1 = 2.0, np.array([0.0, 0.6, 0.2])
    a = unit([0.6, 0.0, 0.8])
    Q = 0.5 * np.outer(a, a)
    d = env.texel_directions(H, W)
    base = c0 + d @ c1 + np.einsum("hwi,ij,hwj->hw", d, Q, d)
    return base[..., None] * np.array([0.5, 0.8, 1.0]), (c0, c1, Q)


def test13_prefiltered_polynomial_by_funk_hecke():
    """For L = c0 + c1.w + w^T Q w, Funk-Hecke with the kernel max(0, t)^n
    scales band l by lambda_l = (n + 1) int_0^1 t^n P_l(t) dt: lambda_1 =
    (n + 1) / (n + 2), lambda_2 = n / (n + 3), so S_n(r) = c0 + tr Q / 3 +
    lambda_1 c1.r + lambda_2 (r^T Q r - tr Q / 3). The output nodes agree
    within the map's interpolation error (h_t^2 + h_p^2) / 8 (|c1| + 4 |Q|)
    plus 0.05 % of S (the quadrature; measured 0.02 %). The same comparison
    with the exponent 1.5 n is rejected for n <= 100 (at n = 1000 S_n is within
    the tolerance of L itself, whatever the exponent)."""
    H, W = 64, 128
    L, (c0, c1, Q) = polynomial_map(H, W)
    h, w = 9, 16
    S = env.prefilter_phong(L, EXPONENTS, (h, w))
    r = env.texel_directions(h, w)
    trQ = np.trace(Q)
    rQr = np.einsum("hwi,ij,hwj->hw", r, Q, r)
    interp = (
        ((math.pi / (H - 1)) ** 2 + (2 * math.pi / W) ** 2)
        / 8
        * (np.linalg.norm(c1) + 4 * np.linalg.norm(Q, 2))
    )
    for k, n in enumerate(EXPONENTS):
        for exponent, should_pass in ((n, True), (1.5 * n, False)):
            l1, l2 = (exponent + 1) / (exponent + 2), exponent / (exponent + 3)
            want = (c0 + trQ / 3 + l1 * (r @ c1) + l2 * (rQr - trQ / 3))[..., None] * np.array(
                [0.5, 0.8, 1.0]
            )
            ok = np.all(np.abs(S[k] - want) <= interp + 5e-4 * np.abs(want))
            if should_pass or n <= 100:
                assert ok == should_pass, (n, exponent)


@pytest.fixture(scope="module")
def sun_sky():
    """A 40 x 80 sky with a sun disc 3 texels wide, prefiltered to 12 x 24."""
    L = sky_map(40, 80, sun=[0.3, 0.7, -0.5], sun_radiance=300.0, sun_radius=0.1)
    return L, env.prefilter_phong(L, EXPONENTS, (12, 24))


def test14_prefiltered_nodes_against_brute_force(sun_sky):
    """At every output node (12 x 24), S_n agrees with brute-force quadrature of
    the lobe over the full-resolution map within 1 % of the map's largest S_n
    (the stated error for a sun; measured 0.25 %) and 2 % of the local value
    where S_n is above a tenth of its largest (measured 0.4 %), for n = 1, 10,
    100, 1000. A lobe 12 % too wide (exponent 0.8 n) is rejected, on the
    nodes where S_n is above a tenth of its largest."""
    L, S = sun_sky
    nodes = env.texel_directions(12, 24).reshape(-1, 3)
    for k, n in enumerate(EXPONENTS):
        got = S[k].reshape(-1, 3)
        ref = brute_prefiltered(L, nodes, n, q=4)
        big = ref[:, 0] > 0.1 * ref[:, 0].max()
        assert np.abs(got - ref).max() <= 0.01 * ref.max()
        assert np.all(np.abs(got - ref)[big] <= 0.02 * ref[big])
        wrong = brute_prefiltered(L, nodes[big], 0.8 * n, q=4)
        assert np.abs(got[big] - wrong).max() > 0.01 * ref.max()


def test15_prefiltered_lookups_at_random_directions(sun_sky):
    """At random reflection directions: on the smooth polynomial map the lookup
    is within the output resolution's interpolation error
    (h_t^2 + h_p^2) / 8 (|c1| + 4 |Q|) of brute force (plus the nodes' 0.1 %);
    on the sun map, where that bound is useless (S'' ~ n S), the lookup is the
    bilinear blend of the brute-force values at its four nodes (1 % of the
    largest S_n), Mitsuba's lookup (test01). Index arrays pick a map per direction."""
    rng = np.random.default_rng(8)
    r = random_directions(40, seed=9)
    L, (c0, c1, Q) = polynomial_map(24, 48)
    h, w = 12, 24
    S = env.prefilter_phong(L, EXPONENTS, (h, w))
    bound = (
        ((math.pi / (h - 1)) ** 2 + (2 * math.pi / w) ** 2)
        / 8
        * (np.linalg.norm(c1) + 4 * np.linalg.norm(Q, 2))
    )
    for k, n in enumerate(EXPONENTS):
        ref = brute_prefiltered(L, r, n, q=4)
        got = env.sample_prefiltered(S, k, r)
        assert np.all(np.abs(got - ref) <= bound + 1e-3 * ref)

    L, S = sun_sky
    uv = env.direction_to_uv(r)
    x = uv[:, 0] * w - 0.5
    y = uv[:, 1] * (h - 1)
    i0, j0 = np.floor(x).astype(int), np.minimum(np.floor(y).astype(int), h - 2)
    fx, fy = x - i0, y - j0
    corners = env.texel_directions(h, w)
    for k, n in enumerate(EXPONENTS):
        blend = 0.0
        for dj, wy in ((0, 1 - fy), (1, fy)):
            for di, wx in ((0, 1 - fx), (1, fx)):
                ref = brute_prefiltered(L, corners[j0 + dj, (i0 + di) % w], n, q=4)
                blend = blend + (wy * wx)[:, None] * ref
        got = env.sample_prefiltered(S, k, r)
        assert np.abs(got - blend).max() <= 0.01 * S[k].max()
    index = rng.integers(0, len(EXPONENTS), size=len(r))
    per = env.sample_prefiltered(S, index, r)
    for k in range(len(EXPONENTS)):
        np.testing.assert_array_equal(per[index == k], env.sample_prefiltered(S, k, r[index == k]))


def test16_renderer_scalings_of_the_prefiltered_map():
    """The documented conversions hold for one directional light of E0 from a
    direction w (a delta in the map): classic Phong's ks (r_l.v)^n E0 / pi is
    ks 2 / (n + 1) S_n(r), and the normalized lobe ks (n + 2) / (2 pi)
    (r_l.v)^n E0 is ks (n + 2) / (n + 1) S_n(r), r the mirror of v."""
    from compare.shading import phong as pm  # noqa: PLC0415 - only this test uses the Phong formulas

    normal, v = np.array([0.0, 1.0, 0.0]), unit([0.3, 0.8, 0.2])
    w_light, E0, ks, n = unit([-0.2, 0.9, -0.1]), 2.0, 0.4, 20.0
    r = pm.reflect(v, normal)  # the mirror of the view direction
    S = (n + 1) / (2 * math.pi) * E0 * max(0.0, r @ w_light) ** n  # S_n of a delta of power E0
    r_dot_v = pm.reflect(w_light, normal) @ v  # Phong's r_l.v, equal to r.w
    assert r_dot_v == pytest.approx(r @ w_light, rel=1e-14)
    classic = float(pm.phong_specular(ks, r_dot_v, n)) * pm.directional_light_term(E0)
    assert classic == pytest.approx(ks * 2 / (n + 1) * S, rel=1e-12)
    lobe = float(pm.normalized_phong_lobe(ks, r_dot_v, n)) * E0
    assert lobe == pytest.approx(ks * (n + 2) / (n + 1) * S, rel=1e-12)


# ----------------------------------------------------------------------------
# Median cut


@pytest.mark.parametrize("n_lights", [1, 3, 12, 16, 64])
def test17_median_cut_keeps_the_power(n_lights):
    """The lights' irradiance sums to the map's integral of L dw (float
    rounding, 1e-12), there are exactly N of them, unit directions, sorted by
    decreasing luminance; the same map gives the same lights bit for bit."""
    L = sky_map(32, 64, sun=[0.5, 0.6, 0.2], sun_radiance=80.0, sun_radius=0.12)
    lights = env.median_cut(L, n_lights)
    assert lights.directions.shape == (n_lights, 3) and lights.irradiance.shape == (n_lights, 3)
    np.testing.assert_allclose(lights.irradiance.sum(0), env.environment_power(L), rtol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(lights.directions, axis=1), 1.0, rtol=1e-14)
    y = lights.irradiance @ np.array(LUMINANCE_WEIGHTS)
    assert np.all(np.diff(y) <= 0)
    again = env.median_cut(L.copy(), n_lights)
    np.testing.assert_array_equal(again.directions, lights.directions)
    np.testing.assert_array_equal(again.irradiance, lights.irradiance)


@pytest.mark.parametrize("j, i", [(5, 7), (1, 0), (16, 31), (30, 63)])
def test18_one_bright_texel_is_one_light(j, i):
    """A black map with one bright texel (also at the seam and next to a pole):
    one light at that texel's direction carrying all the power, the others dark."""
    H, W = 32, 64
    L = np.zeros((H, W, 3))
    L[j, i] = [5.0, 4.0, 3.0]
    lights = env.median_cut(L, 16)
    np.testing.assert_allclose(lights.directions[0], env.texel_directions(H, W)[j, i], atol=1e-14)
    np.testing.assert_allclose(lights.irradiance[0], env.environment_power(L), rtol=1e-14)
    assert np.all(lights.irradiance[1:] == 0)


def test19_sun_is_the_strongest_light():
    """On a sky with a sun, the first light points at the sun (within its radius)."""
    sun = unit([0.3, 0.7, -0.5])
    L = sky_map(64, 128, sun=sun, sun_radiance=500.0, sun_radius=0.08)
    lights = env.median_cut(L, 16)
    assert math.acos(min(1.0, lights.directions[0] @ sun)) < 0.08


@pytest.mark.parametrize("n_lights, bound", [(16, 0.25), (64, 0.03), (256, 0.01)])
def test20_constant_map_lights_approximate_pi_L0(n_lights, bound):
    """Under a constant map L0 the lights' irradiance sum E_i max(0, n.l_i)
    averages to pi L0 over all normals (exactly: the mean of max(0, n.l) over
    the sphere is 1/4; here a 200 x 400 quadrature, 1e-4) and is within the
    stated error of pi L0 at every normal: 25 % at N = 16 (measured 22 %),
    3 % at N = 64, 1 % at N = 256 (measured 0.6 %)."""
    L0 = 1.5
    L = np.full((32, 64, 3), L0)
    lights = env.median_cut(L, n_lights)
    normals = env.texel_directions(200, 400).reshape(-1, 3)
    weights = env.texel_solid_angles(200, 400).ravel()
    E = np.maximum(0.0, normals @ lights.directions.T) @ lights.irradiance[:, 0]
    assert (E @ weights) / (4 * math.pi) == pytest.approx(math.pi * L0, rel=1e-4)
    assert np.abs(E / (math.pi * L0) - 1).max() <= bound


def test21_median_cut_of_a_sky_approximates_its_irradiance():
    """256 lights give the brute-force irradiance of a sky with a sun within 3 %."""
    L = sky_map(32, 64, sun=[0.5, 0.6, 0.2], sun_radiance=80.0, sun_radius=0.12)
    lights = env.median_cut(L, 256)
    n = random_directions(200, seed=10)
    E = np.maximum(0.0, n @ lights.directions.T) @ lights.irradiance
    truth = brute_irradiance(L, n, q=4)
    assert np.abs(E - truth).max() <= 0.03 * truth.max()


# ----------------------------------------------------------------------------
# Bad input


@pytest.mark.parametrize(
    "bad, words",
    [
        (np.ones((2, 4, 3)), "H >= 3 rows"),
        (np.ones((4, 1, 3)), "W >= 2 columns"),
        (np.ones((4, 8)), "shape (H, W, 3)"),
        (np.ones((4, 8, 4)), "shape (H, W, 3)"),
        ("sky.exr", "numeric array"),
    ],
)
def test22_bad_map_shapes_are_refused(bad, words):
    for fn in (
        env.sh9_project,
        env.environment_power,
        lambda L: env.median_cut(L, 2),
        lambda L: env.prefilter_phong(L, [1.0]),
    ):
        with pytest.raises(ValueError, match="environment map") as info:
            fn(bad)
        assert words in str(info.value)


@pytest.mark.parametrize(
    "value, words",
    [(np.nan, "must be finite"), (np.inf, "must be finite"), (-0.5, "must be >= 0")],
)
def test23_bad_texels_are_refused(value, words):
    L = np.ones((4, 8, 3))
    L[2, 5, 1] = value
    with pytest.raises(ValueError, match=words) as info:
        env.sh9_project(L)
    assert "row 2, column 5, channel 1" in str(info.value)


def test24_bad_arguments_are_refused():
    L = np.ones((4, 8, 3))
    with pytest.raises(ValueError, match="exponents"):
        env.prefilter_phong(L, [-1.0])
    with pytest.raises(ValueError, match="exponents"):
        env.prefilter_phong(L, [np.nan])
    with pytest.raises(ValueError, match="exponents"):
        env.prefilter_phong(L, [])
    with pytest.raises(ValueError, match="out_shape"):
        env.prefilter_phong(L, [1.0], out_shape=(2, 8))
    with pytest.raises(ValueError, match="out_shape"):
        env.prefilter_phong(L, [1.0], out_shape=(8,))
    for n in (0, 1.5, True, "16"):
        with pytest.raises(ValueError, match="n_lights"):
            env.median_cut(L, n)
    with pytest.raises(ValueError, match="at most one light per texel"):
        env.median_cut(L, 33)
    with pytest.raises(ValueError, match="unit vectors"):
        env.environment_radiance(L, [0.0, 2.0, 0.0])
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 3\)"):
        env.sh9_basis([0.0, 1.0])
    with pytest.raises(ValueError, match="SH coefficients"):
        env.sh9_irradiance(np.zeros((4, 3)), [0.0, 1.0, 0.0])
    maps = env.prefilter_phong(L, [1.0, 2.0], out_shape=(3, 4))
    with pytest.raises(ValueError, match="exponent_index"):
        env.sample_prefiltered(maps, 2, [0.0, 1.0, 0.0])
    with pytest.raises(ValueError, match="exponent_index"):
        env.sample_prefiltered(maps, 0.5, [0.0, 1.0, 0.0])
    with pytest.raises(ValueError, match="prefiltered maps"):
        env.sample_prefiltered(maps[0], 0, [0.0, 1.0, 0.0])
    with pytest.raises(ValueError, match="map size"):
        env.texel_directions(2, 8)


def test25_import_does_not_start_mitsuba():
    """Importing the module loads numpy only (no Mitsuba, no Dr.Jit)."""
    code = (
        "import sys, compare.shading.environment\n"
        "assert not {'mitsuba', 'drjit'} & set(sys.modules), sorted(sys.modules)\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=str(Path(__file__).parents[2]))
