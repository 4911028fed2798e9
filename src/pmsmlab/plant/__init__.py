"""The plant: the SPMSM dq model, the load, the two-level inverter with SVM."""
