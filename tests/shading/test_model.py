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
