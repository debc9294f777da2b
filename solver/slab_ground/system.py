"""The modal systems of eq. (1) (``solver.slab_ground.slab``) built from the mobilities'
real products in one compiled pass.

Per frequency and parity class the system ``A = diag(p) Gamma + diag(M)`` (nc, nc) is
written in Fortran order (``A^T`` in C order: ``Gamma`` is symmetric, so entry (j, i) of
the C-order buffer is ``p_i Gamma_ij``) straight from the packed real and imaginary parts
``mobility.weighted_products`` gives, through ``mobility.packed_index``'s ``full`` map:
one gather per entry instead of the packed complex values, their unpacked copy, the
product with ``p`` into another buffer and ``numpy.linalg.solve``'s transposing copy of
that (tram slab on soft ground, 32 frequencies of a 225-mode class: 11.0 -> 3.3 ms, and
the solve's copy of a Fortran-ordered stack 55.5 -> 50.1 ms). ``Gamma`` itself is not
unpacked: the rows ``mobility.PackedMobility.rows`` reads are, when a caller needs them.
"""

from __future__ import annotations

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from solver import compile_lock
from solver.slab_ground.mobility import packed_index


@intrinsic
def _fma(typingctx, a, b, c):  # pragma: no cover - compiled
    """``a b + c`` rounded once (LLVM's ``fma``)."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        double = ir.DoubleType()
        fnty = ir.FunctionType(double, [double, double, double])
        fn = builder.module.declare_intrinsic("llvm.fma", [double], fnty)
        return builder.call(fn, args)

    return sig, codegen


@compile_lock.locked
@numba.njit(cache=True, nogil=True)
def _system_matrices(re, im, full, p, norm, out):  # pragma: no cover - compiled
    """``out[f, j, i] = p[f, i] (re[f, k] + i im[f, k]) + delta_ij norm[i]``, ``k =
    full[j nc + i]``: ``diag(p) Gamma + diag(M)`` of each row f in Fortran order. The
    complex product is numpy's (its FMA loop: ``fma(a_r, b_r, -a_i b_i)`` and
    ``fma(a_r, b_i, a_i b_r)``), so each entry is bitwise ``numpy.multiply``'s."""
    nf, nc = p.shape
    for f in range(nf):
        for j in range(nc):
            base = j * nc
            for i in range(nc):
                k = full[base + i]
                ar, ai = p[f, i].real, p[f, i].imag
                br, bi = re[f, k], im[f, k]
                out[f, j, i] = complex(_fma(ar, br, -(ai * bi)), _fma(ar, bi, ai * br))
            out[f, j, j] += norm[j]


def system_matrices(
    both: np.ndarray, rows: slice, p: np.ndarray, norm: np.ndarray, out: np.ndarray
) -> np.ndarray:
    """The systems ``diag(p) Gamma + diag(M)`` (nrows, nc, nc) of the frequencies ``rows``
    of a class's real products ``both`` (``mobility.weighted_products``), ``p`` (nrows, nc)
    the plate terms, ``norm`` (nc,) the modal masses M, written over ``out`` (at least
    nrows nc nc complex, flat) in Fortran order; returned as the (nrows, nc, nc) stack of
    the matrices (a transposed view of ``out``, Fortran-contiguous per matrix)."""
    nf = both.shape[0] // 2
    nrows, nc = p.shape
    re, im = both[rows], both[nf + rows.start : nf + rows.stop]
    buffer = out[: nrows * nc * nc].reshape(nrows, nc, nc)
    _system_matrices(re, im, packed_index(nc)[1], np.ascontiguousarray(p), norm, buffer)
    return np.swapaxes(buffer, 1, 2)
