"""The committed benchmark results are what the code writes: each ``bench/results/NAME.json`` rendered
again by its writer gives the committed ``NAME.md`` byte for byte, a readable plot, and the same JSON."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from aerofdi.benchmarks import write_diagnosis_outputs, write_outputs
from aerofdi.benchmarks.alfa import write_alfa_outputs
from aerofdi.errors import InputValueError

RESULTS = Path(__file__).resolve().parents[1] / "bench" / "results"


@pytest.mark.parametrize(
    ("name", "writer", "stem"),
    [
        ("alfa", write_alfa_outputs, "alfa"),
        ("diagnosis", write_diagnosis_outputs, "diagnosis"),
        ("diagnosis-options", write_diagnosis_outputs, "diagnosis"),
        ("detection-gnss", write_outputs, "detection"),
    ],
)
def test_committed_results_render_to_the_committed_markdown(tmp_path, name, writer, stem):
    result = json.loads((RESULTS / f"{name}.json").read_text())
    paths = writer(result, tmp_path / "out")
    assert paths["markdown"] == tmp_path / "out" / f"{stem}.md"
    assert paths["markdown"].read_text() == (RESULTS / f"{name}.md").read_text()
    assert paths["plot"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert paths["json"].read_text() == (RESULTS / f"{name}.json").read_text()  # same values, same layout


def test_a_result_of_another_benchmark_is_refused_before_any_folder_is_made(tmp_path):
    with pytest.raises(InputValueError, match=r"^result: not an ALFA benchmark result"):
        write_alfa_outputs({"benchmark": "detection"}, tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_result_json_puts_a_flat_object_on_one_line_and_round_trips():
    from aerofdi.benchmarks._outputs import result_json

    value = {"cases": [{"sensor": "p", "right": 0.1 + 0.2, "time": None}, {"sensor": "q", "x": ["a", "b"]}]}
    text = result_json(value)
    assert json.loads(text) == value
    assert '  {"sensor": "p", "right": 0.30000000000000004, "time": null},' in text.splitlines()
    assert result_json({"n": 1, "s": "x", "none": None}) == '{"n": 1, "s": "x", "none": null}'
    assert result_json({"names": ["a"], "empty": {}}) == '{\n "names": ["a"],\n "empty": {}\n}'
    with pytest.raises(ValueError, match="Out of range float"):
        result_json({"x": float("nan")})
