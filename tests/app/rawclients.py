"""Clients that misbehave on purpose, on bare sockets: an HTTP upload that keeps sending, and a
WebSocket that sends but does not read (every library client reads in the background)."""

from __future__ import annotations

import base64
import os
import socket
import struct
import threading
import time
from typing import Optional


class Upload(threading.Thread):
    """``POST path`` with a body of ``size`` bytes sent as fast as the server takes it (by its
    ``Content-Length``, or chunked), in a thread; ``response`` is what came back, ``seconds``
    when, ``sent`` how much of the body the server took before it answered."""

    def __init__(self, port: int, size: int, token: Optional[str] = None, chunked: bool = False,
                 path: str = "/api/jobs"):
        super().__init__(daemon=True)
        self.port, self.size, self.token, self.chunked, self.path = port, size, token, chunked, path
        self.response = b""
        self.sent = 0
        self.seconds: Optional[float] = None

    def run(self) -> None:
        head = f"POST {self.path} HTTP/1.1\r\nHost: 127.0.0.1:{self.port}\r\nContent-Type: application/json\r\n"
        if self.token:
            head += f"Authorization: Bearer {self.token}\r\n"
        head += "Transfer-Encoding: chunked\r\n\r\n" if self.chunked else f"Content-Length: {self.size}\r\n\r\n"
        chunk = b"[" + b"1," * 32_767 + b"1"
        data = (b"%x\r\n" % len(chunk)) + chunk + b"\r\n" if self.chunked else chunk
        t0 = time.monotonic()
        with socket.create_connection(("127.0.0.1", self.port)) as sock:
            sock.sendall(head.encode())
            sock.setblocking(False)
            while self.sent < self.size and not self.response:
                try:
                    self.sent += sock.send(data)
                except BlockingIOError:
                    time.sleep(0.001)
                except OSError:
                    break
                try:
                    self.response += sock.recv(65536)
                except BlockingIOError:
                    pass
                except OSError:
                    break
            sock.setblocking(True)
            sock.settimeout(10)
            try:
                while not self._complete():   # headers and the whole body (the two may come apart)
                    more = sock.recv(65536)
                    if not more:
                        break
                    self.response += more
            except OSError:
                pass
        self.seconds = time.monotonic() - t0

    def _complete(self) -> bool:
        head, sep, body = self.response.partition(b"\r\n\r\n")
        if not sep:
            return False
        for line in head.split(b"\r\n")[1:]:
            name, _, value = line.partition(b":")
            if name.strip().lower() == b"content-length":
                return len(body) >= int(value.strip())
        return True

    @property
    def status(self) -> Optional[int]:
        try:
            return int(self.response.split(b" ", 2)[1])
        except (IndexError, ValueError):
            return None


class DeafSocket:
    """A WebSocket client that sends text messages and reads nothing until asked to."""

    def __init__(self, port: int, path: str):
        self.sock = socket.create_connection(("127.0.0.1", port))
        key = base64.b64encode(os.urandom(16)).decode()
        self.sock.sendall((f"GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
                           f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n")
                          .encode())
        self.buffer = b""
        while b"\r\n\r\n" not in self.buffer:
            self.buffer += self.sock.recv(4096)
        status, self.buffer = self.buffer.split(b"\r\n\r\n", 1)
        assert b" 101 " in status.split(b"\r\n")[0], status

    def send(self, text: str) -> None:
        payload = text.encode()
        mask = os.urandom(4)
        n = len(payload)
        head = bytes([0x81]) + (bytes([0x80 | n]) if n < 126 else bytes([0x80 | 126]) + struct.pack(">H", n))
        self.sock.sendall(head + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(payload)))

    def _read(self, n: int) -> bytes:
        while len(self.buffer) < n:
            more = self.sock.recv(1 << 20)
            if not more:
                raise ConnectionError("closed without a close frame")
            self.buffer += more
        out, self.buffer = self.buffer[:n], self.buffer[n:]
        return out

    def read_until_close(self, timeout: float = 30.0) -> tuple[int, int]:
        """Read every message up to the server's close frame: (its code, messages before it)."""
        self.sock.settimeout(timeout)
        messages = 0
        while True:
            b0, b1 = self._read(2)
            n = b1 & 0x7F
            if n == 126:
                n = struct.unpack(">H", self._read(2))[0]
            elif n == 127:
                n = struct.unpack(">Q", self._read(8))[0]
            payload = self._read(n)
            if b0 & 0x0F == 0x8:
                return (struct.unpack(">H", payload[:2])[0] if len(payload) >= 2 else 1005), messages
            messages += 1

    def close(self) -> None:
        self.sock.close()
