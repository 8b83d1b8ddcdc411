"""The simulated world: vehicle physics, wind, sensors and faults on one clock.

``Simulation.step`` advances the physics by one period (1 kHz by default)
and returns what the sensors produced at that instant. Sensor schedules are
exact in the long run for any rate (a sample is taken at the first physics
step at or after its nominal time), so 200 Hz means 200 samples per second
and 75 Hz means 75. Used by both the live ``sim`` node and the batch runner.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque

import numpy as np

from vaa_sim.faults import FaultSchedule
from vaa_sim.params import SimParams
from vaa_sim.quadrotor import Quadrotor, RigidBodyState
from vaa_sim.rotation import Array
from vaa_sim.sensors import (
    Gps,
    GpsSample,
    Imu,
    ImuSample,
    Magnetometer,
    Mocap,
    MocapSample,
    Vibration,
    esc_currents,
)
from vaa_sim.wind import Wind

#: Neutral transmitter: sticks centred, throttle idle, mode switch on autonomous.
RC_NEUTRAL = (0.0, 0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0)


@dataclasses.dataclass(frozen=True)
class TruthSample:
    """Ground truth at ``t`` (never given to the flight code)."""

    t: float
    state: RigidBodyState
    wind_ned: Array
    gyro_bias_frd: Array
    accel_bias_frd: Array
    rotor_speed: Array
    drag_coefficient: float
    armed: bool


@dataclasses.dataclass(frozen=True)
class EscSample:
    """ESC telemetry."""

    t: float
    current: Array            # [A]
    rpm: Array                # [rev/min]
    voltage: float            # [V]


@dataclasses.dataclass(frozen=True)
class RcSample:
    """Virtual transmitter reading."""

    t: float
    channels: tuple[float, ...]
    valid: bool


@dataclasses.dataclass
class StepOutput:
    """What the sensors produced in one physics step (None = nothing this step)."""

    t: float
    imu: ImuSample | None = None
    mag: tuple[float, Array] | None = None            # (t, field [T] FRD)
    esc: EscSample | None = None
    mocap: tuple[MocapSample, ...] = ()               # delivered now
    gps: GpsSample | None = None                      # delivered now (stamped at its .t)
    truth: TruthSample | None = None
    rc: RcSample | None = None


class _Schedule:
    """Fires at the first step at or after each multiple of 1/rate."""

    __slots__ = ('next', 'period')

    def __init__(self, rate: float):
        self.period = 1.0 / rate
        self.next = 0.0

    def due(self, t: float) -> bool:
        if t + 1e-9 < self.next:
            return False
        self.next += self.period
        if self.next <= t:                      # never fall behind by more than one period
            self.next = t + self.period
        return True


class Simulation:
    """Physics + sensors + faults, advanced one physics step at a time."""

    def __init__(self, params: SimParams, rng: np.random.Generator,
                 faults: FaultSchedule | None = None):
        """Build the world from validated parameters and one seeded Generator."""
        self.params = params.validate()
        self.dt = 1.0 / params.physics_rate
        self.t = 0.0
        self.steps = 0
        self.faults = faults or FaultSchedule()
        # Independent child generators: adding a sensor does not change the others' noise
        # (spawning more children leaves the first ones as they were).
        seeds = rng.spawn(7)
        self.vehicle = Quadrotor(params.vehicle, params.initial_position_ned, params.initial_yaw,
                                 params.initial_velocity_ned)
        self.wind = Wind(params.wind, seeds[0], self.dt)
        self.vehicle.trim(self.wind.value)      # airborne start: steady flight in this wind
        self.imu = Imu(params.imu, seeds[1])
        self.mag = Magnetometer(params.mag, seeds[2])
        self.mocap = Mocap(params.mocap, seeds[3])
        self.gps = Gps(params.mocap, seeds[4], seeds[6])
        hover_speed = math.sqrt(params.vehicle.hover_thrust / 4.0
                                / params.vehicle.thrust_coefficient)
        self.vibration = (Vibration(params.imu, hover_speed, seeds[5]) if params.imu.vibrates
                          else None)
        self._vicon = params.mocap.ground_position == 'vicon'
        self._gps_on = params.mocap.gps_enabled
        self._sched = {
            'imu': _Schedule(params.imu.rate), 'mag': _Schedule(params.mag.rate),
            'esc': _Schedule(params.mocap.esc_rate), 'mocap': _Schedule(params.mocap.rate),
            'gps': _Schedule(params.mocap.gps_rate), 'rc': _Schedule(params.mocap.rc_rate),
        }
        self._in_flight: deque[MocapSample] = deque()
        self._gps_in_flight: deque[GpsSample] = deque()
        self._has_weak_motor = bool(self.faults.windows('weak_motor'))
        self._next_event = 0.0                  # [s] earliest sensor event still to come
        self.armed = False
        self.rc_channels: tuple[float, ...] = RC_NEUTRAL
        self.rc_valid = True
        self._currents = np.zeros(4)

    def set_rc(self, channels, valid: bool = True) -> None:
        """Set the virtual transmitter (8 channels in [-1, 1])."""
        values = tuple(float(c) for c in channels)
        if len(values) != 8 or not all(math.isfinite(c) and -1.0 <= c <= 1.0 for c in values):
            raise ValueError('RC needs 8 finite channels in [-1, 1]')
        self.rc_channels, self.rc_valid = values, bool(valid)

    def next_step_is_quiet(self) -> bool:
        """True when the next :meth:`step` produces no sensor sample and no delivery.

        The live simulator's lockstep pacing computes such steps without waiting
        for the wall clock: nothing is published at their time, so when they are
        computed changes nothing that anybody sees.
        """
        return (self.steps + 1) * self.dt + 1e-9 < self._next_event

    def step(self, thrust_command, armed: bool) -> StepOutput:
        """Advance one physics period with motor thrusts [N] and the arming state."""
        self.armed = bool(armed)
        quiet = self.next_step_is_quiet()
        vehicle = self.vehicle
        if self._has_weak_motor:
            efficiency = [1.0, 1.0, 1.0, 1.0]
            for fault in self.faults.active('weak_motor', self.t):
                efficiency[fault.motor] = fault.efficiency
            vehicle.motor_efficiency = efficiency
        wind = self.wind.step()
        vehicle.step(self.dt, thrust_command, self.armed, wind)
        self.t = (self.steps + 1) * self.dt
        self.steps += 1
        t = self.t
        out = StepOutput(t)
        sched = self._sched
        if quiet:
            return out                          # fast path: no sensor due this step
        if sched['imu'].due(t):
            force, rate = vehicle.imu_average()
            if self.vibration is not None:
                shake_f, shake_w = self.vibration.sample(vehicle.rotor_speed())
                force = [f + d for f, d in zip(force, shake_f, strict=True)]
                rate = [w + d for w, d in zip(rate, shake_w, strict=True)]
            sample = self.imu.sample(t, force, rate)
            for fault in self.faults.active('imu_spike', t):
                sample = ImuSample(t, sample.accel_frd + np.array(fault.accel),
                                   sample.gyro_frd + np.array(fault.gyro))
            if self.faults.active('imu_nan', t):
                sample = ImuSample(t, np.full(3, math.nan), np.full(3, math.nan))
            out.imu = sample
            out.truth = self.truth(wind)
        if sched['esc'].due(t):
            self._currents = esc_currents(self.params.vehicle, vehicle.thrust, self.armed)
            rpm = vehicle.rotor_speed() * (60.0 / (2.0 * math.pi))
            out.esc = EscSample(t, self._currents, rpm, self.params.vehicle.battery_voltage)
        if sched['mag'].due(t):
            currents = esc_currents(self.params.vehicle, vehicle.thrust, self.armed)
            disturbance = None
            for fault in self.faults.active('mag_disturbance', t):
                disturbance = np.array(fault.field) + (0 if disturbance is None else disturbance)
            out.mag = (t, self.mag.sample(vehicle.rotation_matrix(), currents, disturbance))
        if self._vicon and sched['mocap'].due(t) and not self.faults.active('mocap_dropout', t):
            sample = self.mocap.sample(t, vehicle.p, vehicle.q)
            if sample is not None:
                self._in_flight.append(sample)
        if self._in_flight and self._in_flight[0].t_delivery <= t + 1e-9:
            delivered = []
            while self._in_flight and self._in_flight[0].t_delivery <= t + 1e-9:
                delivered.append(self._in_flight.popleft())
            out.mocap = tuple(delivered)
        if self._gps_on:
            self._gps_step(t)
            if self._gps_in_flight and self._gps_in_flight[0].t_delivery <= t + 1e-9:
                out.gps = self._gps_in_flight.popleft()      # one per step: at most one is due
        if sched['rc'].due(t):
            out.rc = RcSample(t, self.rc_channels, self.rc_valid)
        self._next_event = min(
            [s.next for name, s in sched.items()
             if (name != 'gps' or self._gps_on) and (name != 'mocap' or self._vicon)]
            + ([self._in_flight[0].t_delivery] if self._in_flight else [])
            + ([self._gps_in_flight[0].t_delivery] if self._gps_in_flight else []))
        return out

    def _gps_step(self, t: float) -> None:
        """Measure a GPS solution when one is due; it is delivered after the latency."""
        if self._sched['gps'].due(t):
            self._gps_in_flight.append(self.gps.sample(t, self.vehicle.p, self.vehicle.v))

    def truth(self, wind=None) -> TruthSample:
        """Ground truth now."""
        vehicle = self.vehicle
        return TruthSample(
            t=self.t, state=vehicle.snapshot(),
            wind_ned=np.array(self.wind.value if wind is None else wind),
            gyro_bias_frd=self.imu.gyro_bias, accel_bias_frd=self.imu.accel_bias,
            rotor_speed=vehicle.rotor_speed(),
            drag_coefficient=self.params.vehicle.drag_coefficient, armed=self.armed)
