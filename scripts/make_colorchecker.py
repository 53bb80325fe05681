"""Write the two ColorChecker scenes: scenes/colorchecker_fluorescent.toml
(the chart under an FL2 fluorescent panel) and scenes/colorchecker_d65.toml
(the same chart under a D65 panel).

The 24 patches of colour-science's "BabelColor Average" ColorChecker, each
a flat diffuse quad of its measured reflectance (``kd = { colorchecker =
NAME }``), 4 rows of 6 in the chart's order, on a black board in the z = 0
plane, facing a camera straight in front of it; one rectangular area light
above and in front of the chart, its radiance the illuminant's spectrum
scaled to luminance Y = 6, no other light and nothing to bounce light back
(the board is black), so every patch's radiance is its reflectance times the
light, integrated against the observer: what the RGB rungs get wrong is the
product of two RGB triples standing for a product of spectra.

    python scripts/make_colorchecker.py
"""

from __future__ import annotations

from pathlib import Path

SCENES = Path(__file__).resolve().parent.parent / "scenes"
PATCH, GAP = 0.22, 0.03


def scene(illuminant: str, name: str, words: str) -> str:
    import sys

    sys.path.insert(0, str(SCENES.parent))
    from compare.scene.spectra import COLORCHECKER_NAMES

    lines = [
        f'description = """\n{words}\n"""',
        "",
        "[camera]",
        "origin = [0.0, 0.0, 2.4]",
        "target = [0.0, 0.0, 0.0]",
        "fov = 40",
        "width = 192",
        "height = 144",
        "",
        "[render]",
        "spp = 64",
        f"seed = {71 if illuminant != 'D65' else 72}",
        "max_depth = 3",
        "",
        "[materials.board]",
        "kd = 0.0",
        "",
    ]
    for i, patch in enumerate(COLORCHECKER_NAMES):
        key = f"p{i + 1:02d}"
        lines += [f"[materials.{key}]  # {patch}", f'kd = {{ colorchecker = "{patch}" }}', ""]
    lines += [
        "[[shapes]]",
        'type = "rectangle"',
        'material = "board"',
        "size = [1.7, 1.2]",
        "transform = [{ translate = [0.0, 0.0, -0.001] }]",
        "",
    ]
    for i in range(24):
        row, col = divmod(i, 6)
        x = (col - 2.5) * (PATCH + GAP)
        y = (1.5 - row) * (PATCH + GAP)
        lines += [
            "[[shapes]]",
            'type = "rectangle"',
            f'material = "p{i + 1:02d}"',
            f"size = {PATCH}",
            f"transform = [{{ translate = [{x:.4f}, {y:.4f}, 0.0] }}]",
            "",
        ]
    lines += [
        "[[lights]]",
        'type = "area"',
        f'radiance = {{ illuminant = "{illuminant}", Y = 20.0 }}',
        'shape = { type = "rectangle", size = [1.2, 0.5], transform = [',
        "    { rotate = { axis = [1, 0, 0], angle = 125 } },",
        "    { translate = [0.0, 1.1, 1.2] },",
        "] }",
        "",
    ]
    (SCENES / f"{name}.toml").write_text("\n".join(lines))
    return name


def main():
    scene(
        "FL2",
        "colorchecker_fluorescent",
        """The 24 ColorChecker patches (measured reflectances, colour-science's
BabelColor Average) on a black board under a cool-white fluorescent panel
(illuminant FL2, its mercury lines and all, scaled to luminance 20). Rung R4
renders the spectra themselves; every RGB rung and every Phong variant
multiplies the patches' RGB by the light's RGB, which under a spiky light
errs most on saturated warm patches (orange, orange yellow) and on cyan: the
spectra-vs-RGB step.""",
    )
    scene(
        "D65",
        "colorchecker_d65",
        """The same ColorChecker under a daylight (D65) panel of the same
luminance: a smooth spectrum close to the white the RGB meanings are made
against, so the spectra-vs-RGB step is small (about a fifth of the
fluorescent one, mean ΔE2000 under 1).""",
    )
    print("wrote scenes/colorchecker_fluorescent.toml and scenes/colorchecker_d65.toml")


if __name__ == "__main__":
    main()
