"""The ground-station state machine follows its transition table and never jumps a setpoint."""

from __future__ import annotations

import dataclasses
import math
import random

import numpy as np
import pytest

from ground_station_fsm import states as st
from ground_station_fsm.machine import (
    ESTIMATOR_STATUS_DEGRADED,
    ESTIMATOR_STATUS_OK,
    PARAMETERS,
    PHONE_HOVER,
    PHONE_LAND,
    PHONE_NONE,
    PHONE_POSITION,
    PHONE_VELOCITY,
    FsmParams,
    GroundStationFsm,
    PhoneInput,
    default_value,
    estimator_ready_for_takeoff,
    params_from_values,
    validate_setpoint,
)
from ground_station_fsm.trajectories import (
    FRAME_BODY,
    FRAME_HEADING,
    FRAME_WORLD,
    MODE_POSITION,
    MODE_POSITION_VELOCITY,
    MODE_VELOCITY,
    YAW_ANGLE,
    YAW_HOLD,
    YAW_RATE,
    Setpoint,
    Waypoint,
)

DT = 0.02
EDGE_BOUND = 6.0    # [m/s^2] velocity change the fence's stopping curve may cause
NEAR_FACE = 1.0     # [m] within this of a face a brake may decelerate at the fence's accel_max
FLYING_CODES = [s.code for s in st.TABLE if s.needs_airborne]


class Sim:
    """The machine with a kinematic vehicle that follows its setpoints (a stand-in controller).

    ARM arms (when ``accept_arm``), KILL disarms, DISARM disarms when landed. The
    vehicle's velocity tracks the setpoint's (plus 1.5/s x position error) with a
    0.2 s lag; landed = on the ground and not asked to climb.
    """

    def __init__(self, params: FsmParams | None = None, accept_arm: bool = True,
                 start=(0.0, 0.0, 0.0), yaw: float = 0.0):
        self.fsm = GroundStationFsm(params)
        self.t = 0.0
        self.p = np.array(start, dtype=float)
        self.v = np.zeros(3)
        self.yaw = yaw
        self.armed = False
        self.accept_arm = accept_arm
        self.estimator_ok = True
        self.pose = True
        self.outputs = []
        self.positions = []          # the vehicle position the machine had at each step
        self.commands = []
        self.feed()

    @property
    def landed(self) -> bool:
        sp = self.outputs[-1].setpoint if self.outputs else None
        climbing = sp is not None and self.armed and self.desired(sp)[2] < -0.05
        return self.p[2] > -0.03 and not climbing

    def desired(self, sp: Setpoint) -> np.ndarray:
        v = np.array(sp.velocity)
        if sp.mode != MODE_VELOCITY:
            v = v + 1.5 * (np.array(sp.position) - self.p)
        return v

    def feed(self) -> None:
        self.fsm.on_vehicle(self.t, position_ned=self.p if self.pose else None,
                            velocity_ned=self.v, yaw=self.yaw, armed=self.armed,
                            landed=self.landed, estimator_ok=self.estimator_ok)

    def step(self):
        self.feed()
        out = self.fsm.step(self.t)
        self.outputs.append(out)
        self.positions.append(self.p.copy())
        for command in out.commands:
            self.commands.append((self.t, command))
            if command == 'arm' and self.accept_arm:
                self.armed = True
            elif command == 'kill':
                self.armed = False
            elif command == 'disarm' and self.landed:
                self.armed = False
        sp = out.setpoint
        if self.armed and sp is not None:
            self.v += (self.desired(sp) - self.v) * min(1.0, DT / 0.2)
            if sp.yaw_mode == YAW_ANGLE:
                self.yaw = sp.yaw
            elif sp.yaw_mode == YAW_RATE:
                self.yaw += sp.yaw_rate * DT
        elif not self.armed:
            self.v = np.zeros(3)
        self.p = self.p + self.v * DT
        if self.p[2] > 0:
            self.p[2], self.v[2] = 0.0, min(0.0, self.v[2])
        self.t = round(self.t + DT, 9)
        return out

    def run(self, seconds: float):
        out = None
        for _ in range(int(round(seconds / DT))):
            out = self.step()
        return out

    def run_until(self, predicate, timeout: float):
        deadline = self.t + timeout
        while self.t < deadline:
            out = self.step()
            if predicate(out):
                return out
        raise AssertionError(f'not reached in {timeout} s; state {self.fsm.state}, '
                             f'message {self.fsm.message!r}')

    def request(self, code, source: str = 'test'):
        return self.fsm.request(code, source, self.t)

    def hover(self):
        """Take off and reach hover (2)."""
        self.run(0.1)
        ok, message = self.request(1)
        assert ok, message
        self.run_until(lambda o: o.state == st.HOVER, 15)
        self.run(1.0)
        return self

    def states(self) -> list[int]:
        seq = []
        for out in self.outputs:
            if not seq or seq[-1] != out.state:
                seq.append(out.state)
        return seq


def airborne_sim(**kwargs) -> Sim:
    return Sim(**kwargs).hover()


# --------------------------------------------------------------- requests

@pytest.mark.parametrize('code', [42, 8, 50, 98, 100, 255, -1])
def test_an_unknown_code_is_refused_with_a_clear_message_and_the_state_stays(code):
    sim = airborne_sim()
    ok, message = sim.request(code)
    assert not ok
    assert f'refused {code}' in message
    assert ('no state' in message and 'defined: 0 1 2 3' in message) or '0-99' in message
    assert sim.step().state == st.HOVER


def test_a_non_integer_request_is_refused_naming_what_a_state_is():
    sim = Sim()
    for bad in ('7', 7.0, True, None):
        ok, message = sim.request(bad)
        assert not ok and 'integer 0-99' in message
    assert sim.step().state == st.IDLE


@pytest.mark.parametrize('code', FLYING_CODES)
def test_a_trajectory_state_is_refused_on_the_ground_saying_why(code):
    sim = Sim()
    sim.run(0.2)
    ok, message = sim.request(code)
    assert not ok
    assert 'not airborne' in message and 'take off with 1' in message
    assert sim.step().state == st.IDLE


def test_trajectory_states_are_refused_while_the_take_off_has_not_left_the_ground():
    sim = Sim(accept_arm=False)
    sim.run(0.2)
    assert sim.request(1)[0]
    sim.run(0.2)
    ok, message = sim.request(7)
    assert not ok and 'disarmed' in message
    assert sim.step().state == st.TAKEOFF


def test_requesting_the_current_state_is_accepted_and_changes_nothing():
    sim = airborne_sim()
    entered = [o for o in sim.outputs if o.changed][-1]
    ok, message = sim.request(2)
    assert ok and 'already' in message
    out = sim.step()
    assert out.state == st.HOVER and not out.changed
    assert out.time_in_state > entered.time_in_state


@pytest.mark.parametrize('code', [st.IDLE, st.TAKEOFF, st.HOVER, st.FIGURE_EIGHT, st.PHONE,
                                  st.EXTERNAL, st.SHUTTLE_X, st.STEPS_Y])
def test_land_is_accepted_from_any_state(code):
    sim = Sim() if code in (st.IDLE, st.TAKEOFF) else airborne_sim()
    sim.run(0.1)
    if code == st.EXTERNAL:
        sim.fsm.on_external_setpoint(sim.t, Setpoint(MODE_VELOCITY))
    if code != st.IDLE:
        assert sim.request(code)[0]
        sim.run(1.0)
    ok, message = sim.request(3)
    assert ok, message
    assert sim.step().state in (st.LAND, st.IDLE)
    sim.run_until(lambda o: o.state == st.IDLE, 30)
    assert not sim.armed


@pytest.mark.parametrize('code', [st.IDLE, st.TAKEOFF, st.HOVER, st.LAND, st.FIGURE_EIGHT,
                                  st.PHONE, st.EXTERNAL, st.CIRCLE])
def test_kill_is_accepted_from_any_state_sends_kill_then_goes_idle(code):
    sim = Sim() if code in (st.IDLE, st.TAKEOFF) else airborne_sim()
    sim.run(0.1)
    if code == st.EXTERNAL:
        sim.fsm.on_external_setpoint(sim.t, Setpoint(MODE_VELOCITY))
    if code != st.IDLE:
        assert sim.request(code)[0]
        sim.run(0.5)
    ok, message = sim.request(99)
    assert ok and 'KILL' in message
    first = sim.step()
    assert first.state == st.KILL and first.commands == ('kill',) and first.setpoint is None
    second = sim.step()
    assert second.state == st.IDLE and second.changed and second.setpoint is None
    assert 'killed' in second.message
    assert not sim.armed


def test_kill_is_repeated_for_a_second_then_stops():
    sim = airborne_sim()
    sim.request(99)
    t0 = sim.t
    sim.run(3.0)
    kills = [t - t0 for t, c in sim.commands if c == 'kill']
    assert kills[0] < DT and 4 <= len(kills) <= 7
    assert max(kills) <= 1.0 + DT


def test_kill_wins_over_the_phone():
    sim = airborne_sim()
    sim.request(17)
    phone = PhoneInput(PHONE_VELOCITY, velocity=(0.5, 0.0, 0.0), client_id='p', seq=1)
    sim.fsm.on_phone(sim.t, phone)
    sim.run(0.5)
    assert sim.request(99)[0]
    for k in range(2, 60):
        sim.fsm.on_phone(sim.t, dataclasses.replace(phone, seq=k))
        if k == 10:
            ok, _ = sim.fsm.on_phone(sim.t, PhoneInput(PHONE_HOVER, client_id='p', seq=100))
            assert not ok
        sim.step()
    assert sim.states()[-2:] == [st.KILL, st.IDLE]
    assert all(o.setpoint is None for o in sim.outputs[-50:])


def test_idle_is_refused_while_airborne_and_accepted_on_the_ground():
    sim = airborne_sim()
    ok, message = sim.request(0)
    assert not ok and 'airborne' in message and '3' in message and '99' in message
    assert sim.step().state == st.HOVER
    ground = Sim()
    ground.run(0.1)
    assert ground.request(1)[0]
    ground.run(0.1)
    assert ground.request(0)[0]
    assert ground.step().state == st.IDLE


def test_idle_publishes_no_setpoint():
    sim = Sim()
    assert all(sim.step().setpoint is None for _ in range(10))


# --------------------------------------------------------------- take-off

def test_take_off_needs_an_initialised_estimate_aided_by_vicon_or_gps_velocity():
    assert estimator_ready_for_takeoff(True, ESTIMATOR_STATUS_OK)
    assert not estimator_ready_for_takeoff(True, ESTIMATOR_STATUS_DEGRADED)   # Filter 1 alone
    assert not estimator_ready_for_takeoff(False, ESTIMATOR_STATUS_OK)
    assert not any(estimator_ready_for_takeoff(True, s) for s in (0, 1, 4))


def test_the_status_values_are_those_of_the_estimator_state_message():
    from vaa_msgs.msg import EstimatorState
    assert (ESTIMATOR_STATUS_OK, ESTIMATOR_STATUS_DEGRADED) == (
        EstimatorState.STATUS_OK, EstimatorState.STATUS_DEGRADED)


def test_take_off_is_refused_without_a_fresh_pose_or_a_healthy_estimator():
    sim = Sim()
    sim.pose = False
    sim.run(1.0)
    ok, message = sim.request(1)
    assert not ok and 'position' in message
    sim.pose, sim.estimator_ok = True, False
    sim.run(0.1)
    ok, message = sim.request(1)
    assert not ok and 'estimator' in message
    assert sim.step().state == st.IDLE


def test_take_off_waits_for_the_graph_at_speed_only_when_that_is_required():
    sim = Sim()
    sim.run(0.1)
    sim.fsm.on_graph_speed(False)
    assert not sim.fsm.takeoff_ready(sim.t)
    ok, message = sim.request(1)
    assert not ok and 'not running at speed' in message
    assert sim.step().state == st.IDLE
    sim.fsm.on_graph_speed(True)
    assert sim.fsm.takeoff_ready(sim.t)
    sim.fsm.on_graph_speed(None)                 # not required (no simulator)
    assert sim.fsm.takeoff_ready(sim.t)
    ok, _ = sim.request(1)
    assert ok


def test_take_off_arms_climbs_from_the_ground_and_hovers_by_itself_saying_so():
    sim = Sim(start=(0.3, -0.2, 0.0))
    sim.run(0.1)
    assert sim.request(1)[0]
    out = sim.step()
    assert out.commands == ('arm',)
    first = out.setpoint
    assert first.mode == MODE_POSITION_VELOCITY and first.frame == FRAME_WORLD
    assert np.allclose(first.position, (0.3, -0.2, 0.0))
    hover = sim.run_until(lambda o: o.state == st.HOVER, 15)
    assert 'hover height reached' in hover.message and hover.accepted_from == 'auto'
    assert hover.previous_state == st.TAKEOFF
    sim.run(3.0)
    assert abs(sim.p[2] + 1.0) < 0.05 and np.allclose(sim.p[:2], (0.3, -0.2), atol=0.02)
    assert [c for _, c in sim.commands] == ['arm']


def test_take_off_repeats_arm_and_gives_up_after_the_timeout_saying_so():
    sim = Sim(accept_arm=False)
    sim.run(0.1)
    assert sim.request(1)[0]
    out = sim.run_until(lambda o: o.state == st.IDLE, 10)
    arms = [t for t, c in sim.commands if c == 'arm']
    assert len(arms) >= 9                       # every 0.5 s for 5 s
    assert all(0.45 < b - a < 0.55 for a, b in zip(arms, arms[1:], strict=False))
    assert 'take-off abandoned' in out.message and '5 s' in out.message
    assert out.setpoint is None


def test_take_off_from_the_air_climbs_to_the_hover_height_then_hovers():
    sim = airborne_sim()
    sim.request(3)
    sim.run(1.5)
    assert sim.request(1)[0]
    sim.run_until(lambda o: o.state == st.HOVER, 15)
    sim.run(2.0)
    assert abs(sim.p[2] + 1.0) < 0.05


# ------------------------------------------------------------------ land

def test_land_descends_at_the_land_speed_at_the_current_xy_and_disarms_on_touchdown():
    sim = Sim(start=(0.5, 0.4, 0.0)).hover()
    xy = sim.p[:2].copy()
    sim.request(3)
    sim.run(2.0)
    sp = sim.outputs[-1].setpoint
    assert sp.velocity[2] == pytest.approx(0.4, abs=1e-6)
    assert np.allclose(sp.position[:2], xy, atol=0.02)
    out = sim.run_until(lambda o: o.state == st.IDLE, 15)
    assert 'landed and disarmed' in out.message
    assert [c for _, c in sim.commands].count('disarm') >= 1
    assert not sim.armed and abs(sim.p[2]) < 1e-9
    assert np.allclose(sim.p[:2], xy, atol=0.05)


def test_disarm_waits_for_the_touchdown_time_on_the_ground():
    sim = airborne_sim()
    sim.request(3)
    first_landed = None
    while sim.fsm.state == st.LAND and sim.t < 60:
        out = sim.step()
        if first_landed is None and sim.landed:
            first_landed = sim.t
        if 'disarm' in out.commands:
            assert sim.t - first_landed >= 1.0 - 2 * DT
            break
    assert first_landed is not None


def test_land_from_the_ground_disarmed_goes_idle_at_once():
    sim = Sim()
    sim.run(0.1)
    assert sim.request(3)[0]
    out = sim.step()
    assert out.state == st.IDLE and 'on the ground and disarmed' in out.message


def test_a_disarm_reported_in_flight_goes_idle_saying_so():
    sim = airborne_sim()
    sim.armed = False
    out = sim.run_until(lambda o: o.state == st.IDLE, 1)
    assert 'disarmed' in out.message


# ----------------------------------------------------------- trajectories

def test_the_figure_eight_flies_one_period_in_the_fence_then_hovers_saying_so():
    sim = airborne_sim()
    t0 = sim.t
    ok, message = sim.request(7)
    assert ok and 'about 12 s' in message
    out = sim.run_until(lambda o: o.state != st.FIGURE_EIGHT, 20)
    assert out.state == st.HOVER and 'figure8 done' in out.message
    assert 11.5 < sim.t - t0 < 12.6
    flown = np.array([o.setpoint.position for o in sim.outputs if o.state == st.FIGURE_EIGHT])
    assert flown[:, 0].max() - flown[:, 0].min() == pytest.approx(2.4, abs=0.05)
    assert flown[:, 1].max() - flown[:, 1].min() == pytest.approx(1.2, abs=0.05)
    assert np.all(np.abs(flown[:, :2]) <= 1.7)
    assert all(o.fence == () for o in sim.outputs if o.state == st.FIGURE_EIGHT)


def test_a_pattern_near_the_fence_is_moved_inside_it_first_and_says_so():
    sim = Sim(start=(1.4, 0.0, 0.0)).hover()
    ok, message = sim.request(7)
    assert ok and 'first moving' in message and 'fit the geofence' in message
    sim.run_until(lambda o: o.state == st.HOVER, 25)
    flown = np.array([o.setpoint.position for o in sim.outputs if o.state == st.FIGURE_EIGHT])
    assert flown[:, 0].max() <= 1.7 - 0.1 + 1e-6


@pytest.mark.parametrize('code', [st.COMPASS, st.CIRCLE, st.RECTANGLE, st.SHUTTLE_X,
                                  st.SHUTTLE_Y, st.STEPS_X, st.STEPS_Y])
def test_every_finite_trajectory_ends_in_hover_by_itself(code):
    sim = airborne_sim()
    assert sim.request(code)[0]
    out = sim.run_until(lambda o: o.state != code, 60)
    assert out.state == st.HOVER and f'{st.name_of(code)} done' in out.message


def test_velocity_steps_send_velocity_mode_setpoints():
    sim = airborne_sim()
    sim.request(st.STEPS_X)
    sim.run_until(lambda o: o.state != st.STEPS_X, 40)
    modes = {o.setpoint.mode for o in sim.outputs if o.state == st.STEPS_X}
    assert MODE_VELOCITY in modes
    speeds = [o.setpoint.velocity[0] for o in sim.outputs if o.state == st.STEPS_X]
    assert max(speeds) == pytest.approx(0.5, abs=1e-6)
    assert min(speeds) == pytest.approx(-0.5, abs=1e-6)


def test_the_shuttle_has_constant_speed_legs_along_its_axis():
    sim = airborne_sim()
    sim.request(st.SHUTTLE_Y)
    sim.run_until(lambda o: o.state != st.SHUTTLE_Y, 60)
    legs = np.array([o.setpoint.velocity for o in sim.outputs if o.state == st.SHUTTLE_Y])
    assert np.all(np.abs(legs[:, 0]) < 1e-9)
    cruising = np.isclose(np.abs(legs[:, 1]), 0.8, atol=1e-6)
    assert cruising.sum() * DT > 4 * 1.0          # >= 1 s at 0.8 m/s per leg, 4 legs


def test_waypoints_are_refused_until_loaded_then_flown():
    sim = airborne_sim()
    ok, message = sim.request(5)
    assert not ok and 'waypoint' in message
    sim.fsm.set_waypoints([Waypoint((0.5, 0.5, -1.2)), Waypoint((-0.5, 0.5, -0.8), dwell=0.0)])
    assert sim.request(5)[0]
    sim.run_until(lambda o: o.state == st.HOVER, 30)
    sim.run(3.0)
    assert np.allclose(sim.p, (-0.5, 0.5, -0.8), atol=0.05)


def test_hold_goes_back_to_the_pose_measured_at_the_request():
    sim = airborne_sim()
    sim.request(st.STEPS_X)
    sim.run(2.0)
    pose = sim.p.copy()
    assert sim.request(st.HOLD_POSE)[0]
    sim.run(8.0)
    assert np.allclose(sim.p, pose, atol=0.05)
    assert sim.fsm.state == st.HOLD_POSE


# -------------------------------------------------------------- external

def test_external_is_refused_until_a_fresh_setpoint_arrived():
    sim = airborne_sim()
    ok, message = sim.request(20)
    assert not ok and 'none received' in message and '/gs/setpoint/external' in message
    sim.fsm.on_external_setpoint(sim.t, Setpoint(MODE_VELOCITY))
    sim.run(1.0)
    ok, message = sim.request(20)
    assert not ok and 'ago' in message
    sim.fsm.on_external_setpoint(sim.t, Setpoint(MODE_VELOCITY))
    assert sim.request(20)[0]


def test_an_external_setpoint_with_mode_0_is_refused_saying_why():
    sim = Sim()
    ok, message = sim.fsm.on_external_setpoint(0.0, Setpoint(0))
    assert not ok and 'mode 0 (not set)' in message
    assert sim.fsm.message == message
    ok, _ = sim.fsm.request(20, 'test', 0.0)
    assert not ok


@pytest.mark.parametrize('setpoint, word', [
    (Setpoint(MODE_POSITION, position=(math.nan, 0.0, -1.0)), 'position'),
    (Setpoint(MODE_VELOCITY, velocity=(0.0, math.inf, 0.0)), 'velocity'),
    (Setpoint(MODE_VELOCITY, acceleration=(0.0, 0.0, math.nan)), 'acceleration'),
    (Setpoint(MODE_POSITION, yaw_mode=YAW_ANGLE, yaw=math.nan), 'yaw'),
    (Setpoint(MODE_VELOCITY, yaw_mode=YAW_RATE, yaw_rate=-math.inf), 'yaw_rate'),
    (Setpoint(7), 'mode 7'),
    (Setpoint(MODE_VELOCITY, frame=5), 'frame 5'),
    (Setpoint(MODE_VELOCITY, yaw_mode=9), 'yaw_mode 9'),
])
def test_an_invalid_external_setpoint_is_refused_naming_the_field(setpoint, word):
    reason = validate_setpoint(setpoint)
    assert reason is not None and word in reason
    ok, message = GroundStationFsm().on_external_setpoint(0.0, setpoint)
    assert not ok and word in message


def test_nan_in_a_field_the_mode_does_not_use_is_accepted():
    assert validate_setpoint(Setpoint(MODE_VELOCITY, position=(math.nan,) * 3)) is None
    assert validate_setpoint(Setpoint(MODE_POSITION, yaw=math.nan)) is None


def external_sim(yaw: float = 0.0) -> Sim:
    sim = airborne_sim(yaw=yaw)
    sim.fsm.on_external_setpoint(sim.t, Setpoint(MODE_VELOCITY))
    assert sim.request(20)[0]
    return sim


def test_external_heading_frame_velocity_is_forwarded_rotated_into_the_world_frame():
    sim = external_sim(yaw=math.pi / 2)
    sp_in = Setpoint(MODE_VELOCITY, FRAME_HEADING, velocity=(0.5, 0.0, 0.0))
    sim.fsm.on_external_setpoint(sim.t, sp_in)
    out = sim.step()
    assert out.setpoint.frame == FRAME_WORLD and out.setpoint.mode == MODE_VELOCITY
    assert np.allclose(out.setpoint.velocity, (0.0, 0.5, 0.0), atol=1e-9)
    assert out.setpoint.yaw_mode == YAW_ANGLE


def test_external_body_frame_uses_the_attitude():
    sim = external_sim()
    half = math.sqrt(0.5)
    sim.fsm.on_vehicle(sim.t, attitude=(half, 0.0, half, 0.0))   # pitched 90 deg up
    sim.fsm.on_external_setpoint(sim.t, Setpoint(MODE_VELOCITY, FRAME_BODY,
                                                 velocity=(0.5, 0.0, 0.0)))
    out = sim.fsm.step(sim.t)
    assert np.allclose(out.setpoint.velocity, (0.0, 0.0, -0.5), atol=1e-9)


def test_external_offsets_in_the_heading_frame_are_relative_to_the_vehicle():
    sim = external_sim(yaw=math.pi)
    here = sim.fsm.vehicle.position_ned.copy()
    sim.fsm.on_external_setpoint(sim.t, Setpoint(MODE_POSITION, FRAME_HEADING,
                                                 position=(0.5, 0.0, 0.0)))
    out = sim.fsm.step(sim.t)
    assert np.allclose(out.setpoint.position, here + (-0.5, 0.0, 0.0), atol=1e-6)


def test_external_setpoints_are_clamped_by_the_geofence_and_say_so():
    sim = external_sim()
    sim.fsm.on_external_setpoint(sim.t, Setpoint(MODE_POSITION, position=(5.0, -9.0, -3.0)))
    out = sim.fsm.step(sim.t)
    assert out.setpoint.position == (1.7, -1.7, -1.5)
    assert set(out.fence) == {'position.x', 'position.y', 'position.z'}
    assert 'geofence' in out.message and 'position.x' in out.message
    sim.fsm.on_external_setpoint(sim.t, Setpoint(MODE_POSITION_VELOCITY, position=(0, 0, -1),
                                                 velocity=(-6.0, 8.0, 3.0)))
    out = sim.fsm.step(sim.t + DT)
    assert math.hypot(*out.setpoint.velocity[:2]) == pytest.approx(3.0)
    assert out.setpoint.velocity[0] / out.setpoint.velocity[1] == pytest.approx(-0.75)
    assert out.setpoint.velocity[2] == pytest.approx(1.5)
    assert {'velocity.xy', 'velocity.z'} <= set(out.fence)


def test_external_yaw_hold_becomes_the_heading_at_entry():
    sim = external_sim(yaw=0.7)
    sim.fsm.on_external_setpoint(sim.t, Setpoint(MODE_VELOCITY, yaw_mode=YAW_HOLD))
    out = sim.fsm.step(sim.t)
    assert out.setpoint.yaw_mode == YAW_ANGLE and out.setpoint.yaw == pytest.approx(0.7)


def test_external_setpoints_stopping_holds_position_in_20_saying_so_and_resume():
    sim = external_sim()
    for _ in range(50):
        sim.fsm.on_external_setpoint(sim.t, Setpoint(MODE_VELOCITY, velocity=(0.4, 0.0, 0.0)))
        sim.step()
    assert sim.outputs[-1].setpoint.mode == MODE_VELOCITY
    quiet = sim.t
    out = sim.run_until(lambda o: o.setpoint.mode != MODE_VELOCITY, 2.0)
    assert 0.5 - DT <= sim.t - quiet <= 0.5 + 2 * DT
    assert out.state == st.EXTERNAL and 'stopped for 0.5 s: holding position' in out.message
    sim.run(3.0)
    assert np.linalg.norm(sim.v) < 0.05
    sim.fsm.on_external_setpoint(sim.t, Setpoint(MODE_VELOCITY, velocity=(-0.2, 0.0, 0.0)))
    out = sim.step()
    assert out.setpoint.mode == MODE_VELOCITY and 'resumed' in out.message


# ----------------------------------------------------------------- phone

def phone_sim(yaw: float = 0.0) -> Sim:
    sim = airborne_sim(yaw=yaw)
    assert sim.request(17)[0]
    return sim


class Phone:
    def __init__(self, sim: Sim, client: str = 'phone-1'):
        self.sim, self.client, self.seq = sim, client, 0

    def send(self, mode=PHONE_VELOCITY, **fields):
        self.seq += 1
        return self.sim.fsm.on_phone(self.sim.t, PhoneInput(mode, client_id=self.client,
                                                            seq=self.seq, **fields))

    def fly(self, seconds: float, **fields):
        for _ in range(int(round(seconds / DT))):
            self.send(**fields)
            self.sim.step()
        return self.sim.outputs[-1]


def test_phone_velocity_in_the_pilot_frame_is_sent_in_the_world_frame_slewed():
    sim = phone_sim(yaw=math.pi / 2)
    phone = Phone(sim)
    out = phone.fly(0.1, velocity=(1.0, 0.0, 0.0), yaw_lock=True)
    assert out.setpoint.mode == MODE_VELOCITY and out.setpoint.frame == FRAME_WORLD
    assert np.linalg.norm(out.setpoint.velocity) <= 2.0 * 0.1 + 1e-9   # slew 2 m/s^2
    out = phone.fly(1.0, velocity=(1.0, 0.0, 0.0), yaw_lock=True)
    assert np.allclose(out.setpoint.velocity, (0.0, 1.0, 0.0), atol=1e-6)


def test_phone_velocity_is_clamped_by_the_geofence():
    sim = phone_sim()
    phone = Phone(sim)
    out = phone.fly(3.0, velocity=(5.0, 4.0, 0.0), yaw_lock=True)
    assert math.hypot(*out.setpoint.velocity[:2]) <= 3.0 + 1e-9
    phone.fly(6.0, velocity=(1.0, 0.0, -1.0), yaw_lock=True)
    assert sim.p[0] <= 1.7 + 0.05 and sim.p[2] >= -1.5 - 0.05
    out = sim.outputs[-1]
    assert out.setpoint.velocity[0] <= math.sqrt(2 * 0.5 * max(0.0, 1.7 - sim.p[0])) + 0.02
    assert {'edge.x', 'edge.z'} & set(sum((o.fence for o in sim.outputs), ()))


def test_phone_yaw_angle_is_slewed_yaw_rate_is_limited_and_yaw_lock_keeps_the_heading():
    sim = phone_sim()
    phone = Phone(sim)
    out = phone.fly(0.5, yaw=1.0)
    assert out.setpoint.yaw_mode == YAW_ANGLE
    assert out.setpoint.yaw == pytest.approx(0.5, abs=0.03)         # 1 rad/s slew
    out = phone.fly(1.0, yaw=1.0)
    assert out.setpoint.yaw == pytest.approx(1.0)
    out = phone.fly(0.2, yaw_rate=5.0)
    assert out.setpoint.yaw_mode == YAW_RATE and out.setpoint.yaw_rate == 1.0
    heading = sim.yaw
    out = phone.fly(0.5, yaw=-2.0, yaw_rate=0.3, yaw_lock=True)
    assert out.setpoint.yaw_mode == YAW_ANGLE
    assert out.setpoint.yaw == pytest.approx(heading, abs=0.03)


def test_phone_timeout_holds_position_in_17_saying_so():
    sim = phone_sim()
    phone = Phone(sim)
    phone.fly(1.0, velocity=(0.5, 0.0, 0.0), yaw_lock=True)
    quiet = sim.t
    out = sim.run_until(lambda o: o.setpoint.mode != MODE_VELOCITY, 2.0)
    assert sim.t - quiet <= 0.5 + 2 * DT
    assert out.state == st.PHONE and 'phone commands stopped for 0.5 s' in out.message
    sim.run(1.0)
    assert sim.fsm.state == st.PHONE
    out = phone.fly(0.2, velocity=(0.0, 0.3, 0.0), yaw_lock=True)
    assert out.setpoint.mode == MODE_VELOCITY
    assert any('resumed' in n for o in sim.outputs[-12:] for n in o.notices)


def test_phone_position_mode_holds_position():
    sim = phone_sim()
    phone = Phone(sim)
    phone.fly(1.0, velocity=(0.6, 0.0, 0.0), yaw_lock=True)
    out = phone.fly(3.0, mode=PHONE_POSITION)
    assert out.setpoint.mode == MODE_POSITION_VELOCITY and 'position hold' in out.message
    assert np.linalg.norm(sim.v) < 0.05 and sim.fsm.state == st.PHONE


def test_phone_disconnect_goes_to_hover_and_stays_there():
    sim = phone_sim()
    phone = Phone(sim)
    phone.fly(0.5, velocity=(0.3, 0.0, 0.0), yaw_lock=True)
    changed, message = sim.fsm.on_phone_disconnected(sim.t, 'phone-1')
    assert changed and 'disconnected' in message and 'until told otherwise' in message
    out = phone.fly(1.0, velocity=(0.3, 0.0, 0.0), yaw_lock=True)
    assert out.state == st.HOVER and out.setpoint.mode == MODE_POSITION_VELOCITY


def test_phone_hover_and_land_buttons_request_2_and_3_once_per_press():
    sim = phone_sim()
    phone = Phone(sim)
    ok, message = phone.send(PHONE_HOVER)
    assert ok and 'accepted 2 hover (phone)' in message
    ok, message = phone.send(PHONE_HOVER)
    assert ok and message == ''
    sim.request(17)
    ok, message = phone.send(PHONE_LAND)
    assert ok and 'accepted 3 land (phone)' in message
    assert sim.step().state == st.LAND


def test_phone_commands_outside_17_do_not_move_the_vehicle():
    sim = airborne_sim()
    phone = Phone(sim)
    out = phone.fly(1.0, velocity=(1.0, 0.0, 0.0))
    assert out.state == st.HOVER and out.setpoint.mode == MODE_POSITION_VELOCITY
    assert np.linalg.norm(sim.v) < 0.05


def test_phone_commands_with_nan_or_an_unknown_mode_are_refused_and_duplicates_dropped():
    fsm = GroundStationFsm()
    ok, message = fsm.on_phone(0.0, PhoneInput(PHONE_VELOCITY, velocity=(math.nan, 0, 0)))
    assert not ok and 'not finite' in message
    ok, message = fsm.on_phone(0.0, PhoneInput(9))
    assert not ok and 'mode 9' in message
    assert fsm.on_phone(0.0, PhoneInput(PHONE_NONE, client_id='a', seq=5))[0]
    assert fsm.on_phone(0.0, PhoneInput(PHONE_NONE, client_id='a', seq=5)) == (False, '')
    assert fsm.on_phone(0.0, PhoneInput(PHONE_NONE, client_id='b', seq=5))[0]


# ------------------------------------------------------------ continuity

def accel_bound(params: FsmParams) -> float:
    t = params.trajectory
    w8 = 2 * math.pi / t.figure8_period
    a8 = (math.hypot(t.figure8_x, 4 * t.figure8_y) * w8 ** 2
          + math.hypot(t.figure8_x, 2 * t.figure8_y) * 1.5 * w8 / t.curve_ramp)
    wc = 2 * math.pi / t.circle_period
    ac = t.circle_radius * wc ** 2 + t.circle_radius * 1.5 * wc / t.curve_ramp
    return max(t.accel, t.brake_accel, params.velocity_slew, a8, ac)


def check_continuity(sim: Sim, bound: float) -> int:
    """Between consecutive setpoints: |dv| <= a dt and |dp| <= (|v| + a dt) dt.

    Where the fence acts, a velocity component may instead be cut towards zero
    (the face), or change at up to EDGE_BOUND (its stopping curve moves with the
    vehicle); near a face a brake may decelerate at up to the fence's accel_max.
    A position-mode setpoint after a velocity-only one starts at the vehicle's
    position as last measured (one step old at most), clamped into the fence.
    Returns the number of pairs checked.
    """
    fence = FsmParams().fence
    lo, hi = np.array(fence.box).T
    previous, previous_out, checked = None, None, 0
    last_here = None
    for out, here in zip(sim.outputs, sim.positions, strict=True):
        sp = out.setpoint
        if sp is None or out.state == st.EXTERNAL:
            previous, last_here = None, here
            continue
        if previous is not None:
            fenced = bool(out.fence or previous_out.fence)
            dv = np.linalg.norm(np.subtract(sp.velocity, previous.velocity))
            if fenced:       # the fence may cut a component towards a face (never grow it)
                for new, old in zip(sp.velocity, previous.velocity, strict=True):
                    cut = abs(new) <= abs(old) + 1e-9 and new * old >= 0
                    assert cut or abs(new - old) <= EDGE_BOUND * DT, (out.name, new, old)
            else:
                near = min(min(abs(c - lo_i), abs(hi_i - c)) for c, lo_i, hi_i in
                           zip(previous.position, lo, hi, strict=True)) < NEAR_FACE
                limit = max(bound, fence.accel_max) if near else bound
                assert dv <= limit * DT * 1.02 + 1e-9, (out.state, out.name, dv / DT)
            speed = max(np.linalg.norm(sp.velocity), np.linalg.norm(previous.velocity))
            step = (speed + bound * DT) * DT * 1.02 + 1e-9
            if sp.uses_position and previous.uses_position:
                dp = np.linalg.norm(np.subtract(sp.position, previous.position))
                assert dp <= step, (out.state, out.name, dp / DT)
            elif sp.uses_position:      # (a vehicle beyond a face: its projection on it)
                dp = min(np.linalg.norm(np.subtract(sp.position, np.clip(p, lo, hi)))
                         for p in (here, last_here))
                assert dp <= step, (out.state, out.name, 'from velocity mode', dp)
            checked += 1
        previous, previous_out, last_here = sp, out, here
    return checked


def test_the_acceleration_bound_is_the_documented_one_for_the_defaults():
    assert accel_bound(FsmParams()) == pytest.approx(2.0, abs=0.15)


@pytest.mark.parametrize('seed', range(6))
def test_setpoints_never_jump_across_random_transitions(seed):
    rng = random.Random(seed)
    sim = Sim()
    sim.run(0.1)
    sim.request(1)
    phone = Phone(sim)
    codes = [st.HOVER, st.LAND, st.TAKEOFF, st.COMPASS, st.HOLD_POSE, st.FIGURE_EIGHT,
             st.SHUTTLE_X, st.SHUTTLE_Y, st.RECTANGLE, st.CIRCLE, st.STEPS_X, st.STEPS_Y,
             st.PHONE]
    for _ in range(25):
        code = rng.choice(codes)
        sim.request(code)
        velocity = (rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-0.5, 0.5))
        for _ in range(int(rng.uniform(0.2, 4.0) / DT)):
            if sim.fsm.state == st.PHONE and rng.random() < 0.8:
                phone.send(velocity=velocity, yaw=rng.uniform(-3, 3))
            sim.step()
    assert check_continuity(sim, accel_bound(FsmParams())) > 1000
    assert len({o.state for o in sim.outputs}) >= 6


def test_every_setpoint_sent_is_inside_the_fence():
    sim = Sim(start=(1.6, -1.6, 0.0)).hover()
    for code in (st.FIGURE_EIGHT, st.CIRCLE, st.SHUTTLE_X, st.RECTANGLE, st.COMPASS):
        sim.request(code)
        sim.run(5.0)
    for out in sim.outputs:
        if out.setpoint is not None:
            x, y, z = out.setpoint.position
            assert abs(x) <= 1.7 and abs(y) <= 1.7 and -1.5 <= z <= 0.0


# ------------------------------------------------------------- parameters

def test_parameters_build_the_params_and_refuse_out_of_range_values():
    params = params_from_values({'hover_height': 1.2, 'fence_x': 2.0, 'phone_timeout': 0.3,
                                 'shuttle_cycles': 3})
    assert params.trajectory.hover_height == 1.2 and params.fence.x_max == 2.0
    assert params.phone_timeout == 0.3 and params.trajectory.shuttle_cycles == 3
    with pytest.raises(ValueError, match='hover_height'):
        params_from_values({'hover_height': 50.0})
    with pytest.raises(ValueError, match='unknown parameter'):
        params_from_values({'hover': 1.0})
    with pytest.raises(ValueError, match='altitude'):
        params_from_values({'fence_altitude_min': 1.0, 'fence_altitude_max': 0.5})


def test_every_parameter_default_is_inside_its_range():
    for spec in PARAMETERS:
        assert spec.low <= default_value(spec) <= spec.high, spec.name
    assert params_from_values({s.name: default_value(s) for s in PARAMETERS}) == FsmParams()


def test_a_higher_hover_height_parameter_is_flown():
    sim = Sim(params=params_from_values({'hover_height': 1.3})).hover()
    sim.run(2.0)
    assert abs(sim.p[2] + 1.3) < 0.05
