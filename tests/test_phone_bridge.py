"""The real phone_bridge node: pairing, origin and size limits, floods, slow clients, flying.

Real processes (tests/phone_graph.py): the FSM with a stand-in vehicle, the
phone_bridge and a listener of what it publishes; real websocket clients
(``websockets.sync``) and a raw socket client that never reads.
"""

from __future__ import annotations

import base64
import json
import os
import socket
import statistics
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request

import pytest
from phone_graph import PhoneGraph, free_port, hello, running_graph, velocity
from test_fsm_wiring import Proc
from websockets.exceptions import ConnectionClosed, InvalidStatus
from websockets.sync.client import connect


@pytest.fixture(scope='module')
def graph(tmp_path_factory):
    """One graph for the module (starting four processes takes seconds); see ``phone``."""
    with running_graph(tmp_path_factory.mktemp('phone'), quiet=False) as graph:
        yield graph


@pytest.fixture
def phone(graph):
    """The module's graph, its listener's record starting now; every process alive after."""
    graph.mark()
    yield graph
    graph.alive()


def on_the_ground(phone: PhoneGraph, ws) -> None:
    """Land first if an earlier test left the vehicle flying; then forget those requests."""
    last = phone.states()[-1:]
    if last and last[0]['state'] != 0:
        ws.send('{"type":"button","name":"land"}')
        wait_state(phone, ws, 0, 40)
    phone.mark()


def recv_until(ws, predicate, timeout: float = 10.0) -> dict:
    """The first message for which ``predicate`` holds (others are skipped)."""
    deadline = time.monotonic() + timeout
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            raise AssertionError('no such message in time')
        message = json.loads(ws.recv(timeout=left))
        if predicate(message):
            return message


def drain(ws) -> list[dict]:
    """Every message already received (a client must read: one that does not is dropped)."""
    messages = []
    try:
        while True:
            messages.append(json.loads(ws.recv(timeout=0)))
    except TimeoutError:
        return messages


def wait_state(phone: PhoneGraph, ws, code: int, timeout: float) -> None:
    """Wait for FSM state ``code`` (as the stand-in vehicle hears it), reading ``ws`` meanwhile."""
    def reached() -> bool:
        drain(ws)
        last = phone.states()[-1:]
        return bool(last) and last[0]['state'] == code
    phone.wait(f'state {code}', reached, timeout)


def pair(ws, name: str = 'test phone') -> dict:
    ws.send(hello(name=name))
    return recv_until(ws, lambda m: m['type'] in ('ack', 'error'))


def subscriptions(phone: PhoneGraph) -> set[str]:
    """The topics the bridge subscribes now (``ros2 node info``)."""
    out = subprocess.run(['ros2', 'node', 'info', '/phone_bridge'], env=phone.env,
                         capture_output=True, text=True, timeout=30, check=True).stdout
    block = out.split('Subscribers:', 1)[1].split('Publishers:', 1)[0]
    return {line.split(':')[0].strip() for line in block.splitlines() if line.strip()}


def test_the_bridge_hears_the_telemetry_only_while_a_client_is_paired(phone):
    assert subscriptions(phone) == {'/gs/fsm/state'}
    with connect(phone.ws_url) as ws:
        pair(ws)
        recv_until(ws, lambda m: m['type'] == 'state' and m['estimate'] is not None)
        # (here remapped to the stand-in vehicle's /uav topics: no radio in this graph)
        assert subscriptions(phone) == {'/gs/fsm/state', '/uav/estimator/state',
                                        '/uav/control/status', '/gs/link/status',
                                        '/gs/setpoint'}


def test_the_page_and_its_two_files_are_served_and_nothing_else(phone):
    with urllib.request.urlopen(phone.url) as reply:
        body = reply.read().decode()
        assert reply.headers['Content-Type'].startswith('text/html')
        assert "default-src 'self'" in reply.headers['Content-Security-Policy']
    assert '<script src="app.js">' in body
    for name, kind in (('app.js', 'javascript'), ('style.css', 'text/css')):
        with urllib.request.urlopen(phone.url + name) as reply:
            assert kind in reply.headers['Content-Type']
    for path in ('nope', '..%2f..%2fetc%2fpasswd', 'web/app.js', '../package.xml'):
        with pytest.raises(urllib.error.HTTPError) as info:
            urllib.request.urlopen(phone.url + path)
        assert info.value.code == 404


def test_a_client_without_the_token_is_refused_and_publishes_nothing(phone):
    with connect(phone.ws_url) as ws:
        ws.send(velocity(1, 0.5))
        error = recv_until(ws, lambda m: m['type'] == 'error')
        assert 'pair first' in error['reason']
        ws.send(hello(token='not-the-token'))
        assert recv_until(ws, lambda m: m['type'] == 'error')['field'] == 'token'
        with pytest.raises(ConnectionClosed) as info:
            ws.recv(timeout=5)
        assert info.value.rcvd.code == 1008
    time.sleep(0.5)
    assert phone.heard() == []


def test_a_websocket_from_a_foreign_origin_is_refused_with_403(phone):
    with pytest.raises(InvalidStatus) as info:
        connect(phone.ws_url, origin='http://evil.example')
    assert info.value.response.status_code == 403
    with connect(phone.ws_url, origin=f'http://127.0.0.1:{phone.port}') as ws:
        assert pair(ws)['type'] == 'ack'


def test_a_frame_over_4_kib_closes_the_connection_and_the_bridge_goes_on(phone):
    with connect(phone.ws_url) as ws:
        pair(ws)
        ws.send(json.dumps({'type': 'control', 'pad': 'x' * 5000}))
        with pytest.raises(ConnectionClosed) as info:
            while True:
                ws.recv(timeout=5)
        assert info.value.sent.code == 1009
    with connect(phone.ws_url) as ws:
        assert pair(ws)['type'] == 'ack'


def test_tilting_in_phone_state_flies_the_vehicle_and_the_fsm_answers_each_button(phone):
    with connect(phone.ws_url) as ws:
        ack = pair(ws)
        assert ack['role'] == 'pilot' and ack['limits']['max_speed'] == 1.0
        on_the_ground(phone, ws)
        ws.send('{"type":"button","name":"takeoff"}')
        wait_state(phone, ws, 2, 40)
        ws.send('{"type":"button","name":"phone"}')
        wait_state(phone, ws, 17, 10)
        state = recv_until(ws, lambda m: m['type'] == 'state' and m['fsm']
                           and m['fsm']['state'] == 17)
        assert 'phone' in state['fsm']['accepted_from']
        seq = 0
        deadline = time.monotonic() + 3.0
        while time.monotonic() < deadline:          # 20 Hz: tipped forward 0.4 rad
            seq += 1
            ws.send(json.dumps({'type': 'control', 'seq': seq,
                                'tilt': {'forward': 0.4, 'right': 0.0}}))
            time.sleep(0.05)
        flying = recv_until(ws, lambda m: m['type'] == 'state' and m['desired']
                            and m['desired']['velocity_c'][0] > 0.5)
        assert abs(flying['desired']['velocity_c'][1]) < 0.05
        assert flying['estimate']['velocity_c'][0] > 0.3      # the stand-in vehicle moves
        forward = [r for r in phone.heard() if r['velocity'][0] > 0.5]
        assert forward and all(r['client_id'] == ack['client_id'] for r in forward)
        for _ in range(40):                          # level: it stops
            seq += 1
            ws.send(json.dumps({'type': 'control', 'seq': seq,
                                'tilt': {'forward': 0.0, 'right': 0.0}}))
            time.sleep(0.05)
        recv_until(ws, lambda m: m['type'] == 'state' and m['estimate']
                   and abs(m['estimate']['velocity_c'][0]) < 0.05)
        ws.send('{"type":"button","name":"land"}')
        wait_state(phone, ws, 0, 40)
    requests = [(r['state'], r['source']) for r in phone.heard('fsm_command')]
    assert [s for s, _ in requests] == [1, 17, 3]
    assert all(source.startswith('phone ') for _, source in requests)


def test_the_deadman_sends_zero_velocity_half_a_second_after_the_last_control(phone):
    with connect(phone.ws_url) as ws:
        pair(ws)
        for seq in range(1, 11):
            time.sleep(0.05)
            ws.send(velocity(seq, 0.8))
        last_sent = time.monotonic()          # right after the last control went out
        state = recv_until(ws, lambda m: m['type'] == 'state' and m['deadman'], timeout=5)
        assert state['deadman']
        def found() -> list[dict]:
            return [r for r in phone.heard() if r['t'] > last_sent and r['velocity'] == [0, 0, 0]]
        # the state may say "deadman" before its first zero command reached the listener
        phone.wait('a zero-velocity command after the controls stopped', lambda: bool(found()), 2)
        zeros = found()
        assert 0.45 < zeros[0]['t'] - last_sent < 0.8
        moving = [r for r in phone.heard() if r['velocity'][0] > 0.5]
        assert moving and max(r['t'] for r in moving) < zeros[0]['t']


def test_the_pilot_leaving_in_phone_state_makes_the_vehicle_hover(phone):
    with connect(phone.ws_url) as ws:
        pair(ws)
        on_the_ground(phone, ws)
        ws.send('{"type":"button","name":"takeoff"}')
        wait_state(phone, ws, 2, 40)
        ws.send('{"type":"button","name":"phone"}')
        wait_state(phone, ws, 17, 10)
    phone.wait_state(2, 1.5)          # at once: well before the FSM's own 2 s timeout
    assert phone.heard('fsm_command')[-1]['state'] == 2
    with connect(phone.ws_url) as ws:  # land: a SIGINT to a flying FSM would land first
        pair(ws)
        on_the_ground(phone, ws)


def flood(url: str, paired: bool, seconds: float, rate: float, stats: dict) -> None:
    """``rate`` malformed frames per second for ``seconds`` s from one client that never reads.

    The bridge may close it (an unpaired client after ``auth_timeout``): that
    ends the flood early, which ``stats`` records.
    """
    frames = ['{"type":"control","seq":1,"tilt":{"forward":NaN,"right":0}}', '{"type":',
              '[]', '{"type":"button","name":"selfdestruct"}', '\x00\xff', 'x' * 3000,
              '{"type":"control","seq":-4,"velocity":{"forward":1e309,"right":0}}']
    n = 0
    with connect(url, close_timeout=1) as ws:
        if paired:
            pair(ws, name='flooder')
        start = time.monotonic()
        try:
            while time.monotonic() - start < seconds:
                ws.send(frames[n % len(frames)])
                n += 1
                time.sleep(max(0.0, start + n / rate - time.monotonic()))
        except ConnectionClosed:
            stats[f'closed after {time.monotonic() - start:.1f} s'] = paired
    stats['sent'] = stats.get('sent', 0) + n


def raw_client(port: int) -> socket.socket:
    """A websocket client on a bare socket, tiny receive buffer: it pairs and never reads."""
    sock = socket.socket()
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 2048)
    sock.connect(('127.0.0.1', port))
    key = base64.b64encode(os.urandom(16)).decode()
    sock.sendall((f'GET /ws HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n'
                  f'Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n'
                  'Sec-WebSocket-Version: 13\r\n\r\n').encode())
    reply = b''
    while b'\r\n\r\n' not in reply:
        reply += sock.recv(1)
    assert b' 101 ' in reply.split(b'\r\n')[0]
    payload = hello(name='never reads').encode()
    mask = os.urandom(4)
    frame = bytes([0x81, 0x80 | len(payload)]) + mask + bytes(
        b ^ mask[i % 4] for i, b in enumerate(payload))
    assert len(payload) < 126
    sock.sendall(frame)
    return sock


def test_floods_and_a_client_that_never_reads_leave_the_pilots_controls_answering(phone):
    """100 malformed frames/s for 10 s from an unpaired and from a paired client, and a client
    that never reads (a bare socket, 2 KiB receive buffer): the pilot's 200 controls all reach
    /gs/phone/command quickly, a viewer still gets its states, the stuck client is dropped."""
    stats: dict = {}
    floods = [threading.Thread(target=flood, args=(phone.ws_url, paired, 10.0, 100.0, stats))
              for paired in (False, True)]
    with connect(phone.ws_url) as pilot, connect(phone.ws_url) as viewer:
        ack = pair(pilot, name='pilot')
        assert ack['role'] == 'pilot' and pair(viewer, name='viewer')['role'] == 'viewer'
        stuck = raw_client(phone.port)
        try:
            for thread in floods:
                thread.start()
            sent: dict[float, float] = {}
            states = 0
            start = time.monotonic()
            for k in range(1, 201):                  # 10 s at 20 Hz, each a distinct speed
                value = round(0.002 * k, 4)
                sent[value] = time.monotonic()
                pilot.send(velocity(k, value))
                drain(pilot)
                states += sum(m['type'] == 'state' for m in drain(viewer))
                time.sleep(max(0.0, start + k * 0.05 - time.monotonic()))
            for thread in floods:
                thread.join()
            # it answers no keepalive ping: closed within ping interval + timeout (10 s)
            phone.wait('the stuck client dropped', lambda: _closed(stuck), 5)
        finally:
            stuck.close()
        time.sleep(0.3)
    heard = phone.heard()
    print(stats)
    assert stats['sent'] >= 1900
    assert {r['client_id'] for r in heard} == {ack['client_id']}, 'a flooder got through'
    assert states >= 0.7 * 10 * 10, f'the viewer got {states} states in 10 s'
    delays = {}
    for r in heard:
        value = round(r['velocity'][0], 4)
        if value in sent and value not in delays:
            delays[value] = r['t'] - sent[value]
    assert len(delays) >= 0.95 * len(sent), f'only {len(delays)} of {len(sent)} arrived'
    ordered = sorted(delays.values())
    p95 = ordered[int(0.95 * len(ordered)) - 1]
    print(f'pilot control -> PhoneCommand: median {statistics.median(ordered) * 1e3:.1f} ms, '
          f'p95 {p95 * 1e3:.1f} ms, max {ordered[-1] * 1e3:.1f} ms over {len(ordered)}')
    assert p95 < 0.1
    assert phone.bridge.popen.poll() is None
    with connect(phone.ws_url) as ws:                # still serving
        assert pair(ws)['type'] == 'ack'


def _closed(sock: socket.socket) -> bool:
    """Whether the server has closed (or reset) the stuck client's connection."""
    sock.setblocking(False)
    try:
        while sock.recv(65536):
            pass
    except BlockingIOError:
        return False
    except OSError:
        return True
    return True


def test_a_second_client_watches_until_it_takes_over(phone):
    with connect(phone.ws_url) as first, connect(phone.ws_url) as second:
        assert pair(first, 'first')['role'] == 'pilot'
        assert pair(second, 'second')['role'] == 'viewer'
        second.send(velocity(1, 0.5))
        assert 'view only' in recv_until(second, lambda m: m['type'] == 'error')['reason']
        second.send('{"type":"takeover"}')
        assert recv_until(second, lambda m: m['type'] == 'ack')['role'] == 'pilot'
        role = recv_until(first, lambda m: m['type'] == 'role' and m['role'] == 'viewer')
        assert role['pilot'].startswith('second#')
        second.send(velocity(2, 0.5))
        phone.wait('the new pilot\'s command',
                   lambda: any(r['client_id'].startswith('second#') for r in phone.heard()), 5)


def test_with_a_certificate_the_page_and_the_websocket_are_served_over_tls(ros_env, tmp_path):
    import ssl

    cert, key = tmp_path / 'cert.pem', tmp_path / 'key.pem'
    subprocess.run(['openssl', 'req', '-x509', '-newkey', 'rsa:2048', '-nodes', '-days', '1',
                    '-subj', '/CN=127.0.0.1', '-addext', 'subjectAltName=IP:127.0.0.1',
                    '-keyout', str(key), '-out', str(cert)], check=True, capture_output=True)
    token = tmp_path / 'token'
    token.write_text('tls-test-token\n', encoding='utf-8')
    port = free_port()
    bridge = Proc([sys.executable, '-m', 'ground_station_fsm.phone_bridge_node', '--ros-args',
                   '-p', f'port:={port}', '-p', f'token_file:={token}',
                   '-p', f'tls_cert:={cert}', '-p', f'tls_key:={key}'], ros_env)
    try:
        context = ssl.create_default_context(cafile=str(cert))
        deadline = time.monotonic() + 30
        while True:
            try:
                with urllib.request.urlopen(f'https://127.0.0.1:{port}/', context=context,
                                            timeout=2) as reply:
                    assert reply.status == 200
                    break
            except OSError:
                assert bridge.popen.poll() is None, bridge.stop()
                assert time.monotonic() < deadline, 'no https page in 30 s'
                time.sleep(0.2)
        with pytest.raises(OSError):                         # plain http is not spoken
            urllib.request.urlopen(f'http://127.0.0.1:{port}/', timeout=2)
        with connect(f'wss://127.0.0.1:{port}/ws', ssl=context,
                     origin=f'https://127.0.0.1:{port}') as ws:
            ws.send(hello(token='tls-test-token'))
            assert recv_until(ws, lambda m: m['type'] in ('ack', 'error'))['of'] == 'hello'
        # the log line follows the server's start: under load it can come after the page
        assert bridge.wait_for_log(f'phone page at https://127.0.0.1:{port}/', 30), bridge.stop()
    finally:
        bridge.stop()


def test_a_bad_parameter_stops_the_bridge_with_exit_code_2_naming_it(ros_env, tmp_path):
    cases = {'max_speed:=9.0': 'max_speed', f'token_file:={tmp_path / "none"}': 'token_file',
             f'tls_cert:={tmp_path / "cert.pem"}': 'tls_cert and tls_key go together'}
    for param, named in cases.items():
        result = subprocess.run([sys.executable, '-m', 'ground_station_fsm.phone_bridge_node',
                                 '--ros-args', '-p', 'port:=0', '-p', param], env=ros_env,
                                capture_output=True, text=True, timeout=60, check=False)
        assert result.returncode == 2, (param, result.stderr[-2000:])
        assert named in result.stderr, (param, result.stderr[-2000:])
