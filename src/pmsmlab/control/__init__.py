"""Controllers: each built-in one a settings dataclass plus one compiled step.

- the interface every controller implements and the form of a compiled step over a named
  state record and coefficient record (:mod:`.base`), the settings dataclasses with every
  default once (:mod:`.settings`, their fields in :mod:`.settings_fields`), the names the
  command line offers and the user's references (:mod:`.registry`,
  :mod:`.user_controller`);
- the cascaded PI (:mod:`.pi`) and its IMC design (:mod:`.pi_design`);
- the cascade-free MPC (:mod:`.mpc`): its prediction model (:mod:`.mpc_model`, the exact
  one in :mod:`.prediction`), the first increment of its optimum (:mod:`.mpc_increment`),
  its step compiled for its coefficients' branches (:mod:`.mpc_variants`),
  the delay-compensated variant (:mod:`.mpc_delay`) and the constrained one on DAQP
  (:mod:`.mpc_qp`, its QP's data and build in :mod:`.mpc_qp_build`, its compiled step in
  :mod:`.mpc_qp_step` calling DAQP's C through :mod:`.daqp_c`, the hexagon in
  :mod:`.constraints`);
- the open-loop voltage source (:mod:`.open_loop`);
- the drive's limits and the current reference: MTPA (:mod:`.mtpa`), the steady state and
  the torque envelope (:mod:`.operating_limits`), the reference generator
  (:mod:`.current_reference`, roots of its trigonometric equations in :mod:`.trig2`).
"""
