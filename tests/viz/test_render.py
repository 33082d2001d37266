"""Rendering, headless (SDL_VIDEODRIVER=dummy from conftest)."""

import os
import shutil
import subprocess
import sys
import time

import numpy as np
import pytest
from PIL import Image

from bvphys.cli import main
from bvphys.errors import BvphysError
from bvphys.model.obstacles import Segment
from bvphys.model.world import World
from bvphys.viz.render import CHASSIS, GOING, LOST, REACHED, Renderer


def test_offscreen_frame_shape_and_dtype():
    r = Renderer(World(), (320, 240))
    r.draw(np.array([[0.5, 0.5, 0.0]]), np.array([[1.0, 2.0]]), None, 1.0, 0.05)
    img = r.rgb_array()
    assert img.shape == (240, 320, 3) and img.dtype == np.uint8


@pytest.mark.parametrize(
    ("size", "extent", "pose", "expected"),
    [
        # 400x300 showing x in [-4, 4], y in [-3, 3]: 50 px per unit, origin at (200, 150),
        # y pointing up: (1.5, -1.0) -> (200 + 75, 150 + 50)
        ((400, 300), (-4.0, 4.0, -3.0, 3.0), (1.5, -1.0), (275.0, 200.0)),
        # the default view of the paper's world, [-3.2, 3.2]^2 in 400x400: 62.5 px per unit
        ((400, 400), None, (1.5, -1.0), (200 + 1.5 * 62.5, 200 + 1.0 * 62.5)),
        # a wide window keeps one scale: [-3.2, 3.2] in 300 px height -> 46.875 px per unit
        ((640, 300), None, (-2.0, 2.0), (320 - 2.0 * 46.875, 150 - 2.0 * 46.875)),
    ],
)
def test_vehicle_appears_at_its_mapped_pixel(size, extent, pose, expected):
    """The expected pixel is worked out by hand from the window size and the view's
    bounds (not from the renderer's own mapping): the chassis outline is centred there."""
    r = Renderer(World(), size, extent=extent)
    r.draw(np.array([[pose[0], pose[1], 0.0]]))
    img = r.rgb_array().astype(int)
    ys, xs = np.nonzero(np.all(img == np.array(CHASSIS), axis=-1))
    keep = ys > 24  # below the status line (white text at the top)
    ys, xs = ys[keep], xs[keep]
    assert xs.size > 0
    near = np.hypot(xs - expected[0], ys - expected[1]) < 20
    assert near.sum() > 0.9 * xs.size  # the outline is there and nowhere else
    assert abs(xs[near].mean() - expected[0]) <= 1.5
    assert abs(ys[near].mean() - expected[1]) <= 1.5


def test_heatmap_brighter_at_the_source_than_in_the_corner():
    r = Renderer(World(), (300, 300))
    r.draw(np.empty((0, 3)))
    img = r.rgb_array().astype(float).sum(axis=-1)
    cx, cy = r.to_screen(np.array([0.3, 0.3]))  # near the source, off its red marker
    assert img[cy, cx] > img[5, 295] + 100


def test_obstacles_are_drawn():
    w = World(obstacles=(Segment((-1.0, -1.0), (-1.0, 1.0), 0.05),))
    r = Renderer(w, (300, 300))
    r.draw(np.empty((0, 3)))
    px, py = r.to_screen(np.array([-1.0, 0.5]))
    assert tuple(r.rgb_array()[py, px]) == (150, 150, 160)


def test_gif_export_has_the_requested_frames(tmp_path):
    out = tmp_path / "a.gif"
    sc = tmp_path / "s.toml"
    sc.write_text("[experiment]\nsigmas = [0.05]\ndurations = [1.0]\n")
    # 1 s at h = 0.05 is 21 poses; fps 20 -> one frame per step -> 21 frames
    assert (
        main(
            [
                "render",
                str(sc),
                "--out",
                str(out),
                "--fps",
                "20",
                "--vehicles",
                "3",
                "--size",
                "160x120",
                "--quiet",
            ]
        )
        == 0
    )
    im = Image.open(out)
    assert im.n_frames == 21
    assert im.size == (160, 120)
    frames = tmp_path / "frames"
    assert (
        main(
            ["render", str(sc), "--out", f"{frames}/", "--fps", "10", "--size", "64x48", "--quiet"]
        )
        == 0
    )
    assert len(list(frames.glob("frame_*.png"))) == 11


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["--out", "x.avi"], "unknown output extension"),
        (["--out", "/proc/nope/a.gif"], "is not writable"),
        (["--out", "a.gif", "--size", "big"], "--size"),
    ],
)
def test_render_bad_input(tmp_path, capsys, monkeypatch, args, fragment):
    monkeypatch.chdir(tmp_path)
    sc = tmp_path / "s.toml"
    sc.write_text("[experiment]\ndurations = [0.2]\n")
    assert main(["render", str(sc), *args, "--quiet"]) == 2
    err = capsys.readouterr().err
    assert fragment in err and len(err.strip().splitlines()) == 1


def test_view_without_display_is_a_clear_error(monkeypatch, capsys):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    with pytest.raises(BvphysError, match="no display"):
        Renderer(World(), render_mode="human")
    assert main(["view", "paper/fig5", "--frames", "2"]) == 2
    assert "no display" in capsys.readouterr().err


def test_live_window_under_a_virtual_display(tmp_path):
    xvfb = shutil.which("Xvfb")
    if xvfb is None:
        pytest.skip("Xvfb is not installed here: cannot start a virtual display")
    disp = ":97"
    proc = subprocess.Popen(
        [xvfb, disp, "-screen", "0", "1024x768x24", "-nolisten", "tcp"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        time.sleep(1.0)
        env = {k: v for k, v in os.environ.items() if k != "SDL_VIDEODRIVER"}
        env.update(DISPLAY=disp, SDL_AUDIODRIVER="dummy")
        run = subprocess.run(
            [
                sys.executable,
                "-m",
                "bvphys",
                "view",
                "paper/fig5",
                "--frames",
                "5",
                "--vehicles",
                "3",
            ],
            env=env,
            capture_output=True,
            text=True,
            timeout=120,
            cwd=tmp_path,
        )
        assert run.returncode == 0, run.stderr
        assert "closed after 5 frames" in run.stdout
    finally:
        proc.terminate()
        proc.wait()


def test_mp4_without_an_encoder_says_so(tmp_path, monkeypatch, capsys):
    import bvphys.viz.video as video

    monkeypatch.setattr(video, "ffmpeg_executable", lambda: None)
    sc = tmp_path / "s.toml"
    sc.write_text("[experiment]\ndurations = [0.2]\n")
    assert main(["render", str(sc), "--out", str(tmp_path / "a.mp4"), "--quiet"]) == 2
    assert "MP4 needs an ffmpeg encoder" in capsys.readouterr().err
    assert not (tmp_path / "a.mp4").exists()


def test_mp4_with_an_encoder(tmp_path):
    from bvphys.viz.video import ffmpeg_executable

    if ffmpeg_executable() is None:
        pytest.skip("no ffmpeg encoder installed (install ffmpeg or imageio-ffmpeg)")
    sc = tmp_path / "s.toml"
    sc.write_text("[experiment]\ndurations = [0.5]\n")
    out = tmp_path / "a.mp4"
    assert main(["render", str(sc), "--out", str(out), "--size", "160x120", "--quiet"]) == 0
    assert out.stat().st_size > 1000


def _frames(out_dir):
    return sorted(out_dir.glob("*.png"))


def test_compare_mode_shows_both_panels_with_their_vehicles(tmp_path):
    """`--compare naive,line`: two panels, each titled with its controller, each showing
    its vehicles (bodies coloured by outcome) on the same starts and noise. The two
    controllers behave differently (issue 23: the test compared two near-identical
    ones): the slow line 0.3 (4 - s) has driven a third as far after 3 s, so the panels'
    vehicles sit elsewhere (their centroids differ by more than 10 px)."""
    from bvphys.io.files import write_json
    from bvphys.model.controllers import LinearController

    w = tmp_path / "line.json"
    write_json(w, LinearController(a=0.3).to_json())
    out = tmp_path / "frames/"
    args = [
        "render",
        "paper/fig5",
        "--compare",
        "naive,line",
        "--weights",
        str(w),
        "--out",
        str(out) + "/",
        "--vehicles",
        "8",
        "--duration",
        "3",
        "--size",
        "640x320",
        "--quiet",
    ]
    assert main(args) == 0
    frames = _frames(out)
    assert len(frames) >= 10
    img = np.asarray(Image.open(frames[-1]).convert("RGB")).astype(int)
    assert img.shape == (320, 640, 3)
    colours = [np.array(c) for c in (REACHED, GOING, LOST)]
    centroids = []
    for half in (img[:, :320], img[:, 320:]):
        body = np.any([np.all(half == c, axis=-1) for c in colours], axis=0)
        body[:40] = False  # not the title and status lines
        assert body.sum() > 8 * 20  # eight vehicles of a readable size
        ys, xs = np.nonzero(body)
        centroids.append(np.array([xs.mean(), ys.mean()]))
    assert np.hypot(*(centroids[0] - centroids[1])) > 10


def test_with_noise_the_vehicles_of_a_frame_spread_out(tmp_path):
    out = tmp_path / "f/"
    assert (
        main(
            [
                "render",
                "paper/fig5",  # kinematic: a world without obstacles
                "--sigma",
                "0.1",
                "--out",
                str(out) + "/",
                "--vehicles",
                "20",
                "--duration",
                "4",
                "--backend",
                "kinematic",
                "--quiet",
            ]
        )
        == 0
    )
    img = np.asarray(Image.open(_frames(out)[-1]).convert("RGB")).astype(int)
    body = np.any([np.all(img == np.array(c), axis=-1) for c in (REACHED, GOING, LOST)], axis=0)
    body[:40] = False
    ys, xs = np.nonzero(body)
    assert xs.std() > 15 and ys.std() > 15  # not all at one spot (the old bug: sigma 0)


@pytest.mark.parametrize(
    ("extra", "fragment"),
    [
        (["--compare", "naive,magic"], "unknown controller 'magic'"),
        (["--compare", "naive,rbf"], "needs --weights"),
        (["--compare", "naive"], "takes 2 to 4 controllers"),
        (["--every", "0"], "--every must be >= 1"),
        (["--sigma", "-1"], "--sigma must be >= 0"),
        (["--duration", "0"], "--duration must be a positive number"),
        (["--start", "1", "2"], "--start: expected 3 arguments"),
    ],
)
def test_render_choices_are_checked_before_anything_is_written(tmp_path, capsys, extra, fragment):
    out = tmp_path / "x.gif"
    assert main(["render", "paper/fig5", "--out", str(out), "--quiet", *extra]) == 2
    err = capsys.readouterr().err
    assert fragment in err and len(err.strip().splitlines()) == 1
    assert not out.exists() and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("backend", ["kinematic", "sde"])
def test_the_live_view_drives_what_simulate_drives(backend):
    """Issue 22: on e0987ed ``bvphys view`` built its steppers without the sensor filter,
    so a filtered controller ran unfiltered in the live window (``render`` filtered it).
    The live run now steps the backends' own ``step``: 40 steps of it equal ``simulate``
    with the same seed, for a filtered and a plain panel side by side; the plain
    controller (the e0987ed behaviour for the filtered one) is far from the filtered run."""
    from bvphys.io.scenario import parse_scenario
    from bvphys.model.controllers import LinearController
    from bvphys.model.filters import SensorFilter
    from bvphys.sim.rollout import simulate
    from bvphys.viz.viewer import LiveRun, Panel, Setup

    sc = parse_scenario({})
    filtered = LinearController(filter=SensorFilter(0.8))
    plain = LinearController()
    st = Setup([Panel("f", filtered), Panel("p", plain)], (-2.8, 1.2, 0.0), 0.1, 2.0, backend)
    live = LiveRun(sc, st, seed=5, vehicles=30)
    for _ in range(40):
        live.advance()
    p0 = np.tile([-2.8, 1.2, 0.0], (30, 1))
    for i, ctrl in enumerate((filtered, plain)):
        rng = np.random.default_rng(np.random.SeedSequence(5))
        roll = simulate(sc.world, ctrl, p0, 2.0, sc.sim.h, rng, sigma=0.1, backend=backend)
        np.testing.assert_allclose(live.states[i].poses, roll.final_poses, atol=1e-9)
        np.testing.assert_array_equal(live.states[i].alive, roll.state.alive)
    gap = np.abs(live.states[0].poses - live.states[1].poses).max()
    assert gap > 1e-2


def test_several_sigmas_render_side_by_side(tmp_path, capsys):
    """Issue 26: --sigma took several values in evaluate but one in render and view. Two
    sigmas give two panels on the same draws: noise-free vehicles stay together, noisy
    ones spread (the panel's own sigma is used)."""
    out = tmp_path / "f/"
    argv = ["render", "paper/fig5", "--sigma", "0", "0.3", "--out", str(out) + "/"]
    argv += ["--vehicles", "20", "--duration", "4", "--size", "640x320", "--quiet"]
    assert main(argv) == 0
    assert "sigma = 0, 0.3" in capsys.readouterr().out
    img = np.asarray(Image.open(_frames(out)[-1]).convert("RGB")).astype(int)
    spreads = []
    for half in (img[:, :320], img[:, 320:]):
        body = np.any(
            [np.all(half == np.array(c), axis=-1) for c in (REACHED, GOING, LOST)], axis=0
        )
        body[:40] = False
        ys, xs = np.nonzero(body)
        spreads.append(xs.std() + ys.std())
    # sigma 0: every vehicle on one spot, so the spread is one drawn body's own: a disk
    # of r = MIN_BODY_PX = 6 px has a pixel sd of r / 2 per axis, 6 for the sum; allowed
    # twice that. Sigma 0.3: spread as at sigma 0.1 in the test above (> 15 px per axis).
    assert spreads[0] < 12 and spreads[1] > 30, spreads
    too_many = ["render", "paper/fig5", "--compare", "naive,line", "--sigma", "0", "0.1", "0.2"]
    assert main([*too_many, "--out", str(tmp_path / "x.gif"), "--quiet"]) == 2
    assert "at most 4 panels" in capsys.readouterr().err


@pytest.mark.parametrize("theta", [0.0, np.pi / 2, np.pi, -2.3, 0.7])
def test_the_heading_line_points_where_the_vehicle_heads(theta):
    """Issue 23: the pixel tests used theta = 0 only, so a mirrored heading passed. The
    dark heading line runs from the body's centre along the heading; on screen y points
    down, so its direction is (cos theta, -sin theta), worked out by hand. A mirrored
    heading (-theta) or a turned one (theta + pi/2) is more than 45 degrees off (twins:
    theta = 0.7 against -0.7 and 0.7 + pi/2 differ by 80 and 90 degrees)."""
    size, extent = (400, 400), (-2.0, 2.0, -2.0, 2.0)  # 100 px per unit, origin (200, 200)
    r = Renderer(World(), size, extent=extent)
    r.draw(np.array([[0.5, -0.5, theta]]))
    img = r.rgb_array().astype(int)
    ys, xs = np.nonzero(np.all(img == 20, axis=-1))  # the heading line's colour
    centre = np.array([200 + 0.5 * 100, 200 + 0.5 * 100])
    near = np.hypot(xs - centre[0], ys - centre[1]) < 40
    v = np.array([xs[near].mean(), ys[near].mean()]) - centre
    angle = np.arctan2(-v[1], v[0])  # back to the world's counter-clockwise angle
    off = abs(np.angle(np.exp(1j * (angle - theta))))
    assert off < np.radians(15), np.degrees(off)
    for wrong in (-theta, theta + np.pi / 2):
        if abs(np.angle(np.exp(1j * (wrong - theta)))) > np.radians(45):
            assert abs(np.angle(np.exp(1j * (angle - wrong)))) > np.radians(30)
