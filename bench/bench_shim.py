"""Cost of the C shim's instance look-up per FMI call (bench/shim_call_cost.c).

Builds TruckCrane (or takes ``--fmu``), compiles the C host, and prints ns per
``fmi2GetString`` with nvr = 0 (answered in the shim right after it looked the
instance up in its registry) with 1, 10 and 50 live instances, beside one
``fmi2GetReal`` through pythonfmu for scale.

    python bench/bench_shim.py [--fmu TruckCrane.fmu] [--calls 2000000]
"""
from __future__ import annotations

import argparse
import os
import site
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "fmu_src"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fmu", type=Path)
    ap.add_argument("--calls", type=int, default=2_000_000)
    args = ap.parse_args(argv)
    from truck_crane.native_build import c_compiler
    cc = c_compiler()
    if cc is None:
        print("no C compiler", file=sys.stderr)
        return 1
    with tempfile.TemporaryDirectory(prefix="bench_shim_") as tmp:
        tmp = Path(tmp)
        fmu = args.fmu
        if fmu is None:
            from crane_fmi.builder import build_fmu
            fmu = build_fmu(ROOT / "fmu_src/crane_fmi/slaves/truck_crane_slave.py", tmp, quiet=True)
        with zipfile.ZipFile(fmu) as zf:
            zf.extractall(tmp / "x")
            import xml.etree.ElementTree as ET
            md = ET.fromstring(zf.read("modelDescription.xml"))
        ident = md.find("CoSimulation").get("modelIdentifier")
        host = tmp / "shim_call_cost"
        subprocess.run([cc, "-O2", "-o", str(host), str(ROOT / "bench/shim_call_cost.c"), "-ldl"], check=True)
        env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(tmp / "x/resources"), *site.getsitepackages()]))
        print(f"# {fmu.name}: ns per call on the last of K live instances ({args.calls} calls)")
        for k in (1, 10, 50):
            out = subprocess.run([str(host), str(tmp / f"x/binaries/linux64/{ident}.so"),
                                  f"file://{tmp / 'x/resources'}", md.get("guid"), str(k), str(args.calls)],
                                 env=env, capture_output=True, text=True)
            print(out.stdout.strip() or f"failed (rc {out.returncode}): {out.stderr[-300:]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
