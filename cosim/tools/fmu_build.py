"""Build the tvc-cosim FMUs with pythonfmu and run FMU checks in a clean interpreter.

Not shipped inside the FMUs. All FMUs of one build share one staged copy of
the shipped ``cosim`` sources and carry the same ``physics_hash`` stamp.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import subprocess
import sys
import tempfile
import zipfile
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any
from xml.etree import ElementTree

from pythonfmu.builder import FmuBuilder

from cosim.fmi.slave import STAMP_FILE

#: Repository root (the directory holding the ``cosim`` package).
ROOT = Path(__file__).resolve().parents[1]

#: FMU name -> FMU script, relative to the repository root.
DEFAULT_SCRIPTS: dict[str, str] = {
    "spacecraft": "fmus/spacecraft/spacecraft_fmu.py",
    "gimbal_motor": "fmus/gimbal_motor/gimbal_motor_fmu.py",
    "controller": "fmus/controller/controller_fmu.py",
}

# Parts of the cosim package that are shipped in every FMU (glob patterns relative to ROOT).
_SHIPPED = ("cosim/__init__.py", "cosim/fmi_support.py", "cosim/physics/**/*.py", "cosim/catalog/**/*")
# Text files are hashed with LF line endings, so that a CRLF checkout gives the same hash.
_TEXT_SUFFIXES = {".py", ".json", ".csv", ".txt", ".toml", ".yaml", ".yml", ".md"}
_RESULT_TAG = "@@cosim-result@@"


def shipped_files(root: Path = ROOT) -> list[str]:
    """Return the sorted POSIX paths (relative to ``root``) of the shipped cosim sources."""
    root = Path(root)
    files = set()
    for pattern in _SHIPPED:
        for path in root.glob(pattern):
            rel = path.relative_to(root)
            if path.is_file() and "__pycache__" not in rel.parts and path.suffix != ".pyc":
                files.add(rel.as_posix())
    return sorted(files)


def physics_hash(root: Path = ROOT) -> str:
    """Return the sha256 hex digest over the shipped cosim sources (not the FMU scripts).

    Each file contributes its relative POSIX path and its bytes (text files
    with LF line endings), in sorted path order, so the digest is the same on
    every machine and checkout.
    """
    root = Path(root)
    digest = hashlib.sha256()
    for rel in shipped_files(root):
        data = (root / rel).read_bytes()
        if Path(rel).suffix in _TEXT_SUFFIXES:
            data = data.replace(b"\r\n", b"\n")
        digest.update(f"{rel}\0{len(data)}\0".encode())
        digest.update(data)
    return digest.hexdigest()


def stage_package(dest: Path, root: Path = ROOT) -> Path:
    """Copy the shipped cosim sources to ``dest/cosim`` and stamp them.

    Returns
    -------
    pathlib.Path
        The staged ``cosim`` folder, containing ``PHYSICS_HASH``.
    """
    root, dest = Path(root), Path(dest)
    for rel in shipped_files(root):
        target = dest / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(root / rel, target)
    package = dest / "cosim"
    (package / STAMP_FILE).write_text(physics_hash(root) + "\n", encoding="utf-8")
    return package


def build_fmus(out_dir: Path, scripts: Mapping[str, str | Path] | None = None,
               root: Path = ROOT) -> dict[str, Path]:
    """Build one FMU per script from a single staged, stamped copy of ``cosim``.

    Parameters
    ----------
    out_dir : pathlib.Path
        Directory that receives ``<name>.fmu`` (created if missing).
    scripts : mapping of str to path, optional
        FMU name -> pythonfmu script (relative paths are taken from ``root``);
        default :data:`DEFAULT_SCRIPTS`. Script file names must be unique:
        pythonfmu imports each one as a top-level module named after it.
    root : pathlib.Path
        Repository root holding the ``cosim`` package.

    Returns
    -------
    dict[str, pathlib.Path]
        FMU name -> built FMU file.
    """
    root, out_dir = Path(root), Path(out_dir)
    paths = {name: root / script for name, script in (scripts or DEFAULT_SCRIPTS).items()}
    stems = [path.stem for path in paths.values()]
    clashes = {stem for stem in stems if stems.count(stem) > 1} | ({"cosim", "pythonfmu"} & set(stems))
    if clashes:
        raise ValueError(f"FMU script module names must be unique and not shadow packages: {sorted(clashes)}")
    out_dir.mkdir(parents=True, exist_ok=True)
    built = {}
    saved_path = list(sys.path)
    with tempfile.TemporaryDirectory(prefix="tvc_stage_") as stage:
        package = stage_package(Path(stage), root)
        try:
            for name, script in paths.items():
                # pythonfmu imports the script by module name; drop a cached (possibly stale) copy
                sys.modules.pop(script.stem, None)
                built[name] = Path(FmuBuilder.build_FMU(
                    script, dest=out_dir / f"{name}.fmu", project_files=[package]))
                sys.modules.pop(script.stem, None)
        finally:
            sys.path[:] = saved_path  # pythonfmu leaves the script folders on sys.path
    return built


def build_all(out_dir: Path) -> dict[str, Path]:
    """Build the three FMUs and the C vendor motor, and write the paper system ``tvc_paper.ssp``
    and its vendor-motor variant ``tvc_vendor_motor.ssp`` next to them.

    Returns
    -------
    dict[str, pathlib.Path]
        ``spacecraft``, ``gimbal_motor``, ``controller``, ``vendor_motor`` -> FMU file;
        ``tvc_paper``, ``tvc_vendor_motor`` -> SSP file.
    """
    from cosim.tools.systems import write_paper_ssp, write_vendor_ssp   # not shipped in FMUs
    from cosim.tools.vendor_build import build_vendor_motor

    built = build_fmus(out_dir)
    built["vendor_motor"] = build_vendor_motor(out_dir)
    built["tvc_paper"] = write_paper_ssp(out_dir)
    built["tvc_vendor_motor"] = write_vendor_ssp(out_dir)
    return built


def fmu_stamp(fmu_path: str | Path) -> str:
    """Return the ``physics_hash`` stamp of a built FMU (start value in its modelDescription.xml).

    Raises
    ------
    ValueError
        If the FMU declares no ``physics_hash`` variable.
    """
    with zipfile.ZipFile(fmu_path) as archive:
        root = ElementTree.fromstring(archive.read("modelDescription.xml"))
    for variable in root.iter("ScalarVariable"):
        if variable.get("name") == "physics_hash":
            return variable.find("String").get("start")
    raise ValueError(f"{fmu_path}: no physics_hash variable (not built by cosim.tools.fmu_build)")


def check_stamps(fmu_paths: Iterable[str | Path], root: Path = ROOT) -> list[str]:
    """Return the stamp problems of FMUs meant to run together; empty if none.

    FMUs without a stamp (vendor models) are not checked. A problem is an FMU whose stamp differs from :func:`physics_hash` of the working tree
    (stale: rebuild it), or FMUs whose stamps differ from each other (different builds: in one
    process they would all run the ``cosim`` of the first FMU loaded).
    """
    stamps = {}
    for path in fmu_paths:
        try:
            stamps[Path(path)] = fmu_stamp(path)
        except ValueError:
            continue

    current = physics_hash(root)
    problems = [f"{path}: built from physics_hash {stamp}, the working tree has {current}: rebuild it"
                for path, stamp in stamps.items() if stamp != current]
    if len(set(stamps.values())) > 1:
        problems.append("FMUs from different builds: " + ", ".join(
            f"{path.name} = {stamp[:12]}" for path, stamp in stamps.items()))
    return problems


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
