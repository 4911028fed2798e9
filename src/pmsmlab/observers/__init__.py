"""Observers of the rotor angle and speed for sensorless control, each one module on one
pattern (docs/model.md, "Observers"):

- a frozen, validated settings dataclass (``...Settings``, defaults documented);
- ``coefficients(motor, inverter, settings)``: the packed coefficient record, a
  one-element structured array of a NamedTuple of floats (the plant's
  :func:`pmsmlab.packed.pack`);
- ``initial_state(c, theta_e, w_m, ...)``: the packed state record;
- one compiled ``step(c, s, i_alpha, i_beta, u_alpha, u_beta) -> (theta_e_est, w_m_est)``
  at the control period (``update`` is the same step on the records, for composing it in
  other compiled code);
- ``error_dynamics(motor, inverter, settings, w_m, i_d, i_q)``: the step's linearized
  estimation-error dynamics (:class:`pmsmlab.observers.linear.ErrorDynamics`) and
  ``error_state`` to read a state's error in its coordinates.

Modules: :mod:`~pmsmlab.observers.ortega` (nonlinear flux observer with a PLL),
:mod:`~pmsmlab.observers.reduced_order` (reduced-order flux observer with speed
adaptation), :mod:`~pmsmlab.observers.injection` (square-wave injection blended with the
reduced-order observer), :mod:`~pmsmlab.observers.mechanical` (speed and load-torque
observer), and the start-up from standstill: :mod:`~pmsmlab.observers.position` (initial
position with magnet polarity, salient motor) and :mod:`~pmsmlab.observers.if_start`
(open-loop I-f start, surface motor); what they share, each once, in
:mod:`~pmsmlab.observers.base` (the settings base, the sampled voltage model, the tracking
loop, the motor's flux), the observer a run uses (kind, start-up, settings) in
:mod:`~pmsmlab.observers.config` and the linear tools in :mod:`~pmsmlab.observers.linear`.
"""
