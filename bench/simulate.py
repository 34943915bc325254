"""Benchmark: a 500-s, 100-Hz JSBSim flight with logging and the fault chain vs bare JSBSim stepping.

Timed (load and trim excluded, medians of several repeats, same c172p model and trim):

* ``bare run()``: a loop of ``fdm.run()`` only (50,000 steps), on aerofdi's sanitized copy of the model
  (for the c172p the same FCS as the stock model: its surfaces are driven through their commands);
* ``bare run() + set``: the same loop also setting the three surface command nodes each step (what any
  driver of JSBSim must do at least);
* ``stock run()``: ``fdm.run()`` on the unmodified model loaded by jsbsim itself;
* ``aerofdi``: :func:`aerofdi.sim.plan_flight` + :func:`~aerofdi.sim.fly` + :func:`~aerofdi.sim.make_record`
  for a scenario with SNR-50 noise, a rate-gyro drift, and aileron linkage + linkage-sensor faults
  (chain evaluated, 14 properties logged per step, record built with metadata).

``aerofdi flight`` (chain + stepping + logging + unit conversion) is what the <= 1.3x requirement is about;
``aerofdi total`` adds the sensor model and record assembly done after the run (:func:`make_record`).
Times are CPU times of this process (the machine is shared). Where the ~20% goes (measured with this
script's scenario, 5.5 us per bare c172p step): the stepping loop adds ~13% (three command writes, 14
property reads spelled out as ``get(node)`` and packed into a preallocated buffer by one ``struct`` call per
step; the reads alone are ~25 ns each outside the loop), and the vectorized chain, the excitation and the
unit conversion ~6% (~17 ms per flight). Before the packing, ``array.extend`` of the 14 values cost more
than the reads themselves and the ratio was 1.30-1.34x.

Then parallel flights: :func:`aerofdi.sim.simulate_many` on 8 flights of 500 s with 1 and 2 processes
(process start-up included; records returned through pickles, or written to Parquet by the workers).
"""

from __future__ import annotations

import os
import statistics
import sys
import tempfile
import time

import numpy as np

os.environ.setdefault("JSBSIM_DEBUG", "0")

from aerofdi.faults import Fault
from aerofdi.sim import (
    ActuatorFault,
    Aircraft,
    SensorFault,
    fly,
    load_scenario,
    make_record,
    plan_flight,
    simulate_many,
    trim,
)
from aerofdi.sim.scenario import Scenario

REPEATS = 7
STEPS = 50_000
# CPU time of this process: the machine is shared, and wall time would count other tenants' work.
CLOCK = time.process_time


def _scenario() -> Scenario:
    base = load_scenario("seed1-healthy")
    return Scenario(
        name="bench",
        aircraft=base.aircraft,
        trim=base.trim,
        run=base.run,
        excitation=base.excitation,
        noise=base.noise,
        sensor_faults=(SensorFault("p", Fault("drift", 300.0, None, {"slope": 0.05})),),
        actuator_faults=(
            ActuatorFault("aileron", "linkage", Fault("rate_saturation", 200.0, None, {"rate": 0.2})),
            ActuatorFault("aileron", "linkage_sensor", Fault("bias", 250.0, None, {"value": 0.5})),
        ),
    )


def _trimmed(scenario: Scenario) -> tuple[Aircraft, object]:
    aircraft = Aircraft(scenario.aircraft, dt=scenario.run.dt_s)
    return aircraft, trim(aircraft, scenario.trim)


def bare(scenario: Scenario, *, set_nodes: bool) -> float:
    aircraft, trimmed = _trimmed(scenario)
    run = aircraft.fdm.run
    (s0, to_a), (s1, to_e), (s2, to_r) = aircraft.surface_drives()
    a, e, r = (
        float(convert(np.array(trimmed.deflections_deg[signal])))
        for convert, signal in ((to_a, "da"), (to_e, "de"), (to_r, "dr"))
    )
    start = CLOCK()
    if set_nodes:
        for _ in range(STEPS):
            s0(a)
            s1(e)
            s2(r)
            run()
    else:
        for _ in range(STEPS):
            run()
    return CLOCK() - start


def stock(scenario: Scenario) -> float:
    import jsbsim

    fdm = jsbsim.FGFDMExec(None)
    fdm.load_model(scenario.aircraft)
    fdm.set_dt(scenario.run.dt_s)
    fdm["ic/h-sl-ft"], fdm["ic/vt-kts"] = scenario.trim.altitude_ft, scenario.trim.airspeed_kt
    fdm["ic/gamma-deg"], fdm["ic/psi-true-deg"] = 0.0, 45.0
    fdm.run_ic()
    fdm["propulsion/set-running"] = -1
    fdm.do_trim(1)
    run = fdm.run
    start = CLOCK()
    for _ in range(STEPS):
        run()
    return CLOCK() - start


def aerofdi_flight(scenario: Scenario) -> tuple[float, float]:
    """CPU time of (chain + stepping + logging + unit conversion) and of the record assembly."""
    aircraft, trimmed = _trimmed(scenario)
    start = CLOCK()
    plan = plan_flight(scenario, aircraft, trimmed)
    clean = fly(aircraft, plan)
    flown = CLOCK()
    record = make_record(plan, clean, aircraft)
    done = CLOCK()
    assert len(record) == STEPS + 1
    return flown - start, done - flown


def parallel(flights: int) -> None:
    print(f"\nparallel flights: {flights} x 500 s (seed1-healthy), simulate_many, wall time, 2 cores")
    scenario = load_scenario("seed1-healthy")
    with tempfile.TemporaryDirectory() as folder:
        rows = [(1, "spawn", None), (2, "spawn", None), (2, "spawn", folder), (2, "fork", folder)]
        wall = {}
        for processes, context, output in rows:
            start = time.perf_counter()
            simulate_many(
                scenario, seeds=range(flights), processes=processes, mp_context=context, output_dir=output
            )
            wall[(processes, context, output)] = elapsed = time.perf_counter() - start
            returned = "records returned" if output is None else "records written to Parquet by the workers"
            print(
                f"  processes={processes} {context:5s} ({returned}): {elapsed:6.2f} s "
                f"({elapsed / flights:5.2f} s/flight), speed-up {wall[rows[0]] / elapsed:4.2f}x"
            )


def main() -> None:
    scenario = _scenario()
    timings: dict[str, list[float]] = {
        "bare run()": [],
        "bare run() + set": [],
        "stock run()": [],
        "aerofdi flight": [],
        "record assembly": [],
    }
    for _ in range(REPEATS):
        timings["bare run()"].append(bare(scenario, set_nodes=False))
        timings["bare run() + set"].append(bare(scenario, set_nodes=True))
        timings["stock run()"].append(stock(scenario))
        flight, assembly = aerofdi_flight(scenario)
        timings["aerofdi flight"].append(flight)
        timings["record assembly"].append(assembly)
        timings.setdefault("aerofdi total", []).append(flight + assembly)
    medians = {name: statistics.median(values) for name, values in timings.items()}
    print(
        f"500-s flight at 100 Hz ({STEPS} steps), c172p, CPU-time medians of {REPEATS} interleaved repeats "
        "(load and trim excluded)"
    )
    for name, value in medians.items():
        print(f"  {name:18s} {value:7.3f} s  ({value / STEPS * 1e6:5.2f} us/step)")
    bare_run = medians["bare run()"]
    ratio = medians["aerofdi flight"] / bare_run
    print("  aerofdi flight = fault chain + stepping + logging + unit conversion (plan_flight + fly)")
    print("  aerofdi total  = + sensor faults, noise, DataFrame and metadata (make_record)")
    status = "PASS" if ratio <= 1.3 else "FAIL"
    print(f"  ratio aerofdi flight / bare run()        = {ratio:.3f}x  (required <= 1.3x): {status}")
    with_set = medians["aerofdi flight"] / medians["bare run() + set"]
    print(f"  ratio aerofdi flight / bare run() + set  = {with_set:.3f}x")
    print(f"  ratio aerofdi total  / bare run()        = {medians['aerofdi total'] / bare_run:.3f}x")
    print(f"  ratio sanitized / stock model (bare)     = {bare_run / medians['stock run()']:.3f}x")
    if "--no-parallel" not in sys.argv:
        parallel(8)


if __name__ == "__main__":
    main()
