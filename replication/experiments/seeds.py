"""Seeds: the paper's four groups (§4.5), the seed each group derives from, and the disjoint blocks
that keep every kind of experiment on seeds of its own.

A *group* is one seed: it fixes the initial weights (the same for all four algorithms), the target
and the random streams.
"""

from __future__ import annotations

from collections.abc import Iterable

from replication.common.names import ALGORITHM_NAMES

__all__ = ["GROUPS", "PAPER_TABLE_GROUPS", "SEED_BLOCKS", "check_grid", "group_seed", "seed_list"]

GROUPS = (1, 2, 3, 4)
"""The paper's four randomised experimental groups (Group1 … Group4)."""

PAPER_TABLE_GROUPS = (1, 2)
"""The groups of Fig. 10, Tables 2–3 and Fig. 11 (Group1 and Group2)."""

SEED_BLOCKS: dict[str, range] = {
    "readings": range(1, 101),
    "pilot": range(101, 201),
    "tuning": range(201, 301),
    "confirmatory": range(301, 1001),
}
"""Which seeds each kind of experiment may use, disjoint so that no seed serves two purposes: the
grid and the readings study use seeds from 1 (the paper's Group1–4 first), the pilot 101–200, the
tuning 201–300, a confirmatory study 301 on. Ours."""


def group_seed(group: int) -> int:
    """The seed of Group ``group``: initial weights, target and random streams all derive from it.

    Groups beyond the paper's four are further seeds of the same kind (seed k is Group k)."""
    return 2021 + group


def seed_list(values: Iterable[int]) -> list[int]:
    """The seeds (groups) a command names: one number N means seeds 1 … N, several are a list.

    ``--seeds 20`` is seeds 1–20, ``--seeds 3 5 8`` those three; seed k ≤ 4 is the paper's Group k."""
    values = list(values)
    if any(isinstance(v, bool) or not isinstance(v, int) or v < 1 for v in values) or not values:
        raise ValueError(f"seeds must be positive integers (a count N for seeds 1…N, or a list), got {values}")
    seeds = list(range(1, values[0] + 1)) if len(values) == 1 else values
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"seeds must be distinct, got {seeds}")
    return seeds


def check_grid(groups: Iterable[int], algorithms: Iterable[str]) -> tuple[list[int], list[str]]:
    """Validated lists of groups (seeds: any positive integers, the paper's are 1–4) and algorithms
    (before any training starts)."""
    groups = list(groups)
    bad_groups = [g for g in groups if isinstance(g, bool) or not isinstance(g, int) or g < 1]
    if bad_groups or len(set(groups)) != len(groups):
        raise ValueError(f"groups (seeds) must be distinct positive integers, got {groups}")
    algorithms = list(algorithms)
    bad = [a for a in algorithms if a not in ALGORITHM_NAMES]
    if bad:
        raise ValueError(f"unknown algorithm(s) {bad}; expected some of {list(ALGORITHM_NAMES)}")
    return groups, algorithms
