"""FMU-side helpers for the tests of the built FMUs, run through ``cosim.tools.fmu_build.run_isolated``.

``HARNESS`` is Python source prepended to the code of an isolated run (a process that never
imported the project's ``cosim``). It defines:

- ``ALL_MESSAGES``: what every instance logged, failed instantiations included;
- ``open_fmu(path, name, params)`` -> ``Handle``: instantiate with logging on, set up at t = 0,
  enter initialization mode and set the parameters (Real or String); the caller exits it;
- ``Handle.get(names)`` / ``Handle.set(values)``: read / write Reals by name;
- ``Handle.run(steps, names)``: for each ``[t, h, inputs]`` set the inputs, doStep(t, h) and
  read ``names``; returns one row per step;
- ``running_cosim()``: the ``__init__.py`` of the one project package that runs in this process
  (an FMU's own ``cosim_<hash>``), or the sorted names if there are several or none;
- ``slave_module(prefix)``: the imported FMU script module whose name starts with ``prefix``.
"""

HARNESS = r'''
import sys
from ctypes import byref
from fmpy import extract, read_model_description
from fmpy.fmi2 import (FMU2Slave, calloc, free, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy.logging import addLoggerProxy

_KEEP = []
_UNZIPPED = {}
ALL_MESSAGES = []      # [status, category, message] of every instance, failed instantiations included


class Handle:
    def __init__(self, fmu, md, messages):
        self.fmu, self.messages = fmu, messages
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.types = {v.name: v.type for v in md.modelVariables}

    def get(self, names):
        return self.fmu.getReal([self.vr[n] for n in names])

    def set(self, values):
        for name, value in values.items():
            if self.types[name] == "String":
                self.fmu.setString([self.vr[name]], [value])
            else:
                self.fmu.setReal([self.vr[name]], [value])

    def run(self, steps, names):
        rows = []
        for t, h, inputs in steps:
            self.set(inputs)
            self.fmu.doStep(t, h)
            rows.append(self.get(names))
        return rows


def open_fmu(path, name="fmu", params=None):
    messages = []
    def logger(env, instance, status, category, message):
        messages.append([int(status), (category or b"").decode(), message.decode()])
        ALL_MESSAGES.append(messages[-1])
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    addLoggerProxy(byref(callbacks))
    _KEEP.append((callbacks, logger))
    md = read_model_description(path)
    if path not in _UNZIPPED:
        _UNZIPPED[path] = extract(path)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=_UNZIPPED[path],
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    fmu.instantiate(callbacks=callbacks, loggingOn=True)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    handle = Handle(fmu, md, messages)
    handle.set(params or {})
    return handle


def running_cosim():
    names = sorted(n for n in sys.modules if "." not in n and (n == "cosim" or n.startswith("cosim_")))
    return sys.modules[names[0]].__file__ if len(names) == 1 else str(names)


def slave_module(prefix):
    return next(module for name, module in sys.modules.items() if name.startswith(prefix + "_"))
'''
