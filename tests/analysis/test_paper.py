"""Grid analysis (Figs. 7–11, Tables 2–3, claims) on hand-made episode logs with known answers."""

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from replication.analysis import paper as analysis
from replication.analysis.stats import bootstrap_interval, verdict
from replication.domain.metrics import improvement, late_window
from replication.experiments.runs import LOG_COLUMNS
from replication.publish import figures

ALGOS = ("ddpg", "td3", "rtd3", "atrtd3")


def synthetic_grid(episodes=50, seed=0):
    """ATRTD3 scores −0.1 and stops within ±0.001 rad/s; the others score −1.0 with ω spread ±0.01."""
    rng = np.random.default_rng(seed)
    frames = []
    for group in (1, 2, 3, 4):
        for algorithm in ALGOS:
            ours = algorithm == "atrtd3"
            spread = 0.001 if ours else 0.01
            frame = pd.DataFrame({c: np.zeros(episodes) for c in LOG_COLUMNS})
            frame["episode"] = np.arange(1, episodes + 1)
            frame["average_score"] = (-0.1 if ours else -1.0) + 0.01 * rng.standard_normal(episodes)
            frame["final_distance"] = (0.01 if ours else 0.1) + (0.001 if ours else 0.01) * rng.standard_normal(
                episodes
            )
            for joint in ("base", "shoulder", "elbow"):
                frame[f"omega_{joint}"] = spread * rng.standard_normal(episodes) + (0.0 if ours else 0.02)
                frame[f"abs_omega_{joint}"] = frame[f"omega_{joint}"].abs()
            frames.append(frame.assign(group=group, algorithm=algorithm))
    return pd.concat(frames, ignore_index=True)


def test_late_window_is_the_last_tenth():
    log = pd.DataFrame({"episode": np.arange(1, 51)})
    assert late_window(log, 0.1)["episode"].tolist() == [46, 47, 48, 49, 50]
    assert late_window(log, 0.001)["episode"].tolist() == [50]
    grid = synthetic_grid()
    late = late_window(grid, 0.1, by=analysis.RUN)
    assert len(late) == 16 * 5 and late["episode"].min() == 46
    with pytest.raises(ValueError, match="fraction must be in"):
        late_window(log, 0.0)


@settings(max_examples=60, deadline=None)
@given(
    lengths=st.lists(st.integers(1, 400), min_size=1, max_size=4),
    fraction=st.floats(0.001, 1.0, allow_nan=False),
)
def test_one_late_window_for_a_run_its_values_and_a_grid_of_runs(lengths, fraction):
    """Issue 43: a frame, a run's values in order and a frame of many runs (``by``) select the same
    last round(fraction · n) episodes, at least one, each run its own."""
    runs = [
        pd.DataFrame({"episode": np.arange(1, n + 1), "group": g, "value": np.arange(n) * 10 + g})
        for g, n in enumerate(lengths)
    ]
    grid = pd.concat(runs, ignore_index=True)
    together = late_window(grid, fraction, by=["group"])
    for g, (run, n) in enumerate(zip(runs, lengths, strict=True)):
        width = max(1, round(fraction * n))
        alone = late_window(run, fraction)
        assert alone["episode"].tolist() == list(range(n - width + 1, n + 1))
        assert late_window(run["value"].to_numpy(), fraction).tolist() == alone["value"].tolist()
        assert together[together["group"] == g]["value"].tolist() == alone["value"].tolist()
    with pytest.raises(ValueError, match="one run's values in order"):
        late_window(np.zeros((2, 3)), fraction)


def test_improvement_definitions():
    assert improvement(-0.1, -1.0, True) == pytest.approx(90.0)  # higher is better
    assert improvement(0.01, 0.1, False) == pytest.approx(90.0)  # lower is better
    assert improvement(0.2, 0.1, False) == pytest.approx(-100.0)


def test_fig9_improvements_by_hand():
    grid = synthetic_grid()
    table = analysis.fig9_improvements(grid, 0.1)
    assert len(table) == 4 * 3
    late = late_window(grid, 0.1, by=analysis.RUN)
    g1 = late[late["group"] == 1]
    ours = g1[g1["algorithm"] == "atrtd3"]["average_score"].mean()
    td3 = g1[g1["algorithm"] == "td3"]["average_score"].mean()
    row = table[(table["group"] == 1) & (table["versus"] == "td3")].iloc[0]
    assert row["score"] == pytest.approx(100 * (ours - td3) / abs(td3))
    assert table["score"].between(85, 95).all() and table["final_distance"].between(85, 95).all()
    assert (table["stability"] > 90).all()  # variance 100× smaller (5 late episodes: noisy)


def test_joint_velocity_table_is_mean_and_variance_in_the_window():
    grid = synthetic_grid()
    table = analysis.joint_velocity_table(grid, 2, 0.1)
    late = late_window(grid, 0.1, by=analysis.RUN)
    run = late[(late["group"] == 2) & (late["algorithm"] == "ddpg")]
    assert table.loc["ddpg", "elbow_mean"] == pytest.approx(run["omega_elbow"].mean())
    assert table.loc["ddpg", "elbow_variance"] == pytest.approx(run["omega_elbow"].var(ddof=0))
    assert list(table.index) == ["atrtd3", "rtd3", "td3", "ddpg"]


def test_verdicts():
    assert verdict("at_least", 49.89, 60.0, 80.0) == "reproduced"
    assert verdict("at_least", 49.89, -10.0, 20.0) == "not reproduced"
    assert verdict("more_than", 25.27, 10.0, 40.0) == "inconclusive"
    assert verdict("equals", -5.54, -8.0, -3.0) == "reproduced"
    assert verdict("equals", -5.54, -36.0, 18.0) == "inconclusive"  # contains it, but too wide to confirm
    assert verdict("at_least", 49.89, float("nan"), 3.0) == "inconclusive"
    assert verdict("equals", -5.54, 1.0, 3.0) == "not reproduced"
    with pytest.raises(ValueError, match="unknown claim kind"):
        verdict("about", 1.0, 0.0, 2.0)


def test_bootstrap_interval_brackets_the_statistic():
    values = np.random.default_rng(1).normal(10.0, 1.0, 200)
    low, high = bootstrap_interval([values], np.mean, n_resamples=500)
    assert low < values.mean() < high and high - low < 0.5
    assert bootstrap_interval([np.array([3.0, 3.0, 3.0])], np.mean) == (3.0, 3.0)


def test_claims_report_on_a_grid_where_atrtd3_is_clearly_better():
    report = analysis.claims_report(synthetic_grid(), 0.1, n_resamples=300)
    assert list(report.index) == [
        "score_improvement",
        "stability_improvement",
        "stability_improvement (reading 2)",
        "skill_level_improvement",
        "joint_stability_improvement",
        "td3_group2_stability",
    ]
    assert report.loc["score_improvement", "verdict"] == "reproduced"  # ≈ 90% ≥ 49.89%
    assert report.loc["stability_improvement", "verdict"] == "reproduced"  # ≈ 99% ≥ 89.27%
    assert report.loc["skill_level_improvement", "verdict"] == "reproduced (one seed per group)"
    assert report.loc["td3_group2_stability", "verdict"] == "not reproduced (one seed per group)"  # ≈ +99%
    assert (report["95% CI low"] <= report["reproduced (%)"] + 1e-9).all()
    assert (report["reproduced (%)"] <= report["95% CI high"] + 1e-9).all()


@pytest.mark.slow
def test_figures_are_byte_identical_from_the_same_data(tmp_path):
    grid = synthetic_grid(episodes=30)
    for k in range(2):
        figures.paper_style()
        for stem, fig in (("fig7", figures.plot_fig7(grid, 5)), ("fig10", figures.plot_fig10(grid, (1, 2), 0.1))):
            figures.save_figure(fig, stem, tmp_path / str(k))
            plt.close(fig)
    for name in ("fig7.pdf", "fig7.svg", "fig7.png", "fig10.pdf", "fig10.svg", "fig10.png"):
        assert (tmp_path / "0" / name).read_bytes() == (tmp_path / "1" / name).read_bytes(), name


def test_curves_show_the_smoothed_data():
    grid = synthetic_grid(episodes=30)
    fig = figures.plot_fig7(grid, 5)
    line = fig.axes[0].lines[0]  # group 1, average score, first algorithm drawn (ATRTD3)
    run = grid[(grid["group"] == 1) & (grid["algorithm"] == "atrtd3")]
    np.testing.assert_allclose(line.get_ydata(), run["average_score"].rolling(5, min_periods=1, center=True).mean())
    assert line.get_color() == figures.ALGORITHM_COLORS["atrtd3"]
    plt.close("all")


def test_seed_spread_panel_is_the_median_and_quartiles_over_seeds():
    grid = synthetic_grid(episodes=30)
    extra = grid[grid["group"] == 4].assign(group=9)  # a fifth seed: a spread panel, but no panel of its own
    extra["average_score"] += 0.5
    grid = pd.concat([grid, extra], ignore_index=True)
    spread = analysis.seed_spread(grid, "average_score", 5)
    curves = {
        g: run["average_score"].rolling(5, min_periods=1, center=True).mean().to_numpy()
        for g, run in grid[grid["algorithm"] == "atrtd3"].groupby("group")
    }
    stacked = np.stack(list(curves.values()))
    ours = spread[spread["algorithm"] == "atrtd3"]
    np.testing.assert_allclose(ours["median"], np.median(stacked, axis=0))
    np.testing.assert_allclose(ours["q25"], np.quantile(stacked, 0.25, axis=0))
    np.testing.assert_allclose(ours["q75"], np.quantile(stacked, 0.75, axis=0))
    fig = figures.plot_fig7(grid, 5)
    score_column = fig.axes[0::2]  # rows: the groups, then the spread; columns: score, distance
    titles = [ax.get_title() for ax in score_column]
    assert titles == [f"(a) Group{g}" for g in (1, 2, 3, 4)] + ["(a) all 5 seeds: median, interquartile band"]
    np.testing.assert_allclose(score_column[4].lines[0].get_ydata(), np.median(stacked, axis=0))
    plt.close("all")


def test_claims_report_flags_ill_conditioned_and_duplicate_comparisons():
    grid = synthetic_grid()
    others = grid["algorithm"] != "atrtd3"
    grid.loc[others & (grid["group"] == 1), "average_score"] = 0.5  # references now straddle zero
    td3 = grid[(grid["algorithm"] == "td3")]
    grid.loc[grid["algorithm"] == "rtd3", "final_distance"] = td3["final_distance"].to_numpy()  # RTD3 ≡ TD3
    report = analysis.claims_report(grid, 0.1, n_resamples=200)
    assert report.loc["score_improvement", "verdict"] == "inconclusive"
    assert "cross zero" in report.loc["score_improvement", "notes"]
    assert "Group1: TD3 and RTD3 trained identically" in report.loc["stability_improvement", "notes"]


def test_fig11_bootstrap_resamples_each_run_once_per_replicate():
    # Identical ATRTD3 data in every comparison: the min over comparisons must not be biased below the
    # point value by independent draws of the same run (the interval brackets the point estimate).
    report = analysis.claims_report(synthetic_grid(seed=3), 0.1, n_resamples=400)
    row = report.loc["skill_level_improvement"]
    assert row["95% CI low"] <= row["reproduced (%)"] <= row["95% CI high"]


@pytest.mark.slow
def test_sensitivity_study_specs_and_summary(tmp_path):
    from replication.experiments.readings import SENSITIVITY, sensitivity_specs

    specs = sensitivity_specs([1, 2], episodes=7, output=tmp_path)
    assert len(specs) == 2 * len(SENSITIVITY) and len({s.name for s in specs}) == len(specs)
    off = next(s for s in specs if s.study == "no_plasticity")
    assert off.config.agent.tetanic_kappa == 0 and off.config.agent.amnesia_threshold == 0 and off.config.episodes == 7
    assert off.directory == tmp_path / "no_plasticity" / "quick" / "group1"
    grid = synthetic_grid(episodes=20)
    study = pd.concat(
        [grid[(grid["algorithm"] == "atrtd3") & (grid["group"] <= 2)].assign(setting=name) for name in ("a", "b")]
    )
    summary = analysis.sensitivity_summary(study, 0.1)
    late = study[(study["setting"] == "a") & (study["group"] == 1) & (study["episode"] > 18)]
    assert summary.loc[("a", 1), "final_distance"] == pytest.approx(late["final_distance"].mean())
    assert summary.loc[("a", 1), "skill_level"] == pytest.approx(
        sum(abs(late[f"omega_{j}"].mean()) for j in ("base", "shoulder", "elbow"))
    )
    with pytest.raises(ValueError, match="replicate sensitivity"):
        analysis.load_study(tmp_path, ["defaults"], [1])


def test_the_verdict_rule_in_words_matches_the_function():
    from replication.analysis.stats import EQUALS_TOLERANCE, verdict_rule

    text = verdict_rule()
    assert f"within ±{EQUALS_TOLERANCE:g} percentage points" in text
    # each sentence's case, checked against verdict() itself
    assert verdict("at_least", 10.0, 12.0, 20.0) == "reproduced" and "reaches X" in text
    assert (
        verdict("equals", -5.54, -9.0, -1.0) == "reproduced" and verdict("equals", -5.54, -20.0, 10.0) == "inconclusive"
    )
    assert "contains X but is wider" in text and "excludes X" in text


STUDIES = Path(__file__).resolve().parents[2] / "data" / "studies"


def test_a_reading_is_read_like_a_grid_with_the_base_runs_it_does_not_train():
    grid = analysis.load_reading(STUDIES, "no_tetanic", [1, 2])
    assert grid.groupby(["group", "algorithm"]).ngroups == 8
    assert list(dict.fromkeys(grid["algorithm"])) == ["ddpg", "td3", "rtd3", "atrtd3"]  # the grid's order
    base = analysis.load_reading(STUDIES, "base", [1, 2])
    for algorithm in ("ddpg", "td3", "rtd3"):
        ours, theirs = (g[g["algorithm"] == algorithm].reset_index(drop=True) for g in (grid, base))
        pd.testing.assert_frame_equal(ours, theirs)  # borrowed from base: the same runs
    atrtd3 = [g[g["algorithm"] == "atrtd3"]["final_distance"].to_numpy() for g in (grid, base)]
    assert not np.array_equal(*atrtd3), "ATRTD3 without tetanic stimulation is its own run"
    assert analysis.load_runs("unused", "quick", [1, 2], "no_tetanic", STUDIES).equals(grid)


def test_a_reading_names_what_is_missing_and_its_config_is_the_readings():
    with pytest.raises(ValueError, match=r"missing episode log .*base/study/group21/ddpg.csv.xz; train it with: "):
        analysis.load_reading(STUDIES, "base", [21])
    assert analysis.runs_config("quick", "strict_stop").env.stop_threshold == 0.005
    assert analysis.runs_config("quick", "strict_stop").episodes == 1500
    assert analysis.runs_config("quick").env.stop_threshold == 0.05


@pytest.mark.slow
def test_the_claims_report_runs_on_a_reading_with_its_seeds(tmp_path):
    from replication.publish.notebooks import execute_notebook

    notebook = Path(__file__).resolve().parents[2] / "notebooks" / "08_claims_report.ipynb"
    out = execute_notebook(
        notebook,
        {"reading": "paper_like", "seeds": list(range(1, 21)), "tables_dir": str(tmp_path)},
        output=tmp_path / "claims.ipynb",
    )
    text = out.read_text()
    assert "80 runs, 1500 episodes each, reading 'paper_like' of the readings study" in text
    assert (tmp_path / "claims.csv").exists()
