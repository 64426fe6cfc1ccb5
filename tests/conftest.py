"""Test-wide settings."""

import os

import torch as th

# The tests' networks are small: one intra-op thread is as fast as two on an idle machine and avoids the
# many-fold slow-down of OpenMP threads competing for shared cores.
th.set_num_threads(1)
# The command line chooses its own thread count unless OMP_NUM_THREADS says one (sb3_prmorl.threads); tests that
# call it must not change the thread count of the whole test session.
os.environ.setdefault("OMP_NUM_THREADS", "1")
