"""What is computed from runs and models, and the studies' tables.

The linear prediction of the sampled-data closed loop (:mod:`.linear`, :mod:`.plant_linear`,
:mod:`.sensor_linear`), sinestream sweeps (:mod:`.sweep`, :mod:`.sweep_point`,
:mod:`.sweep_settings`, the estimation in :mod:`.estimate`), the figures of merit of a run
(:mod:`.metrics`, :mod:`.large_signal`, :mod:`.limiters`, :mod:`.ripple`), the bandwidth with its
resonance peak and its check at the bench amplitude (:mod:`.bandwidth`), continuous-time design
analysis (:mod:`.design`), stability against speed (:mod:`.stability`); the studies' tables
(robustness: :mod:`.robustness`, :mod:`.robustness_draws`, :mod:`.robustness_points`; the switching
frequency: :mod:`.switching`, :mod:`.switching_design`) and their estimate before they start
(:mod:`.study_budget`); the executors that run points serially, in local processes or on a Dask
cluster (:mod:`.executor`, :mod:`.pool`, :mod:`.dask_backend`, :mod:`.point_call`; the kernels each
worker warms: :mod:`.warm`), the point cache (:mod:`.cache`) and the batch API (:mod:`.batch`).
"""
