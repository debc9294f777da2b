"""Residues for fixed poles (``vector_fit.fit_residues``, per-column weights): batched QR
against per-column SVD.

Run: ``.venv/bin/python benchmarks/bench_fit_residues.py [SCENARIO]`` (default
``tram_slab_soft_ground``, issue 11/15's case, ~1 min).

The scenario is run in-process (``railvib run``) with every ``fit_residues`` call of the
causal fit (``causal_fit.fit_track``: the point receptances' residues for each pole count)
captured; those calls are then timed (CPU, one BLAS thread, least of three) with the fast
path (each response's column-normalised system triangularised by LAPACK dgeqrf,
``least_squares.weighted_lstsq_columns``, SVD where cond > 1e10) and with the plain reference
beside it (the former per-column ``np.linalg.lstsq``, SVD). Printed: calls, columns, CPU of
both, and the largest difference of the residues and direct terms (relative to the call's
largest) and of the models on the fit grid (relative to each response's peak). Report
``uptime`` beside the figures.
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
import solver.time_domain.vector_fit as vector_fit  # noqa: E402
from app.cli import main as railvib  # noqa: E402

SCENARIOS = HERE.parent / "shared" / "scenarios"


def reference_columns(phi, response, w, zero_rows):
    """The plain reference: one SVD least squares per response (the former path)."""
    return np.column_stack(
        [
            least_squares.weighted_lstsq(phi, response[:, j : j + 1], w[:, j], zero_rows)[:, 0]
            for j in range(response.shape[1])
        ]
    )


def capture(name: str) -> list[tuple[tuple, dict]]:
    """Every ``fit_residues`` call's arguments while ``railvib run`` computes ``name``."""
    calls: list[tuple[tuple, dict]] = []
    original = vector_fit.fit_residues

    def recording(*args, **kwargs):
        calls.append((args, kwargs))
        return original(*args, **kwargs)

    causal_fit.fit_residues = recording
    try:
        with tempfile.TemporaryDirectory() as tmp:
            railvib(["run", "-q", str(SCENARIOS / f"{name}.json"), "-o", f"{tmp}/r.json"])
    finally:
        causal_fit.fit_residues = original
    return calls


def timed(calls, columns, repeat: int = 3):
    """Least CPU [s] of ``repeat`` passes over ``calls`` with ``columns`` as the solver."""
    from threadpoolctl import threadpool_limits

    fast = least_squares.weighted_lstsq_columns
    least_squares.weighted_lstsq_columns = columns
    best, models = np.inf, []
    try:
        with threadpool_limits(limits=1, user_api="blas"):
            for _ in range(repeat):
                t0 = time.process_time()
                models = [vector_fit.fit_residues(*a, **k) for a, k in calls]
                best = min(best, time.process_time() - t0)
    finally:
        least_squares.weighted_lstsq_columns = fast
    return best, models


def main() -> None:
    name = sys.argv[1] if len(sys.argv) > 1 else "tram_slab_soft_ground"
    calls = capture(name)
    n_cols = sum(np.shape(a[1])[1] for a, _ in calls)
    t_ref, ref = timed(calls, reference_columns)
    t_fast, fast = timed(calls, least_squares.weighted_lstsq_columns)
    d_coef = d_resp = 0.0
    for (args, _), m0, m1 in zip(calls, ref, fast, strict=True):
        scale = max(np.max(np.abs(m0.residues)), np.max(np.abs(m0.constant)), 1e-300)
        d_coef = max(d_coef, np.max(np.abs(m1.residues - m0.residues)) / scale,
                     np.max(np.abs(m1.constant - m0.constant)) / scale)  # fmt: skip
        h0, h1 = m0(args[0]), m1(args[0])
        d_resp = max(d_resp, float(np.max(np.abs(h1 - h0) / np.max(np.abs(h0), axis=0))))
    print(f"{name}: {len(calls)} fit_residues calls, {n_cols} columns with their own weights")
    print(f"  reference (per-column lstsq, SVD): {t_ref:.3f} s CPU")
    print(f"  fast (batched QR):                 {t_fast:.3f} s CPU  ({t_ref / t_fast:.2f}x)")
    print(f"  largest difference: residues/direct terms {d_coef:.2e} (of the call's largest),")
    print(f"  model responses on the fit grid {d_resp:.2e} (of each response's peak)")


if __name__ == "__main__":
    main()
