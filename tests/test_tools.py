"""A test that needs a missing system tool skips with its reason; on CI it fails."""
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import tools

TESTS = Path(__file__).resolve().parent


@pytest.mark.parametrize("ci, outcome", [(None, pytest.skip.Exception), ("false", pytest.skip.Exception),
                                         ("true", pytest.fail.Exception), ("1", pytest.fail.Exception)])
def test_a_missing_tool_skips_with_its_reason_and_fails_on_ci(monkeypatch, tmp_path, ci, outcome):
    monkeypatch.setenv("PATH", str(tmp_path))          # an empty folder: no tool on PATH
    if ci is None:
        monkeypatch.delenv("CI", raising=False)
    else:
        monkeypatch.setenv("CI", ci)
    with pytest.raises(outcome) as caught:
        tools.need_tool("ffmpeg", why="animate writes the MP4 with it")
    assert "ffmpeg is not installed (Debian: ffmpeg): animate writes the MP4 with it" in str(caught.value)


def test_a_present_tool_is_its_path(monkeypatch, tmp_path):
    exe = tmp_path / "valgrind"
    exe.write_text("#!/bin/sh\n")
    exe.chmod(0o755)
    monkeypatch.setenv("PATH", str(tmp_path))
    monkeypatch.setenv("CI", "true")
    assert tools.need_tool("valgrind") == str(exe)
    assert tools.need_tool("no-such-tool-here", "valgrind") == str(exe)        # the first one found


def _run_test(node, path, ci):
    env = {k: v for k, v in os.environ.items() if k != "CI"}
    env.update(PATH=str(path), **({"CI": ci} if ci else {}))
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-rs", "-p", "no:cacheprovider", node],
                          cwd=TESTS.parent, env=env, capture_output=True, text=True, timeout=600)


def test_the_mp4_test_skips_without_ffmpeg_and_fails_on_ci(tmp_path):
    """The README's test command on a machine without ffmpeg: a skip that names it; CI=true: a failure."""
    node = "tests/test_animate.py::test_animate_writes_an_mp4_beside_the_gif_where_ffmpeg_exists"
    bare = tmp_path / "bin"
    bare.mkdir()                        # PATH without ffmpeg (the test runs with sys.executable)
    local = _run_test(node, bare, None)
    assert local.returncode == 0 and "1 skipped" in local.stdout, local.stdout[-2000:]
    assert "ffmpeg is not installed (Debian: ffmpeg)" in local.stdout
    ci = _run_test(node, bare, "true")
    assert ci.returncode == 1 and "1 failed" in ci.stdout, ci.stdout[-2000:]
    assert "CI=true: CI must install it" in ci.stdout


#: ways a test looks for a tool by itself instead of through tools.py
LOOKUPS = re.compile(r"shutil\.which\(|importorskip\(|native_build import (c_compiler|mingw_compiler)|"
                     r"os\.environ\.get\(\"CI\"\)|pytest\.skip\([^)]*(not installed|no C compiler|no compiler)")


def test_every_tool_lookup_in_the_tests_goes_through_tools():
    found = []
    for path in sorted(TESTS.glob("*.py")):
        if path.name in ("tools.py", "test_tools.py"):
            continue
        for n, line in enumerate(path.read_text().splitlines(), 1):
            if LOOKUPS.search(line) and "# not a tool check" not in line:
                found.append(f"{path.name}:{n}: {line.strip()}")
    assert not found, "use tests/tools.py (need_tool, need, need_module):\n" + "\n".join(found)
