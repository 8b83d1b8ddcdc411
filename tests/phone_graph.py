"""The phone tests' graph: the FSM, a stand-in vehicle, the phone bridge and a listener.

Real processes on a private DDS domain (the ``ros_env`` fixture): the
ground_station_fsm node flying tests/nodes/fsm_vehicle_stub.py (it follows
the setpoints and answers ARM/DISARM), the phone_bridge on a free port with a
token file, and tests/nodes/phone_listener.py, which prints every
/gs/phone/command and /gs/fsm/command with its arrival time. The bridge hears
the stub's /uav/* state (remapped from /gs/*: there is no radio here).
"""

from __future__ import annotations

import json
import socket
import sys
import time
import urllib.request
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

from domains import node_env, private_domain
from test_fsm_wiring import NODES, Graph, Proc

TOKEN = 'phone-test-token-7'


def free_port() -> int:
    """A TCP port nobody listens on now (the kernel's choice)."""
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


class PhoneGraph(Graph):
    """Graph (FSM + stand-in vehicle) plus the phone bridge and the listener."""

    def __init__(self, env: dict[str, str], tmp: Path, *params: str):
        super().__init__(env)
        self.env = env
        self.port = free_port()
        self.token_file = tmp / 'token'
        self.token_file.write_text(TOKEN + '\n', encoding='utf-8')
        args = [sys.executable, '-m', 'ground_station_fsm.phone_bridge_node', '--ros-args',
                '-p', f'port:={self.port}', '-p', f'token_file:={self.token_file}',
                '-r', '/gs/estimator/state:=/uav/estimator/state',
                '-r', '/gs/control/status:=/uav/control/status']
        for p in params:
            args += ['-p', p]
        self.bridge = Proc(args, env)
        self.listener = Proc([sys.executable, str(NODES / 'phone_listener.py')], env)
        self.since = 0                # heard() looks at the listener's lines from here on
        self.url = f'http://127.0.0.1:{self.port}/'
        self.ws_url = f'ws://127.0.0.1:{self.port}/ws'

    def ready(self) -> None:
        """The FSM sees the stub, the listener runs and the bridge serves its page."""
        super().ready()
        self.wait('the listener, matched with the bridge\'s publishers', self._matched, 30)

        def serving() -> bool:
            try:
                with urllib.request.urlopen(self.url, timeout=1) as reply:
                    return reply.status == 200
            except OSError:
                return False
        self.wait('the phone page', serving, 30)

    def _matched(self) -> bool:
        alive = [json.loads(x) for x in list(self.listener.lines) if '"alive"' in x]
        return bool(alive) and alive[-1]['phone_publishers'] >= 1 and \
            alive[-1]['fsm_publishers'] >= 1

    def wait(self, what: str, predicate: Callable[[], bool], timeout: float) -> None:
        for proc in ('bridge', 'listener'):
            p = getattr(self, proc, None)
            if p is not None and p.popen.poll() is not None:
                raise AssertionError(f'{what}: {proc} died: {p.stop()}')
        super().wait(what, predicate, timeout)

    def mark(self) -> None:
        """From now on :meth:`heard` reports only what arrives after this call."""
        self.since = len(self.listener.lines)

    def heard(self, topic: str = 'phone') -> list[dict]:
        """What the listener received on /gs/phone/command (``phone``) or /gs/fsm/command."""
        return [r for r in (json.loads(x) for x in list(self.listener.lines)[self.since:])
                if r.get('topic') == topic]

    def alive(self) -> None:
        """Assert that every process still runs."""
        for name in ('bridge', 'listener', 'stub', 'fsm'):
            proc = getattr(self, name)
            assert proc.popen.poll() is None, f'{name} died: {proc.stop()[-2000:]}'

    def stop(self) -> dict[str, str]:
        """Stop every process; their stderr by name."""
        return {name: getattr(self, name).stop()
                for name in ('bridge', 'listener', 'stub', 'fsm')}


@contextmanager
def running_graph(tmp: Path, quiet: bool = True) -> Iterator[PhoneGraph]:
    """A ready PhoneGraph on a DDS domain of its own, stopped after (a module fixture's body).

    ``quiet=False`` prints the bridge's stderr at the end (its log lines).
    """
    with private_domain() as domain:
        graph = PhoneGraph(node_env(domain), tmp)
        try:
            graph.ready()
            yield graph
        finally:
            errors = graph.stop()
            if not quiet:
                print(errors['bridge'][-3000:])


def hello(token: str = TOKEN, name: str = 'test phone') -> str:
    return json.dumps({'type': 'hello', 'token': token, 'protocol': 1, 'client': name})


def velocity(seq: int, forward: float, right: float = 0.0) -> str:
    return json.dumps({'type': 'control', 'seq': seq, 't': time.time() * 1e3,
                       'velocity': {'forward': forward, 'right': right}})
