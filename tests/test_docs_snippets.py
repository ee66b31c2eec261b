"""The Python snippets of the docs, run as a user runs them: each in a fresh process, in a
folder whose dist/ is the session's build, quiet (no warning, debug or error line).

tests/test_readme.py runs the README's command lines; this runs the ```python blocks of
README.md and docs/fmu.md. Snippets under a heading that says "not tested in this
project" (OMSimulator, Dymola, Simulink: tools CI does not have) are left out, and so is
docs/ssp.md, which tests/test_ssp_systems.py covers."""
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from standalone_truck_crane_lib import flavour_dirs  # noqa: F401  (session fixture: the one build)

ROOT = Path(__file__).resolve().parent.parent
DOCS = ("README.md", "docs/fmu.md", "docs/ssp.md")
NOT_TESTED = "not tested in this project"
#: a line a library or the FMU logs: what the snippets must not print
NOISE = re.compile(r"warning|debug|error|\[info\]|\btrace\b", re.I)


def snippets() -> list[tuple[str, str, str]]:
    """(doc, heading, code) of every ```python block, in document order."""
    found = []
    for doc in DOCS:
        heading = ""
        for part in re.split(r"(^```python\n.*?^```$)", (ROOT / doc).read_text(), flags=re.S | re.M):
            if part.startswith("```python"):
                if NOT_TESTED not in heading:
                    found.append((doc, heading, part[len("```python\n"):-3]))
            else:
                headings = re.findall(r"^#+ (.*)$", part, re.M)
                heading = headings[-1] if headings else heading
    return found


SNIPPETS = snippets()


def test_the_snippets_are_found():
    headings = [(doc, heading) for doc, heading, _ in SNIPPETS]
    assert headings == [("README.md", "Python API"), ("README.md", "The FMU from fmpy"),
                        ("docs/fmu.md", "fmpy"), ("docs/fmu.md", "Ecos (ecospy)"),
                        ("docs/fmu.md", "libcosim (libcosimpy)"), ("docs/ssp.md", "Ecos"),
                        ("docs/ssp.md", "libcosim")], headings


@pytest.mark.parametrize("doc,heading,code", SNIPPETS, ids=[f"{d}:{h}" for d, h, _ in SNIPPETS])
def test_snippet_runs_quietly(doc, heading, code, flavour_dirs, tmp_path):  # noqa: F811
    (tmp_path / "dist").symlink_to(flavour_dirs["pythonfmu"], target_is_directory=True)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT / "fmu_src"), os.environ.get("PYTHONPATH", "")]))
    env.pop("TRUCK_CRANE_DIST", None)
    done = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, f"{doc}, {heading}:\n{done.stdout[-2000:]}\n{done.stderr[-3000:]}"
    noise = [line for line in (done.stdout + done.stderr).splitlines() if NOISE.search(line)]
    assert not noise and not done.stderr.strip(), f"{doc}, {heading} prints:\n" + "\n".join(
        noise or done.stderr.splitlines()[:20])
    assert done.stdout.strip(), f"{doc}, {heading}: prints nothing"
    # what each prints is a number of this lift, not NaN
    assert not re.search(r"\bnan\b", done.stdout, re.I), done.stdout
