"""Measurement noise of data-acquisition channels: a transducer's noise, then the A/D converter.

A channel measures the true value x (SI) as::

    y = clip(lo + LSB round((x + e - lo) / LSB), lo, lo + (2^bits - 1) LSB),   LSB = (hi - lo) / 2^bits
    e ~ N(0, noise_rms^2), independent from sample to sample

i.e. Gaussian transducer noise, then an A/D converter of ``bits`` bits whose 2^bits codes span the
channel's range [lo, hi) and saturate outside it.  The thesis logs every channel through a National
Instruments PCI-MIO-16XE-10 card, eight 16-bit differential A/D inputs (Sec. 4.3), so ``bits`` = 16
everywhere; with the transducer's full scale mapped onto the card's input range the LSB is range / 65536.

Presets.  The thesis names the transducers and their ranges, not their noise; the noise levels below are
stated assumptions (a few hundredths of a percent of full scale, what such strain-gauge and inductive
transducers achieve on a servo-hydraulic rig), each at least three LSB so the quantisation is not what
limits an identification:

* :data:`PRESSURE_GAUGE` / :data:`PRESSURE_ABSOLUTE`: the two static pressure transducers of the Ch. 4
  strut, 0-207 bar gauge (0-3000 psig, Sec. 4.1).  Noise 0.05 % FS = 10.35 kPa (LSB 31.6 Pa).  A model's
  absolute pressure is measured as gauge + 1.013 bar, so the absolute channel spans 1.013-208.013 bar.
* :data:`LOAD_CELL`: the Instron +-25 kN dynamic load cell (IST Dynacell, Sec. 4.3).  Noise 0.02 % FS =
  5 N (LSB 0.76 N).
* :data:`DISPLACEMENT`: the inductive displacement transducer of the actuator, +-50 mm (the stroke,
  Sec. 4.3).  Noise 0.01 % FS = 5 um (LSB 1.5 um).
* :data:`VELOCITY`: the damper rig of Sec. 5.4 and Ch. 6 is the same Instron machine (Sec. 5.4: "mounted
  in the servohydraulic test machine described in Section 4.3"), so force and displacement are the two
  channels above.  The thesis names no velocity transducer; we assume the velocity is derived from the
  displacement transducer in the real-time target and logged on a +-1 m/s channel (the actuator's rated
  velocity) with 1 mm/s RMS noise (0.1 % FS: the 5 um displacement noise, white at 1 kHz, differentiated
  and low-pass filtered at 100 Hz to keep the phase lag small in the 25 Hz excitation band, is
  2 pi sigma_x sqrt(B^3 / (3 f_s / 2)) = 0.8 mm/s), independent from sample to sample.
* :data:`DAMPER_RIG`: those three channels on the damper topics (DESIGN 3).  The current is not measured:
  ``damper/current_cmd`` is the command the controller sent, known exactly.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

#: atmospheric pressure added to a gauge reading to give an absolute pressure (Pa): 1.013 bar
ATMOSPHERE = 1.013e5


@dataclass(frozen=True)
class Instrument:
    """A transducer and its A/D channel: range ``[lo, hi)`` (SI), ``bits``, Gaussian ``noise_rms`` (SI)."""

    name: str
    lo: float
    hi: float
    noise_rms: float
    unit: str
    bits: int = 16
    description: str = ""

    def __post_init__(self) -> None:
        if not (np.isfinite(self.lo) and np.isfinite(self.hi) and self.hi > self.lo):
            raise ValueError(f"instrument {self.name}: range [{self.lo}, {self.hi}) must be finite with hi > lo")
        if not 1 <= self.bits <= 32:
            raise ValueError(f"instrument {self.name}: bits = {self.bits} is invalid; allowed: 1-32")
        if not (np.isfinite(self.noise_rms) and self.noise_rms >= 0.0):
            raise ValueError(f"instrument {self.name}: noise_rms = {self.noise_rms} must be finite and >= 0")

    @property
    def lsb(self) -> float:
        """The A/D converter's least significant bit, ``(hi - lo) / 2^bits`` (SI)."""
        return (self.hi - self.lo) / 2.0 ** self.bits

    def measure(self, x, rng: np.random.Generator) -> np.ndarray:
        """The reading of the true values ``x`` (any shape): noise added, quantised to the LSB, clipped to the
        range (module docstring)."""
        x = np.asarray(x, dtype=float)
        code = np.rint((x + rng.normal(0.0, self.noise_rms, x.shape) - self.lo) / self.lsb)
        return self.lo + self.lsb * np.clip(code, 0.0, 2.0 ** self.bits - 1.0)


PRESSURE_GAUGE = Instrument("pressure_gauge", 0.0, 207e5, 0.0005 * 207e5, "Pa",
                            description="static pressure transducer, 0-207 bar gauge (thesis Sec. 4.1)")
PRESSURE_ABSOLUTE = Instrument("pressure_absolute", ATMOSPHERE, ATMOSPHERE + 207e5, 0.0005 * 207e5, "Pa",
                               description="the 0-207 bar gauge transducer reading an absolute pressure "
                                           "(gauge + 1.013 bar)")
LOAD_CELL = Instrument("load_cell", -25e3, 25e3, 0.0002 * 25e3, "N",
                       description="Instron +-25 kN dynamic load cell, IST Dynacell (thesis Sec. 4.3)")
DISPLACEMENT = Instrument("displacement", -0.05, 0.05, 0.0001 * 0.05, "m",
                          description="inductive displacement transducer of the actuator, +-50 mm (Sec. 4.3)")
VELOCITY = Instrument("velocity", -1.0, 1.0, 1e-3, "m/s",
                      description="velocity derived from the displacement transducer, +-1 m/s (assumed)")

#: the damper rig's measured channels by contract topic (module docstring)
DAMPER_RIG = {"damper/force": LOAD_CELL, "damper/displacement": DISPLACEMENT, "damper/velocity": VELOCITY}


def measure_all(series: Mapping[str, np.ndarray], channels: Mapping[str, Instrument],
                rng: np.random.Generator) -> dict[str, np.ndarray]:
    """``series`` with every topic that has a channel replaced by its reading; the others unchanged."""
    return {topic: channels[topic].measure(v, rng) if topic in channels else np.asarray(v)
            for topic, v in series.items()}
