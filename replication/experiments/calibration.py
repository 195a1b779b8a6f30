"""The positive control's calibration (issue 30), a small pilot run before the second pre-registration.

The first confirmatory study's positive control (TD3 with exploration noise 0.1 instead of its tuned
0.022) was inert: it learned as well as TD3, so no planted effect vouched for the test's
sensitivity. The second study plants a handicap whose size is measured first: TD3 with its learning
rates moved part of the way, in log space, from its tuned values towards the configuration's
defaults (:func:`handicapped_rates`), its noise as tuned. At the defaults TD3 ended 0.32 fewer of its
late episodes reached and stopped than tuned TD3 (the held-out comparison), about twice the smallest
effect of interest; part of the way should be near it. The pilot trains TD3 at its base (its tuned
constants, :func:`~replication.experiments.tuning.round_best`) and at each of :data:`FRACTIONS`, on
:data:`CALIBRATION_SEEDS`, seeds no other study uses; the plan then takes the handicap whose measured
mean effect lies nearest the smallest effect of interest (exploratory, its own seeds: the study
measures the control again on its own).

The deciding study's calibration (issue 42) plants its control on the deciding base: TD3 at the
constants that study keeps (``--constants deciding``) with both learning rates multiplied by each of
:data:`DECIDING_FACTORS` (:func:`scaled_rates`), on the third round's held-out seeds, where TD3's
held-out runs at those constants are its base (the same configuration and seeds: the same runs).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

from replication.domain.agents.config import AgentConfig
from replication.experiments.readings import (
    BASES,
    DECIDING_BASE,
    PILOT,
    THIRD_HELD_OUT_SEEDS,
    TUNING_SETTING,
    Reading,
    reading_specs,
)
from replication.experiments.runs import RunSpec
from replication.experiments.seeds import SEED_BLOCKS

__all__ = [
    "CALIBRATION_SEEDS",
    "DECIDING_CALIBRATION_SEEDS",
    "DECIDING_FACTORS",
    "FRACTIONS",
    "RATES",
    "calibration_settings",
    "calibration_specs",
    "deciding_calibration_settings",
    "deciding_calibration_specs",
    "deciding_setting_name",
    "handicapped_rates",
    "scaled_rates",
    "setting_name",
]

FRACTIONS = (0.25, 0.5, 0.75)
"""How far each handicap moves TD3's learning rates from its tuned values (0) towards the defaults (1),
in log space. Ours: three points bracket an effect that is 0.32 at 1."""

CALIBRATION_SEEDS = tuple(SEED_BLOCKS["pilot"][30:38])
"""The calibration's seeds (131–138): eight, in the pilot's block, apart from the pilot's (101–105), the
held-out comparison's (111–130) and every other study's. Ours: enough to place an effect of about
0.15 to within about ±0.1, not to test it."""

RATES = ("agent.actor_lr", "agent.critic_lr")
"""The settings a handicap moves (the noise stays as tuned: at 0.1 it was no handicap)."""


def handicapped_rates(tuned: Mapping[str, object], fraction: float) -> dict[str, float]:
    """TD3's learning rates moved ``fraction`` of the way from ``tuned`` towards the configuration's
    defaults (:class:`~replication.domain.agents.config.AgentConfig`), in log space:
    rate = tuned^(1 − f) · default^f; 0 gives the tuned rates, 1 the defaults."""
    if not 0 <= fraction <= 1:
        raise ValueError(f"a handicap's fraction must lie in [0, 1], got {fraction!r}")
    defaults = AgentConfig()
    moved = {}
    for name in RATES:
        low, high = _float(tuned[name]), _float(getattr(defaults, name.split(".", 1)[1]))
        if fraction in (0, 1):  # the ends exactly, not through exp(log(x))
            moved[name] = high if fraction == 1 else low
        else:
            moved[name] = math.exp((1 - fraction) * math.log(low) + fraction * math.log(high))
    return moved


def _float(value: object) -> float:
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        raise ValueError(f"a learning rate must be a number, got {value!r}")
    return float(value)


def setting_name(fraction: float) -> str:
    """A calibration setting's name: ``td3_base`` at 0, ``td3_lr_25`` a quarter of the way."""
    return "td3_base" if fraction == 0 else f"td3_lr_{round(100 * fraction):02d}"


def calibration_settings(base: Mapping[str, object]) -> dict[str, Reading]:
    """The pilot's settings: TD3 at ``base`` (its tuned constants: learning rates and noise) and at each
    handicap of :data:`FRACTIONS`, in the tuning's setting, on :data:`CALIBRATION_SEEDS`."""
    missing = [name for name in (*RATES, "agent.exploration_noise") if name not in base]
    if missing:
        raise ValueError(f"the calibration's base must give TD3's {missing}; got {sorted(base)}")
    setting = PILOT[TUNING_SETTING]
    table = {}
    for fraction in (0.0, *FRACTIONS):
        constants = {**base, **handicapped_rates(base, fraction)}
        overrides = {**setting.overrides, **dict(sorted(constants.items()))}
        doc = f"TD3, its learning rates {fraction:.0%} of the way (log space) from tuned to the defaults"
        table[setting_name(fraction)] = Reading(overrides, doc, len(CALIBRATION_SEEDS), ("td3",), CALIBRATION_SEEDS[0])
    return table


def calibration_specs(base: Mapping[str, object], output: str | Path = "data/calibration") -> list[RunSpec]:
    """Every run of the calibration (:func:`calibration_settings`), under ``<output>/<setting>/``."""
    return reading_specs(calibration_settings(base), output=output, kind="calibration setting")


DECIDING_FACTORS = (0.7, 0.5, 0.25)
"""The deciding study's handicaps: TD3's two learning rates multiplied by each factor. Ours: on a
curve still rising at 5,000 episodes a slower learner ends lower; three factors from mild to strong,
so that one lies near the smallest effect of interest (a late share 0.126 lower)."""

DECIDING_CALIBRATION_SEEDS = THIRD_HELD_OUT_SEEDS
"""The deciding calibration's seeds (145–150): the third round's held-out seeds, whose TD3 runs at the
deciding constants are the handicaps' base; no study trains on them. Ours: six seeds place an effect
of about 0.13 to within about ±0.07, enough to choose among three handicaps, not to test one."""


def scaled_rates(constants: Mapping[str, object], factor: float) -> dict[str, float]:
    """TD3's learning rates of ``constants`` (the configuration's defaults where it gives none)
    multiplied by ``factor`` ∈ (0, 1]."""
    if not 0 < factor <= 1:
        raise ValueError(f"a handicap's factor must lie in (0, 1], got {factor!r}")
    defaults = AgentConfig()
    rates = {name: _float(constants.get(name, getattr(defaults, name.split(".", 1)[1]))) for name in RATES}
    return {name: factor * rate for name, rate in rates.items()}


def deciding_setting_name(factor: float) -> str:
    """A deciding calibration setting's name: ``td3_lr_x50`` for half the learning rates."""
    return f"td3_lr_x{round(100 * factor):02d}"


def deciding_calibration_settings(base: Mapping[str, object]) -> dict[str, Reading]:
    """The handicaps of :data:`DECIDING_FACTORS` on the deciding base, each TD3 at ``base`` (the
    deciding constants, by field) with its learning rates scaled, on :data:`DECIDING_CALIBRATION_SEEDS`."""
    setting = BASES[DECIDING_BASE]
    table = {}
    for factor in DECIDING_FACTORS:
        constants = {**base, **scaled_rates(base, factor)}
        overrides = {**setting.overrides, **dict(sorted(constants.items()))}
        doc = f"TD3 at the deciding constants, its learning rates × {factor}"
        seeds = DECIDING_CALIBRATION_SEEDS
        table[deciding_setting_name(factor)] = Reading(overrides, doc, len(seeds), ("td3",), seeds[0])
    return table


def deciding_calibration_specs(
    base: Mapping[str, object], output: str | Path = "data/calibration_third"
) -> list[RunSpec]:
    """Every run of the deciding calibration (:func:`deciding_calibration_settings`), under
    ``<output>/<setting>/``."""
    return reading_specs(deciding_calibration_settings(base), output=output, kind="calibration setting")
