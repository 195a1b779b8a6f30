"""Why ATRTD3 falls late in training (exploratory): the confirmatory study's ATRTD3 runs, retrained
with the diagnostics log (:mod:`replication.domain.agents.diagnostics`) and with each of its
mechanisms off in turn, on seeds that collapsed and seeds that did not.

In the confirmatory study 8 of 26 ATRTD3 seeds end more than 0.2 below their best 500-episode
window (:func:`replication.domain.metrics.collapse`), against 2 of 26 TD3 seeds. The ``full``
arm is the committed run itself (its config hash), retrained with its diagnostics on the CPU kind
that trained it (an AMD EPYC with AVX2, native kernels), so that every arm pairs bitwise with the
committed run up to the mechanism switched off. Each switch keeps the random streams aligned: a
mechanism switched off still draws its random numbers (:mod:`replication.domain.agents.plasticity`).

The deciding study's diagnosis (:data:`DIAGNOSES` ``["third"]``) retrains four of its ATRTD3 runs at
256-256 in the full arm only: whether the plastic layer's weights still grow there.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from replication.experiments.preregistration import confirmatory_specs, last_look, load_preregistration
from replication.experiments.runs import RunSpec

__all__ = [
    "DIAGNOSES",
    "DIAGNOSIS_ARMS",
    "DIAGNOSIS_EVERY",
    "DIAGNOSIS_OUTPUT",
    "DIAGNOSIS_SEEDS",
    "Diagnosis",
    "diagnosis_specs",
]

DIAGNOSIS_ARMS: dict[str, Mapping[str, Any]] = {
    "full": {},
    "no_tetanic": {"tetanic_kappa": 0.0},
    "no_amnesia": {"amnesia_threshold": 0.0},
    "no_rebirth": {"rebirth_threshold": 0.0},
}
"""Each arm's change to ATRTD3's constants (``AgentConfig`` fields): none, or one mechanism off
(κ = 0: no weight stimulated; τ_a = 0: no row forgotten; a rebirth threshold of 0: no utilization
falls below it)."""

DIAGNOSIS_SEEDS = {"collapsed": (301, 302, 325), "kept": (305, 307, 321)}
"""Seeds of the confirmatory study: three whose ATRTD3 run collapsed most (best 500-episode window
0.66, 0.39, 0.66; last 0.00, 0.01, 0.02) and three that kept their level (0.73 → 0.72, 0.73 → 0.71,
0.74 → 0.71)."""

DIAGNOSIS_EVERY = 500
"""Updates between two diagnostics records (about 200 records in a run of 5,000 episodes)."""

DIAGNOSIS_OUTPUT = Path("data/diagnosis")
"""Where the arms train, one folder each."""


@dataclass(frozen=True)
class Diagnosis:
    """One study's diagnosis: the plan whose ATRTD3 runs it retrains, its seeds by why they were
    chosen, its arms (of :data:`DIAGNOSIS_ARMS`) and where they train."""

    preregistration: Path
    seeds: Mapping[str, tuple[int, ...]]
    arms: tuple[str, ...]
    output: Path

    @property
    def groups(self) -> list[int]:
        """Every seed, in the order of ``seeds``."""
        return [g for group in self.seeds.values() for g in group]


DIAGNOSES = {
    "first": Diagnosis(
        Path("data/confirmatory/preregistration.yaml"), DIAGNOSIS_SEEDS, tuple(DIAGNOSIS_ARMS), DIAGNOSIS_OUTPUT
    ),
    "third": Diagnosis(
        Path("data/confirmatory_third/preregistration.yaml"),
        {"named before the study": (437, 438, 439, 440)},
        ("full",),
        Path("data/diagnosis_third"),
    ),
}
"""Each diagnosis ``replicate diagnose --study`` trains. The first confirmatory study's: six seeds
chosen after the fact for how they ended, every arm. The deciding (third) study's: its first four
seeds, named before any of its runs had completed, so that nothing in how they ended chose them,
and the full arm only, to show whether tetanic stimulation's compounding growth of the plastic
layer's weights (8 to 22,438 on seed 301 at 64-64) persists at 256-256 (issue 42)."""


def diagnosis_specs(
    preregistration: Path,
    arms: Iterable[str] = tuple(DIAGNOSIS_ARMS),
    seeds: Iterable[int] = (*DIAGNOSIS_SEEDS["collapsed"], *DIAGNOSIS_SEEDS["kept"]),
    output: Path = DIAGNOSIS_OUTPUT,
) -> list[RunSpec]:
    """ATRTD3's runs of the confirmatory comparison for ``seeds``, in each of ``arms``
    (:data:`DIAGNOSIS_ARMS`), with the diagnostics log, under ``<output>/<arm>/``."""
    arms, seeds = list(arms), list(seeds)
    unknown = [a for a in arms if a not in DIAGNOSIS_ARMS]
    if unknown:
        raise ValueError(f"unknown diagnosis arm(s) {unknown}; expected some of {list(DIAGNOSIS_ARMS)}")
    plan = load_preregistration(preregistration)
    runs = confirmatory_specs(plan, ["comparison"], {"log_format": "compact"}, last_look(plan))
    committed = {s.group: s for s in runs if s.algorithm == "atrtd3"}
    missing = [g for g in seeds if g not in committed]
    if missing:
        raise ValueError(f"seeds {missing} are not the confirmatory study's; expected some of {sorted(committed)}")
    specs = []
    for arm in arms:
        for group in seeds:
            base = committed[group]
            agent = replace(base.config.agent, **DIAGNOSIS_ARMS[arm])
            config = replace(base.config, diagnostics_every=DIAGNOSIS_EVERY, agent=agent)
            specs.append(replace(base, config=config, output=Path(output) / arm, study=arm))
    return specs
