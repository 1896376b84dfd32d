"""A minimal Foxglove WebSocket protocol client for tests and benchmarks.

The protocol is the one first named ``foxglove.websocket.v1``; servers built on
``foxglove-sdk`` (and ros-foxglove-bridge 3) accept only its new name ``foxglove.sdk.v1``,
the same protocol (foxglove/ros-foxglove-bridge issue 383). The client offers both, as the
Foxglove app does, and the server picks. It speaks the protocol as the app does, over a real WebSocket (``websockets``' sync
client): it keeps the advertised channels, subscribes, collects message data frames
(opcode 1: uint32 subscription id, uint64 timestamp, payload; little-endian), status
messages, and answers to getParameters/setParameters by request id. Every wait is bounded.
"""

import itertools
import json
import socket
import struct
import time

from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

#: offered in this order; :attr:`FoxgloveClient.subprotocol` is the one the server chose
SUBPROTOCOLS = ('foxglove.sdk.v1', 'foxglove.websocket.v1')
_MESSAGE_DATA = 1
_HEADER = struct.Struct('<BIQ')


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


class FoxgloveClient:
    """One connection to a Foxglove WebSocket server; a context manager (it closes)."""

    def __init__(self, url: str, timeout: float = 10.0):
        self._connection = connect(url, subprotocols=list(SUBPROTOCOLS), open_timeout=timeout,
                                   max_size=None)
        self.ws = self._connection.__enter__()
        self.subprotocol = self.ws.subprotocol
        self.server_info = None
        self.channels: dict[int, dict] = {}            # channel id -> advertised channel
        self.subscriptions: dict[int, int] = {}        # subscription id -> channel id
        self.messages: list[tuple[int, int, bytes]] = []   # (channel id, timestamp, payload)
        self.statuses: list[dict] = []
        self.answers: dict[str, list] = {}             # request id -> parameters
        self._ids = itertools.count(1)

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self._connection.__exit__(*exc)

    def pump(self, timeout: float) -> bool:
        """Receive and file one frame; False if none came within ``timeout`` s."""
        try:
            frame = self.ws.recv(timeout=max(timeout, 0.0))
        except TimeoutError:
            return False
        except ConnectionClosed:
            raise AssertionError('the server closed the connection') from None
        if isinstance(frame, bytes):
            opcode, sub, stamp = _HEADER.unpack_from(frame)
            if opcode == _MESSAGE_DATA and sub in self.subscriptions:
                self.messages.append((self.subscriptions[sub], stamp, frame[_HEADER.size:]))
            return True
        msg = json.loads(frame)
        op = msg.get('op')
        if op == 'serverInfo':
            self.server_info = msg
        elif op == 'advertise':
            self.channels.update({c['id']: c for c in msg['channels']})
        elif op == 'unadvertise':
            for cid in msg['channelIds']:
                self.channels.pop(cid, None)
        elif op == 'status':
            self.statuses.append(msg)
        elif op == 'parameterValues' and msg.get('id') is not None:
            self.answers[msg['id']] = msg['parameters']
        return True

    def wait_for(self, predicate, timeout: float) -> bool:
        """Pump frames until ``predicate()`` is true or ``timeout`` s have passed."""
        deadline = time.monotonic() + timeout
        while not predicate():
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return bool(predicate())
            self.pump(min(remaining, 0.2))
        return True

    def channel(self, topic: str) -> dict | None:
        """The advertised channel of ``topic``, or None."""
        return next((c for c in self.channels.values() if c['topic'] == topic), None)

    def subscribe(self, *topics: str) -> None:
        """Subscribe to the advertised channels of ``topics``."""
        subs = []
        for topic in topics:
            sub = next(self._ids)
            self.subscriptions[sub] = self.channel(topic)['id']
            subs.append({'id': sub, 'channelId': self.subscriptions[sub]})
        self.ws.send(json.dumps({'op': 'subscribe', 'subscriptions': subs}))

    def received(self, topic: str) -> list[tuple[int, bytes]]:
        """(timestamp, payload) of the messages received on ``topic``, in order."""
        cid = self.channel(topic)['id']
        return [(stamp, data) for c, stamp, data in self.messages if c == cid]

    def _request(self, op: str, timeout: float, **fields) -> list:
        rid = f'req-{next(self._ids)}'
        self.ws.send(json.dumps({'op': op, 'id': rid, **fields}))
        if not self.wait_for(lambda: rid in self.answers, timeout):
            raise AssertionError(f'no answer to {op} within {timeout} s')
        return self.answers[rid]

    def get_parameters(self, names=(), timeout: float = 10.0) -> dict:
        """``{name: value}`` of a getParameters (all when no names)."""
        params = self._request('getParameters', timeout, parameterNames=list(names))
        return {p['name']: p.get('value') for p in params}

    def set_parameters(self, values: dict, timeout: float = 10.0) -> dict:
        """setParameters of float64 arrays; ``{name: value}`` the server answers with."""
        params = [{'name': k, 'value': v, 'type': 'float64_array'} for k, v in values.items()]
        answer = self._request('setParameters', timeout, parameters=params)
        return {p['name']: p.get('value') for p in answer}
