"""pmsmlab: field-oriented control of PMSM drives, simulated and compared.

Cascaded IMC-designed PI against cascade-free MPC on a switched 1 kHz SVM inverter,
after Negri et al. (2018). The layers, bottom up (README, "Layout"): :mod:`.params`,
:mod:`.plant`, :mod:`.observers`, :mod:`.control`, :mod:`.engine`, :mod:`.analysis`,
:mod:`.report`, :mod:`.export`, and on top :mod:`.api` and :mod:`.cli`; beside them at the
bottom :mod:`.files`, :mod:`.errors`, :mod:`.packed`, :mod:`.outdir`, :mod:`.user_code`,
:mod:`.compiling`, and :mod:`.runs` (the record of a run that ``--from-result`` repeats).
"""

__version__ = "0.1.0"
