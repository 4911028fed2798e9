"""The ``pmsmlab`` command line, a thin layer over the Python API.

The parser (:mod:`.parser`, option groups in :mod:`.options`, the words of ``--help`` in
:mod:`.texts`, controller options generated from the settings dataclasses in
:mod:`.controller_options`) imports nothing heavy: a command imports the modules it runs
when it runs (inside its function), so ``pmsmlab --help`` and a bad option answer without
loading numba or matplotlib. The commands: :mod:`.commands_run` (simulate, compare, tune),
:mod:`.commands_sweep` (stiffness, bode, reproduce, the switching study),
:mod:`.robustness`, :mod:`.export`, :mod:`.motors`; what they share: :mod:`.common`,
:mod:`.experiment`; the entry point :mod:`.main`.
"""
