"""The Cortex-M4F build of an export: ``arm-none-eabi-gcc``, hard float, ``-O2``.

The export is compiled with a small harness (``pmsm_bench.c``: the inputs and outputs as
globals and ``void pmsm_bench_step(void)``) and linked for an STM32F4-like memory map
(flash at 0x08000000, RAM at 0x20000000) with newlib-nano's libm, unused sections
dropped. :func:`image_size` reads flash and static RAM with ``arm-none-eabi-size``.
"""

from __future__ import annotations

import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

from pmsmlab.errors import PmsmlabError
from pmsmlab.export.build import COMPILE_TIMEOUT, run_compiler
from pmsmlab.export.generate import Export

#: The target's compiler flags (the export must compile with them and -Werror).
ARM_FLAGS = (
    "-std=c99",
    "-Wall",
    "-Wextra",
    "-Werror",
    "-pedantic",
    "-O2",
    "-mcpu=cortex-m4",
    "-mthumb",
    "-mfpu=fpv4-sp-d16",
    "-mfloat-abi=hard",
    "-ffp-contract=off",
    "-ffunction-sections",
    "-fdata-sections",
)

HARNESS = """#include "pmsm_controller.h"
/* The emulator writes the inputs, calls pmsm_bench_step, reads the outputs. */
pmsm_inputs pmsm_bench_in;
pmsm_outputs pmsm_bench_out;
void pmsm_bench_step(void);
void pmsm_bench_reset(void);
void pmsm_bench_step(void) { pmsm_step(&pmsm_bench_in, &pmsm_bench_out); }
void pmsm_bench_reset(void) { pmsm_reset(); }
"""

LINKER_SCRIPT = """MEMORY
{
  FLASH (rx)  : ORIGIN = 0x08000000, LENGTH = 1024K
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
}
SECTIONS
{
  .text : { KEEP(*(.text.pmsm_bench_*)) *(.text*) *(.rodata*) } > FLASH
  .ARM.exidx : { *(.ARM.exidx*) } > FLASH
  .data : { *(.data*) } > RAM AT > FLASH
  .bss (NOLOAD) : { *(.bss*) *(COMMON) } > RAM
  /* No heap: 'end' only satisfies newlib's sbrk, referenced by DAQP's setup code, which
     the export never runs (the emulator counts any call into the heap functions). */
  end = .;
}
"""


def toolchain(tool: str = "gcc") -> str:
    """The path of ``arm-none-eabi-<tool>``, or one line naming the Debian package.

    Parameters
    ----------
    tool : str
        ``gcc``, ``size`` or ``nm``.
    """
    name = f"arm-none-eabi-{tool}"
    path = shutil.which(name)
    if path is None:
        raise PmsmlabError(
            f"target: the cross compiler {name} was not found: install Debian's "
            "gcc-arm-none-eabi (apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi)"
        )
    return path


@dataclass(frozen=True)
class Image:
    """A linked Cortex-M4F image.

    Parameters
    ----------
    elf : Path
        The ELF file.
    symbols : dict
        Symbol → address.
    flash : int
        Bytes of flash (``.text`` + ``.data`` initial values + tables).
    ram : int
        Bytes of static RAM (``.data`` + ``.bss``; the stack comes on top).
    """

    elf: Path
    symbols: dict[str, int]
    flash: int
    ram: int


def build_target(export: Export, folder: Path, timeout: float = COMPILE_TIMEOUT) -> Image:
    """Compile and link ``export`` for the Cortex-M4F in ``folder``.

    Parameters
    ----------
    export : Export
        The rendered export.
    folder : Path
        Build folder (the sources, harness, linker script and image are written there).
    timeout : float
        Seconds for the compiler.
    """
    cc = toolchain("gcc")
    folder.mkdir(parents=True, exist_ok=True)
    for name, text in export.files.items():
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        (folder / name).write_text(text)
    (folder / "pmsm_bench.c").write_text(HARNESS)
    (folder / "pmsm_m4.ld").write_text(LINKER_SCRIPT)
    elf = folder / "pmsm_m4.elf"
    cmd = [
        cc,
        *ARM_FLAGS,
        *export.cflags,
        *(f"-D{d}" for d in export.defines),
        *(f"-I{folder / d}" for d in export.include_dirs),
        *(str(folder / s) for s in export.sources),
        str(folder / "pmsm_bench.c"),
        "-nostartfiles",
        "--specs=nano.specs",
        "--specs=nosys.specs",
        "-Wl,--gc-sections",
        "-Wl,-e,pmsm_bench_step",
        "-Wl,--undefined=pmsm_bench_reset",
        f"-T{folder / 'pmsm_m4.ld'}",
        "-o",
        str(elf),
        "-lm",
    ]
    run_compiler(cmd, f"{export.spec.name} for the Cortex-M4F", timeout)
    flash, ram = image_size(elf)
    return Image(elf=elf, symbols=symbols(elf), flash=flash, ram=ram)


def build_assembly(source: str, folder: Path, timeout: float = COMPILE_TIMEOUT) -> Image:
    """Assemble and link a Thumb-2 assembly file (a calibration kernel) like an export.

    Parameters
    ----------
    source : str
        The assembly text (GNU syntax).
    folder : Path
        Build folder.
    timeout : float
        Seconds for the assembler.
    """
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "kernel.S").write_text(source)
    (folder / "pmsm_m4.ld").write_text(LINKER_SCRIPT)
    elf = folder / "kernel.elf"
    cmd = [toolchain("gcc"), *ARM_FLAGS[5:10], "-nostdlib", f"-T{folder / 'pmsm_m4.ld'}"]
    run_compiler([*cmd, str(folder / "kernel.S"), "-o", str(elf)], "kernel", timeout)
    flash, ram = image_size(elf)
    return Image(elf=elf, symbols=symbols(elf), flash=flash, ram=ram)


def image_size(elf: Path) -> tuple[int, int]:
    """``(flash, ram)`` bytes of an image from ``arm-none-eabi-size`` (Berkeley format:
    flash = text + data, RAM = data + bss).

    Parameters
    ----------
    elf : Path
        The image.
    """
    out = subprocess.run(
        [toolchain("size"), str(elf)], capture_output=True, text=True, timeout=60, check=True
    ).stdout.splitlines()
    text, data, bss = (int(v) for v in out[1].split()[:3])
    return text + data, data + bss


def symbols(elf: Path) -> dict[str, int]:
    """Symbol name → address of an image (``arm-none-eabi-nm``).

    Parameters
    ----------
    elf : Path
        The image.
    """
    out = subprocess.run(
        [toolchain("nm"), str(elf)], capture_output=True, text=True, timeout=60, check=True
    ).stdout
    table = {}
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 3:
            table[parts[2]] = int(parts[0], 16)
    return table
