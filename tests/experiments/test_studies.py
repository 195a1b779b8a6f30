"""Issue 11's instruments: evaluation episodes, the readings study, compressed logs, and the config
hash that keeps committed runs valid when fields are added."""

import json
import lzma
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from replication.common.names import ALGORITHM_NAMES
from replication.domain.env import EnvConfig, VectorReachEnv
from replication.experiments.batch import train_batch
from replication.experiments.evaluation import evaluate, evaluation_targets
from replication.experiments.profiles import resolve_config
from replication.experiments.readings import (
    PILOT,
    PILOT_EPISODES,
    PILOT_PEER,
    PILOT_SEEDS,
    READINGS,
    peer_specs,
    reading_specs,
    study_specs,
)
from replication.experiments.runs import EVAL_COLUMNS, RunSpec, config_hash, read_log
from replication.experiments.seeds import SEED_BLOCKS

REPO = Path(__file__).resolve().parents[2]


def _spec(output, group=1, algorithm="atrtd3", overrides=None, **fields):
    config = resolve_config("smoke", {"episodes": 10, **(overrides or {})})
    return RunSpec("smoke", group, algorithm, config, output, **fields)


def test_evaluation_targets_are_the_run_target_or_held_out_draws():
    fixed = EnvConfig()
    env = VectorReachEnv(1, fixed)
    env.reset(seed=[2022])
    np.testing.assert_array_equal(evaluation_targets(fixed, 2022, 10), env.target_offset)  # one: the run's target
    per_episode = EnvConfig(target_mode="per_episode")
    held_out = evaluation_targets(per_episode, 2022, 10)
    assert held_out.shape == (10, 3)
    np.testing.assert_array_equal(held_out, evaluation_targets(per_episode, 2022, 10))  # from the seed alone
    assert np.abs(held_out).max() <= per_episode.max_target_offset
    training = VectorReachEnv(1, per_episode)
    training.reset(seed=[2022])
    drawn = [training.target_offset[0].copy()]
    for _ in range(30):  # the training targets of the first episodes are none of the held-out ones
        training._reset_envs(np.array([0]))
        drawn.append(training.target_offset[0].copy())
    assert not any(np.allclose(t, h) for t in drawn for h in held_out)


def test_evaluate_runs_one_greedy_episode_per_target_as_the_environment_scores_it():
    config = EnvConfig(target_mode="per_episode")
    offsets = np.stack([evaluation_targets(config, s, 4) for s in (1, 2)])
    rows = evaluate(lambda obs: np.zeros((*obs.shape[:2], 3)), config, offsets)  # a policy that never moves
    assert [len(r) for r in rows] == [4, 4]
    for row in rows[0]:
        assert list(row) == [c for c in EVAL_COLUMNS if c not in ("env_steps", "episodes")]
        assert row["steps"] == 20 and row["outcome"] == 3 and row["success"] == 0  # stopped short at home
        assert row["abs_omega_base"] == row["abs_omega_shoulder"] == row["abs_omega_elbow"] == 0
    home_distance = np.linalg.norm(
        VectorReachEnv(1, config).end_effector(np.array([config.home])) - _target(config, offsets[0, 2])
    )
    assert rows[0][2]["final_distance"] == pytest.approx(home_distance, abs=1e-12)


def _target(config, offset):
    env = VectorReachEnv(1, config)
    env.reset(seed=0, options={"target_offset": offset[None]})
    return env.target[0]


@pytest.mark.slow
def test_evaluations_leave_the_training_log_unchanged_and_do_not_depend_on_the_batch(tmp_path):
    per_episode = {"env.target_mode": "per_episode"}
    plain = _spec(tmp_path / "plain", 2, overrides=per_episode)
    train_batch([plain])
    evaluated = [_spec(tmp_path / "eval", g, overrides={**per_episode, "eval_every": 3}) for g in (5, 2)]
    train_batch(evaluated)
    assert evaluated[1].path(".csv").read_bytes() == plain.path(".csv").read_bytes()
    alone = _spec(tmp_path / "alone", 2, overrides={**per_episode, "eval_every": 3})
    train_batch([alone])
    assert alone.path(".eval.csv").read_bytes() == evaluated[1].path(".eval.csv").read_bytes()
    log = pd.read_csv(alone.path(".eval.csv"))
    assert list(log.columns) == list(EVAL_COLUMNS)
    assert (log["env_steps"] % 60 == 0).all() and set(log["target"]) == set(range(10))
    assert log.groupby("env_steps").size().eq(10).all() and len(log) >= 20
    assert log["episodes"].is_monotonic_increasing and log["episodes"].max() < 10
    assert not plain.path(".eval.csv").exists()


@pytest.mark.slow
def test_a_compressed_run_holds_the_same_bytes_xz_compressed_reproducibly(tmp_path):
    plain = _spec(tmp_path / "plain", overrides={"eval_every": 4})
    train_batch([plain])
    packed = _spec(tmp_path / "packed", overrides={"eval_every": 4}, compressed=True)
    train_batch([packed])
    for suffix in (".csv", ".timing.csv", ".eval.csv"):
        assert packed.path(suffix).name.endswith(f"{suffix}.xz")
        if suffix != ".timing.csv":  # wall-clock seconds differ from run to run
            assert lzma.decompress(packed.path(suffix).read_bytes()) == plain.path(suffix).read_bytes()
    again = replace(packed, output=tmp_path / "again")
    train_batch([again])
    assert again.path(".csv").read_bytes() == packed.path(".csv").read_bytes()  # no time or name in the header
    pd.testing.assert_frame_equal(read_log(packed.path(".csv")), read_log(plain.path(".csv")))
    assert train_batch([packed]) == {packed.name: "complete"}


def test_the_study_is_its_readings_seeds_and_algorithms():
    specs = study_specs()
    by_reading = {name: [s for s in specs if s.study == name] for name in READINGS}
    assert len(by_reading["base"]) == len(by_reading["paper_like"]) == 4 * 20
    assert len(by_reading["strict_stop"]) == 4 * 10 and len(by_reading["sham_tetanic"]) == 10
    assert {s.algorithm for s in by_reading["frequent_rebirth"]} == {"rtd3", "atrtd3"}
    paper_like = by_reading["paper_like"][0].config
    assert paper_like.env.target_mode == "per_episode" and paper_like.env.terminate_on_success is False
    assert by_reading["sham_tetanic"][0].config.agent.tetanic_selection == "random"
    assert all(s.compressed and s.config.eval_every == 50 and s.config.episodes == 1500 for s in specs)
    assert all(s.directory == Path("data/studies") / s.study / "study" / f"group{s.group}" for s in specs)
    assert len(study_specs(["base"], seeds=[3, 4])) == 8
    with pytest.raises(ValueError, match=r"unknown reading\(s\) \['nope'\]"):
        study_specs(["nope"])


def test_added_fields_at_their_former_value_keep_the_committed_runs_hash():
    manifests = sorted((REPO / "data" / "runs").rglob("*.manifest.json"))
    assert len(manifests) >= 32
    for path in manifests:
        manifest = json.loads(path.read_text())
        assert config_hash(resolve_config(manifest["profile"])) == manifest["config_hash"], path
    quick = resolve_config("quick")
    assert config_hash(replace(quick, eval_every=5)) != config_hash(quick)
    assert config_hash(replace(quick, env=replace(quick.env, terminate_on_success=False))) != config_hash(quick)


def test_every_run_of_the_trained_readings_is_committed_and_complete():
    """So that replicate regenerate (the Quick start's main job) trains nothing."""
    from replication.experiments.readings import TRAINED_READINGS
    from replication.experiments.store import run_state

    specs = study_specs(TRAINED_READINGS, output=REPO / "data" / "studies")
    assert len(specs) >= 80 and "base" in TRAINED_READINGS
    missing = [s.name for s in specs if run_state(s) != "complete"]
    assert not missing, f"{len(missing)} runs of the trained readings are not complete, e.g. {missing[:3]}"


def test_atrtd3_with_both_mechanisms_off_is_rtd3_byte_for_byte():
    """The committed controls: ATRTD3's only difference from RTD3 is its two mechanisms (and their own
    random stream, which nothing else draws from)."""
    for group in range(1, 11):
        control = REPO / f"data/studies/no_plasticity/study/group{group}/atrtd3.csv.xz"
        rtd3 = REPO / f"data/studies/base/study/group{group}/rtd3.csv.xz"
        assert lzma.decompress(control.read_bytes()) == lzma.decompress(rtd3.read_bytes()), group


def test_the_pilot_varies_the_paper_like_task_on_its_own_seeds_and_the_peer_trains_with_its_reward(tmp_path):
    paper_like = resolve_config("study", READINGS["paper_like"].overrides)
    specs = reading_specs(PILOT, output=tmp_path)
    assert {s.algorithm for s in specs} == {"td3"} and len(specs) == len(PILOT) * len(PILOT_SEEDS)
    for spec in specs:
        assert spec.config.env == paper_like.env and spec.config.episodes == PILOT_EPISODES
        assert spec.group in SEED_BLOCKS["pilot"]
        assert spec.path(".csv") == tmp_path / spec.study / "study" / f"group{spec.group}" / "td3.csv.xz"
    assert resolve_config("study", PILOT["td3_256"].overrides).agent.hidden_sizes == (256, 256)
    blocks = list(SEED_BLOCKS.values())  # no seed serves two kinds of experiment
    assert all(set(a).isdisjoint(b) for i, a in enumerate(blocks) for b in blocks[i + 1 :])
    assert all(seed in SEED_BLOCKS["readings"] for r in READINGS.values() for seed in r.seed_list)
    (peer,) = {s.study for s in peer_specs(list(PILOT_PEER), None, tmp_path, PILOT)}
    assert not resolve_config("study", PILOT[peer].overrides).agent.reward_rewrite  # SB3 has no rewrite
    with pytest.raises(ValueError, match=r"unknown pilot setting\(s\) \['nope'\]"):
        reading_specs(PILOT, ["nope"], kind="pilot setting")
    from replication.cli import main

    assert main(["pilot", "--seeds", "101", "--output", str(tmp_path)]) == 2  # a count: seeds 1…101, refused
    assert not list(tmp_path.rglob("*.csv*"))


def test_every_pilot_run_is_committed_and_complete_with_its_config_and_a_commit_in_the_history():
    """The pilot notebook reads them all; each manifest records the config it trained and a commit of ours."""
    import json
    import subprocess

    from replication.experiments.store import run_state

    root = REPO / "data" / "pilot"
    ours = reading_specs(PILOT, output=root)
    peer = peer_specs(list(PILOT_PEER), None, root, PILOT)
    assert len(ours) == len(PILOT) * len(PILOT_SEEDS) and len(peer) == len(PILOT_SEEDS)
    assert [s.name for s in ours if run_state(s) != "complete"] == []
    for spec in ours:
        manifest = json.loads(spec.path(".manifest.json").read_text())
        assert manifest["config_hash"] == config_hash(spec.config)
        assert manifest["config"]["agent"]["hidden_sizes"] == list(spec.config.agent.hidden_sizes)
        for session in manifest["sessions"]:
            known = subprocess.run(["git", "cat-file", "-e", f"{session['git_commit']}^{{commit}}"], cwd=REPO)
            assert known.returncode == 0, f"{spec.name}: commit {session['git_commit']} is not in the history"
    for spec in peer:
        manifest = json.loads(spec.path(".manifest.json").read_text())
        assert manifest["status"] == "complete" and manifest["config"]["agent"]["reward_rewrite"] is False


KNOWN_LOST_COMMITS = {"7ec8dbc": ("data/studies/base/study", 40)}
"""Commits that committed manifests name but the history lacks (a session's commit rewritten before
it landed): the readings study's base runs of seeds 1–20 resumed at 7ec8dbc. Their logs are
unaffected (tested by the study's byte-identical reruns); listed here so that no new one appears."""


def test_every_committed_manifest_names_commits_in_the_history_but_the_known_lost_one():
    import json
    import subprocess
    from collections import Counter

    manifests = subprocess.run(
        ["git", "ls-files", "data/*.manifest.json"], cwd=REPO, capture_output=True, text=True, check=True
    ).stdout.split()
    named: dict[str, set[str]] = {}
    for path in manifests:
        manifest = json.loads((REPO / path).read_text())
        sessions = [s.get("git_commit") for s in manifest.get("sessions", [])]
        for commit in {manifest.get("git_commit"), *sessions} - {None}:
            named.setdefault(commit, set()).add(path)
    check = subprocess.run(
        ["git", "cat-file", "--batch-check"], cwd=REPO, input="\n".join(named) + "\n", capture_output=True, text=True
    ).stdout.splitlines()
    lost = [line.split()[0] for line in check if line.endswith("missing")]
    found = Counter()
    for commit in lost:
        for path in named[commit]:
            found[commit[:7], path.split("/group")[0]] += 1
    assert dict(found) == {(c, where): n for c, (where, n) in KNOWN_LOST_COMMITS.items()}
    assert len(manifests) > 600


def test_a_reading_borrows_base_runs_only_of_algorithms_that_use_none_of_its_fields():
    from replication.experiments.readings import Reading

    assert [a for a in ALGORITHM_NAMES if READINGS["no_tetanic"].borrows(a)] == ["ddpg", "td3", "rtd3"]
    assert [a for a in ALGORITHM_NAMES if READINGS["frequent_rebirth"].borrows(a)] == ["ddpg", "td3"]  # rebirth
    assert not any(READINGS["no_rewrite"].borrows(a) for a in ALGORITHM_NAMES)  # every algorithm trains on it
    wider = Reading({"agent.hidden_sizes": [32, 32]}, "a narrower network for ATRTD3 only", algorithms=("atrtd3",))
    assert not any(wider.borrows(a) for a in ALGORITHM_NAMES)  # a network size changes what each one is
    assert not READINGS["base"].borrows("td3") and not READINGS["paper_like"].borrows("td3")


def test_the_diagnosis_arms_are_the_committed_atrtd3_runs_up_to_one_mechanism():
    """The full arm is the committed confirmatory run (its config hash: the diagnostics log changes no
    result), each other arm that run with one constant of Alg. 1, Alg. 2 or the rebirth set to off."""
    from replication.experiments.diagnosis import DIAGNOSIS_ARMS, diagnosis_specs

    specs = diagnosis_specs(REPO / "data/confirmatory/preregistration.yaml", seeds=[301, 305], output=Path("d"))
    assert [s.name for s in specs[:2]] == ["full/study/group301/atrtd3", "full/study/group305/atrtd3"]
    assert len(specs) == 2 * len(DIAGNOSIS_ARMS)
    by_arm = {(s.study, s.group): s for s in specs}
    committed = json.loads((REPO / "data/confirmatory/comparison/study/group301/atrtd3.manifest.json").read_text())
    assert config_hash(by_arm["full", 301].config) == committed["config_hash"]
    assert by_arm["full", 301].config.diagnostics_every > 0
    full = by_arm["full", 301].config.agent
    assert by_arm["no_tetanic", 301].config.agent == replace(full, tetanic_kappa=0.0)
    assert by_arm["no_amnesia", 301].config.agent == replace(full, amnesia_threshold=0.0)
    assert by_arm["no_rebirth", 301].config.agent == replace(full, rebirth_threshold=0.0)
    assert by_arm["no_rebirth", 301].path(".csv") == Path("d/no_rebirth/study/group301/atrtd3.csv.xz")
    with pytest.raises(ValueError, match=r"seeds \[999\] are not the confirmatory study's"):
        diagnosis_specs(REPO / "data/confirmatory/preregistration.yaml", seeds=[999])


def test_the_third_diagnosis_retrains_the_deciding_study_s_own_atrtd3_runs():
    """``replicate diagnose --study third``: the deciding study's first four seeds, the full arm only,
    each the study's ATRTD3 run (its config hash) with the diagnostics log, under data/diagnosis_third."""
    from replication.experiments.diagnosis import DIAGNOSES, diagnosis_specs
    from replication.experiments.preregistration import confirmatory_specs, load_preregistration

    third = DIAGNOSES["third"]
    plan = load_preregistration(REPO / third.preregistration)
    first_look = confirmatory_specs(plan, ["comparison"], {"log_format": "compact"}, look=1)
    study = {s.group: s for s in first_look if s.algorithm == "atrtd3"}
    assert third.groups == sorted(study)[:4] and third.arms == ("full",)
    specs = diagnosis_specs(REPO / third.preregistration, third.arms, third.groups, third.output)
    assert [s.name for s in specs] == [f"full/study/group{g}/atrtd3" for g in third.groups]
    for spec in specs:
        assert config_hash(spec.config) == config_hash(study[spec.group].config)
        assert spec.config.diagnostics_every > 0 == study[spec.group].config.diagnostics_every
        assert spec.path(".csv") == Path(f"data/diagnosis_third/full/study/group{spec.group}/atrtd3.csv.xz")
