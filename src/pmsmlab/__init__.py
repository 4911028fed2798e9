"""pmsmlab: field-oriented control of PMSM drives, simulated and compared.

Cascaded IMC-designed PI against cascade-free MPC on a switched 1 kHz SVM inverter,
after Negri et al. (2018).
"""

__version__ = "0.1.0"
