"""The thermospheric density models, for the deorbit analyses: defined in
``sim.atmosphere`` (shared with the plant's tether drag, ``sim.physics.compile``)."""

from sim.atmosphere import (
    ACTIVITY_PRESETS,
    MODELS,
    MSIS_DATE,
    VALLADO_TABLE_8_4,
    Atmosphere,
    ExponentialAtmosphere,
    MsisAtmosphere,
    SolarActivity,
    get_atmosphere,
)

__all__ = [
    "ACTIVITY_PRESETS",
    "MODELS",
    "MSIS_DATE",
    "VALLADO_TABLE_8_4",
    "Atmosphere",
    "ExponentialAtmosphere",
    "MsisAtmosphere",
    "SolarActivity",
    "get_atmosphere",
]
