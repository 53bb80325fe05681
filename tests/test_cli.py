"""The command line: exit codes, messages, outputs (small renders)."""

import json
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from compare.cli import main
from compare.io.images import read_exr, write_exr

from tests.conftest import ROOT, SCENES

PLANE = str(SCENES / "lambert_plane.toml")


def _run(*args, **kw):
    return subprocess.run(
        [sys.executable, "-m", "compare", *args],
        capture_output=True,
        text=True,
        cwd=kw.pop("cwd", ROOT),
        **kw,
    )


def test01_doctor():
    res = _run("doctor")
    assert res.returncode == 0
    for item in ("variant", "libLLVM", "Mitsuba", "Dr.Jit", "numpy"):
        assert item in res.stdout


def test02_render_both_renderers(tmp_path):
    for renderer in ("mitsuba", "phong"):
        out = tmp_path / f"{renderer}.exr"
        assert (
            main(
                [
                    "render",
                    PLANE,
                    "--renderer",
                    renderer,
                    "--spp",
                    "4",
                    "--quiet",
                    "--out",
                    str(out),
                ]
            )
            == 0
        )
        exr = read_exr(out)
        assert exr.image.shape == (96, 96, 3) and exr.image.dtype == np.float32
        assert exr.metadata["renderer"] == renderer and exr.metadata["spp"] == 4
        assert exr.metadata["scene"] == "lambert_plane" and "mitsuba" in exr.metadata["versions"]
        assert (tmp_path / f"{renderer}.png").stat().st_size > 0
    assert "nested" in read_exr(tmp_path / "mitsuba.exr").layers  # moments travel with the EXR


@pytest.mark.parametrize(
    "args, expected",
    [
        (["render", "missing.toml"], "no such scene file"),
        (["render", PLANE, "--out", "x.png"], "expected a path ending in .exr"),
        (
            [
                "render",
                PLANE,
                "--renderer",
                "phong",
                "--area-lights",
                "samples:0",
                "--out",
                "x.exr",
            ],
            "samples:N",
        ),
        (
            ["render", PLANE, "--renderer", "phong", "--ambient", "a,b", "--out", "x.exr"],
            "--ambient",
        ),
        (["diff", "missing.exr", "missing2.exr"], "REF"),
        (["sweep", PLANE, "--set", "camera.fov"], "--set"),
    ],
)
def test03_bad_input_exits_2_with_one_message(args, expected, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    args = [a if a != PLANE else PLANE for a in args]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert expected in err and "Traceback" not in err and err.startswith("error:")


@pytest.mark.parametrize(
    "args, expected",
    [
        (["render", PLANE, "--spp", "0"], "expected an integer >= 1"),
        (["render"], "the following arguments are required: SCENE"),
        (["frobnicate"], "invalid choice: 'frobnicate'"),
        (["diff", "a.exr", "b.exr", "--exposure", "nan"], "expected a number of stops"),
    ],
)
def test04_argparse_errors_exit_2_in_one_line(args, expected):
    res = _run(*args)
    assert res.returncode == 2 and expected in res.stderr
    assert res.stderr.count("\n") == 1 and res.stderr.rstrip().endswith("--help)"), res.stderr


def _pair(tmp_path, offset=0.1, shape=(8, 8, 3)):
    rng = np.random.default_rng(0)
    ref = rng.uniform(0.1, 1.0, shape).astype(np.float32)
    write_exr(tmp_path / "ref.exr", ref)
    write_exr(tmp_path / "test.exr", ref + np.float32(offset))
    return tmp_path / "ref.exr", tmp_path / "test.exr"


def test05_diff_table_and_json(tmp_path, capsys):
    ref, test = _pair(tmp_path)
    assert main(["diff", str(ref), str(test)]) == 0
    out = capsys.readouterr().out
    assert "RMSE" in out and "FLIP" in out and "no moment layers" in out
    assert main(["diff", str(ref), str(test), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["metrics"]["mse"]["value"] == pytest.approx(0.01, rel=1e-5)
    assert data["metrics"]["bias"]["value"] == pytest.approx(0.1, rel=1e-5)


def test06_diff_bad_images_exit_2(tmp_path, capsys):
    ref, _ = _pair(tmp_path)
    small = tmp_path / "small.exr"
    write_exr(small, np.zeros((4, 4, 3), np.float32))
    nan = tmp_path / "nan.exr"
    img = np.ones((8, 8, 3), np.float32)
    img[2, 3] = np.nan
    write_exr(nan, img)
    neg = tmp_path / "neg.exr"
    write_exr(neg, -np.ones((8, 8, 3), np.float32))
    empty = tmp_path / "empty.png"
    from PIL import Image

    Image.fromarray(np.zeros((8, 8), np.uint8)).save(empty)
    for args, expected in (
        ([str(ref), str(small)], "shape"),
        ([str(ref), str(nan)], "non-finite"),
        ([str(ref), str(neg)], "negative"),
        ([str(ref), str(ref), "--mask", str(empty)], "selects no pixels"),
    ):
        assert main(["diff", *args]) == 2
        assert expected in capsys.readouterr().err


def test07_diff_of_two_renders_uses_moments(tmp_path, capsys):
    for seed in ("1", "2"):
        assert (
            main(
                [
                    "render",
                    PLANE,
                    "--spp",
                    "8",
                    "--seed",
                    seed,
                    "--quiet",
                    "--out",
                    str(tmp_path / f"r{seed}.exr"),
                ]
            )
            == 0
        )
    capsys.readouterr()
    assert main(["diff", str(tmp_path / "r1.exr"), str(tmp_path / "r2.exr"), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["noise"]["test_noise_included"] and data["hypothesis_test"]["name"] == "welch"
    assert data["hypothesis_test"]["passed"]
    assert data["test"].endswith("r2.exr")


def _wait_for_progress(proc, needle: str, timeout: float = 60.0) -> str:
    """Read the child's stderr until ``needle`` appears (its progress bar: the
    render has started), or fail after ``timeout`` seconds."""
    import os
    import select

    seen, deadline = "", time.monotonic() + timeout
    fd = proc.stderr.fileno()
    while needle not in seen:
        left = deadline - time.monotonic()
        assert left > 0, f"no progress within {timeout} s: {seen!r}"
        ready, _, _ = select.select([fd], [], [], left)
        if ready:
            chunk = os.read(fd, 4096).decode(errors="replace")
            assert chunk, f"the render ended before it showed progress: {seen!r}"
            seen += chunk
    return seen


@pytest.mark.slow
def test08_interrupted_render_leaves_no_file(tmp_path):
    """SIGINT during a long render (sent once its progress bar shows): exit 130,
    nothing at the target path."""
    out = tmp_path / "big.exr"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "compare",
            "render",
            str(SCENES / "cornell_box.toml"),
            "--spp",
            "100000",
            "--out",
            str(out),
        ],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    _wait_for_progress(proc, "cornell_box mitsuba")
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert not out.exists() and not out.with_suffix(".png").exists()
    assert not [p for p in tmp_path.iterdir()]


@pytest.mark.slow
def test09_compare_json_at_tiny_quality(capsys):
    """compare --json prints one valid JSON document: the variants against R3, the
    attribution's steps and the validation, nothing else on stdout."""
    assert main(["compare", PLANE, "--quality", "tiny", "--json", "--no-cache", "--quiet"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert {"classic", "normalized"} <= set(data["metrics"])
    assert [s["key"] for s in data["attribution"]["steps"]] == [
        "model",
        "environment",
        "area",
        "indirect",
        "transparency",
        "material",
        "spectra",
        "ambient",
    ]
    assert data["validation"]["passed"] is True


@pytest.mark.slow
def test10_report_and_cache_at_tiny_quality(tmp_path, monkeypatch, capsys):
    """report writes the index and the scene page; its rungs fill the cache; a second
    report reads them back; cache info counts them and cache clear removes them."""
    monkeypatch.setenv("LIGHTING_COMPARE_CACHE", str(tmp_path / "cache"))
    out = tmp_path / "reports"
    assert main(["report", PLANE, "--out", str(out), "--quality", "tiny", "--quiet"]) == 0
    assert (out / "index.html").is_file() and (out / "lambert_plane" / "index.html").is_file()
    entries = sorted((tmp_path / "cache").glob("*.exr"))
    assert len(entries) == 2  # lambert_plane renders R0 and R2 (R1, R3 alias)
    assert main(["report", PLANE, "--out", str(out), "--quality", "tiny", "--quiet"]) == 0
    capsys.readouterr()
    assert main(["cache", "info"]) == 0
    assert "2" in capsys.readouterr().out
    assert main(["cache", "clear"]) == 0
    assert not list((tmp_path / "cache").glob("*.exr"))


@pytest.mark.slow
def test11_mesh_scene_renders_and_compares(tmp_path, capsys):
    """The suite's OBJ torus (vertex normals) through both renderers and a tiny comparison."""
    torus = str(SCENES / "mesh_torus.toml")
    for renderer in ("mitsuba", "phong"):
        out = tmp_path / f"{renderer}.exr"
        assert (
            main(
                [
                    "render",
                    torus,
                    "--renderer",
                    renderer,
                    "--spp",
                    "2",
                    "--quiet",
                    "--out",
                    str(out),
                ]
            )
            == 0
        )
        image = read_exr(out).image
        assert np.isfinite(image).all() and image.mean() > 0.01
    capsys.readouterr()
    assert main(["compare", torus, "--quality", "tiny", "--json", "--no-cache", "--quiet"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["validation"]["passed"] is True


@pytest.mark.slow
def test12_every_documented_option_runs(tmp_path, capsys):
    """Each option the README's command table documents, once: the Mitsuba
    render options, the Phong options, diff --maps, sweep --log --plot,
    validate --json."""
    for i, extra in enumerate(
        [
            ["--integrator", "direct", "--materials", "diffuse"],
            ["--integrator", "path", "--materials", "physical"],
            [
                "--renderer",
                "phong",
                "--model",
                "normalized",
                "--shadows",
                "none",
                "--ambient",
                "off",
            ],
            [
                "--renderer",
                "phong",
                "--model",
                "blinn",
                "--area-lights",
                "samples:4",
                "--ambient",
                "0.1,0.2,0.3",
                "--exposure",
                "1",
            ],
        ]
    ):
        out = tmp_path / f"r{i}.exr"
        assert main(["render", PLANE, "--spp", "2", "--quiet", "--out", str(out), *extra]) == 0
        meta = read_exr(out).metadata
        assert np.isfinite(read_exr(out).image).all()
        if "--renderer" in extra:
            assert meta["settings"]["model"] == extra[extra.index("--model") + 1]
        else:
            assert meta["settings"]["materials"] == extra[3]
    maps = tmp_path / "maps"
    assert (
        main(["diff", str(tmp_path / "r0.exr"), str(tmp_path / "r1.exr"), "--maps", str(maps)]) == 0
    )
    assert sorted(p.suffix for p in maps.iterdir()) and all(
        p.stat().st_size > 0 for p in maps.iterdir()
    )
    plot = tmp_path / "sweep.png"
    assert (
        main(
            [
                "sweep",
                str(SCENES / "soft_shadows.toml"),
                "--set",
                "lights[0].shape.size=0.5:2.0:2",
                "--log",
                "--plot",
                str(plot),
                "--quality",
                "tiny",
                "--no-cache",
                "--quiet",
            ]
        )
        == 0
    )
    assert plot.stat().st_size > 0
    capsys.readouterr()
    assert main(["validate", PLANE, "--spp", "4", "--json", "--quiet"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["mode"] for r in rows] == [
        "shared",
        "independent",
        "shared regions",
        "independent regions",
    ]
    assert all(r["verdict"] == "pass" for r in rows)


@pytest.mark.parametrize(
    "extra",
    [
        ["--renderer", "phong", "--transparency", "refract", "--depth", "2"],
        ["--renderer", "phong", "--transparency", "alpha", "--transparent-shadows", "blocked"],
        ["--renderer", "phong", "--transparency", "opaque"],
        ["--renderer", "mitsuba", "--integrator", "volpath", "--materials", "dielectric"],
        ["--renderer", "mitsuba"],  # volpath by default in a transparent scene
    ],
)
def test20_render_options_of_transparency(tmp_path, extra):
    out = tmp_path / "t.exr"
    assert (
        main(
            [
                "render",
                str(SCENES / "glass_sphere.toml"),
                "--spp",
                "2",
                "--quiet",
                "--out",
                str(out),
                *extra,
            ]
        )
        == 0
    )
    meta = read_exr(out).metadata
    if "--transparency" in extra:
        assert meta["settings"]["transparency"] == extra[extra.index("--transparency") + 1]
    else:
        assert meta["settings"]["integrator"]["type"] == "volpath"


@pytest.mark.parametrize("integrator", ["direct", "path"])
def test21_render_integrator_is_the_rungs(tmp_path, integrator):
    """``render --integrator direct`` on a transparent scene is R1's volpath (its
    shadow rays pass the glass), ``path`` is R2's; both with the rungs' rr_depth."""
    from compare.render.ladder import RUNGS
    from compare.scene import load_scene

    scene = load_scene(SCENES / "glass_sphere.toml")
    rung = {r.name: r for r in RUNGS}["R1" if integrator == "direct" else "R2"]
    out = tmp_path / "t.exr"
    assert (
        main(
            [
                "render",
                str(SCENES / "glass_sphere.toml"),
                "--spp",
                "1",
                "--quiet",
                "--integrator",
                integrator,
                "--out",
                str(out),
            ]
        )
        == 0
    )
    assert read_exr(out).metadata["settings"]["integrator"] == rung.integrator_dict(scene)


def test22_check_help_names_the_whole_default_suite(capsys):
    """``check`` without files checks the suite, imported scenes included, and says so."""
    with pytest.raises(SystemExit):
        main(["check", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "scenes/*.toml and the imported scenes/NAME/NAME.xml or .obj" in text


@pytest.mark.slow
@pytest.mark.parametrize(
    "command",
    [
        ["compare", "--json"],
        ["report", "--out", "{tmp}/report"],
        ["sweep", "--set", "camera.fov=30,40"],
    ],
    ids=["compare", "report", "sweep"],
)
def test_approximate_reaches_every_command_that_compares(command, tmp_path, capsys):
    """A file with an import approximation (a tent filter) is refused with exit 2
    by compare, report and sweep, and accepted by each with --approximate."""
    path = str(ROOT / "tests" / "scene" / "data" / "xml_approx" / "tiles_tent.xml")
    argv = [command[0], path, *(a.format(tmp=tmp_path) for a in command[1:])]
    argv += ["--quality", "tiny", "--no-cache", "--quiet"]
    assert main(argv) == 2
    assert "import approximation" in capsys.readouterr().err
    assert main(argv + ["--approximate"]) == 0
    if command[0] == "compare":
        data = json.loads(capsys.readouterr().out)
        assert any("tent" in a for a in data["provenance"]["approximations"])
