"""Several wheels in the time domain at speed, and on discrete supports, against the
frequency domain (issue 11: "time-domain steady response to a sinusoidal roughness
within 1 % of the frequency domain at 20 Hz-2 kHz, one and four wheels").

Linear contact, five roughness lines at once (20, 63, 200, 630 Hz, 2 kHz; 10 nm), the
steady force of every wheel against ``(A_track + A_wheel + A_contact) P = r``
(DESIGN §2.1; Thompson, Railway noise and vibration, 2009, eq. 5.8, for one wheel):

- uniform continuous tracks at the scenario's own speed, the track in the moving frame
  (``solver.track.moving.moving_matrix``, the moving harmonic load: Mathews 1958, Fryba
  1972 ch. 6; checked against the closed form for several loads in
  ``test_moving_frame_matrix_is_the_closed_form_for_several_loads``), with
  ``analysis.damping.model: causal`` (Zener ladders, exactly causal);
- discrete supports (the sleeper lattice, exact: ``solver.track.periodic``, Heckl 1995)
  at 0.02 m/s, where the frequency domain's stationary receptance at the wheels'
  positions is the reference (railvib's frequency domain for discrete supports; at
  300 km/h a wheel passing sleepers is a parametrically excited, moving system that
  the stationary model does not describe, so there is no 1 % reference), the wheels on
  kernel positions of the sleeper bay.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from solver.time_domain.loop import run_fast
from solver.time_domain.simulate import excitation, prepare
from solver.time_domain.vector_fit import remembered
from tests.test_time_domain_causal_track import _Masses
from tests.test_time_domain_doubles import sinusoid
from tests.test_time_domain_multiwheel import (
    FITS,
    FS,
    LINES,
    WINDOW,
    _amplitudes,
    _frequency_domain,
    _scenario,
    _vehicle,
    coupled_forces,
)

AMPLITUDE = 1e-8  # [m] each line
#: the tests that fit the same receptances (tests.test_time_domain_multiwheel.FITS) run in
#: one xdist worker, so that the later ones find the fits (xdist_group)
METRO_FITS = pytest.mark.xdist_group("metro_slab_causal_fits")
TWO_LAYER_FITS = pytest.mark.xdist_group("two_layer_causal_fits")
BALLASTED_FITS = pytest.mark.xdist_group("ballasted_sleeper_fits")
#: a slow train on discrete supports [m/s] and the wheels' offsets [m] there (on the
#: kernel positions, a/8 apart: 0.075 m for 0.60 m sleepers, 0.08125 m for 0.65 m)
SLOW = "0.02 m/s"
BALLASTED_WHEELS = {2: [0.0, 2.475], 4: [0.0, 2.475, 12.0, 14.475]}
SLAB_WHEELS = {2: [0.0, 2.4375], 4: [0.0, 2.4375, 12.025, 14.4625]}


def _lines_run(sc, prep):
    """The steady forces (n_lines, nw) [N] of the prepared run with the five lines.

    The lines' roughness is ``a cos(2 pi x / lambda)`` at each wheel's own positions
    (CONTRACT §2), what ``excitation`` returns for sinusoids (bit for bit here; checked
    to 1e-9 of ``a`` in ``test_a_wheel_off_the_leading_wheels_grid_reads_the_roughness_
    itself``), written out: at 0.02 m/s ``excitation`` samples each line on a 1 um grid
    over the whole 14.5 m vehicle for every wheel (6 s of CPU for four wheels)."""
    r = sum(AMPLITUDE * np.cos(2.0 * np.pi * prep.x / (sc.speed / f)) for f in LINES)
    rest = prep.problem.wheel_rest + prep.problem.roughness[:, 0] - r[:, 0]
    hist = run_fast(dataclasses.replace(prep.problem, roughness=r, wheel_rest=rest))
    return np.array([_amplitudes(hist.force[i], FS, LINES, WINDOW)
                     for i in range(hist.force.shape[0])]).T  # fmt: skip


def _moving_error(name, speed=None, one=False):
    """TD vs FD [-] (n_lines, nw) on the uniform track of ``name``, causal damping, at
    ``speed`` (default the scenario's)."""
    from solver.chain import build_track

    sc = _scenario(name, "causal", speed=speed)
    track = build_track(sc)
    vehicle = _Masses([0.0]) if one else _vehicle(sc)
    with remembered(FITS):
        prep = prepare(sc, track, vehicle)
    got = _lines_run(sc, prep)
    want = _frequency_domain(sc, track, vehicle, prep.x[:, 0], AMPLITUDE)
    return np.abs(got / want - 1.0)


def _stationary_error(name, model, offsets):
    """TD vs FD [-] (n_lines, nw) on the discrete track of ``name`` at ``SLOW``: the
    stationary receptance matrix at the wheels' positions in the middle of the window;
    and the prepared run."""
    from solver.chain import build_track
    from solver.interaction import track_receptance_matrix

    sc = _scenario(name, model, speed=SLOW)
    track, vehicle = build_track(sc), _Masses(offsets)
    with remembered(FITS):
        prep = prepare(sc, track, vehicle)
    got = _lines_run(sc, prep)
    x_mid = prep.x[:, prep.x.shape[1] - int(0.5 * WINDOW * FS)]
    a_t = track_receptance_matrix(track, LINES, x_mid)
    want = coupled_forces(sc, vehicle, a_t, prep.x[:, 0], AMPLITUDE, LINES)
    return np.abs(got / want - 1.0), prep


def test_a_wheel_off_the_leading_wheels_grid_reads_the_roughness_itself():
    """Wheels a fraction of ``v dt`` off the leading wheel's positions (the metro half
    car at 70 km/h and 20 kHz: 2.5 m is 2571.43 steps) read the sinusoid
    ``a cos(2 pi x / lambda)`` (CONTRACT §2) at their own positions to 1e-9 of ``a``;
    main read it linearly interpolated from the leading wheel's grid, 4.7 % low at
    10 samples per wavelength (2 kHz: the 2 kHz line's 4.7 % error of the four wheels)."""
    sc = _scenario("metro_slab_steel_wheel", "causal", duration="0.05 s")
    step = sc.speed / FS
    offsets = np.array([0.0, 2.5, 15.7, 18.2])
    x = 1.0 - offsets[:, None] + step * np.arange(1000)[None, :]
    wavelength = sc.speed / 2000.0
    line = (sinusoid(wavelength, 1e-8),)
    sc2 = dataclasses.replace(sc, excitation=dataclasses.replace(sc.excitation, roughness=line))
    r, _ = excitation(sc2, x, 0.0)
    assert np.mod(2.5 / step, 1.0) > 0.3  # the check can fail: off the grid
    np.testing.assert_allclose(r, 1e-8 * np.cos(2 * np.pi * x / wavelength), rtol=0, atol=1e-17)


@METRO_FITS
@pytest.mark.slow(cpu_s=1.6)
def test_metro_half_car_at_its_speed_matches_frequency_domain():
    """The metro half car (wheels at 0, 2.5, 15.7, 18.2 m) at the scenario's 70 km/h on
    its slab track with causal damping: every wheel within 1 % of the moving-frame
    frequency domain at the five lines (0.79 % worst measured, at 630 Hz; main 4.7 % at
    2 kHz: the roughness interpolation above)."""
    assert np.max(_moving_error("metro_slab_steel_wheel")) < 0.01


@pytest.mark.slow(cpu_s=1.4)
def test_one_wheel_on_the_two_layer_track_at_its_speed_matches_frequency_domain():
    """One 600 kg wheelset at the scenario's 100 km/h on the two-layer ballasted track
    (Timoshenko rail, pads eta 0.25, ballast eta 1.0) with causal damping: within 1 %
    (0.2 % measured; main 5.6 % at 2 kHz, 6.4 % at 1.1 kHz: a 30-pole fit within 1 %
    of the receptance's peak but ten times that of the receptance at 1-2 kHz; the fit is
    now bounded frequency by frequency too, causal_fit.fit_track ``local_tolerance``)."""
    assert np.max(_moving_error("ballasted_two_layer_continuous", one=True)) < 0.01


@TWO_LAYER_FITS
@pytest.mark.slow(cpu_s=3.8)
def test_four_wheels_on_the_two_layer_track_slowly_match_frequency_domain():
    """Four wheelsets (0, 2.5, 12, 14.5 m) at 2 m/s on the two-layer track, causal
    damping: within 1 % (0.31 % measured; main 9.8 % at 2 kHz, its 40-pole transfers 12-
    14.5 m apart off by 22 % of the point receptance there)."""
    assert np.max(_moving_error("ballasted_two_layer_continuous", speed="2 m/s")) < 0.01


@TWO_LAYER_FITS
@pytest.mark.slow(cpu_s=5.1)
def test_four_wheels_on_the_two_layer_track_at_its_speed_match_frequency_domain():
    """Four wheelsets at the scenario's 100 km/h on the two-layer track, causal damping:
    within 1 % (0.44 % measured)."""
    assert np.max(_moving_error("ballasted_two_layer_continuous")) < 0.01


@BALLASTED_FITS
@pytest.mark.parametrize(
    "n_wheels",
    [
        pytest.param(2, marks=pytest.mark.slow(cpu_s=1)),
        pytest.param(4, marks=pytest.mark.slow(cpu_s=2)),
    ],
)
def test_wheels_on_the_ballasted_sleepers_match_frequency_domain(n_wheels):
    """Two and four wheelsets on the ballasted track of ``ballasted_flat_300kmh`` (rail
    on discrete pads, sleepers and ballast, viscous; its own damping), slowly: within
    1 % of the stationary receptance matrix of the sleeper lattice at the wheels'
    positions (0.8 % worst measured, at 20 Hz)."""
    err, prep = _stationary_error("ballasted_flat_300kmh", "hysteretic", BALLASTED_WHEELS[n_wheels])
    assert np.max(err) < 0.01


@pytest.mark.parametrize(
    "n_wheels",
    [
        pytest.param(2, marks=pytest.mark.slow(cpu_s=1.6)),
        pytest.param(4, marks=pytest.mark.slow(cpu_s=6.9)),
    ],
)
def test_wheels_on_the_slab_track_sleepers_match_frequency_domain(n_wheels):
    """Two and four wheelsets on the slab track of ``slab_track_flat_300kmh`` (rail on
    discrete pads and embedded sleepers over a slab beam on its support, eta 0.2),
    causal damping, slowly: within 1 % of the stationary receptance matrix."""
    err, prep = _stationary_error("slab_track_flat_300kmh", "causal", SLAB_WHEELS[n_wheels])
    assert np.max(err) < 0.01
    assert prep.passivity is not None and prep.passivity.passive


@pytest.mark.parametrize("fraction", [0.3, 0.9])
def test_moving_frame_matrix_is_the_closed_form_for_several_loads(fraction):
    """The frequency domain's reference: the moving-frame receptance matrix of four
    harmonic loads (0, 2.5, 15.7, 18.2 m) on an Euler beam on a viscoelastic Winkler
    foundation against the closed form (Mathews 1958; Fryba 1972 ch. 6;
    ``tests.test_moving_receptance.closed_form``) up to 2 kHz and 18.2 m apart, within
    1e-3 of the point receptance, at 0.3 and 0.9 of the critical speed."""
    from solver.track import build_track
    from solver.track.moving import moving_matrix
    from tests.test_moving_receptance import C_CR, WINKLER, closed_form

    track = build_track(WINKLER)
    f = np.array([20.0, 200.0, 630.0, 2000.0])
    offsets = np.array([0.0, 2.5, 15.7, 18.2])
    v = fraction * C_CR
    a_t, _ = moving_matrix(track, f, offsets, v)
    lead = offsets[None, :] - offsets[:, None]
    want = np.array([[[closed_form(w, v, d) for d in row] for row in lead] for w in 2 * np.pi * f])
    scale = np.abs(want[:, :1, :1])
    assert np.max(np.abs(a_t - want) / scale) < 1e-3


@BALLASTED_FITS
@pytest.mark.slow(cpu_s=4)
def test_transfers_not_causal_enough_are_refitted_with_their_own_poles(monkeypatch):
    """Several wheels on a viscous track whose inverse-FFT transfer kernels count as not
    causal (here every one: ``TRANSFER_CAUSALITY`` 0; on the ballasted track a transfer
    7.3 m away measured 2.6 %, above the 2.5 % bound): the whole matrix is then fitted
    with one pole set placed by the transfers too, and made passive (main fitted those
    transfers with the point receptance's 12 poles: 90 % of the point receptance off at
    2 kHz, forces 80-190 % off at 630 Hz-2 kHz); within 1 % of the stationary matrix."""
    import importlib

    sim = importlib.import_module("solver.time_domain.simulate")
    monkeypatch.setattr(sim, "TRANSFER_CAUSALITY", 0.0)
    err, prep = _stationary_error("ballasted_flat_300kmh", "hysteretic", BALLASTED_WHEELS[2])
    assert prep.passivity is not None and prep.passivity.passive  # the whole matrix fitted
    assert prep.family.causality == 0.0
    assert np.max(err) < 0.01
