"""compare.shading.bsdf: the ``lc_phong`` Mitsuba plugin.

Numbered from simple to hard (Mitsuba's own BSDF tests): creation, eval equal
to phong_model's formula, consistency of sample / eval / pdf, twosided,
chi-square tests of the sampler (and deliberately wrong pdfs it must reject),
a furnace test of the sample weights, and a tiny render.  Directions are in
the local shading frame (z = normal), pointing away from the surface; si.wi
is toward the camera, wo toward the light.
"""

import math
from pathlib import Path

import numpy as np
import pytest

from compare.shading import phong as pm
from compare.backend import mitsuba

mi = mitsuba()
import drjit as dr  # noqa: E402  (after the backend has chosen the variant)
from mitsuba.chi2 import BSDFAdapter, ChiSquareTest, SphericalDomain  # noqa: E402

from compare.shading import bsdf as pb  # noqa: E402
from compare.scene.model import DEFAULT_SHININESS  # noqa: E402

ARTIFACTS = Path(__file__).resolve().parents[2] / "test-artifacts"
Z = np.array([0.0, 0.0, 1.0])


def at(theta_deg, phi_deg=0.0):
    t, p = math.radians(theta_deg), math.radians(phi_deg)
    return [math.sin(t) * math.cos(p), math.sin(t) * math.sin(p), math.cos(t)]


def make(**params):
    pb.register()
    return mi.load_dict({"type": "lc_phong", **params})


def interaction(wi):
    """A SurfaceInteraction3f whose wi are the rows of ``wi`` ((N, 3) array-like)."""
    wi = np.atleast_2d(np.asarray(wi, dtype=np.float32))
    si = dr.zeros(mi.SurfaceInteraction3f, len(wi))
    si.wi = mi.Vector3f(*wi.T)
    return si


def vectors(a):
    return mi.Vector3f(*np.atleast_2d(np.asarray(a, dtype=np.float32)).T)


def rows(x):
    """(N, 3) numpy from mi.Color3f / mi.Vector3f, (N,) from mi.Float."""
    a = np.array(x, dtype=np.float64)
    return a.T if a.ndim == 2 else a


# ------------------------------------------------------------------ creation


def test01_register_is_idempotent():
    assert pb.register() == "lc_phong"
    assert pb.register() == "lc_phong"


def test02_create_defaults_flags_params():
    b = make()
    assert isinstance(b, mi.BSDF) and b.component_count() == 2
    flags = b.flags()
    for f in (
        mi.BSDFFlags.DiffuseReflection,
        mi.BSDFFlags.GlossyReflection,
        mi.BSDFFlags.FrontSide,
    ):
        assert flags & f
    assert not flags & mi.BSDFFlags.BackSide
    params = mi.traverse(b)
    assert set(params.keys()) == {"kd.value", "ks.value", "shininess"}
    assert params["shininess"][0] == DEFAULT_SHININESS == 1.0  # a scene file's default too
    assert np.array(params["kd.value"]).ravel()[0] == pytest.approx(0.5)
    assert np.array(params["ks.value"]).ravel()[0] == 0.0
    assert "PhongBSDF" in str(b) and "shininess" in str(b)


def test02_one_shininess_default(lambert_plane_data):
    """A material without shininess has the one default n, in the scene and in the
    plugin alike (they were 1 and 10)."""
    from compare.scene import parse_scene

    material = next(iter(lambert_plane_data["materials"].values()))
    material.pop("shininess", None)
    scene = parse_scene(lambert_plane_data)
    assert next(iter(scene.materials.values())).shininess == DEFAULT_SHININESS
    assert mi.traverse(make())["shininess"][0] == DEFAULT_SHININESS


def test03_colour_forms_and_refusals():
    for kd in ([0.1, 0.2, 0.3], {"type": "rgb", "value": [0.1, 0.2, 0.3]}):
        b = make(kd=kd, ks=0.0)
        value = rows(b.eval(mi.BSDFContext(), interaction(Z), vectors(Z)))[0]
        np.testing.assert_allclose(value, np.array([0.1, 0.2, 0.3]) / math.pi, rtol=1e-6)
    with pytest.raises(RuntimeError, match="exceeds 1"):
        # docs/design.md#energy-conservation: refused for the normalized BRDF
        make(kd=0.6, ks=0.5)
    with pytest.raises(RuntimeError, match="shininess"):
        make(shininess=-1.0)
    make(kd=[0.7, 0.2, 0.0], ks=[0.3, 0.8, 1.0])  # kd + ks = 1 per channel is allowed
    params = mi.traverse(make(kd=0.5, ks=0.2))
    params["ks.value"] = 0.9
    with pytest.raises(ValueError, match="exceeds 1"):
        params.update()


# ------------------------------------------------------------------ eval = phong_model

CASES = [  # (wi, wo): normal, mirror, off-mirror, grazing-ish, below the horizon
    (Z, Z),
    (at(30), at(30, 180)),
    (at(60), Z),
    (at(45, 20), at(70, 250)),
    (at(10), at(89)),
    (at(89), at(89, 180)),
    (at(30), at(100)),
    (at(100), at(30)),
]


@pytest.mark.parametrize("shininess", [1.0, 10.0, 200.0])
def test04_eval_is_phong_model_times_cosine(shininess):
    kd, ks = np.array([0.3, 0.2, 0.1]), np.array([0.6, 0.5, 0.4])
    b = make(
        kd={"type": "rgb", "value": kd.tolist()},
        ks={"type": "rgb", "value": ks.tolist()},
        shininess=shininess,
    )
    wi, wo = np.array([c[0] for c in CASES]), np.array([c[1] for c in CASES])
    value, pdf = b.eval_pdf(mi.BSDFContext(), interaction(wi), vectors(wo))
    expected = pm.normalized_phong_brdf(kd, ks, shininess, Z, wo, wi) * np.maximum(wo[:, 2:3], 0)
    # float32 in the plugin: cos^n carries ~n * 6e-8 relative error
    np.testing.assert_allclose(rows(value), expected, rtol=2e-5 + shininess * 2e-7, atol=1e-7)
    np.testing.assert_allclose(
        rows(b.eval(mi.BSDFContext(), interaction(wi), vectors(wo))), rows(value)
    )
    np.testing.assert_allclose(
        rows(b.pdf(mi.BSDFContext(), interaction(wi), vectors(wo))), rows(pdf)
    )
    # hand value at normal incidence, wo = wi = n: f cos = kd / pi + ks (n + 2) / (2 pi)
    np.testing.assert_allclose(
        rows(value)[0], kd / math.pi + ks * (shininess + 2) / (2 * math.pi), rtol=1e-6
    )
    # one-sided: nothing when wi or wo is below the horizon
    assert np.all(rows(value)[-2:] == 0) and np.all(rows(pdf)[-2:] == 0)
    assert np.all(rows(pdf)[:-2] > 0)


def test05_sample_weight_is_eval_over_pdf():
    b = make(kd=0.3, ks=0.6, shininess=20.0)
    rng = np.random.default_rng(5)
    count = 4096
    wi = np.repeat(np.array([at(0), at(40), at(75)]), count // 3 + 1, axis=0)[:count]
    si = interaction(wi)
    u = rng.random((3, count)).astype(np.float32)
    bs, weight = b.sample(mi.BSDFContext(), si, mi.Float(u[0]), mi.Point2f(u[1], u[2]))
    value, pdf = b.eval_pdf(mi.BSDFContext(), si, bs.wo)
    ok = rows(bs.pdf) > 0
    assert ok.mean() > 0.9  # a few lobe samples fall below the horizon
    np.testing.assert_allclose(rows(bs.pdf)[ok], rows(pdf)[ok], rtol=1e-5)
    np.testing.assert_allclose(rows(weight)[ok], rows(value)[ok] / rows(pdf)[ok, None], rtol=1e-4)
    assert np.all(rows(weight)[~ok] == 0)
    assert np.all(rows(bs.wo)[ok][:, 2] > 0)
    comp, kind = np.array(bs.sampled_component), np.array(bs.sampled_type)
    assert set(np.unique(comp)) == {0, 1}
    assert np.all(kind[comp == 0] == int(mi.BSDFFlags.DiffuseReflection))
    assert np.all(kind[comp == 1] == int(mi.BSDFFlags.GlossyReflection))
    # p_spec = Y(ks) / (Y(kd) + Y(ks)) = 0.6 / 0.9 for grey coefficients
    assert (comp == 1).mean() == pytest.approx(2 / 3, abs=0.03)


def test06_context_selects_components():
    b = make(kd=0.3, ks=0.6, shininess=5.0)
    si, wo = interaction([at(30)] * 2), vectors([at(30, 180), at(50, 90)])
    full = rows(b.eval(mi.BSDFContext(), si, wo))
    parts = []
    for component in (0, 1):
        ctx = mi.BSDFContext()
        ctx.component = component
        parts.append(rows(b.eval(ctx, si, wo)))
        u = mi.Float(np.linspace(0, 1, 64, endpoint=False, dtype=np.float32))
        bs, _ = b.sample(ctx, interaction([at(30)] * 64), u, mi.Point2f(u, 1 - u))
        assert np.all(np.array(bs.sampled_component) == component)
    cos_o = np.array([[math.cos(math.radians(30))], [math.cos(math.radians(50))]])
    np.testing.assert_allclose(parts[0], np.broadcast_to(0.3 / math.pi * cos_o, (2, 3)), rtol=1e-5)
    np.testing.assert_allclose(parts[0] + parts[1], full, rtol=1e-5)


def test07_twosided_shades_the_back_face_alike():
    pb.register()
    params = {"type": "lc_phong", "kd": 0.4, "ks": 0.5, "shininess": 15.0}
    front = mi.load_dict(params)
    both = mi.load_dict({"type": "twosided", "nested": params})
    wi = np.array([at(0), at(30), at(60, 45), at(80)])
    wo = np.array([at(0), at(30, 180), at(20, 200), at(85, 170)])
    flip = np.array([1.0, 1.0, -1.0])
    ctx = mi.BSDFContext()
    value, pdf = front.eval_pdf(ctx, interaction(wi), vectors(wo))
    back_v, back_p = both.eval_pdf(ctx, interaction(wi * flip), vectors(wo * flip))
    np.testing.assert_allclose(rows(back_v), rows(value), rtol=1e-6)
    np.testing.assert_allclose(rows(back_p), rows(pdf), rtol=1e-6)
    assert np.all(
        rows(front.eval(ctx, interaction(wi * flip), vectors(wo * flip))) == 0
    )  # one-sided
    u = mi.Float(np.full(4, 0.7, np.float32))
    bs, _ = both.sample(ctx, interaction(wi * flip), u, mi.Point2f(u, u))
    assert np.all(rows(bs.wo)[:, 2] < 0)  # sampled on the back side


# ------------------------------------------------------------------ chi-square

CHI2_CASES = [  # (theta_i in degrees, kd, ks, shininess)
    (30, 0.8, 0.0, 10.0),  # diffuse only
    (0, 0.0, 1.0, 1.0),  # lobe only, n = 1
    (45, 0.0, 1.0, 1.0),
    (0, 0.0, 1.0, 200.0),  # narrow lobe
    (70, 0.0, 1.0, 200.0),
    (85, 0.0, 1.0, 1000.0),  # lobe half below the horizon
    (45, 0.3, 0.6, 10.0),  # mixtures
    (60, 0.3, 0.6, 200.0),
    (80, 0.3, 0.6, 1.0),
]


def chi2_test(plugin, theta, kd, ks, shininess):
    # ires=16: the default trapezoid rule (ires=4) mis-integrates the n >= 200 lobes
    # by several % per cell, which the test (rightly) reads as a wrong pdf.
    sample_func, pdf_func = BSDFAdapter(
        plugin, {"type": plugin, "kd": kd, "ks": ks, "shininess": shininess}, wi=at(theta)
    )
    return ChiSquareTest(
        domain=SphericalDomain(),
        sample_func=sample_func,
        pdf_func=pdf_func,
        sample_dim=3,
        sample_count=1_000_000,
        ires=16,
    )


def keep_evidence(chi2, name):
    ARTIFACTS.mkdir(exist_ok=True)
    shape = (int(chi2.res.y), int(chi2.res.x))
    np.savez(
        ARTIFACTS / f"chi2_{name}.npz",
        pdf=np.array(chi2.pdf).reshape(shape),
        histogram=np.array(chi2.histogram).reshape(shape),
        messages=chi2.messages,
    )
    return ARTIFACTS / f"chi2_{name}.npz"


@pytest.mark.parametrize("theta, kd, ks, shininess", CHI2_CASES)
def test08_chi2_sampling_matches_pdf(theta, kd, ks, shininess):
    pb.register()
    chi2 = chi2_test("lc_phong", theta, kd, ks, shininess)
    ok = chi2.run(0.01, test_count=len(CHI2_CASES), quiet=True)
    if not ok:
        where = keep_evidence(chi2, f"t{theta}_kd{kd}_ks{ks}_n{shininess:g}")
        pytest.fail(f"chi2 rejected lc_phong (tables in {where}):\n{chi2.messages}")


class _LobeNormWrong(pb.PhongBSDF):
    """The classic slip: pdf uses the BRDF's (n + 2) / (2 pi) instead of (n + 1) / (2 pi)."""

    def _lobe_pdf(self, cos_alpha):
        n = self.shininess
        return super()._lobe_pdf(cos_alpha) * (n + 2.0) / (n + 1.0)


class _LobeShapeWrong(pb.PhongBSDF):
    """A normalized pdf of the wrong shape: cos^(n+1) lobe, while sample() draws cos^n."""

    def _lobe_pdf(self, cos_alpha):
        n = self.shininess
        return dr.select(
            cos_alpha > 0.0,
            (n + 2.0) / (2 * math.pi) * dr.power(dr.maximum(cos_alpha, 0.0), n + 1.0),
            0.0,
        )


class _PdfScaled(pb.PhongBSDF):
    """pdf() off by a constant factor 0.95 (sample() itself unchanged)."""

    def pdf(self, ctx, si, wo, active=True):
        return 0.95 * super().pdf(ctx, si, wo, active)


WRONG = {
    "lc_phong_wrong_norm": _LobeNormWrong,
    "lc_phong_wrong_shape": _LobeShapeWrong,
    "lc_phong_wrong_scale": _PdfScaled,
}


@pytest.mark.parametrize(
    "plugin, theta, kd, ks, shininess",
    [
        ("lc_phong_wrong_norm", 30, 0.3, 0.6, 10.0),
        ("lc_phong_wrong_shape", 30, 0.0, 1.0, 10.0),
        ("lc_phong_wrong_scale", 45, 0.3, 0.6, 10.0),
    ],
)
def test09_chi2_rejects_wrong_pdfs(plugin, theta, kd, ks, shininess):
    cls = WRONG[plugin]
    mi.register_bsdf(plugin, lambda props: cls(props))
    chi2 = chi2_test(plugin, theta, kd, ks, shininess)
    # each is caught by the chi^2 statistic itself (p ~ 0), not by a sanity check;
    # the test's limit: cos^200 vs cos^201 (wrong_shape at n = 200) passes with 1e6 samples
    assert not chi2.run(0.01, quiet=True), chi2.messages
    assert "***** Rejected *****" in chi2.messages, chi2.messages


# ------------------------------------------------------------------ furnace

KD = np.array([0.6, 0.3, 0.1])
KS = np.array([0.4, 0.7, 0.9])  # kd + ks = 1 in every channel


@pytest.mark.parametrize("shininess", [1.0, 10.0, 200.0])
def test10_furnace_albedo_at_most_one(shininess):
    """Monte Carlo albedo E[f cos / pdf] through sample() <= 1, and = the quadrature.

    The estimate is a mean of N = 2^20 independent, bounded weights, so by the
    CLT it lies within 4.5 standard errors (estimated from the same weights)
    of its expectation except with probability ~3e-6; the quadrature of
    phong_model.directional_albedo adds at most 3e-4.  Summation in float64.
    """
    b = make(
        kd={"type": "rgb", "value": KD.tolist()},
        ks={"type": "rgb", "value": KS.tolist()},
        shininess=shininess,
    )
    count = 1 << 20
    rng = np.random.default_rng(int(shininess))
    for theta in (0.0, 45.0, 80.0):
        u = rng.random((3, count), dtype=np.float32)
        si = interaction(np.tile(at(theta), (count, 1)))
        _, weight = b.sample(mi.BSDFContext(), si, mi.Float(u[0]), mi.Point2f(u[1], u[2]))
        w = rows(weight)
        mean, se = w.mean(axis=0), w.std(axis=0, ddof=1) / math.sqrt(count)
        assert np.all(mean <= 1.0 + 4.5 * se), (theta, mean, se)
        quad = pm.directional_albedo(
            KD,
            KS,
            shininess,
            math.cos(math.radians(theta)),
            n_alpha=1000 if shininess < 100 else 2000,
        )
        assert np.all(np.abs(mean - quad) <= 4.5 * se + 3e-4), (theta, mean, quad, se)
        if theta == 0.0:
            np.testing.assert_allclose(
                quad, 1.0, atol=3e-4
            )  # kd + ks, exactly, at normal incidence


def test11_render_furnace_both_faces():
    """`direct` integrator, plane under a uniform sky of radiance 1, orthographic camera
    looking along the normal: every pixel is the albedo at normal incidence, kd + ks = 1.
    twosided makes the back face the same; bare lc_phong leaves it black."""
    pb.register()

    def render(bsdf, z):
        scene = mi.load_dict(
            {
                "type": "scene",
                "integrator": {"type": "direct"},
                "sensor": {
                    "type": "orthographic",
                    "to_world": mi.ScalarTransform4f().look_at(
                        origin=[0, 0, z], target=[0, 0, 0], up=[0, 1, 0]
                    ),
                    "film": {
                        "type": "hdrfilm",
                        "width": 16,
                        "height": 16,
                        "rfilter": {"type": "box"},
                    },
                    "sampler": {"type": "independent", "sample_count": 64},
                },
                "sky": {"type": "constant", "radiance": {"type": "rgb", "value": 1.0}},
                "floor": {
                    "type": "rectangle",
                    "to_world": mi.ScalarTransform4f().scale(100),
                    "bsdf": bsdf,
                },
            }
        )
        return np.array(mi.render(scene, seed=int(z > 0)), dtype=np.float64)

    phong = {"type": "lc_phong", "kd": 0.5, "ks": 0.5, "shininess": 30.0}
    for z in (5.0, -5.0):
        img = render({"type": "twosided", "nested": phong}, z)
        # 256 pixels x 64 spp; per-pixel std ~0.045 -> standard error of the mean ~3e-3
        se = img.std() / math.sqrt(img[..., 0].size)
        assert abs(img.mean() - 1.0) < 4.5 * se + 1e-4, (z, img.mean(), se)
    assert np.all(render(phong, -5.0) == 0.0)


# ------------------------------------------------------------------ independent of the renderer

#: (wi, wo, f cos_theta_o) with kd = 0.3, ks = 0.6, n = 10, hand-computed from
#: f = kd / pi + ks (n + 2) / (2 pi) max(0, cos alpha)^n (Lafortune & Willems
#: 1994), cos alpha = r.wo with r = (-wi.x, -wi.y, wi.z):
HAND = [
    # normal incidence, wo = wi = n: cos alpha = 1, f = (0.3 + 0.6 * 6) / pi = 3.9 / pi
    (at(0), at(0), 3.9 / math.pi),
    # wi at 30 degrees, wo its mirror image: cos alpha = 1, times cos(30) = 0.8660254
    (at(30), at(30, 180), 3.9 / math.pi * math.cos(math.radians(30))),
    # wi at 30 degrees, wo = n: cos alpha = cos 30, cos^10 = 0.75^5 = 0.2373046875
    (at(30), at(0), (0.3 + 3.6 * 0.2373046875) / math.pi),
    # wi and wo at 60 degrees on the same side: cos alpha = 0.25 - 0.75 = -0.5,
    # no lobe: 0.3 / pi * cos(60)
    (at(60), at(60), 0.3 / math.pi * 0.5),
    # wi at 45 degrees, wo at 45 degrees turned 90 degrees: cos alpha = 0.5,
    # 0.5^10 = 1 / 1024, times cos(45)
    (at(45), at(45, 90), (0.3 + 3.6 / 1024) / math.pi * math.sqrt(0.5)),
    # wo below the horizon: nothing
    (at(30), at(100), 0.0),
]


def test12_eval_and_pdf_against_hand_values():
    """lc_phong's eval (f cos_theta_o) and pdf at a few angles, by hand; the pdf
    is the mixture (1 - p) cos_theta_o / pi + p (n + 1) / (2 pi) cos^n(alpha),
    p = Y(ks) / (Y(kd) + Y(ks)) = 0.6 / 0.9 for grey coefficients."""
    b = make(kd=0.3, ks=0.6, shininess=10.0)
    wi = np.array([h[0] for h in HAND])
    wo = np.array([h[1] for h in HAND])
    value, pdf = b.eval_pdf(mi.BSDFContext(), interaction(wi), vectors(wo))
    want = np.array([h[2] for h in HAND])
    np.testing.assert_allclose(
        rows(value), np.repeat(want[:, None], 3, axis=1), rtol=2e-6, atol=1e-8
    )
    p = 0.6 / 0.9
    cos_alpha = np.array([1.0, 1.0, math.cos(math.radians(30)), -0.5, 0.5])
    cos_o = wo[:5, 2]
    want_pdf = (1 - p) * cos_o / math.pi + p * 11.0 / (2 * math.pi) * np.where(
        cos_alpha > 0, np.maximum(cos_alpha, 0.0) ** 10, 0.0
    )
    np.testing.assert_allclose(rows(pdf)[:5], want_pdf, rtol=2e-6)
    assert rows(pdf)[5] == 0.0
    # n = 0: the lobe is ks (0 + 2) / (2 pi) = ks / pi wherever cos alpha > 0, 0 beyond
    flat = make(kd=0.0, ks=1.0, shininess=0.0)
    v = rows(
        flat.eval(mi.BSDFContext(), interaction([at(60), at(60)]), vectors([at(60, 180), at(60)]))
    )
    np.testing.assert_allclose(v[:, 0], [0.5 / math.pi, 0.0], atol=1e-8)


def test13_shares_no_code_with_the_renderer(monkeypatch):
    """The reference's BRDF does not call the renderer's formulas: bsdf.py does
    not import compare.shading.phong (nor the model), and with every function
    of compare.shading.phong made to raise, lc_phong still evaluates, samples
    and gives its pdf (a slip placed in the renderer's formulas, such as a lobe
    normalised with n + 1, no longer changes the reference with it)."""
    import ast
    import inspect

    tree = ast.parse(inspect.getsource(pb))
    imported = {
        (node.module or "") if isinstance(node, ast.ImportFrom) else alias.name
        for node in ast.walk(tree)
        if isinstance(node, (ast.Import, ast.ImportFrom))
        for alias in node.names
    }
    names = {a.name for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) for a in n.names}
    assert not any(m.startswith("compare.shading") for m in imported), imported
    assert "phong" not in names and "model" not in names, names

    def refuse(*args, **kwargs):
        raise AssertionError("lc_phong called the renderer's formulas")

    for name in pm.__all__:
        if callable(getattr(pm, name)):
            monkeypatch.setattr(pm, name, refuse)
    b = make(kd=0.3, ks=0.6, shininess=10.0)
    si = interaction([at(30)] * 4)
    wo = vectors([at(30, 180), at(0), at(60), at(45, 90)])
    value, pdf = b.eval_pdf(mi.BSDFContext(), si, wo)
    assert rows(value)[0, 0] == pytest.approx(3.9 / math.pi * math.cos(math.radians(30)), rel=2e-6)
    assert np.all(rows(pdf) > 0)
    u = mi.Float(np.full(4, 0.3, np.float32))
    bs, weight = b.sample(mi.BSDFContext(), si, u, mi.Point2f(u, u))
    assert np.all(np.isfinite(rows(weight)))


def test14_albedo_at_normal_incidence_is_kd_plus_ks():
    """White furnace at normal incidence, analytically: the lobe integrates to
    (n + 2) / (2 pi) * 2 pi / (n + 2) = 1 against cos theta, so E[f cos / pdf]
    through sample() is kd + ks = 0.9 for any n (mean of 2^20 bounded weights,
    within 4.5 standard errors); a lobe normalised with (n + 1) would give
    kd + ks (n + 1) / (n + 2), 0.85 at n = 10."""
    count = 1 << 20
    rng = np.random.default_rng(14)

    def albedo(b):
        u = rng.random((3, count), dtype=np.float32)
        si = interaction(np.tile(at(0), (count, 1)))
        _, weight = b.sample(mi.BSDFContext(), si, mi.Float(u[0]), mi.Point2f(u[1], u[2]))
        w = rows(weight)[:, 1]
        return w.mean(), w.std(ddof=1) / math.sqrt(count)

    for n in (0.0, 10.0, 500.0):
        mean, se = albedo(make(kd=0.3, ks=0.6, shininess=n))
        assert abs(mean - 0.9) <= 4.5 * se + 1e-5, (n, mean, se)
    mi.register_bsdf("lc_phong_eval_norm_wrong", lambda props: _EvalNormWrong(props))
    wrong = mi.load_dict(
        {"type": "lc_phong_eval_norm_wrong", "kd": 0.3, "ks": 0.6, "shininess": 10.0}
    )
    mean, se = albedo(wrong)
    assert abs(mean - 0.85) <= 4.5 * se + 1e-5 and abs(mean - 0.9) > 4.5 * se, (mean, se)


class _EvalNormWrong(pb.PhongBSDF):
    """eval's lobe normalised with (n + 1) / (2 pi): ks (n + 1) / (n + 2) in place of ks."""

    def _eval(self, kd, ks, si, wo):
        n = self.shininess
        return super()._eval(kd, ks * (n + 1.0) / (n + 2.0), si, wo)
