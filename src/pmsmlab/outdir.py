"""Output folders: one run per folder, named in a manifest, locked while it is written.

Every command that writes files claims its output folder with :func:`claim` first:

* The folder must be a folder (or not exist yet): an ``--out`` that is a file, or lies under
  a file, is refused with one line.
* **Manifest.** ``DIR/.pmsmlab-run.json`` names the command and the settings that wrote the
  folder, when, and the files it wrote. A folder holding another command's results, or the
  same command's results with other settings, is refused naming ``--force``; with ``force``
  the earlier run's files (those its manifest lists) are removed *before* the new run writes,
  so the folder never holds a mix of two runs. The point cache ``DIR/.cache`` is kept: its
  entries are keyed by their full settings, so nothing computed is lost. Rerunning the same
  command with the same settings (a resume after Ctrl-C, or a repeat) is always allowed.
  A non-empty folder without a manifest (files from elsewhere, or an older pmsmlab) is
  refused as well; with ``force`` its files are left in place (they are not ours to delete).
  A forced run that fails before writing anything (a typo in an option) puts the earlier
  run's files back: they are moved aside to ``DIR/.pmsmlab-replaced`` first, and deleted
  only once the new run has written.
* **Lock.** ``DIR/.pmsmlab.lock`` holds the process id while the run writes; a second run
  into the same folder is refused naming that process. A lock left by a process that no
  longer runs (killed, power cut) is removed with a warning.

Sub-folders that carry their own manifest are other runs and are left alone.

* **The reproduction is not a home for other runs.** A folder inside the folder of a
  ``pmsmlab reproduce`` run (``out/`` by default) is refused to every other command, unless
  ``force`` says it is meant: ``make clean`` removes the reproduction and its report is sent
  as a folder, so a run put there would be lost or shipped. The commands' defaults are
  ``runs/<command>``.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import os
import shutil
import socket
import warnings
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pmsmlab import __version__
from pmsmlab.errors import PmsmlabError, PmsmlabWarning
from pmsmlab.files import atomic_write_text

MANIFEST = ".pmsmlab-run.json"
LOCK = ".pmsmlab.lock"
#: Where a replaced run's files wait until the new run has written something.
ASIDE = ".pmsmlab-replaced"
#: Entries of a folder that belong to no single run's results.
_KEEP = frozenset({MANIFEST, LOCK, ASIDE, ".cache"})

_HELD: dict[Path, OutputDir] = {}


@dataclass
class OutputDir:
    """A claimed output folder (returned by :func:`claim`).

    Attributes
    ----------
    path : Path
        The folder.
    command : str
        The command that writes it, e.g. ``"bode"``.
    settings : dict
        The JSON-able settings of the run, as recorded in the manifest.
    status : str
        ``"running"`` until the run ends; then ``"ok"``, ``"failed"`` or ``"interrupted"``
        (set :attr:`status` before leaving the ``with`` block to record e.g. ``"diverged"``).
    """

    path: Path
    command: str
    settings: dict
    status: str = "running"
    started: str = field(default_factory=lambda: _now())


def _now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


def _jsonable(settings: Mapping[str, Any]) -> dict:
    """``settings`` as it reads back from JSON (so that a stored manifest compares equal)."""
    return json.loads(json.dumps(dict(settings), sort_keys=True, default=str))


def _check_is_folder(path: Path) -> None:
    """Refuse an ``--out`` that is a file or lies under one."""
    for p in (path, *path.parents):
        if p.exists() and not p.is_dir():
            where = "is a file" if p == path else f"lies under {p}, which is a file"
            raise PmsmlabError(f"--out {path}: {where}; give a folder")
        if p.is_dir():
            return


def _make_folder(path: Path) -> bool:
    """Create ``path``; True if it did not exist."""
    _check_is_folder(path)
    existed = path.is_dir()
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise PmsmlabError(
            f"--out {path}: cannot create the folder ({exc.strerror or exc})"
        ) from None
    return not existed


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, owned by someone else
        return True
    except OSError:
        return False
    return True


def _read_json(path: Path) -> dict | None:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def _lock(path: Path, command: str) -> Path:
    """Create ``path/LOCK`` exclusively, removing a stale one; refuse a live one."""
    lock = path / LOCK
    info = {"pid": os.getpid(), "host": socket.gethostname(), "command": command, "since": _now()}
    for _ in range(3):
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            _handle_existing_lock(lock, path)
            continue
        except OSError as exc:
            raise PmsmlabError(
                f"--out {path}: cannot write in the folder ({exc.strerror or exc})"
            ) from None
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            json.dump(info, fh)
        return lock
    raise PmsmlabError(f"--out {path}: cannot take the lock {lock}")


def _handle_existing_lock(lock: Path, path: Path) -> None:
    held = _read_json(lock) or {}
    pid, host = held.get("pid"), held.get("host")
    if isinstance(pid, int) and host == socket.gethostname() and not _pid_alive(pid):
        warnings.warn(
            f"{path}: removed the stale lock of process {pid} "
            f"(pmsmlab {held.get('command', '?')}, no longer running)",
            PmsmlabWarning,
            stacklevel=4,
        )
        with contextlib.suppress(FileNotFoundError):
            lock.unlink()
        return
    if not held and not lock.exists():
        return  # released meanwhile
    who = f"process {pid}" if pid else "another process"
    if host and host != socket.gethostname():
        who += f" on {host}"
    raise PmsmlabError(
        f"--out {path}: in use by {who} (pmsmlab {held.get('command', '?')} since "
        f"{held.get('since', '?')}); wait for it to finish or give another --out "
        f"(if no such run exists, delete {lock})"
    )


def _foreign_entries(path: Path) -> list[str]:
    """Entries of ``path`` that are neither bookkeeping nor a nested run's folder."""
    out = []
    for entry in sorted(path.iterdir()):
        if entry.name in _KEEP or entry.name.startswith(".") and entry.name.endswith(".tmp"):
            continue
        if entry.is_dir() and (entry / MANIFEST).exists():
            continue
        out.append(entry.name)
    return out


def _describe(manifest: dict) -> str:
    status = manifest.get("status", "?")
    status = "unfinished" if status == "running" else status
    return (
        f"the results of `pmsmlab {manifest.get('command', '?')}` "
        f"({status}, {manifest.get('finished') or manifest.get('started', '?')})"
    )


def _check_reuse(
    path: Path, command: str, settings: dict, force: bool, subdirs: Sequence[str]
) -> dict | None:
    """Refuse or allow writing ``command`` into ``path``; returns the manifest to replace."""
    old = _read_json(path / MANIFEST) or _legacy_manifest(path)
    if old is None:
        foreign = _foreign_entries(path)
        owner = _parent_owner(path) if foreign else None
        if owner is not None and not force:
            raise PmsmlabError(
                f"--out {path}: holds part of {_describe(owner[1])} in "
                f"{owner[0]}; give another --out, or --force to write there"
            )
        inside = None if command == "reproduce" else _reproduction_above(path)
        if inside is not None and not force:
            raise PmsmlabError(
                f"--out {path}: lies inside the reproduction in {inside} (written by "
                "`pmsmlab reproduce`; make clean removes it and its report ships it); give a "
                "folder outside it (runs/ is the home of your runs), or --force to write there"
            )
        if inside is not None:
            warnings.warn(
                f"{path}: inside the reproduction in {inside}, as --force asks (make clean "
                "removes it with the reproduction)",
                PmsmlabWarning,
                stacklevel=4,
            )
        if foreign and not force:
            raise PmsmlabError(
                f"--out {path}: holds files not written by a pmsmlab run ({foreign[0]}"
                f"{', ...' if len(foreign) > 1 else ''}); give an empty or new folder, or "
                "--force to write beside them"
            )
        if foreign:
            warnings.warn(
                f"{path}: writing beside {len(foreign)} earlier files that no "
                "pmsmlab manifest names (left in place)",
                PmsmlabWarning,
                stacklevel=4,
            )
        for sub in subdirs:
            nested = _read_json(path / sub / MANIFEST)
            if nested is not None and not force:
                raise PmsmlabError(
                    f"--out {path}: {path / sub} holds {_describe(nested)}; "
                    "give another --out, or --force to replace them"
                )
        return None
    same = old.get("command") == command and old.get("settings") == settings
    if same:
        return None
    if not force:
        what = "other settings" if old.get("command") == command else "another command"
        raise PmsmlabError(
            f"--out {path}: holds {_describe(old)}, a run with {what}; give another --out, "
            "or --force to replace them"
        )
    return old


def _legacy_manifest(path: Path) -> dict | None:
    """A folder written by ``pmsmlab reproduce`` before manifests existed, read from its
    ``run.json`` (which names the command and lists every file it wrote)."""
    run = _read_json(path / "run.json")
    if run is None or not isinstance(run.get("files"), list):
        return None
    command = run.get("command")
    if not (isinstance(command, list) and command[:2] == ["pmsmlab", "reproduce"]):
        return None
    return {
        "command": "reproduce",
        "settings": {"command": "reproduce", "quick": bool(run.get("quick"))},
        "files": [str(f) for f in run["files"]],
        "status": "ok",
        "finished": run.get("started", "?"),
    }


def _reproduction_above(path: Path) -> Path | None:
    """The folder above ``path`` that holds a reproduction (``pmsmlab reproduce``), if any."""
    here = Path(os.path.abspath(path))
    for parent in here.parents:
        manifest = _read_json(parent / MANIFEST) or _legacy_manifest(parent)
        if manifest is not None and manifest.get("command") == "reproduce":
            return Path(os.path.relpath(parent))
    return None


def _parent_owner(path: Path) -> tuple[Path, dict] | None:
    """The enclosing run whose manifest lists files inside ``path``, if any."""
    here = Path(os.path.abspath(path))
    for parent in here.parents:
        manifest = _read_json(parent / MANIFEST)
        if manifest is not None:
            prefix = here.relative_to(parent).as_posix() + "/"
            if any(str(f).startswith(prefix) for f in manifest.get("files", [])):
                return Path(os.path.relpath(parent)), manifest
            return None
    return None


def _set_aside(path: Path, old: dict) -> Path:
    """Move the files an earlier run's manifest lists into ``path/ASIDE`` (never the cache
    or nested runs); :func:`_finish` deletes them once the new run has written, or puts
    them back if it wrote nothing (a typo in an option must not cost the old results)."""
    root = path.resolve()
    aside = path / ASIDE
    if aside.exists():
        shutil.rmtree(aside)
    for rel in old.get("files", []):
        p = path / str(rel)
        try:
            inside = p.resolve().is_relative_to(root) and p.resolve() != root
        except OSError:
            inside = False
        if not inside or p.name in _KEEP or not (p.exists() or p.is_symlink()):
            continue
        target = aside / str(rel)
        target.parent.mkdir(parents=True, exist_ok=True)
        os.replace(p, target)
    _prune_empty_dirs(path)
    return aside


def _put_back(path: Path, aside: Path) -> None:
    """Undo :func:`_set_aside`."""
    for p in sorted(aside.rglob("*")):
        if p.is_file() or p.is_symlink():
            target = path / p.relative_to(aside)
            target.parent.mkdir(parents=True, exist_ok=True)
            os.replace(p, target)
    shutil.rmtree(aside, ignore_errors=True)


def _prune_empty_dirs(path: Path) -> None:
    for d in sorted((p for p in path.rglob("*") if p.is_dir()), key=lambda p: -len(p.parts)):
        parts = d.relative_to(path).parts
        if ".cache" in parts or ASIDE in parts:
            continue
        with contextlib.suppress(OSError):
            d.rmdir()  # only succeeds when empty


def _files_of_run(path: Path) -> list[str]:
    """Every file below ``path`` that this run owns (no bookkeeping, cache or nested runs)."""
    files: list[str] = []

    def walk(d: Path) -> None:
        for entry in sorted(d.iterdir()):
            if d == path and entry.name in _KEEP:
                continue
            if entry.name.endswith(".tmp") and entry.name.startswith("."):
                continue
            if entry.is_dir() and not entry.is_symlink():
                if (entry / MANIFEST).exists() or entry.name == ".cache":
                    continue
                walk(entry)
            else:
                files.append(entry.relative_to(path).as_posix())

    walk(path)
    return files


def _write_manifest(od: OutputDir, files: list[str] | None) -> None:
    data = {
        "command": od.command,
        "settings": od.settings,
        "status": od.status,
        "started": od.started,
        "pmsmlab_version": __version__,
    }
    if files is not None:
        data.update(finished=_now(), files=files)
    atomic_write_text(od.path / MANIFEST, json.dumps(data, indent=2, sort_keys=True) + "\n")


@contextlib.contextmanager
def claim(
    out: str | Path,
    command: str,
    settings: Mapping[str, Any],
    *,
    force: bool = False,
    subdirs: Sequence[str] = (),
) -> Iterator[OutputDir]:
    """Claim the output folder ``out`` for one run of ``command`` (module docstring).

    Parameters
    ----------
    out : str or Path
        The output folder (created if missing).
    command : str
        The command writing it, e.g. ``"simulate"``; recorded in the manifest.
    settings : mapping
        Everything the folder's contents depend on (JSON-able; other objects are recorded
        by ``str``). A rerun with equal settings may reuse the folder.
    force : bool
        Replace a folder holding another run's results (their files are removed first).
    subdirs : sequence of str
        Sub-folders the run writes; refused if one holds another run's manifest.

    Yields
    ------
    OutputDir
        Set its ``status`` to record how the run ended (default ``"ok"``).

    Raises
    ------
    PmsmlabError
        ``out`` is or lies under a file, cannot be created or written, is locked by a
        running process, or holds another run's results and ``force`` is false.
    """
    path = Path(out)
    key = path.resolve() if path.exists() else path.absolute()
    if key in _HELD:  # nested claim by the same process (CLI -> API): the outer one rules
        yield _HELD[key]
        return
    created = _make_folder(path)
    key = path.resolve()
    lock = _lock(path, command)
    od = OutputDir(path=path, command=command, settings=_jsonable(settings))
    try:
        old = _check_reuse(path, command, od.settings, force, subdirs)
    except BaseException:  # refused: the folder is left exactly as it was
        _unlock(lock, od.path if created else None)
        raise
    _HELD[key] = od
    previous = _read_text(path / MANIFEST)
    aside: Path | None = None
    try:
        if old is not None:
            aside = _set_aside(path, old)
        _write_manifest(od, None)
        yield od
        if od.status == "running":
            od.status = "ok"
    except KeyboardInterrupt:
        od.status = "interrupted"
        raise
    except BaseException:
        if od.status == "running":
            od.status = "failed"
        raise
    finally:
        _HELD.pop(key, None)
        _finish(od, lock, created, previous, aside)


def _read_text(path: Path) -> str | None:
    try:
        return path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return None


def _finish(
    od: OutputDir, lock: Path, created: bool, previous: str | None, aside: Path | None
) -> None:
    """Record the run in the manifest, unlock.

    A run that failed or was interrupted before writing any file leaves the folder as it
    found it: the earlier run's files (set aside by ``--force``) and manifest come back.
    """
    try:
        files = _files_of_run(od.path)
        wrote_nothing = od.status in ("failed", "interrupted") and not files
        if wrote_nothing and aside is not None:
            _put_back(od.path, aside)
            files = _files_of_run(od.path)
        elif aside is not None:
            shutil.rmtree(aside, ignore_errors=True)
        if wrote_nothing and previous is not None:
            atomic_write_text(od.path / MANIFEST, previous)
        elif wrote_nothing:
            (od.path / MANIFEST).unlink(missing_ok=True)
        elif od.status == "failed" and previous is not None and aside is None:
            atomic_write_text(od.path / MANIFEST, previous)  # a failed rerun: same run
        else:
            _write_manifest(od, files)
    except OSError:
        pass  # the run's own error (e.g. a full disk) is the one to report
    finally:
        _unlock(lock, od.path if created else None)


def _unlock(lock: Path, created: Path | None) -> None:
    """Remove the lock, and a folder this run created if it stayed empty."""
    with contextlib.suppress(OSError):
        lock.unlink()
    if created is not None:
        with contextlib.suppress(OSError):
            created.rmdir()  # a run that wrote nothing leaves no empty folder
