"""Green's functions (impulse responses) of receptances, by inverse FFT (DESIGN §2.6).

A receptance ``alpha(f)`` [m/N] sampled on the grid ``f_k = k / (N dt)``, ``k = 0..N/2``
(zero frequency included: the static receptance), has the discrete impulse response
``h[m] = (1/N) sum_k alpha_k exp(+i 2 pi k m / N)`` (``exp(+i w t)`` convention), the
kernel of ``w_n = sum_m h[m] F_{n-m}`` [m/N]: ``h[m] ~ dt g(m dt)`` with ``g`` the
continuous Green's function [m/(N s)]. The frequency spacing ``1/(N dt)`` sets the
length ``N dt`` over which ``g`` must have decayed (else it wraps round), the highest
frequency ``1/(2 dt)`` the time step. ``sum_m h[m] = alpha(0)`` exactly: the static part.
A causal ``g`` has nothing at negative times, the second half of the period; what is
found there measures aliasing and band limitation (:func:`causality_error`).
"""

from __future__ import annotations

import numpy as np


def frequency_grid(dt: float, n_fft: int) -> np.ndarray:
    """Frequencies [Hz] ``k / (n_fft dt)``, ``k = 0..n_fft/2``, for a time step ``dt`` [s]."""
    return np.fft.rfftfreq(n_fft, dt)


def impulse_response(receptance: np.ndarray, n_fft: int) -> np.ndarray:
    """Discrete impulse response [m/N] of ``receptance`` [m/N] on :func:`frequency_grid`.

    ``receptance`` has frequency on axis 0 (length ``n_fft//2 + 1``); returns shape
    ``(n_fft,) + receptance.shape[1:]``, times ``m dt`` for ``m < n_fft/2``, negative
    times ``(m - n_fft) dt`` above.
    """
    return np.fft.irfft(receptance, n=n_fft, axis=0)


def causal_impulse_response(receptance: np.ndarray, n_fft: int) -> np.ndarray:
    """Causal discrete impulse response [m/N] from the real part of ``receptance``.

    A causal sequence is twice the even part of its periodic extension at ``m > 0``, so
    the negative-time part of :func:`impulse_response` (band limitation and aliasing of a
    receptance that is not negligible at the Nyquist frequency) is folded onto the
    positive lags: ``h_c[m] = h[m] + h[n_fft - m]``, ``h_c[0] = h[0]`` (the
    Kramers-Kronig pair, e.g. Oppenheim & Schafer, Discrete-time signal processing,
    3rd ed., §12.1). Then ``Re DTFT(h_c) = Re alpha - (-1)^k h[n_fft/2]`` at every grid
    frequency and ``sum h_c = alpha(0) - h[n_fft/2]`` (the middle lag, which vanishes
    once the response has decayed in half the period); what is left in ``Im`` sits near the Nyquist
    frequency, far above the model's band, instead of across it. Returns the lags
    ``0 .. n_fft/2 - 1``, shape ``(n_fft // 2,) + receptance.shape[1:]``.
    """
    return fold_causal(impulse_response(receptance, n_fft))


def fold_causal(h: np.ndarray) -> np.ndarray:
    """``h[m] + h[n - m]`` for ``0 < m < n/2``, ``h[0]`` at 0 (axis 0): see above."""
    half = h.shape[0] // 2
    out = h[:half].copy()
    out[1:] += h[:half:-1]
    return out


def causality_error(h: np.ndarray) -> float:
    """RMS of ``h`` at negative times over its RMS at positive times (axis 0), [-]."""
    n = h.shape[0]
    positive = np.sum(h[: n // 2] ** 2)
    negative = np.sum(h[n // 2 :] ** 2)
    return float(np.sqrt(negative / positive)) if positive > 0 else float("inf")


def truncation_error(taps: np.ndarray) -> float:
    """Largest ``|h|`` in the last tenth of the kept taps over the largest ``|h|`` [-].

    ``taps`` has lag on the last axis; a small value says the kernel has decayed.
    """
    n = taps.shape[-1]
    peak = np.max(np.abs(taps))
    if peak == 0.0:
        return 0.0
    return float(np.max(np.abs(taps[..., n - max(1, n // 10) :])) / peak)
