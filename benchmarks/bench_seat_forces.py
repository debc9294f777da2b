"""Pad, sleeper and base forces of a time-domain run: cost by bays against one window.

Run: ``.venv/bin/python benchmarks/bench_seat_forces.py [SCENARIO.json ...]``
(default: the shared ``slab_track_flat_300kmh`` and ``ballasted_flat_300kmh``).

Each scenario is run once through the model chain with the seat forces held back
(``solver.track.seat_forces.time_domain_seat_forces`` captures its arguments); then
the seat forces of that run are computed twice from the same contact force:

- fast: as the chain does, overlap-add by sleeper bays (``seat_force_blocks``);
- plain reference: one circular window over the whole run (``seat_force_spectra``,
  the method before issue 12's speed-up), put in ``seat_force_blocks``' place;

CPU seconds of each (``time.process_time``; the machine is shared, ``uptime``
beside), the FFT lengths, and the largest difference of the three histories between
the two, relative to the peak pad force.
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import solver.track.seat_forces as sf  # noqa: E402
from app.schema import validate  # noqa: E402
from solver.chain import run  # noqa: E402

SHARED = ROOT.parent / "shared" / "scenarios"
DEFAULT = [SHARED / "slab_track_flat_300kmh.json", SHARED / "ballasted_flat_300kmh.json"]


def reference_blocks(track, force, dt, speed, x_start, seat, grid_per_bay=sf.GRID_PER_BAY,
                     transmission=None, transfers=None):  # fmt: skip
    """``seat_force_blocks``' results by one circular window (the plain reference;
    ``transfers``, the blocks' shared lattice terms, unused)."""
    n = np.asarray(force).size
    n_fft = sf.window_length(n, dt)
    freq, pad_w, sleeper_w = sf.seat_force_spectra(
        track, force, dt, speed, x_start, seat, grid_per_bay, n_fft
    )
    reference_blocks.n_fft = n_fft
    base = None
    if transmission is not None:
        base = np.fft.irfft(sleeper_w * transmission(2 * np.pi * freq), n_fft)[:n]
    return np.fft.irfft(pad_w, n_fft)[:n], np.fft.irfft(sleeper_w, n_fft)[:n], base


def captured_run(path: Path):
    """The chain's run with the seat forces held back: ``(scenario, vehicle, td, model)``."""
    held = {}
    original = sf.time_domain_seat_forces

    def capture(*args):
        held["args"] = args

    sf.time_domain_seat_forces = capture
    try:
        run(validate(json.loads(path.read_text())).to_solver())
    finally:
        sf.time_domain_seat_forces = original
    return held["args"]


def timed(scenario, vehicle, td, model, blocks):
    """CPU [s] and the series of ``time_domain_seat_forces`` with ``blocks`` in use."""
    copy = SimpleNamespace(series=list(td.series), summary=dict(td.summary), warnings=[])
    original = sf.seat_force_blocks
    sf.seat_force_blocks = blocks
    try:
        c0 = time.process_time()
        sf.time_domain_seat_forces(scenario, vehicle, copy, model)
        cpu = time.process_time() - c0
    finally:
        sf.seat_force_blocks = original
    series = {s.name: s.values for s in copy.series if s.name.startswith("track.")}
    return cpu, series, copy.summary


def main(paths: list[Path]) -> None:
    print(f"uptime: {os.popen('uptime').read().strip()}")
    for path in paths:
        scenario, vehicle, td, model = captured_run(path)
        n = td.series[0].values.size
        fast_cpu, fast, summary = timed(scenario, vehicle, td, model, sf.seat_force_blocks)
        ref_cpu, ref, _ = timed(scenario, vehicle, td, model, reference_blocks)
        peak = np.abs(ref["track.pad_force.time"]).max()
        diff = max(np.abs(fast[k] - ref[k]).max() for k in ref) / peak
        print(f"{path.name}: {n} samples; seat forces by bays {fast_cpu:6.2f} s CPU, "
              f"one window ({reference_blocks.n_fft} samples) {ref_cpu:6.2f} s CPU; "
              f"largest difference {diff:.1e} of the peak pad force "
              f"({summary['pad_force_max_N'] / 1e3:.2f} kN)")  # fmt: skip
    print(f"uptime: {os.popen('uptime').read().strip()}")


if __name__ == "__main__":
    main([Path(p) for p in sys.argv[1:]] or DEFAULT)
