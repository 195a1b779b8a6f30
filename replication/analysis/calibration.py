"""The positive control's calibration, read (issue 30; exploratory): how much each handicap of TD3's
learning rates costs it, on the calibration's own seeds, and which one the second pre-registration
plants (:mod:`replication.experiments.calibration`).

Each handicap is compared with TD3 at its base (its second-round tuned constants), seed by seed, on
the second study's primary endpoints. The plan takes the handicap whose mean effect on the late
share lies nearest the smallest effect of interest (declared in the calibration's module before its
runs), and states the power with which the study's seeds would detect it, resampling the
calibration's per-seed differences as they are (eight seeds: a rough figure, not a test).

The deciding study's calibration (issue 42) is read the same way on its two primaries
(:func:`load_deciding_calibration`, :func:`deciding_calibration_table`): its plan plants the handicap
whose mean effect on the late share lies nearest the smallest effect of interest, the late share's
margin (:func:`chosen_factor`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from replication.analysis.confirmatory import paired_differences, per_seed_endpoints, power, power_error
from replication.analysis.evidence import load_complete_runs
from replication.experiments.calibration import (
    DECIDING_FACTORS,
    FRACTIONS,
    calibration_specs,
    deciding_calibration_specs,
    deciding_setting_name,
    setting_name,
)
from replication.experiments.constants import CONSTANTS, DECIDING_KEPT
from replication.experiments.readings import THIRD_HELD_OUT, reading_specs
from replication.experiments.runs import RunSpec

__all__ = [
    "CALIBRATION_ENDPOINTS",
    "DECIDING_ENDPOINTS",
    "calibration_table",
    "chosen_factor",
    "chosen_handicap",
    "deciding_calibration_table",
    "held_out_kept_specs",
    "load_calibration",
    "load_deciding_calibration",
    "load_held_out_kept",
]

CALIBRATION_ENDPOINTS = ("late_success", "restricted_episodes_to_50")
"""The endpoints a handicap is measured on: the second study's primaries."""


def load_calibration(root: str | Path = "data/calibration") -> pd.DataFrame:
    """The calibration's per-seed endpoints (index setting, algorithm, group; one column per
    :data:`CALIBRATION_ENDPOINTS`), from its complete runs under ``root``, TD3's base being its
    second-round best (:data:`~replication.experiments.constants.SECOND_ROUND`)."""
    base = CONSTANTS["second_round"].get("td3")
    if base is None:
        raise ValueError(
            "TD3's second tuning round is not complete; run: replicate tune --algorithm td3 --round second"
        )
    missing = f"no complete calibration run under {root}; train them with: replicate calibrate"
    logs, _ = load_complete_runs(calibration_specs(base, root), "setting", missing)
    return per_seed_endpoints(logs, CALIBRATION_ENDPOINTS, ["setting", "algorithm", "group"])


def calibration_table(
    values: pd.DataFrame, seeds: int, alpha: float = 0.05, n_simulations: int = 20_000, seed: int = 0
) -> pd.DataFrame:
    """Per handicap (``fraction`` of the way to the default rates) and endpoint: the mean paired
    difference handicap − base, its SD, how many seeds did worse, and the power of the two-sided
    signed-rank test at ``seeds`` seeds, resampling those differences as they are (with its
    Monte-Carlo error)."""
    rows = []
    for fraction in FRACTIONS:
        for endpoint in CALIBRATION_ENDPOINTS:
            d = paired_differences(values[endpoint], (setting_name(fraction), "td3"), (setting_name(0.0), "td3"))
            detected = power(d, float(d.mean()), seeds, alpha, n_simulations, seed)
            rows.append(
                {
                    "fraction": fraction,
                    "endpoint": endpoint,
                    **_effect(d, higher_is_better=endpoint == "late_success"),
                    "power_at": seeds,
                    "power": detected,
                    "mc_error": power_error(detected, n_simulations),
                }
            )
    return pd.DataFrame(rows)


def _effect(d: np.ndarray, higher_is_better: bool) -> dict[str, float | int]:
    """A handicap's paired differences handicap − base in a table's columns: how many seeds, their
    mean and SD, and how many seeds did worse."""
    worse = d < 0 if higher_is_better else d > 0
    return {
        "seeds": len(d),
        "mean_difference": float(d.mean()),
        "sd": float(np.std(d, ddof=1)),
        "seeds_worse": int(worse.sum()),
    }


def _nearest(table: pd.DataFrame, column: str, smallest_effect: float) -> float:
    """The ``column`` value of the row (in ``table``'s order) whose mean effect on the late share lies
    nearest −``smallest_effect``; the first of two equally near."""
    late = table[table["endpoint"] == "late_success"]
    distance = (late["mean_difference"] + smallest_effect).abs()
    return float(late.loc[distance.sort_values(kind="stable").index[0], column])


def chosen_handicap(table: pd.DataFrame, smallest_effect: float) -> float:
    """The fraction whose mean effect on the late share lies nearest −``smallest_effect`` (a handicap
    the size of the effect the study must detect); the smaller fraction of two equally near."""
    return _nearest(table.sort_values("fraction", kind="stable"), "fraction", smallest_effect)


DECIDING_ENDPOINTS = ("late_success", "early_success")
"""The deciding study's primaries, on which its handicaps are measured."""


def held_out_kept_specs(
    algorithm: str, held_out: str | Path = "data/held_out_third", kept: str | None = None
) -> list[RunSpec]:
    """``algorithm``'s held-out runs under ``held_out`` at its ``kept`` constants (``third_round`` or
    ``defaults``; default: those the deciding study kept,
    :data:`~replication.experiments.constants.DECIDING_KEPT`): the deciding study's own configuration
    on the held-out seeds. ValueError, naming the commands, while the constants are not chosen."""
    if kept is None and algorithm not in DECIDING_KEPT:
        raise ValueError(
            f"the deciding constants of {algorithm!r} are not chosen yet; run: replicate held-out --round third, "
            "then replicate held-out --round third --export"
        )
    constants = DECIDING_KEPT[algorithm] if kept is None else kept
    name = next((name for name, r in THIRD_HELD_OUT.items() if r.constants == constants), None)
    if name is None:
        raise ValueError(
            f"the constants {constants!r} of {algorithm!r} are none that a held-out setting trains; expected one "
            f"of {[r.constants for r in THIRD_HELD_OUT.values()]}"
        )
    specs = reading_specs(THIRD_HELD_OUT, [name], None, held_out, "held-out setting")
    return [s for s in specs if s.algorithm == algorithm]


def load_held_out_kept(
    algorithm: str, held_out: str | Path = "data/held_out_third", kept: str | None = None
) -> pd.DataFrame:
    """The deciding primaries (:data:`DECIDING_ENDPOINTS`) per seed (index group) of ``algorithm``'s
    held-out runs at its kept constants (:func:`held_out_kept_specs`), every one complete (ValueError
    otherwise): its level and its spread at the deciding study's configuration (on six seeds a rough
    one), for the design's sensitivity (``deciding.design_table(other=)``) and the ceiling."""
    specs = held_out_kept_specs(algorithm, held_out, kept)
    missing = [s.name for s in specs if not s.recorded_complete]
    if missing:
        raise ValueError(
            f"{len(missing)} of the {len(specs)} held-out {algorithm} runs under {held_out} are not complete "
            f"({missing[0]} first); train them with: replicate held-out --round third"
        )
    logs, _ = load_complete_runs(specs, "setting", f"no complete held-out {algorithm} run under {held_out}")
    return per_seed_endpoints(logs, DECIDING_ENDPOINTS, ["group"])


def load_deciding_calibration(
    root: str | Path = "data/calibration_third", held_out: str | Path = "data/held_out_third"
) -> pd.DataFrame:
    """The deciding calibration's per-seed primaries (index setting, algorithm, group): each handicap's
    complete runs under ``root``, and its base, ``td3_base``: TD3's held-out runs under ``held_out`` at
    the constants the deciding study kept (the same configuration on the same seeds)."""
    base = held_out_kept_specs("td3", held_out)
    handicaps = deciding_calibration_specs(CONSTANTS["deciding"]["td3"], root)
    missing = f"no complete deciding-calibration run under {root}; train them with: replicate calibrate --round third"
    logs, _ = load_complete_runs(handicaps, "setting", missing)
    base_logs, _ = load_complete_runs(base, "setting", f"no complete held-out TD3 run under {held_out}")
    logs = pd.concat([logs, base_logs.assign(setting="td3_base")], ignore_index=True)
    return per_seed_endpoints(logs, DECIDING_ENDPOINTS, ["setting", "algorithm", "group"])


def deciding_calibration_table(values: pd.DataFrame) -> pd.DataFrame:
    """Per handicap (its learning-rate ``factor``) and primary: the mean paired difference handicap −
    base, its SD, and how many seeds did worse (of those both have)."""
    rows = []
    for factor in DECIDING_FACTORS:
        for endpoint in DECIDING_ENDPOINTS:
            d = paired_differences(values[endpoint], (deciding_setting_name(factor), "td3"), ("td3_base", "td3"))
            rows.append({"factor": factor, "endpoint": endpoint, **_effect(d, higher_is_better=True)})
    return pd.DataFrame(rows)


def chosen_factor(table: pd.DataFrame, smallest_effect: float) -> float:
    """The handicap (:func:`deciding_calibration_table`) whose mean effect on the late share lies
    nearest −``smallest_effect``; the milder of two equally near."""
    return _nearest(table.sort_values("factor", ascending=False, kind="stable"), "factor", smallest_effect)
