"""Weighted linear least squares of the rational fits (:mod:`.rational`, :mod:`.vector_fit`):
real coefficients of a complex basis fitted to complex responses, one SVD solve for a
weight shared by every response, or one Householder QR per response with its own weight
(SVD where the basis is near deficient). Dimensionless: the callers scale the columns.
"""

from __future__ import annotations

import numpy as np


def weighted_lstsq(
    phi: np.ndarray, response: np.ndarray, w: np.ndarray, zero_rows: np.ndarray | None
) -> np.ndarray:
    """Real coefficients ``x`` minimising ``|w (phi x - response)|^2`` (real and imaginary
    rows) plus ``|zero_rows x|^2``; ``phi`` (nf, nb) complex, ``response`` (nf, nr),
    ``w`` (nf,); columns scaled to unit norm for the solve. Returns (nb, nr)."""
    a = w[:, None] * phi
    b = w[:, None] * response
    rows_a, rows_b = [a.real, a.imag], [b.real, b.imag]
    if zero_rows is not None:
        rows_a.append(zero_rows)
        rows_b.append(np.zeros((zero_rows.shape[0], response.shape[1])))
    a = np.concatenate(rows_a, axis=0)
    b = np.concatenate(rows_b, axis=0)
    norms = np.linalg.norm(a, axis=0)
    norms[norms == 0.0] = 1.0
    return np.linalg.lstsq(a / norms, b, rcond=None)[0] / norms[:, None]


# Largest condition number [-] of a column-normalised system solved by QR: far below the
# SVD's rank cut ``1 / (eps max(m, n))`` (~2.6e12 for 1700 rows), so there both give the
# one full-rank least-squares solution; above it the SVD path (rcond semantics).
QR_CONDITION_LIMIT = 1e10


def column_systems(
    phi: np.ndarray, response: np.ndarray, w: np.ndarray, zero_rows: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray]:
    """Each response's weighted system ``[A_j | b_j]`` of :func:`weighted_lstsq` (real
    and imaginary rows, then ``zero_rows``), the columns of ``A_j`` scaled to unit norm,
    written into one buffer (n_resp, nb + 1, 2 nf + nz): ``out[j]`` is ``[A_j | b_j]``
    transposed, i.e. Fortran-ordered as LAPACK takes it. Also returns the norms (n_resp, nb)."""
    nf, nb = phi.shape
    nz = 0 if zero_rows is None else zero_rows.shape[0]
    out = np.empty((response.shape[1], nb + 1, 2 * nf + nz))
    wt = w.T[:, None, :]  # (n_resp, 1, nf)
    np.multiply(wt, phi.real.T[None], out=out[:, :nb, :nf])
    np.multiply(wt, phi.imag.T[None], out=out[:, :nb, nf : 2 * nf])
    out[:, nb, :nf] = w.T * response.real.T
    out[:, nb, nf : 2 * nf] = w.T * response.imag.T
    if zero_rows is not None:
        out[:, :nb, 2 * nf :] = zero_rows.T[None]
        out[:, nb, 2 * nf :] = 0.0
    norms = np.sqrt(np.einsum("jbm,jbm->jb", out[:, :nb], out[:, :nb]))
    norms[norms == 0.0] = 1.0
    out[:, :nb] /= norms[:, :, None]
    return out, norms


def weighted_lstsq_columns(
    phi: np.ndarray, response: np.ndarray, w: np.ndarray, zero_rows: np.ndarray | None
) -> np.ndarray:
    """:func:`weighted_lstsq` of every column ``j`` of ``response`` (nf, nr) with its own
    weight ``w[:, j]`` (``w`` (nf, nr)): each column-normalised system ``[A_j | b_j]``
    (:func:`column_systems`, one buffer) triangularised in place (Householder QR of the
    augmented matrix, LAPACK ``dgeqrf``: ``R = [[R_A, Q^T b], [0, rho]]``), then
    ``x_j = R_A^-1 (Q^T b)`` for all columns at once (Golub & Van Loan, Matrix
    Computations, 4th ed., §5.3.3). A column whose ``R_A`` has a condition number above
    :data:`QR_CONDITION_LIMIT` is solved by the SVD (:func:`weighted_lstsq`) instead.
    Returns (nb, nr)."""
    nb, nr = phi.shape[1], response.shape[1]
    systems, norms = column_systems(phi, response, w, zero_rows)
    tri = _triangles(systems)
    r_a, qtb = tri[:, :, :nb], tri[:, :, nb]
    sv = np.linalg.svd(r_a, compute_uv=False)
    ok = sv[:, -1] * QR_CONDITION_LIMIT > sv[:, 0]
    coef = np.empty((nr, nb))
    if np.any(ok):  # back substitution (LU of a triangular matrix pivots nowhere)
        coef[ok] = np.linalg.solve(r_a[ok], qtb[ok][:, :, None])[:, :, 0]
    if not np.all(ok):  # the SVD path (rcond semantics) where the basis is near deficient
        for j in np.flatnonzero(~ok):
            coef[j] = weighted_lstsq(phi, response[:, j : j + 1], w[:, j], zero_rows)[:, 0]
        norms[~ok] = 1.0  # those are unscaled already
    return (coef / norms).T


def column_triangles(
    phi: np.ndarray, response: np.ndarray, w: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The triangles ``[R_A | Q^T b]`` (nr, nb, nb + 1) of each column's weighted,
    column-normalised system (:func:`column_systems`, no extra rows) and the norms
    (nr, nb): what :func:`weighted_lstsq_columns` factors, kept so that the same systems
    can be solved again with rows added or the last coefficient fixed
    (:func:`solve_triangles`) without triangularising the ``2 nf`` rows again."""
    systems, norms = column_systems(phi, response, w, None)
    return _triangles(systems), norms


def _triangles(systems: np.ndarray) -> np.ndarray:
    """The upper triangles ``[R_A | Q^T b]`` (nr, nb, nb + 1) of the systems
    ``[A_j | b_j]`` of :func:`column_systems` (each triangularised in place: Householder
    QR of the augmented matrix, LAPACK ``dgeqrf``; the row ``rho`` of the residual left
    out)."""
    from scipy.linalg import lapack

    nr, n_cols = systems.shape[:2]
    tri = np.empty((nr, n_cols - 1, n_cols))
    for j in range(nr):
        qr, _, _, info = lapack.dgeqrf(systems[j].T, lwork=64 * n_cols, overwrite_a=True)
        if info != 0:
            raise np.linalg.LinAlgError(f"dgeqrf failed (info {info})")
        tri[j] = np.triu(qr[: n_cols - 1])
    return tri


def solve_triangles(
    tri: np.ndarray, norms: np.ndarray, n_rows: int, zero_rows: np.ndarray | None = None,
    fixed: np.ndarray | None = None,
) -> np.ndarray:  # fmt: skip
    """:func:`weighted_lstsq_columns` with ``zero_rows`` from the :func:`column_triangles`
    ``tri``, ``norms`` of its systems (``n_rows`` rows each, ``2 nf``): the triangle of
    ``[R_A | Q^T b]`` stacked on ``[zero_rows / norms | 0]``, its columns normalised
    again (to those of the whole system), is that of the whole system (the rows of
    ``Q^T`` beyond ``nb`` carry only the residual); then back substitution. ``fixed``
    (nr,) fixes each column's last coefficient (the last basis function's) there:
    ``x = R_11^-1 (Q^T b - r_12 c)`` from the same triangle, the least-squares solution
    of the others for the response minus that term. Where a triangle's condition number
    is above :data:`QR_CONDITION_LIMIT`, the minimum-norm solution by the SVD of the
    triangle with :func:`weighted_lstsq`'s cut (``eps max(rows, nb)`` of the largest
    singular value; ``R = U S V^T`` makes ``Q U S V^T`` the SVD of the system). Returns
    (nb, nr), or (nb - 1, nr) with ``fixed``."""
    nr, nb = norms.shape
    t, scale = tri, norms
    if zero_rows is not None and zero_rows.shape[0]:
        n_rows += zero_rows.shape[0]
        z = np.zeros((nr, zero_rows.shape[0], nb + 1))
        z[:, :, :nb] = zero_rows[None] / norms[:, None, :]
        stack = np.concatenate([tri, z], axis=1)
        again = np.sqrt(np.einsum("jmb,jmb->jb", stack[:, :, :nb], stack[:, :, :nb]))
        again[again == 0.0] = 1.0
        stack[:, :, :nb] /= again[:, None, :]
        scale = norms * again
        t = np.linalg.qr(stack, mode="r")
    k = nb if fixed is None else nb - 1
    r_a = np.triu(t[:, :k, :k])
    rhs = t[:, :k, nb].copy()
    if fixed is not None:
        rhs -= t[:, :k, nb - 1] * (np.asarray(fixed, dtype=float) * scale[:, nb - 1])[:, None]
    sv = np.linalg.svd(r_a, compute_uv=False)
    ok = sv[:, -1] * QR_CONDITION_LIMIT > sv[:, 0]
    coef = np.empty((nr, k))
    if np.any(ok):
        coef[ok] = np.linalg.solve(r_a[ok], rhs[ok][:, :, None])[:, :, 0]
    cut = np.finfo(float).eps * max(n_rows, k)
    for j in np.flatnonzero(~ok):  # the SVD path (rcond semantics)
        coef[j] = np.linalg.lstsq(r_a[j], rhs[j], rcond=cut)[0]
    return (coef / scale[:, :k]).T
