"""Equal-budget tuning (issue 19): each algorithm's most sensitive settings searched by Optuna with the
same number of trials and the same seeds per trial, on tuning seeds that no reported comparison uses.

A *trial* trains one algorithm on :data:`TUNING_SEEDS` (one batch) with the overrides Optuna suggests,
on top of a base setting (a pilot setting, :data:`~replication.experiments.readings.PILOT`), and scores it by
:func:`objective_value`: the primary endpoint, the late-window Case-1 share (:data:`ENDPOINT`). The
trials' runs are ordinary runs (checkpointed, resumable, locked) under
``<output>/<algorithm>/trial<NNN>/``; the search lives in a SQLite database (``<output>/tuning.sqlite3``).

Reproducible and resumable: the sampler of trial *n* is a TPE sampler seeded with ``seed + n``, so
its suggestion depends only on the trials before it; a trial killed mid-way stays RUNNING in the
database and the next ``replicate tune`` finishes that same trial first (its runs resume from their
checkpoints), so a killed search ends with the same trials as one never interrupted.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from replication.common.files import atomic_write_text
from replication.common.names import ALGORITHM_NAMES
from replication.domain.metrics import LATE_FRACTION
from replication.experiments.constants import CONSTANTS, DECIDING_FILE, TUNED, TUNED_FILE
from replication.experiments.profiles import resolve_config
from replication.experiments.readings import (
    DECIDING_BASE,
    PILOT_SETTINGS,
    STUDY_PROFILE,
    THIRD_HELD_OUT,
    TUNING_SETTING,
    Reading,
    reading_specs,
    stand_in,
)
from replication.experiments.runs import RunSpec, read_log
from replication.experiments.seeds import SEED_BLOCKS, check_grid

if TYPE_CHECKING:
    import optuna
    import pandas as pd

__all__ = [
    "ENDPOINT",
    "FIRST",
    "LESS_COLLAPSES",
    "OBJECTIVES",
    "ROUNDS",
    "SEARCH_SPACES",
    "SECOND",
    "STARTUP_TRIALS",
    "THIRD",
    "TUNING_SEED",
    "TUNING_SEEDS",
    "TUNING_SETTING",
    "TUNING_TRIALS",
    "Param",
    "Round",
    "best_constants",
    "budget_table",
    "check_tuning_seeds",
    "constants_table",
    "held_out_choice",
    "load_study",
    "objective_value",
    "open_study",
    "round_best",
    "setting_of",
    "study_name",
    "trial_specs",
    "trials_table",
    "tune",
    "tuned_constants",
    "write_held_out_choice",
    "write_tuned_constants",
]

ENDPOINT = (
    "late-window Case-1 share: the fraction of a run's last 10% of training episodes that end reached "
    "and stopped (Fig. 5, Case 1), averaged over the trial's seeds"
)
"""The primary endpoint, which tuning maximises and the confirmatory study pre-registers. Why: it is
what the paper's Figs. 7–8 show (success over training), it is defined for every run (no censoring,
unlike a time to a threshold), it reads the same at any training length, and it is the measure on
which the paper-like reading fails (≈ 0.2). Ours."""

LESS_COLLAPSES = (
    "the late-window Case-1 share averaged over the trial's seeds, less the share of its seeds that collapsed "
    "(a last 500-episode window more than 0.2 below the run's best, metrics.collapse)"
)
"""The objective of a round that must not reward luck (issue 42): a setting that wins on two seeds and
falls on the third scores a third of a point below one that holds on all three, about three times
the spread of the late share over seeds at 256-256. Ours."""

OBJECTIVES = (ENDPOINT, LESS_COLLAPSES)
"""What a round's trials may score."""

TUNING_SEEDS = tuple(SEED_BLOCKS["tuning"][:2])
"""The seeds of every trial (201, 202): two, the same for every algorithm and trial. Ours."""

TUNING_SEED = 19
"""Seed of the samplers (trial n's TPE sampler is seeded ``TUNING_SEED + n``). Ours."""

TUNING_TRIALS = 8
"""The budget: complete trials per algorithm, the same for all four (about 7 minutes of one core per
64-64 trial here). Ours."""

STARTUP_TRIALS = 4
"""Trials of random search before TPE models the results (Optuna's default is 10, more than the
budget here allows). Ours."""


def _optuna() -> Any:
    """Optuna, imported when needed (its tqdm, in a notebook without widgets, would warn on stderr)."""
    import warnings

    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="IProgress not found")
        import optuna
    return optuna


@dataclass(frozen=True)
class Param:
    """One dimension of a search space: a ``--set`` field, its range, log-uniform or uniform, integer or not."""

    low: float
    high: float
    log: bool = False
    integer: bool = False

    def __post_init__(self) -> None:
        if not (math.isfinite(self.low) and math.isfinite(self.high) and self.low < self.high):
            raise ValueError(f"a search range needs low < high, both finite; got [{self.low}, {self.high}]")
        if self.log and self.low <= 0:
            raise ValueError(f"a log-uniform range needs low > 0, got {self.low}")


_BASELINE = {
    "agent.actor_lr": Param(1e-4, 3e-3, log=True),
    "agent.critic_lr": Param(1e-4, 3e-3, log=True),
    "agent.exploration_noise": Param(0.02, 0.4, log=True),
}
_REBIRTH = {"agent.rebirth_threshold": Param(0.05, 0.45)}

SEARCH_SPACES: dict[str, dict[str, Param]] = {
    "ddpg": dict(_BASELINE),
    "td3": dict(_BASELINE),
    "rtd3": {**_BASELINE, **_REBIRTH},
    "atrtd3": {
        "agent.tetanic_top_t": Param(2, 256, log=True, integer=True),
        "agent.tetanic_kappa": Param(0.0, 1.0),
        "agent.amnesia_threshold": Param(1e-5, 1e-2, log=True),
        "agent.amnesia_k": Param(1e-3, 0.3, log=True),
        **_REBIRTH,
    },
}
"""What each algorithm's tuning varies. The baselines: learning rates and exploration noise (the
settings TD3's results are most sensitive to); RTD3 adds its rebirth threshold; ATRTD3 its four
constants T, κ, τ_a, k (which the paper does not give) and the rebirth threshold, at the baselines'
default learning rates and noise. Every algorithm gets the same trials and seeds. Ranges: ours,
about a decade either side of the defaults."""


@dataclass(frozen=True)
class Round:
    """One declared round of tuning: the algorithms it searches and over what, the seeds and budget of
    every algorithm's search, the settings each search tries first, and the algorithm whose best
    settings another's trials train on. A round is declared (committed) before its first trial."""

    name: str
    """The round's name in its study names and trial folders ('' for the first round's, which predate rounds)."""
    doc: str
    seeds: tuple[int, ...]
    trials: int
    spaces: Mapping[str, dict[str, Param]]
    first: Mapping[str, dict[str, object]] = field(default_factory=dict)
    """Per algorithm: the settings enqueued as its trial 0."""
    base_from: Mapping[str, str] = field(default_factory=dict)
    """Per algorithm: the algorithm of the same round whose best trial's settings its trials train on
    (that search must be complete first)."""
    objective: str = ENDPOINT
    """What each trial scores (one of :data:`OBJECTIVES`)."""
    setting: str | None = None
    """The one pilot setting the round searches in (None: the one ``--setting`` names)."""

    def __post_init__(self) -> None:
        if self.objective not in OBJECTIVES:
            raise ValueError(f"unknown objective {self.objective!r}; expected one of {OBJECTIVES}")


FIRST = Round(
    "",
    "the first round (issue 19): the four algorithms, 8 trials of 2 seeds, each at the default learning rates "
    "and noise but for its own searched settings",
    TUNING_SEEDS,
    TUNING_TRIALS,
    SEARCH_SPACES,
)

SECOND = Round(
    "second",
    "the second round (issue 30): TD3 over its learning rates and noise, its first-round best as trial 0; "
    "then ATRTD3 over its mechanisms' constants on TD3's best of this round, its first-round best as "
    "trial 0; 12 trials of 4 fresh tuning seeds each, the same budget for both, scored by ENDPOINT",
    tuple(SEED_BLOCKS["tuning"][2:6]),
    12,
    {"td3": dict(_BASELINE), "atrtd3": dict(SEARCH_SPACES["atrtd3"])},
    {"td3": dict(TUNED["td3"]), "atrtd3": dict(TUNED["atrtd3"])},
    {"atrtd3": "td3"},
)
"""ATRTD3 tuned on TD3's base (issue 30): the first round searched ATRTD3's constants at the default
learning rates and noise, and the confirmatory study ran them on TD3's tuned ones, a combination no
trial had tried. TD3 searches first, so that ATRTD3 searches on TD3's final base; both get 12 trials
of 4 seeds (203–206, which no trial of the first round used: its best settings were chosen on 201 and
202, where trial 0 would start ahead). The objective is the first round's (:data:`ENDPOINT`), the
confirmatory study's primary endpoint. The space is the first round's, which reaches small κ·T
(κ from 0, T from 2), where the collapse diagnosis points. Ours."""

_REFERENCE = {  # the TD3 reference's learning rates and noise: the agent's defaults (AgentConfig)
    "agent.actor_lr": 3e-4,
    "agent.critic_lr": 3e-4,
    "agent.exploration_noise": 0.1,
}
_AROUND_REFERENCE = {
    "agent.actor_lr": Param(1e-4, 1e-3, log=True),
    "agent.critic_lr": Param(1e-4, 1e-3, log=True),
    "agent.exploration_noise": Param(0.05, 0.3, log=True),
}
_CONSTANTS = {name: p for name, p in SEARCH_SPACES["atrtd3"].items() if name != "agent.rebirth_threshold"}
_DEFAULT_CONSTANTS = {  # ATRTD3's four constants at the agent's defaults (AgentConfig)
    "agent.tetanic_top_t": 32,
    "agent.tetanic_kappa": 0.5,
    "agent.amnesia_threshold": 0.001,
    "agent.amnesia_k": 0.01,
}

THIRD = Round(
    "third",
    "the third round (issue 42), on the base where TD3 learns (td3_256_scaled, the one the base pilot accepted): "
    "TD3 over its learning rates and noise around the reference's, ATRTD3 "
    "over its four constants together with the same learning rates and noise; each starts from its "
    "defaults (trial 0); 6 trials of 3 fresh tuning seeds each, the same budget for both, scored by "
    "LESS_COLLAPSES",
    tuple(SEED_BLOCKS["tuning"][6:9]),
    6,
    {"td3": dict(_AROUND_REFERENCE), "atrtd3": {**_CONSTANTS, **_AROUND_REFERENCE}},
    {"td3": dict(_REFERENCE), "atrtd3": {**_DEFAULT_CONSTANTS, **_REFERENCE}},
    objective=LESS_COLLAPSES,
    setting=DECIDING_BASE,
)
"""The deciding study's tuning (issue 42). Neither search builds on the other: ATRTD3 searches its
learning rates and noise with its constants, which no earlier round did, so both are tuned from the
same starting point, each at its own defaults. The ranges: a factor of about three either side of the
reference's learning rates and noise, ATRTD3's constants over the first round's ranges (its rebirth
threshold stays at its default). 6 trials of 3 seeds (207–209, which no round used) at 5,000 episodes
cost about 5 core-hours per algorithm at 256-256 (15.8 core-minutes a seed-run, the base pilot's),
within the issue's budget; 3 seeds so that the objective sees a collapse on one of them. Ours.

Its setting is the base the base pilot accepted (:data:`~replication.analysis.base_pilot.CANDIDATES`
in turn): td3_256, declared here first, was not (median greedy late success 0.79 < 0.8); td3_256_scaled
was (no collapse in 16 seeds, median greedy late success 0.82). No trial ran before the switch."""

ROUNDS = {"first": FIRST, "second": SECOND, "third": THIRD}
"""The rounds of tuning, by name (``replicate tune --round``)."""


def setting_of(tuning_round: Round, setting: str | None = None) -> str:
    """The pilot setting a search of ``tuning_round`` trains in: the one named, else the round's own,
    else :data:`~replication.experiments.readings.TUNING_SETTING`."""
    return setting or tuning_round.setting or TUNING_SETTING


def check_tuning_seeds(seeds: list[int]) -> list[int]:
    """The seeds, if every one lies in the tuning block (:data:`~replication.experiments.seeds.SEED_BLOCKS`),
    disjoint from every seed a reported comparison uses; else ValueError before any work."""
    groups, _ = check_grid(seeds, ["td3"])
    outside = [s for s in groups if s not in SEED_BLOCKS["tuning"]]
    if outside:
        block = SEED_BLOCKS["tuning"]
        raise ValueError(
            f"tuning seeds must lie in {block.start}–{block.stop - 1}, apart from the seeds of every reported "
            f"comparison; got {outside}"
        )
    return groups


def _check(
    algorithm: str, setting: str, trials: int, settings: dict[str, Reading], tuning_round: Round = FIRST
) -> None:
    if algorithm not in tuning_round.spaces:
        where = f"the {tuning_round.name} round searches" if tuning_round.name else "expected one of"
        raise ValueError(f"unknown algorithm {algorithm!r}; {where} {list(tuning_round.spaces)}")
    if setting not in settings:
        raise ValueError(f"unknown pilot setting {setting!r}; expected one of {list(settings)}")
    if tuning_round.setting is not None and setting != tuning_round.setting:
        raise ValueError(f"the {tuning_round.name} round searches in {tuning_round.setting!r}, got --setting {setting}")
    if isinstance(trials, bool) or not isinstance(trials, int) or trials < 1:
        raise ValueError(f"--trials must be a positive integer, got {trials!r}")


def trial_specs(
    algorithm: str,
    setting: str,
    params: dict[str, Any],
    number: int,
    seeds: list[int],
    output: Path,
    settings: dict[str, Reading] = PILOT_SETTINGS,
    base: Mapping[str, object] | None = None,
    tuning_round: Round = FIRST,
) -> list[RunSpec]:
    """Trial ``number``'s runs: ``algorithm`` on ``seeds`` in ``setting`` (of ``settings``) with
    ``base`` then ``params`` (``--set`` fields) on top, under
    ``<output>/[<round>/]<algorithm>/trial<NNN>/<setting>/``."""
    reading = settings[setting]
    chosen = {**(base or {}), **params}
    overrides = {**reading.overrides, **dict(sorted(chosen.items()))}
    table = {setting: replace(reading, overrides=overrides, algorithms=(algorithm,))}
    return reading_specs(table, [setting], seeds, Path(output) / tuning_round.name / algorithm / f"trial{number:03d}")


def objective_value(specs: list[RunSpec], fraction: float = LATE_FRACTION, objective: str = ENDPOINT) -> float:
    """``objective`` (:data:`ENDPOINT`, the mean over runs of their late-window success share, or
    :data:`LESS_COLLAPSES`, that less the share of runs that collapsed) of complete runs."""
    from replication.domain.metrics import collapse, late_window

    if objective not in OBJECTIVES:
        raise ValueError(f"unknown objective {objective!r}; expected one of {OBJECTIVES}")
    successes = [read_log(spec.path(".csv"))["success"].to_numpy(dtype=float) for spec in specs]
    value = sum(float(late_window(s, fraction).mean()) for s in successes) / len(successes)
    if objective == LESS_COLLAPSES:
        value -= sum(collapse(s).collapsed for s in successes) / len(successes)
    return float(value)


def study_name(algorithm: str, setting: str, tuning_round: Round = FIRST) -> str:
    return f"{setting}/{algorithm}" + (f"/{tuning_round.name}" if tuning_round.name else "")


def load_study(storage: Path, algorithm: str, setting: str, tuning_round: Round = FIRST) -> optuna.Study:
    """The search of ``algorithm`` in ``setting`` (and round) from the SQLite database ``storage`` (made if new)."""
    optuna = _optuna()

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage.parent.mkdir(parents=True, exist_ok=True)
    return optuna.create_study(
        storage=f"sqlite:///{storage}",
        study_name=study_name(algorithm, setting, tuning_round),
        direction="maximize",
        load_if_exists=True,
    )


def open_study(
    storage: Path, algorithm: str, setting: str = TUNING_SETTING, tuning_round: Round = FIRST
) -> optuna.Study:
    """The search of ``algorithm`` in ``setting`` (and round) from the SQLite database ``storage``,
    to read (ValueError if there is none; nothing is created)."""
    optuna = _optuna()

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    if not Path(storage).is_file():
        raise ValueError(f"no tuning database at {storage}; run: replicate tune")
    try:
        return optuna.load_study(
            study_name=study_name(algorithm, setting, tuning_round), storage=f"sqlite:///{storage}"
        )
    except KeyError:
        command = f"replicate tune --algorithm {algorithm}" + (
            f" --round {tuning_round.name}" if tuning_round.name else ""
        )
        raise ValueError(
            f"no search {study_name(algorithm, setting, tuning_round)!r} in {storage}; run: {command}"
        ) from None


def tune(
    algorithm: str,
    setting: str,
    trials: int,
    seeds: list[int],
    output: Path,
    train: Callable[[list[RunSpec]], object],
    seed: int = TUNING_SEED,
    settings: dict[str, Reading] = PILOT_SETTINGS,
    tuning_round: Round = FIRST,
) -> optuna.Study:
    """Run ``algorithm``'s search of ``tuning_round`` in ``setting`` until it has ``trials`` complete trials:
    each trial's runs are trained by ``train`` (e.g. :func:`~replication.experiments.grid.run_grid`),
    then scored by :func:`objective_value`. The round's settings for the algorithm are its trial 0,
    and its trials train on the best settings of the search it builds on (which must be complete).
    Finishes first a trial that a killed search left RUNNING. ``settings`` holds ``setting`` (the
    pilot's by default)."""
    optuna = _optuna()

    _check(algorithm, setting, trials, settings, tuning_round)
    seeds = check_tuning_seeds(seeds)
    storage = Path(output) / "tuning.sqlite3"
    base = _base(storage, algorithm, setting, tuning_round)
    study = load_study(storage, algorithm, setting, tuning_round)
    _check_same_search(study, algorithm, setting, seeds, seed, tuning_round, base)
    distributions = {name: _distribution(param) for name, param in tuning_round.spaces[algorithm].items()}
    if not study.trials and algorithm in tuning_round.first:
        study.enqueue_trial(tuning_round.first[algorithm])
    while True:
        done = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
        if len(done) >= trials:
            return study
        running = [t for t in study.trials if t.state == optuna.trial.TrialState.RUNNING]
        if running:  # left by a search that was killed: finish it with the same parameters
            number, params = running[0].number, running[0].params
        else:
            study.sampler = optuna.samplers.TPESampler(seed=seed + len(study.trials), n_startup_trials=STARTUP_TRIALS)
            trial = study.ask(distributions)
            number, params = trial.number, trial.params
        specs = trial_specs(algorithm, setting, params, number, seeds, output, settings, base, tuning_round)
        train(specs)
        study.tell(number, objective_value(specs, objective=tuning_round.objective))


def _base(storage: Path, algorithm: str, setting: str, tuning_round: Round) -> dict[str, object]:
    """The settings ``algorithm``'s trials train on in ``tuning_round``: the best of the search it builds
    on (:func:`round_best`); none for a search that builds on none."""
    under = tuning_round.base_from.get(algorithm)
    if under is None:
        return {}
    return round_best(storage, under, setting, tuning_round, f"{algorithm}'s {tuning_round.name} round trains on it")


def round_best(storage: Path, algorithm: str, setting: str, tuning_round: Round, why: str = "") -> dict[str, object]:
    """The settings of ``algorithm``'s best complete trial (the first of equals) in ``tuning_round``,
    once its search has the round's budget; ValueError naming the command that completes it (and
    ``why`` it is needed) before."""
    command = f"replicate tune --algorithm {algorithm}" + (f" --round {tuning_round.name}" if tuning_round.name else "")
    needed = f" ({why})" if why else ""
    if not Path(storage).is_file():
        raise ValueError(f"no search of {algorithm} in {storage}{needed}; run first: {command}")
    study = open_study(storage, algorithm, setting, tuning_round)
    complete = [t for t in study.trials if t.state.name == "COMPLETE"]
    if len(complete) < tuning_round.trials:
        raise ValueError(
            f"{algorithm}'s search has {len(complete)} of {tuning_round.trials} trials{needed}; run first: {command}"
        )
    best = max(complete, key=lambda t: (t.value, -t.number))
    space = tuning_round.spaces[algorithm]
    return {name: _python(best.params[name], space[name]) for name in space}


def _distribution(param: Param) -> optuna.distributions.BaseDistribution:
    optuna = _optuna()

    if param.integer:
        return optuna.distributions.IntDistribution(int(param.low), int(param.high), log=param.log)
    return optuna.distributions.FloatDistribution(param.low, param.high, log=param.log)


def _check_same_search(
    study: optuna.Study,
    algorithm: str,
    setting: str,
    seeds: list[int],
    seed: int,
    tuning_round: Round = FIRST,
    base: Mapping[str, object] | None = None,
) -> None:
    """A search resumes only with the seeds, sampler seed, space (and a round's trial 0 and base) it
    began with (recorded in the study)."""
    record: dict[str, object] = {
        "seeds": list(seeds),
        "sampler_seed": seed,
        "space": {n: [p.low, p.high, p.log, p.integer] for n, p in tuning_round.spaces[algorithm].items()},
        "setting": setting,
        "endpoint": tuning_round.objective,
    }
    if tuning_round.name:  # the first round's studies predate these records
        record |= {
            "round": tuning_round.name,
            "first": dict(tuning_round.first.get(algorithm, {})),
            "base": dict(base or {}),
        }
    known = study.user_attrs
    if not known:
        for key, value in record.items():
            study.set_user_attr(key, value)
        return
    differing = [key for key, value in record.items() if known.get(key) != value]
    if differing:
        raise ValueError(
            f"the search {study.study_name!r} began with other {', '.join(differing)} "
            f"({ {k: known.get(k) for k in differing} }); use another --output to start a new one"
        )


def trials_table(storage: Path, setting: str = TUNING_SETTING) -> pd.DataFrame:
    """Every trial of every algorithm's search in ``setting`` (index algorithm, trial): its state, its
    value (the endpoint on the tuning seeds) and its settings, one column per searched field."""
    optuna = _optuna()
    import pandas as pd

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    url = f"sqlite:///{storage}"
    names = {s.study_name for s in optuna.get_all_study_summaries(url)} if Path(storage).exists() else set()
    rows = []
    for algorithm in ALGORITHM_NAMES:
        if study_name(algorithm, setting) not in names:
            continue
        for trial in optuna.load_study(study_name=study_name(algorithm, setting), storage=url).trials:
            rows.append({"algorithm": algorithm, "trial": trial.number, "state": trial.state.name, "value": trial.value,
                         **trial.params})  # fmt: skip
    if not rows:
        raise ValueError(f"no tuning trial in {storage} for setting {setting!r}; run: replicate tune")
    return pd.DataFrame(rows).set_index(["algorithm", "trial"])


def best_constants(trials: pd.DataFrame) -> dict[str, dict[str, object]]:
    """Per algorithm (of :func:`trials_table`): the settings of its best complete trial, the first of
    equals; what :data:`~replication.experiments.constants.TUNED` must hold."""
    best = {}
    for algorithm, group in trials.groupby(level="algorithm", sort=False):
        done = group[group["state"] == "COMPLETE"]
        if len(done):
            row = done.loc[done["value"].idxmax()]
            space = SEARCH_SPACES[str(algorithm)]
            best[str(algorithm)] = {name: _python(row[name], space[name]) for name in space}
    return best


def tuned_constants(storage: Path, setting: str = TUNING_SETTING) -> dict[str, dict[str, dict[str, object]]]:
    """Per round and algorithm: the settings of its best complete trial (the first of equals), for every
    search that has its round's budget; what :data:`~replication.experiments.constants.TUNED_FILE` holds."""
    rounds = {"first": best_constants(trials_table(storage, setting))}
    for name, tuning_round in ROUNDS.items():
        if tuning_round is not FIRST:
            where = tuning_round.setting or setting  # a round declared on its own base searches there
            done = [a for a in tuning_round.spaces if _budget_spent(storage, a, where, tuning_round)]
            if done:
                rounds[name] = {a: round_best(storage, a, where, tuning_round) for a in done}
    return rounds


def write_tuned_constants(storage: Path, path: Path = TUNED_FILE, setting: str = TUNING_SETTING) -> Path:
    """Write :func:`tuned_constants` of ``storage`` to ``path`` (``replicate tune --export``)."""
    atomic_write_text(path, json.dumps(tuned_constants(storage, setting), indent=2) + "\n")
    return Path(path)


def held_out_choice(root: str | Path = "data/held_out_third") -> dict[str, dict[str, object]]:
    """The third round's rule applied (:data:`~replication.experiments.readings.THIRD_HELD_OUT`): per
    algorithm, :data:`THIRD`'s objective on the held-out seeds at its third-round best and at its
    defaults, and which the deciding study keeps: its best, unless its defaults score higher there
    (where its best is its defaults, one set of runs stands for both:
    :func:`~replication.experiments.readings.stand_in`).
    ValueError, naming the command, until every held-out run under ``root`` is complete."""
    choice: dict[str, dict[str, object]] = {}
    every = reading_specs(THIRD_HELD_OUT, None, None, root, "held-out setting")
    for algorithm in THIRD_HELD_OUT["third_tuned"].algorithms:
        scores = {}
        for name, reading in THIRD_HELD_OUT.items():
            own = [s for s in every if s.study == name and s.algorithm == algorithm]
            specs = [stand_in(s, every) for s in own]  # the same run, where the best is the defaults
            missing = [s.name for s in specs if not s.recorded_complete]
            if missing:
                raise ValueError(
                    f"the third round's held-out comparison is not complete under {root} ({len(missing)} of "
                    f"{len(specs)} {algorithm} runs of {name} missing, {missing[0]} first); "
                    "train them with: replicate held-out --round third"
                )
            scores[reading.constants] = objective_value(specs, objective=THIRD.objective)
        kept = "defaults" if scores["defaults"] > scores["third_round"] else "third_round"
        choice[algorithm] = {"scores": scores, "kept": kept, "constants": CONSTANTS[kept].get(algorithm, {})}
    return choice


def write_held_out_choice(root: str | Path = "data/held_out_third", path: Path = DECIDING_FILE) -> Path:
    """Write :func:`held_out_choice` to ``path`` (``replicate held-out --round third --export``): the
    constants :data:`~replication.experiments.constants.CONSTANTS` names ``deciding``."""
    atomic_write_text(path, json.dumps(held_out_choice(root), indent=2) + "\n")
    return Path(path)


def _budget_spent(storage: Path, algorithm: str, setting: str, tuning_round: Round) -> bool:
    """Whether ``algorithm``'s search of ``tuning_round`` has its budget of complete trials."""
    try:
        study = open_study(storage, algorithm, setting, tuning_round)
    except ValueError:  # no such search yet
        return False
    return sum(t.state.name == "COMPLETE" for t in study.trials) >= tuning_round.trials


def _python(value: Any, param: Param) -> object:
    return int(value) if param.integer else float(value)


def constants_table(best: dict[str, dict[str, object]], setting: str = TUNING_SETTING) -> pd.DataFrame:
    """Per algorithm and searched field (:func:`best_constants`): the default of ``setting`` and the
    tuned value, side by side."""
    import pandas as pd

    defaults = resolve_config(STUDY_PROFILE, PILOT_SETTINGS[setting].overrides)
    rows = []
    for algorithm, values in best.items():
        for setting_name, value in values.items():
            section, _, name = setting_name.partition(".")
            rows.append(
                {
                    "algorithm": algorithm,
                    "setting": setting_name,
                    "default": getattr(getattr(defaults, section), name),
                    "tuned": value,
                }
            )
    return pd.DataFrame(rows).set_index(["algorithm", "setting"])


def budget_table(
    trials: pd.DataFrame, planned: int, setting: str = TUNING_SETTING, settings: dict[str, Reading] = PILOT_SETTINGS
) -> pd.DataFrame:
    """Per algorithm: the complete trials (of ``planned``), the seeds and episodes of each, the best
    value so far and its trial: the budget each algorithm had, reported beside what it found."""
    import pandas as pd  # here, not at import: the command line starts without it

    rows = []
    for algorithm, group in trials.groupby(level="algorithm", sort=False):
        done = group[group["state"] == "COMPLETE"]
        best = done["value"].idxmax()[1] if len(done) else None
        rows.append(
            {
                "algorithm": algorithm,
                "complete trials": len(done),
                "planned": planned,
                "seeds per trial": len(TUNING_SEEDS),
                "episodes per run": resolve_config(STUDY_PROFILE, settings[setting].overrides).episodes,
                "best value": float(done["value"].max()) if len(done) else float("nan"),
                "best trial": best,
            }
        )
    return pd.DataFrame(rows).set_index("algorithm")
