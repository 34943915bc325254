"""Paper 2, Section V, Examples 1–4: the reconstruction error follows the invariant zero along the window."""

from __future__ import annotations

import numpy as np
import pytest
from typer.testing import CliRunner

from aerofdi.cli import app
from aerofdi.studies.paper2_examples import classify_error, run_paper2_examples

EXPECTED = {  # name: (zero, behaviour) as stated in the paper (Figures 4-7)
    "Example 1": (0.5, "decays"),
    "Example 2": (1.0, "constant"),
    "Example 3": (-1.0, "alternating sign, constant size"),
    "Example 4": (3.0, "grows"),
}


@pytest.fixture(scope="module")
def results():
    return {result.name: result for result in run_paper2_examples()}


def test_zeros_and_behaviours(results):
    assert list(results) == list(EXPECTED)
    for name, (zero, behaviour) in EXPECTED.items():
        result = results[name]
        assert result.zero == pytest.approx(zero, abs=1e-10)
        assert result.behaviour == behaviour
        assert result.ratio == pytest.approx(zero, rel=1e-6)  # error ~ zero^k along the window


def test_error_shapes_numerically(results):
    decay = np.abs(results["Example 1"].error)
    assert decay[0] > 1e-3
    assert decay[-1] < 1e-12 * decay[0]
    assert np.all(np.diff(decay[:30]) < 0)
    constant = results["Example 2"].error
    assert abs(constant[0]) > 1e-2
    np.testing.assert_allclose(constant, constant[0], rtol=1e-8)
    alternating = results["Example 3"].error
    assert abs(alternating[0]) > 1e-2
    np.testing.assert_allclose(np.abs(alternating), abs(alternating[0]), rtol=1e-8)
    assert np.all(np.sign(alternating[1:]) == -np.sign(alternating[:-1]))
    growth = np.abs(results["Example 4"].error)
    assert growth[-1] > 1e-2
    assert growth[0] < 1e-12 * growth[-1]
    assert np.all(np.diff(growth[-30:]) > 0)


def test_unit_circle_examples_warn_and_others_do_not(results):
    assert results["Example 1"].warning is None
    assert results["Example 4"].warning is None
    assert "unit circle" in results["Example 2"].warning
    assert "unit circle" in results["Example 3"].warning


def test_other_window_and_seed_show_the_same_behaviours():
    for result in run_paper2_examples(r=30, seed=7):
        assert result.behaviour == EXPECTED[result.name][1]
        assert len(result.error) == 29


def test_classify_error():
    k = np.arange(20)
    assert classify_error(0.5**k) == (pytest.approx(0.5), "decays")
    assert classify_error((-1.0) ** k)[1] == "alternating sign, constant size"
    assert classify_error(np.ones(20))[1] == "constant"
    assert classify_error(1.2**k)[1] == "grows"


def test_examples_command_prints_the_table():
    output = CliRunner().invoke(app, ["examples"], env={"COLUMNS": "160"})
    assert output.exit_code == 0, output.output
    for name, (_, behaviour) in EXPECTED.items():
        assert name in output.output
        assert behaviour in output.output
