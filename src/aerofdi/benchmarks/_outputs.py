"""The three files every benchmark writes (private): ``STEM.json``, ``STEM.md`` and ``STEM.png``."""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

from aerofdi.data.atomic import atomic_write_text
from aerofdi.data.jsonable import jsonable
from aerofdi.errors import FlightFileError


def result_json(value: Any, indent: int = 0) -> str:
    """``value`` as JSON, one key or item a line, except that an object or array of scalars -- a case's
    entry, a list of names -- stands on one line: a full benchmark's thousands of case entries stay
    readable with ``grep`` and the file a fraction of its one-value-a-line size."""
    pad, inner = " " * indent, " " * (indent + 1)
    if isinstance(value, dict) and value and any(isinstance(v, (dict, list)) for v in value.values()):
        items = [f"{inner}{json.dumps(k)}: {result_json(v, indent + 1)}" for k, v in value.items()]
        return "{\n" + ",\n".join(items) + "\n" + pad + "}"
    if isinstance(value, list) and value and any(isinstance(v, (dict, list)) for v in value):
        items = [f"{inner}{result_json(v, indent + 1)}" for v in value]
        return "[\n" + ",\n".join(items) + "\n" + pad + "]"
    return json.dumps(value, allow_nan=False)


def write_result_files(
    result: dict[str, Any],
    out: str | os.PathLike[str],
    stem: str,
    markdown: Callable[[dict[str, Any]], str],
    plot: Callable[[dict[str, Any], Path], None],
) -> dict[str, Path]:
    """Write ``result`` as ``out/STEM.json``, its ``markdown(result)`` and ``plot(result, path)`` figure.

    ``out`` is created if needed; each file is written atomically. Returns the paths under the keys
    ``json``, ``markdown`` and ``plot``.
    """
    folder = Path(out)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise FlightFileError(f"out: cannot create {str(folder)!r} ({exc})") from exc
    paths = {
        "json": folder / f"{stem}.json",
        "markdown": folder / f"{stem}.md",
        "plot": folder / f"{stem}.png",
    }
    text = result_json(jsonable(result)) + "\n"
    atomic_write_text(paths["json"], text, error=FlightFileError)
    atomic_write_text(paths["markdown"], markdown(result), error=FlightFileError)
    plot(result, paths["plot"])
    return paths
