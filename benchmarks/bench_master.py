"""Benchmark: the co-simulation master against libcosim and the monolithic reference.

Prints measured wall times and ratios (not a test; run ``python benchmarks/bench_master.py``):

1. the 50 s paper burn at 1 ms: our master (Gauss-Seidel and Jacobi), libcosim on the same SSP
   (``numWorkerThreads="0"``: serial), and the monolithic reference;
2. the master's overhead per macro step on a trivial two-FMU loop, against libcosim.

libcosim runs in a fresh interpreter (cosim.tools.isolated.run_isolated), our master in this process.
Targets (issue 4): master <= 1.2x libcosim on the paper system and <= 2x on the trivial loop;
the 50 s burn at 1 ms in under 5 s.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cosim.catalog.scenarios import paper_scenario  # noqa: E402
from cosim.master import read_system, simulate, write_ssd  # noqa: E402
from cosim.master.system import Component, Connection, Connector, System  # noqa: E402
from cosim.reference.monolithic import simulate_reference  # noqa: E402
from cosim.tools.fmu_build import build_fmus  # noqa: E402
from cosim.tools.isolated import run_isolated  # noqa: E402
from cosim.tools.sources import FMU_SCRIPTS, Sources  # noqa: E402
from cosim.tools.systems import write_paper_ssp  # noqa: E402

LIBCOSIM = """
import time
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import log_output_level, CosimLogLevel
log_output_level(CosimLogLevel.ERROR)
ex = CosimExecution.from_ssp_file(PAYLOAD["ssd"])
start = time.perf_counter()
ok = ex.simulate_until(int(round(PAYLOAD["stop"] * 1e9)))
emit({"seconds": time.perf_counter() - start, "ok": ok})
"""
BURN, STEP, LOOP_STEPS = 50.0, 1e-3, 20000


def timed(function, *args, **kwargs) -> float:
    start = time.perf_counter()
    function(*args, **kwargs)
    return time.perf_counter() - start


def trivial_loop(fmu: Path, folder: Path) -> System:
    """Two test FMUs (first-order lags, no feed-through) in a loop: almost no work per step.

    The bias keeps every exchanged value changing (a master may skip setting unchanged inputs)."""
    components = {}
    for name in ("a", "b"):
        c = Component(name, fmu, parameters={"bias": 1.0})
        c.connectors = {"u": Connector("u", "input", unit="N.m"), "y_lag": Connector("y_lag", "output", unit="N.m")}
        components[name] = c
    return System("trivial_loop", folder / "trivial_loop.ssd", components,
                  [Connection("a", "y_lag", "b", "u"), Connection("b", "y_lag", "a", "u")],
                  stop_time=LOOP_STEPS * STEP, step_size=STEP)


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        build_fmus(out, {**{name: Sources().script(name) for name in FMU_SCRIPTS},
                         "faulty": ROOT / "tests" / "master" / "faulty" / "faulty_fmu.py"})
        paper = read_system(write_paper_ssp(out), extract_dir=out / "ssp")
        loop = trivial_loop(out / "faulty.fmu", out)
        write_ssd(loop, out / "trivial_loop.ssd")

        print(f"Paper burn: {BURN:g} s at h = {STEP * 1e3:g} ms ({int(BURN / STEP)} steps)")
        ours_gs = timed(simulate, paper, "gauss-seidel", stop_time=BURN, step_size=STEP)
        ours_j = timed(simulate, paper, "jacobi", stop_time=BURN, step_size=STEP)
        theirs = run_isolated(LIBCOSIM, {"ssd": str(out / "ssp" / "SystemStructure.ssd"), "stop": BURN},
                              timeout=600)["seconds"]
        reference = timed(simulate_reference, paper_scenario())
        print(f"  tvc-cosim master, Gauss-Seidel  {ours_gs:7.2f} s   {ours_gs / theirs:5.2f} x libcosim")
        print(f"  tvc-cosim master, Jacobi        {ours_j:7.2f} s   {ours_j / theirs:5.2f} x libcosim")
        print(f"  libcosim (serial)               {theirs:7.2f} s")
        print(f"  monolithic reference (DOP853)   {reference:7.2f} s   {reference / theirs:5.2f} x libcosim")
        print("  target: master <= 1.2 x libcosim, burn < 5 s")

        print(f"\nTrivial two-FMU loop: {LOOP_STEPS} steps")
        ours = timed(simulate, loop, "jacobi")
        theirs = run_isolated(LIBCOSIM, {"ssd": str(out / "trivial_loop.ssd"), "stop": LOOP_STEPS * STEP},
                              timeout=600)["seconds"]
        print(f"  tvc-cosim master (Jacobi)  {ours / LOOP_STEPS * 1e6:7.1f} us/step")
        print(f"  libcosim (serial)          {theirs / LOOP_STEPS * 1e6:7.1f} us/step")
        print(f"  ratio                      {ours / theirs:7.2f} x   (target <= 2 x)")


if __name__ == "__main__":
    main()
