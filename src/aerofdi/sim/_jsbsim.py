"""Lazy, quiet access to the ``jsbsim`` package (private).

``import aerofdi`` and ``import aerofdi.sim`` never import JSBSim; the first :class:`~aerofdi.sim.Aircraft`
does. JSBSim prints several hundred lines while loading a model; :func:`new_fdm` builds executives with
``JSBSIM_DEBUG=0`` and every JSBSim call of aerofdi runs inside :func:`quiet`, which routes JSBSim's log to a
small in-memory buffer (its last lines go into error messages) and restores the caller's logger after.
"""

from __future__ import annotations

import contextlib
import importlib
import os
from collections import deque
from collections.abc import Iterator
from types import ModuleType
from typing import Any

__all__ = ["jsbsim", "new_fdm", "quiet", "recent_messages"]

_module: ModuleType | None = None
_messages: deque[str] = deque(maxlen=400)
_logger_class: type | None = None


def jsbsim() -> ModuleType:
    """The imported ``jsbsim`` module (imported on first use)."""
    global _module
    if _module is None:
        _module = importlib.import_module("jsbsim")
    return _module


def _capture_logger() -> Any:
    global _logger_class
    module = jsbsim()
    if _logger_class is None:

        class _CaptureLogger(module.FGLogger):  # type: ignore[name-defined, misc]
            """Keeps JSBSim's log records in memory instead of printing them."""

            def __init__(self) -> None:
                super().__init__()
                self._parts: list[str] = []

            def set_level(self, level: Any) -> None:
                self._flush_parts()

            def file_location(self, filename: str, line: int) -> None:
                self._parts.append(f"[{filename}:{line}] ")

            def message(self, message: str) -> None:
                self._parts.append(message)

            def format(self, format: Any) -> None:
                pass

            def flush(self) -> None:
                self._flush_parts()

            def _flush_parts(self) -> None:
                text = "".join(self._parts).strip()
                self._parts.clear()
                if text:
                    _messages.extend(line.strip() for line in text.splitlines() if line.strip())

        _logger_class = _CaptureLogger
    return _logger_class()


@contextlib.contextmanager
def quiet() -> Iterator[None]:
    """Run JSBSim calls with their log captured in memory (see :func:`recent_messages`)."""
    module = jsbsim()
    previous = module.get_logger()
    module.set_logger(_capture_logger())
    try:
        yield
    finally:
        module.set_logger(previous)


def recent_messages(count: int = 12) -> list[str]:
    """The last ``count`` lines JSBSim logged inside :func:`quiet`."""
    return list(_messages)[-count:]


def clear_messages() -> None:
    """Forget the captured log lines."""
    _messages.clear()


def new_fdm(root_dir: str) -> Any:
    """A new ``FGFDMExec`` on ``root_dir`` built with ``JSBSIM_DEBUG=0`` (JSBSim reads it on construction)."""
    module = jsbsim()
    saved = os.environ.get("JSBSIM_DEBUG")
    os.environ["JSBSIM_DEBUG"] = "0"
    try:
        fdm = module.FGFDMExec(root_dir)
    finally:
        if saved is None:
            del os.environ["JSBSIM_DEBUG"]
        else:
            os.environ["JSBSIM_DEBUG"] = saved
    fdm.set_debug_level(0)
    return fdm
