"""The one source of truth for the equations: plain functions on numpy arrays, SI units only.

Modules
-------
frames      rotations, quaternions, 3-2-1 Euler angles (Eq 6) and the naming convention
params      frozen parameter dataclasses with units
spacecraft  body + gimbaled nozzle + reaction wheels, full nonlinear two-body dynamics (Eq 1-2, 7-9)
gimbal_motor  DC motor with gearbox (Eq 3-5)
controller  voltage state feedback u = -KX (Eq 11) and the reaction-wheel law (Eq 12)
linear      the paper's linear model (Eq 10) and a numerical linearization of the nonlinear one
thermal     two-node thermal model of the motor winding (datasheet R_th1, R_th2, time constants)
mass_properties  the body's mass, inertia and C.M. after the solid motor has burned
"""
