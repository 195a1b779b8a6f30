"""Shared test setup: one torch thread, as the training runs use; a fixture for the Ctrl-C tests.

With torch's default (one thread per core) a test's small matrix products spin OpenMP workers that
fight nbval's kernels and each other on a 2-core machine: the Pendulum test went from about 40 s to
over 300 s under load. One thread also makes float reductions the same as in the runs.
"""

import os
import signal

import pytest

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
