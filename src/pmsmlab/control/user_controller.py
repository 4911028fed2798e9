"""User controllers by reference: ``path/to/my_ctrl.py:make`` or ``package.module:make``.

A reference names a *factory*, ``make(motor, inverter, **options) -> Controller``, like the
registry's (:mod:`pmsmlab.control.registry`): ``motor`` is the nominal (design) model,
``inverter`` gives the control period ``inverter.T_s``, ``options`` the controller options
given on the command line (only those given). Wherever a controller name is accepted
(``simulate``, ``compare``, ``stiffness``, ``bode``, :func:`~pmsmlab.control.registry.
make_controller`), a reference is too; sweep workers (processes, Dask) import the factory by
the same reference, so a file reference is made absolute.

A file is imported as a module of its own, named after the SHA-256 of its bytes, so an
edited file is imported afresh; the same hash keys the user controller's sweep points in the
point cache (:func:`source_hash`), so an edited controller is never served stale points.
Only the factory's own file is hashed, not modules it imports.

From Python, :func:`pmsmlab.control.registry.register` gives a factory a short name.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import inspect
import sys
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import Any

from pmsmlab.control.base import Controller
from pmsmlab.errors import PmsmlabError

Factory = Callable[..., Controller]

_FILE_MODULES: dict[tuple[str, str], ModuleType] = {}


def is_reference(name: str) -> bool:
    """True if ``name`` is a ``module:factory`` or ``file.py:factory`` reference.

    Parameters
    ----------
    name : str
        A controller name as given by the user.
    """
    return isinstance(name, str) and ":" in name


def _split(ref: str) -> tuple[str, str]:
    where, _, attr = ref.rpartition(":")
    if not where or not attr.isidentifier():
        raise PmsmlabError(f"controller {ref}: expected FILE.py:FACTORY or package.module:FACTORY")
    return where, attr


def _is_file(where: str) -> bool:
    return where.endswith(".py") or "/" in where or "\\" in where


def canonical(ref: str) -> str:
    """The reference as workers must see it: a file made absolute, a module unchanged.

    Parameters
    ----------
    ref : str
        ``file.py:factory`` or ``package.module:factory``.
    """
    where, attr = _split(ref)
    if _is_file(where):
        return f"{Path(where).expanduser().resolve()}:{attr}"
    return ref


def _file_of(ref: str) -> Path:
    where, _ = _split(ref)
    if _is_file(where):
        path = Path(where).expanduser().resolve()
        if not path.is_file():
            raise PmsmlabError(f"controller {ref}: file {where} does not exist")
        return path
    module = _import(ref)
    source = inspect.getsourcefile(module)
    if source is None:
        raise PmsmlabError(f"controller {ref}: module {where} has no source file to hash")
    return Path(source)


def source_hash(ref: str) -> str:
    """SHA-256 (hex) of the source file that defines the factory of ``ref``.

    Parameters
    ----------
    ref : str
        A reference (see the module docstring).
    """
    return hashlib.sha256(_file_of(ref).read_bytes()).hexdigest()


def _load_file(path: Path, ref: str) -> ModuleType:
    data = path.read_bytes()
    key = (str(path), hashlib.sha256(data).hexdigest())
    if key in _FILE_MODULES:
        return _FILE_MODULES[key]
    name = f"pmsmlab_user_{path.stem}_{key[1][:16]}"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)  # type: ignore[arg-type]
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)  # type: ignore[union-attr]
    except Exception as exc:
        del sys.modules[name]
        raise PmsmlabError(
            f"controller {ref}: cannot import {path.name}: {_one_line(exc)}"
        ) from exc  # the cause keeps the user's frames (pmsmlab.user_code)
    _FILE_MODULES[key] = module
    return module


def _import(ref: str) -> ModuleType:
    where, _ = _split(ref)
    if _is_file(where):
        return _load_file(_file_of(ref), ref)
    try:
        return importlib.import_module(where)
    except Exception as exc:
        raise PmsmlabError(f"controller {ref}: cannot import {where}: {_one_line(exc)}") from None


def _one_line(exc: BaseException) -> str:
    message = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {message}" if message else type(exc).__name__


def load_factory(ref: str) -> Factory:
    """Import the factory that ``ref`` names.

    Parameters
    ----------
    ref : str
        ``file.py:factory`` (relative to the working directory) or
        ``package.module:factory``.

    Raises
    ------
    PmsmlabError
        The file does not exist, the module does not import, or it has no callable of
        that name; one line naming the file and the reason.
    """
    module = _import(ref)
    _, attr = _split(ref)
    factory = getattr(module, attr, None)
    if not callable(factory):
        raise PmsmlabError(
            f"controller {ref}: {attr!r} is not a callable of "
            f"{getattr(module, '__file__', module.__name__)}"
        )
    return factory


def build(ref: str, motor: Any, inverter: Any, **options: Any) -> Controller:
    """Call the factory of ``ref`` and check that it returns a :class:`Controller`.

    Parameters
    ----------
    ref : str
        A reference (see the module docstring).
    motor : MotorParams
        The nominal (design) motor model.
    inverter : InverterParams
        The inverter; ``inverter.T_s`` is the control period.
    **options
        Controller options (those given).

    Raises
    ------
    PmsmlabError
        As :func:`load_factory`; or the factory raised, or returned something else than a
        Controller.
    """
    factory = load_factory(ref)
    try:
        ctrl = factory(motor, inverter, **options)
    except PmsmlabError as exc:
        raise PmsmlabError(f"controller {ref}: {exc}") from None
    except Exception as exc:
        raise PmsmlabError(f"controller {ref}: the factory raised {_one_line(exc)}") from exc
    if not isinstance(ctrl, Controller):
        raise PmsmlabError(
            f"controller {ref}: the factory returned "
            f"{type(ctrl).__name__}, not a pmsmlab Controller"
        )
    return ctrl


def file_stem(name: str) -> str:
    """A file name stem for controller ``name``: ``my_ctrl.py:make`` → ``my_ctrl-make``.

    Parameters
    ----------
    name : str
        A registry name or a reference.
    """
    if not is_reference(name):
        return name
    where, attr = _split(name)
    base = Path(where).stem if _is_file(where) else where.rsplit(".", 1)[-1]
    return f"{base}-{attr}"
