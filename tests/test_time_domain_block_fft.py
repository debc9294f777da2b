"""The fast loop's compiled block FFTs (solver.time_domain.block_fft) against scipy.fft."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.fft

from solver.time_domain.block_fft import fft_plan, irfft_second_half, rfft_padded


@pytest.mark.parametrize("n", [2, 8, 64, 512])
def test_padded_rfft_equals_scipy(n):
    """``rfft([x, 0], 2n)`` to round-off: 1e-13 of the largest bin (measured ~1e-16)."""
    rng = np.random.default_rng(n)
    x = rng.standard_normal(n)
    plan = fft_plan(n)
    out_re, out_im = np.empty(n + 1), np.empty(n + 1)
    rfft_padded(x, plan, out_re, out_im, np.empty(n), np.empty(n))
    want = scipy.fft.rfft(x, n=2 * n)
    assert np.max(np.abs(out_re + 1j * out_im - want)) < 1e-13 * np.max(np.abs(want))


@pytest.mark.parametrize("n", [2, 8, 64, 512])
@pytest.mark.parametrize("keep", [1.0, 0.3])
def test_irfft_second_half_equals_scipy(n, keep):
    """``irfft(X, 2n)[n : n + m]`` to round-off, for any spectrum (the imaginary parts of
    bins 0 and n ignored, as scipy does) and a partial last block (``m < n``)."""
    rng = np.random.default_rng(n + 1)
    spec = rng.standard_normal(n + 1) + 1j * rng.standard_normal(n + 1)
    m = max(1, int(keep * n))
    plan = fft_plan(n)
    out = np.empty(m)
    irfft_second_half(spec.real.copy(), spec.imag.copy(), plan, out, np.empty(n), np.empty(n))
    want = scipy.fft.irfft(spec, n=2 * n)[n : n + m]
    assert np.max(np.abs(out - want)) < 1e-13 * np.max(np.abs(want))


def test_plan_needs_a_power_of_two():
    with pytest.raises(ValueError, match="power of 2"):
        fft_plan(48)


@pytest.mark.parametrize("n", [1001, 1024])
@pytest.mark.parametrize("window", ["hann", "boxcar"])
def test_periodogram_equals_scipy(n, window):
    """solver.bands.periodogram (no scipy.signal import at start-up) is scipy.signal's
    periodogram (constant detrend, density scaling) to 1e-12, odd and even lengths."""
    import scipy.signal

    from solver.bands import periodogram

    x = np.random.default_rng(n).standard_normal(n) + 3.0
    f, p = periodogram(x, 50e3, window)
    f_ref, p_ref = scipy.signal.periodogram(x, 50e3, window=window, scaling="density")
    assert np.array_equal(f, f_ref)
    assert np.max(np.abs(p - p_ref)) < 1e-12 * np.max(p_ref)


def test_fast_length_is_scipys_next_fast_len():
    """The static state's FFT length: the least 5-smooth number, as scipy's for real
    transforms, over every length up to 2^13 and some large ones."""
    import scipy.fft

    from solver.time_domain.loop import fast_length

    for n in [*range(1, 8193), 203_965, 2**18 + 1, 1_000_003]:
        assert fast_length(n) == scipy.fft.next_fast_len(n, real=True), n


def test_static_rail_displacement_equals_fftconvolve():
    """The static state's convolutions (one circular window of a fast length, not a
    power of 2 here, the products summed over the phases and the wheels before one
    inverse FFT) equal the full linear convolutions by scipy.signal.fftconvolve, summed
    over the phases and the wheels, to 1e-12 (round-off of transforms of 8000
    samples; the window's wrap-around must stay before the steps asked for)."""
    import scipy.signal

    from solver.time_domain.loop import convolution_window, static_rail_displacement

    rng = np.random.default_rng(3)
    nw, n_pos, n_taps, n = 2, 8, 2967, 5000
    taps = rng.standard_normal((nw, nw, n_pos, n_taps))
    before = rng.random((nw, n_pos, n_taps - 1 + n))
    loads = np.array([61e3, 83e3])
    correction = rng.standard_normal((nw, nw, n_pos))
    now = before[:, :, n_taps - 1 :]
    m = convolution_window(before.shape[-1], n_taps, n_taps - 1, n)
    assert m & (m - 1) and m < 2 ** int(np.ceil(np.log2(n + 2 * n_taps - 2)))
    want = np.zeros((nw, n))
    for i in range(nw):
        for j in range(nw):
            full = scipy.signal.fftconvolve(before[j], taps[i, j], axes=-1)
            want[i] += loads[j] * full[:, n_taps - 1 : n_taps - 1 + n].sum(axis=0)
            want[i] += loads[j] * correction[i, j] @ now[j]
    got = static_rail_displacement(taps, before, loads, correction, now)
    assert np.max(np.abs(got - want)) < 1e-12 * np.max(np.abs(want))


@pytest.mark.parametrize("n", [2, 4, 8, 64, 512])
@pytest.mark.parametrize("m", [1, 3, 4, 8])
def test_transforms_of_rows_are_those_of_one_row_bit_for_bit(n, m):
    """rfft_padded_rows and irfft_rows (block_fft.LANES rows to one pass of the
    butterflies, the first two stages of the padded transform folded into its input)
    give each row exactly what rfft_padded and irfft_second_half give it alone: the
    loop's forces do not change with the number of phases or wheels transformed together
    (full and partial groups of lanes, full and partial last blocks)."""
    from solver.time_domain.block_fft import irfft_rows, lanes_plan, rfft_padded_rows

    rng = np.random.default_rng(10 * n + m)
    plan = fft_plan(n)
    lanes = lanes_plan(plan)
    x = rng.standard_normal((m, n))
    out_re, out_im = np.empty((m, n + 1)), np.empty((m, n + 1))
    work = np.full((2, 4 * n), np.nan)  # scratch left by another call must not matter
    rfft_padded_rows(x, plan, lanes, out_re, out_im, work[0], work[1])
    for r in range(m):
        one_re, one_im = np.empty(n + 1), np.empty(n + 1)
        rfft_padded(x[r], plan, one_re, one_im, np.empty(n), np.empty(n))
        assert np.array_equal(out_re[r], one_re) and np.array_equal(out_im[r], one_im)
    spec_re, spec_im = rng.standard_normal((2, m, n + 1))
    for keep in (n, max(1, n - 1)):
        out = np.empty((m, keep))
        irfft_rows(spec_re, spec_im, plan, lanes, out, work[0], work[1])
        for r in range(m):
            one = np.empty(keep)
            irfft_second_half(spec_re[r].copy(), spec_im[r].copy(), plan, one,
                              np.empty(n), np.empty(n))  # fmt: skip
            assert np.array_equal(out[r], one)
