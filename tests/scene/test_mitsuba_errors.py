"""compare.scene.mitsuba_errors: the one cleaner of Mitsuba's error text, on the
messages Mitsuba 3 gives (copied from its loaders) and through every user."""

import pytest

from compare.scene import assets, import_xml
from compare.scene.mitsuba_errors import mitsuba_error_text


@pytest.mark.parametrize(
    "raw, expected",
    [
        (
            '[parser.cpp:444] While loading dictionary node "root": Found 1 unreferenced property in '
            'bsdf plugin of type "diffuse":\n  - float "reflectancee": 0.5',
            'Found 1 unreferenced property in bsdf plugin of type "diffuse": float "reflectancee": 0.5',
        ),
        (
            '[parser.cpp:1718] At dictionary node "root": failed to instantiate bsdf plugin of type '
            '"dielectric": [ior.h:75] Unable to find an IOR value for "unobtainium"! Valid choices are:'
            "vacuum, helium",
            'Unable to find an IOR value for "unobtainium"! Valid choices are:vacuum, helium',
        ),
        (
            '[parser.cpp:1718] At dictionary node "root": failed to instantiate shape plugin of type '
            '"obj": [OBJMesh] Error while loading OBJ file "a:b.obj": reference to invalid vertex 9!',
            "reference to invalid vertex 9",
        ),
        (
            '[parser.cpp:1718] At dictionary node "root": failed to instantiate shape plugin of type '
            '"ply": [PLYMesh] Error while loading PLY file "bad.ply": [ply.h:248] "bad.ply": could not '
            'parse "float" value for field x!',
            '"bad.ply": could not parse "float" value for field x',
        ),
        ("[spectrum.cpp:16]\n  -0.5 is\n  - not a reflectance.", "-0.5 is not a reflectance"),
    ],
)
def test01_prefixes_go_the_reason_stays(raw, expected):
    assert mitsuba_error_text(RuntimeError(raw)) == expected


def test02_nothing_left_or_no_text_gives_the_type():
    class Mute(Exception):
        def __str__(self):
            raise ValueError("no text")

    assert mitsuba_error_text(RuntimeError("[parser.cpp:1] ")) == "RuntimeError"
    assert mitsuba_error_text(Mute()) == "Mute"


def test03_one_cleaner_for_every_user():
    """The BSDF check and the XML importer read the one cleaner; no module keeps
    a regex list of its own."""
    assert assets.mitsuba_error_text is mitsuba_error_text
    assert import_xml.mitsuba_error_text is mitsuba_error_text
    assert not hasattr(assets, "_NOISE") and not hasattr(import_xml, "_NOISE")
    raw = (
        '[parser.cpp:444] While loading dictionary node "root": Found 1 unreferenced '
        'property in shape plugin of type "ply":\n  - float "size": 2'
    )
    assert assets._mitsuba_message(RuntimeError(raw), "'m.ply'") == (
        "found 'm.ply', which Mitsuba cannot load: Found 1 unreferenced property in shape "
        'plugin of type "ply": float "size": 2'
    )


def test04_a_bsdf_mitsuba_refuses_reads_cleanly():
    problems = assets.bsdf_problems({"type": "dielectric", "int_ior": "unobtainium"})
    assert len(problems) == 1
    assert problems[0].startswith(
        'Mitsuba cannot load this BSDF: Unable to find an IOR value for "unobtainium"'
    ), problems
    assert "parser.cpp" not in problems[0] and "failed to instantiate" not in problems[0]
