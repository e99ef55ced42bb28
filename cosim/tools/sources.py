"""Where the build finds what it builds from: the shipped packages and the FMU sources.

The shipped set is whole packages of ``cosim``: ``physics`` (the equations), ``catalog`` (the
motor and scenario data) and ``fmi`` (the FMU base class, units and parameter tables), plus
``cosim/__init__.py``. Every FMU carries a copy of exactly these; a test checks that they import
nothing else of the project.

The FMU sources (the pythonfmu wrapper scripts, their C launcher and the C vendor motor) live in the top-level
``fmus/`` folder of a checkout, the source of truth; a plain ``pip install`` carries a copy of
that folder as the package data ``cosim/_fmus``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from cosim.physics.errors import CosimError

#: The ``cosim`` package folder.
PACKAGE_DIR = Path(__file__).resolve().parents[1]
#: Subpackages of ``cosim`` shipped inside every FMU, whole.
SHIPPED_PACKAGES = ("physics", "catalog", "fmi")
#: FMU name -> pythonfmu wrapper script, relative to the FMU sources folder.
FMU_SCRIPTS = {
    "spacecraft": "spacecraft/spacecraft_fmu.py",
    "gimbal_motor": "gimbal_motor/gimbal_motor_fmu.py",
    "controller": "controller/controller_fmu.py",
}
#: The C vendor motor's source tree (modelDescription.xml and sources/), in the FMU sources folder.
VENDOR_MOTOR = "vendor_motor_c"
#: The C launcher installed as the linux64 binary of every pythonfmu FMU (``tools/launcher.py``).
LAUNCHER_SOURCE = "launcher/tvc_launcher.c"


class BuildError(CosimError, RuntimeError):
    """An FMU or system could not be built, or the sources to build it are missing."""


def default_fmu_dir() -> Path:
    """The FMU sources: ``cosim/_fmus`` of an installed package, else ``fmus/`` of the checkout."""
    for candidate in (PACKAGE_DIR / "_fmus", PACKAGE_DIR.parent / "fmus"):
        if (candidate / VENDOR_MOTOR).is_dir():
            return candidate
    raise BuildError(f"FMU sources not found: neither {PACKAGE_DIR / '_fmus'} (installed package) "
                     f"nor {PACKAGE_DIR.parent / 'fmus'} (source checkout) holds {VENDOR_MOTOR}/")


@dataclass(frozen=True)
class Sources:
    """The folders a build reads: the ``cosim`` package and the FMU sources."""

    package_dir: Path = PACKAGE_DIR
    fmu_dir: Path = field(default_factory=default_fmu_dir)

    def shipped_files(self) -> list[Path]:
        """Every file of the shipped set, sorted (no caches)."""
        files = [self.package_dir / "__init__.py"]
        for package in SHIPPED_PACKAGES:
            files += [path for path in (self.package_dir / package).rglob("*")
                      if path.is_file() and "__pycache__" not in path.parts]
        return sorted(files)

    def script(self, name: str) -> Path:
        """The wrapper script of FMU ``name`` (a key of FMU_SCRIPTS)."""
        return self.fmu_dir / FMU_SCRIPTS[name]

    @property
    def vendor_dir(self) -> Path:
        """The C vendor motor's source tree."""
        return self.fmu_dir / VENDOR_MOTOR

    @property
    def launcher_source(self) -> Path:
        """The C source of the launcher of the pythonfmu FMUs."""
        return self.fmu_dir / LAUNCHER_SOURCE

    def label(self, path: Path) -> str:
        """A file's name in stamps and messages: ``cosim/...`` or ``fmus/...`` (POSIX)."""
        path = Path(path)
        for root, prefix in ((self.fmu_dir, "fmus"), (self.package_dir, "cosim")):   # _fmus lies in cosim/
            if path.is_relative_to(root):
                return f"{prefix}/{path.relative_to(root).as_posix()}"
        return path.name
