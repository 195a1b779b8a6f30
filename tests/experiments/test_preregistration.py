"""The pre-registration (issue 22): every decision is in the file, checked against the package before
any run; the arms it names train what it says; the committed one is what its power analysis asks for."""

import subprocess
from pathlib import Path

import pytest
import yaml

from replication.experiments.constants import TUNED
from replication.experiments.preregistration import confirmatory_specs, load_preregistration
from replication.experiments.seeds import SEED_BLOCKS
from replication.experiments.store import uncommitted

COMMITTED = Path(__file__).resolve().parents[2] / "data" / "confirmatory" / "preregistration.yaml"
PLAN = yaml.safe_load(COMMITTED.read_text())


def _write(tmp_path, **changes):
    plan = {**PLAN, **changes}
    plan = {k: v for k, v in plan.items() if v is not None}
    path = tmp_path / "preregistration.yaml"
    path.write_text(yaml.safe_dump(plan, sort_keys=False))
    return path


def test_the_committed_plan_loads_with_its_decisions():
    plan = load_preregistration(COMMITTED)
    assert plan.primary == ("atrtd3", "td3") and [e.name for e in plan.endpoints] == ["late_success"]
    assert plan.endpoints[0].higher_is_better and not plan.secondary_endpoints[0].higher_is_better
    assert plan.secondary == (("atrtd3", "rtd3"), ("atrtd3", "ddpg")) and plan.resamples == 10_000
    n = len(plan.seeds)
    assert plan.power["table"][n] >= 0.8 > plan.power["table"][n - 1]  # the smallest seed count that suffices
    assert set(plan.all_seeds) <= set(SEED_BLOCKS["confirmatory"]) and len(set(plan.all_seeds)) == 2 * n


def test_the_arms_train_the_setting_the_constants_and_the_controls_handicap_last():
    plan = load_preregistration(COMMITTED)
    specs = confirmatory_specs(plan, extra={"log_format": "compact"})
    n = len(plan.seeds)
    assert len(specs) == 6 * n and {s.config.log_format for s in specs} == {"compact"}
    by = {(s.directory.parts[-3], s.algorithm, s.group): s.config for s in specs}
    atrtd3, td3 = by["comparison", "atrtd3", 301], by["comparison", "td3", 301]
    assert atrtd3.agent.actor_lr == td3.agent.actor_lr == TUNED["td3"]["agent.actor_lr"]  # ATRTD3 on tuned TD3
    assert atrtd3.agent.tetanic_top_t == TUNED["atrtd3"]["agent.tetanic_top_t"]
    assert atrtd3.episodes == 5000 and atrtd3.env.target_mode == "per_episode" and atrtd3.agent.hidden_sizes == (64, 64)
    handicapped = by["positive_control", "td3", 301]
    assert handicapped.agent.exploration_noise == 0.1 and handicapped.agent.actor_lr == td3.agent.actor_lr
    assert by["negative_control", "td3", 301 + n] == td3  # the same configuration, other seeds
    assert not any(arm == "negative_control" and g < 301 + n for arm, _, g in by)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"alpha": None}, "leaves 'alpha' open"),
        ({"setting": "td3_512"}, "not a pilot setting"),
        ({"constants": "best"}, "constants 'best'"),
        ({"seeds": {"first": 101, "count": 26}}, "outside the confirmatory block 301"),
        ({"seeds": {"first": 301, "count": 20}}, "not the smallest seed count whose power reaches 0.8"),
        ({"primary": ["atrtd3", "ppo"]}, "two different algorithms"),
        ({"endpoints": {"auc": {"smallest_effect": 1, "margin": 1}}}, "endpoint 'auc'"),
        ({"endpoints": {"late_success": {"smallest_effect": 0, "margin": 0.1}}}, "positive smallest effect"),
        ({"alpha": 1.5}, r"alpha must lie in \(0, 1\)"),
        ({"corrections": {"primary": "bonferroni", "secondary": "holm"}}, "corrections.primary 'bonferroni'"),
        (
            {
                "controls": {
                    **PLAN["controls"],
                    "negative_control": {**PLAN["controls"]["negative_control"], "seed_offset": 3},
                }
            },
            "would reuse the comparison's seeds",
        ),
        (
            {"controls": {**PLAN["controls"], "positive_control": {**PLAN["controls"]["positive_control"], "set": []}}},
            "the positive control needs a handicap",
        ),
    ],
)
def test_an_open_or_impossible_decision_is_named_before_any_run(tmp_path, changes, message):
    with pytest.raises(ValueError, match=message):
        load_preregistration(_write(tmp_path, **changes))


TWO_PRIMARIES = {
    "endpoints": {
        "late_success": {"smallest_effect": 0.15, "margin": 0.15},
        "restricted_episodes_to_50": {"smallest_effect": 750, "margin": 750},
    },
    "secondary_endpoints": {"collapsed": {"smallest_effect": 0.2, "margin": 0.2}},
    "seeds": {"first": 301, "count": 42},
    "power": {
        **PLAN["power"],
        "table": {
            40: {"late_success": 0.79, "restricted_episodes_to_50": 0.98},
            42: {"late_success": 0.81, "restricted_episodes_to_50": 0.98},
        },
    },
    "superiority": "one-sided",
    "ties": "rounded",
    "controls": {
        **PLAN["controls"],
        "positive_control": {**PLAN["controls"]["positive_control"], "set": {"agent.actor_lr": 0.001}},
        "negative_control": {**PLAN["controls"]["negative_control"], "seed_offset": 42},
    },
}


def test_a_plan_with_two_primaries_reads_a_power_row_per_endpoint_its_tests_and_a_mapping_handicap(tmp_path):
    plan = load_preregistration(_write(tmp_path, **TWO_PRIMARIES))
    assert [e.name for e in plan.endpoints] == ["late_success", "restricted_episodes_to_50"]
    assert plan.superiority and plan.ties == "rounded" and len(plan.seeds) == 42
    assert plan.power["table"][42] == {"late_success": 0.81, "restricted_episodes_to_50": 0.98}
    assert plan.controls["positive_control"].overrides == {"agent.actor_lr": 0.001}
    assert not plan.secondary_endpoints[0].higher_is_better  # fewer collapses are better
    first = load_preregistration(COMMITTED)
    assert not first.superiority and first.ties == "floating-point"  # what the first plan, silent, did
    assert first.controls["positive_control"].overrides == {"agent.exploration_noise": 0.1}  # its text, read


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"seeds": {"first": 301, "count": 40}}, "not the smallest seed count whose power reaches 0.8"),
        ({"power": {**TWO_PRIMARIES["power"], "table": {42: {"late_success": 0.9}}}}, "names the primaries"),
        ({"superiority": "two-sided"}, "superiority 'two-sided'; expected 'one-sided' or 'none'"),
        ({"ties": "exact"}, r"ties 'exact'; expected one of \['floating-point', 'rounded'\]"),
        (
            {
                "controls": {
                    **TWO_PRIMARIES["controls"],
                    "positive_control": {**PLAN["controls"]["positive_control"], "set": "agent.actor_lr=0.001"},
                }
            },
            "must map fields to values",
        ),
    ],
)
def test_a_two_primary_plan_that_leaves_a_decision_open_is_refused(tmp_path, changes, message):
    with pytest.raises(ValueError, match=message):
        load_preregistration(_write(tmp_path, **{**TWO_PRIMARIES, **changes}))


def _git(repo, *args):
    subprocess.run(
        ["git", "-c", "user.name=t", "-c", "user.email=t@t", *args], cwd=repo, check=True, capture_output=True
    )


def test_uncommitted_names_changed_and_untracked_code_and_an_uncommitted_plan_but_not_outputs(tmp_path):
    repo = tmp_path / "repo"
    (repo / "data").mkdir(parents=True)
    (repo / "code.py").write_text("x = 1\n")
    (repo / "data" / "plan.yaml").write_text("a: 1\n")
    _git(repo, "init", "-q")
    _git(repo, "add", ".")
    _git(repo, "commit", "-q", "-m", "one")
    plan = repo / "data" / "plan.yaml"
    assert uncommitted(repo, [plan]) == []
    (repo / "data" / "run.csv").write_text("outputs do not count\n")
    assert uncommitted(repo, [plan]) == []
    (repo / "code.py").write_text("x = 2\n")
    (repo / "new.py").write_text("")
    plan.write_text("a: 2\n")
    assert uncommitted(repo, [plan]) == ["code.py", "new.py", "data/plan.yaml (changed since the commit)"]
    assert uncommitted(repo, [repo / "data" / "run.csv"]) == ["code.py", "new.py", "data/run.csv (not committed)"]
    with pytest.raises(ValueError, match="git cannot say"):
        uncommitted(tmp_path, [])


SECOND = COMMITTED.parents[1] / "confirmatory_second" / "preregistration.yaml"


def test_the_second_plan_trains_the_second_rounds_constants_or_waits_for_them():
    from replication.experiments.constants import SECOND_ROUND

    plan = load_preregistration(SECOND)
    assert plan.constants == "second_round" and plan.algorithms == ("atrtd3", "td3") and len(plan.seeds) == 42
    if "atrtd3" not in SECOND_ROUND:  # ATRTD3's second round is not complete: the study refuses to start
        with pytest.raises(ValueError, match="no second_round constants for 'atrtd3' yet"):
            confirmatory_specs(plan)
        return
    specs = confirmatory_specs(plan, extra={"log_format": "compact"})
    assert len(specs) == 4 * 42
    by = {(s.directory.parts[-3], s.algorithm, s.group): s.config for s in specs}
    atrtd3, td3 = by["comparison", "atrtd3", 353], by["comparison", "td3", 353]
    assert atrtd3.agent.actor_lr == td3.agent.actor_lr == SECOND_ROUND["td3"]["agent.actor_lr"]
    assert atrtd3.agent.tetanic_top_t == SECOND_ROUND["atrtd3"]["agent.tetanic_top_t"]
    assert by["positive_control", "td3", 353].agent.actor_lr < td3.agent.actor_lr
    assert by["negative_control", "td3", 395] == td3


def test_a_sequential_plan_reads_its_looks_a_power_row_both_ways_and_a_dropped_negative_control(sequential_plan):
    plan = load_preregistration(sequential_plan())
    assert plan.looks is not None and plan.looks.seeds == (14, 21, 28) and plan.looks.alpha_per_primary == 0.0125
    assert plan.dropped == {"negative_control": "it passed in both earlier studies"}
    assert set(plan.controls) == {"positive_control"} and plan.planned_runs == 3 * 28
    assert plan.power["table"][28]["late_success"] == {"superiority": 0.91, "equivalence": 0.83}
    # a sequential plan trains one look at a time, and only when named
    with pytest.raises(ValueError, match=r"group-sequential: name the look to train, one of 1 \(14 seeds per arm\)"):
        confirmatory_specs(plan)
    first = confirmatory_specs(plan, extra={"log_format": "compact"}, look=1)
    assert len(first) == 3 * 14 and sorted({s.group for s in first}) == list(range(437, 451))
    assert {s.directory.parts[-3] for s in first} == {"comparison", "positive_control"}
    assert len(confirmatory_specs(plan, look=3)) == 3 * 28
    with pytest.raises(ValueError, match=r"one of 1 .* got 4"):
        confirmatory_specs(plan, look=4)
    with pytest.raises(ValueError, match="reads its 26 seeds once"):
        confirmatory_specs(load_preregistration(COMMITTED), look=1)


def _with_control(plan: dict, powers: dict, key: str = "positive_control") -> dict:
    """The plan's power table with ``powers`` as the positive control's at 28 seeds."""
    table = {n: dict(row) for n, row in plan["power"]["table"].items()}
    table[28][key] = powers
    return {"power": {**plan["power"], "table": table}}


def test_a_sequential_plans_power_row_may_give_its_positive_controls_both_ways(sequential_plan):
    plan = load_preregistration(sequential_plan(lambda p: _with_control(p, {"at_margin": 0.92, "at_none": 0.91})))
    assert plan.power["table"][28]["positive_control"] == {"at_margin": 0.92, "at_none": 0.91}


@pytest.mark.parametrize(
    "changes, message",
    [
        (lambda p: {"looks": {**p["looks"], "seeds": [14, 21, 27]}}, "must increase from at least 2 to seeds.count 28"),
        (lambda p: {"looks": {**p["looks"], "spending": "pocock"}}, "looks.spending 'pocock'"),
        (lambda p: {"looks": {**p["looks"], "alpha_per_primary": 0.6}}, r"alpha_per_primary must lie in \(0, 0.5\)"),
        (lambda p: {"looks": {**p["looks"], "alpha_per_primary": 0.025}}, "splits alpha 0.025 among its 2 primaries"),
        (lambda p: {"corrections": {**p["corrections"], "primary": "holm"}}, "corrections.primary bonferroni"),
        (lambda p: {"looks": {"seeds": [14, 28], "spending": "lan-demets-obrien-fleming"}}, "'alpha_per_primary' open"),
        (
            lambda p: {"power": {"target": 0.8, "table": {28: {"late_success": 0.9, "early_success": 0.9}}}},
            "gives late_success's",
        ),
        (lambda p: {"power": {**p["power"], "target": 0.9}}, "not the smallest seed count whose power reaches 0.9"),
        (lambda p: _with_control(p, {"at_margin": 0.9}), r"positive_control gives \['at_margin', 'at_none'\]"),
        (  # the control's power is a criterion too: under 0.8 at 28, no row reaches the target
            lambda p: _with_control(p, {"at_margin": 0.7, "at_none": 0.9}),
            "not the smallest seed count whose power reaches 0.8",
        ),
        (lambda p: _with_control(p, {"at_margin": 0.9, "at_none": 0.9}, "control"), r"names the primaries .* got"),
        (
            lambda p: {"controls": {**p["controls"], "positive_control": {"dropped": "why not"}}},
            "the positive control cannot be dropped",
        ),
    ],
)
def test_a_sequential_plan_that_leaves_a_look_or_a_power_open_is_refused(sequential_plan, changes, message):
    with pytest.raises(ValueError, match=message):
        load_preregistration(sequential_plan(changes))
