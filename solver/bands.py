"""Fractional-octave bands (IEC 61260-1:2014, base-10 system).

Exact mid-band frequencies ``f_m = 1000 * G^(x/b)`` Hz with ``G = 10^(3/10)`` and
``b = 3`` for one-third octaves [IEC 61260-1, eq. 2 and 3]; band edges
``f_m * G^(-1/(2b))`` and ``f_m * G^(1/(2b))`` [eq. 4, 5]. Nominal frequencies are the
rounded values of [Annex E, table E.1].
"""

from __future__ import annotations

import numpy as np

G = 10.0**0.3  # octave frequency ratio, base 10 [IEC 61260-1, 5.2]
B = 3  # bands per octave

#: nominal third-octave mid-band frequencies [Hz], IEC 61260-1 table E.1 (0.1 Hz to 20 kHz)
NOMINAL = (
    0.1, 0.125, 0.16, 0.2, 0.25, 0.315, 0.4, 0.5, 0.63, 0.8,
    1.0, 1.25, 1.6, 2.0, 2.5, 3.15, 4.0, 5.0, 6.3, 8.0,
    10.0, 12.5, 16.0, 20.0, 25.0, 31.5, 40.0, 50.0, 63.0, 80.0,
    100.0, 125.0, 160.0, 200.0, 250.0, 315.0, 400.0, 500.0, 630.0, 800.0,
    1000.0, 1250.0, 1600.0, 2000.0, 2500.0, 3150.0, 4000.0, 5000.0, 6300.0, 8000.0,
    10000.0, 12500.0, 16000.0, 20000.0,
)  # fmt: skip


def band_index(frequency: np.ndarray | float) -> np.ndarray:
    """Index x of the third-octave band containing ``frequency`` [Hz] (1 kHz is x = 0)."""
    return np.round(B * np.log10(np.asarray(frequency, dtype=float) / 1000.0) / 0.3).astype(int)


def exact_centre(index: np.ndarray | int) -> np.ndarray:
    """Exact mid-band frequency [Hz] of band ``index`` [IEC 61260-1, eq. 2]."""
    return 1000.0 * G ** (np.asarray(index, dtype=float) / B)


def band_edges(centre: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper edge frequencies [Hz] of bands with exact centres ``centre``."""
    centre = np.asarray(centre, dtype=float)
    return centre * G ** (-1.0 / (2 * B)), centre * G ** (1.0 / (2 * B))


def nominal_centre(index: np.ndarray | int) -> np.ndarray:
    """Nominal (rounded) mid-band frequency [Hz] of band ``index``, from table E.1."""
    index = np.asarray(index)
    exact = exact_centre(index)
    table = np.asarray(NOMINAL)
    # The nominal values repeat every decade; scale the exact centre into 1..10 and look up.
    decade = np.floor(np.log10(exact) + 1e-9)
    mantissa = exact / 10.0**decade
    base = table[(table >= 1.0) & (table < 10.0)]
    nearest = base[np.argmin(np.abs(np.log(mantissa[..., None] / base)), axis=-1)]
    return nearest * 10.0**decade


def bands_covering(f_min: float, f_max: float) -> np.ndarray:
    """Indices of all third-octave bands whose centres lie in [f_min, f_max] [Hz]."""
    return np.arange(int(band_index(f_min)), int(band_index(f_max)) + 1)


def bands_in_grid(
    frequency: np.ndarray, f_min: float | None = None, min_lines: int = 0
) -> np.ndarray:
    """Indices of the bands lying wholly inside a uniform narrow-band grid ``frequency``
    [Hz], its lines taken as centred bins of width ``df`` (edges at the first line - df/2
    and the last + df/2, to a relative 1e-12), from the band of the lowest positive line
    (or ``f_min`` [Hz], if higher) up; ``min_lines``: at least that many lines per band
    width (``hi - lo >= min_lines df``). The one rule for "the bands a grid resolves"."""
    frequency = np.asarray(frequency, dtype=float)
    if frequency.size < 2:
        return np.zeros(0, dtype=int)
    df = frequency[1] - frequency[0]
    lo_f, hi_f = frequency[0] - df / 2, frequency[-1] + df / 2
    positive = frequency[frequency > 0]
    if positive.size == 0:
        return np.zeros(0, dtype=int)
    start = max(positive[0], f_min or 0.0)
    if start > frequency[-1]:
        return np.zeros(0, dtype=int)
    idx = bands_covering(start, frequency[-1])
    lo, hi = band_edges(exact_centre(idx))
    keep = (lo >= lo_f * (1 - 1e-12)) & (hi <= hi_f * (1 + 1e-12)) & (hi - lo >= min_lines * df)
    return idx[keep]


def band_power(frequency: np.ndarray, psd: np.ndarray, index: np.ndarray) -> np.ndarray:
    """Power in each band: the integral of a one-sided ``psd`` over the band edges.

    ``frequency`` [Hz] a uniform narrow-band grid, ``psd`` [unit^2/Hz] on it (last axis),
    ``index`` band indices. Each narrow-band line contributes ``psd * df`` split in
    proportion to its overlap with the band (lines are centred bins of width ``df``).
    Returns [unit^2], shape ``psd.shape[:-1] + (len(index),)``.
    """
    frequency = np.asarray(frequency, dtype=float)
    psd = np.asarray(psd, dtype=float)
    df = frequency[1] - frequency[0] if frequency.size > 1 else 1.0
    lo_bin = frequency - df / 2
    hi_bin = frequency + df / 2
    lo, hi = band_edges(exact_centre(index))
    if frequency.size > 1 and bool(np.all(hi_bin[1:] > hi_bin[:-1])):
        # ascending lines: each band's overlaps formed over the lines that can meet it
        # (a line more either side), zero elsewhere, as the clip gives there; the same
        # values as the (nbands, nf) broadcast below, without its four temporaries of
        # nbands * nf (100000 lines x 34 bands: 0.07 -> 0.01 s)
        overlap = np.zeros((lo.size, frequency.size))
        starts = np.maximum(np.searchsorted(hi_bin, lo, side="left") - 1, 0)
        stops = np.minimum(np.searchsorted(lo_bin, hi, side="right") + 1, frequency.size)
        for b, (a, e) in enumerate(zip(starts.tolist(), stops.tolist(), strict=True)):
            if e > a:
                overlap[b, a:e] = np.clip(
                    np.minimum(hi_bin[a:e], hi[b]) - np.maximum(lo_bin[a:e], lo[b]), 0.0, None
                )
    else:
        overlap = np.clip(
            np.minimum(hi_bin[None, :], hi[:, None]) - np.maximum(lo_bin[None, :], lo[:, None]),
            0.0,
            None,
        )  # (nbands, nf) [Hz]
    return psd @ overlap.T


def level_dB(power: np.ndarray, reference: float) -> np.ndarray:
    """``10 log10(power / reference^2)`` [dB]; zero power gives -inf clipped to -300 dB."""
    with np.errstate(divide="ignore"):
        out = 10.0 * np.log10(np.asarray(power, dtype=float) / reference**2)
    return np.maximum(out, -300.0)


def periodogram(x: np.ndarray, fs: float, window: str = "hann") -> tuple[np.ndarray, np.ndarray]:
    """One-sided PSD [unit^2/Hz] of the whole record ``x`` (real, 1-D), mean removed:
    ``scipy.signal.periodogram(x, fs, window, detrend="constant", scaling="density")``
    without importing ``scipy.signal`` (about 1 s of CPU at start-up, issue 11).

    ``window`` ``"hann"`` (the periodic, DFT-even Hann window that periodogram uses,
    ``0.5 - 0.5 cos(2 pi n / N)``) or ``"boxcar"``; the density is
    ``|rfft(w (x - mean x))|^2 / (fs sum w^2)``, doubled except at 0 Hz and, for even
    ``N``, the Nyquist bin (Welch 1967; scipy's ``_spectral_helper``). Returns
    ``(frequency [Hz], psd)``. Equals scipy's to round-off (tests/test_bands.py).
    """
    x = np.asarray(x, dtype=float)
    n = x.size
    if window == "hann":
        w = 0.5 - 0.5 * np.cos(2.0 * np.pi * np.arange(n) / n)
    elif window == "boxcar":
        w = np.ones(n)
    else:
        raise ValueError(f"window {window!r}: hann or boxcar")
    spec = np.fft.rfft(w * (x - np.mean(x)))
    psd = (spec.real**2 + spec.imag**2) / (fs * float(np.sum(w * w)))
    if n % 2:
        psd[1:] *= 2.0
    else:
        psd[1:-1] *= 2.0
    return np.fft.rfftfreq(n, 1.0 / fs), psd
