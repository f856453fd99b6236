"""Power spectral densities of recorded signals (Welch's method, as thesis Sec. 5.5.2), and the phase of one signal
against another."""

from __future__ import annotations

import numpy as np
from scipy.signal import csd, welch


def psd(x: np.ndarray, h: float, segment_s: float = 8.0) -> tuple[np.ndarray, np.ndarray]:
    """One-sided Welch PSD of ``x`` sampled every ``h`` s: ``(f [Hz], G [unit^2/Hz])``.

    Hann segments of ``segment_s`` (or the whole record if shorter) with 50 % overlap.
    """
    x = np.asarray(x, dtype=float)
    nperseg = min(x.size, max(16, int(round(segment_s / h))))
    return welch(x, fs=1.0 / h, nperseg=nperseg, detrend="constant")


def phase_lag_deg(x: np.ndarray, y: np.ndarray, h: float, frequencies, segment_s: float = 8.0) -> np.ndarray:
    """How far ``y`` lags ``x`` [deg] at ``frequencies`` [Hz]: ``-arg(S_xy / S_xx)`` of Welch's cross and auto
    spectra (the phase of the transfer function from ``x`` to ``y``; > 0: ``y`` lags), segments as :func:`psd`.

    ``x``, ``y``: shape ``(samples,)`` or ``(samples, n)``; the result has shape ``(len(frequencies),)`` or
    ``(len(frequencies), n)``, the phase interpolated linearly between the spectral lines.
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    nperseg = min(len(x), max(16, int(round(segment_s / h))))
    f, s_xy = csd(x, y, fs=1.0 / h, nperseg=nperseg, detrend="constant", axis=0)
    _, s_xx = welch(x, fs=1.0 / h, nperseg=nperseg, detrend="constant", axis=0)
    lag = -np.degrees(np.angle(s_xy / s_xx))
    freqs = np.atleast_1d(np.asarray(frequencies, dtype=float))
    if lag.ndim == 1:
        return np.interp(freqs, f, lag)
    return np.stack([np.interp(freqs, f, lag[:, i]) for i in range(lag.shape[1])], axis=1)
