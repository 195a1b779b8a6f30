"""The third round's held-out block on the deciding study's page: how many runs are in until all are,
then each winner's shrinkage and what the deciding study keeps, by the held-out rule."""

import json
import shutil
from pathlib import Path

import optuna
import pytest

from replication.experiments import constants, tuning
from replication.experiments.readings import THIRD_HELD_OUT, reading_specs
from replication.publish import readme
from replication.publish.readme import _held_out_third

COMMITTED = Path(__file__).resolve().parents[2] / "data"


def _searches(storage, values):
    for algorithm, trials in values.items():
        name = tuning.study_name(algorithm, tuning.setting_of(tuning.THIRD), tuning.THIRD)
        study = optuna.create_study(storage=f"sqlite:///{storage}", study_name=name, direction="maximize")
        for value in trials:
            study.add_trial(optuna.trial.create_trial(value=value, params={}, distributions={}))


def test_the_block_counts_the_runs_then_gives_each_winners_shrinkage_and_what_is_kept(monkeypatch, tmp_path):
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    best = {"td3": {"agent.actor_lr": 0.0007}, "atrtd3": {"agent.actor_lr": 0.0002, "agent.tetanic_kappa": 0.3}}
    monkeypatch.setitem(constants.CONSTANTS, "third_round", best)
    root = tmp_path / "data" / "held_out_third"
    (tmp_path / "data" / "tuning").mkdir(parents=True)
    _searches(tmp_path / "data" / "tuning" / "tuning.sqlite3", {"td3": [0.865, 0.908], "atrtd3": [0.769, 0.829]})
    specs = reading_specs(THIRD_HELD_OUT, None, None, root, "held-out setting")
    assert _held_out_third(root).startswith("The held-out re-evaluation has 0 of its 24 runs complete (seeds 145–150")
    for spec in specs:
        spec.directory.mkdir(parents=True, exist_ok=True)
        spec.path(".manifest.json").write_text(json.dumps({"status": "complete"}))
    scores = {("third_tuned", "td3"): 0.70, ("third_defaults", "td3"): 0.85}
    scores |= {("third_tuned", "atrtd3"): 0.75, ("third_defaults", "atrtd3"): 0.6}
    monkeypatch.setattr(tuning, "objective_value", lambda runs, objective: scores[(runs[0].study, runs[0].algorithm)])
    (tmp_path / "data" / "tables").mkdir()
    shutil.copy(COMMITTED / "tables" / "base_pilot_endpoints.csv", tmp_path / "data" / "tables")
    kept = []
    monkeypatch.setattr(readme, "kept_late_mean", lambda root, constants: kept.append(constants) or 0.9)
    text = _held_out_third(root)
    assert kept == ["defaults"]  # TD3's kept constants, whose runs give its level
    assert "At its kept constants TD3's mean late share on these seeds is 0.900. A gain of the deciding" in text
    assert "the paper's late-stage gain of 15.90% would need a late share of 1.04: while TD3 keeps this level" in text
    monkeypatch.setattr(readme, "kept_late_mean", lambda root, constants: 0.8)
    assert "(+0.126) stays below the share's ceiling of 1." in _held_out_third(root)
    assert "| TD3 | 0.908 (1) | 0.700 | +0.208 | 0.865 | 0.850 | its defaults |" in text
    assert "| ATRTD3 | 0.829 (1) | 0.750 | +0.079 | 0.769 | 0.600 | its best |" in text
    assert "so the deciding study keeps its defaults (the TD3 reference's values)." in text
    assert "ATRTD3's best (trial 1) scores at least its defaults on the held-out seeds" in text


@pytest.mark.parametrize("missing", [1, 24])
def test_the_block_reads_nothing_while_a_run_is_missing(monkeypatch, tmp_path, missing):
    best = {"td3": {"agent.actor_lr": 0.0007}, "atrtd3": {"agent.tetanic_kappa": 0.3}}
    monkeypatch.setitem(constants.CONSTANTS, "third_round", best)
    specs = reading_specs(THIRD_HELD_OUT, None, None, tmp_path, "held-out setting")
    for spec in specs[missing:]:
        spec.directory.mkdir(parents=True, exist_ok=True)
        spec.path(".manifest.json").write_text(json.dumps({"status": "complete"}))
    assert f"has {24 - missing} of its 24 runs complete" in _held_out_third(tmp_path)
