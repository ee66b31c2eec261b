"""truck-crane animate: frames drawn from the result's own coordinates; a GIF with them;
titled by the scenario, the side view in the boom plane, a colour legend, short lift-offs held."""
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from crane_cosim import animate as animate_module
from crane_cosim.animate import frame_geometry
from crane_cosim.cli import main
from crane_cosim.results_csv import read_csv
from truck_crane.model import CraneModel

from test_cli import SHORT
from tools import need_tool


@pytest.fixture(scope="module")
def short_csv(tmp_path_factory):
    out = tmp_path_factory.mktemp("anim")
    (out / "short.toml").write_text(SHORT)
    assert main(["run", str(out / "short.toml"), "--out", str(out), "--no-plots", "--no-progress"]) == 0
    return out / "result.csv"


def test_drawn_tip_and_load_are_the_results_own_positions(short_csv):
    r = read_csv(short_csv)
    model = CraneModel({"load.mass": 3000.0})
    for k in (0, len(r) // 2, len(r) - 1):
        q = [r[f"q[{i}]"][k] for i in range(18)]
        g = frame_geometry(model, q, exaggerate=1.0)
        tip = [r[f"boom.tip.{a}"][k] for a in "xyz"]
        load = [r[f"load.{a}"][k] for a in "xyz"]
        assert g["tip"] == pytest.approx(tip, abs=1e-9) and g["load"] == pytest.approx(load, abs=1e-9)
        # the drawn boom runs from its foot to the tip, its length the telescope's q15 (chord ~ L)
        assert np.linalg.norm(g["boom"][-1] - g["boom"][0]) == pytest.approx(q[15], rel=2e-3)
        # pads: ground minus compression q0..q3
        assert g["pads"][:, 2] == pytest.approx(-np.array(q[:4]))


def test_exaggerated_structure_keeps_the_load_where_the_result_has_it(short_csv):
    """Deformations x 10 move the drawn tip, never the load (hung from the exaggerated tip it
    would drop by 10 times the tip's dip and could be drawn below the ground)."""
    r = read_csv(short_csv)
    model = CraneModel({"load.mass": 3000.0})
    k = len(r) - 1
    q = [r[f"q[{i}]"][k] for i in range(18)]
    g = frame_geometry(model, q, exaggerate=10.0)
    load = [r[f"load.{a}"][k] for a in "xyz"]
    tip_z = r["boom.tip.z"][k]
    assert g["load"] == pytest.approx(load, abs=1e-9)
    assert g["tip"][2] < tip_z - 0.5          # the boom's dip is drawn exaggerated


def test_animate_writes_a_gif_with_one_frame_per_step_of_video(short_csv, tmp_path, capsys):
    gif = tmp_path / "lift.gif"
    assert main(["animate", str(short_csv), "--out", str(gif), "--fps", "4", "--no-mp4"]) == 0
    assert f"wrote {gif}" in capsys.readouterr().out
    im = Image.open(gif)
    assert im.format == "GIF" and im.n_frames == 7          # t = 0, 0.25, .., 1.5 s


def test_animate_writes_an_mp4_beside_the_gif_where_ffmpeg_exists(short_csv, tmp_path):
    """The MP4 has the GIF's frames, as H.264. Without ffmpeg the test skips (CI: fails)."""
    import json
    import subprocess

    need_tool("ffmpeg", why="animate writes the MP4 with it")
    ffprobe = need_tool("ffprobe", why="counts the MP4's frames")
    gif = tmp_path / "lift.gif"
    assert main(["animate", str(short_csv), "--out", str(gif), "--fps", "4"]) == 0
    probe = subprocess.run([ffprobe, "-v", "error", "-count_frames", "-show_entries",
                            "stream=codec_name,nb_read_frames", "-of", "json", str(gif.with_suffix(".mp4"))],
                           capture_output=True, text=True, check=True)
    stream = json.loads(probe.stdout)["streams"][0]
    assert stream["codec_name"] == "h264" and int(stream["nb_read_frames"]) == 7


def test_animate_needs_coordinates(tmp_path, capsys):
    (tmp_path / "x.csv").write_text("time,S0.force\n0,1\n")
    assert main(["animate", str(tmp_path / "x.csv")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "q[0]" in err[0]


# ---- what the animation shows: the scenario's name, the boom plane, colours, short lift-offs
@pytest.fixture(scope="module")
def shipped_runs():
    from crane_cosim.scenario_files import load_scenario
    from truck_crane.api import run_scenario

    root = Path(__file__).resolve().parent.parent / "scenarios"
    out = {}
    for name in ("slew_90", "overload_liftoff"):
        scenario = load_scenario(root / f"{name}.toml")
        out[name] = scenario, run_scenario(scenario)
    return out


def _frames(shipped_runs, name, fps):
    import matplotlib.pyplot as plt

    scenario, result = shipped_runs[name]
    return animate_module._Frames(plt, result, CraneModel(scenario.parameters), fps, 1.0, 1.0, name)


def test_the_title_is_the_scenarios_name_and_progress_goes_to_a_log(short_csv, tmp_path, monkeypatch, capsys):
    from crane_cosim import progress as progress_module
    seen = {}
    monkeypatch.setattr(animate_module, "animate", lambda *a, **k: seen.update(k) or [tmp_path / "x.gif"])
    assert main(["animate", str(short_csv), "--scenario", "table1_case3", "--no-mp4"]) == 0
    assert seen["title"] == "table1_case3" and seen["show_progress"]
    monkeypatch.undo()
    real = progress_module.progress
    monkeypatch.setattr(progress_module, "progress", lambda *a, **k: real(*a, **dict(k, delay=0.0)))
    assert main(["animate", str(short_csv), "--out", str(tmp_path / "a.gif"), "--fps", "4", "--no-mp4"]) == 0
    assert capsys.readouterr().err.splitlines()[-1] == "animate: 100 % (7 of 7 frames)"


def test_the_side_view_follows_the_boom_plane(shipped_runs):
    """Slewed 90 deg the boom was seen end-on in a fixed x-z view: in its own plane it shows its length."""
    import matplotlib.pyplot as plt

    frames = _frames(shipped_runs, "slew_90", 1.0)
    last = len(frames.rows) - 1
    frames.draw(last)
    along = np.asarray(frames.s_boom.get_xdata())
    tip, foot = frames.geo[last]["boom"][-1], frames.geo[last]["boom"][0]
    assert abs(tip[0] - foot[0]) < 0.3                      # in x the slewed boom is almost a point ...
    assert np.ptp(along) == pytest.approx(np.hypot(*(tip[:2] - foot[:2])), rel=1e-9)   # ... here its reach
    assert np.ptp(along) > 5.0 and "boom plane" in frames.side.get_title()
    labels = [t.get_text() for t in frames.fig.legends[0].get_texts()]
    assert {"boom (deflected)", "rope", "load", "support on the ground", "support lifted (held 0.5 s)"} <= set(labels)
    plt.close(frames.fig)


@pytest.mark.parametrize("fps", [3.0, 10.0])
def test_a_short_lift_off_stays_red_for_half_a_second_of_video(shipped_runs, fps):
    """overload_liftoff lifts the front supports for 0.13 s in all (3.51 .. 3.77 s)."""
    import matplotlib.pyplot as plt

    _, result = shipped_runs["overload_liftoff"]
    lifted_rows = int(sum(result["S0.lifted"] > 0.5))
    assert 5 <= lifted_rows <= 30                            # a short lift-off, a few output rows
    frames = _frames(shipped_runs, "overload_liftoff", fps)
    red = []
    for j in range(len(frames.rows)):
        frames.draw(j)
        red.append([str(c) for c in frames.t_pads.get_facecolor()[:, :3].round(3).tolist()])
    red_frames = [j for j, colours in enumerate(red) if colours[0] == str([1.0, 0.0, 0.0])]
    assert len(red_frames) >= 0.5 * fps, red_frames           # at least half a second of video
    assert red_frames == list(range(red_frames[0], red_frames[-1] + 1))      # one stretch
    plt.close(frames.fig)


def test_a_failing_ffmpeg_keeps_the_earlier_mp4_and_leaves_no_partial_file(short_csv, tmp_path, monkeypatch, capsys):
    # the frames go to a temporary name; only a complete file replaces the earlier one
    fake = tmp_path / "bin" / "ffmpeg"
    fake.parent.mkdir()
    fake.write_text("#!/bin/sh\ncat > /dev/null\necho 'Unknown encoder libx264' >&2\nexit 1\n")
    fake.chmod(0o755)
    monkeypatch.setattr(animate_module.shutil, "which", lambda name: str(fake) if name == "ffmpeg" else None)
    out = tmp_path / "out"
    out.mkdir()
    (out / "a.mp4").write_bytes(b"the earlier video")
    assert main(["animate", str(short_csv), "--out", str(out / "a.gif"), "--fps", "4", "--no-progress"]) != 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "ffmpeg" in err[0] and "Unknown encoder libx264" in err[0], err
    assert (out / "a.mp4").read_bytes() == b"the earlier video"
    assert sorted(p.name for p in out.iterdir()) == ["a.gif", "a.mp4"]        # the GIF is complete, no partial
    assert Image.open(out / "a.gif").n_frames == 7
