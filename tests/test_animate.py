"""truck-crane animate: frames drawn from the result's own coordinates; a GIF with them."""
import numpy as np
import pytest
from PIL import Image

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
