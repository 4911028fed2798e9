"""A Cortex-M4F image run function by function in unicorn, with a cycle count.

The ELF's loadable segments are written where they run (the emulator does the start-up
code's copy of ``.data`` and zeroing of ``.bss``); a function is called with the stack at
the top of RAM and returns to a stop address outside the image.
"""

from __future__ import annotations

from pathlib import Path

from pmsmlab.errors import PmsmlabError
from pmsmlab.export.cycles import CycleCounter, load_segments

#: The memory map of the linker script (an STM32F4-like part: 1 MiB flash, 128 KiB RAM).
FLASH = (0x08000000, 1 << 20)
RAM = (0x20000000, 128 << 10)
_STOP = 0x00001000
#: Heap functions a library may reference on paths the export never takes.
HEAP_FUNCTIONS = ("malloc", "calloc", "realloc", "free", "_malloc_r", "_calloc_r", "_free_r")


def emulator_modules():
    """The emulator's modules ``(unicorn, unicorn.arm_const)``, imported here (an optional
    dependency: the ``export`` extra); a missing one is a one-line :class:`PmsmlabError`."""
    try:
        import unicorn
        from unicorn import arm_const
    except ImportError:
        raise PmsmlabError(
            "target: the cycle count needs the emulator unicorn and capstone "
            "(pip install 'pmsmlab[export]')"
        ) from None
    return unicorn, arm_const


class M4Emulator:
    """An ELF image for the Cortex-M4F in unicorn.

    Parameters
    ----------
    elf : Path
        The linked image.
    symbols : dict
        Symbol name → address (from the image's symbol table).
    """

    def __init__(self, elf: Path, symbols: dict[str, int]) -> None:
        unicorn, arm = emulator_modules()
        self._arm = arm
        self.uc = unicorn.Uc(unicorn.UC_ARCH_ARM, unicorn.UC_MODE_THUMB | unicorn.UC_MODE_MCLASS)
        self.uc.ctl_set_cpu_model(arm.UC_CPU_ARM_CORTEX_M4)
        for base, size in (FLASH, RAM, (_STOP, 0x1000)):
            self.uc.mem_map(base, size)
        for address, data, memsz in load_segments(Path(elf).read_bytes()):
            self.uc.mem_write(address, data + bytes(memsz - len(data)))
        self.symbols = symbols
        self.counter = CycleCounter(lambda a, n: bytes(self.uc.mem_read(a, n)))
        self._hook = None
        self._unicorn = unicorn
        self.heap_calls = 0
        for fn in HEAP_FUNCTIONS:  # the export must not use the heap: count any call
            if fn in symbols:
                a = symbols[fn] & ~1
                self.uc.hook_add(unicorn.UC_HOOK_CODE, self._heap_call, begin=a, end=a)

    def _heap_call(self, uc, address, size, user_data) -> None:
        self.heap_calls += 1

    def write(self, symbol: str, data: bytes) -> None:
        """Write ``data`` at ``symbol``.

        Parameters
        ----------
        symbol : str
            A symbol of the image (a key of ``symbols``): the address written.
        data : bytes
            The bytes to write (the target's layout: little-endian).
        """
        self.uc.mem_write(self.symbols[symbol], data)

    def read(self, symbol: str, size: int) -> bytes:
        """``size`` bytes at ``symbol``.

        Parameters
        ----------
        symbol : str
            A symbol of the image (a key of ``symbols``): the address read.
        size : int
            Bytes to read.
        """
        return bytes(self.uc.mem_read(self.symbols[symbol], size))

    def call(self, function: str, count: bool = False, max_instructions: int = 50_000_000) -> int:
        """Run ``function()`` to its return; its cycles if ``count`` (else 0).

        Parameters
        ----------
        function : str
            A symbol of a ``void f(void)`` function.
        count : bool
            Count the cycles (the block hook slows the emulation).
        max_instructions : int
            Stop a runaway call (an error).
        """
        arm = self._arm
        uc = self.uc
        if count and self._hook is None:
            self._hook = uc.hook_add(self._unicorn.UC_HOOK_BLOCK, self.counter.hook)
            uc.ctl_flush_tb()  # blocks translated without the hook would not call it
        elif not count and self._hook is not None:
            uc.hook_del(self._hook)
            self._hook = None
            uc.ctl_flush_tb()
        self.counter.restart()
        uc.reg_write(arm.UC_ARM_REG_SP, RAM[0] + RAM[1])
        uc.reg_write(arm.UC_ARM_REG_LR, _STOP | 1)
        uc.emu_start(self.symbols[function] | 1, _STOP, count=max_instructions)
        pc = uc.reg_read(arm.UC_ARM_REG_PC)
        if pc & ~1 != _STOP:
            raise PmsmlabError(f"emulator: {function} did not return (stopped at {pc:#x})")
        if not count:
            return 0
        self.counter.finish()
        return self.counter.cycles
