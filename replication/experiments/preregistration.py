"""The confirmatory study's pre-registration (issue 22): a YAML file committed before any of the
study's runs, which says what will be trained and how it will be judged. Training
(``replicate confirm``) and the analysis both read it; :func:`load_preregistration` refuses a file
that leaves a decision open or contradicts the package (an unknown setting, algorithm or endpoint,
seeds outside the confirmatory block, α outside (0, 1), a seed count that its own power table does
not support), so that nothing is decided after the data are in.

Endpoints (:data:`ENDPOINTS`) are per-seed measures of a run, computed by
:func:`replication.analysis.confirmatory.endpoint_value`:

- ``late_success``: the late-window Case-1 share (the tuning's objective,
  :data:`~replication.experiments.tuning.ENDPOINT`), higher is better;
- ``restricted_episodes_to_50`` and ``restricted_episodes_to_90``: the episode at which the rolling
  Case-1 share first reaches 50% (90%), a run that never does counting as the horizon (its length):
  a restricted time to the goal, lower is better;
- ``collapsed``: 1 if the run ends more than 0.2 below its best 500-episode window (a late collapse,
  :func:`replication.domain.metrics.collapse`), else 0, lower is better; its mean difference is
  a difference of collapse rates, and its signed-rank test a sign test of the discordant seeds;
- ``early_success``: the Case-1 share over the first half of training
  (:data:`~replication.domain.metrics.EARLY_FRACTION`), higher is better: a speed that needs no
  censoring (the deciding study's, issue 42);
- ``late_score``, ``late_final_distance`` and ``late_distance_variance``: the late window's mean
  average score (higher is better), mean final distance and variance of the final distance (lower is
  better), per run: the indexes of the paper's Fig. 9 (its "stability" read as that variance);
- ``greedy_success``: the greedy policy's Case-1 share over the evaluation episodes (held-out targets,
  no exploration noise, no amnesia) of the evaluations run in the late window, higher is better.

A plan may add a one-sided ``superiority`` test of its primaries (toward each endpoint's better
direction, powered at the smallest effect of interest), beside the two-sided test and TOST, and say
how ties are handled (:data:`TIES`).

A plan may be group-sequential (:class:`Looks`, the deciding study's, issue 42): it names the seeds
per arm at each look, the last its seed count, and the one-sided alpha each primary spends over them
(O'Brien–Fleming type, Lan–DeMets: :mod:`replication.analysis.sequential`); its power table then
gives, per primary, the power to declare superiority at an effect the size of the margin and
equivalence at none.

The study's arms (:func:`confirmatory_readings`): ``comparison``, the algorithms compared, paired by
seed; ``positive_control``, one algorithm with a handicap of known direction on the same seeds;
``negative_control``, the same algorithm and configuration as in the comparison on the next seeds,
so that any difference it shows is the test's false alarm. A plan may drop the negative control,
saying why (``negative_control: {dropped: …}``).
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from replication.common.names import ALGORITHM_NAMES
from replication.experiments.constants import CONSTANTS
from replication.experiments.profiles import NO_OVERRIDES, Overrides, parse_overrides
from replication.experiments.readings import PILOT_SETTINGS, Reading, reading_specs
from replication.experiments.runs import RunSpec
from replication.experiments.seeds import SEED_BLOCKS

__all__ = [
    "ARMS",
    "CONTROL_POWERS",
    "CORRECTIONS",
    "ENDPOINTS",
    "SPENDING",
    "TIES",
    "TIE_DECIMALS",
    "Control",
    "Endpoint",
    "Looks",
    "Preregistration",
    "confirmatory_readings",
    "confirmatory_specs",
    "last_look",
    "load_preregistration",
]

ENDPOINTS = {
    "late_success": True,
    "restricted_episodes_to_50": False,
    "restricted_episodes_to_90": False,
    "collapsed": False,
    "greedy_success": True,
    "early_success": True,
    "late_score": True,
    "late_final_distance": False,
    "late_distance_variance": False,
}
"""The endpoints a pre-registration may name, each with whether higher is better."""

TIES = ("floating-point", "rounded")
"""How a plan's paired differences meet the signed-rank test: as computed in floating point (the first
plan, which said nothing), or rounded to :data:`TIE_DECIMALS` decimals first, so that differences that
are equal in exact arithmetic (of k/500 shares, say) tie exactly."""

TIE_DECIMALS = 9
"""Decimals the ``rounded`` tie method keeps (a share's difference is a multiple of 1/500 and a time's
an integer, far coarser; floating-point noise is near 1e-16)."""

CORRECTIONS = ("holm", "benjamini-hochberg")
"""How a family's p-values are corrected (a group-sequential plan's primaries: by ``bonferroni``, each
spending ``alpha`` / their number over its looks)."""

SPENDING = ("lan-demets-obrien-fleming",)
"""The alpha-spending rules a group-sequential plan may name (:mod:`replication.analysis.sequential`)."""

ARMS = ("comparison", "positive_control", "negative_control")
"""The study's arms, each trained into ``<runs_dir>/<arm>/``."""


@dataclass(frozen=True)
class Endpoint:
    """One pre-registered endpoint: the smallest effect of interest and the equivalence margin (in
    the endpoint's unit), and the direction that is better."""

    name: str
    smallest_effect: float
    margin: float
    higher_is_better: bool


@dataclass(frozen=True)
class Control:
    """A control arm: ``algorithm`` with ``overrides`` (its handicap, by field) on the comparison's seeds
    shifted by ``seed_offset``, compared with the same algorithm of the comparison, and the sign
    its mean difference is expected to have (-1, +1, or 0 for none)."""

    algorithm: str
    overrides: Overrides
    seed_offset: int
    expected_sign: int
    why: str


@dataclass(frozen=True)
class Looks:
    """A group-sequential plan's looks: the seeds per arm at each (increasing, the last the plan's
    seed count), the spending rule (:data:`SPENDING`) and the one-sided alpha each primary spends
    over them (a family's alpha divided among the primaries: each primary is decided superior,
    inferior or equivalent at a look's nominal alpha)."""

    seeds: tuple[int, ...]
    spending: str
    alpha_per_primary: float


@dataclass(frozen=True)
class Preregistration:
    """What the confirmatory study trains and how it judges it (the file's fields, checked)."""

    question: str
    setting: str
    constants: str
    seeds: tuple[int, ...]
    runs_dir: Path
    algorithms: tuple[str, ...]
    primary: tuple[str, str]
    endpoints: tuple[Endpoint, ...]
    secondary: tuple[tuple[str, str], ...]
    secondary_endpoints: tuple[Endpoint, ...]
    alpha: float
    primary_correction: str
    secondary_correction: str
    resamples: int
    power: dict[str, Any]
    controls: dict[str, Control]
    decisions: dict[str, str]
    """How each test is decided (the file's words: the test, difference, equivalence, controls, …)."""
    superiority: bool = False
    """Whether the primaries are decided by a one-sided superiority test (Holm over the primaries):
    "better" when it rejects, "worse" only when the two-sided test does."""
    ties: str = "floating-point"
    """How the differences meet the signed-rank test (:data:`TIES`)."""
    looks: Looks | None = None
    """A group-sequential plan's looks; None for a plan that reads its seeds once."""
    dropped: dict[str, str] | None = None
    """Controls the plan drops, each with why (only the negative control may be)."""

    @property
    def planned_runs(self) -> int:
        """How many runs the study trains: each algorithm of the comparison and each control, on as
        many seeds as the comparison."""
        return len(self.seeds) * (len(self.algorithms) + len(self.controls))

    @property
    def all_seeds(self) -> tuple[int, ...]:
        """Every seed the study trains: the comparison's and its controls'."""
        offsets = sorted({0, *(c.seed_offset for c in self.controls.values())})
        return tuple(s + o for o in offsets for s in self.seeds)


def _require(raw: dict, key: str, path: Path) -> Any:
    if key not in raw:
        raise ValueError(f"{path}: the pre-registration leaves {key!r} open; every field must be decided")
    return raw[key]


def _endpoints(raw: dict, path: Path, field: str) -> list[Endpoint]:
    endpoints = []
    for name, spec in raw.items():
        if name not in ENDPOINTS:
            raise ValueError(f"{path}: {field} {name!r}; expected some of {list(ENDPOINTS)}")
        effect, margin = float(spec["smallest_effect"]), float(spec["margin"])
        if not (effect > 0 and margin > 0):
            raise ValueError(f"{path}: endpoint {name!r} needs a positive smallest effect and margin")
        endpoints.append(Endpoint(name, effect, margin, ENDPOINTS[name]))
    return endpoints


SEQUENTIAL_POWERS = ("superiority", "equivalence")
"""What a group-sequential plan's power row gives per primary: the power to declare it superior at an
effect the size of its margin, and equivalent at none."""

CONTROL_POWERS = ("at_margin", "at_none")
"""What a group-sequential plan's power row may give for its positive control, part of its stopping
rule: the power to detect it (planted at the first primary's margin) when the comparison's true effect
is the margins, and when it is none."""

Powers = float | dict[str, float] | dict[str, dict[str, float]]


def _powers(raw: object, endpoints: list[Endpoint], path: Path, sequential: bool) -> Powers:
    """One row of a power table: one power (one primary), or one per primary endpoint (several, tested
    under Holm), and optionally ``all``, the power of every one rejecting together; in a
    group-sequential plan, per primary its :data:`SEQUENTIAL_POWERS` (and optionally ``all``), and
    optionally ``positive_control``, its :data:`CONTROL_POWERS`."""
    if not isinstance(raw, dict):
        if sequential:
            raise ValueError(f"{path}: a sequential plan's power row gives each primary's {list(SEQUENTIAL_POWERS)}")
        return float(raw)  # type: ignore[arg-type]
    names = [e.name for e in endpoints]
    optional = {"all", "positive_control"} if sequential else {"all"}
    if sorted(set(raw) - optional) != sorted(names):
        raise ValueError(
            f"{path}: a power table's row names the primaries {names} (and {' and '.join(sorted(optional))}), "
            f"got {sorted(raw)}"
        )
    if not sequential:
        return {str(name): float(value) for name, value in raw.items()}
    row = {}
    for name, value in raw.items():
        if name == "positive_control":
            if not isinstance(value, dict) or sorted(value) != sorted(CONTROL_POWERS):
                raise ValueError(f"{path}: a power row's positive_control gives {list(CONTROL_POWERS)}, got {value!r}")
        elif not isinstance(value, dict) or sorted(value) != sorted(SEQUENTIAL_POWERS):
            raise ValueError(
                f"{path}: a sequential plan's power row gives {name}'s {list(SEQUENTIAL_POWERS)}, got {value!r}"
            )
        row[str(name)] = {str(k): float(v) for k, v in value.items()}
    return row


def _reaches(powers: Powers, target: float) -> bool:
    """Whether a row's power reaches ``target``: every primary's (``all`` is not the criterion), each
    of a sequential plan's powers, its positive control's too where the row gives them."""
    if not isinstance(powers, dict):
        return powers >= target
    for name, value in powers.items():
        if name == "all":
            continue
        if any(p < target for p in (value.values() if isinstance(value, dict) else [value])):
            return False
    return True


def _sequential(raw: dict, n_seeds: int, alpha: float, primaries: int, path: Path) -> Looks | None:
    """A plan's looks (None for a plan that reads its seeds once): a sequential plan splits its alpha
    among its primaries by Bonferroni, each spending its share over the looks."""
    if "looks" not in raw:
        return None
    looks = _looks(raw["looks"], n_seeds, path)
    correction = raw["corrections"].get("primary")
    if correction != "bonferroni" or abs(looks.alpha_per_primary * primaries - alpha) > 1e-12:
        raise ValueError(
            f"{path}: a sequential plan splits alpha {alpha} among its {primaries} primaries by Bonferroni: "
            f"corrections.primary bonferroni and looks.alpha_per_primary {alpha / primaries:g}, got "
            f"{correction} and {looks.alpha_per_primary:g}"
        )
    return looks


def _looks(raw: object, n_seeds: int, path: Path) -> Looks:
    """A group-sequential plan's ``looks``, checked against its seed count (whether each look's seeds
    can reach its nominal alpha is the analysis's check, :func:`replication.analysis.deciding.check_looks`)."""
    if not isinstance(raw, dict):
        raise ValueError(f"{path}: looks maps seeds, spending and alpha_per_primary, got {raw!r}")
    seeds = tuple(int(n) for n in _require(raw, "seeds", path))
    if not seeds or seeds[0] < 2 or any(b <= a for a, b in itertools.pairwise(seeds)) or seeds[-1] != n_seeds:
        raise ValueError(f"{path}: looks.seeds {list(seeds)} must increase from at least 2 to seeds.count {n_seeds}")
    spending = _require(raw, "spending", path)
    if spending not in SPENDING:
        raise ValueError(f"{path}: looks.spending {spending!r}; expected one of {list(SPENDING)}")
    alpha = float(_require(raw, "alpha_per_primary", path))
    if not 0 < alpha < 0.5:
        raise ValueError(f"{path}: looks.alpha_per_primary must lie in (0, 0.5), got {alpha}")
    return Looks(seeds, str(spending), alpha)


def _handicap(raw: object, where: str) -> dict[str, object]:
    """A control's ``set``: a mapping of field to value, or a list of ``FIELD=VALUE`` texts (the first plan's)."""
    if isinstance(raw, dict):
        return {str(key): value for key, value in raw.items()}
    if isinstance(raw, list) and all(isinstance(text, str) for text in raw):
        return parse_overrides(raw)
    raise ValueError(f"{where} must map fields to values (or list FIELD=VALUE texts), got {raw!r}")


def _dropped(raw: dict, path: Path) -> dict[str, str]:
    """The controls a plan drops, each with why: only the negative control may be."""
    if isinstance(raw.get("positive_control"), dict) and "dropped" in raw["positive_control"]:
        raise ValueError(f"{path}: the positive control cannot be dropped: it vouches for the test's sensitivity")
    spec = raw.get("negative_control")
    if isinstance(spec, dict) and "dropped" in spec:
        return {"negative_control": str(spec["dropped"])}
    return {}


def _controls(raw: dict, algorithms: tuple[str, ...], n_seeds: int, path: Path) -> dict[str, Control]:
    controls = {}
    dropped = _dropped(raw, path)
    for arm in ("positive_control", "negative_control"):
        if arm in dropped:
            continue
        spec = _require(raw, arm, path)
        algorithm = spec.get("algorithm")
        if algorithm not in algorithms:
            raise ValueError(f"{path}: {arm}.algorithm {algorithm!r}; expected one of the compared {list(algorithms)}")
        offset, sign = int(spec.get("seed_offset", 0)), int(spec["expected_sign"])
        if sign not in (-1, 0, 1):
            raise ValueError(f"{path}: {arm}.expected_sign must be -1, 0 or 1, got {sign}")
        if offset and offset < n_seeds:
            raise ValueError(f"{path}: {arm}.seed_offset {offset} would reuse the comparison's seeds (< {n_seeds})")
        handicap = _handicap(spec.get("set", {}), f"{path}: {arm}.set")
        controls[arm] = Control(algorithm, handicap, offset, sign, str(_require(spec, "why", path)))
    if controls["positive_control"].expected_sign == 0 or not controls["positive_control"].overrides:
        raise ValueError(f"{path}: the positive control needs a handicap (set) and the sign it expects (-1 or 1)")
    if "negative_control" not in controls:
        return controls
    if controls["negative_control"].expected_sign != 0 or controls["negative_control"].overrides:
        raise ValueError(f"{path}: the negative control is the compared configuration itself (no set, sign 0)")
    if controls["negative_control"].seed_offset == 0:
        raise ValueError(f"{path}: the negative control needs other seeds (a seed_offset), or it repeats the runs")
    return controls


def _read_yaml(path: Path) -> Any:
    """The YAML at ``path``; ValueError naming it and the expected form if it is missing or not YAML."""
    import yaml

    expected = "expected a YAML file of the plan's fields, like data/confirmatory_second/preregistration.yaml"
    try:
        return yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise ValueError(f"no pre-registration at {path}; {expected}") from None
    except (IsADirectoryError, UnicodeDecodeError) as err:
        raise ValueError(f"{path} is not a pre-registration ({type(err).__name__}); {expected}") from None
    except yaml.YAMLError as err:
        where = getattr(err, "problem_mark", None)
        at = f" at line {where.line + 1}" if where is not None else ""
        raise ValueError(f"{path} is not valid YAML{at}; {expected}") from None


def load_preregistration(path: str | Path) -> Preregistration:
    """The pre-registration at ``path``, checked field by field (ValueError naming the field)."""
    path = Path(path)
    raw = _read_yaml(path)
    if not isinstance(raw, dict):
        raise ValueError(f"{path}: a pre-registration is a mapping of fields, got {type(raw).__name__}")
    setting = _require(raw, "setting", path)
    if setting not in PILOT_SETTINGS:
        raise ValueError(f"{path}: setting {setting!r} is not a pilot setting; expected one of {list(PILOT_SETTINGS)}")
    constants = _require(raw, "constants", path)
    if constants not in CONSTANTS:
        raise ValueError(f"{path}: constants {constants!r}; expected one of {list(CONSTANTS)}")
    algorithms = tuple(_require(raw, "algorithms", path))
    if not set(algorithms) <= set(ALGORITHM_NAMES) or len(set(algorithms)) != len(algorithms):
        raise ValueError(f"{path}: algorithms {list(algorithms)} must be distinct ones of {list(ALGORITHM_NAMES)}")
    comparisons = [tuple(_require(raw, "primary", path)), *map(tuple, raw.get("secondary", []))]
    for pair in comparisons:
        if len(pair) != 2 or not set(pair) <= set(algorithms) or pair[0] == pair[1]:
            raise ValueError(
                f"{path}: comparison {list(pair)} must name two different algorithms of {list(algorithms)}"
            )
    endpoints = _endpoints(_require(raw, "endpoints", path), path, "endpoint")
    if not 1 <= len(endpoints) <= 2:
        raise ValueError(f"{path}: one or two primary endpoints, got {len(endpoints)}")
    secondary_endpoints = _endpoints(raw.get("secondary_endpoints", {}), path, "secondary endpoint")
    alpha = float(_require(raw, "alpha", path))
    if not 0 < alpha < 1:
        raise ValueError(f"{path}: alpha must lie in (0, 1), got {alpha}")
    corrections = _require(raw, "corrections", path)
    for key in ("primary", "secondary"):
        allowed = (*CORRECTIONS, "bonferroni") if key == "primary" and "looks" in raw else CORRECTIONS
        if corrections.get(key) not in allowed:
            raise ValueError(f"{path}: corrections.{key} {corrections.get(key)!r}; expected one of {list(allowed)}")
    seeds_raw = _require(raw, "seeds", path)
    seeds = tuple(range(int(seeds_raw["first"]), int(seeds_raw["first"]) + int(seeds_raw["count"])))
    looks = _sequential(raw, len(seeds), alpha, len(endpoints), path)
    power = dict(_require(raw, "power", path))
    table = {
        int(n): _powers(p, endpoints, path, looks is not None) for n, p in dict(_require(power, "table", path)).items()
    }
    target = float(_require(power, "target", path))
    enough = [n for n, p in sorted(table.items()) if _reaches(p, target)]
    if not enough or enough[0] != len(seeds):
        raise ValueError(
            f"{path}: seeds.count {len(seeds)} is not the smallest seed count whose power reaches "
            f"{target} in the power table ({enough[:1] or 'none does'})"
        )
    power["table"], power["target"] = table, target
    superiority = raw.get("superiority", "none")
    if superiority not in ("one-sided", "none"):
        raise ValueError(f"{path}: superiority {superiority!r}; expected 'one-sided' or 'none'")
    ties = raw.get("ties", "floating-point")
    if ties not in TIES:
        raise ValueError(f"{path}: ties {ties!r}; expected one of {list(TIES)}")
    plan = Preregistration(
        question=str(_require(raw, "question", path)),
        setting=setting,
        constants=constants,
        seeds=seeds,
        runs_dir=Path(_require(raw, "runs_dir", path)),
        algorithms=algorithms,
        primary=comparisons[0],
        endpoints=tuple(endpoints),
        secondary=tuple(comparisons[1:]),
        secondary_endpoints=tuple(secondary_endpoints),
        alpha=alpha,
        primary_correction=corrections["primary"],
        secondary_correction=corrections["secondary"],
        resamples=int(raw.get("resamples", 10_000)),
        power=power,
        controls=_controls(_require(raw, "controls", path), algorithms, len(seeds), path),
        decisions={str(k): str(v) for k, v in dict(_require(raw, "decisions", path)).items()},
        superiority=superiority == "one-sided",
        ties=ties,
        looks=looks,
        dropped=_dropped(_require(raw, "controls", path), path) or None,
    )
    block = SEED_BLOCKS["confirmatory"]
    outside = [s for s in plan.all_seeds if s not in block]
    if outside:
        raise ValueError(
            f"{path}: seeds {outside[0]}–{outside[-1]} lie outside the confirmatory block "
            f"{block.start}–{block.stop - 1}"
        )
    return plan


def _look_seeds(plan: Preregistration, look: int | None) -> int:
    """How many of the plan's seeds (per arm) a training trains: all of them, or a sequential plan's
    look ``look`` (1, 2, …), which it must name."""
    if plan.looks is None:
        if look is not None:
            raise ValueError(f"look {look}: this plan reads its {len(plan.seeds)} seeds once (it has no looks)")
        return len(plan.seeds)
    counts = plan.looks.seeds
    if look is None or not 1 <= look <= len(counts):
        named = ", ".join(f"{k} ({n} seeds per arm)" for k, n in enumerate(counts, 1))
        raise ValueError(
            f"this plan is group-sequential: name the look to train, one of {named}, got {look}; train a "
            "later look only where the reading of the earlier says the study goes on"
        )
    return counts[look - 1]


def last_look(plan: Preregistration) -> int | None:
    """The look that holds every seed of a sequential plan (None for a plan without looks): what a
    reading of the study, which takes the runs there are, names."""
    return len(plan.looks.seeds) if plan.looks is not None else None


def confirmatory_readings(plan: Preregistration, look: int | None = None) -> dict[str, Reading]:
    """The study's arms (:data:`ARMS`) as readings of the pre-registered setting and constants (a
    control's handicap is not among them: :func:`confirmatory_specs` applies it after the constants),
    on every seed, or on a sequential plan's seeds up to look ``look``."""
    setting = PILOT_SETTINGS[plan.setting].overrides
    n, first = _look_seeds(plan, look), plan.seeds[0]
    arms = {"comparison": Reading(setting, plan.question, n, plan.algorithms, first, plan.constants)}
    for arm, control in plan.controls.items():
        arms[arm] = Reading(setting, control.why, n, (control.algorithm,), first + control.seed_offset, plan.constants)
    return arms


def confirmatory_specs(
    plan: Preregistration, arms: Iterable[str] | None = None, extra: Overrides = NO_OVERRIDES, look: int | None = None
) -> list[RunSpec]:
    """The runs of the named arms (default: all), under ``<runs_dir>/<arm>/``: the setting, then the
    constants, then a control's handicap, then ``extra`` (``--set``, e.g. ``{"log_format": "compact"}``);
    a sequential plan's up to look ``look``."""
    readings = confirmatory_readings(plan, look)
    names = [a for a in ARMS if a in readings] if arms is None else list(arms)
    unknown = [a for a in names if a not in readings]
    if unknown:
        raise ValueError(f"unknown arm(s) {unknown}; expected some of {list(readings)}")
    specs = []
    for arm in names:
        handicap = plan.controls[arm].overrides if arm in plan.controls else {}
        specs += reading_specs(readings, [arm], None, plan.runs_dir, "arm", {**handicap, **extra})
    return specs
