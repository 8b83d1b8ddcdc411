#!/usr/bin/env python3
"""CPU of phone_bridge during a headless figure-eight, with and without the phone page open.

    source scripts/env.sh
    python scripts/phone_page_cpu.py                 # no page, then the page open, 2 flights each
    python scripts/phone_page_cpu.py --flights 1 --window 8

Each flight is ``scripts/start.sh --headless --scenario figure8 --no-status``.
With the page, Debian's Chromium (tests/browser.py: Playwright, a phone-sized
touch screen) opens the URL the banner prints and stays paired as the pilot
(it sends its 20 Hz controls; in state 7 the FSM ignores them). From the
FSM's ``accepted 7`` line on, the phone_bridge process's CPU (utime + stime
from /proc) is read over ``--window`` seconds, and so is Chromium's (every
process whose command line holds ``chromium``). Prints one line per flight
and exits 0 when every flight exited 0.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def cpu_seconds(pids: list[int]) -> float:
    """User plus system CPU time of these processes [s] (gone ones count 0)."""
    total = 0
    for pid in pids:
        try:
            fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
        except OSError:
            continue
        total += int(fields[11]) + int(fields[12])
    return total / os.sysconf('SC_CLK_TCK')


def chromium_pids() -> list[int]:
    """Every process whose command line holds ``chromium``."""
    out = subprocess.run(['pgrep', '-f', 'chromium'], capture_output=True, text=True).stdout
    return [int(x) for x in out.split()]


def flight(with_page: bool, window: float, domain: int) -> tuple[int, str]:
    """One figure-eight; (start.sh's exit code, the result line)."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), PYTHONUNBUFFERED='1')
    proc = subprocess.Popen(['bash', str(REPO / 'scripts' / 'start.sh'), '--headless',
                             '--scenario', 'figure8', '--no-status'], env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    lines: list[str] = []
    threading.Thread(target=lambda: lines.extend(proc.stdout), daemon=True).start()

    def wait(pattern: str, timeout: float = 120.0) -> re.Match:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for line in list(lines):
                match = re.search(pattern, line)
                if match:
                    return match
            if proc.poll() is not None:
                break
            time.sleep(0.1)
        proc.kill()
        raise SystemExit(f'phone_page_cpu: {pattern!r} not seen; last lines:\n'
                         + ''.join(lines[-20:]))

    url = wait(r'Phone: open (\S+)').group(1)
    bridge = int(wait(r'phone_bridge: started, pid (\d+)').group(1))
    browser = None
    if with_page:
        sys.path.insert(0, str(REPO / 'tests'))
        from browser import phone_browser

        browser = phone_browser()
        _, context = browser.__enter__()
        page = context.new_page()
        page.goto(url)
        page.wait_for_selector('text=you fly', timeout=20000)
    try:
        wait(r'accepted 7')
        t0, b0, c0 = time.monotonic(), cpu_seconds([bridge]), cpu_seconds(chromium_pids())
        time.sleep(window)
        t1, b1, c1 = time.monotonic(), cpu_seconds([bridge]), cpu_seconds(chromium_pids())
    finally:
        if browser is not None:
            browser.__exit__(None, None, None)
    code = proc.wait(timeout=180)
    span = t1 - t0
    line = (f'{"page open" if with_page else "no page  "}: phone_bridge {(b1 - b0) / span:.3f} '
            f'cores, chromium {(c1 - c0) / span:.3f} cores, over {span:.1f} s of the '
            f'figure-eight; start.sh exit {code}')
    return code, line


def main(argv: list[str] | None = None) -> int:
    """Fly, measure, print; 0 when every flight exited 0."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter,
                                     epilog=__doc__.split('\n\n', 1)[1])
    parser.add_argument('--flights', type=int, default=2, help='flights of each kind (2)')
    parser.add_argument('--window', type=float, default=8.0,
                        help='seconds of the figure-eight measured (8; it lasts 10)')
    parser.add_argument('--domain', type=int, default=46, help='ROS_DOMAIN_ID (46)')
    args = parser.parse_args(argv)
    if args.flights < 1 or not 1.0 <= args.window <= 10.0:
        parser.error('--flights must be at least 1 and --window 1 .. 10 s')
    worst = 0
    for _ in range(args.flights):
        for with_page in (False, True):
            code, line = flight(with_page, args.window, args.domain)
            print(line, flush=True)
            worst = max(worst, code)
    return 0 if worst == 0 else 1


if __name__ == '__main__':
    sys.exit(main())
