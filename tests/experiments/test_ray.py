"""The grid on Ray (issue 13): a local Ray of 2 CPUs gives the local executor's logs byte for byte,
and a worker killed mid-run is retried and resumes from the checkpoint the driver received."""

from __future__ import annotations

import _thread
import json
import os
import signal
import sys
import threading
import time
from dataclasses import replace
from pathlib import Path

import pytest

from replication.cli import main
from replication.experiments.grid import run_grid
from replication.experiments.profiles import resolve_config
from replication.experiments.runs import RunSpec

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def ray_executor():
    pytest.importorskip("ray", reason="Ray is an optional extra: pip install -e '.[ray]'")
    from replication.experiments.ray_executor import RayExecutor

    executor = RayExecutor(num_cpus=2)
    yield executor
    executor.shutdown()


def _specs(output: Path, groups=(1, 2), algorithms=("td3", "atrtd3"), **changes) -> list[RunSpec]:
    config = replace(resolve_config("smoke"), **changes)
    return [RunSpec("smoke", g, a, config, output) for g in groups for a in algorithms]


def _logs(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*.csv")) if ".timing" not in p.name}


def test_a_local_rays_workers_run_at_the_drivers_priority(ray_executor):
    """Not at Ray's default niceness of 15, where beside any busy process they barely run."""
    import ray

    assert ray.get(ray.remote(lambda: os.nice(0)).remote()) == os.nice(0)


def test_smoke_grid_on_ray_equals_the_local_executor(tmp_path, ray_executor):
    run_grid(_specs(tmp_path / "local"), jobs=2, show_progress=False)
    seen = []
    drain = ray_executor.drain_progress

    def recording_drain():
        messages = drain()
        seen.extend(messages)
        return messages

    ray_executor.drain_progress = recording_drain
    try:
        results = run_grid(_specs(tmp_path / "ray"), jobs=2, show_progress=False, executor=ray_executor)
    finally:
        del ray_executor.drain_progress
    assert set(results.values()) == {"trained"} and len(results) == 4
    local, on_ray = _logs(tmp_path / "local"), _logs(tmp_path / "ray")
    assert len(local) == 4 and on_ray == local
    assert not list((tmp_path / "ray").rglob("*.ckpt"))  # complete runs leave no checkpoint on the driver
    manifest = json.loads((tmp_path / "ray/smoke/group1/td3.manifest.json").read_text())
    assert manifest["status"] == "complete" and manifest["episodes_done"] == 12
    assert {(name, episode) for name, episode, *_ in seen} >= {("smoke/group2/atrtd3", 12), ("smoke/group1/td3", 12)}
    # a second grid finds every run complete on the driver's disk and trains nothing
    again = run_grid(_specs(tmp_path / "ray"), jobs=2, show_progress=False, executor=ray_executor)
    assert set(again.values()) == {"complete"}


def test_a_killed_worker_is_retried_and_resumes_from_its_checkpoint(tmp_path, ray_executor):
    specs = _specs(tmp_path / "ray", groups=(1,), algorithms=("td3",), episodes=80, checkpoint_every=5)
    checkpoint = specs[0].path(".ckpt")
    outcome: dict = {}
    grid = threading.Thread(
        target=lambda: outcome.update(run_grid(specs, jobs=1, show_progress=False, executor=ray_executor))
    )
    grid.start()
    deadline = time.monotonic() + 120
    while not checkpoint.exists() and time.monotonic() < deadline:
        time.sleep(0.005)
    assert checkpoint.exists(), "no checkpoint reached the driver"
    ray_executor.drain_progress()
    workers = [pid for pid, runs in ray_executor.workers.items() if runs == [specs[0].name]]
    assert len(workers) == 1
    os.kill(workers[0], signal.SIGKILL)
    grid.join(timeout=300)
    assert outcome == {specs[0].name: "trained"}

    sessions = json.loads(specs[0].path(".manifest.json").read_text())["sessions"]
    assert len(sessions) == 2 and sessions[1]["from_episode"] > 1  # the retry resumed mid-run
    run_grid(_specs(tmp_path / "local", groups=(1,), algorithms=("td3",), episodes=80), jobs=1, show_progress=False)
    assert _logs(tmp_path / "ray") == _logs(tmp_path / "local")


@pytest.mark.usefixtures("ctrl_c_reaches_python")
def test_an_interrupted_grid_cancels_its_tasks_and_a_rerun_gives_the_uninterrupted_logs(tmp_path, ray_executor):
    specs = _specs(tmp_path / "ray", groups=(1,), algorithms=("td3",), episodes=30, checkpoint_every=5)
    checkpoint = specs[0].path(".ckpt")
    sent: list[float] = []

    def ctrl_c() -> None:  # Ctrl-C in the driver once a checkpoint has reached it
        deadline = time.monotonic() + 120
        while not checkpoint.exists() and time.monotonic() < deadline:
            time.sleep(0.005)
        sent.append(time.monotonic())
        _thread.interrupt_main()

    ray_executor.drain_progress()
    earlier = set(ray_executor.workers)  # a worker killed by an earlier test stays listed
    threading.Thread(target=ctrl_c, daemon=True).start()
    with pytest.raises(KeyboardInterrupt):
        run_grid(specs, jobs=1, show_progress=False, executor=ray_executor)
    assert time.monotonic() - sent[0] < 10
    ray_executor.drain_progress()
    (worker,) = [pid for pid, runs in ray_executor.workers.items() if runs == [specs[0].name] and pid not in earlier]
    manifest = specs[0].path(".manifest.json").read_bytes()
    time.sleep(2)
    with pytest.raises(ProcessLookupError):  # the task's worker was killed, not left training
        os.kill(worker, 0)
    assert specs[0].path(".manifest.json").read_bytes() == manifest, "a task went on"
    assert run_grid(specs, jobs=1, show_progress=False, executor=ray_executor) == {specs[0].name: "trained"}
    run_grid(_specs(tmp_path / "local", groups=(1,), algorithms=("td3",), episodes=30), jobs=1, show_progress=False)
    assert _logs(tmp_path / "ray") == _logs(tmp_path / "local")


def test_without_ray_the_executor_says_how_to_install_it(monkeypatch, capsys, tmp_path):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray now fails, as in an install without the extra
    status = main(["grid", "--profile", "smoke", "--executor", "ray", "--output", str(tmp_path), "--groups", "1"])
    assert status == 2
    assert "pip install -e '.[ray]'" in capsys.readouterr().err
    assert not list(tmp_path.rglob("*.csv"))


def test_an_address_needs_the_ray_executor(capsys, tmp_path):
    status = main(["grid", "--profile", "smoke", "--address", "10.0.0.1:6379", "--output", str(tmp_path)])
    assert status == 2
    assert "--executor ray" in capsys.readouterr().err
