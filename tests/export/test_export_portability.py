"""The exported C is microcontroller C: strict C99 on the host and the Cortex-M4F compiler,
no heap, no complex.h, no recursion, no libm beyond sqrt, sin and cos; its Cortex-M4F
build runs in the emulator and reproduces the recorded run."""

from __future__ import annotations

import re
import subprocess
import warnings
from pathlib import Path

import pytest
from compilers import ARM, needs_arm, needs_host_cc

from pmsmlab.api import InverterParams, make_controller, tracking
from pmsmlab.export.build import HOST_FLAGS
from pmsmlab.export.cross import ARM_FLAGS
from pmsmlab.export.generate import Export, render

NAMES = ("pi-1", "mpc-1", "mpc-2", "mpc-1d", "mpc-1c")
#: libm functions the export may call (the float forms in single precision); GCC fuses a
#: sin and a cos of one angle into glibc's sincos on the host.
LIBM = {"sqrt", "sin", "cos", "sqrtf", "sinf", "cosf"}
HOST_ONLY = {"sincos", "sincosf"}
RUNTIME = re.compile(r"^(__aeabi_\w+|memset|memcpy|daqp_\w+|pmsm_\w+|reset_daqp_workspace)$")


def _export(name: str, precision: str) -> Export:
    inverter = InverterParams(delay=name.endswith("d"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return render(make_controller(name, inverter=inverter), inverter, precision)


def _write(export: Export, folder: Path) -> Path:
    for name, text in export.files.items():
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        (folder / name).write_text(text)
    return folder


def _compile(cc: str, flags, export: Export, folder: Path, extra=()) -> list[Path]:
    """Compile every source to an object (in parallel: DAQP has eleven files)."""
    cmd = [cc, *flags, *extra, *export.cflags, *(f"-D{d}" for d in export.defines)]
    cmd += [f"-I{folder / d}" for d in export.include_dirs]
    jobs = []
    for src in export.sources:
        obj = folder / (src.replace("/", "_") + ".o")
        args = [*cmd, "-c", str(folder / src), "-o", str(obj)]
        jobs.append((obj, subprocess.Popen(args, stderr=subprocess.PIPE, text=True)))
    for _obj, proc in jobs:
        _, err = proc.communicate(timeout=120)
        assert proc.returncode == 0, err
    return [obj for obj, _ in jobs]


def _undefined(nm: str, obj: Path) -> set[str]:
    out = subprocess.run([nm, "-u", str(obj)], capture_output=True, text=True, check=True)
    return {line.split()[-1] for line in out.stdout.splitlines() if line.strip()}


HOST_C = [f for f in HOST_FLAGS if f not in ("-fPIC", "-shared")]


@needs_host_cc
@pytest.mark.parametrize("precision", ["double", "single"])
@pytest.mark.parametrize("name", NAMES)
def test_compiles_as_strict_c99_on_the_host(name, precision, tmp_path):
    export = _export(name, precision)
    folder = _write(export, tmp_path)
    objs = _compile("gcc", HOST_C, export, folder, ["-fcallgraph-info"])
    generated = [o for o in objs if o.name.startswith("pmsm_")]
    for obj in generated:
        libm = {s for s in _undefined("nm", obj) if not RUNTIME.match(s)}
        assert libm <= LIBM | HOST_ONLY, libm
    # recursion: the call graph of every object (GCC's -fcallgraph-info)
    edges: dict[str, set[str]] = {}
    for ci in folder.glob("*.ci"):
        for src, dst in re.findall(r'sourcename: "([^"]+)" targetname: "([^"]+)"', ci.read_text()):
            edges.setdefault(src.rpartition(":")[2], set()).add(dst.rpartition(":")[2])
    # none in the generated code; in DAQP only those of DAQP_RECURSION
    assert _recursive(edges) <= DAQP_RECURSION


#: DAQP's recursion: the pivoting of its LDL' factors (auxiliary.c: each nested call works
#: on a working set one constraint smaller, so the depth is at most the n + 1 of the
#: working set), and the AVI solver's retry (avi.c; the export's QP is symmetric, so
#: daqp_solve never calls it).
DAQP_RECURSION = {
    "daqp_pivot_last",
    "daqp_remove_constraint",
    "daqp_add_constraint_keep_slack",
    "daqp_solve_avi",
}


def _recursive(edges: dict[str, set[str]]) -> set[str]:
    """The functions that can reach themselves through calls."""
    out = set()
    for root in edges:
        seen, todo = set(), list(edges[root])
        while todo:
            f = todo.pop()
            if f == root:
                out.add(root)
                break
            if f not in seen:
                seen.add(f)
                todo.extend(edges.get(f, ()))
    return out


def test_recursion_finder_finds_cycles():
    assert _recursive({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == {"a", "b", "c"}
    assert _recursive({"a": {"b"}, "b": {"c"}, "e": {"e"}}) == {"e"}


@needs_arm
@pytest.mark.parametrize("precision", ["double", "single"])
@pytest.mark.parametrize("name", NAMES)
def test_compiles_for_the_cortex_m4f_with_werror(name, precision, tmp_path):
    export = _export(name, precision)
    folder = _write(export, tmp_path)
    for obj in _compile(ARM, ARM_FLAGS, export, folder):
        if obj.name.startswith("pmsm_"):
            libm = {s for s in _undefined("arm-none-eabi-nm", obj) if not RUNTIME.match(s)}
            assert libm <= LIBM, libm


@pytest.mark.parametrize("name", NAMES)
def test_generated_sources_use_no_heap_no_complex_h(name):
    for precision in ("double", "single"):
        export = _export(name, precision)
        for path, text in export.files.items():
            assert "complex.h" not in text, path
            if not path.startswith("daqp/"):
                assert not re.search(r"\b(malloc|calloc|realloc|free)\s*\(", text), path


def test_daqp_sources_use_the_heap_only_outside_the_solve():
    """DAQP's setup and its equality elimination allocate; the workspace of the export is
    static and its step never reaches them (the emulator test below counts the calls)."""
    export = _export("mpc-1c", "double")
    generated = export.files["pmsm_controller.c"] + export.files["pmsm_daqp_workspace.c"]
    for call in re.findall(r"\b(setup_daqp\w*|allocate_daqp\w*|daqp_quadprog)\s*\(", generated):
        pytest.fail(f"the export calls DAQP's allocating {call}")
    assert "daqp/LICENSE" in export.files
    assert "MIT License" in export.files["daqp/LICENSE"]


@needs_arm
@pytest.mark.parametrize(("name", "precision"), [("pi-1", "single"), ("mpc-1c", "double")])
def test_cortex_m4f_image_runs_the_recorded_run_without_heap(name, precision):
    pytest.importorskip("unicorn", reason="the emulator needs unicorn (pip install unicorn)")
    pytest.importorskip("capstone", reason="the cycle model needs capstone")
    from pmsmlab.export.cost import measure_cost, record_inputs

    inverter = InverterParams()
    ctrl = make_controller(name, inverter=inverter)
    export = render(ctrl, inverter, precision)
    n, stride = (30, 3) if name == "pi-1" else (6, 3)  # the QP's double step: ~1e6 cycles
    rows = record_inputs(ctrl, export, tracking(t_end=n * inverter.T_s), inverter=inverter)
    cost = measure_cost(export, rows, inverter.T_s, 168.0, stride=stride)
    assert cost.heap_calls == 0
    assert cost.steps == n and cost.counted == n // stride
    assert 0 < cost.cycles_median <= cost.cycles_worst
    assert cost.flash > 1000 and cost.ram > 0 and cost.stack > 0
    # the target computes what the host computed (double: to the bit; single: float's
    # rounding and newlib's sinf/cosf)
    bar = 0.0 if precision == "double" else 1e-2
    assert cost.max_voltage_deviation <= bar * 200.0 + 1e-9
    assert cost.period_fraction_worst == pytest.approx(cost.cycles_worst / 168e3)
