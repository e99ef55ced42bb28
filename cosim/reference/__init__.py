"""Monolithic reference: the closed loop as one ODE, the yardstick for the co-simulation."""
