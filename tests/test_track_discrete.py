"""Rail on discrete supports: exact lattice solution against independent references.

The independent references live here: a state-space transfer matrix of the Timoshenko
rail (scipy.linalg.expm of the first-order system, Pestel & Leckie 1963) for the
Floquet multipliers, a finite rail built from the exact element dynamic stiffness
matrices of the same system (a spectral finite-element model, Doyle 1997) for the
receptances and the pinned-pinned resonance, the truncated direct solution of Grassie
et al. (1982) (:mod:`solver.track.reference`), and closed forms.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm, solve_banded

from solver.scenario import Mass, Rail, SlabBeam, Spring, Track
from solver.track import build_track
from solver.track.beam import pinned_pinned_frequency
from solver.track.reference import truncated_receptance
from solver.track.support import layers, two_layer_stiffness

EI = 210e9 * 3055e-8
AREA = 76.84e-4
M_RAIL = 60.34
KGA = 0.4 * 81e9 * AREA
RHO_I = M_RAIL / AREA * 3055e-8
TIMO = Rail(EI, M_RAIL, 0.01, "timoshenko", KGA, RHO_I)
EULER = Rail(EI, M_RAIL, 0.01)

# the ballasted scenario (wheel-flat study's track), SI
BALLASTED = Track(
    "ballasted",
    "discrete",
    TIMO,
    Spring(100e6, 12e3),
    sleeper_spacing=0.6,
    sleeper=Mass(160.0),
    ballast=Spring(50e6, 60e3),
)
# the slab scenario: pads on a slab beam with embedded sleeper blocks, SI
SLAB = Track(
    "slab_beam",
    "discrete",
    TIMO,
    Spring(40e6, 8e3),
    sleeper_spacing=0.65,
    sleeper=Mass(30.0),
    slab_beam=SlabBeam(5.5e7, 840.0, 0.02),
    slab_support=Spring(1.6e8, loss_factor=0.2, per_seat=False),
)


def with_(track: Track, **changes) -> Track:
    from dataclasses import replace

    return replace(track, **changes)


# --------------------------------------------------------------------------------------
# Independent reference: state-space transfer matrices of the Timoshenko rail


def rail_state_matrix(rail: Rail, omega: float) -> np.ndarray:
    """d/dx (w, psi, M, Q) for the Timoshenko rail (Pestel & Leckie 1963).

    ``M = EI psi'``, ``Q = kGA (w' - psi)``, ``M' = -Q - rho I w^2 psi``,
    ``Q' = -m w^2 w`` (no load), moduli with the loss factor.
    """
    ei = rail.bending_stiffness * (1 + 1j * rail.loss_factor)
    euler = rail.theory == "euler"  # no shear flexibility, no rotary inertia
    shear = 0.0 if euler else 1 / (rail.shear_stiffness * (1 + 1j * rail.loss_factor))
    rotary = 0.0 if euler else rail.rotary_inertia
    return np.array(
        [
            [0, 1, 0, shear],
            [0, 0, 1 / ei, 0],
            [0, -rotary * omega**2, 0, -1],
            [-rail.mass_per_length * omega**2, 0, 0, 0],
        ],
        dtype=complex,
    )


def cell_multipliers(track: Track, omega: float) -> np.ndarray:
    """Eigenvalues inside the unit circle of one sleeper bay's transfer matrix."""
    spacing = track.sleeper_spacing
    lay = layers(track, per_seat=True)
    a_rail = rail_state_matrix(track.rail, omega)
    if track.model != "slab_beam":
        k = two_layer_stiffness(lay, np.array([omega]))[0]
        seat = np.eye(4, dtype=complex)
        seat[3, 0] = k  # the reaction k w: jump of the shear force at the seat
        cell = expm(a_rail * spacing) @ seat
    else:
        slab = track.slab_beam
        eis = slab.bending_stiffness * (1 + 1j * slab.loss_factor)
        kf = lay.slab_support.complex_stiffness(omega)
        a_slab = np.zeros((4, 4), complex)
        a_slab[0, 1] = a_slab[1, 2] = a_slab[2, 3] = 1.0
        a_slab[3, 0] = (
            -(kf - slab.mass_per_length * omega**2) / eis
        )  # EI u'''' + (kf - m w^2) u = 0
        a = np.zeros((8, 8), complex)
        a[:4, :4], a[4:, 4:] = a_rail, a_slab
        kp = lay.pad.complex_stiffness(omega)
        seat = np.eye(8, dtype=complex)
        seat[3, 0] += kp  # rail shear force jumps by R = kp (w - u)
        seat[3, 4] -= kp
        seat[7, 0] += kp / eis  # slab: EI jump of u''' = R + m_b w^2 u
        seat[7, 4] += (-kp + lay.sleeper_mass * omega**2) / eis
        cell = expm(a * spacing) @ seat
    lam = np.linalg.eigvals(cell)
    return np.sort_complex(lam[np.abs(lam) < 1])


@pytest.mark.parametrize(
    "track",
    [BALLASTED, SLAB, with_(BALLASTED, rail=EULER)],
    ids=["ballasted", "slab", "ballasted-euler"],
)
def test_floquet_multipliers_match_transfer_matrix_eigenvalues(track):
    """Floquet multipliers from the lattice symbol vs eigenvalues of the bay's transfer
    matrix (Mead 1970: the propagation constants of a periodic structure).

    Two independent routes to the same numbers (Green's-function symbol zeros vs the
    state-space matrix exponential); expm is accurate to ~1e-12 here, so 1e-7 relative
    catches any wrong root or branch.
    """
    t = build_track(track)
    f = np.array([5.0, 60.0, 250.0, 700.0, 1000.0, 1500.0, 2000.0])
    lam = t.floquet_multipliers(f)
    for i, fi in enumerate(f):
        ref = cell_multipliers(track, 2 * np.pi * fi)
        got = np.sort_complex(lam[i])
        assert np.allclose(got, ref, rtol=1e-7, atol=1e-9), (fi, got, ref)


def element_dynamic_stiffness(rail: Rail, omega: float, length: float) -> np.ndarray:
    """Exact (spectral) element dynamic stiffness [w0, psi0, w1, psi1] of a rail segment.

    From the transfer matrix ``T = expm(A l)`` partitioned into displacements
    ``(w, psi)`` and forces ``(M, Q)``; end loads ``F0 = -Q(0)``, ``C0 = -M(0)``,
    ``F1 = Q(l)``, ``C1 = M(l)`` (Doyle 1997, ch. 3).
    """
    t = expm(rail_state_matrix(rail, omega) * length)
    t11, t12, t21, t22 = t[:2, :2], t[:2, 2:], t[2:, :2], t[2:, 2:]
    swap = np.array([[0, 1], [1, 0]])
    inv12 = np.linalg.inv(t12)
    k = np.zeros((4, 4), complex)
    k[:2, :2] = swap @ inv12 @ t11
    k[:2, 2:] = -swap @ inv12
    k[2:, :2] = swap @ (t21 - t22 @ inv12 @ t11)
    k[2:, 2:] = swap @ t22 @ inv12
    return k


def finite_rail_receptance(track: Track, f: np.ndarray, at_mid_span: bool, bays: int = 400):
    """Point receptance of a finite rail of ``bays`` sleeper bays on the seat springs.

    Nodes at seats and mid-spans, exact element matrices, free ends, the load in the
    middle of the rail (above a seat or at mid-span); banded solve (scipy). With 400
    bays (240 m) waves reflected at the ends have travelled 240 m: at the lowest decay
    rate of the ballasted track (0.56 dB/m near 1070 Hz) they are 130 dB down.
    """
    spacing = track.sleeper_spacing
    lay = layers(track, per_seat=True)
    nodes = 2 * bays + 1
    ndof = 2 * nodes
    load = bays + (1 if at_mid_span else 0)
    out = np.empty(f.size, complex)
    for i, fi in enumerate(f):
        omega = 2 * np.pi * fi
        ke = element_dynamic_stiffness(track.rail, omega, spacing / 2)
        assert np.allclose(ke, ke.T, rtol=1e-8, atol=1e-6 * abs(ke).max())
        band = np.zeros((7, ndof), complex)  # 3 bands above and below the diagonal
        for e in range(nodes - 1):
            for r in range(4):
                for c in range(4):
                    band[3 + r - c, 2 * e + c] += ke[r, c]
        kseat = two_layer_stiffness(lay, np.array([omega]))[0]
        band[3, np.arange(0, ndof, 4)] += kseat
        rhs = np.zeros(ndof, complex)
        rhs[2 * load] = 1.0
        out[i] = solve_banded((3, 3), band, rhs)[2 * load]
    return out


def test_receptance_matches_finite_spectral_element_rail():
    """Point receptances above a sleeper and at mid-span vs a spectral finite-element
    model of a 240 m rail on 400 discrete supports (ballasted scenario data).

    Both are exact for their structure; they differ only by the waves reflected at the
    finite rail's ends (> 100 dB down) and round-off: 1e-6.
    """
    t = build_track(BALLASTED)
    f = np.array([30.0, 120.0, 400.0, 800.0, 1000.0, 1070.0, 1300.0, 1900.0])
    for mid in (False, True):
        x = 0.3 if mid else 0.0
        got = t.transfer_receptance(f, x, [x])[:, 0]
        ref = finite_rail_receptance(BALLASTED, f, at_mid_span=mid)
        assert np.max(np.abs(got / ref - 1)) < 1e-6, (mid, got / ref)


def test_pinned_pinned_peak_matches_finite_element_rail():
    """Frequency of the mid-span receptance peak near pinned-pinned (ballasted scenario)
    vs the same peak of the spectral-FE finite rail, 2 % (Thompson 2009, sec. 3.6:
    ~1 kHz for UIC 60 at 0.6 m). Also the trend: at that frequency the receptance above
    a sleeper is several times smaller than at mid-span.
    """
    f = np.arange(950.0, 1200.0, 5.0)
    t = build_track(BALLASTED)
    mid = np.abs(t.transfer_receptance(f, 0.3, [0.3])[:, 0])
    above = np.abs(t.transfer_receptance(f, 0.0, [0.0])[:, 0])
    ref = np.abs(finite_rail_receptance(BALLASTED, f, at_mid_span=True))
    f_pp, f_ref = f[np.argmax(mid)], f[np.argmax(ref)]
    assert abs(f_pp / f_ref - 1) < 0.02
    assert mid.max() > 3 * above[np.argmax(mid)]


def test_pinned_pinned_frequency_with_rigid_supports_is_simply_supported_span():
    """Very stiff pads: the mid-span peak is the first mode of a simply supported
    Timoshenko span (Timoshenko 1921 frequency equation, closed form), within 2 %
    (the 1 Hz grid and the residual pad flexibility move it by < 0.5 %).
    """
    stiff = Track("rigid_base", "discrete", TIMO, Spring(1e11, loss_factor=0.02), 0.6)
    t = build_track(stiff)
    f_ref = pinned_pinned_frequency(TIMO, 0.6)
    f = np.arange(0.8 * f_ref, 1.2 * f_ref, 1.0)
    mid = np.abs(t.transfer_receptance(f, 0.3, [0.3])[:, 0])
    assert abs(f[np.argmax(mid)] / f_ref - 1) < 0.02
    assert t.attrs["pinned_pinned_frequency_Hz"] == pytest.approx(f_ref)
    # Euler check of the closed form itself: (pi/L)^2 sqrt(EI/m) / 2 pi
    euler = pinned_pinned_frequency(EULER, 0.6)
    assert euler == pytest.approx((np.pi / 0.6) ** 2 * np.sqrt(EI / M_RAIL) / (2 * np.pi))


@pytest.mark.parametrize(
    ("track", "tol"), [(BALLASTED, 1e-8), (SLAB, 3e-6)], ids=["ballasted", "slab"]
)
def test_infinite_lattice_matches_truncated_direct_solution(track, tol):
    """Exact lattice vs the N-sleeper direct solve of Grassie et al. (1982).

    The truncated model's error is its end reflections, which decay geometrically with
    N: going from N = 100 to N = 200 it must shrink at least tenfold, towards the
    lattice solution (measured at N = 200: 1e-10 ballasted, 1e-6 slab, whose waves
    near 350-900 Hz decay slowest). Load above a seat and inside a bay, responses in
    other bays on both sides.
    """
    t = build_track(track)
    f = np.array([3.0, 90.0, 350.0, 900.0, 1600.0])
    x = np.array([0.0, 0.13, 0.3, 0.6, 1.1, -0.45, -2.0, 4.2])
    for xl, sizes in ((0.21, (100, 200)), (0.0, (200,))):
        got = t.transfer_receptance(f, xl, x)
        errors = []
        for n in sizes:
            ref = truncated_receptance(track, f, xl, x, n)
            scale = np.abs(ref).max(axis=1, keepdims=True)
            errors.append(np.max(np.abs(got - ref) / scale))
        assert errors[-1] < tol, (xl, errors)
        assert len(errors) == 1 or errors[1] < 0.1 * errors[0], (xl, errors)


def test_low_frequency_discrete_tends_to_continuous():
    """Below ~100 Hz the discretely supported rail behaves as the continuously
    supported one with smeared supports (Knothe & Grassie 1993; Thompson 2009, 3.6).

    Ballasted scenario data (beta L = 0.7 at 0 Hz): every position in the bay within
    3 % (the discreteness is a ~1-2 % effect, measured), the bay average within 1 %.
    """
    disc = build_track(BALLASTED)
    cont = build_track(with_(BALLASTED, support="continuous"))
    f = np.array([0.0, 2.0, 20.0, 60.0, 100.0])
    xs = np.linspace(0.0, 0.6, 13)[:-1]
    point = disc.point_receptance(f, xs)
    ref = cont.transfer_receptance(f, 0.0, [0.0])
    assert np.max(np.abs(point / ref - 1)) < 0.03
    assert np.max(np.abs(point.mean(axis=1) / ref[:, 0] - 1)) < 0.01


def test_slab_discrete_tends_to_slab_continuous_at_low_frequency():
    """Discrete pads on the slab beam vs the smeared double beam, below 60 Hz: 3 %."""
    disc = build_track(SLAB)
    cont = build_track(with_(SLAB, support="continuous"))
    f = np.array([0.0, 5.0, 30.0, 60.0])
    point = disc.point_receptance(f, np.array([0.0, 0.325]))
    ref = cont.transfer_receptance(f, 0.0, [0.0])
    assert np.max(np.abs(point / ref - 1)) < 0.03


def test_static_discrete_with_dense_supports_is_winkler():
    """Static rail on closely spaced springs (spacing 0.05 m, beta L = 0.05) vs the
    Winkler closed form ``P / (8 EI b^3) e^{-b|x|} (cos b x + sin b|x|)`` with
    ``k = k_seat / L`` (Hetenyi 1946): the discreteness error is ~ (beta L)^2 / 10,
    tolerance 0.1 %. Checks the static solver (free-beam influence + rigid motion).
    """
    rail = Rail(EI, M_RAIL)
    k_len = 5.0e7
    spacing = 0.05
    track = Track("rigid_base", "discrete", rail, Spring(k_len * spacing), spacing)
    t = build_track(track)
    b = (k_len / (4 * EI)) ** 0.25
    x = np.linspace(0.0, 5.0, 11)
    ref = np.exp(-b * x) * (np.cos(b * x) + np.sin(b * x)) / (8 * EI * b**3)
    got = t.transfer_receptance(np.array([0.0]), 0.0, x)[0]
    assert np.max(np.abs(got - ref)) < 1e-3 * ref[0]


def test_static_solution_continues_the_dynamic_one():
    """f = 0 (direct static solve) and f = 0.05 Hz (lattice) agree to 1e-5.

    Hysteretic damping only (viscous damping would add i w c / k ~ 1e-4 at 0.05 Hz), so
    the difference is the inertia, (0.05 / 100)^2 ~ 3e-7: 1e-5 checks that the two
    independent solutions agree, for the ballasted and the slab track.
    """
    ballasted = with_(
        BALLASTED, pad=Spring(100e6, loss_factor=0.2), ballast=Spring(50e6, loss_factor=1.0)
    )
    slab = with_(SLAB, pad=Spring(40e6, loss_factor=0.2))
    for track in (ballasted, slab):
        t = build_track(track)
        x = np.array([0.0, 0.2, 0.6, 1.5, -0.9])
        a = t.transfer_receptance(np.array([0.0, 0.05]), 0.17, x)
        assert np.max(np.abs(a[0] - a[1])) < 1e-5 * abs(a[0, 0])


@pytest.mark.parametrize("track", [BALLASTED, SLAB], ids=["ballasted", "slab"])
def test_discrete_receptances_are_reciprocal_and_periodic(track):
    """Maxwell-Betti: alpha(a -> b) = alpha(b -> a); periodicity: shifting load and
    response by one sleeper spacing changes nothing. Exact identities, 1e-9.
    """
    t = build_track(track)
    f = np.array([0.0, 10.0, 150.0, 800.0, 1100.0, 2000.0])
    pts = np.array([0.07, 0.4, 1.37, -0.83, 5.3])
    m = t.receptance_matrix(f, pts)
    scale = np.abs(m).max()
    assert np.max(np.abs(m - np.swapaxes(m, 1, 2))) < 1e-9 * scale
    shifted = t.receptance_matrix(f, pts + 3 * track.sleeper_spacing)
    assert np.max(np.abs(shifted - m)) < 1e-9 * scale


def test_mid_span_and_sleeper_receptances_differ_near_pinned_pinned_only():
    """Trend of Thompson (2009), fig. 3.13: above a sleeper and at mid-span the point
    receptances agree in magnitude within 5 % below 200 Hz (measured 0.1-4.7 %), while
    near the pinned-pinned frequency the mid-span one peaks and the one above the
    sleeper has a minimum, both within 3 % of the simply supported span's frequency.
    """
    t = build_track(BALLASTED)
    low = np.abs(t.point_receptance(np.array([20.0, 50.0, 100.0, 150.0]), [0.0, 0.3]))
    assert np.max(np.abs(low[:, 1] / low[:, 0] - 1)) < 0.05
    f = np.arange(900.0, 1250.0, 2.0)
    pr = np.abs(t.point_receptance(f, np.array([0.0, 0.3])))
    f_pp = t.attrs["pinned_pinned_frequency_Hz"]
    assert abs(f[np.argmax(pr[:, 1])] / f_pp - 1) < 0.03
    assert abs(f[np.argmin(pr[:, 0])] / f_pp - 1) < 0.03


def test_very_stiff_slab_support_is_rigid_base():
    """Discrete pads on a slab on a support 1e7 x stiffer than the pads: the slab stays
    still and the rail is on pads on a rigid base; agreement to 1e-4.
    """
    stiff = with_(SLAB, slab_support=Spring(1e15, per_seat=False), sleeper=None)
    rigid = Track("rigid_base", "discrete", TIMO, SLAB.pad, SLAB.sleeper_spacing)
    f = np.array([0.0, 20.0, 300.0, 950.0, 1800.0])
    x = np.array([0.0, 0.3, 1.2])
    a = build_track(stiff).transfer_receptance(f, 0.1, x)
    b = build_track(rigid).transfer_receptance(f, 0.1, x)
    assert np.max(np.abs(a - b)) < 1e-4 * np.abs(b).max()


def test_far_field_is_the_least_attenuated_floquet_wave():
    """Far from the load only the least attenuated free wave is left, so one sleeper bay
    further the transfer receptance is multiplied by its Floquet multiplier (Mead 1970).

    Above 300 Hz the other wave is evanescent (|lambda| < 0.4 per bay against > 0.7,
    25 bays: < 1e-7); 1e-5. Also: the decay rate -20 log10|lambda| / L of the scenario
    track is at least 0.5 dB/m at every frequency (its minimum, 0.56 dB/m, near 1070 Hz).
    """
    t = build_track(BALLASTED)
    f = np.arange(300.0, 2001.0, 50.0)
    r = t.transfer_receptance(f, 0.0, np.array([15.0, 15.6]))
    lam = t.floquet_multipliers(f)
    lam_max = lam[np.arange(f.size), np.argmax(np.abs(lam), axis=1)]
    assert np.max(np.abs(r[:, 1] / r[:, 0] / lam_max - 1)) < 1e-5
    assert np.min(-20 * np.log10(np.abs(lam_max)) / 0.6) > 0.5


TRACKS = {
    "ballasted": BALLASTED,
    "ballasted-euler": with_(BALLASTED, rail=EULER),
    "slab": SLAB,
    "slab-euler": with_(SLAB, rail=EULER),
    "rigid-lossless-euler": Track("rigid_base", "discrete", Rail(EI, M_RAIL), Spring(1e8), 0.6),
    "rigid-lossless-timoshenko": Track(
        "rigid_base", "discrete", with_(TIMO, loss_factor=0.0), Spring(1e8), 0.6
    ),
}


@pytest.mark.parametrize("name", list(TRACKS))
def test_point_receptances_are_passive_up_to_10_khz(name):
    """A passive track absorbs power at every position and frequency: with
    ``exp(+i w t)`` the input power ``w |F|^2 (-Im alpha) / 2`` is >= 0
    (Thompson 2009, sec. 3.4), through the Timoshenko second cut-on (5.1 kHz).
    For lossless tracks this holds only with the outgoing (radiating) Floquet waves,
    so it checks the wave selection. Exact inequality; 1e-12 |alpha| allows round-off.
    """
    track = TRACKS[name]
    t = build_track(track)
    f = np.geomspace(0.5, 10000.0, 240)
    alpha = t.point_receptance(f, np.linspace(0.0, track.sleeper_spacing, 7))
    assert np.all(np.isfinite(alpha))
    assert np.all(alpha.imag <= 1e-12 * np.abs(alpha))


@pytest.mark.parametrize("track", [BALLASTED, SLAB], ids=["ballasted", "slab"])
def test_compiled_and_vectorised_lattice_sums_agree(track):
    """The numba loop (large requests) and the numpy blocks (small ones) evaluate the
    same closed form with differently arranged factors: agreement to 1e-10 of the point
    receptance, for several loads and unsorted responses on both sides.
    """
    t = build_track(track)
    f = np.array([0.5, 40.0, 300.0, 1000.0, 2500.0])
    lat = t.lattice(f)
    zeta = np.array([0.0, 0.2, 0.5])
    x = np.array([[3.1, -0.4, 0.0, 0.25, 0.6, -7.3, 12.0, 0.55]]) + np.zeros((3, 1))
    rp, rm = lat.amplitudes(zeta)
    a = lat.rail_responses(zeta, x, rp, rm, compiled=True)
    b = lat.rail_responses(zeta, x, rp, rm, compiled=False)
    scale = np.abs(b).max(axis=2, keepdims=True)
    assert np.max(np.abs(a - b) / scale) < 1e-10


def test_decay_rate_tends_to_continuous_at_low_frequency():
    """Track decay rate (Thompson 2009, sec. 3.4) of the ballasted scenario, discrete vs
    smeared continuous support: within 1 % up to 100 Hz (measured 0.2-0.5 %), where the
    waves are much longer than the sleeper spacing; the 0 Hz value (the lattice at
    1e-3 Hz) included.
    """
    disc = build_track(BALLASTED)
    cont = build_track(with_(BALLASTED, support="continuous"))
    f = np.array([0.0, 5.0, 20.0, 50.0, 100.0])
    assert np.allclose(disc.decay_rate(f), cont.decay_rate(f), rtol=0.01)
    assert np.all(disc.decay_rate(f) > 0)


def test_offset_receptances_are_transfer_receptances():
    """``offset_receptances`` (loads at x_l, responses at x_l + d) is the same as
    ``transfer_receptance`` per load, bit for bit up to round-off (1e-12), 0 Hz incl."""
    for track in (BALLASTED, with_(BALLASTED, support="continuous")):
        t = build_track(track)
        f = np.array([0.0, 30.0, 900.0])
        loads = np.array([-0.7, 0.05, 0.33, 4.1])
        d = np.array([-1.0, 0.0, 0.2, 2.5])
        got = t.offset_receptances(f, loads, d)
        for i, xl in enumerate(loads):
            ref = t.transfer_receptance(f, xl, xl + d)
            assert np.allclose(got[:, i], ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())


@pytest.mark.parametrize("track", [BALLASTED, SLAB], ids=["ballasted", "slab"])
def test_bay_amplitudes_are_the_amplitudes_on_the_bay_grid(track):
    """Lattice.bay_amplitudes (the seat forces' 32 load positions per bay: the rail's
    exponentials read from one table, (3) by the inverses of its two J x J matrices)
    equals Lattice.amplitudes (batched LU solves) at ``q L / 32``, to 1e-12 of the
    largest amplitude at each frequency from 1 Hz to 25 kHz (measured 1.5e-13
    ballasted, 1.7e-13 slab: ``e^(-mu (L - zeta))`` from ``(32 - q) L / 32``, ~1e-16
    |mu L| of round-off in the argument, and the inverses' products, whose halved sum
    and difference cancel where the two matrices' inverses nearly agree).
    """
    t = build_track(track)
    lat = t.lattice(np.geomspace(1.0, 25e3, 300))
    n = 32
    want = lat.amplitudes(t.spacing / n * np.arange(n))
    got = lat.bay_amplitudes(n)
    for g, w in zip(got, want, strict=True):
        assert g.shape == w.shape
        scale = np.abs(w).max(axis=(1, 2), keepdims=True)
        assert np.max(np.abs(g - w) / scale) < 1e-12


@pytest.mark.parametrize("track", [BALLASTED, SLAB], ids=["ballasted", "slab"])
def test_bay_amplitudes_by_phase_are_bay_amplitudes_bitwise(track):
    """Lattice.bay_amplitudes_by_phase (the seat forces' layout, made a chunk of
    frequencies at a time) is Lattice.bay_amplitudes transposed to (phase, wave,
    frequency), bit for bit, with chunks that do and do not divide the grid (300
    frequencies: 7 chunks of 45 and one of 30; one chunk of all)."""
    t = build_track(track)
    lat = t.lattice(np.geomspace(1.0, 25e3, 300))
    want = [np.ascontiguousarray(r.transpose(2, 1, 0)) for r in lat.bay_amplitudes(32)]
    for chunk in (45, 300):
        got = lat.bay_amplitudes_by_phase(32, chunk)
        for g, w in zip(got, want, strict=True):
            assert g.flags.c_contiguous
            assert np.array_equal(g.view(np.uint64), w.view(np.uint64))


@pytest.mark.parametrize("track", [BALLASTED, SLAB], ids=["ballasted", "slab"])
def test_bay_amplitudes_rail_table_is_the_phases_exponentials_bitwise(track):
    """bay_amplitudes_by_phase's rail_table (the slab seat forces' A u) holds
    e^(-mu zeta_q) at the phases zeta_q = (L / 32) q as (phase, rail wave, frequency),
    bit for bit the exponentials of those phases (what _rail_terms made itself), with
    chunks that do and do not divide the grid; the amplitudes unchanged."""
    t = build_track(track)
    lat = t.lattice(np.geomspace(1.0, 25e3, 300))
    phases = (t.spacing / 32) * np.arange(32)
    want = np.exp(-lat.rail.decay[:, :, None] * phases[None, None, :])
    want = np.ascontiguousarray(want.transpose(2, 1, 0))
    plain = lat.bay_amplitudes_by_phase(32)
    for chunk in (45, 300):
        table = np.empty((32, lat.n_rail, 300), complex)
        got = lat.bay_amplitudes_by_phase(32, chunk, rail_table=table)
        assert np.array_equal(table.view(np.uint64), want.view(np.uint64))
        for g, w in zip(got, plain, strict=True):
            assert np.array_equal(g.view(np.uint64), w.view(np.uint64))
