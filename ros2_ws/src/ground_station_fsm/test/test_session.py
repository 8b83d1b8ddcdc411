"""The ground-station node's session rules: terminal items, waits, quitting, vehicle inputs."""

import threading

import pytest

from ground_station_fsm import session as ses
from ground_station_fsm import states as st
from ground_station_fsm import terminal as term


def never_asked():
    raise AssertionError('the quit question must not be asked here')


def test_a_state_line_becomes_a_request_and_help_and_errors_become_lines_to_say():
    assert ses.item_of_command(term.parse_line('7'), False, True, never_asked) == \
        ses.RequestState(7)
    assert ses.item_of_command(term.parse_line('help'), False, True, never_asked) == \
        ses.Say(st.table_text())
    said = ses.item_of_command(term.parse_line('fly'), False, True, never_asked)
    assert isinstance(said, ses.Say) and said.text.startswith('input error: ')
    assert ses.item_of_command(term.parse_line('# note'), False, True, never_asked) is None


def test_q_on_the_ground_quits_and_airborne_lands_first_asking_only_on_a_tty():
    quit_line = term.parse_line('q')
    assert ses.item_of_command(quit_line, False, True, never_asked) == ses.Quit()
    assert ses.item_of_command(quit_line, True, False, never_asked) == ses.LandThenQuit()
    assert ses.item_of_command(quit_line, True, True, lambda: True) == ses.LandThenQuit()
    assert ses.item_of_command(quit_line, True, True, lambda: False) == ses.Say('not quitting')


def test_a_countdown_runs_on_node_time_from_its_first_nonzero_reading():
    countdown = ses.Countdown(2.0, 0.0, wall=100.0)        # simulated time not begun
    assert countdown.left(0.0, 100.5) == 2.0
    assert countdown.left(5.0, 101.0) == 2.0                # first /clock: counts from here
    assert countdown.left(6.5, 101.5) == pytest.approx(0.5)
    assert countdown.left(8.0, 102.0) == 0.0


def test_a_countdown_gives_up_after_ten_times_its_length_plus_10_s_of_wall_time():
    countdown = ses.Countdown(1.0, 3.0, wall=100.0)
    assert countdown.left(3.0, 119.9) == 1.0                # the simulation has stopped
    assert countdown.left(3.0, 120.0) == 0.0


def test_a_wait_is_over_in_its_state_or_when_take_off_would_be_accepted():
    assert ses.wait_reached(term.Wait(2), st.HOVER, ready=False)
    assert not ses.wait_reached(term.Wait(2), st.IDLE, ready=True)
    assert ses.wait_reached(term.Wait(None), st.IDLE, ready=True)
    assert ses.wait_target_text(term.Wait(None)) == 'take-off readiness'
    assert ses.wait_target_text(term.Wait(7)) == 'state 7'


def test_quit_on_the_ground_stops_at_once_and_airborne_lands_then_stops_after_touchdown():
    ground = ses.QuitPolicy()
    assert ground.on_quit(airborne=False) == ses.QuitStep(('quitting',), None, True)
    airborne = ses.QuitPolicy()
    step = airborne.on_quit(airborne=True)
    assert step.land_source == 'terminal' and not step.stop
    assert not airborne.after_step(st.LAND, airborne=True).stop
    assert airborne.after_step(st.IDLE, airborne=False) == ses.QuitStep(
        ('landed: quitting',), None, True)


def test_the_first_ctrl_c_lands_an_airborne_vehicle_and_the_second_stops_at_once():
    policy = ses.QuitPolicy()
    assert policy.on_sigint(stepped=True, airborne=True) is False
    step = policy.after_step(st.HOVER, airborne=True)
    assert step.land_source == 'Ctrl-C' and not step.stop
    assert step.say == ('Ctrl-C: landing first, then quitting (Ctrl-C again: quit now)',)
    assert policy.on_sigint(stepped=True, airborne=True) is True
    assert ses.QuitPolicy().on_sigint(stepped=False, airborne=True) is True   # before a step


def test_ctrl_c_on_the_ground_stops_at_once_without_waiting_for_a_step():
    # with use_sim_time a step may never come again: the simulator's /clock stopped first
    assert ses.QuitPolicy().on_sigint(stepped=True, airborne=False) is True


def test_a_pending_ctrl_c_on_the_ground_stops_at_the_next_step():
    policy = ses.QuitPolicy()
    policy.on_sigint(stepped=True, airborne=True)      # airborne when it came ...
    assert policy.after_step(st.IDLE, airborne=False) == ses.QuitStep((), None, True)


def test_the_mocap_pose_is_announced_when_it_starts_and_when_it_goes_stale():
    watch = ses.VehicleWatch(pose_timeout_s=0.5, phone_timeout_s=2.0)
    assert watch.pose_check(1.0) is None                          # never had one
    assert watch.pose(1.0) == 'vehicle: mocap pose received'
    assert watch.pose(1.1) is None
    assert watch.pose_check(1.6) is None
    assert watch.pose_check(1.61) == 'vehicle: no mocap pose for 0.5 s'
    assert watch.pose_check(5.0) is None                          # said once
    assert watch.pose(5.0) == 'vehicle: mocap pose received'


def test_a_phone_silent_for_longer_than_the_timeout_is_gone_once():
    watch = ses.VehicleWatch(0.5, phone_timeout_s=2.0)
    watch.phone('a', 1.0)
    watch.phone('b', 2.0)
    assert watch.phones_gone(3.0) == []
    assert watch.phones_gone(3.5) == ['a']
    assert watch.phones_gone(10.0) == ['b'] and watch.phones_gone(20.0) == []


def test_estimates_are_used_at_50_hz_unless_their_health_changes():
    watch = ses.VehicleWatch(0.5, 2.0)
    assert watch.estimator(1.0, True) == (True, True)
    assert watch.estimator(1.01, True) == (False, False)
    assert watch.estimator(1.02, True) == (True, False)
    assert watch.estimator(1.021, False) == (True, True)


def test_the_graph_speed_is_said_on_the_ground_when_it_changes():
    watch = ses.VehicleWatch(0.5, 2.0)
    at_speed, text = watch.graph_speed(10.0, None, on_ground_idle=True)
    assert not at_speed and text == 'graph: not at speed yet (no /sim/status): take-off waits'
    assert watch.graph_speed(10.1, None, True) == (False, None)
    at_speed, text = watch.graph_speed(10.2, (10.0, True, 0.97), True)
    assert at_speed and text.startswith('graph: at speed (x0.97 real time')
    assert watch.graph_speed(12.5, (10.0, True, 0.97), False) == (False, None)   # stale, flying


def test_a_refused_external_setpoint_is_said_when_new_or_every_2_s():
    watch = ses.VehicleWatch(0.5, 2.0)
    assert watch.refusal('mode 0', 1.0)
    assert not watch.refusal('mode 0', 2.9)
    assert watch.refusal('frame 7', 3.0)
    assert watch.refusal('frame 7', 5.0)


def test_the_estimator_lines_name_the_status_take_off_needs():
    assert ses.estimator_text(True, True, 2, 2) == \
        'vehicle: estimator healthy (aided by Vicon/GPS velocity)'
    assert 'status 3; take-off needs 2' in ses.estimator_text(False, True, 3, 2)


def test_a_mark_carries_the_event_the_terminal_thread_waits_for():
    event = threading.Event()
    ses.Mark(event).event.set()
    assert event.is_set()
    assert 'stdin closed: staying in state 2 hover' in ses.closed_text(st.HOVER)
