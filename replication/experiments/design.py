"""The experiment grid of §4.5: four randomised groups × four algorithms, named profiles, overrides.

A *run* is one algorithm trained in one group. A *group* is one seed: it fixes the initial weights
(the same for all four algorithms), the target and the random streams. A *profile* is a named
:class:`RunConfig`; any field can be overridden with ``section.field=value`` (``--set``).
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Iterable
from dataclasses import dataclass, replace
from pathlib import Path

from replication.domain.agents.config import AgentConfig
from replication.domain.env.config import EnvConfig
from replication.experiments.runs import RunConfig, RunSpec

__all__ = [
    "ALGORITHM_LABELS",
    "ALGORITHM_NAMES",
    "BASELINES",
    "CONSTANTS",
    "GROUPS",
    "HELD_OUT",
    "HELD_OUT_SEEDS",
    "PAPER_LIKE",
    "PAPER_TABLE_GROUPS",
    "PEER",
    "PEER_READINGS",
    "PILOT",
    "PILOT_EPISODES",
    "PILOT_PEER",
    "PILOT_SEEDS",
    "PROFILES",
    "READINGS",
    "SEED_BLOCKS",
    "SENSITIVITY",
    "SENSITIVITY_EPISODES",
    "SENSITIVITY_GROUPS",
    "STUDY_PROFILE",
    "TRAINED_READINGS",
    "TUNED",
    "TUNED_TD3_BASE",
    "TUNING_SETTING",
    "Reading",
    "apply_overrides",
    "check_grid",
    "constant_overrides",
    "group_seed",
    "parse_override",
    "peer_specs",
    "reading_specs",
    "resolve_config",
    "seed_list",
    "sensitivity_specs",
    "study_specs",
    "with_overrides",
]

GROUPS = (1, 2, 3, 4)
"""The paper's four randomised experimental groups (Group1 … Group4)."""

PAPER_TABLE_GROUPS = (1, 2)
"""The groups of Fig. 10, Tables 2–3 and Fig. 11 (Group1 and Group2)."""

ALGORITHM_NAMES = ("ddpg", "td3", "rtd3", "atrtd3")
"""The four algorithms, in the order the paper introduces them (the keys of
``replication.domain.agents.algorithms.ALGORITHMS``)."""

ALGORITHM_LABELS = {"ddpg": "DDPG", "td3": "TD3", "rtd3": "RTD3", "atrtd3": "ATRTD3"}
"""How figures and words name each algorithm (the one label table)."""

BASELINES = ("ddpg", "td3", "rtd3")
"""The algorithms ATRTD3 is compared with."""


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


PROFILES: dict[str, RunConfig] = {
    # The whole grid in well under a minute: plumbing only, the curves show nothing.
    "smoke": RunConfig(
        episodes=12,
        agent=replace(
            AgentConfig(), hidden_sizes=(16, 16), batch_size=32, warmup_steps=100, tetanic_top_t=8, rebirth_window=50
        ),
        checkpoint_every=5,
    ),
    # The default main job: the whole grid in a few minutes on 2 cores, long enough to show learning;
    # the paper's artefacts read it, so it trains in the portable kernels (the same bytes on any CPU
    # with AVX2, at about twice the time: benchmarks/README.md).
    "quick": RunConfig(
        episodes=1200,
        agent=replace(AgentConfig(), hidden_sizes=(64, 64), tetanic_top_t=16),
        checkpoint_every=250,
        kernels="portable",
    ),
    # Paper scale: the default (TD3 reference) networks and 3,000 episodes (60,000 steps) per run.
    "paper": RunConfig(episodes=3000, checkpoint_every=250),
    # The readings study (READINGS): quick's networks, longer runs, evaluation episodes every 50
    # episodes' worth of steps; sized so that the whole study trains in about two hours on 2 cores.
    "study": RunConfig(
        episodes=1500,
        agent=replace(AgentConfig(), hidden_sizes=(64, 64), tetanic_top_t=16),
        checkpoint_every=250,
        eval_every=50,
    ),
}
"""Named run configurations. The paper gives no training length; these are ours."""


def parse_override(text: str) -> tuple[str, str, object]:
    """``"agent.tetanic_kappa=0.3"`` → ("agent", "tetanic_kappa", 0.3). Values are JSON where they parse
    as JSON (numbers, true/false, lists), else strings. A field of RunConfig itself has no section."""
    if "=" not in text:
        raise ValueError(f"--set expects field=value (e.g. agent.tetanic_kappa=0.3 or episodes=100), got {text!r}")
    key, raw = text.split("=", 1)
    section, _, name = key.strip().rpartition(".")
    if not name:
        raise ValueError(f"--set {text!r}: empty field name")
    try:
        value = json.loads(raw)
    except json.JSONDecodeError:
        value = raw
    return section, name, value


def resolve_config(profile: str, overrides: list[str] | tuple[str, ...] = ()) -> RunConfig:
    """The profile's RunConfig with ``overrides`` applied; unknown profiles, fields or bad values raise ValueError."""
    if profile not in PROFILES:
        raise ValueError(f"unknown profile {profile!r}; expected one of {list(PROFILES)}")
    return apply_overrides(PROFILES[profile], overrides)


def with_overrides(specs: Iterable[RunSpec], overrides: list[str] | tuple[str, ...]) -> list[RunSpec]:
    """``specs`` with ``overrides`` (``--set``) applied to each one's config, last (e.g. ``kernels=portable``)."""
    return [dataclasses.replace(s, config=apply_overrides(s.config, overrides)) if overrides else s for s in specs]


def apply_overrides(config: RunConfig, overrides: list[str] | tuple[str, ...] = ()) -> RunConfig:
    """``config`` with ``overrides`` (``field=value``) applied; unknown fields or bad values raise ValueError."""
    sections: dict[str, type[RunConfig | EnvConfig | AgentConfig]] = {
        "": RunConfig,
        "env": EnvConfig,
        "agent": AgentConfig,
    }
    changes: dict[str, dict] = {"": {}, "env": {}, "agent": {}}
    for text in overrides:
        section, name, value = parse_override(text)
        if section not in sections:
            raise ValueError(
                f"--set {text!r}: unknown section {section!r}; expected env.FIELD, agent.FIELD or a run field"
            )
        target = sections[section]
        allowed = [f.name for f in dataclasses.fields(target) if not (section == "" and f.name in ("env", "agent"))]
        if name not in allowed:
            where = f"{section}." if section else ""
            raise ValueError(f"--set {text!r}: unknown field {where}{name}; expected one of {allowed}")
        changes[section][name] = value
    try:
        env = replace(config.env, **changes["env"])
        agent = replace(config.agent, **changes["agent"])
        return replace(config, env=env, agent=agent, **changes[""])
    except TypeError as err:  # e.g. a list where a number belongs
        raise ValueError(f"--set: {err}") from None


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


SENSITIVITY: dict[str, tuple[str, ...]] = {
    "defaults": (),
    "no_plasticity": ("agent.tetanic_kappa=0", "agent.amnesia_threshold=0"),
    "no_tetanic": ("agent.tetanic_kappa=0",),
    "no_amnesia": ("agent.amnesia_threshold=0",),
    "strong_tetanic": ("agent.tetanic_kappa=1", "agent.tetanic_top_t=256"),
    "strong_amnesia": ("agent.amnesia_threshold=0.01", "agent.amnesia_k=0.1"),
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
    return [
        RunSpec(
            profile,
            g,
            "atrtd3",
            resolve_config(profile, [*overrides, f"episodes={episodes}", f"kernels={SENSITIVITY_KERNELS}"]),
            Path(output) / name,
            study=name,
        )
        for name, overrides in SENSITIVITY.items()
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

    overrides: tuple[str, ...]
    doc: str
    seeds: int = 10
    algorithms: tuple[str, ...] = ALGORITHM_NAMES
    first_seed: int = 1
    """Its seeds are ``seeds`` consecutive ones from this (a pilot's lie apart from the study's)."""
    constants: str = "defaults"
    """The constants each algorithm trains with on top of the overrides: a key of :data:`CONSTANTS`."""

    @property
    def seed_list(self) -> list[int]:
        """Its default seeds."""
        return list(range(self.first_seed, self.first_seed + self.seeds))

    def borrows(self, algorithm: str) -> bool:
        """Whether ``algorithm``'s runs in this reading are its runs in the base reading: true when the
        reading does not train it and every field it changes is one that ``algorithm`` does not use
        (:data:`USED_ONLY_BY`; e.g. TD3 for an ATRTD3 control). A field every algorithm uses
        (``agent.hidden_sizes``, ``agent.reward_rewrite``, the task's) changes what each one is."""
        if algorithm in self.algorithms:
            return False
        fields = [o.split("=", 1)[0] for o in self.overrides]
        return all(algorithm not in USED_ONLY_BY.get(f, ALGORITHM_NAMES) for f in fields)


READINGS: dict[str, Reading] = {
    "base": Reading((), "today's defaults: one fixed target per run, ξ = 0.05, success ends the episode, λ_p = 10", 20),
    "paper_like": Reading(
        ("env.target_mode=per_episode", "env.terminate_on_success=false"),
        "the most paper-like combination: a new target every episode (§4.3), every episode 20 steps (T_stop = 20)",
        20,
    ),
    "per_episode_targets": Reading(("env.target_mode=per_episode",), "a new target every episode (§4.3)"),
    "wide_targets": Reading(("env.target_fraction=1.0",), "targets spread twice as far (target_fraction 1.0)"),
    "strict_stop": Reading(("env.stop_threshold=0.005",), "ξ = 0.005 rad/s: stopping must be ten times stricter"),
    "no_early_end": Reading(
        ("env.terminate_on_success=false",), "no early termination: every episode 20 steps, judged at step 20"
    ),
    "no_progress_reward": Reading(("env.progress_weight=0",), "λ_p = 0: the step reward is −d_t alone"),
    "frequent_rebirth": Reading(
        ("agent.rebirth_threshold=0.4",),
        "Mini_utilization 0.4 instead of 0.2, so that RTD3's rebirth fires regularly",
        algorithms=("rtd3", "atrtd3"),
    ),
    "no_tetanic": Reading(("agent.tetanic_kappa=0",), "ATRTD3 without tetanic stimulation", algorithms=("atrtd3",)),
    "no_amnesia": Reading(("agent.amnesia_threshold=0",), "ATRTD3 without amnesia", algorithms=("atrtd3",)),
    "no_plasticity": Reading(
        ("agent.tetanic_kappa=0", "agent.amnesia_threshold=0"),
        "ATRTD3 without either mechanism: RTD3 with ATRTD3's random streams",
        algorithms=("atrtd3",),
    ),
    "no_rewrite": Reading(
        ("agent.reward_rewrite=false",),
        "TD3 learning from the environment's reward alone, without the rewrite of Eq. 7–8 (as Stable-Baselines3's "
        "TD3, the peer, does)",
        algorithms=("td3",),
    ),
    "sham_tetanic": Reading(
        ("agent.tetanic_selection=random",),
        "a sham: tetanic stimulation on T uniformly random weights instead of the most strengthened "
        "(amnesia's rows are uniformly random in Alg. 2 already)",
        algorithms=("atrtd3",),
    ),
}
"""The readings study (issue 11): a base reading, one-factor-at-a-time changes, the most paper-like
combination, and ATRTD3's controls. Each is a set of ``--set`` overrides of the ``study`` profile;
the base and paper-like readings have 20 seeds, the others 10. All of it is our design."""

STUDY_PROFILE = "study"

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
    extra: Iterable[str] = (),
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
            changes = [*reading.overrides, *constant_overrides(reading.constants, a), *extra]
            config = resolve_config(STUDY_PROFILE, changes)
            specs += [
                RunSpec(STUDY_PROFILE, g, a, config, Path(output) / name, study=name, compressed=True) for g in groups
            ]
    return specs


SEED_BLOCKS: dict[str, range] = {
    "readings": range(1, 101),
    "pilot": range(101, 201),
    "tuning": range(201, 301),
    "confirmatory": range(301, 1001),
}
"""Which seeds each kind of experiment may use, disjoint so that no seed serves two purposes: the
grid and the readings study use seeds from 1 (the paper's Group1–4 first), the pilot 101–200, the
tuning 201–300, a confirmatory study 301 on. Ours."""

PAPER_LIKE = READINGS["paper_like"].overrides
"""The paper-like task (a new target every episode, every episode 20 steps), which the pilot varies."""

PILOT_EPISODES = 5000
"""Training episodes of a pilot run (100,000 environment steps): three times the study's 1,500, at
which the paper-like curves were still rising. Ours."""

PILOT_SEEDS = tuple(SEED_BLOCKS["pilot"][:5])
"""The pilot's seeds (101–105): five per setting, enough to see whether most seeds learn, not to
compare settings finely. Ours."""


def _pilot(extra: tuple[str, ...], doc: str) -> Reading:
    return Reading((*PAPER_LIKE, f"episodes={PILOT_EPISODES}", *extra), doc, len(PILOT_SEEDS), ("td3",), PILOT_SEEDS[0])


PILOT: dict[str, Reading] = {
    "td3_64": _pilot((), "TD3 as in the study (64-64 networks, the reward rewrite of Eq. 7–8), 5,000 episodes"),
    "td3_64_no_rewrite": _pilot(
        ("agent.reward_rewrite=false",),
        "the same without the rewrite: TD3 learns from the environment's reward alone, as the SB3 peer does",
    ),
    "td3_64_no_rewrite_scaled": _pilot(
        ("agent.reward_rewrite=false", "agent.normalize_critic_actions=true"),
        "the same with the critics seeing actions scaled to [−1, 1], as SB3's do: the one difference of "
        "implementation found between the two",
    ),
    "td3_64_scaled": _pilot(
        ("agent.normalize_critic_actions=true",),
        "TD3 as in the study (with the rewrite), the critics seeing actions scaled to [−1, 1]",
    ),
    "td3_128": _pilot(("agent.hidden_sizes=[128,128]",), "TD3 with 128-128 networks"),
    "td3_256": _pilot(("agent.hidden_sizes=[256,256]",), "TD3 with the TD3 reference's 256-256 networks"),
}
"""The pilot of the paper-like task (issue 19): where does TD3 learn it? Each setting is a set of
``--set`` overrides of the ``study`` profile on top of the paper-like reading, trained for TD3 on
:data:`PILOT_SEEDS`. All of it is our design."""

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

TUNED: dict[str, dict[str, object]] = {
    "ddpg": {
        "agent.actor_lr": 0.001828165598555604,
        "agent.critic_lr": 0.0001507544920242109,
        "agent.exploration_noise": 0.02467561874310897,
    },
    "td3": {
        "agent.actor_lr": 0.002641068917882518,
        "agent.critic_lr": 0.0007662190337219971,
        "agent.exploration_noise": 0.021832161308730946,
    },
    "rtd3": {
        "agent.actor_lr": 0.002674210578793502,
        "agent.critic_lr": 0.00035173521907126915,
        "agent.exploration_noise": 0.06370890708970162,
        "agent.rebirth_threshold": 0.28428464700708966,
    },
    "atrtd3": {
        "agent.tetanic_top_t": 41,
        "agent.tetanic_kappa": 0.5999713510869344,
        "agent.amnesia_threshold": 0.0015406855160845672,
        "agent.amnesia_k": 0.25007270107386553,
        "agent.rebirth_threshold": 0.4028893566354824,
    },
}
"""Each algorithm's best constants from its equal-budget search (``replicate tune``, the SQLite
database under ``data/tuning``): the settings of its best trial on the tuning seeds. A test checks
that they are exactly what the committed database says."""

TUNED_TD3_BASE: dict[str, dict[str, object]] = {**TUNED, "atrtd3": {**TUNED["td3"], **TUNED["atrtd3"]}}
"""The tuned constants, with ATRTD3 built on tuned TD3: TD3's learning rates and exploration noise
(its search did not vary them, and ATRTD3 is TD3 plus its mechanisms) and its own tuned T, κ, τ_a, k
and rebirth threshold. The confirmatory study's constants: the comparison with TD3 then differs by
ATRTD3's mechanisms alone. It gives ATRTD3 TD3's eight trials on top of its own. Ours."""

CONSTANTS: dict[str, dict[str, dict[str, object]]] = {
    "defaults": {},
    "tuned": TUNED,
    "tuned_td3_base": TUNED_TD3_BASE,
}
"""Named sets of per-algorithm constants (``--constants``): the configuration's own defaults, the
tuning's best, or the tuning's best with ATRTD3 on TD3's tuned learning rates and noise."""


def constant_overrides(constants: str, algorithm: str) -> tuple[str, ...]:
    """The ``--set`` overrides that give ``algorithm`` the named ``constants`` (:data:`CONSTANTS`)."""
    if constants not in CONSTANTS:
        raise ValueError(f"unknown constants {constants!r}; expected one of {list(CONSTANTS)}")
    chosen = CONSTANTS[constants]
    if constants != "defaults" and algorithm not in chosen:
        raise ValueError(
            f"no {constants} constants for {algorithm!r} yet (tuned: {sorted(chosen)}); run: replicate tune"
        )
    return tuple(f"{name}={json.dumps(value)}" for name, value in sorted(chosen.get(algorithm, {}).items()))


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
    (``<output>/<reading>/study/group<G>/sb3_td3.csv.gz``)."""
    kind = "pilot setting" if table is PILOT else "reading"
    specs = reading_specs(table, readings, seeds, output, kind)
    return [replace(spec, algorithm=PEER) for spec in specs if spec.algorithm == table[spec.study].algorithms[0]]
