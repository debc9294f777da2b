"""Seat forces against the number of bays counted either side of the seat (MAX_BAYS).

Run: ``.venv/bin/python benchmarks/seat_bays_convergence.py [BAYS ...] [--scenario PATH ...]``
(default bays 30 60 120; scenarios the shared ``slab_track_flat_300kmh`` and
``ballasted_flat_300kmh``, the shared ones on discrete supports that run a time domain).

Each scenario runs once through the chain with the seat forces held back
(``bench_seat_forces.captured_run``); then ``time_domain_seat_forces`` is run with
``seat_forces.MAX_BAYS`` set to each count, and every output the user reads of it is
compared with the largest count's: peak (max, min) and rms of the pad, sleeper and base
force histories (rms of the whole history and of its dynamic part, the history less its
mean), their third-octave band levels (dB re 1 N, filter bank of ``solver.metrics``),
the summary values, and the largest sample difference relative to the peak pad force.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_seat_forces import DEFAULT, captured_run  # noqa: E402

import solver.track.seat_forces as sf  # noqa: E402
from solver.metrics import evaluate  # noqa: E402


def seat_outputs(args, bays: int):
    scenario, vehicle, td, model = args
    copy = SimpleNamespace(series=list(td.series), summary=dict(td.summary), warnings=[])
    keep, summary_of = sf.MAX_BAYS, sf.truncation_summary
    sf.MAX_BAYS = bays
    held = {}

    def capture(tail, outputs, dt, warnings):
        held["levels"] = sf.truncation_levels(tail, outputs, dt)
        return summary_of(tail, outputs, dt, warnings)

    sf.truncation_summary = capture
    try:
        c0 = time.process_time()
        sf.time_domain_seat_forces(scenario, vehicle, copy, model)
        cpu = time.process_time() - c0
    finally:
        sf.MAX_BAYS, sf.truncation_summary = keep, summary_of
    series = {s.name: np.asarray(s.values) for s in copy.series[len(td.series) :]}
    copy.summary["_levels"] = held["levels"]
    fs = float(scenario.analysis.time_domain.sample_rate)
    return series, copy.summary, copy.warnings, cpu, fs


def db(a, b):
    return 20 * np.log10(abs(a) / abs(b)) if a != 0 and b != 0 else float("nan")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("bays", nargs="*", type=int, default=[30, 60, 120])
    ap.add_argument("--scenario", action="append", type=Path)
    opt = ap.parse_args()
    for path in opt.scenario or DEFAULT:
        args = captured_run(path)
        print(f"== {path.name}: static_seats {args[3].static_seats()}")
        runs = {b: seat_outputs(args, b) for b in opt.bays}
        ref_b = max(opt.bays)
        ref, ref_sum, _, _, fs = runs[ref_b]
        for b in opt.bays:
            series, summ, warns, cpu, _ = runs[b]
            print(f"-- bays {b}: cpu {cpu:.2f} s; warnings {warns}")
            est = {k: round(v, 4) for k, v in summ.items() if k.startswith("track_seat_forces.")}
            print(f"   estimate {est}")
            peak_pad = np.max(np.abs(ref["track.pad_force.time"]))
            for name, x in series.items():
                r = ref[name]
                d = np.max(np.abs(x - r))
                out = [f"   {name}: max|diff| {d:.3g} N ({d / peak_pad:.2e} of peak pad)"]
                for what, f in (("max", np.max), ("min", np.min),
                                ("rms", lambda v: np.sqrt(np.mean(v**2))),
                                ("rms_dyn", lambda v: np.std(v))):  # fmt: skip
                    a, c = f(x), f(r)
                    out.append(f"      {what} {a:.6g} vs {c:.6g}: rel {(a - c) / abs(c):+.2e}, "
                               f"{db(a, c):+.4f} dB")  # fmt: skip
                ta = evaluate.third_octave(x - x.mean(), fs, "force")
                tr = evaluate.third_octave(r - r.mean(), fs, "force")
                la, lr = np.array(ta["level_dB"]), np.array(tr["level_dB"])
                dd = la - lr
                k = int(np.argmax(np.abs(dd)))
                if b != ref_b:
                    out.append(f"      band dL {np.round(-dd, 3).tolist()}")
                    est = summ["_levels"].get(name)
                    if est:
                        out.append(f"      estimate {np.round(est['bands_dB'], 3).tolist()}")
                big = [ta["centre_Hz"][i] for i in np.flatnonzero(np.abs(dd) > 0.1)]
                out.append(f"      1/3-oct bands {ta['centre_Hz'][0]:.0f}-{ta['centre_Hz'][-1]:.0f}"
                           f" Hz: max |dL| {abs(dd[k]):.4f} dB at {ta['centre_Hz'][k]:.0f} Hz "
                           f"(level {lr[k]:.1f} dB); bands with |dL|>0.1 dB: {big}")  # fmt: skip
                print("\n".join(out))
            for key, v in summ.items():
                if (isinstance(v, float) and key in ref_sum and v != ref_sum[key]
                        and not key.startswith("track_seat_forces.")):  # fmt: skip
                    print(f"   summary {key}: {v:.6g} vs {ref_sum[key]:.6g}: "
                          f"rel {(v - ref_sum[key]) / abs(ref_sum[key]):+.2e}")  # fmt: skip


if __name__ == "__main__":
    main()
