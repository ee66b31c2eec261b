"""Child process of tests/test_host_threads.py: FMUs first instantiated at the same
moment on Python threads of one fmpy host (issue 23 item 5).

    python threads_driver.py THREADS FMU [FMU ...]
    python threads_driver.py gil THREADS FMU [FMU ...]

Every FMU is extracted and its binary loaded first (fmpy's FMU2Slave); thread k then
takes FMU k mod n and all of them instantiate at once (a barrier), initialize, run 3
steps of 10 ms, terminate and free. Prints one JSON line: {"errors": [...], "log":
[messages with status error or fatal]}. With ``gil`` the threads call fmi2Instantiate
and fmi2FreeInstance through ctypes.PyDLL, holding the GIL, as some hosts' extensions do.
"""
from __future__ import annotations

import json
import sys
import threading

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE


def instantiate_holding_the_gil(slave, callbacks):
    """fmi2Instantiate and fmi2FreeInstance called with the GIL held (ctypes.PyDLL)."""
    import ctypes
    import pathlib
    from fmpy.fmi2 import fmi2CallbackFunctions as Callbacks
    lib = ctypes.PyDLL(str(pathlib.Path(slave.unzipDirectory, "binaries", "linux64",
                                        slave.modelIdentifier + ".so")))
    lib.fmi2Instantiate.restype = ctypes.c_void_p
    lib.fmi2Instantiate.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p,
                                    ctypes.POINTER(Callbacks), ctypes.c_int, ctypes.c_int]
    lib.fmi2FreeInstance.argtypes = [ctypes.c_void_p]
    uri = pathlib.Path(slave.unzipDirectory, "resources").as_uri().encode()
    c = lib.fmi2Instantiate(slave.instanceName.encode(), 1, slave.guid.encode(), uri, ctypes.byref(callbacks), 0, 1)
    if not c:
        raise RuntimeError("fmi2Instantiate returned NULL")
    lib.fmi2FreeInstance(c)


def main(argv):
    gil = argv[1] == "gil"
    if gil:
        argv = argv[1:]
    threads, fmus = int(argv[1]), argv[2:]
    slaves, log, errors = [], [], []
    for k in range(threads):
        fmu = fmus[k % len(fmus)]
        md = read_model_description(fmu)
        slaves.append(FMU2Slave(guid=md.guid, unzipDirectory=extract(fmu),
                                modelIdentifier=md.coSimulation.modelIdentifier, instanceName=f"thread{k}"))
    start = threading.Barrier(threads)

    def run(slave):
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(
            lambda env, name, status, cat, msg: log.append(msg.decode(errors="replace")) if status >= 3 else None)
        try:
            start.wait()
            if gil:
                return instantiate_holding_the_gil(slave, cb)
            slave.instantiate(callbacks=cb, loggingOn=True)
            slave.setupExperiment(startTime=0.0)
            slave.enterInitializationMode()
            slave.exitInitializationMode()
            for k in range(3):
                slave.doStep(k * 0.01, 0.01)
            slave.terminate()
            slave.freeInstance()
        except Exception as exc:        # fmpy raises on a failed call: the test reports it
            errors.append(f"{slave.instanceName}: {type(exc).__name__}: {exc}")

    workers = [threading.Thread(target=run, args=(s,)) for s in slaves]
    for w in workers:
        w.start()
    for w in workers:
        w.join()
    print(json.dumps({"errors": errors, "log": log}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
