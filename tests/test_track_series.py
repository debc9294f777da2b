"""The shared scenarios' tracks build, and the track series follow CONTRACT §3."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from app.schema import solver_scenario
from solver.track import DiscreteTrack, build_track, track_series
from solver.track.series import MAX_TRANSFER_VALUES
from tests.conftest import SCENARIOS

BEAM_TRACKS = [
    p for p in sorted(SCENARIOS.glob("*.json")) if '"slab_on_ground"' not in p.read_text()
]


def load(path: Path):
    schema = pytest.importorskip("app.schema")
    return solver_scenario(schema.load_scenario(path))


@pytest.mark.parametrize("path", BEAM_TRACKS, ids=[p.stem for p in BEAM_TRACKS])
def test_shared_scenario_tracks_give_finite_physical_receptances(path):
    """Every shared beam-track scenario builds and gives finite receptances on its own
    grid, with the sign physics requires: the static-like receptance at the lowest
    frequency is real-positive (a downward force moves the rail down), its magnitude
    is that of a railway track (1-30 nm/N, Thompson 2009 fig. 3.9), and damping makes
    Im(alpha) <= 0 at the point (power flows into the track) at every frequency.
    """
    sc = load(path)
    track = build_track(sc.track)
    series = {s.name: s for s in track_series(sc, track)}
    point = series["track.receptance"].values
    assert np.all(np.isfinite(point))
    assert np.all(np.isfinite(series["track.transfer_receptance"].values))
    assert point[0].real > 0 and 1e-9 < abs(point[0]) < 3e-8
    assert np.all(point.imag <= 1e-15 * np.abs(point))


@pytest.mark.parametrize("path", BEAM_TRACKS, ids=[p.stem for p in BEAM_TRACKS])
def test_track_series_follow_the_contract(path):
    """Names, kinds, units and axes of CONTRACT §3; the transfer series stays below
    1e5 complex numbers with 20-40 distances; its first column is the point receptance.
    """
    sc = load(path)
    track = build_track(sc.track)
    series = {s.name: s for s in track_series(sc, track)}
    point, transfer = series["track.receptance"], series["track.transfer_receptance"]
    f = sc.analysis.frequencies
    assert (point.name, point.kind, point.quantity, point.unit) == (
        "track.receptance",
        "spectrum",
        "receptance",
        "m/N",
    )
    assert point.is_complex and np.array_equal(point.axes[0].values, f)
    assert transfer.name == "track.transfer_receptance"
    assert [a.name for a in transfer.axes] == ["frequency", "distance"]
    nd = transfer.axes[1].values.size
    assert 20 <= nd <= 40 and transfer.values.size <= MAX_TRANSFER_VALUES
    assert np.array_equal(transfer.values[:, 0], point.values)
    if isinstance(track, DiscreteTrack):
        assert point.attrs["pinned_pinned_frequency_Hz"] == pytest.approx(
            track.pinned_pinned_frequency
        )
    decay = series["track.decay_rate"]
    assert decay.unit == "dB/m" and np.all(decay.values > 0)
    assert ("slab.receptance" in series) == (sc.track.model == "slab_beam")
    if "slab.receptance" in series:
        slab = series["slab.receptance"]
        assert slab.unit == "m/N" and slab.values.shape == f.shape
        assert np.all(np.isfinite(slab.values)) and np.all(slab.values.imag <= 0)


def test_slab_receptance_is_the_slab_beam_on_its_foundation():
    """slab.receptance of the metro slab (Euler beam on a Winkler layer) at 0 Hz is
    ``1 / (8 EI b^3)`` with ``b^4 = k (1 + i eta) / (4 EI (1 + i eta_s))`` (Hetenyi
    1946), exact: 1e-10. The discrete slab track's seat value, with the blocks'
    inertia vanishing at 0 Hz, is the same closed form.
    """
    sc = load(SCENARIOS / "metro_slab_steel_wheel.json")
    ei = 1.2027e10 * (1 + 0.02j)
    b = (1.0e9 * (1 + 0.1j) / (4 * ei)) ** 0.25
    got = build_track(sc.track).slab_receptance(np.array([0.0]))[0]
    assert abs(got / (1 / (8 * ei * b**3)) - 1) < 1e-10
    sc = load(SCENARIOS / "slab_track_flat_300kmh.json")
    ei = 5.5e7 * (1 + 0.02j)
    b = (1.6e8 * (1 + 0.2j) / (4 * ei)) ** 0.25
    got = build_track(sc.track).slab_receptance(np.array([0.0]))[0]
    assert abs(got / (1 / (8 * ei * b**3)) - 1) < 1e-10


class PointSpring:
    """A closed-form test double: a rigid rail on one spring, alpha = 1 / (k - m w^2)."""

    def transfer_receptance(self, frequency, x_load, x_response):
        w = 2 * np.pi * np.asarray(frequency)
        alpha = 1.0 / (1e8 * (1 + 0.1j) - 500.0 * w**2)
        return np.repeat(alpha[:, None], np.size(x_response), axis=1)


def test_track_series_is_generic_over_track_models():
    """track_series only needs ``transfer_receptance`` (the slab-on-ground model is
    another engineer's): with a closed-form double the point series is exactly it.
    """
    sc = load(BEAM_TRACKS[0])
    point, transfer = track_series(sc, PointSpring())  # no slab series for a double
    w = 2 * np.pi * sc.analysis.frequencies
    assert np.allclose(point.values, 1.0 / (1e8 * (1 + 0.1j) - 500.0 * w**2), rtol=1e-14)
    assert transfer.values.shape[0] == w.size


def test_docstring_examples_print_what_they_say():
    """The examples in ``solver.track`` (closed-form static receptance, pinned-pinned
    frequency, receptances in a bay) are run as tests (STYLE §4)."""
    import doctest

    import solver.track

    result = doctest.testmod(solver.track, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted >= 8 and result.failed == 0
