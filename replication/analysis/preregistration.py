"""The confirmatory study's pre-registration (issue 22): a YAML file committed before any of the
study's runs, which says what will be trained and how it will be judged. The analysis reads it;
:func:`load_preregistration` refuses a file that leaves a decision open or contradicts the package
(an unknown setting, algorithm or endpoint, seeds outside the confirmatory block, α outside (0, 1)),
so that nothing is decided after the data are in.

Endpoints are per-seed measures of a run:

- ``late_success``: the late-window Case-1 share (the primary endpoint of the tuning,
  :data:`~replication.experiments.tuning.ENDPOINT`), higher is better;
- ``restricted_episodes_to_90``: the episode at which the rolling Case-1 share first reaches 90%,
  a run that never does counting as the horizon (its length): the restricted mean time to the goal,
  lower is better.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from replication.analysis.evidence import episodes_to_share
from replication.domain.metrics import late_window_width
from replication.experiments.design import ALGORITHM_NAMES, CONSTANTS, PILOT, SEED_BLOCKS

__all__ = [
    "CORRECTIONS",
    "ENDPOINTS",
    "Endpoint",
    "Preregistration",
    "endpoint_value",
    "load_preregistration",
]

ENDPOINTS = {"late_success": True, "restricted_episodes_to_90": False}
"""The endpoints a pre-registration may name, each with whether higher is better."""

CORRECTIONS = ("holm", "benjamini-hochberg")


@dataclass(frozen=True)
class Endpoint:
    """One pre-registered endpoint: the smallest effect of interest and the equivalence margin (in
    the endpoint's unit), and the direction that is better."""

    name: str
    smallest_effect: float
    margin: float
    higher_is_better: bool


@dataclass(frozen=True)
class Preregistration:
    """What the confirmatory study trains and how it judges it (the file's fields, checked)."""

    question: str
    setting: str
    constants: str
    seeds: tuple[int, ...]
    runs_dir: Path
    primary: tuple[str, str]
    endpoints: tuple[Endpoint, ...]
    secondary: tuple[tuple[str, str], ...]
    alpha: float
    primary_correction: str
    secondary_correction: str
    resamples: int
    power_target: float
    controls: dict[str, dict[str, Any]]


def _require(raw: dict, key: str, path: Path) -> Any:
    if key not in raw:
        raise ValueError(f"{path}: the pre-registration leaves {key!r} open; every field must be decided")
    return raw[key]


def load_preregistration(path: str | Path) -> Preregistration:
    """The pre-registration at ``path``, checked field by field (ValueError naming the field)."""
    import yaml

    path = Path(path)
    raw = yaml.safe_load(path.read_text())
    if not isinstance(raw, dict):
        raise ValueError(f"{path}: a pre-registration is a mapping of fields, got {type(raw).__name__}")
    setting = _require(raw, "setting", path)
    if setting not in PILOT:
        raise ValueError(f"{path}: setting {setting!r} is not a pilot setting; expected one of {list(PILOT)}")
    constants = _require(raw, "constants", path)
    if constants not in CONSTANTS:
        raise ValueError(f"{path}: constants {constants!r}; expected one of {list(CONSTANTS)}")
    seeds_raw = _require(raw, "seeds", path)
    seeds = tuple(range(int(seeds_raw["first"]), int(seeds_raw["first"]) + int(seeds_raw["count"])))
    block = SEED_BLOCKS["confirmatory"]
    if not seeds or seeds[0] not in block or seeds[-1] not in block:
        raise ValueError(
            f"{path}: seeds {seeds[0]}–{seeds[-1]} must lie in the confirmatory block {block.start}–{block.stop - 1}"
        )
    comparisons = [tuple(_require(raw, "primary", path)), *map(tuple, raw.get("secondary", []))]
    for pair in comparisons:
        if len(pair) != 2 or not set(pair) <= set(ALGORITHM_NAMES) or pair[0] == pair[1]:
            raise ValueError(
                f"{path}: comparison {list(pair)} must name two different algorithms of {list(ALGORITHM_NAMES)}"
            )
    endpoints = []
    for name, spec in _require(raw, "endpoints", path).items():
        if name not in ENDPOINTS:
            raise ValueError(f"{path}: endpoint {name!r}; expected some of {list(ENDPOINTS)}")
        effect, margin = float(spec["smallest_effect"]), float(spec["margin"])
        if not (effect > 0 and margin > 0):
            raise ValueError(f"{path}: endpoint {name!r} needs a positive smallest effect and margin")
        endpoints.append(Endpoint(name, effect, margin, ENDPOINTS[name]))
    if not 1 <= len(endpoints) <= 2:
        raise ValueError(f"{path}: one or two primary endpoints, got {len(endpoints)}")
    alpha = float(_require(raw, "alpha", path))
    if not 0 < alpha < 1:
        raise ValueError(f"{path}: alpha must lie in (0, 1), got {alpha}")
    corrections = _require(raw, "corrections", path)
    for key in ("primary", "secondary"):
        if corrections.get(key) not in CORRECTIONS:
            raise ValueError(f"{path}: corrections.{key} {corrections.get(key)!r}; expected one of {list(CORRECTIONS)}")
    return Preregistration(
        question=str(_require(raw, "question", path)),
        setting=setting,
        constants=constants,
        seeds=seeds,
        runs_dir=Path(_require(raw, "runs_dir", path)),
        primary=comparisons[0],
        endpoints=tuple(endpoints),
        secondary=tuple(comparisons[1:]),
        alpha=alpha,
        primary_correction=corrections["primary"],
        secondary_correction=corrections["secondary"],
        resamples=int(raw.get("resamples", 10_000)),
        power_target=float(_require(raw, "power", path)["target"]),
        controls=dict(_require(raw, "controls", path)),
    )


def endpoint_value(name: str, success: Any, fraction: float = 0.1) -> float:
    """Endpoint ``name`` of one run from its per-episode Case-1 outcomes (``success``, in order)."""
    success = np.asarray(success, dtype=np.float64)
    if name == "late_success":
        return float(success[-int(late_window_width(len(success), fraction)) :].mean())
    if name == "restricted_episodes_to_90":
        return float(min(episodes_to_share(success, 0.9), len(success)))
    raise ValueError(f"unknown endpoint {name!r}; expected one of {list(ENDPOINTS)}")
