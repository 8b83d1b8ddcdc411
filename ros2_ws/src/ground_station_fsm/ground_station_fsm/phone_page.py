"""Where the phone page is: its URL with the pairing token, and a QR code of it for a terminal.

The token travels in the URL's fragment (``#token=...``): a browser never
sends a fragment to the server, nor in a ``Referer``, so it appears in no
HTTP request line or log; the page reads it and sends it in its ``hello``.
Used by the start.sh banner and by the phone_bridge node's log line.
"""

from __future__ import annotations

import socket
from urllib.parse import quote

LOOPBACK = ('127.0.0.1', 'localhost', '::1')
ANY = ('0.0.0.0', '::', '')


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
