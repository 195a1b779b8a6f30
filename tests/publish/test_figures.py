"""Figure export: PDF with TrueType fonts, no dates, identical bytes from identical data; print sizes
and readable scales."""

from pathlib import Path

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest

from replication.domain.env import EnvConfig, ReachEnv
from replication.domain.env.scripted import bang_bang_accelerations, rollout
from replication.publish import figures
from replication.publish.figures import (
    paper_style,
    plot_arm,
    plot_outcome_cases,
    plot_reward_decomposition,
    save_figure,
)


def _figure():
    paper_style()
    fig, ax = plt.subplots()
    ax.plot(np.linspace(0, 1, 50), np.sin(np.linspace(0, 6, 50)), label="a line with text")
    ax.set_title("Title")
    ax.legend()
    return fig


def test_exports_are_byte_identical_and_dateless(tmp_path):
    first = save_figure(_figure(), "f", tmp_path / "one")
    second = save_figure(_figure(), "f", tmp_path / "two")
    assert [p.suffix for p in first] == [".pdf", ".svg", ".png"]
    for a, b in zip(first, second, strict=True):
        assert a.read_bytes() == b.read_bytes(), a.name
    pdf = first[0].read_bytes()
    assert b"/FontFile2" in pdf  # embedded TrueType (pdf.fonttype 42), not Type 3
    assert b"CreationDate" not in pdf
    assert b"<dc:date>" not in first[1].read_bytes()
    plt.close("all")


def test_unknown_format_is_rejected(tmp_path):
    with pytest.raises(ValueError, match="unknown figure format 'jpg'"):
        save_figure(_figure(), "f", tmp_path, formats=("jpg",))
    plt.close("all")


def test_environment_plots_draw_the_rollouts():
    config = EnvConfig()
    env = ReachEnv(config)
    env.reset(seed=0)
    records = rollout(env, bang_bang_accelerations(env.target_offset, config))
    fig = plot_outcome_cases({1: records}, config)
    distance_line = fig.axes[0].lines[0]
    np.testing.assert_allclose(distance_line.get_ydata(), [r["distance"] for r in records])
    fig = plot_reward_decomposition(records, config)
    total = fig.axes[0].lines[0].get_ydata()
    expected = [r["reward"] + config.joint_velocity_reward_weight * records[-1]["R_joint_vel"] for r in records]
    np.testing.assert_allclose(total, expected, atol=1e-12)
    fig = plot_arm({"home": config.home}, env.target, config)
    np.testing.assert_allclose(fig.axes[0].lines[0].get_data_3d()[2][-1], env.home_position[2], atol=1e-12)
    plt.close("all")


def test_show_stores_the_figure_in_the_notebook_as_the_same_png_every_time(monkeypatch):
    import IPython.display

    from replication.publish.figures import show

    shown = []
    monkeypatch.setattr(IPython.display, "display", shown.append)
    for _ in range(2):
        fig, ax = plt.subplots(figsize=(2, 2))
        ax.plot([0, 1], [1, 0])
        show(fig)
        assert not plt.fignum_exists(fig.number)  # closed once shown
    first, second = (image.data for image in shown)
    assert first[:8] == b"\x89PNG\r\n\x1a\n" and first == second


def test_a_curve_drawn_exactly_under_another_is_named():
    import pandas as pd

    from replication.publish.figures.paper import _coinciding

    runs = pd.DataFrame(
        {
            "algorithm": ["td3"] * 3 + ["rtd3"] * 3 + ["atrtd3"] * 3,
            "final_distance": [0.3, 0.2, 0.1, 0.3, 0.2, 0.1, 0.3, 0.2, 0.05],
        }
    )
    assert _coinciding(runs, "final_distance") == ["RTD3 = TD3 (identical runs)"]
    assert _coinciding(runs[runs["algorithm"] != "rtd3"], "final_distance") == []


def test_percentages_beyond_150_get_a_symlog_scale_ticked_every_50_within_100_and_at_1_2_5_beyond_to_a_tick():
    fig, ax = plt.subplots()
    ax.bar([0, 1], [-60.0, 3000.0])
    figures.paper._percent_scale(ax, [-60.0, 3000.0])
    assert ax.get_yscale() == "symlog"
    assert list(ax.get_yticks()) == [-100.0, -50.0, 0.0, 50.0, 100.0, 200.0, 500.0, 1000.0, 2000.0, 5000.0]
    assert ax.get_ylim() == (-100.0, 5000.0)  # the axis ends on the first tick beyond each extreme
    fig.canvas.draw()
    assert [t.get_text() for t in ax.get_yticklabels()][-1] == "5,000"
    figures.paper._percent_scale(small := plt.subplots()[1], [-60.0, 120.0])
    assert small.get_yscale() == "linear"
    plt.close("all")


def test_every_committed_figure_is_drawn_at_the_size_a_paper_prints_it():
    from PIL import Image

    for path in sorted((Path(__file__).resolve().parents[2] / "figures").glob("*.png")):
        image = Image.open(path)
        width = image.size[0] / image.info["dpi"][0]
        assert width <= figures.FULL_WIDTH + 0.5, f"{path.name} is {width:.1f} in wide, a page holds 7"


def test_a_zero_bar_is_drawn_and_a_missing_one_says_so():
    summary = pd.DataFrame(
        {
            "setting": ["defaults", "defaults", "no_amnesia", "no_amnesia"],
            "group": [1, 2, 1, 2],
            "success_rate": [0.0, 0.5, float("nan"), 0.25],
            "final_distance": [0.01, 0.02, 0.03, 0.04],
        }
    ).set_index(["setting", "group"])
    fig = figures.plot_sensitivity(summary)
    success = fig.axes[0]
    zero_bar = next(p for p in success.patches if p.get_height() == 0)
    marks = [line for line in success.lines if line.get_linewidth() == 2.0]
    assert [list(m.get_xdata()) for m in marks] == [[zero_bar.get_x(), zero_bar.get_x() + zero_bar.get_width()]]
    assert sorted(t.get_text() for t in success.texts) == ["0", "n/a"]
    assert len(fig.axes[1].lines) == 0 and len(fig.axes[1].texts) == 0  # no zero, nothing missing
    plt.close(fig)


def _confirmatory_values(plan, atrtd3_shift):
    """Per-seed endpoints of every arm of ``plan``: TD3's drawn, ATRTD3 shifted, the positive control handicapped."""
    rng = np.random.default_rng(0)
    n = len(plan.seeds)
    td3 = rng.uniform(0.4, 0.8, n)
    arms = {("comparison", a): td3 + rng.normal(0, 0.05, n) for a in plan.algorithms}
    arms["comparison", "td3"] = td3
    arms["comparison", "atrtd3"] = td3 + atrtd3_shift + rng.normal(0, 0.05, n)
    arms["positive_control", "td3"] = td3 - 0.3
    arms["negative_control", "td3"] = td3 + rng.normal(0, 0.05, n)
    rows = []
    for (arm, algorithm), late in arms.items():
        first = plan.seeds[0] + (plan.controls[arm].seed_offset if arm in plan.controls else 0)
        rows += [
            {
                "arm": arm,
                "algorithm": algorithm,
                "group": first + i,
                "late_success": v,
                "restricted_episodes_to_50": 3000 - 2000 * v,
            }
            for i, v in enumerate(late)
        ]
    return pd.DataFrame(rows).set_index(["arm", "algorithm", "group"]).sort_index()


def test_the_confirmatory_estimation_plot_draws_each_seed_and_each_tests_interval_and_verdict():
    from replication.analysis.confirmatory import confirmatory_tests
    from replication.experiments.preregistration import load_preregistration

    plan = load_preregistration(Path(__file__).resolve().parents[2] / "data/confirmatory/preregistration.yaml")
    values = _confirmatory_values(plan, 0.2)
    tests = confirmatory_tests(plan, values, streams=0)
    fig = figures.plot_confirmatory_differences(values, tests, "late_success")
    ax = fig.axes[0]
    shown = tests[tests["endpoint"] == "late_success"]
    labels = [t.get_text() for t in ax.get_yticklabels()]
    assert labels[0] == "ATRTD3 − TD3" and "positive control (TD3) − TD3" in labels and len(labels) == len(shown)
    dots = [line for line in ax.lines if line.get_marker() == "o" and len(line.get_xdata()) > 0]
    assert [len(d.get_xdata()) for d in dots] == [len(plan.seeds)] * len(shown)
    primary = shown.iloc[0]
    np.testing.assert_allclose(
        np.sort(dots[0].get_xdata()),
        np.sort(values.loc["comparison", "atrtd3"]["late_success"] - values.loc["comparison", "td3"]["late_success"]),
    )
    intervals = [list(line.get_xdata()) for line in ax.lines if line.get_linewidth() == 2.0]
    assert intervals[0] == [primary["low"], primary["high"]]
    assert [t.get_text() for t in ax.texts] == list(shown["verdict"])
    assert "better" in ax.texts[0].get_text() and "late-window Case-1 share" in ax.get_xlabel()
    with pytest.raises(ValueError, match="no test of endpoint 'speed'"):
        figures.plot_confirmatory_differences(values, tests, "speed")
    plt.close("all")


def test_the_confirmatory_curves_draw_every_arm_with_the_controls_in_black():
    episodes = np.arange(300)
    logs = pd.concat(
        pd.DataFrame(
            {"arm": arm, "algorithm": algorithm, "group": seed, "episode": episodes, "success": episodes % k == 0}
        )
        for arm, algorithm, k in (
            ("comparison", "td3", 2),
            ("comparison", "atrtd3", 3),
            ("positive_control", "td3", 5),
            ("negative_control", "td3", 2),
        )
        for seed in (1, 2)
    )
    fig = figures.plot_confirmatory_curves(logs, smoothing=10)
    drawn = {line.get_label(): line for line in fig.axes[0].lines}
    assert set(drawn) == {
        "TD3, 2 seeds",
        "ATRTD3, 2 seeds",
        "positive control (TD3), 2 seeds",
        "negative control (TD3), 2 seeds",
    }
    assert (
        drawn["positive control (TD3), 2 seeds"].get_linestyle() == "--"
        and drawn["positive control (TD3), 2 seeds"].get_color() == "black"
    )
    centred = pd.Series(episodes % 3 == 0, dtype=float).rolling(10, min_periods=1, center=True).mean()
    np.testing.assert_allclose(drawn["ATRTD3, 2 seeds"].get_ydata(), centred)  # both seeds alike: the median
    plt.close("all")


def test_a_figure_is_refused_at_export_where_its_text_is_small_or_overlaps(tmp_path):
    """Every figure is drawn at its print size; below 8 pt, or two drawn texts over each other, is illegible."""
    import matplotlib.pyplot as plt
    import numpy as np

    from replication.publish.figures.style import MIN_POINTS, illegible, paper_style, save_figure

    paper_style()
    fine, ax = plt.subplots(figsize=(3.5, 2.5), layout="constrained")
    ax.plot([0, 1], [0, 1], label="a line")
    ax.set_xticks([0, 0.5, 1], ["a long label", "another one", "a third"], rotation=30, ha="right")
    ax.set_ylabel("a long label along y")
    fine.legend(loc="outside lower center", ncols=2)
    assert illegible(fine) == [] and MIN_POINTS == 8
    crowded, ax = plt.subplots(figsize=(3.5, 2.5))
    ax.set_xticks(np.linspace(0, 1, 40))  # 40 tick labels on 3.5 in
    assert any("overlaps" in problem for problem in illegible(crowded))
    tiny, ax = plt.subplots(figsize=(3.5, 2.5))
    ax.text(0.5, 0.5, "tiny", fontsize=6)
    ax.set_xlim(0, 1)
    ax.set_xticks([0, 2], ["in view", "out of view"])  # a tick label outside the view is not drawn
    assert illegible(tiny) == ["'tiny' at 6.0 pt"]
    crossed, ax = plt.subplots(figsize=(3.5, 2.5))
    ax.text(0.5, 0.5, "along x")
    ax.text(0.52, 0.45, "along y", rotation=90)  # rotated, it rises over the first
    assert illegible(crossed) == ["'along x' overlaps 'along y'"]
    with pytest.raises(ValueError, match=r"not legible at its print size .*'tiny' at 6\.0 pt"):
        save_figure(tiny, "tiny", tmp_path)
    assert list(tmp_path.iterdir()) == []  # nothing written
    for fig in (fine, crowded, tiny, crossed):
        plt.close(fig)


def test_the_front_pages_figure_reads_at_8_pt_or_more_across_its_column_on_screen_and_in_print():
    """Issue 44: the README's and the front page's figure, drawn from the committed tables and saved as
    the package saves it, shown across the site's column (736 px on a 1280 px screen, 648 px in
    print): its smallest text, scaled with the image, is at least 8 pt (a CSS pixel is 0.75 pt)."""
    import io
    import struct

    tables = Path(__file__).resolve().parents[2] / "data" / "tables"
    values = pd.read_csv(tables / "confirmatory_second_endpoints.csv").set_index(["arm", "algorithm", "group"])
    tests = pd.read_csv(tables / "confirmatory_second_tests.csv")
    buffer = io.BytesIO()
    with matplotlib.rc_context():  # the notebooks' style, for this figure only
        figures.paper_style()
        fig = figures.plot_confirmatory_differences(values, tests, "restricted_episodes_to_50")
        fig.canvas.draw()
        texts = fig.findobj(matplotlib.text.Text)
        smallest = min(t.get_fontsize() for t in texts if t.get_visible() and t.get_text())
        fig.savefig(buffer, format="png", dpi=200)  # as save_figure does (bbox tight)
    width = struct.unpack(">I", buffer.getvalue()[16:20])[0]  # the PNG header's IHDR width
    plt.close(fig)
    committed = Path(__file__).resolve().parents[2] / "figures" / "confirmatory_second_restricted_episodes_to_50.png"
    assert struct.unpack(">I", committed.read_bytes()[16:20])[0] == width  # the committed image is this one
    for column in (736, 648):
        shown = smallest * (200 / 72) * (column / width) * 0.75  # pt → image px → CSS px → pt
        assert shown >= 8, (column, smallest, width, shown)
