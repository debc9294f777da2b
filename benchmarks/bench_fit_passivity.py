"""The time domain's causal-model preparation: ``causal_fit.fit_track`` and
``passivity.enforce`` of a run, each against a plain reference beside it.

Run: ``.venv/bin/python benchmarks/bench_fit_passivity.py [CASE] [--reference REV]``
with CASE a scenario of ``shared/scenarios`` (run in-process, ``railvib run``; e.g.
``tram_slab_stiff_ground_stiff_pad``, ~1 min) or one of the moving-wheel test cases
``two_layer_4_wheels`` (four wheelsets at 100 km/h on the two-layer track, causal
damping), ``two_layer_4_slowly`` (at 2 m/s), ``slab_sleepers_4`` (four on the slab
track's sleepers at 0.02 m/s) (``prepare`` only). Default ``two_layer_4_wheels``.

Every ``fit_track`` and ``enforce`` call is captured, then timed (CPU, one BLAS thread,
least of two) with the current code and with the reference:

- ``fit_track``: the passivity re-weighting refitting each column's whole weighted
  system every round (``fit_discrete`` as before ``rational.DiscreteColumnFit``, the
  constant >= 0 retry by two ``fit_residues``) against the triangles factored once;
- ``enforce``: the module ``solver/time_domain/passivity.py`` of git revision REV
  (default ``70156bb``, before the dense-grid reuse, the Gershgorin screening and the
  blocked QR), loaded from git, against the current one.

Printed: CPU of both, the pole counts and fit errors of both (``fit_max_error``,
``fit_local_error``), the largest difference of the discrete models on the fit grid
(of each response's peak) and of the corrected taps (of their largest), and the
enforcement's reports. Report ``uptime`` beside the figures.
"""

from __future__ import annotations

import sys
import tempfile
import types
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE / "benchmarks"))

from _reference import arguments, module_at, timed  # noqa: E402

import solver.time_domain.causal_fit as causal_fit  # noqa: E402
import solver.time_domain.passivity as passivity  # noqa: E402
import solver.time_domain.vector_fit as vector_fit  # noqa: E402
from solver.time_domain.rational import DiscreteModel, fit_discrete  # noqa: E402

SCENARIOS = HERE.parent / "shared" / "scenarios"
SIMULATE = "solver.time_domain.simulate"


def reference_discrete_columns(freq, exact, poles, dt, weight, zero_imag=None,
                               zero_weight=None, floor=None, columns=None):  # fmt: skip
    """The plain reference of ``causal_fit._discrete_columns``: the whole weighted system
    of every column solved again each round (``fit_discrete``), then those below their
    floor again with the direct term fixed."""
    low = np.zeros(exact.shape[1]) if floor is None else np.maximum(np.asarray(floor), 0.0)
    fit = fit_discrete(freq, exact, poles, dt, weight, None, zero_imag, zero_weight)
    residues, constant = fit.residues.copy(), fit.constant.copy()
    again = np.flatnonzero(constant < low)
    if again.size:
        fixed = fit_discrete(freq, exact[:, again], poles, dt, weight[:, again], low[again],
                             zero_imag, zero_weight)  # fmt: skip
        residues[:, again], constant[again] = fixed.residues, fixed.constant
    return DiscreteModel(fit.poles, dt, residues, constant)


def reference_residues(freq, exact, poles, weight):
    """The plain reference of ``fit_residues_passive_constant``: two ``fit_residues``."""
    point = vector_fit.fit_residues(freq, exact, poles, weight, constant=True)
    if np.any(point.constant < 0.0):
        point = vector_fit.fit_residues(freq, exact, poles, weight, constant=False)
    return point


class _Reference:
    """``causal_fit``'s fast paths swapped for the references inside a ``with``."""

    names = ("_discrete_columns", "fit_residues_passive_constant", "DiscreteColumnFit")

    def __enter__(self):
        self.saved = [getattr(causal_fit, n) for n in self.names]
        swap = (reference_discrete_columns, reference_residues, lambda *a: None)
        for name, fn in zip(self.names, swap, strict=True):
            setattr(causal_fit, name, fn)

    def __exit__(self, *exc):
        for name, fn in zip(self.names, self.saved, strict=True):
            setattr(causal_fit, name, fn)


def reference_passivity(rev: str) -> types.ModuleType:
    """``solver/time_domain/passivity.py`` of git revision ``rev`` as a module."""
    return module_at(rev, "solver/time_domain/passivity.py", "passivity_reference")


def run_case(case: str) -> None:
    """Run ``case`` (a scenario or a moving-wheel test case) once."""
    if (SCENARIOS / f"{case}.json").exists():
        from app.cli import main as railvib

        with tempfile.TemporaryDirectory() as tmp:
            railvib(["run", "-q", str(SCENARIOS / f"{case}.json"), "-o", f"{tmp}/r.json"])
        return
    from solver.chain import build_track
    from tests.test_time_domain_causal_track import _Masses
    from tests.test_time_domain_moving_wheels import SLAB_WHEELS, SLOW
    from tests.test_time_domain_multiwheel import _scenario, _vehicle

    if case == "slab_sleepers_4":
        sc = _scenario("slab_track_flat_300kmh", "causal", speed=SLOW)
        vehicle = _Masses(SLAB_WHEELS[4])
    else:
        speed = {"two_layer_4_wheels": None, "two_layer_4_slowly": "2 m/s"}[case]
        sc = _scenario("ballasted_two_layer_continuous", "causal", speed=speed)
        vehicle = _vehicle(sc)
    sys.modules[SIMULATE].prepare(sc, build_track(sc), vehicle)


def capture(case: str):
    """The ``fit_track`` and ``enforce`` calls' arguments while ``case`` runs."""
    __import__(SIMULATE)
    simulate = sys.modules[SIMULATE]
    fits: list = []
    enforces: list = []
    originals = simulate.fit_track, simulate.enforce

    def fit_track(*a, **k):
        fits.append((a, k))
        return originals[0](*a, **k)

    def enforce(*a, **k):
        enforces.append((a, k))
        return originals[1](*a, **k)

    simulate.fit_track, simulate.enforce = fit_track, enforce
    try:
        run_case(case)
    finally:
        simulate.fit_track, simulate.enforce = originals
    return fits, enforces


def main() -> None:
    args, rev = arguments("70156bb")
    case = args[0] if args else "two_layer_4_wheels"
    fits, enforces = capture(case)
    print(f"{case}: {len(fits)} fit_track calls, {len(enforces)} enforce calls")
    with _Reference():
        t_ref, ref = timed(fits, causal_fit.fit_track)
    t_fast, fast = timed(fits, causal_fit.fit_track)
    print(f"  fit_track reference (refit every round): {t_ref:.2f} s CPU")
    print(f"  fit_track fast (triangles once):         {t_fast:.2f} s CPU  ({t_ref / t_fast:.2f}x)")
    for f0, f1 in zip(ref, fast, strict=True):
        h0, h1 = f0.discrete(f0.frequency), f1.discrete(f1.frequency)
        same = f0.poles.shape == f1.poles.shape and np.array_equal(f0.poles, f1.poles)
        d = float(np.max(np.abs(h1 - h0) / np.max(np.abs(h0), axis=0))) if same else np.nan
        print(f"    poles {f0.point.n_poles} / {f1.point.n_poles} (identical: {same}), "
              f"fit_max_error {f0.error:.6g} / {f1.error:.6g}, fit_local_error "
              f"{f0.local_max_error:.6g} / {f1.local_max_error:.6g}, models {d:.1e}")  # fmt: skip
    if enforces:
        old = reference_passivity(rev)
        t_ref, ref = timed(enforces, old.enforce)
        t_fast, fast = timed(enforces, passivity.enforce)
        print(f"  enforce reference ({rev}): {t_ref:.2f} s CPU")
        print(f"  enforce fast:              {t_fast:.2f} s CPU  ({t_ref / t_fast:.2f}x)")
        for (a, _), (taps0, r0), (taps1, r1) in zip(enforces, ref, fast, strict=True):
            d = float(np.max(np.abs(taps1 - taps0)) / np.max(np.abs(taps0)))
            print(f"    taps {a[0].shape}: corrected taps within {d:.1e} of their largest; "
                  f"rounds {r0.iterations} / {r1.iterations}, after {r0.after:.4g} / "
                  f"{r1.after:.4g}, change {r0.change:.6g} / {r1.change:.6g}")  # fmt: skip


if __name__ == "__main__":
    main()
