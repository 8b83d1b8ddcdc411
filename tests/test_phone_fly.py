"""Fly the whole simulated graph from the phone page: the acceptance of the phone issue.

``scripts/start.sh --headless`` runs every node (the simulator in lockstep,
the estimator, the controller, the radio, the FSM, the phone bridge); its
script only waits (``wait ready``, ``wait 17``, ``wait 0``, ``q``), so the
flight is the phone's. A real Chromium opens the URL the banner printed,
pairs, takes off, enters state 17, tilts forward (emulated orientation
sensors): the vehicle flies forward in {C} (its heading is north, so along
NED x); levelled, it stops; ``land`` lands it and start.sh exits 0. Positions
come from the simulated Vicon (tests/nodes/fsm_vehicle_stub.py --observe),
the worst true tilt from the simulator's stats file (the project's 30 deg rule).
"""

from __future__ import annotations

import re
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from browser import phone_browser, screenshot, tilt
from flight_safety import assert_upright, params_file
from phone_graph import free_port
from test_fsm_wiring import NODES, Proc

REPO = Path(__file__).resolve().parents[1]
expect = pytest.importorskip('playwright.sync_api').expect
SCRIPT = 'wait ready 90\nwait 17 240\nwait 0 240\nq\n'


class StartSh:
    """scripts/start.sh in the background, its output lines collected."""

    def __init__(self, args: list[str], env: dict[str, str]):
        self.popen = subprocess.Popen(['bash', str(REPO / 'scripts' / 'start.sh'), *args],
                                      env=env, stdin=subprocess.DEVNULL, text=True,
                                      stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        self.lines: list[str] = []
        self.thread = threading.Thread(target=self._read, daemon=True)
        self.thread.start()

    def _read(self) -> None:
        assert self.popen.stdout is not None
        for line in self.popen.stdout:
            self.lines.append(line.rstrip('\n'))

    def wait_line(self, pattern: str, timeout: float) -> re.Match:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for line in list(self.lines):
                match = re.search(pattern, line)
                if match:
                    return match
            assert self.popen.poll() is None, 'start.sh ended:\n' + '\n'.join(self.lines[-40:])
            time.sleep(0.1)
        raise AssertionError(f'{pattern!r} not printed in {timeout} s:\n'
                             + '\n'.join(self.lines[-40:]))


def positions(observer: Proc) -> list[tuple[float, list[float]]]:
    """(arrival time, NED position) from the observer's JSON lines."""
    import json

    out = []
    for line in list(observer.lines):
        if line.startswith('{') and '"position"' in line:
            record = json.loads(line)
            out.append((record['t'], record['position']))
    return out


def position_at(observer: Proc) -> list[float]:
    track = positions(observer)
    assert track, 'no Vicon position from the observer'
    return track[-1][1]


def take_off(page, start: StartSh, timeout: float = 90.0) -> None:
    """Press Take off until the FSM accepts it, as a pilot would.

    Take-off is refused until the vehicle's pose, a healthy estimator and a
    graph at speed (2 s of complete control periods) are there
    (docs/GROUND_STATION.md); the FSM says why on its output.
    """
    state = page.get_by_test_id('fsm-state')
    expect(state).to_have_text(re.compile('^0 '), timeout=30000)     # the FSM is heard
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        page.get_by_test_id('btn-takeoff').click()
        try:
            expect(state).to_have_text(re.compile('^(1|2) '), timeout=3000)
            return
        except AssertionError:
            pass
    refusals = [line for line in start.lines if 'refused 1' in line]
    raise AssertionError(f'take-off not accepted in {timeout} s: {refusals[-3:]}')


def test_the_printed_url_flies_the_simulated_vehicle_forward_stops_it_and_lands_it(tmp_path,
                                                                                   ros_env):
    env = ros_env
    stats = tmp_path / 'stats.json'
    script = tmp_path / 'phone.txt'
    script.write_text(SCRIPT, encoding='utf-8')
    start = StartSh(['--headless', '--no-status', '--script', str(script), '--params',
                     str(params_file(tmp_path, stats)), '--phone-port', str(free_port()),
                     '--duration', '400'], env)
    observer = Proc([sys.executable, str(NODES / 'fsm_vehicle_stub.py'), '--observe'], env)
    try:
        url = start.wait_line(r'Phone: open (http://\S+#token=\S+)', 120).group(1)
        start.wait_line(r'vehicle: estimator healthy', 120)
        with phone_browser() as (_, context):
            page = context.new_page()
            cdp = context.new_cdp_session(page)
            tilt(cdp, 40.0)
            page.goto(url)
            expect(page.get_by_test_id('role')).to_have_text('you fly', timeout=20000)
            take_off(page, start)
            expect(page.get_by_test_id('fsm-state')).to_have_text('2 hover', timeout=60000)
            page.get_by_test_id('btn-phone').click()
            expect(page.get_by_test_id('fsm-state')).to_have_text('17 phone', timeout=10000)
            page.get_by_test_id('enable-tilt').click()
            expect(page.get_by_test_id('tilt-text')).to_have_text(re.compile('^fwd 0°'))
            x0, y0, _ = position_at(observer)

            tilt(cdp, 40.0 - 17.0)              # 0.30 rad forward: 0.56 m/s (inside the fence)
            page.wait_for_timeout(2500)
            x1, y1, _ = position_at(observer)
            screenshot(page, 'phone-page-live-flight')
            assert x1 - x0 > 0.6, f'flew {x1 - x0:.2f} m forward in 2.5 s'
            assert abs(y1 - y0) < 0.25 * (x1 - x0), f'sideways {y1 - y0:.2f} m'

            tilt(cdp, 40.0)                     # level: it brakes and stops
            page.wait_for_timeout(2500)
            xa, ya, _ = position_at(observer)
            page.wait_for_timeout(1000)
            xb, yb, _ = position_at(observer)
            assert abs(xb - xa) < 0.1 and abs(yb - ya) < 0.1, \
                f'still moving after levelling: {xb - xa:+.2f} {yb - ya:+.2f} m in 1 s'
            page.get_by_test_id('btn-land').click()
            expect(page.get_by_test_id('fsm-state')).to_have_text(re.compile('^(3|0) '),
                                                                  timeout=10000)
        code = start.popen.wait(timeout=120)           # the script quits after touchdown
        assert code == 0, '\n'.join(start.lines[-40:])
        assert abs(position_at(observer)[2]) < 0.05, 'not on the ground at the end'
    finally:
        if start.popen.poll() is None:
            start.popen.terminate()
            start.popen.wait(timeout=60)
        observer.stop()
    assert_upright(stats, '\n'.join(start.lines[-20:]))
