"""What a sample of retrained native runs from another kind of CPU says (``replicate verify``): their
bytes are not promised, so their per-seed endpoint is compared with the committed one."""

from __future__ import annotations

import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from replication.analysis.confirmatory import equivalence

if TYPE_CHECKING:
    from replication.experiments.runs import RunSpec
    from replication.experiments.verify import CommittedRun

__all__ = ["VERIFY_MARGIN", "choose_runs", "drift_lines", "verification_report", "verify_golden"]

VERIFY_MARGIN = 0.15
"""The equivalence margin on the late-window Case-1 share: the confirmatory study's smallest effect of interest."""


def drift_lines(
    retrained: Sequence[float], committed: Sequence[float], margin: float = VERIFY_MARGIN, alpha: float = 0.05
) -> list[str]:
    """For the runs that drifted (``outcome == "drift"`` of
    :class:`~replication.experiments.verify.Verified`), their late-window Case-1 shares retrained
    and committed, paired by run: TOST of the differences against ±``margin``. Nothing when none drifted."""
    if len(retrained) != len(committed):
        raise ValueError(f"{len(retrained)} retrained shares for {len(committed)} committed ones")
    if not retrained:
        return []
    n = len(retrained)
    mean = sum(a - b for a, b in zip(retrained, committed, strict=True)) / n
    head = f"{n} native run(s) from another kind of CPU: retrained − committed late-window share {mean:+.2f}"
    if n < 2:
        return [f"{head}; an equivalence test needs at least 2 such runs (draw more with --sample)"]
    test = equivalence(retrained, committed, margin)
    verdict = f"equivalent within ±{margin:g}" if test.equivalent(alpha) else f"not shown equivalent within ±{margin:g}"
    return [f"{head}: {verdict} (TOST p {test.p:.2g}, {n} runs)"]


def verify_golden(golden_file: Path, write: bool, train: Callable[[list[RunSpec]], object]) -> tuple[list[str], int]:
    """``replicate verify --golden [--write]``: the golden runs retrained (by ``train``) in a scratch
    folder, then written to ``golden_file`` as this CPU's (``write``) or compared with it; the lines
    to print and the exit status (1 where a digest differs)."""
    from replication.experiments.verify import compare_golden, golden_digests, write_golden

    with tempfile.TemporaryDirectory(prefix="replicate-golden-") as scratch:
        digests = golden_digests(Path(scratch), train)
    if write:
        return [f"{write_golden(golden_file, digests)}: the golden digests of this CPU"], 0
    lines, same = compare_golden(golden_file, digests)
    return lines, 0 if same else 1


def choose_runs(
    runs_dir: Path, names: Sequence[str], sample: int, seed: int, jobs: int
) -> tuple[list[CommittedRun], str]:
    """The committed runs under ``runs_dir`` to retrain, the ``names`` given or ``sample`` drawn with
    ``seed`` (ValueError for a name that is no complete run), and the line that says what and how
    long, before the work starts."""
    from replication.experiments.verify import committed_runs, draw_runs, estimate_seconds

    runs = committed_runs(Path(runs_dir))
    if not runs:
        raise ValueError(
            f"no committed run to verify under {runs_dir}: expected complete runs (a .manifest.json beside each "
            "log) there, e.g. --runs data/runs/quick"
        )
    chosen = [r for r in runs if r.spec.name in names] if names else draw_runs(runs, sample, seed)
    missing = sorted(set(names) - {r.spec.name for r in chosen})
    if missing:
        raise ValueError(f"no complete run {missing} under {runs_dir}; its runs are named like {runs[0].spec.name}")
    what = "named" if names else f"drawn with seed {seed}"
    return chosen, (
        f"retraining {len(chosen)} of the {len(runs)} committed runs under {runs_dir} ({what}; smallest first) "
        f"into a scratch folder: about {estimate_seconds(chosen, jobs) / 60:.0f} min on {jobs} process(es)"
    )


def verification_report(chosen: list[CommittedRun], train: Callable[[list[RunSpec]], object]) -> tuple[list[str], int]:
    """``chosen`` retrained by ``train`` and sorted (:func:`~replication.experiments.verify.verify_runs`):
    one line per run, the drifts' equivalence test (:func:`drift_lines`), the summary; and the exit
    status (1 where a run is a defect)."""
    from replication.experiments.verify import outcome_line, summary_line, verify_runs

    results = verify_runs(chosen, train)
    drifted = [r for r in results if r.outcome == "drift"]
    shares = [r.retrained_late_success for r in drifted], [r.committed_late_success for r in drifted]
    lines = [*(outcome_line(r) for r in results), *drift_lines(*shares, VERIFY_MARGIN), summary_line(results)]
    return lines, 1 if any(r.outcome == "defect" for r in results) else 0
