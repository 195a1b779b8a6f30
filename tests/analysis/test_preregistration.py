"""The pre-registration (issue 22): every decision is in the file, checked against the package before
any run; the endpoints it names are computed as it says."""

import numpy as np
import pytest
import yaml

from replication.analysis.preregistration import endpoint_value, load_preregistration

PLAN = {
    "question": "Does ATRTD3 reach the goal more often than TD3 at tuned constants?",
    "setting": "td3_64_scaled",
    "constants": "tuned",
    "seeds": {"first": 301, "count": 40},
    "runs_dir": "data/confirmatory",
    "primary": ["atrtd3", "td3"],
    "secondary": [["atrtd3", "rtd3"], ["atrtd3", "ddpg"]],
    "endpoints": {
        "late_success": {"smallest_effect": 0.1, "margin": 0.1},
        "restricted_episodes_to_90": {"smallest_effect": 500, "margin": 500},
    },
    "alpha": 0.05,
    "corrections": {"primary": "holm", "secondary": "benjamini-hochberg"},
    "power": {"target": 0.8},
    "controls": {"positive": {"overrides": ["agent.exploration_noise=0.3"]}, "negative": {"seed_offset": 1000}},
}


def _write(tmp_path, **changes):
    plan = {**PLAN, **changes}
    plan = {k: v for k, v in plan.items() if v is not None}
    path = tmp_path / "preregistration.yaml"
    path.write_text(yaml.safe_dump(plan, sort_keys=False))
    return path


def test_a_complete_plan_loads_with_its_decisions(tmp_path):
    plan = load_preregistration(_write(tmp_path))
    assert plan.seeds == tuple(range(301, 341)) and plan.primary == ("atrtd3", "td3")
    assert [e.name for e in plan.endpoints] == ["late_success", "restricted_episodes_to_90"]
    assert plan.endpoints[0].higher_is_better and not plan.endpoints[1].higher_is_better
    assert plan.secondary == (("atrtd3", "rtd3"), ("atrtd3", "ddpg")) and plan.resamples == 10_000


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"alpha": None}, "leaves 'alpha' open"),
        ({"setting": "td3_512"}, "not a pilot setting"),
        ({"constants": "best"}, "constants 'best'"),
        ({"seeds": {"first": 101, "count": 20}}, "confirmatory block 301"),
        ({"primary": ["atrtd3", "ppo"]}, "two different algorithms"),
        ({"endpoints": {"auc": {"smallest_effect": 1, "margin": 1}}}, "endpoint 'auc'"),
        ({"endpoints": {"late_success": {"smallest_effect": 0, "margin": 0.1}}}, "positive smallest effect"),
        ({"alpha": 1.5}, r"alpha must lie in \(0, 1\)"),
        ({"corrections": {"primary": "bonferroni", "secondary": "holm"}}, "corrections.primary 'bonferroni'"),
    ],
)
def test_an_open_or_impossible_decision_is_named_before_any_run(tmp_path, changes, message):
    with pytest.raises(ValueError, match=message):
        load_preregistration(_write(tmp_path, **changes))


def test_the_endpoints_are_the_late_share_and_the_restricted_time_to_ninety_percent():
    success = np.r_[np.zeros(500), np.ones(500)]
    assert endpoint_value("late_success", success) == 1.0
    assert endpoint_value("late_success", np.r_[np.zeros(950), np.ones(50)]) == 0.5
    assert endpoint_value("restricted_episodes_to_90", success) == 590  # 90 of the last 100 at episode 590
    assert endpoint_value("restricted_episodes_to_90", np.zeros(1000)) == 1000  # never: the horizon
    with pytest.raises(ValueError, match="unknown endpoint"):
        endpoint_value("auc", success)
