"""Build the tvc-cosim FMUs with pythonfmu, the C vendor motor and the shipped systems.

Not shipped inside the FMUs. Each FMU carries its own copy of the shipped packages
(``sources.SHIPPED_PACKAGES``) under a name of its own, with its ``BUILD_STAMP.json``;
``build_all`` also writes the build manifest (``manifest.py``), which ``ensure_built`` checks.

Every artifact is written under a temporary name in the build folder and renamed (a reader sees a
whole file or none), and builders of one folder take turns (``build_lock``): a second process
waits, then finds the build current.
"""

from __future__ import annotations

import ast
import contextlib
import html
import json
import os
import platform
import re
import shutil
import sys
import tempfile
from collections.abc import Iterator, Mapping
from pathlib import Path

import numpy
import pythonfmu
from pythonfmu.builder import FmuBuilder

from cosim.fmi.slave import STAMP_FILE
from cosim.tools.cache import file_lock
from cosim.tools.launcher import (
    BUNDLE,
    LIBPYTHON_VARIABLE,
    compile_launcher,
    install_launcher,
    python_version,
    supported,
)
from cosim.tools.manifest import (
    MANIFEST_FILE,
    build_stamp,
    combined_hash,
    fmu_inputs,
    stale_build,
    stale_fmus,
    write_manifest,
)
from cosim.tools.sources import FMU_SCRIPTS, SHIPPED_PACKAGES, BuildError, Sources
from cosim.tools.systems import write_paper_ssp, write_vendor_ssp
from cosim.tools.vendor_build import build_vendor_motor

#: The system ``ensure_built`` returns: the paper scenario.
PAPER_SYSTEM = "tvc_paper.ssp"
#: The lock file in a build folder (``build_lock``).
LOCK_FILE = ".build.lock"


#: An import of the project's top-level package (the start of the line; rewritten when staging).
_PROJECT_IMPORT = re.compile(r"^(\s*)(from|import)\s+cosim(?=[.\s]|$)", re.MULTILINE)


def own_names(script: Path, sources: Sources) -> tuple[str, str, str]:
    """(build hash, package name, script module name) of the FMU built from ``script``.

    The names carry the build hash, so no two FMUs of different code share a module in one
    interpreter, and none shares one with the host's ``cosim``.
    """
    build_hash = combined_hash(fmu_inputs(sources, script))
    return build_hash, f"cosim_{build_hash[:12]}", f"{script.stem}_{build_hash[:12]}"


def rename_project_imports(source: str, package: str) -> str:
    """Python ``source`` with its imports of ``cosim`` made imports of ``package``."""
    return _PROJECT_IMPORT.sub(rf"\1\2 {package}", source)


def stage_fmu(stage: Path, script: Path, sources: Sources) -> tuple[Path, Path]:
    """Stage the FMU of ``script`` in ``stage`` under names of its own (``own_names``): the shipped
    packages as one package, the script beside it, their imports renamed, and the build stamp
    (``BUILD_STAMP.json``: build hash, script, input hashes) in the package.

    Returns the staged script and package folder.
    """
    build_hash, package_name, module = own_names(script, sources)
    package = Path(stage) / package_name
    package.mkdir(parents=True)
    shutil.copy2(sources.package_dir / "__init__.py", package / "__init__.py")
    for name in SHIPPED_PACKAGES:
        shutil.copytree(sources.package_dir / name, package / name,
                        ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    for path in package.rglob("*.py"):
        path.write_text(rename_project_imports(path.read_text(encoding="utf-8"), package_name), encoding="utf-8")
    staged_script = Path(stage) / f"{module}.py"
    staged_script.write_text(rename_project_imports(script.read_text(encoding="utf-8"), package_name),
                             encoding="utf-8")
    stamp = {"build_hash": build_hash, "script": sources.label(script), "inputs": fmu_inputs(sources, script)}
    (package / STAMP_FILE).write_text(json.dumps(stamp, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    return staged_script, package


#: The plain-text host requirements in each FMU's ``documentation/`` folder.
REQUIREMENTS_FILE = "host_requirements.txt"


def host_requirements(self_contained: bool) -> str:
    """The text of ``documentation/host_requirements.txt``: the Python and numpy the FMU needs, where
    it looks for them in a C host, and how to point it at another interpreter (docs/fmus/hosts.md)."""
    python = python_version()
    carried = (f"This FMU carries its own CPython {python} and numpy {numpy.__version__} in resources/{BUNDLE}/: "
               f"a C host on Linux x86_64 needs nothing else installed.\n" if self_contained else
               "This FMU carries no interpreter (build it with tvc-cosim build --self-contained for that).\n")
    return (f"Python: CPython {python} (built with {platform.python_version()}); numpy >= {numpy.__version__}.\n"
            f"{carried}"
            f"Python hosts (fmpy, libcosimpy, ...) run it in their own interpreter: CPython 3.11 or newer "
            f"(3.10 with tomli) with the GIL (3.12 and 3.13 tested), which must import numpy.\n"
            f"C hosts (linux64): the FMU loads the first Python {python} of\n"
            f"  1. ${LIBPYTHON_VARIABLE} (the path of a libpython{python}.so; the only one tried when set),\n"
            f"  2. resources/{BUNDLE}/ (self-contained builds),\n"
            f"  3. the libpython recorded at build time, with its site-packages, if both still exist,\n"
            f"  4. the python3 found on PATH, with its own site-packages;\n"
            f"then checks that it imports numpy >= {numpy.__version__}. Otherwise fmi2Instantiate logs one fmi2Fatal "
            f"message naming what it looked for and returns NULL.\n")


def write_documentation(folder: Path, script: Path, build_hash: str, self_contained: bool = False) -> Path:
    """``folder/index.html``: what the FMU of ``script`` is and what it needs from its host; beside it
    ``host_requirements.txt`` (:func:`host_requirements`)."""
    summary = ast.get_docstring(ast.parse(script.read_text(encoding="utf-8"))) or script.stem
    python = python_version()
    rows = [("Python", f"C hosts: CPython {python} (built with {platform.python_version()}); Python hosts: "
                       "CPython 3.11 or newer with the GIL (3.10 with tomli)"),
            ("packages", f"numpy (built with {numpy.__version__}); the FMU carries its own copy of pythonfmu "
                         f"{pythonfmu.__version__} and of the tvc-cosim code it runs"),
            ("Python hosts", "fmpy, libcosimpy and other Python processes run it in their own interpreter "
                             "(CPython 3.11 or newer with the GIL, 3.10 with tomli), which must import numpy"),
            ("needsExecutionTool", "false: the code runs inside the host process, in an embedded interpreter; "
                                   "the interpreter is a runtime dependency like a shared library"),
            ("build hash", build_hash)]
    table = "\n".join(f"<tr><th>{html.escape(k)}</th><td>{html.escape(v)}</td></tr>" for k, v in rows)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / REQUIREMENTS_FILE).write_text(host_requirements(self_contained), encoding="utf-8")
    page = folder / "index.html"
    page.write_text(f"<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>{html.escape(script.stem)}</title>"
                    f"</head><body>\n<h1>{html.escape(script.stem)}</h1>\n<pre>{html.escape(summary)}</pre>\n"
                    f"<h2>Host requirements</h2>\n<table>\n{table}\n</table>\n</body></html>\n", encoding="utf-8")
    return page


def build_fmus(out_dir: str | Path, scripts: Mapping[str, str | Path] | None = None,
               sources: Sources | None = None, self_contained: bool = False) -> dict[str, Path]:
    """Build one FMU per pythonfmu script, each with its own renamed copy of the shipped packages,
    under the folder's build lock; each FMU is built in a staging folder inside ``out_dir`` (removed
    afterwards, also on failure) and renamed into place.

    Parameters
    ----------
    out_dir : path
        Directory that receives ``<name>.fmu`` (created if missing).
    scripts : mapping of str to path, optional
        FMU name -> pythonfmu script; default the three FMUs of ``sources``.
    sources : Sources, optional
        Where the shipped packages and the FMU sources are (default: this installation's).
    self_contained : bool
        Each FMU also carries this interpreter and numpy (``launcher.bundled_python``), for C hosts
        without Python (linux64 only).

    Returns
    -------
    dict[str, pathlib.Path]
        FMU name -> built FMU file.
    """
    sources = sources or Sources()
    out_dir = Path(out_dir)
    paths = {name: Path(script) for name, script in scripts.items()} if scripts else \
        {name: sources.script(name) for name in FMU_SCRIPTS}
    missing = [str(path) for path in paths.values() if not path.is_file()]
    if missing:
        raise BuildError(f"FMU scripts not found: {', '.join(missing)}")
    if supported():
        compile_launcher(sources.launcher_source)     # a compiler or cache problem stops the build before any FMU
    built = {}
    saved_path = list(sys.path)
    with build_lock(out_dir), tempfile.TemporaryDirectory(prefix=".tvc-build-", dir=out_dir) as staging:
        try:
            for name, script in paths.items():
                built[name] = _build_fmu(name, script, sources, Path(staging), out_dir, self_contained)
        finally:
            sys.path[:] = saved_path  # pythonfmu leaves the script folders on sys.path
    return built


def _build_fmu(name: str, script: Path, sources: Sources, staging: Path, out_dir: Path,
               self_contained: bool) -> Path:
    """Build the FMU ``name`` from ``script`` in ``staging``, then rename it to ``out_dir/<name>.fmu``."""
    with tempfile.TemporaryDirectory(prefix=f"tvc_stage_{name}_") as stage:
        staged_script, package = stage_fmu(Path(stage), script, sources)
        documentation = write_documentation(Path(stage) / "documentation", script,
                                            combined_hash(fmu_inputs(sources, script)), self_contained).parent
        try:
            fmu = Path(FmuBuilder.build_FMU(staged_script, dest=staging / f"{name}.fmu", project_files=[package],
                                            documentation_folder=documentation))
            install_launcher(fmu, sources, self_contained)
        finally:    # pythonfmu imported the staged code to describe it: forget it again
            for module in [m for m in sys.modules if m == staged_script.stem or m.split(".")[0] == package.name]:
                del sys.modules[module]
    target = out_dir / f"{name}.fmu"
    os.replace(fmu, target)
    return target


@contextlib.contextmanager
def build_lock(out_dir: Path) -> Iterator[None]:
    """Hold the build lock of the folder ``out_dir`` (created if missing): ``flock`` on its
    ``.build.lock``, so that a second process building the same folder waits for the first. A folder
    this user cannot write is not locked (nothing can be built there)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    if not os.access(out_dir, os.W_OK):
        yield
        return
    with file_lock(out_dir / LOCK_FILE):
        yield


def build_all(out_dir: str | Path, sources: Sources | None = None, self_contained: bool = False) -> dict[str, Path]:
    """Build the three FMUs (``self_contained``: see ``build_fmus``) and the C vendor motor, write the
    paper system ``tvc_paper.ssp`` and its vendor-motor variant ``tvc_vendor_motor.ssp`` next to
    them, then the build manifest.

    Returns
    -------
    dict[str, pathlib.Path]
        ``spacecraft``, ``gimbal_motor``, ``controller``, ``vendor_motor`` -> FMU file;
        ``tvc_paper``, ``tvc_vendor_motor`` -> SSP file; ``manifest`` -> manifest.json.
    """
    sources = sources or Sources()
    out_dir = Path(out_dir)
    with build_lock(out_dir):
        (out_dir / MANIFEST_FILE).unlink(missing_ok=True)     # a build that stops half-way is not current
        built = build_fmus(out_dir, sources=sources, self_contained=self_contained)
        built["vendor_motor"] = build_vendor_motor(out_dir, source_dir=sources.vendor_dir)
        built["tvc_paper"] = write_paper_ssp(out_dir)
        built["tvc_vendor_motor"] = write_vendor_ssp(out_dir)
        built["manifest"] = write_manifest(out_dir, sources)
    return built


def ensure_fmus(out_dir: str | Path, sources: Sources | None = None) -> dict[str, Path]:
    """The three FMUs in ``out_dir``, built there first unless they are there and current
    (nothing else: no vendor motor, no systems). Checked and built under the folder's build lock."""
    out_dir = Path(out_dir)
    paths = {name: out_dir / f"{name}.fmu" for name in FMU_SCRIPTS}
    with build_lock(out_dir):
        if (not all(path.is_file() and build_stamp(path) for path in paths.values())   # an FMU of ours, stamped
                or stale_fmus(paths.values(), sources)):
            build_fmus(out_dir, sources=sources)
    return paths


def ensure_built(out_dir: str | Path, sources: Sources | None = None) -> Path:
    """The paper system in ``out_dir``, built there first unless the build there is current
    (checked under the folder's build lock: a second process waits, then finds the build current)."""
    out_dir = Path(out_dir)
    with build_lock(out_dir):
        if stale_build(out_dir, sources):
            build_all(out_dir, sources)
    return out_dir / PAPER_SYSTEM
