"""Named sets of per-algorithm constants (``--constants``): the configuration's defaults, or the
tuning's best, read from ``tuned.json`` beside this module.

``tuned.json`` is generated from the tuning database (``replicate tune --export``, which
:func:`replication.experiments.tuning.tuned_constants` computes), never written by hand; a test
regenerates it from the committed database and compares.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

__all__ = [
    "CONSTANTS",
    "DECIDING",
    "DECIDING_FILE",
    "DECIDING_KEPT",
    "SECOND_ROUND",
    "THIRD_ROUND",
    "TUNED",
    "TUNED_FILE",
    "TUNED_TD3_BASE",
    "constant_overrides",
    "on_td3_base",
    "read_tuned",
]

TUNED_FILE = Path(__file__).with_name("tuned.json")
"""The tuning's best constants per round and algorithm, generated from the tuning database."""


def read_tuned(path: Path = TUNED_FILE) -> dict[str, dict[str, dict[str, object]]]:
    """Per round (``first``, ``second``) and algorithm: the settings of its best complete trial."""
    rounds: dict[str, dict[str, dict[str, object]]] = json.loads(Path(path).read_text())
    return rounds


_ROUNDS = read_tuned()

TUNED: dict[str, dict[str, object]] = _ROUNDS["first"]
"""Each algorithm's best constants from its equal-budget search (``replicate tune``, the SQLite
database under ``data/tuning``): the settings of its best trial on the tuning seeds."""


def on_td3_base(best: dict[str, dict[str, object]]) -> dict[str, dict[str, object]]:
    """``best`` with ATRTD3's searched settings laid over TD3's (its learning rates and noise), once
    ATRTD3's search is complete; the other algorithms' as they are."""
    if "atrtd3" not in best:
        return dict(best)
    return {**best, "atrtd3": {**best["td3"], **best["atrtd3"]}}


TUNED_TD3_BASE: dict[str, dict[str, object]] = on_td3_base(TUNED)
"""The tuned constants, with ATRTD3 built on tuned TD3: TD3's learning rates and exploration noise
(its search did not vary them, and ATRTD3 is TD3 plus its mechanisms) and its own tuned T, κ, τ_a, k
and rebirth threshold. The confirmatory study's constants: the comparison with TD3 then differs by
ATRTD3's mechanisms alone. It gives ATRTD3 TD3's eight trials on top of its own. Ours."""

SECOND_ROUND: dict[str, dict[str, object]] = on_td3_base(_ROUNDS.get("second", {}))
"""The second round's best (issue 30): TD3's learning rates and noise, and ATRTD3's constants searched
on them, once each search is complete (until then a run of it refuses, naming ``replicate tune``)."""

THIRD_ROUND: dict[str, dict[str, object]] = dict(_ROUNDS.get("third", {}))
"""The third round's best (issue 42), each algorithm's own: ATRTD3 searched its learning rates and
noise with its constants, so nothing is laid over TD3's. Empty until each search is complete."""

DECIDING_FILE = Path(__file__).with_name("deciding.json")
"""The deciding study's constants, generated from the third round's held-out runs
(``replicate held-out --round third --export``, :func:`~replication.experiments.tuning.held_out_choice`)."""


def _deciding(path: Path = DECIDING_FILE, field: str = "constants") -> dict[str, Any]:
    if not path.exists():
        return {}
    choice: dict[str, dict[str, Any]] = json.loads(path.read_text())
    return {algorithm: entry[field] for algorithm, entry in choice.items()}


DECIDING: dict[str, dict[str, object]] = _deciding()
"""The constants the deciding study trains (issue 42): per algorithm, its third-round best, or its
defaults where they scored higher on the held-out seeds. Empty until the held-out runs are in."""

DECIDING_KEPT: dict[str, str] = _deciding(field="kept")
"""Per algorithm, which constants the deciding study kept: ``third_round`` or ``defaults``."""

CONSTANTS: dict[str, dict[str, dict[str, object]]] = {
    "defaults": {},
    "tuned": TUNED,
    "tuned_td3_base": TUNED_TD3_BASE,
    "second_round": SECOND_ROUND,
    "third_round": THIRD_ROUND,
    "deciding": DECIDING,
}
"""Named sets of per-algorithm constants (``--constants``): the configuration's own defaults, the
tuning's best, the tuning's best with ATRTD3 on TD3's tuned learning rates and noise, the second
round's best (ATRTD3 on its round's TD3), the third round's (each its own, on the deciding base), or
the deciding study's (the third round's, each kept or not by its held-out runs)."""


def constant_overrides(constants: str, algorithm: str) -> dict[str, object]:
    """The overrides that give ``algorithm`` the named ``constants`` (:data:`CONSTANTS`), by field name."""
    if constants not in CONSTANTS:
        raise ValueError(f"unknown constants {constants!r}; expected one of {list(CONSTANTS)}")
    chosen = CONSTANTS[constants]
    if constants != "defaults" and algorithm not in chosen:
        if constants == "deciding":
            raise ValueError(
                f"no deciding constants for {algorithm!r} yet; run: replicate held-out --round third, "
                "then replicate held-out --round third --export"
            )
        rounds = {"second_round": " --round second", "third_round": " --round third"}.get(constants, "")
        raise ValueError(
            f"no {constants} constants for {algorithm!r} yet (tuned: {sorted(chosen)}); run: replicate tune "
            f"--algorithm {algorithm}{rounds}, then replicate tune --export"
        )
    return dict(sorted(chosen.get(algorithm, {}).items()))
