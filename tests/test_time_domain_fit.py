"""Causal rational models of receptances (solver.time_domain.vector_fit, .rational,
.causal_fit; issue 11), on which the time domain runs (tests/test_time_domain_causal_track.py)."""

from __future__ import annotations

import numpy as np
import pytest

from solver.time_domain.rational import foh_taps, recursive_convolution
from solver.time_domain.vector_fit import (
    PoleResidueModel,
    fit_error,
    fit_residues,
    fit_residues_passive_constant,
    vector_fit,
)
from tests.conftest import SCENARIOS

POLES = np.array([-5 + 628.3j, -5 - 628.3j, -50 + 5026.5j, -50 - 5026.5j, -300 + 0j])
RESIDUES = np.array([[1 + 2j], [1 - 2j], [3 - 1j], [3 + 1j], [10 + 0j]])


def _oscillator(k=1e8, m=200.0, c=2e4):
    """Single-degree-of-freedom receptance ``1 / (k - m w^2 + i w c)`` as poles/residues:
    ``p = -zeta w0 +- i w0 sqrt(1 - zeta^2)``, ``r = +-1 / (2 i m w_d)`` (e.g. Ewins,
    Modal testing, 2000, §2.2)."""
    w0 = np.sqrt(k / m)
    zeta = c / (2 * np.sqrt(k * m))
    wd = w0 * np.sqrt(1 - zeta**2)
    p = np.array([-zeta * w0 + 1j * wd, -zeta * w0 - 1j * wd])
    r = np.array([[1 / (2j * m * wd)], [-1 / (2j * m * wd)]])
    return PoleResidueModel(p, r, np.zeros(1)), (k, m, c)


def test_vector_fit_recovers_a_rational_function():
    """A known stable rational function with two complex pairs, a real pole and a direct
    term is recovered to rounding (Gustavsen & Semlyen 1999: exact for a rational
    function of the fitted order; measured 1e-14), poles stable."""
    true = PoleResidueModel(POLES, RESIDUES, np.array([1e-3]))
    f = np.linspace(1.0, 2000.0, 800)
    model = vector_fit(f, true(f), 6)
    assert model.is_stable()
    assert fit_error(model, f, true(f))[0] < 1e-8


def test_residues_with_a_non_negative_constant_from_one_triangularisation():
    """fit_residues_passive_constant (one QR per weighted column, then the constant fixed
    at 0 from the same triangle when any comes out negative) returns what fit_residues
    with the constant (all constants >= 0) or without it (any negative) returns, to
    1e-10 of the largest residue; the known rational function with ``d = +1e-3`` is
    recovered with its constant (rounding), with ``d = -1e-3`` the constants are 0."""
    f = np.linspace(1.0, 2000.0, 800)
    weight = np.column_stack([np.ones(f.size), 1.0 + f / f[-1]])
    for d, keep in [(1e-3, True), (-1e-3, False)]:
        true = PoleResidueModel(POLES, np.hstack([RESIDUES, 2 * RESIDUES]), np.array([d, 1e-3]))
        got = fit_residues_passive_constant(f, true(f), POLES, weight)
        want = fit_residues(f, true(f), POLES, weight, constant=keep)
        scale = np.max(np.abs(want.residues))
        assert np.max(np.abs(got.residues - want.residues)) < 1e-10 * scale
        np.testing.assert_allclose(got.constant, want.constant, rtol=0, atol=1e-10 * scale)
        if keep:
            np.testing.assert_allclose(got.constant, true.constant, rtol=1e-9)
        else:
            assert np.all(got.constant == 0.0)


def test_unstable_poles_are_flipped():
    """Data of an unstable (anti-causal) resonance ``1 / (s - p)`` with ``Re p > 0`` are
    fitted with the mirrored pole (stability enforced by flipping, Gustavsen & Semlyen
    1999 §3): the fitted model is stable, its magnitude equals the data's (an all-pass
    difference), and its error shows the data were not causal."""
    p = 20.0 + 2j * np.pi * 300.0
    f = np.linspace(10.0, 1000.0, 400)
    s = 2j * np.pi * f
    data = (1.0 / (s - p) + 1.0 / (s - np.conj(p)))[:, None]
    model = vector_fit(f, data, 2)
    assert model.is_stable()
    assert fit_error(model, f, data)[0] > 0.1


def test_foh_taps_exact_for_a_ramp():
    """The first-order-hold kernel of an oscillator gives its exact response to a ramp
    force ``F = t`` (piecewise linear: FOH is exact): ``w(t) = (t - 2 zeta/w0 + e(t)) / k``
    from the closed-form ramp response (Clough & Penzien, Dynamics of structures, 1993,
    §4-3), within 1e-9 of the static scale; the recursion equals the kernel sum."""
    model, (k, m, c) = _oscillator()
    dt, n = 1e-4, 2000
    t = dt * np.arange(n)
    force = t.copy()
    h = foh_taps(model, dt, n)[:, 0]
    w = np.convolve(force, h)[:n]
    w0 = np.sqrt(k / m)
    zeta = c / (2 * np.sqrt(k * m))
    wd = w0 * np.sqrt(1 - zeta**2)
    exact = (
        t
        - 2 * zeta / w0
        + np.exp(-zeta * w0 * t)
        * (2 * zeta / w0 * np.cos(wd * t) + (2 * zeta**2 - 1) / wd * np.sin(wd * t))
    ) / k
    assert np.max(np.abs(w - exact)) < 1e-9 * t[-1] / k
    rec = recursive_convolution(model, force, dt)
    assert np.max(np.abs(rec - w)) < 1e-12 * t[-1] / k


def test_free_decay_energy_balance():
    """Passivity in the time domain: a force pulse on the fitted oscillator, then free
    decay. The work done by the force on the model, ``sum F dw`` (FOH: trapezoidal in
    time), is never negative, and once the pulse has ended the energy left,
    ``W(t) - W_dissipated``, decays (Willems: a passive system stores no more energy than
    was put in). Reference: the work equals ``1/2 m v^2 + 1/2 k w^2 + int c v^2`` of the
    oscillator within 1 % of the input work (FOH error at 200 samples per period)."""
    model, (k, m, c) = _oscillator()
    dt, n = 2e-5, 20000
    force = np.zeros(n)
    force[:50] = np.sin(np.pi * np.arange(50) / 50) * 1e4
    w = recursive_convolution(model, force, dt)
    work = np.concatenate([[0.0], np.cumsum(0.5 * (force[1:] + force[:-1]) * np.diff(w))])
    assert work.min() > -1e-9 * work.max()
    v = np.gradient(w, dt)
    stored = 0.5 * m * v**2 + 0.5 * k * w**2
    dissipated = np.concatenate([[0.0], np.cumsum(0.5 * c * (v[1:] ** 2 + v[:-1] ** 2) * dt)])
    assert abs(stored[-1] + dissipated[-1] - work[-1]) < 0.01 * work.max()
    assert stored[-1] < 1e-3 * work.max()


@pytest.mark.parametrize(
    "name, bound",
    [("ballasted_flat_300kmh", 0.01), ("slab_track_flat_300kmh", 0.03)],
)
def test_shared_track_point_receptance_fit(name, bound):
    """The point receptance of the shared tracks fitted over the analysis band with at
    most 60 stable poles: the viscous ballasted track within 1 % of its peak (0.3 %
    measured), the slab track (slab support loss factor 0.2, hysteretic) within 3 %
    (1.3-1.6 % measured: a constant loss factor is not causal, Crandall 1970)."""
    from app.schema import load_scenario, solver_scenario
    from solver.time_domain.causal_fit import fit_track, passivity_violation
    from solver.track import build_track

    sc = solver_scenario(load_scenario(SCENARIOS / f"{name}.json"))
    track = build_track(sc.track)
    dt = 1.0 / sc.analysis.time_domain.sample_rate
    fit = fit_track(track, np.zeros(1), np.zeros(1), sc.analysis.frequencies, dt)
    assert fit.point.is_stable()
    assert fit.error < bound
    assert passivity_violation(fit) < 1e-3


@pytest.mark.parametrize("bound, warned", [(1e-12, True), (0.05, False), (None, False)])
def test_a_frequency_wise_bound_not_met_is_reported_and_warned(bound, warned):
    """fit_track asked to meet a frequency-wise bound (``local_tolerance``: the error at
    each frequency against |H_point(f)|, issue 11's 1 % at 2 kHz where the receptance is
    far below its peak) records the bound and the error it reached; a bound no causal
    model of finitely many poles can meet (1e-12) is warned naming the error, the bound
    and the summary key; a bound met (5 %, reached with more poles on the viscous
    ballasted track) or none asked (the bound against the peak alone) warns nothing."""
    from app.schema import load_scenario, solver_scenario
    from solver.time_domain.causal_fit import fit_track
    from solver.time_domain.simulate import local_fit_warning
    from solver.track import build_track

    sc = solver_scenario(load_scenario(SCENARIOS / "ballasted_flat_300kmh.json"))
    dt = 1.0 / sc.analysis.time_domain.sample_rate
    fit = fit_track(build_track(sc.track), np.zeros(1), np.zeros(1), sc.analysis.frequencies,
                    dt, local_tolerance=bound)  # fmt: skip
    assert fit.local_tolerance == bound
    assert np.isfinite(fit.local_max_error) and fit.local_max_error > 0.0
    if bound == 0.05:
        assert fit.local_max_error <= bound
    warning = local_fit_warning(fit)
    assert (warning is not None) == warned
    if warned:
        assert f"{100 * fit.local_max_error:.1f} %" in warning
        assert "bound 1e-10 %" in warning and "time_domain.fit_local_error" in warning


def test_a_refit_given_the_point_receptances_is_the_same_fit():
    """fit_track given an earlier fit's point receptances (``exact``, as the refit with
    the moving kernels' transfers is, simulate._pole_fit) makes the fit it makes when it
    computes them itself: the same receptances, poles and errors, bit for bit (only
    the track's receptances at the kernel positions are not computed twice)."""
    from app.schema import load_scenario, solver_scenario
    from solver.time_domain.causal_fit import fit_track
    from solver.track import build_track

    sc = solver_scenario(load_scenario(SCENARIOS / "ballasted_flat_300kmh.json"))
    dt = 1.0 / sc.analysis.time_domain.sample_rate
    track = build_track(sc.track)
    positions = np.array([0.0, 0.3])
    first = fit_track(track, positions, np.zeros(1), sc.analysis.frequencies, dt)
    travel = np.array([0.5, 2.0])
    args = (track, positions, np.zeros(1), sc.analysis.frequencies, dt)
    own = fit_track(*args, min_poles=first.point.n_poles, distances=travel)
    given = fit_track(*args, min_poles=first.point.n_poles, distances=travel,
                      exact=first.exact)  # fmt: skip
    assert np.array_equal(given.exact, own.exact)
    assert np.array_equal(given.point.poles, own.point.poles)
    assert np.array_equal(given.discrete.residues, own.discrete.residues)
    assert given.error == own.error and given.local_max_error == own.local_max_error


@pytest.mark.parametrize("rows", [301, 1966])
def test_shared_left_reflectors_give_dgeqrf_triangles_bit_for_bit(rows):
    """relocate_poles' R22 from the left block's reflectors computed once
    (householder.SharedLeft) is dgeqrf's triangle of ``[left | right]`` bit for bit, for
    every column count modulo 4 of both blocks (up to the 128 columns dgeqrf factors
    unblocked): the same operations, each BLAS call with dgeqr2's column count modulo 4
    (without the dummy columns that keep it, 1 ulp off). Bitwise, not to a tolerance:
    the 60-100-pole fits amplify a 1e-15 change of their inputs to several per cent of
    their error (issue 15)."""
    from scipy.linalg.lapack import dgeqrf

    from solver.time_domain import householder

    assert householder.agrees()
    rng = np.random.default_rng(rows)
    for k, n in [(5, 5), (6, 7), (12, 13), (13, 15), (30, 31), (40, 41), (63, 64), (60, 62)]:
        left = np.asfortranarray(rng.standard_normal((rows, k)))
        shared = householder.SharedLeft(left, n)
        for _ in range(2):
            right = rng.standard_normal((rows, n)) * rng.uniform(0.1, 10.0, n)
            qr = dgeqrf(np.asfortranarray(np.hstack([left, right])))[0]
            assert np.array_equal(shared.triangle(right), np.triu(qr[k : k + n, k:]))


def test_remembered_fits_are_the_fits_and_skip_the_relocations(monkeypatch):
    """Inside vector_fit.remembered a second vector_fit_poles with the same arguments
    returns the first one's poles (equal arrays, no relocation run); arguments one ulp
    apart, or another pole count, are fitted anew; the store keeps at most
    REMEMBERED_FITS fits."""
    import solver.time_domain.vector_fit as vf

    true = PoleResidueModel(POLES, RESIDUES, np.array([1e-3]))
    f = np.linspace(1.0, 2000.0, 400)
    h = true(f)
    runs = []
    real = vf.relocate_poles
    monkeypatch.setattr(vf, "relocate_poles", lambda *a, **k: runs.append(1) or real(*a, **k))
    store: dict = {}
    with vf.remembered(store):
        first = vf.vector_fit_poles(f, h, 6, iterations=5)
        assert len(runs) == 5
        again = vf.vector_fit_poles(f, h, 6, iterations=5)
        assert len(runs) == 5 and np.array_equal(again, first)
        again[0] = 0.0  # the caller's copy
        assert np.array_equal(vf.vector_fit_poles(f, h, 6, iterations=5), first)
        vf.vector_fit_poles(f, h * (1 + 2**-52), 6, iterations=5)
        vf.vector_fit_poles(f, h, 8, iterations=5)
        assert len(runs) == 15 and len(store) == 3
    assert np.array_equal(first, vf.vector_fit_poles(f, h, 6, iterations=5))  # outside: fitted
    assert len(runs) == 20
    monkeypatch.setattr(vf, "REMEMBERED_FITS", 2)
    with vf.remembered(store):
        vf.vector_fit_poles(f, h, 4, iterations=1)
    assert len(store) == 2


def test_responses_of_one_weight_apart_share_its_reflectors_bit_for_bit(monkeypatch):
    """relocate_poles factors the left block of a weight once for all its responses, also
    where other weights' responses stand between them (fit_track's refit at speed:
    [w0, w1, w2, w3, w0, w0, w0, w0]), and its poles are those of dgeqrf per response
    bit for bit."""
    import solver.time_domain.vector_fit as vf
    from solver.time_domain import householder

    assert householder.agrees()
    f = np.linspace(1.0, 2000.0, 300)
    true = PoleResidueModel(POLES, RESIDUES, np.array([1e-3]))
    h = true(f)[:, 0]
    rng = np.random.default_rng(11)
    response = np.column_stack([h * (1.0 + 0.1 * rng.standard_normal(f.size)) for _ in range(4)])
    w_a, w_b = 1.0 / np.abs(h), 1.0 / np.abs(h) ** 0.5
    weight = np.column_stack([w_a, w_b, w_a, w_a])  # w_a three times, not adjacent
    poles = vf.starting_poles(f[0], f[-1], 20)  # 40 poles: SHARED_POLES
    built, triangles = [], []
    real_init, real_triangle = householder.SharedLeft.__init__, householder.SharedLeft.triangle
    monkeypatch.setattr(householder.SharedLeft, "__init__",
                        lambda s, *a: built.append(1) or real_init(s, *a))  # fmt: skip
    monkeypatch.setattr(householder.SharedLeft, "triangle",
                        lambda s, *a: triangles.append(1) or real_triangle(s, *a))  # fmt: skip
    shared = vf.relocate_poles(f, response, weight, poles, constant=False)
    assert (len(built), len(triangles)) == (1, 3)  # w_a's reflectors once, for 3 responses
    monkeypatch.setattr(vf, "SHARED_POLES", 10**6)  # dgeqrf of every response
    alone = vf.relocate_poles(f, response, weight, poles, constant=False)
    assert len(built) == 1
    assert np.array_equal(shared, alone)
