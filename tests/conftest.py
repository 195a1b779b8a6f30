"""Shared test setup: one torch thread, as the training runs use.

With torch's default (one thread per core) a test's small matrix products spin OpenMP workers that
fight nbval's kernels and each other on a 2-core machine: the Pendulum test went from about 40 s to
over 300 s under load. One thread also makes float reductions the same as in the runs.
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")  # subprocesses (the CLI tests, the grid's workers) too

import torch  # after the environment variable, which OpenMP reads when torch loads

torch.set_num_threads(1)
