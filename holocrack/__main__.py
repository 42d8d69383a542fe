import os

# one BLAS/OpenMP thread unless asked otherwise: an idle thread pool inflates the CPU
# seconds (time.process_time) of the single-CPU timings; set before numpy is imported
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import sys  # noqa: E402

from .cli import main  # noqa: E402

sys.exit(main())
