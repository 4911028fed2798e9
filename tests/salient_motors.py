"""Motors of the envelope and field-weakening tests, each with the region it exercises."""

from pmsmlab.params import SalientMotorParams

#: motulator's 2.2 kW IPMSM (no MTPV region: ψ_f/L_d = 15.1 A > I_max).
IPMSM = SalientMotorParams(
    R=3.6, L_d=0.036, L_q=0.051, k_e=3 * 0.545, P=6, J=0.015, B_m=0.0, I_max=9.12
)
#: A surface servo motor whose characteristic current 32.9 A lies inside I_max = 42.4 A.
SURFACE = SalientMotorParams(
    R=0.61, L_d=4.2e-3, L_q=4.2e-3, k_e=0.4149, P=6, J=5.43e-4, B_m=0.0, I_max=42.43
)
#: A strongly salient IPMSM with an MTPV region (ψ_f/L_d = 178 A < I_max = 260 A).
MTPV = SalientMotorParams(
    R=18e-3, L_d=0.37e-3, L_q=1.2e-3, k_e=3 * 66e-3, P=6, J=0.3883, B_m=0.0, I_max=260.0
)
#: Inverse saliency (L_d > L_q): its MTPA has i_d > 0.
INVERSE = SalientMotorParams(R=0.5, L_d=8e-3, L_q=5e-3, k_e=0.6, P=4, J=0.01, B_m=0.0, I_max=30.0)
