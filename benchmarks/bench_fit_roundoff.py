"""How far round-off moves the causal fits the time domain makes (issue: chaotic vector
fits). Every ``causal_fit.fit_track`` call of ``railvib run`` on the shared scenarios
(ballasted_flat_300kmh, slab_track_flat_300kmh, ballasted_two_layer_continuous) and of
the sample-rate refusal test (tests/test_time_domain_causal_track.py, a rational
receptance refitted at each trial rate) is captured with its arguments, then replayed
unperturbed and with the track's receptances perturbed by 1e-15 relative random noise
(complex, one seed each). Printed per call: the pole counts chosen, the final
``fit.error`` (the time domain's ``fit_max_error``) unperturbed and its min / median /
max over the seeds, and the largest relative move of a pole (matched one to one against
the unperturbed fit, ``inf`` where the counts differ); and the CPU of all replays
(``time.process_time``, one BLAS thread). Report ``uptime`` beside the figures.

Run: ``.venv/bin/python benchmarks/bench_fit_roundoff.py [--seeds N] [--warm gaps|worst]
[--warm-iterations K] [SCENARIO ...]`` (``rate`` names the sample-rate test's fits and
also prints its lowest stable rate per seed; default all four, N = 6; ~1 min a name).

``--warm`` measures a tried alternative (not in the solver): within one ``fit_track``
call each larger pole count starts from the previous count's relocated poles plus the
missing pairs (``Re = -0.01 Im``), placed at the log-midpoints of the widest gaps between
the poles' ``Im`` over the starting band (``gaps``) or at the frequencies of the largest
weighted residual of the previous poles' residue fit (``worst``, 5 % apart in log
frequency; Grivet-Talocia & Gustavsen, Passive Macromodeling, 2015, ch. 7 on pole-count
growth), then ``K`` relocations (default 10, main's ``ITERATIONS``).
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(HERE))

from app.blas_threads import default_to_one  # noqa: E402

default_to_one()  # before numpy loads OpenBLAS: one thread, as railvib run has

import numpy as np  # noqa: E402
from bench_vector_fit import moved  # noqa: E402

import solver.time_domain.causal_fit as causal_fit  # noqa: E402
from app.cli import main as railvib  # noqa: E402

simulate = importlib.import_module("solver.time_domain.simulate")

SCENARIOS = HERE.parent / "shared" / "scenarios"
DEFAULT = ("ballasted_flat_300kmh", "slab_track_flat_300kmh",
           "ballasted_two_layer_continuous", "rate")  # fmt: skip


def capture(name: str) -> list[tuple]:
    """``(args, kwargs)`` of every ``fit_track`` call the chain makes for ``name``."""
    calls: list[tuple] = []
    real = simulate.fit_track

    def recording(*args, **kwargs):
        calls.append((args, dict(kwargs)))
        return real(*args, **kwargs)

    simulate.fit_track = recording
    try:
        if name == "rate":
            rate_test()
        else:
            with tempfile.TemporaryDirectory() as tmp:
                railvib(["run", str(SCENARIOS / f"{name}.json"), "-o", f"{tmp}/out.json"])
    finally:
        simulate.fit_track = real
    return calls


def rate_test() -> float:
    """The refused run of test_too_low_a_sample_rate_is_refused_with_the_lowest_stable_one:
    the lowest stable rate [Hz] its message gives (nan if none)."""
    from solver.errors import ModelInputError
    from tests.test_time_domain_doubles import EulerWinklerTrack, make_scenario, mass_vehicle

    sc = make_scenario(speed=20.0, duration=0.5, sample_rate=600.0, contact="linear")
    sc = dataclasses.replace(sc, analysis=dataclasses.replace(sc.analysis, frequency_max=250.0))
    try:
        simulate.simulate(sc, EulerWinklerTrack(), mass_vehicle())
    except ModelInputError as err:
        text = str(err).split("lowest stable rate is about ")
        return float(text[1].split(" Hz")[0]) if len(text) > 1 else float("nan")
    return float("nan")


class Perturbed:
    """The receptance functions of :mod:`.causal_fit` times ``1 + 1e-15 (a + i b)``,
    ``a, b`` standard normal (``seed`` None: unperturbed)."""

    def __init__(self, seed: int | None):
        self.rng = None if seed is None else np.random.default_rng(seed)
        self.saved = (causal_fit.receptances, causal_fit.point_receptances)

    def noise(self, h: np.ndarray) -> np.ndarray:
        if self.rng is None:
            return h
        r = self.rng.standard_normal(h.shape) + 1j * self.rng.standard_normal(h.shape)
        return h * (1.0 + 1e-15 * r)

    def __enter__(self):
        rec, point = self.saved
        causal_fit.receptances = lambda *a: self.noise(rec(*a))
        causal_fit.point_receptances = lambda *a: self.noise(point(*a))
        return self

    def __exit__(self, *exc):
        causal_fit.receptances, causal_fit.point_receptances = self.saved


def replay(call: tuple, seed: int | None):
    args, kwargs = call
    kwargs = dict(kwargs)
    with Perturbed(seed) as p:
        if kwargs.get("exact") is not None:
            kwargs["exact"] = p.noise(np.array(kwargs["exact"]))
        return causal_fit.fit_track(*args, **kwargs)


def warm_started(mode: str, iterations: int):
    """``vector_fit_poles`` starting each larger pole count of one response set from the
    previous count's poles plus new pairs (``mode`` gaps / worst, see the module doc)."""
    import solver.time_domain.vector_fit as vf

    cold = causal_fit.vector_fit_poles
    last: list = [None, None]

    def new_pairs(freq, response, weight, poles, n_add, f_lo, f_hi) -> np.ndarray:
        real, cplx = vf._split(poles)
        if mode == "gaps":
            inside = [b for b in np.abs(cplx.imag) if f_lo <= b / 2 / np.pi <= f_hi]
            beta = sorted([2 * np.pi * f_lo, 2 * np.pi * f_hi] + inside)
            new = []
            for _ in range(n_add):
                i = int(np.argmax(np.array(beta[1:]) / np.array(beta[:-1])))
                new.append(np.sqrt(beta[i] * beta[i + 1]))
                beta.insert(i + 1, new[-1])
        else:
            model = vf.fit_residues(freq, response, poles, weight, constant=False)
            miss = np.max(np.abs(weight * (model(freq) - response)), axis=1)
            inside = (freq >= f_lo) & (freq <= f_hi)
            f, miss = freq[inside], miss[inside]
            new = []
            for _ in range(n_add):
                i = int(np.argmax(miss))
                new.append(2 * np.pi * f[i])
                miss[np.abs(np.log(f / f[i])) < 0.05] = -1.0
        beta_new = np.array(new)
        return vf._all_poles(real, np.concatenate([cplx, -0.01 * beta_new + 1j * beta_new]))

    def poles_of(frequency, response, n_poles, weight, its, f_start, constant=True,
                 real_fraction=0.0):  # fmt: skip
        if last[0] is response and n_poles > last[1].size:
            n_add = (n_poles - last[1].size) // 2
            poles = new_pairs(frequency, response, weight, last[1], n_add, *f_start)
            for _ in range(iterations):
                poles = vf.relocate_poles(frequency, response, weight, poles, constant)
        else:
            poles = cold(frequency, response, n_poles, weight, its, f_start, constant,
                         real_fraction)  # fmt: skip
        last[:] = [response, poles]
        return poles

    return poles_of


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("names", nargs="*", default=DEFAULT)
    parser.add_argument("--seeds", type=int, default=6)
    parser.add_argument("--warm", choices=("gaps", "worst"))
    parser.add_argument("--warm-iterations", type=int, default=causal_fit.ITERATIONS)
    opt = parser.parse_args()
    if opt.warm:
        causal_fit.vector_fit_poles = warm_started(opt.warm, opt.warm_iterations)
    cpu = 0.0
    summary = []
    for name in opt.names:
        calls = capture(name)
        print(f"{name}: {len(calls)} fit_track calls")
        print(
            "  call  poles (seeds)        error: unperturbed  min / median / max    pole move max"
        )
        for k, call in enumerate(calls):
            t = time.process_time()
            ref = replay(call, None)
            fits = [replay(call, seed) for seed in range(opt.seeds)]
            cpu += time.process_time() - t
            err = np.array([f.error for f in fits])
            move = max(moved(ref.poles, f.poles) for f in fits)
            counts = sorted({f.point.n_poles for f in fits})
            summary.append((name, k, ref.error, err))
            text = f"{err.min():.4e} / {np.median(err):.4e} / {err.max():.4e}"
            print(f"  {k:4d}  {ref.point.n_poles:3d} {str(counts):16s} {ref.error:11.4e}  "
                  f"{text}  {move:.2e}")  # fmt: skip
    if "rate" in opt.names:
        rates = [rate_test()]
        for seed in range(opt.seeds):
            with Perturbed(seed):
                rates.append(rate_test())
        print(f"rate test's lowest stable rate [Hz], unperturbed then per seed: {rates}")
    spread = [(e.max() - e.min()) / np.median(e) for *_, e in summary]
    print(
        f"largest error spread (max - min) / median: {max(spread):.3g}; "
        f"median of medians {np.median([np.median(e) for *_, e in summary]):.4e}"
    )
    print(f"CPU of the replays: {cpu:.2f} s ({len(summary)} calls x {opt.seeds + 1})")


if __name__ == "__main__":
    main()
