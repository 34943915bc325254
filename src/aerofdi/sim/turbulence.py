"""Atmospheric turbulence through JSBSim's own models (MIL-F-8785C / MIL-HDBK-1797 Dryden forms).

Levels follow MIL-F-8785C: the probability-of-exceedance curve sets the intensity at altitude (index 3:
10^-2 "light", 4: 10^-3 "moderate", 6: 10^-5 "severe"), and the wind speed at 20 ft (15, 30, 45 kt) sets
it below 1000 ft. JSBSim's turbulence draws from a generator seeded by the ``atmosphere/randomseed``
property; aerofdi derives that seed from the flight's seed, so a turbulent flight is reproducible bit for
bit and two seeds give two realizations.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from aerofdi.errors import ConfigurationError

if TYPE_CHECKING:
    from aerofdi.sim.aircraft import Aircraft

__all__ = ["TURBULENCE_LEVELS", "TURBULENCE_MODELS", "Turbulence"]

#: level -> (MIL-F-8785C probability-of-exceedance index, wind speed at 20 ft in kt)
TURBULENCE_LEVELS: dict[str, tuple[int, float] | None] = {
    "none": None,
    "light": (3, 15.0),
    "moderate": (4, 30.0),
    "severe": (6, 45.0),
}
#: JSBSim ``atmosphere/turb-type`` of each model.
TURBULENCE_MODELS = {"milspec": 3, "tustin": 4}
_KT_TO_FPS = 1852.0 / 3600.0 / 0.3048


@dataclass(frozen=True)
class Turbulence:
    """A turbulence setting.

    Parameters
    ----------
    level : str
        ``none``, ``light``, ``moderate`` or ``severe``.
    model : str
        ``milspec`` (JSBSim turb-type 3, default) or ``tustin`` (4).
    """

    level: str = "none"
    model: str = "milspec"

    def __post_init__(self) -> None:
        if self.level not in TURBULENCE_LEVELS:
            raise ConfigurationError(
                f"level: unknown turbulence level {self.level!r} "
                f"(expected one of: {', '.join(TURBULENCE_LEVELS)})"
            )
        if self.model not in TURBULENCE_MODELS:
            raise ConfigurationError(
                f"model: unknown turbulence model {self.model!r} "
                f"(expected one of: {', '.join(TURBULENCE_MODELS)})"
            )

    def configure(self, aircraft: Aircraft, seed: int) -> None:
        """Set JSBSim's turbulence properties (and its generator seed) on ``aircraft``."""
        setting = TURBULENCE_LEVELS[self.level]
        aircraft.fdm["atmosphere/randomseed"] = float(seed)
        if setting is None:
            aircraft.fdm["atmosphere/turb-type"] = 0
            return
        index, wind_kt = setting
        aircraft.fdm["atmosphere/turb-type"] = TURBULENCE_MODELS[self.model]
        aircraft.fdm["atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps"] = wind_kt * _KT_TO_FPS
        aircraft.fdm["atmosphere/turbulence/milspec/severity"] = index

    def to_dict(self) -> dict[str, Any]:
        """Plain-data description."""
        data: dict[str, Any] = {"level": self.level}
        setting = TURBULENCE_LEVELS[self.level]
        if setting is not None:
            data.update(
                model=self.model,
                jsbsim_turb_type=TURBULENCE_MODELS[self.model],
                probability_of_exceedance_index=setting[0],
                windspeed_at_20ft_kt=setting[1],
            )
        return data
