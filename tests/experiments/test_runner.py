"""The experiment runner: profiles and overrides, identical reruns, exact resume after kill -9,
skipping, and clear errors before any training."""

import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path
from types import MappingProxyType

import pandas as pd
import pytest

from replication.cli import main
from replication.experiments.batch import train_batch, train_run
from replication.experiments.grid import plan_batches, run_grid
from replication.experiments.profiles import PROFILES, override_words, parse_override, parse_overrides, resolve_config
from replication.experiments.runs import LOG_COLUMNS, RunSpec, config_hash, read_log
from replication.experiments.store import run_state


def _spec(tmp_path, algorithm="atrtd3", group=1, overrides=MappingProxyType({"episodes": 8})):
    return RunSpec("smoke", group, algorithm, resolve_config("smoke", overrides), tmp_path)


def test_profiles_and_overrides():
    changes = parse_overrides(["episodes=7", "env.stop_threshold=0.1", "agent.hidden_sizes=[8, 8]"])
    assert changes == {"episodes": 7, "env.stop_threshold": 0.1, "agent.hidden_sizes": [8, 8]}
    config = resolve_config("smoke", {**changes, "env.target_mode": "per_episode"})
    assert config.episodes == 7 and config.env.stop_threshold == 0.1 and config.agent.hidden_sizes == (8, 8)
    assert config.env.target_mode == "per_episode"
    assert PROFILES["paper"].episodes >= 3000 and PROFILES["paper"].agent.hidden_sizes == (256, 256)
    assert parse_override("agent.warmup_steps=10") == ("agent.warmup_steps", 10)
    assert parse_override("env.target_mode=per_episode") == ("env.target_mode", "per_episode")  # a plain word
    assert parse_overrides(["episodes=5", "episodes=6"]) == {"episodes": 6}  # the later text of a field wins
    assert config_hash(config) != config_hash(PROFILES["smoke"])


@pytest.mark.parametrize(
    "profile, overrides, message",
    [
        ("huge", {}, r"unknown profile 'huge'; expected one of \['smoke', 'quick', 'paper', 'study'\]"),
        ("smoke", {"agent.kappa": 0.3}, r"unknown field agent.kappa; expected one of \[.*'tetanic_kappa'"),
        ("smoke", {"critic.lr": 0.1}, r"unknown section 'critic'"),
        ("smoke", {"nonsense": 1}, r"nonsense; expected one of \[.*'episodes'.*\], or env.FIELD or agent.F"),
        ("smoke", {"agent.tetanic_kappa": 2}, r"tetanic_kappa must be a probability .* got 2"),
        ("smoke", {"episodes": 0}, r"RunConfig.episodes must be a positive integer, got 0"),
        ("smoke", {"env.target_mode": "sometimes"}, r"target_mode must be one of"),
    ],
)
def test_bad_configuration_is_rejected(profile, overrides, message):
    with pytest.raises(ValueError, match=message):
        resolve_config(profile, overrides)


@pytest.mark.parametrize(
    "text, message",
    [("episodes", r"--set expects field=value \(e.g. agent.tetanic_kappa=0.3"), ("agent.=1", r"empty field name")],
)
def test_a_set_text_that_names_no_field_is_rejected_where_it_is_read(text, message):
    with pytest.raises(ValueError, match=message):
        parse_overrides([text])


def test_overrides_are_values_not_text():
    """Text becomes an override only where a command line or a plan file is read: a list of texts
    handed to the configuration is refused, and an override's words read back as the override."""
    with pytest.raises(TypeError, match="text reads with parse_overrides"):
        resolve_config("smoke", ["episodes=6"])
    changes = {"episodes": 6, "agent.hidden_sizes": [8, 8], "env.target_mode": "per_episode", "agent.tau": 0.01}
    assert override_words(changes) == ["episodes=6", "agent.hidden_sizes=[8,8]", "env.target_mode=per_episode",
                                       "agent.tau=0.01"]  # fmt: skip
    assert parse_overrides(override_words(changes)) == changes
    assert parse_overrides(override_words({"env.dh": "1.5"})) == {"env.dh": "1.5"}  # a word that reads as a number


def test_a_run_writes_log_manifest_and_timing_and_is_skipped_after(tmp_path):
    spec = _spec(tmp_path)
    assert run_state(spec) == "missing"
    assert train_run(spec) == "trained"
    log = read_log(spec.path(".csv"))
    assert list(log.columns) == list(LOG_COLUMNS)
    assert log["episode"].tolist() == list(range(1, 9)) and set(log["outcome"]) <= {1, 2, 3}
    assert (log["steps"] <= 20).all() and log["env_steps"].iloc[-1] == log["steps"].sum()
    assert (log["abs_omega_base"] == log["omega_base"].abs()).all()
    manifest = json.loads(spec.path(".manifest.json").read_text())
    assert manifest["status"] == "complete" and manifest["seed"] == 2022 and manifest["config"]["episodes"] == 8
    assert len(manifest["environment_lock_sha256"]) == 64 and manifest["packages"]["torch"].startswith("2.13")
    assert pd.read_csv(spec.path(".timing.csv"))["seconds"].gt(0).all()
    assert not spec.path(".ckpt").exists()
    assert run_state(spec) == "complete" and train_run(spec) == "complete"


@pytest.mark.slow
def test_the_same_command_twice_gives_identical_logs(tmp_path):
    first, second = _spec(tmp_path / "a", "td3"), _spec(tmp_path / "b", "td3")
    train_run(first), train_run(second)
    assert first.path(".csv").read_bytes() == second.path(".csv").read_bytes()


@pytest.mark.slow
def test_groups_differ_and_algorithms_share_the_start(tmp_path):
    one, two = _spec(tmp_path, "td3", 1), _spec(tmp_path, "td3", 2)
    train_run(one), train_run(two)
    assert not read_log(one.path(".csv"))["final_distance"].equals(read_log(two.path(".csv"))["final_distance"])
    ddpg = _spec(tmp_path, "ddpg", 1)
    train_run(ddpg)
    # Warm-up episodes use the same random actions in the same group: identical for every algorithm.
    warm = 100 // 20
    assert read_log(ddpg.path(".csv"))["final_distance"][:warm].equals(
        read_log(one.path(".csv"))["final_distance"][:warm]
    )


@pytest.mark.slow
def test_a_run_killed_at_any_moment_resumes_to_the_same_log(tmp_path):
    args = [
        "--algorithm",
        "atrtd3",
        "--group",
        "3",
        "--profile",
        "smoke",
        "--set",
        "episodes=60",
        "--set",
        "checkpoint_every=10",
    ]
    reference = tmp_path / "reference"
    assert main(["train", *args, "--output", str(reference)]) == 0

    killed = tmp_path / "killed"
    command = [sys.executable, "-m", "replication.cli", "train", *args, "--output", str(killed)]
    checkpoint = killed / "smoke" / "group3" / "atrtd3.ckpt"
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.monotonic() + 120
    while not checkpoint.exists() and time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.02)
    time.sleep(0.2)  # somewhere between checkpoints
    os.killpg(process.pid, signal.SIGKILL)  # the whole process group: nothing of the run survives
    process.wait()
    log = killed / "smoke" / "group3" / "atrtd3.csv"
    assert checkpoint.exists() and not log.exists(), "the run should have been killed mid-way"
    spec = RunSpec("smoke", 3, "atrtd3", resolve_config("smoke", {"episodes": 60, "checkpoint_every": 10}), killed)
    assert run_state(spec) == "partial"
    assert subprocess.run(command, capture_output=True).returncode == 0
    assert log.read_bytes() == (reference / "smoke" / "group3" / "atrtd3.csv").read_bytes()


def test_existing_runs_from_another_config_or_corrupt_are_reported(tmp_path):
    spec = _spec(tmp_path, "td3")
    train_run(spec)
    other = replace(spec, config=resolve_config("smoke", {"episodes": 8, "agent.tau": 0.01}))
    with pytest.raises(
        ValueError,
        match=r"made by a different config \(agent.tau: 0.005 there, 0.01 asked for\)$",  # what mends it: the hint
    ):
        run_state(other)
    assert train_run(other, force=True) == "trained"
    spec.path(".manifest.json").write_text("{not json")
    with pytest.raises(ValueError, match=r"td3.manifest.json is corrupt"):
        run_state(spec)
    spec.path(".manifest.json").write_text("[1, 2]")
    with pytest.raises(ValueError, match=r"td3.manifest.json is corrupt \(a JSON list, not an object\)"):
        run_state(spec)
    spec.path(".manifest.json").unlink()
    train_run(other, force=True)
    spec.path(".csv").write_text("episode\n1\n")
    with pytest.raises(ValueError, match=r"td3.csv is missing or corrupt"):
        run_state(other)


def test_cli_rejects_bad_input_before_training(tmp_path, capsys):
    blocked = tmp_path / "file"
    blocked.write_text("")
    cases = [
        (["train", "--algorithm", "sac", "--group", "1"], "unknown algorithm(s) ['sac']"),
        (["train", "--algorithm", "td3", "--group", "0"], "groups (seeds) must be distinct positive integers, got [0]"),
        (["grid", "--profile", "smoke", "--seeds", "2", "2"], "seeds must be distinct, got [2, 2]"),
        (["grid", "--profile", "smoke", "--seeds", "0"], "seeds must be positive integers"),
        (["grid", "--profile", "smoke", "--batch-size", "0"], "--batch-size must be at least 1, got 0"),
        (["grid", "--profile", "smoke", "--set", "agent.warmup_steps=10"], "agent.warmup_steps=10 must be at least"),
        (["grid", "--profile", "tiny"], "unknown profile 'tiny'"),
        (["grid", "--profile", "smoke", "--set", "agent.lr=1"], "unknown field agent.lr"),
        (["grid", "--profile", "smoke", "--output", str(blocked / "runs")], "cannot be written"),
        (["grid", "--profile", "smoke", "--jobs", "0"], "--jobs must be at least 1"),
    ]
    for argv, message in cases:
        assert main(argv) == 2
        assert message in capsys.readouterr().err
    assert not (tmp_path / "data").exists()


@pytest.mark.slow
def test_grid_runs_in_parallel_processes_and_skips_complete_runs(tmp_path):
    specs = [_spec(tmp_path, a, g, {"episodes": 6}) for g in (1, 2) for a in ("ddpg", "atrtd3")]
    train_run(specs[0])
    results = run_grid(specs, jobs=2, show_progress=False)
    assert results[specs[0].name] == "complete"
    assert all(results[s.name] == "trained" for s in specs[1:])
    assert all(run_state(s) == "complete" for s in specs)


@pytest.mark.slow
def test_killing_the_grid_leaves_no_worker_training(tmp_path):
    output = tmp_path / "runs"
    command = [
        sys.executable,
        "-m",
        "replication.cli",
        "grid",
        "--profile",
        "smoke",
        "--groups",
        "1",
        "--algorithms",
        "td3",
        "--set",
        "episodes=400",
        "--set",
        "checkpoint_every=5",
        "--jobs",
        "1",
        "--output",
        str(output),
    ]
    checkpoint = output / "smoke" / "group1" / "td3.ckpt"
    parent = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while not checkpoint.exists() and time.monotonic() < deadline and parent.poll() is None:
        time.sleep(0.02)
    assert checkpoint.exists()
    os.kill(parent.pid, signal.SIGKILL)  # the parent alone: its worker must notice and stop
    parent.wait()
    time.sleep(2.0)
    state = checkpoint.stat().st_mtime_ns, (output / "smoke" / "group1" / "td3.manifest.json").stat().st_mtime_ns
    time.sleep(2.0)
    assert (
        checkpoint.stat().st_mtime_ns,
        (output / "smoke" / "group1" / "td3.manifest.json").stat().st_mtime_ns,
    ) == state
    assert not (output / "smoke" / "group1" / "td3.csv").exists()


# --- batches of seeds ----------------------------------------------------------------------------


@pytest.mark.parametrize("algorithm", ["atrtd3", "ddpg"])
def test_a_seeds_log_is_byte_identical_alone_or_in_a_batch_at_any_position(tmp_path, algorithm):
    """Issue 10's independence: the same seed, alone, first of three, and last of three, per-episode targets."""
    overrides = {"episodes": 10, "env.target_mode": "per_episode"}
    logs = {}
    for label, groups in (("alone", [2]), ("first", [2, 5, 7]), ("last", [6, 1, 2])):
        specs = [_spec(tmp_path / label, algorithm, g, overrides) for g in groups]
        train_batch(specs)
        logs[label] = specs[groups.index(2)].path(".csv").read_bytes()
        manifest = json.loads(specs[0].path(".manifest.json").read_text())
        assert manifest["sessions"][-1]["batch"] == groups
    assert logs["alone"] == logs["first"] == logs["last"]
    assert len(read_log(tmp_path / "alone" / "smoke" / "group2" / f"{algorithm}.csv")) == 10


@pytest.mark.slow
def test_train_resumes_seeds_checkpointed_at_different_steps(tmp_path):
    """A batch killed between its seeds' checkpoints leaves them at different steps, and one killed
    between a checkpoint and its manifest leaves the manifest a step behind: `replicate train` resumes
    them in one batch per checkpointed step (as the grid plans them), to the logs of an uninterrupted run."""
    args = ["--algorithm", "td3", "--seeds", "2", "--profile", "smoke", "--set", "episodes=60"]
    args += ["--set", "checkpoint_every=5"]
    reference, partial = tmp_path / "reference", tmp_path / "partial"
    assert main(["train", *args, "--output", str(reference)]) == 0
    specs = [
        RunSpec("smoke", g, "td3", resolve_config("smoke", {"episodes": 60, "checkpoint_every": 5}), partial)
        for g in (1, 2)
    ]
    for spec, stop in zip(specs, (20, 45), strict=True):

        def interrupt(name: str, episode: int, row: dict, stop: int = stop) -> None:
            if episode == stop:
                raise KeyboardInterrupt

        with pytest.raises(KeyboardInterrupt):
            train_batch([spec], progress=interrupt)
    manifests = [json.loads(spec.path(".manifest.json").read_text()) for spec in specs]
    assert manifests[0]["checkpoint_env_steps"] != manifests[1]["checkpoint_env_steps"]
    assert all(spec.path(".ckpt").exists() for spec in specs)
    # killed between seed 2's checkpoint and its manifest: the manifest still names seed 1's step
    manifests[1]["checkpoint_env_steps"] = manifests[0]["checkpoint_env_steps"]
    specs[1].path(".manifest.json").write_text(json.dumps(manifests[1]))

    assert main(["train", *args, "--output", str(partial)]) == 0
    for spec in specs:
        assert spec.path(".csv").read_bytes() == (reference / "smoke" / f"group{spec.group}" / "td3.csv").read_bytes()


def test_batches_are_planned_by_algorithm_config_and_checkpoint(tmp_path):
    specs = [_spec(tmp_path, a, g) for a in ("td3", "ddpg") for g in range(1, 9)]
    units = plan_batches(specs, jobs=2)
    assert [len(u) for u in units] == [8, 8] and all(len({s.algorithm for s in u}) == 1 for u in units)
    assert [len(u) for u in plan_batches(specs, jobs=4)] == [4, 4, 4, 4]
    assert [len(u) for u in plan_batches(specs, jobs=2, batch_size=3)] == [3, 3, 2, 3, 3, 2]
    other = [_spec(tmp_path, "td3", g, {"episodes": 8, "agent.tau": 0.01}) for g in (1, 2)]
    assert len(plan_batches(specs[:2] + other, jobs=1)) == 2  # another config, another batch
    with pytest.raises(ValueError, match="batch size must be a positive integer, got 0"):
        plan_batches(specs, jobs=1, batch_size=0)
    with pytest.raises(ValueError, match="differ in algorithm or config"):
        train_batch([specs[0], specs[8]])
    with pytest.raises(ValueError, match=r"trains each seed once, got seeds \[1, 1\]"):
        train_batch([specs[0], specs[0]])


@pytest.mark.slow
def test_a_batch_killed_mid_way_resumes_to_the_same_logs(tmp_path):
    args = ["--algorithm", "rtd3", "--seeds", "2", "--profile", "smoke", "--set", "episodes=120"]
    args += ["--set", "checkpoint_every=10", "--set", "eval_every=7", "--set", "env.target_mode=per_episode"]
    reference = tmp_path / "reference"
    assert main(["train", *args, "--output", str(reference)]) == 0
    killed = tmp_path / "killed"
    command = [sys.executable, "-m", "replication.cli", "train", *args, "--output", str(killed)]
    checkpoints = [killed / "smoke" / f"group{g}" / "rtd3.ckpt" for g in (1, 2)]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.monotonic() + 120
    while not all(c.exists() for c in checkpoints) and time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.02)
    time.sleep(0.3)  # somewhere between checkpoints, mid-episode for both seeds
    os.killpg(process.pid, signal.SIGKILL)
    process.wait()
    assert all(c.exists() for c in checkpoints), "the batch should have been killed mid-way"
    assert subprocess.run(command, capture_output=True).returncode == 0
    for g in (1, 2):
        for name in ("rtd3.csv", "rtd3.eval.csv"):  # the evaluations before the kill travel in the checkpoint
            path = Path("smoke") / f"group{g}" / name
            assert (killed / path).read_bytes() == (reference / path).read_bytes()
        assert not (killed / "smoke" / f"group{g}" / "rtd3.ckpt").exists()


def test_force_with_a_task_that_cannot_be_set_up_leaves_the_runs_as_they_were(tmp_path):
    spec = _spec(tmp_path, "td3", 1)
    train_run(spec)
    before = {p.name: p.read_bytes() for p in spec.directory.iterdir()}
    impossible = replace(spec, config=resolve_config("smoke", {"episodes": 8, "env.min_target_distance": 10}))
    with pytest.raises(ValueError, match="min_target_distance=10"):
        train_batch([impossible], force=True)
    assert {p.name: p.read_bytes() for p in spec.directory.iterdir()} == before


def _files(directory: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in directory.iterdir()}


@pytest.mark.parametrize("compressed", [False, True])
def test_an_interrupted_force_brings_the_replaced_run_back(tmp_path, compressed):
    spec = replace(_spec(tmp_path, "td3"), compressed=compressed)
    train_run(spec)
    before = _files(spec.directory)
    other = replace(spec, config=resolve_config("smoke", {"episodes": 8, "agent.tau": 0.01}))

    def interrupt(name: str, episode: int, row: dict) -> None:
        assert any(p.name.endswith(".replaced") for p in spec.directory.iterdir()), "the old run should be aside"
        if episode == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        train_batch([other], force=True, progress=interrupt)
    assert _files(spec.directory) == before  # byte for byte, the xz-compressed logs too
    assert train_run(other, force=True) == "trained" and run_state(other) == "complete"
    assert sorted(_files(spec.directory)) == sorted(before), "no copy of the replaced run is left once it completes"
    assert spec.path(".csv").read_bytes() != before[spec.path(".csv").name]


@pytest.mark.slow
def test_a_force_killed_with_sigkill_keeps_the_replaced_run_until_one_completes(tmp_path):
    spec = _spec(tmp_path, "td3")
    train_run(spec)
    before = _files(spec.directory)
    script = f"""
import os, signal
from pathlib import Path
from replication.experiments.profiles import resolve_config
from replication.experiments.batch import train_batch
from replication.experiments.runs import RunSpec
config = resolve_config("smoke", {{"episodes": 8, "agent.tau": 0.01}})
spec = RunSpec("smoke", 1, "td3", config, Path({str(tmp_path)!r}))
def die(name, episode, row):
    if episode == 3:
        os.kill(os.getpid(), signal.SIGKILL)
train_batch([spec], force=True, progress=die)
"""
    assert subprocess.run([sys.executable, "-c", script]).returncode == -signal.SIGKILL
    aside = {n.removeprefix(".").removesuffix(".replaced"): d for n, d in _files(spec.directory).items() if n[0] == "."}
    assert aside == before, "the replaced run should wait aside"
    other = replace(spec, config=resolve_config("smoke", {"episodes": 8, "agent.tau": 0.01}))
    with pytest.raises(KeyboardInterrupt):  # a second force, interrupted: the complete run comes back, not the partial

        def interrupt(name: str, episode: int, row: dict) -> None:
            raise KeyboardInterrupt

        train_batch([other], force=True, progress=interrupt)
    assert _files(spec.directory) == before
    subprocess.run([sys.executable, "-c", script])
    assert train_run(other) == "trained", "a plain rerun finishes the forced one"
    assert sorted(_files(spec.directory)) == sorted(before)


def test_a_log_with_a_non_numeric_value_names_the_file_column_and_row(tmp_path):
    lines = (Path(__file__).resolve().parents[2] / "data/runs/quick/group1/td3.csv").read_text().splitlines()
    header = lines[0].split(",")
    row = lines[6].split(",")
    row[header.index("final_distance")] = "oops"
    lines[6] = ",".join(row)
    path = tmp_path / "td3.csv"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(
        ValueError, match=r"td3.csv: column 'final_distance' must hold numbers, but row 6 \(episode 6\) holds 'oops'"
    ):
        read_log(path)


def test_a_start_that_left_only_a_zero_episode_manifest_does_not_block(tmp_path):
    spec = _spec(tmp_path, "td3")
    train_run(spec)
    manifest = json.loads(spec.path(".manifest.json").read_text())
    for suffix in (".csv", ".timing.csv"):
        spec.path(suffix).unlink()
    spec.path(".manifest.json").write_text(json.dumps({**manifest, "status": "partial", "episodes_done": 0}))
    other = replace(spec, config=resolve_config("smoke", {"episodes": 8, "agent.tau": 0.01}))
    assert run_state(other) == "missing"  # not "made by a different config": there is nothing to keep
    assert train_run(other) == "trained"


def test_a_compact_log_holds_half_the_bytes_and_reads_as_the_full_one(tmp_path):
    """log_format="compact": the derivable columns left out and 6 significant digits; read_log gives
    every column back, equal to the full log's to 6 digits; the run's identity (its hash) is the same."""
    import numpy as np

    from replication.experiments.runs import DERIVED_COLUMNS, LOG_COLUMNS, config_hash, read_log

    full = resolve_config("smoke", {"episodes": 40, "env.target_mode": "per_episode"})
    compact = resolve_config("smoke", {"episodes": 40, "env.target_mode": "per_episode", "log_format": "compact"})
    assert config_hash(full) == config_hash(compact)
    specs = [RunSpec("smoke", 1, "atrtd3", c, tmp_path / name) for name, c in (("full", full), ("compact", compact))]
    for spec in specs:
        train_batch([spec])
    a, b = (read_log(spec.path(".csv")) for spec in specs)
    header = specs[1].path(".csv").read_text().splitlines()[0].split(",")
    assert not set(header) & set(DERIVED_COLUMNS) and list(b.columns) == list(LOG_COLUMNS)
    assert specs[1].path(".csv").stat().st_size < 0.75 * specs[0].path(".csv").stat().st_size
    for column in LOG_COLUMNS:
        np.testing.assert_allclose(b[column].astype(float), a[column].astype(float), rtol=1e-5, atol=1e-9)
    assert (b["success"] == a["success"]).all() and (b["env_steps"] == a["env_steps"]).all()
    manifest = json.loads(specs[1].path(".manifest.json").read_text())
    assert list(manifest["log_columns"]) == header
    with pytest.raises(ValueError, match="log_format must be one of"):
        resolve_config("smoke", {"log_format": "tiny"})
