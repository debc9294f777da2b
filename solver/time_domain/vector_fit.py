"""Causal rational models of receptances by vector fitting (DESIGN §2.6).

A receptance ``H(s)`` [m/N] sampled at ``s_j = i w_j`` is approximated by the
pole/residue model

    H(s) ~ d + sum_k r_k / (s - p_k),   Re p_k < 0,

with real poles and complex-conjugate pairs (``p``, ``conj p`` with residues ``r``,
``conj r``), so that the impulse response ``g(t) = d delta(t) + sum_k r_k exp(p_k t)``
(``t >= 0``, zero before) is real, causal and decays: a model that a time-domain loop can
integrate exactly (:mod:`solver.time_domain.rational`).

The poles are found by vector fitting (Gustavsen & Semlyen, Rational approximation of
frequency domain responses by vector fitting, IEEE Trans. Power Delivery 14, 1999) in
its relaxed form (Gustavsen, Improving the pole relocating properties of vector fitting,
IEEE Trans. Power Delivery 21, 2006) with the fast QR elimination of the residues
(Deschrijver et al., Macromodeling of multiport systems using a fast implementation of
the vector fitting method, IEEE Microw. Wireless Compon. Lett. 18, 2008): each
iteration solves one linear least-squares problem for a scaling function ``sigma(s)``
sharing the poles of all responses, whose zeros are the relocated poles; unstable ones
are flipped into the left half-plane (``p -> -conj p``). With the poles fixed, the
residues of any number of responses follow from one linear least-squares problem
(:func:`fit_residues`).

A constant (hysteretic) loss factor ``k (1 + i eta)`` is not causal (its response
begins before the force; Crandall, J. Sound Vib. 11, 1970): by the Kramers-Kronig
relations no causal model equals it over all frequencies. Over a finite band it is
approached by poles placed around and outside the band (a ladder of relaxation
mechanisms, as in the generalised Maxwell model of constant-Q media; Liu, Anderson &
Kanamori, Geophys. J. R. astr. Soc. 47, 1976), which vector fitting finds when enough
poles are given: :func:`fit_receptance` raises their number until the error bound holds.
"""

from __future__ import annotations

import contextlib
import hashlib
from collections.abc import Iterator
from contextvars import ContextVar
from dataclasses import dataclass

import numpy as np

from solver.time_domain import householder, least_squares
from solver.time_domain.normalise import normalised_rows

#: relative imaginary part below which a pole is taken as real
_REAL_TOLERANCE = 1e-9
#: fewest poles and responses of one weight for which :func:`relocate_poles` factors the
#: left block once (:class:`~.householder.SharedLeft`; fewer: dgeqrf of each response's)
SHARED_POLES, SHARED_RESPONSES = 40, 3
#: most pole sets a :func:`remembered` store keeps (the oldest dropped first)
REMEMBERED_FITS = 64

#: the store of :func:`remembered` in force (``None``: every fit computed)
_STORE: ContextVar[dict[bytes, np.ndarray] | None] = ContextVar("vector_fit_store", default=None)


@dataclass(frozen=True)
class PoleResidueModel:
    """``H(s) = d + sum_k r_k / (s - p_k)`` for several responses sharing the poles.

    ``poles`` (n,) complex [rad/s], every complex pole followed by its conjugate;
    ``residues`` (n, n_resp) complex [m/(N s)] (conjugate pairs likewise);
    ``constant`` (n_resp,) real [m/N], the direct term ``d``.
    """

    poles: np.ndarray
    residues: np.ndarray
    constant: np.ndarray

    @property
    def n_poles(self) -> int:
        return int(self.poles.size)

    def __call__(self, frequency: np.ndarray) -> np.ndarray:
        """The model at ``frequency`` [Hz], shape (nf, n_resp), complex [m/N]."""
        s = 2j * np.pi * np.asarray(frequency, dtype=float)
        return self.constant[None, :] + (1.0 / (s[:, None] - self.poles[None, :])) @ self.residues

    def column(self, j: int) -> PoleResidueModel:
        """The model of response ``j`` alone."""
        return PoleResidueModel(self.poles, self.residues[:, j : j + 1], self.constant[j : j + 1])

    def is_stable(self) -> bool:
        return bool(np.all(self.poles.real < 0.0))


def _split(poles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Real poles and one of each complex pair (``Im > 0``) from a pole set."""
    poles = np.asarray(poles, dtype=complex)
    scale = np.maximum(np.abs(poles), 1e-300)
    real = np.abs(poles.imag) <= _REAL_TOLERANCE * scale
    return poles[real].real.astype(float), poles[~real & (poles.imag > 0)]


def _basis(s: np.ndarray, real: np.ndarray, cplx: np.ndarray) -> np.ndarray:
    """Real-coefficient partial fractions (nf, n): ``1/(s-a)``; for each pair
    ``1/(s-a) + 1/(s-conj a)`` and ``i/(s-a) - i/(s-conj a)``."""
    out = np.empty((s.size, real.size + 2 * cplx.size), dtype=complex)
    out[:, : real.size] = 1.0 / (s[:, None] - real[None, :])
    if cplx.size:
        a = 1.0 / (s[:, None] - cplx[None, :])
        b = 1.0 / (s[:, None] - np.conj(cplx)[None, :])
        _pair_columns(a, b, out[:, real.size :])
    return out


def _pair_columns(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """``out[:, 0::2] = a + b``, ``out[:, 1::2] = i a - i b`` (complex (nf, 2 k), from
    ``a``, ``b`` (nf, k)), the second by parts: NumPy's ``i (x + i y)`` is ``(-y, x)``
    exactly, so ``i a - i b`` is ``(Im b - Im a, Re a - Re b)``, without its two complex
    products and the columns' concatenation (the same values)."""
    np.add(a, b, out=out[:, 0::2])
    np.subtract(b.imag, a.imag, out=out.real[:, 1::2])
    np.subtract(a.real, b.real, out=out.imag[:, 1::2])


def _complex_residues(coef: np.ndarray, n_real: int) -> np.ndarray:
    """Real coefficients (n, m) of :func:`_basis` to complex residues of every pole."""
    real = coef[:n_real].astype(complex)
    c1, c2 = coef[n_real::2], coef[n_real + 1 :: 2]
    pair = np.empty((2 * c1.shape[0],) + coef.shape[1:], dtype=complex)
    pair[0::2] = c1 + 1j * c2
    pair[1::2] = c1 - 1j * c2
    return np.concatenate([real, pair], axis=0)


def _all_poles(real: np.ndarray, cplx: np.ndarray) -> np.ndarray:
    pair = np.empty(2 * cplx.size, dtype=complex)
    pair[0::2] = cplx
    pair[1::2] = np.conj(cplx)
    return np.concatenate([real.astype(complex), pair])


def starting_poles(
    f_lo: float, f_hi: float, n_pairs: int, damping: float = 0.01, n_real: int = 0
) -> np.ndarray:
    """``n_pairs`` complex pairs log-spaced from ``f_lo`` to ``f_hi`` [Hz], ``Re = -damping
    |Im|`` (Gustavsen & Semlyen 1999 §4: weakly damped, spread over the band), and
    ``n_real`` real poles log-spaced over the same range (for overdamped, relaxation-like
    responses such as those of large loss factors)."""
    beta = 2.0 * np.pi * np.geomspace(f_lo, f_hi, n_pairs)
    real = -2.0 * np.pi * np.geomspace(f_lo, f_hi, n_real) if n_real else np.zeros(0)
    return _all_poles(real, -damping * beta + 1j * beta)


def relocate_poles(
    frequency: np.ndarray, response: np.ndarray, weight: np.ndarray, poles: np.ndarray,
    constant: bool = True,
) -> np.ndarray:  # fmt: skip
    """One relaxed vector-fitting iteration: the zeros of ``sigma``, stable (flipped).

    ``frequency`` (nf,) [Hz]; ``response`` (nf, m) complex; ``weight`` (nf, m) real
    positive (the least-squares weight of each sample); ``poles`` the current set.
    """
    s = 2j * np.pi * np.asarray(frequency, dtype=float)
    real, cplx = _split(poles)
    phi = _basis(s, real, cplx)
    nf, n = phi.shape
    n_resp = response.shape[1]
    offs = n + 1 if constant else n
    rows = []
    scale = 0.0
    # each response's rows [w phi, (w), -w h phi, -w h], real and imaginary parts
    # apart, column-normalised into a Fortran-ordered buffer for LAPACK's QR (dgeqrf:
    # the factorisation np.linalg.qr makes, without its copies; issue 11). The left
    # block [w phi, (w)] and its column norms depend on the weight alone: the responses
    # sharing a weight column (fit_track's transfers share the first point's) reuse
    # them; each column's norm is its own row-by-row sum, so the values (and the
    # matrix LAPACK factors) are those of the whole matrix built anew (issue 15).
    # Factoring the left block once per weight and applying its Q^T to each right block
    # (dormqr) gives R22 at 0.75x the CPU (0.5x where transfers share the weight), but
    # other rounding: the 60-100-pole fits' first relocations (cond 1e12-1e15) then take
    # other poles, and the errors of the fits the time domain reports move either way
    # (0.84x-1.85x in the time-domain tests; a 60-pole fit of a rational receptance
    # refused, its discrete model 2e3 off): benchmarks/bench_vector_fit.py
    # Where dgeqrf factors [w phi | right] unblocked (dgeqr2), at least SHARED_POLES
    # poles, the left block's reflectors are computed once for SHARED_RESPONSES or more
    # responses of one weight and applied to each one's right block: the same operations
    # in the same order (householder.SharedLeft: R22 bit for bit), the left block's own
    # updates once instead of per response (60 poles: 5.1 ms per response, 4.2 ms and
    # 1.6 ms once, 1966 rows). The responses of one weight need not be adjacent:
    # fit_track's transfers share the first point's weight, after the other points' own
    # (its refit at speed: weights [w0, w1, w2, w3, w0, w0, w0, w0]); the reflectors of
    # w0 are made for the first response and kept for the transfers (the rows and their
    # order unchanged)
    n_col = offs + n + 1
    shared = (n >= SHARED_POLES and n_col <= householder.UNBLOCKED_COLUMNS
              and householder.agrees())  # fmt: skip
    owner = _weight_owners(weight)  # each response's first response of its weight
    counts = np.bincount(owner, minlength=n_resp)
    kept: dict[int, householder.SharedLeft] = {}  # the shared weights' reflectors, by owner
    # the blocks' real rows, column-normalised, written in one compiled pass each where
    # LAPACK factors them (normalise.normalised_rows: NumPy's values bit for bit, without
    # its five passes and temporaries; 2 nf x 2 n per response, issue 15)
    left_f = np.empty((2 * nf, offs), order="F")
    left_norms = np.empty(offs)
    a_f = np.empty((2 * nf, n_col), order="F")
    right_f = a_f[:, offs:]
    phi_f = np.asfortranarray(phi)  # each column one run for normalised_rows
    product = np.empty((nf, n), dtype=complex, order="F")
    ones = np.ones(nf)
    unit = np.ones((nf, 1), dtype=complex)
    lwork = None
    w_left = None
    reflectors = None
    for m in range(n_resp):
        w = np.ascontiguousarray(weight[:, m])
        if owner[m] in kept:  # a later response of a weight whose reflectors are made
            reflectors = kept[owner[m]]
            w_left = None  # left_f no longer this weight's block: made anew when needed
        elif w_left is None or not np.array_equal(w, w_left):
            w_left = w
            normalised_rows(phi_f, w, left_f[:, :n], left_norms[:n])  # [w phi]
            if constant:  # [w; 0]
                normalised_rows(unit, w, left_f[:, n:], left_norms[n:])
            reflectors = None
            if shared and counts[owner[m]] >= SHARED_RESPONSES:
                reflectors = householder.SharedLeft(left_f, n + 1)
                kept[int(owner[m])] = reflectors
        wh = -w[:, None] * response[:, m][:, None]
        norms = np.empty(n + 1)
        normalised_rows(np.multiply(wh, phi_f, out=product), ones, right_f[:, :n], norms[:n])
        normalised_rows(wh, ones, right_f[:, n:], norms[n:])
        scale += float(np.sum((weight[:, m] * np.abs(response[:, m])) ** 2))
        if reflectors is not None:
            rows.append(reflectors.triangle(right_f) * norms)
            continue
        a_f[:, :offs] = left_f
        if lwork is None:
            lwork = int(_geqrf(a_f, lwork=-1)[2][0])
        qr = _geqrf(a_f, lwork=lwork, overwrite_a=1)[0]
        rows.append(np.triu(qr[offs:n_col, offs:]) * norms)
    scale = np.sqrt(scale) / nf
    constraint = scale * np.concatenate([np.sum(phi.real, axis=0), [float(nf)]])
    big = np.concatenate(rows + [constraint[None, :]], axis=0)
    rhs = np.zeros(big.shape[0])
    rhs[-1] = scale * nf
    col = np.linalg.norm(big, axis=0)
    col[col == 0.0] = 1.0
    x = np.linalg.lstsq(big / col, rhs, rcond=None)[0] / col
    c_sigma, d_sigma = x[:n], x[n]
    if abs(d_sigma) < 1e-8:
        d_sigma = 1e-8 if d_sigma >= 0 else -1e-8
    # state space of sigma: real poles diag, pairs [[re, im], [-im, re]], b = 1 / (2, 0)
    a_mat = np.zeros((n, n))
    b_vec = np.zeros(n)
    nr = real.size
    a_mat[np.arange(nr), np.arange(nr)] = real
    b_vec[:nr] = 1.0
    for i, p in enumerate(cplx):
        k = nr + 2 * i
        a_mat[k : k + 2, k : k + 2] = [[p.real, p.imag], [-p.imag, p.real]]
        b_vec[k] = 2.0
    zeros = np.linalg.eigvals(a_mat - np.outer(b_vec, c_sigma) / d_sigma)
    zeros = np.where(zeros.real > 0.0, -np.conj(zeros), zeros)  # flip unstable poles
    zeros = np.where(zeros.real == 0.0, zeros - 1e-6 * np.abs(zeros) - 1e-9, zeros)
    r2, c2 = _split(zeros)
    return _all_poles(np.sort(r2), c2[np.argsort(c2.imag)])


def _weight_owners(weight: np.ndarray) -> np.ndarray:
    """For each column of ``weight`` (nf, m), the first column equal to it bit for bit
    (itself if none before it is): the responses that share a left block."""
    owner = np.arange(weight.shape[1])
    for m in range(1, weight.shape[1]):
        for j in range(m):
            if owner[j] == j and np.array_equal(weight[:, m], weight[:, j]):
                owner[m] = j
                break
    return owner


def _geqrf(*args, **kwargs):
    """LAPACK's dgeqrf (``scipy.linalg.lapack``: R above the diagonal, Householder
    vectors below), imported on first use."""
    from scipy.linalg.lapack import dgeqrf

    return dgeqrf(*args, **kwargs)


def _put(a: np.ndarray, col: int, block: np.ndarray) -> None:
    """``a[:, col : col + k] = [Re block; Im block]`` for a complex ``block`` (nf, k)."""
    nf, k = block.shape
    a[:nf, col : col + k] = block.real
    a[nf:, col : col + k] = block.imag


def fit_residues(
    frequency: np.ndarray, response: np.ndarray, poles: np.ndarray,
    weight: np.ndarray | None = None, constant: bool = True,
) -> PoleResidueModel:  # fmt: skip
    """Residues and constants of every response for fixed ``poles`` (least squares).

    ``weight`` (nf,) is shared by every column (one solve for all of them) or (nf, m)
    per column (the column-normalised systems solved batched by QR,
    :func:`~solver.time_domain.least_squares.weighted_lstsq_columns`, the SVD where one is
    near deficient); ``None`` is uniform.
    """
    s = 2j * np.pi * np.asarray(frequency, dtype=float)
    real, cplx = _split(poles)
    phi = _basis(s, real, cplx)
    if constant:
        phi = np.concatenate([phi, np.ones((s.size, 1))], axis=1)
    response = np.asarray(response, dtype=complex)
    if weight is None:
        weight = np.ones(s.size)
    weight = np.asarray(weight, dtype=float)

    def solve(w: np.ndarray, h: np.ndarray) -> np.ndarray:
        a = w[:, None] * phi
        a = np.concatenate([a.real, a.imag], axis=0)
        b = w[:, None] * h
        b = np.concatenate([b.real, b.imag], axis=0)
        norms = np.linalg.norm(a, axis=0)
        norms[norms == 0.0] = 1.0
        return np.linalg.lstsq(a / norms, b, rcond=None)[0] / norms[:, None]

    if weight.ndim == 1:
        coef = solve(weight, response)
    else:  # one system per column: batched QR, SVD where near deficient (issue 11)
        coef = least_squares.weighted_lstsq_columns(phi, response, weight, None)
    n = phi.shape[1] - (1 if constant else 0)
    d = coef[n] if constant else np.zeros(response.shape[1])
    return PoleResidueModel(_all_poles(real, cplx), _complex_residues(coef[:n], real.size), d)


def fit_residues_passive_constant(
    frequency: np.ndarray, response: np.ndarray, poles: np.ndarray, weight: np.ndarray
) -> PoleResidueModel:
    """:func:`fit_residues` with a constant per column and its own weight column
    (``weight`` (nf, m)), or, if any constant comes out negative (no mass or spring has
    one), every column's without a constant (``constant=False``): both from one
    triangularisation of the weighted systems (the constant is the basis's last
    function, fixed at 0 the second time: :func:`least_squares.solve_triangles`)."""
    s = 2j * np.pi * np.asarray(frequency, dtype=float)
    real, cplx = _split(poles)
    phi = _basis(s, real, cplx)
    phi = np.concatenate([phi, np.ones((s.size, 1))], axis=1)
    response = np.asarray(response, dtype=complex)
    weight = np.asarray(weight, dtype=float)
    tri, norms = least_squares.column_triangles(phi, response, weight)
    coef = least_squares.solve_triangles(tri, norms, 2 * s.size)
    n = phi.shape[1] - 1
    d = coef[n]
    if np.any(d < 0.0):
        zero = np.zeros(response.shape[1])
        coef = least_squares.solve_triangles(tri, norms, 2 * s.size, None, zero)
        d = zero
    return PoleResidueModel(_all_poles(real, cplx), _complex_residues(coef[:n], real.size), d)


def vector_fit(
    frequency: np.ndarray, response: np.ndarray, n_poles: int, weight: np.ndarray | None = None,
    iterations: int = 12, f_start: tuple[float, float] | None = None, constant: bool = True,
    real_fraction: float = 0.0,
) -> PoleResidueModel:  # fmt: skip
    """Relaxed vector fit of ``response`` (nf, m) at ``frequency`` [Hz] with common poles.

    ``n_poles`` (even: complex pairs from :func:`starting_poles` over ``f_start``, default
    the band); ``weight`` (nf, m) or (nf,) least-squares weights (default uniform);
    ``iterations`` pole relocations; ``real_fraction`` of the starting poles real.
    Returns the stable model with its final residues (:func:`vector_fit_poles` the poles
    alone).
    """
    frequency = np.asarray(frequency, dtype=float)
    response = np.asarray(response, dtype=complex).reshape(frequency.size, -1)
    weight = _weights(weight, frequency.size, response.shape)
    poles = vector_fit_poles(frequency, response, n_poles, weight, iterations, f_start,
                             constant, real_fraction)  # fmt: skip
    return fit_residues(frequency, response, poles, weight if weight.shape[1] > 1 else
                        weight[:, 0], constant)  # fmt: skip


def _weights(weight: np.ndarray | None, nf: int, shape: tuple[int, ...]) -> np.ndarray:
    """Least-squares weights broadcast to ``shape`` (nf, m) (``None``: uniform)."""
    if weight is None:
        return np.ones(shape)
    return np.broadcast_to(np.asarray(weight, dtype=float).reshape(nf, -1), shape)


def vector_fit_poles(
    frequency: np.ndarray, response: np.ndarray, n_poles: int, weight: np.ndarray | None = None,
    iterations: int = 12, f_start: tuple[float, float] | None = None, constant: bool = True,
    real_fraction: float = 0.0,
) -> np.ndarray:  # fmt: skip
    """The stable poles [rad/s] of :func:`vector_fit` (same arguments), without the final
    residues (for a caller that fits its own residues with them: one least-squares
    solve per response saved)."""
    frequency = np.asarray(frequency, dtype=float)
    response = np.asarray(response, dtype=complex).reshape(frequency.size, -1)
    weight = _weights(weight, frequency.size, response.shape)
    f_lo, f_hi = f_start or (max(frequency.min(), 1e-3 * frequency.max()), frequency.max())
    n_real = int(round(real_fraction * n_poles))
    store = _STORE.get()
    key = b""
    if store is not None:
        key = _fit_key(frequency, response, weight, n_poles, iterations, (f_lo, f_hi),
                       constant, n_real)  # fmt: skip
        if key in store:
            return store[key].copy()
    poles = starting_poles(f_lo, f_hi, max(1, (n_poles - n_real) // 2), n_real=n_real)
    for _ in range(iterations):
        poles = relocate_poles(frequency, response, weight, poles, constant)
    if store is not None:
        while len(store) >= REMEMBERED_FITS:
            del store[next(iter(store))]
        store[key] = poles.copy()
    return poles


@contextlib.contextmanager
def remembered(store: dict[bytes, np.ndarray]) -> Iterator[None]:
    """Inside, :func:`vector_fit_poles` keeps the poles it finds in ``store`` (the
    caller's, at most :data:`REMEMBERED_FITS`) and returns them again, without the
    relocations, for the same arguments bit for bit (the same arithmetic on the same
    numbers gives the same poles): for a caller that fits the same receptances more than
    once (the tests' runs of one track with other wheels or speeds), which owns the
    store and its lifetime."""
    token = _STORE.set(store)
    try:
        yield
    finally:
        _STORE.reset(token)


def _fit_key(frequency: np.ndarray, response: np.ndarray, weight: np.ndarray, *args) -> bytes:
    """A digest of :func:`vector_fit_poles`' arguments: the arrays' shapes and bytes, the
    pole count, iterations, starting band, constant and real poles (``args``)."""
    digest = hashlib.blake2b(repr(args).encode(), digest_size=32)
    for a in (frequency, response, weight):
        a = np.ascontiguousarray(a)
        digest.update(repr((a.dtype.str, a.shape)).encode())
        digest.update(a.data)
    return digest.digest()


def fit_error(model: PoleResidueModel, frequency: np.ndarray, response: np.ndarray,
              reference: np.ndarray | None = None) -> np.ndarray:  # fmt: skip
    """``max_f |H_fit - H| / max_f |H_ref|`` of each response [-] (``H_ref`` defaults to
    ``H`` itself, column by column)."""
    response = np.asarray(response, dtype=complex).reshape(np.size(frequency), -1)
    ref = response if reference is None else np.asarray(reference).reshape(np.size(frequency), -1)
    peak = np.max(np.abs(ref), axis=0)
    return np.max(np.abs(model(frequency) - response), axis=0) / np.where(peak > 0, peak, 1.0)
