"""Run Python code in a fresh interpreter that has not imported ``cosim``: how the shipped FMUs are tested.

FMUs built with pythonfmu run in the importing process's interpreter and use whatever ``cosim``
is already in ``sys.modules``; checks of a shipped FMU must therefore not run in a process that
imported the project.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from typing import Any

_RESULT_TAG = "@@cosim-result@@"


def run_isolated(source: str, payload: Any = None, timeout: float = 120.0) -> Any:
    """Run Python code in a fresh interpreter that has not imported ``cosim``.

    FMUs built with pythonfmu run in the importing process's interpreter and
    use whatever ``cosim`` is already in ``sys.modules``; checks of a shipped
    FMU must therefore not run in a process that imported the project.

    Parameters
    ----------
    source : str
        Code to run with ``python -I`` in an empty working directory. It sees
        ``PAYLOAD`` (the JSON-decoded ``payload``) and calls ``emit(obj)``
        once, last, to return a JSON-serializable result; the process ends there.
    payload : Any
        JSON-serializable input for the code.
    timeout : float
        Limit for the whole run [s].

    Returns
    -------
    Any
        The object passed to ``emit``.

    Raises
    ------
    RuntimeError
        If the process fails (including crashes) or emits nothing.
    """
    # emit() ends the process without interpreter finalization: FMU instances a check leaves
    # open (after fmi2Fatal they must not be freed) are then never torn down after Python is.
    prelude = (
        "import json, os, sys\n"
        "assert 'cosim' not in sys.modules\n"
        "PAYLOAD = json.loads(sys.stdin.read())\n"
        f"def emit(obj):\n    print({_RESULT_TAG!r} + json.dumps(obj), flush=True)\n"
        "    sys.stderr.flush()\n    os._exit(0)\n"
    )
    with tempfile.TemporaryDirectory(prefix="tvc_run_") as cwd:
        proc = subprocess.run([sys.executable, "-I", "-c", prelude + source], input=json.dumps(payload),
                              capture_output=True, text=True, timeout=timeout, cwd=cwd)
    results = [line[len(_RESULT_TAG):] for line in proc.stdout.splitlines() if line.startswith(_RESULT_TAG)]
    if proc.returncode != 0 or not results:
        raise RuntimeError(f"isolated run failed (exit code {proc.returncode}):\n"
                           f"--- stdout\n{proc.stdout}\n--- stderr\n{proc.stderr}")
    return json.loads(results[-1])
