"""Where the phone page is: its URL with the pairing token, and a QR code of it for a terminal.

The token travels in the URL's fragment (``#token=...``): a browser never
sends a fragment to the server, nor in a ``Referer``, so it appears in no
HTTP request line or log; the page reads it and sends it in its ``hello``.
Used by the start.sh banner and by the phone_bridge node's log line.

``python -m ground_station_fsm.phone_page free-port HOST [--exact PORT]`` prints
the port start.sh gives the bridge: PORT if it is free (else an error, exit 2),
without ``--exact`` the first free one of 8765-8785.
"""

from __future__ import annotations

import argparse
import socket
import sys
from collections.abc import Sequence
from urllib.parse import quote

LOOPBACK = ('127.0.0.1', 'localhost', '::1')
ANY = ('0.0.0.0', '::', '')
DEFAULT_PORT = 8765
PORT_TRIES = 21             # 8765 .. 8785


def lan_address() -> str:
    """This machine's address on the network a phone would use (a guess; no packet is sent)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.connect(('192.0.2.1', 9))       # TEST-NET-1 (RFC 5737): routing only
            return s.getsockname()[0]
        except OSError:
            return '127.0.0.1'


def page_url(host: str, port: int, tls: bool = False, token: str | None = None) -> str:
    """``http(s)://HOST:PORT/`` (+ ``#token=``): for 0.0.0.0 the LAN address is shown."""
    shown = lan_address() if host in ANY else host
    if ':' in shown:
        shown = f'[{shown}]'
    url = f'{"https" if tls else "http"}://{shown}:{port}/'
    return url + (f'#token={quote(token, safe="")}' if token else '')


def qr_text(url: str) -> str:
    """A QR code of ``url`` drawn with block characters (needs ``segno``), or '' without it."""
    try:
        import segno
    except ImportError:
        return ''
    import io

    out = io.StringIO()
    segno.make(url, error='m').terminal(out=out, compact=True, border=2)
    return out.getvalue()


def port_free(host: str, port: int) -> bool:
    """Whether a server could listen on ``host:port`` now (port 0: always)."""
    family = socket.AF_INET6 if ':' in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)   # as asyncio's server does
        try:
            s.bind((host, port))
        except OSError:
            return False
    return True


def main(argv: Sequence[str] | None = None) -> int:
    """``free-port HOST [--exact PORT]``: print the port for the bridge."""
    parser = argparse.ArgumentParser(prog='python -m ground_station_fsm.phone_page',
                                     description='Choose the phone page port (start.sh).')
    sub = parser.add_subparsers(dest='command', required=True)
    free = sub.add_parser('free-port', help='print a port the phone page can listen on')
    free.add_argument('host', help='the address it will listen on (127.0.0.1, 0.0.0.0)')
    free.add_argument('--exact', type=int, metavar='PORT',
                      help='this port or an error (default: the first free of 8765-8785)')
    args = parser.parse_args(argv)
    candidates = ([args.exact] if args.exact is not None
                  else range(DEFAULT_PORT, DEFAULT_PORT + PORT_TRIES))
    for port in candidates:
        if port_free(args.host, port):
            print(port)
            return 0
    where = (f'{args.host}:{args.exact}' if args.exact is not None
             else f'{args.host}:{DEFAULT_PORT}-{DEFAULT_PORT + PORT_TRIES - 1}')
    print(f'start.sh: the phone page cannot listen on {where} (in use, or not an address '
          'of this machine); choose --phone-port PORT, or --no-phone', file=sys.stderr)
    return 2


if __name__ == '__main__':
    sys.exit(main())
