"""The state table agrees with the codes other packages record for it."""

from ground_station_fsm import states


def test_the_simulators_mission_phases_name_the_fsm_states_they_fly_like():
    """vaa_sim records a batch mission's phases as /gs/fsm/state with these codes."""
    from vaa_sim.mission import ACTIONS, FSM_STATES

    by_code = {info.code: info.name for info in states.TABLE}
    assert set(ACTIONS) - {'shuttle'} <= set(FSM_STATES)
    assert {'shuttle_x', 'shuttle_y', 'idle'} <= set(FSM_STATES)
    for action, (code, name) in FSM_STATES.items():
        assert by_code[code] == name, action
