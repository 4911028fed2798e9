"""The command line's controller options, generated from the settings dataclasses
(:mod:`pmsmlab.control.settings`), and ``--controller-file FILE.toml``.

Every field of a settings class is one flag (``w_ci`` -> ``--w-ci``, or the field's
``flag`` metadata: ``--horizon-n`` for ``N``; fields sharing a flag, ``gam_vd`` and
``gam_vq``, are both set by it). Help text, unit and default come from the field, so a new
field is a new option with nothing else to edit.

The controller file holds one ``[controller]`` table of options (the same names as the API's
``make_controller`` keywords; no controller name: that is ``--controller`` /
``--controllers``). Options given on the command line override the file's.
"""

from __future__ import annotations

import argparse
import dataclasses
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pmsmlab.errors import ParameterError, PmsmlabError


@dataclass(frozen=True)
class OptionSpec:
    """One command-line flag and the settings fields it sets.

    Parameters
    ----------
    flag : str
        ``--w-ci``.
    dest : str
        The argparse destination (the field's name, or the flag's for a shared flag).
    fields : tuple of str
        The settings fields the flag sets.
    kwargs : dict
        ``add_argument`` keywords (type, choices, action, help).
    """

    flag: str
    dest: str
    fields: tuple[str, ...]
    kwargs: dict


def flag(option: str) -> str:
    """The command-line flag of an option name (``w_ci`` -> ``--w-ci``, ``N`` ->
    ``--horizon-n``).

    Parameters
    ----------
    option : str
        The option's name in :func:`pmsmlab.control.registry.make_controller`.
    """
    from pmsmlab.control.settings import FAMILIES

    for cls in FAMILIES:
        for f in dataclasses.fields(cls):
            if f.name == option and f.metadata.get("flag"):
                return str(f.metadata["flag"])
    return "--" + option.replace("_", "-")


def _default_text(f: dataclasses.Field) -> str:
    """The default for --help: one value, or one per preset where they differ (w_z_factor)."""
    from pmsmlab.control.settings import BUILTIN_SETTINGS

    by_ctrl = {k: getattr(s, f.name) for k, s in BUILTIN_SETTINGS.items() if hasattr(s, f.name)}
    values = list(dict.fromkeys(by_ctrl.values())) or [f.default]

    def show(v: Any) -> str:
        if isinstance(v, bool):
            return "on" if v else "off"
        return f"{v:g}" if isinstance(v, float) else ("none" if v is None else str(v))

    from pmsmlab.control.defaults import DRIVE_DEFAULTS

    others = {show(d[f.name]) for d in DRIVE_DEFAULTS.values() if f.name in d}
    tail = f" (the paper's motor; other motors: {' / '.join(sorted(others))})" if others else ""
    if f.name == "w_z_factor":
        tail = " (the paper's motor; other motors: w_z_ratio = the ratio this gives there)"
    if len(values) == 1:
        return f"[{show(values[0])}]{tail}"
    return "[" + ", ".join(f"{show(v)} ({k})" for k, v in by_ctrl.items()) + "]" + tail


def _kwargs(cls: type, f: dataclasses.Field, labels: list[str]) -> dict:
    meta = f.metadata
    hint = typing.get_type_hints(cls)[f.name]
    unit = f", {meta['unit']}" if meta["unit"] else ""
    help_ = f"{', '.join(labels)}: {meta['help']}{unit} {_default_text(f)}"
    kw: dict[str, Any] = {"help": help_.replace("%", "%%")}
    if hint is bool:
        kw.update(action=argparse.BooleanOptionalAction, default=None)
    elif meta.get("choices"):
        kw["choices"] = meta["choices"]
    elif hint is int:
        kw["type"] = int
    elif hint is float or hint == (float | None):
        kw["type"] = float
    else:
        kw.update(type=str, metavar="FILE")
    return kw


def option_specs(open_loop: bool = False) -> list[OptionSpec]:
    """The controller flags, one per distinct flag of the settings classes' fields.

    Parameters
    ----------
    open_loop : bool
        Include the open-loop source's options (``--v-d``, ``--v-q``, ``--replay``).
    """
    from pmsmlab.control.settings import FAMILIES, OpenLoopSettings

    families = [c for c in FAMILIES if open_loop or c is not OpenLoopSettings]
    seen: dict[str, tuple[type, dataclasses.Field, list[str], list[str]]] = {}
    for cls in families:
        for f in dataclasses.fields(cls):
            entry = seen.setdefault(flag(f.name), (cls, f, [], []))
            if f.name not in entry[2]:
                entry[2].append(f.name)
            label = _declared_by(cls, f.name).label  # type: ignore[attr-defined]
            if label not in entry[3]:
                entry[3].append(label)
    specs = []
    for fl, (cls, f, names, labels) in seen.items():
        dest = names[0] if len(names) == 1 else fl[2:].replace("-", "_")
        kwargs = _kwargs(cls, f, labels)
        if "choices" in kwargs:  # a flag several families share: every family's choices
            every = [
                c
                for k in families
                for g in dataclasses.fields(k)
                if g.name == f.name
                for c in (g.metadata.get("choices") or ())
            ]
            kwargs["choices"] = tuple(dict.fromkeys(every))
        specs.append(OptionSpec(fl, dest, tuple(names), kwargs))
    return specs


def _declared_by(cls: type, name: str) -> type:
    """The class of ``cls``'s MRO that declares field ``name`` (its ``label`` heads the help:
    a field of the MPC's common base is "MPC", not "MPC, MPC-1c/2c")."""
    for c in cls.__mro__:
        if name in c.__dict__.get("__annotations__", {}):
            return c
    return cls


def add_arguments(g: Any, open_loop: bool = False) -> None:
    """Add ``--controller-file`` and the generated controller flags to ``g``.

    Parameters
    ----------
    g : argparse.ArgumentParser or argument group
        The subcommand's parser or its controller group.
    open_loop : bool
        Include the open-loop source's options.
    """
    g.add_argument(
        "--controller-file",
        metavar="FILE.toml",
        help="controller options from a [controller] table (option = value); "
        "the flags below override it",
    )
    for spec in option_specs(open_loop):
        g.add_argument(spec.flag, dest=spec.dest, **spec.kwargs)


def options_from_args(args: argparse.Namespace, names: list[str]) -> dict[str, Any]:
    """The controller settings of a command line for the controllers ``names``: the file's,
    overridden by the flags (None = not given, the controller's default), checked once.

    Each option must apply to one of ``names`` (an option from the file is named
    ``controller.KEY ... (in FILE)``, a flag by its flag); each built-in controller's
    settings dataclass then validates the values it reads, the one validation there is.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.
    names : list of str
        The command's controllers (registry names or user references).

    Raises
    ------
    ParameterError
        An option none of ``names`` reads, or a value its dataclass refuses.
    """
    from pmsmlab.control.registry import SETTINGS, check_options, options_for, settings_for

    flags: dict[str, Any] = {}
    for spec in option_specs(open_loop=True):
        for name in spec.fields:
            flags[name] = getattr(args, spec.dest, None)
    path = getattr(args, "controller_file", None)
    from_file = load_controller_file(path) if path else {}
    check_options(names, flags, label=flag)
    try:
        check_options(names, from_file, label=lambda o: f"controller.{o}", takes_label=str)
    except ParameterError as exc:
        raise ParameterError(exc.field, f"{exc.reason} (in {path})") from None
    opts = {**flags, **{k: v for k, v in from_file.items() if flags.get(k) is None}}
    for name in names:
        if name not in SETTINGS:  # a user controller: its factory decides
            continue
        try:
            settings_for(name, options_for(name, opts))
        except ParameterError as exc:
            key = exc.field.rsplit(".", 1)[-1]
            if key in from_file and flags.get(key) is None:
                raise ParameterError(exc.field, f"{exc.reason} (in {path})") from None
            raise
    return opts


def load_controller_file(path: str | Path) -> dict[str, Any]:
    """Controller options from a TOML file's ``[controller]`` table.

    Every key must be an option of some controller (a field of a settings class); whether
    it applies to the chosen controllers, and whether its value is valid, is checked by
    :func:`options_from_args` (the settings dataclass validates the value).

    Parameters
    ----------
    path : str or Path
        The TOML file.

    Raises
    ------
    PmsmlabError
        A missing or unreadable file, invalid TOML, no ``[controller]`` table, a key outside
        it, an unknown key or an invalid value (one line naming the file).
    """
    from pmsmlab.control.settings import FAMILIES
    from pmsmlab.control.settings_fields import option_names
    from pmsmlab.params.toml_io import read_toml

    known = sorted({n for cls in FAMILIES for n in option_names(cls)}, key=str.lower)

    path = Path(path)
    data = read_toml(path)
    extra = sorted(set(data) - {"controller"})
    if extra or not isinstance(data.get("controller"), dict):
        what = f"unknown key {extra[0]!r}" if extra else "no [controller] table"
        raise PmsmlabError(
            f"{path}: {what} (the file holds one [controller] table of options, e.g. N = 10)"
        )
    table = dict(data["controller"])
    for key in table:
        if key not in known:
            raise ParameterError(
                f"controller.{key}", f"unknown option (valid: {', '.join(known)}) (in {path})"
            )
    if isinstance(table.get("replay"), str):  # a CSV path relative to the file
        table["replay"] = str(path.parent / table["replay"])
    return table
