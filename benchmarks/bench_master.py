"""Benchmark: the co-simulation master against libcosim and the monolithic reference.

Prints measured wall times and ratios (not a test; run ``python benchmarks/bench_master.py``):

1. the 50 s paper burn with the default adaptive algorithm against the monolithic reference,
   side by side (interleaved, best of REPEAT, every time printed): steps, rejections, FMU calls
   and the time per call;
2. the same burn at a fixed 1 ms: our master (Gauss-Seidel and Jacobi) and libcosim on the same
   SSP (``numWorkerThreads="0"``: serial);
3. the master's cost per macro step on a trivial two-FMU loop, against libcosim: both in fresh
   interpreters (neither carries the state of earlier runs: the FMUs' Python code runs in the
   host's interpreter), from runs of two lengths (the difference cancels loading and
   initialization, which libcosim's ``simulate_until`` leaves out and our ``simulate``
   includes), interleaved, best of REPEAT.

libcosim runs in a fresh interpreter (cosim.tools.isolated.run_isolated); our master runs in this
process for 1. and 2.
Targets (issue 11): the default run <= 2x the reference and under 3 s; Gauss-Seidel at 1 ms
<= 1.1x libcosim; the trivial loop <= 1.5x libcosim per step. Since issue 20 every algorithm
runs in the one Python time loop (the fixed-step loop in C was retired): this benchmark no
longer has a C-loop row.
"""

from __future__ import annotations

import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cosim.catalog.scenarios import paper_scenario  # noqa: E402
from cosim.master import read_system, simulate, write_ssd  # noqa: E402
from cosim.master.fmu_slave import FmuSlave  # noqa: E402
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
OURS = """
import time
from cosim.master import read_system, simulate
system = read_system(PAYLOAD["ssd"])
start = time.perf_counter()
simulate(system, "jacobi", stop_time=PAYLOAD["stop"])
emit({"seconds": time.perf_counter() - start})
"""
BURN, STEP, LOOP_STEPS, REPEAT = 50.0, 1e-3, 20000, 3


def timed(function, *args, **kwargs) -> float:
    start = time.perf_counter()
    function(*args, **kwargs)
    return time.perf_counter() - start


def counted_calls(system: System, stop_time: float = BURN) -> Counter:
    """FMU calls of a default run to ``stop_time`` [s], by kind: every reader, writer, stepper and
    state call is wrapped with a counter (a separate run: the wrappers cost time)."""
    counts: Counter = Counter()
    originals = {name: getattr(FmuSlave, name) for name in
                 ("make_reader", "make_writer", "make_stepper", "get_state", "set_state", "free_state")}

    def wrap_factory(name):
        def factory(self, *args):
            function = originals[name](self, *args)

            def counted(*call_args):
                counts[name.removeprefix("make_")] += 1
                return function(*call_args)
            return counted
        return factory

    def wrap_call(name):
        def call(self, *args):
            counts[name] += 1
            return originals[name](self, *args)
        return call

    try:
        for name in originals:
            setattr(FmuSlave, name, wrap_factory(name) if name.startswith("make_") else wrap_call(name))
        simulate(system, stop_time=stop_time)
    finally:
        for name, original in originals.items():
            setattr(FmuSlave, name, original)
    return counts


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

        print(f"Paper burn: {BURN:g} s, the default run (adaptive) against the monolithic reference")
        runs, references = [], []
        for _ in range(REPEAT):                   # interleaved, so that a slow spell of the machine hits both
            started = time.perf_counter()
            default = simulate(paper, stop_time=BURN)
            runs.append(time.perf_counter() - started)
            references.append(timed(simulate_reference, paper_scenario()))
        ours, reference = min(runs), min(references)
        calls = counted_calls(paper)
        total = sum(calls.values())
        h = default.step_sizes
        print(f"  tvc-cosim run (adaptive)        {ours:7.2f} s   {ours / reference:5.2f} x the reference   "
              f"(best of {', '.join(f'{t:.2f}' for t in runs)})")
        print(f"  monolithic reference (DOP853)   {reference:7.2f} s                      "
              f"(best of {', '.join(f'{t:.2f}' for t in references)})")
        print(f"  {len(h)} steps ({int(default.rejections.sum())} rejected), h from {h.min():.2e} to {h.max():.2e} s")
        print(f"  {total} FMU calls ({', '.join(f'{k} {v}' for k, v in sorted(calls.items()))}): "
              f"{ours / total * 1e6:.1f} us per call")
        print("  target: <= 2 x the reference, under 3 s")

        print(f"\nPaper burn: {BURN:g} s at a fixed h = {STEP * 1e3:g} ms ({int(BURN / STEP)} steps)")
        ours_gs = timed(simulate, paper, "gauss-seidel", stop_time=BURN, step_size=STEP)
        ours_j = timed(simulate, paper, "jacobi", stop_time=BURN, step_size=STEP)
        theirs = run_isolated(LIBCOSIM, {"ssd": str(out / "ssp" / "SystemStructure.ssd"), "stop": BURN},
                              timeout=900)["seconds"]
        print(f"  tvc-cosim master, Gauss-Seidel  {ours_gs:7.2f} s   {ours_gs / theirs:5.2f} x libcosim")
        print(f"  tvc-cosim master, Jacobi        {ours_j:7.2f} s   {ours_j / theirs:5.2f} x libcosim")
        print(f"  libcosim (serial)               {theirs:7.2f} s")
        print("  target: Gauss-Seidel <= 1.1 x libcosim")

        print(f"\nTrivial two-FMU loop: seconds per step = (T({LOOP_STEPS}) - T({LOOP_STEPS // 10})) / "
              f"{LOOP_STEPS - LOOP_STEPS // 10} steps, each master in a fresh interpreter, best of {REPEAT}")
        ssd = str(out / "trivial_loop.ssd")
        masters = {"ours": OURS, "libcosim": LIBCOSIM}
        per_step = {name: [] for name in masters}
        for _ in range(REPEAT):                   # interleaved, so that a slow spell of the machine hits all
            for name, source in masters.items():
                seconds = {n: run_isolated(source, {"ssd": ssd, "stop": n * STEP}, timeout=600)["seconds"]
                           for n in (LOOP_STEPS, LOOP_STEPS // 10)}
                per_step[name].append((seconds[LOOP_STEPS] - seconds[LOOP_STEPS // 10])
                                      / (LOOP_STEPS - LOOP_STEPS // 10))
        ours, theirs = (min(per_step[name]) for name in masters)
        print(f"  tvc-cosim master (Jacobi)  {ours * 1e6:7.1f} us/step")
        print(f"  libcosim (serial)          {theirs * 1e6:7.1f} us/step")
        print(f"  ratio                      {ours / theirs:7.2f} x   (target <= 1.5 x)")


if __name__ == "__main__":
    main()
