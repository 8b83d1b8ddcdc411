"""Fault injection scheduled by the scenario (times in seconds of simulation time).

| kind | effect while active | fields |
|---|---|---|
| ``mocap_dropout`` | no motion-capture poses | |
| ``imu_spike`` | add ``accel`` [m/s^2], ``gyro`` [rad/s] (FRD) to each IMU sample | accel, gyro |
| ``imu_nan`` | IMU samples are NaN | |
| ``mag_disturbance`` | add ``field`` [T, FRD] to the magnetometer | field |
| ``radio_loss`` | the radio link is down (nothing forwarded) | |
| ``weak_motor`` | motor ``motor`` (0-3) gives ``efficiency`` x its thrust | motor, efficiency |

A fault with ``duration: 0`` acts on exactly one sample (the first at or
after ``start``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Mapping
from typing import Any

from vaa_sim.params import ParameterError

KINDS = ('mocap_dropout', 'imu_spike', 'imu_nan', 'mag_disturbance', 'radio_loss', 'weak_motor')


@dataclasses.dataclass(frozen=True)
class Fault:
    """One scheduled fault."""

    kind: str
    start: float                                  # [s]
    duration: float                               # [s]; 0 = a single sample
    accel: tuple[float, float, float] = (0.0, 0.0, 0.0)     # [m/s^2] imu_spike
    gyro: tuple[float, float, float] = (0.0, 0.0, 0.0)      # [rad/s] imu_spike
    field: tuple[float, float, float] = (0.0, 0.0, 0.0)     # [T] mag_disturbance
    motor: int = 0                                # weak_motor
    efficiency: float = 1.0                       # weak_motor, [0, 1]

    def __post_init__(self) -> None:
        """Validate the fields."""
        if self.kind not in KINDS:
            raise ParameterError(f'unknown fault kind {self.kind!r}; known: {list(KINDS)}')
        if not (math.isfinite(self.start) and self.start >= 0.0 and self.duration >= 0.0):
            raise ParameterError(f'fault {self.kind}: start and duration must be >= 0')
        if not 0 <= self.motor <= 3 or not 0.0 <= self.efficiency <= 1.0:
            raise ParameterError(f'fault {self.kind}: motor in 0-3 and efficiency in [0, 1]')

    @property
    def end(self) -> float:
        """End time [s] (exclusive)."""
        return self.start + self.duration

    def window(self) -> tuple[float, float]:
        """(start, end) of the fault [s]."""
        return self.start, self.end


class FaultSchedule:
    """The faults of a scenario, queried by kind and time."""

    def __init__(self, faults: Iterable[Fault] = ()):
        """Keep the faults; single-sample faults fire once each."""
        self.faults = tuple(faults)
        self._fired: set[int] = set()

    @classmethod
    def from_list(cls, items: Iterable[Mapping[str, Any]]) -> FaultSchedule:
        """Build from scenario YAML entries (``{kind, start, duration, ...}``)."""
        faults = []
        for i, item in enumerate(items):
            data = dict(item)
            for key in ('accel', 'gyro', 'field'):
                if key in data:
                    data[key] = tuple(float(v) for v in data[key])
            try:
                faults.append(Fault(**data))
            except TypeError as exc:
                raise ParameterError(f'faults[{i}]: {exc}') from None
        return cls(faults)

    def active(self, kind: str, t: float) -> list[Fault]:
        """Faults of ``kind`` acting at time ``t`` (a single-sample fault only once)."""
        out = []
        for i, f in enumerate(self.faults):
            if f.kind != kind or t < f.start:
                continue
            if f.duration == 0.0:
                if i not in self._fired:
                    self._fired.add(i)
                    out.append(f)
            elif t < f.end:
                out.append(f)
        return out

    def windows(self, kind: str) -> list[tuple[float, float]]:
        """(start, end) windows of every fault of ``kind``."""
        return [f.window() for f in self.faults if f.kind == kind]
