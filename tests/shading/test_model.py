"""compare.shading.model: the illumination model as a value, and the faults."""

import math

import numpy as np
import pytest

from compare.shading import phong as pm
from compare.shading.model import FAULTS, TRUE, ShadingModel, fault_model

I, R, COS, E0 = 8.0, 2.0, 0.6, 3.0


def test01_true_terms_by_hand():
    """The terms of docs/design.md#radiometric-conventions:
    I / (pi r^2), E0 / pi, I cos / r^2, E0 cos, max(0, ne.w),
    kd cos, kd / pi."""
    assert TRUE.point_light_term(I, R) == pytest.approx(8.0 / (math.pi * 4.0))
    assert TRUE.directional_light_term(E0) == pytest.approx(3.0 / math.pi)
    assert TRUE.point_irradiance(I, COS, R) == pytest.approx(8.0 * 0.6 / 4.0)
    assert TRUE.directional_irradiance(E0, COS) == pytest.approx(1.8)
    assert TRUE.directional_irradiance(E0, -0.2) == 0.0
    assert TRUE.emitter_lobe(0.25) == 0.25 and TRUE.emitter_lobe(-0.25) == 0.0
    assert TRUE.diffuse(0.5, COS) == pytest.approx(0.3)
    assert TRUE.diffuse_brdf(0.5) == pytest.approx(0.5 / math.pi)


def test02_the_model_methods_are_the_formulas():
    """classic() and normalized_brdf() of TRUE are compare.shading.phong's functions."""
    n = np.array([0.0, 0.0, 1.0])
    l = np.array([0.6, 0.0, 0.8])
    v = np.array([-0.3, 0.1, 0.95])
    v = v / np.linalg.norm(v)
    term = TRUE.point_light_term(I, R)
    for blinn, ref in ((False, pm.classic_phong), (True, pm.blinn_phong)):
        np.testing.assert_allclose(
            TRUE.classic(0.5, 0.3, 20.0, n, l, v, term, blinn=blinn),
            ref(0.5, 0.3, 20.0, n, l, v, term),
        )
    np.testing.assert_allclose(
        TRUE.normalized_brdf(0.5, 0.3, 20.0, n, l, v),
        pm.normalized_phong_brdf(0.5, 0.3, 20.0, n, l, v),
    )


@pytest.mark.parametrize(
    "name, changed",
    [
        (
            "no-pi",
            {"point_light_term", "directional_light_term", "diffuse_brdf", "attenuated_light_term"},
        ),
        (
            "no-cos",
            {
                "point_irradiance",
                "directional_irradiance",
                "emitter_lobe",
                "diffuse",
                "spot_opengl",
            },
        ),
        (
            "light+2%",
            {
                "point_light_term",
                "directional_light_term",
                "point_irradiance",
                "directional_irradiance",
                "attenuated_light_term",
            },
        ),
        ("specular+5%", {"specular_lobe"}),
        ("lobe-norm-n+1", {"specular_lobe"}),
        ("lobe-exponent-n-1", {"specular_lobe"}),
        ("lobe-extra-cos", {"specular_lobe"}),
    ],
)
def test03_each_fault_changes_its_terms_and_only_those(name, changed):
    """A fault is a different model: the terms it names give other values (for every
    light type: point, directional, emitter lobe), the rest are TRUE's."""
    wrong = fault_model(name)
    assert isinstance(wrong, ShadingModel) and wrong.name == name and wrong is FAULTS[name]
    args = {
        "point_light_term": (I, R),
        "directional_light_term": (E0,),
        "point_irradiance": (I, COS, R),
        "directional_irradiance": (E0, COS),
        "emitter_lobe": (0.3,),
        "diffuse": (0.5, COS),
        "diffuse_brdf": (0.5,),
        "attenuated_light_term": (I, R, (0.5, 0.2, 1.0)),
        # a spot's gamma of 15 degrees: in Mitsuba's transition band, cos^3 < 1
        "spot_mitsuba": (math.cos(math.radians(15)), math.radians(20), math.radians(10)),
        "spot_opengl": (math.cos(math.radians(15)), math.radians(20), 3.0),
        # ks, r.v, n, n.l: off the mirror direction, the light at 60 degrees
        "specular_lobe": (0.5, 0.9, 20.0, 0.5),
    }
    assert set(args) == set(ShadingModel.__dataclass_fields__) - {"name"}  # every term checked
    for term, a in args.items():
        differs = not math.isclose(float(getattr(wrong, term)(*a)), float(getattr(TRUE, term)(*a)))
        assert differs == (term in changed), (name, term)


def test04_no_cos_keeps_the_horizons():
    """no-cos drops the cosine factors, not the one-sidedness."""
    wrong = fault_model("no-cos")
    assert wrong.emitter_lobe(-0.3) == 0.0 and wrong.emitter_lobe(0.3) == 1.0
    np.testing.assert_array_equal(wrong.emitter_lobe(np.array([-0.1, 0.0, 0.4])), [0.0, 0.0, 1.0])


def test05_unknown_fault_names_the_choices():
    assert fault_model(None) is TRUE
    with pytest.raises(ValueError, match="no-pi, no-cos, light\\+2%"):
        fault_model("no-light")


def test06_lobe_faults_by_hand():
    """The lobe faults' values, hand-computed at ks = 1, n = 10, n.l = 0.5:
    the true lobe (n + 2) / (2 pi) (r.v)^n; (n + 1) / (2 pi) (r.v)^n;
    (n + 2) / (2 pi) (r.v)^(n - 1); the true one times n.l; times 1.05."""
    n, nl = 10.0, 0.5
    for rv in (1.0, 0.9, 0.5):
        true = 12.0 / (2 * math.pi) * rv**10
        values = {
            "specular+5%": 1.05 * true,
            "lobe-norm-n+1": 11.0 / (2 * math.pi) * rv**10,
            "lobe-exponent-n-1": 12.0 / (2 * math.pi) * rv**9,
            "lobe-extra-cos": true * nl,
        }
        assert TRUE.specular_lobe(1.0, rv, n, nl) == pytest.approx(true, rel=1e-12)
        for name, want in values.items():
            got = float(FAULTS[name].specular_lobe(1.0, rv, n, nl))
            assert got == pytest.approx(want, rel=1e-12), (name, rv)


@pytest.mark.parametrize(
    "name", ["specular+5%", "lobe-norm-n+1", "lobe-exponent-n-1", "lobe-extra-cos"]
)
def test07_lobe_faults_are_finite_and_wrong(name):
    """Finite wherever the true lobe is (every r.v and n.l in [-1, 1], n from 0
    to 1000, also n < 1 for the exponent n - 1), 0 where the true lobe is 0,
    and different from it on the lobe: no NaN guard can be what catches them."""
    rv = np.linspace(-1.0, 1.0, 101)[:, None, None]
    n = np.array([0.0, 0.5, 1.0, 10.0, 1000.0])[None, :, None]
    nl = np.linspace(-1.0, 1.0, 11)[None, None, :]
    shape = np.broadcast_shapes(rv.shape, n.shape, nl.shape)
    wrong = np.broadcast_to(np.asarray(FAULTS[name].specular_lobe(0.5, rv, n, nl), float), shape)
    true = np.broadcast_to(TRUE.specular_lobe(0.5, rv, n, nl), shape)
    assert np.isfinite(wrong).all()
    assert np.all(wrong[true == 0.0] == 0.0) or name == "lobe-exponent-n-1"
    # on the lobe (r.v in (0.2, 1), n >= 1, the light above the surface but not
    # at the normal, where the extra cosine is 1) every fault is off by more than 1e-6
    on_lobe = (rv > 0.2) & (rv < 1.0) & (nl > 0.1) & (nl < 0.95) & (n >= 1.0)
    on_lobe = np.broadcast_to(on_lobe, shape) & (true > 1e-300)  # cos^1000 underflows
    assert np.all(np.abs(wrong[on_lobe] / true[on_lobe] - 1.0) > 1e-6)


def test08_normalized_brdf_takes_the_lobe_of_the_model():
    """The normalized BRDF's specular half is the model's ``specular_lobe``, in
    numpy and Dr.Jit alike; without one it is compare.shading.phong's lobe."""
    from compare.backend import mitsuba

    n = np.array([0.0, 0.0, 1.0])
    l = np.array([0.6, 0.0, 0.8])
    v = np.array([-0.5, 0.1, 0.86])
    v = v / np.linalg.norm(v)
    r_dot_v = float(np.dot(pm.reflect(l, n), v))
    for name in ("lobe-extra-cos", "lobe-norm-n+1"):
        model = FAULTS[name]
        got = float(model.normalized_brdf(0.3, 0.6, 20.0, n, l, v)[0])
        want = 0.3 / math.pi + float(model.specular_lobe(0.6, r_dot_v, 20.0, 0.8))
        assert got == pytest.approx(want, rel=1e-12)
    np.testing.assert_array_equal(
        TRUE.normalized_brdf(0.3, 0.6, 20.0, n, l, v),
        pm.normalized_phong_brdf(0.3, 0.6, 20.0, n, l, v),
    )
    mi = mitsuba()
    vec = lambda a: mi.Vector3f(*[float(x) for x in a])  # noqa: E731 - a one-line converter
    for name in ("lobe-extra-cos", "lobe-exponent-n-1"):
        model = FAULTS[name]
        jit = model.normalized_brdf(
            mi.Color3f(0.3), mi.Color3f(0.6), mi.Float(20.0), vec(n), vec(l), vec(v)
        )
        ref = model.normalized_brdf(0.3, 0.6, 20.0, n, l, v)
        np.testing.assert_allclose(np.array(jit).ravel(), np.broadcast_to(ref, (3,)), rtol=2e-5)
