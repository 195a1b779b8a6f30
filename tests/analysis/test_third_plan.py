"""The deciding study's plan (data/confirmatory_third/preregistration.yaml), committed before any of its
runs, against what its declared code gives from the committed data: its margins from the base pilot,
its power rows, seed count and sensitivities recomputed by the design's simulation, its positive
control the calibrated factor nearest the smallest effect, its ceiling from TD3's held-out late share."""

from pathlib import Path

import pandas as pd
import pytest

from replication.analysis import deciding
from replication.experiments.preregistration import load_preregistration

DATA = Path(__file__).resolve().parents[2] / "data"
PLAN = DATA / "confirmatory_third" / "preregistration.yaml"


@pytest.fixture(scope="module")
def plan():
    return load_preregistration(PLAN)


@pytest.fixture(scope="module")
def pilot():
    endpoints = pd.read_csv(DATA / "tables" / "base_pilot_endpoints.csv")
    return endpoints[endpoints["setting"] == "td3_256_scaled"]


def test_the_plan_is_the_deciding_design_on_the_accepted_base(plan):
    assert (plan.setting, plan.constants, plan.primary) == ("td3_256_scaled", "deciding", ("atrtd3", "td3"))
    assert [e.name for e in plan.endpoints] == ["late_success", "early_success"]
    assert plan.looks is not None and plan.looks.seeds == deciding.looks_for(len(plan.seeds))
    assert plan.looks.alpha_per_primary == deciding.FAMILY_ALPHA / 2 and plan.alpha == deciding.FAMILY_ALPHA
    assert plan.dropped is not None and "negative_control" in plan.dropped
    assert plan.seeds[0] == 437  # after the second study's 353-436


def test_its_margins_are_the_papers_claims_of_td3s_base_pilot_means(plan, pilot):
    margins = deciding.margins(pilot) | deciding.secondary_margins(pilot)
    for endpoint in (*plan.endpoints, *plan.secondary_endpoints):
        assert endpoint.margin == pytest.approx(margins[endpoint.name], rel=1e-4), endpoint.name
        assert endpoint.smallest_effect == endpoint.margin


@pytest.mark.slow
def test_its_power_rows_and_its_size_are_what_the_design_simulation_gives(plan, pilot):
    sizes = sorted(plan.power["table"])
    table = deciding.design_table(pilot, deciding.margins(pilot), seeds=sizes, simulations=plan.power["simulations"])
    assert deciding.power_rows(table) == plan.power["table"]
    assert deciding.planned_seeds(table) == len(plan.seeds)


def test_its_positive_control_is_the_calibrated_handicap_nearest_the_smallest_effect(plan, pilot):
    from replication.analysis.calibration import chosen_factor, deciding_calibration_table, load_deciding_calibration
    from replication.experiments.calibration import scaled_rates
    from replication.experiments.constants import CONSTANTS

    table = deciding_calibration_table(load_deciding_calibration(DATA / "calibration_third", DATA / "held_out_third"))
    factor = chosen_factor(table, deciding.margins(pilot)["late_success"])
    control = plan.controls["positive_control"]
    assert (control.algorithm, control.expected_sign, control.seed_offset) == ("td3", -1, 0)
    assert control.overrides == pytest.approx(scaled_rates(CONSTANTS["deciding"]["td3"], factor))
    assert f"multiplied by {factor:g}:" in " ".join(control.why.split())


@pytest.mark.slow
def test_its_sensitivities_are_the_design_with_atrtd3s_own_spread_and_with_the_ceiling(plan, pilot):
    from replication.analysis.calibration import load_held_out_kept

    margins, sensitivity = deciding.margins(pilot), plan.power["sensitivity"]
    other = load_held_out_kept("atrtd3", DATA / "held_out_third")[list(margins)]
    simulations = plan.power["simulations"]
    spread = deciding.design_table(
        pilot, margins, other=other, seeds=sorted(sensitivity["atrtd3_spread"]["table"]), simulations=simulations
    )
    ceiling = deciding.design_table(
        pilot, margins, ceiling=[1.0, 1.0], seeds=[len(plan.seeds)], simulations=simulations
    )
    assert deciding.power_rows(spread) == sensitivity["atrtd3_spread"]["table"]
    assert deciding.power_rows(ceiling) == sensitivity["ceiling"]["table"]


def test_it_declares_the_ceiling_that_td3s_held_out_late_share_leaves(plan, pilot):
    from replication.analysis.calibration import load_held_out_kept

    level = load_held_out_kept("td3", DATA / "held_out_third")["late_success"].mean()
    margin = deciding.margins(pilot)["late_success"]
    assert not deciding.gain_reachable(level, margin)  # 0.896 + 0.126 > 1
    ceiling = " ".join(plan.decisions["ceiling"].split())
    assert f"a mean late share of {level:.3f}" in ceiling and "past the share's ceiling of 1" in ceiling


def test_its_size_and_cost_decisions_state_what_the_committed_runs_give(plan, pilot):
    """The variance ratio and F test behind keeping the declared size, and the per-run cost: the
    mean over the held-out and calibration runs trained in one session of each batch's wall time
    over its seeds (their manifests)."""
    from scipy import stats

    from replication.analysis.calibration import load_held_out_kept
    from replication.experiments.verify import committed_runs

    early = load_held_out_kept("atrtd3", DATA / "held_out_third")["early_success"]
    ratio = (early.std() / pilot["early_success"].std()) ** 2
    p = stats.f.sf(ratio, len(early) - 1, len(pilot) - 1)
    size = " ".join(plan.decisions["size"].split())
    assert f"a variance ratio of {ratio:.2f}" in size and f"p = {p:.2f}" in size
    runs = [*committed_runs(DATA / "held_out_third"), *committed_runs(DATA / "calibration_third")]
    spans = [r.core_minutes for r in runs if r.core_minutes is not None]  # None: trained over several sessions
    cost = " ".join(plan.decisions["cost"].split())
    assert f"about {sum(spans) / len(spans):.1f} core-minutes each (the mean of the {len(spans)} held-out" in cost
