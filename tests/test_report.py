"""The self-contained HTML report (aerofdi.report)."""

import re

import numpy as np
import pytest

from aerofdi import errors
from aerofdi.report import Report, new_figure


def test_report_is_self_contained_and_embeds_figures(tmp_path):
    report = Report("Test report", tmp_path / "out")
    report.section("Study", "Some <text> & symbols")
    fig, ax = new_figure()
    ax.plot(np.arange(10), np.arange(10) ** 2)
    png = report.figure("squares", fig, "Squares")
    report.table(["case", "verdict", "delay_s"], [["a", "faulty", 1.23456], ["b", "ok", float("nan")]])
    report.settings({"r": 50})
    path = report.write()
    text = path.read_text()
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "data:image/png;base64," in text
    assert "Some &lt;text&gt; &amp; symbols" in text
    assert '<span class="bad">faulty</span>' in text
    assert "1.235" in text
    # no external resources: no http(s) URLs, no src= other than data URIs, no <link>/<script src>
    assert not re.search(r"https?://", text)
    assert all(src.startswith("data:") for src in re.findall(r'src="([^"]*)"', text))
    assert "<link" not in text


def test_figure_name_must_be_plain(tmp_path):
    report = Report("x", tmp_path)
    fig, _ = new_figure()
    with pytest.raises(errors.InputValueError, match="name"):
        report.figure("../escape", fig, "bad")
