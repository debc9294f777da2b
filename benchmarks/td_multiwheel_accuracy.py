"""Time domain against frequency domain, one and four wheels, on a shared track with loss
factors (issue 11): linear contact, five roughness lines at once (20 Hz-2 kHz, 10 nm),
the steady force of every wheel against railvib's frequency domain (track in the moving
frame, ``solver.track.moving.moving_matrix``); prints the error per line [%], the fit
error, the passivity enforcement's figures and the CPU seconds of the set-up.

    .venv/bin/python benchmarks/td_multiwheel_accuracy.py metro_slab_steel_wheel causal \
        [--speed "2 m/s"] [--one | --offsets 0,2.475]

``--one``: one 600 kg wheelset (75 kN) instead of the scenario's vehicle; ``--offsets``:
600 kg wheelsets at these offsets [m]. On discrete supports the frequency domain is the
stationary receptance matrix (railvib's there) at the wheels' positions in the middle of
the steady window, against the lines' own response (the run minus a smooth run: the
static loads passing the sleepers give kN beside the lines' N): a reference only for a
slow train (``--speed "0.02 m/s"``; at speed the wheel passing sleepers is
parametrically excited and moves, and the figures only say how far the stationary
model is).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import pathlib
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

LINES = (20.0, 63.0, 200.0, 630.0, 2000.0)


def main() -> None:
    from app import schema
    from solver.chain import build_track
    from solver.time_domain.loop import run_fast
    from solver.time_domain.simulate import excitation, prepare
    from solver.vehicle import build_vehicle
    from tests.test_time_domain_causal_track import _Masses
    from tests.test_time_domain_doubles import sinusoid
    from tests.test_time_domain_multiwheel import _amplitudes, _frequency_domain, coupled_forces

    ap = argparse.ArgumentParser()
    ap.add_argument("scenario")
    ap.add_argument("damping", choices=["causal", "hysteretic"])
    ap.add_argument("--speed")
    ap.add_argument("--one", action="store_true")
    ap.add_argument("--offsets")
    args = ap.parse_args()
    doc = json.loads((ROOT.parent / "shared" / "scenarios" / f"{args.scenario}.json").read_text())
    doc["analysis"]["damping"] = {"model": args.damping}
    doc["analysis"]["time_domain"] = {"enabled": True, "duration": "0.6 s",
                                      "sample_rate": "20 kHz", "contact": "linear"}  # fmt: skip
    doc["analysis"]["frequency"] = {"min": "10 Hz", "max": "2500 Hz", "step": "2 Hz"}
    doc.pop("ground", None)
    if args.speed:
        doc["speed"] = args.speed
    sc = schema.solver_scenario(schema.validate(doc).to_si())
    track = build_track(sc)
    if args.one:
        vehicle = _Masses([0.0])
    elif args.offsets:
        vehicle = _Masses([float(d) for d in args.offsets.split(",")])
    elif sc.vehicle.model == "half_car":
        vehicle = build_vehicle(sc.vehicle)
    else:
        vehicle = _Masses([0.0, 2.5, 12.0, 14.5])
    t0 = time.process_time()
    prep = prepare(sc, track, vehicle)
    cpu = time.process_time() - t0
    fit, rep = prep.fit, prep.passivity
    print(f"{args.scenario} {args.damping} {sc.speed:.3g} m/s, {len(vehicle.wheel_offsets)} "
          f"wheel(s): set-up {cpu:.1f} s CPU, fit error {100 * fit.error:.2f} % "
          f"({fit.point.n_poles} poles; frequency-wise {100 * fit.local_max_error:.2g} %), "
          f"{prep.family.taps.shape[-1]} taps")  # fmt: skip
    if rep is not None:
        print(f"  passivity: violation {rep.before:.2g} -> {rep.after:.2g} (below the band, "
              f"left: {rep.low:.2g}), change {100 * rep.change:.3f} %, {rep.iterations} "
              f"rounds, {rep.cpu_s:.1f} s CPU")  # fmt: skip
    amp = 1e-8
    lines = tuple(sinusoid(sc.speed / f, amp) for f in LINES)
    sc2 = dataclasses.replace(
        sc, excitation=dataclasses.replace(sc.excitation, roughness=lines, wheel_flat=None)
    )
    r, _ = excitation(sc2, prep.x, 0.0)
    rest = prep.problem.wheel_rest + prep.problem.roughness[:, 0] - r[:, 0]
    hist = run_fast(dataclasses.replace(prep.problem, roughness=r, wheel_rest=rest))
    if sc.track.support == "discrete":  # the lines' own response: minus the smooth run's
        # (the static loads passing the sleepers, kN beside the lines' N; linear contact)
        smooth = run_fast(dataclasses.replace(prep.problem, roughness=0 * r, wheel_rest=rest))
        hist.force = hist.force - smooth.force
    fs = 1.0 / prep.dt
    got = np.array([_amplitudes(hist.force[i], fs, np.array(LINES), 0.25)
                    for i in range(hist.force.shape[0])]).T  # fmt: skip
    if sc.track.support == "discrete":
        want = _stationary(sc, track, vehicle, prep, amp, fs, coupled_forces)
    else:
        want = _frequency_domain(sc, track, vehicle, prep.x[:, 0], amp, LINES)
    for k, f0 in enumerate(LINES):
        err = 100 * np.abs(got[k] / want[k] - 1.0)
        print(f"  {f0:6.0f} Hz: TD vs FD " + " ".join(f"{e:6.2f}" for e in err) + " %")


def _stationary(sc, track, vehicle, prep, amp, fs, coupled_forces):
    """The frequency domain's forces (n_lines, nw) [N] with the stationary receptance
    matrix at the wheels' positions in the middle of the steady window."""
    from solver.interaction import track_receptance_matrix

    x_mid = prep.x[:, prep.x.shape[1] - int(0.5 * 0.25 * fs)]
    a_t = track_receptance_matrix(track, np.array(LINES), x_mid)
    return coupled_forces(sc, vehicle, a_t, prep.x[:, 0], amp, np.array(LINES))


if __name__ == "__main__":
    main()
