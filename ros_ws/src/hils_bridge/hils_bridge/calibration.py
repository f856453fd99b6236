"""Channel calibration of the rig I/O: engineering units (SI) <-> converter units (V or counts).

Each channel is linear with a limited range, as a D/A or A/D converter is::

    c = clip(gain * e + offset, min, max)          (rounded to an integer for unit "counts")
    e = (c - offset) / gain

A value that has to be clipped is *over range*: the caller is told (a status flag), never
silently lied to.  The calibration comes from a YAML file (``config/calibration.yaml`` is the
thesis Sec. 6.2 rig: +/-10 V, 50 mm LVDT, 25 kN load cell, 6 A amplifier)::

    version: 1
    channels:
      displacement_demand: {gain: 200.0, offset: 0.0, min: -10.0, max: 10.0, unit: V}
      ...

with the five channels ``displacement_demand`` and ``current_demand`` (out to the rig) and
``displacement``, ``force`` and ``current`` (measured, in).
"""

from __future__ import annotations

import math
import pathlib
from dataclasses import dataclass

import numpy as np
import yaml

DEMAND_CHANNELS = ("displacement_demand", "current_demand")
MEASURED_CHANNELS = ("displacement", "force", "current")
CHANNELS = DEMAND_CHANNELS + MEASURED_CHANNELS
UNITS = ("V", "counts")
SOURCE_FILE = pathlib.Path(__file__).resolve().parent.parent / "config" / "calibration.yaml"


class CalibrationError(ValueError):
    """A calibration file that cannot be used, with the reason."""


@dataclass(frozen=True)
class Channel:
    """One converter channel: ``gain`` [channel unit per SI unit], ``offset``, range, unit."""

    name: str
    gain: float
    offset: float
    min: float
    max: float
    unit: str = "V"

    def to_channel(self, value: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """SI value -> channel value, and whether it was over range (clipped)."""
        raw = self.gain * np.asarray(value, dtype=float) + self.offset
        if self.unit == "counts":
            raw = np.round(raw)
        clipped = np.minimum(np.maximum(raw, self.min), self.max)
        return clipped, clipped != raw

    def to_si(self, raw: np.ndarray) -> np.ndarray:
        """Channel value -> SI value."""
        return (np.asarray(raw, dtype=float) - self.offset) / self.gain

    def si_range(self) -> tuple[float, float]:
        """The SI values the channel can represent."""
        lo, hi = sorted((self.to_si(self.min), self.to_si(self.max)))
        return float(lo), float(hi)


@dataclass(frozen=True)
class Calibration:
    channels: dict[str, Channel]
    source: str = "default"

    def __getitem__(self, name: str) -> Channel:
        return self.channels[name]


def load_calibration(path: str | pathlib.Path | None = None) -> Calibration:
    """Read and validate a calibration file (``None`` or "" -> the shipped default)."""
    path = pathlib.Path(path) if path else default_file()
    try:
        doc = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise CalibrationError(f"calibration file '{path}' cannot be read: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise CalibrationError(f"calibration file '{path}': not valid YAML: {exc}") from None
    if not isinstance(doc, dict) or doc.get("version") != 1 or not isinstance(doc.get("channels"), dict):
        raise CalibrationError(f"calibration file '{path}': needs 'version: 1' and a 'channels:' mapping")
    given = doc["channels"]
    missing = [c for c in CHANNELS if c not in given]
    unknown = sorted(str(c) for c in set(given) - set(CHANNELS))
    if missing or unknown:
        raise CalibrationError(f"calibration file '{path}': channels must be exactly {', '.join(CHANNELS)}"
                               + (f"; missing {', '.join(missing)}" if missing else "")
                               + (f"; unknown {', '.join(unknown)}" if unknown else ""))
    return Calibration({name: _channel(name, given[name], path) for name in CHANNELS}, str(path))


def default_file() -> pathlib.Path:
    """The shipped calibration: the installed share directory, else the source tree."""
    try:
        from ament_index_python.packages import get_package_share_directory

        installed = pathlib.Path(get_package_share_directory("hils_bridge")) / "config" / "calibration.yaml"
        if installed.is_file():
            return installed
    except Exception:  # not installed (source-tree use)
        pass
    return SOURCE_FILE


def _channel(name: str, spec, path) -> Channel:
    where = f"calibration file '{path}': channel '{name}'"
    keys = {"gain", "offset", "min", "max", "unit"}
    if not isinstance(spec, dict) or not {"gain", "min", "max"} <= set(spec) or set(spec) - keys:
        raise CalibrationError(f"{where}: needs gain, min, max (offset, unit optional); allowed keys: "
                               f"{', '.join(sorted(keys))}")
    values = {}
    for key in ("gain", "offset", "min", "max"):
        v = spec.get(key, 0.0)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise CalibrationError(f"{where}: {key} = {v!r} is invalid; allowed: a finite number")
        values[key] = float(v)
    unit = spec.get("unit", "V")
    if unit not in UNITS:
        raise CalibrationError(f"{where}: unit = {unit!r} is invalid; allowed: {', '.join(UNITS)}")
    if values["gain"] == 0.0:
        raise CalibrationError(f"{where}: gain must not be 0")
    if not values["min"] < values["max"]:
        raise CalibrationError(f"{where}: min ({values['min']}) must be below max ({values['max']})")
    if not values["min"] <= values["offset"] <= values["max"]:
        raise CalibrationError(f"{where}: offset {values['offset']} (the channel value of 0) lies outside "
                               f"[{values['min']}, {values['max']}]")
    return Channel(name=name, unit=unit, **values)
