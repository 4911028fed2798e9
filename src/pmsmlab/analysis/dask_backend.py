"""The Dask executors of :func:`pmsmlab.analysis.executor.run_points`: a throw-away
:class:`distributed.LocalCluster` (``"local"``) or a running scheduler at an address, checked
before any point is sent (plain TCP, then the scheduler's ``identity`` handshake, each under
:data:`DASK_TIMEOUT` or the bound set by :func:`dask_timeout`).
"""

from __future__ import annotations

import asyncio
import contextlib
import functools
import logging
import socket
import threading
from collections.abc import Iterator
from typing import Any

from pmsmlab.analysis.point_call import (
    Finish,
    PointFn,
    call_point,
    check_executor_name,
    format_error,
)
from pmsmlab.errors import ParameterError, PmsmlabError

#: Default bound (s) on connecting to a Dask scheduler and on its handshake; see
#: :func:`dask_timeout` and ``--dask-timeout``.
DASK_TIMEOUT = 15.0


_dask_timeout = [DASK_TIMEOUT]


def _check_timeout(timeout: float | None) -> float:
    if timeout is None:
        return _dask_timeout[0]
    if (
        isinstance(timeout, bool)
        or not isinstance(timeout, int | float)
        or not (0 < timeout < float("inf"))
    ):
        raise ParameterError("dask_timeout", f"must be a number of seconds > 0, got {timeout!r}")
    return float(timeout)


@contextlib.contextmanager
def dask_timeout(seconds: float) -> Iterator[float]:
    """Set the default Dask connect/handshake bound of :func:`run_points` within a block.

    Parameters
    ----------
    seconds : float
        The bound (s), > 0.
    """
    value = _check_timeout(seconds)
    before = _dask_timeout[0]
    _dask_timeout[0] = value
    try:
        yield value
    finally:
        _dask_timeout[0] = before


def _tcp_host_port(address: str) -> tuple[str, int] | None:
    rest = address.split("://", 1)[1] if "://" in address else address
    if address.startswith(("tcp://", "tls://")) or "://" not in address:
        host, _, port = rest.rpartition(":")
        if host and port.isdigit():
            return host.strip("[]"), int(port)
    return None


async def _identity(address: str, timeout: float) -> dict:
    from distributed.comm import connect

    comm = await connect(address, timeout=timeout)
    try:
        await comm.write({"op": "identity", "reply": True})
        return await comm.read()
    finally:
        comm.abort()


def check_dask_scheduler(address: str, timeout: float | None = None) -> None:
    """Check that a Dask scheduler answers at ``address`` within ``timeout`` seconds.

    First a plain TCP connection (a refused port or an unknown host fails at once), then
    the scheduler's ``identity`` handshake under a deadline: a listener that is not a Dask
    scheduler (an HTTP server, a silent socket) is refused instead of waited on forever.

    Parameters
    ----------
    address : str
        ``tcp://host:port`` (or ``host:port``).
    timeout : float, optional
        Bound in seconds on each of the two steps (default :data:`DASK_TIMEOUT`).

    Raises
    ------
    PmsmlabError
        Naming the address and the cause.
    """
    check_executor_name(address)
    timeout = _check_timeout(timeout)
    where = f"cannot connect to the Dask scheduler at {address}"
    hp = _tcp_host_port(address)
    if hp is not None:
        try:
            socket.create_connection(hp, timeout=timeout).close()
        except TimeoutError:
            raise PmsmlabError(
                f"{where}: no answer within {timeout:g} s (--dask-timeout)"
            ) from None
        except OSError as exc:
            raise PmsmlabError(f"{where}: {exc.strerror or format_error(exc)}") from None
        address = f"tcp://{hp[0]}:{hp[1]}" if "://" not in address else address
    if not address.startswith("tcp://"):
        return  # tls:// etc. need the cluster's security settings: Client checks those
    try:
        reply = _bounded_identity(address, timeout)
    except TimeoutError:
        raise PmsmlabError(
            f"{where}: the handshake got no answer within {timeout:g} s "
            "(--dask-timeout); is it a Dask scheduler?"
        ) from None
    except Exception as exc:  # a foreign protocol fails in many ways (MemoryError included)
        raise PmsmlabError(
            f"{where}: not a Dask scheduler (handshake failed: {format_error(exc)[:120]})"
        ) from None
    if not isinstance(reply, dict) or reply.get("type") != "Scheduler":
        raise PmsmlabError(f"{where}: not a Dask scheduler (it answered {str(reply)[:80]!r})")


def _bounded_identity(address: str, timeout: float) -> Any:
    """The scheduler's ``identity`` reply, in a thread of its own joined within ``2 timeout + 1``
    seconds: ``asyncio.wait_for`` waits for the cancelled handshake to finish, and
    ``asyncio.run`` for the event loop's executor threads, either of which a foreign server
    can hold indefinitely. Raises :class:`TimeoutError` past the bound, else what the
    handshake raised."""
    out: dict[str, Any] = {}

    def handshake() -> None:
        try:
            out["reply"] = asyncio.run(asyncio.wait_for(_identity(address, timeout), timeout))
        except BaseException as exc:  # handed to the caller's thread
            out["error"] = exc

    thread = threading.Thread(target=handshake, name="pmsmlab-dask-identity", daemon=True)
    thread.start()
    thread.join(2.0 * timeout + 1.0)
    if thread.is_alive():
        raise TimeoutError
    if "error" in out:
        raise out["error"]
    return out["reply"]


@contextlib.contextmanager
def _dask_client(executor: str, n_workers: int, timeout: float) -> Iterator[Any]:
    try:
        import dask
        import distributed
    except ImportError as exc:  # pragma: no cover - a declared dependency
        raise PmsmlabError(f"the Dask executor needs dask[distributed]: {exc}") from exc
    if executor == "local":
        cluster = distributed.LocalCluster(
            n_workers=n_workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
        )
        try:
            with distributed.Client(cluster) as client:
                yield client
        finally:
            cluster.close()
        return
    check_dask_scheduler(executor, timeout)
    with (
        dask.config.set({"distributed.comm.timeouts.connect": f"{timeout}s"}),
        _quiet_logger("distributed"),
    ):
        try:
            client = distributed.Client(executor, timeout=timeout)
        except (OSError, TimeoutError, ValueError) as exc:
            raise PmsmlabError(
                f"cannot connect to the Dask scheduler at {executor}: {format_error(exc)}"
            ) from exc
        try:
            yield client
        finally:
            with contextlib.suppress(Exception):
                client.close(timeout=timeout)  # the remote cluster stays up


@contextlib.contextmanager
def _quiet_logger(name: str) -> Iterator[None]:
    """Keep a library's logged tracebacks (e.g. on a lost scheduler) off the user's terminal;
    what happened reaches the user as the points' one-line errors."""
    names = [name] + [n for n in logging.root.manager.loggerDict if n.startswith(name + ".")]
    loggers = [logging.getLogger(n) for n in names]
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(logging.CRITICAL + 1)
    try:
        yield
    finally:
        for lg, level in zip(loggers, levels, strict=True):
            lg.setLevel(level)


def _dask_point_error(exc: BaseException, executor: str) -> str:
    text = format_error(exc)
    if "scheduler-connection-lost" in text or type(exc).__name__ == "CancelledError":
        return (
            f"SchedulerLost: the connection to the Dask scheduler at {executor} was lost "
            "before this point finished (rerun to resume from the cache)"
        )
    return text


def run_dask(
    fn: PointFn,
    sent: list[dict[str, Any]],
    todo: list[int],
    executor: str,
    n_workers: int,
    finish: Finish,
    timeout: float | None = None,
) -> None:
    """Run ``fn`` on the points ``sent[i]`` for ``i`` in ``todo`` on a Dask cluster, calling
    ``finish(i, result, error)`` as each ends.

    Parameters
    ----------
    fn : callable
        The point function (importable by name on the workers).
    sent : list of dict
        The points as sent (JSON types).
    todo : list of int
        The indices to run.
    executor : str
        ``"local"`` or a scheduler address.
    n_workers : int
        Workers of a local cluster.
    finish : callable
        Called once per point.
    timeout : float, optional
        Bound (s) on connecting and on the handshake.
    """
    import distributed

    with _dask_client(executor, n_workers, _check_timeout(timeout)) as client:
        call = functools.partial(call_point, fn)
        futures = client.map(call, [sent[i] for i in todo], pure=False)
        index = {future.key: i for future, i in zip(futures, todo, strict=True)}
        try:
            for future in distributed.as_completed(futures):
                i = index[future.key]
                try:
                    result, error = future.result()
                except Exception as exc:  # e.g. KilledWorker, or the scheduler was lost
                    result, error = None, _dask_point_error(exc, executor)
                finish(i, result, error)
                future.release()
        except BaseException:
            with contextlib.suppress(Exception):
                client.cancel(futures)
            raise
