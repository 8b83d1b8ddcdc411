"""A headless Foxglove client for measurements: subscribes every channel the server offers.

``vaa bench graph --configs foxglove`` runs one during the flight, so the bridge
works as it does with the Foxglove app open on the layout (every topic shown).
It speaks the SDK's WebSocket protocol (subprotocol ``foxglove.sdk.v1``: JSON
``advertise`` / ``subscribe``, binary message frames with opcode 1) and only
counts the messages; it never decodes them.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import threading
from collections.abc import Iterator


class Viewer:
    """Counts per topic; ``stop()`` ends the client."""

    def __init__(self, port: int, host: str = '127.0.0.1') -> None:
        """Connect (retrying while the server starts) in a thread of its own."""
        self.url = f'ws://{host}:{port}'
        self.counts: dict[str, int] = {}
        self.error = ''
        self._stop = threading.Event()
        self._thread = threading.Thread(target=lambda: asyncio.run(self._run()), daemon=True)
        self._thread.start()

    async def _run(self) -> None:
        import websockets

        ws = None
        while ws is None and not self._stop.is_set():
            try:
                ws = await websockets.connect(self.url, subprotocols=['foxglove.sdk.v1'],
                                              max_size=None)
            except OSError:
                await asyncio.sleep(0.5)
        if ws is None:
            return
        topics: dict[int, str] = {}
        try:
            while not self._stop.is_set():
                try:
                    frame = await asyncio.wait_for(ws.recv(), 0.5)
                except TimeoutError:
                    continue
                if isinstance(frame, str):
                    msg = json.loads(frame)
                    if msg.get('op') == 'advertise':
                        subs = []
                        for channel in msg['channels']:
                            sid = len(topics) + 1
                            topics[sid] = channel['topic']
                            subs.append({'id': sid, 'channelId': channel['id']})
                        await ws.send(json.dumps({'op': 'subscribe', 'subscriptions': subs}))
                elif frame[:1] == b'\x01':
                    topic = topics.get(int.from_bytes(frame[1:5], 'little'), '?')
                    self.counts[topic] = self.counts.get(topic, 0) + 1
        except websockets.ConnectionClosedOK:
            pass                       # the server stopped with the graph
        except Exception as exc:   # noqa: BLE001 - the server went away some other way
            self.error = f'{type(exc).__name__}: {exc}'
        finally:
            with contextlib.suppress(Exception):
                await ws.close()

    def stop(self) -> None:
        """End the client (joins its thread)."""
        self._stop.set()
        self._thread.join(timeout=5.0)


@contextlib.contextmanager
def viewing(port: int | None) -> Iterator[Viewer | None]:
    """A :class:`Viewer` on ``port`` for the block (nothing when ``port`` is None)."""
    viewer = Viewer(port) if port is not None else None
    try:
        yield viewer
    finally:
        if viewer is not None:
            viewer.stop()
