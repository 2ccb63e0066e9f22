"""`pool.connect` and its probe: an address where nothing listens is refused at once, one
that takes the connection but does not speak Dask within the connect timeout is refused
then (Dask itself would wait forever), naming the address and why."""

import socket
import threading
import time

import pytest

from fara_drake.errors import InputError
from fara_drake.runtime import pool
from fara_drake.runtime.scheduler_probe import not_a_scheduler

pytest.importorskip("dask.distributed")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def server():
    """A listening port on 127.0.0.1 that sends `reply` to whoever connects (None: says
    nothing), then holds or closes; returns its port."""
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen()
    held = []

    def serve(reply, close):
        def loop():
            while True:
                try:
                    peer, _ = listener.accept()
                except OSError:  # the listener closed
                    return
                if reply:
                    peer.sendall(reply)
                if close:
                    peer.close()
                else:
                    held.append(peer)

        threading.Thread(target=loop, daemon=True).start()
        return listener.getsockname()[1]

    yield serve
    listener.close()
    for peer in held:
        peer.close()


@pytest.mark.parametrize("form", ["tcp://127.0.0.1:{}", "127.0.0.1:{}"])
def test_a_port_where_nothing_listens_is_refused_naming_it(form):
    port = free_port()
    address = form.format(port)
    with pytest.raises(InputError) as err:
        pool.connect(address)
    assert str(err.value) == (
        f"--scheduler {address!r}: no Dask scheduler reached there "
        f"(connection refused: nothing listens on 127.0.0.1:{port})"
    )


def test_a_port_that_never_speaks_is_refused_after_the_connect_timeout(server, monkeypatch):
    monkeypatch.setattr(pool, "CONNECT_TIMEOUT", 0.5)
    port = server(None, close=False)
    with pytest.raises(InputError) as err:
        pool.connect(f"tcp://127.0.0.1:{port}")
    assert str(err.value).endswith(
        f"no Dask scheduler reached there (127.0.0.1:{port} sent no Dask handshake within 0.5 s)"
    )


@pytest.mark.parametrize(
    "reply, close, why",
    [
        (b"SSH-2.0-OpenSSH_9.6\r\n", False, "answered, but not as a Dask scheduler does"),
        (b"", True, "closed the connection without a Dask handshake"),
        (b"\x10\x00\x00\x00\x00\x00\x00\x00 short", True, "closed the connection without"),
        (b"\x10\x00\x00\x00\x00\x00\x00\x00 short", False, "sent no Dask handshake within 0.5 s"),
    ],
)
def test_a_port_that_does_not_speak_dask_is_named(server, reply, close, why):
    port = server(reply, close)
    assert why in not_a_scheduler(f"127.0.0.1:{port}", timeout=0.5)


def test_a_whole_handshake_is_left_to_dask(server):
    port = server(b"\x05\x00\x00\x00\x00\x00\x00\x00hello", close=False)
    assert not_a_scheduler(f"tcp://127.0.0.1:{port}", timeout=5) is None


@pytest.mark.parametrize("address", ["tls://127.0.0.1:1", "inproc://x", "ucx://h:1", "[::1]:1"])
def test_other_address_forms_are_left_to_dask(address):
    assert not_a_scheduler(address, timeout=0.5) is None


@pytest.mark.parametrize(
    "address, reason",
    [
        ("tcp://localhost", "missing port number in address 'localhost'"),
        ("http://h:1", "unknown address scheme 'http'"),
    ],
)
def test_an_address_dask_cannot_parse_is_refused_at_once_without_a_wait(address, reason):
    """B5: a parse error said "no Dask scheduler reached there within 5 s" at once."""
    start = time.perf_counter()
    with pytest.raises(InputError) as err:
        pool.connect(address)
    assert str(err.value).startswith(f"--scheduler {address!r}: not a scheduler address (")
    assert reason in str(err.value) and "within" not in str(err.value)
    assert time.perf_counter() - start < pool.CONNECT_TIMEOUT


@pytest.mark.parametrize("address", ["", "  "])
def test_an_empty_address_is_refused_not_taken_for_no_scheduler(address):
    """D7: `--scheduler ''` ran on local processes."""
    with pytest.raises(InputError) as err:
        pool.check_scheduler(address)
    assert str(err.value).startswith(
        f"--scheduler {address!r}: an empty address is not a Dask scheduler"
    )
