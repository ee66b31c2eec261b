"""crane_parts stays free of FMI code: no module imports pythonfmu, fmpy or crane_fmi."""
import ast
from pathlib import Path

import crane_parts

FORBIDDEN = {"pythonfmu", "fmpy", "crane_fmi"}


def test_crane_parts_imports_no_fmi_package():
    offenders = []
    for path in Path(crane_parts.__file__).parent.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            offenders += [(path.name, n) for n in names if n.split(".")[0] in FORBIDDEN]
    assert offenders == []
