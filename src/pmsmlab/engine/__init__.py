"""The simulation engine: discrete-time control loop around the continuous plant."""
