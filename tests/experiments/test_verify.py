"""replicate verify (replication.experiments.verify, replication.analysis.verification): committed runs
retrained into a scratch folder, each sorted as identical, a defect or a drift; nothing written beside them."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest

from replication.analysis.verification import drift_lines
from replication.experiments.batch import train_batch
from replication.experiments.profiles import PROFILES
from replication.experiments.runs import RunSpec
from replication.experiments.verify import (
    classify,
    committed_runs,
    draw_runs,
    estimate_seconds,
    outcome_line,
    run_digest,
    verify_runs,
)

AMD = {"model": "AMD EPYC", "torch_capability": "AVX2", "mkl_cbwr": "OFF"}
INTEL = {"model": "Intel(R) Xeon(R) Platinum 8480+", "torch_capability": "AVX512", "mkl_cbwr": "OFF"}


def test_classify_promises_bytes_for_portable_runs_and_for_native_ones_on_their_own_kernels():
    assert classify(True, "native", AMD, INTEL) == "identical"
    assert classify(False, "portable", AMD, INTEL) == "defect"  # portable: the same bytes on any CPU with AVX2
    assert classify(False, "native", AMD, AMD) == "defect"
    assert classify(False, "native", AMD, INTEL) == "drift"
    assert classify(False, "native", AMD, {**AMD, "mkl_cbwr": "COMPATIBLE"}) == "drift"  # other kernels, same CPU
    assert classify(False, "native", {}, AMD) == "drift"  # a manifest from before the CPU was recorded
    older = {"model": "AMD EPYC", "torch_capability": "AVX2"}  # before MKL's branch was recorded: MKL's default
    assert classify(False, "native", older, AMD) == "defect"


def test_drift_lines_test_equivalence_of_the_late_share_at_the_margin():
    (close,) = drift_lines([0.61, 0.40], [0.60, 0.41])  # differences ±0.01: t = 0.15 / 0.01 = 15, df 1, p 0.021
    assert "equivalent within ±0.15 (TOST p 0.021, 2 runs)" in close
    (far,) = drift_lines([0.9, 0.1], [0.1, 0.9])
    assert "not shown equivalent within ±0.15" in far
    (one,) = drift_lines([0.5], [0.2])
    assert "+0.30" in one and "needs at least 2" in one
    assert drift_lines([], []) == []


@pytest.fixture(scope="module")
def committed(tmp_path_factory) -> Path:
    """A folder of two complete smoke runs, as if committed (trained in this process: native kernels)."""
    root = tmp_path_factory.mktemp("committed")
    for algorithm in ("td3", "ddpg"):
        train_batch([RunSpec("smoke", 1, algorithm, PROFILES["smoke"], root)])
    return root


def test_committed_runs_are_rebuilt_from_their_manifests_and_drawn_smallest_first(committed):
    runs = committed_runs(committed)
    assert [r.spec.name for r in runs] == ["smoke/group1/ddpg", "smoke/group1/td3"]
    assert runs[0].spec.config == PROFILES["smoke"]  # the manifest's lists back to the config's tuples
    drawn = draw_runs(runs, 1, seed=0)
    assert len(drawn) == 1 and drawn == draw_runs(runs, 1, seed=0)  # seeded
    everything = draw_runs(runs, 5, seed=0)
    assert [r.seconds for r in everything] == sorted(r.seconds for r in everything)
    assert estimate_seconds(everything, jobs=1) == pytest.approx(sum(r.seconds for r in everything))  # batches of 1
    with pytest.raises(ValueError, match="--sample must be a positive integer, got 0"):
        draw_runs(runs, 0, seed=0)


def test_verify_retrains_into_a_scratch_folder_and_finds_the_same_bytes(committed, tmp_path):
    before = {p: p.read_bytes() for p in committed.rglob("*") if p.is_file()}
    scratch = tmp_path / "scratch"
    (result,) = verify_runs(committed_runs(committed)[1:], lambda specs: [train_batch([s]) for s in specs], scratch)
    assert result.outcome == "identical" and result.name == "smoke/group1/td3"
    assert outcome_line(result) == "smoke/group1/td3: identical (native kernels)"
    assert {p: p.read_bytes() for p in committed.rglob("*") if p.is_file()} == before  # nothing written beside them


def test_a_run_committed_without_its_policy_is_compared_on_what_was_committed(committed, tmp_path):
    """The confirmatory study committed its logs, not its policies: a retrain is judged on the logs."""
    copy = tmp_path / "runs"
    shutil.copytree(committed, copy)
    (copy / "smoke/group1/td3.policy.npz").unlink()
    runs = [r for r in committed_runs(copy) if r.spec.algorithm == "td3"]
    (result,) = verify_runs(runs, lambda specs: [train_batch([s]) for s in specs], tmp_path / "scratch")
    assert result.outcome == "identical"


@pytest.mark.slow
def test_a_changed_result_on_the_same_cpu_is_a_defect_with_exit_status_1(committed, tmp_path):
    copy = tmp_path / "runs"
    shutil.copytree(committed, copy)
    _change_a_result(copy / "smoke/group1/td3.csv")
    assert run_digest(committed_runs(copy)[1].spec) != run_digest(committed_runs(committed)[1].spec)
    out = subprocess.run(
        [sys.executable, "-m", "replication.cli", "verify", "--runs", str(copy), "--run", "smoke/group1/td3"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 1, out.stderr
    first, *rest = out.stdout.splitlines()
    assert first.startswith("retraining 1 of the 2 committed runs under") and "about 0 min" in first
    assert any("smoke/group1/td3: DIFFERENT, a defect: the same CPU kind and kernels must" in line for line in rest)
    assert rest[-1].startswith("1 run(s): 0 identical, 0 different as native runs on another kind of CPU")
    assert "may be, 1 defect(s)" in rest[-1]


def test_verify_refuses_bad_input_before_any_work(committed, capsys):
    from replication.cli import main

    assert main(["verify", "--runs", str(committed), "--run", "smoke/group9/td3"]) == 2
    unknown = capsys.readouterr().err
    assert "no complete run ['smoke/group9/td3']" in unknown and "smoke/group1/ddpg" in unknown
    assert main(["verify", "--runs", str(committed), "--sample", "0"]) == 2
    assert "--sample must be a positive integer, got 0" in capsys.readouterr().err


def test_a_changed_result_from_another_cpu_is_a_drift_compared_by_its_endpoint(committed, tmp_path):
    copy = tmp_path / "runs"
    shutil.copytree(committed, copy)
    _change_a_result(copy / "smoke/group1/td3.csv")
    manifest = copy / "smoke/group1/td3.manifest.json"
    manifest.write_text(json.dumps({**json.loads(manifest.read_text()), "cpu": INTEL}))
    runs = [r for r in committed_runs(copy) if r.spec.algorithm == "td3"]
    (result,) = verify_runs(runs, lambda specs: [train_batch([s]) for s in specs], tmp_path / "scratch")
    assert result.outcome == "drift"
    assert "different, as a native run on another kind of CPU may be (committed on Intel(R) Xeon(R)" in outcome_line(
        result
    )


def _change_a_result(log: Path) -> None:
    """The last episode's steps, changed: a result that a retrain cannot give back."""
    lines = log.read_text().splitlines()
    episode, _, rest = lines[-1].split(",", 2)
    lines[-1] = f"{episode},999,{rest}"
    log.write_text("\n".join(lines) + "\n")


def test_a_run_without_its_timing_file_takes_its_time_from_its_manifest(committed, tmp_path):
    from datetime import datetime

    copy = tmp_path / "runs"
    shutil.copytree(committed, copy)
    (copy / "smoke/group1/td3.timing.csv").unlink()
    (run,) = [r for r in committed_runs(copy) if r.spec.algorithm == "td3"]
    wall = datetime.fromisoformat(run.manifest["finished"]) - datetime.fromisoformat(run.manifest["started"])
    assert run.batch_size == 1 and run.seconds == wall.total_seconds()


def test_a_runs_cost_is_its_batchs_wall_clock_times_its_threads_over_its_seeds(committed):
    (run,) = [r for r in committed_runs(committed) if r.spec.algorithm == "td3"]
    batch = {"batch": [1, 2, 3, 4, 5]}
    timed = {"started": "2026-12-15T12:00:00+00:00", "finished": "2026-12-15T13:40:00+00:00", "sessions": [batch]}
    threaded = replace(run, spec=replace(run.spec, config=replace(run.spec.config, torch_threads=3)))
    assert replace(threaded, manifest={**run.manifest, **timed}).core_minutes == pytest.approx(100 * 3 / 5)
    resumed = {**timed, "sessions": [batch, batch]}  # its clock holds the pause between sessions
    assert replace(threaded, manifest={**run.manifest, **resumed}).core_minutes is None
    assert replace(threaded, manifest={**run.manifest, **timed, "finished": None}).core_minutes is None
