"""Scale-out on Dask (issue "Scale out"): a 2-worker LocalCluster gives the
serial run's numbers bit for bit; a worker killed mid-run has its task run
again (and the loss is logged); a bad scene among good ones fails alone
(exit 2, its message, the good pages written); the serial path needs no
dask; the flags say what is missing without it."""

import json
import os
import signal
import subprocess
import sys
import threading
import time

import pytest

from compare.pipeline import Outcome, SerialExecutor, build_report, open_executor

from tests.conftest import ROOT, SCENES

distributed = pytest.importorskip(
    "distributed", reason="the optional 'cluster' extra (dask, distributed)"
)

TINY = [SCENES / "lambert_plane.toml", SCENES / "soft_shadows.toml", SCENES / "glass_sphere.toml"]


def _numbers(folder, name):
    """A page's comparison.json without what depends on the clock."""
    data = json.loads((folder / name / "comparison.json").read_text())
    data.pop("timings", None)
    data.pop("provenance", None)
    for entry in data.get("images", {}).values():
        entry.pop("seconds", None)
    return data


@pytest.mark.slow
def test01_two_workers_give_the_serial_numbers_bit_for_bit(tmp_path):
    build_report(TINY, out_dir=tmp_path / "serial", quality="tiny", log=None)
    lines = []
    with open_executor(workers=2, progress=False, log=lines.append) as executor:
        assert executor.dashboard and "dashboard" in " ".join(lines)
        build_report(
            TINY, out_dir=tmp_path / "cluster", quality="tiny", log=lines.append, executor=executor
        )
    for path in TINY:
        assert _numbers(tmp_path / "cluster", path.stem) == _numbers(tmp_path / "serial", path.stem)
    assert (tmp_path / "cluster" / "index.html").is_file()
    assert any("glass_sphere done" in l for l in lines)


@pytest.mark.slow
def test02_a_killed_worker_has_its_task_run_again(tmp_path):
    scenes = [
        SCENES / "cornell_box.toml",
        SCENES / "glossy_spheres.toml",
        SCENES / "soft_shadows.toml",
    ]
    build_report(scenes, out_dir=tmp_path / "serial", quality="preview", log=None)
    lines = []
    with open_executor(workers=2, progress=False, log=lines.append) as executor:
        pids = list(executor.client.run(os.getpid).values())

        def kill_one():
            time.sleep(2.0)  # the first tasks are running by now
            os.kill(pids[0], signal.SIGKILL)

        killer = threading.Thread(target=kill_one)
        killer.start()
        build_report(
            scenes,
            out_dir=tmp_path / "cluster",
            quality="preview",
            log=lines.append,
            executor=executor,
        )
        killer.join()
    for path in scenes:
        assert _numbers(tmp_path / "cluster", path.stem) == _numbers(tmp_path / "serial", path.stem)
    assert any("left while tasks were running" in l for l in lines), lines


@pytest.mark.slow
def test03_a_bad_scene_fails_alone(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text((SCENES / "lambert_plane.toml").read_text().replace("fov = ", "fov = -"))
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "compare",
            "report",
            str(TINY[0]),
            str(bad),
            str(TINY[1]),
            "--out",
            str(tmp_path / "rep"),
            "--quality",
            "tiny",
            "--workers",
            "2",
            "--quiet",
            "--no-cache",
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert res.returncode == 2, res.stderr
    assert "bad.toml" in res.stderr and "camera.fov" in res.stderr and "Traceback" not in res.stderr
    for good in TINY[:2]:
        assert (tmp_path / "rep" / good.stem / "index.html").is_file()
    assert not (tmp_path / "rep" / "bad").exists()


def test04_the_serial_executor_keeps_order_and_failures():
    def task(x):
        if x == 2:
            raise ValueError("two")
        return x * 10

    out = SerialExecutor().map(task, [{"x": 1}, {"x": 2}, {"x": 3}], ["a", "b", "c"])
    assert [o.value for o in out] == [10, None, 30] and isinstance(out[1].error, ValueError)
    assert [o.label for o in out] == ["a", "b", "c"] and isinstance(out[0], Outcome)
    with open_executor() as executor:
        assert isinstance(executor, SerialExecutor)


def test05_no_scheduler_there_is_a_clear_error(tmp_path):
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "compare",
            "report",
            str(TINY[0]),
            "--out",
            str(tmp_path / "r"),
            "--scheduler",
            "tcp://127.0.0.1:9",
            "--quiet",
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=120,
    )
    assert res.returncode == 2 and "no Dask scheduler answers at tcp://127.0.0.1:9" in res.stderr


@pytest.mark.slow
def test06_a_2x2_sweep_on_two_workers_equals_the_serial_one():
    from compare.analysis.sweep import parse_sweep
    from compare.pipeline import run_sweep

    specs = [
        parse_sweep("lights[0].shape.size=0.5:2.0:2"),
        parse_sweep("materials.ball.shininess=5,100"),
    ]
    scene = SCENES / "soft_shadows.toml"
    serial = run_sweep(scene, specs, quality="tiny")
    with open_executor(workers=2, progress=False) as executor:
        cluster = run_sweep(scene, specs, quality="tiny", executor=executor)

    def plain(rows):
        return [{k: v for k, v in r.items() if "second" not in k and k != "timings"} for r in rows]

    assert len(serial.rows) == 4 and plain(cluster.rows) == plain(serial.rows)


def test07_the_sweep_command_draws_a_grid(tmp_path):
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "compare",
            "sweep",
            str(SCENES / "soft_shadows.toml"),
            "--set",
            "lights[0].shape.size=0.5:2.0:2",
            "--set",
            "materials.ball.shininess=5,100",
            "--quality",
            "tiny",
            "--quiet",
            "--no-cache",
            "--plot",
            str(tmp_path / "h.png"),
            "--csv",
            str(tmp_path / "s.csv"),
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "h.png").stat().st_size > 10_000
    lines = (tmp_path / "s.csv").read_text().splitlines()
    assert (
        len(lines) == 5
        and "lights[0].shape.size" in lines[0]
        and "materials.ball.shininess" in lines[0]
    )
    assert "2 x 2 points" in res.stdout


@pytest.mark.slow
def test08_the_client_keeps_the_cache_or_shares_it(tmp_path):
    """Without --shared-cache the client stores what the workers rendered and
    sends it along the next time (the workers never see the folder); with it
    the workers read and fill the folder themselves."""
    from compare.render.cache import Cache

    scenes = TINY[:2]
    cache = Cache(tmp_path / "cache")
    with open_executor(workers=2, progress=False) as executor:
        build_report(
            scenes, out_dir=tmp_path / "a", quality="tiny", log=None, cache=cache, executor=executor
        )
        stored = sorted(p.name for p in cache.entries())
        assert stored  # filled from the workers' results
        build_report(
            scenes, out_dir=tmp_path / "b", quality="tiny", log=None, cache=cache, executor=executor
        )
        again = json.loads((tmp_path / "b" / scenes[1].stem / "comparison.json").read_text())
        assert again["provenance"]["cached_rungs"]  # sent along, not rendered again
        shared = Cache(tmp_path / "shared")
        build_report(
            scenes,
            out_dir=tmp_path / "c",
            quality="tiny",
            log=None,
            cache=shared,
            executor=executor,
            shared_cache=True,
        )
        assert len(shared.entries()) == len(stored)
    assert _numbers(tmp_path / "c", scenes[1].stem) == _numbers(tmp_path / "a", scenes[1].stem)


@pytest.mark.slow
def test09_compare_of_several_scenes_on_two_workers(tmp_path):
    """`compare A B --workers 2` prints the serial numbers, in scene order."""
    args = [
        "compare",
        str(TINY[0]),
        str(TINY[1]),
        "--quality",
        "tiny",
        "--quiet",
        "--json",
        "--no-cache",
    ]
    serial = subprocess.run(
        [sys.executable, "-m", "compare", *args], capture_output=True, text=True, cwd=ROOT
    )
    cluster = subprocess.run(
        [sys.executable, "-m", "compare", *args, "--workers", "2"],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert serial.returncode == 0 and cluster.returncode == 0, cluster.stderr

    def plain(text):
        out = json.loads(text)
        for c in out:
            c.pop("timings", None), c.pop("provenance", None)
            for entry in c.get("images", {}).values():
                entry.pop("seconds", None)
        return out

    a, b = plain(serial.stdout), plain(cluster.stdout)
    assert [c["scene"] for c in b] == [p.stem for p in TINY[:2]] and a == b


@pytest.mark.slow
def test11_ctrl_c_on_a_cluster_leaves_the_previous_report(tmp_path):
    out = tmp_path / "rep"
    first = subprocess.run(
        [
            sys.executable,
            "-m",
            "compare",
            "report",
            str(TINY[0]),
            "--out",
            str(out),
            "--quality",
            "tiny",
            "--quiet",
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert first.returncode == 0, first.stderr
    before = (out / "index.html").read_bytes()
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "compare",
            "report",
            *map(str, TINY),
            "--out",
            str(out),
            "--quality",
            "preview",
            "--workers",
            "2",
            "--no-cache",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=ROOT,
    )
    deadline = time.time() + 120
    seen = ""
    while time.time() < deadline and "as tasks" not in seen:
        line = proc.stderr.readline()
        if not line:
            break
        seen += line
    time.sleep(1.0)  # the tasks are running on the workers
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err[-2000:]
    assert (out / "index.html").read_bytes() == before
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == [TINY[0].stem]


def test12_without_the_extra_the_flags_say_what_is_missing(tmp_path):
    """dask / distributed missing: --workers is one line naming the extra, exit 2."""
    code = (
        "import sys; sys.modules['distributed'] = None; sys.modules['dask'] = None; "
        "from compare.cli import main; "
        f"sys.exit(main(['report', {str(TINY[0])!r}, '--out', {str(tmp_path / 'r')!r}, "
        "'--workers', '2', '--quiet']))"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert res.returncode == 2, res.stderr
    assert "lighting-compare[cluster]" in res.stderr and "Traceback" not in res.stderr
