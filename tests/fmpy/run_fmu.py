"""Validates and simulates one FMU with FMPy, for the Rust tests (tests/fmu_fmpy.rs).

Usage: python run_fmu.py REQUEST.json RESULT.json

REQUEST: {"fmu": path, "runs": [{"name": str, "fmi_type": "ModelExchange"|"CoSimulation",
          "stop_time": s, "output_interval": s, "relative_tolerance": r or null,
          "start_values": {name: value}, "outputs": [names],
          "inputs": {"time": [...], name: [...]} or null}],
          "bad_sequence": bool}
RESULT:  {"problems": [validate_fmu's list], "runs": {name: {"time": [...], name: [...]}},
          "bad_sequence": {"status": ..., "message": ...} (when asked)}
"""

import json
import sys

import numpy as np
import fmpy
from fmpy import read_model_description, simulate_fmu, extract
from fmpy.fmi2 import FMU2Model
from fmpy.validation import validate_fmu


def run(fmu, r):
    inputs = None
    if r.get("inputs"):
        names = [n for n in r["inputs"] if n != "time"]
        dtype = [("time", np.float64)] + [(n, np.float64) for n in names]
        rows = list(zip(r["inputs"]["time"], *[r["inputs"][n] for n in names]))
        inputs = np.array(rows, dtype=dtype)
    result = simulate_fmu(
        fmu,
        fmi_type=r["fmi_type"],
        stop_time=r["stop_time"],
        output_interval=r["output_interval"],
        relative_tolerance=r.get("relative_tolerance"),
        start_values=r.get("start_values", {}),
        output=r["outputs"],
        input=inputs,
        validate=True,
    )
    return {name: result[name].tolist() for name in result.dtype.names}


def bad_sequence(fmu):
    """fmi2GetDerivatives before initialization must return fmi2Error, with a logger
    message, and the process must go on (no crash, no abort)."""
    from ctypes import byref, c_double
    from fmpy import calloc, free
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import (
        fmi2CallbackAllocateMemoryTYPE,
        fmi2CallbackFreeMemoryTYPE,
        fmi2CallbackFunctions,
        fmi2CallbackLoggerTYPE,
    )

    md = read_model_description(fmu)
    model = FMU2Model(
        guid=md.guid,
        unzipDirectory=extract(fmu),
        modelIdentifier=md.modelExchange.modelIdentifier,
        instanceName="bad",
    )
    messages = []

    def logger(env, name, status, category, message):
        messages.append((status, message.decode()))

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    try:
        from fmpy.logging import addLoggerProxy

        addLoggerProxy(byref(callbacks))
    except Exception:
        pass
    model.instantiate(loggingOn=True, callbacks=callbacks)
    nx = md.numberOfContinuousStates
    dx = (c_double * nx)()
    try:
        model.getDerivatives(dx, nx)
        status = 0
    except FMICallException as e:
        status = e.status
    model.freeInstance()
    return {"status": status, "messages": messages}


def main():
    with open(sys.argv[1]) as f:
        req = json.load(f)
    fmu = req["fmu"]
    out = {"fmpy": fmpy.__version__, "problems": validate_fmu(fmu), "runs": {}}
    for r in req["runs"]:
        out["runs"][r["name"]] = run(fmu, r)
    if req.get("bad_sequence"):
        out["bad_sequence"] = bad_sequence(fmu)
    with open(sys.argv[2], "w") as f:
        json.dump(out, f)


if __name__ == "__main__":
    main()
