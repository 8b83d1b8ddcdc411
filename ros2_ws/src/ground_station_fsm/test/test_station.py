"""The ground station's session on plain values: what each input and each step does."""

import threading
from pathlib import Path

import numpy as np
import pytest

from ground_station_fsm import session as ses
from ground_station_fsm import states as st
from ground_station_fsm.machine import ESTIMATOR_STATUS_OK, GroundStationFsm, parameter_rows
from ground_station_fsm.station import Station
from ground_station_fsm.usage import NODE_PARAMETERS

WAYPOINTS = 'waypoints:\n  - [1.0, 0.0, -1.0]\n  - [0.0, 1.0, -1.0]\n'
HOVERING = (np.zeros(3), 0.0, (1.0, 0.0, 0.0, 0.0))     # velocity, yaw, attitude of an estimate


def node_values(**changes):
    values = {name: default for name, default, *_ in NODE_PARAMETERS}
    return {**values, **changes}


def machine_values(**changes):
    return {**{name: default for name, default, *_ in parameter_rows()}, **changes}


class Lines(list):
    def __call__(self, text):
        self.append(text)


def read_text(path):
    return Path(path).read_text(encoding='utf-8')


def station(**node_changes):
    said = Lines()
    return Station.from_parameters(machine_values(), node_values(**node_changes), said,
                                   read_text), said


def ready(s: Station, now: float) -> None:
    """An aided estimate, a mocap pose and a disarmed, landed controller at ``now``."""
    s.on_estimator(now, True, ESTIMATOR_STATUS_OK, lambda: HOVERING)
    s.on_controller(now, armed=False, landed=True)
    s.step(now, [], (np.zeros(3), 0.0, now))


def airborne(s: Station, now: float) -> None:
    s.on_controller(now, armed=True, landed=False)


def test_an_estimate_is_decoded_only_when_it_is_used_at_most_at_50_hz():
    s, said = station()
    decoded = []

    def estimate():
        decoded.append(1)
        return HOVERING

    for k in range(20):                       # 200 Hz for 0.1 s
        s.on_estimator(k * 0.005, True, ESTIMATOR_STATUS_OK, estimate)
    assert len(decoded) == 5
    assert said == ['vehicle: estimator healthy (aided by Vicon/GPS velocity)']


def test_an_estimate_without_an_attitude_makes_the_estimator_not_ok():
    s, said = station()
    s.on_estimator(0.0, True, ESTIMATOR_STATUS_OK, lambda: None)
    assert not s.machine.vehicle.estimator_ok


def test_a_pose_is_taken_and_announced_once_and_said_stale_after_the_timeout():
    s, said = station()
    s.step(1.0, [], (np.array([1.0, 2.0, -0.5]), 0.3, 0.99))
    s.step(1.1, [], (np.array([1.0, 2.0, -0.5]), 0.3, 1.09))
    assert said == ['vehicle: mocap pose received']
    assert s.machine.vehicle.position_ned == pytest.approx([1.0, 2.0, -0.5])
    s.step(1.1 + s.watch.pose_timeout_s + 0.1, [])
    assert said[-1].startswith('vehicle: no mocap pose for ')


def test_terminal_items_are_handled_in_order_and_a_mark_after_the_lines_before_it():
    s, said = station()
    event = threading.Event()
    seen_at_mark = []

    def set_later():
        seen_at_mark.append(list(said))
        threading.Event.set(event)

    marked = ses.Mark(event)
    event.set = set_later                     # record what had been said when it was set
    s.step(0.0, [ses.Say('one'), ses.RequestState(st.HOVER), marked, ses.Say('two')])
    assert said[0] == 'one' and said[1].startswith('refused 2 hover (terminal)')
    assert seen_at_mark == [said[:2]] and said[2] == 'two'
    assert event.is_set()


def test_q_on_the_ground_stops_and_the_lines_after_it_are_not_read():
    s, said = station()
    s.step(0.0, [ses.Quit(), ses.Say('never')])
    assert said == ['quitting']
    assert s.after_step(s.last, 0.0) is True


def test_q_airborne_requests_a_landing_and_stops_after_touchdown():
    s, said = station()
    ready(s, 0.0)
    s.request(st.TAKEOFF, 'test', 0.1)
    airborne(s, 0.2)
    out = s.step(0.2, [ses.LandThenQuit()])
    assert said[-1] == 'quitting after touchdown' and s.machine.state == st.LAND
    assert s.after_step(out, 0.2) is False
    s.on_controller(5.0, armed=True, landed=True)
    s.on_controller(5.0, armed=False, landed=True)
    out = s.step(5.0, [])
    while out.state != st.IDLE and out.time_in_state < 30.0:
        out = s.step(5.0 + out.time_in_state + 0.02, [])
    assert out.state == st.IDLE
    assert s.after_step(out, 6.0) is True and said[-1] == 'landed: quitting'


def test_a_request_of_5_reads_the_waypoint_file_again_and_a_bad_one_is_refused(tmp_path):
    path = tmp_path / 'waypoints.yaml'
    path.write_text(WAYPOINTS, encoding='utf-8')
    s, said = station(waypoint_file=str(path))
    ready(s, 0.0)
    s.request(st.TAKEOFF, 'test', 0.1)
    airborne(s, 0.2)
    path.write_text('waypoints: []\n', encoding='utf-8')
    s.request(st.WAYPOINTS, 'terminal', 0.3)
    assert said[-1] == (f'refused 5 waypoints (terminal): waypoint_file {path}: '
                        '"waypoints" must be a non-empty list')
    assert s.machine.message == said[-1] and s.machine.state != st.WAYPOINTS


def test_a_bad_waypoint_file_at_start_is_a_value_error_naming_the_file(tmp_path):
    missing = tmp_path / 'none.yaml'
    with pytest.raises(ValueError, match=f'waypoint_file {missing}: No such file'):
        station(waypoint_file=str(missing))


def test_a_bad_machine_parameter_is_a_value_error():
    with pytest.raises(ValueError):
        Station.from_parameters(machine_values(nonexistent=1.0), node_values(), Lines(),
                                read_text)


def test_with_require_sim_at_speed_take_off_waits_for_a_fresh_sim_status_at_speed():
    s, said = station(require_sim_at_speed=True)
    ready(s, 0.0)
    assert said[-1] == 'graph: not at speed yet (no /sim/status): take-off waits'
    assert not s.machine.takeoff_ready(0.0)
    s.on_sim_status(0.5, True, 2.5)
    ready(s, 0.6)
    assert said[-1].startswith('graph: at speed (x2.50 real time')
    assert s.machine.takeoff_ready(0.6)
    s.on_sim_status(0.7, False, 0.8)
    s.step(0.8, [])
    assert said[-1].startswith('graph: not at speed yet (the simulator counts')
    assert not s.machine.takeoff_ready(0.8)
    s.on_sim_status(0.9, True, 1.0)
    s.step(1.0, [])
    s.step(1.0 + ses.SIM_STATUS_TIMEOUT_S + 0.1, [])          # no /sim/status since
    assert said[-1] == 'graph: not at speed yet (no /sim/status): take-off waits'


def test_a_phone_silent_past_the_timeout_in_17_makes_the_vehicle_hover():
    from ground_station_fsm.machine import PHONE_VELOCITY, PhoneInput

    s, said = station()
    ready(s, 0.0)
    s.request(st.TAKEOFF, 'test', 0.1)
    airborne(s, 0.2)
    s.step(0.2, [], (np.zeros(3), 0.0, 0.2))
    stick = PhoneInput(PHONE_VELOCITY, (0.0, 0.0, 0.0), 0.0, 0.0, False, 'phone-1', 1)
    s.on_phone(0.3, stick)
    s.request(st.PHONE, 'phone', 0.3)
    assert s.machine.state == st.PHONE
    silent_until = 0.3 + node_values()['phone_disconnect_timeout']
    s.step(silent_until - 0.05, [], (np.zeros(3), 0.0, silent_until - 0.05))
    assert s.machine.state == st.PHONE
    s.step(silent_until + 0.05, [], (np.zeros(3), 0.0, silent_until + 0.05))
    assert s.machine.state == st.HOVER
    assert said[-1].endswith('phone disconnected: hovering (2) until told otherwise')


def test_a_refused_external_setpoint_is_said_when_new_and_then_every_2_s():
    from ground_station_fsm.trajectories import Setpoint

    s, said = station()
    bad = Setpoint(0, 0, (float('nan'),) * 3, (0.0,) * 3, (0.0,) * 3, 0, 0.0, 0.0)
    for wall in (10.0, 10.5, 12.1):
        s.on_external_setpoint(3.0, bad, wall)
    assert len([line for line in said if line.startswith('external setpoint refused')]) == 2


def test_ctrl_c_before_the_first_step_stops_at_once_and_time_in_state_runs_on():
    s, said = station()
    assert s.on_sigint() is True
    s2, _ = station()
    out = s2.step(2.0, [])
    assert s2.time_in_state(2.5) == pytest.approx(out.time_in_state + 0.5)


def test_a_station_built_directly_has_no_waypoint_loader_and_starts_idle():
    s = Station(GroundStationFsm(), Lines(), pose_timeout_s=0.5, phone_timeout_s=2.0)
    assert s.step(0.0, []).state == st.IDLE and s.last is not None


def test_with_wait_for_recorder_take_off_waits_until_the_recorder_hears_the_graph():
    s, said = station(wait_for_recorder='rosbag2_recorder')
    assert s.waits_for_recorder
    ready(s, 0.0)
    assert not s.machine.takeoff_ready(0.0)
    s.request(st.TAKEOFF, 'terminal', 0.0)
    assert said[-1].startswith('refused 1 takeoff (terminal): the bag recorder does not hear')
    assert s.machine.state == st.IDLE
    s.on_recorder(True)
    assert said[-1] == 'recording: the bag recorder hears the FSM and the vehicle'
    assert not s.waits_for_recorder
    s.on_recorder(False)                      # once heard, it stays heard (no more queries)
    ready(s, 0.1)
    assert s.machine.takeoff_ready(0.1)
    s.request(st.TAKEOFF, 'terminal', 0.1)
    assert s.machine.state == st.TAKEOFF


def test_without_wait_for_recorder_the_recorder_is_never_asked_about():
    s, said = station()
    assert not s.waits_for_recorder and s.machine.vehicle.recording is None
