"""Fault isolation with a bank of structured transmissibility residuals: which sensor failed.

Paper 1 detects that *some* sensor of its residual ``r - T(p, q, beta)`` failed but "does not identify
which sensor has failed" (Section V). A residual of eq. (21), :math:`e = y_o - \\mathcal T(q) y_i`, is
moved by a fault on its pseudo-output (with gain 1) and on any of its pseudo-inputs (through
:math:`\\mathcal T`), and by nothing else: its **support** is the set of measured sensors it reads
(derived pseudo-sensors count as the sensors they are computed from, e.g. ``p_kin`` as ``phi theta psi``).
A **bank** of residuals with different supports gives every sensor a **signature**, the set of residuals
whose support holds it (Gertler, *Fault Detection and Diagnosis in Engineering Systems*, 1998, Ch. 8,
"structured residuals"): a fault on sensor ``j`` can only fire residuals of its signature. Two sensors
with the same signature cannot be told apart by the bank (:meth:`ResidualBank.isolable_groups`).

The default bank (:data:`DEFAULT_BANK`) holds six residuals, all exact relations (nothing identified):

* ``p``, ``q``, ``r``: each gyro against its kinematic pseudo-sensor ``p_kin q_kin r_kin`` (Euler-angle
  rates of :mod:`aerofdi.identification.kinematics`, ``kind="kinematic"``). The transmissibility is the
  identity, so it is
  not identified — least squares would return the noise-shrunk operator of the errors-in-variables
  problem (:mod:`aerofdi.identification.eiv`) — and the residual is the difference (no look-ahead,
  ``d = 0``; :data:`LOWPASS_BANK`, the first monitor's, low-passes it at 2 Hz). It holds whatever drives
  the aircraft, in turbulence too;
* ``u_dot``, ``v_dot``, ``w_dot``: the body-axis force equations (``kind="velocity"``), which tie the air
  data (``vt_kt alpha beta``), the accelerometers, the rate gyros (in the rotation terms, e.g.
  ``-r u`` in ``v_dot``: :data:`VELOCITY_AXES_GYRO`) and — through gravity — the attitude. They hold in
  calm air only (gusts move the air-relative velocity), and they are what separates an attitude fault
  from a gyro fault: a roll-angle error enters ``v_dot`` through ``g cos(theta) sin(phi)``.

:data:`GNSS_BANK` adds the three GNSS-velocity residuals of the navigation equation
(:mod:`aerofdi.monitoring.navigation`, ``kind="gnss"``): Earth-relative, they keep that gravity check in
turbulence.

:data:`DUAL_GYRO_RESIDUALS` are for records with a second rate-gyro triad (``p_2 q_2 r_2``,
:data:`aerofdi.data.conventions.REDUNDANT_GYROS`): ``p_dual`` = ``p - p_2`` and so on
(``kind="redundant"``). Two gyros read the same body rate wherever they sit on a rigid airframe, so the
difference is their two noises, white, and a drift of either is seen against the gyro noise alone instead
of the differentiated roll angle's (``docs/isolation.md``, section 2). The pair does not say which of the
two drifted; the kinematic and force-equation residuals, which read only the primary, do.
:data:`GNSS_DUAL_GYRO_BANK` is :data:`GNSS_BANK` with them, :data:`DUAL_GYRO_BANK` the default bank with
them.

:data:`AIR_ANGLE_FIR` gives identified FIR residuals for ``beta`` and ``alpha`` (paper 1's kind of
model); they are not in the default bank because their model error grows in large manoeuvres
(``docs/isolation.md``).

Decision logic (:func:`aerofdi.monitoring.patterns.isolate`): the first sample at which any residual's
statistic exceeds its
threshold is the alarm; the residuals whose statistic exceeds ``level`` times its threshold within
``hold_s`` seconds of it form the **fired set** :math:`F`. The likelihood of sensor ``j`` is the share of
its **learned patterns** equal to :math:`F` (:func:`aerofdi.monitoring.patterns.learn_patterns`: reference
faults injected on training
flights) or, for a sensor without learned patterns, 1 if :math:`F` is its structural signature and 0
otherwise. The decision names the most likely sensor when it explains :math:`F` at least ``min_ratio``
(5) times better than every other hypothesis, and says ``"undetermined"`` otherwise (no hypothesis, or
two that explain :math:`F` alike). A structural signature says which
residuals a fault *can* move; the learned patterns say which it *does* move above the thresholds — a
roll-attitude fault reaches the pitch and yaw residuals only through products with small rates, and in
turbulence the force equations no longer see it, so it fires the roll residual alone, exactly like a
roll-gyro fault: the decision then says so.

Examples
--------
>>> import aerofdi as af
>>> bank = af.ResidualBank([af.ResidualSpec("p", ("p_kin", "r_kin")), af.ResidualSpec("q", ("q_kin",))])
>>> sorted(bank.signature_of("p")), sorted(bank.signature_of("phi"))
([0], [0, 1])
>>> bank.decide({0})
'p'
>>> bank.decide({0, 1})     # phi, theta and psi all fire both residuals
'undetermined'
>>> bank.isolable_groups()["theta"]
('phi', 'theta', 'psi')
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from aerofdi._validate import as_float_array, as_int, as_mapping, as_positive_float
from aerofdi.data._budget import array_bytes, check_memory
from aerofdi.data.columns import column, time_base
from aerofdi.data.conventions import REDUNDANT_OF
from aerofdi.errors import (
    ConfigurationError,
    InputValueError,
    InsufficientDataError,
    ShapeError,
    UnknownSignalError,
)
from aerofdi.identification.kinematics import (
    ATTITUDE_SIGNALS,
    KINEMATIC_SENSORS,
    RATE_SENSORS,
    derived_columns,
)
from aerofdi.identification.transmissibility import Transmissibility
from aerofdi.monitoring.navigation import GNSS_AXES, fit_gnss_parameters, gnss_epochs, gnss_residual

__all__ = [
    "AIR_ANGLE_FIR",
    "DEFAULT_BANK",
    "DUAL_GYRO_BANK",
    "DUAL_GYRO_RESIDUALS",
    "GNSS_AXES",
    "GNSS_BANK",
    "GNSS_DUAL_GYRO_BANK",
    "LOWPASS_BANK",
    "UNDETERMINED",
    "VELOCITY_AXES",
    "VELOCITY_AXES_GYRO",
    "ResidualBank",
    "ResidualSpec",
    "sources_of",
]

#: The decision when the fired residuals do not name one sensor.
UNDETERMINED = "undetermined"
_DERIVED = (*KINEMATIC_SENSORS, *RATE_SENSORS)
#: Difference scheme of the derived pseudo-sensors (exact for JSBSim's timing, see
#: aerofdi.identification.kinematics).
DIFFERENCE_METHOD = "forward"


def sources_of(name: str) -> tuple[str, ...]:
    """The measured sensors a pseudo-input is read from (a derived pseudo-sensor: its sources; the GNSS
    fix time ``gnss_t``: none, it is the readings' time stamp)."""
    if name == "gnss_t":
        return ()
    if name in KINEMATIC_SENSORS:
        return ATTITUDE_SIGNALS
    if name in RATE_SENSORS:
        return (RATE_SENSORS[name],)
    return (name,)


_KINDS = ("fir", "kinematic", "velocity", "gnss", "redundant")
#: The redundant gyro each primary gyro is compared with (``kind="redundant"``).
_PARTNER = {primary: second for second, primary in REDUNDANT_OF.items()}
#: Body-axis velocity kinematics (``kind="velocity"``): per axis, the sensors its force equation reads,
#: with the body rates from the attitude kinematics (``p_kin`` ...).
VELOCITY_AXES: dict[str, tuple[str, ...]] = {
    axis: ("vt_kt", "alpha", "beta", force, "theta", "phi", "psi", "p_kin", "q_kin", "r_kin")
    for axis, force in (("u", "ax"), ("v", "ay"), ("w", "az"))
}
#: The same force equations with the rate gyros in the rotation terms: per axis the two gyros that enter
#: it (u: r v - q w, v: p w - r u, w: q u - p v), so a gyro fault moves the force equations too.
VELOCITY_AXES_GYRO: dict[str, tuple[str, ...]] = {
    axis: ("vt_kt", "alpha", "beta", force, "theta", "phi", "psi", *rates)
    for axis, force, rates in (("u", "ax", ("q", "r")), ("v", "ay", ("p", "r")), ("w", "az", ("p", "q")))
}
_GRAVITY_FPS2 = 32.174
_EARTH_RATE_RAD_S = 7.2921159e-5
_KT_TO_FPS = 1852.0 / 3600.0 / 0.3048


def _check_lags(r: Any, d: Any) -> None:
    """A residual's filters (``2 d + 1`` prefilter taps, ``r + d + 1`` FIR lags) must fit in memory."""
    if isinstance(r, int) and isinstance(d, int):
        check_memory("d", 8 * array_bytes(2 * (r + d) + 1), f"a residual with lags -{d}..{r}")


@dataclass(frozen=True)
class ResidualSpec:
    """One structured residual: a pseudo-output predicted from pseudo-inputs.

    Parameters
    ----------
    output : str
        The measured sensor predicted (the residual's name).
    inputs : sequence of str
        Record columns or derived pseudo-sensors (``p_kin q_kin r_kin psi_rate h_rate``).
    r, d : int
        Causal and noncausal lags (the residual at ``k`` needs samples up to ``k + d``).
    kind : {"fir", "kinematic", "velocity", "gnss", "redundant"}
        ``"fir"``: a noncausal FIR transmissibility identified by least squares (paper 1, eqs. 12-21).
        ``"kinematic"``: the transmissibility is known exactly — the identity from the gyro's kinematic
        pseudo-sensor (``p`` from ``p_kin``, :mod:`aerofdi.identification.kinematics`) — so nothing is
        identified and
        the residual is :math:`e = F(q)(y_o - y_i)` with :math:`F` a fixed zero-phase low-pass
        (windowed sinc of ``2 d + 1`` taps, unit DC gain, ``cutoff_hz``) that removes the
        differentiated attitude noise above the band where the aircraft moves.
        ``"velocity"``: the body-axis force equation of axis ``output`` (``"u"``, ``"v"`` or ``"w"``),
        exact for any forces, e.g. :math:`\\dot v = a_y + g\\cos\\theta\\sin\\phi + p w - r u` with
        :math:`(u, v, w) = V(\\cos\\alpha\\cos\\beta, \\sin\\beta, \\sin\\alpha\\cos\\beta)` from the air
        data, the specific forces ``ax ay az`` and the body rates of the attitude kinematics (``p_kin``
        ..., not the gyros, so that a gyro fault moves its own residual only), plus the Earth's
        Coriolis acceleration (Stevens, Lewis & Johnson, eq. 1.7-18):
        :math:`e = F(q)(\\dot v - \\ldots)` in ft/s^2, ``inputs`` must be :data:`VELOCITY_AXES` of the
        axis. It holds in calm air only: in turbulence the air-relative velocity changes with the gusts.
        Its name is ``"<axis>_dot"``.
        With :data:`VELOCITY_AXES_GYRO` as ``inputs`` the rotation terms use the rate gyros instead
        (e.g. :math:`-r u` with the measured ``r``), so that a gyro fault moves the force equations too.
        ``"gnss"``: the GNSS-velocity navigation equation of :mod:`aerofdi.monitoring.navigation`
        (heading-frame axis ``output`` ``"x"``, ``"y"`` or ``"z"``, ``inputs`` :data:`GNSS_AXES` of the
        axis), one value per GNSS epoch at the row of its delivery; it holds whatever the wind does.
        ``d`` must be 0; ``r`` bounds the rows from a fix's interval start to its delivery.
        Its name is ``"gnss_<axis>"``.
        ``"redundant"``: a primary rate gyro against its redundant twin, :math:`e = y_o - y_i` with
        ``output`` ``"p"``, ``"q"`` or ``"r"`` and ``inputs`` its twin (``("p_2",)`` ...), no filter,
        ``d = 0``. Its name is ``"<output>_dual"``.
    cutoff_hz : float
        Cutoff of :math:`F` for ``kind="kinematic"`` and ``"velocity"``.
    integrator_s : float or "auto", optional
        Time constant of a leaky integrator the detector applies to this residual before whitening
        (:func:`aerofdi.monitoring.sequential.leaky_integrate`), or ``"auto"``: the one that whitens the
        healthy residual's "white plus differenced white" noise
        (:func:`aerofdi.monitoring.sequential.integrator_decay`) — for residuals that are differences
        of noisy readings (kinematic, velocity, GNSS). With it, ``d = 0`` (no zero-phase low-pass, no
        look-ahead: the residual at row ``k`` is known at ``t_k`` plus one row for a forward difference)
        is the natural choice.
    """

    output: str
    inputs: tuple[str, ...]
    r: int = 50
    d: int = 25
    kind: str = "fir"
    cutoff_hz: float = 2.0
    integrator_s: float | str | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.output, str) or not self.output:
            raise ConfigurationError(f"output: expected a signal name, got {self.output!r}")
        if self.integrator_s == "auto":
            pass
        elif self.integrator_s is not None:
            object.__setattr__(self, "integrator_s", as_positive_float("integrator_s", self.integrator_s))
        if self.kind == "gnss":
            if self.output not in GNSS_AXES:
                raise ConfigurationError(
                    f"output: a GNSS residual names its heading-frame axis ('x', 'y' or 'z'), got "
                    f"{self.output!r}"
                )
            if tuple(self.inputs) != GNSS_AXES[self.output]:
                raise ConfigurationError(
                    f"inputs: the GNSS {self.output} residual reads {GNSS_AXES[self.output]}, "
                    f"got {tuple(self.inputs)}"
                )
            self._without_lookahead("a GNSS residual", as_int("r", self.r, minimum=1))
            object.__setattr__(self, "cutoff_hz", as_positive_float("cutoff_hz", self.cutoff_hz))
            return
        if self.kind == "redundant":
            if self.output not in _PARTNER or tuple(self.inputs) != (_PARTNER.get(self.output),):
                raise ConfigurationError(
                    "output, inputs: a redundant residual compares a primary gyro with its twin "
                    f"({', '.join(f'{a} with ({b!r},)' for a, b in _PARTNER.items())}), got "
                    f"{self.output!r} with {tuple(self.inputs)}"
                )
            self._without_lookahead("a redundant residual", 0)
            return
        if self.kind == "velocity":
            if self.output not in VELOCITY_AXES:
                raise ConfigurationError(
                    f"output: a velocity residual names its axis ('u', 'v' or 'w'), got {self.output!r}"
                )
            if tuple(self.inputs) not in (VELOCITY_AXES[self.output], VELOCITY_AXES_GYRO[self.output]):
                raise ConfigurationError(
                    f"inputs: the {self.output} force equation reads {VELOCITY_AXES[self.output]} (or "
                    f"with the gyros, {VELOCITY_AXES_GYRO[self.output]}), got {tuple(self.inputs)}"
                )
            object.__setattr__(self, "inputs", tuple(self.inputs))
            object.__setattr__(self, "d", as_int("d", self.d, minimum=0))
            object.__setattr__(self, "r", self.d)
            object.__setattr__(self, "cutoff_hz", as_positive_float("cutoff_hz", self.cutoff_hz))
            _check_lags(self.r, self.d)
            return
        if self.output in _DERIVED:
            raise ConfigurationError(
                f"output: {self.output!r} is derived; a residual checks a measured sensor"
            )
        inputs = (self.inputs,) if isinstance(self.inputs, str) else tuple(self.inputs)
        if not inputs:
            raise ConfigurationError(f"inputs: the residual of {self.output!r} needs pseudo-inputs")
        if len(set(inputs)) != len(inputs):
            raise ConfigurationError(f"inputs: listed twice in {inputs}")
        if any(self.output in sources_of(name) for name in inputs):
            raise ConfigurationError(f"inputs: {inputs} read the pseudo-output {self.output!r} itself")
        if self.kind not in _KINDS:
            raise ConfigurationError(f"kind: expected one of {', '.join(_KINDS)}, got {self.kind!r}")
        object.__setattr__(self, "inputs", inputs)
        object.__setattr__(self, "d", as_int("d", self.d, minimum=0))
        object.__setattr__(self, "cutoff_hz", as_positive_float("cutoff_hz", self.cutoff_hz))
        _check_lags(self.r, self.d)
        if self.kind == "kinematic":
            if inputs != (f"{self.output}_kin",) or inputs[0] not in KINEMATIC_SENSORS:
                raise ConfigurationError(
                    f"inputs: a kinematic residual of {self.output!r} reads its kinematic pseudo-sensor "
                    f"only ({self.output}_kin), got {inputs}"
                )
            object.__setattr__(self, "r", self.d)  # the prefilter is symmetric
        else:
            object.__setattr__(self, "r", as_int("r", self.r, minimum=0))

    def _without_lookahead(self, what: str, r: int) -> None:
        """A residual known at its own row: ``d`` must be 0; store the inputs, ``d`` and ``r``."""
        if as_int("d", self.d, minimum=0) != 0:
            raise ConfigurationError(f"d: {what} has no look-ahead (d = 0), got {self.d}")
        object.__setattr__(self, "inputs", tuple(self.inputs))
        object.__setattr__(self, "d", 0)
        object.__setattr__(self, "r", r)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description (:meth:`from_dict` is its inverse)."""
        return {
            "output": self.output,
            "inputs": list(self.inputs),
            "r": self.r,
            "d": self.d,
            "kind": self.kind,
            "cutoff_hz": self.cutoff_hz,
            "integrator_s": self.integrator_s,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> ResidualSpec:
        """Inverse of :meth:`to_dict` (checked like the constructor)."""
        content = as_mapping("data", data, ("output", "inputs", "r", "d", "kind", "cutoff_hz"))
        inputs = content["inputs"]
        if not isinstance(inputs, list | tuple) or not all(isinstance(name, str) for name in inputs):
            raise ConfigurationError(f"inputs: expected a list of signal names, got {inputs!r}")
        return cls(
            content["output"],
            tuple(inputs),
            r=content["r"],
            d=content["d"],
            kind=content["kind"],
            cutoff_hz=content["cutoff_hz"],
            integrator_s=content.get("integrator_s"),
        )

    @property
    def name(self) -> str:
        """The residual's name: its pseudo-output (``"<axis>_dot"`` for a velocity residual,
        ``"gnss_<axis>"`` for a GNSS one, ``"<gyro>_dual"`` for a redundant pair)."""
        if self.kind == "velocity":
            return f"{self.output}_dot"
        if self.kind == "redundant":
            return f"{self.output}_dual"
        return f"gnss_{self.output}" if self.kind == "gnss" else self.output

    @property
    def reads(self) -> tuple[str, ...]:
        """Record columns and derived pseudo-sensors the residual needs."""
        return self.inputs if self.kind in ("velocity", "gnss") else (*self.inputs, self.output)

    @property
    def support(self) -> frozenset[str]:
        """The measured sensors this residual reads."""
        return frozenset(s for name in self.reads for s in sources_of(name))

    @property
    def latency(self) -> int:
        """Samples after ``k`` needed for the residual at ``k``: ``d`` (+1 for a forward difference or
        a velocity derivative; 0 for a GNSS residual, known at its delivery row)."""
        if self.kind == "gnss":
            return 0
        derived = any(name in _DERIVED for name in self.inputs) or self.kind == "velocity"
        return self.d + (1 if derived else 0)

    def prefilter(self, dt: float) -> np.ndarray:
        """The taps of :math:`F` (``kind="kinematic"``): ``2 d + 1`` taps, unit DC gain."""
        import scipy.signal

        taps = 2 * self.d + 1
        nyquist = 0.5 / as_positive_float("dt", dt)
        if taps == 1 or self.cutoff_hz >= nyquist:
            return np.ones(1) if taps == 1 else scipy.signal.unit_impulse(taps, "mid")
        return scipy.signal.firwin(taps, self.cutoff_hz, fs=2.0 * nyquist)


#: The default bank (module notes): p, q, r against the attitude kinematics and the three body-axis force
#: equations with the rate gyros in their rotation terms, all exact (nothing identified); no look-ahead
#: (d = 0: each residual is known one row after its sample) and a leaky integrator before the whitener
#: where it whitens best (the residuals are differences of noisy readings).
DEFAULT_BANK: tuple[ResidualSpec, ...] = (
    *(ResidualSpec(a, (f"{a}_kin",), d=0, kind="kinematic", integrator_s="auto") for a in "pqr"),
    *(ResidualSpec(a, VELOCITY_AXES_GYRO[a], d=0, kind="velocity", integrator_s="auto") for a in "uvw"),
)
#: The default bank plus the three GNSS-velocity residuals (heading frame) for records with a receiver.
GNSS_BANK: tuple[ResidualSpec, ...] = (
    *DEFAULT_BANK,
    *(ResidualSpec(axis, GNSS_AXES[axis], r=50, d=0, kind="gnss", integrator_s="auto") for axis in "xyz"),
)
#: A primary rate gyro against its redundant twin (records with ``p_2 q_2 r_2``): white gyro noise only.
DUAL_GYRO_RESIDUALS: tuple[ResidualSpec, ...] = tuple(
    ResidualSpec(a, (twin,), d=0, kind="redundant", integrator_s="auto") for a, twin in _PARTNER.items()
)
#: The default bank with the redundant-gyro pairs.
DUAL_GYRO_BANK: tuple[ResidualSpec, ...] = (*DEFAULT_BANK, *DUAL_GYRO_RESIDUALS)
#: The GNSS bank with the redundant-gyro pairs.
GNSS_DUAL_GYRO_BANK: tuple[ResidualSpec, ...] = (*GNSS_BANK, *DUAL_GYRO_RESIDUALS)
#: The bank of the first isolation monitor (issue 7): the force equations with the attitude's kinematic
#: rates and 51-tap zero-phase low-pass filters (0.25 s of look-ahead).
LOWPASS_BANK: tuple[ResidualSpec, ...] = (
    ResidualSpec("p", ("p_kin",), d=25, kind="kinematic"),
    ResidualSpec("q", ("q_kin",), d=25, kind="kinematic"),
    ResidualSpec("r", ("r_kin",), d=25, kind="kinematic"),
    ResidualSpec("u", VELOCITY_AXES["u"], d=25, kind="velocity"),
    ResidualSpec("v", VELOCITY_AXES["v"], d=25, kind="velocity"),
    ResidualSpec("w", VELOCITY_AXES["w"], d=25, kind="velocity"),
)
#: Air-angle residuals from the force equations identified as FIR transmissibilities (not in the default
#: bank: their model error grows in large manoeuvres, see docs/isolation.md).
AIR_ANGLE_FIR: tuple[ResidualSpec, ...] = (
    ResidualSpec("beta", (*KINEMATIC_SENSORS, "ay", "phi", "theta", "vt_kt"), r=300, d=25),
    ResidualSpec("alpha", (*KINEMATIC_SENSORS, "az", "ax", "phi", "theta", "vt_kt", "h_rate"), r=50, d=25),
)


def _model_from_dict(spec: ResidualSpec, content: Any) -> Transmissibility | None:
    """A bank's FIR model from :meth:`Transmissibility.to_dict` (``None`` for exact residuals)."""
    if spec.kind != "fir":
        if content is not None:
            raise ConfigurationError(f"models: the {spec.kind} residual {spec.name!r} has no model")
        return None
    if not isinstance(content, Mapping):
        raise ConfigurationError(f"models: the FIR residual {spec.name!r} needs its fitted model")
    try:
        model = Transmissibility.from_dict(content)
    except ConfigurationError as exc:
        raise ConfigurationError(f"models: the model of {spec.name!r} is corrupt ({exc})") from None
    if model.input_names != list(spec.inputs) or model.output_names != [spec.output]:
        raise ConfigurationError(
            f"models: the model of {spec.name!r} maps {model.input_names} -> {model.output_names}, "
            f"the spec {list(spec.inputs)} -> {[spec.output]}"
        )
    if (model.r, model.d) != (spec.r, spec.d):
        raise ConfigurationError(f"models: the model of {spec.name!r} has other lags than its spec")
    return model


def _velocity_common(columns: Mapping[str, np.ndarray]) -> dict[str, Any]:
    """What the three force equations of one record share: air-data velocity, attitude directions."""
    radians = np.pi / 180.0
    speed = columns["vt_kt"] * _KT_TO_FPS
    alpha = columns["alpha"] * radians
    beta = columns["beta"] * radians
    velocity = {
        "u": speed * np.cos(alpha) * np.cos(beta),
        "v": speed * np.sin(beta),
        "w": speed * np.sin(alpha) * np.cos(beta),
    }

    def midpoint(x: np.ndarray) -> np.ndarray:
        return 0.5 * (x[:-1] + x[1:])

    mids = tuple(midpoint(velocity[axis]) for axis in "uvw")
    theta, phi = (midpoint(columns[name] * radians) for name in ("theta", "phi"))
    psi = midpoint(np.unwrap(columns["psi"], period=360.0) * radians)
    st, ct, sp, cp, ss, cs = np.sin(theta), np.cos(theta), np.sin(phi), np.cos(phi), np.sin(psi), np.cos(psi)
    down = (-st, sp * ct, cp * ct)  # e_D in body axes: the gravity direction
    north = (ct * cs, sp * st * cs - cp * ss, cp * st * cs + sp * ss)  # e_N in body axes
    return {"velocity": velocity, "mids": mids, "down": down, "north": north, "rows": speed.shape[0]}


def _velocity_terms(
    spec: ResidualSpec, columns: Mapping[str, np.ndarray], dt: float, cache: dict | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The force-equation defect of one body axis without gravity and Coriolis, and their regressors.

    Returns ``(defect, regressors)``, lengths ``N - 1`` and ``(N - 1, 3)``: for the ``v`` axis the defect
    is :math:`\\dot v - (a_y + p w - r u)`, which equals ``regressors @ [g, cos(lat), sin(lat)]``: the
    gravity direction on the axis (:math:`\\cos\\theta\\sin\\phi`) times the local gravity, and the
    Coriolis acceleration :math:`-2\\Omega_e \\times V` of the Earth's rotation (north and down parts of
    :math:`\\Omega_e`, ~0.02 ft/s^2 at 100 kt). The derivative is the forward difference
    ``(x[k+1] - x[k]) / dt`` with velocities, angles and specific forces at the midpoint and the gyros
    at row ``k`` (exact to ~1e-3 ft/s^2 for JSBSim's integration). ``cache``: shared by the three axes
    of the same columns.
    """
    radians = np.pi / 180.0
    if cache is not None and "velocity_common" in cache:
        common = cache["velocity_common"]
    else:
        common = _velocity_common(columns)
        if cache is not None:
            cache["velocity_common"] = common
    velocity, down, north = common["velocity"], common["down"], common["north"]
    u, v, w = common["mids"]

    def midpoint(x: np.ndarray) -> np.ndarray:
        return 0.5 * (x[:-1] + x[1:])

    def cross(e: tuple[np.ndarray, ...], index: int) -> np.ndarray:
        return (e[1] * w - e[2] * v, e[2] * u - e[0] * w, e[0] * v - e[1] * u)[index]

    axis = spec.output
    index = "uvw".index(axis)
    # the body rates from the attitude (a gyro fault then moves its kinematic residual only) or from the
    # gyros (VELOCITY_AXES_GYRO: a gyro fault moves the force equations too); a rate the axis does not use
    # is zero
    zero = np.zeros(common["rows"] - 1)
    p, q, r = (
        columns[name][:-1] * radians
        if name in spec.inputs
        else columns[f"{name}_kin"][:-1] * radians
        if f"{name}_kin" in spec.inputs
        else zero
        for name in "pqr"
    )
    force = midpoint(columns[("ax", "ay", "az")[index]])
    rotation = (r * v - q * w, p * w - r * u, q * u - p * v)[index]
    defect = np.diff(velocity[axis]) / dt - (force + rotation)
    spin = _EARTH_RATE_RAD_S
    regressors = np.column_stack(
        (down[index], -2.0 * spin * cross(north, index), 2.0 * spin * cross(down, index))
    )
    return defect, regressors


def _velocity_residual(
    spec: ResidualSpec,
    columns: Mapping[str, np.ndarray],
    dt: float,
    parameters: np.ndarray,
    cache: dict | None = None,
) -> np.ndarray:
    """:math:`F(q)` of the force-equation defect of one body axis (``kind="velocity"``), ft/s^2."""
    n = columns[spec.inputs[0]].shape[0]
    out = np.full(n, np.nan)
    taps = spec.prefilter(dt)
    if n < taps.size + 2:
        return out
    defect, regressors = _velocity_terms(spec, columns, dt, cache)
    d = spec.d
    out[d : n - 1 - d] = np.convolve(defect - regressors @ parameters, taps, mode="valid")
    return out


def _fit_force_parameters(
    specs: Sequence[ResidualSpec], blocks: Sequence[Mapping[str, np.ndarray]], dt: float
) -> np.ndarray:
    """Local gravity and the Coriolis coefficients (cos, sin of the latitude) by least squares.

    Every velocity axis' low-passed defect is regressed on its low-passed regressors (each segment's
    mean removed: accelerometer biases), pooled over axes and records (calm-air records: gusts move the
    air-relative velocity). JSBSim's gravity at 8000 ft differs from the standard 32.174 ft/s^2 by
    ~0.4 % (latitude, altitude), which alone leaves ~0.03 ft/s^2 in a 17-deg dive.
    """
    xs: list[np.ndarray] = []
    ys: list[np.ndarray] = []
    for block in blocks:
        for spec in specs:
            defect, regressors = _velocity_terms(spec, block, dt)
            taps = spec.prefilter(dt)
            y = np.convolve(defect, taps, mode="valid")
            x = np.column_stack([np.convolve(regressors[:, i], taps, mode="valid") for i in range(3)])
            ys.append(y - y.mean())
            xs.append(x - x.mean(axis=0))
    x = np.vstack(xs)
    y = np.concatenate(ys)
    solution, *_ = np.linalg.lstsq(x, y, rcond=None)
    return solution


class ResidualBank:
    """A bank of structured transmissibility residuals over a record's sensors.

    Parameters
    ----------
    specs : sequence of ResidualSpec
        The residuals (default :data:`DEFAULT_BANK`).
    detrend : {"mean", None}
        Passed to every :class:`aerofdi.Transmissibility` (``"mean"``: an intercept, for pseudo-outputs
        such as ``alpha`` whose trim value the FIR's DC gain need not explain).
    regularization : {None, "ridge", "tc"}
        Passed to every :class:`aerofdi.Transmissibility`.

    Attributes
    ----------
    patterns : dict
        Learned fault patterns (:func:`aerofdi.monitoring.patterns.learn_patterns`): sensor -> {fired set:
        count}. A sensor with
        learned patterns is a candidate for a fired set that occurred in at least ``min_share`` (5 %) of
        its reference faults; a sensor without, when its structural signature equals the fired set.
        :meth:`decide` names the best candidate if it explains the set ``min_ratio`` (5) times better than
        the runner-up.
    models : list of Transmissibility or None
        After :meth:`fit`, one per residual (``models[i]`` predicts ``specs[i].output``; ``None`` for a
        kinematic residual, which has nothing to identify).
    dt : float or None
        Sample step of the training records.
    force_parameters : ndarray, shape (3,)
        Local gravity (ft/s^2) and the Coriolis coefficients (cos, sin of the latitude) of the force
        equations: identified by :meth:`fit` when the bank has velocity residuals (train it on calm-air
        flights), default ``[32.174, 0, 0]``.
    """

    def __init__(
        self,
        specs: Sequence[ResidualSpec] = DEFAULT_BANK,
        *,
        detrend: str | None = "mean",
        regularization: str | None = None,
    ) -> None:
        specs = tuple(specs)
        if not specs:
            raise ConfigurationError("specs: a bank needs at least one residual")
        for spec in specs:
            if not isinstance(spec, ResidualSpec):
                raise ConfigurationError(f"specs: expected ResidualSpec objects, got {type(spec).__name__}")
        outputs = [spec.name for spec in specs]
        if len(set(outputs)) != len(outputs):
            raise ConfigurationError(f"specs: two residuals predict the same sensor ({outputs})")
        self.specs = specs
        self.detrend = detrend
        self.regularization = regularization
        self.patterns: dict[str, dict[frozenset[int], int]] = {}
        self.min_share = 0.05
        self.min_ratio = 5.0
        self.models: list[Transmissibility | None] = []
        self.dt: float | None = None
        self.force_parameters = np.array([_GRAVITY_FPS2, 0.0, 0.0])
        self.gnss_parameters = np.array([_GRAVITY_FPS2, 0.0, 0.0])
        self.gnss_stride: int | None = None

    # -- structure -----------------------------------------------------------------------------------
    @property
    def names(self) -> list[str]:
        """Residual names (their pseudo-outputs; ``"<axis>_dot"`` for velocity residuals)."""
        return [spec.name for spec in self.specs]

    @property
    def strides(self) -> tuple[int, ...]:
        """Rows per sample of each residual (a GNSS residual: the receiver's fix spacing, known once
        fitted; 1 otherwise)."""
        return tuple((self.gnss_stride or 1) if spec.kind == "gnss" else 1 for spec in self.specs)

    @property
    def has_gnss(self) -> bool:
        """Whether some residual reads the GNSS receiver."""
        return any(spec.kind == "gnss" for spec in self.specs)

    @property
    def sensors(self) -> list[str]:
        """Every measured sensor some residual reads, in first-use order."""
        seen: list[str] = []
        for spec in self.specs:
            names = spec.reads if spec.kind in ("velocity", "gnss") else (spec.output, *spec.inputs)
            for sensor in (s for n in names for s in sources_of(n)):
                if sensor not in seen:
                    seen.append(sensor)
        return seen

    @property
    def columns(self) -> list[str]:
        """Record columns and derived pseudo-sensors the bank reads."""
        seen: list[str] = []
        for spec in self.specs:
            for name in spec.reads:
                if name not in seen:
                    seen.append(name)
        return seen

    @property
    def latency(self) -> int:
        """Samples after ``k`` needed before every residual at ``k`` exists."""
        return max(spec.latency for spec in self.specs)

    def signature_matrix(self) -> np.ndarray:
        """Boolean ``(residuals, sensors)``: entry ``(i, j)`` when residual ``i`` reads sensor ``j``."""
        sensors = self.sensors
        matrix = np.zeros((len(self.specs), len(sensors)), dtype=bool)
        for i, spec in enumerate(self.specs):
            for sensor in spec.support:
                matrix[i, sensors.index(sensor)] = True
        return matrix

    def signature_of(self, sensor: str) -> frozenset[int]:
        """Indices of the residuals a fault on ``sensor`` can move."""
        signatures = self.__dict__.get("_signatures")
        if signatures is None or signatures[0] is not self.specs:
            supports = [spec.support for spec in self.specs]
            table = {
                name: frozenset(i for i, support in enumerate(supports) if name in support)
                for name in self.sensors
            }
            signatures = (self.specs, table)
            self.__dict__["_signatures"] = signatures
        if sensor not in signatures[1]:
            raise UnknownSignalError(f"sensor: {sensor!r} is read by no residual of the bank")
        return signatures[1][sensor]

    def isolable_groups(self) -> dict[str, tuple[str, ...]]:
        """Per sensor, the sensors with its signature (itself alone when the bank isolates it)."""
        signatures = {sensor: self.signature_of(sensor) for sensor in self.sensors}
        return {
            sensor: tuple(other for other in self.sensors if signatures[other] == signature)
            for sensor, signature in signatures.items()
        }

    def candidates(self, fired: Any, among: Sequence[str] | None = None) -> tuple[str, ...]:
        """Sensors that explain the fired set (``among``: the fault hypotheses, default all).

        A sensor explains it when the set is one of its learned patterns (:attr:`patterns`, share at least
        :attr:`min_share`) or, without learned patterns, when it equals its structural signature.
        """
        indices = self._fired_indices(fired)
        pool = self.sensors if among is None else [str(s) for s in among]
        unknown = [s for s in pool if s not in self.sensors]
        if unknown:
            raise UnknownSignalError(f"among: {unknown} are read by no residual of the bank")

        shares = {sensor: self.likelihood(sensor, indices) for sensor in pool}
        ranked = sorted((s for s in pool if shares[s] >= self.min_share), key=lambda s: -shares[s])
        return tuple(ranked)

    def likelihood(self, sensor: str, fired: Any) -> float:
        """How well a fault on ``sensor`` explains the fired set.

        With learned patterns: the share of its reference faults that fired exactly this set. Learned
        but never fired (its reference faults went undetected, e.g. an air angle in turbulence):
        :attr:`min_share` if the set lies within its structural signature — possible, not evidence.
        Not learned at all: 1 if the set is its structural signature, else 0.
        """
        indices = self._fired_indices(fired)
        learned = self.patterns.get(sensor)
        if learned:
            return learned.get(indices, 0) / sum(learned.values())
        if learned is not None and sensor in self.patterns:
            return self.min_share if indices and indices <= self.signature_of(sensor) else 0.0
        return 1.0 if self.signature_of(sensor) == indices else 0.0

    def decide(self, fired: Any, among: Sequence[str] | None = None) -> str:
        """The faulty sensor named by a fired set, or :data:`UNDETERMINED`.

        The best-explaining candidate is named when its likelihood (:meth:`likelihood`) is at least
        :attr:`min_ratio` times that of every other candidate (equal priors: a posterior of at least
        ``min_ratio / (min_ratio + 1)`` against the runner-up); otherwise the set is undetermined.
        """
        names = self.candidates(fired, among)
        if not names:
            return UNDETERMINED
        if len(names) == 1:
            return names[0]
        best, second = (self.likelihood(n, fired) for n in names[:2])
        return names[0] if best >= self.min_ratio * second else UNDETERMINED

    def _fired_indices(self, fired: Any) -> frozenset[int]:
        if isinstance(fired, np.ndarray) and fired.dtype == bool:
            if fired.shape != (len(self.specs),):
                raise ShapeError(f"fired: expected {len(self.specs)} flags, got shape {fired.shape}")
            return frozenset(int(i) for i in np.flatnonzero(fired))
        indices = set()
        for item in fired:
            if isinstance(item, str):
                if item not in self.names:
                    raise UnknownSignalError(f"fired: no residual named {item!r} (have {self.names})")
                indices.add(self.names.index(item))
            else:
                indices.add(as_int("fired", item, 0, len(self.specs) - 1))
        return frozenset(indices)

    # -- data ----------------------------------------------------------------------------------------
    def signals(self, record: Any) -> dict[str, np.ndarray]:
        """The bank's columns of a record (derived pseudo-sensors computed once).

        Parameters
        ----------
        record : pandas.DataFrame or mapping
            Column ``t`` (uniform) and the measured sensors the bank reads.
        """
        t, dt = time_base(record, "record")
        derived = [name for name in self.columns if name in _DERIVED]
        out = {name: column(record, name, finite=False) for name in self.columns if name not in _DERIVED}
        if derived:
            out.update(derived_columns(record, derived, dt, method=DIFFERENCE_METHOD))
        if self.has_gnss:
            out["t"] = t
        return out

    def fit(self, records: Sequence[Any], *, skip_s: float = 25.0) -> ResidualBank:
        """Identify every residual's transmissibility by least squares (eq. 19) on healthy records.

        The records' samples after the first ``skip_s`` seconds are stacked (the few rows whose lag
        window spans two records are kept: ``r + d`` of tens of thousands per record).

        Parameters
        ----------
        records : sequence of records
            Healthy training flights (neither the threshold calibration flights nor the flights that
            count false alarms).
        skip_s : float
            Start-up seconds dropped from each record (paper 1: 25 s).
        """
        records = list(records)
        if not records:
            raise InsufficientDataError("records: no training records given")
        skip = as_positive_float("skip_s", skip_s, allow_zero=True)
        blocks = []
        dt = None
        for record in records:
            _, step = time_base(record, "record")
            if dt is not None and abs(step - dt) > 1e-9 * dt:
                raise InputValueError(f"records: sample steps differ ({dt:g} and {step:g} s)")
            dt = step
            first = round(skip / step)
            columns = self.signals(record)
            blocks.append({name: values[first:] for name, values in columns.items()})
        self.dt = dt
        velocity = [spec for spec in self.specs if spec.kind == "velocity"]
        if velocity:
            self.force_parameters = _fit_force_parameters(velocity, blocks, float(dt))
        if self.has_gnss:
            strides = set()
            span = max(spec.r for spec in self.specs if spec.kind == "gnss")
            for index, block in enumerate(blocks):
                delivered, fixes, stride = gnss_epochs(block["t"], block["gnss_t"], float(dt))
                lag = int(np.max(delivered - fixes))
                if stride + lag > span:
                    raise ConfigurationError(
                        f"records[{index}]: GNSS fixes every {stride} rows delivered {lag} rows late; the "
                        f"GNSS residuals' r = {span} rows must cover both"
                    )
                strides.add(stride)
            if len(strides) != 1:
                raise InputValueError(f"records: GNSS fix spacings differ ({sorted(strides)} rows)")
            self.gnss_stride = strides.pop()
            self.gnss_parameters = fit_gnss_parameters(blocks, float(dt))
        models: list[Transmissibility | None] = []
        for spec in self.specs:
            if spec.kind != "fir":
                models.append(None)
                continue
            u = np.vstack([np.column_stack([b[name] for name in spec.inputs]) for b in blocks])
            y = np.concatenate([b[spec.output] for b in blocks])[:, None]
            model = Transmissibility(spec.r, spec.d, regularization=self.regularization, detrend=self.detrend)
            model.fit(u, y, input_names=list(spec.inputs), output_names=[spec.output], dt=dt)
            models.append(model)
        self.models = models
        return self

    def _fitted(self) -> list[Transmissibility | None]:
        if not self.models or self.dt is None:
            raise ConfigurationError("bank: not fitted (call fit() first)")
        return self.models

    def residuals(self, record: Any, *, signals: Mapping[str, np.ndarray] | None = None) -> np.ndarray:
        """Every residual on a record: ``(N, residuals)``, NaN where a window is incomplete.

        Parameters
        ----------
        record : pandas.DataFrame or mapping
        signals : mapping, optional
            The output of :meth:`signals` for this record (saves recomputing the derived sensors).
        """
        self._fitted()
        columns = self.signals(record) if signals is None else signals
        cache: dict = {}
        return np.column_stack([self.residual(i, columns, cache=cache) for i in range(len(self.specs))])

    def residual(
        self,
        index: int,
        signals: Mapping[str, np.ndarray],
        rows: slice | None = None,
        *,
        cache: dict | None = None,
    ) -> np.ndarray:
        """One residual from precomputed signals (:meth:`signals`), optionally on a row range.

        ``kind="fir"``: eq. (21) of paper 1 with the identified FIR; ``kind="kinematic"``:
        :math:`F(q)(y_o - y_i)`; ``kind="redundant"``: :math:`y_o - y_i`. NaN in the first ``r`` and
        last ``d`` rows of the range. ``cache``: a dict
        shared by calls on the same ``signals`` (the three GNSS axes share their terms).
        """
        models = self._fitted()
        index = as_int("index", index, 0, len(self.specs) - 1)
        spec = self.specs[index]
        part = slice(None) if rows is None else rows
        if spec.kind == "velocity":
            columns = {name: np.asarray(signals[name], dtype=float)[part] for name in spec.inputs}
            return _velocity_residual(spec, columns, float(self.dt), self.force_parameters, cache)  # type: ignore[arg-type]
        if spec.kind == "gnss":
            columns = {name: np.asarray(signals[name], dtype=float)[part] for name in (*spec.inputs, "t")}
            return gnss_residual(spec.output, columns, float(self.dt), self.gnss_parameters, cache)  # type: ignore[arg-type]
        y = np.asarray(signals[spec.output], dtype=float)[part]
        if spec.kind == "redundant":
            return y - np.asarray(signals[spec.inputs[0]], dtype=float)[part]
        if spec.kind == "kinematic":
            taps = spec.prefilter(float(self.dt))  # type: ignore[arg-type]
            difference = y - np.asarray(signals[spec.inputs[0]], dtype=float)[part]
            out = np.full(y.shape[0], np.nan)
            if y.shape[0] >= taps.size:
                out[spec.d : y.shape[0] - spec.d] = np.convolve(difference, taps, mode="valid")
            return out
        u = np.column_stack([np.asarray(signals[name], dtype=float)[part] for name in spec.inputs])
        return models[index].residual(u, y[:, None])[:, 0]  # type: ignore[union-attr]

    # -- persistence ---------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """Complete JSON-ready description: specs, fitted constants and models, learned patterns.

        The patterns are written per sensor as ``[{"fired": [residual names], "count": n}, ...]`` (a
        sensor learned with no detected reference fault keeps an empty list, which differs from an
        unlearned sensor: :meth:`likelihood`). :meth:`from_dict` rebuilds the same bank; every float
        round-trips exactly through ``json.dumps``/``json.loads``.
        """
        names = self.names
        return {
            "specs": [spec.to_dict() for spec in self.specs],
            "detrend": self.detrend,
            "regularization": self.regularization,
            "min_share": self.min_share,
            "min_ratio": self.min_ratio,
            "dt": self.dt,
            "force_parameters": [float(v) for v in self.force_parameters],
            "gnss_parameters": [float(v) for v in self.gnss_parameters],
            "gnss_stride": self.gnss_stride,
            "models": [None if model is None else model.to_dict() for model in self.models],
            "patterns": {
                sensor: [
                    {"fired": [names[i] for i in sorted(fired)], "count": int(count)}
                    for fired, count in counts.items()
                ]
                for sensor, counts in self.patterns.items()
            },
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> ResidualBank:
        """Inverse of :meth:`to_dict`.

        Raises
        ------
        InputValueError
            Not a bank description, or an inconsistent one (models for other residuals, patterns naming
            sensors or residuals the bank does not have); the message says which field.
        """
        content = as_mapping("data", data, ("specs", "force_parameters", "models", "patterns"))
        specs = content["specs"]
        if not isinstance(specs, list):
            raise ConfigurationError("specs: expected a list of residual descriptions")
        bank = cls(
            [ResidualSpec.from_dict(spec) for spec in specs],
            detrend=content.get("detrend", "mean"),
            regularization=content.get("regularization"),
        )
        bank.min_share = as_positive_float("min_share", content.get("min_share", bank.min_share))
        bank.min_ratio = as_positive_float("min_ratio", content.get("min_ratio", bank.min_ratio))
        dt = content.get("dt")
        bank.dt = None if dt is None else as_positive_float("dt", dt)
        force = as_float_array("force_parameters", content["force_parameters"], ndim=1)
        if force.shape != (3,):
            raise ShapeError(f"force_parameters: expected 3 values, got {force.size}")
        bank.force_parameters = force
        gnss = as_float_array(
            "gnss_parameters", content.get("gnss_parameters", [_GRAVITY_FPS2, 0, 0]), ndim=1
        )
        if gnss.shape != (3,):
            raise ShapeError(f"gnss_parameters: expected 3 values, got {gnss.size}")
        bank.gnss_parameters = gnss
        stride = content.get("gnss_stride")
        bank.gnss_stride = None if stride is None else as_int("gnss_stride", stride, minimum=1)
        if bank.has_gnss and bank.dt is not None and bank.gnss_stride is None:
            raise ConfigurationError("gnss_stride: a fitted bank with GNSS residuals needs the fix spacing")
        models = content["models"]
        if not isinstance(models, list) or (models and len(models) != len(bank.specs)):
            raise ShapeError(f"models: expected none or {len(bank.specs)} entries")
        bank.models = [_model_from_dict(spec, model) for spec, model in zip(bank.specs, models, strict=False)]
        if bank.models and bank.dt is None:
            raise ConfigurationError("dt: a fitted bank needs its sample step")
        patterns = content["patterns"]
        if not isinstance(patterns, Mapping):
            raise ConfigurationError("patterns: expected an object of sensor -> list of fired sets")
        learned: dict[str, dict[frozenset[int], int]] = {}
        for sensor, entries in patterns.items():
            if sensor not in bank.sensors:
                raise UnknownSignalError(f"patterns: {sensor!r} is read by no residual of the bank")
            if not isinstance(entries, list):
                raise ConfigurationError(f"patterns: the entry of {sensor!r} is not a list")
            counts: dict[frozenset[int], int] = {}
            for entry in entries:
                item = as_mapping(f"patterns.{sensor}", entry, ("fired", "count"))
                fired = bank._fired_indices(item["fired"])
                if fired in counts:
                    raise ConfigurationError(f"patterns: {sensor!r} lists the set {item['fired']} twice")
                counts[fired] = as_int("count", item["count"], minimum=1)
            learned[str(sensor)] = counts
        bank.patterns = learned
        return bank

    def describe(self) -> list[dict[str, Any]]:
        """JSON-ready description of every residual (inputs, support, lags, signature)."""
        groups = self.isolable_groups()
        return [
            {
                "residual": spec.name,
                "inputs": list(spec.inputs),
                "support": sorted(spec.support),
                "kind": spec.kind,
                "lags": [-spec.d, spec.r],
                "isolates": [s for s in spec.support if groups[s] == (s,) and self.signature_of(s) == {i}],
            }
            for i, spec in enumerate(self.specs)
        ]
