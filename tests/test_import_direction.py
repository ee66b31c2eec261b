"""The physics package never imports FMI or co-simulation code."""
import subprocess
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parent.parent / "fmu_src"


def test_physics_package_is_free_of_fmi_imports():
    code = (
        "import sys, pkgutil, importlib, truck_crane\n"
        "for m in pkgutil.walk_packages(truck_crane.__path__, 'truck_crane.'):\n"
        "    if '.derivation' not in m.name: importlib.import_module(m.name)\n"
        "bad = [m for m in sys.modules if m.split('.')[0] in ('pythonfmu', 'fmpy', 'crane_fmi', 'crane_cosim', 'ecospy', 'sympy')]\n"
        "print(','.join(bad))\n")
    out = subprocess.run([sys.executable, "-c", code], cwd=SRC, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", f"truck_crane imports {out.stdout.strip()}"
