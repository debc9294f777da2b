"""Trains, receivers on tracks coupled to the ground, and their validation (CONTRACT §6.1,
issue 9): schema errors name the field; the pass-by superposes delayed axle copies; the
next shared scenario validates and runs."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest

from app.schema import ScenarioError, load_scenario, solver_scenario, validate
from solver.chain import run
from solver.receivers import passby_series
from solver.train import Train, car_axles
from tests.conftest import SHARED, load_raw

NEXT = SHARED / "scenarios-next" / "ballasted_soft_ground_train.json"


def _next() -> dict:
    return json.loads(Path(NEXT).read_text())


def _error_paths(doc) -> list[str]:
    with pytest.raises(ScenarioError) as exc:
        validate(doc)
    return [p for p, _ in exc.value.errors]


def test_next_scenario_validates_and_builds_the_train():
    si = load_scenario(NEXT)
    s = solver_scenario(si)
    assert s.track.foundation == "ground" and s.track.ground_contact_width == 3.0
    assert s.train.count == 32
    first = car_axles(20.0, 14.0, 2.5)
    np.testing.assert_allclose(s.train.offsets[:4], first - first[0])
    assert s.train.length == pytest.approx(7 * 20.0 + first[-1] - first[0])
    assert np.all(s.train.wheel_loads == 70e3)


@pytest.mark.parametrize(
    ("change", "field"),
    [
        (lambda d: d["train"]["cars"][0].update(count=0), "train.cars"),
        (lambda d: d["train"]["cars"][0].update(axle_spacing="14 m"), "train.cars"),
        (lambda d: d["train"]["cars"][0].update(count=60), "train"),
        (lambda d: d["train"]["cars"][0].update(count=40, length="60 m"), "train"),
        (
            lambda d: d.update(
                train={"axles": [{"x": 0, "wheel_load": 7e4}, {"x": 0.1, "wheel_load": 7e4}]}
            ),
            "train",
        ),
        (lambda d: d.update(train={"axles": []}), "train.axles"),
        (lambda d: d["track"].pop("ground_contact_width"), "track"),
        (lambda d: d.pop("ground"), "receivers"),
        (lambda d: d["track"].update(foundation="rigid"), "track"),
    ],
    ids=[
        "zero_count",
        "bogie_overlap",
        "over_200_axles",
        "over_2_km",
        "overlapping_axles",
        "no_axles",
        "no_contact_width",
        "no_ground",
        "width_on_rigid",
    ],
)
def test_bad_trains_and_foundations_name_the_field(change, field):
    doc = _next()
    change(doc)
    paths = _error_paths(doc)
    assert any(p.startswith(field) for p in paths), paths


def test_receivers_need_a_track_on_the_ground():
    """Issue 9: receivers on a track without ground, or on a rigid foundation, are a 422
    naming ``receivers``."""
    doc = _next()
    doc["track"]["foundation"] = "rigid"
    doc["track"].pop("ground_contact_width")
    assert "receivers" in _error_paths(doc)
    doc = _next()
    doc.pop("ground")
    doc["track"]["foundation"] = "rigid"
    doc["track"].pop("ground_contact_width")
    assert "receivers" in _error_paths(doc)


def test_a_ground_under_a_rigid_foundation_is_a_warning():
    """CONTRACT §6.1: the default foundation is rigid; a ground given with it is kept,
    the result warns that the track stands on a rigid base and says which was used."""
    doc = load_raw("ballasted_two_layer_continuous")
    doc["ground"] = _next()["ground"]
    doc["analysis"]["frequency"] = {"min": "10 Hz", "max": "200 Hz", "step": "10 Hz"}
    doc["analysis"]["time_domain"] = {"enabled": False}
    result = run(validate(doc).to_solver())
    assert result.summary["track_foundation"] == "rigid"
    assert any("rigid base" in w for w in result.warnings)


class _Bump:
    """A ground-transfer double: quasi-static response a Gaussian in X, no dynamics."""

    def receiver_transfer(self, frequency, points, x_rel=(0.0,)):
        return np.zeros((len(frequency), len(points), len(x_rel)), dtype=complex)

    def quasi_static_response(self, speed, points, x_rel, power=0):
        return np.exp(-((np.asarray(x_rel) / 10.0) ** 2))[None, :].repeat(len(points), 0)


def test_a_train_of_separated_axles_gives_delayed_copies():
    """Issue 9 superposition: N identical axles 100 m apart give N copies of one axle's
    pass-by, each delayed by its offset / v, scaled by its load."""
    s = solver_scenario(load_scenario(NEXT))
    s = copy.copy(s)
    object.__setattr__(s, "receivers", s.receivers[:1])
    object.__setattr__(s, "excitation", type(s.excitation)())
    train = Train(np.array([0.0, 100.0, 200.0]), np.array([1.0, 2.0, 1.0]))

    class Fd:
        frequency = np.arange(1.0, 101.0)
        force_psd = None

    series = passby_series(s, _Bump(), Fd(), np.array([[0.0, 8.0]]), train)
    qs = series[0]
    t = qs.axes[0].values
    v = s.speed
    t0 = qs.attrs["first_axle_at_receiver_s"]
    expected = sum(
        p * np.exp(-(((v * (t - t0 - d / v)) / 10.0) ** 2))
        for d, p in zip(train.offsets, train.wheel_loads, strict=True)
    )
    # linear interpolation from the 0.8 m X grid: 0.16 % of the peak
    np.testing.assert_allclose(qs.values, expected, atol=2e-3 * expected.max())
    peaks = [np.argmin(np.abs(t - (t0 + d / v))) for d in train.offsets]
    np.testing.assert_allclose(qs.values[peaks], train.wheel_loads, rtol=1e-2)


def test_next_scenario_runs_on_a_coarser_grid():
    """../shared/scenarios-next/ballasted_soft_ground_train.json runs through the model
    chain (here on a 10 Hz grid to keep the suite fast; the unchanged file is run by
    benchmarks/bench_ground_train.py): every receiver series, finite, with the pass-by
    metrics and the critical speed in the summary."""
    si = load_scenario(NEXT)
    si["analysis"]["frequency"]["step"] = 20.0
    result = run(solver_scenario(si))
    names = {s.name for s in result.series}
    for r in ("r8", "r16", "r32", "r64"):
        for suffix in ("transfer", "time", "quasi_static.time"):
            assert f"receiver.{r}.{suffix}" in names
        for key in ("vlz_max_dB", "vdb_max", "kb_fmax", "ppv"):
            assert f"receiver.{r}.{key}" in result.summary
    for s in result.series:
        assert np.all(np.isfinite(s.values)), s.name
    assert result.summary["track_foundation"].startswith("ground")
    assert 50.0 < result.summary["critical_speed_m_s"] <= 120.0
    # issue 11: the wavenumber quadratures are checked at the receivers (converged here)
    assert 0.0 <= result.summary["track_ground.convergence_dB"] < 0.5
    assert "receiver.r64" in result.summary["track_ground.convergence_per_output_dB"]
    ppv = [result.summary[f"receiver.{r}.ppv"] for r in ("r8", "r16", "r32", "r64")]
    assert np.all(np.diff(ppv) < 0)


def test_receivers_at_depth_validate_on_a_track_on_the_ground():
    """Depth receivers (z > 0) are computed on a track with foundation 'ground' (their
    tests: tests/test_ground_depth.py, which also has the 422 of a depth on a tunnel)."""
    doc = _next()
    doc["receivers"][0]["z"] = "2 m"
    assert validate(doc).receivers[0].z == pytest.approx(2.0)


def test_coupling_between_axles_through_the_ground_track():
    """Issue 9: the train's dynamic axle forces come from the vehicle's own interaction
    (one running gear, its wheels coupled through the track); axles of other running
    gear are not coupled. Measured on the next scenario's track on the ground: a second
    wheelset 2.5 m behind (the bogie's axle spacing) changes the leading force by < 1 %
    below 10 Hz (0.4 % at 10 Hz) but 5-11 % at 20-80 Hz, so the neglect is a
    low-frequency approximation and a bogie should be given as the vehicle."""
    from solver.contact import linear_contact_stiffness
    from solver.interaction import coupled_forces, scenario_hertz_constant, track_receptance_matrix
    from solver.track_ground import build_coupled_track
    from solver.vehicle import build_vehicle

    s = solver_scenario(load_scenario(NEXT))
    track, vehicle = build_coupled_track(s), build_vehicle(s.vehicle)
    f = np.array([2.0, 10.0, 40.0])
    a_c = np.atleast_1d(
        1.0 / linear_contact_stiffness(scenario_hertz_constant(s), vehicle.static_loads)
    )
    a_v = vehicle.receptance_matrix(f)
    one = coupled_forces(
        f, track_receptance_matrix(track, f, np.array([0.0])), a_v, a_c, np.zeros(1), s.speed
    )
    a_v2 = np.zeros((f.size, 2, 2), complex)
    a_v2[:, 0, 0] = a_v2[:, 1, 1] = a_v[:, 0, 0]
    pair = track_receptance_matrix(track, f, np.array([0.0, -2.5]))
    two = coupled_forces(f, pair, a_v2, np.r_[a_c, a_c], np.array([0.0, 2.5]), s.speed)
    change = np.abs(two[:, 0] / one[:, 0] - 1)
    assert change[0] < 0.01 and change[1] < 0.01
    assert 0.02 < change[2] < 0.2


def _band_energy(x: np.ndarray, fs: float, index: np.ndarray) -> np.ndarray:
    """Energy of the record ``x`` in the third-octave bands ``index`` (Parseval)."""
    from solver import bands

    spec = np.abs(np.fft.rfft(x) / fs) ** 2
    f = np.fft.rfftfreq(x.size, 1.0 / fs)
    lo, hi = bands.band_edges(bands.exact_centre(index))
    return np.array([spec[(f >= a) & (f < b)].sum() for a, b in zip(lo, hi, strict=True)])


def test_dynamic_part_dominates_at_30_m_on_soft_ground():
    """Issue 9, physically: at 30 m from the track on the next scenario's soft two-layer
    ground (c_s 120 m/s over 250 m/s, 80 km/h, one car, 2-32 Hz in 2 Hz steps), with the
    shared tram scenarios' rail roughness (third-octave spectrum, wavelengths 4 m to
    4 cm), the dynamic part of the pass-by (receiver.time minus
    receiver.quasi_static.time) dominates the quasi-static part in every third-octave
    band from 6.3 Hz up, by more than 10 dB (measured 12 and 19 dB at 6.3 and 8 Hz) and
    by more than 30 dB from 10 Hz (measured 36-58 dB; at 30 m the quasi-static field is an
    evanescent near field, ~exp(-2 pi f y / v)), while the quasi-static part dominates
    at 2-3.15 Hz (by 1-5 dB), below v / 4 m = 5.6 Hz, where this roughness has no
    wavelengths. The crossover here is the 4 Hz band (+1.5 dB; 4.4 dB at 5 Hz), set by
    the roughness's longest wavelength, well below the issue's ~20 Hz."""
    from solver import bands

    doc = _next()
    tram = load_raw("tram_slab_soft_ground")
    doc["excitation"] = {"roughness": tram["excitation"]["roughness"], "random_seed": 3}
    doc["receivers"] = [{"name": "r30", "x": "0 m", "y": "30 m", "quantity": "velocity"}]
    doc["train"]["cars"][0]["count"] = 1
    doc["analysis"]["frequency"] = {"min": "2 Hz", "max": "32 Hz", "step": "2 Hz"}
    result = run(validate(doc).to_solver())
    series = {s.name: s for s in result.series}
    total, qs = series["receiver.r30.time"], series["receiver.r30.quasi_static.time"]
    fs = total.sample_rate
    index = bands.bands_covering(2.0, 31.5)
    e_qs = _band_energy(np.asarray(qs.values), fs, index)
    e_dyn = _band_energy(np.asarray(total.values) - np.asarray(qs.values), fs, index)
    gap = 10.0 * np.log10(e_dyn / e_qs)
    centre = bands.exact_centre(index)
    assert np.all(gap[centre > 5.5] > 10.0), gap
    assert np.all(gap[centre > 9.0] > 30.0), gap
    assert np.all(gap[centre < 3.5] < 0.0), gap
