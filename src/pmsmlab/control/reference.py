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

From Python, :func:`register` gives a factory a short name.
"""

from __future__ import annotations

import dataclasses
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
_REGISTERED: dict[str, Factory] = {}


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


def register(name: str, factory: Factory, *, settings: Any = None, replace: bool = False) -> None:
    """Offer ``factory`` under ``name`` wherever a registry name is accepted (Python API).

    Parameters
    ----------
    name : str
        Short name, e.g. ``"my-pi"`` (lower case, no ``:``).
    factory : callable
        ``factory(motor, inverter, **options) -> Controller``. Sweeps with worker processes
        or Dask import it by ``factory.__module__:factory.__qualname__``, so for those it
        must be defined at the top level of an importable module.
    settings : dataclass instance, optional
        The controller's default settings (a frozen dataclass, best a
        :class:`pmsmlab.control.settings.Settings` subclass, which validates its fields).
        With it, ``make_controller`` refuses an option that is not one of its fields and
        calls the factory with every field; without it, the factory receives the options
        given.
    replace : bool
        Allow replacing an existing name (never a built-in one).

    Raises
    ------
    PmsmlabError
        A bad name, a built-in name, an existing name without ``replace``, or a factory
        that is not callable.
    """
    from pmsmlab.control import registry

    if not isinstance(name, str) or not name or ":" in name or name != name.lower():
        raise PmsmlabError(f"register: name must be lower case without ':', got {name!r}")
    if not callable(factory):
        raise PmsmlabError(f"register {name}: factory must be callable, got {factory!r}")
    if name in registry.FACTORIES and name not in _REGISTERED:
        raise PmsmlabError(f"register {name}: a built-in controller has that name")
    if name in _REGISTERED and not replace:
        raise PmsmlabError(f"register {name}: already registered (pass replace=True)")
    if settings is not None and (
        not dataclasses.is_dataclass(settings) or isinstance(settings, type)
    ):
        raise PmsmlabError(
            f"register {name}: settings must be a dataclass instance (the "
            f"defaults), got {settings!r}"
        )
    registry.FACTORIES[name] = factory
    registry.SETTINGS.pop(name, None)
    if settings is not None:
        registry.SETTINGS[name] = settings
    _REGISTERED[name] = factory


def unregister(name: str) -> None:
    """Remove a name given by :func:`register` (built-in names stay).

    Parameters
    ----------
    name : str
        A registered name; unknown names are ignored.
    """
    from pmsmlab.control import registry

    if _REGISTERED.pop(name, None) is not None:
        registry.FACTORIES.pop(name, None)
        registry.SETTINGS.pop(name, None)


def point_reference(name: str, executor: str = "serial") -> tuple[str, str | None]:
    """How a sweep point names its controller, and the source hash that keys its cache.

    Parameters
    ----------
    name : str
        A registry name, a registered name or a reference.
    executor : str
        ``"serial"`` or another executor (worker processes, Dask), whose workers must be
        able to import a registered factory.

    Returns
    -------
    reference : str
        A built-in name unchanged; a registered factory as ``module:qualname`` (as the name
        itself when running serially and it is not importable); a reference made absolute.
    source_sha256 : str or None
        :func:`source_hash` for user controllers, None for built-in ones.
    """
    if is_reference(name):
        ref = canonical(name)
        return ref, source_hash(ref)
    factory = _REGISTERED.get(name)
    if factory is None:
        return name, None
    module, qual = getattr(factory, "__module__", None), getattr(factory, "__qualname__", "")
    importable = module not in (None, "__main__") and qual.isidentifier()
    source = inspect.getsourcefile(factory)
    digest = hashlib.sha256(Path(source).read_bytes()).hexdigest() if source else None
    if importable:
        return f"{module}:{qual}", digest
    if executor != "serial":
        raise PmsmlabError(
            f"controller {name}: its factory {qual or factory!r} is defined "
            f"in {module or '?'}, which worker processes cannot import; run "
            "serially or register a top-level function of a module"
        )
    return name, digest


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
