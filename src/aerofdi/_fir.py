"""The noncausal FIR filter of eq. (14) of paper 1, applied by fast convolution (private).

``predict_rows(u, coefficients, d)`` returns, for every sample ``k = r .. N-1-d``,

.. math:: \\hat y_o(k) = \\sum_{j=-d}^{r} H_j\\, y_i(k - j) = \\sum_{c} (h_{oc} * u_c)(k + d),
   \\qquad h_{oc}[a] = H_{a-d}[o, c],

an ordinary convolution of each pseudo-input channel with the lag-ordered coefficients, computed with
:func:`scipy.signal.oaconvolve` (overlap-add FFT) in ``"valid"`` mode — never a product with a regressor.
"""

from __future__ import annotations

import numpy as np
import scipy.signal

__all__ = ["incomplete_windows", "predict_rows"]


def predict_rows(u: np.ndarray, coefficients: np.ndarray) -> np.ndarray:
    """FIR prediction for the rows whose window ``k-r .. k+d`` lies inside the record.

    Parameters
    ----------
    u : ndarray, shape (N, m)
        Finite pseudo-inputs.
    coefficients : ndarray, shape (r+d+1, q, m)
        ``coefficients[j + d] = H_j``.

    Returns
    -------
    ndarray, shape (N - r - d, q)
        Row 0 is sample ``k = r``.
    """
    lags, q, m = coefficients.shape
    if lags == 1:
        return u @ coefficients[0].T
    if u.shape[0] * lags <= 50_000:  # tiny problems: the direct sum beats the FFT set-up
        rows = u.shape[0] - lags + 1
        out = np.zeros((rows, q))
        for a in range(lags):
            out += u[lags - 1 - a : lags - 1 - a + rows] @ coefficients[a].T
        return out
    out = np.zeros((u.shape[0] - lags + 1, q))
    for c in range(m):
        out += scipy.signal.oaconvolve(u[:, c, None], coefficients[:, :, c], mode="valid", axes=0)
    return out


def incomplete_windows(bad_rows: np.ndarray, r: int, d: int) -> np.ndarray:
    """Mask of the rows ``k = r .. N-1-d`` whose window ``k-r .. k+d`` holds a bad sample.

    Parameters
    ----------
    bad_rows : ndarray of bool, shape (N,)
    r, d : int

    Returns
    -------
    ndarray of bool, shape (N - r - d,)
    """
    counts = np.concatenate(([0], np.cumsum(bad_rows, dtype=np.int64)))
    lags = r + d + 1
    return (counts[lags:] - counts[:-lags]) > 0
