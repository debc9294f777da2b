"""Continuum track layers (issue 12): plane-stress FE bay, Floquet kernel, lattice.

References: the rigid block on springs (elementary: a layer much stiffer than its
foundation moves as one body, ``k = k_f b L``, ``m = rho b h L + m_s`` per bay);
Floquet's theorem and the wave finite element method (Mead 1973; Mace et al., JASA 117,
2005) against a long finite row of the same bays; the static plane-stress solution
against a finer mesh of our own (mesh convergence); the rail lattice against the
truncated N-seat solution (DESIGN §2.2: the free rail loaded by the seat reactions).
"""

from __future__ import annotations

import numpy as np
import pytest

from solver.scenario import ContinuumLayer, ContinuumSubstructure, Mass, Rail, Spring, Track
from solver.track import beam, build_track, periodic
from solver.track.continuum import ContinuumBay, finite_row
from solver.track.periodic import secular_zeros, solve_lattice, symbol_zeros

SPACING = 0.6
SLEEPER = 150.0  # kg per rail seat
BALLAST = ContinuumLayer(0.35, 130e6, 0.2, 1800.0, 0.3)
SUB_BALLAST = ContinuumLayer(0.45, 200e6, 0.3, 2000.0, 0.3)


def layers(size=0.1, stack=(BALLAST, SUB_BALLAST), kf=1e8, eta_f=0.3):
    return ContinuumSubstructure(
        layers=stack, width=1.25, foundation_stiffness=kf, contact_length=0.28,
        foundation_loss_factor=eta_f, element_size=size,
    )  # fmt: skip


@pytest.fixture(scope="module")
def bay():
    return ContinuumBay(layers(), SPACING, SLEEPER)


def test_stiff_layer_is_a_rigid_block_on_springs():
    """All sleepers in phase (theta = 0) on a layer 10^5 times stiffer than needed: the
    bay moves as one block, H = 1 / (k_f (1 + i eta) b L - w^2 (rho b h L + m_s))."""
    stiff = ContinuumLayer(0.5, 1e12, 0.25, 2000.0, 0.05)
    sub = layers(size=0.1, stack=(stiff,), kf=5e7, eta_f=0.2)
    bay = ContinuumBay(sub, SPACING, SLEEPER)
    f = np.array([2.0, 20.0, 60.0])
    w = 2 * np.pi * f
    k = 5e7 * (1 + 0.2j) * sub.width * SPACING
    m = 2000.0 * sub.width * 0.5 * SPACING + SLEEPER
    expected = 1.0 / (k - w**2 * m)
    got = bay.bloch_receptance(w, 0.0)
    np.testing.assert_allclose(got, expected, rtol=2e-3)
    # the ballast layers are not rigid: far from the block (the test can fail)
    soft = ContinuumBay(layers(size=0.1, kf=5e7, eta_f=0.2), SPACING, SLEEPER)
    assert abs(soft.bloch_receptance(w[:1], 0.0)[0] / expected[0] - 1) > 0.05


def test_floquet_bay_against_long_finite_row(bay):
    """The kernel H(d) from one bay (doubling + waves) against 41 bays solved whole, at
    100 Hz (damped layers: the row's ends are 12 m away)."""
    w = 2 * np.pi * 100.0
    ker = bay.kernel(np.array([w]))
    row = finite_row(bay.sub, SPACING, SLEEPER, 41).response(w)
    c = row.size // 2
    h = ker(np.arange(5))[0]
    np.testing.assert_allclose(h, row[c : c + 5], rtol=0, atol=1e-4 * abs(h[0]))
    assert abs(h[1]) > 0.1 * abs(h[0])  # the seats are coupled through the layers


def test_bloch_receptance_is_the_sum_of_the_waves(bay):
    """Floquet: H^(theta) = h0 + sum_l c_l (1 - l^2) / (1 + l^2 - 2 l cos theta)."""
    w = 2 * np.pi * np.array([30.0, 400.0])
    ker = bay.kernel(w)
    for theta in (0.4, 2.5):
        lam = ker.lam
        series = ker.h0 + (ker.c * (1 - lam**2) / (1 + lam**2 - 2 * lam * np.cos(theta))).sum(1)
        np.testing.assert_allclose(series, bay.bloch_receptance(w, theta), rtol=1e-6)


def test_static_ring_equals_free_row_and_low_frequency_limit(bay):
    """Static H(d) from the Floquet ring (theta -> 0 limit) equals the free finite row's,
    and the dynamic kernel tends to it at low frequency."""
    h = bay.static_kernel()
    row = finite_row(bay.sub, SPACING, SLEEPER, 31).static()
    c = row.size // 2
    np.testing.assert_allclose(h[:4], row[c : c + 4], rtol=0, atol=1e-8 * abs(h[0]))
    assert bay.static_decay < 1e-8
    low = bay.kernel(np.array([2 * np.pi * 0.01]))(np.arange(4))[0]
    np.testing.assert_allclose(low, h[:4], rtol=0, atol=1e-5 * abs(h[0]))


def test_static_deflection_mesh_convergence():
    """Static deflection under the loaded sleeper of a 3-bay row: meshes of 0.2, 0.1 and
    0.05 m against 0.025 m. The error falls steadily with the mesh; its order is about
    one, as the rigid sleeper's edges make the contact pressure singular (a punch).
    Measured: 7.7 %, 3.6 %, 1.3 % (order 1.5 to the 0.025 m mesh, 0.85 between the
    successive differences; the 0.05 m default is about 3 % stiff against their
    extrapolated limit)."""
    sizes = (0.2, 0.1, 0.05)
    ref = finite_row(layers(size=0.025), SPACING, SLEEPER, 3).static()[1]
    err = []
    for size in sizes:
        h = finite_row(layers(size=size), SPACING, SLEEPER, 3).static()[1]
        err.append(abs(h / ref - 1))
    assert err[0] > err[1] > err[2]
    assert err[2] < 0.02
    order = np.log2(err[1] / err[2])
    assert order > 1.0, (err, order)


def test_secular_zeros_equal_polynomial_roots():
    """The eigenvalue form of the symbol's zeros gives the polynomial's roots."""
    rng = np.random.default_rng(3)
    rho = (0.2 + 0.7 * rng.random((3, 4))) * np.exp(1j * rng.random((3, 4)))
    kappa = rng.random((3, 4)) + 1j * rng.random((3, 4))
    a = np.sort_complex(secular_zeros(kappa, rho))
    b = np.sort_complex(symbol_zeros(kappa, rho))
    np.testing.assert_allclose(a, b, rtol=1e-9)


RAIL = Rail(bending_stiffness=6.4155e6, mass_per_length=60.34, loss_factor=0.01)
PAD = Spring(100e6, 0.0, 0.2)


@pytest.fixture(scope="module")
def track():
    t = Track("ballasted", "discrete", RAIL, PAD, SPACING, sleeper=Mass(SLEEPER),
              substructure=(layers(),))  # fmt: skip
    return build_track(t)


def test_lattice_on_continuum_against_truncated_seats(track):
    """The exact lattice with the layers' kernel against the free rail on 2 x 80 + 1
    seats with the same H(d) (one dense solve), above a sleeper and at mid-span."""
    ker_model = track.continuum
    n = 80
    xs = SPACING * np.arange(-n, n + 1)
    d = np.abs(np.arange(xs.size)[:, None] - np.arange(xs.size)[None, :])
    kp = PAD.complex_stiffness(0.0)
    for f in (50.0, 300.0):
        w = np.array([2 * np.pi * f])
        rail = beam.free_rail(RAIL, w)
        h = ker_model.kernel(w)(np.arange(xs.size))[0][d]
        flex = rail(xs[:, None] - xs[None, :])[0] + h + np.eye(xs.size) / kp
        for x0 in (0.0, 0.3):
            reac = np.linalg.solve(flex, rail(xs - x0)[0])
            brute = rail(np.zeros(1))[0, 0] - rail(x0 - xs)[0] @ reac
            exact = track.point_receptance(np.array([f]), [x0])[0, 0]
            assert abs(exact / brute - 1) < 1e-8, (f, x0)


def test_track_static_receptance_is_the_low_frequency_limit(track):
    a = track.point_receptance(np.array([0.0, 0.05]), [0.0, 0.3])
    np.testing.assert_allclose(a[0], a[1], rtol=2e-4)
    assert track.warnings == []


def _seat_receptance_by_bloch_integral(track, f: np.ndarray) -> np.ndarray:
    """Rail point receptance at a rail seat [m/N] from the Floquet-Bloch transform over
    the seats, an evaluation independent of the lattice's multipliers and sums.

    With the seat sequences' symbols ``G^(t) = sum_j A_j (1 - r_j^2) / (1 + r_j^2 -
    2 r_j cos t)`` (the free rail between seats, ``r_j = e^(-mu_j L)``) and ``H^(t)`` the
    same of the layers' non-local waves (``c_l``, ``lam_l``), a load on seat 0 gives
    reactions ``R^ = s G^ / (1 + s G^ + s H^)`` and ``w(0) = G(0) - sum_n G(nL) R_n``,
    i.e. ``w(0) = (1 / 2 pi) int dt / (1 / G^ + s / (1 + s H^))``, ``s`` the pad in
    series with the local ``h0``. The integrand has no cancellation (the lattice
    subtracts the free rail's rigid motion, ~1e6 times the result at 0.01 Hz) and
    peaks near ``t = 0`` over widths down to the layers' long wave (``|1 - lam|``
    1.2e-4 at 0.01 Hz): Gauss-Legendre, 32 nodes on each of 18 panels graded by
    10^(1/2) from pi down to pi 1e-9 and on [0, pi 1e-9] (64 nodes on 24 panels
    change it by at most 3e-12 at 0.01-1 Hz).
    """
    omega = 2 * np.pi * f
    rail = beam.free_rail(RAIL, omega)
    ker = track.continuum.kernel(omega)
    kp = track.layers.pad.complex_stiffness(omega) + 0j * omega
    s = (kp / (1.0 + kp * ker.h0))[:, None]
    edges = np.concatenate([[0.0], np.pi * np.logspace(-9, 0, 19)])
    x, wq = np.polynomial.legendre.leggauss(32)
    half = 0.5 * (edges[1:] - edges[:-1])[:, None]
    theta = (half * (x + 1) + edges[:-1, None]).ravel()
    weight = (half * wq).ravel()
    cos = np.cos(theta)[None, None, :]

    def symbol(c, r):
        c, r = c[:, :, None], r[:, :, None]
        return np.sum(c * (1 - r**2) / (1 + r**2 - 2 * r * cos), axis=1)

    g = symbol(rail.amplitude, np.exp(-rail.decay * SPACING))
    h = symbol(ker.c, ker.lam)
    return (1.0 / (1.0 / g + s / (1.0 + s * h))) @ weight / np.pi  # even in t: [0, pi]


@pytest.mark.parametrize("compiled", [False, True], ids=["numpy", "compiled"])
def test_low_frequency_seat_receptance_against_bloch_integral(track, monkeypatch, compiled):
    """The lattice's point receptance at a seat at 0.01-1 Hz against the Bloch integral.

    Near 0 Hz the layers' long (longitudinal) wave has a weight ~1e-12 of the kernel's
    largest in the secular equation (2), so a Floquet zero lies within 4e-15 (0.01 Hz)
    to 5e-13 (0.05 Hz) of its pole: from plain eigenvalues and differences
    ``lambda - rho`` the receptance was 3.5e5 times too large at 0.01 Hz, 70 % off at
    0.02 Hz, 2e-5 at 0.05 Hz and 2e-7 at 0.1 Hz, and changed with the BLAS thread
    count. The wave still matters (dropping it changes the receptance by 2.4e-6 at
    0.01 Hz, 2.4e-4 at 1 Hz: its small amplitude spans ~1 / |1 - lam| seats). The
    lattice's rigid-motion subtraction costs ~eps G(0) / w (1e-10 at 0.01 Hz);
    measured 8.6e-10 at 0.01 Hz, 2.2e-10 at 0.02 Hz, <= 4.8e-11 at 0.05-1 Hz (where
    the integral's own error is ~1e-11; an mpmath evaluation of the lattice's formulas
    agrees with the lattice to 5.2e-10, 2.8e-10, 3.5e-11, 1.5e-11, 7e-13), so rtol 1e-8.
    Both lattice-sum paths.
    """
    if compiled:
        monkeypatch.setattr(periodic, "COMPILED_ABOVE", 0)
    f = np.array([0.01, 0.02, 0.05, 0.1, 1.0])
    track._cache = None
    got = track.point_receptance(f, [0.0])[:, 0]
    np.testing.assert_allclose(got, _seat_receptance_by_bloch_integral(track, f), rtol=1e-8)


def test_kernel_term_of_zero_weight_drops_out(track):
    """A kernel term with ``kappa_j = 0`` has its Floquet zero exactly at its pole
    (``lambda = rho_j``, ``U_jl`` infinite: NaN receptances before the rows of (3)
    were scaled); the lattice equals the one without that term (deflation). At 1 and
    30 Hz, loads at a seat and mid-bay, responses to 2 m: measured 1.7e-11 (rtol
    1e-10)."""
    f = np.array([1.0, 30.0])
    omega = 2 * np.pi * f
    rail = beam.free_rail(RAIL, omega)
    ker = track.continuum.kernel(omega)
    kp = track.layers.pad.complex_stiffness(omega) + 0j * omega
    seat = kp / (1.0 + kp * ker.h0)
    kappa = seat[:, None] * np.concatenate([rail.amplitude, ker.c], axis=1)
    rho = np.concatenate([np.exp(-rail.decay * SPACING), ker.lam], axis=1)
    zeta = np.array([0.0, 0.25])
    x = np.array([[0.0, 0.3, 1.7], [0.25, -0.4, 2.0]])
    for j in (2, kappa.shape[1] - 1):  # the layers' largest and last waves
        dead = kappa.copy()
        dead[:, j] = 0.0
        lat = solve_lattice(rail, dead, rho, SPACING, secular=True)
        got = lat.rail_responses(zeta, x, *lat.amplitudes(zeta))
        keep = np.arange(kappa.shape[1]) != j
        less = solve_lattice(rail, kappa[:, keep], rho[:, keep], SPACING, secular=True)
        want = less.rail_responses(zeta, x, *less.amplitudes(zeta))
        np.testing.assert_allclose(got, want, rtol=1e-10)
        at_pole = (lat.near == j) & (lat.gap == 0.0)  # lambda = rho_j exactly
        assert np.all(at_pole.sum(axis=1) == 1)


def test_receptance_does_not_depend_on_the_frequency_grid(track):
    """The layers' kernel keeps, at every frequency of a grid, as many waves as its
    highest frequency needs (the rectangular (nf, J) layout): at 0.05-21 Hz the extra
    waves have weights ~1e-12 of the largest and ratios down to 1e-13 per bay (poles
    ``p ~ 1e13``, eigenvalue errors ~1e-3). Each frequency alone (fewer waves) must
    give the same receptance to the kernel's truncation: waves below
    ``WAVE_TOLERANCE`` = 1e-7 of H(0) at the next seat, measured 2.1e-8 (rtol 1e-6).
    Before, 4e6 times too large at 0.05 Hz."""
    f = np.array([0.05, 1.0, 21.0, 300.0, 2000.0])
    track._cache = None
    grid = track.point_receptance(f, [0.0, 0.3])
    assert track.lattice(f).rho.shape[1] > 15  # the waves the grid's top needs
    for i in range(f.size):
        track._cache = None
        alone = track.point_receptance(f[i : i + 1], [0.0, 0.3])[0]
        np.testing.assert_allclose(grid[i], alone, rtol=1e-6)
