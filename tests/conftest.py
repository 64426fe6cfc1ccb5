"""Test-wide settings."""

import torch as th

# The tests' networks are small: one intra-op thread is as fast as two on an idle machine and avoids the
# many-fold slow-down of OpenMP threads competing for shared cores.
th.set_num_threads(1)
