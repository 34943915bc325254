"""The papers' experiments as functions returning structured results (no printing, no files)."""

from __future__ import annotations

from aerofdi.studies.paper2_examples import ExampleResult, run_paper2_examples

__all__ = ["ExampleResult", "run_paper2_examples"]
