"""Named run configurations (*profiles*) and typed changes of them (*overrides*).

A profile is a named :class:`~replication.experiments.runs.RunConfig`. An override changes one of its
fields: ``{"agent.tetanic_kappa": 0.3, "episodes": 100}`` (a field of ``RunConfig`` itself has no
section). Overrides are Python values from end to end; text becomes one only at the edge, where a
command line's ``--set FIELD=VALUE`` or a plan file's line is read (:func:`parse_overrides`).
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Iterable, Mapping
from dataclasses import replace
from types import MappingProxyType
from typing import Any

from replication.domain.agents.config import AgentConfig
from replication.domain.env.config import EnvConfig
from replication.experiments.runs import RunConfig, RunSpec

__all__ = [
    "NO_OVERRIDES",
    "PROFILES",
    "Overrides",
    "apply_overrides",
    "override_words",
    "parse_override",
    "parse_overrides",
    "resolve_config",
    "with_overrides",
]

Overrides = Mapping[str, object]
"""Changes of a :class:`~replication.experiments.runs.RunConfig` by field name (``section.field``, or ``field`` for a
run field)."""

NO_OVERRIDES: Overrides = MappingProxyType({})
"""No change (a default that cannot be mutated)."""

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

_SECTIONS: dict[str, type[RunConfig | EnvConfig | AgentConfig]] = {
    "": RunConfig,
    "env": EnvConfig,
    "agent": AgentConfig,
}


def parse_override(text: str) -> tuple[str, object]:
    """``"agent.tetanic_kappa=0.3"`` → ``("agent.tetanic_kappa", 0.3)``: one ``--set`` text read. Values are
    JSON where they parse as JSON (numbers, true/false, lists), else strings."""
    if "=" not in text:
        raise ValueError(f"--set expects field=value (e.g. agent.tetanic_kappa=0.3 or episodes=100), got {text!r}")
    key, raw = text.split("=", 1)
    key = key.strip()
    if not key.rpartition(".")[2]:
        raise ValueError(f"--set {text!r}: empty field name")
    try:
        value = json.loads(raw)
    except json.JSONDecodeError:
        value = raw
    return key, value


def parse_overrides(texts: Iterable[str]) -> dict[str, object]:
    """The overrides a command line's ``--set`` texts (or a plan file's) say, in order: of two texts for
    one field, the later wins."""
    return dict(parse_override(text) for text in texts)


def override_words(changes: Overrides) -> list[str]:
    """``changes`` as the ``--set`` texts that :func:`parse_overrides` reads back as them: for a command a
    hint prints, and for the words that show a setting."""
    return [f"{key}={_value_word(value)}" for key, value in changes.items()]


def _value_word(value: object) -> str:
    if isinstance(value, str):
        try:
            json.loads(value)
        except json.JSONDecodeError:
            return value  # a plain word reads back as itself
    return json.dumps(value, separators=(",", ":"))


def resolve_config(profile: str, changes: Overrides = NO_OVERRIDES) -> RunConfig:
    """The profile's RunConfig with ``changes`` applied; unknown profiles, fields or bad values raise ValueError."""
    if profile not in PROFILES:
        raise ValueError(f"unknown profile {profile!r}; expected one of {list(PROFILES)}")
    return apply_overrides(PROFILES[profile], changes)


def with_overrides(specs: Iterable[RunSpec], changes: Overrides) -> list[RunSpec]:
    """``specs`` with ``changes`` (``--set``) applied to each one's config, last (e.g. ``kernels``)."""
    return [dataclasses.replace(s, config=apply_overrides(s.config, changes)) if changes else s for s in specs]


def apply_overrides(config: RunConfig, changes: Overrides = NO_OVERRIDES) -> RunConfig:
    """``config`` with ``changes`` applied; unknown fields or bad values raise ValueError naming them."""
    if isinstance(changes, str | list | tuple):  # text belongs at the edge: parse_overrides
        raise TypeError(f"overrides are a mapping of field to value, got {changes!r}; text reads with parse_overrides")
    by_section: dict[str, dict[str, Any]] = {section: {} for section in _SECTIONS}
    for key, value in changes.items():
        section, _, name = key.rpartition(".")
        if section not in _SECTIONS:
            raise ValueError(
                f"--set {key}={value!r}: unknown section {section!r}; expected env.FIELD, agent.FIELD or a run field"
            )
        fields = dataclasses.fields(_SECTIONS[section])
        allowed = [f.name for f in fields if not (section == "" and f.name in ("env", "agent"))]
        if name not in allowed:
            sections = ", or env.FIELD or agent.FIELD" if section == "" else ""
            raise ValueError(f"--set {key}={value!r}: unknown field {key}; expected one of {allowed}{sections}")
        by_section[section][name] = value
    try:
        env = replace(config.env, **by_section["env"])
        agent = replace(config.agent, **by_section["agent"])
        return replace(config, env=env, agent=agent, **by_section[""])
    except TypeError as err:  # e.g. a list where a number belongs
        raise ValueError(f"--set: {err}") from None
