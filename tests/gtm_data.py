"""NASA GTM linear models from ../shared/data (tests only; the package never reads ../shared).

The model is GTM_DesignSim's linearization at 500 ft, 60 kt, level flight (the grid point nearest to paper
2's 625 ft / 95 ft/s), outputs u, v, p, r and inputs aileron, elevator, rudder (deg), discretized with a
zero-order hold at 0.01 s. See ../shared/data/README.md.
"""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path

import numpy as np
import pytest

import aerofdi as af

GTM_FILE = (
    Path(__file__).parents[2] / "shared" / "data" / "gtm_linear" / "GTM_DesignSim_linear_models_60-80kt.json"
)


@cache
def gtm_discrete():
    if not GTM_FILE.exists():
        pytest.skip(f"shared GTM data not available: {GTM_FILE}")
    points = json.loads(GTM_FILE.read_text())["points"]
    point = next(p for p in points if p["grid"] == {"alt_ft": 500, "eas_kt": 60, "gamma_deg": 0})
    model = point["full"]
    assert model["states"][:6] == ["tas", "alpha", "beta", "p", "q", "r"]
    assert model["inputs"][:3] == ["Elevator", "Aileron", "Rudder"]
    A, B = np.array(model["A"]), np.array(model["B"])[:, [1, 0, 2]]  # aileron, elevator, rudder
    u0, v0, w0 = point["trim"]["Xo"][:3]  # body-axis trim velocities, ft/s
    speed = float(np.sqrt(u0**2 + v0**2 + w0**2))
    alpha, beta = np.arctan2(w0, u0), np.arcsin(v0 / speed)
    C = np.zeros((4, A.shape[0]))
    # u = V cos(alpha) cos(beta), v = V sin(beta), linearized about trim; p, r directly
    C[0, :3] = [
        np.cos(alpha) * np.cos(beta),
        -speed * np.sin(alpha) * np.cos(beta),
        -speed * np.cos(alpha) * np.sin(beta),
    ]
    C[1, [0, 2]] = [np.sin(beta), speed * np.cos(beta)]
    C[2, 3] = C[3, 5] = 1.0
    return af.zoh_discretize(A, B, C, np.zeros((4, 3)), dt=0.01)
