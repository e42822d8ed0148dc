"""snake_view's test helper: a client of the Foxglove WebSocket protocol, written from its
specification, for the live view's tests and benchmark (tests/test_view_node.py,
benchmarks/view_peers.py). Its imports (websockets) are test dependencies.

The Foxglove SDK has no Python client, and the protocol is what the Foxglove app speaks, so
this one is written from the documented protocol (subprotocol foxglove.sdk.v1, the SDK's name
for ws-protocol v1): JSON text frames serverInfo / advertise / unadvertise / status from the
server, subscribe / unsubscribe from the client; binary frames 0x01 message data (u32
subscription id, u64 log time, payload) and 0x02 time (u64), little endian. It shares no code
with the live view (live_view_node imports nothing of it), so it checks the server
independently. A thread receives; the caller reads the state under a lock.
"""

from __future__ import annotations

import json
import struct
import threading
from dataclasses import dataclass, field

from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

SUBPROTOCOL = "foxglove.sdk.v1"
MESSAGE_DATA, TIME = 0x01, 0x02


@dataclass
class Received:
    """One message data frame: its log time (ns) and payload."""

    log_time: int
    payload: bytes


@dataclass
class ClientState:
    """What the client has heard from the server so far."""

    server_info: dict | None = None
    sessions: list[str] = field(default_factory=list)  # sessionId of every serverInfo
    channels: dict[str, dict] = field(default_factory=dict)  # topic -> advertised channel
    withdrawn: list[str] = field(default_factory=list)  # topics unadvertised, in order
    statuses: list[dict] = field(default_factory=list)
    messages: dict[str, list[Received]] = field(default_factory=dict)  # topic -> in order
    times: list[int] = field(default_factory=list)
    closed: bool = False


class FoxgloveClient:
    """One connection; use as a context manager."""

    def __init__(self, url: str, open_timeout: float = 10.0):
        self.ws = connect(url, subprotocols=[SUBPROTOCOL], proxy=None, open_timeout=open_timeout)
        self.lock = threading.Lock()
        self.state = ClientState()
        self._subs: dict[int, str] = {}  # subscription id -> topic
        self._next_id = 1
        self._thread = threading.Thread(target=self._receive, daemon=True, name="fg-client")
        self._thread.start()

    def __enter__(self) -> FoxgloveClient:
        return self

    def __exit__(self, *_exc) -> None:
        self.close()

    def close(self) -> None:
        """Close the connection and wait for the reader thread."""
        self.ws.close()
        self._thread.join(5)

    # -- requests ----------------------------------------------------------------------------
    def subscribe(self, *topics: str) -> None:
        """Subscribe to advertised topics (their channels must be known)."""
        subscriptions = []
        with self.lock:
            for topic in topics:
                sub_id = self._next_id
                self._next_id += 1
                self._subs[sub_id] = topic
                self.state.messages.setdefault(topic, [])
                subscriptions.append({"id": sub_id, "channelId": self.state.channels[topic]["id"]})
        self.send({"op": "subscribe", "subscriptions": subscriptions})

    def subscribe_channel_id(self, channel_id: int) -> None:
        """A subscription to any channel id, known to the server or not."""
        with self.lock:
            sub_id = self._next_id
            self._next_id += 1
        self.send({"op": "subscribe", "subscriptions": [{"id": sub_id, "channelId": channel_id}]})

    def send(self, message: dict | str | bytes) -> None:
        """Send one frame: a dict as JSON text, str or bytes as they are."""
        self.ws.send(json.dumps(message) if isinstance(message, dict) else message)

    # -- reading -----------------------------------------------------------------------------
    def snapshot(self, topic: str) -> list[Received]:
        """The messages received on topic so far, in order."""
        with self.lock:
            return list(self.state.messages.get(topic, []))

    def count(self, topic: str) -> int:
        """How many messages topic has received."""
        with self.lock:
            return len(self.state.messages.get(topic, []))

    def has_channel(self, topic: str) -> bool:
        """Whether the server has advertised topic."""
        with self.lock:
            return topic in self.state.channels

    def channel(self, topic: str) -> dict:
        """The server's advertisement of topic's channel."""
        with self.lock:
            return dict(self.state.channels[topic])

    def _receive(self) -> None:
        try:
            for frame in self.ws:
                if isinstance(frame, str):
                    self._on_text(json.loads(frame))
                else:
                    self._on_binary(frame)
        except ConnectionClosed:
            pass
        finally:
            with self.lock:
                self.state.closed = True

    def _on_text(self, message: dict) -> None:
        with self.lock:
            op = message.get("op")
            if op == "serverInfo":
                self.state.server_info = message
                self.state.sessions.append(message.get("sessionId"))
            elif op == "advertise":
                for channel in message["channels"]:
                    self.state.channels[channel["topic"]] = channel
            elif op == "unadvertise":
                gone = set(message["channelIds"])
                for topic, channel in list(self.state.channels.items()):
                    if channel["id"] in gone:
                        del self.state.channels[topic]
                        self.state.withdrawn.append(topic)
            elif op == "status":
                self.state.statuses.append(message)

    def _on_binary(self, frame: bytes) -> None:
        op = frame[0]
        with self.lock:
            if op == MESSAGE_DATA:
                sub_id, log_time = struct.unpack_from("<IQ", frame, 1)
                topic = self._subs.get(sub_id)
                if topic is not None:
                    self.state.messages[topic].append(Received(log_time, bytes(frame[13:])))
            elif op == TIME:
                self.state.times.append(struct.unpack_from("<Q", frame, 1)[0])
