"""`cricket replay`: a recorded trial as a GIF or MP4, rendered headless, with the frame
count its duration, fps and speed give; bad input is one line and exit 2, nothing written.
One sweep of one 1-s rolling trial (module fixture), tiny frames."""

from __future__ import annotations

import json
import os

import numpy as np
import pandas as pd
import pytest

from cricket_batch.report import replay as R

DURATION_S = 1.0


def run(args, capsys) -> tuple[int, str, str]:
    from cricket_batch.cli import main

    try:
        main([str(a) for a in args])
        code = 0
    except SystemExit as exc:
        code = exc.code or 0
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    from cricket_batch.cli import main

    out = tmp_path_factory.mktemp("replay") / "sw"
    args = ["sweep", "--heights", "1h", "--gaits", "rolling", "--seeds", "1", "--jobs", "1"]
    args += ["--set", f"trial.max_duration_s={DURATION_S}", "--quiet", "--out", str(out)]
    try:
        main(args)
    except SystemExit as exc:
        assert exc.code in (0, None)
    return out


def _row(sweep):
    return pd.read_parquet(sweep / "trials.parquet").iloc[0]


def _frames(path) -> list[np.ndarray]:
    import imageio.v2 as imageio

    if path.suffix == ".gif":
        return [np.asarray(f) for f in imageio.mimread(path)]
    with imageio.get_reader(path) as r:
        return [np.asarray(f) for f in r]


@pytest.mark.parametrize(("ext", "fps", "speed"), [(".gif", 4, 1.0), (".mp4", 4, 0.5)])
def test_a_replay_has_the_frames_its_duration_gives(sweep, ext, fps, speed, capsys, tmp_path):
    row = _row(sweep)
    video = tmp_path / f"t{ext}"
    args = ["replay", sweep, "--trial", row.trial_id[:8], "--out", video, "--fps", fps]
    code, out, err = run([*args, "--speed", speed, "--width", 64, "--height", 48], capsys)
    assert code == 0, err
    frames = _frames(video)
    want = R.expected_frames(float(row.duration_s), fps, speed, 0.002)
    assert want == int(DURATION_S * fps / speed)  # 0 s, ..., not the end itself
    assert len(frames) == want and f"{want} frames" in out
    assert frames[0].shape[:2] == (48, 64)
    assert np.ptp(np.stack(frames).astype(int)) > 50  # a picture, not a blank
    assert f"{row.energy_total_j:.1f} J (whole trial)" in out  # the same trial again
    assert [p.name for p in tmp_path.iterdir()] == [video.name]  # no temporary left


def test_the_rerun_is_the_recorded_trial(sweep, tmp_path):
    row = _row(sweep)
    rep = R.replay(sweep, row.trial_id, tmp_path / "v.gif", fps=2, speed=1, width=32, height=24)
    assert rep.row["trial_id"] == row.trial_id
    assert rep.row["energy_total_j"] == row.energy_total_j  # bit for bit


def _bad(case: str, sweep, tmp_path) -> list:
    tid = _row(sweep).trial_id
    empty = tmp_path / "empty"
    empty.mkdir()
    (tmp_path / "a_file").write_text("x")
    return {
        "unknown_id": [sweep, "--trial", "ffffffffffff", "--out", tmp_path / "v.gif"],
        "short_id": [sweep, "--trial", "ab", "--out", tmp_path / "v.gif"],
        "extension_avi": [sweep, "--trial", tid, "--out", tmp_path / "v.avi"],
        "no_extension": [sweep, "--trial", tid, "--out", tmp_path / "v"],
        "out_a_folder": [sweep, "--trial", tid, "--out", empty],
        "not_a_sweep_folder": [empty, "--trial", tid, "--out", tmp_path / "v.gif"],
        "results_a_file": [tmp_path / "a_file", "--trial", tid, "--out", tmp_path / "v.gif"],
        "results_missing": [tmp_path / "nope", "--trial", tid, "--out", tmp_path / "v.gif"],
        "fps_zero": [sweep, "--trial", tid, "--out", tmp_path / "v.gif", "--fps", "0"],
        "tiny_frame": [sweep, "--trial", tid, "--out", tmp_path / "v.gif", "--width", "4"],
        "foreign_video": [sweep, "--trial", tid, "--out", _foreign(tmp_path / "mine.mp4")],
        "symlink": [sweep, "--trial", tid, "--out", _link(tmp_path)],
    }[case]


def _foreign(path):
    path.write_bytes(b"someone's own video")
    return path


def _link(tmp_path):
    (tmp_path / "target.gif").write_bytes(b"GIF89a")
    (tmp_path / "link.gif").symlink_to(tmp_path / "target.gif")
    return tmp_path / "link.gif"


BAD = [
    "unknown_id",
    "short_id",
    "extension_avi",
    "no_extension",
    "out_a_folder",
    "not_a_sweep_folder",
    "results_a_file",
    "results_missing",
    "fps_zero",
    "tiny_frame",
    "foreign_video",
    "symlink",
]


@pytest.mark.parametrize("case", BAD)
def test_bad_input_is_one_line_and_writes_nothing(case, sweep, capsys, tmp_path):
    args = _bad(case, sweep, tmp_path)
    before = {(p.name, p.read_bytes() if p.is_file() else b"") for p in tmp_path.iterdir()}
    code, _, err = run(["replay", *args], capsys)
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in err
    assert {(p.name, p.read_bytes() if p.is_file() else b"") for p in tmp_path.iterdir()} == before


@pytest.mark.parametrize("change", ["config", "urdf_path"])
def test_a_trial_whose_config_changed_is_refused(change, sweep, capsys, tmp_path):
    import shutil

    copy = tmp_path / "sw"
    shutil.copytree(sweep, copy)
    man = json.loads((copy / "manifest.json").read_text())
    if change == "config":
        man["config"]["world"]["ground_friction"] = 0.5
    else:  # another robot file
        alt = tmp_path / "other.urdf"
        alt.write_text(open(man["config"]["robot"]["urdf"]).read() + "\n<!-- changed -->\n")
        man["config"]["robot"]["urdf"] = str(alt)
    (copy / "manifest.json").write_text(json.dumps(man))
    code, _, err = run(["replay", copy, "--trial", _row(sweep).trial_id, "--out",
                        tmp_path / "v.gif"], capsys)  # fmt: skip
    assert code == 2 and "was run with another config" in err
    assert not (tmp_path / "v.gif").exists()


@pytest.mark.parametrize(
    ("ids", "asked", "found"),
    [
        (["abcdef12", "abcd9999"], "abcdef", "abcdef12"),
        (["abcdef12", "abcd9999"], "abcd9999", "abcd9999"),
        (["abcdef12", "abcd9999"], "abcd", None),  # the start of two
        (["abcdef12"], "abc", None),  # too short to name a trial
    ],
)
def test_a_trial_is_named_by_its_id_or_a_unique_start(ids, asked, found, tmp_path):
    pd.DataFrame({"trial_id": ids, "gait": "rolling"}).to_parquet(tmp_path / "trials.parquet")
    if found is None:
        with pytest.raises(R.ReplayError):
            R.find_trial(tmp_path, asked)
    else:
        assert R.find_trial(tmp_path, asked)[0].trial_id == found


def test_figures_replay_renders_the_switch_the_figures_show(tmp_path, monkeypatch):
    from cricket_batch.report.switch_figures import pick_switch

    t = pd.DataFrame(
        dict(
            trial_id=["a", "b", "c"], seed=[1, 0, 0], step_height_m=[0.12, 0.24, 0.21],
            switched=[True, True, False], success=[True, True, True],
            energy_ratio_to_oracle=[1.2, 1.5, 1.0],
        )
    )  # fmt: skip
    (tmp_path / "transition").mkdir()
    t.to_parquet(tmp_path / "transition" / "trials.parquet")
    asked = {}

    def fake(folder, trial_id, video, **kw):
        asked.update(folder=folder, trial_id=trial_id)
        video.parent.mkdir(parents=True, exist_ok=True)
        video.write_bytes(b"GIF89a")
        return R.Replay(video, 1, kw["fps"], {})

    monkeypatch.setattr(R, "replay", fake)
    made = R.replay_switch(tmp_path, tmp_path / "figs")
    assert asked == {"folder": tmp_path / "transition", "trial_id": pick_switch(t).trial_id}
    assert asked["trial_id"] == "b" and made == [tmp_path / "figs" / "replay_switch.gif"]
    t.assign(switched=False).to_parquet(tmp_path / "transition" / "trials.parquet")
    assert R.replay_switch(tmp_path, tmp_path / "figs2") == []


@pytest.mark.filterwarnings("ignore::Warning")  # glfw's, where no display and no EGL
def test_mujoco_renders_the_robot_in_the_asked_view(cfg, monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", os.environ.get("MUJOCO_GL", "egl"))
    from cricket_batch.engine import SimError
    from cricket_batch.report.filmstrip import course_camera
    from cricket_batch.study.trial import setup

    mj = cfg.model_copy(update={"sim": cfg.sim.model_copy(update={"engine": "mujoco"})})
    sim, _, world, _ = setup(mj, 0.12, 0, False)
    try:
        cam = course_camera(world, 160, 60)
        try:
            img = sim.render_rgb(cam.eye, cam.target, width=160, height=60, fov_deg=cam.fov_deg)
        except SimError as exc:
            pytest.skip(f"no OpenGL context here: {exc}")
        fovy = float(sim.m.vis.global_.fovy)
    finally:
        sim.close()
    assert img.shape == (60, 160, 3)
    orange = (img[:, :, 0] > 150) & (img[:, :, 1] > 70) & (img[:, :, 2] < 90)  # the links
    assert orange.sum() > 30  # the robot is drawn, at the size of the asked view
    assert fovy == 45.0  # the model's own view angle is restored


@pytest.mark.parametrize("ext", [".gif", ".mp4"])
def test_a_replay_replaces_only_a_replay(ext, tmp_path):
    frames = [np.full((16, 16, 3), v, np.uint8) for v in (0, 128, 255)]
    video = R.write_video(frames, tmp_path / f"v{ext}", fps=2)
    assert R.is_replay_file(video)  # ours: may be written again
    R.write_video(frames, video, fps=2)
    assert R.is_replay_file(video) and len(_frames(video)) == 3
    other = tmp_path / f"other{ext}"
    other.write_bytes(video.read_bytes().replace(R.MARK.encode(), b"x" * len(R.MARK)))
    assert not R.is_replay_file(other)
