"""One writer per output folder (issue 10 class 6: two `report` runs into one folder)."""

import json
import os
import subprocess
import sys
import threading
import time

import pytest

from compare.io.lock import LOCK_NAME, FolderBusyError, FolderLock


def test01_a_second_writer_is_refused_with_the_holders_pid(tmp_path):
    first = FolderLock(tmp_path, purpose="report").acquire()
    assert json.loads((tmp_path / LOCK_NAME).read_text())["pid"] == os.getpid()
    with pytest.raises(FolderBusyError) as info:
        FolderLock(tmp_path, purpose="report").acquire()
    message = str(info.value)
    assert (
        str(tmp_path) in message
        and f"pid {os.getpid()}" in message
        and "another output folder" in message
    )
    first.release()
    assert not (tmp_path / LOCK_NAME).exists()
    with FolderLock(tmp_path) as second:  # free again
        assert second.held
    assert not (tmp_path / LOCK_NAME).exists()


def test02_a_writer_can_wait_for_the_first(tmp_path):
    first = FolderLock(tmp_path).acquire()
    threading.Timer(0.3, first.release).start()
    start = time.monotonic()
    second = FolderLock(tmp_path).acquire(wait=10)
    assert second.held and 0.2 < time.monotonic() - start < 5
    second.release()


def test03_a_lock_left_by_a_killed_process_is_stale(tmp_path):
    """The kernel drops a flock when its process dies: the file left behind blocks no one."""
    code = (
        "import os, sys; from compare.io.lock import FolderLock; "
        "lock = FolderLock(sys.argv[1], purpose='report').acquire(); os._exit(9)"
    )
    res = subprocess.run(
        [sys.executable, "-c", code, str(tmp_path)], capture_output=True, text=True
    )
    assert res.returncode == 9, res.stderr
    assert (tmp_path / LOCK_NAME).exists()  # left behind, with the dead pid
    lock = FolderLock(tmp_path).acquire()
    assert json.loads((tmp_path / LOCK_NAME).read_text())["pid"] == os.getpid()
    lock.release()


def test04_another_live_process_holds_it(tmp_path):
    code = (
        "import sys, time; from compare.io.lock import FolderLock; "
        "lock = FolderLock(sys.argv[1], purpose='report').acquire(); print('held', flush=True); time.sleep(30)"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", code, str(tmp_path)], stdout=subprocess.PIPE, text=True
    )
    try:
        assert proc.stdout.readline().strip() == "held"
        with pytest.raises(
            FolderBusyError, match=f"another lighting-compare report \\(pid {proc.pid}"
        ):
            FolderLock(tmp_path).acquire(wait=0.3)
    finally:
        proc.kill()
        proc.wait()
    FolderLock(tmp_path).acquire().release()
