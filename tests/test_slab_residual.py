"""The residual flexibility of the slab's truncated modes (solver.slab_ground.residual):
the omitted modes' quasi-static part added to the retained modal sum."""

from __future__ import annotations

import numpy as np

from solver.scenario import Ground, Medium, Rail, SlabPlate, Spring, Track
from solver.slab_ground.model import Discretisation, SlabOnGround
from solver.slab_ground.plate_modes import truncate
from solver.slab_ground.rail_springs import SimplifiedRail

STIFF = Medium(800.0, 1800.0, 2500.0, 0.03, 0.03)  # the tram study's stiff ground
SOFT = Medium(160.0, 600.0, 1200.0, 0.03, 0.03)
PLAIN = Discretisation(residual_flexibility=False)


def _db(a, b):
    return np.abs(20.0 * np.log10(np.abs(a) / np.abs(b)))


def test_weightless_ground_corrected_sum_is_the_plates_full_modal_sum():
    """A ground of density 1e-3 kg/m^3 (mu = 40 Pa) leaves the free guided plate, whose
    point receptance is the modal sum sum Phi^2 / (M_i (D* k^4 - rho h w^2)) over ALL
    modes (Leissa 1969; the modes are exact for guided edges). The retained modes alone
    miss the tail (here 0.2 / 56 / 34 % at 7 / 33 / 90 Hz: 33 Hz is near an
    antiresonance, where the tail is most of the response); with the residual flexibility
    the model must give the full sum, summed here to 200 K_m (1e6 modes, the rest
    (1/200)^2 of the tail): measured 3e-5 / 7e-5 / 1.3e-5, tolerance 2e-4; the plain
    truncated sum is off by more than 100 x that."""
    slab = SlabPlate(6.0, 3.0, 0.3, 30e9, 0.2, 2500.0, 0.02, 0.7)
    air = Ground(Medium(200.0, 400.0, 1e-3, 0.05, 0.05))
    model = SlabOnGround(slab, air, None, 100.0, Discretisation(mode_factor=2.0))
    plain_d = Discretisation(mode_factor=2.0, residual_flexibility=False)
    plain = SlabOnGround(slab, air, None, 100.0, plain_d)
    f = np.array([7.0, 33.0, 90.0])
    x0, y0 = 0.7, 0.4
    full = truncate(slab.length, slab.width, 200.0 * model.modes.wavenumber_limit)
    phi = full.shape([x0], [y0])[:, 0]
    p = (
        model.bending_stiffness * full.wavenumber[None, :] ** 4
        - model.mass_per_area * (2.0 * np.pi * f[:, None]) ** 2
    )
    reference = (phi**2 / (full.norm * p)).sum(axis=1)
    error = np.abs(model.point_receptance(f, x0, y0) / reference - 1.0)
    assert error.max() < 2e-4
    assert np.abs(plain.point_receptance(f, x0, y0) / reference - 1.0).max() > 100 * 2e-4
    # the rail-line form X^T (H + H_res) X + the x-modes above H's is the same sum
    y_rail = slab.rail_lateral_position
    line = model.rail_line_point_receptance(f, x0, exact=True)
    assert np.allclose(line, model.point_receptance(f, x0, y_rail), rtol=1e-10, atol=0.0)


def _rail(pad=459e6):
    return SimplifiedRail(
        Track(
            "slab_on_ground",
            "continuous",
            Rail(210e9 * 3055e-8, 7800.0 * 76.84e-4, 0.01),
            Spring(pad, 0.0, 0.25, per_seat=False),
        )
    )


SMALL = SlabPlate(10.0, 4.0, 0.3, 25e9, 0.3, 2500.0, 0.03, 1.0)


def test_residual_leaves_converged_outputs_and_the_off_slab_field():
    """The correction adds only what the truncation left out. Soft ground (SMALL slab,
    40 Hz, stiff pad) against a plain sum with 3 x the mode wavenumber limit (9 x the
    modes; its own error ~1/9 of the defaults'): the off-slab field is the retained
    tractions', which the simplified rail's load does not change: identical to
    round-off; the rail-head receptance stays within 0.1 dB of the reference (measured
    0.04-0.07 dB, plain 0.04-0.08 dB); the slab's point receptance at 0 and 10 Hz, where
    the omitted modes' static part is the leading error, moves towards it (0.26 -> 0.09,
    0.23 -> 0.11 dB). (At 25-40 Hz on this soft ground the retained tractions' own
    convergence dominates: 0.14-0.20 dB either way.) The reference's internal grid is
    these frequencies alone (its rail-head receptance exact there, not interpolated from
    501 frequencies of 9 x the modes: the same at 0, 10 and 40 Hz, grid points either
    way, and 1.6e-10 relative at 25 Hz; ~1 s of CPU less), and its off-slab field,
    which nothing reads, is not computed."""
    f = np.array([0.0, 10.0, 25.0, 40.0])
    x0 = 0.5
    points = np.array([[0.0, 8.0], [1.0, 1.5]])
    levels = {}
    for name, d in (("corrected", Discretisation()), ("plain", PLAIN)):
        m = SlabOnGround(SMALL, Ground(SOFT), _rail(), 40.0, d)
        levels[name] = (
            m.transfer_receptance(f, x0, [x0])[:, 0],
            m.surface_response(f, points, x0, exact=True),
            m.rail_line_point_receptance(f, x0, exact=True),
        )
    (head_c, w_c, p_c), (_, w_p, p_p) = levels["corrected"], levels["plain"]
    d = Discretisation(7.5, 4.5, min_modes_across=12, residual_flexibility=False)
    reference = SlabOnGround(SMALL, Ground(SOFT), _rail(), 40.0, d, internal_grid=f)
    head_ref = reference.transfer_receptance(f, x0, [x0])[:, 0]
    p_ref = reference.rail_line_point_receptance(f, x0, exact=True)
    np.testing.assert_allclose(w_c[:, 0], w_p[:, 0], rtol=1e-12, atol=0.0)
    assert _db(head_c, head_ref).max() < 0.1
    assert np.all(_db(p_c, p_ref)[:2] < 0.5 * _db(p_p, p_ref)[:2])
