"""One writer per output: a second `sandrepro run` on an output or checkpoint in use is refused
in one line; a lock left by a killed process blocks nothing (sandrepro.io.lock)."""

import signal
import subprocess
import sys

import pytest
from robustness_helpers import command, env, run_cli

from sandrepro.io import lock


def _holder(path):
    """A live process holding the lock of ``path`` until it is killed (it says when it holds)."""
    code = ("import sys; from sandrepro.io import lock; lock.acquire(sys.argv[1]); "
            "print('locked', flush=True); sys.stdin.read()")
    proc = subprocess.Popen([sys.executable, "-c", code, str(path)], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, text=True, env=env())
    assert proc.stdout.readline().strip() == "locked"
    return proc


def _refused(result, path, pid):
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.stderr, result.stderr
    assert lines[0].startswith(f"sandrepro: run output {path.resolve()} is being written by "
                               f"process {pid}"), lines[0]


def test_a_second_run_on_a_live_runs_output_is_refused_in_one_line(tiny):
    out = tiny / "run.nc"
    # what the first run (alive) leaves beside its output: the second must not delete it
    stray = tiny / ".run.nc.abc.tmp"
    stray.write_text("being written")
    holder = _holder(out)
    try:
        second = run_cli(command(tiny / "tiny.yaml", out), cwd=tiny)
        _refused(second, out, holder.pid)
        assert stray.exists() and not out.exists()
    finally:
        holder.kill()
        holder.wait()


def test_a_run_sharing_a_live_runs_checkpoint_is_refused(tiny):
    """Two outputs of one name in two folders share a checkpoint in robustness.checkpoint_dir."""
    (tiny / "a").mkdir()
    (tiny / "b").mkdir()
    shared = ["--set", f"robustness.checkpoint_dir={tiny / 'ckpt'}"]
    (tiny / "ckpt").mkdir()
    ck = tiny / "ckpt" / "run.nc.ckpt.npz"
    holder = _holder(ck)
    try:
        second = run_cli(command(tiny / "tiny.yaml", tiny / "b" / "run.nc", *shared), cwd=tiny)
        _refused(second, ck, holder.pid)
    finally:
        holder.kill()
        holder.wait()


def test_a_lock_left_by_a_killed_process_blocks_nothing(tmp_path):
    out = tmp_path / "run.nc"
    holder = _holder(out)
    holder.send_signal(signal.SIGKILL)
    holder.wait()
    assert lock.lock_path(out).exists()  # left behind: its holder had no time to delete it
    with lock.hold(out, what="run output"):
        with pytest.raises(lock.LockedError, match="is being written by process"):
            lock.acquire(out)  # a second holder, even in the same process, is refused
    assert not lock.lock_path(out).exists()
