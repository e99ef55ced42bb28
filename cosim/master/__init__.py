"""Co-simulation master on fmpy: SSP system structures, checks, adaptive / Jacobi / Gauss-Seidel /
iterative.

Python API::

    from cosim.master import read_system, simulate
    system = read_system("tvc_paper.ssp")
    result = simulate(system, stop_time=50.0)     # adaptive; or algorithm="gauss-seidel", step_size=1e-3
    result.t, result["spacecraft.delta_FT"]      # numpy arrays [s], [rad]

Your own slaves (anything with the methods of ``Slave``) and your own algorithms (an
``algorithms.Algorithm``) run through the same loop::

    from cosim.master import Connection, Coupling, run
    coupling = Coupling({"a": a, "b": b}, [Connection("a", "y", "b", "u")], order=["a", "b"])
    result = run(coupling, "jacobi", start_time=0.0, stop_time=1.0, step_size=0.01)

Modules: ``system`` (data model), ``ssp`` (SSP files), ``checks`` (system against FMUs), ``graph``
(execution order), ``slave`` (the Slave protocol), ``fmu_slave`` (FMUs through fmpy), ``coupling``
(slaves joined by connections), ``algorithms`` (the Algorithm interface and the fixed-step
algorithms), ``adaptive`` (the adaptive algorithm, its error estimate and step control),
``observers`` (recording, progress), ``execution`` (the one time loop and ``simulate``),
``result``, ``errors``.
"""

from cosim.master.coupling import Coupling
from cosim.master.errors import AlgebraicLoopError, FmuCallError, SimulationError, SystemValidationError
from cosim.master.execution import ALGORITHMS, run, simulate
from cosim.master.result import Result
from cosim.master.slave import Slave
from cosim.master.ssp import read_system, write_ssd, write_ssp
from cosim.master.system import Connection

__all__ = ["ALGORITHMS", "AlgebraicLoopError", "Connection", "Coupling", "FmuCallError", "Result", "SimulationError",
           "Slave", "SystemValidationError", "read_system", "run", "simulate", "write_ssd", "write_ssp"]
