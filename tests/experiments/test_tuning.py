"""Equal-budget tuning (issue 19): tuning seeds apart from every reported seed, a reproducible search
that a killed run resumes to the same trials, the endpoint it maximises."""

from pathlib import Path

import pytest

from replication.experiments.batch import train_batch
from replication.experiments.profiles import resolve_config
from replication.experiments.readings import PILOT, Reading
from replication.experiments.seeds import SEED_BLOCKS
from replication.experiments.store import run_state
from replication.experiments.tuning import (
    SEARCH_SPACES,
    TUNING_SEEDS,
    TUNING_SETTING,
    Param,
    best_constants,
    budget_table,
    check_tuning_seeds,
    objective_value,
    trial_specs,
    trials_table,
    tune,
)

TINY = {
    "tiny": Reading(
        {
            "episodes": 8,
            "eval_every": 0,
            "agent.hidden_sizes": [8, 8],
            "agent.batch_size": 16,
            "agent.warmup_steps": 60,
            "env.terminate_on_success": False,
        },
        "a few episodes of small networks",
    )
}


def _train(specs):
    train_batch(specs)  # in this process: no worker to start per trial


def _history(study):
    return [(t.number, t.state.name, t.params, t.value) for t in study.trials]


def test_every_algorithm_gets_a_search_space_of_real_fields_and_the_seeds_are_apart():
    assert set(SEARCH_SPACES) == {"ddpg", "td3", "rtd3", "atrtd3"}
    for algorithm, space in SEARCH_SPACES.items():
        middle = {name: (p.low + p.high) / 2 if not p.integer else int(p.low) for name, p in space.items()}
        resolve_config("study", middle)  # every field exists and accepts its range
        assert SEARCH_SPACES["td3"].keys() <= space.keys() or algorithm == "atrtd3"
    assert {"agent.tetanic_top_t", "agent.tetanic_kappa", "agent.amnesia_threshold", "agent.amnesia_k"} <= set(
        SEARCH_SPACES["atrtd3"]
    )
    assert TUNING_SETTING in PILOT and all(s in SEED_BLOCKS["tuning"] for s in TUNING_SEEDS)
    assert check_tuning_seeds([201, 250]) == [201, 250]
    for bad, message in (([1], "must lie in 201–300"), ([101], "must lie in 201–300"), ([201, 201], "distinct")):
        with pytest.raises(ValueError, match=message):
            check_tuning_seeds(bad)
    with pytest.raises(ValueError, match="low < high"):
        Param(1.0, 1.0)
    with pytest.raises(ValueError, match="log-uniform range needs low > 0"):
        Param(0.0, 1.0, log=True)


def test_a_trial_trains_its_algorithm_with_the_suggested_settings_and_scores_the_late_window(tmp_path):
    specs = trial_specs("atrtd3", "tiny", {"agent.tetanic_kappa": 0.25}, 3, [201, 202], tmp_path, TINY)
    assert [s.group for s in specs] == [201, 202] and {s.algorithm for s in specs} == {"atrtd3"}
    assert specs[0].config.agent.tetanic_kappa == 0.25 and specs[0].config.episodes == 8
    assert specs[0].directory == tmp_path / "atrtd3" / "trial003" / "tiny" / "study" / "group201"
    _train(specs)
    from replication.experiments.runs import read_log

    last = [read_log(s.path(".csv"))["success"].iloc[-1:].mean() for s in specs]  # 10% of 8 episodes: the last one
    assert objective_value(specs) == pytest.approx(sum(last) / 2)


@pytest.mark.slow
def test_a_search_is_reproducible_and_a_killed_one_resumes_to_the_same_trials(tmp_path):
    whole = tune("td3", "tiny", 3, [201], tmp_path / "whole", _train, settings=TINY)
    assert [t.state.name for t in whole.trials] == ["COMPLETE"] * 3
    assert len({tuple(sorted(t.params.items())) for t in whole.trials}) == 3

    calls = []

    def killed_in_the_second_trial(specs):
        calls.append(specs)
        if len(calls) == 2:
            raise KeyboardInterrupt  # as a kill: the trial stays RUNNING in the database
        _train(specs)

    with pytest.raises(KeyboardInterrupt):
        tune("td3", "tiny", 3, [201], tmp_path / "killed", killed_in_the_second_trial, settings=TINY)
    assert run_state(calls[1][0]) == "missing"
    resumed = tune("td3", "tiny", 3, [201], tmp_path / "killed", _train, settings=TINY)
    assert _history(resumed) == _history(whole)
    trials = trials_table(tmp_path / "whole" / "tuning.sqlite3", "tiny")
    assert list(trials.index) == [("td3", 0), ("td3", 1), ("td3", 2)] and set(trials["state"]) == {"COMPLETE"}
    assert trials["value"].tolist() == [t.value for t in whole.trials]
    budget = budget_table(trials, 8, "tiny", TINY).loc["td3"]
    assert budget["complete trials"] == 3 and budget["episodes per run"] == 8
    assert budget["best value"] == max(t.value for t in whole.trials)
    with pytest.raises(ValueError, match="began with other seeds"):
        tune("td3", "tiny", 4, [202], tmp_path / "killed", _train, settings=TINY)
    with pytest.raises(ValueError, match="unknown pilot setting 'nope'"):
        tune("td3", "nope", 1, [201], tmp_path, _train, settings=TINY)


def test_best_constants_are_each_algorithms_best_complete_trial_in_python_types():
    import pandas as pd

    rows = [
        ("td3", 0, "COMPLETE", 0.3, {"agent.actor_lr": 1e-3, "agent.critic_lr": 2e-3, "agent.exploration_noise": 0.1}),
        ("td3", 1, "COMPLETE", 0.5, {"agent.actor_lr": 4e-4, "agent.critic_lr": 5e-4, "agent.exploration_noise": 0.2}),
        ("td3", 2, "RUNNING", None, {"agent.actor_lr": 9e-4, "agent.critic_lr": 9e-4, "agent.exploration_noise": 0.3}),
        ("td3", 3, "COMPLETE", 0.5, {"agent.actor_lr": 7e-4, "agent.critic_lr": 7e-4, "agent.exploration_noise": 0.3}),
        (
            "atrtd3",
            0,
            "COMPLETE",
            0.1,
            {
                "agent.tetanic_top_t": 12.0,
                "agent.tetanic_kappa": 0.5,
                "agent.amnesia_threshold": 1e-3,
                "agent.amnesia_k": 0.01,
                "agent.rebirth_threshold": 0.2,
            },
        ),
        ("ddpg", 0, "RUNNING", None, {"agent.actor_lr": 1e-3}),
    ]
    trials = pd.DataFrame(
        [{"algorithm": a, "trial": n, "state": state, "value": v, **p} for a, n, state, v, p in rows]
    ).set_index(["algorithm", "trial"])
    best = best_constants(trials)
    assert set(best) == {"td3", "atrtd3"}  # DDPG has no complete trial yet
    assert best["td3"] == {"agent.actor_lr": 4e-4, "agent.critic_lr": 5e-4, "agent.exploration_noise": 0.2}
    assert best["atrtd3"]["agent.tetanic_top_t"] == 12 and type(best["atrtd3"]["agent.tetanic_top_t"]) is int


def test_named_constants_apply_per_algorithm_and_set_applies_on_top(monkeypatch, tmp_path):
    from replication.cli.parser import build_parser, parse
    from replication.experiments import constants, readings

    tuned = {"td3": {"agent.actor_lr": 0.000123, "agent.tetanic_top_t": 7}}
    monkeypatch.setitem(constants.CONSTANTS, "tuned", tuned)
    assert constants.constant_overrides("tuned", "td3") == {"agent.actor_lr": 0.000123, "agent.tetanic_top_t": 7}
    assert constants.constant_overrides("defaults", "td3") == {}
    with pytest.raises(ValueError, match="unknown constants 'best'"):
        constants.constant_overrides("best", "td3")
    with pytest.raises(ValueError, match="no tuned constants for 'ddpg'"):
        constants.constant_overrides("tuned", "ddpg")
    table = {"r": Reading({"episodes": 9}, "two algorithms, tuned", 2, ("ddpg", "td3"), 111, "tuned")}
    with pytest.raises(ValueError, match="no tuned constants for 'ddpg'"):
        readings.reading_specs(table)
    tuned["ddpg"] = {}
    specs = readings.reading_specs(table, output=tmp_path)
    td3 = [s for s in specs if s.algorithm == "td3"]
    assert [s.group for s in td3] == [111, 112] and td3[0].config.episodes == 9
    assert td3[0].config.agent.actor_lr == 0.000123 and td3[0].config.agent.tetanic_top_t == 7
    default = resolve_config("study")
    ddpg = next(s for s in specs if s.algorithm == "ddpg")
    assert ddpg.config.agent == resolve_config("study", {"episodes": 9}).agent == default.agent
    argv = ["grid", "--algorithms", "ddpg", "td3", "--constants", "tuned", "--set", "agent.actor_lr=0.5"]
    command, given = parse(build_parser(), [*argv, "--output", str(tmp_path)])
    specs = command.options(**given).specs([1], ["ddpg", "td3"])
    assert [s.config.agent.actor_lr for s in specs] == [0.5, 0.5]  # --set wins over the constants
    assert specs[1].config.agent.tetanic_top_t == 7 and specs[0].config.agent.tetanic_top_t != 7


def test_the_held_out_comparison_uses_seeds_no_trial_or_pilot_run_saw():
    from replication.experiments.readings import HELD_OUT, HELD_OUT_SEEDS, PILOT_SEEDS

    assert len(HELD_OUT_SEEDS) >= 20 and all(s in SEED_BLOCKS["pilot"] for s in HELD_OUT_SEEDS)
    assert not set(HELD_OUT_SEEDS) & set(PILOT_SEEDS)
    assert {r.constants for r in HELD_OUT.values()} == {"tuned", "defaults"}
    for reading in HELD_OUT.values():
        assert reading.seed_list == list(HELD_OUT_SEEDS) and reading.overrides == PILOT[TUNING_SETTING].overrides


def test_replicate_held_out_trains_the_named_algorithms_on_the_held_out_seeds(monkeypatch, tmp_path):
    from replication import cli
    from replication.experiments import commands

    seen = []
    monkeypatch.setattr(commands, "_study", lambda specs, options, output: seen.append(specs) or 0)
    argv = ["held-out", "--settings", "defaults", "--algorithms", "td3", "ddpg", "--output", str(tmp_path)]
    assert cli.main(argv) == 0
    (specs,) = seen
    assert {s.algorithm for s in specs} == {"td3", "ddpg"} and len(specs) == 40
    assert sorted({s.group for s in specs}) == list(range(111, 131)) and {s.study for s in specs} == {"defaults"}
    assert cli.main([*argv[:-2], "--seeds", "5", "--output", str(tmp_path)]) == 2  # seeds 1-5: not the pilot's block
    assert cli.main([*argv, "--set", "log_format=compact", "--set", "agent.actor_lr=0.001"]) == 0
    assert {s.config.log_format for s in seen[-1]} == {"compact"}
    assert {s.config.agent.actor_lr for s in seen[-1]} == {0.001}  # --set applies after the constants


def test_the_committed_search_gave_every_algorithm_the_same_budget_and_tuned_is_its_best():
    """data/tuning: every algorithm has TUNING_TRIALS complete trials on the same seeds and no trial
    left running; constants.TUNED holds exactly each search's best trial; every trial's runs are
    committed, complete, and score the value the database holds."""
    from pathlib import Path

    from replication.experiments.constants import TUNED
    from replication.experiments.tuning import TUNING_TRIALS, best_constants, open_study

    root = Path(__file__).resolve().parents[2] / "data" / "tuning"
    trials = trials_table(root / "tuning.sqlite3")
    assert set(trials["state"]) == {"COMPLETE"}
    counts = trials.groupby(level="algorithm").size()
    assert counts.to_dict() == {a: TUNING_TRIALS for a in ("ddpg", "td3", "rtd3", "atrtd3")}
    assert TUNED == best_constants(trials)
    for algorithm in counts.index:
        study = open_study(root / "tuning.sqlite3", algorithm)
        assert study.user_attrs["seeds"] == list(TUNING_SEEDS)
        for trial in study.trials:
            specs = trial_specs(algorithm, TUNING_SETTING, trial.params, trial.number, list(TUNING_SEEDS), root)
            assert all(run_state(spec) == "complete" for spec in specs)
            assert objective_value(specs) == trial.value


def test_the_tuned_constants_file_is_generated_from_the_committed_database_and_read_exactly(tmp_path):
    """replication/experiments/tuned.json is what ``replicate tune --export`` writes from the committed
    database, byte for byte; the first round's is constants.TUNED, float for float."""
    from pathlib import Path

    from replication.cli import main
    from replication.experiments.constants import TUNED, TUNED_FILE, read_tuned
    from replication.experiments.tuning import tuned_constants

    root = Path(__file__).resolve().parents[2] / "data" / "tuning"
    written = tmp_path / "tuned.json"
    assert main(["tune", "--export", str(written), "--output", str(root)]) == 0
    assert written.read_bytes() == TUNED_FILE.read_bytes()
    assert read_tuned(written) == tuned_constants(root / "tuning.sqlite3") and read_tuned()["first"] == TUNED
    assert all(type(v) in (int, float) for values in TUNED.values() for v in values.values())


def test_the_second_round_starts_at_the_first_rounds_best_and_atrtd3_searches_on_td3s_best(tmp_path):
    from replication.experiments.tuning import SECOND, Round, study_name

    assert SECOND.seeds == (203, 204, 205, 206) and SECOND.trials == 12
    assert not set(SECOND.seeds) & set(TUNING_SEEDS) and SECOND.base_from == {"atrtd3": "td3"}
    for algorithm, first in SECOND.first.items():  # trial 0 lies in its own space
        space = SECOND.spaces[algorithm]
        assert set(first) == set(space) and all(space[n].low <= v <= space[n].high for n, v in first.items())
    tiny = Round("again", "tiny", (201,), 2, SECOND.spaces, SECOND.first, SECOND.base_from)
    with pytest.raises(
        ValueError,
        match=r"atrtd3's again round trains on it\); run first: replicate tune --algorithm td3 --round again",
    ):
        tune("atrtd3", "tiny", 2, [201], tmp_path, _train, settings=TINY, tuning_round=tiny)
    with pytest.raises(ValueError, match="the again round searches"):
        tune("ddpg", "tiny", 2, [201], tmp_path, _train, settings=TINY, tuning_round=tiny)

    td3 = tune("td3", "tiny", 2, [201], tmp_path, _train, settings=TINY, tuning_round=tiny)
    assert td3.study_name == study_name("td3", "tiny", tiny) == "tiny/td3/again"
    assert td3.trials[0].params == pytest.approx(SECOND.first["td3"])
    best = max(td3.trials, key=lambda t: (t.value, -t.number)).params

    trained = []
    atrtd3 = tune("atrtd3", "tiny", 2, [201], tmp_path, lambda s: (trained.append(s), _train(s)), settings=TINY,
                  tuning_round=tiny)  # fmt: skip
    assert atrtd3.trials[0].params == pytest.approx(SECOND.first["atrtd3"])
    assert atrtd3.user_attrs["base"] == pytest.approx(best)
    for specs in trained:
        agent = specs[0].config.agent
        assert (agent.actor_lr, agent.critic_lr, agent.exploration_noise) == pytest.approx(
            (best["agent.actor_lr"], best["agent.critic_lr"], best["agent.exploration_noise"])
        )
        assert specs[0].directory.parts[-6:-3] == ("again", "atrtd3", f"trial{trained.index(specs):03d}")
    assert trained[0][0].config.agent.tetanic_top_t == SECOND.first["atrtd3"]["agent.tetanic_top_t"]


def test_the_third_round_searches_both_algorithms_alike_on_the_base_where_td3_learns(tmp_path):
    """Issue 42: TD3's learning rates and noise, and ATRTD3's four constants with the same three, in
    the base the base pilot accepted (by the committed exports), from each one's defaults, on seeds no
    round used, scored by the late share less collapses."""
    from pathlib import Path

    from replication.domain.agents.config import AgentConfig
    from replication.experiments.tuning import FIRST, LESS_COLLAPSES, ROUNDS, SECOND, THIRD, setting_of
    from replication.publish.base_pilot import read_base_pilot

    tables = Path(__file__).resolve().parents[2] / "data" / "tables"
    assert f"**The deciding study's base is `{THIRD.setting}`**" in read_base_pilot(tables / "base_pilot_endpoints.csv")

    assert ROUNDS["third"] is THIRD and THIRD.setting == "td3_256_scaled" and THIRD.objective == LESS_COLLAPSES
    assert set(THIRD.spaces) == {"td3", "atrtd3"} and not THIRD.base_from
    td3, atrtd3 = THIRD.spaces["td3"], THIRD.spaces["atrtd3"]
    assert atrtd3.keys() == td3.keys() | {
        f"agent.{n}" for n in ("tetanic_top_t", "tetanic_kappa", "amnesia_threshold", "amnesia_k")
    }
    defaults = AgentConfig()
    for name, value in THIRD.first["atrtd3"].items():  # each trial 0 is the agent's defaults, inside its range
        assert (
            value == getattr(defaults, name.removeprefix("agent.")) and atrtd3[name].low <= value <= atrtd3[name].high
        )
    assert THIRD.first["td3"] == {k: v for k, v in THIRD.first["atrtd3"].items() if k in td3}
    earlier = {*FIRST.seeds, *SECOND.seeds}
    assert len(THIRD.seeds) == 3 and not earlier & set(THIRD.seeds) and check_tuning_seeds(list(THIRD.seeds))
    assert setting_of(THIRD) == "td3_256_scaled" and setting_of(SECOND) == TUNING_SETTING == setting_of(FIRST)
    with pytest.raises(ValueError, match="the third round searches in 'td3_256_scaled', got --setting td3_64"):
        tune("td3", "td3_64_scaled", 1, list(THIRD.seeds), tmp_path, _train, tuning_round=THIRD)


def test_the_late_share_less_collapses_takes_a_third_of_a_point_for_one_collapsed_seed_of_three(tmp_path):
    import numpy as np

    from replication.experiments.runs import LOG_COLUMNS
    from replication.experiments.tuning import ENDPOINT, LESS_COLLAPSES

    class Spec:
        def __init__(self, success):
            self.file = tmp_path / f"run{len(list(tmp_path.iterdir()))}.csv"
            frame = {c: np.zeros(len(success)) for c in LOG_COLUMNS}
            frame["episode"], frame["success"] = np.arange(1, len(success) + 1), success
            import pandas as pd

            pd.DataFrame(frame)[list(LOG_COLUMNS)].to_csv(self.file, index=False)

        def path(self, suffix):
            return self.file

    held = np.r_[np.zeros(1000), np.ones(1000)]  # learns and keeps it: late share 1, no collapse
    fell = np.r_[np.ones(1500), np.zeros(500)]  # learns at once, then falls: late share 0, collapsed
    specs = [Spec(held), Spec(held), Spec(fell)]
    assert objective_value(specs) == pytest.approx(2 / 3)
    assert objective_value(specs, objective=ENDPOINT) == pytest.approx(2 / 3)
    assert objective_value(specs, objective=LESS_COLLAPSES) == pytest.approx(2 / 3 - 1 / 3)
    with pytest.raises(ValueError, match="unknown objective 'best seed'"):
        objective_value(specs, objective="best seed")


def test_the_export_reads_a_round_declared_on_its_own_base_in_that_base(monkeypatch):
    """tuned.json takes a round's best from the setting it searched: the third round's from
    td3_256_scaled, the second's from the tuning setting."""
    from replication.experiments import tuning

    asked = []
    monkeypatch.setattr(tuning, "trials_table", lambda storage, setting: None)
    monkeypatch.setattr(tuning, "best_constants", lambda trials: {})
    monkeypatch.setattr(tuning, "_budget_spent", lambda storage, a, setting, r: asked.append((r.name, setting)) or True)
    monkeypatch.setattr(tuning, "round_best", lambda storage, a, setting, r: {"setting": setting})
    rounds = tuning.tuned_constants(Path("unused.sqlite3"))
    assert rounds["third"] == {a: {"setting": "td3_256_scaled"} for a in tuning.THIRD.spaces}
    assert rounds["second"] == {a: {"setting": tuning.TUNING_SETTING} for a in tuning.SECOND.spaces}
    assert {setting for name, setting in asked if name == "third"} == {"td3_256_scaled"}


def test_the_third_rounds_winners_are_re_evaluated_on_seeds_nothing_else_used(monkeypatch, tmp_path):
    """Issue 42 item 2, declared before the searches end: TD3 and ATRTD3 at their third-round best and
    at their defaults on 145–150, on the deciding base; refused, naming the commands, until exported."""
    from replication import cli
    from replication.experiments import commands, constants
    from replication.experiments.calibration import CALIBRATION_SEEDS
    from replication.experiments.readings import (
        BASE_PILOT_SEEDS,
        DECIDING_BASE,
        HELD_OUT_SEEDS,
        THIRD_HELD_OUT,
        THIRD_HELD_OUT_SEEDS,
    )
    from replication.experiments.seeds import SEED_BLOCKS
    from replication.experiments.tuning import ROUNDS, THIRD

    assert THIRD.setting == DECIDING_BASE and THIRD_HELD_OUT_SEEDS == tuple(range(145, 151))
    used = {*BASE_PILOT_SEEDS, *HELD_OUT_SEEDS, *CALIBRATION_SEEDS, *(s for r in ROUNDS.values() for s in r.seeds)}
    assert set(THIRD_HELD_OUT_SEEDS) <= set(SEED_BLOCKS["pilot"]) and not used & set(THIRD_HELD_OUT_SEEDS)
    assert {r.constants for r in THIRD_HELD_OUT.values()} == {"third_round", "defaults"}
    argv = ["held-out", "--round", "third", "--output", str(tmp_path)]
    monkeypatch.setitem(constants.CONSTANTS, "third_round", {})  # before the round's export
    assert cli.main(argv) == 2  # no third-round constants yet
    seen = []
    monkeypatch.setattr(commands, "_study", lambda specs, options, output: seen.append((specs, output)) or 0)
    best = {"td3": {"agent.actor_lr": 0.0007}, "atrtd3": {"agent.actor_lr": 0.0002, "agent.tetanic_kappa": 0.3}}
    monkeypatch.setitem(constants.CONSTANTS, "third_round", best)
    assert cli.main(["held-out", "--round", "third", "--jobs", "1"]) == 0
    (specs, output) = seen[-1]
    assert output == "data/held_out_third" and {s.study for s in specs} == {"third_tuned", "third_defaults"}
    assert sorted({s.group for s in specs}) == list(THIRD_HELD_OUT_SEEDS) and len(specs) == 2 * 2 * 6
    tuned = {s.algorithm: s.config.agent for s in specs if s.study == "third_tuned"}
    assert tuned["td3"].actor_lr == 0.0007 and tuned["atrtd3"].tetanic_kappa == 0.3
    assert all(s.config.agent.normalize_critic_actions and s.config.agent.hidden_sizes == (256, 256) for s in specs)
    assert cli.main(["held-out", "--round", "third", "--algorithms", "td3", "--jobs", "1"]) == 0
    assert {s.algorithm for s in seen[-1][0]} == {"td3"}


def test_the_deciding_study_keeps_each_best_unless_its_defaults_score_higher_on_the_held_out_seeds(
    monkeypatch, tmp_path
):
    """Issue 42 item 2's rule: TD3 and ATRTD3 each keep their third-round best, unless their defaults
    score higher on the held-out seeds (a tie keeps the best); refused until every run is complete."""
    import json

    from replication import cli
    from replication.experiments import constants, tuning
    from replication.experiments.readings import THIRD_HELD_OUT, reading_specs

    best = {"td3": {"agent.actor_lr": 0.0007}, "atrtd3": {"agent.actor_lr": 0.0002, "agent.tetanic_kappa": 0.3}}
    monkeypatch.setitem(constants.CONSTANTS, "third_round", best)
    specs = reading_specs(THIRD_HELD_OUT, None, None, tmp_path, "held-out setting")
    with pytest.raises(ValueError, match=r"not complete under .*6 of 6 td3 runs of third_tuned missing"):
        tuning.held_out_choice(tmp_path)
    for spec in specs:
        spec.directory.mkdir(parents=True, exist_ok=True)
        spec.path(".manifest.json").write_text(json.dumps({"status": "complete"}))
    scores = {("third_tuned", "td3"): 0.80, ("third_defaults", "td3"): 0.85, ("third_tuned", "atrtd3"): 0.7}
    scores[("third_defaults", "atrtd3")] = 0.7  # a tie keeps the best
    monkeypatch.setattr(tuning, "objective_value", lambda runs, objective: scores[(runs[0].study, runs[0].algorithm)])
    choice = tuning.held_out_choice(tmp_path)
    assert choice["td3"] == {"scores": {"third_round": 0.80, "defaults": 0.85}, "kept": "defaults", "constants": {}}
    assert choice["atrtd3"]["kept"] == "third_round" and choice["atrtd3"]["constants"] == best["atrtd3"]
    written = tmp_path / "deciding.json"
    assert cli.main(["held-out", "--round", "third", "--output", str(tmp_path), "--export", str(written)]) == 0
    assert constants._deciding(written) == {"td3": {}, "atrtd3": best["atrtd3"]}
    assert constants._deciding(written, "kept") == {"td3": "defaults", "atrtd3": "third_round"}
    assert cli.main(["held-out", "--export", str(written)]) == 2  # the first round has no such choice


def test_a_best_that_is_its_defaults_trains_once_and_stands_for_both_in_the_held_out_rule(monkeypatch, tmp_path):
    """TD3's third-round best may be its trial 0, the reference values, which are its defaults: the
    held-out comparison then trains its six runs once, and the rule reads them for both."""
    import json

    from replication import cli
    from replication.experiments import commands, constants, tuning
    from replication.experiments.readings import THIRD_HELD_OUT, distinct_runs, reading_specs, stand_in

    reference = {"agent.actor_lr": 3e-4, "agent.critic_lr": 3e-4, "agent.exploration_noise": 0.1}
    best = {"td3": reference, "atrtd3": {"agent.tetanic_kappa": 0.3}}
    monkeypatch.setitem(constants.CONSTANTS, "third_round", best)
    every = reading_specs(THIRD_HELD_OUT, None, None, tmp_path, "held-out setting")
    kept = distinct_runs(every)
    assert len(every) == 24 and len(kept) == 18  # TD3's third_tuned runs are its third_defaults runs
    assert {s.study for s in kept if s.algorithm == "td3"} == {"third_tuned"}
    twin = next(s for s in every if s.study == "third_defaults" and s.algorithm == "td3")
    assert stand_in(twin, every).study == "third_tuned" and stand_in(twin, every).group == twin.group
    seen = []
    monkeypatch.setattr(commands, "_study", lambda specs, options, output: seen.append(specs) or 0)
    assert cli.main(["held-out", "--round", "third", "--output", str(tmp_path), "--jobs", "1"]) == 0
    assert len(seen[-1]) == 18
    narrowed = [
        "held-out",
        "--round",
        "third",
        "--settings",
        "third_defaults",
        "--output",
        str(tmp_path),
        "--jobs",
        "1",
    ]
    assert cli.main(narrowed) == 0  # TD3's defaults train under the name the whole table gives them
    assert {(s.study, s.algorithm) for s in seen[-1]} == {("third_tuned", "td3"), ("third_defaults", "atrtd3")}
    for spec in kept:
        spec.directory.mkdir(parents=True, exist_ok=True)
        spec.path(".manifest.json").write_text(json.dumps({"status": "complete"}))
    read = []
    monkeypatch.setattr(tuning, "objective_value", lambda runs, objective: read.append(runs) or 0.8)
    choice = tuning.held_out_choice(tmp_path)
    assert choice["td3"]["kept"] == "third_round" and choice["td3"]["constants"] == reference
    assert [{s.study for s in runs} for runs in read[:2]] == [{"third_tuned"}, {"third_tuned"}]
