"""The plant: the dq motor (surface or interior), its shaft, the load and the inverter.

- frame transforms (:mod:`.transforms`), the load torque (:mod:`.load`, as compiled:
  :mod:`.load_eval`), a speed-imposed dynamometer (:mod:`.dynamometer`);
- the inverter: symmetric SVM (:mod:`.svm`), dead time and device drops
  (:mod:`.deadtime`), the computation delay's line (:mod:`.delay`); the sensors
  (:mod:`.sensors`);
- the compiled plant (:mod:`.kernel`: one control period) on named parameter and state
  records (:mod:`.records`, :mod:`.state`), with two interval integrators: RK4
  (:mod:`.rk4`) and the exact one (:mod:`.exact` for the surface motor on a rigid shaft,
  its switched period in one call in :mod:`.exact_period`; :mod:`.exact_dq` for the
  salient motor, with :mod:`.exact_salient` on a rigid and :mod:`.exact_two_mass` on a
  two-mass shaft and their node work in :mod:`.exact_nodes`; all on :mod:`.collocation`
  and :mod:`.series`); compiled per run for the branches its record takes (:mod:`.paths`).
"""
