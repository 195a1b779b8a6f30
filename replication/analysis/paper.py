"""From episode logs to the paper's artefacts: Fig. 9 and 11 improvements, Tables 2–3, the claims report.

All functions take the long grid frame of :func:`load_grid` (one row per group × algorithm × episode)
and return pandas frames that the notebooks show and export.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from replication.analysis.claims import claims_table
from replication.analysis.stats import bootstrap_interval, episode_bootstrap, verdict
from replication.common.names import ALGORITHM_NAMES, BASELINES
from replication.domain.metrics import (
    JOINTS,
    LATE_FRACTION,
    improvement,
    joint_stability,
    joint_statistics_of,
    joint_velocity_statistics,
    late_window,
    skill_level,
)
from replication.experiments.profiles import resolve_config
from replication.experiments.readings import READINGS, SENSITIVITY_GROUPS, STUDY_PROFILE, study_specs
from replication.experiments.runs import RunConfig, read_log
from replication.experiments.seeds import GROUPS, PAPER_TABLE_GROUPS

__all__ = [
    "RUN",
    "claims_report",
    "fig9_improvements",
    "fig11_improvements",
    "joint_velocity_table",
    "late_spread",
    "late_summary",
    "load_grid",
    "load_reading",
    "load_runs",
    "load_study",
    "paper_fig11",
    "paper_joint_table",
    "runs_config",
    "seed_spread",
    "sensitivity_summary",
    "smoothed",
]

RUN = ["group", "algorithm"]
"""The columns that tell one run of a grid from another."""

_PAPER = Path(__file__).resolve().parents[2] / "data" / "paper"


def load_grid(
    runs_dir: str | Path, profile: str, groups: Iterable[int] = GROUPS, algorithms: Iterable[str] = ALGORITHM_NAMES
) -> pd.DataFrame:
    """Every episode log of ``<runs_dir>/<profile>/group<G>/<algorithm>.csv`` in one frame.

    The frame has group and algorithm columns.
    """
    frames = []
    for group in groups:
        for algorithm in algorithms:
            path = Path(runs_dir) / profile / f"group{group}" / f"{algorithm}.csv"
            if not path.exists():
                raise ValueError(f"missing episode log {path}; train it with: replicate grid --profile {profile}")
            frames.append(read_log(path).assign(group=group, algorithm=algorithm))
    return pd.concat(frames, ignore_index=True)


def load_reading(studies_dir: str | Path, reading: str, seeds: Iterable[int]) -> pd.DataFrame:
    """One reading of the readings study as :func:`load_grid` gives a grid (group and algorithm
    columns): its runs under ``<studies_dir>/<reading>/``; a reading that changes only the agent
    takes the base reading's runs of the algorithms it borrows
    (:meth:`~replication.experiments.readings.Reading.borrows`: the same runs,
    as notebook 10)."""
    specs = study_specs([reading], list(seeds), studies_dir)
    borrowed = [a for a in ALGORITHM_NAMES if READINGS[reading].borrows(a)]
    specs += [s for s in study_specs(["base"], list(seeds), studies_dir) if s.algorithm in borrowed]
    order = {name: i for i, name in enumerate(ALGORITHM_NAMES)}
    frames = []
    for spec in sorted(specs, key=lambda s: (s.group, order[s.algorithm])):
        path = spec.path(".csv")
        if not path.exists():
            raise ValueError(f"missing episode log {path}; train it with: replicate study --readings {spec.study}")
        frames.append(read_log(path).assign(group=spec.group, algorithm=spec.algorithm))
    return pd.concat(frames, ignore_index=True)


def load_runs(
    runs_dir: str | Path,
    profile: str,
    seeds: Iterable[int],
    reading: str = "",
    studies_dir: str | Path = "data/studies",
) -> pd.DataFrame:
    """What a grid notebook reads: the grid of ``profile`` (:func:`load_grid`), or with ``reading``
    that reading of the readings study (:func:`load_reading`; ``profile`` and ``runs_dir`` unused)."""
    if reading:
        return load_reading(studies_dir, reading, seeds)
    return load_grid(runs_dir, profile, seeds)


def runs_config(profile: str, reading: str = "") -> RunConfig:
    """The configuration of the runs :func:`load_runs` reads: the profile's, or the reading's."""
    if reading:
        return resolve_config(STUDY_PROFILE, READINGS[reading].overrides)
    return resolve_config(profile)


def smoothed(grid: pd.DataFrame, column: str, window: int) -> pd.Series:
    """``column`` as a centred rolling mean over ``window`` episodes within each run (for the curves)."""
    if window < 1:
        raise ValueError(f"smoothing window must be at least 1 episode, got {window}")
    return grid.groupby(RUN, sort=False)[column].transform(
        lambda s: s.rolling(window, min_periods=1, center=True).mean()
    )


def seed_spread(grid: pd.DataFrame, column: str, window: int) -> pd.DataFrame:
    """Per algorithm and episode, the median and interquartile range over seeds (groups) of the
    smoothed ``column`` (:func:`smoothed`): the spread behind the per-group curves of Fig. 7."""
    values = grid.assign(value=smoothed(grid, column, window))
    quantiles = values.groupby(["algorithm", "episode"])["value"].quantile([0.25, 0.5, 0.75]).unstack()
    return quantiles.rename(columns={0.25: "q25", 0.5: "median", 0.75: "q75"}).reset_index()


def late_summary(grid: pd.DataFrame, fraction: float = LATE_FRACTION) -> pd.DataFrame:
    """Per run, over the late window: mean average score, mean and variance of the final distance, success rate."""
    late = late_window(grid, fraction, by=RUN)
    summary = late.groupby(RUN).agg(
        average_score=("average_score", "mean"),
        final_distance=("final_distance", "mean"),
        final_distance_variance=("final_distance", lambda s: float(np.var(s))),
        success_rate=("success", "mean"),
    )
    return summary


def late_spread(grid: pd.DataFrame, fraction: float = LATE_FRACTION) -> pd.DataFrame:
    """Fig. 8's "spikes".

    Standard deviation of the average score and of the final distance over each run's late window.
    """
    late = late_window(grid, fraction, by=RUN)
    return late.groupby(RUN).agg(
        average_score_std=("average_score", lambda s: float(np.std(s))),
        final_distance_std=("final_distance", lambda s: float(np.std(s))),
    )


def fig9_improvements(grid: pd.DataFrame, fraction: float = LATE_FRACTION) -> pd.DataFrame:
    """Fig. 9: ATRTD3's improvement (%) over each other algorithm in each group, of the late-window mean
    average score (higher is better), mean final distance and final-distance variance ("stability"; lower is better)."""
    summary = late_summary(grid, fraction)
    rows = []
    for group in sorted(grid["group"].unique()):
        ours = summary.loc[(group, "atrtd3")]
        for other in BASELINES:
            theirs = summary.loc[(group, other)]
            rows.append(
                {
                    "group": group,
                    "versus": other,
                    "score": float(improvement(ours["average_score"], theirs["average_score"], True)),
                    "final_distance": float(improvement(ours["final_distance"], theirs["final_distance"], False)),
                    "stability": float(
                        improvement(ours["final_distance_variance"], theirs["final_distance_variance"], False)
                    ),
                }
            )
    return pd.DataFrame(rows)


def joint_velocity_table(grid: pd.DataFrame, group: int, fraction: float = LATE_FRACTION) -> pd.DataFrame:
    """Tables 2–3 reproduced for ``group``.

    Per algorithm, mean and variance of each joint's final ω in the late window.
    """
    late = late_window(grid[grid["group"] == group], fraction, by=RUN)
    rows = {algorithm: joint_velocity_statistics(run) for algorithm, run in late.groupby("algorithm", sort=False)}
    return pd.DataFrame.from_dict(rows, orient="index").reindex([a for a in reversed(ALGORITHM_NAMES) if a in rows])


def paper_joint_table(group: int) -> pd.DataFrame:
    """The paper's Table 2 (group 1) or Table 3 (group 2) in the layout of :func:`joint_velocity_table`."""
    data = pd.read_csv(_PAPER / "table2_3.csv")
    data = data[data["group"] == group]
    if data.empty:
        raise ValueError(f"the paper reports joint velocities for groups 1 and 2 only, got {group}")
    wide = {}
    for algorithm, rows in data.groupby("algorithm", sort=False):
        wide[algorithm] = {
            f"{r.joint}_{kind}": getattr(r, kind) for r in rows.itertuples() for kind in ("mean", "variance")
        }
    return pd.DataFrame.from_dict(wide, orient="index")[[f"{j}_{k}" for j in JOINTS for k in ("mean", "variance")]]


def _fig11(tables: dict[int, pd.DataFrame]) -> pd.DataFrame:
    rows = []
    for group, table in tables.items():
        ours = table.loc["atrtd3"].to_dict()
        for other in BASELINES:
            theirs = table.loc[other].to_dict()
            rows.append(
                {
                    "group": group,
                    "versus": other,
                    "skill_level": float(improvement(skill_level(ours), skill_level(theirs), False)),
                    "stability": float(improvement(joint_stability(ours), joint_stability(theirs), False)),
                }
            )
    return pd.DataFrame(rows)


def fig11_improvements(
    grid: pd.DataFrame, groups: Iterable[int] = PAPER_TABLE_GROUPS, fraction: float = LATE_FRACTION
) -> pd.DataFrame:
    """Fig. 11: ATRTD3's improvement (%) over each other algorithm.

    In skill level (Σ|mean ω|) and in stability (Σ var ω).
    """
    return _fig11({g: joint_velocity_table(grid, g, fraction) for g in groups})


def paper_fig11() -> pd.DataFrame:
    """Fig. 11 computed from the paper's own Tables 2–3 (a check of our reading of its percentages)."""
    return _fig11({g: paper_joint_table(g) for g in PAPER_TABLE_GROUPS})


def claims_report(
    grid: pd.DataFrame, fraction: float = LATE_FRACTION, n_resamples: int = 2000, seed: int = 0
) -> pd.DataFrame:
    """Every percentage the paper states beside ours, a 95% bootstrap interval, a plain verdict and notes.

    Fig. 9 claims are over the four groups: our value is the smallest, over DDPG, TD3 and RTD3, of the
    mean improvement across groups; the interval resamples the groups (with 4 groups, at most 35
    distinct resamples: a rough interval). The 89.27% "stability" claim is read two ways (variance and
    mean of the final distance), each its own row. Fig. 11 claims are within Group1 and Group2: our
    value is the smallest improvement over the comparisons the claim covers; the interval resamples
    the late-window episodes of each run once per replicate (within-seed uncertainty only), and their
    verdicts say "(one seed per group)". A relative change whose reference values cross zero is
    undefined: its verdict is inconclusive.
    """
    claims = claims_table()
    summary = late_summary(grid, fraction)
    twins = _identical_runs(grid)
    rows = []

    fig9 = fig9_improvements(grid, fraction)
    for label, claim_id, column, source, reading in (
        ("score_improvement", "score_improvement", "score", "average_score", "late-window mean average score"),
        (
            "stability_improvement",
            "stability_improvement",
            "stability",
            "final_distance_variance",
            "reading 1: late-window variance of the final distance",
        ),
        (
            "stability_improvement (reading 2)",
            "stability_improvement",
            "final_distance",
            "final_distance",
            "reading 2: late-window mean final distance",
        ),
    ):
        by_group = fig9.pivot(index="group", columns="versus", values=column)[list(BASELINES)]
        value = float(by_group.mean().min())
        low, high = bootstrap_interval(
            [by_group[o].to_numpy() for o in BASELINES],
            lambda *cols: min(np.mean(c) for c in cols),
            n_resamples,
            seed=seed,
        )
        references = summary[source].drop("atrtd3", level="algorithm")
        notes = [f"bootstrap over {len(by_group)} groups", f"median over groups {by_group.median().min():.1f}%"]
        ill_conditioned = references.min() < 0 < references.max()
        if ill_conditioned:
            notes.append("the reference values cross zero, so the relative change is undefined")
        notes += twins
        how = f"{reading}; min over DDPG, TD3, RTD3 of the mean over groups"
        rows.append(
            _claim_row(
                claims,
                claim_id,
                label,
                value,
                low,
                high,
                how,
                notes,
                force_inconclusive=ill_conditioned or len(by_group) < 3,
            )
        )

    late = late_window(grid[grid["group"].isin(PAPER_TABLE_GROUPS)], fraction, by=RUN)
    omegas = {key: run[[f"omega_{j}" for j in JOINTS]].to_numpy() for key, run in late.groupby(RUN)}

    def skill(omegas: np.ndarray) -> float:
        return skill_level(joint_statistics_of(omegas))

    def variance(omegas: np.ndarray) -> float:
        return joint_stability(joint_statistics_of(omegas))

    all_pairs = [(g, o) for g in PAPER_TABLE_GROUPS for o in BASELINES]
    for claim_id, measure, pairs, how in (
        ("skill_level_improvement", skill, all_pairs, "Σ|mean ω|; min over Group1, Group2 × DDPG, TD3, RTD3"),
        (
            "joint_stability_improvement",
            variance,
            [p for p in all_pairs if p != (2, "td3")],
            "Σ var ω; min over the same, TD3 in Group2 aside (reported apart)",
        ),
        ("td3_group2_stability", variance, [(2, "td3")], "Σ var ω; Group2, versus TD3"),
    ):

        def statistic(
            runs: Mapping[Hashable, np.ndarray],
            measure: Callable[[np.ndarray], float] = measure,
            pairs: list[tuple[int, str]] = pairs,
        ) -> float:
            return min(float(improvement(measure(runs[(g, "atrtd3")]), measure(runs[(g, o)]), False)) for g, o in pairs)

        value = statistic(omegas)
        (low, high), dropped = episode_bootstrap(omegas, statistic, n_resamples, seed)
        success = ", ".join(
            f"G{g} {a.upper()} {summary.loc[(g, a), 'success_rate']:.0%}"
            for g in PAPER_TABLE_GROUPS
            for a in ("atrtd3", *BASELINES)
        )
        notes = ["bootstrap over late-window episodes, one seed per group", f"late-window success rates: {success}"]
        if dropped:
            notes.append(f"{dropped} of {n_resamples} resamples dropped (zero reference)")
        notes += [t for t in twins if t.startswith(tuple(f"Group{g}:" for g in PAPER_TABLE_GROUPS))]
        rows.append(_claim_row(claims, claim_id, claim_id, value, low, high, how, notes, one_seed=True))
    return pd.DataFrame(rows).set_index("claim")


def _identical_runs(grid: pd.DataFrame) -> list[str]:
    """Notes on comparison runs that are the same run (e.g. RTD3 without a single rebirth is TD3)."""
    notes = []
    for group, runs in grid.groupby("group"):
        logs = {a: run["final_distance"].to_numpy() for a, run in runs.groupby("algorithm")}
        for i, a in enumerate(BASELINES):
            for b in BASELINES[i + 1 :]:
                if a in logs and b in logs and np.array_equal(logs[a], logs[b]):
                    notes.append(
                        f"Group{group}: {a.upper()} and {b.upper()} trained identically (one comparison counted twice)"
                    )
    return notes


def _claim_row(
    claims: pd.DataFrame,
    claim_id: str,
    label: str,
    value: float,
    low: float,
    high: float,
    how: str,
    notes: list[str],
    force_inconclusive: bool = False,
    one_seed: bool = False,
) -> dict[str, Any]:
    """One row of the claims report; a verdict that rests on one seed per group says so."""
    claim = claims.loc[claim_id]
    degenerate = not low < high
    judged = (
        "inconclusive" if force_inconclusive or degenerate else verdict(claim["kind"], float(claim["value"]), low, high)
    )
    return {
        "claim": label,
        "artefact": claim["artefact"],
        "statement": claim["statement"],
        "paper (%)": float(claim["value"]),
        "reproduced (%)": value,
        "95% CI low": low,
        "95% CI high": high,
        "verdict": f"{judged} (one seed per group)" if one_seed else judged,
        "how": how,
        "notes": "; ".join(notes),
    }


def load_study(
    root: str | Path, settings: Iterable[str], groups: Iterable[int] = SENSITIVITY_GROUPS, profile: str = "quick"
) -> pd.DataFrame:
    """The sensitivity study's ATRTD3 logs, with a setting column.

    Read from ``<root>/<setting>/<profile>/group<G>/atrtd3.csv``.
    """
    frames = []
    for setting in settings:
        for group in groups:
            path = Path(root) / setting / profile / f"group{group}" / "atrtd3.csv"
            if not path.exists():
                raise ValueError(f"missing sensitivity run {path}; train it with: replicate sensitivity")
            frames.append(read_log(path).assign(setting=setting, group=group, algorithm="atrtd3"))
    return pd.concat(frames, ignore_index=True)


def sensitivity_summary(study: pd.DataFrame, fraction: float = LATE_FRACTION) -> pd.DataFrame:
    """Per setting and group, over the late window: success rate, mean final distance, mean average
    score, and Fig. 11's skill level (Σ|mean ω|) and stability (Σ var ω)."""
    rows = []
    for (setting, group), run in study.groupby(["setting", "group"], sort=False):
        late = late_window(run, fraction)
        stats = joint_velocity_statistics(late)
        rows.append(
            {
                "setting": setting,
                "group": group,
                "success_rate": float(late["success"].mean()),
                "final_distance": float(late["final_distance"].mean()),
                "average_score": float(late["average_score"].mean()),
                "skill_level": skill_level(stats),
                "joint_stability": joint_stability(stats),
            }
        )
    return pd.DataFrame(rows).set_index(["setting", "group"])
