"""Passivity of the wheel-to-wheel kernel matrix of several wheels: check and enforcement.

Several wheels on a track see the matrix of moving Green's functions
``taps[i, j, p, m]`` (:class:`~.moving.KernelFamily`: rail displacement under wheel
``i`` [m] per unit force [N] of wheel ``j`` applied ``m`` steps earlier at load position
``p``), whose discrete-time transform at ``z = exp(i theta)``, ``theta = w dt``, is

    H_ij(theta) = sum_m h_ij[m] exp(-i theta m)    [m/N].

Passivity (the track gives back no more energy than it was given): the work the contact
forces do on the rail, trapezoidal in time, ``W = sum_n (F_n + F_(n-1))^T (w_n - w_(n-1))
/ 2``, is by Parseval ``(1 / pi) int_0^pi F^H Y_h(theta) F dtheta`` with the Hermitian
part ``Y_h = -sin(theta) P(theta)`` of the discrete admittance ``Y_d = i sin(theta) H``
(the analogue of ``Y = i w H``, velocity per force), where

    P(theta) = (H - H^H) / (2 i)                                             (1)

(``Im H`` entry by entry for a reciprocal, symmetric ``H``). The kernels are passive for
every force history iff ``P(theta)`` is negative semi-definite for ``0 < theta < pi``
(Gustavsen & Semlyen, Enforcing passivity for admittance matrices approximated by
rational functions, IEEE Trans. Power Systems 16(1), 2001, eq. 4: the eigenvalues of
``Re Y`` non-negative at every frequency); a causal passive multi-port then cannot make
the contact loop grow (Willems, Dissipative dynamical systems, Arch. Rational Mech.
Anal. 45, 1972).

The point kernels come from a passive causal fit (:mod:`.causal_fit`), the transfers
between wheels from another route (inverse FFT of the track's transfer receptances,
or the fit's poles at distances metres away: :func:`~.moving.fitted_kernel_family`);
their matrix need not be passive (the issue-11 finding: the metro half car on causal
damping, fitted to 0.42 %, rang up to 5e10 N). :func:`enforce` makes it passive by
residue perturbation (Gustavsen & Semlyen 2001, §III): a correction

    dH_l(theta) = sum_k dc_lk b_k(theta),   b_k = sum_(m=1)^(L-1) E_k^(m-1) exp(-i theta m)  (2)

with the fit's poles (``E_k = exp(p_k dt)``, the discrete model of
:class:`~.rational.DiscreteModel` truncated at the kernel's ``L`` taps, so the
correction is causal and decays as the track does), one per wheel lead ``l`` (pairs
with the same lead share a kernel), minimising the change of the model on the fit grid,
``sum_ij sum_f w_f^2 |dH_ij(f)|^2`` (the fit's own least-squares weights), subject to
the first-order eigenvalue constraints

    lambda_n + v_n^H dP v_n <= -margin,   v^H dP v = Im(v^H dH v)                  (3)

at the frequencies where the largest eigenvalue of ``P`` peaks above ``-margin`` (G&S
2001 eq. 11-12). That quadratic programme is a least-distance problem once the cost is
factored (``y = R x``, ``R`` the triangle of the weighted basis), solved exactly by
non-negative least squares (Lawson & Hanson, Solving Least Squares Problems, 1974, ch.
23, algorithm LDP); the linearisation is renewed on the corrected model until the dense
grid is passive (G&S 2001 §III-C, iterations).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from solver.time_domain.rational import block_powers
from solver.time_domain.vector_fit import _all_poles, _complex_residues, _pair_columns, _split

#: target margin of the largest eigenvalue of ``P`` (1), over the point receptance's peak
MARGIN = 1e-4
#: the kernels count as passive when the largest eigenvalue is below this (over the peak)
TOLERANCE = 1e-6
#: linearise-and-correct rounds before the enforcement gives up
ITERATIONS = 12
#: constraint frequencies added per round (local maxima of the violation first)
POINTS_PER_ROUND = 800
#: fewest points of the uniform dense grid from 0 to the Nyquist frequency; at least
#: four per ``pi / L`` (the transform of an ``L``-tap kernel varies on that scale)
MIN_DENSE = 8192
#: complex pole pairs added above the band for the correction, and their damping ratio
EXTRA_PAIRS, EXTRA_DAMPING = 8, 0.05
#: ridge of the correction's cost (relative, on unit-scaled basis columns)
RIDGE = 1e-6
#: log-spaced points below the dense grid's first nonzero frequency
LOW_POINTS = 60
#: rows (frequencies) per block of the cost's tall-skinny QR (:func:`_cost_factor`)
COST_BLOCK = 2048
#: block size of the Householder QR of those blocks (LAPACK dgeqrt's compact WY)
QR_BLOCK = 32


@dataclass(frozen=True)
class PassivityReport:
    """What :func:`enforce` found and did.

    ``before``, ``after``: the largest eigenvalue of ``P`` (1) over the dense grid,
    over the point receptance's peak [-] (positive: not passive); ``worst_frequency``
    [Hz] where it was before; ``change`` the largest in-band change of any kernel's
    transform over that peak [-]; ``iterations`` rounds used; ``cpu_s`` [s]; ``low`` the
    violation left below ``f_low`` [Hz], where it is not enforced [-]."""

    before: float
    after: float
    worst_frequency: float
    change: float
    iterations: int
    cpu_s: float
    passive: bool
    low: float = 0.0
    f_low: float = 0.0


def dense_frequencies(n_taps: int, dt: float) -> tuple[np.ndarray, int]:
    """The check grid [Hz]: ``LOW_POINTS`` log-spaced below its first bin, then the
    ``n_fft / 2 + 1`` bins ``k / (n_fft dt)`` of an FFT of length ``n_fft`` (a power of
    two, at least ``max(MIN_DENSE, 8 L)``) from 0 to the Nyquist frequency; and
    ``n_fft``."""
    n_fft = int(2 ** np.ceil(np.log2(max(MIN_DENSE, 8 * n_taps))))
    first = 1.0 / (n_fft * dt)
    low = np.geomspace(1e-3 * first, first, LOW_POINTS + 1)[:-1]
    return np.concatenate([low, np.fft.rfftfreq(n_fft, dt)]), n_fft


def kernel_transform(
    taps: np.ndarray,
    frequency: np.ndarray,
    dt: float,
    n_fft: int | None = None,
    direct: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """``H_ij`` [m/N] of ``taps`` (nw, nw, P, L) at ``frequency`` [Hz], (nf, nw, nw, P).

    With ``n_fft``, the frequencies from the first exact FFT bin ``1 / (n_fft dt)``
    on must be the bins of :func:`dense_frequencies` (computed by one real FFT); the
    others, and all without ``n_fft``, by direct sums. ``direct``: their
    :func:`_direct_terms`, if the caller has them (the same for every kernel of this
    length on this grid: :func:`enforce`'s rounds)."""
    frequency = np.asarray(frequency, dtype=float)
    out = np.empty((frequency.size,) + taps.shape[:3], dtype=complex)
    if n_fft is not None:
        n_bins = n_fft // 2 + 1
        spec = np.fft.rfft(taps, n=n_fft, axis=-1)  # exp(-i 2 pi k m / n): H(theta_k)
        out[-n_bins:] = np.moveaxis(spec, -1, 0)
    mask, e = _direct_terms(frequency, dt, taps.shape[-1], n_fft) if direct is None else direct
    if e.size:
        out[mask] = np.einsum("fm,ijpm->fijp", e, taps)
    return out


def _direct_terms(frequency: np.ndarray, dt: float, n_taps: int,
                  n_fft: int | None) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """The frequencies [Hz] of :func:`kernel_transform` that it sums directly (mask,
    (nf,)) and their ``exp(-i 2 pi f dt m)``, ``m < n_taps`` (nd, n_taps)."""
    frequency = np.asarray(frequency, dtype=float)
    mask = np.ones(frequency.size, dtype=bool)
    if n_fft is not None:
        mask[-(n_fft // 2 + 1) :] = False
    m = np.arange(n_taps)
    return mask, np.exp(-2j * np.pi * frequency[mask, None] * dt * m[None, :])


def hermitian_eigen(h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues (ascending) and eigenvectors of ``P = (H - H^H) / (2 i)`` (1) of
    ``h`` (nf, nw, nw) [m/N]: (nf, nw) and (nf, nw, nw)."""
    p = (h - np.conj(np.swapaxes(h, -1, -2))) / 2j
    return np.linalg.eigh(p)


def largest_eigenvalue(taps: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The dense grid [Hz] and the passivity violation there [m/N], for each kernel
    position, (nf,) and (nf, P): ``sin(theta) lambda_max(P)``, minus the least eigenvalue
    of the admittance's Hermitian part ``Y_h = -sin(theta) P`` (1); positive where the
    kernels give energy back. (At ``theta = 0`` and ``pi`` it vanishes: no work is done
    there, and ``P`` of a non-reciprocal moving-frame matrix need not.)"""
    freq, n_fft = dense_frequencies(taps.shape[-1], dt)
    return freq, _violation(kernel_transform(taps, freq, dt, n_fft), freq, dt)


def _violation(h: np.ndarray, freq: np.ndarray, dt: float,
               margin: float | None = None) -> np.ndarray:  # fmt: skip
    """``sin(theta) lambda_max(P)`` [m/N] (nf, P) of the transforms ``h`` (nf, nw, nw, P)
    at ``freq`` [Hz] (:func:`largest_eigenvalue`); the eigenvalues alone (no vectors).

    With ``margin`` [m/N], only where Gershgorin's bound ``lambda_max <= max_i (P_ii +
    sum_(j != i) |P_ij|)`` is above ``-margin`` (and at their neighbours and where
    ``sin theta`` vanishes) are the eigenvalues computed; elsewhere the value is
    ``sin(theta)`` times the bound, at most ``-margin sin(theta)``: what
    :func:`enforce` reads of it (the largest value, which is at least 0, and the
    violations above ``-margin sin(theta)`` with their neighbours) is unchanged."""
    sin = np.sin(2.0 * np.pi * freq * dt)
    lam = np.empty((freq.size, h.shape[-1]))
    diag = np.arange(h.shape[1])
    for p in range(h.shape[-1]):
        hp = h[..., p]
        herm = (hp - np.conj(np.swapaxes(hp, -1, -2))) / 2j
        if margin is None:
            lam[:, p] = np.linalg.eigvalsh(herm)[:, -1]
            continue
        d = herm[:, diag, diag].real
        bound = np.max(d + np.sum(np.abs(herm), axis=2) - np.abs(d), axis=1)
        need = (bound > -margin) | (sin <= 1e-12)
        need[1:] |= need[:-1].copy()
        need[:-1] |= need[1:].copy()
        lam[:, p] = bound
        lam[need, p] = np.linalg.eigvalsh(herm[need])[:, -1]
    return sin[:, None] * lam


def truncated_basis(frequency: np.ndarray, poles: np.ndarray, dt: float,
                    n_taps: int) -> np.ndarray:  # fmt: skip
    """Real-coefficient basis (nf, n) of the correction (2): ``b_k(theta) = z^-1 (1 -
    u^(L-1)) / (1 - u)``, ``u = E_k / z``, the transform of ``E_k^(m-1)``, ``1 <= m < L``;
    for a complex pair the two real coefficients of its residue, ``b_E + b_conjE`` and
    ``i b_E - i b_conjE`` (as :func:`~.vector_fit._basis`)."""
    real, cplx = _split(poles)
    f_dt = np.asarray(frequency, dtype=float) * dt
    z = np.exp(2j * np.pi * f_dt)[:, None]
    # z^-(L-1), its phase reduced to one turn first
    z_tail = np.exp(-2j * np.pi * np.mod(f_dt * (n_taps - 1), 1.0))[:, None]

    def geometric(e: np.ndarray) -> np.ndarray:  # (1 - (E / z)^(L-1)) / (z - E)
        return (1.0 - e[None, :] ** (n_taps - 1) * z_tail) / (z - e[None, :])

    out = np.empty((z.shape[0], real.size + 2 * cplx.size), dtype=complex)
    out[:, : real.size] = geometric(np.exp(real * dt).astype(complex))
    if cplx.size:
        a, b = geometric(np.exp(cplx * dt)), geometric(np.exp(np.conj(cplx) * dt))
        _pair_columns(a, b, out[:, real.size :])
    return out


def correction_taps(coef: np.ndarray, poles: np.ndarray, dt: float, n_taps: int) -> np.ndarray:
    """The kernel [m/N] (n_taps, n_col) of the correction (2) with real coefficients
    ``coef`` (n, n_col): ``h[0] = 0``, ``h[m] = sum_k c_k E_k^(m-1)``."""
    real, cplx = _split(poles)
    residues = _complex_residues(coef, real.size)
    return (block_powers(_all_poles(real, cplx), dt, n_taps) @ residues).real


def correction_poles(poles: np.ndarray, f_top: float, f_nyquist: float) -> np.ndarray:
    """The fit's poles [rad/s] and ``EXTRA_PAIRS`` complex pairs log-spaced from the
    band's top ``f_top`` to ``0.95 f_nyquist`` [Hz] (damping ratio ``EXTRA_DAMPING``):
    above the band the fit's poles are few, and a violation there (where the point
    model is fitted loosely) needs a correction that can act there."""
    if f_top >= 0.95 * f_nyquist:
        return poles
    beta = 2.0 * np.pi * np.geomspace(f_top, 0.95 * f_nyquist, EXTRA_PAIRS)
    extra = -EXTRA_DAMPING * beta + 1j * beta
    real, cplx = _split(poles)
    return _all_poles(real, np.concatenate([cplx, extra]))


def _ldp(g: np.ndarray, h: np.ndarray) -> np.ndarray | None:
    """Least-distance programming: ``min |y|`` subject to ``g y >= h`` (Lawson & Hanson
    1974, ch. 23): ``u >= 0`` minimising ``|E u - e|``, ``E = [g^T; h^T]``,
    ``e = (0, .., 0, 1)``; ``y = -r[:n] / r[n]`` with ``r = E u - e``; ``None`` if the
    constraints are inconsistent (``r = 0``)."""
    import scipy.optimize  # only where enforcement runs: ~0.4 s of CPU to import (issue 11)

    n = g.shape[1]
    e_mat = np.vstack([g.T, h[None, :]])
    target = np.zeros(n + 1)
    target[-1] = 1.0
    u, _ = scipy.optimize.nnls(e_mat, target, maxiter=50 * max(e_mat.shape))
    r = e_mat @ u - target
    if abs(r[-1]) < 1e-12:
        return None
    return -r[:n] / r[-1]


def _pick(lam: np.ndarray, threshold: np.ndarray) -> np.ndarray:
    """Indices of the violation ``lam > threshold`` to constrain (not where ``threshold``
    is 0: 0 Hz and the Nyquist frequency): its local maxima, then evenly spread points
    of it, at most ``POINTS_PER_ROUND``."""
    bad = (lam > threshold) & (threshold < 0.0)
    if not np.any(bad):
        return np.zeros(0, dtype=int)
    peak = np.r_[lam[0] >= lam[1], (lam[1:-1] >= lam[:-2]) & (lam[1:-1] >= lam[2:]),
                 lam[-1] >= lam[-2]]  # fmt: skip
    maxima = np.flatnonzero(bad & peak)
    maxima = maxima[np.argsort(lam[maxima])[::-1]][: POINTS_PER_ROUND // 2]
    spread = np.flatnonzero(bad)
    spread = spread[:: max(1, spread.size // (POINTS_PER_ROUND - maxima.size))]
    return np.union1d(maxima, spread)


def enforce(
    taps: np.ndarray,
    lead_index: np.ndarray,
    poles: np.ndarray,
    dt: float,
    fit_frequency: np.ndarray,
    fit_weight: np.ndarray,
    in_band: np.ndarray,
    peak: float,
    f_low: float = 0.0,
    iterations: int | None = None,
) -> tuple[np.ndarray, PassivityReport]:
    """The kernels ``taps`` (nw, nw, P, L) [m/N] made passive by residue perturbation
    (module docstring, (2)-(3)).

    ``lead_index`` (nw, nw) int: the lead each wheel pair reads (pairs with equal index
    share a kernel and its correction); ``poles`` [rad/s] the fit's; ``fit_frequency``
    [Hz] and ``fit_weight`` (nf, P) the fit grid and its least-squares weights (the cost
    of the change), ``in_band`` its analysis-band mask; ``peak`` [m/N] the point
    receptance's in-band peak (the scale of the margin and the reports); ``f_low`` [Hz]
    the frequency below which passivity is not enforced (moving kernels: the moving
    frame's non-reciprocal quasi-static part, the drag of the moving loads, is physical
    and not passive; the violation left there is reported). Returns the
    corrected kernels (a copy) and the :class:`PassivityReport`; ``report.passive``
    false when ``iterations`` (default ``ITERATIONS``) rounds did not reach it."""
    iterations = ITERATIONS if iterations is None else iterations
    start = time.process_time()
    poles = correction_poles(poles, fit_frequency[in_band][-1], 0.5 / dt)
    taps = np.array(taps, dtype=float)
    nw, _, n_pos, n_taps = taps.shape
    n_lead = int(lead_index.max()) + 1
    count = np.bincount(lead_index.ravel(), minlength=n_lead).astype(float)
    margin, tol = MARGIN * peak, TOLERANCE * peak
    dense, n_fft = dense_frequencies(n_taps, dt)
    transform = _shared_transform(taps, lead_index, dense, dt, n_fft)
    h_dense = transform(taps)  # (nf, nw, nw, P)
    lam_all = _violation(h_dense, dense, dt, margin)
    sin = np.sin(2.0 * np.pi * dense * dt)
    sin[(np.abs(sin) < 1e-12) | (dense < f_low)] = 0.0
    above = dense >= f_low
    lam = lam_all * above[:, None]
    before = float(lam.max()) / peak
    worst_f = float(dense[np.unravel_index(np.argmax(lam), lam.shape)[0]])
    phi_fit = truncated_basis(fit_frequency, poles, dt, n_taps)  # (nf, n)
    n = phi_fit.shape[1]
    total = np.zeros((n_pos, n_lead, n))  # accumulated coefficients per position and lead
    # constrained points per position (indices into the dense grid, whose transforms
    # of the current kernels h_dense holds)
    points: list[np.ndarray] = [np.zeros(0, dtype=int) for _ in range(n_pos)]
    rounds, feasible = 0, True
    phi_dense = None
    cost_rows: tuple[np.ndarray, np.ndarray] | None = None  # the cost's basis, every position's
    factors: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    while float(lam.max()) > tol and rounds < iterations and feasible:
        if phi_dense is None:
            phi_dense = truncated_basis(dense, poles, dt, n_taps)
        rounds += 1
        for p in range(n_pos):
            new = _pick(lam[:, p], -margin * sin)
            if new.size == 0 and points[p].size == 0:
                continue
            if p not in factors:
                # the cost: the change on the fit grid and on the dense grid (between the
                # fit's points and above the band, where a correction must not grow
                # unseen), weighted as the fit is (interpolated onto the dense grid)
                w_dense = np.interp(dense, fit_frequency, fit_weight[:, p])
                if cost_rows is None:
                    cost_rows = _cost_rows(np.concatenate([phi_fit, phi_dense]))
                factors[p] = _cost_factor(*cost_rows, np.concatenate([fit_weight[:, p], w_dense]))
            points[p] = np.union1d(points[p], new)
            at = points[p]
            coef = _round(h_dense[at, :, :, p], phi_dense[at], dense[at], lead_index, count,
                          dt, factors[p], margin)  # fmt: skip
            if coef is None:  # inconsistent constraints: no correction of this form
                feasible = False
                break
            total[p] += coef
            delta = correction_taps(coef.T, poles, dt, n_taps)  # (L, n_lead)
            taps[:, :, p, :] += delta.T[lead_index]
        h_dense = transform(taps)
        lam_all = _violation(h_dense, dense, dt, margin)
        lam = lam_all * above[:, None]
    change = np.abs(np.einsum("fn,pln->fpl", phi_fit[in_band], total))
    report = PassivityReport(
        before=before, after=float(lam.max()) / peak, worst_frequency=worst_f,
        change=float(change.max()) / peak if change.size else 0.0, iterations=rounds,
        cpu_s=time.process_time() - start, passive=bool(lam.max() <= tol),
        low=float(max(lam_all[~above].max(initial=0.0), 0.0)) / peak, f_low=f_low,
    )  # fmt: skip
    return taps, report


def _shared_transform(taps: np.ndarray, lead_index: np.ndarray, dense: np.ndarray, dt: float,
                      n_fft: int):  # fmt: skip
    """:func:`kernel_transform` on the dense grid of kernels ``taps`` (nw, nw, P, L) whose
    wheel pairs of one lead (``lead_index``) hold the same kernel, as :func:`enforce`
    keeps them (it adds one correction per lead): each lead's kernel transformed once
    (the transform is row by row) and read by all its pairs; the whole matrix when the
    pairs of a lead differ."""
    nw, n_pos, n_taps = taps.shape[0], taps.shape[2], taps.shape[3]
    flat = lead_index.ravel()
    first = np.array([np.flatnonzero(flat == lead)[0] for lead in range(int(flat.max()) + 1)])
    rows = taps.reshape(nw * nw, n_pos, n_taps)
    direct = _direct_terms(dense, dt, n_taps, n_fft)  # built once for every round
    if not all(np.array_equal(rows[k], rows[first[flat[k]]]) for k in range(flat.size)):
        return lambda t: kernel_transform(t, dense, dt, n_fft, direct)

    def transform(t: np.ndarray) -> np.ndarray:
        own = t.reshape(nw * nw, n_pos, n_taps)[first][:, None]  # (n_lead, 1, P, L)
        return kernel_transform(own, dense, dt, n_fft, direct)[:, lead_index, 0, :]

    return transform


def _cost_rows(phi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The basis ``Phi`` (nf, n) of :func:`_cost_factor` and ``|Phi|^2`` entry by entry:
    the same for every kernel position (only the weights differ), built once."""
    return phi, phi.real**2 + phi.imag**2


def _cost_factor(
    phi: np.ndarray, phi_abs2: np.ndarray, weight: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The triangle ``R`` and column scales ``c`` of the weighted basis ``W Phi`` (real
    and imaginary rows; ``phi_abs2`` its ``|Phi|^2``, :func:`_cost_rows`): the cost
    ``|W Phi x|^2 = |R (x c)|^2``; a ridge of ``RIDGE`` of its largest entry keeps
    nearly collinear poles' directions bounded.

    ``R`` is the triangle of ``[W Phi / c; RIDGE I]`` by a tall-skinny QR (Demmel et al.,
    Communication-optimal parallel and sequential QR and LU factorizations, SIAM J. Sci.
    Comput. 34, 2012): Householder QR of blocks of ``COST_BLOCK`` rows, then of their
    stacked triangles (as backward stable as one QR of the whole, which on the dense
    grid's 2.6e5 rows runs at the speed of memory)."""
    n = phi.shape[1]
    scale = np.sqrt(np.einsum("fn,f->n", phi_abs2, weight**2))
    scale[scale == 0.0] = 1.0
    tri = []
    # each block's real and imaginary rows written into one column-major buffer, which
    # LAPACK factors in place (not a C-ordered block, that its wrapper would copy)
    block = np.empty((2 * COST_BLOCK, n), order="F")
    for i in range(0, phi.shape[0], COST_BLOCK):
        a = weight[i : i + COST_BLOCK, None] * phi[i : i + COST_BLOCK] / scale
        rows = a.shape[0]
        out = block if rows == COST_BLOCK else np.empty((2 * rows, n), order="F")
        out[:rows] = a.real
        out[rows:] = a.imag
        tri.append(_triangle(out))
    tri.append(RIDGE * np.eye(n))
    stacked = np.empty((sum(t.shape[0] for t in tri), n), order="F")
    return _triangle(np.concatenate(tri, axis=0, out=stacked))[:n], scale


def _triangle(a: np.ndarray) -> np.ndarray:
    """The triangle ``R`` (min(m, n), n) of the Householder QR of ``a`` (m, n), which it
    overwrites when column-major: LAPACK ``dgeqrt``, the reflectors applied
    ``QR_BLOCK`` at a time (compact WY, level-3 BLAS; Schreiber & Van Loan 1989). The
    ``R`` of ``dgeqrf`` (``scipy.linalg.qr(a, mode="r")``) to round-off: ``dgeqrf``
    applies them one by one below its crossover of 128 columns (level-2 BLAS), 2.3x the
    CPU on the cost's 4096 x 96 blocks."""
    from scipy.linalg.lapack import dgeqrt

    qr, _, info = dgeqrt(min(QR_BLOCK, *a.shape), np.asfortranarray(a), overwrite_a=True)
    if info != 0:
        raise np.linalg.LinAlgError(f"dgeqrt failed (info {info})")
    return np.triu(qr[: min(a.shape)])  # a copy: ``a`` may be reused


def _round(h, basis, frequency, lead_index, count, dt, factor, margin):
    """One linearised correction at one kernel position: coefficients (n_lead, n) of
    (2) minimising the weighted change (``factor`` of :func:`_cost_factor`) subject to
    (3) at ``frequency`` [Hz] (every eigenvalue above ``-2 margin`` there, and the
    largest), where the kernels' transform is ``h`` (nc, nw, nw) [m/N] and the
    correction's basis ``basis`` (nc, n) (:func:`truncated_basis`); ``None`` if
    infeasible."""
    nw = h.shape[1]
    n_lead = count.size
    lam, vec = hermitian_eigen(h)
    n = basis.shape[1]
    r, scale = factor
    sin = np.sin(2.0 * np.pi * frequency * dt)
    goal = margin * sin  # lambda_k <= -goal: Y_h >= margin sin^2 (1)
    keep = (lam > -2.0 * goal[:, None]) | (np.arange(nw) == nw - 1)[None, :]
    c_idx, k_idx = np.nonzero(keep)
    v = vec[c_idx, :, k_idx]  # (m, nw) the constrained eigenvectors
    outer = np.conj(v)[:, :, None] * v[:, None, :]  # conj(v_i) v_j
    s = np.zeros((c_idx.size, n_lead), dtype=complex)  # s_l = sum_(ij in l) conj(v_i) v_j
    for l_ in range(n_lead):
        s[:, l_] = outer[:, lead_index == l_].sum(axis=1)
    # -d lambda = -Im(s_l b) x_l >= lambda + goal  (3), in the scaled, factored variables
    g = -(s[:, :, None] * basis[c_idx][:, None, :]).imag / scale[None, None, :]
    g = scipy.linalg.solve_triangular(r, g.reshape(-1, n).T, trans="T").T
    g_all = (g.reshape(c_idx.size, n_lead, n) / np.sqrt(count)[None, :, None]).reshape(
        c_idx.size, -1
    )
    h_all = lam[c_idx, k_idx] + goal[c_idx]
    norm = np.linalg.norm(g_all, axis=1)
    norm[norm == 0.0] = 1.0
    y = _ldp(g_all / norm[:, None], h_all / norm)
    if y is None:
        return None
    y = y.reshape(n_lead, n) / np.sqrt(count)[:, None]
    return scipy.linalg.solve_triangular(r, y.T).T / scale[None, :]
