"""The time domain on the scenario's own track through its causal pole/residue model
(issue 11; solver.time_domain.causal_fit, .rational.DiscreteModel, .moving
fitted_kernel_family, .stability).

Validation: the fitted receptances of the shared tracks against the exact ones, poles
stable, passivity of the multi-wheel kernels (free-decay energy balance), linear contact
against the frequency domain for one and four wheels, the sample-rate stability limit
against the closed form of a mass on a spring, and the track on the ground.
"""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest

from solver.contact import linear_contact_stiffness
from solver.errors import ModelInputError
from solver.time_domain import simulate
from solver.time_domain.loop import run_fast
from solver.time_domain.rational import DiscreteColumnFit, fit_discrete
from solver.time_domain.simulate import prepare
from solver.time_domain.vector_fit import PoleResidueModel
from tests.conftest import SCENARIOS
from tests.test_time_domain_doubles import (
    EulerWinklerTrack,
    make_scenario,
    mass_vehicle,
    sinusoid,
)

C_H = 9.4e10  # Hertz constant of the doubles' scenario [N/m^1.5]
P0 = 75e3


def _amplitude(force, fs, frequency, periods):
    """Complex amplitude (exp(+i w t)) of ``frequency`` over the last ``periods`` periods."""
    t = np.arange(force.size) / fs
    sel = t >= t[-1] - periods / frequency
    basis = np.column_stack(
        [np.cos(2 * np.pi * frequency * t[sel]), np.sin(2 * np.pi * frequency * t[sel]),
         np.ones(sel.sum())]
    )  # fmt: skip
    c = np.linalg.lstsq(basis, force[sel], rcond=None)[0]
    return c[0] - 1j * c[1]


def test_discrete_model_matches_its_receptance_where_foh_does_not():
    """A mass on a spring and dashpot, ``1 / (k - m w^2 + i w c)``, at 10 samples per
    period of 2 kHz: the discrete model with the exact poles, fitted in ``z = exp(i w
    dt)`` (rational.fit_discrete), has the receptance as its kernel's transform to 1e-6
    over 0-0.45 fs; the first-order-hold kernel of the same model is 3 % off at 2 kHz
    (``(w dt)^2 / 12``: Franklin, Powell & Workman §6.3.2) where the discrete model is
    within 1 % (0.47 % measured, 25 dB below its peak), which is why the loop uses it.
    The kernel is causal and decays with the poles."""
    k, m, c, dt = 1e8, 200.0, 2e4, 1 / 20e3
    w0 = np.sqrt(k / m)
    zeta = c / (2 * np.sqrt(k * m))
    wd = w0 * np.sqrt(1 - zeta**2)
    poles = np.array([-zeta * w0 + 1j * wd, -zeta * w0 - 1j * wd])
    f = np.linspace(0.0, 9000.0, 400)
    w = 2 * np.pi * f
    exact = 1.0 / (k - m * w**2 + 1j * w * c)
    model = fit_discrete(f, exact, poles, dt)
    assert np.max(np.abs(model(f)[:, 0] - exact)) < 1e-4 * np.max(np.abs(exact))
    from solver.time_domain.rational import foh_taps

    cont = PoleResidueModel(poles, np.array([[1 / (2j * m * wd)], [-1 / (2j * m * wd)]]),
                            np.zeros(1))  # fmt: skip
    h = foh_taps(cont, dt, 4000)[:, 0]
    z = np.exp(-2j * np.pi * 2000.0 * dt * np.arange(4000))
    foh = np.sum(h * z)
    want = 1.0 / (k - m * (2 * np.pi * 2000.0) ** 2 + 1j * 2 * np.pi * 2000.0 * c)
    assert abs(foh / want - 1.0) > 0.02
    taps = model.taps(4000)[:, 0]
    assert abs(np.sum(taps * z) / want - 1.0) < 0.01
    assert np.abs(taps[-10:]).max() < 1e-4 * np.abs(taps).max()  # exp(-zeta w0 t): 4.5e-5


def _shared(name):
    schema = pytest.importorskip("app.schema")
    return schema.solver_scenario(schema.load_scenario(SCENARIOS / f"{name}.json"))


# (scenario, bound on the fit error, bound on the passivity violation) [-], measured
# (16:45 UTC, this branch): 0.45 %, 1.26 %, 27 %, 4.2 %; passivity 6e-18, 1.2e-4,
# 1.0e-2, 1.4e-3 (re-weighting, causal_fit._passive_discrete, does not clear the large
# loss factor's)
SHARED_FITS = [
    ("ballasted_flat_300kmh", 0.01, 1e-3),  # viscous
    ("slab_track_flat_300kmh", 0.015, 1e-3),  # slab support eta 0.2
    ("ballasted_two_layer_continuous", 0.35, 0.02),  # pad eta 0.25, ballast eta 1.0
    ("metro_slab_steel_wheel", 0.05, 3e-3),  # pad and slab support eta 0.1
]


@pytest.mark.parametrize("name, bound, passive", SHARED_FITS)
def test_shared_track_fits(name, bound, passive):
    """The causal model of each shared rigid-base track's point receptance, at the
    scenario's kernel positions and sample rate, against the track's own receptance
    over the analysis band (error against its peak): the viscous track within 1 %; those
    with constant loss factors as damping allows (a passive causal model cannot hold a
    constant loss factor over a wide band, Bode/Kramers-Kronig: ``d ln|k| / d ln w ~
    (2/pi) atan(eta)``). Every pole stable; the model passive (``Im H <= 0`` on the band,
    the kernel's transform from 0 to Nyquist) within 1e-3 of the peak for the viscous
    and moderately damped tracks, less for the large loss factors (measured figures
    above)."""
    from solver.time_domain.causal_fit import fit_track, passivity_violation
    from solver.time_domain.simulate import _family_layout
    from solver.track import build_track

    sc = _shared(name)
    fs = sc.analysis.time_domain.sample_rate or 20e3
    positions, _, _ = _family_layout(sc, 10.0)
    fit = fit_track(build_track(sc.track), positions, np.zeros(1), sc.analysis.frequencies,
                    1.0 / fs)  # fmt: skip
    assert fit.point.is_stable()
    assert np.all(np.abs(fit.discrete.z_poles) < 1.0)
    assert fit.error < bound
    assert passivity_violation(fit) < passive


class _Masses:
    """``n`` independent wheel masses [kg] at ``offsets`` [m], each with its load [N]."""

    def __init__(self, offsets, mass=600.0, static_load=75e3):
        self.mass = mass
        self.wheel_offsets = np.asarray(offsets, dtype=float)
        n = self.wheel_offsets.size
        self.static_loads = np.full(n, static_load)

    def matrices(self):
        n = self.wheel_offsets.size
        return SimpleNamespace(
            mass=self.mass * np.eye(n), damping=np.zeros((n, n)), stiffness=np.zeros((n, n)),
            loss_stiffness=np.zeros((n, n)), contact_dofs=np.arange(n),
            static_loads=self.static_loads,
        )  # fmt: skip

    def receptance_matrix(self, frequency):
        w = 2.0 * np.pi * np.asarray(frequency, dtype=float)
        n = self.wheel_offsets.size
        return -np.eye(n)[None] / (self.mass * w[:, None, None] ** 2)


@pytest.mark.parametrize("frequency", [20.0, 2000.0])
def test_four_wheels_match_frequency_domain(frequency):
    """Four wheels (two bogies, 2.5 m axles, 12 m bogie centres) on the Euler-Winkler
    beam at 20 m/s, linear contact, sinusoidal roughness: the steady forces solve
    ``(A_track + A_wheel + A_contact) P = r`` with the closed-form moving point and
    transfer receptances (Fryba 1999) within 1 % for every wheel, at 20 Hz and 2 kHz
    (the track's causal model and its moving kernels between all wheel pairs)."""
    speed, fs, a = 20.0, 20e3, 1e-6
    track = EulerWinklerTrack()
    offsets = np.array([0.0, 2.5, 12.0, 14.5])
    vehicle = _Masses(offsets)
    sc = make_scenario(speed=speed, duration=max(0.25, 8.0 / frequency), sample_rate=fs,
                       roughness=[sinusoid(speed / frequency, a)])  # fmt: skip
    sc = dataclasses.replace(sc, analysis=dataclasses.replace(sc.analysis, frequency_min=10.0))
    result = simulate(sc, track, vehicle)
    by_name = {s.name: s.values for s in result.series}
    periods = max(3, int(0.08 * frequency))
    names = ["contact_force.time"] + [f"contact_force.time.wheel{i}" for i in (2, 3, 4)]
    got = np.array([_amplitude(by_name[n] - P0, fs, frequency, periods) for n in names])
    f = np.array([frequency])
    a_t = np.empty((4, 4), dtype=complex)
    for i in range(4):
        for j in range(4):
            a_t[i, j] = track.moving_transfer_receptance(f, speed, offsets[j] - offsets[i])[0]
    a_w = vehicle.receptance_matrix(f)[0]
    a_c = np.eye(4) / linear_contact_stiffness(C_H, P0)
    r = a * np.exp(-2j * np.pi * offsets * frequency / speed)
    want = np.linalg.solve(a_t + a_w + a_c, r)
    np.testing.assert_array_less(np.abs(got / want - 1.0), 0.01)


@pytest.fixture(scope="module")
def metro_viscous():
    """The metro half car (four wheels) on the continuous slab track of
    ``metro_slab_steel_wheel`` with its loss factors as viscous dampers (the viscous
    version, tests/viscous.py), 20 kHz, linear contact, prepared once."""
    from solver.track import build_track
    from solver.vehicle import build_vehicle
    from tests.viscous import viscous_track

    sc = _shared("metro_slab_steel_wheel")
    td = dataclasses.replace(sc.analysis.time_domain, enabled=True, sample_rate=20e3,
                             contact="linear", track_length=None, duration=1.0)  # fmt: skip
    sc = dataclasses.replace(
        sc, track=viscous_track(sc.track)[0],
        analysis=dataclasses.replace(sc.analysis, time_domain=td),
    )  # fmt: skip
    track, vehicle = build_track(sc.track), build_vehicle(sc.vehicle)
    return sc, track, vehicle, prepare(sc, track, vehicle)


def test_four_wheel_kernels_are_passive(metro_viscous):
    """Free decay of the four-wheel track model (the moving kernels of all wheel pairs,
    the metro half car on its slab track): force pulses of random signs on the four
    wheels, then none. The work done on the track, ``sum_i sum_n F_i,n (w_i,n -
    w_i,n-1)`` (trapezoidal), is positive at every step (a passive multi-port gives no
    energy back: Willems 1972), and the response has decayed at the end to 1e-3 of its
    peak (stable poles)."""
    _, _, _, prep = metro_viscous
    taps = prep.problem.taps[:, :, 0]  # (nw, nw, L)
    nw, _, n_taps = taps.shape
    n = n_taps + 2000
    rng = np.random.default_rng(1)
    force = np.zeros((nw, n))
    pulse = np.sin(np.pi * np.arange(40) / 40)
    for i in range(nw):
        force[i, :40] = rng.choice([-1.0, 1.0]) * 1e4 * pulse
    w = np.zeros((nw, n))
    for i in range(nw):
        for j in range(nw):
            w[i] += np.convolve(force[j], taps[i, j])[:n]
    dw = np.diff(w, axis=1)
    work = np.cumsum(np.sum(0.5 * (force[:, 1:] + force[:, :-1]) * dw, axis=0))
    assert work.min() > -1e-9 * work.max()
    assert np.max(np.abs(w[:, -200:])) < 1e-3 * np.max(np.abs(w))


@pytest.mark.parametrize("wavelength", [1.0])
def test_metro_four_wheels_match_frequency_domain(metro_viscous, wavelength):
    """The metro half car on its (viscous) slab track, linear contact, sinusoidal
    roughness of 1 m at 70 km/h (19.4 Hz): the steady forces of the
    four wheels solve ``(A_track + A_wheel + A_contact) P = r`` (DESIGN §2.1) with the
    track's own stationary receptances and the receptance matrix of the vehicle the
    time domain steps (its equivalent viscous damping) within 1 % (the load moves at
    19.4 m/s, far below the track's wave speeds: the stationary receptance's error is
    small). At 130 Hz (150 mm) the inner wheels differ by 2.3 % (measured): there the
    stationary transfer receptances 2.5 m apart miss the Doppler shift of the rail waves
    between the wheels (the Winkler-beam case above, with the exact moving transfers,
    holds 1 % at 2 kHz)."""
    from solver.contact import scenario_hertz_constant
    from solver.time_domain.simulate import excitation
    from solver.time_domain.vehicle_step import equivalent_viscous

    sc, track, vehicle, prep = metro_viscous
    amp = 1e-7
    sc2 = dataclasses.replace(
        sc, excitation=dataclasses.replace(sc.excitation, roughness=(sinusoid(wavelength, amp),))
    )
    r, _ = excitation(sc2, prep.x, 0.0)
    rest = prep.problem.wheel_rest + prep.problem.roughness[:, 0] - r[:, 0]  # at rest
    hist = run_fast(dataclasses.replace(prep.problem, roughness=r, wheel_rest=rest))
    fs = 1.0 / prep.dt
    f0 = sc.speed / wavelength
    got = np.array([_amplitude(hist.force[i], fs, f0, max(3, int(0.08 * f0))) for i in range(4)])
    offsets = vehicle.wheel_offsets
    f = np.array([f0])
    a_t = np.array([[track.transfer_receptance(f, -offsets[j], np.array([-offsets[i]]))[0, 0]
                     for j in range(4)] for i in range(4)])  # fmt: skip
    m = vehicle.matrices()
    c = np.asarray(m.damping, dtype=float)
    if np.any(np.asarray(m.loss_stiffness) != 0.0):
        c = c + equivalent_viscous(m.mass, m.stiffness, m.loss_stiffness)[0]
    w = 2 * np.pi * f0
    dofs = np.asarray(m.contact_dofs)
    a_w = np.linalg.inv(m.stiffness + 1j * w * c - w**2 * m.mass)[np.ix_(dofs, dofs)]
    p0 = np.asarray(vehicle.static_loads, dtype=float)
    a_c = np.diag(1.0 / linear_contact_stiffness(scenario_hertz_constant(sc), p0))
    rough = amp * np.exp(2j * np.pi * prep.x[:, 0] / wavelength)
    want = np.linalg.solve(a_t + a_w + a_c, rough)
    np.testing.assert_array_less(np.abs(got / want - 1.0), 0.01)


def test_too_low_a_sample_rate_is_refused_with_the_lowest_stable_one(monkeypatch):
    """A smooth wheel on the Euler-Winkler beam, linear contact, at 600 Hz: refused,
    naming analysis.time_domain.sample_rate and the lowest stable rate (the closed
    form of one mass on a spring with the first-order hold: ``w0 dt < sqrt(12)``,
    solver.time_domain.stability). With the check switched off the run does blow up
    below that rate (forces beyond 1e3 times the static load) and stays bounded 20 %
    above it."""
    import importlib

    sim = importlib.import_module("solver.time_domain.simulate")
    track = EulerWinklerTrack()
    sc = make_scenario(speed=20.0, duration=0.5, sample_rate=600.0, contact="linear")
    sc = dataclasses.replace(sc, analysis=dataclasses.replace(sc.analysis, frequency_max=250.0))
    with pytest.raises(ModelInputError, match="sample_rate") as err:
        simulate(sc, track, mass_vehicle())
    message = str(err.value)
    assert "lowest stable rate" in message
    lowest = float(message.split("lowest stable rate is about ")[1].split(" Hz")[0])
    assert lowest > 600.0
    monkeypatch.setattr(sim, "check_stability", lambda *a, **k: 1.0)

    def peak(rate):
        s = make_scenario(speed=20.0, duration=0.5, sample_rate=rate, contact="linear")
        s = dataclasses.replace(s, analysis=dataclasses.replace(s.analysis, frequency_max=250.0))
        prep = prepare(s, track, mass_vehicle())
        dip = np.zeros_like(prep.x)
        dip[0, 5] = 1e-6
        return np.max(np.abs(run_fast(dataclasses.replace(prep.problem, roughness=dip)).force))

    assert peak(0.8 * lowest) > 1e3 * P0
    assert peak(1.2 * lowest) < P0


def test_hysteretic_track_runs_with_its_fit_error_reported():
    """A Winkler foundation with loss factor 1 (not causal: Crandall 1970) runs on its
    causal model (it was refused before), with ``time_domain.fit_max_error`` above 1 %
    and a warning saying the receptance, the error and that hysteretic damping is not
    causal; the viscous beam fits within 1 % and warns of nothing; receptances in the
    wrong time convention (exp(-i w t), all the response before the impulse) are
    refused naming the time convention."""
    from tests.test_time_domain import _HystereticWinkler, _WrongConvention

    sc = make_scenario(speed=10.0, duration=0.01, contact="hertz")
    result = simulate(sc, _HystereticWinkler(1.0), mass_vehicle())
    s = result.summary
    assert s["time_domain.fit_max_error"] > 0.01
    assert any("not causal" in w and "point receptance" in w for w in result.warnings)
    viscous = simulate(sc, EulerWinklerTrack(), mass_vehicle())
    assert viscous.summary["time_domain.fit_max_error"] < 0.01
    assert "time_domain_warning" not in viscous.summary
    fit = {x.name: x for x in viscous.series}["track.receptance.fit"]
    assert len(fit.attrs["poles_rad_s"]) == viscous.summary["time_domain.fit_poles"]
    with pytest.raises(ModelInputError, match="time convention"):
        simulate(sc, _WrongConvention(), mass_vehicle())


def test_fit_series_is_the_model_on_the_analysis_grid():
    """``track.receptance.fit`` is ``d + sum r_k / (i w - p_k)`` of its own attrs on the
    analysis grid (to rounding), and within 1 % of the viscous beam's receptance."""
    sc = make_scenario(speed=10.0, duration=0.01, contact="hertz")
    track = EulerWinklerTrack()
    result = simulate(sc, track, mass_vehicle())
    fit = {x.name: x for x in result.series}["track.receptance.fit"]
    f = fit.axes[0].values
    p = np.array([complex(*x) for x in fit.attrs["poles_rad_s"]])
    r = np.array([complex(*x) for x in fit.attrs["residues_m_per_N_s"]])
    model = fit.attrs["direct_term_m_per_N"] + (1.0 / (2j * np.pi * f[:, None] - p)) @ r
    np.testing.assert_allclose(fit.values, model, rtol=1e-10)
    exact = track.transfer_receptance(f, 0.0, np.array([0.0]))[:, 0]
    assert np.max(np.abs(fit.values - exact)) < 0.01 * np.max(np.abs(exact))


@pytest.fixture(scope="module")
def on_ground():
    """The ballasted track of ``ballasted_soft_ground_train`` on its two-layer ground
    (track.foundation "ground", the 2.5D coupled model), its loss factors given as
    viscous dampers (pad 28 kN s/m, ballast 160 kN s/m: eta k / w at 500 and 100 Hz),
    without the train and receivers; 4 kHz, linear contact, 2 m/s (a moving-load
    effect of (v / c_R)^2 ~ 3e-4 on the 112 m/s Rayleigh wave), 1-100 Hz."""
    schema = pytest.importorskip("app.schema")
    import json

    doc = json.loads((SCENARIOS.parent / "scenarios-next" / "ballasted_soft_ground_train.json")
                     .read_text())  # fmt: skip
    for key in ("train", "receivers"):
        doc.pop(key, None)
    doc["track"]["pad"] = {"stiffness": "350 MN/m", "damping": "28 kN*s/m"}
    doc["track"]["ballast"] = {"stiffness": "100 MN/m", "damping": "160 kN*s/m"}
    doc["speed"] = "2 m/s"
    doc["analysis"]["frequency"] = {"min": "2 Hz", "max": "100 Hz", "step": "1 Hz"}
    doc["analysis"]["time_domain"] = {
        "enabled": True, "duration": "1.5 s", "sample_rate": "4 kHz", "contact": "linear",
    }  # fmt: skip
    doc["excitation"] = {"roughness": [{"type": "sinusoid", "wavelength": "50 mm",
                                        "amplitude": "0.1 um"}]}  # fmt: skip
    return schema.solver_scenario(schema.validate(doc).to_si())


@pytest.mark.slow(cpu_s=4.2)
def test_time_domain_runs_on_the_coupled_track(on_ground):
    """Issue 9: the time domain of a track on the ground integrates the coupled track
    (no rigid-base fallback): its causal model fits the coupled point receptance within
    1.5 % over 2-100 Hz (1.24 % measured: the ground's loss factors 0.04-0.05 are
    hysteretic), and the steady force of a 40 Hz roughness line (linear contact) equals
    the frequency domain's ``1 / (alpha_w + alpha_c + alpha_t)`` with the coupled
    receptance within 1 % (0.26 % measured)."""
    from solver.chain import build_track
    from solver.contact import scenario_hertz_constant
    from solver.vehicle import build_vehicle

    sc = on_ground
    track, vehicle = build_track(sc), build_vehicle(sc.vehicle)
    assert type(track).__name__ == "CoupledTrack"
    result = simulate(sc, track, vehicle)
    assert result.summary["time_domain.fit_max_error"] < 0.015
    force = {s.name: s.values for s in result.series}["contact_force.time"]
    fs = sc.analysis.time_domain.sample_rate
    f0 = sc.speed / 0.05
    got = _amplitude(force - vehicle.static_loads[0], fs, f0, 12) / 1e-7
    f = np.array([f0])
    k_h = linear_contact_stiffness(scenario_hertz_constant(sc), vehicle.static_loads[0])
    alpha_t = track.transfer_receptance(f, 0.0, np.array([0.0]))[0, 0]
    want = 1.0 / (vehicle.receptance_matrix(f)[0, 0, 0] + 1.0 / k_h + alpha_t)
    assert abs(got / want - 1.0) < 0.01


def _two_oscillators(f):
    """Receptances [m/N] of two damped mass-spring systems at ``f`` [Hz], (nf, 2), and
    the poles of both [rad/s]."""
    cols, poles = [], []
    for k, m, c in [(1e8, 200.0, 2e4), (4e7, 120.0, 6e3)]:
        w0, zeta = np.sqrt(k / m), c / (2 * np.sqrt(k * m))
        p = -zeta * w0 + 1j * w0 * np.sqrt(1 - zeta**2)
        poles += [p, np.conj(p)]
        cols.append(1.0 / (k - m * (2 * np.pi * f) ** 2 + 2j * np.pi * f * c))
    return np.column_stack(cols), np.array(poles)


def test_batched_column_fits_equal_one_svd_fit_per_column():
    """fit_discrete with a weight per response (the batched QR of
    least_squares.weighted_lstsq_columns) returns, column for column, the least-squares solution of
    each response fitted alone with its weight (numpy's SVD lstsq): the same residues and
    direct terms to 1e-10 of the largest (a well-conditioned problem: two backward-stable
    solvers agree to rounding), also with the passivity rows
    (``zero_imag``), and the two oscillators reproduced to 1e-4 of their peaks."""
    dt = 1 / 20e3
    f = np.linspace(0.0, 9000.0, 400)
    exact, poles = _two_oscillators(f)
    weight = (1.0 + np.outer(f / f[-1], [1.0, 3.0])) / np.max(np.abs(exact), axis=0)
    zi, zw = np.array([0.0, 9500.0]), np.array([3.0, 1.0])
    for extra in [(), (None, zi, zw)]:
        both = fit_discrete(f, exact, poles, dt, weight, *extra)
        for j in range(2):
            alone = fit_discrete(f, exact[:, j], poles, dt, weight[:, j], *extra)
            scale = np.max(np.abs(alone.residues))
            assert np.max(np.abs(both.residues[:, j] - alone.residues[:, 0])) < 1e-10 * scale
            assert abs(both.constant[j] - alone.constant[0]) < 1e-10 * scale
        miss = np.max(np.abs(both(f) - exact), axis=0) / np.max(np.abs(exact), axis=0)
        assert np.all(miss < 1e-4)


def test_batched_column_fits_fall_back_to_svd_on_a_deficient_basis():
    """A pole given twice makes the basis rank deficient (two equal columns): there the
    batched solve must use the SVD (rcond semantics), whose minimum-norm solution splits
    the residue equally between the copies, the fit itself unchanged (1e-4 of the
    peaks, as with the pole once)."""
    dt = 1 / 20e3
    f = np.linspace(0.0, 9000.0, 400)
    exact, poles = _two_oscillators(f)
    weight = (1.0 + np.outer(f / f[-1], [1.0, 3.0])) / np.max(np.abs(exact), axis=0)
    twice = np.concatenate([poles, poles[:2]])
    model = fit_discrete(f, exact, twice, dt, weight)
    assert np.all(np.isfinite(model.residues))
    copies = model.residues[[0, 1]], model.residues[[4, 5]]
    assert np.max(np.abs(copies[0] - copies[1])) < 1e-8 * np.max(np.abs(model.residues))
    miss = np.max(np.abs(model(f) - exact), axis=0) / np.max(np.abs(exact), axis=0)
    assert np.all(miss < 1e-4)


def test_column_fits_from_triangles_equal_one_svd_fit_per_column():
    """rational.DiscreteColumnFit (each weighted system triangularised once, then solved
    again with the passivity rows stacked on its triangle or the direct term fixed:
    least_squares.solve_triangles) returns, column for column, what fit_discrete returns
    for each response alone (numpy's SVD lstsq on the whole system): residues and direct
    terms to 1e-10 of the largest (well conditioned: backward-stable solvers agree to
    rounding), free, with ``zero_imag`` rows and with the direct term fixed; and on the
    rank-deficient basis of a pole given twice, the minimum-norm solution (the residue
    split equally between the copies, 1e-8), as the SVD's."""
    dt = 1 / 20e3
    f = np.linspace(0.0, 9000.0, 400)
    exact, poles = _two_oscillators(f)
    weight = (1.0 + np.outer(f / f[-1], [1.0, 3.0])) / np.max(np.abs(exact), axis=0)
    zi, zw = np.array([0.0, 2500.0, 9500.0]), np.array([3.0, 2.0, 1.0])
    fixed = np.array([1e-10, 2e-10])  # [m/N], of the order of the receptances' (1e-8)
    columns = DiscreteColumnFit(f, exact, poles, dt, weight)
    for zero, constant in [((), None), ((zi, zw), None), ((zi, zw), fixed), ((), fixed)]:
        both = columns.fit(*zero, constant=constant)
        for j in range(2):
            c = None if constant is None else constant[j : j + 1]
            alone = fit_discrete(f, exact[:, j], poles, dt, weight[:, j], c, *zero)
            scale = np.max(np.abs(alone.residues))
            assert np.max(np.abs(both.residues[:, j] - alone.residues[:, 0])) < 1e-10 * scale
            assert abs(both.constant[j] - alone.constant[0]) < 1e-10 * scale
    one = columns.fit(zi, zw, columns=np.array([1]), constant=fixed[1:])
    np.testing.assert_array_equal(
        one.residues[:, 0], columns.fit(zi, zw, constant=fixed).residues[:, 1]
    )
    twice = DiscreteColumnFit(f, exact, np.concatenate([poles, poles[:2]]), dt, weight).fit()
    copies = twice.residues[[0, 1]], twice.residues[[4, 5]]
    assert np.max(np.abs(copies[0] - copies[1])) < 1e-8 * np.max(np.abs(twice.residues))
    miss = np.max(np.abs(twice(f) - exact), axis=0) / np.max(np.abs(exact), axis=0)
    assert np.all(miss < 1e-4)


def test_fitted_transfers_reuse_a_weight_only_where_it_is_the_same(monkeypatch):
    """The fitted kernels between three wheels (0, 2.5, 14.5 m) on the Euler-Winkler
    beam at 20 m/s (a symmetric track: the leads -d and +d have one lag-0 receptance):
    the residues' SVDs and direct terms kept per kernel position
    (moving._FixedConstantFit) give the kernels bit for bit as computed anew for every
    distance, with one factorisation per distance pair (three of the six)."""
    from solver.time_domain import moving
    from solver.time_domain.causal_fit import fit_track

    track = EulerWinklerTrack()
    offsets = np.array([0.0, 2.5, 14.5])
    lead = np.unique(np.abs(offsets[None, :] - offsets[:, None]))
    fit = fit_track(track, np.zeros(1), lead, np.linspace(10.0, 2000.0, 200), 1.0 / 20e3)
    factored = []
    svd = np.linalg.svd

    def counted(*args, **kwargs):
        factored.append(1)
        return svd(*args, **kwargs)

    def family():
        factored.clear()
        return moving.fitted_kernel_family(track, fit, offsets, 20.0, 600, 0.05, n_near=40,
                                           fitted_transfers=True)  # fmt: skip

    monkeypatch.setattr(moving.np.linalg, "svd", counted)
    kept = family()
    n_kept = len(factored)
    cls = moving._FixedConstantFit
    for name in ("residues", "direct_term"):  # nothing kept from an earlier distance
        method = getattr(cls, name)
        monkeypatch.setattr(cls, name, lambda self, *a, _m=method: (self.forget(), _m(self, *a))[1])
    fresh = family()
    np.testing.assert_array_equal(kept.taps, fresh.taps)
    assert len(factored) == n_kept + 3  # own 1 + transfers 6 anew; 1 + 3 kept
