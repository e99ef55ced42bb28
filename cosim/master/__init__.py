"""Co-simulation master on fmpy: SSP system structures, checks, Jacobi / Gauss-Seidel / iterative.

Python API::

    from cosim.master import read_system, simulate
    system = read_system("tvc_paper.ssp")
    result = simulate(system, algorithm="gauss-seidel", stop_time=50.0, step_size=1e-3)
    result.t, result["spacecraft.delta_FT"]      # numpy arrays [s], [rad]
"""

from cosim.master.errors import AlgebraicLoopError, SimulationError, SystemValidationError
from cosim.master.simulate import ALGORITHMS, Result, simulate
from cosim.master.slave import FmuCallError
from cosim.master.system import read_system, write_ssd, write_ssp

__all__ = ["ALGORITHMS", "AlgebraicLoopError", "FmuCallError", "Result", "SimulationError",
           "SystemValidationError", "read_system", "simulate", "write_ssd", "write_ssp"]
