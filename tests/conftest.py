"""Test-wide settings, applied before numpy loads."""

import os

# The 2-core CI machine is shared: BLAS threads fighting over it make small dense solves 4x slower.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
