"""The fixed-step time loop in C (``fixed_step.c``): Jacobi and Gauss-Seidel steps over FMUs whose
exchanged values are all Real, with the FMUs' own C functions called from C.

The Python step functions of ``cosim.master.algorithms`` make the same FMI calls in the same order,
and the recorded values are bit-identical (``tests/master/test_native.py``); the C loop only saves
the Python frame and the ctypes conversion of each call, which cost as much as a small FMU's work.
``compile_library`` builds it with gcc on first use, cached per source hash; without gcc the
Python loop runs.
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cosim.physics.errors import CosimError

SOURCE = Path(__file__).with_name("fixed_step.c")
CFLAGS = ("-std=c99", "-O2", "-fPIC", "-shared", "-Wall", "-Wextra")
#: Steps per call of the C loop: the granularity of progress reports.
CHUNK = 1000
CALLS = ("fmi2DoStep", "fmi2GetReal", "fmi2SetReal")
#: The algorithms whose time loop runs in C.
ALGORITHMS = ("jacobi", "gauss-seidel")
NOT_FINITE = 3


class NativeBuildError(CosimError, RuntimeError):
    """A C source could not be compiled; carries the compiler output if it ran."""


def compile_library(source: Path, cflags, libs=(), cache_dir: Path | None = None) -> Path:
    """``source`` compiled by gcc into a shared library, cached in ``cache_dir`` (default
    ``<tmp>/tvc_native-<uid>``) per hash of the source, the flags and the compiler's version.
    NativeBuildError if gcc is missing or fails."""
    compiler = shutil.which("gcc")
    if compiler is None:
        raise NativeBuildError(f"gcc not found on PATH: it compiles {source}")
    try:
        version = subprocess.run([compiler, "--version"], capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError) as err:
        raise NativeBuildError(f"{compiler} --version failed: {err}") from err
    try:
        digest = hashlib.sha256(Path(source).read_bytes())
    except OSError as err:
        raise NativeBuildError(f"cannot read {source}: {err}") from None
    digest.update(" ".join((*cflags, *libs, version)).encode())
    cache_dir = Path(cache_dir) if cache_dir else Path(tempfile.gettempdir()) / f"tvc_native-{os.getuid()}"
    cache_dir.mkdir(parents=True, exist_ok=True)
    target = cache_dir / f"{Path(source).stem}-{digest.hexdigest()[:16]}.so"
    if target.is_file():
        return target
    partial = cache_dir / f"{target.name}.{os.getpid()}.tmp"
    proc = subprocess.run([compiler, *cflags, "-o", str(partial), str(source), *libs], capture_output=True, text=True)
    if proc.returncode != 0:
        partial.unlink(missing_ok=True)
        raise NativeBuildError(f"compiling {source} failed (exit code {proc.returncode}):\n{proc.stdout}{proc.stderr}")
    os.replace(partial, target)      # atomic: a concurrent build sees the whole file or none
    return target


class _Slave(ctypes.Structure):
    """``tvc_slave`` of fixed_step.c: one FMU instance, its functions and its exchanged values."""
    _fields_ = [("component", ctypes.c_void_p), ("do_step", ctypes.c_void_p), ("get_real", ctypes.c_void_p),
                ("set_real", ctypes.c_void_p), ("output_refs", ctypes.POINTER(ctypes.c_uint)),
                ("n_outputs", ctypes.c_size_t), ("output_offset", ctypes.c_size_t),
                ("input_refs", ctypes.POINTER(ctypes.c_uint)), ("n_inputs", ctypes.c_size_t),
                ("input_sources", ctypes.POINTER(ctypes.c_size_t)), ("input_values", ctypes.POINTER(ctypes.c_double))]


class _Failure(ctypes.Structure):
    """``tvc_failure`` of fixed_step.c."""
    _fields_ = [("slave", ctypes.c_int), ("call", ctypes.c_int), ("status", ctypes.c_int),
                ("position", ctypes.c_size_t)]


@functools.lru_cache(maxsize=1)
def _library():
    """The compiled loop (through PyDLL: the GIL stays held, as a Python FMU needs it), or the
    NativeBuildError that kept it from being built."""
    try:
        path = compile_library(SOURCE, CFLAGS, ("-lm",))
        library = ctypes.PyDLL(str(path))
    except NativeBuildError as err:
        return err
    except OSError as err:                     # a cached library that does not load
        return NativeBuildError(f"cannot load {path}: {err}")
    run_steps = library.tvc_run_steps
    run_steps.restype = ctypes.c_long
    run_steps.argtypes = (ctypes.c_int, ctypes.POINTER(_Slave), ctypes.c_int, ctypes.c_double, ctypes.c_double,
                          ctypes.c_long, ctypes.c_long, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p,
                          ctypes.POINTER(_Failure))
    return run_steps


def unavailable_reason() -> str | None:
    """Why the C loop cannot be built here (None if it can)."""
    run_steps = _library()
    return str(run_steps) if isinstance(run_steps, NativeBuildError) else None


@dataclass(frozen=True)
class Failure:
    """What stopped the C loop early: the ``slave`` whose call failed (its index in the order; None
    for a non-finite output), its ``function`` and ``status``; for a non-finite output, its
    ``position`` in the row."""

    slave: int | None
    function: str | None
    status: int
    position: int

    @classmethod
    def of(cls, failure: _Failure) -> Failure:
        not_finite = failure.call == NOT_FINITE
        return cls(None if failure.slave < 0 else failure.slave, None if not_finite else CALLS[failure.call],
                   failure.status, failure.position)


class NativeLoop:
    """The C loop over a ``Coupling`` of FMU slaves whose outputs and connected inputs are all Real.

    ``latest`` is the row of every output (execution order), kept in step with the coupling.
    """

    def __init__(self, coupling, run_steps):
        self.coupling, self._run_steps = coupling, run_steps
        order = coupling.order
        offsets = np.cumsum([0] + [len(coupling.outputs[n]) for n in order])
        self.width = int(offsets[-1])
        position = {n: int(offset) for n, offset in zip(order, offsets)}
        self.latest = np.array([v for n in order for v in coupling.latest[n]], dtype=float)
        self._keep = []                          # the C arrays the structures point into
        self._slaves = (_Slave * len(order))()
        for index, name in enumerate(order):
            slave = coupling.slaves[name]
            addresses = slave.native_functions()
            sources = [position[src] + i for src, i in coupling.sources[name]]
            outputs = self._array(ctypes.c_uint, slave.references(coupling.outputs[name]))
            inputs = self._array(ctypes.c_uint, slave.references(coupling.inputs[name]))
            self._slaves[index] = _Slave(
                addresses["component"], addresses["fmi2DoStep"], addresses["fmi2GetReal"], addresses["fmi2SetReal"],
                outputs, len(coupling.outputs[name]), position[name], inputs, len(sources),
                self._array(ctypes.c_size_t, sources),
                self._array(ctypes.c_double, coupling.current_inputs.get(name, [0.0] * len(sources))))

    def _array(self, ctype, values):
        array = (ctype * max(len(values), 1))(*values)
        self._keep.append(array)
        return ctypes.cast(array, ctypes.POINTER(ctype))

    def run(self, gauss_seidel: bool, t0: float, h: float, first: int, count: int) -> tuple[np.ndarray, Failure | None]:
        """Steps ``first`` .. ``first + count - 1`` of h [s] from t0 [s]: the rows recorded after
        each (count x width), and the Failure that stopped it early (None if none did)."""
        rows = np.empty((count, self.width))
        failure = _Failure()
        done = self._run_steps(int(gauss_seidel), self._slaves, len(self._slaves), t0, h, first, count,
                               self.latest.ctypes.data, self.width, rows.ctypes.data, ctypes.byref(failure))
        self._sync()
        return rows[:done], (Failure.of(failure) if done < count else None)

    def _sync(self) -> None:
        """The coupling's newest outputs and set inputs from the C loop's."""
        coupling, latest = self.coupling, self.latest.tolist()
        for index, name in enumerate(coupling.order):
            c_slave = self._slaves[index]
            coupling.latest[name] = latest[c_slave.output_offset:c_slave.output_offset + c_slave.n_outputs]
            if c_slave.n_inputs:
                coupling.current_inputs[name] = c_slave.input_values[:c_slave.n_inputs]


def native_loop(coupling) -> NativeLoop | None:
    """The C loop over ``coupling`` (opened), or None if it cannot run it: a slave that is not an
    FMU or exchanges a value that is not Real, or no C compiler here (``unavailable_reason``)."""
    run_steps = _library()
    if isinstance(run_steps, NativeBuildError):
        return None
    for name in coupling.order:
        slave = coupling.slaves[name]
        if not (hasattr(slave, "native_functions")
                and slave.all_real([*coupling.outputs[name], *coupling.inputs[name]])):
            return None
    return NativeLoop(coupling, run_steps)
