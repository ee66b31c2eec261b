"""The win64 build of the native kernel: the loader's file name per platform, and the
cross-compiled DLL itself (exports, imports, machine).

What the DLL computes is checked against the Linux library by ``bench/check_win64.py``
under wine (too large an install for every CI run); these tests need mingw-w64 only,
which CI installs (.ci/run). Not tested anywhere: a Windows Python host.
"""
import re
import subprocess

import pytest

from tools import need_tool
from truck_crane import native_build

OBJDUMP = "x86_64-w64-mingw32-objdump"
#: every symbol truck_crane.native looks up in the library
USED = [f"crane_{k}" for k in ("generators", "potential", "dissipation", "cylinder", "chassis",
                               "point_masses", "step_abi", "model_size", "model_ngen", "diag_size",
                               "advance_info_size", "rhs", "evaluate", "step", "advance", "outputs")]


def need_mingw():
    need_tool(native_build.MINGW_CC, why="cross-compiles the win64 kernel")
    need_tool(OBJDUMP, why="reads the win64 kernel's exports and imports")


@pytest.mark.parametrize("platform, name", [
    ("win-amd64", "libcrane_eom-win_amd64-{h}.dll"),
    ("linux-x86_64", "libcrane_eom-linux_x86_64-{h}.so"),
    ("macosx-11.0-arm64", "libcrane_eom-macosx_11_0_arm64-{h}.dylib"),
])
def test_loader_picks_the_library_of_its_platform(monkeypatch, tmp_path, platform, name):
    h = native_build.source_hash()
    names = ["libcrane_eom-win_amd64-{h}.dll", "libcrane_eom-linux_x86_64-{h}.so",
             "libcrane_eom-macosx_11_0_arm64-{h}.dylib", "libcrane_eom-win_amd64-000000000000.dll"]
    for n in names:                       # an FMU's _native folder with every platform's file
        (tmp_path / n.format(h=h)).write_bytes(b"")
    monkeypatch.setattr(native_build.sysconfig, "get_platform", lambda: platform)
    monkeypatch.setattr(native_build, "_cache_dirs", lambda: [tmp_path])
    assert native_build.library_path() == tmp_path / name.format(h=h)


def test_the_cross_build_is_named_as_a_windows_interpreter_looks_it_up(monkeypatch):
    cross = native_build.library_name(native_build.WIN64_TAG)
    monkeypatch.setattr(native_build.sysconfig, "get_platform", lambda: "win-amd64")
    assert native_build.library_name() == cross


def test_win64_dll_exports_what_the_loader_uses_and_needs_only_system_dlls():
    need_mingw()
    dll = native_build.build_native_win64()
    assert dll.name == native_build.library_name(native_build.WIN64_TAG)
    info = subprocess.run([OBJDUMP, "-p", str(dll)], capture_output=True, text=True, check=True).stdout
    assert re.search(r"file format pei-x86-64", info)
    exported = set(re.findall(r"^\s+\[\s*\d+\]\s+(crane_\w+)\s*$", info, re.M))
    assert set(USED) <= exported, sorted(set(USED) - exported)
    imported = {n.lower() for n in re.findall(r"DLL Name: (\S+)", info)}
    assert imported <= {"kernel32.dll", "msvcrt.dll"}, imported        # no libgcc DLL to ship
