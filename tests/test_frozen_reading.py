"""A reading that no longer carries its noise names its sensor (issue 16: clipped air angles)."""

import math

import numpy as np
import pytest

from aerofdi import errors
from aerofdi.faults import Fault
from aerofdi.monitoring.frozen import MIN_RUN, frozen_run


def _noisy(count=3000, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(count) * 0.01
    return t, 3.0 + 0.5 * np.sin(2 * np.pi * 0.2 * t) + 0.01 * rng.standard_normal(count)


@pytest.mark.parametrize(
    ("kind", "params"),
    [
        ("stuck", {}),
        ("saturation", {"limit": 3.2}),
        ("rate_saturation", {"rate": 0.05}),
    ],
)
def test_stuck_clipped_and_rate_limited_readings_are_evident(kind, params):
    t, x = _noisy()
    fault = Fault(kind, onset_s=15.0, params=params)
    faulty = fault.apply(t, x)
    onset = int(np.searchsorted(t, 15.0))
    run = frozen_run(faulty, onset - 50, t.size)
    assert run.evident
    assert run.length >= 20
    assert run.start >= onset - 1
    assert run.rate == pytest.approx(1.0 / (onset - 50), rel=0.01)  # none before the span: (0 + 1) / (n + 2)
    assert run.log_evidence == pytest.approx(run.length * math.log(1.0 / run.rate))
    # the same span of the healthy reading has no run
    healthy = frozen_run(x, onset - 50, t.size)
    assert not healthy.evident
    assert healthy.length <= 1


def test_a_quantized_reading_repeats_as_often_before_and_is_not_evident():
    t, x = _noisy()
    held = np.repeat(x[::5], 5)[: t.size]  # a 20-Hz sensor logged at 100 Hz: sample-and-hold
    run = frozen_run(held, 1500, t.size)
    assert run.length >= MIN_RUN
    assert run.rate > 0.5
    assert not run.evident


def test_short_runs_and_bad_arguments():
    x = np.array([0.0, 1.0, 2.0, 3.0, 4.0, 3.1, 2.7, 5.0])  # constant increments for 3 samples
    run = frozen_run(x, 0, x.size, alpha=0.5)
    assert run.length == MIN_RUN  # rows 2, 3, 4 of the second difference vanish
    assert run.start == 1
    with pytest.raises(errors.InsufficientDataError, match="start, stop"):
        frozen_run(x, 5, 3)
    with pytest.raises(errors.InsufficientDataError, match="one column"):
        frozen_run(np.zeros((4, 2)), 0, 3)
    with pytest.raises(errors.ConfigurationError, match="alpha"):
        frozen_run(x, 0, 8, alpha=1.5)


def test_a_hypothesis_is_named_only_when_it_explains_more_than_noise_would():
    """G of one hypothesis under no fault is chi-square with 4 degrees of freedom (its 4 shapes), whose
    survival function is exp(-x/2) (1 + x/2): the threshold is where that equals significance / K."""
    from aerofdi.monitoring.hypotheses import Explanation, decide, significant_glr

    for count in (1, 8):
        x = significant_glr(1e-3, count)
        assert math.exp(-x / 2) * (1 + x / 2) == pytest.approx(1e-3 / count, rel=1e-9)
    least = significant_glr(1e-3, 2)
    weak = [Explanation("az", 16.0, 0, {}), Explanation("alpha", 8.0, 0, {})]  # 4 log units apart
    strong = [Explanation("az", 160.0, 0, {}), Explanation("alpha", 8.0, 0, {})]
    assert decide(weak, 10.0) == ("az", ("az",))  # ratio e^4 > 10: named without a floor
    assert decide(weak, 10.0, least) == ("undetermined", ("az",))  # 16 < 20.3: what noise can do
    assert decide(strong, 10.0, least) == ("az", ("az",))
    with pytest.raises(errors.ConfigurationError, match="significance"):
        significant_glr(1.0, 3)
