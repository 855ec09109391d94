"""Constants and units shared by the whole library: the sensors a vehicle records and their
units, speed conversions, and the wavenumber band in which profiles are compared.

Every module that needs one of these imports it from here, so each is defined once.
"""

from __future__ import annotations

SENSORS: tuple[str, ...] = ("a1", "a2", "deflection")
"""What a quarter-car records: body (sprung-mass) acceleration, wheel (unsprung-mass)
acceleration and suspension travel (body minus wheel)."""

SENSOR_UNITS: dict[str, str] = {"a1": "m/s^2", "a2": "m/s^2", "deflection": "m"}
"""SI unit of each sensor's signal."""

KMH: float = 1.0 / 3.6
"""One km/h in m/s."""

BAND: tuple[float, float] = (0.05, 1.0)
"""Wavenumber band, cycles/m (wavelengths 1 to 20 m), in which estimated and true profiles
are compared and in which a profile's Gd(n0) is fitted by default."""

NOISE_BAND_NYQUIST: tuple[float, float] = (0.5, 0.95)
"""Band, as fractions of the Nyquist frequency, where a recording's spectrum is read as the
sensor's noise floor (above any response to the road)."""

ROAD_BAND: tuple[float, float] = (0.02, 1.0)
"""Wavenumber band, cycles/m (wavelengths 1 to 50 m), to which a road estimated from a
drive is confined before its IRI: below it a car's pitch and roll in braking and turning and
a tilted phone's share of the car's own acceleration; above it what the logger records of the
engine and the holder, and what a logger at 50 Hz no longer holds at survey speeds."""
