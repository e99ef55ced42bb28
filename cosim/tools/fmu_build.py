"""Build the tvc-cosim FMUs with pythonfmu, the C vendor motor and the shipped systems.

Not shipped inside the FMUs. All FMUs of one build share one staged copy of the shipped
packages (``sources.SHIPPED_PACKAGES``) and its ``BUILD_STAMP.json``; ``build_all`` also writes
the build manifest (``manifest.py``), which ``ensure_built`` checks.
"""

from __future__ import annotations

import json
import shutil
import sys
import tempfile
from collections.abc import Mapping
from pathlib import Path

from pythonfmu.builder import FmuBuilder

from cosim.fmi.slave import STAMP_FILE
from cosim.tools.launcher import install_launcher
from cosim.tools.manifest import (
    MANIFEST_FILE,
    combined_hash,
    file_hashes,
    fmu_inputs,
    shipped_inputs,
    stale_build,
    stale_fmus,
    write_manifest,
)
from cosim.tools.sources import FMU_SCRIPTS, SHIPPED_PACKAGES, BuildError, Sources
from cosim.tools.systems import write_paper_ssp, write_vendor_ssp
from cosim.tools.vendor_build import build_vendor_motor

#: The system ``ensure_built`` returns: the paper scenario.
PAPER_SYSTEM = "tvc_paper.ssp"


def stage_package(dest: Path, scripts: Mapping[str, Path], sources: Sources) -> Path:
    """Copy the shipped packages to ``dest/cosim`` and stamp them for the FMUs of ``scripts``.

    The stamp (``BUILD_STAMP.json``) holds the hash of the shipped set, each script module's build
    hash (shipped set, script and launcher source) and every input file's hash.
    """
    package = Path(dest) / "cosim"
    package.mkdir(parents=True)
    shutil.copy2(sources.package_dir / "__init__.py", package / "__init__.py")
    for name in SHIPPED_PACKAGES:
        shutil.copytree(sources.package_dir / name, package / name,
                        ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    inputs = {**shipped_inputs(sources), **file_hashes(sources, [*scripts.values(), sources.launcher_source])}
    stamp = {"package_hash": combined_hash(shipped_inputs(sources)),
             "build_hashes": {script.stem: combined_hash(fmu_inputs(sources, script)) for script in scripts.values()},
             "inputs": inputs}
    (package / STAMP_FILE).write_text(json.dumps(stamp, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    return package


def build_fmus(out_dir: str | Path, scripts: Mapping[str, str | Path] | None = None,
               sources: Sources | None = None) -> dict[str, Path]:
    """Build one FMU per script from a single staged, stamped copy of the shipped packages.

    Parameters
    ----------
    out_dir : path
        Directory that receives ``<name>.fmu`` (created if missing).
    scripts : mapping of str to path, optional
        FMU name -> pythonfmu script; default the three FMUs of ``sources``. Script file names must
        be unique: pythonfmu imports each one as a top-level module named after it.
    sources : Sources, optional
        Where the shipped packages and the FMU sources are (default: this installation's).

    Returns
    -------
    dict[str, pathlib.Path]
        FMU name -> built FMU file.
    """
    sources = sources or Sources()
    out_dir = Path(out_dir)
    paths = {name: Path(script) for name, script in scripts.items()} if scripts else \
        {name: sources.script(name) for name in FMU_SCRIPTS}
    stems = [path.stem for path in paths.values()]
    clashes = {stem for stem in stems if stems.count(stem) > 1} | ({"cosim", "pythonfmu"} & set(stems))
    if clashes:
        raise BuildError(f"FMU script module names must be unique and not shadow packages: {sorted(clashes)}")
    missing = [str(path) for path in paths.values() if not path.is_file()]
    if missing:
        raise BuildError(f"FMU scripts not found: {', '.join(missing)}")
    out_dir.mkdir(parents=True, exist_ok=True)
    built = {}
    saved_path = list(sys.path)
    with tempfile.TemporaryDirectory(prefix="tvc_stage_") as stage:
        package = stage_package(Path(stage), paths, sources)
        try:
            for name, script in paths.items():
                # pythonfmu imports the script by module name; drop a cached (possibly stale) copy
                sys.modules.pop(script.stem, None)
                built[name] = Path(FmuBuilder.build_FMU(
                    script, dest=out_dir / f"{name}.fmu", project_files=[package]))
                install_launcher(built[name], sources)
                sys.modules.pop(script.stem, None)
        finally:
            sys.path[:] = saved_path  # pythonfmu leaves the script folders on sys.path
    return built


def build_all(out_dir: str | Path, sources: Sources | None = None) -> dict[str, Path]:
    """Build the three FMUs and the C vendor motor, write the paper system ``tvc_paper.ssp`` and
    its vendor-motor variant ``tvc_vendor_motor.ssp`` next to them, then the build manifest.

    Returns
    -------
    dict[str, pathlib.Path]
        ``spacecraft``, ``gimbal_motor``, ``controller``, ``vendor_motor`` -> FMU file;
        ``tvc_paper``, ``tvc_vendor_motor`` -> SSP file; ``manifest`` -> manifest.json.
    """
    sources = sources or Sources()
    out_dir = Path(out_dir)
    (out_dir / MANIFEST_FILE).unlink(missing_ok=True)     # a build that stops half-way is not current
    built = build_fmus(out_dir, sources=sources)
    built["vendor_motor"] = build_vendor_motor(out_dir, source_dir=sources.vendor_dir)
    built["tvc_paper"] = write_paper_ssp(out_dir)
    built["tvc_vendor_motor"] = write_vendor_ssp(out_dir)
    built["manifest"] = write_manifest(out_dir, sources)
    return built


def ensure_fmus(out_dir: str | Path, sources: Sources | None = None) -> dict[str, Path]:
    """The three FMUs in ``out_dir``, built there first unless they are there and current
    (nothing else: no vendor motor, no systems)."""
    out_dir = Path(out_dir)
    paths = {name: out_dir / f"{name}.fmu" for name in FMU_SCRIPTS}
    if not all(path.is_file() for path in paths.values()) or stale_fmus(paths.values(), sources):
        build_fmus(out_dir, sources=sources)
    return paths


def ensure_built(out_dir: str | Path, sources: Sources | None = None) -> Path:
    """The paper system in ``out_dir``, built there first unless the build there is current."""
    out_dir = Path(out_dir)
    if stale_build(out_dir, sources):
        build_all(out_dir, sources)
    return out_dir / PAPER_SYSTEM
