"""Test FMUs made from the C vendor motor's sources with a few edits (not shipped).

``vendor_motor_l0.fmu`` is the zero-inductance variant of issue 18: L_a = 0 (the start value in
its modelDescription and the default in its C sources), so the armature current and the torque
T_out follow the voltage input u_cmd directly (direct feed-through). Its modelDescription is
otherwise the shipped one, as a careless vendor would leave it: T_out declares a dependency on
w_out only (and i_a, T_m on no input). It has its own GUID and model name.
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

from cosim.master.system import System
from cosim.tools.sources import Sources
from cosim.tools.systems import vendor_motor_system
from cosim.tools.vendor_build import build_vendor_motor

#: File name of the zero-inductance variant.
ZERO_INDUCTANCE_FMU = "vendor_motor_l0.fmu"
ZERO_INDUCTANCE_GUID = "{3f1d6c2a-9b7e-4e15-8a40-0d2c5e7b9a61}"
SHIPPED_GUID = "{8c5b7e9e-2f43-4f0b-9d6e-6a1c3b7d0e52}"

#: (file under the source tree, text, replacement): each text must occur exactly once.
ZERO_INDUCTANCE_EDITS = (
    ("modelDescription.xml", f'guid="{SHIPPED_GUID}"', f'guid="{ZERO_INDUCTANCE_GUID}"'),
    ("modelDescription.xml", 'modelName="VendorMotor"', 'modelName="VendorMotorL0"'),
    ("modelDescription.xml", '<Real unit="H" start="0.0001"/>', '<Real unit="H" start="0"/>'),
    ("sources/vendor_motor_fmi2.c", f'#define VM_GUID "{SHIPPED_GUID}"', f'#define VM_GUID "{ZERO_INDUCTANCE_GUID}"'),
    ("sources/vendor_motor_model.c", "p->L_a    = 1.0e-4;", "p->L_a    = 0.0;"),
)


def edited_sources(target: Path, edits: tuple[tuple[str, str, str], ...]) -> Path:
    """Copy the shipped vendor motor sources to ``target`` and apply ``edits``; return ``target``."""
    shutil.copytree(Sources().vendor_dir, target)
    for name, old, new in edits:
        path = target / name
        text = path.read_text(encoding="utf-8")
        if text.count(old) != 1:
            raise ValueError(f"{name} of the vendor motor has {text.count(old)} occurrences of {old!r}, not 1")
        path.write_text(text.replace(old, new), encoding="utf-8")
    return target


def build_zero_inductance_motor(out_dir: str | Path) -> Path:
    """Build ``out_dir/vendor_motor_l0.fmu`` and return its path."""
    with tempfile.TemporaryDirectory(prefix="vendor_motor_l0_") as tmp:
        sources = edited_sources(Path(tmp) / "vendor_motor_l0", ZERO_INDUCTANCE_EDITS)
        return build_vendor_motor(out_dir, source_dir=sources, fmu_name=ZERO_INDUCTANCE_FMU)


def zero_inductance_system(paper: System, fmu: str | Path) -> System:
    """The paper system with the zero-inductance variant ``fmu`` swapped in (wired as the vendor motor)."""
    system = vendor_motor_system(paper, fmu)
    system.name = "tvc_vendor_motor_l0"
    return system
