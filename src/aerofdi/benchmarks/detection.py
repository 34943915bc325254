"""Monte Carlo detection benchmark: false alarms per flight hour, detection delays and isolation (issue 7).

``aerofdi bench detection [--quick] --out DIR`` runs :func:`run_detection_benchmark` and writes
``DIR/detection.json``, ``DIR/detection.md`` and ``DIR/detection.png``.

Design (DESIGN.md, "Monte Carlo and false alarms")
--------------------------------------------------
* **Settings**: excitation ``paper`` (paper 1's sinusoids, 30 deg/s, shifted and scaled alike on the three
  surfaces) or ``varied`` (per flight a 20-40 deg/s sinusoid, a multisine or a chirp with random bands,
  phases and amplitudes) x turbulence ``none`` or ``light`` (JSBSim milspec). Every flight has its own
  seed: its own excitation draw, pre-manoeuvre (initial state) and turbulence realization.
* **Three disjoint sets of flights**: the models are trained on flights of their own (paper 1: its one
  flight; aerofdi: broadband multisine/chirp flights in calm air and light turbulence); thresholds are
  calibrated per setting on ``calibration_flights`` healthy flights; false alarms are counted on
  ``heldout_flights`` other healthy flights per setting, and the first ``runs`` of those flights are the
  clean bases of every fault case.
* **Faults after the flight**: each clean flight is flown once (JSBSim, parallel processes, cached as
  Parquet); each run draws its own sensor noise (:class:`~aerofdi.benchmarks._flights.NoiseModel`) and
  fault onset (uniform in ``onset_range_s``), and the fault is applied to the noisy reading of one sensor.
  A fault is detected if an alarm is raised within ``horizon_s`` of the onset (the alarm of a residual
  sample ``k`` counts at ``t_k + latency``, the samples its noncausal window needs).
* **Thresholds**: the Gumbel law of per-flight maxima of healthy calibration flights
  (:func:`aerofdi.monitoring.thresholds.calibrate_threshold`) at ``far_per_hour``: paper 1's per setting (the
  favourable treatment: its model holds on its own sinusoid only), aerofdi's per residual (the rate split
  evenly over the residuals) from the calibration flights of every setting together — one set of
  thresholds for every condition, since a deployed monitor knows neither the manoeuvre nor the air.
"""

from __future__ import annotations

import os
import tempfile
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np

from aerofdi._validate import as_int, as_positive_float, check_once
from aerofdi.benchmarks import _flights, _report
from aerofdi.benchmarks._cases import FAULT_KINDS, SensorScale, fault_cases
from aerofdi.benchmarks._methods import AerofdiMethod, Outcome, Paper1Method, block_maxima
from aerofdi.benchmarks._outputs import write_result_files
from aerofdi.data.conventions import MEASURED, REDUNDANT_GYROS, REDUNDANT_OF
from aerofdi.data.jsonable import jsonable
from aerofdi.errors import ConfigurationError, FlightFileError
from aerofdi.monitoring.bank import DUAL_GYRO_BANK, GNSS_BANK, GNSS_DUAL_GYRO_BANK
from aerofdi.sim.montecarlo import one_thread_per_process

__all__ = ["DetectionBenchmarkSettings", "run_detection_benchmark"]

Progress = Callable[[str], None]
_FULL_SENSORS = ("p", "q", "r", "beta", "alpha", "phi", "theta", "p_2", "q_2", "r_2")
_THRESHOLD_SCOPES = ("turbulence", "pooled", "per_setting")
_PATTERN_ONSETS_S = (150.0, 250.0, 350.0)
_QUICK_SENSORS = ("p", "q", "r", "p_2")
#: aerofdi's monitors in the benchmark. Every flight carries a GNSS receiver and a second rate-gyro triad;
#: ``methods.aerofdi`` (the default configuration) reads both, ``methods["aerofdi-no-gnss"]`` all but the
#: receiver and ``methods["aerofdi-single-gyros"]`` all but the second triad, so each gain is visible.
AEROFDI_VARIANTS = {
    "aerofdi": GNSS_DUAL_GYRO_BANK,
    "aerofdi-no-gnss": DUAL_GYRO_BANK,
    "aerofdi-single-gyros": GNSS_BANK,
}


@dataclass(frozen=True)
class DetectionBenchmarkSettings:
    """Sizes and choices of the benchmark (the defaults are the committed full run).

    Parameters
    ----------
    training_flights : int
        aerofdi's broadband training flights (alternating multisine / chirp, calm / light).
    calibration_flights, heldout_flights : int
        Healthy flights per setting for the thresholds and for counting false alarms.
    runs : int
        Runs per fault case (the first ``runs`` held-out flights, each with its own noise and onset).
    sensors : tuple of str
        Faulted sensors (measured signals, or the redundant gyros ``p_2 q_2 r_2`` every flight carries).
    kinds : tuple of str
        Fault kinds.
    full_magnitudes : bool
        Two magnitudes per kind (``False``: the first only).
    far_per_hour : float
        Target false alarms per flight hour of each method.
    threshold_method : str
        :func:`aerofdi.monitoring.thresholds.calibrate_threshold` method.
    aerofdi_thresholds : {"turbulence", "pooled", "per_setting"}
        Which calibration flights set aerofdi's thresholds (and the training flights its fault patterns
        are learned on): ``"turbulence"`` (default) those of the same turbulence level, whatever the
        manoeuvre — a monitor that knows whether the air is calm (its force-equation residuals tell) but
        not what the pilot will fly; ``"pooled"`` every setting together; ``"per_setting"`` like paper 1.
    turbulences : tuple of str
        Turbulence levels flown (JSBSim milspec: none, light, moderate); each is a setting with both
        excitations and a threshold group of its own.
    snr : float
        Noise level (std kind) relative to paper 1's flight.
    noise_signals : tuple of str
        Sensors with noise (default every sensor; paper 1's own choice is ``("p", "q", "r", "beta")``,
        which leaves the attitude, air data and accelerometers noise-free).
    onset_range_s, horizon_s : float
        Fault onsets are uniform in ``onset_range_s``; detections count within ``horizon_s``.
    duration_s, dt : float
        Flight length and step.
    seed : int
        Seeds every flight, noise and onset.
    processes : int or None
        Worker processes (flights and Monte Carlo); default all cores.
    cache_dir : str or None
        Keep the clean flights here (reused when present); default a temporary folder.
    aircraft : str
        The JSBSim aircraft flown (default the c172p; ``"gtm"``: NASA's GTM from the user's database), at
        paper 1's condition, 8000 ft and 100.58 kt.
    """

    training_flights: int = 12
    calibration_flights: int = 50
    heldout_flights: int = 100
    runs: int = 40
    sensors: tuple[str, ...] = _FULL_SENSORS
    kinds: tuple[str, ...] = FAULT_KINDS
    full_magnitudes: bool = True
    far_per_hour: float = 0.01
    threshold_method: str = "gumbel"
    aerofdi_thresholds: str = "turbulence"
    snr: float = 50.0
    noise_signals: tuple[str, ...] = MEASURED
    turbulences: tuple[str, ...] = _flights.TURBULENCES
    onset_range_s: tuple[float, float] = (150.0, 350.0)
    horizon_s: float = 100.0
    duration_s: float = 500.0
    dt: float = 0.01
    seed: int = 7
    processes: int | None = None
    cache_dir: str | None = None
    aircraft: str = "c172p"

    def __post_init__(self) -> None:
        for name in ("training_flights", "calibration_flights", "heldout_flights", "runs"):
            object.__setattr__(self, name, as_int(name, getattr(self, name), minimum=1))
        if self.calibration_flights < 5:
            raise ConfigurationError("calibration_flights: a Gumbel fit needs at least 5 flights")
        if self.runs > self.heldout_flights:
            raise ConfigurationError(
                f"runs: {self.runs} runs need as many held-out flights (have {self.heldout_flights})"
            )
        unknown = [k for k in self.kinds if k not in FAULT_KINDS]
        if unknown:
            raise ConfigurationError(
                f"kinds: unknown fault kind(s) {unknown} (expected some of {FAULT_KINDS})"
            )
        for name in ("far_per_hour", "snr", "horizon_s", "duration_s", "dt"):
            object.__setattr__(self, name, as_positive_float(name, getattr(self, name)))
        first, last = (float(v) for v in self.onset_range_s)
        if not 40.0 <= first <= last or last + self.horizon_s + 2.0 > self.duration_s:
            raise ConfigurationError(
                f"onset_range_s: {self.onset_range_s} must start after 40 s and leave horizon_s "
                f"({self.horizon_s:g} s) before the end of the flight"
            )
        object.__setattr__(self, "onset_range_s", (first, last))
        if self.aerofdi_thresholds not in _THRESHOLD_SCOPES:
            raise ConfigurationError(
                f"aerofdi_thresholds: expected one of {', '.join(_THRESHOLD_SCOPES)}, "
                f"got {self.aerofdi_thresholds!r}"
            )
        sensors = (self.sensors,) if isinstance(self.sensors, str) else tuple(self.sensors)
        unknown = [s for s in sensors if s not in (*MEASURED, *REDUNDANT_GYROS)]
        if not sensors or unknown:
            raise ConfigurationError(
                f"sensors: expected some of {(*MEASURED, *REDUNDANT_GYROS)}, got {self.sensors!r}"
            )
        object.__setattr__(self, "sensors", sensors)
        levels = tuple(self.turbulences)
        if not levels or any(level not in _flights.TURBULENCES for level in levels):
            raise ConfigurationError(
                f"turbulences: some of {_flights.TURBULENCES} (each at most once), got {self.turbulences!r}"
            )
        object.__setattr__(self, "turbulences", levels)
        object.__setattr__(self, "kinds", tuple(self.kinds))
        for name in ("sensors", "kinds", "turbulences"):
            check_once(name, getattr(self, name))
        unknown = [s for s in self.noise_signals if s not in MEASURED]
        if unknown:
            raise ConfigurationError(
                f"noise_signals: unknown sensor(s) {unknown} (expected some of {MEASURED})"
            )
        object.__setattr__(self, "noise_signals", tuple(self.noise_signals))
        if self.processes is not None:
            object.__setattr__(self, "processes", as_int("processes", self.processes, minimum=1))
        if not isinstance(self.aircraft, str) or not self.aircraft:
            raise ConfigurationError(f"aircraft: expected an aircraft name, got {self.aircraft!r}")

    @classmethod
    def quick(cls, **changes: Any) -> DetectionBenchmarkSettings:
        """The same code small: 6 training flights (2 per turbulence level), 6 + 6 flights per setting,
        p/q/r and the second roll gyro p_2, one magnitude."""
        values: dict[str, Any] = {
            "training_flights": 2 * len(changes.get("turbulences", _flights.TURBULENCES)),
            "calibration_flights": 6,
            "heldout_flights": 6,
            "runs": 6,
            "sensors": _QUICK_SENSORS,
            "full_magnitudes": False,
        }
        values.update(changes)
        return cls(**values)

    def to_dict(self) -> dict[str, Any]:
        return jsonable(asdict(self))


# --------------------------------------------------------------------------------------------------
# worker side (one process per setting chunk; the fitted methods arrive once through the initializer)

_CONTEXT: dict[str, Any] = {}


def _init_worker(context: dict[str, Any]) -> None:
    one_thread_per_process()
    _CONTEXT.clear()
    _CONTEXT.update(context)


def _measure(spec: _flights.FlightSpec) -> dict[str, np.ndarray]:
    context = _CONTEXT
    clean = _flights.load_clean(context["folder"], spec)
    return context["noise"].measure(clean, (context["settings"].seed, 99, spec.seed))


def _calibration_task(job: tuple[int, list[_flights.FlightSpec]]) -> list[dict[str, np.ndarray]]:
    """Per flight: 1-s block maxima of each method's statistic (the per-flight maxima survive exactly)."""
    group, specs = job
    context = _CONTEXT
    block = round(1.0 / context["settings"].dt)
    _select(group)
    out = []
    for spec in specs:
        measured = _measure(spec)
        entry = {}
        for method, state in zip(context["methods"], _states(context["methods"], measured), strict=True):
            entry[method.name] = block_maxima(state.statistic, block)
        out.append(entry)
    return out


def _states(methods: list[Any], measured: dict[str, np.ndarray]) -> list[Any]:
    """Every method's healthy state; an aerofdi monitor whose channels another one holds takes them."""
    states: list[Any] = []
    for method in methods:
        state = None
        if isinstance(method, AerofdiMethod):
            for other, computed in zip(methods, states, strict=False):
                if isinstance(other, AerofdiMethod) and other is not method:
                    channels = method.shared_channels(other)
                    if channels is not None:
                        state = method.healthy_from(computed, channels)
                        break
        states.append(method.healthy(measured) if state is None else state)
    return states


def _select(group: int) -> list[AerofdiMethod]:
    """Switch the worker's aerofdi monitors to a threshold group's detector, thresholds and patterns."""
    return [m.use(group) for m in _CONTEXT["methods"] if isinstance(m, AerofdiMethod)]


def _group_training(
    training: list[_flights.FlightSpec], keys: list[tuple[str, str]]
) -> list[_flights.FlightSpec]:
    """Training flights of the turbulence levels of a threshold group."""
    levels = {turbulence for _, turbulence in keys}
    return [s for s in training if s.description["turbulence"] in levels]


def _threshold_groups(scope: str, keys: list[tuple[str, str]]) -> list[list[tuple[str, str]]]:
    """Settings that share aerofdi's thresholds (and fault patterns)."""
    if scope == "pooled":
        return [list(keys)]
    if scope == "per_setting":
        return [[key] for key in keys]
    levels = dict.fromkeys(key[1] for key in keys)
    return [[key for key in keys if key[1] == level] for level in levels]


def _all_scales(reference: dict[str, np.ndarray], noise: Any, method: AerofdiMethod) -> dict[str, float]:
    """Per bank sensor, the size unit of the reference faults and fault hypotheses: its noise std (1% of its
    clean std if none; a GNSS reading: the receiver's velocity noise)."""
    receiver = noise.gnss
    gnss = {}
    if receiver is not None:
        fps = 1.0 / 0.3048
        gnss = {
            "gnss_vn": receiver.velocity_std_mps * fps,
            "gnss_ve": receiver.velocity_std_mps * fps,
            "gnss_vd": receiver.vertical_velocity_std_mps * fps,
        }
    out = {}
    for name in method.monitor.bank.sensors:
        if name in gnss:
            out[name] = gnss[name] if gnss[name] > 0 else 0.01
        else:
            clean = reference[REDUNDANT_OF.get(name, name)]
            out[name] = noise.std[name] if noise.std[name] > 0 else 0.01 * float(np.std(clean))
    return out


def _pattern_task(job: tuple[int, str, list[_flights.FlightSpec]]) -> dict[str, dict[frozenset[int], int]]:
    """Fault patterns of reference faults (bias 10 sigma, drift 2 sigma/s) on training flights."""
    group, name, specs = job
    aerofdi = next(m for m in _select(group) if m.name == name)  # the group's thresholds are set
    states = [aerofdi.healthy(_measure(spec)) for spec in specs]
    return aerofdi.learn(states, _CONTEXT["scales_all"][name], _PATTERN_ONSETS_S)


def _onset(settings: DetectionBenchmarkSettings, case_index: int, run: int, setting: int) -> float:
    rng = np.random.default_rng(np.random.SeedSequence([settings.seed, 3, setting, case_index, run]))
    first, last = settings.onset_range_s
    value = float(rng.uniform(first, last))
    return round(value / settings.dt) * settings.dt


def _heldout_task(job: tuple[int, list[tuple[int, _flights.FlightSpec]]]) -> list[dict[str, Any]]:
    """Per held-out flight: false-alarm episodes per method and the outcome of every fault case run."""
    setting, items = job
    context = _CONTEXT
    settings: DetectionBenchmarkSettings = context["settings"]
    thresholds = context["thresholds"][setting]
    horizon = round(settings.horizon_s / settings.dt)
    _select(context["group_of"][setting])
    results = []
    for run, spec in items:
        measured = _measure(spec)
        entry: dict[str, Any] = {"run": run, "false_alarms": {}, "outcomes": {}}
        for method, state in zip(context["methods"], _states(context["methods"], measured), strict=True):
            entry["false_alarms"][method.name] = method.false_alarms(state, thresholds[method.name])
            if run >= settings.runs:
                continue
            outcomes = []
            for index, case in enumerate(context["cases"]):
                onset = _onset(settings, index, run, setting)
                outcome = method.evaluate(
                    measured, state, case, onset, thresholds[method.name], settings.dt, horizon
                )
                outcomes.append((outcome.delay_s, outcome.sensor))
            entry["outcomes"][method.name] = outcomes
        results.append(entry)
    return results


_LOADED: list[Any] = []  # the context object _CONTEXT was last loaded from (Dask workers)


def _identity(value: Any) -> Any:
    return value


def _context_call(job: Any, function: Callable[[Any], Any], context: dict[str, Any]) -> Any:
    """A Dask task: load the stage's context once per worker (what the process initializer does)."""
    if not _LOADED or _LOADED[0] is not context:
        _init_worker(context)
        _LOADED[:] = [context]
    return function(job)


def _run_on_client(
    client: Any, function: Callable[[Any], Any], jobs: list[Any], context: dict[str, Any]
) -> list[Any]:
    """The jobs as Dask tasks; the context travels once, as a task whose result the workers share."""
    shipped = client.submit(_identity, context, pure=False)
    futures = client.map(_context_call, jobs, function=function, context=shipped, pure=False)
    try:
        return client.gather(futures)
    except BaseException:
        client.cancel([shipped, *futures])
        raise


def _run_parallel(
    function: Callable[[Any], Any],
    jobs: list[Any],
    context: dict[str, Any],
    processes: int,
    client: Any = None,
) -> list[Any]:
    if client is not None:
        return _run_on_client(client, function, jobs, context)
    if processes <= 1 or len(jobs) <= 1:
        _init_worker(context)
        return [function(job) for job in jobs]
    with ProcessPoolExecutor(
        max_workers=min(processes, len(jobs)),
        mp_context=get_context("spawn"),
        initializer=_init_worker,
        initargs=(context,),
    ) as pool:
        return list(pool.map(function, jobs))


def _chunks(items: list[Any], count: int) -> list[list[Any]]:
    size = max(1, -(-len(items) // count))
    return [items[i : i + size] for i in range(0, len(items), size)]


# --------------------------------------------------------------------------------------------------
# the benchmark


def _summary(values: list[Outcome], sensor: str, isolates: bool) -> dict[str, Any]:
    delays = [o.delay_s for o in values if o.delay_s is not None]
    runs = len(values)
    named = [o.sensor for o in values if o.delay_s is not None]
    wrong = sum(1 for name in named if name not in (sensor, "undetermined", None))
    return {
        "runs": runs,
        "detected": len(delays) / runs if runs else None,
        "delay_median_s": float(np.median(delays)) if delays else None,
        "delay_p95_s": float(np.percentile(delays, 95)) if delays else None,
        "isolated_correct": (sum(1 for name in named if name == sensor) / runs) if isolates else None,
        "isolated_wrong": (wrong / runs) if isolates and runs else None,
    }


def _check_grid(
    settings: DetectionBenchmarkSettings, flights: int, settings_count: int, folder: Path
) -> None:
    """The Monte Carlo grid must fit: its cached flights on the disk, one flight per worker in memory."""
    from aerofdi.data._budget import array_bytes, check_disk, check_memory

    rows = round(settings.duration_s / settings.dt) + 1
    what = (
        f"{flights} flights of {settings.duration_s:g} s ({settings.training_flights} training, "
        f"{settings.calibration_flights} calibration and {settings.heldout_flights} held-out per setting "
        f"x {settings_count} settings)"
    )
    check_disk("heldout_flights", array_bytes(flights, rows, 60), folder, what)
    check_memory(
        "duration_s",
        array_bytes(settings.processes or os.cpu_count() or 1, rows, 60, 6),
        f"{settings.duration_s:g}-s flights evaluated in parallel",
    )


def run_detection_benchmark(
    settings: DetectionBenchmarkSettings | None = None,
    *,
    progress: Progress | None = None,
    client: Any = None,
) -> dict[str, Any]:
    """Run the benchmark (module notes) and return the ``detection.json`` content.

    Parameters
    ----------
    settings : DetectionBenchmarkSettings, optional
        Default: the full run; :meth:`DetectionBenchmarkSettings.quick` for the small one.
    progress : callable, optional
        Called with one line of text per stage.
    client : distributed.Client, optional
        Fly the flights and run the Monte Carlo chunks as tasks of this Dask cluster instead of local
        processes (``settings.processes`` then does not apply; the chunks are sized for the cluster's
        threads). The workers read and write the flight cache, so ``settings.cache_dir`` must be a
        folder they share (the default temporary folder serves a cluster on this machine only). The
        result is the same whichever engine ran it.
    """
    settings = DetectionBenchmarkSettings() if settings is None else settings
    if not isinstance(settings, DetectionBenchmarkSettings):
        raise ConfigurationError(
            f"settings: expected DetectionBenchmarkSettings, got {type(settings).__name__}"
        )
    say = progress or (lambda message: None)
    started = time.perf_counter()
    if client is not None:
        processes = max(1, sum(client.nthreads().values()))
    else:
        processes = settings.processes or os.cpu_count() or 1
    setting_keys = [(e, t) for e in _flights.EXCITATIONS for t in settings.turbulences]

    reference = _flights.reference_spec(settings)
    training = _flights.training_specs(settings, settings.training_flights)
    calibration = {
        key: _flights.monte_carlo_specs(settings, *key, "calibration", settings.calibration_flights)
        for key in setting_keys
    }
    heldout = {
        key: _flights.monte_carlo_specs(settings, *key, "heldout", settings.heldout_flights)
        for key in setting_keys
    }
    every = [
        reference,
        *training,
        *(s for v in calibration.values() for s in v),
        *(s for v in heldout.values() for s in v),
    ]

    temporary = None
    if settings.cache_dir is None:
        temporary = tempfile.TemporaryDirectory(prefix="aerofdi-bench-")
        folder = Path(temporary.name)
    else:
        folder = Path(settings.cache_dir)
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise FlightFileError(f"cache_dir: cannot create {str(folder)!r} ({exc})") from exc
    _check_grid(settings, len(every), len(setting_keys), folder)
    timings: dict[str, float] = {}
    try:
        mark = time.perf_counter()
        engine = f"{processes} processes" if client is None else f"{processes} Dask worker threads"
        say(f"flying {len(every)} clean {settings.aircraft} flights of {settings.duration_s:g} s ({engine})")
        _flights.fly(
            every, folder, processes, lambda done, total: say(f"  flown {done}/{total}"), client=client
        )
        timings["flights_s"] = time.perf_counter() - mark

        mark = time.perf_counter()
        reference_clean = _flights.load_clean(folder, reference)
        noise = _flights.NoiseModel.from_reference(
            reference_clean,
            settings.snr,
            settings.noise_signals,
            gnss=_flights.receiver(),
            redundant_gyros=True,
        )
        clean_of = {name: reference_clean[REDUNDANT_OF.get(name, name)] for name in settings.sensors}
        scales = {
            name: SensorScale(float(np.std(clean)), float(np.mean(clean)), noise.std[name])
            for name, clean in clean_of.items()
        }
        cases = fault_cases(settings.sensors, scales, settings.kinds, full=settings.full_magnitudes)
        seed_of = lambda spec: (settings.seed, 99, spec.seed)  # noqa: E731
        say("training paper 1's model and aerofdi's bank")
        paper1 = Paper1Method().fit(noise.measure(reference_clean, seed_of(reference)), settings.dt)
        groups = _threshold_groups(settings.aerofdi_thresholds, setting_keys)
        group_of = {key: g for g, keys in enumerate(groups) for key in keys}
        group_training = [_group_training(training, keys) for keys in groups]
        measured = {s.name: noise.measure(_flights.load_clean(folder, s), seed_of(s)) for s in training}
        variants = [
            AerofdiMethod(name, specs=specs).fit(
                {g: [measured[s.name] for s in group] for g, group in enumerate(group_training)},
                [measured[s.name] for s in training if s.description["turbulence"] == "none"],
            )
            for name, specs in AEROFDI_VARIANTS.items()
        ]
        del measured
        methods = [paper1, *variants]
        timings["training_s"] = time.perf_counter() - mark

        context = {"folder": folder, "noise": noise, "settings": settings, "methods": methods, "cases": cases}
        mark = time.perf_counter()
        say(f"calibrating thresholds on {settings.calibration_flights} healthy flights per setting")
        jobs = [
            (group_of[key], chunk)
            for key in setting_keys
            for chunk in _chunks(calibration[key], max(1, processes))
        ]
        owners = [key for key in setting_keys for _ in _chunks(calibration[key], max(1, processes))]
        maxima_chunks = _run_parallel(_calibration_task, jobs, context, processes, client)
        thresholds: dict[int, dict[str, Any]] = {}
        calibration_info = []
        entries_of = {
            key: [
                e for owner, chunk in zip(owners, maxima_chunks, strict=True) if owner == key for e in chunk
            ]
            for key in setting_keys
        }

        def maxima(method: Any, keys: list[tuple[str, str]]) -> list[np.ndarray]:
            return [e[method.name] for key in keys for e in entries_of[key]]

        sizes = (1.0, settings.duration_s, settings.far_per_hour, settings.threshold_method)
        group_thresholds = {
            m.name: [m.calibrate(g, maxima(m, keys), *sizes) for g, keys in enumerate(groups)]
            for m in variants
        }
        for index, key in enumerate(setting_keys):
            per_method = {
                "paper1": paper1.calibrate(maxima(paper1, [key]), *sizes),
                **{m.name: group_thresholds[m.name][group_of[key]] for m in variants},
            }
            thresholds[index] = per_method
            calibration_info.append(_report.calibration_entry(key, per_method, variants))
        timings["calibration_s"] = time.perf_counter() - mark

        mark = time.perf_counter()
        context["scales_all"] = {m.name: _all_scales(reference_clean, noise, m) for m in variants}
        for m in variants:
            m.set_scales(context["scales_all"][m.name])
        learning = [m for m in variants if m.monitor.isolation == "patterns"]
        if learning:
            say("learning aerofdi's fault patterns from reference faults on the training flights")
            pattern_jobs = [(g, m.name, group_training[g]) for m in learning for g in range(len(groups))]
            learned = _run_parallel(_pattern_task, pattern_jobs, context, processes, client)
            for (group, name, _), patterns in zip(pattern_jobs, learned, strict=True):
                # learned in the workers' copies of the monitors
                next(m for m in learning if m.name == name).monitors[group].bank.patterns = patterns
        context["group_of"] = {index: group_of[key] for index, key in enumerate(setting_keys)}
        timings["patterns_s"] = time.perf_counter() - mark

        mark = time.perf_counter()
        context["thresholds"] = thresholds
        runs_total = settings.runs * len(cases) * len(setting_keys)
        say(
            f"held-out flights: false alarms on {settings.heldout_flights} per setting, "
            f"{runs_total} fault runs per method"
        )
        jobs = []
        for index, key in enumerate(setting_keys):
            items = list(enumerate(heldout[key]))
            for chunk in _chunks(items, max(1, 2 * processes)):
                jobs.append((index, chunk))
        results = _run_parallel(_heldout_task, jobs, context, processes, client)
        timings["monte_carlo_s"] = time.perf_counter() - mark
    finally:
        if temporary is not None:
            temporary.cleanup()

    flat: dict[int, list[dict[str, Any]]] = {i: [] for i in range(len(setting_keys))}
    for (index, _), chunk in zip(jobs, results, strict=True):
        flat[index].extend(chunk)
    out_methods = {}
    decisions: dict[str, list[dict[str, Any]]] = {m.name: [] for m in variants}
    for method in methods:
        by_setting = []
        method_cases = []
        for index, (excitation, turbulence) in enumerate(setting_keys):
            entries = flat[index]
            alarms = sum(e["false_alarms"][method.name] for e in entries)
            by_setting.append(
                {
                    "excitation": excitation,
                    "turbulence": turbulence,
                    "healthy_flight_hours": round(_flights.hours(len(entries), settings.duration_s), 4),
                    "false_alarms": int(alarms),
                }
            )
            runs = [e for e in entries if e["run"] < settings.runs]
            for case_index, case in enumerate(cases):
                if method in variants and case.sensor not in method.monitor.sensors:
                    continue  # a sensor this configuration does not have (a second gyro triad)
                values = [Outcome(*e["outcomes"][method.name][case_index]) for e in runs]
                if method in variants:
                    named = [o.sensor for o in values if o.delay_s is not None and o.sensor != case.sensor]
                    if named:
                        counts: dict[str, int] = {}
                        for name in named:
                            counts[str(name)] = counts.get(str(name), 0) + 1
                        decisions[method.name].append(
                            {
                                "fault": case.kind,
                                "sensor": case.sensor,
                                "magnitude": case.magnitude,
                                "excitation": excitation,
                                "turbulence": turbulence,
                                "named": counts,
                            }
                        )
                method_cases.append(
                    {
                        "fault": case.kind,
                        "sensor": case.sensor,
                        "magnitude": case.magnitude,
                        "excitation": excitation,
                        "turbulence": turbulence,
                        **_summary(values, case.sensor, isolates=method in variants),
                    }
                )
        total_hours = sum(s["healthy_flight_hours"] for s in by_setting)
        total_alarms = sum(s["false_alarms"] for s in by_setting)
        out_methods[method.name] = {
            "healthy_flight_hours": round(total_hours, 4),
            "false_alarms": int(total_alarms),
            "false_alarms_per_hour": total_alarms / total_hours if total_hours else None,
            "by_setting": by_setting,
            "cases": method_cases,
        }
    timings["total_s"] = time.perf_counter() - started
    scenario = _report.scenario_block(settings, noise, scales, paper1, variants, calibration_info, timings)
    scenario["other_decisions"] = decisions
    for m in learning:
        scenario.setdefault("patterns", {})[m.name] = _report.patterns_entry(
            setting_keys, {i: m.patterns[g] for i, g in context["group_of"].items()}, m
        )
    return {"scenario": scenario, "methods": out_methods}


def write_outputs(result: dict[str, Any], out: str | os.PathLike[str]) -> dict[str, Path]:
    """Write ``detection.json``, ``detection.md`` and ``detection.png`` into ``out`` (created if needed)."""
    return write_result_files(result, out, "detection", _report.markdown, _report.plot)
