"""Benchmark: transmissibility fit and residual (paper 1) against the explicit-regressor alternatives.

1. Fit at paper scale (17,501 samples, m = 3 pseudo-inputs, q = 1, r = d = 50: 303 coefficients):
   ``Transmissibility.fit`` (normal equations from FFT correlations + exact edge terms, Cholesky) against
   ``numpy.linalg.lstsq`` on the explicit (17,401 x 303) regressor. Required: >= 30x, same coefficients.
2. Residual over 10^6 samples: ``Transmissibility.residual`` (FIR filter by overlap-add FFT convolution)
   against the explicit regressor times theta. The explicit regressor would be 10^6 x 303 doubles
   (2.4 GB), so it is built and multiplied in chunks of 10^5 rows. Required: >= 20x.

The data come from a random stable 6-state system with 3 exogenous inputs (white noise) and 4 outputs
(3 pseudo-inputs, 1 pseudo-output), SNR 50 noise (std = std(clean)/50) on every output.

Run: ``.venv/bin/python bench/transmissibility.py`` (prints medians over repeats and the ratios, with
the BLAS threads as they are, then again with ``OPENBLAS_NUM_THREADS=1``; ``--as-is-only`` skips the
second run). OPENBLAS_CORETYPE and the thread settings are printed, never changed for the first run.
"""

from __future__ import annotations

import os
import statistics
import sys
import time
from collections.abc import Callable

import numpy as np
import scipy.signal

import aerofdi as af

N_FIT, N_RESIDUAL, R, D, CHUNK = 17_501, 1_000_000, 50, 50, 100_000


def median_time(function: Callable[[], object], repeats: int) -> tuple[float, object]:
    function()  # warm-up (FFT plans, BLAS threads, page faults)
    times, result = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        result = function()
        times.append(time.perf_counter() - start)
    return statistics.median(times), result


def system(seed: int = 7) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    rotation, _ = np.linalg.qr(rng.standard_normal((6, 6)))
    A = rotation @ np.diag([0.95, 0.9, 0.7, -0.5, 0.4, 0.2]) @ rotation.T
    return A, rng.standard_normal((6, 3)), rng.standard_normal((4, 6)), rng.standard_normal((4, 3))


def flight(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    A, B, C, D = system()
    y = scipy.signal.dlsim((A, B, C, D, 1.0), rng.standard_normal((n, 3)))[1]
    y = y + rng.standard_normal(y.shape) * y.std(axis=0) / 50.0
    return np.ascontiguousarray(y[:, :3]), np.ascontiguousarray(y[:, 3:])


def explicit_regressor(u: np.ndarray, r: int, d: int) -> np.ndarray:
    """Row k - r = [y_i(k+d), ..., y_i(k-r)] (eq. 14), built by one strided copy."""
    lags = r + d + 1
    windows = np.lib.stride_tricks.sliding_window_view(u, lags, axis=0)  # (M, m, L): u[s + i, c]
    return np.ascontiguousarray(windows[:, :, ::-1].transpose(0, 2, 1)).reshape(len(windows), -1)


def explicit_residual(u: np.ndarray, y: np.ndarray, theta: np.ndarray, r: int, d: int) -> np.ndarray:
    """e = y - Phi theta with Phi built CHUNK rows at a time (eq. 21), NaN outside the valid rows."""
    n = len(u)
    out = np.full(y.shape, np.nan)
    for start in range(r, n - d, CHUNK):
        stop = min(start + CHUNK, n - d)
        phi = explicit_regressor(u[start - r : stop + d], r, d)
        out[start:stop] = y[start:stop] - phi @ theta
    return out


def main() -> None:
    print(f"python {sys.version.split()[0]}, numpy {np.__version__}, scipy {scipy.__version__}")
    print(
        "OPENBLAS_CORETYPE="
        f"{os.environ.get('OPENBLAS_CORETYPE', '(unset)')}, "
        f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', '(unset)')}, cpus={os.cpu_count()}"
    )
    rng = np.random.default_rng(2015)
    y_in, y_out = flight(N_FIT, rng)
    lags = R + D + 1

    print(f"\n1. fit: N = {N_FIT}, m = 3, q = 1, r = d = {R}: {lags * 3} coefficients")
    model = af.Transmissibility(R, D)
    t_fit, _ = median_time(lambda: model.fit(y_in, y_out), repeats=21)
    t_build, phi = median_time(lambda: explicit_regressor(y_in, R, D), repeats=5)
    target = y_out[R : N_FIT - D]
    t_lstsq, solution = median_time(lambda: np.linalg.lstsq(phi, target, rcond=None)[0], repeats=7)
    reference = solution.reshape(lags, 3, 1).transpose(0, 2, 1)
    difference = np.abs(model.coefficients - reference).max() / np.abs(reference).max()
    print(f"   aerofdi Transmissibility.fit            median {t_fit * 1e3:9.2f} ms")
    print(f"   numpy.linalg.lstsq(explicit regressor)  median {t_lstsq * 1e3:9.2f} ms")
    print(f"   (+ building the regressor               median {t_build * 1e3:9.2f} ms)")
    print(f"   ratio lstsq / fit                        {t_lstsq / t_fit:9.1f}x   (required >= 30x)")
    print(f"   ratio (build + lstsq) / fit              {(t_build + t_lstsq) / t_fit:9.1f}x")
    print(f"   max relative coefficient difference      {difference:9.2e}")
    print(f"   (equilibrated condition number of the normal equations: {model.condition_number:.3g})")

    print(f"\n2. residual: N = {N_RESIDUAL:,}, r = d = {R}, explicit regressor in chunks of {CHUNK:,} rows")
    v_in, v_out = flight(N_RESIDUAL, rng)
    theta = model.coefficients.transpose(0, 2, 1).reshape(lags * 3, 1)
    t_residual, e_fast = median_time(lambda: model.residual(v_in, v_out), repeats=7)
    t_explicit, e_explicit = median_time(lambda: explicit_residual(v_in, v_out, theta, R, D), repeats=3)
    residual_difference = np.nanmax(np.abs(e_fast - e_explicit)) / np.nanmax(np.abs(e_explicit))
    print(f"   aerofdi Transmissibility.residual       median {t_residual * 1e3:9.2f} ms")
    print(f"   explicit regressor @ theta (chunked)    median {t_explicit * 1e3:9.2f} ms")
    print(f"   ratio explicit / aerofdi                 {t_explicit / t_residual:9.1f}x   (required >= 20x)")
    print(f"   max relative residual difference         {residual_difference:9.2e}")


if __name__ == "__main__":
    main()
    if os.environ.get("AEROFDI_BENCH_CHILD") is None and "--as-is-only" not in sys.argv:
        # The same run with single-threaded BLAS (numpy's and scipy's OpenBLAS), for comparison.
        import subprocess

        print("\n--- again with OPENBLAS_NUM_THREADS=1 ---", flush=True)
        environment = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "AEROFDI_BENCH_CHILD": "1"}
        subprocess.run([sys.executable, __file__], env=environment, check=True)
