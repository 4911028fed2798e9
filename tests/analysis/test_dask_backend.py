"""The Dask scheduler checked before any work (pmsmlab.analysis.dask_backend): a refused port
before the operating points, a bounded default timeout, a listener that is not a scheduler
refused instead of waited on."""

from __future__ import annotations

import time

import pytest

from pmsmlab.errors import ParameterError, PmsmlabError


def test_dask_is_checked_before_operating_points(monkeypatch):
    import socket

    import pmsmlab.analysis.sweep as sw

    def never(*args, **kwargs):
        raise AssertionError("an operating point was computed")

    monkeypatch.setattr(sw, "reach_operating_point", never)
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    t0 = time.perf_counter()
    with pytest.raises(PmsmlabError, match=f"127.0.0.1:{port}: Connection refused"):
        sw.run_sweep(sw.SweepSettings(kind="bode"), ["pi-1"], executor=f"tcp://127.0.0.1:{port}")
    assert time.perf_counter() - t0 < 5


def test_dask_timeout_default_is_bounded():
    from pmsmlab.analysis.dask_backend import DASK_TIMEOUT, dask_timeout

    assert DASK_TIMEOUT <= 15
    with pytest.raises(ParameterError, match="dask_timeout"), dask_timeout(-1):
        pass


def test_an_http_server_is_not_taken_for_a_dask_scheduler():
    import http.server
    import threading

    from pmsmlab.analysis.dask_backend import check_dask_scheduler

    class Handler(http.server.BaseHTTPRequestHandler):
        timeout = 1.0  # a probe left open must not hold the server (and shutdown) forever

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    server.daemon_threads = True
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    address = f"tcp://127.0.0.1:{server.server_address[1]}"
    try:
        t0 = time.perf_counter()
        with pytest.raises(
            PmsmlabError,
            match=f"cannot connect to the Dask scheduler at "
            f"{address}: (not a Dask scheduler|the handsh)",
        ):
            check_dask_scheduler(address, 2.0)
        assert time.perf_counter() - t0 < 5
    finally:
        server.shutdown()
        server.server_close()


def test_a_handshake_that_ignores_its_deadline_is_abandoned(monkeypatch):
    """A handshake that swallows the cancellation of its deadline (``asyncio.wait_for``
    then waits for it, here 30 s, and takes its late "Scheduler" reply) is refused within
    the check's own bound instead."""
    import asyncio
    import socket

    from pmsmlab.analysis import dask_backend

    async def stubborn(address, timeout):
        for _ in range(300):
            try:
                await asyncio.sleep(0.1)
            except asyncio.CancelledError:
                continue
        return {"type": "Scheduler"}

    monkeypatch.setattr(dask_backend, "_identity", stubborn)
    listener = socket.create_server(("127.0.0.1", 0))
    address = f"tcp://127.0.0.1:{listener.getsockname()[1]}"
    try:
        t0 = time.perf_counter()
        with pytest.raises(PmsmlabError, match="the handshake got no answer within 0.2 s"):
            dask_backend.check_dask_scheduler(address, 0.2)
        assert time.perf_counter() - t0 < 10
    finally:
        listener.close()
