"""Several wheels in the time domain on tracks with loss factors (issue 11): the passive
causal model of the wheel-to-wheel kernel matrix (solver.time_domain.passivity).

Validation, four wheels, linear contact, sinusoidal roughness lines: the steady contact
forces against the frequency domain's ``(A_track + A_wheel + A_contact) P = r``
(DESIGN §2.1; the track seen in the moving frame, ``solver.track.moving.moving_matrix``:
Mathews 1958, Fryba 1999 ch. 6, as railvib's frequency domain sees a uniform track) at
20 Hz-2 kHz, on the shared continuous tracks with ``analysis.damping.model: causal``
(Zener ladders, exactly causal: Emmerich & Korn 1987) and loss factors up to 1.0; the
free-decay energy balance of the four-wheel kernels (Willems 1972); the eigenvalues of
the Hermitian part of their admittance on a dense grid (Gustavsen & Semlyen, IEEE Trans.
Power Systems 16(1), 2001); and several wheels on a hysteretic track running on its
causal fit, with the fit error reported and warned (main refused them).
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from solver.contact import linear_contact_stiffness, scenario_hertz_constant
from solver.time_domain.loop import run_fast
from solver.time_domain.simulate import excitation, prepare
from solver.time_domain.vector_fit import remembered
from tests.conftest import SCENARIOS
from tests.test_time_domain_causal_track import _Masses
from tests.test_time_domain_doubles import sinusoid

#: roughness lines [Hz] run together (linear contact: they superpose)
LINES = np.array([20.0, 63.0, 200.0, 630.0, 2000.0])
#: the steady window [s] the amplitudes are read over (five periods of 20 Hz)
WINDOW = 0.25
FS = 20e3
#: the vector fits of the tests' tracks, kept for the other tests of this process that fit
#: the same receptances (vector_fit.remembered: the same poles bit for bit; the metro
#: slab track's 60-pole fits at 2 m/s here and at 70 km/h in test_time_domain_moving_wheels,
#: the two-layer track's and the ballasted sleepers' for other wheels or speeds)
FITS: dict = {}


def _scenario(name, model, duration="0.6 s", speed=None):
    schema = pytest.importorskip("app.schema")
    doc = json.loads((SCENARIOS / f"{name}.json").read_text())
    if speed is not None:
        doc["speed"] = speed
    doc["analysis"]["damping"] = {"model": model}
    doc["analysis"]["time_domain"] = {"enabled": True, "duration": duration,
                                      "sample_rate": "20 kHz", "contact": "linear"}  # fmt: skip
    doc["analysis"]["frequency"] = {"min": "10 Hz", "max": "2500 Hz", "step": "2 Hz"}
    doc.pop("ground", None)  # the rigid-base track (no track.foundation)
    return schema.solver_scenario(schema.validate(doc).to_si())


def _vehicle(sc):
    from solver.vehicle import build_vehicle

    if sc.vehicle.model == "half_car":
        return build_vehicle(sc.vehicle)  # 0, 2.5, 15.7, 18.2 m
    return _Masses([0.0, 2.5, 12.0, 14.5])  # two bogies of 600 kg wheelsets, 75 kN


def _amplitudes(force, fs, lines, window):
    """Complex amplitudes (``exp(+i w t)``) of ``lines`` [Hz] in the last ``window`` [s]
    of ``force``, by one least-squares fit with a quadratic trend (the slow transient of
    the vehicle's body modes)."""
    t = np.arange(force.size) / fs
    sel = t >= t[-1] - window
    tc = t[sel] - t[sel].mean()
    cols = [np.ones(tc.size), tc, tc**2]
    for f in lines:
        cols += [np.cos(2 * np.pi * f * t[sel]), np.sin(2 * np.pi * f * t[sel])]
    c = np.linalg.lstsq(np.column_stack(cols), force[sel], rcond=None)[0]
    return c[3::2] - 1j * c[4::2]


def _frequency_domain(sc, track, vehicle, x0, amp, lines=None):
    """The forces [N] (n_lines, nw) of railvib's frequency domain for the ``lines`` [Hz]
    (default :data:`LINES`): the track in the moving frame, the vehicle the time domain
    steps (its equivalent viscous damping), the linearised contact springs."""
    from solver.track.moving import moving_matrix

    lines = LINES if lines is None else np.asarray(lines, dtype=float)
    offsets = np.asarray(vehicle.wheel_offsets, dtype=float)
    a_t, _ = moving_matrix(track, lines, offsets, sc.speed)
    return coupled_forces(sc, vehicle, a_t, x0, amp, lines)


def coupled_forces(sc, vehicle, a_t, x0, amp, lines):
    """The wheels' forces [N] (n_lines, nw) solving ``(A_track + A_wheel + A_contact) P =
    r`` at each of ``lines`` [Hz] (e.g. Nielsen & Igeland 1995): ``a_t`` (n_lines, nw, nw)
    [m/N] the track's receptance matrix, the vehicle's receptances at its contact degrees
    of freedom (its loss factors as the equivalent viscous damping the time domain
    steps), the linearised Hertz springs, ``r`` the roughness ``amp`` [m] of each line at
    the wheels' first positions ``x0`` [m] (``exp(+i w t)``)."""
    from solver.time_domain.vehicle_step import equivalent_viscous

    m = vehicle.matrices()
    c = np.asarray(m.damping, dtype=float)
    if np.any(np.asarray(m.loss_stiffness) != 0.0):
        c = c + equivalent_viscous(m.mass, m.stiffness, m.loss_stiffness)[0]
    dofs = np.asarray(m.contact_dofs)
    p0 = np.asarray(vehicle.static_loads, dtype=float)
    a_c = np.diag(1.0 / linear_contact_stiffness(scenario_hertz_constant(sc), p0))
    out = []
    for k, f0 in enumerate(lines):
        w = 2 * np.pi * f0
        a_w = np.linalg.inv(m.stiffness + 1j * w * c - w**2 * m.mass)[np.ix_(dofs, dofs)]
        r = amp * np.exp(2j * np.pi * x0 * f0 / sc.speed)
        out.append(np.linalg.solve(a_t[k] + a_w + a_c, r))
    return np.array(out)


@pytest.fixture(scope="module")
def causal_four():
    """The metro half car (wheels at 0, 2.5, 15.7, 18.2 m) on the slab track of
    ``metro_slab_steel_wheel`` (rail pads and slab support eta 0.1, rail 0.01, slab 0.02)
    with ``analysis.damping.model: causal``, 10 Hz-2.5 kHz, 20 kHz, linear contact, at
    2 m/s (see the test below for why), prepared once."""
    from solver.chain import build_track

    name, model = "metro_slab_steel_wheel", "causal"
    sc = _scenario(name, model, speed="2 m/s")
    track, vehicle = build_track(sc), _vehicle(sc)
    with remembered(FITS):
        return name, sc, track, vehicle, prepare(sc, track, vehicle)


@pytest.mark.xdist_group("metro_slab_causal_fits")  # FITS: with the half car at speed
def test_four_wheels_on_causal_damping_match_frequency_domain(causal_four):
    """Four wheels, linear contact, five roughness lines at once (20, 63, 200, 630 Hz and
    2 kHz, 10 nm): the steady forces of every wheel within 1 % of the frequency
    domain's, whose track is the moving-frame receptance (0.56 % worst measured; the
    stationary receptance is 3.8 % off at 630 Hz even at 2 m/s: the Doppler shift of the
    rail waves between wheels metres apart). At 2 m/s; the scenario's 70 km/h is
    tests/test_time_domain_moving_wheels.py's (its 3.6-4.7 % at 2 kHz there was the
    roughness read linearly interpolated by the wheels off the leading wheel's grid,
    not the kernels: simulate.excitation). On main the metro half car's four-wheel loop on causal
    damping grew to ~5e10 N (inverse-FFT transfers beside the fitted point kernels: not
    a passive multi-port)."""
    name, sc, track, vehicle, prep = causal_four
    amp = 1e-8
    lines = tuple(sinusoid(sc.speed / f, amp) for f in LINES)
    sc2 = dataclasses.replace(sc, excitation=dataclasses.replace(sc.excitation, roughness=lines))
    r, _ = excitation(sc2, prep.x, 0.0)
    rest = prep.problem.wheel_rest + prep.problem.roughness[:, 0] - r[:, 0]
    hist = run_fast(dataclasses.replace(prep.problem, roughness=r, wheel_rest=rest))
    got = np.array([_amplitudes(hist.force[i], FS, LINES, WINDOW)
                    for i in range(hist.force.shape[0])]).T  # fmt: skip
    want = _frequency_domain(sc, track, vehicle, prep.x[:, 0], amp)
    np.testing.assert_array_less(np.abs(got / want - 1.0), 0.01)
    # the fit of a causal receptance meets the frequency-wise bound and says so where the
    # user reads it (summary time_domain.fit_local_error, simulate._summary)
    from solver.time_domain.simulate import LOCAL_TOLERANCE, _summary

    assert prep.fit.local_tolerance == LOCAL_TOLERANCE
    summary = _summary(prep, hist, hist.force + prep.problem.static_loads[:, None])
    assert 0.0 < summary["time_domain.fit_local_error"] <= LOCAL_TOLERANCE


@pytest.mark.xdist_group("metro_slab_causal_fits")  # FITS: with the half car at speed
def test_four_wheel_kernels_are_passive_on_a_dense_grid(causal_four):
    """The four-wheel kernels the loop runs on: on an FFT grid of odd length (at least 6
    points per ``pi / L``, none of them on the enforcement's power-of-two grid but 0)
    from the analysis band's lowest frequency to the Nyquist frequency, the least
    eigenvalue of the Hermitian part of the admittance ``Y = i sin(w dt) H`` at least
    ``-TOLERANCE`` (1e-6) of the point receptance's peak (positive semi-definite; below
    the band the moving frame's quasi-static non-reciprocity is left); and the free
    decay of
    force pulses of every sign pattern: the trapezoidal work done on the track never
    negative, the response decayed at the end (stable poles)."""
    from solver.time_domain import passivity as pv
    from tests.test_time_domain_passivity import _free_decay_work

    name, sc, track, vehicle, prep = causal_four
    taps = prep.problem.taps
    peak = float(np.max(np.abs(prep.fit.exact[prep.fit.in_band])))
    n_odd = 12 * taps.shape[-1] + 1
    h = np.moveaxis(np.fft.rfft(taps[:, :, 0], n=n_odd, axis=-1), -1, 0)  # H(2 pi k / n)
    theta = 2 * np.pi * np.arange(h.shape[0]) / n_odd
    y = 1j * np.sin(theta)[:, None, None] * h
    mu = np.linalg.eigvalsh(0.5 * (y + np.conj(np.swapaxes(y, 1, 2))))[:, 0]
    band = theta / (2 * np.pi / FS) >= prep.fit.band[0]
    assert mu[band].min() >= -pv.TOLERANCE * peak
    assert prep.passivity is not None and prep.passivity.passive
    for signs in ([1, 1, 1, 1], [1, -1, 1, -1], [1, 1, -1, -1], [1, -1, -1, 1]):
        work = _free_decay_work(taps[:, :, 0], signs, n_extra=2000)
        assert work.min() >= -1e-9 * np.abs(work).max()


def test_several_wheels_on_a_hysteretic_track_run_on_its_causal_fit():
    """The metro half car on its hysteretic slab track (the scenario's own loss factors):
    main refused it (UnsupportedModel); it now runs on the causal fit of the whole
    kernel matrix, made passive, as one wheel does: ``time_domain.fit_max_error``
    reported, a warning above 1 % naming the cause (hysteretic damping is not causal,
    Bode) and the remedy (analysis.damping.model causal), the forces bounded (a dip of
    10 nm: at most 1e-3 of the static load) and passivity in the summary."""
    from solver.chain import build_track
    from solver.time_domain import simulate

    sc = _scenario("metro_slab_steel_wheel", "hysteretic", duration="0.2 s", speed="2 m/s")
    track, vehicle = build_track(sc), _vehicle(sc)
    lines = (sinusoid(sc.speed / 200.0, 1e-8),)
    sc = dataclasses.replace(sc, excitation=dataclasses.replace(sc.excitation, roughness=lines))
    result = simulate(sc, track, vehicle)
    s = result.summary
    assert s["time_domain.passivity_violation"] <= 1e-6
    force = {x.name: x.values for x in result.series}["contact_force.time.wheel3"]
    p0 = vehicle.static_loads[2]
    assert np.max(np.abs(force - p0)) < 1e-3 * p0
    if s["time_domain.fit_max_error"] > 0.01:
        assert any("Bode" in w and "analysis.damping.model" in w for w in result.warnings)
    assert "time_domain.fit_local_error" not in s  # hysteretic: the bound against the peak


@pytest.mark.xdist_group("metro_slab_causal_fits")  # FITS: with the half car at speed
def test_a_matrix_the_enforcement_cannot_make_passive_is_refused(monkeypatch):
    """When the passivity enforcement does not reach a passive matrix (here: allowed no
    round) the time domain is refused with a clear error (a ModelInputError, which the
    chain records as the failed step ``time_domain`` keeping the frequency-domain
    results, solver.chain.STEP_FAILURES), never run on a matrix that could grow."""
    from solver.chain import STEP_FAILURES, build_track
    from solver.errors import ModelInputError
    from solver.time_domain import passivity as pv

    sc = _scenario("metro_slab_steel_wheel", "causal", duration="0.05 s", speed="2 m/s")
    monkeypatch.setattr(pv, "ITERATIONS", 0)
    with pytest.raises(ModelInputError, match="not passive") as err, remembered(FITS):
        prepare(sc, build_track(sc), _vehicle(sc))
    assert "frequency-domain results stand" in str(err.value)
    assert isinstance(err.value, STEP_FAILURES)
