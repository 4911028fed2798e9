"""Cycles of compiled Cortex-M4F code, counted in an instruction-set emulator.

The code runs in unicorn (a Cortex-M4 core: Thumb-2 and the FPv4-SP single-precision
FPU); every translation block executed is charged the sum of its instructions' cycles,
classified with capstone, from the Cortex-M4 Technical Reference Manual (r0p1, Table 3-1,
"Cortex-M4 instruction set summary", and Table 7-1, "FPU instruction set"):

============================================  ========================================
instruction class                             cycles
============================================  ========================================
data processing, moves, shifts, compares,     1
extends, bit fields, MUL, UMULL/SMULL/UMLAL/
SMLAL, DSP multiplies and MACs, IT
MLA, MLS                                      2
SDIV, UDIV                                    12 (the TRM's 2-12, at its upper bound)
LDR/STR (byte, half, word)                    2, or 1 right after another single load/
                                              store (the TRM's address/data pipelining)
LDRD, STRD                                    3
LDM, STM, PUSH, POP                           1 + N (N registers)
B, BL, BX, BLX, CBZ, CBNZ taken; a load or    1 + P, P = 2 (the TRM's refill, 1 to 3)
POP into PC
conditional branch not taken                  1
VADD, VSUB, VMUL, VNMUL, VABS, VNEG, VCMP,    1
VCVT, VMOV (one register, immediate), VMRS
VMOV of two core registers                    2
VMLA, VMLS, VNMLA, VNMLS, VFMA, VFMS          3
VDIV, VSQRT                                   14
VLDR, VSTR                                    2 (3 for a 64-bit register)
VLDM, VSTM, VPUSH, VPOP                       1 + N (N single-precision registers)
============================================  ========================================

Double-precision arithmetic has no hardware on the M4F: it runs as the library's integer
code and is counted as such. Not modelled: flash wait states and the flash accelerator,
caches, bus contention, interrupts, the data-dependent early termination of the integer
divider, the exact refill P of each branch, IT folding, and the stall of a
floating-point result used by the next instruction (docs/export.md).
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from dataclasses import dataclass

#: The refill penalty charged to a taken branch (the TRM's P: 1 to 3).
P_REFILL = 2

_CONDS: tuple[str, ...] = ("eq", "ne", "cs", "hs", "cc", "lo", "mi", "pl", "vs", "vc", "hi")
_CONDS += ("ls", "ge", "lt", "gt", "le", "al")
_ONE = {
    "adc",
    "add",
    "addw",
    "adr",
    "and",
    "asr",
    "bfc",
    "bfi",
    "bic",
    "clz",
    "cmn",
    "cmp",
    "eor",
    "lsl",
    "lsr",
    "mov",
    "movt",
    "movw",
    "mul",
    "mvn",
    "neg",
    "nop",
    "orn",
    "orr",
    "rbit",
    "rev",
    "rev16",
    "revsh",
    "ror",
    "rrx",
    "rsb",
    "sbc",
    "sbfx",
    "smull",
    "smlal",
    "sub",
    "subw",
    "sxtb",
    "sxth",
    "teq",
    "tst",
    "ubfx",
    "umull",
    "umlal",
    "uxtb",
    "uxth",
    "it",
    "ite",
    "itt",
    "itte",
    "ittt",
    "itet",
    "itee",
    "ittee",
    "iteee",
    "itete",
    "ittte",
    "iteet",
    "itett",
    "itttt",
    "ssat",
    "usat",
    "smulbb",
    "smlabb",
    "smmul",
    "smmla",
    "dmb",
    "dsb",
    "isb",
    "mrs",
    "msr",
    "cpsid",
    "cpsie",
    "sel",
    "uadd8",
    "qadd",
    "qsub",
    "vadd",
    "vsub",
    "vmul",
    "vnmul",
    "vabs",
    "vneg",
    "vcmp",
    "vcmpe",
    "vcvt",
    "vcvtr",
    "vmrs",
    "vmsr",
}
_TWO = {"mla", "mls"}
_THREE = {"vmla", "vmls", "vnmla", "vnmls", "vfma", "vfms", "vfnma", "vfnms"}
_FOURTEEN = {"vdiv", "vsqrt"}
_SINGLE_MEM = {"ldr", "ldrb", "ldrh", "ldrsb", "ldrsh", "str", "strb", "strh", "ldrex", "strex"}
_MULTI_MEM = {"ldm", "ldmia", "ldmdb", "stm", "stmia", "stmdb", "push", "pop"}
_V_MULTI = {"vldm", "vldmia", "vldmdb", "vstm", "vstmia", "vstmdb", "vpush", "vpop"}
_BRANCH = {"b", "bl", "bx", "blx", "cbz", "cbnz", "tbb", "tbh"}


def _base(mnemonic: str) -> str:
    """The mnemonic without width (``.w``), data type (``.f32``) and condition suffixes."""
    m = mnemonic.split(".")[0].lower()
    known = _ONE | _TWO | _THREE | _FOURTEEN | _SINGLE_MEM | _MULTI_MEM | _V_MULTI | _BRANCH
    known = known | {"ldrd", "strd", "sdiv", "udiv", "vmov", "vldr", "vstr"}
    if m in known:
        return m
    for cand in (m[:-2] if m[-2:] in _CONDS else m,):
        for c in (cand, cand[:-1] if cand.endswith("s") else cand):
            if c in known:
                return c
    if m.endswith("s") and m[:-1] in known:
        return m[:-1]
    return m


@dataclass(frozen=True)
class Cost:
    """The static cost of one instruction.

    Parameters
    ----------
    cycles : int
        Cycles when it does not branch.
    branch : bool
        It may change the flow (charged ``P_REFILL`` more when it does).
    single_mem : bool
        A single load or store (pipelines with a preceding one).
    """

    cycles: int
    branch: bool = False
    single_mem: bool = False


def _fp_words(ops: str) -> int:
    """The 32-bit words of a floating-point register list such as ``{s16-s19, d8}``."""
    inside = ops[ops.find("{") + 1 : ops.find("}")]
    n = 0
    for part in inside.split(","):
        part = part.strip()
        if "-" in part:
            a, b = (int(x.strip()[1:]) for x in part.split("-"))
            n += (b - a + 1) * (2 if part.startswith("d") else 1)
        elif part:
            n += 2 if part.startswith("d") else 1
    return n


def instruction_cost(insn) -> Cost:
    """The cycles of one capstone instruction (module docstring's table).

    Parameters
    ----------
    insn : capstone.CsInsn
        A decoded Thumb-2 instruction (with details).
    """
    base = _base(insn.mnemonic)
    ops = insn.op_str
    regs = ops.count(",") + 1 if ops else 0
    writes_pc = "pc" in ops.split(",")[0] if ops else False
    if base in _BRANCH:
        return Cost(1, branch=True)
    if base in _SINGLE_MEM:
        return Cost(2 + (P_REFILL if writes_pc and base == "ldr" else 0), single_mem=True)
    if base in ("ldrd", "strd"):
        return Cost(3)
    if base in _MULTI_MEM:
        n = ops.count(",") + 1 if base in ("push", "pop") else ops.count(",")
        return Cost(1 + n, branch=base in ("pop", "ldm", "ldmia") and "pc" in ops)
    if base in _V_MULTI:
        return Cost(1 + _fp_words(ops))
    if base in ("vldr", "vstr"):
        return Cost(3 if ops.startswith("d") else 2)
    if base == "vmov":
        core = sum(1 for r in ops.split(",") if r.strip().startswith("r"))
        return Cost(2 if (regs == 3 or (regs == 4 and core == 2)) else 1)
    for table, cycles in ((_FOURTEEN, 14), (_THREE, 3), (_TWO, 2), (("sdiv", "udiv"), 12)):
        if base in table:
            return Cost(cycles)
    if base in _ONE or base.startswith("it"):
        return Cost(1, branch=writes_pc)
    raise ValueError(f"cycle model: no timing for {insn.mnemonic} {ops}")


class CycleCounter:
    """Charges every executed translation block its cycles (module docstring).

    Parameters
    ----------
    read : callable
        ``read(address, size) -> bytes`` of the emulated memory.
    """

    def __init__(self, read: Callable[[int, int], bytes]) -> None:
        import capstone

        mode = capstone.CS_MODE_THUMB | capstone.CS_MODE_MCLASS
        self._cs = capstone.Cs(capstone.CS_ARCH_ARM, mode)
        self._read = read
        self._blocks: dict[tuple[int, int], tuple[int, bool, bool, bool]] = {}
        self.cycles = 0
        self._prev_end = -1
        self._prev_branch = False
        self._prev_mem = False

    def _block(self, address: int, size: int) -> tuple[int, bool, bool, bool]:
        """``(cycles, starts with a single load/store, ends in a branch, ends in one)``."""
        code = self._read(address, size)
        total, first_mem, prev_mem, last = 0, False, False, Cost(0)
        first = True
        for insn in self._cs.disasm(code, address):
            cost = instruction_cost(insn)
            c = cost.cycles
            if cost.single_mem and prev_mem:
                c -= 1
            if first:
                first_mem = cost.single_mem
                first = False
            total += c
            prev_mem = cost.single_mem
            last = cost
        return total, first_mem, last.branch, prev_mem

    def hook(self, uc, address: int, size: int, user_data) -> None:
        """The unicorn block hook: charge the translation block at ``address`` its cycles
        (cached per block), plus the pipeline refill when the previous block ended in a
        branch that was taken, less one when the block follows the previous one directly and
        its first load/store is pipelined with the one that ended it.

        Parameters
        ----------
        uc : unicorn.Uc
            The emulator (not read: the memory is read through ``read``).
        address : int
            The block's first address.
        size : int
            The block's length (bytes).
        user_data : object
            Unicorn's user data (not read).
        """
        key = (address, size)
        info = self._blocks.get(key)
        if info is None:
            info = self._blocks[key] = self._block(address, size)
        cycles, first_mem, ends_branch, ends_mem = info
        if self._prev_branch and address != self._prev_end:
            cycles += P_REFILL  # the previous block's branch was taken
        if first_mem and self._prev_mem and address == self._prev_end:
            cycles -= 1  # pipelined with the load/store that ended the previous block
        self.cycles += cycles
        self._prev_end = address + size
        self._prev_branch = ends_branch
        self._prev_mem = ends_mem

    def finish(self) -> None:
        """Charge the refill of the final branch (the return to the caller), whose target
        block the emulator does not run."""
        if self._prev_branch:
            self.cycles += P_REFILL
            self._prev_branch = False

    def restart(self) -> None:
        """Zero the count (before a call)."""
        self.cycles = 0
        self._prev_end = -1
        self._prev_branch = False
        self._prev_mem = False


def load_segments(elf: bytes) -> list[tuple[int, bytes, int]]:
    """The loadable segments of a 32-bit little-endian ELF: ``(address, data, memsz)``.

    Parameters
    ----------
    elf : bytes
        The file.
    """
    if elf[:4] != b"\x7fELF" or elf[4] != 1:
        raise ValueError("not a 32-bit ELF file")
    phoff = struct.unpack_from("<I", elf, 28)[0]
    phentsize, phnum = struct.unpack_from("<HH", elf, 42)
    out = []
    for i in range(phnum):
        p_type, off, vaddr, _paddr, filesz, memsz = struct.unpack_from(
            "<IIIIII", elf, phoff + phentsize * i
        )
        if p_type == 1 and memsz:
            out.append((vaddr, elf[off : off + filesz], memsz))
    return out
