"""Scripted setpoints for batch runs: the scenario's ``mission`` list.

A stand-in for the ground-station trajectory generator (ground_station_fsm)
in batch simulations, so that a scenario can fly without the ROS graph.
Each item starts at ``at`` seconds and lasts until the next item:

| do | fields | setpoint |
|---|---|---|
| ``takeoff`` | altitude [m] (1.0), speed [m/s] (0.5) | arm, climb at the current x, y |
| ``hover`` | | hold the current target position |
| ``goto`` | position [m NED], speed [m/s] (0.5) | straight line at constant speed |
| ``figure8`` | amplitude A [m] (1.0), period [s] (20) | ``x = A cos(wt), y = A sin(2wt)`` |
| ``velocity`` | velocity [m/s], frame ``world`` / ``heading`` | velocity mode |
| ``yaw`` | yaw_deg | hold position, turn to the heading |
| ``shuttle`` | axis x/y, speed [m/s] (0.3), distance [m] (2.0) | back and forth, constant speed |
| ``land`` | speed [m/s] (0.4) | descend at the current x, y; disarm on touchdown |
| ``disarm`` | | motors off |
| ``motor_test`` | duration [s] (40), peak (0.8) | on the ground: each motor in turn up to |
| | | peak x its hover share and down, the others idle (mag current calibration) |

The figure-eight has w = 2 pi / period, starts at (c_x + A, c_y) = the
current target and keeps its altitude. Position, velocity and acceleration
are NED; yaw about down.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from vaa_common import codes
from vaa_sim.params import ParameterError
from vaa_sim.rotation import Array

MODE_POSITION = codes.TrajectorySetpoint.MODE_POSITION
MODE_VELOCITY = codes.TrajectorySetpoint.MODE_VELOCITY
MODE_POSITION_VELOCITY = codes.TrajectorySetpoint.MODE_POSITION_VELOCITY
ACTIONS = ('takeoff', 'hover', 'goto', 'figure8', 'velocity', 'yaw', 'shuttle', 'land', 'disarm',
           'motor_test')
#: The ground-station FSM state (code, name) that flies like each action, recorded as
#: /gs/fsm/state by batch runs (ground_station_fsm's tests check it against its table).
FSM_STATES: dict[str, tuple[int, str]] = {
    'idle': (0, 'idle'), 'takeoff': (1, 'takeoff'), 'hover': (2, 'hover'), 'yaw': (2, 'hover'),
    'land': (3, 'land'), 'goto': (5, 'waypoints'), 'figure8': (7, 'figure8'),
    'shuttle_x': (10, 'shuttle_x'), 'shuttle_y': (11, 'shuttle_y'), 'velocity': (20, 'external'),
    'disarm': (0, 'idle'), 'motor_test': (0, 'idle'),
}


@dataclasses.dataclass(frozen=True)
class Setpoint:
    """What the flight stack is asked to do (mirrors vaa_msgs/TrajectorySetpoint, FRAME_WORLD)."""

    mode: int                       # MODE_*
    position_ned: Array             # [m]
    velocity_ned: Array             # [m/s]
    acceleration_ned: Array         # [m/s^2] feed-forward
    yaw: float                      # [rad]
    armed: bool = True
    land: bool = False              # descending to touchdown; disarm when landed
    #: on the ground, each motor ramped in turn: (seconds into the test, its duration, the
    #: peak thrust as a fraction of the hover share); the stand-in autopilot plays it
    motor_test: tuple[float, float, float] | None = None


def _vec(item: Mapping[str, Any], key: str, default: Sequence[float]) -> Array:
    value = item.get(key, default)
    if not isinstance(value, list | tuple) or len(value) != 3:
        raise ParameterError(f'mission item {item}: {key} must be a list of 3 numbers')
    return np.array(value, dtype=float)


class Mission:
    """Turns the scenario's mission list into a setpoint at any time."""

    def __init__(self, items: Sequence[Mapping[str, Any]], start_position_ned, start_yaw: float,
                 airborne: bool = False):
        """Validate the items; ``start_*`` is where the vehicle is at t = 0.

        ``airborne``: the vehicle starts in flight (above the ground), so the
        mission is armed from the start and holds the start position until
        its first item.
        """
        self.items = sorted((dict(i) for i in items), key=lambda i: float(i.get('at', 0.0)))
        for item in self.items:
            if item.get('do') not in ACTIONS:
                raise ParameterError(f'mission item {item}: do must be one of {list(ACTIONS)}')
        self._index = -1
        self._target = np.array(start_position_ned, dtype=float)
        self._yaw = float(start_yaw)
        self._armed = bool(airborne)
        self._t0 = 0.0
        self._from = self._target.copy()
        self.phase: tuple[int, str] = FSM_STATES['hover' if airborne else 'idle']
        self.previous_phase = self.phase[0]
        self.phase_since = 0.0          # [s] when the current phase began

    def _begin(self, item: Mapping[str, Any], t: float, vehicle_position: Array) -> None:
        self._t0 = t
        self._from = self._target.copy()
        do = item['do']
        phase = FSM_STATES[f'shuttle_{item.get("axis", "x")}' if do == 'shuttle' else do]
        if phase != self.phase:
            self.previous_phase, self.phase, self.phase_since = self.phase[0], phase, t
        if do == 'takeoff':
            self._armed = True
            self._from = np.array([vehicle_position[0], vehicle_position[1], 0.0])
            self._target = self._from.copy()
        elif do == 'figure8':
            self._from = self._target.copy()
        elif do == 'yaw':
            self._yaw = math.radians(float(item.get('yaw_deg', 0.0)))
        elif do == 'velocity':
            self._from = vehicle_position.copy()
        elif do == 'land':
            self._from = np.array([vehicle_position[0], vehicle_position[1], self._target[2]])

    def setpoint(self, t: float, vehicle_position_ned: Array, landed: bool) -> Setpoint:
        """The setpoint at time ``t`` [s] given the vehicle's position (for land/velocity)."""
        while (self._index + 1 < len(self.items)
               and t >= float(self.items[self._index + 1].get('at', 0.0))):
            self._index += 1
            self._begin(self.items[self._index], t, np.asarray(vehicle_position_ned, float))
        zero = np.zeros(3)
        if self._index < 0:
            return Setpoint(MODE_POSITION, self._target.copy(), zero, zero, self._yaw,
                            armed=self._armed)
        item = self.items[self._index]
        do = item['do']
        tau = t - self._t0
        if do in ('takeoff', 'goto'):
            if do == 'takeoff':
                goal = self._from + np.array([0.0, 0.0, -float(item.get('altitude', 1.0))])
            else:
                goal = _vec(item, 'position', self._from)
            return self._line(goal, float(item.get('speed', 0.5)), tau)
        if do == 'figure8':
            a = float(item.get('amplitude', 1.0))
            w = 2.0 * math.pi / float(item.get('period', 20.0))
            c = self._from + np.array([-a, 0.0, 0.0])      # the figure starts at (c_x + A, c_y)
            s1, c1, s2, c2 = math.sin(w * tau), math.cos(w * tau), math.sin(2 * w * tau), math.cos(
                2 * w * tau)
            pos = c + np.array([a * c1, a * s2, 0.0])
            vel = np.array([-a * w * s1, 2 * a * w * c2, 0.0])
            acc = np.array([-a * w * w * c1, -4 * a * w * w * s2, 0.0])
            self._target = pos
            return Setpoint(MODE_POSITION_VELOCITY, pos, vel, acc, self._yaw, self._armed)
        if do == 'velocity':
            vel = _vec(item, 'velocity', (0.0, 0.0, 0.0))
            if item.get('frame', 'world') == 'heading':
                cy, sy = math.cos(self._yaw), math.sin(self._yaw)
                vel = np.array([cy * vel[0] - sy * vel[1], sy * vel[0] + cy * vel[1], vel[2]])
            self._target = np.asarray(vehicle_position_ned, float).copy()
            return Setpoint(MODE_VELOCITY, self._target.copy(), vel, zero, self._yaw, self._armed)
        if do == 'shuttle':
            axis = {'x': 0, 'y': 1}[item.get('axis', 'x')]
            speed = float(item.get('speed', 0.3))
            dist = float(item.get('distance', 2.0))
            leg = dist / speed
            phase = (tau % (2 * leg)) / leg                  # 0..2: out then back
            offset = dist * (phase if phase < 1 else 2 - phase) - dist / 2
            direction = 1.0 if phase < 1 else -1.0
            pos = self._from.copy()
            pos[axis] += offset
            vel = zero.copy()
            vel[axis] = direction * speed
            return Setpoint(MODE_POSITION_VELOCITY, pos, vel, zero, self._yaw, self._armed)
        if do == 'land':
            speed = float(item.get('speed', 0.4))
            pos = self._from + np.array([0.0, 0.0, speed * tau])
            pos[2] = min(pos[2], 0.5)                         # aim below ground: touch down
            self._target = pos
            armed = self._armed and not (landed and tau > 0.5)
            self._armed = armed
            return Setpoint(MODE_POSITION_VELOCITY, pos, np.array([0.0, 0.0, speed]), zero,
                            self._yaw, armed, land=True)
        if do == 'motor_test':
            test = (tau, float(item.get('duration', 40.0)), float(item.get('peak', 0.8)))
            return Setpoint(MODE_POSITION, self._target.copy(), zero, zero, self._yaw,
                            armed=tau < test[1], motor_test=test)
        if do == 'disarm':
            self._armed = False
        return Setpoint(MODE_POSITION, self._target.copy(), zero, zero, self._yaw, self._armed)

    def _line(self, goal: Array, speed: float, tau: float) -> Setpoint:
        delta = goal - self._from
        dist = float(np.linalg.norm(delta))
        if dist < 1e-9 or speed * tau >= dist:
            self._target = goal.copy()
            return Setpoint(MODE_POSITION, goal.copy(), np.zeros(3), np.zeros(3), self._yaw,
                            self._armed)
        direction = delta / dist
        pos = self._from + direction * speed * tau
        self._target = pos
        return Setpoint(MODE_POSITION_VELOCITY, pos, direction * speed, np.zeros(3), self._yaw,
                        self._armed)
