"""Sweep-point executors and the point cache."""

from __future__ import annotations

import io
import json
import math
import os
import re
import signal
import subprocess
import sys
import textwrap
import time
import uuid
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from pmsmlab.analysis import executor as executor_module
from pmsmlab.analysis.cache import PointCache, canonical_json
from pmsmlab.analysis.executor import PointOutcome, check_executor, format_error, run_points
from pmsmlab.errors import ParameterError, PmsmlabError

SRC = Path(__file__).resolve().parents[2] / "src"


# --- point functions: top level, so they pickle by name -------------------------------------


def _mark(point: dict[str, Any]) -> None:
    """Leave one file per call in point["calls"] (works across processes)."""
    calls = point.get("calls")
    if calls:
        Path(calls, f"{point['x']}-{uuid.uuid4().hex}").touch()


#: Where a point error from this file says it was raised (the user's code: not pmsmlab's).
WHERE = r" \(in your code: \S*test_executor\.py, line \d+, in square\)"


def square(point: dict[str, Any]) -> dict[str, Any]:
    """Deterministic point: fails with a two-line message where x == point["fail_at"]."""
    _mark(point)
    x = point["x"]
    if x == point.get("fail_at"):
        raise ValueError(f"x = {x} is refused\nsecond line")
    time.sleep(point.get("sleep", 0.0))
    return {"x": x, "y": x * x, "s": math.sin(x), "v": np.arange(3) * x, "t": (x, "a")}


def interrupt_at(point: dict[str, Any]) -> dict[str, Any]:
    """Like Ctrl-C arriving while point["stop_at"] runs."""
    _mark(point)
    if point["x"] == point["stop_at"]:
        raise KeyboardInterrupt
    time.sleep(0.02)
    return {"y": point["x"] ** 2}


def die_at(point: dict[str, Any]) -> dict[str, Any]:
    """A worker crash (as by a segmentation fault) while point["die_at"] runs."""
    if point["x"] == point["die_at"]:
        time.sleep(0.3)  # let the results of the earlier points reach the parent
        os._exit(7)
    return {"y": point["x"] ** 2}


def not_a_dict(point: dict[str, Any]) -> Any:
    return [point["x"]]


def not_jsonable(point: dict[str, Any]) -> dict[str, Any]:
    return {"y": object()}


def _calls(directory: Path) -> dict[str, int]:
    """Calls per point, keyed by str(point["x"])."""
    counts: dict[str, int] = {}
    for path in directory.iterdir():
        x = path.name.rsplit("-", 1)[0]
        counts[x] = counts.get(x, 0) + 1
    return counts


def _points(n: int, **extra: Any) -> list[dict[str, Any]]:
    return [{"x": 0.25 * i, **extra} for i in range(n)]


# --- executors -------------------------------------------------------------------------------


@pytest.mark.slow
def test_serial_process_and_local_dask_agree_including_a_failure() -> None:
    points = _points(6, fail_at=0.5)
    runs = {
        name: run_points(square, points, executor=name, workers=2, progress=False)
        for name in ("serial", "process", "local")
    }
    reference = runs["serial"]
    assert [o.point for o in reference] == points
    assert reference[2].result is None
    assert re.fullmatch("ValueError: x = 0.5 is refused second line" + WHERE, reference[2].error)
    for i in (0, 1, 3, 4, 5):
        x = points[i]["x"]
        assert reference[i].error is None
        assert reference[i].result == {
            "x": x,
            "y": x * x,
            "s": math.sin(x),
            "v": [0.0, x, 2 * x],
            "t": [x, "a"],
        }
    for name, outcomes in runs.items():
        assert outcomes == reference, name
        assert all(not o.cached for o in outcomes)


def test_results_come_back_in_the_order_of_the_points() -> None:
    # The first points take longest, so they finish last.
    points = [{"x": i, "sleep": 0.05 * (5 - i)} for i in range(6)]
    outcomes = run_points(square, points, executor="process", workers=3, progress=False)
    assert [o.result["x"] for o in outcomes if o.result] == list(range(6))
    assert [o.point for o in outcomes] == points


def test_failed_point_is_one_line_and_the_others_survive() -> None:
    points = [{"x": 1}, {"x": 2, "fail_at": 2}, {"x": 3}]
    outcomes = run_points(square, points, executor="process", workers=2, progress=False)
    assert [o.ok for o in outcomes] == [True, False, True]
    assert re.fullmatch("ValueError: x = 2 is refused second line" + WHERE, outcomes[1].error)
    assert "\n" not in outcomes[1].error
    assert outcomes[0].result["y"] == 1 and outcomes[2].result["y"] == 9


def test_bad_results_are_point_errors() -> None:
    points = [{"x": 1}]
    [bad_type] = run_points(not_a_dict, points, executor="serial", progress=False)
    assert bad_type.error == "TypeError: fn returned list, expected a dict"
    [bad_json] = run_points(not_jsonable, points, executor="process", progress=False)
    assert bad_json.error is not None and bad_json.error.startswith("TypeError:")


def test_a_crashed_worker_fails_the_unfinished_points_only(tmp_path: Path) -> None:
    cache = PointCache(tmp_path / "cache")
    points = [{"x": i, "die_at": 2} for i in range(5)]
    outcomes = run_points(
        die_at, points, executor="process", workers=1, cache=cache, progress=False
    )
    assert [o.result for o in outcomes[:2]] == [{"y": 0}, {"y": 1}]
    for outcome in outcomes[2:]:
        assert outcome.result is None
        assert outcome.error is not None and outcome.error.startswith("BrokenProcessPool")
    assert cache.get(points[0]) == {"y": 0} and cache.get(points[2]) is None


def test_format_error() -> None:
    assert format_error(ValueError("a\n  b")) == "ValueError: a b"
    assert format_error(KeyError()) == "KeyError"


def test_empty_sweep() -> None:
    assert run_points(square, [], executor="process", progress=False) == []


def test_refuses_bad_arguments() -> None:
    with pytest.raises(ParameterError) as info:
        run_points(square, [{"x": 1}], executor="threads")
    assert info.value.field == "executor"
    with pytest.raises(ParameterError) as info:
        run_points(square, [{"x": 1}], workers=0)
    assert info.value.field == "workers"
    with pytest.raises(ParameterError) as info:
        run_points(lambda p: p, [{"x": 1}], executor="process", progress=False)
    assert info.value.field == "fn"
    with pytest.raises(ParameterError) as info:
        run_points(square, [{"x": 1}, [2]], executor="serial")  # type: ignore[list-item]
    assert info.value.field == "points[1]"
    with pytest.raises(ParameterError, match="JSON-able") as info:
        run_points(square, [{"x": {1, 2}}], executor="serial")
    assert info.value.field == "points[0]"


def test_unreachable_scheduler_is_a_user_error() -> None:
    import dask

    with dask.config.set({"distributed.comm.timeouts.connect": "0.5s"}):
        with pytest.raises(PmsmlabError, match="cannot connect to the Dask scheduler"):
            run_points(square, [{"x": 1}], executor="tcp://127.0.0.1:9", progress=False)


def test_progress_bar_only_on_a_terminal(monkeypatch: pytest.MonkeyPatch, terminal) -> None:
    fake = terminal()
    run_points(square, _points(3), executor="serial", desc="stiffness")
    assert "stiffness" in fake.getvalue() and "3/3" in fake.getvalue()

    quiet = terminal()
    run_points(square, _points(3), executor="serial", progress=False)
    assert quiet.getvalue() == ""

    pipe = io.StringIO()  # not a terminal
    monkeypatch.setattr(sys, "stderr", pipe)
    run_points(square, _points(3), executor="serial")
    assert pipe.getvalue() == ""


def where_am_i(point: dict[str, Any]) -> dict[str, Any]:
    """The worker's pid, its parent's pid and whether numba was imported before the point."""
    return {"pid": os.getpid(), "ppid": os.getppid(), "numba": "numba" in sys.modules}


def test_process_workers_come_from_a_preloaded_forkserver() -> None:
    # forkserver (module docstring): the workers are forked by the server, not by this
    # process, and start with the preloaded modules (numba) already imported.
    assert executor_module.START_METHOD == "forkserver"
    out = run_points(
        where_am_i, _points(4, sleep=0.05), executor="process", workers=2, progress=False
    )
    got = [o.result for o in out]
    assert all(r is not None for r in got)
    assert {r["ppid"] for r in got}.isdisjoint({os.getpid()})
    assert all(r["pid"] != os.getpid() for r in got)
    assert all(r["numba"] for r in got)


# --- cache -----------------------------------------------------------------------------------


def test_second_run_computes_nothing(tmp_path: Path) -> None:
    calls = tmp_path / "calls"
    calls.mkdir()
    cache = PointCache(tmp_path / "cache", version="v1")
    points = _points(5, calls=str(calls))
    first = run_points(square, points, executor="process", workers=2, cache=cache, progress=False)
    assert _calls(calls) == {str(p["x"]): 1 for p in points}
    assert not any(o.cached for o in first)

    second = run_points(square, points, executor="process", workers=2, cache=cache, progress=False)
    assert sum(_calls(calls).values()) == 5  # nothing recomputed
    assert all(o.cached for o in second)
    assert [o.result for o in second] == [o.result for o in first]

    other_version = PointCache(tmp_path / "cache", version="v2")
    third = run_points(square, points, executor="serial", cache=other_version, progress=False)
    assert not any(o.cached for o in third)
    assert sum(_calls(calls).values()) == 10


def test_failed_points_are_not_cached(tmp_path: Path) -> None:
    cache = PointCache(tmp_path)
    points = [{"x": 1, "fail_at": 1}, {"x": 2}]
    run_points(square, points, executor="serial", cache=cache, progress=False)
    again = run_points(square, points, executor="serial", cache=cache, progress=False)
    assert [o.cached for o in again] == [False, True]
    assert again[0].error is not None


def test_killed_sweep_resumes_without_recomputing_finished_points(tmp_path: Path) -> None:
    calls = tmp_path / "calls"
    calls.mkdir()
    cache_dir = tmp_path / "cache"
    points = _points(6, calls=str(calls))
    # A separate interpreter that dies abruptly (no cleanup, as under kill -9) in point 3.
    script = textwrap.dedent(
        f"""
        import os, uuid
        from pathlib import Path
        from pmsmlab.analysis.cache import PointCache
        from pmsmlab.analysis.executor import run_points

        def fn(point):
            Path(point["calls"], f"{{point['x']}}-{{uuid.uuid4().hex}}").touch()
            if point["x"] == 0.75:
                os._exit(3)
            return {{"y": point["x"] ** 2}}

        run_points(fn, {points!r}, executor="serial",
                   cache=PointCache({str(cache_dir)!r}, version="v"), progress=False)
        """
    )
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(SRC), os.environ.get("PYTHONPATH", "")]),
    }
    proc = subprocess.run(
        [sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 3, proc.stderr
    assert not list(cache_dir.glob("*.tmp")) and not list(cache_dir.glob(".*.tmp"))
    assert len(list(cache_dir.glob("*.json"))) == 3

    resumed = run_points(
        square,
        points,
        executor="process",
        workers=2,
        cache=PointCache(cache_dir, version="v"),
        progress=False,
    )
    assert [o.cached for o in resumed] == [True, True, True, False, False, False]
    assert [o.result["y"] for o in resumed] == [p["x"] ** 2 for p in points]
    # 0.75 was started twice (killed, then redone); every other point ran once.
    assert _calls(calls) == {"0.0": 1, "0.25": 1, "0.5": 1, "0.75": 2, "1.0": 1, "1.25": 1}


@pytest.mark.parametrize("executor", ["serial", "process"])
def test_interrupted_sweep_resumes(tmp_path: Path, executor: str) -> None:
    calls = tmp_path / "calls"
    calls.mkdir()
    cache = PointCache(tmp_path / "cache")
    points = [{"x": i, "stop_at": 4, "calls": str(calls)} for i in range(8)]
    with pytest.raises(KeyboardInterrupt):
        run_points(interrupt_at, points, executor=executor, workers=2, cache=cache, progress=False)
    finished = {p["x"] for p in points if cache.get(p) is not None}
    assert 4 not in finished
    if executor == "serial":
        assert finished == {0, 1, 2, 3}

    resumed = run_points(square, points, executor=executor, workers=2, cache=cache, progress=False)
    assert all(o.ok for o in resumed)
    assert {o.point["x"] for o in resumed if o.cached} == finished
    counts = _calls(calls)
    for x in finished:
        assert counts[str(x)] == 1, x  # computed once, before the interrupt, never again


def test_corrupt_cache_files_are_recomputed(tmp_path: Path) -> None:
    calls = tmp_path / "calls"
    calls.mkdir()
    cache = PointCache(tmp_path / "cache")
    points = [{"x": i, "calls": str(calls)} for i in range(4)]
    run_points(square, points, executor="serial", cache=cache, progress=False)
    whole = cache.path(points[0]).read_bytes()
    cache.path(points[0]).write_bytes(whole[: len(whole) // 2])  # torn write
    cache.path(points[1]).write_bytes(b"\xff\xfe\x00garbage")  # not even text
    cache.path(points[2]).write_text('{"version": "", "point": {"x": 99}, "result": {}}')

    again = run_points(square, points, executor="serial", cache=cache, progress=False)
    assert [o.cached for o in again] == [False, False, False, True]
    assert _calls(calls) == {"0": 2, "1": 2, "2": 2, "3": 1}
    assert all(cache.get(p) is not None for p in points)  # repaired


def test_cache_key_is_canonical_and_exact(tmp_path: Path) -> None:
    cache = PointCache(tmp_path, version="abc")
    a = {"f": 0.1, "name": "pi1", "nested": {"b": 1, "a": [1.5, 2]}}
    b = {"nested": {"a": [1.5, 2], "b": 1}, "name": "pi1", "f": 0.1}
    assert cache.key(a) == cache.key(b)
    assert len(cache.key(a)) == 64 and int(cache.key(a), 16) >= 0
    assert cache.key(a) != cache.key({**a, "f": float(np.nextafter(0.1, 1.0))})
    assert cache.key({"n": 1}) != cache.key({"n": 1.0})
    assert cache.key(a) != PointCache(tmp_path, version="abd").key(a)
    assert cache.key({"x": np.float64(0.1)}) == cache.key({"x": 0.1})
    assert canonical_json({"b": 1, "a": 0.1}) == '{"a":0.1,"b":1}'


def test_put_get_round_trip_and_atomic_write(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    cache = PointCache(tmp_path / "deep" / "dir")
    point = {"x": 1.0}
    assert cache.get(point) is None
    cache.put(point, {"gain": 1.0 / 3.0, "nan": math.nan})
    got = cache.get(point)
    assert got is not None and got["gain"] == 1.0 / 3.0 and math.isnan(got["nan"])
    entry = json.loads(cache.path(point).read_text())
    assert entry["point"] == point and entry["version"] == ""

    # A write that fails before the rename leaves the old entry and no temporary file.
    def broken_replace(src: str, dst: str) -> None:
        raise OSError("disk on fire")

    monkeypatch.setattr(os, "replace", broken_replace)
    with pytest.raises(OSError, match="disk on fire"):
        cache.put(point, {"gain": 2.0})
    monkeypatch.undo()
    assert cache.get(point)["gain"] == 1.0 / 3.0
    assert [p.name for p in cache.directory.iterdir()] == [cache.path(point).name]

    with pytest.raises(TypeError):
        cache.put(point, {"bad": object()})


def test_cache_directory_must_be_usable(tmp_path: Path) -> None:
    not_a_dir = tmp_path / "file"
    not_a_dir.write_text("x")
    with pytest.raises(ParameterError) as info:
        PointCache(not_a_dir)
    assert info.value.field == "cache"


def test_point_outcome_is_frozen() -> None:
    outcome = PointOutcome({"x": 1}, {"y": 1}, None, cached=False)
    assert outcome.ok
    with pytest.raises(AttributeError):
        outcome.cached = True  # type: ignore[misc]


def test_ctrl_c_stops_a_process_sweep_promptly(tmp_path: Path) -> None:
    # SIGINT to the parent (as Ctrl-C) while every worker is busy with a 60 s point: the
    # sweep must stop within seconds, terminate its workers and keep the finished point.
    started = tmp_path / "started"
    started.mkdir()
    cache_dir = tmp_path / "cache"
    script = tmp_path / "sweep.py"
    script.write_text(
        textwrap.dedent(
            f"""
            import os, time
            from pathlib import Path
            from pmsmlab.analysis.cache import PointCache
            from pmsmlab.analysis.executor import run_points

            def fn(point):
                if point["x"] == 0:
                    return {{"y": 0}}
                time.sleep(0.2)  # the quick point reaches the cache first
                Path({str(started)!r}, f"{{os.getpid()}} {{os.getppid()}}").touch()
                time.sleep(60)
                return {{"y": point["x"]}}

            if __name__ == "__main__":
                points = [{{"x": i}} for i in range(4)]
                run_points(fn, points, executor="process", workers=2,
                           cache=PointCache({str(cache_dir)!r}), progress=False)
            """
        )
    )
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(SRC), os.environ.get("PYTHONPATH", "")]),
    }
    proc = subprocess.Popen(
        [sys.executable, str(script)], env=env, stderr=subprocess.PIPE, text=True
    )
    try:
        deadline = time.monotonic() + 30
        while len(list(started.iterdir())) < 2:
            assert time.monotonic() < deadline, "workers did not start"
            assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
            time.sleep(0.05)
        workers = [tuple(map(int, p.name.split())) for p in started.iterdir()]
        assert all(ppid != proc.pid for _, ppid in workers)  # not forked from the parent
        t0 = time.monotonic()
        proc.send_signal(signal.SIGINT)
        _, stderr = proc.communicate(timeout=20)
        assert time.monotonic() - t0 < 10
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode != 0 and "KeyboardInterrupt" in stderr
    assert stderr.count("KeyboardInterrupt") == 1, stderr  # the workers stayed quiet
    deadline = time.monotonic() + 10
    for pid, _ in workers:
        while _alive(pid):
            assert time.monotonic() < deadline, f"worker {pid} survived"
            time.sleep(0.05)
    assert PointCache(cache_dir).get({"x": 0}) == {"y": 0}


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # A zombie (exited, not yet reaped) counts as dead.
    try:
        with open(f"/proc/{pid}/stat") as handle:
            return handle.read().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False


def test_a_figure_entry_is_fresh_only_with_its_data_and_its_files(tmp_path: Path) -> None:
    # the one cache also holds drawn figures: keyed by name, data digest and matplotlib
    from pmsmlab.analysis.cache import array_digest, figure_point

    cache = PointCache(tmp_path / "cache", version="v")
    png = tmp_path / "fig.png"
    data = {"curve": array_digest(np.arange(5.0)), "title": "t"}
    point = figure_point("bode", data)
    assert not cache.fresh(point, [png])  # never drawn
    png.write_bytes(b"png")
    cache.put(point, {"files": ["fig.png"]})
    assert cache.fresh(point, [png])
    assert not cache.fresh(figure_point("bode", {**data, "title": "u"}), [png])  # new data
    assert not cache.fresh(figure_point("stiffness", data), [png])  # another figure
    assert array_digest(np.arange(5.0)) != array_digest(np.arange(5.0) + 1e-12)
    assert not PointCache(tmp_path / "cache", version="w").fresh(point, [png])  # new code
    png.unlink()
    assert not cache.fresh(point, [png])  # a deleted file is drawn again


def test_check_executor_refuses_before_any_work() -> None:
    check_executor("process", 2)
    check_executor("tcp://host:8786")
    for bad, field in (("bogus", "executor"), ("", "executor")):
        with pytest.raises(ParameterError) as info:
            check_executor(bad)
        assert info.value.field == field
    for workers in (0, -1, 1.5, True):
        with pytest.raises(ParameterError) as info:
            check_executor("process", workers)  # type: ignore[arg-type]
        assert info.value.field == "workers"


def _hang_at_exit() -> None:
    """Worker initializer: the worker never exits by itself (a finalizer run at its exit
    sleeps for an hour), like a worker wedged on a queue lock that a killed sibling held."""
    import multiprocessing.util

    multiprocessing.util.Finalize(None, time.sleep, args=(3600.0,), exitpriority=100)


def test_pool_shutdown_is_bounded_when_a_worker_does_not_exit(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Every result is in, but a worker does not exit: the pool's exit terminates it after
    SHUTDOWN_TIMEOUT instead of waiting for it (CPython's shutdown(wait=True) would)."""
    import multiprocessing

    from pmsmlab.analysis import pool as pool_module

    monkeypatch.setattr(pool_module, "SHUTDOWN_TIMEOUT", 1.0)
    ctx = multiprocessing.get_context(executor_module.START_METHOD)
    before = set(multiprocessing.active_children())
    start = time.monotonic()
    with pool_module.process_pool(2, ctx, _hang_at_exit) as pool:
        ys = [r["y"] for r in pool.map(square, _points(4))]
        workers = [p for p in multiprocessing.active_children() if p not in before]
    elapsed = time.monotonic() - start
    assert ys == [p["x"] ** 2 for p in _points(4)]
    assert workers and not any(p.is_alive() for p in workers)
    assert 1.0 <= elapsed < 30.0, elapsed  # waited for the bound, not the hour
