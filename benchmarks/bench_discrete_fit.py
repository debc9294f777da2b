"""The rational fits' weighted least squares with a weight per response: batched QR
(``least_squares.weighted_lstsq_columns``: each column-normalised system triangularised by
LAPACK dgeqrf, SVD where cond > 1e10) against the plain reference beside it (the former
per-column ``np.linalg.lstsq``, SVD, on each response's own concatenated system).

Run: ``.venv/bin/python benchmarks/bench_discrete_fit.py [SCENARIO] [--residues]``
(default ``slab_track_flat_300kmh``; ``tram_slab_soft_ground`` is issue 11/15's case,
~1-2 min).

The scenario is run in-process (``railvib run``) with every call of the fit captured:
``rational.fit_discrete`` (the time domain's discrete models, ``causal_fit.py`` and
``moving.py``), or with ``--residues`` ``vector_fit.fit_residues`` (the point receptances'
residues for each pole count, ``causal_fit.fit_track``); those calls are then timed (CPU,
one BLAS thread, least of three) with the fast path and with the reference. Printed:
calls, columns with their own weights, CPU of both, and the largest difference of the
fitted residues and direct terms (relative to the call's largest) and of the models'
responses on the fit grid (relative to each response's peak). Report ``uptime`` beside
the figures.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(HERE))

import solver.time_domain.causal_fit as causal_fit  # noqa: E402
import solver.time_domain.least_squares as least_squares  # noqa: E402
import solver.time_domain.moving as moving  # noqa: E402
import solver.time_domain.rational as rational  # noqa: E402
import solver.time_domain.vector_fit as vector_fit  # noqa: E402
from app.cli import main as railvib  # noqa: E402

SCENARIOS = HERE.parent / "shared" / "scenarios"
#: the fit timed: (its module, its name, the modules that call it)
FITS = {
    "fit_discrete": (rational, "fit_discrete", (causal_fit, moving)),
    "fit_residues": (vector_fit, "fit_residues", (causal_fit,)),
}


def reference_columns(phi, response, w, zero_rows):
    """The plain reference: one SVD least squares per response (the former path)."""
    return np.column_stack(
        [
            least_squares.weighted_lstsq(phi, response[:, j : j + 1], w[:, j], zero_rows)[:, 0]
            for j in range(response.shape[1])
        ]
    )


def capture(name: str, fit: str) -> list[tuple[tuple, dict]]:
    """Every call's arguments of the ``fit`` (:data:`FITS`) while ``railvib run`` computes
    ``name``."""
    module, attr, callers = FITS[fit]
    calls: list[tuple[tuple, dict]] = []
    original = getattr(module, attr)

    def recording(*args, **kwargs):
        calls.append((args, kwargs))
        return original(*args, **kwargs)

    for caller in callers:
        setattr(caller, attr, recording)
    try:
        with tempfile.TemporaryDirectory() as tmp:
            railvib(["run", "-q", str(SCENARIOS / f"{name}.json"), "-o", f"{tmp}/r.json"])
    finally:
        for caller in callers:
            setattr(caller, attr, original)
    return calls


def timed(calls, fit: str, columns, repeat: int = 3):
    """Least CPU [s] of ``repeat`` passes over ``calls`` with ``columns`` as the solver."""
    from threadpoolctl import threadpool_limits

    module, attr, _ = FITS[fit]
    fast = least_squares.weighted_lstsq_columns
    least_squares.weighted_lstsq_columns = columns
    best, models = np.inf, []
    try:
        with threadpool_limits(limits=1, user_api="blas"):
            for _ in range(repeat):
                t0 = time.process_time()
                models = [getattr(module, attr)(*a, **k) for a, k in calls]
                best = min(best, time.process_time() - t0)
    finally:
        least_squares.weighted_lstsq_columns = fast
    return best, models


def main() -> None:
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    name = args[0] if args else "slab_track_flat_300kmh"
    fit = "fit_residues" if "--residues" in sys.argv else "fit_discrete"
    calls = capture(name, fit)
    if fit == "fit_discrete":  # the calls with a weight per response (argument 4)
        per_column = [c for c in calls if len(c[0]) > 4 and np.ndim(c[0][4]) == 2]
    else:
        per_column = calls
    n_cols = sum(np.shape(c[0][1])[1] for c in per_column)
    t_ref, ref = timed(calls, fit, reference_columns)
    t_fast, fast = timed(calls, fit, least_squares.weighted_lstsq_columns)
    d_coef = d_resp = 0.0
    for (args, _), m0, m1 in zip(calls, ref, fast, strict=True):
        scale = max(np.max(np.abs(m0.residues)), np.max(np.abs(m0.constant)), 1e-300)
        d_coef = max(d_coef, np.max(np.abs(m1.residues - m0.residues)) / scale,
                     np.max(np.abs(m1.constant - m0.constant)) / scale)  # fmt: skip
        h0, h1 = m0(args[0]), m1(args[0])
        d_resp = max(d_resp, float(np.max(np.abs(h1 - h0) / np.max(np.abs(h0), axis=0))))
    print(f"{name}: {len(calls)} {fit} calls, {n_cols} columns with their own weights")
    print(f"  reference (per-column lstsq, SVD): {t_ref:.3f} s CPU")
    print(f"  fast (batched QR):                 {t_fast:.3f} s CPU  ({t_ref / t_fast:.2f}x)")
    print(f"  largest difference: residues/direct terms {d_coef:.2e} (of the call's largest),")
    print(f"  model responses on the fit grid {d_resp:.2e} (of each response's peak)")


if __name__ == "__main__":
    main()
