"""A viscous version of hysteretic track support damping (tests/viscous.py), with which
tests compare a time-domain run with the frequency domain of the same (causal) track."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from solver.scenario import Mass, Rail, Spring, Track
from tests.conftest import SCENARIOS
from tests.viscous import viscous_track

RAIL = Rail(bending_stiffness=6.4e6, mass_per_length=60.0)


def test_viscous_equals_hysteretic_at_reference_frequency():
    """``c = eta k / w_ref``: the imaginary part of the element's stiffness at ``w_ref``
    is unchanged (exact, 1e-12), ``w_ref = sqrt(k / m)`` of the mass it carries (ballast:
    rail over a bay plus sleeper), and viscous damping already given is kept."""
    track = Track(
        model="ballasted",
        support="discrete",
        rail=RAIL,
        pad=Spring(3.5e8, loss_factor=0.25),
        sleeper_spacing=0.6,
        sleeper=Mass(150.0),
        ballast=Spring(1e8, damping=2e4, loss_factor=1.0),
    )
    new, freq = viscous_track(track)
    w_ballast = np.sqrt(1e8 / (150.0 + 60.0 * 0.6))
    assert freq["ballast"] == pytest.approx(w_ballast / (2 * np.pi), rel=1e-12)
    assert new.ballast.loss_factor == 0.0
    before = track.ballast.complex_stiffness(w_ballast)
    after = new.ballast.complex_stiffness(w_ballast)
    assert after == pytest.approx(before, rel=1e-12)
    w_pad = np.sqrt(3.5e8 / (60.0 * 0.6))
    assert new.pad.complex_stiffness(w_pad) == pytest.approx(
        track.pad.complex_stiffness(w_pad), rel=1e-12
    )


def test_viscous_track_untouched():
    """A track with viscous damping only is returned as it is."""
    track = Track(model="rigid_base", support="continuous", rail=RAIL, pad=Spring(1e8, 1e4))
    assert viscous_track(track) == (track, {})


def test_viscous_track_has_causal_green_function():
    """The ballasted two-layer track of the shared scenarios (pad eta 0.25, ballast
    eta 1.0): its hysteretic Green's function has 16 % of its RMS at negative times
    (Crandall 1970: hysteretic damping is not causal); with the viscous version less
    than 2 % (1.6 % measured; what remains: the rail's own loss factor, the band limit)."""
    schema = pytest.importorskip("app.schema")
    from app.schema import solver_scenario
    from solver.time_domain.green import causality_error, frequency_grid, impulse_response
    from solver.track import build_track

    sc = solver_scenario(schema.load_scenario(SCENARIOS / "ballasted_two_layer_continuous.json"))
    dt, n = 1 / 50e3, 2**13
    f = frequency_grid(dt, n)
    errors = []
    for track in (sc.track, viscous_track(sc.track)[0]):
        alpha = build_track(track).transfer_receptance(f, 0.0, np.array([0.0]))
        errors.append(causality_error(impulse_response(alpha, n)))
    assert errors[0] > 0.1
    assert errors[1] < 0.02


@pytest.mark.parametrize("wavelength", [0.5, 0.05])
def test_real_track_linear_contact_matches_frequency_domain(wavelength):
    """On the real continuous ballasted track (``solver.track``) with its loss factors as
    viscous dampers (tests/viscous.py; the time domain runs on the scenario's own track
    through its causal model) at 100 km/h, linear contact, 0.1 um sinusoid: the
    time-domain force per roughness equals ``1 / (alpha_w + alpha_c + alpha_t)`` of the
    same track within 1 % at
    56 and 556 Hz (measured 0.1 % and 0.4 %; the track receptance is the stationary one,
    the wheel moves at 27.8 m/s)."""
    schema = pytest.importorskip("app.schema")
    from app.schema import solver_scenario
    from solver.contact import linear_contact_stiffness, scenario_hertz_constant
    from solver.time_domain import simulate
    from solver.track import build_track
    from solver.vehicle import build_vehicle

    sc = solver_scenario(schema.load_scenario(SCENARIOS / "ballasted_two_layer_continuous.json"))
    td = dataclasses.replace(
        sc.analysis.time_domain, contact="linear", track_length=None, duration=0.25
    )
    comp = dataclasses.replace(sc.excitation.roughness[0], wavelength=wavelength, amplitude=1e-7)
    sc = dataclasses.replace(
        sc,
        track=viscous_track(sc.track)[0],
        excitation=dataclasses.replace(sc.excitation, roughness=(comp,)),
        analysis=dataclasses.replace(sc.analysis, time_domain=td),
    )
    vehicle = build_vehicle(sc.vehicle)
    force = simulate(sc, build_track(sc.track), vehicle).series[0].values - 75e3
    f0 = sc.speed / wavelength
    t = np.arange(force.size) / td.sample_rate
    sel = t > t[-1] - max(3, int(0.08 * f0)) / f0
    basis = np.column_stack(
        [np.cos(2 * np.pi * f0 * t[sel]), np.sin(2 * np.pi * f0 * t[sel]), np.ones(sel.sum())]
    )
    c = np.linalg.lstsq(basis, force[sel], rcond=None)[0]
    got = (c[0] - 1j * c[1]) / 1e-7
    k_h = linear_contact_stiffness(scenario_hertz_constant(sc), 75e3)
    alpha_w = vehicle.receptance_matrix(np.array([f0]))[0, 0, 0]
    alpha_t = build_track(sc.track).transfer_receptance(np.array([f0]), 0.0, np.array([0.0]))[0, 0]
    want = 1.0 / (alpha_w + 1.0 / k_h + alpha_t)
    assert abs(got / want - 1.0) < 0.01
