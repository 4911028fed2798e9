"""The simulation engine: the one discrete-time loop around the continuous plant.

A run (:mod:`.simulate`) plans what depends on its parameters alone (:mod:`.plan`), checks
its memory budget (:mod:`.budget`), drives the loop (:mod:`.loop`: sample, sensors,
observer, controller step, command, plant period; compiled with the controller's step, or
in Python) over chunks of periods with a progress bar and Ctrl-C (:mod:`.chunks`), and
makes the result of its logs (:mod:`.run_result`, :mod:`.collect`, :mod:`.result`). An
observer between the sensors and the controller is a stage of the loop
(:mod:`.observer_stage`), its hooks compiled from one source (:mod:`.observer_hooks`, the
start-ups' in :mod:`.observer_start`). Scenarios are data (:mod:`.scenario`), read from TOML
files (:mod:`.scenario_file`) and named on the command line (:mod:`.scenario_refs`).
"""
