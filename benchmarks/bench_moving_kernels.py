"""The fitted moving Green's functions (``moving.fitted_kernels``) of a run against a
plain reference beside them.

Run: ``.venv/bin/python benchmarks/bench_moving_kernels.py [CASE] [--reference REV]``
with CASE a scenario of ``shared/scenarios`` (run in-process, ``railvib run``; e.g.
``ballasted_flat_300kmh``) or a moving-wheel test case of ``bench_fit_passivity``
(``two_layer_4_wheels``, ``two_layer_4_slowly``, ``slab_sleepers_4``; ``prepare`` only).
Default ``two_layer_4_wheels``.

Every ``fitted_kernels`` call is captured, then timed (CPU, one BLAS thread, least of
two) with the current code and with the module ``solver/time_domain/moving.py`` of git
revision REV (default ``b3d6d43``: a ``fit_discrete`` per distance, its residues solved
by ``numpy.linalg.lstsq``, the far lags' residues interpolated over all lags at once),
loaded from git. Each call computes its own ``discrete_powers`` in both (the family
shares them between its two calls now: one fewer per run, not timed here).

Printed: CPU of both; per call the sizes and the largest difference of the taps (of
their largest, over the whole family and per series) and whether the static
receptances are equal. Report ``uptime`` beside the figures.
"""

from __future__ import annotations

import sys
import types
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE / "benchmarks"))

from _reference import arguments, module_at, timed  # noqa: E402
from bench_fit_passivity import run_case  # noqa: E402

import solver.time_domain.moving as moving  # noqa: E402


def reference_moving(rev: str) -> types.ModuleType:
    """``solver/time_domain/moving.py`` of git revision ``rev`` as a module."""
    return module_at(rev, "solver/time_domain/moving.py", "moving_reference")


def capture(case: str) -> list:
    """The ``fitted_kernels`` calls' arguments (without ``progress``) while ``case`` runs."""
    calls: list = []
    original = moving.fitted_kernels

    def fitted_kernels(*a, **k):
        a = a[:7]  # track, fit, distances, speed, n_taps, dx, n_near
        calls.append((a, {n: v for n, v in k.items() if n == "n_near"}))
        return original(*a, **k)

    moving.fitted_kernels = fitted_kernels
    try:
        run_case(case)
    finally:
        moving.fitted_kernels = original
    return calls


def main() -> None:
    args, rev = arguments("b3d6d43")
    case = args[0] if args else "two_layer_4_wheels"
    calls = capture(case)
    print(f"{case}: {len(calls)} fitted_kernels calls")
    old = reference_moving(rev)
    t_ref, ref = timed(calls, old.fitted_kernels)
    t_fast, fast = timed(calls, moving.fitted_kernels)
    print(f"  reference ({rev}): {t_ref:.3f} s CPU")
    print(f"  fast:              {t_fast:.3f} s CPU  ({t_ref / t_fast:.2f}x)")
    for (a, _), (taps0, s0), (taps1, s1) in zip(calls, ref, fast, strict=True):
        fit, n_dist = a[1], np.size(a[2])
        diff = np.abs(taps1 - taps0)
        whole = float(np.max(diff) / np.max(np.abs(taps0)))
        series = float(np.max(np.max(diff, axis=-1) / np.max(np.abs(taps0), axis=-1)))
        same = np.array_equal(s0, s1, equal_nan=True)
        print(f"    positions {fit.positions.size}, distances {n_dist}, taps {taps0.shape[-1]}, "
              f"poles {fit.poles.size}: taps within {whole:.1e} of their largest "
              f"({series:.1e} per series), static equal: {same}")  # fmt: skip


if __name__ == "__main__":
    main()
