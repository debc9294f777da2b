"""Compiled real FFTs of the partitioned convolution's blocks (:func:`.loop.run_fast`).

The fast loop transforms, once per block of ``B`` steps, each kernel position's block of
forces zero-padded to ``2 B`` samples (``rfft([u, 0])``, ``B + 1`` bins) and takes the
second half of one inverse transform (``irfft(X, 2 B)[B:]``). Done here in compiled code
the whole block loop runs without returning to Python at every block (the interpreter's
cost per block was a third of the loop's time at ``B = 512``).

Both are the real FFT of length ``N = 2 B`` through one complex FFT of length ``B``
(Cooley & Tukey 1965, iterative radix 2 on split real and imaginary arrays): with
``z[k] = x[2k] + i x[2k+1]`` and ``Z = FFT_B(z)``, the even and odd samples' transforms
are ``E[k] = (Z[k] + conj Z[B-k]) / 2`` and ``O[k] = (Z[k] - conj Z[B-k]) / (2 i)``, and
``X[k] = E[k] + W^k O[k]``, ``W = exp(-2 pi i / N)``, ``k = 0..B`` (Brigham, The Fast
Fourier Transform and its Applications, 1988, §9.3). The inverse undoes the same steps:
``E[k] = (X[k] + conj X[B-k]) / 2``, ``O[k] = (X[k] - conj X[B-k]) / (2 W^k)``,
``z = IFFT_B(E + i O)``. The imaginary parts of ``X[0]`` and ``X[B]`` are ignored, as
``scipy.fft.irfft`` does. Agreement with ``scipy.fft`` is to round-off (~1e-16 of the
largest value; tests/test_time_domain_block_fft.py).
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from solver import compile_lock


class FftPlan(NamedTuple):
    """Tables of the real FFT of length ``2 n``: the bit-reversal permutation ``rev``
    (n,) of the complex FFT of length ``n``, its twiddles ``tw_re``, ``tw_im`` (n,)
    (stage of half-length ``h`` at ``h .. 2h - 1``: ``exp(-2 pi i k / 2h)``; ``tw_im_inv``
    the inverse's, ``-tw_im``), and the
    real-FFT twiddles ``w_re``, ``w_im`` (n + 1,): ``exp(-2 pi i k / 2n)``."""

    rev: np.ndarray
    tw_re: np.ndarray
    tw_im: np.ndarray
    tw_im_inv: np.ndarray
    w_re: np.ndarray
    w_im: np.ndarray


def fft_plan(n: int) -> FftPlan:
    """The :class:`FftPlan` of the real FFT of length ``2 n``, ``n`` a power of 2 (>= 2)."""
    if n < 2 or n & (n - 1):
        raise ValueError(f"block length {n} is not a power of 2")
    bits = n.bit_length() - 1
    index = np.arange(n)
    rev = np.zeros(n, dtype=np.int64)
    for b in range(bits):
        rev |= ((index >> b) & 1) << (bits - 1 - b)
    tw = np.ones(n, dtype=complex)
    h = 1
    while h < n:
        tw[h : 2 * h] = np.exp(-1j * np.pi * np.arange(h) / h)
        h *= 2
    w = np.exp(-1j * np.pi * np.arange(n + 1) / n)
    return FftPlan(rev, tw.real.copy(), tw.imag.copy(), -tw.imag, w.real.copy(), w.imag.copy())


@numba.njit(cache=True, nogil=True)
def _cfft(re, im, plan, sign):
    """In-place complex FFT of length ``n`` of ``re + i im`` (unscaled; ``sign`` 1.0 the
    forward transform, -1.0 the inverse, with the conjugate twiddles): the bit-reversal
    permutation, then :func:`_cfft_permuted`. (``sign`` a float, not a bool: a bool
    argument is typed as a literal, and each direction would be compiled apart, ~2.3 s
    of CPU each.)"""
    rev = plan.rev
    for i in range(re.size):
        j = rev[i]
        if j > i:
            re[i], re[j] = re[j], re[i]
            im[i], im[j] = im[j], im[i]
    _cfft_permuted(re, im, plan, sign)


@numba.njit(cache=True, nogil=True)
def _cfft_permuted(re, im, plan, sign):
    """The butterflies of :func:`_cfft` on input already in bit-reversed order (the
    callers write it there as they fill ``re``, ``im``: no permutation pass):
    :func:`_butterflies` on one transform."""
    tw_im = plan.tw_im_inv if sign < 0.0 else plan.tw_im
    _butterflies(re, im, plan.tw_re, tw_im, sign, 1)


@numba.njit(cache=True, nogil=True, inline="always")
def _butterflies(re, im, tw_re, tw_im, sign, lanes):  # pragma: no cover - compiled
    """The radix 2 butterflies of ``lanes`` complex FFTs of length ``n`` at once, in place,
    on input in bit-reversed order: ``re``, ``im`` (n lanes,) hold point ``k`` of
    transform ``l`` at ``lanes k + l``; ``tw_re``, ``tw_im`` the stage twiddles
    (:class:`FftPlan`'s, each repeated ``lanes`` times: :class:`LanesPlan`), the
    conjugate ones for the inverse (``sign`` -1.0).

    Two stages to a pass over the data (:func:`_later_stages`); the two first stages
    have the twiddles 1 and -i (i for the inverse) and no products. Every transform
    takes the same operations in the same order whatever ``lanes`` is (the same results
    to the bit); with ``lanes`` > 1 a stage's butterflies of half-length ``h`` are
    ``lanes h`` contiguous values, one loop the compiler vectorises also where ``h`` is
    small. Inlined into each caller, so that ``lanes`` is a constant there."""
    n = re.size // lanes
    L = lanes
    if n == 2:
        for lane in range(L):
            tr, ti = re[L + lane], im[L + lane]
            re[L + lane] = re[lane] - tr
            im[L + lane] = im[lane] - ti
            re[lane] += tr
            im[lane] += ti
        return
    for a in range(0, n * L, 4 * L):
        for lane in range(a, a + L):
            r0, i0, r1, i1 = re[lane], im[lane], re[lane + L], im[lane + L]
            r2, i2, r3, i3 = re[lane + 2 * L], im[lane + 2 * L], re[lane + 3 * L], im[lane + 3 * L]
            s0r, s0i, s1r, s1i = r0 + r1, i0 + i1, r0 - r1, i0 - i1
            s2r, s2i, s3r, s3i = r2 + r3, i2 + i3, r2 - r3, i2 - i3
            re[lane], im[lane] = s0r + s2r, s0i + s2i
            re[lane + 2 * L], im[lane + 2 * L] = s0r - s2r, s0i - s2i
            # w = -i (forward): w (x + i y) = y - i x
            tr, ti = sign * s3i, -sign * s3r
            re[lane + L], im[lane + L] = s1r + tr, s1i + ti
            re[lane + 3 * L], im[lane + 3 * L] = s1r - tr, s1i - ti
    _later_stages(re, im, tw_re, tw_im, lanes)


@numba.njit(cache=True, nogil=True, inline="always")
def _later_stages(re, im, tw_re, tw_im, lanes):  # pragma: no cover - compiled
    """The stages of :func:`_butterflies` after the first two (half-lengths 4 and more,
    for ``n >= 4``), two to a pass: the stages of half-length ``h`` and ``2 h`` on the
    four points ``k, k + h, k + 2h, k + 3h`` of each group of ``4 h`` (stage ``h``
    pairs ``(k, k + h)`` and ``(k + 2h, k + 3h)`` with twiddle ``tw[h + k]``, stage
    ``2 h`` pairs ``(k, k + 2h)`` with ``tw[2h + k]`` and ``(k + h, k + 3h)`` with
    ``tw[3h + k]``), each value kept in registers between the two: the very operations
    of one stage after the other (the same results to the bit), in half the passes; a
    last odd stage alone (:func:`_stage`)."""
    L = lanes
    n = re.size // L
    h = 4
    while h < n:
        hl = h * L
        if 2 * h == n:
            _stage(re, im, tw_re[hl : 2 * hl], tw_im[hl : 2 * hl], hl)
            break
        w1r, w1i = tw_re[hl : 2 * hl], tw_im[hl : 2 * hl]
        w2r, w2i = tw_re[2 * hl : 3 * hl], tw_im[2 * hl : 3 * hl]
        w3r, w3i = tw_re[3 * hl : 4 * hl], tw_im[3 * hl : 4 * hl]
        for start in range(0, n * L, 4 * hl):
            r0, i0 = re[start : start + hl], im[start : start + hl]
            r1, i1 = re[start + hl : start + 2 * hl], im[start + hl : start + 2 * hl]
            r2, i2 = re[start + 2 * hl : start + 3 * hl], im[start + 2 * hl : start + 3 * hl]
            r3, i3 = re[start + 3 * hl : start + 4 * hl], im[start + 3 * hl : start + 4 * hl]
            for k in range(hl):
                a_r, a_i, b_r, b_i = r0[k], i0[k], r1[k], i1[k]
                c_r, c_i, d_r, d_i = r2[k], i2[k], r3[k], i3[k]
                tr = w1r[k] * b_r - w1i[k] * b_i
                ti = w1r[k] * b_i + w1i[k] * b_r
                b_r, b_i, a_r, a_i = a_r - tr, a_i - ti, a_r + tr, a_i + ti
                tr = w1r[k] * d_r - w1i[k] * d_i
                ti = w1r[k] * d_i + w1i[k] * d_r
                d_r, d_i, c_r, c_i = c_r - tr, c_i - ti, c_r + tr, c_i + ti
                tr = w2r[k] * c_r - w2i[k] * c_i
                ti = w2r[k] * c_i + w2i[k] * c_r
                r2[k], i2[k], r0[k], i0[k] = a_r - tr, a_i - ti, a_r + tr, a_i + ti
                tr = w3r[k] * d_r - w3i[k] * d_i
                ti = w3r[k] * d_i + w3i[k] * d_r
                r3[k], i3[k], r1[k], i1[k] = b_r - tr, b_i - ti, b_r + tr, b_i + ti
        h *= 4


@numba.njit(cache=True, nogil=True, inline="always")
def _stage(re, im, wr, wi, h):
    """One radix 2 stage of half-length ``h`` (twiddles ``wr + i wi``, (h,)) in place."""
    n = re.size
    for start in range(0, n, 2 * h):
        ra = re[start : start + h]
        ia = im[start : start + h]
        rb = re[start + h : start + 2 * h]
        ib = im[start + h : start + 2 * h]
        for k in range(h):
            tr = wr[k] * rb[k] - wi[k] * ib[k]
            ti = wr[k] * ib[k] + wi[k] * rb[k]
            rb[k] = ra[k] - tr
            ib[k] = ia[k] - ti
            ra[k] += tr
            ia[k] += ti


@compile_lock.locked
@numba.njit(cache=True, nogil=True)
def rfft_padded(x, plan, out_re, out_im, work_re, work_im):
    """``out_re + i out_im = rfft([x, zeros(n)])`` (n + 1 bins) for real ``x`` (n,).

    ``work_re``, ``work_im`` (n,) scratch."""
    n = x.size
    rev = plan.rev
    # z[k] = x[2k] + i x[2k+1] (0 from k = n/2 on) at its bit-reversed place: z[rev[i]]
    # at i, zero at the odd i (rev[i] >= n/2)
    for i in range(0, n, 2):
        k = rev[i]
        work_re[i] = x[2 * k]
        work_im[i] = x[2 * k + 1]
        work_re[i + 1] = 0.0
        work_im[i + 1] = 0.0
    _cfft_permuted(work_re, work_im, plan, 1.0)
    _split_spectrum(work_re, work_im, plan.w_re, plan.w_im, out_re, out_im)


@numba.njit(cache=True, nogil=True, inline="always")
def _split_spectrum(z_re, z_im, w_re, w_im, out_re, out_im):  # pragma: no cover - compiled
    """``out = X``, the ``n + 1`` bins of the real FFT of length ``2 n`` from ``Z`` (n,),
    the complex FFT of its even and odd samples (natural order): ``X[k] = E[k] + W^k
    O[k]`` (the module docstring); each row of :func:`rfft_padded_rows` and the one of
    :func:`rfft_padded`, on contiguous arrays."""
    n = z_re.size
    # k = 0 and k = n: Z[0] with itself, X[0] = Re Z + Im Z, X[n] = Re Z - Im Z
    out_re[0] = z_re[0] + z_im[0]
    out_im[0] = 0.0
    out_re[n] = z_re[0] - z_im[0]
    out_im[n] = 0.0
    for k in range(1, n):
        zr, zi = z_re[k], z_im[k]
        cr, ci = z_re[n - k], -z_im[n - k]  # conj Z[n - k]
        er, ei = 0.5 * (zr + cr), 0.5 * (zi + ci)
        orr, oi = 0.5 * (zi - ci), -0.5 * (zr - cr)  # O = (Z - conj Z[n-k]) / (2 i)
        out_re[k] = er + w_re[k] * orr - w_im[k] * oi
        out_im[k] = ei + w_re[k] * oi + w_im[k] * orr


@compile_lock.locked
@numba.njit(cache=True, nogil=True)
def irfft_second_half(spec_re, spec_im, plan, out, work_re, work_im):
    """``out[:m] = irfft(spec_re + i spec_im, 2 n)[n : n + m]`` for ``n + 1`` bins,
    ``m = out.size <= n``; ``work_re``, ``work_im`` (n,) scratch."""
    n = work_re.size
    w_re, w_im = plan.w_re, plan.w_im
    rev = plan.rev
    _merge_spectrum(spec_re, spec_im, n, w_re, w_im, rev, work_re, work_im, 1, 0)
    _cfft_permuted(work_re, work_im, plan, -1.0)
    scale = 1.0 / n
    m = out.size
    h = n // 2
    for j in range(0, m - 1, 2):  # samples n + j, n + j + 1 = z[n/2 + j/2]
        out[j] = work_re[h + j // 2] * scale
        out[j + 1] = work_im[h + j // 2] * scale
    if m % 2:
        out[m - 1] = work_re[h + (m - 1) // 2] * scale


@numba.njit(cache=True, nogil=True, inline="always")
def _merge_spectrum(
    x_re, x_im, n, w_re, w_im, rev, work_re, work_im, lanes, lane
):  # pragma: no cover
    """The inverse's first step: ``E[k] + i O[k]`` (``E = (X[k] + conj X[n-k]) / 2``,
    ``O = (X[k] - conj X[n-k]) / (2 W^k)``, the module docstring) of the first ``n + 1`` bins
    ``x`` written at the bit-reversed places of lane ``lane`` of ``lanes`` interleaved
    transforms (``work[lanes rev[k] + lane]``): the one row of
    :func:`irfft_second_half` (``lanes`` 1) and each of :func:`irfft_rows`. X[0] and X[n]
    are taken as real (their imaginary parts ignored; ``rev[0] = 0``)."""
    work_re[lane] = 0.5 * (x_re[0] + x_re[n])
    work_im[lane] = 0.5 * (x_re[0] - x_re[n])
    for k in range(1, n):
        xr, xi = x_re[k], x_im[k]
        cr, ci = x_re[n - k], -x_im[n - k]  # conj X[n - k]
        er, ei = 0.5 * (xr + cr), 0.5 * (xi + ci)
        dr, di = 0.5 * (xr - cr), 0.5 * (xi - ci)
        orr = dr * w_re[k] + di * w_im[k]  # O = d / W^k = d conj(W^k)
        oi = di * w_re[k] - dr * w_im[k]
        at = lanes * rev[k] + lane
        work_re[at] = er - oi  # E + i O
        work_im[at] = ei + orr


#: transforms done together by :func:`rfft_padded_rows` and :func:`irfft_rows`
LANES = 4


class LanesPlan(NamedTuple):
    """An :class:`FftPlan`'s complex-FFT twiddles for :data:`LANES` transforms at once
    (:func:`_cfft_permuted_lanes`), each repeated ``LANES`` times: ``tw_re[LANES k +
    l] = plan.tw_re[k]`` (and ``tw_im``, ``tw_im_inv``), so that a stage's loop over
    its butterflies and the lanes is one contiguous loop."""

    tw_re: np.ndarray
    tw_im: np.ndarray
    tw_im_inv: np.ndarray


def lanes_plan(plan: FftPlan) -> LanesPlan:
    """The :class:`LanesPlan` of ``plan``."""
    return LanesPlan(*(np.repeat(t, LANES) for t in (plan.tw_re, plan.tw_im, plan.tw_im_inv)))


@numba.njit(cache=True, nogil=True)
def _cfft_permuted_lanes(re, im, lanes, sign):  # pragma: no cover - compiled
    """:func:`_cfft_permuted` on :data:`LANES` transforms at once, in place (``re``,
    ``im`` (n LANES,) hold point ``k`` (bit-reversed order) of transform ``l`` at
    ``LANES k + l``; ``lanes`` the :class:`LanesPlan`): :func:`_butterflies`, the very
    operations of :func:`_cfft_permuted` on each transform (the same results to the bit)."""
    tw_im = lanes.tw_im_inv if sign < 0.0 else lanes.tw_im
    _butterflies(re, im, lanes.tw_re, tw_im, sign, LANES)


@numba.njit(cache=True, nogil=True)
def _stages_lanes(re, im, lanes, sign):  # pragma: no cover - compiled
    """The stages of :func:`_cfft_permuted_lanes` after the first two (half-lengths 4
    and more), for ``n >= 4``."""
    tw_im = lanes.tw_im_inv if sign < 0.0 else lanes.tw_im
    _later_stages(re, im, lanes.tw_re, tw_im, LANES)


@compile_lock.locked
@numba.njit(cache=True, nogil=True)
def rfft_padded_rows(x, plan, lanes, out_re, out_im, work_re, work_im):
    """``out_re[r] + i out_im[r] = rfft([x[r], zeros(n)])`` for each row of ``x`` (m, n):
    :func:`rfft_padded` row by row, bit for bit, :data:`LANES` rows to one pass of the
    butterflies (:func:`_cfft_permuted_lanes`; ``lanes`` the :class:`LanesPlan`; lanes
    past the last row transform zeros). ``work_re``, ``work_im`` (n LANES,) scratch."""
    m, n = x.shape
    rev = plan.rev
    w_re, w_im = plan.w_re, plan.w_im
    L = LANES
    row_re, row_im = np.empty(n), np.empty(n)
    for r0 in range(0, m, L):
        rows = min(L, m - r0)
        if rows < L:
            work_re[:] = 0.0
            work_im[:] = 0.0
        if n < 4:
            # z[k] = x[2k] + i x[2k+1] (0 from k = n/2 on) at its bit-reversed place
            for i in range(0, n, 2):
                k = rev[i]
                for lane in range(rows):
                    work_re[L * i + lane] = x[r0 + lane, 2 * k]
                    work_im[L * i + lane] = x[r0 + lane, 2 * k + 1]
                for lane in range(L):
                    work_re[L * (i + 1) + lane] = 0.0
                    work_im[L * (i + 1) + lane] = 0.0
            _cfft_permuted_lanes(work_re, work_im, lanes, 1.0)
        else:
            # the first two stages as z is put in bit-reversed order: of the points
            # i .. i + 3, the odd ones are zero (rev >= n/2), and the butterflies' sums
            # with them are the other operand itself (for any x but -0.0, which the
            # loop's force sums never hold)
            for i in range(0, n, 4):
                k0, k2 = 2 * rev[i], 2 * rev[i + 2]
                at = L * i
                for lane in range(rows):
                    xr = x[r0 + lane]
                    a_r, a_i, c_r, c_i = xr[k0], xr[k0 + 1], xr[k2], xr[k2 + 1]
                    work_re[at + lane], work_im[at + lane] = a_r + c_r, a_i + c_i
                    work_re[at + 2 * L + lane] = a_r - c_r
                    work_im[at + 2 * L + lane] = a_i - c_i
                    work_re[at + L + lane], work_im[at + L + lane] = a_r + c_i, a_i - c_r
                    work_re[at + 3 * L + lane] = a_r - c_i
                    work_im[at + 3 * L + lane] = a_i + c_r
            _stages_lanes(work_re, work_im, lanes, 1.0)
        # each lane's Z gathered into one contiguous row first: the split on the lanes
        # in place (stride LANES, and Z[n - k] backwards) was as slow as the butterflies
        for lane in range(rows):
            for k in range(n):
                row_re[k] = work_re[L * k + lane]
                row_im[k] = work_im[L * k + lane]
            _split_spectrum(row_re, row_im, w_re, w_im, out_re[r0 + lane], out_im[r0 + lane])


@compile_lock.locked
@numba.njit(cache=True, nogil=True)
def irfft_rows(spec_re, spec_im, plan, lanes, out, work_re, work_im):
    """``out[r, :m] = irfft(spec_re[r] + i spec_im[r], 2 n)[n : n + m]`` for each row
    (``n + 1`` bins, ``m = out.shape[1] <= n``): :func:`irfft_second_half` row by row,
    bit for bit, :data:`LANES` rows to one pass of the butterflies (``lanes`` the
    :class:`LanesPlan`). ``work_re``, ``work_im`` (n LANES,) scratch."""
    rows_all, m = out.shape
    L = LANES
    n = work_re.size // L
    w_re, w_im = plan.w_re, plan.w_im
    rev = plan.rev
    scale = 1.0 / n
    h = n // 2
    for r0 in range(0, rows_all, L):
        rows = min(L, rows_all - r0)
        if rows < L:
            work_re[:] = 0.0
            work_im[:] = 0.0
        for lane in range(rows):
            _merge_spectrum(spec_re[r0 + lane], spec_im[r0 + lane], n, w_re, w_im, rev,
                            work_re, work_im, L, lane)  # fmt: skip
        _cfft_permuted_lanes(work_re, work_im, lanes, -1.0)
        for lane in range(rows):
            o = out[r0 + lane]
            for j in range(0, m - 1, 2):  # samples n + j, n + j + 1 = z[n/2 + j/2]
                at = L * (h + j // 2) + lane
                o[j] = work_re[at] * scale
                o[j + 1] = work_im[at] * scale
            if m % 2:
                o[m - 1] = work_re[L * (h + (m - 1) // 2) + lane] * scale
