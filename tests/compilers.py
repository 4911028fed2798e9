"""Skip markers of the tests that need a C compiler, each with the reason shown (pytest -rs)
and the Debian package to install (.ci/run installs them where it can)."""

from __future__ import annotations

import os
import shutil

import pytest

#: The host compiler the processor-in-the-loop build uses ($CC or gcc).
HOST_CC = shutil.which(os.environ.get("CC", "gcc"))
#: The cross compiler of the Cortex-M4F build.
ARM = shutil.which("arm-none-eabi-gcc")

needs_host_cc = pytest.mark.skipif(
    HOST_CC is None, reason="no host C compiler for the PIL build (apt-get install gcc)"
)
needs_arm = pytest.mark.skipif(
    ARM is None, reason="arm-none-eabi-gcc not installed (apt-get install gcc-arm-none-eabi)"
)
