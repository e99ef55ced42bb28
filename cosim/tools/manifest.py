"""The build manifest: a hash of every file that defines each built artifact, to detect stale builds.

What defines each artifact:

- a pythonfmu FMU: the shipped packages (``sources.SHIPPED_PACKAGES``), its wrapper script and the C
  launcher that becomes its binary (``fmus/launcher/tvc_launcher.c``);
- the C vendor motor: its modelDescription.xml and C sources;
- a system (``.ssp``): what defines its FMUs, plus the code that writes it
  (``cosim/tools/systems.py`` and the ``cosim/master`` package, the SSD writer).

``build_all`` writes ``manifest.json`` (artifact -> file -> sha256) beside what it built, and each
pythonfmu FMU carries the hashes of its own inputs in ``resources/<its package>/BUILD_STAMP.json``,
so a single FMU (inside an SSP, say) is checked without the manifest. A check lists every file that
changed, appeared or disappeared since the build.
"""

from __future__ import annotations

import hashlib
import json
import zipfile
from collections.abc import Iterable
from pathlib import Path
from xml.etree import ElementTree

from cosim.fmi.slave import STAMP_FILE
from cosim.tools.cache import publish
from cosim.tools.sources import FMU_SCRIPTS, Sources

MANIFEST_FILE = "manifest.json"
VENDOR_FMU = "vendor_motor.fmu"
#: System file -> the FMUs it holds (names of FMU_SCRIPTS, or "vendor_motor").
SYSTEMS = {"tvc_paper.ssp": ("spacecraft", "gimbal_motor", "controller"),
           "tvc_vendor_motor.ssp": ("spacecraft", "gimbal_motor", "controller", "vendor_motor")}
# Text files are hashed with LF line endings, so that a CRLF checkout gives the same hash.
_TEXT_SUFFIXES = {".py", ".json", ".csv", ".txt", ".toml", ".xml", ".c", ".h", ".md"}


def content_hash(data: bytes, name: str) -> str:
    """sha256 of a file's bytes (text files with LF line endings)."""
    if Path(name).suffix in _TEXT_SUFFIXES:
        data = data.replace(b"\r\n", b"\n")
    return hashlib.sha256(data).hexdigest()


def file_hashes(sources: Sources, paths: Iterable[Path]) -> dict[str, str]:
    """Label (``cosim/...``, ``fmus/...``) -> content hash of each file."""
    return {sources.label(path): content_hash(Path(path).read_bytes(), str(path)) for path in paths}


def combined_hash(inputs: dict[str, str]) -> str:
    """One sha256 over labelled file hashes, independent of their order."""
    digest = hashlib.sha256()
    for label in sorted(inputs):
        digest.update(f"{label}\0{inputs[label]}\n".encode())
    return digest.hexdigest()


def shipped_inputs(sources: Sources) -> dict[str, str]:
    """The hashes of the shipped set."""
    return file_hashes(sources, sources.shipped_files())


def fmu_inputs(sources: Sources, script: Path) -> dict[str, str]:
    """What defines a pythonfmu FMU: the shipped set, its wrapper ``script`` and the launcher source."""
    return {**shipped_inputs(sources), **file_hashes(sources, [script, sources.launcher_source])}


def vendor_inputs(sources: Sources) -> dict[str, str]:
    """What defines the C vendor motor: modelDescription.xml and its C sources."""
    vendor = sources.vendor_dir
    return file_hashes(sources, [vendor / "modelDescription.xml",
                                 *sorted(p for p in (vendor / "sources").iterdir() if p.suffix in (".c", ".h"))])


def system_inputs(sources: Sources, fmus: Iterable[str]) -> dict[str, str]:
    """What defines a system file: its FMUs' inputs, ``tools/systems.py`` and the master package."""
    inputs = file_hashes(sources, [sources.package_dir / "tools" / "systems.py",
                                   *sorted((sources.package_dir / "master").glob("*.py"))])
    for name in fmus:
        inputs.update(vendor_inputs(sources) if name == "vendor_motor" else fmu_inputs(sources, sources.script(name)))
    return inputs


def build_inputs(sources: Sources) -> dict[str, dict[str, str]]:
    """Artifact file name -> its inputs, for everything ``build_all`` writes."""
    artifacts = {f"{name}.fmu": fmu_inputs(sources, sources.script(name)) for name in FMU_SCRIPTS}
    artifacts[VENDOR_FMU] = vendor_inputs(sources)
    artifacts.update({system: system_inputs(sources, fmus) for system, fmus in SYSTEMS.items()})
    return artifacts


def write_manifest(out_dir: Path, sources: Sources) -> Path:
    """Write ``out_dir/manifest.json`` (under a temporary name, then renamed): each artifact's combined
    hash and input hashes."""
    manifest = {name: {"hash": combined_hash(inputs), "inputs": inputs}
                for name, inputs in build_inputs(sources).items()}
    text = json.dumps(manifest, indent=1, sort_keys=True) + "\n"
    return publish(Path(out_dir) / MANIFEST_FILE, lambda partial: partial.write_text(text, encoding="utf-8"))


def changes(built: dict[str, str], current: dict[str, str]) -> list[str]:
    """What differs between the input hashes of a build and those of the sources now."""
    return ([f"{label} changed" for label in sorted(built.keys() & current.keys()) if built[label] != current[label]]
            + [f"{label} is new" for label in sorted(current.keys() - built.keys())]
            + [f"{label} was removed" for label in sorted(built.keys() - current.keys())])


def stale_build(out_dir: str | Path, sources: Sources | None = None) -> list[str]:
    """Every reason the build in ``out_dir`` is not that of the sources now; empty if current."""
    out_dir, sources = Path(out_dir), sources or Sources()
    manifest_path = out_dir / MANIFEST_FILE
    try:
        manifest = json.loads(manifest_path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return [f"{manifest_path}: no build manifest"]
    problems = []
    for name, inputs in build_inputs(sources).items():
        if not (out_dir / name).is_file():
            problems.append(f"{out_dir / name}: missing")
        elif name not in manifest:
            problems.append(f"{out_dir / name}: not in {MANIFEST_FILE}")
        elif manifest[name]["hash"] != combined_hash(inputs):
            what = changes(manifest[name]["inputs"], inputs)
            problems.append(f"{out_dir / name}: stale, since it was built " + ", ".join(what))
    return problems


def stale_system(system_path: str | Path, fmu_paths: Iterable[str | Path],
                 sources: Sources | None = None) -> list[str]:
    """Every reason a system and its FMUs are not what the sources now build: the FMUs'
    (``stale_fmus``), and the system file's own if a build manifest beside it lists it."""
    system_path, sources = Path(system_path), sources or Sources()
    problems = stale_fmus(fmu_paths, sources)
    if system_path.name in SYSTEMS and (system_path.parent / MANIFEST_FILE).is_file():
        problems += [p for p in stale_build(system_path.parent, sources) if p.startswith(str(system_path))]
    return problems


def stale_fmus(fmu_paths: Iterable[str | Path], sources: Sources | None = None) -> list[str]:
    """Every reason the FMUs are not those the sources now build; empty if current.

    Our pythonfmu FMUs are checked by the input hashes their build stamp carries, the C vendor
    motor by the sources inside it; FMUs of other origin are not checked.
    """
    sources = sources or Sources()
    scripts = {sources.label(sources.script(name)): name for name in FMU_SCRIPTS}
    problems = []
    for path in map(Path, fmu_paths):
        try:
            with zipfile.ZipFile(path) as archive:
                names = archive.namelist()
                stamp = _stamp_of(archive)
                if stamp is not None:
                    if stamp.get("script") not in scripts:
                        continue
                    built = stamp["inputs"]
                    current = fmu_inputs(sources, sources.script(scripts[stamp["script"]]))
                elif _is_our_vendor_motor(archive, sources):
                    built = {sources.label(sources.vendor_dir / name): content_hash(archive.read(name), name)
                             for name in names if name == "modelDescription.xml" or name.startswith("sources/")}
                    current = vendor_inputs(sources)
                else:
                    continue
        except (OSError, zipfile.BadZipFile, ValueError, KeyError) as err:
            problems.append(f"{path}: cannot read its build stamp: {err}")
            continue
        what = changes(built, current)
        if what:
            problems.append(f"{path}: stale, since it was built " + ", ".join(what))
    return problems


def _stamp_of(archive: zipfile.ZipFile) -> dict | None:
    """The build stamp of a pythonfmu FMU of ours (``resources/<package>/BUILD_STAMP.json``), if any."""
    stamps = [n for n in archive.namelist()
              if n.startswith("resources/") and n.endswith(f"/{STAMP_FILE}") and n.count("/") == 2]
    return json.loads(archive.read(stamps[0])) if stamps else None


def build_stamp(fmu_path: str | Path) -> dict | None:
    """The build stamp of the FMU file ``fmu_path``; None for an FMU built otherwise (or unreadable)."""
    try:
        with zipfile.ZipFile(fmu_path) as archive:
            return _stamp_of(archive)
    except (OSError, zipfile.BadZipFile, ValueError):
        return None


def _is_our_vendor_motor(archive: zipfile.ZipFile, sources: Sources) -> bool:
    """True for an FMU whose modelIdentifier is that of the C vendor motor in the sources."""
    ours = ElementTree.parse(sources.vendor_dir / "modelDescription.xml").getroot().find("CoSimulation")
    theirs = ElementTree.fromstring(archive.read("modelDescription.xml")).find("CoSimulation")
    return theirs is not None and theirs.get("modelIdentifier") == ours.get("modelIdentifier")
