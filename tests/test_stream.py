"""Long flights stream (issue 19): simulate_to_file flies in chunks into Parquet row groups, the chunked
readers check what read_flight checks, monitor_file equals monitor_record, Monte Carlo sets are lazy."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import scipy.signal

import aerofdi as af
from aerofdi.data.io import read_flight, write_flight
from aerofdi.data.stream import FlightWriter, flight_info, iter_flight, overlapping_windows
from aerofdi.errors import FlightFileError, TimeBaseError
from aerofdi.monitoring.chunked import monitor_file
from aerofdi.monitoring.record_monitor import fit_record, monitor_record
from aerofdi.sim import RunSettings, Scenario, simulate, simulate_to_file
from aerofdi.sim.montecarlo import simulate_iter

#: Every fault kind of the chain and of the sensors, noise (also on linkage and engine sensors), SNR noise
#: faults, turbulence, a pre-manoeuvre, a throttle fault and a chirp (whose sweep spans the whole flight).
EVERY_FAULT = {
    "name": "every-fault",
    "run": {"duration_s": 30.0, "seed": 7, "initial_perturbation_deg": 1.0, "initial_perturbation_s": 1.0},
    "excitation": {"kind": "chirp", "amplitude_deg": [1.0, 1.0, 1.0], "f_min_hz": 0.1, "f_max_hz": 2.0},
    "noise": {"snr": 30.0, "signals": ["p", "q", "r", "beta", "da_link", "de_link", "rpm"]},
    "turbulence": {"level": "light"},
    "sensor_fault": [
        {"signal": "p", "kind": "rate_saturation", "onset_s": 3.0, "rate": 0.5},
        {"signal": "p", "kind": "noise", "onset_s": 5.0, "end_s": 25.0, "snr": 5.0},
        {"signal": "q", "kind": "stuck", "onset_s": 9.98, "end_s": 20.0},
        {"signal": "r", "kind": "drift", "onset_s": 2.0, "slope": 0.1},
        {"signal": "theta", "kind": "saturation", "onset_s": 1.0, "limit": 0.5, "reference": "trim"},
        {"signal": "az", "kind": "noise", "onset_s": 0.0, "std": 0.3},
        {"signal": "alpha", "kind": "deadzone", "onset_s": 4.0, "width": 0.2, "reference": "trim"},
        {"signal": "vt_kt", "kind": "jam", "onset_s": 11.0, "value": 90.0},
    ],
    "actuator_fault": [
        {
            "surface": "aileron",
            "component": "linkage",
            "kind": "rate_saturation",
            "onset_s": 2.0,
            "rate": 2.0,
        },
        {"surface": "aileron", "component": "linkage_sensor", "kind": "noise", "onset_s": 6.0, "snr": 3.0},
        {"surface": "elevator", "component": "linkage", "kind": "stuck", "onset_s": 9.97, "end_s": 21.0},
        {
            "surface": "elevator",
            "component": "linkage_sensor",
            "kind": "drift",
            "onset_s": 1.0,
            "slope": 0.05,
        },
        {
            "surface": "rudder",
            "component": "surface",
            "kind": "damage",
            "onset_s": 12.0,
            "effectiveness": 0.6,
        },
        {"surface": "rudder", "component": "linkage_sensor", "kind": "noise", "onset_s": 0.0, "std": 0.1},
        {"surface": "rudder", "component": "linkage_sensor", "kind": "stuck", "onset_s": 15.0},
        {"surface": "engine", "component": "linkage", "kind": "scale", "onset_s": 8.0, "factor": 0.8},
        {"surface": "engine", "component": "linkage_sensor", "kind": "bias", "onset_s": 4.0, "value": 50.0},
    ],
}


def test_a_streamed_flight_is_the_in_memory_flight(tmp_path):
    scenario = Scenario.from_dict(EVERY_FAULT, name="every-fault")
    memory = simulate(scenario)
    path = tmp_path / "streamed.parquet"
    calls = []
    # 997-row chunks: every fault's onset, end and memory crosses chunk boundaries
    simulate_to_file(scenario, path, stream=True, chunk_rows=997, progress=lambda *c: calls.append(c))
    assert calls[-1] == (3001, 3001)
    streamed = read_flight(path)
    assert list(streamed.columns) == list(memory.columns)
    assert streamed.attrs["aerofdi"] == json.loads(json.dumps(memory.attrs["aerofdi"]))
    exact = 0
    for name in memory.columns:
        a, b = memory[name].to_numpy(), streamed[name].to_numpy()
        if np.array_equal(a, b):
            exact += 1
        else:  # only the SNR noise levels (a standard deviation summed by chunks) differ, in the last bits
            np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-12 * np.abs(a).max(), err_msg=name)
    assert exact >= len(memory.columns) - 6
    assert pq_row_groups(path) == 4
    csv = tmp_path / "streamed.csv"
    simulate_to_file(scenario, csv, stream=True, chunk_rows=997)
    pd.testing.assert_frame_equal(read_flight(csv), streamed, check_exact=True)
    short = tmp_path / "short.parquet"  # below the threshold: simulate + write_flight, the same bytes
    simulate_to_file(scenario, short)
    pd.testing.assert_frame_equal(read_flight(short), memory, check_exact=True)


def pq_row_groups(path: Path) -> int:
    import pyarrow.parquet as pq

    return pq.ParquetFile(path).metadata.num_row_groups


def _write(path: Path, frame: pd.DataFrame, chunk: int) -> None:
    with FlightWriter(path, list(frame.columns), {"note": "chunks"}) as writer:
        for start in range(0, len(frame), chunk):
            writer.write(frame.iloc[start : start + chunk])


@pytest.mark.parametrize("suffix", [".parquet", ".csv"])
def test_chunked_reader_equals_read_flight_and_fails_alike(tmp_path, suffix):
    t = np.arange(2500) * 0.01
    frame = pd.DataFrame({"t": t, "p": np.sin(t), "q": np.arange(2500) % 7})
    path = tmp_path / f"ok{suffix}"
    _write(path, frame, 600)
    whole = read_flight(path)
    info, metadata, chunks = iter_flight(path, ["q"], chunk_rows=128)
    assert (info.rows, info.columns) == (2500, ("t", "p", "q"))
    assert metadata == whole.attrs["aerofdi"] == {"note": "chunks"}
    pd.testing.assert_frame_equal(pd.concat(list(chunks), ignore_index=True), whole[["t", "q"]])
    _, _, windows = overlapping_windows(path, ["p"], before=40, after=25, chunk_rows=300, align=4)
    owned = []
    for window in windows:
        assert window.offset % 4 == 0
        assert window.start - window.offset == min(window.start, 40)
        assert window.offset + len(window.record) == min(2500, window.stop + 25)
        owned.append(window.record.iloc[window.start - window.offset : window.stop - window.offset])
    pd.testing.assert_frame_equal(pd.concat(owned, ignore_index=True), whole[["t", "p"]])
    bad_times = {
        "duplicate": np.concatenate((t[:1500], t[1499:2499])),
        "reversed": t[::-1].copy(),
        "gap": np.concatenate((t[:1800], t[1801:], [25.0])),
        "nan": np.where(np.arange(2500) == 2100, np.nan, t),
    }
    for label, times in bad_times.items():
        bad = tmp_path / f"{label}{suffix}"
        _write(bad, frame.assign(t=times), 600)
        with pytest.raises(TimeBaseError) as memory_error:
            read_flight(bad)
        with pytest.raises(TimeBaseError) as chunked_error:
            iter_flight(bad, chunk_rows=256)
        assert str(chunked_error.value) == str(memory_error.value), label
    with pytest.raises(FlightFileError, match="lacks column"):
        iter_flight(path, ["nope"])


def test_long_csv_with_a_text_column_is_rejected_in_chunks_too(tmp_path):
    path = tmp_path / "mixed.csv"
    rows = ["t,p"] + [f"{k * 0.01!r},{k}" for k in range(3000)]
    rows[2500] = "24.99,oops"
    path.write_text("\n".join(rows) + "\n")
    with pytest.raises(FlightFileError, match="non-numeric column"):
        read_flight(path)
    _, _, chunks = iter_flight(path, chunk_rows=1000)
    with pytest.raises(FlightFileError, match="non-numeric column"):
        list(chunks)


def _synthetic_record(rows: int = 60000) -> pd.DataFrame:
    rng = np.random.default_rng(1)
    t = np.arange(rows) * 0.01
    u = scipy.signal.lfilter([1.0], [1.0, -0.95], rng.standard_normal((rows, 2)), axis=0)
    y = 0.5 * u[:, 0] + 0.3 * np.roll(u[:, 1], 3) + 0.01 * rng.standard_normal(rows)
    onset = 2 * rows // 3
    y[onset:] += 0.002 * (t[onset:] - t[onset])  # a drift the monitor must find
    return pd.DataFrame({"t": t, "a": u[:, 0], "b": u[:, 1], "y": y, "other": rng.standard_normal(rows)})


def test_monitor_in_windows_equals_monitor_in_memory(tmp_path):
    record = _synthetic_record()
    training = record.iloc[:30000].reset_index(drop=True)
    model = fit_record(training, ["a", "b"], ["y"], r=10, d=5, w=300, segment_s=20)
    path = tmp_path / "long.parquet"
    write_flight(path, record)
    for persistence, start in ((1, None), (40, None), (3, 250.0)):
        memory = monitor_record(read_flight(path), model, persistence=persistence, start_s=start)
        output = tmp_path / f"monitor-{persistence}.parquet"
        chunked = monitor_file(
            path, model, persistence=persistence, start_s=start, chunk_rows=7001, output=output
        )
        assert memory.alarms
        assert chunked.alarms == memory.alarms
        assert chunked.startup_alarms == memory.startup_alarms
        assert (chunked.start_s, chunked.monitored_from_s) == (memory.start_s, memory.monitored_from_s)
        assert chunked.thresholds == memory.thresholds
        assert chunked.w == memory.w
        table = pd.read_parquet(output)
        expected = memory.to_table(["y"])
        assert list(table.columns) == list(expected.columns)
        for name in ("alarm_y", "monitored"):
            np.testing.assert_array_equal(table[name], expected[name])
        for name in ("t", "e_y", "E_y"):
            np.testing.assert_allclose(table[name], expected[name], rtol=1e-12, atol=1e-12, equal_nan=True)
        assert flight_info(output).metadata["monitor"]["w"] == 300
    assert monitor_record(read_flight(path), model, start_s=250.0).startup_alarms == chunked.startup_alarms


def test_a_decimated_model_with_derived_pseudo_sensors_in_windows(tmp_path):
    record = _synthetic_record(30000)
    t = record["t"].to_numpy()
    wobble = np.random.default_rng(2).standard_normal((t.size, 3)).cumsum(axis=0) * 0.05
    psi = (30 * t + 40 * np.sin(0.7 * t) + wobble[:, 2] + 180) % 360 - 180  # wraps at +-180 deg
    record = record.assign(
        phi=5 * np.sin(0.3 * t) + wobble[:, 0], theta=2 * np.cos(0.2 * t) + wobble[:, 1], psi=psi
    )
    inputs = ["a", "psi_rate", "q_kin"]
    pipeline = af.RecordModel(
        af.Transmissibility(r=6, d=3), inputs, ["y"], decimation=af.Decimation(3), record_dt=0.01
    )
    _, y_in, y_out = pipeline.signals(record)
    pipeline.transmissibility.fit(y_in, y_out, input_names=inputs, output_names=["y"], dt=0.03)
    path = tmp_path / "derived.csv"
    write_flight(path, record)
    memory = monitor_record(read_flight(path), pipeline, w=100, threshold=0.2)
    chunked = monitor_file(path, pipeline, w=100, threshold=0.2, chunk_rows=4000, output=tmp_path / "o.csv")
    assert chunked.alarms == memory.alarms
    assert memory.alarms
    table = pd.read_csv(tmp_path / "o.csv")
    expected = memory.to_table(["y"])
    np.testing.assert_allclose(table["E_y"], expected["E_y"], rtol=1e-10, atol=1e-12, equal_nan=True)


def test_seed_ranges_are_scheduled_lazily(tmp_path):
    tiny = Scenario(name="tiny", run=RunSettings(duration_s=0.5))
    flights = simulate_iter(tiny, seeds=range(10**9), processes=1, output_dir=tmp_path)
    first = [next(flights) for _ in range(3)]
    flights.close()
    assert [index for index, _ in first] == [0, 1, 2]
    assert sorted(p.name for p in tmp_path.iterdir()) == [f"tiny-seed{k}.parquet" for k in range(3)]


def test_cli_seed_billion_starts_at_once(tmp_path):
    """``aerofdi simulate S --seeds 0:1000000000 --output-dir DIR`` flies from the first second on."""
    scenario = tmp_path / "tiny.toml"
    scenario.write_text('name = "tiny"\n[run]\nduration_s = 0.5\n')
    out = tmp_path / "set"
    entry = "from aerofdi.cli import app; app()"
    command = [sys.executable, "-c", entry, "simulate", str(scenario), "--seeds", "0:1000000000"]
    process = subprocess.Popen(
        [*command, "--output-dir", str(out), "--processes", "1"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env={**os.environ, "COLUMNS": "100"},
    )
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and len(list(out.glob("*.parquet"))) < 2:
            assert process.poll() is None, process.communicate()
            time.sleep(0.2)
        assert len(list(out.glob("tiny-seed*.parquet"))) >= 2
    finally:
        process.send_signal(signal.SIGINT)
        try:
            process.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            process.kill()
            process.communicate()


def test_long_flight_info_without_reading_it(tmp_path):
    path = tmp_path / "info.parquet"
    record = _synthetic_record(5000)
    write_flight(path, record, metadata={"dt_s": 0.01})
    info = flight_info(path)
    assert (info.rows, info.columns, info.metadata) == (5000, tuple(record.columns), {"dt_s": 0.01})
    assert info.memory_bytes == 8 * 5000 * 5


def test_a_streamed_flight_with_a_gnss_receiver_is_refused(tmp_path):
    """The receiver samples the whole flight's inertial states: a streamed flight says it cannot carry one
    (it used to drop the receiver's columns without a word)."""
    from dataclasses import replace

    from aerofdi.errors import ConfigurationError
    from aerofdi.sim import Gnss, load_scenario

    scenario = replace(load_scenario("seed1-healthy"), gnss=Gnss())
    with pytest.raises(ConfigurationError, match=r"^gnss: a streamed flight .* cannot carry a GNSS receiver"):
        simulate_to_file(scenario, tmp_path / "long.parquet", stream=True)
    assert not (tmp_path / "long.parquet").exists()


def test_a_streamed_flight_with_redundant_gyros_is_refused(tmp_path):
    """The chunked readings know the primary sensors only: a streamed flight refuses the second triad
    instead of writing a record without its columns."""
    from dataclasses import replace

    from aerofdi.errors import ConfigurationError
    from aerofdi.sim import load_scenario

    scenario = replace(load_scenario("seed1-healthy"), redundant_gyros=True)
    with pytest.raises(ConfigurationError, match=r"^redundant_gyros: a streamed flight .* second gyro triad"):
        simulate_to_file(scenario, tmp_path / "long.parquet", stream=True)
    assert not (tmp_path / "long.parquet").exists()
