"""Pad, sleeper and base forces of a time-domain run through the model chain (issue 12).

A smooth wheel at 30 km/h on the discrete ballasted track of the wheel-flat scenario
(Euler rail, viscous pads and ballast): the interaction is quasi-static (the contact
force stays within 0.1 % of the static load), so as the wheel passes the seat the pad
force peaks at the static seat force of the discretely supported beam (the Hermite beam
reference of tests/test_seat_forces.py, seat stiffness ``k_p k_b / (k_p + k_b)``), and
the sleeper and base forces equal it (the inertia forces are negligible).
"""

from __future__ import annotations

import numpy as np
import pytest

from app.schema import validate
from solver.chain import run
from tests.conftest import load_raw
from tests.test_seat_forces import hermite_seat_forces

P0, KP, KB, L = 98e3, 100e6, 50e6, 0.6
EI = 210e9 * 3055e-8


def _doc(**time_domain):
    doc = load_raw("ballasted_flat_300kmh")
    doc["speed"] = "30 km/h"
    doc["excitation"] = {}
    rail = doc["track"]["rail"]
    for key in ("shear_modulus", "shear_coefficient"):
        rail.pop(key)
    rail.update({"theory": "euler", "loss_factor": 0.0})
    doc["analysis"]["time_domain"].update(
        {"track_length": "6 m", "sample_rate": "5 kHz", **time_domain}
    )
    doc["analysis"]["frequency"] = {"min": "1 Hz", "max": "500 Hz", "step": "1 Hz"}
    return doc


@pytest.fixture(scope="module")
def quasi_static():
    return run(validate(_doc()).to_solver())


def test_series_carry_the_contract_names_and_the_run_time_axis(quasi_static):
    force = quasi_static.get("contact_force.time")
    for name in ("track.pad_force.time", "track.sleeper_force.time", "track.base_force.time"):
        s = quasi_static.get(name)
        assert s.kind == "time_history" and s.unit == "N"
        np.testing.assert_array_equal(s.axes[0].values, force.axes[0].values)
    assert quasi_static.summary["track_seat_force_position_m"] == pytest.approx(3.0)


def test_quasi_static_pad_force_is_the_discrete_beam_seat_force(quasi_static):
    s = quasi_static.summary
    assert abs(s["contact_force_max_N"] / P0 - 1) < 1e-3  # quasi-static indeed
    k_seat = KP * KB / (KP + KB)
    expected = P0 * hermite_seat_forces(EI, k_seat, L, 0.0).max()
    assert s["pad_force_static_max_N"] == pytest.approx(expected, rel=1e-5)
    assert s["pad_force_max_N"] == pytest.approx(expected, rel=2e-3)
    assert s["pad_force_dynamic_amplification_factor"] == pytest.approx(1.0, abs=2e-3)
    pad = quasi_static.get("track.pad_force.time").values
    for name in ("track.sleeper_force.time", "track.base_force.time"):
        np.testing.assert_allclose(quasi_static.get(name).values, pad, rtol=0,
                                   atol=2e-3 * expected)  # fmt: skip
    # the uplift beyond the load: Winkler's e^-pi of the peak (Hetenyi 1946), within 10 %
    assert -pad.min() / pad.max() == pytest.approx(np.exp(-np.pi), rel=0.1)


def test_seat_force_position_picks_the_nearest_seat():
    doc = _doc(seat_force_position="2.3 m")
    doc["analysis"]["time_domain"]["track_length"] = "4.5 m"
    result = run(validate(doc).to_solver())
    s = result.summary
    assert s["track_seat_force_position_m"] == pytest.approx(2.4)  # 2.3 m -> seat 4
    assert s["track_seat_force_seat"] == "analysis.time_domain.seat_force_position"
    pad = result.get("track.pad_force.time").values
    t_peak = result.get("track.pad_force.time").axes[0].values[np.argmax(pad)]
    assert t_peak * 30 / 3.6 == pytest.approx(2.4, abs=0.05)  # peaks with the wheel over it


def test_seat_force_position_off_the_run_is_an_error_naming_the_field():
    from app.schema import ScenarioError

    with pytest.raises(ScenarioError) as err:
        validate(_doc(seat_force_position="7 m"))  # the run is 6 m
    assert "analysis.time_domain.seat_force_position" in str(err.value)


def test_seat_forces_on_the_ground_say_they_stand_on_a_rigid_base():
    """A discrete track on ``foundation: "ground"``: the seat forces' lattice is the
    track on a rigid base (the time domain's loads, whatever track they ran on, are
    passed through it), and the result says so; on a rigid foundation it does not."""
    import dataclasses
    from types import SimpleNamespace

    from solver.result import Series, time_axis
    from solver.track.seat_forces import GROUND_WARNING, time_domain_seat_forces

    sc = validate(_doc(sample_rate="2 kHz")).to_solver()
    n = 200
    force = np.full(n, P0)
    vehicle = SimpleNamespace(
        wheel_offsets=[0.0], matrices=lambda: SimpleNamespace(static_loads=[P0])
    )
    for foundation, warned in (("rigid", False), ("ground", True)):
        track = dataclasses.replace(sc.track, foundation=foundation)
        scenario = dataclasses.replace(sc, track=track)
        series = [Series("contact_force.time", "time_history", "force", "N",
                         (time_axis(np.arange(n) / 2e3),), force, sample_rate=2e3)]  # fmt: skip
        td = SimpleNamespace(series=series, summary={}, warnings=[])
        time_domain_seat_forces(scenario, vehicle, td)
        assert (GROUND_WARNING in td.warnings) is warned
        assert td.summary["pad_force_max_N"] > 0.2 * P0


@pytest.mark.parametrize("f0", [40.0, 300.0])
def test_seat_forces_are_the_frequency_domains_transfer_on_a_hysteretic_track(f0):
    """The seat forces run on the scenario's own track (issue 11), not on a viscous
    stand-in of it: the ballasted track of ``ballasted_flat_300kmh`` with hysteretic pads
    (eta 0.25) and ballast (eta 1.0), a wheel at rest mid-bay (0.3 m) and a steady
    sinusoidal contact force of 10 kN at ``f0`` over 0.5 s at 10 kHz: over the middle
    of the record, 0.1 to 0.4 s, the pad and sleeper forces at seat 1 are the frequency
    domain's transfers (``sleeper_forces``: the lattice, the sleeper's equation of motion)
    times the force, within 1e-4. What is left is the response to the record's abrupt
    start and end, which hysteretic damping spreads before and after them as ``1/t``
    (Crandall 1970): measured 2.3e-6 at 40 Hz, 1e-8 at 300 Hz (the pad force; the
    sleeper force 2.1e-6, 8e-8). The viscous stand-in the seat forces ran on before
    (``eta k / w_ref`` at each support element's natural frequency) missed by 5.4 % and
    18 % (pad), 4.8 % and 157 % (sleeper)."""
    import dataclasses
    from types import SimpleNamespace

    from solver.result import Series, time_axis
    from solver.track import build_track
    from solver.track.seat_forces import sleeper_forces, time_domain_seat_forces

    amplitude, rate, n, x0 = 10e3, 10e3, 5000, 0.3
    sc = validate(load_raw("ballasted_flat_300kmh")).to_solver()
    t = sc.track
    track = dataclasses.replace(
        t,
        pad=dataclasses.replace(t.pad, damping=0.0, loss_factor=0.25),
        ballast=dataclasses.replace(t.ballast, damping=0.0, loss_factor=1.0),
    )
    td_input = dataclasses.replace(
        sc.analysis.time_domain, sample_rate=rate, seat_force_position=0.6
    )
    sc = dataclasses.replace(
        sc, track=track, speed=0.0,
        analysis=dataclasses.replace(sc.analysis, time_domain=td_input),
    )  # fmt: skip
    time = np.arange(n) / rate
    force = amplitude * np.sin(2 * np.pi * f0 * time)
    vehicle = SimpleNamespace(
        wheel_offsets=[-x0], matrices=lambda: SimpleNamespace(static_loads=[0.0])
    )
    series = [Series("contact_force.time", "time_history", "force", "N",
                     (time_axis(time),), force, sample_rate=rate)]  # fmt: skip
    td = SimpleNamespace(series=series, summary={}, warnings=[])
    time_domain_seat_forces(sc, vehicle, td)
    pad, sleeper = sleeper_forces(build_track(track), np.array([f0]), np.array([x0]), 1)
    sel = (time > 0.1) & (time < 0.4)
    omega_t = 2 * np.pi * f0 * time[sel]
    basis = np.column_stack([np.sin(omega_t), np.cos(omega_t), np.ones(sel.sum())])
    for name, want in (("track.pad_force.time", pad[0, 0]),
                       ("track.sleeper_force.time", sleeper[0, 0])):  # fmt: skip
        values = next(s.values for s in td.series if s.name == name)
        c = np.linalg.lstsq(basis, values[sel], rcond=None)[0]
        got = (c[0] + 1j * c[1]) / amplitude  # A Im(R e^(i w t)) = A (Re R sin + Im R cos)
        assert abs(got / want - 1.0) < 1e-4, (name, got, want)
