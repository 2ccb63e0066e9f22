"""Is a Dask scheduler at this address? Asked before Dask's client is: Dask retries a
refused port until its timeout, and waits forever for a port that takes the connection
but never speaks (its handshake read has no timeout)."""

from __future__ import annotations

import re
import socket
import struct
import time

# The header of a Dask TCP message: its length, a little-endian uint64 (distributed.comm.tcp).
HEADER = struct.Struct("<Q")
MAX_HANDSHAKE = 1 << 20  # bytes; a scheduler's handshake is a few hundred


def not_a_scheduler(address, timeout: float) -> str | None:
    """Why `address` (tcp://host:port or host:port) is no Dask scheduler, found within
    `timeout` s, or None when it may be one: a scheduler sends its handshake as soon as
    it accepts. Other address forms are left to Dask."""
    match = re.fullmatch(r"(?:tcp://)?([^/:\[\]]+):(\d{1,5})/?", str(address))
    if not match:
        return None
    host, port = match[1], int(match[2])
    deadline = time.monotonic() + timeout
    try:
        with socket.create_connection((host, port), timeout=timeout) as peer:
            header = _read(peer, HEADER.size, deadline)
            (size,) = HEADER.unpack(header)
            if size > MAX_HANDSHAKE:
                return f"{host}:{port} answered, but not as a Dask scheduler does"
            _read(peer, size, deadline)
    except ConnectionRefusedError:
        return f"connection refused: nothing listens on {host}:{port}"
    except TimeoutError:
        return f"{host}:{port} sent no Dask handshake within {timeout:g} s"
    except EOFError:
        return f"{host}:{port} closed the connection without a Dask handshake"
    except (OSError, ValueError, OverflowError):  # unresolved, unroutable: Dask says so
        return None
    return None


def _read(peer: socket.socket, size: int, deadline: float) -> bytes:
    """Exactly `size` bytes from `peer` before `deadline` (TimeoutError, EOFError)."""
    data = b""
    while len(data) < size:
        left = deadline - time.monotonic()
        if left <= 0:
            raise TimeoutError
        peer.settimeout(left)
        chunk = peer.recv(min(size - len(data), 65536))
        if not chunk:
            raise EOFError
        data += chunk
    return data
