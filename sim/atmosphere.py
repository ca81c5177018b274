"""Thermospheric density models with solar-activity presets (SPEC.md §4).

Two models, one interface (:class:`Atmosphere`): ``density(altitude_m)`` takes altitudes
above the reference sphere in metres (any array shape, vectorised) and returns mass
density in kg/m³ of the same shape. ``name`` and ``activity`` say which model and which
solar-activity preset produced a number; every result of :mod:`sim.deorbit` carries both
(and :meth:`Atmosphere.describe` gives the full provenance: F10.7, 81-day F10.7, ap).

``"exponential"``
    The piecewise-exponential table of Vallado, *Fundamentals of Astrodynamics and
    Applications*, 4th ed. (2013), Table 8-4 ("Exponential Atmospheric Model"), built on
    CIRA-72: in the band starting at base altitude h0 (km), ρ = ρ0 exp(-(h - h0)/H) with
    the band's nominal density ρ0 and scale height H. Above 1000 km the last band
    continues. The table is one mean-activity profile. How activity applies to it: for
    ``activity="moderate"`` it is the table exactly (no pymsis needed); for ``"low"`` and
    ``"high"`` the table is multiplied, altitude by altitude, by the NRLMSIS 2.1 ratio
    ρ_MSIS(preset) / ρ_MSIS(moderate) — the table keeps its shape and gets the
    solar-cycle swing of the physical model.

``"msis"``
    NRLMSIS 2.1 through the ``pymsis`` package, run offline with explicit F10.7 (daily),
    81-day mean F10.7 and ap (all seven ap slots set to the preset's daily Ap), never the
    historical index files. For speed the model is evaluated once per preset on an
    altitude grid (0–2000 km every 2 km) as a *global mean*: at the March equinox
    (2020-03-20 12:00 UT), averaged over 12 longitudes (i.e. over local solar time, the
    diurnal bulge) and over 9 latitudes from -80° to 80° weighted by cos(latitude). Queries
    interpolate log-density linearly between grid points (exact for an exponential between
    nodes); above 2000 km the last grid interval's scale height continues.

Activity presets (:data:`ACTIVITY_PRESETS`): F10.7 = 81-day F10.7 = 70 / 150 / 250 sfu
(SPEC.md §4) with daily Ap = 4 / 15 / 45 for low / moderate / high *(assumed: quiet,
typical and disturbed geomagnetic conditions; the high value is the long-term Ap that
ECSS-E-ST-10-04C pairs with high solar activity)*. ``"moderate"`` is the default.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "ACTIVITY_PRESETS",
    "MODELS",
    "Atmosphere",
    "ExponentialAtmosphere",
    "MsisAtmosphere",
    "SolarActivity",
    "get_atmosphere",
]

#: Vallado (2013) Table 8-4, CIRA-72 based: (base altitude h0 km, nominal density ρ0 kg/m³,
#: scale height H km). Band i covers [h0_i, h0_{i+1}); the last band is open-ended.
VALLADO_TABLE_8_4: tuple[tuple[float, float, float], ...] = (
    (0.0, 1.225, 7.249),
    (25.0, 3.899e-2, 6.349),
    (30.0, 1.774e-2, 6.682),
    (40.0, 3.972e-3, 7.554),
    (50.0, 1.057e-3, 8.382),
    (60.0, 3.206e-4, 7.714),
    (70.0, 8.770e-5, 6.549),
    (80.0, 1.905e-5, 5.799),
    (90.0, 3.396e-6, 5.382),
    (100.0, 5.297e-7, 5.877),
    (110.0, 9.661e-8, 7.263),
    (120.0, 2.438e-8, 9.473),
    (130.0, 8.484e-9, 12.636),
    (140.0, 3.845e-9, 16.149),
    (150.0, 2.070e-9, 22.523),
    (180.0, 5.464e-10, 29.740),
    (200.0, 2.789e-10, 37.105),
    (250.0, 7.248e-11, 45.546),
    (300.0, 2.418e-11, 53.628),
    (350.0, 9.518e-12, 53.298),
    (400.0, 3.725e-12, 58.515),
    (450.0, 1.585e-12, 60.828),
    (500.0, 6.967e-13, 63.822),
    (600.0, 1.454e-13, 71.835),
    (700.0, 3.614e-14, 88.667),
    (800.0, 1.170e-14, 124.64),
    (900.0, 5.245e-15, 181.05),
    (1000.0, 3.019e-15, 268.00),
)

#: The models :func:`get_atmosphere` knows.
MODELS: tuple[str, ...] = ("exponential", "msis")


@dataclass(frozen=True, slots=True)
class SolarActivity:
    """Space-weather indices that drive NRLMSIS.

    Attributes:
        name: preset name (``"low"``, ``"moderate"``, ``"high"``) or a user label.
        f107_sfu: daily 10.7 cm solar radio flux of the previous day (sfu, 1e-22 W/m²/Hz).
        f107a_sfu: 81-day centred mean of F10.7 (sfu).
        ap: daily planetary geomagnetic index Ap (nT-equivalent, 0–400).
    """

    name: str
    f107_sfu: float
    f107a_sfu: float
    ap: float

    def __post_init__(self) -> None:
        for field, value, low, high in (
            ("f107_sfu", self.f107_sfu, 0.0, 1000.0),
            ("f107a_sfu", self.f107a_sfu, 0.0, 1000.0),
            ("ap", self.ap, 0.0, 400.0),
        ):
            if not (np.isfinite(value) and low <= value <= high):
                raise ValueError(
                    f"SolarActivity.{field} must be a finite number in [{low}, {high}], "
                    f"got {value!r}"
                )


#: Low / moderate / high presets (see the module docstring for the ap choice).
ACTIVITY_PRESETS: dict[str, SolarActivity] = {
    "low": SolarActivity("low", 70.0, 70.0, 4.0),
    "moderate": SolarActivity("moderate", 150.0, 150.0, 15.0),
    "high": SolarActivity("high", 250.0, 250.0, 45.0),
}


@runtime_checkable
class Atmosphere(Protocol):
    """A density model: ``density(altitude_m) -> kg/m³``, with its model and preset names."""

    name: str
    activity: str

    def density(self, altitude_m: ArrayLike) -> NDArray[np.float64]:
        """Mass density (kg/m³) at altitudes above the reference sphere (m), same shape."""
        ...

    def __hash__(self) -> int:
        """Hashable (by identity is fine): lifetime tables are cached per atmosphere."""
        ...

    def describe(self) -> dict[str, object]:
        """Provenance for results: model, preset and indices."""
        ...


def _altitudes_m(altitude_m: ArrayLike) -> NDArray[np.float64]:
    """Validated float array of altitudes (m): finite and ≥ 0."""
    h = np.asarray(altitude_m, dtype=np.float64)
    bad = ~np.isfinite(h) | (h < 0.0)
    if np.any(bad):
        first = float(h[bad].flat[0])
        raise ValueError(
            f"altitude_m must be finite and >= 0 m (above the reference sphere), got {first!r}"
        )
    return h


def _preset(activity: str) -> SolarActivity:
    try:
        return ACTIVITY_PRESETS[activity]
    except (KeyError, TypeError):
        raise ValueError(
            f"activity must be one of {sorted(ACTIVITY_PRESETS)}, got {activity!r}"
        ) from None


class ExponentialAtmosphere:
    """Vallado (2013) Table 8-4 piecewise-exponential density (CIRA-72 based).

    Args:
        activity: ``"moderate"`` (the table as published) or ``"low"`` / ``"high"`` (the
            table times the NRLMSIS 2.1 preset-to-moderate density ratio; needs pymsis).
    """

    name = "exponential"

    def __init__(self, activity: str = "moderate") -> None:
        self.solar = _preset(activity)
        self.activity = activity
        table = np.array(VALLADO_TABLE_8_4)
        self._h0_m = table[:, 0] * 1e3
        self._log_rho0 = np.log(table[:, 1])
        self._scale_m = table[:, 2] * 1e3
        self._log_ratio: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None
        if activity != "moderate":
            grid_m, log_rho = _msis_log_profile(self.solar)
            _, log_rho_mod = _msis_log_profile(ACTIVITY_PRESETS["moderate"])
            self._log_ratio = (grid_m, log_rho - log_rho_mod)

    def log_density(self, altitude_m: ArrayLike) -> NDArray[np.float64]:
        """Natural log of density (ln kg/m³), same shape as ``altitude_m``."""
        h = _altitudes_m(altitude_m)
        band = np.searchsorted(self._h0_m, h, side="right") - 1
        log_rho = self._log_rho0[band] - (h - self._h0_m[band]) / self._scale_m[band]
        if self._log_ratio is not None:
            grid_m, log_ratio = self._log_ratio
            log_rho = log_rho + np.interp(h, grid_m, log_ratio)
        return log_rho

    def density(self, altitude_m: ArrayLike) -> NDArray[np.float64]:
        """Mass density (kg/m³) at altitudes (m), vectorised, same shape."""
        return np.exp(self.log_density(altitude_m))

    def describe(self) -> dict[str, object]:
        source = "Vallado (2013) Table 8-4 (CIRA-72)"
        if self.activity != "moderate":
            source += " x NRLMSIS 2.1 ratio to moderate"
        return {
            "atmosphere": self.name,
            "activity": self.activity,
            "f107_sfu": self.solar.f107_sfu,
            "f107a_sfu": self.solar.f107a_sfu,
            "ap": self.solar.ap,
            "source": source,
        }

    def __repr__(self) -> str:
        return f"ExponentialAtmosphere(activity={self.activity!r})"


#: MSIS tabulation grid (m): 0–2000 km every 2 km.
MSIS_GRID_M: NDArray[np.float64] = np.arange(0.0, 2000e3 + 1.0, 2e3)
#: Date of the tabulated global mean (March equinox).
MSIS_DATE = "2020-03-20T12:00"
_MSIS_LONS_DEG = np.arange(0.0, 360.0, 30.0)
_MSIS_LATS_DEG = np.linspace(-80.0, 80.0, 9)


@functools.lru_cache(maxsize=16)
def _msis_log_profile(
    solar: SolarActivity, version: float = 2.1
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Global-mean NRLMSIS log-density (ln kg/m³) on :data:`MSIS_GRID_M`, computed once."""
    import pymsis

    out = pymsis.calculate(
        np.datetime64(MSIS_DATE),
        _MSIS_LONS_DEG,
        _MSIS_LATS_DEG,
        MSIS_GRID_M / 1e3,
        solar.f107_sfu,
        solar.f107a_sfu,
        [[solar.ap] * 7],
        version=version,
    )
    rho = out[0, :, :, :, pymsis.Variable.MASS_DENSITY]  # (lon, lat, alt)
    weights = np.cos(np.radians(_MSIS_LATS_DEG))
    mean = np.einsum("ijk,j->k", rho, weights) / (weights.sum() * rho.shape[0])
    if not np.all(np.isfinite(mean) & (mean > 0.0)):
        raise RuntimeError(f"NRLMSIS returned a non-positive or NaN density for {solar}")
    log_rho = np.log(mean)
    log_rho.setflags(write=False)
    return MSIS_GRID_M, log_rho


class MsisAtmosphere:
    """NRLMSIS global-mean density, tabulated once on an altitude grid (module docstring).

    Args:
        activity: a preset name or an explicit :class:`SolarActivity`.
        version: NRLMSIS version passed to pymsis (2.1 default; 2.0 or 0 for MSISE-00).
    """

    name = "msis"

    def __init__(self, activity: str | SolarActivity = "moderate", version: float = 2.1) -> None:
        self.solar = activity if isinstance(activity, SolarActivity) else _preset(activity)
        self.activity = self.solar.name
        self.version = version
        self._grid_m, self._log_rho = _msis_log_profile(self.solar, version)
        top = self._log_rho[-2:]
        self._top_slope = (top[1] - top[0]) / (self._grid_m[-1] - self._grid_m[-2])

    def log_density(self, altitude_m: ArrayLike) -> NDArray[np.float64]:
        """Natural log of density (ln kg/m³), same shape as ``altitude_m``."""
        h = _altitudes_m(altitude_m)
        log_rho = np.interp(h, self._grid_m, self._log_rho)
        above = h > self._grid_m[-1]
        if np.any(above):
            log_rho = np.where(
                above, self._log_rho[-1] + self._top_slope * (h - self._grid_m[-1]), log_rho
            )
        return log_rho

    def density(self, altitude_m: ArrayLike) -> NDArray[np.float64]:
        """Mass density (kg/m³) at altitudes (m), vectorised, same shape."""
        return np.exp(self.log_density(altitude_m))

    def describe(self) -> dict[str, object]:
        return {
            "atmosphere": self.name,
            "activity": self.activity,
            "f107_sfu": self.solar.f107_sfu,
            "f107a_sfu": self.solar.f107a_sfu,
            "ap": self.solar.ap,
            "source": f"NRLMSIS {self.version} (pymsis), global mean at {MSIS_DATE} UT, "
            "log-interpolated 2 km grid",
        }

    def __repr__(self) -> str:
        return f"MsisAtmosphere(activity={self.activity!r}, version={self.version})"


@functools.lru_cache(maxsize=16)
def get_atmosphere(
    model: str = "exponential", activity: str = "moderate"
) -> ExponentialAtmosphere | MsisAtmosphere:
    """The density model ``model`` (``"exponential"`` or ``"msis"``) at preset ``activity``.

    Instances are cached and immutable in use, so repeated calls are free and callers can
    share them. Raises ``ValueError`` naming the bad field for an unknown model or preset.
    """
    if model == "exponential":
        return ExponentialAtmosphere(activity)
    if model == "msis":
        return MsisAtmosphere(activity)
    raise ValueError(f"model must be one of {list(MODELS)}, got {model!r}")
