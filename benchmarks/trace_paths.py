"""The call paths of ``replicate confirm`` and of the mend hint, traced (issue 43 item 6): every call
from one module of the package into another, in order, with the layer of each (cli, publish,
analysis, experiments, domain, common). Prints per path the modules it passes through, each edge
between two of them in the order first taken with its count of calls, and how many calls climb to a
higher layer (a callback: imports never point up, import-linter checks that).

    python benchmarks/trace_paths.py

The training is stubbed (nothing trains or writes); the confirm path runs its checks on the second
study's committed plan with --allow-dirty, so that a working tree with changes traces the same calls.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path
from unittest import mock

LAYERS = ("cli", "publish", "analysis", "experiments", "domain", "common")
ROOT = Path(__file__).resolve().parents[1]


def _module(frame: object) -> str | None:
    name = getattr(frame, "f_globals", {}).get("__name__", "")
    return name if name.startswith("replication.") else None


def _layer(module: str) -> int:
    return LAYERS.index(module.split(".")[1]) if module.split(".")[1] in LAYERS else len(LAYERS)


def trace(work: Callable[[], object]) -> list[tuple[str, str]]:
    """The calls ``work`` makes from one of the package's modules into another: (caller, callee)."""
    calls: list[tuple[str, str]] = []

    def profile(frame: object, event: str, _: object) -> None:
        if event != "call":
            return
        callee, caller = _module(frame), _module(getattr(frame, "f_back", None))
        if callee and caller and callee != caller:
            calls.append((caller, callee))

    sys.setprofile(profile)
    try:
        work()
    except (SystemExit, ValueError):
        pass
    finally:
        sys.setprofile(None)
    return calls


def report(name: str, calls: list[tuple[str, str]]) -> None:
    """The modules a path passes through, each edge (caller → callee) once with its count of calls, and
    the calls that climb to a higher layer."""
    edges: dict[tuple[str, str], int] = {}
    for edge in calls:
        edges[edge] = edges.get(edge, 0) + 1
    modules = {m for edge in edges for m in edge}
    climbs = sum(n for (a, b), n in edges.items() if _layer(b) < _layer(a))
    print(f"{name}: {len(modules)} modules, {len(edges)} edges, {len(calls)} calls, {climbs} calls up a layer")
    for (a, b), n in edges.items():
        print(f"  {a.removeprefix('replication.')} → {b.removeprefix('replication.')}  ({n})")


def main() -> None:
    from replication.cli import main as replicate
    from replication.experiments.readings import PILOT_SETTINGS, reading_specs

    plan = ROOT / "data" / "confirmatory_second" / "preregistration.yaml"
    with mock.patch("replication.experiments.commands.train_all", lambda *a, **k: []):
        calls = trace(lambda: replicate(["confirm", "--preregistration", str(plan), "--allow-dirty", "--jobs", "1"]))
    report("replicate confirm (training stubbed)", calls)

    from replication.experiments.guard import mend_hint

    spec = reading_specs(PILOT_SETTINGS, ["td3_256"], [101], ROOT / "data" / "pilot")[0]
    report("mend_hint (a committed pilot run)", trace(lambda: mend_hint(spec)))


if __name__ == "__main__":
    main()
