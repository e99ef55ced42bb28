"""Build the C gearmotor FMU ``vendor_motor.fmu`` from the sources in ``fmus/vendor_motor_c``.

The FMU is a source FMU (modelDescription.xml + sources/) plus a platform binary compiled here
with the C compiler against the FMI 2.0 headers that fmpy ships (``fmpy/c-code``). It needs only
Python, fmpy and a C compiler (gcc, or ``$CC``); no pythonfmu, no cmake. fmpy's own CMake route
(:func:`fmpy.build.build_platform_binary`) is available as ``method="cmake"`` where cmake is
installed. See docs/fmus/vendor_motor_c.md.

Usage: :func:`build_vendor_motor` (``tvc-cosim build`` builds it with the other FMUs).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path
from xml.etree import ElementTree

from cosim.tools.cache import CacheError, publish, run_compiler
from cosim.tools.sources import BuildError, Sources

#: Name of the FMU file written by :func:`build_vendor_motor`.
FMU_NAME = "vendor_motor.fmu"

#: Compiler flags of the gcc route (warnings on; -Werror is left to the tests, see ``strict``).
CFLAGS = ("-std=c99", "-O2", "-fPIC", "-shared", "-fvisibility=hidden",
          "-Wall", "-Wextra", "-Wpedantic")
_GUID_DEFINE = re.compile(r'#define\s+VM_GUID\s+"([^"]+)"')


class VendorBuildError(BuildError):
    """The vendor FMU could not be built; the message says why (compiler output included)."""


def fmi2_include_dir() -> Path:
    """Directory holding fmpy's FMI 2.0 headers (fmi2Functions.h and friends)."""
    import fmpy

    include = Path(fmpy.__file__).parent / "c-code"
    if not (include / "fmi2Functions.h").is_file():
        raise VendorBuildError(f"fmpy at {include.parent} ships no FMI 2.0 headers (c-code/fmi2Functions.h)")
    return include


def read_identity(source_dir: str | Path | None = None) -> tuple[str, str, list[str]]:
    """Return (modelIdentifier, guid, source files) of the CoSimulation interface in the XML of
    ``source_dir`` (default: the vendor motor of this installation's FMU sources).

    Raises VendorBuildError if the C sources define a different GUID than the XML.
    """
    source_dir = Path(source_dir or Sources().vendor_dir)
    root = ElementTree.parse(source_dir / "modelDescription.xml").getroot()
    cosim = root.find("CoSimulation")
    if cosim is None:
        raise VendorBuildError("modelDescription.xml has no CoSimulation element")
    identifier, guid = cosim.get("modelIdentifier"), root.get("guid")
    sources = [f.get("name") for f in cosim.findall("SourceFiles/File")]
    if not identifier or not guid or not sources:
        raise VendorBuildError("modelDescription.xml lacks modelIdentifier, guid or SourceFiles")
    defined = set()
    for path in sorted((source_dir / "sources").glob("*.c")):
        defined.update(_GUID_DEFINE.findall(path.read_text(encoding="utf-8")))
    if defined != {guid}:
        raise VendorBuildError(f"GUID mismatch: modelDescription.xml has {guid}, the C sources define "
                               f"{sorted(defined) or 'none'}")
    return identifier, guid, sources


def _binary_dir() -> tuple[str, str]:
    """FMI 2.0 binaries folder and shared-library suffix of this platform."""
    import fmpy

    suffix = {"linux64": ".so", "darwin64": ".dylib", "win64": ".dll", "win32": ".dll"}.get(fmpy.platform)
    if suffix is None:
        raise VendorBuildError(f"unsupported platform {fmpy.platform!r}")
    return fmpy.platform, suffix


def compile_binary(source_dir: Path, output: Path, cc: str | None = None,
                   strict: bool = False, timeout: float = 120.0) -> str:
    """Compile ``source_dir/sources`` into the shared library ``output`` with gcc (or ``$CC``),
    which gets ``timeout`` seconds.

    Returns the compiler's diagnostics (empty when clean). ``strict`` adds ``-Werror``.
    """
    _, sources = read_identity(source_dir)[1:]
    cc = cc or os.environ.get("CC") or "gcc"
    if shutil.which(cc) is None:
        raise VendorBuildError(f"C compiler {cc!r} not found (install gcc or set CC)")
    output = Path(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    src = Path(source_dir) / "sources"
    command = [cc, *CFLAGS, *(["-Werror"] if strict else []), f"-I{src}", f"-I{fmi2_include_dir()}",
               *[str(src / name) for name in sources], "-o", str(output), "-lm"]
    try:
        result = run_compiler(command, timeout)
    except CacheError as err:
        raise VendorBuildError(str(err)) from None
    if result.returncode != 0:
        raise VendorBuildError(f"compilation failed ({' '.join(command)}):\n{result.stderr}")
    return (result.stdout + result.stderr).strip()


def _stage(source_dir: Path, stage: Path) -> None:
    shutil.copy2(source_dir / "modelDescription.xml", stage / "modelDescription.xml")
    (stage / "sources").mkdir()
    for path in sorted((source_dir / "sources").iterdir()):
        if path.suffix in (".c", ".h"):
            shutil.copy2(path, stage / "sources" / path.name)


def _zip(stage: Path, fmu: Path) -> None:
    """Zip ``stage`` into ``fmu`` (under a temporary name, then renamed)."""
    def write(partial: Path) -> None:
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as archive:
            for path in sorted(p for p in stage.rglob("*") if p.is_file()):
                archive.write(path, path.relative_to(stage).as_posix())

    publish(fmu, write)


def build_vendor_motor(out_dir: str | Path, method: str = "gcc", cc: str | None = None,
                       source_dir: str | Path | None = None, fmu_name: str = FMU_NAME) -> Path:
    """Build ``out_dir/<fmu_name>`` (sources + binary for this platform) and return its path.

    Parameters
    ----------
    out_dir : path
        Output folder, created if needed.
    method : {"gcc", "cmake"}
        ``"gcc"``: one direct compiler call (:func:`compile_binary`), Linux/macOS.
        ``"cmake"``: fmpy's ``build_platform_binary`` (needs cmake and a toolchain it finds).
    cc : str, optional
        C compiler for the gcc route (default ``$CC`` or ``gcc``).
    source_dir : path, optional
        The vendor motor's source tree (default: that of this installation's FMU sources), or a
        variant of it (another modelDescription.xml and start values, with its own GUID).
    fmu_name : str
        File name of the FMU (default ``vendor_motor.fmu``).
    """
    source_dir, out_dir = Path(source_dir or Sources().vendor_dir), Path(out_dir)
    identifier, _, _ = read_identity(source_dir)
    platform, suffix = _binary_dir()
    out_dir.mkdir(parents=True, exist_ok=True)
    fmu = out_dir / fmu_name
    with tempfile.TemporaryDirectory(prefix="vendor_motor_") as tmp:
        stage = Path(tmp) / "fmu"
        stage.mkdir()
        _stage(source_dir, stage)
        if method == "gcc":
            compile_binary(stage, stage / "binaries" / platform / f"{identifier}{suffix}", cc=cc)
        elif method == "cmake":
            _cmake_binary(stage, Path(tmp) / "build")
        else:
            raise ValueError(f"method must be 'gcc' or 'cmake', not {method!r}")
        binary = stage / "binaries" / platform / f"{identifier}{suffix}"
        if not binary.is_file():
            raise VendorBuildError(f"the build produced no {binary.relative_to(stage)}")
        _zip(stage, fmu)
    return fmu


def _cmake_binary(stage: Path, build_dir: Path) -> None:
    """fmpy's CMake route (its CMakeLists adds fmpy/c-code to the include path; it does not link
    libm, so that is added here)."""
    from fmpy.build import build_platform_binary

    if shutil.which("cmake") is None:
        raise VendorBuildError("cmake not found: use method='gcc'")
    build_dir.mkdir()
    options = {} if sys.platform == "win32" else {"CMAKE_C_STANDARD_LIBRARIES:STRING": "-lm"}
    try:
        build_platform_binary(stage, build_dir=build_dir, cmake_options=options)
    except (subprocess.CalledProcessError, OSError) as err:
        raise VendorBuildError(f"fmpy/cmake build failed: {err}") from err
