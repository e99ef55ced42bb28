"""Each built FMU alone in libcosim (libcosimpy 0.0.6), stepped serially, against an fmpy run.

Serial stepping: libcosimpy's ``CosimExecution.from_step_size`` has no worker-count option, but
an SSD can choose the algorithm: ``<osp:Algorithm><osp:FixedStepAlgorithm baseStepSize=...
numWorkerThreads="0"/></osp:Algorithm>`` in the DefaultExperiment's OSP annotation (libcosim's
ssp_parser requires the ``osp:Algorithm`` wrapper; without it the execution is not created,
"No such node (osp:Algorithm)"). With zero workers libcosim's thread pool runs every task inline,
on the thread that calls ``step``: the test checks that every ``advance`` runs on the Python
main thread (with a worker pool they run on a libcosim worker thread).
"""

from pathlib import Path

import pytest

from cosim.tools.isolated import run_isolated
from tests.fmus.harness import HARNESS

N_STEPS = 300
H = 1e-3

SSD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription name="{name}-alone" version="1.0"
    xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations">
  <ssd:System name="{name}-alone">
    <ssd:Elements>
      <ssd:Component name="{name}" source="{fmu}"/>
    </ssd:Elements>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0.0">
    <ssd:Annotations>
      <ssc:Annotation type="com.opensimulationplatform">
        <osp:Algorithm>
          <osp:FixedStepAlgorithm baseStepSize="{step}" numWorkerThreads="0"/>
        </osp:Algorithm>
      </ssc:Annotation>
    </ssd:Annotations>
  </ssd:DefaultExperiment>
</ssd:SystemStructureDescription>
"""

# FMU -> (module, class, constant parameter and input values, outputs compared)
CASES = {
    "spacecraft": ("spacecraft_fmu", "Spacecraft",
                   {"phi0": 0.05, "omega_x0": 0.1, "M_ox": 0.3, "tau_rx": 0.05, "tau_ry": -0.05},
                   ["phi", "theta", "psi", "omega_z", "beta", "beta_dot", "h_rx", "dv_z"]),
    "gimbal_motor": ("gimbal_motor_fmu", "GimbalMotor", {"V_cmd": 4.0, "beta_dot": 0.25, "N_g": 12.0},
                     ["M_ox", "current", "omega_em", "tau_em", "V"]),
    "controller": ("controller_fmu", "Controller",
                   {"phi": 0.02, "theta": -0.01, "beta_dot": 0.3, "h_rx": 0.1, "h_ry": -2.0,
                    "sample_period": 0.01},
                   ["V_cmd", "tau_rx", "tau_ry"]),
}

LIBCOSIM_RUN = HARNESS + r'''
import sys, threading
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver
log_output_level(CosimLogLevel.ERROR)
execution = CosimExecution.from_ssp_file(PAYLOAD["ssd"])
index = execution.slave_index_from_instance_name(PAYLOAD["name"])
observer = CosimObserver.create_last_value()
execution.add_observer(observer)
vr = {v.name.decode(): v.reference for v in execution.slave_variables(index)}
for key, value in PAYLOAD["values"].items():
    execution.real_initial_value(index, vr[key], value)
# the FMU's class lives in this interpreter once libcosim instantiated it
slave_class = getattr(slave_module(PAYLOAD["module"]), PAYLOAD["cls"])
threads, advance = set(), slave_class.advance
def traced(self, t, h):
    threads.add(threading.get_native_id())
    return advance(self, t, h)
slave_class.advance = traced
ok = execution.step(PAYLOAD["n"])
emit({"ok": ok, "time": execution.status().current_time,
      "threads": sorted(threads), "main": threading.get_native_id(),
      "out": observer.last_real_values(index, [vr[name] for name in PAYLOAD["out"]]),
      "hash": observer.last_string_values(index, [vr["build_hash"]])[0].decode(),
      "cosim": running_cosim()})
'''

FMPY_RUN = HARNESS + r'''
f = open_fmu(PAYLOAD["fmu"], "ref", PAYLOAD["values"])
f.fmu.exitInitializationMode()
rows = f.run([[i * PAYLOAD["h"], PAYLOAD["h"], {}] for i in range(PAYLOAD["n"])], PAYLOAD["out"])
emit({"out": rows[-1], "hash": f.fmu.getString([f.vr["build_hash"]])[0].decode()})
'''


@pytest.mark.parametrize("name", list(CASES))
def test_libcosim_serial_stepping_matches_fmpy(fmus, tmp_path, name):
    module, cls, values, out = CASES[name]
    ssd = tmp_path / "SystemStructure.ssd"
    ssd.write_text(SSD.format(name=name, fmu=fmus[name].as_uri(), step=H))
    libcosim = run_isolated(LIBCOSIM_RUN, {"ssd": str(ssd), "name": name, "module": module, "cls": cls,
                                           "values": values, "n": N_STEPS, "out": out})
    fmpy = run_isolated(FMPY_RUN, {"fmu": str(fmus[name]), "values": values, "n": N_STEPS, "h": H,
                                   "out": out})
    assert libcosim["ok"] and libcosim["time"] == N_STEPS * round(H * 1e9)
    assert libcosim["threads"] == [libcosim["main"]]          # serial: inline on the caller's thread
    assert "/libcosim_" in libcosim["cosim"]                    # the FMU's own, renamed cosim copy
    assert Path(libcosim["cosim"]).parent.name.startswith("cosim_")
    assert libcosim["hash"] == fmpy["hash"] and len(libcosim["hash"]) == 64
    assert libcosim["out"] == pytest.approx(fmpy["out"], rel=1e-12, abs=1e-14)
