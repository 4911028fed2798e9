"""Compile an export with the host's C compiler and bind its step through ctypes.

The shared library is built once per source text: in ``<cache>/<sha256 of the files>/``
(:attr:`pmsmlab.export.generate.Export.digest`), where ``<cache>`` is
``$PMSMLAB_PIL_CACHE`` or ``~/.cache/pmsmlab/pil``. The compiler runs with a time limit,
ISO C99, ``-O2`` and ``-ffp-contract=off`` (no fused multiply-adds: the double build
rounds like the Python controller).
"""

from __future__ import annotations

import ctypes
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

from pmsmlab.errors import PmsmlabError
from pmsmlab.export.generate import Export

#: Compiler flags of the host build (warnings are errors: the export must be clean).
HOST_FLAGS = (
    "-std=c99",
    "-Wall",
    "-Wextra",
    "-Werror",
    "-pedantic",
    "-O2",
    "-ffp-contract=off",
    "-fPIC",
    "-shared",
)
#: Seconds the compiler may run for one export.
COMPILE_TIMEOUT = 120.0


def cache_root() -> Path:
    """The folder of the PIL builds (``$PMSMLAB_PIL_CACHE`` or ``~/.cache/pmsmlab/pil``)."""
    env = os.environ.get("PMSMLAB_PIL_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "pmsmlab" / "pil"


def host_compiler() -> str:
    """The host C compiler (``$CC`` or ``gcc``), or a one-line error naming the package."""
    cc = os.environ.get("CC", "gcc")
    path = shutil.which(cc)
    if path is None:
        raise PmsmlabError(
            f"pil: the C compiler {cc!r} was not found (install Debian's gcc: apt-get install gcc)"
        )
    return path


def compile_command(export: Export, src: Path, out: Path, cc: str) -> list[str]:
    """The compiler command line for the sources in ``src`` into the library ``out``.

    Parameters
    ----------
    export : Export
        The rendered export.
    src : Path
        Folder with its files.
    out : Path
        The shared library to write.
    cc : str
        Compiler.
    """
    return [
        cc,
        *HOST_FLAGS,
        *export.cflags,
        *(f"-D{d}" for d in export.defines),
        *(f"-I{src / d}" for d in export.include_dirs),
        *(str(src / s) for s in export.sources),
        "-o",
        str(out),
        "-lm",
    ]


def run_compiler(cmd: list[str], what: str, timeout: float = COMPILE_TIMEOUT) -> None:
    """Run a compiler command with a time limit; its first error lines in the exception.

    Parameters
    ----------
    cmd : list of str
        The command.
    what : str
        What is built (for the message).
    timeout : float
        Seconds.
    """
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        raise PmsmlabError(f"{what}: the compiler did not finish in {timeout:g} s") from None
    if proc.returncode != 0:
        lines = (proc.stderr or proc.stdout).strip().splitlines()[:6]
        raise PmsmlabError(f"{what}: compilation failed: " + " | ".join(lines))


def build_host(export: Export, root: Path | None = None) -> Path:
    """The shared library of ``export``, compiled if its digest is not yet in the cache.

    Parameters
    ----------
    export : Export
        The rendered export.
    root : Path, optional
        Cache folder (default :func:`cache_root`).

    Returns
    -------
    Path
        The library (``libpmsm.so``).
    """
    folder = (root or cache_root()) / export.digest
    lib = folder / "libpmsm.so"
    if lib.is_file():
        return lib
    cc = host_compiler()
    folder.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=folder.parent, prefix=".build-") as tmp:
        work = Path(tmp)
        for name, text in export.files.items():
            (work / name).parent.mkdir(parents=True, exist_ok=True)
            (work / name).write_text(text)
        run_compiler(compile_command(export, work, work / "libpmsm.so", cc), export.spec.name)
        try:
            work.rename(folder)  # atomic: the folder appears complete or not at all
        except OSError:
            if not lib.is_file():  # not another process's identical build
                raise
        else:
            os.mkdir(tmp)  # for TemporaryDirectory's clean-up
    return lib


class CStep:
    """The compiled step of an export, loaded through ctypes.

    Parameters
    ----------
    export : Export
        The rendered export.
    library : Path
        Its shared library (:func:`build_host`).
    """

    def __init__(self, export: Export, library: Path) -> None:
        real = ctypes.c_double if export.precision == "double" else ctypes.c_float
        n_ref = export.spec.n_ref

        class Inputs(ctypes.Structure):
            _fields_ = [
                ("i_d", real),
                ("i_q", real),
                ("w_m", real),
                ("theta_e", real),
                ("w_ref", real * n_ref),
            ]

        class Outputs(ctypes.Structure):
            _fields_ = [
                ("v_d", real),
                ("v_q", real),
                ("duty", real * 3),
                ("flags", ctypes.c_int),
                ("qp_iterations", ctypes.c_int),
            ]

        # A private copy per instance: the library keeps its state in static storage.
        copy = _private_copy(library)
        try:
            self._lib = ctypes.CDLL(str(copy))
        finally:
            copy.unlink()  # the loaded image stays mapped
        self.inputs = Inputs()
        self.outputs = Outputs()
        self._state = (real * export.spec.n_state)()
        self._step = self._lib.pmsm_step
        self._step.restype = None
        self._step.argtypes = [ctypes.POINTER(Inputs), ctypes.POINTER(Outputs)]
        self._in_ref = ctypes.byref(self.inputs)
        self._out_ref = ctypes.byref(self.outputs)
        self._lib.pmsm_reset()

    def step(self) -> None:
        """Run ``pmsm_step`` on :attr:`inputs` into :attr:`outputs`."""
        self._step(self._in_ref, self._out_ref)

    def reset(self) -> None:
        """``pmsm_reset``."""
        self._lib.pmsm_reset()

    def get_state(self) -> list[float]:
        """``pmsm_get_state``."""
        self._lib.pmsm_get_state(self._state)
        return list(self._state)

    def set_state(self, state) -> None:
        """``pmsm_set_state``.

        Parameters
        ----------
        state : sequence of float
            ``PMSM_N_STATE`` entries.
        """
        for i, v in enumerate(state):
            self._state[i] = float(v)
        self._lib.pmsm_set_state(self._state)


def _private_copy(library: Path) -> Path:
    """A copy of ``library`` under a unique name, so that each controller gets its own
    static state (the dynamic loader shares one image per path)."""
    fd, name = tempfile.mkstemp(suffix=".so", prefix="pmsm-", dir=library.parent)
    os.close(fd)
    shutil.copyfile(library, name)
    return Path(name)
