"""The simulation engine: the one discrete-time loop around the continuous plant.

A run (:mod:`.simulate`) plans what depends on its parameters alone (:mod:`.plan`), checks
its memory budget (:mod:`.budget`), drives the loop (:mod:`.loop`: sample, sensors,
controller step, command, plant period; compiled with the controller's step, or in Python)
and collects the result (:mod:`.collect`, :mod:`.result`). Scenarios are data
(:mod:`.scenario`), read from TOML files (:mod:`.scenario_file`) and named on the command
line (:mod:`.scenario_refs`).
"""
