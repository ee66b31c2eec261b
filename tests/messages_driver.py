"""Drive one FMU through fmpy's FMU2Slave and print what it logged, as JSON.

Run by tests/test_messages.py in a subprocess (a crash fails the test, not the
session). Usage::

    python messages_driver.py FMU '{"parameter": value, ...}'

sets the parameters in initialization mode, does one 10 ms step and prints
{"calls": {function: status (0 OK .. 4 Fatal, "failed" when instantiation
returned NULL)}, "messages": [[status, text], ...]}.
"""
import json
import sys

from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)


def main(fmu, parameters):
    md = read_model_description(fmu)
    vr = {v.name: v for v in md.modelVariables}
    messages, calls = [], {}
    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(
        lambda env, inst, status, cat, msg: messages.append([status, msg.decode(errors="replace")]))
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(fmu), modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName="msg")
    try:
        slave.instantiate(callbacks=cb, loggingOn=True)
        calls["instantiate"] = 0
    except Exception:              # fmpy: "Failed to instantiate model" (NULL)
        calls["instantiate"] = "failed"
        return {"calls": calls, "messages": messages}

    def call(name, *args):
        try:
            getattr(slave, name)(*args)
            calls[name] = 0
        except FMICallException as exc:
            calls[name] = exc.status

    call("setupExperiment", None, 0.0)
    call("enterInitializationMode")
    for name, value in parameters.items():
        v = vr[name]
        setter = {"Integer": "setInteger", "Boolean": "setBoolean"}.get(v.type, "setReal")
        call(setter, [v.valueReference], [value])
    call("exitInitializationMode")
    call("doStep", 0.0, 0.01)
    call("terminate")
    slave.freeInstance()
    return {"calls": calls, "messages": messages}


if __name__ == "__main__":
    print(json.dumps(main(sys.argv[1], json.loads(sys.argv[2] if len(sys.argv) > 2 else "{}"))), flush=True)
