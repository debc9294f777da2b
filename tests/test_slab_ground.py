"""The finite slab on the ground: limits, convergence, reciprocity and the tram study's trends."""

from __future__ import annotations

import numpy as np
import pytest

from solver.ground import complex_medium, surface_green
from solver.scenario import Ground, Medium, Rail, SlabPlate, Spring, Track
from solver.slab_ground.model import Discretisation, SlabOnGround
from solver.slab_ground.rail_beam import BeamRail
from solver.slab_ground.rail_springs import SimplifiedRail

STIFF_SOIL = Medium(200.0, 400.0, 2000.0)  # nu = 1/3, G = 80 MPa, undamped (static tests)


def _gazetas(length: float, width: float, medium: Medium) -> float:
    """Gazetas (1991), Foundation Vibrations, Table 15.1: vertical static stiffness of a
    rigid rectangle 2L x 2B on a half-space, K_z = 2 G L / (1 - nu) (0.73 + 1.54 chi^0.75),
    chi = A_b / (4 L^2) [N/m]."""
    cm = complex_medium(medium)
    shear, nu = float(np.real(cm.shear_modulus)), float(np.real(cm.poisson_ratio))
    half_l, half_b = 0.5 * max(length, width), 0.5 * min(length, width)
    chi = (4.0 * half_l * half_b) / (4.0 * half_l**2)
    return 2.0 * shear * half_l / (1.0 - nu) * (0.73 + 1.54 * chi**0.75)


@pytest.mark.parametrize(("length", "width"), [(10.0, 10.0), (20.0, 10.0)])
def test_very_stiff_slab_is_a_rigid_foundation(length, width):
    """A 1 m slab with E = 1e13 Pa is rigid against an 80 MPa soil: its static stiffness
    under a central load must match Gazetas' rigid-rectangle formula (Gazetas 1991,
    Table 15.1), which fits rigorous solutions to a few per cent: tolerance 5 %. The
    Galerkin traction converges to the singular rigid-punch traction from below (a
    restricted traction space underestimates the stiffness, by the complementary-energy
    principle), so the stiffness must rise with the number of modes.
    """
    slab = SlabPlate(length, width, 1.0, 1e13, 0.2, 2500.0, 0.0, 0.0)
    stiffness = []
    for across in (1, 4, 8):
        model = SlabOnGround(
            slab, Ground(STIFF_SOIL), None, 0.0, Discretisation(min_modes_across=across)
        )
        w = model.point_receptance(np.array([0.0]), 0.0, 0.0)[0]
        stiffness.append(1.0 / w.real)
    assert np.all(np.diff(stiffness) > 0)
    assert stiffness[-1] == pytest.approx(_gazetas(length, width, STIFF_SOIL), rel=0.05)


def test_uniform_traction_stiffness_of_a_square():
    """With the single uniform-traction mode the stiffness is the force over the mean
    settlement of a uniformly loaded square, w_mean = 0.95 p B (1 - nu^2) / E with B the
    side (influence factor 0.95 for the mean of a flexible square: Bowles 1996, Foundation
    Analysis and Design, Table 5-2 footnote / Giroud 1968). The factor is tabulated to 2
    digits, so the tolerance is 1 %; this checks Gamma_00 (the quadrature of eq. (1))
    directly.
    """
    side = 10.0
    slab = SlabPlate(side, side, 1.0, 1e13, 0.2, 2500.0, 0.0, 0.0)
    model = SlabOnGround(slab, Ground(STIFF_SOIL), None, 0.0, Discretisation(min_modes_across=0))
    assert model.modes.count == 1
    w = model.point_receptance(np.array([0.0]), 0.0, 0.0)[0].real
    e_mod, nu = 2.0 * 80e6 * (1.0 + 1.0 / 3.0), 1.0 / 3.0
    w_mean = 0.95 * (1.0 / side**2) * side * (1.0 - nu**2) / e_mod
    assert w == pytest.approx(w_mean, rel=0.01)


def test_very_soft_slab_responds_locally_like_an_infinite_plate():
    """A thin slab (D = 3.6e7 N m) on the 80 MPa soil has the static plate-on-half-space
    length 1/k_c = (D (1 - nu) / G)^(1/3) = 0.67 m, six times less than the distance to
    the edges of an 8 x 8 m slab: it responds locally, as an infinite plate on the
    half-space, whose central deflection under a point load is
    w = F / (3 sqrt(3) D^(1/3) (G / (1 - nu))^(2/3)) (Biot 1937, J. Appl. Mech. 4, A1-A7;
    from (1/2pi) int k dk / (D k^4 + G k / (1 - nu))). The modal sum converges as
    (k_c / K_m)^2 (truncation 0.7 % at K_m = 8 k_c) and the edges add < 1 %:
    tolerance 2.5 %; the result must also hardly depend on the slab size (8 vs 6 m: < 2 %).
    """
    cm = complex_medium(STIFF_SOIL)
    g = float(np.real(1.0 / cm.static_flexibility_factor()))
    values = []
    for side in (8.0, 6.0):
        slab = SlabPlate(side, side, 0.235, 30e9, 0.3, 2500.0, 0.0, 0.0)
        model = SlabOnGround(slab, Ground(STIFF_SOIL), None, 0.0, Discretisation(mode_factor=8.0))
        values.append(model.point_receptance(np.array([0.0]), 0.0, 0.0)[0].real)
    d = SlabPlate(8.0, 8.0, 0.235, 30e9, 0.3, 2500.0, 0.0, 0.0).bending_stiffness
    biot = 1.0 / (3.0 * np.sqrt(3.0) * d ** (1.0 / 3.0) * g ** (2.0 / 3.0))
    assert values[0] == pytest.approx(biot, rel=0.025)
    assert values[1] == pytest.approx(values[0], rel=0.02)


def test_weightless_ground_leaves_the_free_guided_plate():
    """A ground of density 1e-3 kg/m^3 (mu = 40 Pa) adds nothing: the slab's point
    receptance is the guided-edge plate's modal sum sum Phi^2 / (M_i (D* k^4 - rho h w^2))
    (Leissa 1969; the modes are exact for guided edges). The ground's residual stiffness is
    ~1e-7 of the plate's: tolerance 1e-4, at frequencies between the plate's resonances.
    The retained modes' sum (no residual flexibility: the omitted modes' part is
    tests/test_slab_residual.py's).
    """
    slab = SlabPlate(6.0, 3.0, 0.3, 30e9, 0.2, 2500.0, 0.02, 0.7)
    air = Ground(Medium(200.0, 400.0, 1e-3, 0.05, 0.05))
    d = Discretisation(mode_factor=2.0, residual_flexibility=False)
    model = SlabOnGround(slab, air, None, 100.0, d)
    f = np.array([7.0, 33.0, 90.0])
    x0, y0 = 0.7, 0.4
    phi = model.modes.shape([x0], [y0])[:, 0]
    p = (
        model.bending_stiffness * model.modes.wavenumber**4
        - model.mass_per_area * (2.0 * np.pi * f[:, None]) ** 2
    )
    plate = (phi**2 / (model.modes.norm * p)).sum(axis=1)
    assert np.allclose(model.point_receptance(f, x0, y0), plate, rtol=1e-4, atol=0.0)


SOFT = Medium(160.0, 600.0, 1200.0, 0.03, 0.03)
SMALL = SlabPlate(10.0, 4.0, 0.3, 25e9, 0.3, 2500.0, 0.03, 1.0)


def _rail(track_pad=102e6):
    return SimplifiedRail(
        Track(
            "slab_on_ground",
            "continuous",
            Rail(210e9 * 3055e-8, 60.0, 0.01),
            Spring(track_pad, 0.0, 0.25, per_seat=False),
        )
    )


def test_convergence_with_modes_and_quadrature():
    """Convergence of G_s at the rail seat (10 x 4 x 0.3 m slab, soft ground, design
    frequency 80 Hz, where the ground's Rayleigh wavenumber 3.3 rad/m is 2.5 x the slab's
    bending wavenumber, so the Rayleigh tie of the truncation sets K_m = 1.5 k_R).
    Against a run with 8 x k_b (382 modes): the defaults are within 4 % (complex, measured
    0.5 / 1.8 / 2.9 % at 20 / 45 / 80 Hz, the truncation error falling as ~K_m^-3), better
    than the plate rule alone (2.5 k_b: 8 % at 80 Hz); refining the radial quadrature
    (k_max x 2, panels x 1.5) and the angular rule (x 1.5) changes G_s by < 0.3 %.
    """
    f = np.array([0.0, 20.0, 45.0, 80.0])
    rail = _rail()

    def run(d):
        model = SlabOnGround(SMALL, Ground(SOFT), rail, 80.0, d)
        return model.slab_receptance(f, [0.5], [0.5, 3.0], exact=True)[:, 0, :], model

    base, m0 = run(Discretisation())
    plate_only, _ = run(Discretisation(rayleigh_factor=0.0))
    reference, m1 = run(Discretisation(mode_factor=8.0))
    finer, m2 = run(Discretisation(quadrature_factor=4.0, panel_factor=1.5, angular_factor=1.5))
    assert m0.modes.wavenumber_limit == pytest.approx(1.5 * m0.k_rayleigh)
    assert m1.modes.count > 4 * m0.modes.count
    assert m2.quadrature.k.size > 1.4 * m0.quadrature.k.size
    err = np.abs(base[:, 0] - reference[:, 0]) / np.abs(reference[:, 0])
    err_plate = np.abs(plate_only[:, 0] - reference[:, 0]) / np.abs(reference[:, 0])
    assert np.all(err < 0.04)
    assert err[-1] < 0.5 * err_plate[-1]
    assert np.allclose(finer, base, rtol=3e-3, atol=0.0)


def test_slab_receptance_is_reciprocal_and_interpolates():
    """The rail spreads load and response alike and Gamma is symmetric, so
    G_s(x1 -> x2) = G_s(x2 -> x1) to round-off (Maxwell-Betti reciprocity). The default
    path interpolates the internal grid (step 1 Hz here) with a cubic spline; between its
    nodes it must agree with the exact solve to < 1 % (radiation damping keeps the slab
    resonances wider than a few Hz on this soft ground).
    """
    model = SlabOnGround(SMALL, Ground(SOFT), _rail(), 60.0, internal_step=1.0)
    f = np.array([3.3, 17.5, 41.7])
    x = np.array([-2.0, 0.3, 4.0])
    exact = model.slab_receptance(f, x, x, exact=True)
    assert np.allclose(exact, np.swapaxes(exact, 1, 2), rtol=1e-9, atol=0.0)
    assert np.allclose(model.slab_receptance(f, x, x), exact, rtol=0.01, atol=0.0)
    # the rail-head receptance adds the pads' static receptance (springs in series)
    head = model.receptance_matrix(f, x[:1], x[:1])[:, 0, 0]
    pad = model.rail.receptance(f, [0.0])[:, 0]
    assert np.allclose(head, exact[:, 0, 0] + pad, rtol=0.01, atol=0.0)
    one = model.transfer_receptance(f, 0.3, x)
    assert np.allclose(one, model.receptance_matrix(f, [0.3], x)[:, 0, :], rtol=1e-12, atol=0.0)


@pytest.mark.parametrize("rail_model", ["simplified_springs", "viscous_pads", "beam"])
def test_offset_receptances_are_the_loads_one_by_one(rail_model):
    """``offset_receptances`` (the time domain's kernels: several loads, responses at the
    same offsets from each) shares the coupling solve, H's product and the frequency
    interpolation between the loads; each load's responses must be its own
    ``transfer_receptance`` to round-off of the shared products (several right-hand
    sides at once; bitwise on the tram slabs' point receptances)."""
    damping = 1e5 if rail_model == "viscous_pads" else 0.0
    track = Track(
        "slab_on_ground",
        "continuous",
        Rail(210e9 * 3055e-8, 60.0, 0.01),
        Spring(102e6, damping, 0.25, per_seat=False),
        rail_model="beam" if rail_model == "beam" else None,
    )
    rail = BeamRail(track) if rail_model == "beam" else SimplifiedRail(track)
    model = SlabOnGround(SMALL, Ground(SOFT), rail, 40.0, Discretisation(mode_factor=1.5),
                         internal_step=2.0)  # fmt: skip
    f = np.array([0.0, 3.3, 17.5, 40.0, 61.0])
    x = np.array([-2.0, 0.3, 0.31, 4.0])
    point = model.offset_receptances(f, x, np.zeros(1))[:, :, 0]
    one = np.stack([model.transfer_receptance(f, xi, [xi])[:, 0] for xi in x], axis=1)
    assert np.allclose(point, one, rtol=1e-12, atol=0.0)
    offsets = np.array([-0.6, 0.0, 0.45, 1.5])
    both = model.offset_receptances(f, x, offsets)
    one = np.stack([model.transfer_receptance(f, xi, xi + offsets) for xi in x], axis=1)
    assert np.allclose(both, one, rtol=1e-12, atol=0.0)


def test_far_ground_response_of_a_compact_slab_is_the_point_green_function():
    """A 2 x 2 m slab seen from 30-40 m at 2-5 Hz (wavelength 30-75 m) acts as a point
    force on the ground: the receiver response must be G_zz(r) of the surface Green's
    function (solver.ground.green, an independent real-axis Hankel transform) times the
    force the slab passes on, which at these frequencies is the applied unit force up to
    the slab's inertia (-rho h A w^2 w ~ 0.1 %). Size effects are O((k_R a)^2) ~ 0.5 %:
    tolerance 1 %.
    """
    slab = SlabPlate(2.0, 2.0, 0.5, 30e9, 0.2, 2500.0, 0.02, 0.0)
    ground = Ground(Medium(150.0, 300.0, 1800.0, 0.04, 0.04))
    model = SlabOnGround(slab, ground, None, 20.0)
    f = np.array([2.0, 5.0])
    points = np.array([[30.0, 0.0], [0.0, 40.0]])
    w = model.surface_response(f, points, x_load=0.0 + 1e-12)
    green = np.array([surface_green(ground, ff, np.array([30.0, 40.0])) for ff in f])
    assert np.allclose(w, green, rtol=0.01, atol=0.0)


def _tram_slab_receptance(medium: Medium) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    slab = SlabPlate(28.0, 6.6, 0.4, 25e9, 0.3, 2500.0, 0.03, 1.65)
    rail = SimplifiedRail(
        Track(
            "slab_on_ground",
            "continuous",
            Rail(210e9 * 3055e-8, 7800.0 * 76.84e-4, 0.01),
            Spring(102e6, 0.0, 0.25, per_seat=False),
        )
    )
    model = SlabOnGround(
        slab, Ground(medium), rail, 200.0, Discretisation(mode_factor=1.2, rayleigh_factor=0.0)
    )
    f = np.arange(4.0, 200.1, 4.0)
    g = model.slab_receptance(f, [0.0], [0.0], exact=True)[:, 0, 0]
    return f, g, rail.receptance(f, [0.0])[:, 0]


def test_tram_study_trends_soft_against_stiff_ground():
    """The tram study's slab/ground statements, for the 28 x 6.6 x 0.4 m slab:
    (1) on the soft ground (Cs 160 m/s) the slab receptance fluctuates by about 20 dB up
    to 200 Hz: here 18-26 dB (max/min of |G_s|, 4-200 Hz);
    (2) a stiffer ground (Cs 350 m/s, rho 2000 kg/m^3 assumed: the scenario files give
    only the soft one) gives a lower, flatter receptance: > 6 dB lower up to 25 Hz (the
    ground-controlled range; above it both tend to the slab's own plate receptance, so the
    gap closes), lower at every frequency, and a range at least 6 dB smaller;
    (3) the combined rail/slab/ground receptance 1/k_RP + G_s is dominated by the rail pad:
    |1/k_RP| > 2.5 |G_s| at every frequency on the soft ground (102 MN/m^2 pad).
    The coarse truncation (mode factor 1.2, no Rayleigh tie) keeps the test fast; the
    benchmark's converged run gives the same soft-ground range to 0.1 dB.
    """
    f, soft, pad = _tram_slab_receptance(SOFT)
    _, stiff, _ = _tram_slab_receptance(Medium(350.0, 700.0, 2000.0, 0.03, 0.03))
    db_soft, db_stiff = 20 * np.log10(np.abs(soft)), 20 * np.log10(np.abs(stiff))
    range_soft = db_soft.max() - db_soft.min()
    range_stiff = db_stiff.max() - db_stiff.min()
    assert 18.0 < range_soft < 26.0
    low = f <= 25.0
    assert np.all(db_soft[low] - db_stiff[low] > 6.0)
    assert np.all(db_soft > db_stiff)
    assert range_stiff < range_soft - 6.0
    assert np.all(np.abs(pad) > 2.5 * np.abs(soft))


def test_slab_on_a_layer_of_the_halfspace_material_is_the_slab_on_the_halfspace():
    """The slab model takes any layered ground through solver.ground.kernel; a 2 m layer of
    the half-space's own material must leave the slab receptance unchanged. The layer
    matrices reproduce the half-space kernel to ~1e-9 (test_ground_kernels), but the
    layered ground's surface waves are searched over [k_s,min, k_s,max] the same way, so
    agreement to 1e-6 checks the whole path (kernel dispatch, sub-intervals, weights).
    """
    f = np.array([0.0, 12.0, 40.0])
    layer = Medium(160.0, 600.0, 1200.0, 0.03, 0.03, thickness=2.0)
    d = Discretisation(mode_factor=1.5)
    half = SlabOnGround(SMALL, Ground(SOFT), _rail(), 40.0, d)
    layered = SlabOnGround(SMALL, Ground(SOFT, layers=(layer,)), _rail(), 40.0, d)
    a = half.slab_receptance(f, [0.0], [0.0, 2.0], exact=True)
    b = layered.slab_receptance(f, [0.0], [0.0, 2.0], exact=True)
    assert np.allclose(b, a, rtol=1e-6, atol=0.0)


def test_soft_layer_over_stiff_ground_raises_the_low_frequency_receptance():
    """A 3 m soft layer (Cs 160 m/s) over a stiff half-space (Cs 400 m/s) must give a
    static slab receptance between that of the slab on the stiff half-space alone and on
    the soft material alone (the layer adds compliance, the stiff base removes some),
    a limit ordering that holds for any elastic layering under a vertical load.
    """
    f = np.array([0.0])
    d = Discretisation(mode_factor=1.5)
    stiff = Medium(400.0, 800.0, 2000.0, 0.03, 0.03)
    layer = Medium(160.0, 600.0, 1200.0, 0.03, 0.03, thickness=3.0)
    w = [
        SlabOnGround(SMALL, g, _rail(), 40.0, d).slab_receptance(f, [0.0], [0.0], exact=True)
        for g in (Ground(stiff), Ground(stiff, layers=(layer,)), Ground(SOFT))
    ]
    w = [float(np.real(x[0, 0, 0])) for x in w]
    assert w[0] < w[1] < w[2]


def test_dynamic_slab_receptance_tends_to_the_static_one():
    """0 Hz uses the static kernel (1 - nu*)/(mu* k) and no pole sub-intervals; a dynamic
    solve at 0.02 Hz (k_s L = 0.008 for the 10 m slab) must agree with it to O(k_s L)
    (measured 0.1 % at the load, 0.3 % at 3 m, growing linearly with f): tolerance 1 %.
    """
    model = SlabOnGround(SMALL, Ground(SOFT), _rail(), 40.0, Discretisation(mode_factor=1.5))
    g = model.slab_receptance(np.array([0.0, 0.02]), [0.0], [0.0, 3.0], exact=True)
    assert np.allclose(g[1], g[0], rtol=0.01, atol=0.0)


@pytest.mark.parametrize("damping", [2e4, 1e5, 5e5])
def test_viscous_pad_spreading_interpolates_accurately(damping):
    """With viscous pad damping the rail's beta depends on frequency; on long grids the
    modal load spreading is spline-interpolated from a few frequencies. Against the closed
    form at every one of the 0-250 Hz internal frequencies it must agree to 1e-5 of its
    largest value for w c / k up to 8 (a strongly viscous pad), measured <= 4e-7.
    """
    track = Track(
        "slab_on_ground",
        "continuous",
        Rail(6.4e6, 60.0, 0.01),
        Spring(102e6, damping, 0.0, per_seat=False),
    )
    model = SlabOnGround(SMALL, Ground(SOFT), SimplifiedRail(track), 250.0, internal_step=0.5)
    f = model.internal_frequency
    x = np.array([0.0, 2.0, 4.9])
    interpolated = model._spread(f, x)
    k_n = model.n_values * np.pi / SMALL.length
    closed = np.swapaxes(model.rail.spread_modal(f, x, k_n, SMALL.length), 1, 2)
    assert np.abs(interpolated - closed).max() < 1e-5 * np.abs(closed).max()


def test_models_differing_only_in_the_rail_share_the_slab_ground_solution():
    """The overlaps and the rail-line modal receptance H do not depend on the rail; a
    model rebuilt with other pads on the same slab part (as the time domain does with
    viscous pads) reuses them (same objects), and its G_s still changes with the pad's
    load spreading. Nothing is shared behind the caller's back: a model built on its own
    has a slab part of its own (issue 15: no process-global cache)."""
    soft_pad = SlabOnGround(SMALL, Ground(SOFT), _rail(50e6), 40.0, internal_step=2.0)
    stiff_pad = soft_pad.with_rail(_rail(200e6))
    f = np.array([5.0, 20.0])
    a = soft_pad.slab_receptance(f, [0.0], [0.0])
    b = stiff_pad.slab_receptance(f, [0.0], [0.0])
    assert stiff_pad.base is soft_pad.base
    assert stiff_pad.overlaps is soft_pad.overlaps
    assert stiff_pad._internal_line() is soft_pad._internal_line()
    assert not np.allclose(a, b, rtol=1e-3, atol=0.0)
    alone = SlabOnGround(SMALL, Ground(SOFT), _rail(200e6), 40.0, internal_step=2.0)
    assert alone.base is not soft_pad.base and alone.base._overlaps is None
    np.testing.assert_allclose(alone.slab_receptance(f, [0.0], [0.0]), b, rtol=1e-12)
    with pytest.raises(ValueError, match="base"):
        SlabOnGround(SMALL, Ground(STIFF_SOIL), None, 40.0, base=soft_pad.base)


#: the 4 x 2 m slab on a 5 % damped soft ground of the mobility tests, designed to 40 Hz
SMALL_4X2 = SlabPlate(4.0, 2.0, 0.3, 25e9, 0.3, 2500.0, 0.03, 0.5)
DAMPED_SOFT = Ground(Medium(160.0, 600.0, 1200.0, 0.05, 0.05))

#: the tests that read ``small_slab_part`` run in one xdist worker (each worker that ran
#: one of them would build it, and the Cartesian kernel grid, again)
reads_small_slab_part = pytest.mark.xdist_group("test_slab_ground.small_slab_part")


class _CartesianKernel:
    """The ground kernel ``N(|k|)`` at one frequency on the uniform (k_x, k_y) grid of
    :func:`_cartesian_mobility` (``k1`` both ways, 0 outside ``|k| <= k_max``), evaluated
    once per grid and kept for the parity classes that read it. ``|k| = hypot(k_x, k_y)``
    is symmetric in its arguments (bitwise), so each k_y line is evaluated from the
    diagonal on and mirrored into its column: half the kernel evaluations (~5e6 points,
    ``k1`` is not symmetric about 0), each value the one the whole line gives (the
    kernel is elementwise)."""

    def __init__(self, model, frequency: float, spacing: float):
        k_max = model.quadrature.k_max
        self.k1 = k1 = np.arange(-k_max, k_max + 0.5 * spacing, spacing)
        upper = np.zeros((k1.size, k1.size), dtype=complex)
        for row in range(k1.size):
            kr = np.hypot(k1[row:], k1[row])
            inside = np.flatnonzero(kr <= k_max)
            upper[row, row + inside] = model.kernel.flexibility(frequency, kr[inside])
        self.rows = upper + np.triu(upper, 1).T  # + 0 on the diagonal and above: exact
        self.frequency, self.spacing = float(frequency), float(spacing)


@pytest.fixture(scope="module")
def small_slab_part():
    """The 4 x 2 m slab's part on the damped soft ground (overlaps computed once), and the
    Cartesian grid's kernel at 30 Hz, dk 0.02 rad/m (~0.4 s of CPU: 1.6e6 points), for the
    tests that read them (:data:`reads_small_slab_part`); nothing here is written to."""
    model = SlabOnGround(SMALL_4X2, DAMPED_SOFT, None, 40.0)
    return model, _CartesianKernel(model, 30.0, 0.02)


def _cartesian_mobility(model, grid: _CartesianKernel, idx):
    """Plain eq. (1) of solver.slab_ground.mobility: (k_x, k_y) trapezoid over
    |k| <= k_max on a uniform grid (``grid``: its kernel values), nothing else
    precomputed: ``sum_(k_y) Yt_i Yt_j sum_(k_x) N Xt_i Xt_j``, the inner sums of every
    k_y line and mode pair (i, j) one product of the kernel grid with the pairs'
    ``Xt_i Xt_j`` (its real and imaginary parts apart)."""
    from solver.slab_ground.plate_modes import mode_transform_1d

    modes, k1, spacing = model.modes, grid.k1, grid.spacing
    xt = mode_transform_1d(modes.n[idx], modes.length, k1)
    yt = mode_transform_1d(modes.m[idx], modes.width, k1)
    pairs_x = (xt[:, None, :] * xt[None, :, :]).reshape(-1, k1.size)  # (nc nc, nk)
    pairs_y = (yt[:, None, :] * yt[None, :, :]).reshape(-1, k1.size)
    inner = (grid.rows.real @ pairs_x.T) + 1j * (grid.rows.imag @ pairs_x.T)  # (nk, nc nc)
    out = np.einsum("pr,rp->p", pairs_y, inner).reshape(idx.size, idx.size)
    return out * spacing**2 / (4.0 * np.pi**2)


@reads_small_slab_part
@pytest.mark.parametrize("parity_class", [0, 3])
def test_cross_modal_mobility_matches_a_plain_cartesian_quadrature(small_slab_part, parity_class):
    """Gamma_ij = (1/4pi^2) int int N(|k|) conj(Phi^_i) Phi^_j d^2k (Parseval) by the
    radial product integration of precomputed angular overlaps, against the plain
    Cartesian trapezoidal rule (dk = 0.02 rad/m, 1.6e6 points) at 30 Hz on a 4 x 2 m slab
    and a 5 % damped soft ground: two independent quadratures of the same integral. The
    Cartesian rule's own error falls from ~4e-6 (dk 0.02) to ~5e-8 (dk 0.01), measured:
    tolerance 2e-5 of the largest entry, for the first 6 modes of the class.
    """
    from solver.slab_ground.mobility import mobility_matrices

    model, grid = small_slab_part
    idx = model.modes.classes[parity_class][:6]
    weights = model.quadrature.weights(model.kernel, np.array([grid.frequency]))
    mine = mobility_matrices(weights, model.overlaps)[parity_class][0][:6, :6]
    reference = _cartesian_mobility(model, grid, idx)
    assert np.abs(mine - reference).max() < 2e-5 * np.abs(reference).max()


def _tram_slab_part(design_frequency: float = 100.0) -> SlabOnGround:
    """The tram study's slab (28 x 6.6 x 0.4 m) on its stiff ground, no rail."""
    slab = SlabPlate(28.0, 6.6, 0.4, 25e9, 0.3, 2500.0, 0.03, 1.65)
    stiff = Ground(Medium(800.0, 1800.0, 2500.0, 0.03, 0.03))
    return SlabOnGround(slab, stiff, None, design_frequency)


@reads_small_slab_part
def test_tall_products_give_each_chunks_mobilities_bitwise(small_slab_part):
    """The internal grid's mobilities come from real products over PRODUCT_FREQUENCIES
    frequencies at once (mobility.weighted_products, unpacked per chunk): a row of a
    BLAS product does not depend on the other rows, so each chunk's Gamma is bitwise
    mobility_matrices' of that chunk alone (array_equal, no tolerance)."""
    from solver.slab_ground.mobility import mobility_matrices, unpack_products, weighted_products

    model, _ = small_slab_part
    weights = model.quadrature.weights(model.kernel, np.linspace(0.0, 40.0, 13))
    products = weighted_products(weights, model.overlaps)
    for rows in (slice(0, 5), slice(5, 13)):
        alone = mobility_matrices(weights[rows], model.overlaps)
        for both, gamma in zip(products, alone, strict=True):
            assert np.array_equal(unpack_products(both, rows).view(float), gamma.view(float))


def test_panel_summed_mobilities_are_the_kept_overlaps_sum():
    """A short grid on a large level sums Gamma panel by panel without keeping the
    overlaps (mobility.mobility_by_panel: memory O(nf nc^2)); it is the same sum as
    mobility_matrices on the kept overlaps, to round-off (1e-13 of the largest entry)."""
    from solver.slab_ground.mobility import mobility_by_panel, mobility_matrices

    model = _tram_slab_part(60.0)
    weights = model.quadrature.weights(model.kernel, np.array([0.0, 20.0, 60.0]))
    by_panel = mobility_by_panel(model.modes, model.quadrature, weights)
    kept = mobility_matrices(weights, model.overlaps)
    for a, b in zip(kept, by_panel, strict=True):
        assert np.abs(a - b).max() < 1e-13 * np.abs(a).max()


@pytest.mark.parametrize("medium", [SOFT, Medium(800.0, 1800.0, 2500.0, 0.03, 0.03)])
def test_line_pass_displacements_from_the_plate_rows_are_the_products(medium):
    """The line pass takes the unit line loads' modal displacements from eq. (1)'s plate
    rows, ``q = (F - M s) / (M p)`` (``SlabGround.class_displacements``), and the product
    ``Gamma s / M`` only for the modes where that difference cancels or ``p = 0`` (the
    rigid mode at 0 Hz, in the grid): H, and q and s of the reference load, against
    ``solve_chunks``' products, to round-off, on soft and stiff ground from 0 Hz: measured
    at most 1e-14 of each frequency's largest entry (tolerance 5e-14); without the
    fallback, 7e-13 on the stiff ground at 3 Hz (and not finite at 0 Hz)."""
    model = SlabOnGround(SMALL, Ground(medium), _rail(), 80.0)
    base = model.base
    f = np.array([0.0, 0.5, 3.0, 20.0, 55.0, 80.0])
    h, q, s, load = model._line_pass(f, 0.7)
    h_ref = np.empty_like(h)
    q_ref, s_ref = np.empty_like(q), np.empty_like(s)
    for sl, q_unit, s_unit in base.solve_chunks(f, base.line_rhs):
        h_ref[sl] = base.add_line_residual(f[sl], base.line_rhs.T[None] @ q_unit)
        q_ref[sl] = (q_unit @ load[sl][:, :, None])[:, :, 0]
        s_ref[sl] = (s_unit @ load[sl][:, :, None])[:, :, 0]
    for got, ref in ((h, h_ref), (q, q_ref), (s, s_ref)):
        assert np.all(np.isfinite(got))
        for i in range(f.size):  # each frequency against its own largest entry
            assert np.abs(got[i] - ref[i]).max() <= 5e-14 * np.abs(ref[i]).max(), f[i]


@reads_small_slab_part
def test_systems_from_the_products_are_numpys(small_slab_part):
    """The kept overlaps' systems of eq. (1) are built in one compiled pass from the real
    products (system.system_matrices, Fortran order, the complex product numpy's own FMA
    form), and Gamma is unpacked only where read (mobility.PackedMobility): each matrix is
    ``diag(p) Gamma + diag(M)`` as numpy forms it from the unpacked Gamma, to one rounding
    of each product's parts (bitwise where numpy's complex multiply is the FMA loop, as on
    AVX2; a CPU whose numpy loop rounds differently differs by an ulp, which a bitwise
    assertion would fail on while the solver's results agree to round-off), and
    PackedMobility's rows and whole are unpack_products' (array_equal, no tolerance)."""
    from solver.slab_ground.mobility import PackedMobility, unpack_products, weighted_products
    from solver.slab_ground.system import system_matrices

    model, _ = small_slab_part
    base = model.base
    f = np.array([0.0, 3.0, 17.0, 40.0, 41.5])
    products = weighted_products(base.quadrature.weights(base.kernel, f), base.overlaps)
    omega2 = (2.0 * np.pi * f) ** 2
    plate = np.asarray(base.plate_stiffness(f)).reshape(-1, 1)
    rows = slice(1, 4)
    for both, idx in zip(products, base.modes.classes, strict=True):
        gamma = unpack_products(both, rows)
        p = (plate * base.modes.wavenumber[idx] ** 4 - base.mass_per_area * omega2[:, None])[rows]
        norm = base.modes.norm[idx]
        ref = np.multiply(p[:, :, None], gamma)
        ref.reshape(3, -1)[:, :: idx.size + 1] += norm[None, :]
        out = np.empty(3 * idx.size**2, dtype=complex)
        mine = system_matrices(both, rows, p, norm, out)
        assert all(m.flags.f_contiguous for m in mine)
        mine = np.ascontiguousarray(mine)
        scale = np.abs(p)[:, :, None] * np.abs(gamma)
        scale.reshape(3, -1)[:, :: idx.size + 1] += np.abs(norm)[None, :]
        assert np.all(np.abs(mine - ref) <= 4 * np.finfo(float).eps * scale)
        lazy = PackedMobility(both, rows, idx.size)
        pick = np.array([0, idx.size - 1, idx.size // 2])
        assert np.array_equal(lazy.rows(pick).view(float), gamma[:, pick].view(float))
        assert np.array_equal(lazy.full().view(float), gamma.view(float))
