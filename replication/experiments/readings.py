"""What to train beyond the paper's grid: readings of the paper where it is silent or contradicts
itself, the sensitivity study, the pilot of the paper-like task, the held-out comparison and the SB3
peer's runs. Each is a table of :class:`Reading`: overrides of the ``study`` profile, the algorithms
it trains and its seeds. All of it is our design.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, replace
from pathlib import Path

from replication.common.names import ALGORITHM_NAMES
from replication.experiments.constants import constant_overrides
from replication.experiments.profiles import Overrides, override_words, resolve_config
from replication.experiments.runs import RunSpec, config_hash
from replication.experiments.seeds import SEED_BLOCKS, check_grid

__all__ = [
    "BASES",
    "BASE_PILOT_SEEDS",
    "DECIDING_BASE",
    "HELD_OUT",
    "HELD_OUT_SEEDS",
    "PAPER_LIKE",
    "PEER",
    "PEER_READINGS",
    "PILOT",
    "PILOT_EPISODES",
    "PILOT_PEER",
    "PILOT_SEEDS",
    "PILOT_SETTINGS",
    "READINGS",
    "SENSITIVITY",
    "SENSITIVITY_EPISODES",
    "SENSITIVITY_GROUPS",
    "SENSITIVITY_KERNELS",
    "STUDY_PROFILE",
    "THIRD_HELD_OUT",
    "THIRD_HELD_OUT_SEEDS",
    "TRAINED_READINGS",
    "TUNING_SETTING",
    "USED_ONLY_BY",
    "Reading",
    "distinct_runs",
    "peer_specs",
    "reading_specs",
    "sensitivity_specs",
    "stand_in",
    "study_specs",
]

STUDY_PROFILE = "study"
"""The profile every reading overrides (:data:`~replication.experiments.profiles.PROFILES`)."""

SENSITIVITY: dict[str, Overrides] = {
    "defaults": {},
    "no_plasticity": {"agent.tetanic_kappa": 0, "agent.amnesia_threshold": 0},
    "no_tetanic": {"agent.tetanic_kappa": 0},
    "no_amnesia": {"agent.amnesia_threshold": 0},
    "strong_tetanic": {"agent.tetanic_kappa": 1, "agent.tetanic_top_t": 256},
    "strong_amnesia": {"agent.amnesia_threshold": 0.01, "agent.amnesia_k": 0.1},
}
"""The sensitivity study of ATRTD3's four constants (T, κ, τ_a, k, which the paper does not give), as overrides of the
``quick`` profile: each mechanism off, both off (RTD3 with ATRTD3's random streams), and each ten
times stronger. It shows how much the mechanisms matter; the defaults were not tuned on it."""

SENSITIVITY_KERNELS = "native"
"""The sensitivity study's kernel mode: it was trained, and committed, before the portable mode existed
(the quick profile it overrides now trains portable)."""

SENSITIVITY_GROUPS = (1, 2)
"""The groups the sensitivity study trains (``replicate sensitivity``'s default; notebook 09 reads them)."""

SENSITIVITY_EPISODES = 600
"""Episodes per run of the sensitivity study (``replicate sensitivity``'s default)."""


def sensitivity_specs(
    groups: Iterable[int] = SENSITIVITY_GROUPS,
    episodes: int = SENSITIVITY_EPISODES,
    output: str | Path = "data/sensitivity",
    profile: str = "quick",
) -> list[RunSpec]:
    """The study's runs: ATRTD3 in ``groups`` for each setting of :data:`SENSITIVITY`, ``episodes`` long,
    under ``<output>/<setting>/``."""
    groups, _ = check_grid(groups, ["atrtd3"])
    run = {"episodes": episodes, "kernels": SENSITIVITY_KERNELS}
    return [
        RunSpec(profile, g, "atrtd3", resolve_config(profile, {**changes, **run}), Path(output) / name, study=name)
        for name, changes in SENSITIVITY.items()
        for g in groups
    ]


USED_ONLY_BY: dict[str, tuple[str, ...]] = {
    **{f"agent.{name}": ("rtd3", "atrtd3") for name in ("rebirth_threshold", "rebirth_window", "rebirth_variant")},
    **{
        f"agent.{name}": ("atrtd3",)
        for name in (
            "plastic_layers",
            "tetanic_top_t",
            "tetanic_kappa",
            "tetanic_selection",
            "amnesia_threshold",
            "amnesia_k",
        )
    },
}
"""The configuration fields that only some algorithms read (RTD3's rebirth; ATRTD3's plasticity, on top of
it); every other field is read by all four (:meth:`Reading.borrows`)."""


@dataclass(frozen=True)
class Reading:
    """One reading of the paper where it is silent or contradicts itself: overrides of the ``study``
    profile, the algorithms it concerns and its default number of seeds."""

    overrides: Overrides
    doc: str
    seeds: int = 10
    algorithms: tuple[str, ...] = ALGORITHM_NAMES
    first_seed: int = 1
    """Its seeds are ``seeds`` consecutive ones from this (a pilot's lie apart from the study's)."""
    constants: str = "defaults"
    """The constants each algorithm trains with on top of the overrides: a key of
    :data:`~replication.experiments.constants.CONSTANTS`."""

    @property
    def seed_list(self) -> list[int]:
        """Its default seeds."""
        return list(range(self.first_seed, self.first_seed + self.seeds))

    @property
    def words(self) -> str:
        """Its overrides as ``--set`` texts, for a reader (``(the defaults)`` for none)."""
        return ", ".join(override_words(self.overrides)) or "(the defaults)"

    def borrows(self, algorithm: str) -> bool:
        """Whether ``algorithm``'s runs in this reading are its runs in the base reading: true when the
        reading does not train it and every field it changes is one that ``algorithm`` does not use
        (:data:`USED_ONLY_BY`; e.g. TD3 for an ATRTD3 control). A field every algorithm uses
        (``agent.hidden_sizes``, ``agent.reward_rewrite``, the task's) changes what each one is."""
        if algorithm in self.algorithms:
            return False
        return all(algorithm not in USED_ONLY_BY.get(name, ALGORITHM_NAMES) for name in self.overrides)


READINGS: dict[str, Reading] = {
    "base": Reading({}, "today's defaults: one fixed target per run, ξ = 0.05, success ends the episode, λ_p = 10", 20),
    "paper_like": Reading(
        {"env.target_mode": "per_episode", "env.terminate_on_success": False},
        "the most paper-like combination: a new target every episode (§4.3), every episode 20 steps (T_stop = 20)",
        20,
    ),
    "per_episode_targets": Reading({"env.target_mode": "per_episode"}, "a new target every episode (§4.3)"),
    "wide_targets": Reading({"env.target_fraction": 1.0}, "targets spread twice as far (target_fraction 1.0)"),
    "strict_stop": Reading({"env.stop_threshold": 0.005}, "ξ = 0.005 rad/s: stopping must be ten times stricter"),
    "no_early_end": Reading(
        {"env.terminate_on_success": False}, "no early termination: every episode 20 steps, judged at step 20"
    ),
    "no_progress_reward": Reading({"env.progress_weight": 0}, "λ_p = 0: the step reward is −d_t alone"),
    "frequent_rebirth": Reading(
        {"agent.rebirth_threshold": 0.4},
        "Mini_utilization 0.4 instead of 0.2, so that RTD3's rebirth fires regularly",
        algorithms=("rtd3", "atrtd3"),
    ),
    "no_tetanic": Reading({"agent.tetanic_kappa": 0}, "ATRTD3 without tetanic stimulation", algorithms=("atrtd3",)),
    "no_amnesia": Reading({"agent.amnesia_threshold": 0}, "ATRTD3 without amnesia", algorithms=("atrtd3",)),
    "no_plasticity": Reading(
        {"agent.tetanic_kappa": 0, "agent.amnesia_threshold": 0},
        "ATRTD3 without either mechanism: RTD3 with ATRTD3's random streams",
        algorithms=("atrtd3",),
    ),
    "no_rewrite": Reading(
        {"agent.reward_rewrite": False},
        "TD3 learning from the environment's reward alone, without the rewrite of Eq. 7–8 (as Stable-Baselines3's "
        "TD3, the peer, does)",
        algorithms=("td3",),
    ),
    "sham_tetanic": Reading(
        {"agent.tetanic_selection": "random"},
        "a sham: tetanic stimulation on T uniformly random weights instead of the most strengthened "
        "(amnesia's rows are uniformly random in Alg. 2 already)",
        algorithms=("atrtd3",),
    ),
}
"""The readings study (issue 11): a base reading, one-factor-at-a-time changes, the most paper-like
combination, and ATRTD3's controls. Each is a set of overrides of the ``study`` profile; the base and
paper-like readings have 20 seeds, the others 10. All of it is our design."""

TRAINED_READINGS: tuple[str, ...] = tuple(READINGS)
"""The readings whose runs are committed under ``data/studies`` (``replicate regenerate`` trains what
is missing of these, and notebook 10 reads them): all of them. Every run of these is complete (tested)."""


def study_specs(
    readings: Iterable[str] | None = None, seeds: list[int] | None = None, output: str | Path = "data/studies"
) -> list[RunSpec]:
    """The study's runs: for each reading (default: all, in :data:`READINGS`' order), its algorithms
    and seeds (its default count, or ``seeds``), compressed logs under ``<output>/<reading>/``."""
    return reading_specs(READINGS, readings, seeds, output)


def reading_specs(
    table: dict[str, Reading],
    names: Iterable[str] | None = None,
    seeds: Iterable[int] | None = None,
    output: str | Path = "data/studies",
    kind: str = "reading",
    extra: Overrides | None = None,
) -> list[RunSpec]:
    """The runs of the named entries of ``table`` (:data:`READINGS` or :data:`PILOT`; default: all, in
    the table's order): each one's algorithms and seeds (its own, or ``seeds``), compressed logs under
    ``<output>/<name>/``. ``kind`` names the entries in the error for an unknown one; ``extra``
    overrides (``--set``) apply last."""
    names = list(table) if names is None else list(names)
    unknown = [n for n in names if n not in table]
    if unknown:
        raise ValueError(f"unknown {kind}(s) {unknown}; expected some of {list(table)}")
    specs = []
    for name in names:
        reading = table[name]
        groups, algorithms = check_grid(seeds or reading.seed_list, reading.algorithms)
        for a in algorithms:
            changes = {**reading.overrides, **constant_overrides(reading.constants, a), **(extra or {})}
            config = resolve_config(STUDY_PROFILE, changes)
            specs += [
                RunSpec(STUDY_PROFILE, g, a, config, Path(output) / name, study=name, compressed=True) for g in groups
            ]
    return specs


PAPER_LIKE: Overrides = READINGS["paper_like"].overrides
"""The paper-like task (a new target every episode, every episode 20 steps), which the pilot varies."""

PILOT_EPISODES = 5000
"""Training episodes of a pilot run (100,000 environment steps): three times the study's 1,500, at
which the paper-like curves were still rising. Ours."""

PILOT_SEEDS = tuple(SEED_BLOCKS["pilot"][:5])
"""The pilot's seeds (101–105): five per setting, enough to see whether most seeds learn, not to
compare settings finely. Ours."""


def _pilot(extra: Overrides, doc: str) -> Reading:
    overrides = {**PAPER_LIKE, "episodes": PILOT_EPISODES, **extra}
    return Reading(overrides, doc, len(PILOT_SEEDS), ("td3",), PILOT_SEEDS[0])


PILOT: dict[str, Reading] = {
    "td3_64": _pilot({}, "TD3 as in the study (64-64 networks, the reward rewrite of Eq. 7–8), 5,000 episodes"),
    "td3_64_no_rewrite": _pilot(
        {"agent.reward_rewrite": False},
        "the same without the rewrite: TD3 learns from the environment's reward alone, as the SB3 peer does",
    ),
    "td3_64_no_rewrite_scaled": _pilot(
        {"agent.reward_rewrite": False, "agent.normalize_critic_actions": True},
        "the same with the critics seeing actions scaled to [−1, 1], as SB3's do: the one difference of "
        "implementation found between the two",
    ),
    "td3_64_scaled": _pilot(
        {"agent.normalize_critic_actions": True},
        "TD3 as in the study (with the rewrite), the critics seeing actions scaled to [−1, 1]",
    ),
    "td3_128": _pilot({"agent.hidden_sizes": [128, 128]}, "TD3 with 128-128 networks"),
    "td3_256": _pilot({"agent.hidden_sizes": [256, 256]}, "TD3 with the TD3 reference's 256-256 networks"),
}
"""The pilot of the paper-like task (issue 19): where does TD3 learn it? Each setting is a set of
overrides of the ``study`` profile on top of the paper-like reading, trained for TD3 on
:data:`PILOT_SEEDS`. All of it is our design."""

BASES: dict[str, Reading] = {
    "td3_256": PILOT["td3_256"],
    "td3_256_scaled": _pilot(
        {"agent.hidden_sizes": [256, 256], "agent.normalize_critic_actions": True},
        "TD3 with 256-256 networks, the critics seeing actions scaled to [−1, 1] (SB3's one difference)",
    ),
    "td3_128": PILOT["td3_128"],
}
"""The bases the deciding study's base pilot tries in turn (issue 42), on :data:`BASE_PILOT_SEEDS`,
until one is accepted: the TD3 reference's width and hyperparameters, the same with the critics on
scaled actions, then 128-128. Two are settings of the pilot too. Ours (the order is the issue's)."""

PILOT_SETTINGS: dict[str, Reading] = {**PILOT, **BASES}
"""Every setting ``replicate pilot`` trains, and that a tuning or a plan may name: the pilot's and the bases'."""

BASE_PILOT_SEEDS = (*SEED_BLOCKS["pilot"][:10], *SEED_BLOCKS["pilot"][38:44])
"""The base pilot's seeds (issue 42): sixteen, the pilot's five (101–105) and eleven that no tuning,
calibration or study had used (106–110, 139–144), trained in ``td3_256`` (``replicate pilot --settings
td3_256 --seeds …``). Ours."""

PEER_READINGS = ("base", "paper_like")
"""The readings the SB3 peer trains in (``replicate peer``'s default): today's task and the most
paper-like one."""

PILOT_PEER = ("td3_64_no_rewrite",)
"""The pilot settings in which the SB3 peer trains too (``replicate peer --pilot``): the one whose
TD3 learns from the same reward as SB3, so that ours and SB3's differ only in their implementation."""

TUNING_SETTING = "td3_64_scaled"
"""The pilot setting the tuning's trials train in (``replicate tune``'s default), and the held-out
comparison's: the paper-like task at 5,000 episodes with the study's 64-64 networks and the reward
rewrite (the paper's method), the critics seeing actions scaled to [−1, 1] as the reference
implementation's do. Chosen before its pilot runs had ended, because the pilot's runs without the
rewrite learn faster with that scaling and because wider networks cost more trials than this machine
has. Ours."""

HELD_OUT_SEEDS = tuple(SEED_BLOCKS["pilot"][10:30])
"""The held-out comparison's seeds (111–130): twenty, in the pilot's block, apart from the pilot's
own seeds and from every tuning seed. Ours."""


def _held_out(constants: str, doc: str) -> Reading:
    setting = PILOT[TUNING_SETTING]
    return Reading(setting.overrides, doc, len(HELD_OUT_SEEDS), ALGORITHM_NAMES, HELD_OUT_SEEDS[0], constants)


HELD_OUT: dict[str, Reading] = {
    "tuned": _held_out("tuned", "the four algorithms at their tuned constants, in the tuning's setting"),
    "defaults": _held_out("defaults", "the four algorithms at their default constants, in the tuning's setting"),
}
"""The held-out comparison (issue 19): each algorithm at its tuned constants and at its defaults, on
seeds no trial saw, in the setting the trials trained in (``replicate held-out``). Exploratory: it
sizes the confirmatory study and says what tuning bought each algorithm."""

DECIDING_BASE = "td3_256_scaled"
"""The base the base pilot accepted (issue 42: the first of :data:`BASES` that its rule accepts), on
which the third tuning round and the deciding study train."""

THIRD_HELD_OUT_SEEDS = tuple(SEED_BLOCKS["pilot"][44:50])
"""The third round's held-out seeds (145–150): six, in the pilot's block, apart from every seed the
base pilot, the calibration, the held-out comparison or a tuning used. Ours."""


def _third_held_out(constants: str, doc: str) -> Reading:
    base = BASES[DECIDING_BASE]
    return Reading(
        base.overrides, doc, len(THIRD_HELD_OUT_SEEDS), ("td3", "atrtd3"), THIRD_HELD_OUT_SEEDS[0], constants
    )


THIRD_HELD_OUT: dict[str, Reading] = {
    "third_tuned": _third_held_out("third_round", "TD3 and ATRTD3 at their third-round best, on the deciding base"),
    "third_defaults": _third_held_out("defaults", "TD3 and ATRTD3 at their defaults, on the deciding base"),
}
"""The third round's winners re-evaluated (issue 42 item 2), declared before its searches end: TD3
and ATRTD3 at their third-round best and at their defaults (each search's trial 0; TD3's are the
reference's), on seeds no trial saw (``replicate held-out --round third``). The shrinkage is each
winner's search value against its mean here; where an algorithm's defaults score higher here than its
best, the deciding study keeps its defaults, and says so. Ours."""


def distinct_runs(specs: Iterable[RunSpec]) -> list[RunSpec]:
    """``specs`` less every run whose configuration, algorithm and seed an earlier one has: the same
    run under another name (an algorithm whose best is its defaults trains once in
    :data:`THIRD_HELD_OUT`); :func:`stand_in` finds it again."""
    seen: set[tuple[str, str, int]] = set()
    kept = []
    for spec in specs:
        key = (config_hash(spec.config), spec.algorithm, spec.group)
        if key not in seen:
            seen.add(key)
            kept.append(spec)
    return kept


def stand_in(spec: RunSpec, specs: Iterable[RunSpec]) -> RunSpec:
    """The run of ``specs`` that trains in ``spec``'s place (:func:`distinct_runs`): the first with its
    configuration, algorithm and seed (itself where it is the first)."""
    key = (config_hash(spec.config), spec.algorithm, spec.group)
    return next(s for s in specs if (config_hash(s.config), s.algorithm, s.group) == key)


PEER = "sb3_td3"
"""The peer's name, in place of an algorithm's in its run files."""


def peer_specs(
    readings: tuple[str, ...] | list[str] = PEER_READINGS,
    seeds: list[int] | None = None,
    output: str | Path = "data/studies",
    table: dict[str, Reading] = READINGS,
) -> list[RunSpec]:
    """The peer's runs: SB3's TD3 in each reading of ``table`` (the readings study's, or the pilot's),
    on its seeds (default: the reading's), beside that reading's runs
    (``<output>/<reading>/study/group<G>/sb3_td3.csv.xz``)."""
    kind = "pilot setting" if table is PILOT else "reading"
    specs = reading_specs(table, readings, seeds, output, kind)
    return [replace(spec, algorithm=PEER) for spec in specs if spec.algorithm == table[spec.study].algorithms[0]]
