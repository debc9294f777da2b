"""One BLAS thread per solver process, unless the environment says otherwise.

The solver's linear algebra is many small and mid-sized products and solves (the slab's
modal systems per frequency, the causal fits' QR factorisations, the kernels' lattice
sums): OpenBLAS's own threads on top of them cost CPU and time. Measured on this
project's 2-core machine, quiet (session 9): ``railvib run tram_slab_soft_ground.json``
took 43.4 s wall and 53.0 s of user CPU with OpenBLAS's default (one thread per core),
20.1 s wall and 17.7 s with one thread; ``ballasted_flat_300kmh`` over 333 m 3.80 s of CPU
against 3.22 s. The worker's processes each take one core already
(:class:`app.supervise.WorkerSupervisor`), and so does the Docker image.

The variables must be set before numpy loads OpenBLAS: :func:`app.cli.main` calls
:func:`default_to_one` first, and the supervisor passes them to the worker it spawns.
"""

from __future__ import annotations

import os

ONE_BLAS_THREAD = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def default_to_one() -> None:
    """Set each of :data:`ONE_BLAS_THREAD` in this process's environment where the user
    has not set it (their value wins; the children started from here inherit both)."""
    for name, value in ONE_BLAS_THREAD.items():
        os.environ.setdefault(name, value)
