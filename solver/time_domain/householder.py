"""LAPACK's unblocked Householder QR taken apart, so that vector fitting's responses that
share a left block factor it once (:func:`~.vector_fit.relocate_poles`).

Each pole relocation triangularises, for every response ``m``, the matrix ``[A | B_m]``
(``A`` the weighted partial-fraction basis, the same for every response with the same
weight; ``B_m`` the response's own columns) and keeps the triangle of its last columns,
``R22``. LAPACK's ``dgeqrf`` does that, for at most :data:`UNBLOCKED_COLUMNS` columns, by
``dgeqr2``: column by column, a reflector (``dlarfg``) applied to the columns right of
it (``dlarf``: ``w = C^T v`` by ``dgemv``, ``C -= tau v w^T`` by ``dger``). The
reflectors of ``A``'s columns depend on ``A`` alone, and each column's update on that
column and the reflector alone; so ``A``'s reflectors are computed once (``dgeqrf`` of
``A`` and dummy columns), applied to each ``B_m`` (``dlarf``), and the rows below
``A``'s of each ``B_m`` factored by ``dgeqr2`` (Golub & Van Loan, Matrix Computations,
4th ed., §5.2.2): the same operations as ``dgeqrf`` of each ``[A | B_m]``, without
``A``'s own updates for every response.

The same operations give the same values only where the BLAS computes each column the
same way: OpenBLAS's ``dgemv_t`` takes the columns four at a time (its ``4x4`` kernel)
and the last ``n % 4`` by other kernels, which sum in another order. So every ``dlarf``
here has the column count of ``dgeqr2``'s own call modulo 4 with ``B_m``'s columns at
the same places modulo 4 (dummy columns before ``B_m``, after ``A``: :data:`GROUP`); and
:func:`agrees` checks once per process, on a small matrix, that the triangles are those
of ``dgeqrf`` bit for bit (else the caller keeps ``dgeqrf``).
"""

from __future__ import annotations

import ctypes
import functools
from typing import Any

import numpy as np

#: ``dgeqrf`` factors a matrix of at most this many columns by ``dgeqr2`` alone (LAPACK's
#: ``ilaenv`` crossover ``NX`` for ``DGEQRF``; beyond it the first columns go in blocks)
UNBLOCKED_COLUMNS = 128
#: columns per group of OpenBLAS's ``dgemv_t`` kernel
GROUP = 4

_PTR = ctypes.c_void_p


@functools.lru_cache(maxsize=1)
def _lapack() -> dict[str, Any]:
    """``dlarf`` and ``dgeqr2`` of SciPy's LAPACK (the one ``dgeqrf`` of
    ``scipy.linalg.lapack`` is), from ``scipy.linalg.cython_lapack``'s capsules."""
    import scipy.linalg.cython_lapack as cython_lapack

    get = ctypes.pythonapi.PyCapsule_GetPointer
    get.restype, get.argtypes = ctypes.c_void_p, [ctypes.py_object, ctypes.c_char_p]
    name = ctypes.pythonapi.PyCapsule_GetName
    name.restype, name.argtypes = ctypes.c_char_p, [ctypes.py_object]
    out = {}
    for routine, n_args in (("dlarf", 9), ("dgeqr2", 7)):
        capsule = cython_lapack.__pyx_capi__[routine]
        address = get(capsule, name(capsule))
        out[routine] = ctypes.CFUNCTYPE(None, *([_PTR] * n_args))(address)
    return out


class _Ints:
    """Integers LAPACK takes by reference: one int32 array, an address per value."""

    def __init__(self, values: list[int]) -> None:
        self.values = np.array(values, dtype=np.int32)
        self.base = self.values.ctypes.data

    def __getitem__(self, i: int) -> int:
        return self.base + 4 * i


class SharedLeft:
    """The reflectors of ``dgeqr2`` on ``left`` (m, k) (Fortran-ordered, float) followed by
    ``n_right`` columns, for the triangles of ``[left | right]`` (:meth:`triangle`)."""

    def __init__(self, left: np.ndarray, n_right: int) -> None:
        from scipy.linalg.lapack import dgeqrf

        m, k = left.shape
        self.n_right = n_right
        # dummy columns after `left` (nonzero: dlarf drops trailing zero columns), as
        # many as B's modulo 4 and more than the last group's, so that every column of
        # `left` is updated in the group it has beside B; dgeqrf of these (dgeqr2: at
        # most UNBLOCKED_COLUMNS) makes left's reflectors as that of [left | B] does
        pad = n_right % GROUP + GROUP
        a = np.ones((m, k + pad), order="F")
        a[:, :k] = left
        a, tau, _, info = dgeqrf(a, overwrite_a=1)
        if info != 0:
            raise np.linalg.LinAlgError(f"dgeqrf failed (info {info})")
        self.a, self.tau = a, np.ascontiguousarray(tau[:k])
        self.work = np.zeros(k + n_right + 2 * GROUP)
        # the columns of B's updates with the dummy columns before B (dgeqr2 updates
        # k - j - 1 columns of left's beside B at reflector j): as many modulo 4
        self.skip = [(k - j - 1) % GROUP for j in range(k)]
        self.ints = _Ints([m - j for j in range(k)] + [n_right + q for q in self.skip]
                          + [m, 1, m - k, n_right])  # fmt: skip

    def triangle(self, right: np.ndarray) -> np.ndarray:
        """The upper triangle (n_right, n_right) of ``dgeqrf([left | right])`` below and
        right of ``left``'s columns (``R22``); ``right`` (m, n_right) float."""
        lapack = _lapack()
        a, ints = self.a, self.ints
        m, k = a.shape[0], self.tau.size
        n = self.n_right
        b = np.ones((m, GROUP - 1 + n), order="F")
        b[:, GROUP - 1 :] = right
        ld, one = 2 * k, 2 * k + 1
        base, tau, work = a.ctypes.data, self.tau.ctypes.data, self.work.ctypes.data
        b_base = b.ctypes.data
        left_side = ctypes.c_char_p(b"L")
        for j, skip in enumerate(self.skip):
            diag = base + 8 * (j + j * m)
            diagonal, a[j, j] = a[j, j], 1.0
            lapack["dlarf"](left_side, ints[j], ints[k + j], diag, ints[one], tau + 8 * j,
                            b_base + 8 * (j + (GROUP - 1 - skip) * m), ints[ld], work)  # fmt: skip
            a[j, j] = diagonal
        info = np.zeros(1, dtype=np.int32)
        tau_b = np.zeros(n)
        lapack["dgeqr2"](ints[2 * k + 2], ints[2 * k + 3], b_base + 8 * (k + (GROUP - 1) * m),
                         ints[ld], tau_b.ctypes.data, work, info.ctypes.data)  # fmt: skip
        if info[0] != 0:
            raise np.linalg.LinAlgError(f"dgeqr2 failed (info {info[0]})")
        return np.triu(b[k : k + n, GROUP - 1 :])


@functools.lru_cache(maxsize=1)
def agrees() -> bool:
    """Whether :class:`SharedLeft` gives ``dgeqrf``'s triangles bit for bit here (checked
    once per process on random matrices of 301 rows, left blocks of 12 and 13 columns
    with right blocks of 13 and 14: every column count modulo 4)."""
    from scipy.linalg.lapack import dgeqrf

    rng = np.random.default_rng(15)
    for k, n in ((12, 13), (13, 14)):
        left = np.asfortranarray(rng.standard_normal((301, k)))
        shared = SharedLeft(left, n)
        for _ in range(2):
            right = rng.standard_normal((301, n))
            qr = dgeqrf(np.asfortranarray(np.hstack([left, right])))[0]
            if not np.array_equal(shared.triangle(right), np.triu(qr[k : k + n, k:])):
                return False
    return True
