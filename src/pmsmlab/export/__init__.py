"""From the lab to the microcontroller: a built-in controller as C99, run in the loop.

- :mod:`~pmsmlab.export.constants`: the design constants of a built-in controller as one
  named mapping (one adapter per controller family);
- :mod:`~pmsmlab.export.generate`: the C sources (Jinja2 templates) and, for the
  constrained MPC, DAQP's C sources with a static workspace;
- :mod:`~pmsmlab.export.build`: the host build (the system C compiler) and the ctypes
  binding of the compiled step;
- :mod:`~pmsmlab.export.pil`: processor-in-the-loop, a :class:`~pmsmlab.control.base.Controller`
  whose ``step`` calls the compiled C;
- :mod:`~pmsmlab.export.cross`, :mod:`~pmsmlab.export.cycles`, :mod:`~pmsmlab.export.cost`:
  the Cortex-M4F build, its size, and the cycles of each step in an instruction-set
  emulator.
"""
