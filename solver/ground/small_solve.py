"""Many small complex linear systems at once (the layer matrices of the ground kernels).

``numpy.linalg.solve`` on a stack of 2 x 2 to 8 x 8 systems spends most of its time in
per-matrix overhead; the compiled Gaussian elimination with partial pivoting here solves
the same stack several times faster with the same backward stability (Golub & Van Loan
2013, Matrix Computations, 4th ed., alg. 3.4.1).
"""

from __future__ import annotations

import numba
import numpy as np

from solver import compile_lock


@compile_lock.locked
@numba.njit(cache=True, nogil=True)
def _solve_stack(a: np.ndarray, b: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    nb, n, m = b.shape
    x = b.copy()
    lu = a.copy()
    for s in range(nb):
        for c in range(n):
            # partial pivoting: the largest modulus in column c at or below the diagonal
            piv = c
            best = abs(lu[s, c, c])
            for r in range(c + 1, n):
                v = abs(lu[s, r, c])
                if v > best:
                    best = v
                    piv = r
            if piv != c:
                for j in range(n):
                    tmp = lu[s, c, j]
                    lu[s, c, j] = lu[s, piv, j]
                    lu[s, piv, j] = tmp
                for j in range(m):
                    tmp = x[s, c, j]
                    x[s, c, j] = x[s, piv, j]
                    x[s, piv, j] = tmp
            inv = 1.0 / lu[s, c, c]
            for r in range(c + 1, n):
                f = lu[s, r, c] * inv
                if f != 0:
                    for j in range(c + 1, n):
                        lu[s, r, j] -= f * lu[s, c, j]
                    for j in range(m):
                        x[s, r, j] -= f * x[s, c, j]
        for c in range(n - 1, -1, -1):
            inv = 1.0 / lu[s, c, c]
            for j in range(m):
                acc = x[s, c, j]
                for k in range(c + 1, n):
                    acc -= lu[s, c, k] * x[s, k, j]
                x[s, c, j] = acc * inv
    return x


def solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``x`` with ``a @ x = b`` for stacks: ``a`` (..., n, n), ``b`` (..., n, m), complex."""
    a = np.asarray(a, dtype=complex)
    b = np.asarray(b, dtype=complex)
    shape = b.shape
    n, m = a.shape[-1], shape[-1]
    x = _solve_stack(
        np.ascontiguousarray(a.reshape(-1, n, n)), np.ascontiguousarray(b.reshape(-1, n, m))
    )
    return x.reshape(shape)


@numba.njit(cache=True, nogil=True, inline="always")
def _modulus2(z: complex) -> float:  # pragma: no cover - compiled
    """``|z|^2``: orders pivots as ``|z|`` does without the square root and scaling of
    ``hypot`` (both moduli below ~1e-154, where the squares underflow, do not occur in
    the layer and stiffness matrices here, whose columns hold O(1) to O(mu k) entries)."""
    return z.real * z.real + z.imag * z.imag


@numba.njit(cache=True, nogil=True, inline="always")
def _solve_one(a: np.ndarray, x: np.ndarray) -> None:  # pragma: no cover - compiled
    """``a x = b`` in place for one (n, n) system and (n, m) right-hand sides ``x``
    (partial pivoting on the squared modulus, :func:`_modulus2`)."""
    n, m = x.shape
    for c in range(n):
        piv = c
        best = _modulus2(a[c, c])
        for r in range(c + 1, n):
            v = _modulus2(a[r, c])
            if v > best:
                best = v
                piv = r
        if piv != c:
            for j in range(n):
                tmp = a[c, j]
                a[c, j] = a[piv, j]
                a[piv, j] = tmp
            for j in range(m):
                tmp = x[c, j]
                x[c, j] = x[piv, j]
                x[piv, j] = tmp
        inv = 1.0 / a[c, c]
        for r in range(c + 1, n):
            f = a[r, c] * inv
            if f != 0:
                for j in range(c + 1, n):
                    a[r, j] -= f * a[c, j]
                for j in range(m):
                    x[r, j] -= f * x[c, j]
    for c in range(n - 1, -1, -1):
        inv = 1.0 / a[c, c]
        for j in range(m):
            acc = x[c, j]
            for q in range(c + 1, n):
                acc -= a[c, q] * x[q, j]
            x[c, j] = acc * inv
