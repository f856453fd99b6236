"""Command watchdog (DESIGN 7): a fail-safe value replaces a command that has gone stale.

Pure logic, no rclpy: the caller passes the command's age and an event sink.  A command is
stale when its age (the time since its source stamped it, or since the start of the run if
none has come yet) exceeds ``period_s``; so no command older than the period is ever applied.
Each trip is recorded with the age at which it was detected, so the fail-safe latency (age at
trip minus the period) can be measured and reported, and the oldest command ever applied is
kept (``applied_age_max_s``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from mr_core.block import ParamSpec

#: Node parameters of every node with a command watchdog (damper node, HILS bridge).
WATCHDOG_PARAMS = (
    ParamSpec("watchdog.period_s", 0.05, "commands older than this are stale (realtime)", unit="s",
              lo=1e-3, hi=10.0, batchable=False),
    ParamSpec("failsafe_current", 0.0, "current applied while commands are stale", unit="A", lo=0.0, hi=2.0,
              batchable=False),
)


@dataclass
class CommandWatchdog:
    """Stale-command detector for one topic; ``failsafe`` is the value applied while stale."""

    topic: str
    period_s: float
    failsafe: float
    stale: bool = False
    trips: int = 0
    trip_ages_s: list[float] = field(default_factory=list)
    applied_age_max_s: float = 0.0

    def check(self, age: float, emit) -> bool:
        """Update and return the stale state for a command of age ``age`` [s]; ``emit(kind, text, level)``
        reports the transitions (level 2 error, 1 warning)."""
        if age > self.period_s:
            if not self.stale:
                self.stale = True
                self.trips += 1
                self.trip_ages_s.append(age)
                emit("failsafe", f"'{self.topic}' stale for {age * 1e3:.1f} ms (> {self.period_s * 1e3:.1f} ms): "
                     f"applying fail-safe current {self.failsafe} A", 2)
        else:
            self.applied_age_max_s = max(self.applied_age_max_s, age)
            if self.stale:
                self.stale = False
                emit("recovered", f"'{self.topic}' fresh again (command {age * 1e3:.1f} ms old): commanded current "
                     "restored", 1)
        return self.stale

    def warning(self) -> str | None:
        """The diagnostic message while the fail-safe is applied (a WARN), else None."""
        return f"fail-safe current {self.failsafe} A: '{self.topic}' stale" if self.stale else None

    def diagnostics(self) -> dict[str, str]:
        last = f"{self.trip_ages_s[-1] * 1e3:.2f}" if self.trip_ages_s else ""
        return {"failsafe_active": str(self.stale), "failsafe_events": str(self.trips),
                "applied_command_age_max_ms": f"{self.applied_age_max_s * 1e3:.3f}",
                "watchdog_period_ms": f"{self.period_s * 1e3:.1f}", "watchdog_last_trip_age_ms": last}
