"""The column-normalised real rows of vector fitting's least-squares blocks in one pass
(:func:`~.vector_fit.relocate_poles`).

Each pole relocation factors, per response, the matrix of the rows ``[Re B; Im B]`` of
complex blocks ``B`` (nf, k) (the weighted basis ``w phi`` and ``-w h phi``, ``-w h``),
every column divided by its Euclidean norm (Gustavsen & Semlyen 1999 §3: the columns
scaled alike before the QR). NumPy does that in five passes with temporaries (the real
and imaginary parts copied into a C-ordered buffer, its squares, their sum over the
rows, the quotients written in Fortran order for LAPACK); here compiled loops read each
column of the block and write the normalised column where LAPACK will factor it.

The values are NumPy's bit for bit: each product ``w_i x`` is one IEEE product (NumPy's
real-times-complex multiplies both parts by ``w_i`` alone), each norm the square root of
the squares summed row by row in order (the real rows, then the imaginary ones: NumPy's
``add.reduce`` over the first axis of a C-ordered array, which accumulates row by row;
here four columns' sums side by side, each in that order), and each quotient one IEEE
division; numba contracts no product and sum into a fused multiply-add without
fast-math flags. ``tests/test_vector_fit_normalise.py`` checks them against NumPy's own.
"""

from __future__ import annotations

import numba
import numpy as np

from solver import compile_lock


@compile_lock.locked  # a cached specialisation loaded without numba's registry refresh
@numba.njit(cache=True, nogil=True)
def normalised_rows(block: np.ndarray, w: np.ndarray, out: np.ndarray, norms: np.ndarray) -> None:
    """``out[:nf] = Re(w B) / n``, ``out[nf:] = Im(w B) / n`` column by column, with
    ``n`` each column's norm ``sqrt(sum_i Re(w_i B_ij)^2 + sum_i Im(w_i B_ij)^2)`` (1
    where it is 0), written to ``norms``.

    ``block`` ``B`` (nf, k) complex [-], any order (Fortran order: each column read in
    one run); ``w`` (nf,) real row weights [-]; ``out`` (2 nf, k) real, any order
    (Fortran order: each column written in one run); ``norms`` (k,) real."""
    nf, k = block.shape
    j = 0
    while j < k:  # the norms, four columns at a time (four independent sums)
        if j + 4 <= k:
            t0 = t1 = t2 = t3 = 0.0
            for i in range(nf):
                wi = w[i]
                v0, v1 = wi * block[i, j].real, wi * block[i, j + 1].real
                v2, v3 = wi * block[i, j + 2].real, wi * block[i, j + 3].real
                t0 += v0 * v0
                t1 += v1 * v1
                t2 += v2 * v2
                t3 += v3 * v3
            for i in range(nf):
                wi = w[i]
                v0, v1 = wi * block[i, j].imag, wi * block[i, j + 1].imag
                v2, v3 = wi * block[i, j + 2].imag, wi * block[i, j + 3].imag
                t0 += v0 * v0
                t1 += v1 * v1
                t2 += v2 * v2
                t3 += v3 * v3
            norms[j], norms[j + 1], norms[j + 2], norms[j + 3] = t0, t1, t2, t3
            j += 4
        else:
            total = 0.0
            for i in range(nf):
                v = w[i] * block[i, j].real
                total += v * v
            for i in range(nf):
                v = w[i] * block[i, j].imag
                total += v * v
            norms[j] = total
            j += 1
    re = np.empty(nf)
    im = np.empty(nf)
    for j in range(k):
        norm = np.sqrt(norms[j])
        if norm == 0.0:
            norm = 1.0
        norms[j] = norm
        for i in range(nf):
            z = block[i, j]
            re[i] = w[i] * z.real
            im[i] = w[i] * z.imag
        col = out[:, j]
        for i in range(nf):
            col[i] = re[i] / norm
        for i in range(nf):
            col[nf + i] = im[i] / norm
