"""A co-simulation of the paper system read as a Trajectory, so that it meets the reference's tables."""

from __future__ import annotations

import numpy as np

from cosim.reference.trajectory import Trajectory


def trajectory(result, signals: dict[str, str]) -> Trajectory:
    """A co-simulation ``Result`` as a Trajectory (roles from the system's signal map); beta_ddot is
    the central difference of beta_dot on the communication grid."""
    values = {role: result[variable] for role, variable in signals.items() if variable in result.values}
    if "beta_dot" in values and len(result.t) > 2:
        values["beta_ddot"] = np.gradient(values["beta_dot"], result.t)
    return Trajectory(result.t, values)
