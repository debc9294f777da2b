"""Measured roughness on several parallel lines across the running surface.

A ``measured_profile`` roughness component (CONTRACT §2 extension, ``app.profile_schema``)
holds heights ``r_l(x)`` [m] (positive upwards) on ``L`` lines at lateral positions
``y_l`` [m], sampled at increasing positions ``x`` [m]. The NORM contact reads every line
(one row of elements per line); a point contact (Hertz, linear, the frequency domain)
reads the equivalent single line, the mean of the lines (the lines' average over the
running surface; the result says so). Between samples heights are interpolated
linearly; outside the measured range the end values are held.
"""

from __future__ import annotations

import numpy as np

from solver.errors import ModelInputError

#: samples per Welch segment of the PSD estimate of a measured line (at most)
PSD_SEGMENT = 4096


def lines_of(component) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(y (L,), x (K,), heights (L, K))`` [m] of a measured_profile component."""
    y = np.asarray(component.lateral_position, dtype=float)
    x = np.asarray(component.position, dtype=float)
    h = np.asarray(component.heights, dtype=float).reshape(y.size, x.size)
    if x.size < 2 or np.any(np.diff(x) <= 0) or not np.all(np.isfinite(h)):
        raise ModelInputError("a measured profile needs increasing positions and finite heights")
    return y, x, h


def uniform_lines(component, spacing: float | None = None):
    """The lines resampled on a uniform grid: ``(y, x0, dx, heights (L, K'))`` [m].

    ``spacing`` [m] defaults to the smallest sample spacing of the profile.
    """
    y, x, h = lines_of(component)
    dx = float(np.min(np.diff(x))) if spacing is None else float(spacing)
    n = int(np.floor((x[-1] - x[0]) / dx + 1e-9)) + 1
    grid = x[0] + dx * np.arange(n)
    return y, float(x[0]), dx, np.stack([np.interp(grid, x, line) for line in h])


def mean_line(component, x: np.ndarray) -> np.ndarray:
    """The equivalent single line (mean of the lines) [m] at positions ``x`` [m]."""
    _, xs, h = lines_of(component)
    return np.interp(np.asarray(x, dtype=float), xs, h.mean(axis=0))


def measured_psd(component, wavenumber: np.ndarray) -> np.ndarray:
    """One-sided PSD [m^2/(cycle/m)] of the mean line at ``k`` [1/m] (Welch, Hann).

    Zero outside the wavenumbers the profile resolves (its segment length to its
    Nyquist wavenumber).
    """
    # here, not at the module's import: every NORM run imports this module (setup reads
    # uniform_lines), few estimate a PSD, and scipy.signal brings scipy.stats and
    # scipy.spatial along (~0.5 s of CPU)
    import scipy.signal

    _, x0, dx, h = uniform_lines(component)
    line = h.mean(axis=0)
    seg = min(PSD_SEGMENT, line.size)
    k_est, s_est = scipy.signal.welch(line, fs=1.0 / dx, window="hann", nperseg=seg)
    k = np.asarray(wavenumber, dtype=float)
    out = np.interp(k, k_est, s_est, left=0.0, right=0.0)
    return np.where((k >= k_est[1]) & (k <= k_est[-1]), out, 0.0)
