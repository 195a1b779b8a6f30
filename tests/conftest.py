"""Shared test setup: one torch thread, as the training runs use; a fixture for the Ctrl-C tests.

With torch's default (one thread per core) a test's small matrix products spin OpenMP workers that
fight nbval's kernels and each other on a 2-core machine: the Pendulum test went from about 40 s to
over 300 s under load. One thread also makes float reductions the same as in the runs.
"""

import os
import signal
from pathlib import Path

import pytest
import yaml

os.environ.setdefault("OMP_NUM_THREADS", "1")  # subprocesses (the CLI tests, the grid's workers) too

import torch  # after the environment variable, which OpenMP reads when torch loads

torch.set_num_threads(1)


@pytest.fixture
def ctrl_c_reaches_python():
    """SIGINT handled as Python does by default, in this process and so in the commands it starts (they
    inherit an ignored SIGINT, never a handler): a shell starts its background jobs with SIGINT ignored
    (POSIX), where a Ctrl-C test would see nothing arrive, and `_thread.interrupt_main` does nothing."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


SECOND_PLAN = Path(__file__).resolve().parents[1] / "data" / "confirmatory_second" / "preregistration.yaml"


def _sequential_plan() -> dict:
    """A group-sequential plan like the deciding study's: the second plan's fields, on the deciding
    base, two primaries, three looks, the negative control dropped."""
    plan = {
        **yaml.safe_load(SECOND_PLAN.read_text()),
        "setting": "td3_256_scaled",
        "constants": "defaults",
        "seeds": {"first": 437, "count": 28},
        "runs_dir": "data/confirmatory_third",
        "endpoints": {
            "late_success": {"smallest_effect": 0.1255, "margin": 0.1255},
            "early_success": {"smallest_effect": 0.0914, "margin": 0.0914},
        },
        "looks": {"seeds": [14, 21, 28], "spending": "lan-demets-obrien-fleming", "alpha_per_primary": 0.0125},
        "alpha": 0.025,
        "corrections": {"primary": "bonferroni", "secondary": "benjamini-hochberg"},
        "power": {
            "target": 0.8,
            "table": {
                24: {"late_success": {"superiority": 0.85, "equivalence": 0.72},
                     "early_success": {"superiority": 0.88, "equivalence": 0.75}},
                28: {"late_success": {"superiority": 0.91, "equivalence": 0.83},
                     "early_success": {"superiority": 0.93, "equivalence": 0.85},
                     "all": {"superiority": 0.87, "equivalence": 0.74}},
            },
        },
    }  # fmt: skip
    plan["controls"] = {
        "positive_control": {**plan["controls"]["positive_control"], "set": {"agent.actor_lr": 1.5e-4}},
        "negative_control": {"dropped": "it passed in both earlier studies"},
    }
    return plan


@pytest.fixture
def sequential_plan(tmp_path):
    """A function writing a group-sequential plan (changed by ``changes(plan) -> fields``) to a
    temporary file and returning its path."""

    def write(changes=lambda plan: {}) -> Path:
        plan = _sequential_plan()
        path = tmp_path / "preregistration.yaml"
        path.write_text(yaml.safe_dump({**plan, **changes(plan)}, sort_keys=False))
        return path

    return write
