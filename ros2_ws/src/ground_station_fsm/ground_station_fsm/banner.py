"""The screen ``scripts/start.sh`` prints before the graph starts (pure text).

``python -m ground_station_fsm.banner --scenario figure8`` prints what runs,
what to type (the state table of states.py, in short) and where things go.
"""

from __future__ import annotations

import argparse
import sys
import textwrap
from collections.abc import Sequence

from ground_station_fsm.phone_page import LOOPBACK, page_url, qr_text
from ground_station_fsm.states import TABLE

NODES = ('sim (simulated vehicle, sensors, wind)', 'radio_link (the 3DR radio, 40 Hz Vicon)',
         'mc_quat_pos_control (Vicon velocity)', 'av_estimator (the two coupled filters)',
         'mc_att_vel_controller (velocity + attitude control, failsafes)',
         'ground_station_fsm (this prompt)', 'status_line (one line every few seconds)',
         'phone_bridge (the phone page)')


CLOCKS = {
    False: ('Clock: lockstep simulated time. The simulator waits for the flight stack at every '
            'control period, so a busy machine flies the same flight, only slower; the '
            "status line shows the real-time factor ('rt x0.97'), and take-off waits until "
            'the graph runs at speed.'),
    True: ('Clock: free-running wall clock (--realtime). On a busy machine the flight stack '
           'can fall behind the physics; the status line shows missed control periods.'),
}


def phone_lines(url: str, host: str, qr: bool) -> list[str]:
    """Where the phone page is: its URL (with the pairing token) and, asked for, a QR code."""
    lines = ['', f'Phone: open {url}',
             '  (the #token=... part pairs the page; a new token at every start)']
    if host in LOOPBACK:
        lines.append('  Listening on this machine only: --phone-host 0.0.0.0 lets a phone in '
                     '(docs/PHONE.md).')
    else:
        lines.append(f'  Listening on {host}: any device on this network can open the page.')
    if qr:
        code = qr_text(url)
        if code:
            lines += ['  Scan to open it:', *code.rstrip('\n').split('\n')]
    return lines


def text(scenario: str, script: str | None = None, record: str | None = None,
         width: int = 78, realtime: bool = False, phone: list[str] | None = None) -> str:
    """The banner as one string; ``phone`` the lines of :func:`phone_lines`."""
    lines = ['=' * width,
             f'VAA quadrotor stack: simulated flight, scenario {scenario!r}', '',
             *textwrap.wrap('Running: ' + '; '.join(n.split(' (')[0] for n in NODES) + '.',
                            width),
             *textwrap.wrap(CLOCKS[realtime], width)]
    if script:
        lines.append(f'The ground station reads its commands from {script}.')
    else:
        lines += ['Type a state code and Enter at the prompt (one per line); `help` shows the '
                  'table,', '`q` lands and quits. Try: 1 (take off), 7 (figure-eight), 3 (land),',
                  "once the FSM says 'vehicle: estimator healthy' (a second or two)."]
    lines.append('')
    cells = [f'{s.code:>2} {s.name}' for s in TABLE]
    col = max(len(c) for c in cells) + 2
    per_row = max(1, width // col)
    for i in range(0, len(cells), per_row):
        lines.append(''.join(c.ljust(col) for c in cells[i:i + per_row]).rstrip())
    lines += ['', 'In another shell (after source scripts/env.sh):',
              '  ros2 topic echo /gs/fsm/state        ros2 topic hz /uav/imu',
              "  ros2 topic pub -1 /gs/fsm/command vaa_msgs/msg/FsmCommand '{state: 2}'"]
    if record:
        lines.append(f'Recording every topic into {record} (ros2 bag info {record}).')
    lines += phone or []
    lines += ['Ctrl-C lands the vehicle first when it is airborne, then stops everything.',
              '=' * width]
    return '\n'.join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Print the banner."""
    parser = argparse.ArgumentParser(prog='python -m ground_station_fsm.banner',
                                     description='Print the start-up screen of start.sh.')
    parser.add_argument('--scenario', default='hover')
    parser.add_argument('--script')
    parser.add_argument('--record')
    parser.add_argument('--realtime', action='store_true',
                        help='the graph runs free on the wall clock (start.sh --realtime)')
    parser.add_argument('--phone-host', help='where the phone page listens')
    parser.add_argument('--phone-port', type=int, help='its port')
    parser.add_argument('--phone-token-file', help='the pairing token (start.sh draws it)')
    parser.add_argument('--phone-tls', action='store_true', help='the page is https')
    parser.add_argument('--phone-qr', action='store_true', help='also a QR code of the URL')
    args = parser.parse_args(argv)
    phone = None
    if args.phone_port is not None:
        host = args.phone_host or '127.0.0.1'
        token = None
        if args.phone_token_file:
            with open(args.phone_token_file, encoding='utf-8') as f:
                token = f.read().strip()
        phone = phone_lines(page_url(host, args.phone_port, args.phone_tls, token), host,
                            args.phone_qr)
    print(text(args.scenario, args.script, args.record, realtime=args.realtime, phone=phone))
    return 0


if __name__ == '__main__':
    sys.exit(main())
