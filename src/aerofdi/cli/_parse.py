"""Text of command-line options -> values: signal lists, time spans, lag ranges (private)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from aerofdi._validate import as_signal_names
from aerofdi.errors import InputValueError

__all__ = ["parse_floats", "parse_lags", "parse_names", "parse_span"]


def parse_names(text: str | Sequence[str], what: str) -> list[str]:
    """``"p,q,beta"`` -> ``["p", "q", "beta"]`` (a sequence passes through); empty or repeated names fail."""
    return as_signal_names(what, text)


def parse_floats(text: str, what: str) -> list[float]:
    """``"95,105,115"`` -> ``[95.0, 105.0, 115.0]``; empty lists and non-numbers fail."""
    parts = [part.strip() for part in text.split(",") if part.strip()]
    try:
        values = [float(part) for part in parts]
    except ValueError:
        raise InputValueError(f"{what}: expected comma-separated numbers, got {text!r}") from None
    if not values:
        raise InputValueError(f"{what}: expected at least one number, got {text!r}")
    return values


def parse_span(text: str | None, what: str) -> tuple[float, float] | None:
    """``"25:200"`` -> ``(25.0, 200.0)`` seconds; ``None`` passes through; ``"25:"`` means to the end."""
    if text is None:
        return None
    parts = text.split(":")
    if len(parts) != 2:
        raise InputValueError(f"{what}: expected START:END in seconds (e.g. 25:200), got {text!r}")
    try:
        start = float(parts[0]) if parts[0].strip() else -np.inf
        end = float(parts[1]) if parts[1].strip() else np.inf
    except ValueError:
        raise InputValueError(f"{what}: expected numbers in START:END, got {text!r}") from None
    if not start < end:
        raise InputValueError(f"{what}: START must be before END, got {text!r}")
    return start, end


def parse_lags(text: str) -> tuple[int, int]:
    """``"-50:50"`` -> ``(d, r) = (50, 50)``: lags ``-d .. r`` of paper 1 eq. (12)."""
    parts = text.split(":")
    try:
        low, high = (int(part) for part in parts)
    except ValueError:
        raise InputValueError(f"lags: expected -D:R with integers (e.g. -50:50), got {text!r}") from None
    if len(parts) != 2 or low > 0 or high < 0:
        raise InputValueError(f"lags: expected -D:R with D >= 0 and R >= 0 (e.g. -50:50), got {text!r}")
    return -low, high
