"""The figures the docs quote come from one measured file, bench/doc_figures.json
(written by bench/doc_figures.py); no doc a user reads holds this machine's paths.

No timing here: the times were measured by the bench script, the tests only check that
every doc quotes the same figure and that the file's FMU sizes are those of a fresh build."""
import json
import re
from pathlib import Path

import pytest

from standalone_truck_crane_lib import flavour_dirs  # noqa: F401  (session fixture: the one build)

ROOT = Path(__file__).resolve().parent.parent
FIGURES = json.loads((ROOT / "bench" / "doc_figures.json").read_text())
DOCS = sorted([ROOT / "README.md", *(ROOT / "docs").glob("*.md"), *(ROOT / "bench").glob("*.md")])


def _text(path: Path) -> str:
    return " ".join(path.read_text().split())          # line breaks as spaces


def _quotes(pattern: str) -> list[tuple[str, tuple]]:
    return [(p.relative_to(ROOT).as_posix(), m.groups()) for p in DOCS for m in re.finditer(pattern, _text(p))]


def test_python_kernel_slowdown_is_one_figure():
    ratio = round(FIGURES["python_kernel"]["python_over_shipped"])
    quotes = _quotes(r"(\d+(?:\.\d+)?)(?: to (\d+(?:\.\d+)?))? times slower")
    assert {q[0] for q in quotes} >= {"README.md", "docs/fmu.md"}, quotes
    wrong = [q for q in quotes if q[1] != (str(ratio), None)]
    assert not wrong, f"bench/doc_figures.json says {ratio} times slower; these docs say otherwise: {wrong}"


def test_regeneration_time_quoted_is_the_measured_one():
    cpu = FIGURES["regeneration_s"]["cpu"]           # CPU time: other work on the machine inflates it less
    quotes = _quotes(r"python -m truck_crane\.derivation` \(about (\d+) s of CPU time")
    assert [q[0] for q in quotes] == ["README.md"], quotes
    assert abs(int(quotes[0][1][0]) - cpu) <= max(1.0, 0.15 * cpu), (quotes, cpu)


def test_fmu_size_quoted_is_the_measured_one(flavour_dirs):  # noqa: F811
    sizes = FIGURES["fmu_size_kB"]
    (quote,) = _quotes(r"the FMU is (\d+) kB instead of (\d+) kB deflated")
    assert quote[1] == (str(sizes["pythonfmu"]), str(sizes["pythonfmu_deflated"])), (quote, sizes)
    assert not _quotes(r"FMU is \d+(?:\.\d+)? MB"), "FMU sizes in kB, as bench/doc_figures.json has them"
    # the file is current: a fresh build of each flavour has the size it records (within 10 %)
    for flavour, folder in flavour_dirs.items():
        built = (folder / "TruckCrane.fmu").stat().st_size / 1000
        assert abs(built - sizes[flavour]) <= 0.1 * sizes[flavour], (
            f"{flavour} TruckCrane.fmu is {built:.0f} kB, bench/doc_figures.json says {sizes[flavour]} kB: "
            "run python bench/doc_figures.py and update the docs")


# an absolute path of a build machine: a home, work or temporary folder, a virtual environment
MACHINE_PATH = re.compile(r"(?<![\w.~$<{-])/(?:work|tmp|root|home|Users|var/tmp)(?:/|\b)"
                          r"|[\w.-]*venv[\w.-]*/|/lib/python3\.\d+/site-packages|[A-Z]:\\Users\\")


@pytest.mark.parametrize("path", DOCS, ids=[p.relative_to(ROOT).as_posix() for p in DOCS])
def test_docs_hold_no_machine_paths(path):
    hits = [(n, line.strip()) for n, line in enumerate(path.read_text().splitlines(), 1) if MACHINE_PATH.search(line)]
    assert not hits, f"{path.relative_to(ROOT)}: paths of the machine the docs were written on: {hits}"


def test_machine_path_pattern_catches_what_it_is_for():
    for line in ("PYTHONPATH=/work/main/.venv/lib/python3.11/site-packages", "/tmp/tmpab12/ecos simulate",
                 "see /root/.cache", "source venv/bin/activate", "C:\\Users\\me\\crane"):
        assert MACHINE_PATH.search(line), line
    for line in ("`dist/standalone/TruckCrane.fmu`", "`binaries/linux64/TruckCrane.so`", "10 ms/step",
                 "<this environment's site-packages>", "/usr/lib/wine", "m/s", "N.m/rad"):
        assert not MACHINE_PATH.search(line), line
