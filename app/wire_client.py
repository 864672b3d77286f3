"""A client that speaks viser's websocket protocol by hand (no browser), for tests and
benchmarks: msgpack maps up, zstd-compressed msgpack batches down.

It does what a browser does (or a hostile page could): discovers every control from the
replay that ends with a ReplayDoneMessage, sends GuiUpdateMessages, and reads the
server's frames with their arrival times.
"""

from __future__ import annotations

import socket
import time
from collections.abc import Iterator
from dataclasses import dataclass

import msgpack
import viser
import zstandard
from websockets.sync.client import ClientConnection, connect

CONNECT_TIMEOUT_S = 10.0
# The server keeps streaming poses; a client that stopped reading should not wait for the
# whole close handshake.
CLOSE_TIMEOUT_S = 0.5
# SO_LINGER on with a zero timeout: close() sends a TCP reset instead of a FIN.
LINGER_RESET = (1).to_bytes(4, "little") + (0).to_bytes(4, "little")
FRAME_HEADER_BYTES = 16  # two little-endian uint64: msgpack size, compressed size
# A camera message: viser runs a client's GUI callbacks only after it has sent one.
CAMERA_MESSAGE = {
    "type": "ViewerCameraMessage", "wxyz": [1.0, 0.0, 0.0, 0.0], "position": [1.0, -1.0, 0.7],
    "fov": 1.0, "near": 0.01, "far": 100.0, "image_height": 480, "image_width": 640,
    "look_at": [0.2, 0.0, 0.3], "up_direction": [0.0, 0.0, 1.0],
}


@dataclass(frozen=True)
class Frame:
    """One server frame: its messages and when it arrived (time.perf_counter)."""

    arrival_s: float
    messages: list[dict]
    size_bytes: int


def frame_payload(frame: bytes) -> bytes:
    """The msgpack part of one server frame, decompressed (binary buffers appended after
    it are not needed by these clients and are left out)."""
    inner_len = int.from_bytes(frame[:8], "little")
    compressed_len = int.from_bytes(frame[8:FRAME_HEADER_BYTES], "little")
    return zstandard.ZstdDecompressor().decompress(
        frame[FRAME_HEADER_BYTES:FRAME_HEADER_BYTES + compressed_len],
        max_output_size=inner_len)


def decode_payload(payload: bytes) -> list[dict]:
    """The messages of a frame's payload (`frame_payload`)."""
    return msgpack.unpackb(payload, strict_map_key=False)["messages"]


def decode_frame(frame: bytes) -> list[dict]:
    """The messages of one server frame."""
    return decode_payload(frame_payload(frame))


class RawClient:
    """One websocket connection to a viser server on 127.0.0.1.

    Args:
        port: the server's port.
        send_camera: send a camera message after the replay (viser runs GUI callbacks
            only for clients that did).
        path: the websocket URL path and query (e.g. "/?token=..." in teacher mode).
        timeout_s: longest wait for the connection and the replay.
    """

    def __init__(self, port: int, send_camera: bool = True, path: str = "/",
                 timeout_s: float = CONNECT_TIMEOUT_S) -> None:
        # max_queue=None: frames queue without bound until read. A test reads only now
        # and then (it waits on the sim meanwhile); with a bounded queue the websocket
        # library would stop reading the socket, miss the keepalive pings, and either
        # side would close the connection after 20 s.
        self.ws: ClientConnection = connect(
            f"ws://127.0.0.1:{port}{path}", subprotocols=[f"viser-v{viser.__version__}"],
            max_size=None, max_queue=None, open_timeout=timeout_s,
            close_timeout=CLOSE_TIMEOUT_S)
        self.replay = self._read_until_replay_done(timeout_s)
        self.controls = {m["props"]["label"]: m for m in self.replay
                         if m["type"].startswith("Gui") and m.get("props", {}).get("label")}
        if send_camera:
            self.send(CAMERA_MESSAGE)

    def _read_until_replay_done(self, timeout_s: float) -> list[dict]:
        messages: list[dict] = []
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            batch = decode_frame(self.ws.recv(timeout=timeout_s))
            messages.extend(batch)
            if any(m["type"] == "ReplayDoneMessage" for m in batch):
                return messages
        raise TimeoutError("no ReplayDoneMessage from the server")

    def _arrivals(self, duration_s: float) -> Iterator[tuple[float, bytes]]:
        """(arrival time, raw bytes) of every frame that arrives within `duration_s`."""
        end = time.monotonic() + duration_s
        while (left := end - time.monotonic()) > 0:
            try:
                raw = self.ws.recv(timeout=left)
            except TimeoutError:
                return
            if isinstance(raw, bytes):  # viser sends binary frames only
                yield time.perf_counter(), raw

    def frames(self, duration_s: float) -> list[Frame]:
        """Every frame that arrives within `duration_s`."""
        return [Frame(t, decode_frame(raw), len(raw)) for t, raw in self._arrivals(duration_s)]

    def payloads(self, duration_s: float) -> list[tuple[float, bytes]]:
        """(arrival time, `frame_payload`) of every frame that arrives within
        `duration_s`, undecoded: a client that looks for a few messages in the scene's
        stream can skip the frames that do not name them (msgpack keeps strings as
        they are), and so keep up with the stream on a busy machine."""
        return [(t, frame_payload(raw)) for t, raw in self._arrivals(duration_s)]

    def read(self, duration_s: float) -> list[dict]:
        """Every message that arrives within `duration_s`."""
        return [m for f in self.frames(duration_s) for m in f.messages]

    def send(self, message: dict) -> None:
        self.ws.send(msgpack.packb(message))

    def send_raw(self, data: bytes | str) -> None:
        """A frame as is (bytes: binary frame, str: text frame)."""
        self.ws.send(data)

    def uuid(self, label: str) -> str:
        return self.controls[label]["uuid"]

    def set_value(self, label: str, value: object) -> None:
        self.send({"type": "GuiUpdateMessage", "uuid": self.uuid(label),
                   "updates": {"value": value}})

    def click(self, label: str) -> None:
        self.set_value(label, True)

    def close(self) -> None:
        self.ws.close()

    def cut(self) -> None:
        """Drop the TCP connection without a websocket close (a crashed browser, a
        pulled cable): RST, no close frame."""
        sock = self.ws.socket
        try:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, LINGER_RESET)
            sock.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass
        sock.close()
