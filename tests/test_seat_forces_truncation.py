"""The seat forces' truncation to the bays near the seat, estimated and reported
(solver.track.seat_forces.truncation_tail, truncation_summary).

A wheel with an impact every 0.1 s runs at 20 m/s from 3 m before the seat to 13 m past
it, on the slab track of tests/test_seat_forces.py: with the loads of 4 bays either side
counted (MAX_BAYS monkeypatched), the histories are compared with those of every bay
the run loads (the static lattice's reach, 72 bays). Measured (this file's setup): the
third-octave levels of the pad force move by +1.42 dB (400 Hz) to -3.15 dB (1.6 kHz),
the sleeper force's by up to -7.96 dB (2 kHz: the truncated history's energy there is
mostly the transient of the load leaving the counted bays, which the bays beyond
cancel); estimated 5.3 / 5.5 dB. The neglected energy itself is estimated within
0.4 dB of the exact difference's at 200-500 Hz and 2.7-5.0 dB under it at 630 Hz-2 kHz.
"""

from __future__ import annotations

import numpy as np
import pytest

from solver import bands
from solver.metrics import filterbank
from solver.scenario import Mass, Rail, SlabBeam, Spring, Track
from solver.track import build_track
from solver.track import seat_forces as sf

DT, SPEED, P0, SEAT, X0 = 1e-4, 20.0, 1e5, 0, -3.0


@pytest.fixture(scope="module")
def slab():
    rail = Rail(bending_stiffness=6.4155e6, mass_per_length=60.34)
    return build_track(Track("slab_beam", "discrete", rail, Spring(40e6, 8e3), 0.65,
                             sleeper=Mass(120.0), slab_beam=SlabBeam(5.5e7, 840.0),
                             slab_support=Spring(1.6e8, 2e5, per_seat=False)))  # fmt: skip


def _force():
    t = DT * np.arange(8000)
    force = np.full(t.size, P0)
    for ti in np.arange(0.05, 0.8, 0.1):
        force += 2 * P0 * np.exp(-(((t - ti) / 1e-3) ** 2))
    return force


def _bands(history):
    """Third-octave energies [N^2] of a history less its mean, and the band edges."""
    n = history.size
    centre = bands.exact_centre(filterbank.default_bands(1.0 / DT, n * DT))
    f = np.fft.rfftfreq(n, DT)
    e = 2.0 * np.abs(np.fft.rfft(history - history.mean())) ** 2 / n
    edges = [(c * 2 ** (-1 / 6), c * 2 ** (1 / 6)) for c in centre]
    return np.array([e[(f >= lo) & (f < hi)].sum() for lo, hi in edges]), edges


@pytest.fixture(scope="module")
def runs(slab):
    force = _force()
    keep = sf.MAX_BAYS
    try:
        sf.MAX_BAYS = 4
        tail: dict = {}
        few = sf.seat_force_blocks(slab, force, DT, SPEED, X0, SEAT, tail=tail, tail_static=P0)
        plain = sf.seat_force_blocks(slab, force, DT, SPEED, X0, SEAT)
        sf.MAX_BAYS = 200  # every bay the run loads (the static reach)
        every: dict = {}
        ref = sf.seat_force_blocks(slab, force, DT, SPEED, X0, SEAT, tail=every, tail_static=P0)
    finally:
        sf.MAX_BAYS = keep
    return few, plain, tail, ref, every


def test_the_estimate_leaves_the_histories_alone(runs):
    few, plain, _, _, _ = runs
    for a, b in zip(few[:2], plain[:2], strict=True):
        assert np.array_equal(a, b)


def test_neglected_energy_against_the_bays_beyond(runs):
    """The estimated energy of the loads not counted against the exact difference the
    bays beyond make, band by band, where that difference matters (within 10 dB of the
    band's energy): within 3 dB below 600 Hz, within 6 dB above (measured 0.4 and 5.0);
    fails with the estimate scaled by 0.1 or without the steady load's part."""
    few, _, tail, ref, _ = runs
    exact, edges = _bands(ref[0] - few[0] + few[0].mean() - ref[0].mean())
    kept, _ = _bands(few[0])
    est = np.array([tail["pad"][(tail["freq"] >= lo) & (tail["freq"] < hi)].sum()
                    for lo, hi in edges])  # fmt: skip
    centre = np.sqrt([lo * hi for lo, hi in edges])
    matters = exact > 0.1 * kept
    assert matters.sum() >= 6
    gap = np.abs(10 * np.log10(est[matters] / exact[matters]))
    assert np.all(gap[centre[matters] < 600.0] < 3.0)
    assert np.all(gap < 6.0)


def test_estimated_level_change_against_the_measured_one(runs):
    """The summary's band-level change against the change counting every bay makes:
    the largest of each (either sign) within a factor 2 of the other (measured 7.96 dB,
    estimated 5.5), a warning naming the bays counted; with every bay counted the
    estimate is below 0.05 dB and there is no warning."""
    few, _, tail, ref, every = runs
    outputs = [("track.pad_force.time", few[0]), ("track.sleeper_force.time", few[1])]
    warnings: list[str] = []
    summary = sf.truncation_summary(tail, outputs, DT, warnings)
    measured = max(
        np.max(np.abs(10 * np.log10(_bands(r)[0] / _bands(g)[0])))
        for g, r in zip(few[:2], ref[:2], strict=True)
    )
    got = summary["track_seat_forces.truncation_dB"]
    assert summary["track_seat_forces.bays_counted"] == 4
    assert 0.5 * measured < got < 2.0 * measured
    assert len(warnings) == 1 and "4 bays either side" in warnings[0]
    assert f"{got:.2f} dB" in warnings[0]
    quiet: list[str] = []
    outputs = [("track.pad_force.time", ref[0]), ("track.sleeper_force.time", ref[1])]
    summary = sf.truncation_summary(every, outputs, DT, quiet)
    assert summary["track_seat_forces.truncation_dB"] < 0.05
    assert not quiet
