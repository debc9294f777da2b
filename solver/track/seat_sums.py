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


@numba.njit(cache=True, nogil=True, inline="always")
def _multiply_add(sr, si, ar, ai, xr, xi):  # pragma: no cover - compiled
    """``s += a x`` bin by bin, complex, on real parts ``*r`` and imaginary parts ``*i``
    apart (each (K,)): the one complex multiply-add of every sum below."""
    for k in range(sr.size):
        sr[k] += ar[k] * xr[k] - ai[k] * xi[k]
        si[k] += ar[k] * xi[k] + ai[k] * xr[k]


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
                _multiply_add(acc_r[j], acc_i[j], cr[q, j], ci[q, j], xr, xi)
        e = exponents[b]
        for k in range(n_bins):
            tr = 0.0
            ti = 0.0
            for j in range(n_waves):
                tr += pr[e, j, k] * acc_r[j, k] - pi[e, j, k] * acc_i[j, k]
                ti += pr[e, j, k] * acc_i[j, k] + pi[e, j, k] * acc_r[j, k]
            out_r[b, k] = tr
            out_i[b, k] = ti


@compile_lock.locked
@numba.njit(cache=True, nogil=True)
def rail_sums(vr, vi, ur, ui, wr, wi, ar, ai, br, bi, cr, ci, pr, pi, rr, ri, exponents,
              n_right, out_r, out_i):  # fmt: skip  # pragma: no cover - compiled
    """The slab's rail at the seat per bay (:func:`solver.track.seat_forces._rail_at_seat`
    regrouped): ``su_r = sum_q u[q, r] v[b, q]``, ``sv_r = sum_q w[q, r] v[b, q]``
    (``u``, ``w`` (phases, Jr, K) the rail's ``A u``, ``A v`` with the windows' shifts),
    then with ``N``, ``F`` = ``sv``, ``su`` for the bays right of the seat (the first
    ``n_right``, side 0) and ``su``, ``sv`` left of it (side 1):
    ``out[b] = sum_j p[e_b, j] g_j + sum_r rho[e_b, r] c[s, r] N_r``, ``g_j = -sum_r
    (a[s, r, j] N_r + b[s, r, j] F_r)``; ``a``, ``b`` (2, Jr, J, K), ``c`` (2, Jr, K),
    ``p`` (E, J, K) and ``rho`` ``r*`` (E, Jr, K) the powers. Real parts ``*r``,
    imaginary ``*i``; ``out`` (bays, K)."""
    n_bays, n_phases, n_bins = vr.shape
    n_rail = ur.shape[1]
    n_waves = ar.shape[2]
    su_r = np.empty((n_rail, n_bins))
    su_i = np.empty((n_rail, n_bins))
    sv_r = np.empty((n_rail, n_bins))
    sv_i = np.empty((n_rail, n_bins))
    g_r = np.empty(n_bins)
    g_i = np.empty(n_bins)
    for b in range(n_bays):
        su_r[:] = 0.0
        su_i[:] = 0.0
        sv_r[:] = 0.0
        sv_i[:] = 0.0
        for q in range(n_phases):
            xr = vr[b, q]
            xi = vi[b, q]
            for r in range(n_rail):
                _multiply_add(su_r[r], su_i[r], ur[q, r], ui[q, r], xr, xi)
                _multiply_add(sv_r[r], sv_i[r], wr[q, r], wi[q, r], xr, xi)
        if b < n_right:
            s = 0
            nr_, ni_, fr_, fi_ = sv_r, sv_i, su_r, su_i
        else:
            s = 1
            nr_, ni_, fr_, fi_ = su_r, su_i, sv_r, sv_i
        e = exponents[b]
        tr = out_r[b]
        ti = out_i[b]
        tr[:] = 0.0
        ti[:] = 0.0
        for j in range(n_waves):
            g_r[:] = 0.0
            g_i[:] = 0.0
            for r in range(n_rail):
                a_r = ar[s, r, j]
                a_i = ai[s, r, j]
                c_r = br[s, r, j]
                c_i = bi[s, r, j]
                n_r = nr_[r]
                n_i = ni_[r]
                f_r = fr_[r]
                f_i = fi_[r]
                for k in range(n_bins):
                    g_r[k] -= a_r[k] * n_r[k] - a_i[k] * n_i[k]
                    g_i[k] -= a_r[k] * n_i[k] + a_i[k] * n_r[k]
                    g_r[k] -= c_r[k] * f_r[k] - c_i[k] * f_i[k]
                    g_i[k] -= c_r[k] * f_i[k] + c_i[k] * f_r[k]
            _multiply_add(tr, ti, pr[e, j], pi[e, j], g_r, g_i)
        for r in range(n_rail):
            c_r = cr[s, r]
            c_i = ci[s, r]
            n_r = nr_[r]
            n_i = ni_[r]
            h_r = rr[e, r]
            h_i = ri[e, r]
            for k in range(n_bins):
                hr = c_r[k] * n_r[k] - c_i[k] * n_i[k]
                hi = c_r[k] * n_i[k] + c_i[k] * n_r[k]
                tr[k] += h_r[k] * hr - h_i[k] * hi
                ti[k] += h_r[k] * hi + h_i[k] * hr
