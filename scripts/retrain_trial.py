"""Retrain one finished tuning trial from the parameters its database holds, where its run files were
lost, and check that the retrained runs score what the database recorded.

    python scripts/retrain_trial.py --algorithm atrtd3 --round second --trial 10

The trial's runs are written where ``replicate tune`` writes them
(``data/tuning/<round>/<algorithm>/trial<NNN>/<setting>/``); the database is only read. Exit status
1 if the retrained objective differs from the stored value (a native run retrained on another kind
of CPU may differ; the manifests record which CPU trained each run).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from replication.experiments.grid import run_grid
from replication.experiments.readings import PILOT
from replication.experiments.tuning import (
    ROUNDS,
    TUNING_SETTING,
    objective_value,
    open_study,
    trial_specs,
)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--algorithm", required=True)
    parser.add_argument("--round", default="second", choices=[r for r in ROUNDS if r])
    parser.add_argument("--trial", type=int, required=True)
    parser.add_argument("--setting", default=TUNING_SETTING)
    parser.add_argument("--output", default="data/tuning")
    parser.add_argument("--jobs", type=int, default=1)
    args = parser.parse_args(argv)
    output = Path(args.output)
    storage = output / "tuning.sqlite3"
    tuning_round = ROUNDS[args.round]
    study = open_study(storage, args.algorithm, args.setting, tuning_round)
    trials = {t.number: t for t in study.trials}
    if args.trial not in trials or trials[args.trial].value is None:
        print(f"no complete trial {args.trial} in {study.study_name}; it has {sorted(trials)}", file=sys.stderr)
        return 2
    trial = trials[args.trial]
    seeds, base = list(study.user_attrs["seeds"]), dict(study.user_attrs.get("base", {}))  # as the search recorded
    specs = trial_specs(
        args.algorithm, args.setting, trial.params, trial.number, seeds, output, PILOT, base, tuning_round
    )
    run_grid(specs, jobs=args.jobs)
    value = objective_value(specs)
    print(f"trial {trial.number}: retrained objective {value:.6g}, stored {trial.value:.6g}")
    return 0 if abs(value - float(trial.value)) < 1e-9 else 1


if __name__ == "__main__":
    sys.exit(main())
