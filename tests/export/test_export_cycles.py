"""The cycle model against the Cortex-M4 TRM: small kernels whose cycle count the TRM
gives (Table 3-1, Table 7-1), run in the emulator."""

from __future__ import annotations

import shutil

import pytest

pytest.importorskip("unicorn", reason="the cycle count needs unicorn (pip install unicorn)")
pytest.importorskip("capstone", reason="the cycle count needs capstone (pip install capstone)")
if shutil.which("arm-none-eabi-gcc") is None:
    pytest.skip(
        "arm-none-eabi-gcc not installed (apt-get install gcc-arm-none-eabi)",
        allow_module_level=True,
    )

from unicorn.arm_const import UC_ARM_REG_R0  # noqa: E402

from pmsmlab.export.cross import build_assembly  # noqa: E402
from pmsmlab.export.emulator import M4Emulator  # noqa: E402

KERNELS = """
    .syntax unified
    .thumb
    .text
    .global mac_loop, load_mac_loop, fdiv_chain, fmla_chain
    .thumb_func
mac_loop:                 @ r0 = 100 * 3 * 5 by MLA
    movs r0, #100
    movs r1, #3
    movs r2, #5
    movs r3, #0
1:  mla r3, r1, r2, r3
    subs r0, r0, #1
    bne 1b
    mov r0, r3
    bx lr
    .thumb_func
load_mac_loop:            @ dot product of two 64-word tables (all 2 and 3): 384
    push {r4, r5}
    movs r0, #64
    ldr r1, =table
    ldr r2, =table2
    movs r3, #0
2:  ldr r4, [r1], #4
    ldr r5, [r2], #4
    mla r3, r4, r5, r3
    subs r0, r0, #1
    bne 2b
    mov r0, r3
    pop {r4, r5}
    bx lr
    .thumb_func
fdiv_chain:               @ 1 / 1.5^50 by 50 dependent VDIV.F32
    vmov.f32 s0, #1.0
    vmov.f32 s1, #1.5
    .rept 50
    vdiv.f32 s0, s0, s1
    .endr
    vmov r0, s0
    bx lr
    .thumb_func
fmla_chain:               @ 40 VMLA.F32 into s0
    vmov.f32 s0, #1.0
    vmov.f32 s1, #0.5
    vmov.f32 s2, #0.5
    .rept 40
    vmla.f32 s0, s1, s2
    .endr
    vmov r0, s0
    bx lr
    .ltorg
    .data
table:  .rept 64
    .word 2
    .endr
table2: .rept 64
    .word 3
    .endr
"""

#: The TRM's branch refill P ranges over 1..3; the expected counts take its middle, 2.
P = 2
TRM = {
    # 4 MOVS; 100 x (MLA 2 + SUBS 1); 99 taken BNE (1 + P), 1 not taken (1); MOV 1; BX 1 + P
    "mac_loop": 4 + 100 * 3 + 99 * (1 + P) + 1 + 1 + (1 + P),
    # PUSH 1+2; MOVS 1; 2 literal LDR 2+1 (pipelined); MOVS 1; 64 x (LDR 2, LDR 1, MLA 2,
    # SUBS 1); 63 taken BNE, 1 not; MOV 1; POP 1+2; BX 1+P
    "load_mac_loop": 3 + 1 + 3 + 1 + 64 * 6 + 63 * (1 + P) + 1 + 1 + 3 + (1 + P),
    # 2 VMOV imm 1 each; 50 VDIV 14 each; VMOV to core 1; BX 1+P
    "fdiv_chain": 2 + 50 * 14 + 1 + (1 + P),
    # 3 VMOV imm; 40 VMLA 3 each; VMOV; BX
    "fmla_chain": 3 + 40 * 3 + 1 + (1 + P),
}
RESULTS = {"mac_loop": 1500, "load_mac_loop": 384}


@pytest.fixture(scope="module")
def emulator(tmp_path_factory):
    image = build_assembly(KERNELS, tmp_path_factory.mktemp("kernels"))
    return M4Emulator(image.elf, image.symbols)


@pytest.mark.parametrize("kernel", sorted(TRM))
def test_kernel_cycles_match_the_trm_within_10_percent(emulator, kernel):
    cycles = emulator.call(kernel, count=True)
    assert abs(cycles - TRM[kernel]) <= 0.10 * TRM[kernel], (kernel, cycles, TRM[kernel])
    if kernel in RESULTS:  # the emulator computed what the kernel computes
        assert emulator.uc.reg_read(UC_ARM_REG_R0) == RESULTS[kernel]


def test_fdiv_chain_computes_the_quotient(emulator):
    import struct

    emulator.call("fdiv_chain")
    value = struct.unpack("<f", struct.pack("<I", emulator.uc.reg_read(UC_ARM_REG_R0)))[0]
    assert value == pytest.approx(1.5**-50, rel=1e-5)


def test_uncounted_call_counts_nothing(emulator):
    assert emulator.call("mac_loop", count=False) == 0
