"""Which Python hosts can run the shipped code: checked first when an FMU's code is imported.

A Python host (fmpy, libcosimpy, ...) runs the FMU's code in its own interpreter, whatever version
built the FMU. pythonfmu 0.7's compiled wrapper calls only functions of CPython's stable ABI, so
a CPython with the GIL can load it; the shipped code needs ``tomllib`` (new in 3.11) or, before
3.11, the ``tomli`` package in the host (as tvc-cosim's own installation on 3.10 has).
"""

from __future__ import annotations

import importlib.util
import platform
import sys
import sysconfig

#: The oldest CPython the shipped code runs under (``tomllib`` is new in 3.11).
OLDEST_PYTHON = (3, 11)


def python_problem(implementation: str, version: tuple[int, int], gil_disabled: bool,
                   has_tomli: bool = False) -> str | None:
    """Why an interpreter of this implementation, (major, minor) version and build, with or without
    the ``tomli`` package, cannot run the shipped code; None if it can."""
    if implementation != "CPython":
        return "pythonfmu's compiled wrapper runs only in CPython"
    if gil_disabled:
        return "pythonfmu's compiled wrapper cannot run in a free-threaded build"
    if version < OLDEST_PYTHON and not has_tomli:
        return "the FMU's code needs tomllib, new in 3.11, or the tomli package"
    return None


def refuse_unsupported_python() -> None:
    """Raise ImportError with one line naming what the FMU is built for and the host's interpreter,
    if this interpreter cannot run the shipped code."""
    implementation = platform.python_implementation()
    problem = python_problem(implementation, sys.version_info[:2], bool(sysconfig.get_config_var("Py_GIL_DISABLED")),
                             importlib.util.find_spec("tomli") is not None)
    if problem:
        raise ImportError(
            f"this FMU is built for CPython {'.'.join(map(str, OLDEST_PYTHON))} or newer (older with the tomli "
            f"package) with the GIL; the host "
            f"runs {implementation} {platform.python_version()} ({sys.executable}): {problem}; "
            "run it in a host with such a Python")
