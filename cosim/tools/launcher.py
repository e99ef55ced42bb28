"""Install our C launcher (``fmus/launcher/tvc_launcher.c``) as the binary of a pythonfmu FMU.

pythonfmu's binary needs libpython's symbols in the host process and, when it initializes Python
itself, finalizes it from a library destructor at exit (which crashes C hosts). The launcher
replaces it as ``binaries/linux64/<modelIdentifier>.so``, loads the original (moved beside it as
``<modelIdentifier>_pythonfmu.so``) and forwards every FMI call to it. It also brings libpython into
a C host, initializes Python once and never finalizes it, and answers FMI call-sequence violations
with fmi2Error (see ``docs/fmus/pythonfmu-notes.md``).

Two resource files feed it:

- ``resources/tvc_python.txt``: ``version <major.minor>`` and ``numpy <version>`` of the building
  interpreter (the FMU runs only with that Python minor version and at least that numpy),
  ``libpython <path>`` (its shared libpython, from sysconfig ``LIBDIR``/``INSTSONAME``),
  ``home <sys.base_prefix>`` and one ``path <dir>`` per site-packages folder it needs (numpy),
  used only with that libpython. The environment variable ``TVC_COSIM_LIBPYTHON`` names another
  libpython at run time (the search order is in ``docs/fmus/hosts.md``);
- ``resources/tvc_rules.txt``: ``<type> <valueReference> <causality> <variability>`` per variable
  of the modelDescription.xml, the rules of fmi2Set<Type>.

A self-contained FMU (``install_launcher(..., self_contained=True)``) also carries the building
interpreter in ``resources/python/`` (:func:`bundled_python`): libpython, the standard library it
needs, lib-dynload and numpy, so that a C host runs it on a machine without Python.

Only for linux64 hosts (Linux on x86_64): elsewhere :func:`install_launcher` leaves the FMU exactly
as pythonfmu built it. Not shipped inside the FMUs.
"""

from __future__ import annotations

import fnmatch
import os
import platform
import shutil
import site
import sys
import sysconfig
import zipfile
from collections.abc import Iterator
from pathlib import Path
from xml.etree import ElementTree

import fmpy

from cosim.tools.cache import CacheError, compile_library, publish
from cosim.tools.sources import BuildError, Sources

#: The environment variable that overrides the recorded libpython path (read by the launcher).
LIBPYTHON_VARIABLE = "TVC_COSIM_LIBPYTHON"
#: Resource files the launcher reads.
PYTHON_FILE = "tvc_python.txt"
RULES_FILE = "tvc_rules.txt"
#: The launcher's C source, carried in ``resources/`` of each FMU (it is part of the FMU's build hash).
LAUNCHER_COPY = "tvc_launcher.c"
#: pythonfmu's own binary keeps this suffix beside the launcher.
INNER_SUFFIX = "_pythonfmu.so"
PLATFORM = "linux64"
#: The standard FMI 2.0 headers the launcher includes (fmi2Functions.h and the two it includes), from fmpy.
FMI2_HEADERS = Path(fmpy.__file__).parent / "c-code"
CFLAGS = ("-std=c99", "-O2", "-fPIC", "-shared", "-fvisibility=hidden", "-Wall", "-Wextra", f"-I{FMI2_HEADERS}")
LIBS = ("-ldl", "-lm", "-pthread")
_TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration")
#: The folder of ``resources/`` that holds the interpreter of a self-contained FMU (the launcher's home for it).
BUNDLE = "python"
#: Parts of the standard library a self-contained FMU leaves out: tests, GUIs, tools, caches, the static library.
STDLIB_LEFT_OUT = ("site-packages", "test", "tests", "idle_test", "idlelib", "tkinter", "turtledemo", "ensurepip",
                   "lib2to3", "pydoc_data", "__pycache__", "config-*", "venv", "*.pyc", "*.exe", "_test*", "_xx*",
                   "xxlimited*", "_ctypes_test*", "_tkinter*", "turtle.py")
#: What a self-contained FMU takes of the building environment's site-packages.
BUNDLED_PACKAGES = ("numpy", "numpy.libs")


class LauncherError(BuildError):
    """The launcher could not be compiled or installed; carries the compiler output if it failed."""


def supported() -> bool:
    """True where the launcher is built: Linux on x86_64 (FMI's ``linux64``)."""
    return sys.platform.startswith("linux") and platform.machine().lower() in ("x86_64", "amd64")


def compile_launcher(source: Path) -> Path:
    """The launcher compiled from ``source`` (``tvc_launcher.c``) into the private cache
    (``cache.compile_library``); LauncherError if gcc is missing, fails (with its output) or hangs,
    or the cache cannot be used."""
    try:
        return compile_library(source, CFLAGS, LIBS)
    except CacheError as err:
        raise LauncherError(f"the FMU launcher: {err}") from None


def libpython_path() -> Path:
    """The shared libpython of this interpreter (sysconfig ``LIBDIR``/``INSTSONAME``), or the best guess."""
    libdir = Path(sysconfig.get_config_var("LIBDIR") or sys.base_prefix + "/lib")
    names = [n for n in (sysconfig.get_config_var("INSTSONAME"), sysconfig.get_config_var("LDLIBRARY")) if n]
    multiarch = sysconfig.get_config_var("MULTIARCH")
    candidates = [folder / name for name in names
                  for folder in (libdir, *([libdir / multiarch] if multiarch else []))]
    for candidate in candidates:
        if candidate.suffix != ".a" and candidate.is_file():
            return candidate
    return candidates[0] if candidates else libdir / f"libpython{sys.version_info[0]}.{sys.version_info[1]}.so"


def site_paths() -> list[str]:
    """The site-packages folders of this interpreter that an embedded one needs (numpy's first)."""
    import numpy  # only to find where the build's numpy lives

    paths = [str(Path(numpy.__file__).resolve().parents[1]), *site.getsitepackages()]
    if site.ENABLE_USER_SITE:
        paths.append(site.getusersitepackages())
    unique = []
    for path in paths:
        if Path(path).is_dir() and path not in unique:
            unique.append(path)
    return unique


def python_version() -> str:
    """``major.minor`` of this interpreter: the only Python version the FMUs it builds run with."""
    return f"{sys.version_info[0]}.{sys.version_info[1]}"


def python_config() -> str:
    """The text of ``resources/tvc_python.txt`` for this interpreter."""
    import numpy  # only its version: the least the FMU runs with

    lines = [f"# read by the FMU launcher in a process without Python; ${LIBPYTHON_VARIABLE} names another libpython",
             f"version {python_version()}", f"numpy {numpy.__version__}",
             f"libpython {libpython_path()}", f"home {sys.base_prefix}",
             *(f"path {path}" for path in site_paths())]
    return "\n".join(lines) + "\n"


def _files_under(folder: Path, left_out) -> Iterator[Path]:
    """Every file under ``folder``, skipping files and folders whose name matches a pattern of ``left_out``."""
    for path in sorted(folder.iterdir()):
        if any(fnmatch.fnmatch(path.name, pattern) for pattern in left_out):
            continue
        if path.is_dir():
            yield from _files_under(path, left_out)
        elif path.is_file():
            yield path


def bundled_python() -> dict[str, Path]:
    """What a self-contained FMU carries of this interpreter, FMU path -> file: under
    ``resources/python/lib/``, libpython, the standard library (without ``STDLIB_LEFT_OUT``: tests,
    GUIs, tools, caches), lib-dynload and, in its ``site-packages``, numpy and its libraries
    (``BUNDLED_PACKAGES``, without their tests). pythonfmu's package is in every FMU already.

    Raises
    ------
    LauncherError
        If this interpreter has no shared libpython (it cannot be embedded) or numpy is not a folder.
    """
    library = libpython_path()
    if not library.is_file():
        raise LauncherError(f"--self-contained: this Python ({sys.executable}) has no shared libpython "
                            f"({library}); use a Python built with --enable-shared")
    prefix = f"resources/{BUNDLE}/lib"
    version = python_version()
    files = {f"{prefix}/libpython{version}.so.1.0": library}
    stdlib = Path(sysconfig.get_paths()["stdlib"])
    for path in _files_under(stdlib, STDLIB_LEFT_OUT):
        files[f"{prefix}/python{version}/{path.relative_to(stdlib).as_posix()}"] = path
    site_packages = Path(site_paths()[0])       # numpy's
    for package in BUNDLED_PACKAGES:
        folder = site_packages / package
        if not folder.is_dir():
            raise LauncherError(f"--self-contained: {folder} is not a folder; install numpy as a wheel")
        for path in _files_under(folder, ("tests", "__pycache__", "*.pyc")):
            files[f"{prefix}/python{version}/site-packages/{path.relative_to(site_packages).as_posix()}"] = path
    return files


def variable_rules(model_description: bytes) -> str:
    """The text of ``resources/tvc_rules.txt``: ``type vr causality variability`` per variable."""
    root = ElementTree.fromstring(model_description)
    lines = ["# type valueReference causality variability (from modelDescription.xml)"]
    for var in root.iter("ScalarVariable"):
        kind = next((child.tag for child in var if child.tag in _TYPES), None)
        if kind is None:
            raise LauncherError(f"variable {var.get('name')!r} has no type element")
        lines.append(f"{kind} {int(var.get('valueReference'))} {var.get('causality', 'local')} "
                     f"{var.get('variability', 'continuous')}")
    return "\n".join(lines) + "\n"


def install_launcher(fmu: Path, sources: Sources | None = None, self_contained: bool = False) -> None:
    """Make the launcher the linux64 binary of the pythonfmu FMU ``fmu``, in place.

    The FMU is rewritten atomically (a new archive beside it, then renamed over it):
    ``binaries/linux64/<modelIdentifier>.so`` becomes the launcher, pythonfmu's binary is kept as
    ``<modelIdentifier>_pythonfmu.so`` (installing again only replaces the launcher), and
    ``resources/tvc_python.txt``, ``resources/tvc_rules.txt`` and a copy of the launcher's source
    ``resources/tvc_launcher.c`` are written; with ``self_contained``, also the interpreter
    (:func:`bundled_python`). On a platform other than linux64 the FMU is left as pythonfmu built it.

    Raises
    ------
    LauncherError
        If the launcher does not compile, the FMU has no linux64 binary, or (``self_contained``) this
        interpreter cannot be bundled.
    """
    if not supported():
        return
    fmu, sources = Path(fmu), sources or Sources()
    launcher = compile_launcher(sources.launcher_source).read_bytes()
    launcher_source = sources.launcher_source.read_bytes()
    with zipfile.ZipFile(fmu) as archive:
        entries = {info.filename: (info, archive.read(info)) for info in archive.infolist()}
    md = entries["modelDescription.xml"][1]
    cosim = ElementTree.fromstring(md).find("CoSimulation")
    if cosim is None:
        raise LauncherError(f"{fmu}: not a co-simulation FMU")
    identifier = cosim.get("modelIdentifier")
    binary, inner = f"binaries/{PLATFORM}/{identifier}.so", f"binaries/{PLATFORM}/{identifier}{INNER_SUFFIX}"
    if binary not in entries:
        raise LauncherError(f"{fmu}: has no {binary}")
    bundled = bundled_python() if self_contained else {}
    original = entries[inner][1] if inner in entries else entries[binary][1]
    replaced = {binary: launcher, inner: original,
                f"resources/{PYTHON_FILE}": python_config().encode(),
                f"resources/{RULES_FILE}": variable_rules(md).encode(),
                f"resources/{LAUNCHER_COPY}": launcher_source}

    def write(partial: Path) -> None:
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as out:
            for name, (info, data) in entries.items():
                if name not in replaced and not name.startswith(f"resources/{BUNDLE}/"):   # installed again
                    out.writestr(info, data)
            for name, data in replaced.items():
                info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
                info.compress_type = zipfile.ZIP_DEFLATED
                info.external_attr = (0o755 if name.endswith(".so") else 0o644) << 16
                out.writestr(info, data)
            for name, path in bundled.items():
                info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
                info.compress_type = zipfile.ZIP_DEFLATED
                info.external_attr = (0o755 if ".so" in path.name else 0o644) << 16
                with path.open("rb") as source, out.open(info, "w") as target:
                    shutil.copyfileobj(source, target, 1 << 20)
        os.chmod(partial, fmu.stat().st_mode & 0o777)

    publish(fmu, write)
