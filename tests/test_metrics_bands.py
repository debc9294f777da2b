"""Third-octave bands: IEC 61260-1 centres and edges, and the spectral and filter-bank
routes to band levels against each other and against closed forms."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from solver import bands
from solver.metrics import filterbank

TESTS_DATA_DIR = Path(__file__).parent / "data" / "metrics"


def test_centres_and_edges_iec_61260_1():
    """IEC 61260-1:2014 eq. 2-5 (base 10): f_m = 1000 G^(x/3), G = 10^(3/10); edges
    f_m G^(-+1/6). Exact values from the closed form; 1 kHz, 100 Hz and 10 Hz are exact
    centres; nominal 1.25, 31.5, 63, 80 Hz per Annex E. Round-off tolerance."""
    assert bands.exact_centre(0) == pytest.approx(1000.0, rel=1e-14)
    assert bands.exact_centre(-10) == pytest.approx(100.0, rel=1e-14)
    assert bands.exact_centre(-20) == pytest.approx(10.0, rel=1e-14)
    assert bands.exact_centre(-21) == pytest.approx(10**0.9, rel=1e-14)  # 7.943 Hz
    lo, hi = bands.band_edges(1000.0)
    assert lo == pytest.approx(1000.0 * 10 ** (-0.05), rel=1e-14)  # 891.25 Hz
    assert hi == pytest.approx(1000.0 * 10**0.05, rel=1e-14)  # 1122.02 Hz
    nominal = bands.nominal_centre(np.array([-29, -15, -12, -11, -30, 13]))
    np.testing.assert_array_equal(nominal, [1.25, 31.5, 63.0, 80.0, 1.0, 20000.0])
    # contiguous bands: upper edge of one is the lower edge of the next
    lo, hi = bands.band_edges(bands.exact_centre(np.arange(-30, 10)))
    np.testing.assert_allclose(hi[:-1], lo[1:], rtol=1e-14)


FS = 2000.0
DURATION = 60.0


@pytest.fixture(scope="module")
def grid():
    t = np.arange(int(FS * DURATION)) / FS
    index = filterbank.default_bands(FS, DURATION, 1.0, 630.0)
    return t, index


def test_tone_at_band_centre_both_routes(grid):
    """A unit sine at a band's exact centre has mean square 1/2 in that band. The
    spectral route (Hann periodogram integrated over the edges) and the filter bank
    (order-6 Butterworth with -3 dB at the edges: unit gain at the centre) must both read
    it within 0.1 dB and agree with each other within 0.1 dB, the IEC 61260-1 class 1
    passband tolerance's order. Bands 2 to 500 Hz at 2 kHz, 60 s (B T >= 27)."""
    t, index = grid
    for i in index[::3]:
        fc = float(bands.exact_centre(i))
        x = np.sin(2 * np.pi * fc * t)
        spec = filterbank.spectral_power(x, FS, [i])[0]
        bank = filterbank.filter_bank_power(x, FS, [i])[0]
        assert 10 * np.log10(spec / 0.5) == pytest.approx(0.0, abs=0.1), fc
        assert 10 * np.log10(bank / 0.5) == pytest.approx(0.0, abs=0.1), fc
        assert 10 * np.log10(bank / spec) == pytest.approx(0.0, abs=0.1), fc


def test_tone_is_rejected_by_other_bands(grid):
    """A tone at 100 Hz seen by the neighbouring filters: the analogue order-6 Butterworth
    band-pass has |H|^2 = 1 / (1 + x^6), x = (f^2 - f0^2) / (f B), f0 the band centre and
    B its width (the low-pass to band-pass transform), which is 37 dB down two bands away
    and 14 dB one band away. The digital filters (bilinear with pre-warped edges) see the
    tone at the warped frequency (fs / pi) tan(pi f / fs), 3 % higher at the 1 kHz rate
    of the 160 Hz band, which moves the skirt by up to 2 dB: 2.5 dB tolerance on the
    skirts; the band itself reads the tone within 0.05 dB."""
    t, index = grid
    x = np.sin(2 * np.pi * 100.0 * t)
    power = filterbank.filter_bank_power(x, FS, index)
    level = 10 * np.log10(power / 0.5)
    k = int(np.flatnonzero(index == -10)[0])
    assert level[k] == pytest.approx(0.0, abs=0.05)
    for j in (k - 2, k - 1, k + 1, k + 2):
        f0 = float(bands.exact_centre(index[j]))
        lo, hi = bands.band_edges(f0)
        xx = (100.0**2 - f0**2) / (100.0 * (hi - lo))
        assert level[j] == pytest.approx(-10 * np.log10(1 + xx**6), abs=2.5), f0
    assert level[k - 2] < -35.0 and level[k + 2] < -35.0


def test_white_noise_both_routes():
    """Periodic pseudo-random white noise (IEC 61260-1 tests filters with it): equal
    tones A on every line k / T from 2 to 450 Hz, random phases, a 60 s period at 1 kHz.
    Band mean square is B T A^2 / 2 (B T lines per band; a line on an edge counts in
    proportion to its bin's overlap, as IEC 61260-1 integration does). The spectral route
    with a boxcar window (no leakage for lines on the bins) must read it within 0.01 dB;
    the filter bank reads the noise bandwidth of an order-3 Butterworth prototype,
    pi / (6 sin(pi/6)) = 1.047 B (+0.2 dB), so the routes must agree within 0.5 dB in
    every band, with a mean excess of 0.2 dB within 0.05 dB."""
    fs, duration = 1000.0, 60.0
    n = int(fs * duration)
    k = np.arange(n // 2 + 1)
    f = k / duration
    amp = np.where((f >= 2.0) & (f <= 450.0), 1.0, 0.0)
    phase = np.random.default_rng(7).uniform(0, 2 * np.pi, k.size)
    x = np.fft.irfft(amp * np.exp(1j * phase) * n / 2, n)  # tones of unit amplitude
    index = filterbank.default_bands(fs, duration, 3.0, 400.0)
    lo, hi = bands.band_edges(bands.exact_centre(index))
    exact = (hi - lo) * duration / 2
    spec = filterbank.spectral_power(x, fs, index, window="boxcar")
    bank = filterbank.filter_bank_power(x, fs, index)
    np.testing.assert_allclose(10 * np.log10(spec / exact), 0.0, atol=0.01)
    np.testing.assert_allclose(10 * np.log10(bank / spec), 0.0, atol=0.5)
    assert np.mean(10 * np.log10(bank / spec)) == pytest.approx(0.2, abs=0.05)


def test_gaussian_noise_matches_its_psd():
    """Gaussian white noise of variance 1 has one-sided PSD 2 / fs, band mean square
    2 B / fs. With B T >= 1100 (bands from 25 Hz, 1 kHz, 200 s) a band estimate scatters
    by 4.34 / sqrt(B T) <= 0.13 dB: both routes within 0.5 dB of the closed form in every
    band (the filter bank's +0.2 dB bandwidth excess included)."""
    fs, duration = 1000.0, 200.0
    x = np.random.default_rng(3).standard_normal(int(fs * duration))
    index = filterbank.default_bands(fs, duration, 25.0, 315.0)
    lo, hi = bands.band_edges(bands.exact_centre(index))
    expected = 2.0 * (hi - lo) / fs
    for power in (
        filterbank.spectral_power(x, fs, index),
        filterbank.filter_bank_power(x, fs, index),
    ):
        np.testing.assert_allclose(10 * np.log10(power / expected), 0.0, atol=0.5)


def test_band_power_of_psd_integrates_exactly():
    """A flat PSD S on a 0.1 Hz grid: band power = S x band width (IEC 61260-1 edges),
    exactly up to the partial first/last bins (round-off here since edges fall inside)."""
    f = np.arange(0.0, 500.0, 0.1)
    index = np.arange(-20, -4)  # 10 Hz .. 316 Hz
    power = bands.band_power(f, np.full(f.size, 3.0), index)
    lo, hi = bands.band_edges(bands.exact_centre(index))
    np.testing.assert_allclose(power, 3.0 * (hi - lo), rtol=1e-10)


def test_band_power_overlaps_are_the_full_grids_bitwise():
    """band_power forms each band's bin overlaps only over the lines that can meet it: the
    same matrix as the clipped (bands, lines) broadcast it replaced, hence the same power
    bit for bit, on grids whose edges fall inside, outside and between the bands (a band
    narrower than a line, bands beyond the grid, one line, several PSD rows)."""
    rng = np.random.default_rng(7)
    for f, index in (
        (np.fft.rfftfreq(20000, 1.0 / 50000.0)[1:], np.arange(-30, 14)),  # a run's grid
        (np.arange(0.0, 500.0, 0.1), np.arange(-40, -2)),  # bands below the grid's start
        (np.linspace(3.3, 7.1, 4), np.arange(-25, -20)),  # bands narrower than a line
        (np.array([50.0]), np.arange(-14, -11)),  # one line (df = 1 Hz)
    ):
        psd = rng.random((3, f.size))
        df = f[1] - f[0] if f.size > 1 else 1.0
        lo, hi = bands.band_edges(bands.exact_centre(index))
        full = np.clip(
            np.minimum((f + df / 2)[None, :], hi[:, None])
            - np.maximum((f - df / 2)[None, :], lo[:, None]),
            0.0,
            None,
        )
        for rows in (psd, psd[0]):
            got = bands.band_power(f, rows, index)
            assert np.array_equal(got, rows @ full.T)


def test_transfer_band_average():
    """Band-energy average of |H|^2 for H = c constant is c^2; for |H|^2 = f (a ramp)
    it is the band's arithmetic mid frequency (f_lo + f_hi) / 2 (closed form). The
    narrow-band lines are bins of width df split at the band edges, a midpoint rule whose
    error for the ramp is below df^2 / (4 B f) ~ 1e-3 relative for bands of 20+ lines."""
    f = np.arange(1.0, 400.0, 0.25)
    index = filterbank.covered_bands(f, f_min=22.0)
    assert index.size > 10
    np.testing.assert_allclose(filterbank.spectrum_band_power(f, 2.0 + 0j * f, index), 4.0)
    lo, hi = bands.band_edges(bands.exact_centre(index))
    np.testing.assert_allclose(
        filterbank.spectrum_band_power(f, np.sqrt(f), index), (lo + hi) / 2, rtol=1e-3
    )


def test_default_bands_respect_record_and_rate():
    """A band is kept only if B T >= 10 and its upper edge is below 0.25 fs."""
    index = filterbank.default_bands(1000.0, 20.0)
    lo, hi = bands.band_edges(bands.exact_centre(index))
    assert np.all((hi - lo) * 20.0 >= 10.0) and np.all(hi <= 250.0)
    assert bands.nominal_centre(index[-1]) == 200.0
    assert bands.nominal_centre(index[0]) == 2.5  # B = 0.58 Hz, B T = 11.6


@pytest.mark.parametrize("fs", [1000.0, 48000.0])
def test_band_filters_meet_iec_61260_class_1_mask(fs):
    """IEC 61260-1:2014 class 1 acceptance limits on relative attenuation (tabulated at
    15 normalized frequencies in IEC 61260-3:2016 Table C.1, tests/data/metrics): every
    band the filter bank designs, 1 Hz up to the 0.25 fs edge limit, at the rate it is
    run at, lies inside the mask (the limits themselves are the tolerance). Points above
    that rate's Nyquist frequency are removed by the decimation filter (>= 70 dB, checked
    below)."""
    from scipy import signal  # here: ~0.5 s of CPU (with scipy.stats) to import

    mask = json.loads((TESTS_DATA_DIR / "iec_61260_class1_mask.json").read_text())["rows"]
    index = bands.bands_covering(1.0, fs)
    lo, hi = bands.band_edges(bands.exact_centre(index))
    for i in index[hi <= filterbank.MAX_EDGE_FRACTION * fs]:
        fm = float(bands.exact_centre(i))
        rate = filterbank.working_rate(int(i), fs)
        sos = filterbank.band_sos(int(i), rate)
        rows = [r for r in mask if r["omega"] * fm < rate / 2]
        f = np.array([r["omega"] * fm for r in rows])
        _, h = signal.sosfreqz(sos, worN=f, fs=rate)
        attenuation = -20 * np.log10(np.abs(h))
        for r, a in zip(rows, attenuation, strict=True):
            assert a >= r["min_dB"], (fm, r["k"], a)
            assert r["max_dB"] is None or a <= r["max_dB"], (fm, r["k"], a)
    # the decimation filter: flat to 1e-3 dB where the bands lie (< 0.125 of its input
    # rate), >= 70 dB above 0.275 of it
    w, h = signal.freqz(filterbank._half_band(), worN=np.linspace(0.55, 1.0, 200) * np.pi)
    assert np.max(20 * np.log10(np.abs(h))) < -70.0
    w, h = signal.freqz(filterbank._half_band(), worN=np.linspace(0.0, 0.25, 200) * np.pi)
    assert np.max(np.abs(20 * np.log10(np.abs(h)))) < 1e-3


def test_filter_bank_rejects_bands_above_nyquist():
    with pytest.raises(ValueError, match="sample rate"):
        filterbank.filter_bank_power(np.zeros(1000), 1000.0, [-3])  # 500 Hz band
