"""Third-octave band powers of time histories and narrow-band spectra (IEC 61260-1, base 10).

Two routes that must agree (tests):

- spectral: a one-sided PSD of the record (Hann-windowed periodogram) integrated over the
  exact band edges with :func:`solver.bands.band_power`;
- filter bank: each band a Butterworth band-pass of order 6 (``scipy.signal.butter``
  with ``N = 3`` and the exact band edges as -3 dB points, second-order sections); the
  band power is the energy of the output (the record followed by its ring-out) over the
  record length, so a transient's energy is counted in full. The record is decimated by
  2 whenever the next band's upper edge is below an eighth of the current sample rate
  (a linear-phase FIR anti-aliasing filter flat to 1e-3 dB, ``scipy.signal.resample_poly``),
  so low bands are filtered at a low rate (well-conditioned sections, fewer samples).
  The band's -3 dB bandwidth equals the nominal bandwidth, so the filter bank reads a
  tone at the band centre exactly and white noise 0.2 dB high (the noise bandwidth of an
  order-3 Butterworth prototype is ``pi / (2 N sin(pi / 2N)) = 1.047`` times its -3 dB
  bandwidth).
"""

from __future__ import annotations

import functools

import numpy as np

from solver import bands
from solver.lazy import lazy_module

signal = lazy_module("scipy.signal")  # imported when a time history is filtered

#: Butterworth prototype order of each band-pass (the band-pass is of twice this order)
PROTOTYPE_ORDER = 3
#: the highest band edge a filter is designed for, as a fraction of the sample rate:
#: above ~0.25 the bilinear map compresses the lower skirt below the IEC 61260-1 class 1
#: stop-band limits (40.5 dB at 0.53 f_m, 60 dB at 0.33 f_m)
MAX_EDGE_FRACTION = 0.25


#: anti-aliasing low-pass of a decimation by 2: linear-phase FIR, 101 taps, Kaiser
#: beta 8, cut-off at the new Nyquist frequency; flat to 1e-3 dB below 0.125 x the old
#: sample rate (where the bands kept after a decimation lie), -70 dB above 0.275 x it
@functools.cache
def _half_band() -> np.ndarray:
    """The half-band FIR anti-aliasing filter of the octave decimation."""
    return signal.firwin(101, 0.5, window=("kaiser", 8.0))


#: ring-out time after the record, in periods of the band width (1 / (f_hi - f_lo))
RING_OUT = 10.0
#: smallest band width x record duration of a default band [-]
MIN_BANDWIDTH_TIME = 10.0
#: the smallest number of samples a decimated record may keep
MIN_SAMPLES = 64


def default_bands(fs: float, duration: float, f_min: float = 1.0, f_max: float = 20000.0):
    """Band indices for a record of ``duration`` [s] at ``fs`` [Hz].

    From the band at ``f_min`` [Hz] to the last band whose upper edge is below 0.25
    ``fs`` and whose centre is at most ``f_max`` [Hz], keeping only bands whose width
    times the duration is at least ``MIN_BANDWIDTH_TIME``: a finite record spreads a
    tone's energy over ``~1/duration``, and the share that leaks out of a band of width
    ``B`` is about ``2 / (pi^2 B T)`` (0.1 dB at ``B T = 10``).
    """
    index = bands.bands_covering(f_min, f_max)
    lo, hi = bands.band_edges(bands.exact_centre(index))
    keep = ((hi - lo) * duration >= MIN_BANDWIDTH_TIME) & (hi <= MAX_EDGE_FRACTION * fs)
    return index[keep]


def working_rate(index: int, fs: float) -> float:
    """Sample rate [Hz] the band ``index`` is filtered at, for a record at ``fs`` [Hz]:
    ``fs`` halved while the band's upper edge is below an eighth of the rate (a long
    enough record assumed; :func:`filter_bank_power` stops halving at 64 samples)."""
    _, hi = bands.band_edges(bands.exact_centre(index))
    rate = float(fs)
    while hi < rate / 8.0:
        rate /= 2.0
    return rate


def band_sos(index: int, rate: float) -> np.ndarray:
    """Second-order sections of band ``index``'s filter at ``rate`` [Hz]: Butterworth
    band-pass of order 6, -3 dB at the exact IEC 61260-1 edges (pre-warped).

    Designed once per (band, rate) and kept (a copy is returned): every receiver's pass-by and
    every metric of a run ask for the same few (``scipy.signal.butter`` is ~25 ms each)."""
    return _band_sos(int(index), float(rate)).copy()


@functools.lru_cache(maxsize=512)
def _band_sos(index: int, rate: float) -> np.ndarray:
    lo, hi = bands.band_edges(bands.exact_centre(index))
    sos = signal.butter(PROTOTYPE_ORDER, [lo, hi], btype="bandpass", fs=rate, output="sos")
    sos.setflags(write=False)
    return sos


def band_outputs(x: np.ndarray, fs: float, index: np.ndarray):
    """The filter bank's band outputs, highest band first: ``(k, rate, y, n)`` per band.

    ``k`` the position of the band in ``index``, ``rate`` [Hz] the (decimated) sample rate
    it was filtered at, ``y`` the output [unit of x] over the record and its ring-out
    (``RING_OUT`` band-width periods of zeros after it), ``n`` the number of samples
    the record itself has at ``rate``. ``x`` is sampled at ``fs`` [Hz], mean removed.
    """
    x = np.asarray(x, dtype=float)
    x = x - x.mean()
    index = np.asarray(index)
    order = np.argsort(index)[::-1]  # highest band first, decimating on the way down
    rate = float(fs)
    current = x
    for k in order:
        centre = bands.exact_centre(index[k])
        lo, hi = bands.band_edges(centre)
        if hi > MAX_EDGE_FRACTION * fs:
            raise ValueError(
                f"band {float(centre):.4g} Hz: upper edge {float(hi):.4g} Hz is above "
                f"{MAX_EDGE_FRACTION} x the sample rate {fs} Hz"
            )
        while hi < rate / 8.0 and current.size // 2 >= MIN_SAMPLES:
            current = signal.resample_poly(current, 1, 2, window=_half_band())
            rate /= 2.0
        sos = band_sos(index[k], rate)
        # ring-out: the energy still in the filter at the end of the record is kept by
        # filtering on into zeros for RING_OUT band-width periods
        tail = np.zeros(int(np.ceil(RING_OUT / (hi - lo) * rate)))
        yield int(k), rate, signal.sosfilt(sos, np.concatenate([current, tail])), current.size


def filter_bank_power(x: np.ndarray, fs: float, index: np.ndarray) -> np.ndarray:
    """Mean square [unit^2] of ``x`` in each third-octave band ``index`` by a filter bank.

    ``x`` a record sampled at ``fs`` [Hz] (mean removed first). Each band output's mean
    square is taken over the whole record. Returns shape ``(len(index),)``.
    """
    index = np.asarray(index)
    out = np.zeros(index.size)
    for k, _, y, n in band_outputs(x, fs, index):
        out[k] = np.sum(y**2) / n
    return out


def psd(x: np.ndarray, fs: float, window: str = "hann") -> tuple[np.ndarray, np.ndarray]:
    """One-sided PSD [unit^2/Hz] of the whole record, mean removed.

    ``window``: ``"hann"`` (default, low leakage) or ``"boxcar"`` (exact for a periodic
    record whose lines fall on the bins). Returns ``(frequency [Hz], psd)``; the density
    scaling makes the PSD integrate to the mean square (:func:`solver.bands.periodogram`,
    scipy.signal.periodogram's).
    """
    return bands.periodogram(x, fs, window)


def spectral_power(x: np.ndarray, fs: float, index: np.ndarray, window: str = "hann") -> np.ndarray:
    """Mean square [unit^2] of ``x`` in each band ``index``, PSD integrated over the band."""
    f, p = psd(x, fs, window)
    return bands.band_power(f, p, np.asarray(index))


def spectrum_band_power(frequency: np.ndarray, amplitude: np.ndarray, index: np.ndarray):
    """Band-averaged squared magnitude of a narrow-band function, e.g. a transfer function.

    ``frequency`` [Hz] uniform grid, ``amplitude`` complex or real on it. Returns the mean
    of ``|amplitude|^2`` over each band, ``int |H|^2 df / (f_hi - f_lo)`` [unit^2]
    (energy average, as for third-octave transfer mobilities).
    """
    index = np.asarray(index)
    lo, hi = bands.band_edges(bands.exact_centre(index))
    power = bands.band_power(frequency, np.abs(np.asarray(amplitude)) ** 2, index)
    return power / (hi - lo)


def covered_bands(frequency: np.ndarray, f_min: float | None = None) -> np.ndarray:
    """Bands inside a narrow-band grid ``frequency`` [Hz] (``solver.bands.bands_in_grid``)
    with at least 2 narrow-band lines per band, so the band power means something."""
    return bands.bands_in_grid(frequency, f_min, min_lines=2)
