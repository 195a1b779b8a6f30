"""What a sample of retrained native runs from another kind of CPU says (``replicate verify``): their
bytes are not promised, so their per-seed endpoint is compared with the committed one."""

from __future__ import annotations

from collections.abc import Sequence

from replication.analysis.confirmatory import equivalence

__all__ = ["VERIFY_MARGIN", "drift_lines"]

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
