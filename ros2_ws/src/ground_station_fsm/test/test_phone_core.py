"""The phone bridge's rules: pair first, one pilot, floods dropped, the deadman stops it."""

from __future__ import annotations

import json

import pytest

from ground_station_fsm import phone_core as core
from ground_station_fsm import phone_protocol as proto
from ground_station_fsm.phone_core import BridgeCore, BridgeParams, Close, Publish, Request, Send

TOKEN = 'secret-token-1'


def hello(token: str = TOKEN, name: str = 'phone') -> str:
    return json.dumps({'type': 'hello', 'token': token, 'protocol': 1, 'client': name})


def tilt(seq: int, forward: float = 0.3, right: float = 0.0) -> str:
    return json.dumps({'type': 'control', 'seq': seq, 'tilt': {'forward': forward,
                                                                'right': right}})


def of(kind, actions):
    return [a for a in actions if isinstance(a, kind)]


def paired(bridge: BridgeCore, now: float = 0.0, name: str = 'phone') -> int:
    number, _ = bridge.connect(now)
    actions = bridge.receive(number, hello(name=name), now)
    assert of(Send, actions)[0].message['of'] == 'hello'
    return number


def test_nothing_but_hello_is_accepted_before_pairing():
    bridge = BridgeCore(TOKEN)
    number, _ = bridge.connect(0.0)
    actions = bridge.receive(number, tilt(1), 0.1)
    assert of(Publish, actions) == []
    assert of(Send, actions)[0].message == {'type': 'error', 'field': 'type',
                                            'reason': 'pair first: send hello with the token'}
    assert of(Publish, bridge.receive(number, '{"type":"button","name":"takeoff"}', 0.2)) == []
    assert of(Request, bridge.receive(number, '{"type":"button","name":"takeoff"}', 0.2)) == []


def test_a_wrong_token_is_refused_and_the_connection_closed():
    bridge = BridgeCore(TOKEN)
    number, _ = bridge.connect(0.0)
    actions = bridge.receive(number, hello('guess'), 0.0)
    assert of(Send, actions)[0].message['field'] == 'token'
    assert of(Close, actions) == [Close(number, core.CLOSE_POLICY, 'wrong pairing token')]
    assert bridge.pilot is None


def test_a_connection_that_never_pairs_is_closed_after_auth_timeout():
    bridge = BridgeCore(TOKEN, params=BridgeParams(auth_timeout=5.0))
    number, _ = bridge.connect(0.0)
    assert of(Close, bridge.tick(4.9)) == []
    assert of(Close, bridge.tick(5.1)) == [Close(number, core.CLOSE_POLICY, 'no hello in time')]


def test_the_pilots_tilt_becomes_a_velocity_command_with_increasing_seq():
    bridge = BridgeCore(TOKEN)
    number = paired(bridge)
    first = of(Publish, bridge.receive(number, tilt(1), 0.1))
    second = of(Publish, bridge.receive(number, tilt(2, forward=0.0, right=0.3), 0.2))
    assert first[0].command.velocity_c[0] > 0 and first[0].command.velocity_c[1] == 0
    assert second[0].command.velocity_c[1] > 0 and second[0].command.velocity_c[0] == 0
    assert first[0].client_id == second[0].client_id == 'phone#1'
    assert second[0].seq == first[0].seq + 1


def test_only_one_pilot_flies_and_takeover_moves_the_controls():
    bridge = BridgeCore(TOKEN)
    first, second = paired(bridge, name='a'), paired(bridge, name='b')
    assert bridge.role_of(first) == 'pilot' and bridge.role_of(second) == 'viewer'
    actions = bridge.receive(second, tilt(1), 0.1)
    assert of(Publish, actions) == []
    assert 'view only' in of(Send, actions)[0].message['reason']
    assert of(Request, bridge.receive(second, '{"type":"button","name":"land"}', 0.1)) == []
    actions = bridge.receive(second, '{"type":"takeover"}', 0.2)
    assert bridge.role_of(second) == 'pilot' and bridge.role_of(first) == 'viewer'
    assert {'type': 'role', 'role': 'viewer', 'pilot': 'b#2'} in \
        [a.message for a in of(Send, actions) if a.client == first]
    assert of(Publish, bridge.receive(first, tilt(5), 0.3)) == []
    assert of(Publish, bridge.receive(second, tilt(2), 0.3))


def test_buttons_request_their_fsm_states():
    bridge = BridgeCore(TOKEN)
    number = paired(bridge)
    for name, state in proto.BUTTONS.items():
        requests = of(Request, bridge.receive(number, json.dumps({'type': 'button',
                                                                  'name': name}), 1.0))
        assert requests == [Request(state, 'phone phone#1')]


def test_stale_or_repeated_seq_is_refused():
    bridge = BridgeCore(TOKEN)
    number = paired(bridge)
    assert of(Publish, bridge.receive(number, tilt(5), 0.1))
    actions = bridge.receive(number, tilt(5), 0.2)
    assert of(Publish, actions) == [] and of(Send, actions)[0].message['field'] == 'seq'
    assert of(Publish, bridge.receive(number, tilt(4), 0.3)) == []


def test_a_flood_is_dropped_before_parsing_and_counted():
    bridge = BridgeCore(TOKEN, params=BridgeParams(max_message_rate=50, burst=10,
                                                   max_error_rate=5))
    pilot = paired(bridge, name='pilot')
    attacker, _ = bridge.connect(0.0)
    sent_errors = 0
    for i in range(1000):                       # 1000 bad frames in 1 s
        actions = bridge.receive(attacker, '{"type": "garbage"', i / 1000)
        assert of(Publish, actions) == [] and of(Request, actions) == []
        sent_errors += len(of(Send, actions))
    client = bridge.clients[attacker]
    assert client.dropped >= 1000 - 10 - 50 - 1
    assert sent_errors <= 5 + 5 + 1
    assert of(Publish, bridge.receive(pilot, tilt(1), 1.0))     # the pilot is not affected


def test_commands_faster_than_max_command_rate_wait_for_the_next_tick():
    bridge = BridgeCore(TOKEN, params=BridgeParams(max_command_rate=50))
    number = paired(bridge)
    assert of(Publish, bridge.receive(number, tilt(1, 0.2), 1.000))
    assert of(Publish, bridge.receive(number, tilt(2, 0.3), 1.005)) == []
    assert of(Publish, bridge.receive(number, tilt(3, 0.4), 1.010)) == []
    later = of(Publish, bridge.tick(1.021))
    assert len(later) == 1
    assert later[0].command == proto.command_from_control(proto.parse(tilt(3, 0.4)),
                                                          bridge.mapping)


def test_the_deadman_sends_zero_velocity_when_the_pilot_goes_quiet():
    bridge = BridgeCore(TOKEN, params=BridgeParams(deadman_timeout=0.5, deadman_period=0.1))
    number = paired(bridge)
    assert of(Publish, bridge.receive(number, tilt(1), 1.0))[0].command.velocity_c[0] > 0
    assert of(Publish, bridge.tick(1.4)) == []
    zero = of(Publish, bridge.tick(1.51))
    assert [p.command for p in zero] == [proto.ZERO_COMMAND]
    assert bridge.deadman_active()
    assert of(Publish, bridge.tick(1.55)) == []                  # every deadman_period
    assert [p.command for p in of(Publish, bridge.tick(1.62))] == [proto.ZERO_COMMAND]
    assert of(Publish, bridge.receive(number, tilt(2), 1.7))[0].command.velocity_c[0] > 0
    assert not bridge.deadman_active()


def test_the_pilot_leaving_in_phone_state_asks_the_fsm_to_hover():
    bridge = BridgeCore(TOKEN)
    number = paired(bridge)
    bridge.fsm_state = core.PHONE_STATE
    assert of(Request, bridge.disconnect(number, 2.0)) == [
        Request(core.HOVER_STATE, 'phone_bridge (pilot disconnected)')]
    assert bridge.pilot is None


def test_the_pilot_leaving_outside_phone_state_changes_nothing():
    bridge = BridgeCore(TOKEN)
    number = paired(bridge)
    bridge.fsm_state = 7
    assert of(Request, bridge.disconnect(number, 2.0)) == []


def test_a_viewer_leaving_keeps_the_pilot():
    bridge = BridgeCore(TOKEN)
    pilot, viewer = paired(bridge, name='a'), paired(bridge, name='b')
    bridge.fsm_state = core.PHONE_STATE
    assert bridge.disconnect(viewer, 1.0) == []
    assert bridge.role_of(pilot) == 'pilot'


def test_connections_beyond_max_clients_are_refused():
    bridge = BridgeCore(TOKEN, params=BridgeParams(max_clients=2))
    assert bridge.connect(0.0)[0] is not None and bridge.connect(0.0)[0] is not None
    assert bridge.connect(0.0)[0] is None


def test_an_empty_token_or_a_parameter_out_of_range_is_an_error():
    with pytest.raises(ValueError, match='token'):
        BridgeCore('')
    with pytest.raises(ValueError, match='deadman_timeout'):
        BridgeCore(TOKEN, params=BridgeParams(deadman_timeout=5.0))
