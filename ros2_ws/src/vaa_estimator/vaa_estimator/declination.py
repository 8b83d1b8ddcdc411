"""Magnetic declination from the World Magnetic Model (pygeomag, the NOAA/BGS WMM).

The estimator refers the magnetometer heading to true north with
``mag_declination`` (rad, east of north positive; docs/FRAMES.md), the same
convention as PX4 EKF2 and ArduPilot, whose yaw is true-north. Outdoors the
declination at the flight's position is taken from the WMM epoch that covers
the flight's date (2010, 2015, 2020, 2025); a date outside every epoch uses
the nearest one (the secular variation is about 0.1 deg a year, so a few years
outside cost well under a degree).
"""

from __future__ import annotations

import functools
import math

#: WMM coefficient files shipped with pygeomag, by the first year they cover.
_EPOCHS: tuple[tuple[float, str], ...] = (
    (2010.0, 'wmm/WMM_2010.COF'),
    (2015.0, 'wmm/WMM_2015v2.COF'),
    (2020.0, 'wmm/WMM_2020.COF'),
    (2025.0, 'wmm/WMM_2025.COF'),
)


#: The decimal year taken for a log without a date (the current WMM epoch's first year).
UNDATED_YEAR = 2025.0


class DeclinationError(ValueError):
    """The position or date is not usable (not finite, outside the globe)."""


@functools.lru_cache(maxsize=4)
def _model(path: str):   # noqa: ANN202 (pygeomag's class)
    from pygeomag import GeoMag
    return GeoMag(coefficients_file=path)


def declination_rad(lat_deg: float, lon_deg: float, alt_m: float, year: float) -> float:
    """Declination [rad, east positive] at a WGS84 position and decimal year.

    ``alt_m`` is the height above the ellipsoid (the WMM takes kilometres;
    metres of difference do not matter).
    """
    if not all(math.isfinite(v) for v in (lat_deg, lon_deg, alt_m, year)):
        raise DeclinationError(f'position or date not finite: {lat_deg}, {lon_deg}, {alt_m}, '
                               f'{year}')
    if not (-90.0 <= lat_deg <= 90.0 and -180.0 <= lon_deg <= 360.0):
        raise DeclinationError(f'latitude {lat_deg} / longitude {lon_deg} outside the globe')
    result = _model(_epoch_file(year)).calculate(
        glat=lat_deg, glon=lon_deg, alt=alt_m / 1000.0, time=_clamped(year),
        allow_date_outside_lifespan=True)
    return math.radians(result.d)


def _epoch_file(year: float) -> str:
    path = _EPOCHS[0][1]
    for start, name in _EPOCHS:
        if year >= start:
            path = name
    return path


def _clamped(year: float) -> float:
    return min(max(year, _EPOCHS[0][0]), _EPOCHS[-1][0] + 5.0 - 1e-6)


def field_ned_tesla(lat_deg: float, lon_deg: float, alt_m: float, year: float
                    ) -> tuple[float, float, float]:
    """The earth's magnetic field [T, north, east, down] of the WMM at a position and year."""
    declination_rad(lat_deg, lon_deg, alt_m, year)            # the same checks
    result = _model(_epoch_file(year)).calculate(
        glat=lat_deg, glon=lon_deg, alt=alt_m / 1000.0, time=_clamped(year),
        allow_date_outside_lifespan=True)
    return (result.x * 1e-9, result.y * 1e-9, result.z * 1e-9)


def flight_year(utc_start_s: str | float | None) -> float:
    """The decimal year of a flight from its UTC start [s since the Unix epoch], text or number.

    ``UNDATED_YEAR`` when there is none (a log without GNSS time): the replay and the
    baselines then agree on one declination.
    """
    try:
        unix = float(utc_start_s) if utc_start_s is not None else math.nan
    except ValueError:
        unix = math.nan
    return decimal_year(unix) if math.isfinite(unix) and unix > 0.0 else UNDATED_YEAR


def decimal_year(unix_time_s: float) -> float:
    """The decimal year of a Unix time (UTC), as the WMM takes it."""
    import datetime
    t = datetime.datetime.fromtimestamp(unix_time_s, tz=datetime.UTC)
    start = datetime.datetime(t.year, 1, 1, tzinfo=datetime.UTC)
    end = datetime.datetime(t.year + 1, 1, 1, tzinfo=datetime.UTC)
    return t.year + (t - start).total_seconds() / (end - start).total_seconds()
