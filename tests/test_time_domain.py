"""Time-domain wheel/rail interaction against closed forms, limits and its own reference.

All on the closed-form doubles of ``test_time_domain_doubles`` (an Euler beam on a
viscoelastic Winkler foundation, a rail on discrete spring-dampers, lumped vehicles).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from solver.contact import linear_contact_stiffness, static_compression
from solver.time_domain import simulate
from solver.time_domain.causal_fit import static_target
from solver.time_domain.loop import run_direct, run_fast, run_fast_python
from solver.time_domain.simulate import excitation, phase_weights, prepare
from solver.time_domain.vector_fit import remembered
from tests.test_time_domain_doubles import (
    EI,
    MASS,
    BogieVehicle,
    DiscreteSpringTrack,
    EulerWinklerTrack,
    GradedTrack,
    TwoMassVehicle,
    flat,
    make_scenario,
    mass_vehicle,
    quarter_bogie_vehicle,
    sinusoid,
)

C_H = 9.4e10  # Hertz constant of the doubles' scenario [N/m^1.5]
P0 = 75e3  # static load of the mass double [N]

#: the vector fits of the module's runs (vector_fit.remembered), for its later runs that
#: fit the same receptances (the same poles bit for bit: the Winkler beam's at 20 kHz,
#: fitted by the linear-contact, moving-load, static, Hertz, loss-of-contact and
#: two-wheel runs); with the module fixture ``discrete_run`` (7.7 s of CPU to
#: prepare), the module's tests run in one xdist worker (each worker that ran one of
#: them prepared or fitted again)
FITS: dict = {}
pytestmark = pytest.mark.xdist_group("test_time_domain")


@pytest.fixture(autouse=True)
def _remembered_fits():
    with remembered(FITS):
        yield


def _fit(force, fs, frequency, periods):
    """Complex amplitude (exp(+i w t)) of ``frequency`` over the last ``periods`` periods."""
    t = np.arange(force.size) / fs
    sel = t >= t[-1] - periods / frequency
    basis = np.column_stack(
        [np.cos(2 * np.pi * frequency * t[sel]), np.sin(2 * np.pi * frequency * t[sel])]
    )
    basis = np.column_stack([basis, np.ones(sel.sum())])
    c = np.linalg.lstsq(basis, force[sel], rcond=None)[0]
    return c[0] - 1j * c[1]


@pytest.mark.parametrize("frequency", [30.0, 100.0, 300.0, 1000.0, 2000.0])
def test_linear_contact_matches_frequency_domain(frequency):
    """Linear contact, 1 um sinusoidal roughness: the steady-state force per roughness
    equals ``1 / (alpha_w + alpha_c + alpha_t)`` (CONTRACT §1; Thompson, Railway noise
    and vibration, 2009, eq. 5.8) in amplitude and phase within 1 %, 30 Hz - 2 kHz
    (the band of the model). ``alpha_t`` is the closed-form receptance of the Euler
    beam on a Winkler foundation in the frame of the wheel moving at 20 m/s (Fryba 1999),
    ``alpha_w`` the wheel mass. 1 % at 20 kHz sampling: the causal discrete Green's
    function and the first-order-hold vehicle err by O((w dt)^2) (0.5 % measured at
    2 kHz, 0.05 % at 50 kHz sampling)."""
    speed, fs = 20.0, 20e3
    track, vehicle = EulerWinklerTrack(), mass_vehicle()
    sc = make_scenario(
        speed=speed, duration=0.25, sample_rate=fs, roughness=[sinusoid(speed / frequency, 1e-6)]
    )
    result = simulate(sc, track, vehicle)
    force = result.series[0].values - P0
    got = _fit(force, fs, frequency, periods=max(3, int(0.08 * frequency)))
    alpha_w = vehicle.receptance_matrix(np.array([frequency]))[0, 0, 0]
    alpha_c = 1.0 / linear_contact_stiffness(C_H, P0)
    alpha_t = track.moving_receptance(np.array([frequency]), speed)[0]
    want = 1e-6 / (alpha_w + alpha_c + alpha_t)
    assert abs(got / want - 1.0) < 0.01


@pytest.mark.parametrize("fraction", [0.0, 0.2, 0.4, 0.6, 0.7])
def test_moving_constant_load_deflection(fraction):
    """A constant load moving on an Euler beam on a viscoelastic Winkler foundation: the
    steady deflection under the load equals the closed-form moving-load solution
    (Fryba 1999, ch. 6; Mathews 1958: residues of ``EI k^4 - m v^2 k^2 - i c v k + k_f``)
    up to 0.7 of the critical speed, within 1 % (measured: 3e-7; the moving Green's
    function is interpolated in distance on a grid of 16 points per shortest wave)."""
    track = EulerWinklerTrack()
    speed = fraction * track.critical_speed()
    sc = make_scenario(speed=speed, duration=0.01, sample_rate=20e3, contact="hertz")
    result = simulate(sc, track, mass_vehicle())
    rail = result.series[2].values
    want = P0 * track.moving_receptance(np.array([0.0]), speed)[0].real
    assert abs(rail[-1] / want - 1.0) < 0.01
    # the run starts in equilibrium: nothing moves
    assert np.ptp(result.series[0].values) < 1e-9 * P0


def test_static_equilibrium_deflection():
    """Standing wheel, Hertz contact: the wheel's deflection is the track's static
    deflection plus the Hertz approach ``(P0 / C_H)^(2/3)`` (Johnson, Contact mechanics,
    1985, eq. 4.23), and stays so (no start-up transient), to 1e-9 (rounding)."""
    track = EulerWinklerTrack()
    sc = make_scenario(speed=0.0, duration=0.01, sample_rate=20e3, contact="hertz")
    result = simulate(sc, track, quarter_bogie_vehicle(static_load=P0))
    wheel = result.series[1].values
    static = track.transfer_receptance(np.array([0.0]), 0.0, np.array([0.0]))[0, 0].real
    want = static * P0 + static_compression(C_H, P0)
    np.testing.assert_allclose(wheel, want, rtol=1e-9)
    np.testing.assert_allclose(result.series[0].values, P0, rtol=1e-9)


@pytest.mark.slow(cpu_s=0.3)
def test_static_equilibrium_on_discrete_supports():
    """Standing wheel midway between two sleepers (x = 0.3 m; the leading wheel starts at
    a sleeper, so the run starts 0.3 m on): the static deflection is the discrete track's
    static receptance there times the load, plus the Hertz approach, to 1e-9 (the static
    part is taken from the zero-frequency receptance explicitly), and it holds."""
    track = DiscreteSpringTrack(n_side=12)
    sc = make_scenario(speed=0.0, duration=0.005, contact="hertz", support="discrete", spacing=0.6)
    prep = prepare(sc, _Shifted(track, 0.3), mass_vehicle())
    hist = run_fast(prep.problem)
    # the rail's loss factor makes alpha(0) complex: the static compliance is that of
    # the real part of the dynamic stiffness (causal_fit.static_target)
    static = static_target(track.transfer_receptance(np.array([0.0]), 0.3, np.array([0.3])))
    static = float(static[0, 0].real)
    np.testing.assert_allclose(hist.wheel[0], static * P0 + static_compression(C_H, P0), rtol=1e-9)
    np.testing.assert_allclose(hist.force[0], 0.0, atol=1e-9 * P0)


class _Shifted:
    """A track seen from ``shift`` [m] along it (the run's x = 0 is the track's shift)."""

    def __init__(self, track, shift):
        self.track, self.shift = track, shift

    def transfer_receptance(self, frequency, x_load, x_response):
        return self.track.transfer_receptance(
            frequency, x_load + self.shift, np.asarray(x_response) + self.shift
        )


def test_hertz_small_amplitude_is_linear():
    """For a roughness small against the static compression (0.1 um vs 57 um) Hertz and
    linearised contact give the same dynamic force (DESIGN §2.5, the linearisation
    ``k_H = 1.5 C_H^(2/3) P0^(1/3)``), within 1 % of its amplitude (the next term is
    ``r / (4 delta0) ~ 0.05 %``)."""
    track = EulerWinklerTrack()
    runs = {}
    for contact in ("hertz", "linear"):
        sc = make_scenario(
            speed=20.0, duration=0.05, contact=contact, roughness=[sinusoid(0.1, 1e-7)]
        )
        runs[contact] = simulate(sc, track, mass_vehicle()).series[0].values - P0
    amplitude = np.max(np.abs(runs["linear"]))
    assert np.max(np.abs(runs["hertz"] - runs["linear"])) < 0.01 * amplitude


@pytest.fixture(scope="module")
def discrete_run():
    """A quarter bogie at 30 m/s on rail on discrete supports (0.6 m), prepared once.

    The kernels need the rail within a few metres of the first bay (the family is periodic
    over the bay), so 12 supports either side of x = 0 suffice."""
    track = DiscreteSpringTrack(n_side=12)
    sc = make_scenario(
        speed=30.0, duration=0.5, sample_rate=10e3, contact="hertz", support="discrete",
        spacing=0.6,
    )  # fmt: skip
    vehicle = quarter_bogie_vehicle(static_load=P0)
    return sc, track, vehicle, prepare(sc, track, vehicle)


@pytest.mark.slow(cpu_s=1.2)  # the fixture's CPU: the group's scheduling weight
def test_sleeper_passing_frequency_in_force(discrete_run):
    """A smooth wheel on discrete supports: the force spectrum shows the sleeper-passing
    frequency ``v / a`` = 50 Hz and its harmonic (parametric excitation; Grassie et al.
    1982, Nordborg 2002): its line stands 20 dB above the spectrum between the
    harmonics (the bay-averaged level of a smooth, uniform track would be zero)."""
    sc, _, _, prep = discrete_run
    force = run_fast(prep.problem).force[0]
    tail = force[force.size // 5 :]  # after the bogie's start-up settles
    spec = np.abs(np.fft.rfft((tail - tail.mean()) * np.hanning(tail.size)))
    freq = np.fft.rfftfreq(tail.size, prep.dt)
    f_sp = sc.speed / sc.track.sleeper_spacing
    for harmonic in (1, 2):
        line = spec[np.abs(freq - harmonic * f_sp) < 3.0].max()
        between = np.median(
            spec[(freq > (harmonic - 0.6) * f_sp) & (freq < (harmonic - 0.4) * f_sp)]
        )
        assert 20.0 * np.log10(line / between) > 20.0


def test_fast_loop_equals_direct_convolution(discrete_run):
    """The partitioned-FFT loop and the plain direct convolution (O(N L)) agree to 1e-6
    relative on a discretely supported track with a flat that makes the wheel lose
    contact (nonlinear branch exercised). Round-off of the FFT is ~1e-13."""
    sc, _, _, prep = discrete_run
    sc2 = dataclasses.replace(
        sc, excitation=dataclasses.replace(sc.excitation, wheel_flat=flat(2e-3, first_impact=3.0))
    )
    r, _ = excitation(sc2, prep.x, 0.0)
    problem = dataclasses.replace(prep.problem, roughness=r[:, :2500])
    problem = dataclasses.replace(
        problem,
        p1=problem.p1[:, :2500], p2=problem.p2[:, :2500], w1=problem.w1[:, :2500],
        w2=problem.w2[:, :2500], stat=problem.stat[:, :2500],
    )  # fmt: skip
    fast = run_fast(problem, block=128)
    direct = run_direct(problem)
    total = fast.force + P0
    assert total.min() == 0.0  # contact was lost
    assert np.max(np.abs(fast.force - direct.force)) < 1e-6 * np.max(np.abs(total))
    assert np.max(np.abs(fast.rail - direct.rail)) < 1e-6 * np.max(np.abs(direct.rail))


def test_compiled_blocks_equal_the_python_driven_loop(discrete_run):
    """The compiled block loop (its own FFTs, :mod:`solver.time_domain.block_fft`) and
    the same partitioned loop driven from Python with numpy's FFTs agree to round-off
    (1e-12 of the force; measured ~2e-15) on the discretely supported track, with a
    partial last block (2500 steps, blocks of 512 and of 128)."""
    _, _, _, prep = discrete_run
    n = 2500
    cut = {
        k: getattr(prep.problem, k)[:, :n] for k in ("p1", "p2", "w1", "w2", "stat", "roughness")
    }
    problem = dataclasses.replace(prep.problem, **cut)
    for block in (None, 128):
        fast = run_fast(problem, block=block)
        plain = run_fast_python(problem, block=block)
        scale = np.max(np.abs(plain.force + P0))
        assert np.max(np.abs(fast.force - plain.force)) < 1e-12 * scale
        assert np.max(np.abs(fast.rail - plain.rail)) < 1e-12 * np.max(np.abs(plain.rail))


def test_loss_of_contact_and_summary():
    """A 1 mm haversine dip at 20 m/s on the Winkler beam: the Hertz force drops to zero
    (loss of contact, ``F = 0`` for ``delta <= 0``: DESIGN §2.5) and then exceeds the
    static load at the impact; the summary says so, and the series follow CONTRACT §3."""
    sc = make_scenario(
        speed=20.0, duration=0.1, contact="hertz", flat=flat(1e-3, first_impact=0.5, length=0.05)
    )
    result = simulate(sc, EulerWinklerTrack(), mass_vehicle())
    s = result.summary
    assert s["loss_of_contact"] is True
    assert s["contact_force_min_N"] == 0.0
    assert s["dynamic_amplification_factor"] == pytest.approx(s["contact_force_max_N"] / P0)
    assert s["dynamic_amplification_factor"] > 1.5
    names = [x.name for x in result.series]
    for name in ("contact_force.time", "wheel.displacement.time", "rail.displacement.time"):
        assert name in names
    bands = result.series[names.index("contact_force.dynamic.third_octave")]
    assert bands.kind == "band_spectrum" and bands.reference == "1 N"


def test_moving_transfer_receptance_tends_to_stationary():
    """Check of the double: the moving transfer receptance at vanishing speed is the
    stationary transfer receptance at the same distance, either side (1e-8)."""
    track = EulerWinklerTrack()
    for lead in (1.8, -1.8):
        got = track.moving_transfer_receptance(np.array([80.0]), 1e-6, lead)
        want = track.transfer_receptance(np.array([80.0]), 0.0, np.array([lead]))[0]
        np.testing.assert_allclose(got, want, rtol=1e-8)


@pytest.mark.parametrize(
    "frequency, vehicle",
    [(60.0, "masses"), (250.0, "masses"), (800.0, "masses"), (12.0, "bogie"), (60.0, "bogie")],
)
def test_two_wheels_match_frequency_domain(frequency, vehicle):
    """Two wheels 1.8 m apart coupled through the track, linear contact, sinusoidal
    roughness: the steady forces solve ``(A_track + A_wheel + A_contact) P = r``
    (DESIGN §2.1, the resilient-wheel study's eq. 3) with the closed-form moving point
    and transfer receptances of the Winkler beam (Fryba 1999), within 1 % for both
    wheels (as the one-wheel case; the transfer terms, of track or vehicle, exceed 5 % of
    the point terms, so the coupling is exercised). Wheels either free masses or joined through
    primary suspensions to a bogie (the vehicle's own cross receptance, 38 % of its
    point receptance at 12 Hz)."""
    speed, fs, a = 20.0, 20e3, 1e-6
    track = EulerWinklerTrack()
    vehicle = TwoMassVehicle() if vehicle == "masses" else BogieVehicle()
    wavelength = speed / frequency
    sc = make_scenario(
        speed=speed,
        duration=max(0.25, 8.0 / frequency),
        sample_rate=fs,
        roughness=[sinusoid(wavelength, a)],
    )
    result = simulate(sc, track, vehicle)
    by_name = {s.name: s.values for s in result.series}
    periods = max(3, int(0.08 * frequency))
    got = np.array(
        [
            _fit(by_name["contact_force.time"] - P0, fs, frequency, periods),
            _fit(by_name["contact_force.time.wheel2"] - P0, fs, frequency, periods),
        ]
    )
    f = np.array([frequency])
    offsets = vehicle.wheel_offsets
    a_t = np.empty((2, 2), dtype=complex)
    for i in range(2):
        for j in range(2):
            a_t[i, j] = track.moving_transfer_receptance(f, speed, offsets[j] - offsets[i])[0]
    a_w = vehicle.receptance_matrix(f)[0]
    a_c = np.eye(2) / linear_contact_stiffness(C_H, P0)
    r = a * np.exp(-2j * np.pi * offsets / wavelength)  # r_i = a cos(2 pi (x - off_i) / lambda)
    want = np.linalg.solve(a_t + a_w + a_c, r)
    coupling = max(min(abs(a_t[0, 1]), abs(a_t[1, 0])), abs(a_w[0, 1]))
    assert coupling > 0.05 * abs(a_t[0, 0] + a_w[0, 0])
    np.testing.assert_array_less(np.abs(got / want - 1.0), 0.01)


def test_phase_weights_periodic_and_along_slab():
    """Kernel positions: periodic over a sleeper bay (0.6 m, 8 positions 75 mm apart:
    x = 0.609375 m is 1/8 of the way from position 0 to 1 of the next bay, 0.58125 m is
    3/4 of the way from position 7 to position 0, wrapping) and along a slab (clipped at
    the ends, linear inside), exact to 1e-12."""
    pos = 0.6 * np.arange(8) / 8
    p1, p2, w1, w2 = phase_weights(np.array([0.609375, 0.58125]), pos, 0.6)
    assert list(p1) == [0, 7] and list(p2) == [1, 0]
    np.testing.assert_allclose(w2, [0.125, 0.75], atol=1e-12)
    np.testing.assert_allclose(w1 + w2, 1.0, atol=1e-12)
    slab = np.linspace(-14.0, 14.0, 29)
    p1, p2, w1, w2 = phase_weights(np.array([-20.0, 0.25, 14.0]), slab, None)
    assert list(p1) == [0, 14, 27] and list(p2) == [1, 15, 28]
    np.testing.assert_allclose(w2, [0.0, 0.25, 1.0], atol=1e-12)


def test_kernel_family_along_a_finite_slab():
    """A track graded along a 28 m slab, ``alpha (1 + g x_load)``: the static part of the
    rail deflection under the load moving at 10 m/s (the explicit static state the run
    starts from) is affine in position with slope ``P0 g alpha_mov(0)`` (closed form,
    Fryba 1999, for the Winkler beam's moving deflection), within 2e-3: the family over
    load positions (1 m apart) interpolates a linear grading exactly (affine to 1e-9);
    what is left is the causal model's own accuracy (5.6e-4 measured)."""
    base, g = EulerWinklerTrack(), 0.01
    sc = make_scenario(speed=10.0, duration=0.2, contact="hertz", slab_length=28.0)
    prep = prepare(sc, GradedTrack(base, g), mass_vehicle())
    static = prep.problem.stat[0]
    slope, intercept = np.polyfit(prep.x[0], static, 1)
    want = P0 * g * base.moving_receptance(np.array([0.0]), 10.0)[0].real
    assert abs(slope / want - 1.0) < 2e-3
    assert np.max(np.abs(static - (slope * prep.x[0] + intercept))) < 1e-9 * np.max(static)
    assert prep.family.positions.size == 29


def test_every_wheel_meets_the_same_rail():
    """A random roughness (FRA class 5, ``solver.roughness``) is one realisation along
    the rail: the trailing wheel, 1.8 m = 360 steps behind at 100 m/s and 20 kHz, meets
    at step ``n`` what the leading wheel met at ``n - 360`` (exactly: grid nodes)."""
    from solver.scenario import RoughnessComponent

    sc = make_scenario(
        speed=100.0, duration=0.05, roughness=[RoughnessComponent(type="fra_class", fra_class=5)]
    )
    steps = np.arange(1000)
    x = np.stack([100.0 * steps / 20e3, 100.0 * steps / 20e3 - 1.8])
    r, first = excitation(sc, x, 0.0)
    assert first is None and np.std(r[0]) > 0.0
    np.testing.assert_allclose(r[1, 360:], r[0, :-360], rtol=0, atol=1e-12 * np.abs(r).max())


class _HystereticWinkler(EulerWinklerTrack):
    """Winkler foundation with a hysteretic loss factor instead of viscous damping."""

    def __init__(self, eta):
        super().__init__(c=0.0)
        self.eta = eta

    def dynamic(self, frequency):
        w = 2.0 * np.pi * np.asarray(frequency, dtype=float)
        return self.k * (1.0 + 1j * self.eta) - self.mass * w**2


class _WrongConvention(EulerWinklerTrack):
    """Receptances in the exp(-i w t) convention (the complex conjugate): anti-causal."""

    def transfer_receptance(self, frequency, x_load, x_response):
        return np.conj(super().transfer_receptance(frequency, x_load, x_response))


def test_moving_kernel_distance_interpolation():
    """The moving Green's function read off a distance grid (four-point Lagrange, 10
    points per shortest wave at 6 kHz) equals the one evaluated exactly at every lag's
    distance within 1e-3 of its peak (cubic interpolation error ~ (k dx)^4 / 100 at the
    highest resolved wavenumber), and is exactly the same over the near lags."""
    from solver.time_domain.moving import kernel_family

    track, speed, dt, n_taps = EulerWinklerTrack(), 60.0, 1 / 20e3, 1024
    exact = kernel_family(track, np.zeros(1), speed, dt, n_taps, dx=1e-9).taps[0, 0, 0]
    k = (MASS * (2 * np.pi * 6000.0) ** 2 / EI) ** 0.25
    fam = kernel_family(track, np.zeros(1), speed, dt, n_taps, dx=2 * np.pi / k / 10, n_near=40)
    got = fam.taps[0, 0, 0]
    np.testing.assert_allclose(got[:40], exact[:40], rtol=1e-12, atol=0)
    assert np.max(np.abs(got - exact)) < 1e-3 * np.max(np.abs(exact))
