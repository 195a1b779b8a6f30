"""The experiment grid of §4.5: four randomised groups × four algorithms, named profiles, overrides.

A *run* is one algorithm trained in one group. A *group* is one seed: it fixes the initial weights
(the same for all four algorithms), the target and the random streams. A *profile* is a named
:class:`RunConfig`; any field can be overridden with ``section.field=value`` (``--set``).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass, replace

from replication.agents import ALGORITHMS, AgentConfig
from replication.env import EnvConfig

__all__ = ["RunConfig", "PROFILES", "GROUPS", "group_seed", "resolve_config", "parse_override", "config_hash", "check_grid"]

GROUPS = (1, 2, 3, 4)
"""The paper's four randomised experimental groups (Group1 … Group4)."""


def group_seed(group: int) -> int:
    """The seed of Group ``group``: initial weights, target and random streams all derive from it."""
    return 2021 + group


@dataclass(frozen=True)
class RunConfig:
    """One training run: its length, the task, the algorithm's hyperparameters, and bookkeeping."""

    episodes: int
    """Training episodes per run. The paper does not give its training length: each profile documents its choice."""
    env: EnvConfig = EnvConfig()
    """The reaching task."""
    agent: AgentConfig = AgentConfig()
    """Hyperparameters of the algorithm."""
    checkpoint_every: int = 200
    """Episodes between checkpoints (a killed run resumes from the last one)."""
    torch_threads: int = 1
    """Threads of each run's torch. One per run, so that the grid runs one run per core and a run's
    numbers do not depend on how many runs share the machine."""

    def __post_init__(self) -> None:
        for name in ("episodes", "checkpoint_every", "torch_threads"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"RunConfig.{name} must be a positive integer, got {value!r}")

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


PROFILES: dict[str, RunConfig] = {
    # The whole grid in well under a minute: plumbing only, the curves show nothing.
    "smoke": RunConfig(
        episodes=12,
        agent=replace(AgentConfig(), hidden_sizes=(16, 16), batch_size=32, warmup_steps=100, tetanic_top_t=8, rebirth_window=50),
        checkpoint_every=5,
    ),
    # The default main job: the whole grid in about 8 minutes on 2 cores, long enough to show learning.
    "quick": RunConfig(
        episodes=1200,
        agent=replace(AgentConfig(), hidden_sizes=(64, 64), tetanic_top_t=16),
        checkpoint_every=250,
    ),
    # Paper scale: the default (TD3 reference) networks and 3,000 episodes (60,000 steps) per run.
    "paper": RunConfig(episodes=3000, checkpoint_every=250),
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
    config = PROFILES[profile]
    sections = {"": None, "env": EnvConfig, "agent": AgentConfig}
    changes: dict[str, dict] = {"": {}, "env": {}, "agent": {}}
    for text in overrides:
        section, name, value = parse_override(text)
        if section not in sections:
            raise ValueError(f"--set {text!r}: unknown section {section!r}; expected env.FIELD, agent.FIELD or a run field")
        target = RunConfig if section == "" else sections[section]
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


RESULT_NEUTRAL_FIELDS = ("checkpoint_every",)
"""RunConfig fields that do not change a run's results (left out of :func:`config_hash`)."""


def config_hash(config: RunConfig) -> str:
    """A short, stable digest of what a run's results depend on: the resolved configuration, less
    :data:`RESULT_NEUTRAL_FIELDS` (``torch_threads`` stays in: thread counts change float reductions)."""
    fields = {k: v for k, v in config.to_dict().items() if k not in RESULT_NEUTRAL_FIELDS}
    canonical = json.dumps(fields, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canonical.encode()).hexdigest()[:16]


def check_grid(groups, algorithms) -> tuple[list[int], list[str]]:
    """Validated lists of groups and algorithms (before any training starts)."""
    groups = [int(g) for g in groups]
    bad_groups = [g for g in groups if g not in GROUPS]
    if bad_groups:
        raise ValueError(f"unknown group(s) {bad_groups}; expected some of {list(GROUPS)}")
    bad = [a for a in algorithms if a not in ALGORITHMS]
    if bad:
        raise ValueError(f"unknown algorithm(s) {bad}; expected some of {list(ALGORITHMS)}")
    return groups, list(algorithms)


SENSITIVITY: dict[str, tuple[str, ...]] = {
    "defaults": (),
    "no_plasticity": ("agent.tetanic_kappa=0", "agent.amnesia_threshold=0"),
    "no_tetanic": ("agent.tetanic_kappa=0",),
    "no_amnesia": ("agent.amnesia_threshold=0",),
    "strong_tetanic": ("agent.tetanic_kappa=1", "agent.tetanic_top_t=256"),
    "strong_amnesia": ("agent.amnesia_threshold=0.01", "agent.amnesia_k=0.1"),
}
"""The sensitivity study of ATRTD3's four constants (T, κ, τ_a, k; spec §3), as overrides of the
``quick`` profile: each mechanism off, both off (RTD3 with ATRTD3's random streams), and each ten
times stronger. It shows how much the mechanisms matter; the defaults were not tuned on it."""


def sensitivity_specs(groups, episodes: int, output="data/sensitivity", profile: str = "quick"):
    """The study's runs: ATRTD3 in ``groups`` for each setting of :data:`SENSITIVITY`, ``episodes`` long,
    under ``<output>/<setting>/``."""
    from pathlib import Path

    from replication.runner import RunSpec

    groups, _ = check_grid(groups, ["atrtd3"])
    return [
        RunSpec(profile, g, "atrtd3", resolve_config(profile, [*overrides, f"episodes={episodes}"]), Path(output) / name, study=name)
        for name, overrides in SENSITIVITY.items()
        for g in groups
    ]
