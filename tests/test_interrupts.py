"""Issue 20: an interrupted command stops within seconds and a rerun gives the uninterrupted logs;
one writer per run (a lock), so two grids on one folder train every run once."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from replication.cli import main
from replication.experiments.grid import run_grid
from replication.experiments.profiles import resolve_config
from replication.experiments.runs import BUSY, RunSpec, lock_path
from replication.experiments.store import run_locks, run_state


def _interrupted(command: list[str], checkpoint: Path, sig: int = signal.SIGINT) -> tuple[int, str, float]:
    """Start ``command`` in its own process group, send ``sig`` to the group once ``checkpoint``
    exists, and return its exit status, its stderr and the seconds it took to stop."""
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
    deadline = time.monotonic() + 120
    while not checkpoint.exists() and time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.05)
    assert process.poll() is None, "the command ended before it could be interrupted"
    os.killpg(process.pid, sig)  # as Ctrl-C does: every process of the group
    sent = time.monotonic()
    try:
        _, err = process.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        raise AssertionError("the command hung after the interrupt") from None
    return process.returncode, err.decode(), time.monotonic() - sent


LONG = ["--set", "episodes=60", "--set", "checkpoint_every=10"]


def _same_logs(reference: Path, other: Path) -> None:
    logs = [log for log in sorted(reference.rglob("*.csv")) if not log.name.endswith("timing.csv")]
    assert logs
    for log in logs:
        assert (other / log.relative_to(reference)).read_bytes() == log.read_bytes(), log


@pytest.mark.slow
@pytest.mark.usefixtures("ctrl_c_reaches_python")
@pytest.mark.parametrize(
    ("argv", "sig"),
    [
        (["grid", "--profile", "smoke", "--seeds", "1", "--algorithms", "td3", "rtd3", "--jobs", "2"], signal.SIGINT),
        (["train", "--algorithm", "atrtd3", "--seeds", "1", "--profile", "smoke"], signal.SIGTERM),
    ],
)
def test_an_interrupted_command_stops_within_seconds_and_a_rerun_gives_the_uninterrupted_logs(tmp_path, argv, sig):
    reference, interrupted = tmp_path / "reference", tmp_path / "interrupted"
    assert main([*argv, *LONG, "--output", str(reference)]) == 0
    command = [sys.executable, "-m", "replication.cli", *argv, *LONG, "--output", str(interrupted)]
    algorithm = "atrtd3" if "atrtd3" in argv else "td3"
    status, err, seconds = _interrupted(command, interrupted / "smoke" / "group1" / f"{algorithm}.ckpt", sig)
    assert status == 130 and seconds < 10, (status, seconds, err)
    assert "interrupted; what was checkpointed is kept: rerun the same command to resume" in err
    assert "Traceback" not in err
    assert subprocess.run(command, capture_output=True).returncode == 0
    _same_logs(reference, interrupted)


def test_a_run_locked_by_a_live_process_is_busy_and_a_killed_ones_lock_blocks_nothing(tmp_path):
    spec = RunSpec("smoke", 1, "td3", resolve_config("smoke", {"episodes": 6}), tmp_path)
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            f"from filelock import FileLock; lock = FileLock({str(lock_path(spec))!r}); lock.acquire(); input()",
        ],
        stdin=subprocess.PIPE,
    )
    deadline = time.monotonic() + 60
    while True:  # until the other process holds the lock
        with run_locks([spec]) as (mine, busy):
            if busy or time.monotonic() > deadline:
                break
        time.sleep(0.05)
    assert busy == [spec] and mine == []
    assert run_grid([spec], jobs=1, show_progress=False) == {spec.name: BUSY} and run_state(spec) == "missing"
    holder.kill()  # SIGKILL: the lock goes with its process
    holder.wait()
    with run_locks([spec]) as (mine, busy):
        assert mine == [spec] and busy == []


@pytest.mark.slow
def test_two_grids_on_one_folder_train_every_run_once(tmp_path, capsys):
    argv = ["grid", "--profile", "smoke", "--seeds", "2", "--algorithms", "td3", "--jobs", "1", *LONG]
    reference, shared = tmp_path / "reference", tmp_path / "shared"
    assert main([*argv, "--output", str(reference)]) == 0
    capsys.readouterr()
    command = [sys.executable, "-m", "replication.cli", *argv, "--output", str(shared)]
    first = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while not (shared / "smoke" / "group1" / "td3.ckpt").exists() and time.monotonic() < deadline:
        time.sleep(0.01)
    assert main([*argv, "--output", str(shared)]) == 0  # a second grid while the first trains
    second = capsys.readouterr().out
    out, _ = first.communicate(timeout=300)
    assert first.returncode == 0 and "2 runs: 2 trained" in out.decode()
    assert "2 runs: 0 trained, 0 already complete, 2 left to another process" in second
    _same_logs(reference, shared)
    assert main([*argv, "--output", str(shared), "--set", "agent.tau=0.01"]) == 2  # another config mixes nothing in
    assert "agent.tau: 0.005 there, 0.01 asked for" in capsys.readouterr().err
    _same_logs(reference, shared)
