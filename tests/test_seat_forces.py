"""Pad and sleeper forces at a rail seat (issue 12; solver.track.seat_forces).

References: on a local support the pad force is the seat stiffness times the rail
displacement at the seat, ``R_n = k_seat(w) w_rail(x_n)`` (Grassie et al. 1982; the
two-layer support of Thompson 2009, eq. 3.27), and the sleeper passes on
``R k_b / (k_b - m_s w^2)``; a slowly moving constant load gives the static influence
line; a harmonic load at rest, the steady-state receptance response.
"""

from __future__ import annotations

import numpy as np
import pytest

from solver.scenario import Mass, Rail, Spring, Track
from solver.track import build_track
from solver.track.seat_forces import (
    circular_seat_force_histories,
    seat_force_histories,
    seat_reactions,
    sleeper_forces,
)
from solver.track.support import ballast_stiffness, two_layer_stiffness

RAIL = Rail(bending_stiffness=6.4155e6, mass_per_length=60.34, loss_factor=0.02)
L = 0.6


@pytest.fixture(scope="module")
def track():
    t = Track("ballasted", "discrete", RAIL, Spring(100e6, 0.0, 0.25), L,
              sleeper=Mass(160.0), ballast=Spring(50e6, 0.0, 0.5))  # fmt: skip
    return build_track(t)


def test_pad_force_is_seat_stiffness_times_rail_displacement(track):
    f = np.array([0.0, 30.0, 250.0, 1200.0])
    x = np.array([-1.37, 0.0, 0.21, 0.6, 2.05])
    seat = 2
    r = seat_reactions(track, f, x, seat)
    k = two_layer_stiffness(track.layers, 2 * np.pi * f)
    w = track.transfer_receptances(f, x, np.array([seat * L]))[:, :, 0]
    np.testing.assert_allclose(r, k[:, None] * w, rtol=1e-7, atol=1e-12)


def test_sleeper_force_of_the_two_layer_support(track):
    f = np.array([0.0, 80.0, 400.0])
    omega = 2 * np.pi * f
    pad, sleeper = sleeper_forces(track, f, np.array([0.1, 1.3]), 1)
    kb = ballast_stiffness(track.layers, omega)
    expected = pad * (kb / (kb - track.layers.sleeper_mass * omega**2))[:, None]
    np.testing.assert_allclose(sleeper, expected, rtol=1e-7)


@pytest.fixture(scope="module")
def viscous():
    """Viscous damping only: the static response is real (hysteretic damping would add
    the Hilbert transform of a slowly varying load)."""
    rail = Rail(bending_stiffness=6.4155e6, mass_per_length=60.34)
    t = Track("ballasted", "discrete", rail, Spring(100e6, 20e3), L, sleeper=Mass(160.0),
              ballast=Spring(50e6, 60e3))  # fmt: skip
    return build_track(t)


def test_slow_constant_load_follows_the_static_influence_line(viscous):
    track = viscous
    dt, v, p0, seat = 1e-2, 0.5, 1e5, 0
    n = int(6.0 / (v * dt))
    x0 = -3.0
    pad, sleeper = seat_force_histories(track, np.full(n, p0), dt, v, x0, seat, grid_per_bay=8)
    x = x0 + v * dt * np.arange(n)
    line = p0 * seat_reactions(track, np.zeros(1), x[::5], seat)[0].real
    mid = slice(len(line) // 4, 3 * len(line) // 4)  # away from the run's ends
    np.testing.assert_allclose(pad[::5][mid], line[mid], rtol=0, atol=2e-3 * p0)
    assert pad.max() == pytest.approx(line.max(), rel=5e-3)
    assert 0.2 * p0 < pad.max() < 0.7 * p0  # a share of the load, not all of it
    np.testing.assert_allclose(sleeper[::5][mid], line[mid], rtol=0, atol=2e-3 * p0)


def test_harmonic_load_at_rest_gives_the_receptance_response(viscous):
    """A wheel at rest (speed 0) under ``cos(w0 t)``: after the start-up transient the
    pad force is ``|R| cos(w0 t + arg R)`` (the viscous track is causal)."""
    dt, n, seat, f0 = 1e-4, 4000, 1, 137.0
    t = dt * np.arange(n)
    pad, _ = seat_force_histories(viscous, np.cos(2 * np.pi * f0 * t), dt, 0.0, 0.25, seat)
    r = seat_reactions(viscous, np.array([f0]), np.array([0.25]), seat)[0, 0]
    steady = np.abs(r) * np.cos(2 * np.pi * f0 * t + np.angle(r))
    late = slice(n // 2, n)
    np.testing.assert_allclose(pad[late], steady[late], rtol=0, atol=2e-3 * abs(r))


def test_pad_forces_on_continuum_layers_close_the_pad_law():
    """On the continuum layers (non-local: each seat's sleeper moves under every pad
    force, ``w_s(n) = sum_m H(n - m) R_m``) the seat reactions obey the pad's law
    ``R_n = k_p (w_rail(x_n) - w_s(n))`` at every seat near the load."""
    from solver.scenario import ContinuumLayer, ContinuumSubstructure

    sub = ContinuumSubstructure(
        layers=(ContinuumLayer(0.35, 130e6, 0.2, 1800.0, 0.3),), width=1.25,
        foundation_stiffness=1e8, contact_length=0.28, foundation_loss_factor=0.3,
        element_size=0.1,
    )  # fmt: skip
    pad = Spring(100e6, 0.0, 0.2)
    track = build_track(
        Track("ballasted", "discrete", RAIL, pad, L, sleeper=Mass(150.0), substructure=(sub,))
    )
    f, x = np.array([120.0]), np.array([0.17])
    seats = np.arange(-60, 61)
    r = np.array([seat_reactions(track, f, x, int(n))[0, 0] for n in seats])
    h = track.continuum.kernel(2 * np.pi * f)
    w_s = np.array([np.sum(h(n - seats)[0] * r) for n in seats])
    w_rail = track.transfer_receptances(f, x, seats * L)[0, 0]
    near = np.abs(seats) <= 5
    kp = pad.complex_stiffness(0.0)
    np.testing.assert_allclose(r[near], kp * (w_rail[near] - w_s[near]), rtol=1e-6,
                               atol=1e-9)  # fmt: skip
    assert abs(r[near]).max() > 0.1


# -- closed forms: equilibrium, the discretely supported beam, Winkler/Zimmermann ---------


def hermite_seat_forces(
    ei: float, k_seat: float, spacing: float, load_at: float, bays: int = 40, per_bay: int = 4
) -> np.ndarray:
    """Static seat forces [N per N] of an Euler beam on springs ``k_seat`` every
    ``spacing``, unit load at ``load_at`` (a node), seats ``-bays..bays``.

    Cubic Hermite elements are exact for a beam loaded at its nodes (the static
    deflection between nodes is a cubic), so this is the exact discrete-support solution
    of the finite beam; 40 bays either side is ~ e^-29 of decay from the load: infinite.
    """
    n_el = 2 * bays * per_bay
    h = spacing / per_bay
    ke = (
        ei
        / h**3
        * np.array(
            [
                [12, 6 * h, -12, 6 * h],
                [6 * h, 4 * h * h, -6 * h, 2 * h * h],
                [-12, -6 * h, 12, -6 * h],
                [6 * h, 2 * h * h, -6 * h, 4 * h * h],
            ]
        )
    )
    k = np.zeros((2 * n_el + 2, 2 * n_el + 2))
    for e in range(n_el):
        k[2 * e : 2 * e + 4, 2 * e : 2 * e + 4] += ke
    seats = np.arange(0, n_el + 1, per_bay)
    k[2 * seats, 2 * seats] += k_seat
    f = np.zeros(2 * n_el + 2)
    node = int(round(load_at / h)) + bays * per_bay
    f[2 * node] = 1.0
    u = np.linalg.solve(k, f)
    return k_seat * u[2 * seats]  # fmt: skip


def test_hermite_reference_reaches_winkler_for_close_supports():
    """The reference itself: seats much closer than the characteristic length give the
    Winkler beam's support force under the load, ``P a beta / 2`` with ``beta^4 = k /
    (4 EI a)`` (Zimmermann's method; Hetenyi 1946, eq. 10), and the forces sum to P."""
    ei, ks, a = 6.4155e6, 2e6, 0.1  # beta a = 0.19
    r = hermite_seat_forces(ei, ks, a, 0.0, bays=200, per_bay=1)
    beta = (ks / (4 * ei * a)) ** 0.25
    assert r.sum() == pytest.approx(1.0, abs=1e-9)
    assert r.max() == pytest.approx(a * beta / 2, rel=2e-3)


def test_static_seat_forces_match_the_discretely_supported_beam():
    """``seat_reactions`` at 0 Hz (the lattice's static solution) against the Hermite
    reference, load over a seat and at mid-span (1e-6 of P), and Winkler/Zimmermann's
    ``P a beta / 2`` at the standard 0.6 m (a beta = 0.76): within 1 % (it is 0.3 % low
    here; the discrete supports' own effect, Esveld 2001 §6.7)."""
    rail = Rail(bending_stiffness=6.4155e6, mass_per_length=60.34)
    t = build_track(Track("rigid_base", "discrete", rail, Spring(40e6), L))
    for load_at in (0.0, 0.3):
        ref = hermite_seat_forces(rail.bending_stiffness, 40e6, L, load_at)
        seats = np.arange(-40, 41)
        got = np.array([seat_reactions(t, np.zeros(1), np.array([load_at]), int(s))[0, 0].real
                        for s in seats])  # fmt: skip
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-6)
        assert got.sum() == pytest.approx(1.0, abs=1e-9)
    beta = (40e6 / (4 * rail.bending_stiffness * L)) ** 0.25
    zimmermann = L * beta / 2
    over_seat = seat_reactions(t, np.zeros(1), np.array([0.0]), 0)[0, 0].real
    assert over_seat == pytest.approx(zimmermann, rel=0.01)


def test_moving_seat_forces_sum_to_the_wheel_load(viscous):
    """Equilibrium of the moving histories: a slow constant load (inertia negligible at
    0.5 m/s) is carried by the seats, ``sum_n R_n(t) = P`` and ``sum_n F_s,n(t) = P``
    (within 0.3 % of P; the seats 12 bays away carry e^-8 of it)."""
    dt, v, p0 = 1e-2, 0.5, 1e5
    n = int(2.4 / (v * dt))
    pads, sleepers = [], []
    for seat in range(-12, 17):
        pad, sleeper = seat_force_histories(viscous, np.full(n, p0), dt, v, 0.0, seat,
                                            grid_per_bay=8)  # fmt: skip
        pads.append(pad)
        sleepers.append(sleeper)
    mid = slice(n // 4, 3 * n // 4)
    np.testing.assert_allclose(np.sum(pads, axis=0)[mid], p0, rtol=3e-3)
    np.testing.assert_allclose(np.sum(sleepers, axis=0)[mid], p0, rtol=3e-3)


@pytest.fixture(scope="module")
def slab():
    from solver.scenario import SlabBeam

    rail = Rail(bending_stiffness=6.4155e6, mass_per_length=60.34)  # viscous only: causal
    return build_track(Track("slab_beam", "discrete", rail, Spring(40e6, 8e3), 0.65,
                             sleeper=Mass(120.0), slab_beam=SlabBeam(5.5e7, 840.0),
                             slab_support=Spring(1.6e8, 2e5, per_seat=False)))  # fmt: skip


@pytest.mark.parametrize("which", ["viscous", "slab"])
def test_bay_blocks_match_one_window_over_the_run(which, request):
    """The overlap-add by sleeper bays (the histories' method) against the plain
    reference, one circular window over the whole run (``seat_force_spectra``): a load
    at 20 m/s for 0.5 s (twice the responses' decay time TAIL, so the two methods' windows
    differ) with a 2 ms impact and a 90 Hz modulation, on local supports and on the
    slab's coupled seats: within 1e-5 of the load (they differ by 4e-6 and 2e-6: the
    kernels' tails beyond TAIL, wrapped differently by the two windows; the reference
    itself moves by 2e-6 when its TAIL is 1 s instead of 0.25 s). A block put in the
    wrong place, or a bay's share lost, is a difference of 1e-2 or more."""
    track = request.getfixturevalue(which)
    dt, v, p0, seat = 1e-4, 20.0, 1e5, 0
    t = dt * np.arange(5000)
    force = p0 * (1.0 + 0.2 * np.sin(2 * np.pi * 90.0 * t))
    force += 2 * p0 * np.exp(-(((t - 0.25) / 1e-3) ** 2))  # the wheel over the seat
    got = seat_force_histories(track, force, dt, v, -5.0, seat)
    ref = circular_seat_force_histories(track, force, dt, v, -5.0, seat)
    for g, r in zip(got, ref, strict=True):
        np.testing.assert_allclose(g, r, rtol=0, atol=1e-5 * p0)
        assert np.abs(r).max() > 0.3 * p0


def test_rail_at_the_seat_sums_the_lattice_responses(slab):
    """The bay sums of the rail at the seat (closed form per Floquet wave) against the
    lattice's rail responses at each position, summed: bays behind, at and ahead of
    the seat, to 1e-10."""
    from solver.track.seat_forces import _rail_at_seat

    f = np.array([30.0, 250.0, 900.0, 2400.0])
    lat = slab.lattice(f)
    phases = 0.65 / 8 * np.arange(8)
    rp0, rm0 = lat.amplitudes(np.zeros(1))
    rng = np.random.default_rng(3)
    spec = rng.normal(size=(8, f.size)) + 1j * rng.normal(size=(8, f.size))
    sums = _rail_at_seat(lat, phases)
    for p in (-4, -1, 0, 2):
        w = lat.rail_responses(np.zeros(1), (p * 0.65 + phases)[None, :], rp0, rm0)[:, 0]
        expected = np.einsum("fq,qf->f", w, spec)
        np.testing.assert_allclose(sums(p, spec), expected, rtol=1e-10)


def test_rail_sums_of_both_sides_are_those_of_fresh_sums_bit_for_bit(slab):
    """The bay sums with lambda^P, rho^P kept from the bay P to the other side of the
    seat (seat_force_blocks' order: bays from behind the seat to ahead of it, and again
    for another wheel) are those of a fresh _rail_at_seat for each bay, bit for bit."""
    from solver.track.seat_forces import _rail_at_seat

    f = np.array([30.0, 250.0, 900.0, 2400.0])
    lat = slab.lattice(f)
    phases = 0.65 / 8 * np.arange(8)
    rng = np.random.default_rng(5)
    spec = rng.normal(size=(8, f.size)) + 1j * rng.normal(size=(8, f.size))
    sums = _rail_at_seat(lat, phases)
    for p in (-3, -2, 0, 2, 3, 4, -3, 3, 3, -4):
        assert np.array_equal(sums(p, spec), _rail_at_seat(lat, phases)(p, spec)), p


def test_slab_block_forces_of_a_harmonic_load_at_rest(slab):
    """Seats coupled by the slab (no local identity): the histories' steady state under
    ``cos(w0 t)`` at rest is the frequency-domain pad and block forces of
    ``sleeper_forces`` (``F_s = R + m_s w^2 (w_rail(x_n) - R / k_p)``), to 2e-3."""
    dt, n, seat, f0, x0 = 1e-4, 6000, 1, 450.0, 0.2
    t = dt * np.arange(n)
    pad, block = seat_force_histories(slab, np.cos(2 * np.pi * f0 * t), dt, 0.0, x0, seat)
    r, s = sleeper_forces(slab, np.array([f0]), np.array([x0]), seat)
    # the last samples see the window's wrap of the run's abrupt end (0.3 % at the last)
    late = slice(n // 2, n - 20)
    for got, amp in ((pad, r[0, 0]), (block, s[0, 0])):
        steady = np.abs(amp) * np.cos(2 * np.pi * f0 * t + np.angle(amp))
        np.testing.assert_allclose(got[late], steady[late], rtol=0, atol=2e-3 * abs(amp))
    assert abs(s[0, 0] - r[0, 0]) > 0.05 * abs(r[0, 0])  # the block's inertia counts


def test_base_force_through_a_ballast_mass():
    """A ballast mass ``m`` on a subgrade spring ``k`` (Zhai et al. 2004's five-parameter
    column, one mass): the base receives ``k / (k - m w^2)`` of the force on the mass
    (a single-degree-of-freedom transmissibility: 1 at 0 Hz, large at resonance, tending
    to ``-k / (m w^2)`` far above it); springs alone pass it on unchanged."""
    from solver.track.layers import stack_transmission

    m, k = 530.0, 1.4e8
    omega = 2 * np.pi * np.array([0.0, 20.0, 300.0, 3000.0])
    got = stack_transmission((m, Spring(k)), omega)
    np.testing.assert_allclose(got, k / (k - m * omega**2), rtol=1e-12)
    assert got[0] == pytest.approx(1.0)
    springs = stack_transmission((Spring(2e8), Spring(k)), omega)
    np.testing.assert_allclose(springs, 1.0)
    two = stack_transmission((m, Spring(2e8), 300.0, Spring(k)), omega[1:2])
    below = k / (k - 300.0 * omega[1] ** 2)
    k_low = 2e8 * (k - 300.0 * omega[1] ** 2) / (2e8 + k - 300.0 * omega[1] ** 2)
    assert two[0] == pytest.approx(k_low / (k_low - m * omega[1] ** 2) * below, rel=1e-12)


def test_phase_spectra_in_one_reused_buffer_are_the_fresh_ones():
    """_phase_spectra writing a bay's shares into the one zeroed buffer every bay uses
    gives the spectra of a fresh array, bit for bit (the shares summed in the same
    sample order, np.add.at as np.bincount), and leaves the buffer zero for the next
    bay: a 300 km/h wheel over three bays, 50 kHz, 32 positions per bay."""
    from solver.track.seat_forces import _bursts, _grid_shares, _phase_spectra

    rng = np.random.default_rng(12)
    n, m_fft, per_bay = 1200, 4096, 32
    u = (5.0 + (83.3 * 2e-5) * np.arange(n)) / (L / per_bay)  # grid steps from 0
    force = 1e5 + 1e4 * rng.standard_normal(n)
    lo = int(np.floor(u.min()))
    parts = _grid_shares(u - lo, force, lo, int(np.ceil(u.max())), per_bay)
    idx = np.arange(n)
    b_lo, first, last = _bursts(parts, idx, n)
    work = np.zeros(per_bay * m_fft)
    assert np.flatnonzero(last >= 0).size >= 3
    for b in np.flatnonzero(last >= 0):
        sample = idx - int(first[b]) + 100
        fresh = _phase_spectra(parts, int(b + b_lo), sample, m_fft, per_bay)
        reused = _phase_spectra(parts, int(b + b_lo), sample, m_fft, per_bay, work)
        assert np.array_equal(fresh, reused)
        assert not np.any(work)


def test_direct_phase_spectra_are_the_ffts():
    """_direct_spectra (each phase's share summed over its window of the block, the
    windows' shifts after: one product for all the phases) gives _phase_spectra's FFTs
    to 1e-13 of each bay's largest, for every bay of a 300 km/h wheel at 50 kHz over
    five bays that starts and stops mid-bay (the first bay's windows moved), and with a
    phase's window put 7 samples off (that phase on a window of its own in every bay);
    a 2 m/s wheel's bursts (469 samples a phase) are left to the FFTs."""
    from solver.track.seat_forces import (
        _bursts,
        _direct_plan,
        _direct_spectra,
        _grid_shares,
        _phase_spectra,
        _roots_of_unity,
    )

    rng = np.random.default_rng(7)
    n, m_fft, per_bay, pre = 1800, 4096, 32, 100
    idx = np.arange(n)

    def bays(speed):
        u = (13.3 + (speed * 2e-5) * np.arange(n)) / (L / per_bay)  # grid steps from 0
        force = 1e5 + 1e4 * rng.standard_normal(n)
        lo = int(np.floor(u.min()))
        parts = _grid_shares(u - lo, force, lo, int(np.ceil(u.max())), per_bay)
        return parts, *_bursts(parts, idx, n)

    parts, b_lo, first, last = bays(83.3)
    plan = _direct_plan(parts, idx, b_lo, first - pre, m_fft, per_bay, None)
    assert plan is not None and plan.width <= 30
    start = plan.start.copy()
    start[5] += 7
    off = plan._replace(start=start, twiddle=_roots_of_unity(m_fft, start, plan.roots))
    out = np.empty((per_bay, m_fft // 2 + 1), complex)
    assert np.flatnonzero(last >= 0).size == 6
    for b in np.flatnonzero(last >= 0):
        sample = idx - (int(first[b]) - pre)
        want = _phase_spectra(parts, int(b + b_lo), sample, m_fft, per_bay)
        for p in (plan, off):
            got = _direct_spectra(parts, int(b + b_lo), sample, p, out)
            assert np.max(np.abs(got - want)) < 1e-13 * np.max(np.abs(want))
    parts, b_lo, first, last = bays(2.0)
    assert _direct_plan(parts, idx, b_lo, first - pre, 2**16, per_bay, None) is None


def _plain_blocks(track, force, dt, speed, x_start, seat):
    """seat_force_blocks' overlap-add by bays written plainly: the same bays, blocks and
    load grid, each bay's phase spectra in a fresh array, and its pad and sleeper forces
    per unit rail force at each of its 32 grid positions from the public
    ``sleeper_forces`` (the exact lattice at every block frequency, 0 Hz included)."""
    from solver.track import seat_forces as sf

    n, grid_per_bay = force.size, sf.GRID_PER_BAY
    x = x_start + speed * dt * np.arange(n)
    reach = min(sf.MAX_BAYS, track.static_seats()) * track.spacing
    xc, step = seat * track.spacing, track.spacing / grid_per_bay
    near = np.abs(x - xc) <= reach
    lo = int(np.floor(max(x[near].min(), xc - reach) / step))
    hi = max(int(np.ceil(min(x[near].max(), xc + reach) / step)), lo + 1)
    idx = np.flatnonzero(near)
    parts = sf._grid_shares(x[near] / step - lo, force[near], lo, hi, grid_per_bay)
    b_lo, first, last = sf._bursts(parts, idx, n)
    pre = int(np.ceil(sf.PRE_SHARE * sf.TAIL / dt))
    longest = int(np.max(last - first + 1))
    m_fft = int(2 ** np.ceil(np.log2(sf.BLOCK_GROWTH * (longest + pre + sf.TAIL / dt))))
    freq = np.fft.rfftfreq(m_fft, dt)
    outs = [np.zeros(n), np.zeros(n)]
    for b in np.flatnonzero(last >= 0):
        bay = int(b + b_lo)
        w0 = int(first[b]) - pre
        spec = sf._phase_spectra(parts, bay, idx - w0, m_fft, grid_per_bay)
        x_load = step * (bay * grid_per_bay + np.arange(grid_per_bay))
        unit = sleeper_forces(track, freq, x_load, seat)  # (nf, 32) each
        blocks = [np.fft.irfft(np.sum(u * spec.T, axis=1), m_fft) for u in unit]
        a, e = max(w0, 0), min(w0 + m_fft, n)
        for out, block in zip(outs, blocks, strict=True):
            out[a:e] += block[a - w0 : e - w0]
    return outs


@pytest.mark.parametrize(("which", "seat"), [("track", 1), ("slab", -1)])
def test_bay_blocks_are_the_plain_overlap_add(which, seat, request):
    """seat_force_blocks (each bay's amplitudes from one table of exponentials and two
    inverses, one reused buffer for the shares, the multipliers' powers by products)
    gives the forces of the same overlap-add written plainly (_plain_blocks: the
    lattice's pad and sleeper forces at every grid position by sleeper_forces), to
    1e-12 of the peak: a wheel at 20 m/s over 3 bays, 5 kHz, on the hysteretic
    ballasted track and the slab's coupled seats (measured: pad 5e-15, sleeper 2e-14
    and 3e-14; the plain path takes the rail at the seat from the receptances, the
    blocks from the sleeper ratio or by reciprocity). On the slab the wheel crosses the
    seat (bays -2..0, seat -1): the rail sums' closed forms of both sides, batched."""
    from solver.track.seat_forces import seat_force_blocks

    trk = request.getfixturevalue(which)
    dt, v, p0 = 2e-4, 20.0, 1e5
    t = dt * np.arange(300)
    force = p0 * (1.0 + 0.3 * np.exp(-(((t - 0.03) / 1e-3) ** 2)))
    got = seat_force_blocks(trk, force, dt, v, -0.9, seat)[:2]
    want = _plain_blocks(trk, force, dt, v, -0.9, seat)
    for g, w in zip(got, want, strict=True):
        assert np.abs(w).max() > 0.2 * p0
        assert np.max(np.abs(g - w)) < 1e-12 * np.max(np.abs(w))
