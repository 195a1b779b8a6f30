"""The notebooks' papermill parameters, checked in one call at the top of each notebook.

``papermill -p name value`` passes text unless the value reads as a number or a boolean, so that
``-p seeds [7]`` arrives as the string "[7]"; a bad value would otherwise surface cells later as
an unrelated pandas or numpy error. :func:`check_parameters` names the parameter, the value and
what was expected, before anything runs.

A notebook run with other parameters than the committed ones (:data:`COMMITTED`) writes its figures
and tables only where it is told: into the repository's ``figures/`` and ``data/tables/``, which
hold the committed artefacts, it refuses.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = ["COMMITTED", "COMMITTED_FOLDERS", "REPOSITORY", "check_parameters", "committed_parameters"]

REPOSITORY = Path(__file__).resolve().parents[2]
"""The repository the package runs from (an editable install's checkout)."""
COMMITTED_FOLDERS = (REPOSITORY / "figures", REPOSITORY / "data" / "tables")
"""Where the committed artefacts lie: a notebook with changed parameters may not write there."""


def committed_parameters() -> dict[str, Any]:
    """The parameters the committed artefacts were made with, as every notebook's parameters cell
    sets them (tested), from the library where it names them: the quick profile's grid, the paper's
    groups, the late window's fraction (:data:`~replication.domain.metrics.LATE_FRACTION`)."""
    from replication.domain.metrics import LATE_FRACTION
    from replication.experiments.seeds import GROUPS, PAPER_TABLE_GROUPS
    from replication.experiments.tuning import TUNING_TRIALS

    return {
        "profile": "quick",
        "seeds": list(GROUPS),
        "reading": "",
        "groups": list(PAPER_TABLE_GROUPS),
        "fig10_groups": list(PAPER_TABLE_GROUPS),
        "late_fraction": LATE_FRACTION,
        "smoothing": 50,
        "n_resamples": 2000,
        "n_poses": 1000,
        "n_targets": 1000,
        "dh_table": "paper",
        "target_mode": "fixed",
        "planned_trials": TUNING_TRIALS,
        "runs_dir": "../data/runs",
        "studies_dir": "../data/studies",
        "sensitivity_dir": "../data/sensitivity",
        "pilot_dir": "../data/pilot",
        "tuning_dir": "../data/tuning",
        "held_out_dir": "../data/held_out",
        "confirmatory_dir": "../data/confirmatory",
        "confirmatory_second_dir": "../data/confirmatory_second",
        "confirmatory_third_dir": "../data/confirmatory_third",
        "formats": ["pdf", "svg", "png"],
    }


COMMITTED = committed_parameters()
"""The committed artefacts' parameters (:func:`committed_parameters`)."""


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _positive_ints(value: Any) -> bool:
    return (
        isinstance(value, list)
        and len(value) > 0
        and all(_is_int(v) and v >= 1 for v in value)
        and len(set(value)) == len(value)
    )


def _profiles() -> list[str]:
    from replication.experiments.profiles import PROFILES

    return list(PROFILES)


def _readings() -> list[str]:
    from replication.experiments.readings import READINGS

    return list(READINGS)


def _formats() -> tuple[str, ...]:
    from replication.publish.figures import FORMATS

    return FORMATS


def _dh_tables() -> list[str]:
    from replication.domain.kinematics import DH_TABLES

    return sorted(DH_TABLES)


def _target_modes() -> tuple[str, ...]:
    from replication.domain.env.config import TARGET_MODES

    return TARGET_MODES


_SEEDS = (_positive_ints, "a list of distinct positive integers, e.g. [1, 2, 3, 4]")
_COUNT = (lambda v: _is_int(v) and v >= 1, "a positive integer")
_FOLDER = (lambda v: isinstance(v, str) and v != "", "a folder path (text)")

_RULES: dict[str, tuple[Callable[[Any], bool], Callable[[], str] | str]] = {
    "profile": (lambda v: v in _profiles(), lambda: f"one of {_profiles()}"),
    "seeds": _SEEDS,
    "reading": (lambda v: v == "" or v in _readings(), lambda: f'"" (the grid) or a reading, one of {_readings()}'),
    "groups": _SEEDS,
    "fig10_groups": _SEEDS,
    "late_fraction": (
        lambda v: isinstance(v, (int, float)) and not isinstance(v, bool) and 0 < v <= 1,
        "a fraction in (0, 1]",
    ),
    "smoothing": _COUNT,
    "n_resamples": _COUNT,
    "n_poses": _COUNT,
    "n_targets": _COUNT,
    "seed": (_is_int, "an integer"),
    "formats": (
        lambda v: isinstance(v, list) and len(v) > 0 and all(f in _formats() for f in v),
        lambda: f"a non-empty list among {list(_formats())}",
    ),
    "dh_table": (lambda v: v in _dh_tables(), lambda: f"one of {_dh_tables()}"),
    "target_mode": (lambda v: v in _target_modes(), lambda: f"one of {list(_target_modes())}"),
    "runs_dir": _FOLDER,
    "figures_dir": _FOLDER,
    "tables_dir": _FOLDER,
    "studies_dir": _FOLDER,
    "sensitivity_dir": _FOLDER,
    "pilot_dir": _FOLDER,
    "tuning_dir": _FOLDER,
    "held_out_dir": _FOLDER,
    "confirmatory_dir": _FOLDER,
    "confirmatory_second_dir": _FOLDER,
    "confirmatory_third_dir": _FOLDER,
    "planned_trials": _COUNT,
}


def check_parameters(**parameters: Any) -> None:
    """ValueError for the first parameter whose value is not what the notebooks expect (names not
    listed here are not checked); then for a changed parameter whose artefacts would go into the
    committed folders (:data:`COMMITTED_FOLDERS`), naming both and how to write elsewhere."""
    _check_values(parameters)
    changed = [n for n, v in parameters.items() if n in COMMITTED and v != COMMITTED[n]]
    into = [n for n in ("figures_dir", "tables_dir") if n in parameters and _committed_folder(parameters[n])]
    if changed and into:
        name, folder = changed[0], into[0]
        raise ValueError(
            f"notebook parameter {name} = {parameters[name]!r} is not the committed {COMMITTED[name]!r}, and "
            f"{folder} = {parameters[folder]!r} holds the committed artefacts: write elsewhere with "
            "-p figures_dir OUT/figures -p tables_dir OUT/tables (OUT outside the repository)"
        )


def _committed_folder(value: Any) -> bool:
    return isinstance(value, str) and Path(value).resolve() in COMMITTED_FOLDERS


def _check_values(parameters: dict[str, Any]) -> None:
    for name, value in parameters.items():
        if name not in _RULES:
            continue
        ok, expected = _RULES[name]
        if ok(value):
            continue
        wanted = expected() if callable(expected) else expected
        hint = ""
        if isinstance(value, str) and value.lstrip().startswith("["):
            hint = f" (papermill -p passes text: give a list with -y '{name}: {value}')"
        raise ValueError(f"notebook parameter {name} = {value!r} ({type(value).__name__}); expected {wanted}{hint}")
