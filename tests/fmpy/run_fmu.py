"""Validates and simulates one FMU with FMPy, for the Rust tests (tests/fmu_fmpy.rs).

Usage: python run_fmu.py REQUEST.json RESULT.json

REQUEST: {"fmu": path, "runs": [{"name": str, "fmi_type": "ModelExchange"|"CoSimulation",
          "stop_time": s, "output_interval": s, "relative_tolerance": r or null,
          "start_values": {name: value}, "outputs": [names],
          "inputs": {"time": [...], name: [...]} or null}],
          "bad_sequences": {name: [step, ...]}}
RESULT:  {"problems": [validate_fmu's list], "runs": {name: {"time": [...], name: [...]}},
          "bad_sequences": {name: {"failed_at": step index or null, "call": fmi2 function,
                                   "status": ..., "messages": [[status, text]],
                                   "reset": fmi2Reset's status}}}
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


def bad_sequence(fmu, steps):
    """Runs a call sequence through FMPy's low-level API (FMU2Model for Model Exchange,
    FMU2Slave for Co-Simulation) until a call fails: FMPy raises FMICallException on a
    status above fmi2Warning. Returns where it failed, the status, and what the logger was
    told; the process going on afterwards (no crash, no abort) is the point.

    Steps: ["instantiate", "ModelExchange"|"CoSimulation"], ["setup"], ["enter"], ["exit"],
    ["derivatives"], ["set", name, value], ["step", t, h]. A refused fmi2Instantiate ends
    the sequence there (status null, no instance to reset)."""
    from ctypes import byref, c_double
    from fmpy import calloc, free
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import (
        FMU2Slave,
        fmi2CallbackAllocateMemoryTYPE,
        fmi2CallbackFreeMemoryTYPE,
        fmi2CallbackFunctions,
        fmi2CallbackLoggerTYPE,
    )

    md = read_model_description(fmu)
    vrs = {v.name: v.valueReference for v in md.modelVariables}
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
    kind = steps[0][1]
    # A Co-Simulation-only FMU (a closed chain) asked for Model Exchange: its binary's
    # fmi2Instantiate must refuse (return NULL and say why through the logger).
    identifier = (md.modelExchange or md.coSimulation).modelIdentifier
    if kind == "ModelExchange":
        fmu_ = FMU2Model(
            guid=md.guid,
            unzipDirectory=extract(fmu),
            modelIdentifier=identifier,
            instanceName="bad",
        )
    else:
        fmu_ = FMU2Slave(
            guid=md.guid,
            unzipDirectory=extract(fmu),
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName="bad",
        )
    nx = md.numberOfContinuousStates
    dx = (c_double * nx)()
    failed = {"failed_at": None, "call": None, "status": 0}
    for k, step in enumerate(steps):
        try:
            op = step[0]
            if op == "instantiate":
                try:
                    fmu_.instantiate(loggingOn=True, callbacks=callbacks)
                except FMICallException:
                    raise
                except Exception:
                    # FMPy raises a plain Exception when fmi2Instantiate returns NULL.
                    failed = {"failed_at": k, "call": "fmi2Instantiate", "status": None}
                    failed["messages"] = messages
                    failed["reset"] = None
                    return failed
            elif op == "setup":
                fmu_.setupExperiment(startTime=0.0)
            elif op == "enter":
                fmu_.enterInitializationMode()
            elif op == "exit":
                fmu_.exitInitializationMode()
            elif op == "derivatives":
                fmu_.getDerivatives(dx, nx)
            elif op == "set":
                fmu_.setReal([vrs[step[1]]], [float(step[2])])
            elif op == "step":
                fmu_.doStep(float(step[1]), float(step[2]))
            else:
                raise ValueError(f"unknown step {step}")
        except FMICallException as e:
            failed = {"failed_at": k, "call": e.function, "status": e.status}
            break
    # After an error the instance is still usable for fmi2Reset and fmi2FreeInstance.
    reset = None
    try:
        fmu_.reset()
        reset = 0
    except FMICallException as e:
        reset = e.status
    fmu_.freeInstance()
    failed["messages"] = messages
    failed["reset"] = reset
    return failed


def main():
    with open(sys.argv[1]) as f:
        req = json.load(f)
    fmu = req["fmu"]
    out = {"fmpy": fmpy.__version__, "problems": validate_fmu(fmu), "runs": {}}
    for r in req["runs"]:
        out["runs"][r["name"]] = run(fmu, r)
    out["bad_sequences"] = {
        name: bad_sequence(fmu, steps)
        for name, steps in req.get("bad_sequences", {}).items()
    }
    with open(sys.argv[2], "w") as f:
        json.dump(out, f)


if __name__ == "__main__":
    main()
