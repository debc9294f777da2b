"""Passivity of the kernel matrix of several wheels (issue 11; solver.time_domain.passivity).

Validation: the eigenvalues of the Hermitian part of a two-port with a closed form
(``[[a, b], [b, a]]``: ``Im a +- Im b``, eigenvectors ``(1, +-1) / sqrt 2``), the
enforcement by residue perturbation (Gustavsen & Semlyen, IEEE Trans. Power Systems
16(1), 2001) checked on an independent grid, and the free-decay energy balance of the
corrected kernels (trapezoidal work of the forces never negative: a passive multi-port
gives back no more than it took, Willems 1972).
"""

from __future__ import annotations

import numpy as np
import pytest

from solver.time_domain import passivity as pv
from solver.time_domain.rational import fit_discrete

DT = 1.0 / 20e3


def _sdof():
    """The discrete model (exact poles, fitted in z) of ``1 / (k - m w^2 + i w c)``:
    k 1e8 N/m, m 200 kg, c 2e4 N s/m (P2-like: 113 Hz, 5 % damping); its poles, the fit
    grid, weights and kernel (2000 taps)."""
    k, m, c = 1e8, 200.0, 2e4
    w0 = np.sqrt(k / m)
    zeta = c / (2 * np.sqrt(k * m))
    wd = w0 * np.sqrt(1 - zeta**2)
    poles = np.array([-zeta * w0 + 1j * wd, -zeta * w0 - 1j * wd])
    f = np.linspace(0.0, 9000.0, 600)
    w = 2 * np.pi * f
    exact = 1.0 / (k - m * w**2 + 1j * w * c)
    model = fit_discrete(f, exact, poles, DT)
    return poles, f, exact, model.taps(2000)[:, 0]


def _two_port(ratio):
    poles, f, exact, a = _sdof()
    taps = np.empty((2, 2, 1, a.size))
    taps[0, 0, 0] = taps[1, 1, 0] = a
    b = ratio * a
    b[0] = 0.0  # no instantaneous coupling between wheels
    taps[0, 1, 0] = taps[1, 0, 0] = b
    return poles, f, exact, taps


def _direct_transform(taps, frequency):
    """``H_ij(f) = sum_m taps_ij[m] exp(-i 2 pi f m dt)`` (nw, nw, L) at ``frequency``
    [Hz], (nf, nw, nw): the direct sums, independently of the solver's transform, with
    ``exp(-i theta m)`` for ``m = q B + r`` as ``exp(-i theta q B) exp(-i theta r)`` (the
    same sums; tables of nf x (L/B + B) exponentials instead of nf x L)."""
    nw, _, n_taps = taps.shape
    block = int(np.ceil(np.sqrt(n_taps)))
    n_q = -(-n_taps // block)
    padded = np.zeros((nw * nw, n_q * block))
    padded[:, :n_taps] = taps.reshape(nw * nw, n_taps)
    theta = 2 * np.pi * np.asarray(frequency, dtype=float)[:, None] * DT
    inner = np.exp(-1j * theta * np.arange(block))  # (nf, B)
    outer = np.exp(-1j * theta * block * np.arange(n_q))  # (nf, Q)
    # sum_q outer[f, q] sum_r inner[f, r] taps[q B + r]
    partial = np.einsum("fr,kqr->fkq", inner, padded.reshape(nw * nw, n_q, block))
    return np.einsum("fq,fkq->fk", outer, partial).reshape(-1, nw, nw)


def _free_decay_work(taps, signs, n_extra=3000):
    """Cumulative trapezoidal work [J] of force pulses (20 kN half sines, 40 steps, the
    given signs) on the kernels (nw, nw, L) and what follows them."""
    import scipy.signal  # here: ~0.5 s of CPU (with scipy.stats) to import

    nw, _, n_taps = taps.shape
    n = n_taps + n_extra
    force = np.zeros((nw, n))
    pulse = np.sin(np.pi * np.arange(40) / 40)
    for i in range(nw):
        force[i, :40] = signs[i] * 2e4 * pulse
    w = np.zeros((nw, n))
    for i in range(nw):
        for j in range(nw):
            w[i] += scipy.signal.fftconvolve(force[j], taps[i, j])[:n]
    dw = np.diff(w, axis=1)
    return np.cumsum(np.sum(0.5 * (force[:, 1:] + force[:, :-1]) * dw, axis=0))


def test_hermitian_part_of_a_symmetric_two_port():
    """``[[a, b], [b, a]]`` with ``b = 1.2 a``: the eigenvalues of ``(H - H^H) / 2i`` are
    ``Im a - Im b = -0.2 Im a`` (positive: not passive, ``Im a < 0``) and ``Im a + Im b``
    (closed form, to rounding), so the violation on the dense grid (the least eigenvalue
    of the admittance's Hermitian part, ``-sin(w dt)`` times those) is
    ``0.2 sin(w dt) |Im a|``."""
    poles, f, exact, taps = _two_port(1.2)
    freq, lam = pv.largest_eigenvalue(taps, DT)
    h = _direct_transform(taps[:, :, 0], freq)[:, 0, 0]
    p = pv.kernel_transform(taps, freq[:5], DT)[:, 0, 0, 0]
    np.testing.assert_allclose(p, h[:5], rtol=1e-12)  # the FFT grid and direct sums agree
    sin = np.sin(2 * np.pi * freq * DT)
    np.testing.assert_allclose(lam[:, 0], sin * np.maximum(-0.2 * h.imag, 2.2 * h.imag),
                               atol=1e-12 * np.abs(h).max())  # fmt: skip


def test_enforcement_makes_the_two_port_passive():
    """The same two-port (20 % too strong a coupling) corrected: the violation is at most
    ``TOLERANCE`` (1e-6) of the peak on an independent grid (20 000 random frequencies,
    none on the enforcement's grid), the correction's largest in-band change is about the 10 %
    of the peak that splitting the 20 % excess between ``a`` and ``b`` needs (between 5
    and 15 %), and the free decay of anti-phase pulses, whose work goes negative before
    (``a - b = -0.2 a`` gives energy back), stays non-negative at every step after."""
    poles, f, exact, taps = _two_port(1.2)
    peak = float(np.abs(exact).max())
    assert _free_decay_work(taps[:, :, 0], [1.0, -1.0]).min() < -1e-3
    lead_index = np.array([[0, 1], [2, 0]])
    weight = np.ones((f.size, 1))
    fixed, report = pv.enforce(taps, lead_index, poles, DT, f, weight,
                               (f > 20) & (f < 2000), peak)  # fmt: skip
    assert report.passive
    _, lam0 = pv.largest_eigenvalue(taps, DT)  # the closed form of the test above
    assert report.before == pytest.approx(lam0.max() / peak, rel=1e-12)
    rng = np.random.default_rng(3)
    check = np.sort(rng.uniform(0.0, 0.5 / DT, 20000))
    h = _direct_transform(fixed[:, :, 0], check)
    lam, _ = pv.hermitian_eigen(h)
    assert np.max(np.sin(2 * np.pi * check * DT) * lam[:, -1]) <= pv.TOLERANCE * peak
    assert 0.05 < report.change < 0.15
    work = _free_decay_work(fixed[:, :, 0], [1.0, -1.0])
    assert work.min() >= -1e-12 * np.abs(work).max()
    assert np.all(fixed[:, :, 0, 0] == taps[:, :, 0, 0])  # lag 0 (current step) kept


def test_a_passive_matrix_is_left_alone():
    """Kernels already passive (the corrected two-port) pass a second enforcement
    unchanged: no round, no change."""
    poles, f, exact, taps = _two_port(1.2)
    peak = float(np.abs(exact).max())
    args = (np.array([[0, 1], [2, 0]]), poles, DT, f, np.ones((f.size, 1)), f < 2000, peak)
    fixed, _ = pv.enforce(taps, *args)
    again, report = pv.enforce(fixed, *args)
    assert report.passive and report.iterations == 0 and report.change == 0.0
    np.testing.assert_array_equal(again, fixed)


def test_cost_factor_is_the_triangle_of_the_whole_weighted_basis():
    """The cost's triangle by blocks (``_cost_factor``: blocked Householder QR of
    ``COST_BLOCK``-row blocks, then of their stacked triangles) is ``R`` of one QR of
    ``[W Phi / c; RIDGE I]`` (``scipy.linalg.qr``, LAPACK dgeqrf) up to the signs of its
    rows, to 1e-12 of its largest entry, with a last block shorter than the others: the
    same cost ``|R y|^2`` for every ``y``."""
    import scipy.linalg

    rng = np.random.default_rng(4)
    nf, n = 3 * pv.COST_BLOCK + 517, 40
    phi = rng.standard_normal((nf, n)) + 1j * rng.standard_normal((nf, n))
    phi *= np.logspace(0, -4, n)[None, :]
    weight = np.exp(rng.uniform(-3.0, 0.0, nf))
    r, scale = pv._cost_factor(*pv._cost_rows(phi), weight)
    a = weight[:, None] * phi / scale
    whole = np.vstack([a.real, a.imag, pv.RIDGE * np.eye(n)])
    ref = scipy.linalg.qr(whole, mode="r")[0][:n]
    signs = np.sign(np.diag(r)) * np.sign(np.diag(ref))
    assert np.max(np.abs(signs[:, None] * r - ref)) < 1e-12 * np.abs(ref).max()
    np.testing.assert_allclose(scale, np.linalg.norm(weight[:, None] * phi, axis=0), rtol=1e-13)
