"""Hostile input (issue 10): what a careless or hostile user tries, organised by
the issue's classes of fault. Every case must end in exit 2 with one line per
problem naming the file, the field and what was expected, or succeed where
that is right; never a traceback, never exit 1.

Here: class 1 (non-finite numbers), class 2 on the scene side (what the
renderers cannot take must fail ``check``), class 8 for the options argparse
bounds, class 9 for the scene's messages, and the property test that mutates
valid scenes at random. The other classes are marked where they belong.
"""

from __future__ import annotations

import contextlib
import copy
import io
import json
import math
import re
import shutil
import struct
import subprocess
import sys
import tempfile
import time
import tomllib
import dataclasses
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, event, example, given, settings
from hypothesis import strategies as st
from hypothesis.database import DirectoryBasedExampleDatabase

from compare import cli
from compare.scene import load_scene
from compare.scene.schema import FLOAT32_MAX, INT32_MAX, UINT32_MAX

from tests.conftest import ROOT, SCENES
from tests.helpers import refuse_write_probes, run_cli

NAN, INF = math.nan, math.inf


# ----------------------------------------------------------------------------
# Helpers: scene data to TOML, the CLI in-process
# ----------------------------------------------------------------------------


class DupDict(dict):
    """A table whose keys in ``dups`` are written twice (a duplicated TOML key)."""

    dups: tuple = ()


def _key(k) -> str:
    return k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else json.dumps(k)


def to_toml(data: dict) -> str:
    """Scene data as TOML text: one ``key = value`` line per top-level key,
    inline tables below; floats as TOML writes them (nan, inf, -inf)."""

    def value(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, float):
            return (
                "nan"
                if math.isnan(v)
                else ("inf" if v == INF else "-inf" if v == -INF else repr(v))
            )
        if isinstance(v, (int, str)):
            return json.dumps(v) if isinstance(v, str) else str(v)
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return "{" + ", ".join(pairs(v)) + "}"

    def pairs(d):
        out = [f"{_key(k)} = {value(v)}" for k, v in d.items()]
        return out + [f"{_key(k)} = {value(d[k])}" for k in getattr(d, "dups", ()) if k in d]

    return "\n".join(pairs(data)) + "\n"


def _raw(name: str) -> dict:
    return tomllib.loads((SCENES / f"{name}.toml").read_text())


def write_scene(folder: Path, data: dict, meshes: dict | None = None) -> Path:
    """``folder/scene.toml`` from ``data``, with mesh files ``{relative path: bytes}``."""
    for rel, content in (meshes or {}).items():
        (folder / rel).parent.mkdir(parents=True, exist_ok=True)
        (folder / rel).write_bytes(content)
    path = folder / "scene.toml"
    path.write_text(to_toml(data))
    return path


_FIELD = re.compile(r"(\(top level\)|[A-Za-z_][\w-]*(\[\d+\])*(\.[\w-]+(\[\d+\])*)*): ")
_UNKNOWN = re.compile(r"unknown key .+ at [\w.\[\]*-]+ \(expected one of")
_TOML_LINE = re.compile(r"not valid TOML: .*\(at line \d+, column \d+\)")


def names_a_field(problem: str) -> bool:
    """A problem line (after ``FILE: ``) starts with a field path, or names the
    unknown key's path, or is a TOML syntax error with its line and column."""
    return bool(_FIELD.match(problem) or _UNKNOWN.match(problem) or _TOML_LINE.match(problem))


def refused(path: Path, field: str, expected: str) -> list[str]:
    """``check PATH`` exits 2; one of its one-line problems names ``field`` and says ``expected``."""
    rc, out, err = run_cli(["check", path])
    problems = err.strip().splitlines()
    assert rc == 2, (rc, out, err)
    assert "Traceback" not in err and all(p.startswith(f"{path}: ") for p in problems), err
    rest = [p[len(f"{path}: ") :] for p in problems]
    assert all(names_a_field(p) for p in rest), rest
    assert any(p.startswith(f"{field}: ") and expected in p for p in rest), rest
    return rest


def _binary_ply(verts, faces) -> bytes:
    head = (
        "ply\nformat binary_little_endian 1.0\nelement vertex {}\nproperty float x\n"
        "property float y\nproperty float z\nelement face {}\n"
        "property list uchar int vertex_indices\nend_header\n"
    ).format(len(verts), len(faces))
    return (
        head.encode()
        + b"".join(struct.pack("<3f", *v) for v in verts)
        + b"".join(struct.pack("<B3i", 3, *f) for f in faces)
    )


_TRI = [(0, 0, 0), (1, 0, 0), (0, 1, 0)]


# ----------------------------------------------------------------------------
# Class 1: non-finite numbers
# ----------------------------------------------------------------------------


class TestClass1NonFinite:
    """TOML allows nan and inf; every number the scene reads must be finite,
    checked at load with its field path."""

    @pytest.mark.parametrize(
        "mutate, field, found",
        [
            (
                lambda d: d["shapes"][0]["transform"][0]["rotate"].update(angle=NAN),
                "shapes[0].transform[0].rotate.angle",
                "nan",
            ),
            (lambda d: d["shapes"][0].update(size=INF), "shapes[0].size", "inf"),
            (
                lambda d: d["shapes"].append({"type": "sphere", "material": "grey", "radius": NAN}),
                "shapes[1].radius",
                "nan",
            ),
            (
                lambda d: d["lights"].append(
                    {"type": "directional", "direction": [NAN, -1, 0], "irradiance": 1}
                ),
                "lights[1].direction[0]",
                "nan",
            ),
            (lambda d: d["camera"].update(fov=NAN), "camera.fov", "nan"),
            (
                lambda d: d["lights"].append(
                    {"type": "area", "radiance": NAN, "shape": {"type": "disk"}}
                ),
                "lights[1].radiance",
                "nan",
            ),
            (lambda d: d["render"].update(exposure=NAN), "render.exposure", "nan"),
            (
                lambda d: d["materials"]["grey"].update(shininess=INF),
                "materials.grey.shininess",
                "inf",
            ),
            (lambda d: d["lights"][0].update(intensity=-INF), "lights[0].intensity", "-inf"),
            (lambda d: d["camera"].update(origin=[0.0, 1e300, 3.0]), "camera.origin[1]", "1e+300"),
        ],
    )
    def test_refused_with_field_path(self, tmp_path, mutate, field, found):
        data = _raw("lambert_plane")
        mutate(data)
        problems = refused(
            write_scene(tmp_path, data), field, f"found {found}, expected a finite number"
        )
        assert len(problems) == 1, problems


# ----------------------------------------------------------------------------
# Class 2: what the renderers cannot take fails `check` (the scene side)
# ----------------------------------------------------------------------------


class TestClass2RendererLimits:
    """``check`` finds everything a render would refuse, by Mitsuba's own limits
    and loaders."""

    @pytest.mark.parametrize(
        "key, value, expected",
        [
            ("spp", UINT32_MAX + 1, "expected integer >= 1 and <= 4294967295 (2^32 - 1"),
            ("max_depth", INT32_MAX + 1, "<= 2147483647 (2^31 - 1"),
            ("max_depth", 2**32, "<= 2147483647 (2^31 - 1"),
            ("seed", 2**32, "<= 4294967295 (2^32 - 1"),
            ("seed", 2**40 + 1, "<= 4294967295 (2^32 - 1"),
        ],
    )
    def test_integer_limits(self, tmp_path, key, value, expected):
        data = _raw("lambert_plane")
        data["render"][key] = value
        refused(write_scene(tmp_path, data), f"render.{key}", expected)

    def test_integer_limits_are_mitsubas(self):
        """The largest accepted values load in Mitsuba; one more is what it refuses."""
        from compare import backend

        mi = backend.mitsuba()
        mi.load_dict({"type": "independent", "sample_count": UINT32_MAX, "seed": UINT32_MAX})
        mi.load_dict({"type": "path", "max_depth": INT32_MAX})
        for d in (
            {"type": "independent", "sample_count": UINT32_MAX + 1},
            {"type": "independent", "seed": UINT32_MAX + 1},
            {"type": "path", "max_depth": INT32_MAX + 1},
        ):
            with pytest.raises(RuntimeError, match="out of bounds"):
                mi.load_dict(d)

    @pytest.mark.parametrize(
        "name, content, expected",
        [
            ("empty.obj", b"", "an empty file (0 bytes), expected an OBJ or PLY mesh"),
            (
                "noise.obj",
                bytes(np.random.default_rng(1).integers(0, 256, 4000, dtype=np.uint8)),
                "with no triangles Mitsuba can read",
            ),
            (
                "noise.ply",
                b"ply\n" + bytes(np.random.default_rng(2).integers(0, 256, 4000, dtype=np.uint8)),
                "which cannot be read",
            ),
            (
                "nan.obj",
                b"v 0 nan 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
                "with non-finite vertex positions (NaN or inf)",
            ),
            (
                "nan.ply",
                _binary_ply([(0, NAN, 0)] + _TRI[1:], [(0, 1, 2)]),
                "with non-finite vertex positions",
            ),
            (
                "index.obj",
                b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n",
                "refers to vertex 4, which the file does not define",
            ),
            (
                "index.ply",
                _binary_ply(_TRI, [(0, 1, 10**6)]),
                "with face index 1000000 (1 out of range)",
            ),
        ],
    )
    def test_bad_meshes(self, tmp_path, name, content, expected):
        data = _raw("mesh_torus")
        data["shapes"][1]["file"] = f"meshes/{name}"
        problems = refused(
            write_scene(tmp_path, data, {f"meshes/{name}": content}),
            "shapes[1].file",
            f"found 'meshes/{name}'",
        )
        assert len(problems) == 1 and expected in problems[0], problems

    def test_ply_index_out_of_range_in_a_process(self, tmp_path):
        """Mitsuba's PLY loader crashes the process on this file; ``check`` must
        refuse it before Mitsuba sees it, with nothing but the one line on stderr."""
        data = _raw("mesh_torus")
        data["shapes"][1]["file"] = "meshes/bad.ply"
        path = write_scene(tmp_path, data, {"meshes/bad.ply": _binary_ply(_TRI, [(0, 1, 10**6)])})
        res = subprocess.run(
            [sys.executable, "-m", "compare", "check", str(path)],
            capture_output=True,
            text=True,
            cwd=ROOT,
        )
        assert res.returncode == 2 and not res.stdout, res
        assert res.stderr == (
            f"{path}: shapes[1].file: found 'meshes/bad.ply' with face index 1000000 "
            "(1 out of range), expected indices from 0 to 2 (its 3 vertices)\n"
        )

    def test_truncated_mesh_with_vertices_only(self, tmp_path):
        """Cut before its faces, an OBJ loads in Mitsuba as an empty mesh: refused."""
        torus = (SCENES / "meshes" / "torus.obj").read_bytes()
        data = _raw("mesh_torus")
        path = write_scene(tmp_path, data, {"meshes/torus.obj": torus[: torus.index(b"\nf ")]})
        problems = refused(path, "shapes[1].file", "found 'meshes/torus.obj' with no triangles")
        assert len(problems) == 1

    def test_conductor_without_data(self, tmp_path):
        data = _raw("lambert_plane")
        data["materials"]["grey"]["physical"] = {"type": "roughconductor", "material": "gold"}
        refused(
            write_scene(tmp_path, data),
            "materials.grey.physical.material",
            "found 'gold', expected one of the conductors Mitsuba has data for: a-C, Ag, Al,",
        )

    def test_plastic_with_alpha(self, tmp_path):
        data = _raw("lambert_plane")
        data["materials"]["grey"]["physical"] = {"type": "plastic", "alpha": 0.3}
        rc, _, err = run_cli(["check", write_scene(tmp_path, data)])
        assert rc == 2 and "unknown key 'alpha' at materials.grey.physical.alpha" in err
        assert "plastic is smooth, use type = 'roughplastic'" in err

    def test_energy_above_one_is_valid_and_says_what_each_model_uses(self, tmp_path):
        data = _raw("lambert_plane")
        data["materials"]["grey"].update(kd=[0.7, 0.6, 0.5], ks=[0.5, 0.2, 0.6])
        path = write_scene(tmp_path, data)
        rc, out, err = run_cli(["check", path])
        assert rc == 0 and not err
        assert (
            "warning: materials.grey: kd + ks = [1.2, 0.8, 1.1] > 1: the classic and Blinn "
            "models use it as given; the energy-conserving BRDF (normalized variant, rungs "
            "R0-R2) uses ks = min(ks, 1 - kd) = [0.3, 0.2, 0.5]"
        ) in out
        mat = load_scene(path).materials["grey"]
        np.testing.assert_allclose(mat.conserving_ks, [0.3, 0.2, 0.5], atol=1e-12)
        assert mat.ks == (0.5, 0.2, 0.6)


# ----------------------------------------------------------------------------
# Class 3: work that cannot fit is refused before it starts (memory estimates:
# compare.analysis.budget; the estimates themselves: tests/render/test_budget.py)
# ----------------------------------------------------------------------------

import os  # noqa: E402  (this section's own imports)

#: What the refusals are judged against: a machine with this much memory
#: available (the issue's had about 20 GiB), so that the tests do not depend
#: on the machine they run on.
CLASS3_AVAILABLE_GIB = 16

#: The work each command would start, replaced by stand-ins that fail if called.
CLASS3_WORK = [
    ("compare.render.phong", "render_phong"),
    ("compare.render.phong", "render_phong_pass"),
    ("compare.render.passes", "run_moment"),
    ("compare.render.passes", "render_mitsuba"),
    ("compare.render.compile", "compile_scene"),
    ("compare.analysis.comparison", "compare_scene"),
    ("compare.pipeline", "run_sweep"),
    ("compare.pipeline", "build_report"),
    ("compare.pipeline", "compare_scenes"),
    ("compare.analysis.validation", "validate_files"),
]


class WorkStarted(Exception):
    """Raised by the stand-ins: the command went past its memory check."""


class TestClass3WorkThatCannotFit:
    """Memory is estimated before any work; too much gives exit 2, one line with
    the estimate, the limit and how to override it, and nothing written."""

    @pytest.fixture
    def place(self, tmp_path, monkeypatch):
        """(scenes folder, the empty working folder): the CLI runs in the second,
        the cache points into it, every render is a stand-in, and the machine
        has CLASS3_AVAILABLE_GIB available."""
        import importlib

        from compare.analysis import budget

        def started(*args, **kw):
            raise WorkStarted("work started")

        # Import every module first: one imported while another is patched would
        # bind the stand-in by name and keep it after the test.
        modules = [importlib.import_module(module) for module, _ in CLASS3_WORK]
        for module, (_, name) in zip(modules, CLASS3_WORK):
            monkeypatch.setattr(module, name, started)
        monkeypatch.setattr(budget, "available_bytes", lambda: CLASS3_AVAILABLE_GIB * budget.GIB)
        monkeypatch.delenv(budget.MEMORY_LIMIT_ENV, raising=False)
        scenes, work = tmp_path / "scenes", tmp_path / "work"
        scenes.mkdir()
        work.mkdir()
        data = _raw("soft_shadows")
        write_scene(scenes, data)
        (scenes / "scene.toml").rename(scenes / "soft.toml")
        data["camera"].update(width=16384, height=16384)  # the largest the schema allows
        write_scene(scenes, data)
        (scenes / "scene.toml").rename(scenes / "big.toml")
        monkeypatch.setenv("LIGHTING_COMPARE_CACHE", str(work / "cache"))
        monkeypatch.chdir(work)
        return scenes, work

    def refused(self, place, argv, what, part=None):
        """``argv`` exits 2 within a second, before any work, with one line
        ``error: WHAT: estimated X GiB ... (--memory-limit GIB to override)``,
        and writes nothing."""
        scenes, work = place
        before = _snapshot(scenes)
        start = time.perf_counter()
        rc, out, err = run_cli([str(scenes / a) if a.endswith(".toml") else a for a in argv])
        seconds = time.perf_counter() - start
        assert (rc, out) == (2, ""), (rc, out, err)
        assert err.count("\n") == 1 and "Traceback" not in err, err
        assert re.match(
            rf"error: {what}: estimated \d+\.\d GiB for .+, more than the "
            rf"{CLASS3_AVAILABLE_GIB}\.0 GiB available \(--memory-limit GIB to "
            r"override\)$",
            err.strip(),
        ), err
        if part:
            assert f", {part} " in err, err
        assert seconds < 1.0, f"refused only after {seconds:.2f} s"
        assert list(work.iterdir()) == [] and _snapshot(scenes) == before
        return err

    def test_area_light_samples(self, place):
        """``samples:100000000`` is past the strategy's bound: exit 2 at parse time,
        one line, before any work; within the bound, the points count in the estimate."""
        scenes, work = place
        start = time.perf_counter()
        rc, out, err = run_cli(
            [
                "render",
                scenes / "soft.toml",
                "--renderer",
                "phong",
                "--area-lights",
                "samples:100000000",
            ]
        )
        assert time.perf_counter() - start < 1.0
        assert (rc, out) == (2, "") and err == (
            "error: area-light strategy must be 'center' or 'samples:N' with 1 <= N <= 65536, "
            "got 'samples:100000000'\n"
        )
        assert list(work.iterdir()) == []
        from compare.analysis.budget import estimate_scene_render
        from compare.scene import load_scene

        points = estimate_scene_render(
            load_scene(scenes / "soft.toml"), renderer="phong", area_lights="samples:65536"
        ).parts["area-light points"]
        limit = f"{(estimate_scene_render(load_scene(scenes / 'soft.toml'), renderer='phong').total + points / 2) / 2**30:.4f}"
        rc, out, err = run_cli(
            [
                "render",
                scenes / "soft.toml",
                "--renderer",
                "phong",
                "--area-lights",
                "samples:65536",
                "--memory-limit",
                limit,
            ]
        )
        assert rc == 2 and "estimated" in err and list(work.iterdir()) == [], err

    def test_sweep_count(self, place):
        """``0:0.5:1000000000``: COUNT itself is bounded, before a value is made."""
        scenes, work = place
        start = time.perf_counter()
        rc, out, err = run_cli(
            ["sweep", scenes / "soft.toml", "--set", "lights[0].shape.size=0:0.5:1000000000"]
        )
        assert time.perf_counter() - start < 1.0
        assert (rc, out) == (2, "") and err == (
            "error: --set: COUNT: found 1000000000, expected an "
            "integer from 2 to 1000 (each value is a full "
            "comparison)\n"
        )
        assert list(work.iterdir()) == []

    @pytest.mark.parametrize(
        "argv, what, part",
        [
            (["render", "big.toml"], "render", "render film"),
            (["render", "big.toml", "--renderer", "phong"], "render", "render film"),
            (
                ["render", "big.toml", "--renderer", "phong", "--spp", "1"],
                "render",
                "writing the EXR and PNG",
            ),
            (["compare", "big.toml"], "compare", "Phong pass film"),
            (["compare", "big.toml", "--quality", "tiny", "--no-cache"], "compare", None),
            (["report", "big.toml", "--out", "out"], "report", "Phong pass film"),
            (["report", "soft.toml", "big.toml", "--out", "out"], "report", None),
            (["sweep", "big.toml", "--set", "camera.fov=30:40:2"], "sweep", "Phong pass film"),
            (["validate", "big.toml"], "validate", None),
        ],
        ids=lambda x: "-".join(x) if isinstance(x, list) else None,
    )
    def test_largest_resolution(self, place, argv, what, part):
        err = self.refused(place, argv, what, part)
        assert "16384 x 16384" in err or "4096 x 4096" in err  # tiny: a quarter

    def test_sweep_to_the_largest_resolution(self, place):
        """The sweep's estimate is its largest point's, named with its value."""
        err = self.refused(
            place, ["sweep", "big.toml", "--set", "camera.height=96:16384:5"], "sweep"
        )
        assert (
            "for 5 values of camera.height, at most at camera.height = 16384: 16384 x 16384" in err
        )

    def test_limit_overrides(self, place, monkeypatch):
        """``--memory-limit`` and the environment override what is available:
        above the estimate the work starts (here: the stand-in), below it the
        message names the limit given."""
        scenes, work = place
        argv = ["render", scenes / "big.toml", "--renderer", "phong", "--quiet"]
        rc, out, err = run_cli(argv + ["--memory-limit", "100000"])
        assert rc == 1 and "work started" in err
        monkeypatch.setenv("LIGHTING_COMPARE_MEMORY_LIMIT", "100000")
        rc, out, err = run_cli(argv)
        assert rc == 1 and "work started" in err
        rc, out, err = run_cli(argv + ["--memory-limit", "8"])  # the option wins
        assert rc == 2 and err.strip().endswith(
            "more than the --memory-limit of 8.0 GiB (raise it to override)"
        ), err
        monkeypatch.setenv("LIGHTING_COMPARE_MEMORY_LIMIT", "0.01")
        rc, out, err = run_cli(["compare", scenes / "soft.toml"])
        assert rc == 2 and "more than the LIGHTING_COMPARE_MEMORY_LIMIT of 0.01 GiB" in err
        monkeypatch.setenv("LIGHTING_COMPARE_MEMORY_LIMIT", "plenty")
        rc, out, err = run_cli(["compare", scenes / "soft.toml"])
        assert rc == 2 and err == (
            "error: LIGHTING_COMPARE_MEMORY_LIMIT: found 'plenty', expected "
            "a number of GiB > 0 (1 GiB = 2^30 bytes)\n"
        )
        assert list(work.iterdir()) == []

    @pytest.mark.parametrize("value", ["nan", "inf", "0", "-2", "lots"])
    @pytest.mark.parametrize("command", ["render", "compare", "sweep", "report", "validate"])
    def test_memory_limit_is_bounded_at_parse_time(self, command, value):
        argv = [command, "s.toml", "--memory-limit", value] + (
            ["--set", "x=1:2:2"] if command == "sweep" else []
        )
        rc, out, err = run_cli(argv)
        assert rc == 2 and not out
        assert f"argument --memory-limit: found '{value}', expected a number of GiB > 0" in err

    @pytest.mark.parametrize(
        "argv",
        [
            ["render", "lambert_plane.toml"],
            ["render", "soft_shadows.toml", "--renderer", "phong"],
            ["render", "soft_shadows.toml", "--renderer", "phong", "--area-lights", "samples:4096"],
            ["compare", "cornell_box.toml"],
            ["compare", "mesh_torus.toml", "--quality", "final"],
            ["sweep", "soft_shadows.toml", "--set", "lights[0].shape.size=0.2:2.0:5"],
            ["report"],
            ["report", "--quality", "final"],
            ["validate"],
        ],
        ids=lambda a: "-".join(a),
    )
    def test_the_suite_is_accepted(self, monkeypatch, argv):
        """With what this machine really has, every command on the suite passes
        its memory check and starts its work (the stand-in)."""
        import importlib

        def started(*args, **kw):
            raise WorkStarted("work started")

        # Import every module first: one imported while another is patched would
        # bind the stand-in by name and keep it after the test.
        modules = [importlib.import_module(module) for module, _ in CLASS3_WORK]
        for module, (_, name) in zip(modules, CLASS3_WORK):
            monkeypatch.setattr(module, name, started)
        monkeypatch.delenv("LIGHTING_COMPARE_MEMORY_LIMIT", raising=False)
        monkeypatch.chdir(ROOT)  # report / validate: the default scenes
        rc, out, err = run_cli(
            [f"scenes/{a}" if a.endswith(".toml") else a for a in argv]
            + ["--out", str(ROOT / "reports" / "unused.exr")] * (argv[0] == "render")
        )
        assert rc == 1 and "work started" in err, err

    def test_refused_in_a_fresh_process(self, tmp_path):
        """The command that ran the machine out of memory, as a user runs it:
        exit 2 and one line on stderr, at once (the limit fixed by the
        environment, so that a larger machine refuses it too)."""
        env = {
            **os.environ,
            "LIGHTING_COMPARE_MEMORY_LIMIT": str(CLASS3_AVAILABLE_GIB),
            "LIGHTING_COMPARE_CACHE": str(tmp_path / "cache"),
        }
        big = _raw("soft_shadows")
        big["camera"].update(width=16384, height=16384)
        (tmp_path / "scenes").mkdir()
        write_scene(tmp_path / "scenes", big)
        scene = tmp_path / "scenes" / "scene.toml"
        before = sorted(tmp_path.rglob("*"))
        res = subprocess.run(
            [
                sys.executable,
                "-m",
                "compare",
                "render",
                str(scene),
                "--renderer",
                "phong",
                "--area-lights",
                "samples:64",
            ],
            capture_output=True,
            text=True,
            cwd=tmp_path,
            env=env,
            timeout=60,
        )
        assert res.returncode == 2 and not res.stdout, res
        assert res.stderr.startswith("error: render: estimated ") and res.stderr.count("\n") == 1
        assert (
            f"more than the LIGHTING_COMPARE_MEMORY_LIMIT of {CLASS3_AVAILABLE_GIB}.0 GiB"
            in res.stderr
        )
        assert sorted(tmp_path.rglob("*")) == before


# ----------------------------------------------------------------------------
# Class 4: scenes where no light reaches the camera
# ----------------------------------------------------------------------------


def _dark(kind: str) -> dict:
    """lambert_plane made dark in one of the issue's four ways."""
    data = _raw("lambert_plane")
    if kind == "every light zero":
        data["lights"][0]["intensity"] = 0.0
    elif kind == "no shapes":
        data["shapes"] = []
    elif kind == "only ambient":
        data["lights"] = [{"type": "ambient", "Ia": 0.1}]
    elif kind == "camera inside an object":
        data["shapes"].append(
            {
                "type": "sphere",
                "material": "grey",
                "center": data["camera"]["origin"],
                "radius": 0.5,
            }
        )
    return data


DARK = ("every light zero", "no shapes", "only ambient", "camera inside an object")


@pytest.mark.slow
class TestClass4NoLightReachesTheCamera:
    """compare and report succeed; an undefined metric is a dash and its reason,
    the page is written, and validate does not PASS on nothing."""

    @pytest.mark.parametrize("kind", DARK)
    def test_compare_succeeds_with_undefined_metrics(self, kind, tmp_path, monkeypatch):
        monkeypatch.setenv("LIGHTING_COMPARE_CACHE", str(tmp_path / "cache"))
        scene = write_scene(tmp_path, _dark(kind))
        rc, out, err = run_cli(["compare", scene, "--quality", "tiny", "--json", "--quiet"])
        assert rc == 0 and "Traceback" not in err, err
        data = json.loads(out)
        ratio = data["metrics"]["classic"]["energy_ratio"]
        assert ratio["value"] is None and "undefined" in ratio["reason"]

    def test_report_writes_the_page(self, tmp_path, monkeypatch):
        monkeypatch.setenv("LIGHTING_COMPARE_CACHE", str(tmp_path / "cache"))
        scene = write_scene(tmp_path, _dark("every light zero"))
        rc, out, err = run_cli(
            ["report", scene, "--out", tmp_path / "out", "--quality", "tiny", "--quiet"]
        )
        assert rc == 0, err
        (page,) = [p.read_text() for p in (tmp_path / "out").glob("*/index.html")]
        assert "undefined" in page and "—" in page

    def test_validate_does_not_pass_on_nothing(self, tmp_path):
        data = _raw("lambert_plane")
        data["camera"].update(origin=[0.0, 2.9, 0.0], target=[0.0, 5.0, 0.0], up=[0.0, 0.0, 1.0])
        data["lights"] = [
            {
                "type": "area",
                "radiance": 1.0,
                "shape": {
                    "type": "rectangle",
                    "size": 50.0,
                    "transform": [
                        {"rotate": {"axis": [1, 0, 0], "angle": 90}},
                        {"translate": [0.0, 3.0, 0.0]},
                    ],
                },
            }
        ]
        rc, out, err = run_cli(["validate", write_scene(tmp_path, data), "--spp", "2", "--quiet"])
        assert rc == 1 and "nothing tested" in out and "pass" not in out.split("\n", 2)[2]


# ----------------------------------------------------------------------------
# Class 5: the cache trusts more than it checks (one case per example here;
# the mechanisms in detail: tests/render/test_cache.py)
# ----------------------------------------------------------------------------


class TestClass5Cache:
    def _entry(self, tmp_path):
        from compare.render.cache import Cache, render_key
        from compare.render.passes import Render
        from compare.scene import parse_scene

        scene = parse_scene(_raw("lambert_plane"))
        cache = Cache(tmp_path)
        key = render_key("rung", scene, spp=4, seed=1, name="R0")
        other = render_key("rung", scene, spp=4, seed=1, name="R2")
        render = Render(
            np.full((4, 4, 3), 0.5, np.float32),
            4,
            1,
            0.1,
            {"rung": "R0"},
            np.full((4, 4, 3), 0.5, np.float32),
            np.full((4, 4, 3), 0.3, np.float32),
        )
        return cache, key, other, cache.store(key, render)

    def test_one_changed_metadata_byte_is_a_miss(self, tmp_path):
        cache, key, _, path = self._entry(tmp_path)
        data = path.read_bytes()
        field = b"lc.spp\x00string\x00\x01\x00\x00\x004"  # the attribute: "4"
        at = data.index(field) + len(field) - 1
        path.write_bytes(data[:at] + b"8" + data[at + 1 :])
        assert cache.load(key) is None and not path.exists()

    def test_a_copy_under_another_key_is_not_used(self, tmp_path):
        cache, key, other, path = self._entry(tmp_path)
        shutil.copy(path, cache.path(other))
        assert cache.load(other) is None and cache.load(key) is not None

    def test_clear_removes_only_its_own_entries(self, tmp_path):
        from compare.io.images import write_exr

        cache, key, _, path = self._entry(tmp_path)
        mine = write_exr(tmp_path / "my_render.exr", np.zeros((2, 2, 3), np.float32))
        assert cache.clear() == 1 and mine.exists() and not path.exists()

    def test_a_cache_path_that_is_a_file_fails_before_work(self, tmp_path, monkeypatch):
        blocker = tmp_path / "cache"
        blocker.write_text("not a folder")
        monkeypatch.setenv("LIGHTING_COMPARE_CACHE", str(blocker))
        start = time.perf_counter()
        rc, out, err = run_cli(["compare", SCENES / "lambert_plane.toml", "--quality", "tiny"])
        assert rc == 2 and str(blocker) in err and time.perf_counter() - start < 2.0


# ----------------------------------------------------------------------------
# Class 6: output paths (one case per example here; in detail:
# tests/test_cli_outputs.py and tests/io/)
# ----------------------------------------------------------------------------


class TestClass6OutputPaths:
    def test_a_scene_name_cannot_escape_the_output_folder(self, tmp_path, monkeypatch):
        from compare.io.paths import safe_name

        assert "/" not in safe_name("../../../x") and ".." not in safe_name("../../../x")

    def test_an_unwritable_out_fails_before_the_render(self, tmp_path):
        blocker = tmp_path / "file"
        blocker.write_text("x")
        start = time.perf_counter()
        rc, out, err = run_cli(
            ["render", SCENES / "lambert_plane.toml", "--quiet", "--out", blocker / "r.exr"]
        )
        assert rc == 2 and str(blocker / "r.exr") in err and ".tmp-" not in err
        assert time.perf_counter() - start < 2.0

    def test_a_second_report_writer_is_refused(self, tmp_path):
        from compare.io.lock import FolderBusyError, FolderLock

        first = FolderLock(tmp_path, purpose="report").acquire()
        try:
            with pytest.raises(FolderBusyError):
                FolderLock(tmp_path, purpose="report").acquire()
        finally:
            first.release()
        FolderLock(tmp_path, purpose="report").acquire().release()  # free again


# ----------------------------------------------------------------------------
# Class 7: machine-readable output stays machine-readable (the corrupt-entry
# case end to end: tests/test_cli_outputs.py::test06)
# ----------------------------------------------------------------------------


@pytest.mark.slow
class TestClass7JsonStaysJson:
    def test_compare_json_after_a_corrupt_cache_entry(self, tmp_path):
        env = {**__import__("os").environ, "LIGHTING_COMPARE_CACHE": str(tmp_path / "cache")}
        cmd = [
            sys.executable,
            "-m",
            "compare",
            "compare",
            str(SCENES / "lambert_plane.toml"),
            "--quality",
            "tiny",
            "--json",
            "--quiet",
        ]
        assert subprocess.run(cmd, capture_output=True, env=env, cwd=ROOT).returncode == 0
        for entry in (tmp_path / "cache").glob("*.exr"):
            entry.write_bytes(entry.read_bytes()[: entry.stat().st_size // 2])
        res = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT)
        assert res.returncode == 0, res.stderr
        json.loads(res.stdout)  # nothing but the document
        assert "re-render" in res.stderr or "unreadable" in res.stderr


# ----------------------------------------------------------------------------
# Class 8: numeric options have a bound at parse time
# ----------------------------------------------------------------------------


class TestClass8NumericOptions:
    """argparse refuses the value (exit 2, the option named) before any work.
    ``sweep --set x=nan:1:2`` is parsed by compare.analysis.sweep: its tests."""

    @pytest.mark.parametrize(
        "argv, option, found",
        [
            (["diff", "a.exr", "b.exr", "--exposure", "nan"], "--exposure", "'nan'"),
            (["diff", "a.exr", "b.exr", "--exposure", "1e6"], "--exposure", "'1e6'"),
            (["diff", "a.exr", "b.exr", "--exposure=-inf"], "--exposure", "'-inf'"),
            (["render", "s.toml", "--exposure", "inf"], "--exposure", "'inf'"),
            (["render", "s.toml", "--exposure", "20.5"], "--exposure", "'20.5'"),
            (["validate", "--spp", "1"], "--spp", "'1'"),
            (["render", "s.toml", "--spp", str(2**32)], "--spp", f"'{2**32}'"),
            (["render", "s.toml", "--spp", "0"], "--spp", "'0'"),
            (["render", "s.toml", "--seed", str(2**32)], "--seed", f"'{2**32}'"),
            (["validate", "--seed=-1"], "--seed", "'-1'"),
            (["render", "s.toml", "--spp", "1e3"], "--spp", "'1e3'"),
        ],
    )
    def test_refused_at_parse_time(self, tmp_path, monkeypatch, argv, option, found):
        monkeypatch.chdir(tmp_path)
        rc, out, err = run_cli(argv)
        assert rc == 2 and not out and "Traceback" not in err
        assert f"argument {option}: found {found}, expected" in err, err
        assert list(tmp_path.iterdir()) == []

    @pytest.mark.parametrize(
        "argv, attr, value",
        [
            (["diff", "a.exr", "b.exr", "--exposure", "-20"], "exposure", -20.0),
            (["render", "s.toml", "--exposure", "20"], "exposure", 20.0),
            (["validate", "--spp", "2"], "spp", 2),
            (["render", "s.toml", "--spp", str(UINT32_MAX)], "spp", UINT32_MAX),
            (["render", "s.toml", "--seed", str(UINT32_MAX)], "seed", UINT32_MAX),
        ],
    )
    def test_bounds_are_inclusive(self, argv, attr, value):
        assert getattr(cli.build_parser().parse_args(argv), attr) == value


# ----------------------------------------------------------------------------
# Class 9: messages that mislead (the scene's; the PNG mask and sweep's --log
# are the io and sweep tests')
# ----------------------------------------------------------------------------


class TestClass9Messages:
    def test_empty_description(self, tmp_path):
        data = _raw("lambert_plane")
        data["description"] = ""
        refused(
            write_scene(tmp_path, data), "description", "is empty, expected a non-empty description"
        )

    def test_no_lights(self, tmp_path):
        data = _raw("lambert_plane")
        data["lights"] = []
        refused(write_scene(tmp_path, data), "lights", "is empty, expected at least one light")

    def test_empty_mesh_is_not_a_memory_map_error(self, tmp_path):
        data = _raw("mesh_torus")
        problems = refused(
            write_scene(tmp_path, data, {"meshes/torus.obj": b""}),
            "shapes[1].file",
            "an empty file (0 bytes), expected an OBJ or PLY mesh",
        )
        assert not any("map" in p for p in problems)


# ----------------------------------------------------------------------------
# Property test: random mutants of valid scenes
# ----------------------------------------------------------------------------

_BASES = {name: _raw(name) for name in ("lambert_plane", "mesh_torus")}
_TORUS = (SCENES / "meshes" / "torus.obj").read_bytes()
_NUMBERS = [
    NAN,
    INF,
    -INF,
    1e300,
    3.5e38,
    1e30,
    1e15,
    -1.0,
    -1,
    0,
    0.0,
    1e-30,
    1e-300,
    2**31,
    2**32,
    2**63 - 1,
    -(2**63),
    0.5,
    1,
    7,
]


def _leaves(data, parts=()):
    """(path, value) of every scalar in ``data``."""
    items = (
        data.items()
        if isinstance(data, dict)
        else enumerate(data)
        if isinstance(data, list)
        else ()
    )
    if not items and not isinstance(data, (dict, list)):
        yield parts, data
    for key, value in items:
        yield from _leaves(value, parts + (key,))


def _entries(data, parts=()):
    """Path of every table entry and list item in ``data``."""
    items = (
        data.items()
        if isinstance(data, dict)
        else enumerate(data)
        if isinstance(data, list)
        else ()
    )
    for key, value in items:
        yield parts + (key,)
        yield from _entries(value, parts + (key,))


@st.composite
def mutants(draw):
    """(base scene name, mutations): 1 to 3 of number / string / type changes,
    entries dropped or duplicated, and for the mesh scene a damaged mesh file."""
    base = draw(st.sampled_from(sorted(_BASES)))
    data = _BASES[base]
    leaves = list(_leaves(data))
    numbers = [p for p, v in leaves if isinstance(v, (int, float)) and not isinstance(v, bool)]
    strings = [p for p, v in leaves if isinstance(v, str)]
    entries = list(_entries(data))
    ops = [
        st.tuples(
            st.just("number"),
            st.sampled_from(numbers),
            st.sampled_from(_NUMBERS)
            | st.floats(allow_nan=True, allow_infinity=True)
            | st.integers(-(2**63), 2**63 - 1),
        ),
        st.tuples(
            st.just("string"), st.sampled_from(strings), st.sampled_from(["", "  ", "x", "nan"])
        ),
        st.tuples(
            st.just("type"),
            st.sampled_from([p for p, _ in leaves]),
            st.sampled_from(["1", [], {}, True, [1.0], [NAN, 0, 0]]),
        ),
        st.tuples(st.just("drop"), st.sampled_from(entries)),
        st.tuples(st.just("duplicate"), st.sampled_from(entries)),
    ]
    if base == "mesh_torus":
        ops.append(
            st.tuples(
                st.just("mesh"),
                st.sampled_from(["truncate", "empty", "noise", "nan", "index"]),
                st.floats(0.0, 1.0),
            )
        )
    return base, tuple(draw(st.lists(st.one_of(ops), min_size=1, max_size=3)))


def _parent(data, path):
    node = data
    for part in path[:-1]:
        node = node[part]
    node[path[-1]]  # noqa: B018 - must exist
    return node


def apply(base: str, mutations) -> tuple[dict, dict]:
    """The mutated scene data and its mesh files ``{relative path: bytes}``."""
    data = copy.deepcopy(_BASES[base])
    mesh = _TORUS if base == "mesh_torus" else None
    for op, *args in mutations:
        if op == "mesh":
            kind, x = args
            mesh = {
                "truncate": _TORUS[: int(x * len(_TORUS))],
                "empty": b"",
                "noise": bytes(
                    np.random.default_rng(int(x * 1000)).integers(0, 256, 3000, dtype=np.uint8)
                ),
                "nan": _TORUS.replace(b"v 0.980000", b"v nan", 1),
                "index": _TORUS + b"f 1 2 99999\n",
            }[kind]
            continue
        path = args[0]
        try:
            parent = _parent(data, path)
        except (KeyError, IndexError, TypeError):
            continue  # an earlier mutation removed or replaced it
        key = path[-1]
        if op in ("number", "string", "type"):
            parent[key] = copy.deepcopy(args[1])
        elif op == "drop":
            del parent[key]
        elif isinstance(parent, list):  # duplicate a list item
            parent.insert(key, copy.deepcopy(parent[key]))
        else:  # duplicate a table key: written twice in the TOML
            dup = DupDict(parent)
            dup.dups = (key,)
            if len(path) == 1:
                data = dup
            else:
                _parent(data, path[:-1])[path[-2]] = dup
    return data, ({"meshes/torus.obj": mesh} if mesh is not None else {})


def _snapshot(folder: Path) -> dict:
    return {p: p.stat().st_mtime_ns for p in folder.rglob("*")}


@pytest.fixture(scope="module")
def mutant_root(tmp_path_factory):
    return tmp_path_factory.mktemp("mutants")


def _numbers(value):
    """Every number in a loaded scene's records (dataclasses, dicts, tuples)."""
    if dataclasses.is_dataclass(value):
        for f in dataclasses.fields(value):
            yield from _numbers(getattr(value, f.name))
    elif isinstance(value, dict):
        for v in value.values():
            yield from _numbers(v)
    elif isinstance(value, (list, tuple, np.ndarray)):
        for v in value:
            yield from _numbers(v)
    elif isinstance(value, (int, float, np.number)) and not isinstance(value, bool):
        yield value


def _accepted_scene_is_finite(path: Path):
    """An accepted scene holds finite numbers only, and Mitsuba renders it (rung
    R3's materials, 8 x 8, 1 spp) to a finite image."""
    from compare.render.compile import compile_scene
    from compare.render.passes import render_mitsuba

    scene = load_scene(path)
    assert all(math.isfinite(x) and abs(x) <= FLOAT32_MAX for x in _numbers(scene)), scene
    tiny = replace(scene, camera=replace(scene.camera, width=8, height=8))
    image = render_mitsuba(compile_scene(tiny, materials="physical"), spp=1).image
    assert image.shape == (8, 8, 3) and np.isfinite(image).all()


@settings(
    max_examples=100,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
    database=DirectoryBasedExampleDatabase(str(ROOT / "tests" / "hypothesis-db")),
)
@given(mutant=mutants())
# Kept examples. These failed before the checks they name: the finiteness walk
# (a NaN angle was accepted, the floor silently gone), the mesh checks (a torus
# cut before its faces, a face index past the vertices, random bytes: accepted,
# then the render raised).
@example(
    mutant=("lambert_plane", (("number", ("shapes", 0, "transform", 0, "rotate", "angle"), NAN),))
)
@example(mutant=("mesh_torus", (("mesh", "truncate", 0.3),)))
@example(mutant=("mesh_torus", (("mesh", "index", 0.0),)))
@example(mutant=("mesh_torus", (("mesh", "noise", 0.5),)))
# One of each other kind the issue names: a seed past 32 bits, a duplicated key
# (a TOML error naming its line), a blank string, a dropped required key.
@example(mutant=("lambert_plane", (("number", ("render", "seed"), 2**32),)))
@example(mutant=("lambert_plane", (("duplicate", ("camera", "fov")),)))
@example(mutant=("lambert_plane", (("string", ("description",), "  "),)))
@example(mutant=("mesh_torus", (("drop", ("lights", 1, "shape", "type")),)))
def test_property_check_accepts_or_names_a_field(mutant_root, mutant):
    """``check`` on a mutant either accepts it (and a tiny render is finite) or
    exits 2 with one line per problem, each naming the file and a field; never
    exit 1, never a traceback, never a file written."""
    base, mutations = mutant
    data, meshes = apply(base, mutations)
    folder = Path(tempfile.mkdtemp(dir=mutant_root))
    try:
        path = write_scene(folder, data, meshes)
        before = _snapshot(mutant_root)
        with contextlib.chdir(folder):
            rc, out, err = run_cli(["check", path])
        assert _snapshot(mutant_root) == before, "check wrote a file"
        assert rc in (0, 2), (rc, err)
        event(f"check exit {rc}")
        assert "Traceback" not in err and "Traceback" not in out
        if rc == 2:
            lines = err.strip().splitlines()
            assert lines and all(line.startswith(f"{path}: ") for line in lines), err
            assert all(names_a_field(line[len(f"{path}: ") :]) for line in lines), err
        else:
            assert out.startswith(f"ok  {path}") and not err
            _accepted_scene_is_finite(path)
    finally:
        shutil.rmtree(folder, ignore_errors=True)


# ----------------------------------------------------------------------------
# Round 2 (issue "Hostile input, round 2"), class 1: the report deletes files it
# did not write. The mechanism: compare.pipeline.folder (the manifest); its
# rules in detail, with a property test over random user folders:
# tests/pipeline/test_folder.py. Here the real report, end to end.
# ----------------------------------------------------------------------------


def _digest(root: Path) -> dict:
    import hashlib

    return {
        str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


@pytest.mark.slow
class TestRound2Class1ReportFolder:
    def test_a_users_scene_folder_survives_byte_for_byte(self, tmp_path, monkeypatch):
        monkeypatch.setenv("LIGHTING_COMPARE_CACHE", str(tmp_path / "cache"))
        user = tmp_path / "my_scene"
        for rel, data in {
            "meshes/m.obj": b"v 0 0 0\n",
            "meshes/README.txt": b"notes",
            "textures/wood.png": b"\x89PNG not really",
            ".thesis.tmp-final": b"x",
            ".photos.trash-2024/keep.txt": b"keep",
            "scene/notes.txt": b"inside the page folder",
        }.items():
            (user / rel).parent.mkdir(parents=True, exist_ok=True)
            (user / rel).write_bytes(data)
        shutil.copy(SCENES / "lambert_plane.toml", user / "scene.toml")
        before = _digest(user)
        rc, _, err = run_cli(
            ["report", user / "scene.toml", "--out", user, "--quality", "tiny", "--quiet"]
        )
        assert rc == 0, err
        after = _digest(user)
        assert {k: after.get(k) for k in before} == before
        assert (user / "scene" / "index.html").is_file()

    def test_the_suites_layout_copied_into_a_folder_scenes(self, tmp_path, monkeypatch):
        monkeypatch.setenv("LIGHTING_COMPARE_CACHE", str(tmp_path / "cache"))
        shutil.copytree(SCENES / "metal_lamp", tmp_path / "scenes" / "metal_lamp")
        before = _digest(tmp_path / "scenes")
        monkeypatch.chdir(tmp_path)
        rc, _, err = run_cli(
            [
                "report",
                "scenes/metal_lamp/metal_lamp.xml",
                "--out",
                "scenes",
                "--quality",
                "tiny",
                "--quiet",
            ]
        )
        assert rc == 0, err
        after = _digest(tmp_path / "scenes")
        assert {k: after.get(k) for k in before} == before
        assert (tmp_path / "scenes" / "metal_lamp" / "index.html").is_file()

    def test_a_file_in_the_way_is_refused_before_any_rendering(self, tmp_path, monkeypatch):
        monkeypatch.setenv("LIGHTING_COMPARE_CACHE", str(tmp_path / "cache"))
        out = tmp_path / "out"
        (out / "lambert_plane").mkdir(parents=True)
        (out / "lambert_plane" / "index.html").write_text("my page")
        start = time.perf_counter()
        rc, _, err = run_cli(
            ["report", SCENES / "lambert_plane.toml", "--out", out, "--quality", "tiny", "--quiet"]
        )
        assert rc == 2 and err.count("\n") == 1, err
        assert f"{out / 'lambert_plane' / 'index.html'}: exists and was not written" in err
        assert (out / "lambert_plane" / "index.html").read_text() == "my page"
        assert not (tmp_path / "cache").exists() or not list((tmp_path / "cache").glob("*.exr"))
        assert time.perf_counter() - start < 30


# ----------------------------------------------------------------------------
# Round 2, class 2: an input overwritten. Every file the importer read is an
# input, compared by resolved path and by device and inode
# (compare.scene.export.write_import).
# ----------------------------------------------------------------------------


class TestRound2Class2InputsAreNeverOverwritten:
    @pytest.fixture
    def table(self, tmp_path):
        folder = tmp_path / "obj_table"
        shutil.copytree(SCENES / "obj_table", folder)
        return folder

    @pytest.mark.parametrize("target", ["obj_table.overlay.toml", "linked.toml"])
    def test_the_overlay_and_a_hard_link_of_an_input(self, table, target):
        import os

        if target == "linked.toml":
            os.link(table / "obj_table.mtl", table / target)
        before = _digest(table)
        rc, _, err = run_cli(["import", table / "obj_table.obj", "-o", table / target, "--force"])
        assert rc == 2 and "would overwrite its own input" in err and err.count("\n") == 1, err
        assert _digest(table) == before


# ----------------------------------------------------------------------------
# Round 2, class 4: hangs. --scheduler is probed (connect and handshake within
# --connect-timeout) before Dask is given it; --workers is bounded by the cores
# and the memory (compare.pipeline.executors).
# ----------------------------------------------------------------------------


@contextlib.contextmanager
def _peer(reply: bytes | None, *, hang_up: bool = False):
    """A loopback TCP server that answers each connection with ``reply`` at
    once (None: accepts and says nothing), then hangs up if ``hang_up``;
    for a bounded time."""
    import socket
    import threading

    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(4)
    server.settimeout(0.2)
    stop = threading.Event()
    held = []

    def serve():
        deadline = time.monotonic() + 60
        while not stop.is_set() and time.monotonic() < deadline:
            try:
                conn, _ = server.accept()
            except OSError:
                continue
            held.append(conn)
            if reply is not None:
                conn.sendall(reply)
            if hang_up:
                conn.close()

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    try:
        yield f"tcp://127.0.0.1:{server.getsockname()[1]}"
    finally:
        stop.set()
        thread.join(timeout=2)
        for conn in held:
            conn.close()
        server.close()


class TestRound2Class4Hangs:
    @pytest.fixture(autouse=True)
    def _needs_the_extra(self):
        pytest.importorskip("distributed", reason="the optional 'cluster' extra")

    @pytest.mark.parametrize(
        "reply, expected",
        [
            (b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n", "not in Dask's protocol"),
            (b"HTTP/1.0 200 OK\r\n\r\n<html>", "not in Dask's protocol"),
            (b"hi", "closed the connection without a Dask handshake"),
            (None, "did not answer within 1 s"),
        ],
        ids=["http-400", "http-200", "short", "silent"],
    )
    def test_a_peer_that_is_not_a_scheduler(self, tmp_path, reply, expected):
        with _peer(reply, hang_up=reply == b"hi") as address:
            start = time.perf_counter()
            rc, _, err = run_cli(
                [
                    "report",
                    SCENES / "lambert_plane.toml",
                    "--out",
                    tmp_path / "r",
                    "--scheduler",
                    address,
                    "--connect-timeout",
                    "1",
                    "--quiet",
                ]
            )
        assert time.perf_counter() - start < 20
        assert rc == 2 and expected in err and err.count("\n") == 1, err
        assert "Traceback" not in err and "MemoryError" not in err
        assert not (tmp_path / "r").exists()

    def test_the_timeout_from_the_environment(self, tmp_path, monkeypatch):
        monkeypatch.setenv("LIGHTING_COMPARE_CONNECT_TIMEOUT", "0.5")
        with _peer(None) as address:
            rc, _, err = run_cli(
                ["compare", SCENES / "lambert_plane.toml", "--scheduler", address, "--quiet"]
            )
        assert rc == 2 and "did not answer within 0.5 s" in err, err
        monkeypatch.setenv("LIGHTING_COMPARE_CONNECT_TIMEOUT", "soon")
        rc, _, err = run_cli(
            [
                "compare",
                SCENES / "lambert_plane.toml",
                "--scheduler",
                "tcp://127.0.0.1:9",
                "--quiet",
            ]
        )
        assert rc == 2 and "LIGHTING_COMPARE_CONNECT_TIMEOUT: found 'soon'" in err, err
        monkeypatch.setenv("LIGHTING_COMPARE_CONNECT_TIMEOUT", "1e308")  # an OverflowError before
        rc, _, err = run_cli(
            [
                "compare",
                SCENES / "lambert_plane.toml",
                "--scheduler",
                "tcp://127.0.0.1:9",
                "--quiet",
            ]
        )
        assert rc == 2 and "at most 3600" in err and "Overflow" not in err, err

    @pytest.mark.parametrize("value", ["0", "-1", "nan", "inf", "x", "3601", "1e308"])
    def test_connect_timeout_option_bounds(self, value):
        # 1e308: found by the command-line property test (OverflowError from the socket)
        rc, _, err = run_cli(["compare", SCENES / "lambert_plane.toml", "--connect-timeout", value])
        assert rc == 2 and "expected a number of seconds > 0" in err

    def test_too_many_workers(self, tmp_path):
        from compare.pipeline.executors import max_local_workers

        most, _ = max_local_workers()
        start = time.perf_counter()
        rc, out, err = run_cli(
            [
                "report",
                SCENES / "lambert_plane.toml",
                "--out",
                tmp_path / "r",
                "--workers",
                "10000",
                "--quiet",
            ]
        )
        assert rc == 2 and f"--workers: found 10000, expected at most {most} on this machine" in err
        assert err.count("\n") == 1 and time.perf_counter() - start < 20
        assert not (tmp_path / "r").exists()

    def test_a_real_scheduler_passes_the_probe(self):
        import distributed

        from compare.pipeline.executors import probe_scheduler

        with distributed.LocalCluster(n_workers=0, processes=False, dashboard_address=None) as c:
            probe_scheduler(c.scheduler_address, timeout=5)


# ----------------------------------------------------------------------------
# Round 2, class 6 (the examples closed so far): bad input is exit 2 in the
# user's words, checked before any work, never Python's exception class.
# ----------------------------------------------------------------------------


class TestRound2Class6BadInputIsExit2:
    @pytest.mark.parametrize(
        "sets, expected",
        [
            (["camera.fov=1:2:100", "camera.width=8:64:11"], "expected at most 1000"),
            (["camera.fov=30,40", "camera.fov=50,60"], "found camera.fov twice"),
        ],
        ids=["grid-over-1000", "same-field-twice"],
    )
    def test_sweep_grids(self, sets, expected):
        argv = ["sweep", SCENES / "lambert_plane.toml", "--quiet"]
        for text in sets:
            argv += ["--set", text]
        rc, _, err = run_cli(argv)
        assert rc == 2 and expected in err and err.count("\n") == 1, err
        assert "ValueError" not in err

    def test_sweep_plot_to_an_unwritable_path(self, tmp_path):
        (tmp_path / "file").write_text("x")
        rc, _, err = run_cli(
            [
                "sweep",
                SCENES / "lambert_plane.toml",
                "--set",
                "camera.fov=30,40",
                "--plot",
                tmp_path / "file" / "p.png",
                "--quiet",
            ]
        )
        assert rc == 2 and err.startswith(f"error: --plot {tmp_path / 'file' / 'p.png'}"), err
        assert "OSError" not in err

    def test_diff_maps_onto_an_existing_file(self, tmp_path):
        from compare.io.exr import write_exr

        img = np.full((4, 4, 3), 0.5, np.float32)
        write_exr(tmp_path / "a.exr", img)
        (tmp_path / "maps").write_text("x")
        rc, _, err = run_cli(
            ["diff", tmp_path / "a.exr", tmp_path / "a.exr", "--maps", tmp_path / "maps"]
        )
        assert rc == 2 and "--maps" in err and "is a file, not a folder" in err, err
        assert (tmp_path / "maps").read_text() == "x"


class TestRound2Class4IncludeFanOut:
    def test_an_include_fan_out_is_refused_at_once(self, tmp_path):
        """Each file includes the next one ten times, 15 deep: 10^15 copies."""
        from compare.scene.mitsuba_xml import MAX_FILES

        for depth in range(15):
            body = "".join(f'<include filename="f{depth + 1}.xml"/>' for _ in range(10))
            (tmp_path / f"f{depth}.xml").write_text(f'<scene version="3.0.0">{body}</scene>')
        (tmp_path / "f15.xml").write_text('<scene version="3.0.0"><bsdf type="diffuse"/></scene>')
        start = time.perf_counter()
        rc, _, err = run_cli(["check", tmp_path / "f0.xml"])
        assert time.perf_counter() - start < 30
        assert rc == 2 and f"more than {MAX_FILES} files" in err and err.count("\n") == 1, err

    def test_a_wide_scene_is_refused_by_its_element_count(self, tmp_path):
        from compare.scene.mitsuba_xml import MAX_ELEMENTS

        body = '<bsdf type="diffuse"/>' * (MAX_ELEMENTS // 2 + 1)
        (tmp_path / "inc.xml").write_text(f'<scene version="3.0.0">{body}</scene>')
        (tmp_path / "top.xml").write_text(
            '<scene version="3.0.0"><include filename="inc.xml"/>'
            '<include filename="inc.xml"/></scene>'
        )
        rc, _, err = run_cli(["check", tmp_path / "top.xml"])
        assert rc == 2 and f"more than {MAX_ELEMENTS} elements" in err and err.count("\n") == 1, err


# ----------------------------------------------------------------------------
# Round 2, class 3: numbers that would overflow the renders are refused on reading
# ----------------------------------------------------------------------------


class TestRound2Class3EmissionBounds:
    """A light brighter than MAX_EMISSION (its float32 squares would overflow
    the moments: inf after minutes of rendering) is refused by ``check``,
    naming the field and the bound; one at the bound is accepted."""

    LIGHTS = {
        "point": ({"type": "point", "position": [0, 2, 0]}, "intensity"),
        "spot": ({"type": "spot", "position": [0, 2, 0], "target": [0, 0, 0]}, "intensity"),
        "directional": ({"type": "directional", "direction": [0, -1, 0]}, "irradiance"),
        "area": (
            {"type": "area", "shape": {"type": "disk", "center": [0, 2, 0]}},
            "radiance",
        ),
        "constant": ({"type": "constant"}, "radiance"),
        "ambient": ({"type": "ambient"}, "Ia"),
    }

    @settings(
        max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
    )
    @given(
        kind=st.sampled_from(sorted(LIGHTS)),
        value=st.floats(min_value=1.0000001e18, max_value=FLOAT32_MAX),
        triple=st.booleans(),
    )
    def test_too_bright_is_refused_with_its_field(self, tmp_path_factory, kind, value, triple):
        from compare.scene.schema import MAX_EMISSION

        light, field = self.LIGHTS[kind]
        data = _raw("lambert_plane")
        data["lights"].append({**light, field: [value, 1.0, 1.0] if triple else value})
        path = write_scene(tmp_path_factory.mktemp("bright"), data)
        where = f"lights[{len(data['lights']) - 1}].{field}"
        refused(path, where, f"<= {MAX_EMISSION:g}")

    def test_at_the_bound_is_accepted(self, tmp_path):
        from compare.scene.schema import MAX_EMISSION

        data = _raw("lambert_plane")
        data["lights"].append({"type": "point", "position": [0, 2, 0], "intensity": MAX_EMISSION})
        rc, out, err = run_cli(["check", write_scene(tmp_path, data)])
        assert rc == 0, err


class TestRound2Class3ProductsAreBounded:
    """The bound is on what a light delivers, not on one coefficient
    (compare.scene.model.peak_emission, checked in compare.scene.load): each
    refused by ``check``, naming the field and the bound; physical
    coefficients (an index of refraction) have a physical range."""

    def _point(self, tmp_path, **light):
        data = _raw("lambert_plane")
        data["lights"].append({"type": "point", "position": [0, 2, 0], **light})
        return write_scene(tmp_path, data)

    def test_intensity_over_kc(self, tmp_path):
        """kc = 1e-30 is a normal float: 1e17 W/sr over it delivers 1e47."""
        problems = refused(
            self._point(tmp_path, intensity=1e17, attenuation=[1e-30, 0.0, 0.0]),
            "lights[1].attenuation[0]",
            "I / kc = 1e+47, expected I / kc <= 1e+18",
        )
        assert len(problems) == 1 and "kc >= 0.1" in problems[0], problems

    def test_intensity_over_kc_at_the_bound_is_accepted(self, tmp_path):
        path = self._point(tmp_path, intensity=1e17, attenuation=[0.1, 0.0, 0.0])
        rc, _, err = run_cli(["check", path])
        assert rc == 0, err

    def test_illuminant_Y_near_float32s_maximum(self, tmp_path):
        problems = refused(
            self._point(tmp_path, intensity={"illuminant": "D65", "Y": 3e38}),
            "lights[1].intensity.Y",
            "found 3e+38, which makes an emission of up to",
        )
        assert "expected at most 1e+18" in problems[0]

    @pytest.mark.parametrize("kc", [1e-45, 1e-38], ids=["1e-45", "1e-38"])
    def test_denormal_attenuation(self, tmp_path, kc):
        problems = refused(
            self._point(tmp_path, intensity=5.0, attenuation=[kc, 0.0, 1.0]),
            "lights[1].attenuation[0]",
            f"found {kc:g}, a subnormal float32, expected 0 or at least 1.175e-38",
        )
        assert len(problems) == 1, problems  # not its I / kc as well

    def test_ior_of_1e30(self, tmp_path):
        from compare.scene.schema import IOR_RANGE

        data = _raw("lambert_plane")
        data["materials"]["grey"].update(transmission=0.5, ior=1e30)
        refused(write_scene(tmp_path, data), "materials.grey.ior", "<= 10.0")
        assert IOR_RANGE == (0.1, 10.0)
        data["materials"]["grey"].update(ior=2.4)  # diamond
        rc, _, err = run_cli(["check", write_scene(tmp_path, data)])
        assert rc == 0, err


def _poison(monkeypatch, module):
    """Every render made through ``module``'s run_moment gets one NaN (pixel
    (1, 2), its first channel): a renderer that produced a non-finite value."""
    real = module.run_moment

    def poisoned(*args, **kwargs):
        out = real(*args, **kwargs)
        data = np.array(out.data, copy=True)
        data[1, 2, 0] = np.nan
        return dataclasses.replace(out, data=data)

    monkeypatch.setattr(module, "run_moment", poisoned)


@pytest.mark.slow
class TestRound2Class3LastGuard:
    """A render or metric with NaN or inf is exit 2, one line naming what held
    it and the field most likely responsible (compare.pipeline.tasks.check_finite,
    applied where results come back: compare.pipeline.run.run_tasks, and by
    ``render``); nothing of it is written or cached."""

    @pytest.fixture
    def place(self, tmp_path, monkeypatch):
        monkeypatch.setenv("LIGHTING_COMPARE_CACHE", str(tmp_path / "cache"))
        return tmp_path

    def _refused(self, rc, err, *expected):
        assert rc == 2, err
        assert err.count("\n") >= 1 and "Traceback" not in err, err
        for line in err.strip().splitlines():
            assert "gave NaN or inf values" in line, line
            assert "The field most likely responsible: lights[0].intensity (up to 5" in line
        assert all(e in err for e in expected), err

    @pytest.mark.parametrize(
        "renderer, module", [("phong", "phong"), ("mitsuba", "passes")], ids=["phong", "mitsuba"]
    )
    def test_render_writes_no_exr(self, place, monkeypatch, renderer, module):
        import importlib

        _poison(monkeypatch, importlib.import_module(f"compare.render.{module}"))
        out = place / "r.exr"
        rc, _, err = run_cli(
            ["render", SCENES / "lambert_plane.toml", "--renderer", renderer, "--spp", "2"]
            + ["--out", out, "--quiet"]
        )
        self._refused(rc, err, f"rendering with {renderer}", "render image (1 value)")
        assert err.count("\n") == 1
        assert not out.exists() and not out.with_suffix(".png").exists()

    def test_compare_of_a_phong_pass_with_a_nan(self, place, monkeypatch):
        """The Phong pass is not cached: the metrics refuse its image, the guard names it."""
        from compare.render import phong

        _poison(monkeypatch, phong)
        rc, out, err = run_cli(
            ["compare", SCENES / "lambert_plane.toml", "--quality", "tiny", "--quiet"]
        )
        self._refused(rc, err, "a Phong variant's image (1 pixel)")
        assert not out and err.count("\n") == 1

    @pytest.mark.parametrize(
        "module, expected",
        [
            ("phong", "rendering the Phong side gave NaN or inf values: Phong image (1 value)"),
            ("ladder", "rendering the reference R0 gave NaN or inf values: R0 image (1 value)"),
        ],
        ids=["phong", "R0"],
    )
    def test_validate_passes_the_same_guard(self, place, monkeypatch, module, expected):
        """``validate`` renders outside the pipeline's tasks: its R0 and Phong
        renders pass the same guard (compare.render.finite.check_render), exit 2,
        no verdict printed, nothing cached."""
        import importlib

        _poison(monkeypatch, importlib.import_module(f"compare.render.{module}"))
        rc, out, err = run_cli(["validate", SCENES / "lambert_plane.toml", "--spp", "4", "--quiet"])
        self._refused(rc, err, expected)
        assert "PASS" not in out and "FAIL" not in out
        assert not (place / "cache").exists() or not list((place / "cache").glob("*.exr"))

    def test_a_refused_image_is_a_typed_error(self):
        """The metrics, the moments and the statistics refuse a non-finite image
        with NonFiniteImage (its name and pixel count as fields, a ValueError
        still), which the task runner turns into a NonFiniteResult by type, not
        by reading its message."""
        import pickle

        from compare.analysis.metrics import rmse
        from compare.arrays import NonFiniteImage
        from compare.render.finite import nonfinite_image_result
        from compare.render.moments import variance_of_mean
        from compare.scene import load_scene

        ok = np.ones((3, 4, 3))
        bad = ok.copy()
        bad[1, 2] = np.nan
        bad[0, 0, 2] = np.inf
        with pytest.raises(NonFiniteImage) as found:
            rmse(ok, bad)
        assert (found.value.name, found.value.pixels) == ("test", 2)
        assert isinstance(found.value, ValueError)
        with pytest.raises(NonFiniteImage) as found:
            variance_of_mean(bad, ok, 4)
        assert (found.value.name, found.value.pixels) == ("m1", 2)
        back = pickle.loads(pickle.dumps(found.value))
        assert (back.name, back.pixels, str(back)) == ("m1", 2, str(found.value))
        scene = load_scene(SCENES / "lambert_plane.toml")
        result = nonfinite_image_result(
            NonFiniteImage("test", 2), scene, doing="comparing", names={"test": "a Phong image"}
        )
        assert result.parts == [("a Phong image", "2 pixels")] and result.bad_input

    @pytest.mark.parametrize("command", ["compare", "sweep", "report"])
    def test_a_rung_with_a_nan_is_never_cached(self, place, monkeypatch, command):
        from compare.render import ladder

        _poison(monkeypatch, ladder)
        argv = {
            "compare": ["compare"],
            "sweep": ["sweep", "--set", "camera.fov=40,45"],
            "report": ["report", "--out", place / "report"],
        }[command]
        rc, out, err = run_cli(
            [argv[0], SCENES / "lambert_plane.toml", *argv[1:], "--quality", "tiny", "--quiet"]
        )
        self._refused(rc, err, "rendering R0 gave NaN or inf values: render image (1 value)")
        assert not (place / "cache").exists() or not list((place / "cache").glob("*.exr"))
        assert not (place / "report" / "lambert_plane").exists()  # no page for it

    def test_what_the_guard_reads(self):
        """Every array of a render, every metric value (a PSNR of +inf is
        identical images, not a fault), a row's numbers; the error pickles
        (it comes back from a worker)."""
        import pickle

        from compare.analysis.metrics import MetricResult
        from compare.pipeline.tasks import NonFiniteResult, TaskResult, nonfinite_parts
        from compare.render.passes import Render

        ok = np.ones((2, 2, 3), np.float32)
        bad = ok.copy()
        bad[0, 0, 1] = np.inf
        assert nonfinite_parts(Render(ok, 4, 1, 0.1, {}, ok, ok)) == []
        assert nonfinite_parts(Render(ok, 4, 1, 0.1, {}, ok, bad)) == [
            ("render second moments", "1 value")
        ]
        result = TaskResult({"x": 1.0}, {"k": (Render(bad, 4, 1, 0.1, {}), {"rung": "R2"})})
        assert nonfinite_parts(result) == [("render R2 image", "1 value")]
        assert nonfinite_parts({"camera.fov": 30.0, "total_rmse": math.nan}) == [
            ("sweep column total_rmse", "nan")
        ]
        from compare.pipeline.tasks import _bad_metric

        assert not _bad_metric("psnr", MetricResult("psnr", math.inf).value)
        assert _bad_metric("rmse", math.inf) and _bad_metric("psnr", math.nan)
        exc = NonFiniteResult("comparing", [("render R2 image", "1 value")], "lights[0].radiance")
        back = pickle.loads(pickle.dumps(exc))
        assert str(back) == str(exc) and back.bad_input


class TestRound2Class6UnknownVariant:
    """An unknown LIGHTING_COMPARE_VARIANT is the user's input: exit 2 with one
    line naming the variable and the variants there are, for a command that
    renders in this process and for a comparison run as a pipeline task; a
    missing libLLVM (not the user's input) stays exit 1."""

    @pytest.mark.parametrize(
        "argv",
        [
            ["render", SCENES / "lambert_plane.toml", "--spp", "2"],
            ["compare", SCENES / "lambert_plane.toml", "--quality", "tiny", "--no-cache"],
        ],
        ids=["render", "compare"],
    )
    def test_exit_2_in_a_fresh_process(self, argv, tmp_path):
        env = {**os.environ, "LIGHTING_COMPARE_VARIANT": "no_such_variant"}
        proc = subprocess.run(
            [sys.executable, "-m", "compare", *map(str, argv), "--quiet"],
            capture_output=True,
            text=True,
            env=env,
            cwd=tmp_path,
        )
        assert proc.returncode == 2, proc.stderr
        assert "LIGHTING_COMPARE_VARIANT='no_such_variant' is not a variant" in proc.stderr
        assert "llvm_ad_rgb" in proc.stderr and "Traceback" not in proc.stderr

    def test_the_error_kinds(self):
        from compare.backend import BackendError, VariantRequestError, choose_variant

        with pytest.raises(VariantRequestError) as info:
            choose_variant(
                cuda=False,
                llvm_ok=True,
                available=["scalar_rgb", "llvm_ad_rgb"],
                requested="no_such_variant",
            )
        assert isinstance(info.value, BackendError) and info.value.bad_input
        assert not getattr(BackendError("no libLLVM"), "bad_input", False)


# ----------------------------------------------------------------------------
# Round 2, class 5: resource limits that a texture escapes. A texture's size
# is read from its header (compare.scene.assets.image_header), a mesh's from
# its PLY header or OBJ size, before anything is decoded: refused against
# --memory-limit while the scene is read (compare.scene.load), and counted in
# the estimates (compare.analysis.budget).
# ----------------------------------------------------------------------------


def _png_header(width: int, height: int) -> bytes:
    """A PNG whose header says ``width`` x ``height`` RGB, 8 bits, and whose body
    is cut short: only a header reader can take it."""
    import zlib

    def chunk(kind: bytes, data: bytes) -> bytes:
        return (
            struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
        )

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\0" * 64))


class TestRound2Class5TexturesAndMeshes:
    @pytest.fixture(autouse=True)
    def _nothing_is_decoded(self, monkeypatch):
        """The stand-ins fail if a texture or mesh is decoded: the refusal must come first."""
        from compare.scene import load

        def decoded(*args, **kwargs):
            raise AssertionError("decoded before the memory check")

        monkeypatch.setattr(load, "texture_stats", decoded)
        monkeypatch.setattr(load, "mesh_problems", decoded)
        monkeypatch.delenv("LIGHTING_COMPARE_MEMORY_LIMIT", raising=False)

    def _refused(self, argv, where, found):
        rc, out, err = run_cli(argv)
        assert rc == 2 and err.count("\n") == 1 and "Traceback" not in err, (rc, err)
        assert f"{where}: found {found}: reading it needs an estimated " in err, err
        assert "more than the --memory-limit of 1.0 GiB (raise it to override)" in err, err
        return err

    @pytest.mark.parametrize("command", ["check", "render"])
    def test_a_12000_square_png_in_the_toml(self, tmp_path, command):
        data = _raw("lambert_plane")
        data["materials"]["grey"]["kd"] = {"texture": "bitmap", "filename": "big.png"}
        path = write_scene(tmp_path, data, {"big.png": _png_header(12000, 12000)})
        err = self._refused(
            [command, path, "--memory-limit", "1"],
            "materials.grey.kd.filename",
            "'big.png', a 12000 x 12000 PNG of 3 channels x 8 bits",
        )
        assert "estimated 2.0 GiB" in err  # 144 M texels x (3 bytes + a float32 RGB copy)
        assert not (tmp_path / "reports").exists()

    def test_a_map_kd_of_the_mtl(self, tmp_path):
        (tmp_path / "big.png").write_bytes(_png_header(12000, 12000))
        (tmp_path / "a.mtl").write_text("newmtl wood\nKd 0.5 0.5 0.5\nmap_Kd big.png\n")
        (tmp_path / "a.obj").write_text(
            "mtllib a.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\n"
            "usemtl wood\nf 1/1 2/2 3/3\n"
        )
        self._refused(
            ["import", tmp_path / "a.obj", "-o", tmp_path / "out.toml", "--memory-limit", "1"],
            "materials.wood.kd.filename",
            "'big.png', a 12000 x 12000 PNG of 3 channels x 8 bits",
        )
        assert not (tmp_path / "out.toml").exists() and not (tmp_path / "meshes").exists()

    def test_a_bitmap_of_a_mitsuba_xml_file(self, tmp_path):
        """The XML importer refuses it before Mitsuba's bitmap plugin decodes it."""
        (tmp_path / "big.png").write_bytes(_png_header(12000, 12000))
        (tmp_path / "s.xml").write_text(
            '<scene version="3.0.0"><sensor type="perspective"><float name="fov" value="40"/>'
            '<transform name="to_world"><lookat origin="0,0,4" target="0,0,0" up="0,1,0"/>'
            '</transform><film type="hdrfilm"><integer name="width" value="8"/>'
            '<integer name="height" value="8"/><rfilter type="box"/></film></sensor>'
            '<shape type="sphere"><bsdf type="diffuse"><texture type="bitmap" '
            'name="reflectance"><string name="filename" value="big.png"/></texture></bsdf>'
            '</shape><emitter type="point"><point name="position" x="0" y="2" z="3"/>'
            '<rgb name="intensity" value="5"/></emitter></scene>'
        )
        rc, _, err = run_cli(["check", tmp_path / "s.xml", "--memory-limit", "1"])
        assert rc == 2 and err.count("\n") == 1 and "Traceback" not in err, err
        assert "<bsdf type='diffuse'>: 'big.png': reading it needs an estimated 2.0 GiB" in err
        assert "more than the --memory-limit of 1.0 GiB" in err

    def test_a_ply_header_of_two_billion_vertices(self, tmp_path):
        head = (
            b"ply\nformat binary_little_endian 1.0\nelement vertex 2000000000\n"
            b"property float x\nproperty float y\nproperty float z\nelement face 0\n"
            b"property list uchar int vertex_indices\nend_header\n"
        )
        data = _raw("mesh_torus")
        data["shapes"][1]["file"] = "meshes/big.ply"
        path = write_scene(tmp_path, data, {"meshes/big.ply": head + bytes(36)})
        self._refused(
            ["check", path, "--memory-limit", "1"],
            "shapes[1].file",
            "'meshes/big.ply', a PLY of 2000000000 vertices and 0 faces (its header)",
        )

    def test_an_obj_by_its_size(self, tmp_path):
        """A sparse file: 300 MB that take no disk (an OBJ's size is all that is read)."""
        data = _raw("mesh_torus")
        path = write_scene(tmp_path, data)
        (tmp_path / "meshes").mkdir()
        with open(tmp_path / "meshes" / "torus.obj", "wb") as f:
            f.truncate(300_000_000)
        self._refused(
            ["check", path, "--memory-limit", "1"],
            "shapes[1].file",
            "'meshes/torus.obj', an OBJ of 300.0 MB",
        )

    def test_importing_an_obj_by_its_size(self, tmp_path):
        with open(tmp_path / "huge.obj", "wb") as f:
            f.truncate(100_000_000)
        rc, _, err = run_cli(["import", tmp_path / "huge.obj", "--memory-limit", "1"])
        assert rc == 2 and err.count("\n") == 1, err
        assert err.startswith(f"error: {tmp_path / 'huge.obj'}: found an OBJ of 100.0 MB: ")
        assert "more than the --memory-limit of 1.0 GiB" in err
        assert sorted(p.name for p in tmp_path.iterdir()) == ["huge.obj"]


class TestRound2Class5Estimates:
    def test_textures_and_meshes_enter_the_estimates(self, tmp_path):
        """From their headers: a 2000 x 1000 RGB texture is 2000 x 1000 x 3
        float32 texels in each compile; a PLY of V vertices and F faces
        24 V + 180 F bytes (measured: compare.scene.assets)."""
        from PIL import Image

        from compare.analysis.budget import (
            estimate_comparison_bytes,
            estimate_scene_render,
        )
        from compare.scene.assets import PLY_RENDER_BYTES_PER_FACE, PLY_RENDER_BYTES_PER_VERTEX

        data = _raw("mesh_torus")
        data["materials"]["copper"] = {"kd": {"texture": "bitmap", "filename": "t.png"}}
        data["shapes"][1]["material"] = "copper"
        data["shapes"][1]["file"] = "meshes/tri.ply"
        path = write_scene(tmp_path, data, {"meshes/tri.ply": _binary_ply(_TRI, [(0, 1, 2)])})
        Image.fromarray(np.full((1000, 2000, 3), 128, np.uint8)).save(tmp_path / "t.png")
        scene = load_scene(path)
        texels = 2000 * 1000 * 3 * 4
        mesh = 3 * PLY_RENDER_BYTES_PER_VERTEX + PLY_RENDER_BYTES_PER_FACE
        render = estimate_scene_render(scene, renderer="phong").parts
        assert (render["textures"], render["meshes"]) == (texels, mesh)
        comparison = estimate_comparison_bytes(scene, "tiny").parts
        assert (comparison["textures"], comparison["meshes"]) == (3 * texels, 3 * mesh)


# ----------------------------------------------------------------------------
# Round 2, class 6 (the rest): import targets (compare.scene.export.check_import_target,
# fit_name), -D values (compare.scene.load.LoadOptions), nesting
# (compare.scene.schema.load_toml), a mesh light of zero area (compare.scene.load).
# ----------------------------------------------------------------------------


def _small_obj(folder: Path, material: str = "wood") -> Path:
    (folder / "a.mtl").write_text(f"newmtl {material}\nKd 0.5 0.4 0.3\n")
    (folder / "a.obj").write_text(
        f"mtllib a.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl {material}\nf 1 2 3\n"
    )
    return folder / "a.obj"


def _no_class_names(err: str) -> None:
    assert not re.search(r"\b\w+(Error|Exception)\b", err), err


class TestRound2Class6ImportTargets:
    """Each target the import cannot write is exit 2, one line naming the
    path and the option, before the source is read; nothing written."""

    def _refused(self, source, out, expected, *extra):
        folder = source.parent
        before = _digest(folder)
        rc, stdout, err = run_cli(["import", source, "-o", out, *extra])
        assert rc == 2 and err.count("\n") == 1 and not stdout, (rc, err)
        assert err.startswith("error: -o ") and expected in err, err
        _no_class_names(err)
        assert _digest(folder) == before
        return err

    def test_the_output_is_a_folder(self, tmp_path):
        (tmp_path / "out.toml").mkdir()
        self._refused(
            _small_obj(tmp_path),
            tmp_path / "out.toml",
            "is a folder; expected a file name",
            "--force",
        )

    def test_its_folder_is_not_writable(self, tmp_path, monkeypatch):
        """A read-only folder (simulated: root writes into mode 0o500 folders)."""
        refuse_write_probes(monkeypatch)
        self._refused(
            _small_obj(tmp_path), tmp_path / "x.toml", "is not writable (Permission denied)"
        )

    def test_its_folder_is_a_file(self, tmp_path):
        (tmp_path / "file").write_text("x")
        self._refused(
            _small_obj(tmp_path), tmp_path / "file" / "x.toml", "file is a file, not a folder"
        )

    def test_its_meshes_path_is_a_file(self, tmp_path):
        (tmp_path / "meshes").write_text("my notes")
        self._refused(_small_obj(tmp_path), tmp_path / "x.toml", "meshes is a file, not a folder")

    def test_its_name_is_too_long(self, tmp_path):
        self._refused(
            _small_obj(tmp_path), tmp_path / ("q" * 300 + ".toml"), "its name is 305 bytes long"
        )

    def test_a_missing_folder_is_made(self, tmp_path):
        """Not bad input: made, as render --out and report --out make theirs."""
        out = tmp_path / "new" / "deeper" / "x.toml"
        rc, _, err = run_cli(["import", _small_obj(tmp_path), "-o", out])
        assert rc == 0 and out.is_file() and run_cli(["check", out])[0] == 0, err

    def test_a_usemtl_of_300_characters(self, tmp_path):
        """Its mesh file name is cut to the file system's limit (less the atomic
        write's temporary name) and a hash of the whole name; two such names
        that differ only past the cut stay two files."""
        from compare.scene.export import name_limit

        long = "m" * 300
        (tmp_path / "a.mtl").write_text(
            f"newmtl {long}a\nKd 0.5 0.4 0.3\nnewmtl {long}b\nKd 0.1 0.2 0.3\n"
        )
        (tmp_path / "a.obj").write_text(
            f"mtllib a.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nusemtl {long}a\nf 1 2 3\n"
            f"usemtl {long}b\nf 2 4 3\n"
        )
        out = tmp_path / "x.toml"
        rc, _, err = run_cli(["import", tmp_path / "a.obj", "-o", out])
        assert rc == 0, err
        meshes = sorted((tmp_path / "meshes" / "x").iterdir())
        assert len(meshes) == 2
        assert all(len(m.name.encode()) <= name_limit(m.parent) for m in meshes), meshes
        assert all(re.search(r"-[0-9a-f]{16}\.ply$", m.name) for m in meshes), meshes
        rc, _, err = run_cli(["check", out])
        assert rc == 0, err


class TestRound2Class6ReadingLimits:
    def test_a_define_of_a_million_digits(self, tmp_path):
        xml = tmp_path / "s.xml"
        xml.write_text(
            '<scene version="3.0.0"><default name="spp" value="4"/>'
            '<sensor type="perspective"><film type="hdrfilm"><integer name="width" value="8"/>'
            '<integer name="height" value="8"/></film><sampler type="independent">'
            '<integer name="sample_count" value="$spp"/></sampler></sensor>'
            '<shape type="sphere"/><emitter type="constant"/></scene>'
        )
        for command in ("check", "import"):
            rc, _, err = run_cli([command, xml, "-D", "spp=" + "7" * 10**6])
            assert rc == 2 and err == (
                "error: -D spp: found a value of 1000000 characters, expected at most 4096 "
                "(a number, a name or a file path)\n"
            ), err
        assert sorted(p.name for p in tmp_path.iterdir()) == ["s.xml"]

    @pytest.mark.parametrize(
        "extra, expected",
        [
            ("extra = " + "[" * 3000 + "]" * 3000, "arrays or tables nested more than 64 deep"),
            (
                "extra = " + "{a = " * 3000 + "1" + "}" * 3000,
                "arrays or tables nested more than 64",
            ),
            ("[" + ".".join(["a"] * 3000) + "]\nx = 1", "tables nested more than 64 deep (dotted"),
        ],
        ids=["arrays", "inline-tables", "dotted-keys"],
    )
    def test_deeply_nested_toml(self, tmp_path, extra, expected):
        path = tmp_path / "scene.toml"
        path.write_text((SCENES / "lambert_plane.toml").read_text() + "\n" + extra + "\n")
        rc, _, err = run_cli(["check", path])
        assert rc == 2 and err.count("\n") == 1, err
        assert err.startswith(f"{path}: {expected}") and "Recursion" not in err, err

    def test_a_toml_integer_of_5000_digits(self, tmp_path):
        """tomllib hands int() a literal past Python's 4300 digits: a ValueError
        that is not a TOMLDecodeError, refused in the file's words."""
        path = tmp_path / "scene.toml"
        path.write_text(
            (SCENES / "lambert_plane.toml").read_text().replace("spp = 64", "spp = " + "7" * 5000)
        )
        rc, _, err = run_cli(["check", path])
        assert rc == 2 and err == (
            f"{path}: not valid TOML: a number of more than 4300 digits (at line 17, column 7), "
            "expected one that fits a field (integers of at most 64 bits)\n"
        ), err

    def test_a_deeply_nested_overlay(self, tmp_path):
        source = _small_obj(tmp_path)
        (tmp_path / "a.overlay.toml").write_text("x = " + "[" * 3000 + "]" * 3000 + "\n")
        rc, _, err = run_cli(["check", source])
        assert rc == 2 and err.count("\n") == 1, err
        assert err.startswith(f"{tmp_path / 'a.overlay.toml'}: arrays or tables nested"), err

    def test_a_nesting_within_the_bound_reads(self, tmp_path):
        from compare.scene.schema import MAX_NESTING, load_toml

        assert load_toml("x = " + "[" * MAX_NESTING + "]" * MAX_NESTING, "f.toml")
        assert load_toml('x = "[[[[' + "[" * 100 + '"  # [[[[[[[\n', "f.toml")  # strings, comments

    def test_a_mesh_light_of_zero_area(self, tmp_path):
        """Three collinear vertices: a render refuses it (no area to spread Le
        over), so check does."""
        data = _raw("lambert_plane")
        data["lights"].append(
            {"type": "area", "radiance": 1.0, "shape": {"type": "mesh", "file": "flat.obj"}}
        )
        path = write_scene(tmp_path, data, {"flat.obj": b"v 0 1 0\nv 1 1 0\nv 2 1 0\nf 1 2 3\n"})
        problems = refused(path, "lights[1].shape", "non-zero area")
        assert len(problems) == 1 and "total area of 0 m^2" in problems[0]


# ----------------------------------------------------------------------------
# Round 2, property tests: mutated OBJ / MTL files through `import`, and
# mutated command lines of `import`, `sweep` and the cluster options. The
# property: exit 0 or 2, no traceback, no file that existed before changed
# (hashed before and after), and what an exit 0 wrote is finite.
# ----------------------------------------------------------------------------

_OBJ = (
    "mtllib box.mtl\n"
    "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\n"
    "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
    "vn 0 0 1\nvn 0 1 0\n"
    "usemtl floor\nf 1/1/1 2/2/1 3/3/1\nf 1/1/1 3/3/1 4/4/1\n"
    "usemtl lamp\nf 1 5 6\nf 1 6 2\n"
)
_MTL = (
    "newmtl floor\nKd 0.6 0.5 0.4\nKs 0.2 0.2 0.2\nNs 30\nmap_Kd tex.png\n"
    "newmtl lamp\nKd 0.1 0.1 0.1\nKe 2 2 2\nd 1\nNi 1.5\n"
)
_HOSTILE_NUMBERS = [
    "nan", "inf", "-inf", "1e300", "3.5e38", "1e-45", "1e-38", "-1", "0", "1e30",
    "99999999999999999999", "0x10", "1,5", "", "--1", "7" * 5000,
]  # fmt: skip
_HOSTILE_INDICES = [
    "0", "-1", "-100", "99999", "1//", "1/2/3/4", "", "2147483648", "-2147483649", "a", "1/0",
]  # fmt: skip


def _tiny_png() -> bytes:
    buf = io.BytesIO()
    from PIL import Image

    Image.fromarray(np.full((4, 4, 3), 200, np.uint8)).save(buf, format="PNG")
    return buf.getvalue()


_TINY_PNG = _tiny_png()


@st.composite
def obj_mutants(draw):
    """(obj text, mtl text, files to drop, texture bytes): 1 to 3 mutations of
    numbers, face index lists, lines and the files the OBJ names."""
    obj, mtl = _OBJ.splitlines(), _MTL.splitlines()
    drop, texture = set(), _TINY_PNG
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(["number", "index", "line", "file"]))
        if kind == "number":
            lines = obj if draw(st.booleans()) else mtl
            rows = [
                i for i, l in enumerate(lines) if re.search(r"\s-?\d", l) and not l.startswith("f ")
            ]
            i = draw(st.sampled_from(rows))
            tokens = lines[i].split()
            j = draw(st.integers(1, len(tokens) - 1))
            tokens[j] = draw(st.sampled_from(_HOSTILE_NUMBERS))
            lines[i] = " ".join(tokens)
        elif kind == "index":
            rows = [i for i, l in enumerate(obj) if l.startswith("f ")]
            i = draw(st.sampled_from(rows))
            tokens = obj[i].split()
            j = draw(st.integers(1, len(tokens) - 1))
            tokens[j] = draw(st.sampled_from(_HOSTILE_INDICES))
            if draw(st.booleans()):
                tokens = tokens[: draw(st.integers(1, len(tokens)))]  # too few corners
            obj[i] = " ".join(tokens)
        elif kind == "line":
            lines = obj if draw(st.booleans()) else mtl
            i = draw(st.integers(0, len(lines) - 1))
            if draw(st.booleans()):
                del lines[i]
            else:
                lines.insert(i, lines[i])
        else:
            what = draw(st.sampled_from(["no mtl", "no texture", "outside", "absolute", "big"]))
            if what == "no mtl":
                drop.add("box.mtl")
            elif what == "no texture":
                drop.add("tex.png")
            elif what == "outside":
                obj[0] = "mtllib ../elsewhere.mtl"
            elif what == "absolute":
                mtl = [l.replace("map_Kd tex.png", "map_Kd /etc/passwd.png") for l in mtl]
            else:
                texture = _png_header(12000, 12000)
    return "\n".join(obj) + "\n", "\n".join(mtl) + "\n", frozenset(drop), texture


def _written_is_finite(toml: Path) -> None:
    """What an exit-0 import wrote loads, holds finite numbers only, and
    renders (Mitsuba, 8 x 8, 1 spp) to a finite image."""
    from compare.render.compile import compile_scene
    from compare.render.passes import render_mitsuba

    scene = load_scene(toml)
    assert all(math.isfinite(x) and abs(x) <= FLOAT32_MAX for x in _numbers(scene))
    tiny = replace(scene, camera=replace(scene.camera, width=8, height=8))
    image = render_mitsuba(compile_scene(tiny, materials="physical"), spp=1).image
    assert np.isfinite(image).all()


@settings(
    max_examples=25,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(mutant=obj_mutants())
# Kept: one of each kind that failed before (a 300-character-free set: the
# long names have their own test): an index 0, a NaN vertex, a missing MTL,
# a texture whose header is 12000 x 12000.
@example(mutant=(_OBJ.replace("f 1 5 6", "f 0 5 6"), _MTL, frozenset(), _TINY_PNG))
@example(mutant=(_OBJ.replace("v 1 1 0", "v 1 nan 0"), _MTL, frozenset(), _TINY_PNG))
@example(mutant=(_OBJ, _MTL, frozenset({"box.mtl"}), _TINY_PNG))
@example(mutant=(_OBJ, _MTL, frozenset(), _png_header(12000, 12000)))
def test_property_import_of_mutated_obj_and_mtl(tmp_path_factory, mutant):
    """``import`` of a mutated OBJ / MTL: exit 0 or 2, never a traceback, no
    file that was there changed; what exit 0 wrote loads and renders finite."""
    obj, mtl, drop, texture = mutant
    root = tmp_path_factory.mktemp("obj")
    source = root / "src"
    source.mkdir()
    for name, data in (("box.obj", obj.encode()), ("box.mtl", mtl.encode()), ("tex.png", texture)):
        if name not in drop:
            (source / name).write_bytes(data)
    (root / "elsewhere.mtl").write_text("newmtl floor\nKd 1 0 0\n")
    before = _digest(root)
    out = root / "out" / "box.toml"
    rc, stdout, err = run_cli(["import", source / "box.obj", "-o", out, "--memory-limit", "1"])
    assert rc in (0, 2), (rc, err)
    event(f"import exit {rc}")
    assert "Traceback" not in err and "Traceback" not in stdout
    after = _digest(root)
    assert {k: after.get(k) for k in before} == before, "an input changed"
    assert all(k in before or k.startswith("out/") for k in after), sorted(after)
    if rc == 2:
        assert err.count("\n") >= 1 and not list((root / "out").glob("*.toml")), err
        _no_class_names(err)
    else:
        _written_is_finite(out)


class _ClusterStarted(Exception):
    """Raised by the stand-ins of Dask's LocalCluster and Client."""


_WORKERS = ["1", "2", "0", "-1", "10000", str(2**32), "1e3", "nan", "x", ""]
_SCHEDULERS = [
    "tcp://127.0.0.1:1", "tcp://127.0.0.1:0", "tcp://", "", "nan", "http://127.0.0.1:1",
    "tcp://[::1]:1", "tcp://127.0.0.1:99999", "tls://127.0.0.1:1", "inproc://", "tcp://127.0.0.1:-1",
]  # fmt: skip
_TIMEOUTS = ["0.2", "0", "-1", "nan", "inf", "1e308", "x", "1e-300"]
_LIMITS = ["1", "0.001", "0", "-2", "nan", "inf", "1e300", "1e-300", "plenty"]
_SETS = [
    "camera.fov=30:40:3", "camera.fov=30,40", "camera.fov=1:2:100000", "camera.fov=nan:1:3",
    "camera.fov=", "=1:2:3", "camera.fov=30,30", "camera.width=8:16384:2", "lights[9].intensity=1,2",
    "materials.grey.kd=0.5,2", "camera.fov=1e400,3", "render.spp=1:" + "9" * 5000 + ":2",
    "camera.fov=30:40:3:4", "x=1:2:3",
]  # fmt: skip


@st.composite
def command_lines(draw):
    """A command line of ``import``, ``sweep``, ``compare`` or ``report`` with
    hostile values for their options (relative paths: the test's folder)."""
    command = draw(st.sampled_from(["import", "sweep", "compare", "report"]))
    if command == "import":
        argv = ["import", draw(st.sampled_from(["src/box.obj", "src/missing.obj", "src", "a.txt"]))]
        target = draw(
            st.sampled_from(
                [None, "out/x.toml", "afolder.toml", "blocker/x.toml", "out/" + "q" * 300 + ".toml",
                 "src/box.mtl", "src/box.toml", "out/x.txt"]
            )
        )  # fmt: skip
        if target is not None:
            argv += ["-o", target]
        for text in draw(
            st.lists(st.sampled_from(["a=b", "=", "x", "spp=" + "7" * 5000]), max_size=2)
        ):
            argv += ["-D", text]
        if draw(st.booleans()):
            argv.append("--force")
    else:
        argv = [command, "scenes/plane.toml"]
        if command == "sweep":
            for text in draw(st.lists(st.sampled_from(_SETS), min_size=1, max_size=3)):
                argv += ["--set", text]
            if draw(st.booleans()):
                argv.append("--log")
            plot = draw(st.sampled_from([None, "out/p.png", "blocker/p.png", "scenes/plane.toml"]))
            if plot:
                argv += ["--plot", plot]
        if command == "report":
            argv += ["--out", draw(st.sampled_from(["out/report", "blocker/r", "scenes"]))]
        if draw(st.booleans()):
            argv += ["--workers", draw(st.sampled_from(_WORKERS))]
        if draw(st.booleans()):
            argv += ["--scheduler", draw(st.sampled_from(_SCHEDULERS))]
        if draw(st.booleans()):
            argv += ["--connect-timeout", draw(st.sampled_from(_TIMEOUTS))]
        argv += ["--quality", draw(st.sampled_from(["tiny", "ultra"]))]
    if draw(st.booleans()):
        argv += ["--memory-limit", draw(st.sampled_from(_LIMITS))]
    return argv + ["--quiet"] * (command != "import")


@settings(
    max_examples=40,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(argv=command_lines())
@example(argv=["import", "src/box.obj", "-o", "afolder.toml", "--force"])
@example(argv=["import", "src/box.obj", "-o", "out/" + "q" * 300 + ".toml"])
@example(argv=["import", "src/box.obj", "-D", "spp=" + "7" * 5000])
@example(argv=["sweep", "scenes/plane.toml", "--set", "camera.fov=1:2:100000", "--quiet"])
@example(argv=["report", "scenes/plane.toml", "--out", "out/r", "--workers", "10000", "--quiet"])
@example(argv=["compare", "scenes/plane.toml", "--scheduler", "tcp://127.0.0.1:1", "--quiet"])
# found by this test: a socket time-out past time_t (OverflowError, exit 1)
@example(
    argv=["compare", "scenes/plane.toml", "--scheduler", "tcp://127.0.0.1:1"]
    + ["--connect-timeout", "1e308", "--quiet"]
)
def test_property_mutated_command_lines(tmp_path_factory, argv):
    """Every such command line ends in exit 0 or 2 (or reaches the work,
    replaced by stand-ins that fail when called: the command accepted it),
    never a traceback, and changes no file that was there."""
    import importlib

    root = tmp_path_factory.mktemp("argv")
    (root / "src").mkdir()
    (root / "src" / "box.obj").write_text(_OBJ)
    (root / "src" / "box.mtl").write_text(_MTL)
    (root / "src" / "tex.png").write_bytes(_TINY_PNG)
    (root / "scenes").mkdir()
    shutil.copy(SCENES / "lambert_plane.toml", root / "scenes" / "plane.toml")
    (root / "blocker").write_text("a file where a folder is asked for")
    (root / "afolder.toml").mkdir()
    (root / "a.txt").write_text("not a scene")
    before = _digest(root)

    def started(*args, **kwargs):
        raise WorkStarted("work started")

    def cluster(*args, **kwargs):
        raise _ClusterStarted("cluster started")

    with pytest.MonkeyPatch.context() as mp:
        modules = [importlib.import_module(module) for module, _ in CLASS3_WORK]
        for module, (_, name) in zip(modules, CLASS3_WORK):
            mp.setattr(module, name, started)
        try:
            import distributed

            mp.setattr(distributed, "LocalCluster", cluster)
            mp.setattr(distributed, "Client", cluster)
        except ImportError:
            pass
        mp.setenv("LIGHTING_COMPARE_CACHE", str(root / "cache"))
        mp.delenv("LIGHTING_COMPARE_MEMORY_LIMIT", raising=False)
        mp.chdir(root)
        rc, out, err = run_cli(argv)
    reached = rc == 1 and ("work started" in err or "cluster started" in err)
    event("accepted" if reached else f"exit {rc}")
    assert rc in (0, 2) or reached, (rc, err)
    assert "Traceback" not in err and "Traceback" not in out, err
    after = _digest(root)
    assert {k: after.get(k) for k in before} == before, "a file that was there changed"
    if rc == 2:
        _no_class_names(err)
    if rc == 0 and argv[0] == "import":
        written = [root / k for k in after if k not in before and k.endswith(".toml")]
        assert len(written) == 1
        _written_is_finite(written[0])
