"""Airspeed schedules of linear models: several trims of one aircraft, blended by the measured airspeed.

Paper 2 reconstructs the inputs with one linear model, exact at its trim point. Its aerodynamic forces and
moments hold the dynamic pressure at the trim value, so at airspeed ``V`` a surface's moment is read as a
deflection wrong by the fraction ``V^2 / V_0^2 - 1`` of it (:func:`aerofdi.diagnosis.robust.offtrim_error`):
some 30 % at 15 % above the trim speed, which an open-loop aircraft reaches within seconds of a surface
failure. A gain schedule, standard practice in flight control (W. J. Rugh and J. S. Shamma, "Research on
gain scheduling", *Automatica* 36(10), 2000), removes most of it: linearize at several airspeeds (same
altitude, inputs and outputs), reconstruct with each model, and blend the estimates sample by sample with
weights linear in the measured airspeed between the two neighbouring trims (held beyond the ends).

Under the dynamic-pressure model each member ``k`` reads ``(V^2 / V_k^2)`` times a deflection, so the blend
reads ``V^2 sum_k w_k / V_k^2`` times it: its first-order error
``epsilon = V^2 sum_k w_k(V) / V_k^2 - 1`` is what :func:`schedule_epsilon` returns, and what the
diagnosis allows for in its tests. With one model it is the familiar ``V^2 / V_0^2 - 1``; with trims 10 %
apart it stays below about 0.3 % between them.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from aerofdi.errors import ConfigurationError

__all__ = ["VELOCITY_OUTPUTS", "blend_weights", "model_schedule", "schedule_epsilon", "trim_airspeed"]

#: Body-axis velocity outputs whose norm is the airspeed of a schedule (and of the off-trim term).
VELOCITY_OUTPUTS = ("u", "v", "w")


def trim_airspeed(model: Any) -> float | None:
    """Trim airspeed of a model: the norm of its trim outputs ``u v w`` (their unit), or ``None``."""
    trim = getattr(model, "trim", None) or {}
    y0 = trim.get("y0") if hasattr(trim, "get") else None
    if not hasattr(y0, "get") or not all(name in y0 for name in VELOCITY_OUTPUTS):
        return None
    speed = float(np.sqrt(sum(float(y0[name]) ** 2 for name in VELOCITY_OUTPUTS)))
    return speed if np.isfinite(speed) and speed > 0.0 else None


def model_schedule(models: Any) -> tuple[Any, ...]:
    """One model or several trims of one aircraft, validated and sorted by trim airspeed.

    Parameters
    ----------
    models : LinearModel or sequence of LinearModel
        Discrete models with the same inputs, outputs and sample period. Several need the outputs ``u v w``
        and their trim values (``trim["y0"]``) at distinct airspeeds.

    Returns
    -------
    tuple of LinearModel
        Sorted by trim airspeed (a single model is returned as a 1-tuple).

    Raises
    ------
    aerofdi.errors.ConfigurationError
        Empty schedule, models that differ in inputs, outputs or dt, a member without the velocity outputs
        or their trim values, or two members at the same airspeed.
    """
    if hasattr(models, "input_names"):
        return (models,)
    if isinstance(models, (str, bytes)) or not isinstance(models, Sequence):
        raise ConfigurationError(
            f"model: expected a LinearModel or a sequence of them, got {type(models).__name__}"
        )
    members = tuple(models)
    if not members:
        raise ConfigurationError("model: the schedule is empty")
    for index, member in enumerate(members):
        if not hasattr(member, "input_names"):
            raise ConfigurationError(f"model[{index}]: expected a LinearModel, got {type(member).__name__}")
    if len(members) == 1:
        return members
    first = members[0]
    for index, member in enumerate(members[1:], start=1):
        for name in ("input_names", "output_names"):
            if tuple(getattr(member, name)) != tuple(getattr(first, name)):
                raise ConfigurationError(
                    f"model[{index}]: its {name} {tuple(getattr(member, name))} differ from model[0]'s "
                    f"{tuple(getattr(first, name))}; a schedule's members share inputs and outputs"
                )
        if (member.dt is None) != (first.dt is None) or (
            member.dt is not None and abs(float(member.dt) - float(first.dt)) > 1e-12
        ):
            raise ConfigurationError(f"model[{index}]: dt = {member.dt} differs from model[0]'s {first.dt}")
    missing = [name for name in VELOCITY_OUTPUTS if name not in first.output_names]
    if missing:
        raise ConfigurationError(
            f"model: a schedule measures the airspeed from the outputs u v w; missing {', '.join(missing)}"
        )
    speeds = []
    for index, member in enumerate(members):
        speed = trim_airspeed(member)
        if speed is None:
            raise ConfigurationError(f"model[{index}]: no trim values of the outputs u v w (trim['y0'])")
        speeds.append(speed)
    order = np.argsort(speeds)
    sorted_speeds = np.asarray(speeds)[order]
    close = np.flatnonzero(np.diff(sorted_speeds) <= 1e-3 * sorted_speeds[1:])
    if close.size:
        a, b = int(order[close[0]]), int(order[close[0] + 1])
        raise ConfigurationError(
            f"model[{a}], model[{b}]: the same trim airspeed ({sorted_speeds[close[0]]:.6g}); "
            "a schedule needs distinct airspeeds"
        )
    return tuple(members[int(i)] for i in order)


def blend_weights(speed: Any, trim_speeds: Any) -> np.ndarray:
    """Weights of the members at each airspeed: linear between the neighbouring trims, held beyond the ends.

    Parameters
    ----------
    speed : array_like (N,)
        Measured airspeed (NaN gives NaN weights).
    trim_speeds : array_like (K,)
        Increasing trim airspeeds of the members (same unit).

    Returns
    -------
    numpy.ndarray (N, K)
        Non-negative, each row summing to 1; at most two neighbouring members are nonzero.
    """
    speed = np.asarray(speed, dtype=float)
    trims = np.asarray(trim_speeds, dtype=float)
    if trims.ndim != 1 or trims.size == 0 or np.any(np.diff(trims) <= 0.0):
        raise ConfigurationError(f"trim_speeds: expected increasing airspeeds, got {trims}")
    if speed.ndim != 1:
        raise ConfigurationError(f"speed: expected shape (N,), got {speed.shape}")
    weights = np.empty((speed.size, trims.size))
    for k in range(trims.size):
        weights[:, k] = np.interp(speed, trims, np.eye(trims.size)[k])
    weights[~np.isfinite(speed)] = np.nan
    return weights


def schedule_epsilon(speed: Any, trim_speeds: Any, weights: Any | None = None) -> np.ndarray:
    """First-order dynamic-pressure error of a blended estimate, ``V^2 sum_k w_k / V_k^2 - 1`` (module notes).

    Parameters
    ----------
    speed : array_like (N,)
    trim_speeds : array_like (K,)
    weights : array_like (N, K), optional
        The blend (default :func:`blend_weights`).
    """
    speed = np.asarray(speed, dtype=float)
    trims = np.asarray(trim_speeds, dtype=float)
    weights = blend_weights(speed, trims) if weights is None else np.asarray(weights, dtype=float)
    return speed**2 * (weights @ (1.0 / trims**2)) - 1.0
