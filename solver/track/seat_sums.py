"""Compiled sums of the seat forces' bays over their load phases (:mod:`.seat_forces`).

On local supports each bay's pad force at the seat is, bin by bin,
``F(k) = sum_j lambda_j(k)^e sum_q r'_qj(k) V_q(k)``: its phases' window sums ``V_q``
(:func:`solver.track.seat_forces._direct_spectra`), their Floquet amplitudes ``r'_qj``
and the multipliers' powers. In numpy the sum over the 32 phases is a product and a sum
per phase over every bin, each a pass over the bay's amplitudes (16 MB) and spectra
(8 MB); here one loop per chunk of bins does every bay's sums in cache, on the real
and imaginary parts apart (so that the compiler vectorises the loop over the bins).
The same operations per bin as numpy's complex products and sums, in the same order
(phases, then waves), but for the compiler's fused multiply-adds: round-off.
"""

from __future__ import annotations

import numba
import numpy as np

from solver import compile_lock


@compile_lock.locked
@numba.njit(cache=True, nogil=True)
def pad_sums(vr, vi, cr_right, ci_right, cr_left, ci_left, pr, pi, exponents, n_right,
             out_r, out_i):  # fmt: skip  # pragma: no cover - compiled
    """``out[b, k] = sum_j p[e_b, j, k] sum_q c[q, j, k] v[b, q, k]`` for each bay ``b``
    (real parts ``*r``, imaginary ``*i``): ``v`` (bays, phases, K) its window sums,
    ``c`` (phases, J, K) the amplitudes of the bays right of the seat (the first
    ``n_right``) or left of it, ``p`` (E, J, K) the multipliers' powers and
    ``exponents`` (bays,) each bay's power; ``out`` (bays, K)."""
    n_bays, n_phases, n_bins = vr.shape
    n_waves = cr_right.shape[1]
    acc_r = np.empty((n_waves, n_bins))
    acc_i = np.empty((n_waves, n_bins))
    for b in range(n_bays):
        if b < n_right:
            cr, ci = cr_right, ci_right
        else:
            cr, ci = cr_left, ci_left
        acc_r[:] = 0.0
        acc_i[:] = 0.0
        for q in range(n_phases):
            xr = vr[b, q]
            xi = vi[b, q]
            for j in range(n_waves):
                ar = cr[q, j]
                ai = ci[q, j]
                sr = acc_r[j]
                si = acc_i[j]
                for k in range(n_bins):
                    sr[k] += ar[k] * xr[k] - ai[k] * xi[k]
                    si[k] += ar[k] * xi[k] + ai[k] * xr[k]
        e = exponents[b]
        for k in range(n_bins):
            tr = 0.0
            ti = 0.0
            for j in range(n_waves):
                tr += pr[e, j, k] * acc_r[j, k] - pi[e, j, k] * acc_i[j, k]
                ti += pr[e, j, k] * acc_i[j, k] + pi[e, j, k] * acc_r[j, k]
            out_r[b, k] = tr
            out_i[b, k] = ti
