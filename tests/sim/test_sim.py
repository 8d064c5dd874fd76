"""The camera simulator renders what it claims: sizes, counts, geometry, noise, determinism."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
from vbc_mbc.encoder import Trajectory, encode
from vbc_mbc.params import MotionParams
from vbc_sim import EffectorView, GroundTruth, SimError, ground_truth_path, iter_frames, render
from vbc_sim.camera import Camera
from vbc_sim.plugin import render_session, vbc_simulators
from vbc_sim.render import Scene, SimParams, frame_of

SMALL = {"width": 320, "height": 240}
#: An ideal camera: no noise, no JPEG, no colour mosaic.
CLEAN = {"noise_scale": 0.0, "compress": False, "bayer": False}


def _line(duration: float = 1.0, speed: float = 0.2) -> Trajectory:
    """A straight rest-free sweep through the window centre (any t/xy path must work)."""
    t = np.linspace(0.0, duration, int(duration * 200) + 1)
    x = speed * (t - duration / 2)
    return Trajectory(t=t, xy=np.column_stack([x, np.zeros_like(x)]))


def _frames(*args, **kw) -> list[np.ndarray]:
    return [f for _, _, f in iter_frames(*args, **kw)]


def test_camera_model() -> None:
    cam = Camera()
    assert cam.fx == pytest.approx(320 / np.tan(np.radians(30)))
    assert cam.px_per_m(3.0) * 0.05 == pytest.approx(9.24, abs=0.01)  # one LVU at 3 m
    assert cam.view_size_m(1.0)[0] == pytest.approx(2 * np.tan(np.radians(30)))


def test_frame_size_count_and_times() -> None:
    tr = _line(1.0)
    out = list(iter_frames(tr, fps=20, lead_s=0.5, tail_s=0.25, **SMALL))
    assert len(out) == int(np.floor((0.5 + 1.0 + 0.25) * 20)) + 1
    idx, times, frames = zip(*out, strict=True)
    assert list(idx) == list(range(len(out)))
    assert np.allclose(np.diff(times), 1 / 20)
    assert all(f.shape == (240, 320, 3) and f.dtype == np.uint8 for f in frames)


def test_sender_is_drawn_at_the_expected_place() -> None:
    tr = _line(1.0, speed=0.0)  # holds (0, 0): the TCP sits on the window centre
    scene = Scene(tr, distance=2.0, params=SimParams(window_px=(150.0, 110.0), **SMALL, **CLEAN))
    frame = next(scene.frames())[2]
    empty = next(Scene(None, distance=2.0, params=SimParams(duration_s=0.1, **SMALL,
                                                            **CLEAN)).frames())[2]
    diff = np.abs(frame.astype(int) - empty.astype(int)).sum(axis=2)
    assert diff[110, 150] > 30  # the gripper covers the TCP
    ys, xs = np.nonzero(diff > 30)
    # the whole arm is larger than the tool and reaches away from the TCP
    gripper_px = 0.105 * scene.px_per_m
    assert xs.max() - xs.min() > 2 * gripper_px
    assert ys.max() - ys.min() > 2 * gripper_px


def test_motion_blur_only_while_moving() -> None:
    tr = _line(1.0, speed=0.25)

    def clip(exposure: float) -> tuple[list[np.ndarray], GroundTruth]:
        scene = Scene(tr, distance=1.0, fps=15, params=SimParams(
            exposure_s=exposure, lead_s=0.5, tail_s=0.0, **SMALL, **CLEAN))
        return [f for _, _, f in scene.frames()], scene.ground_truth()

    sharp, gt = clip(0.0)
    blurred, _ = clip(1 / 30)
    assert np.array_equal(sharp[0], blurred[0])  # at rest: identical
    mid = len(sharp) // 2
    # the gripper, moving 4.6 px per exposure along x, is smeared: less horizontal gradient
    u, v = (int(c) for c in gt.tcp_px[mid])
    box = (slice(v - 20, v + 20), slice(u - 40, u + 40))
    gx_sharp = np.abs(np.diff(sharp[mid][box].astype(int), axis=1)).sum()
    gx_blur = np.abs(np.diff(blurred[mid][box].astype(int), axis=1)).sum()
    assert gx_blur < 0.9 * gx_sharp  # measured 0.83


def test_any_object_with_t_and_xy_renders() -> None:
    class Executed:  # e.g. an arm's executed path, starting at an arbitrary time
        t = np.linspace(5.0, 5.5, 51)
        xy = np.zeros((51, 2))

    frames = _frames(Executed(), fps=10, lead_s=0.0, tail_s=0.0, **SMALL)
    assert len(frames) == 6
    with pytest.raises(SimError, match="t and xy"):
        next(iter_frames("not a path", **SMALL))


def test_deterministic_under_seed() -> None:
    tr = _line(0.5)
    kw = dict(fps=15, lead_s=0.1, tail_s=0.1, distractors=1, **SMALL)
    a, b = _frames(tr, seed=3, **kw), _frames(tr, seed=3, **kw)
    c = _frames(tr, seed=4, **kw)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert not np.array_equal(a[0], c[0])


def _noise_stats(lighting: str) -> tuple[float, float]:
    frames = np.stack(_frames(None, lighting=lighting, background="plain", duration_s=0.6,
                              fps=10, compress=False, **SMALL)).astype(np.float64)
    return float(frames.std(axis=0).mean()), float(frames.mean())


@pytest.mark.parametrize("bayer", [True, False])
@pytest.mark.parametrize("lighting", ["nominal", "dim"])
def test_noise_matches_the_sensor_model(lighting: str, bayer: bool) -> None:
    from vbc_sim.sensor import LIGHTING, Sensor

    frames = np.stack(_frames(None, lighting=lighting, background="plain", duration_s=0.6,
                              fps=10, compress=False, bayer=bayer, **SMALL)).astype(np.float64)
    expected = Sensor(LIGHTING[lighting], 8, 8).noise_sd(128)
    sd = frames.std(axis=0, ddof=1)
    if bayer:  # the measured samples: R on even/even, G on even/odd, B on odd/odd photosites
        for rows, cols, ch in ((0, 0, 2), (0, 1, 1), (1, 1, 0)):
            assert sd[rows::2, cols::2, ch].mean() == pytest.approx(expected, rel=0.06)
        assert sd.mean() < 0.9 * expected  # demosaicing interpolates the rest
    else:
        assert sd.mean() == pytest.approx(expected, rel=0.06)
    assert frames.mean() == pytest.approx(128 * LIGHTING[lighting].brightness, abs=0.5)


def test_dim_is_darker_and_noisier() -> None:
    sd_nom, mean_nom = _noise_stats("nominal")
    sd_dim, mean_dim = _noise_stats("dim")
    assert sd_nom > 1.0  # a real sensor is never clean
    assert sd_dim > 1.3 * sd_nom
    assert mean_dim < 0.8 * mean_nom
    # the relative noise (what hides sub-pixel flow) is what really grows
    assert sd_dim / mean_dim > 2 * sd_nom / mean_nom


def test_distractors_cross_the_view_and_pass_behind_the_sender() -> None:
    scene = Scene(None, distance=4.0, distractors=3, seed=1,
                  params=SimParams(duration_s=30.0, **SMALL, **CLEAN))
    cs = scene.crossings
    assert len(cs) >= 6
    assert any(c.crosses_window and not c.in_front for c in cs)
    # bigger than the sender: a person or machine is taller than the whole arm at 4 m
    assert min(c.height_px for c in cs) > 0.3 * scene.px_per_m
    # and it is drawn: a frame during a crossing differs from the empty background
    c = cs[0]
    t = max(0.0, (c.t_start + c.t_end) / 2)
    idx = frame_of(t, scene.fps)
    f = next(frame for i, _, frame in scene.frames() if i == idx)
    diff = np.abs(f.astype(int) - scene.background.astype(int)).sum(axis=2)
    assert (diff > 40).sum() > 50


def test_lens_blur_of_drawn_boxes_equals_a_full_frame_blur() -> None:
    tr = _line(1.0, speed=0.25)
    kw = dict(distance=1.5, distractors=2, seed=5, fps=10)
    soft = Scene(tr, params=SimParams(optics_blur_px=0.8, **SMALL, **CLEAN), **kw)
    sharp = Scene(tr, params=SimParams(optics_blur_px=0.0, **SMALL, **CLEAN), **kw)
    for (_, _, a), (_, _, b) in zip(soft.frames(), sharp.frames(), strict=True):
        assert np.array_equal(a, soft._soften(b))


def test_front_distractors_occlude_the_sender() -> None:
    scene = Scene(None, distance=4.0, distractors=2, seed=2,
                  params=SimParams(duration_s=60.0, distractor_front_fraction=1.0, **SMALL))
    assert scene.crossings and all(c.in_front for c in scene.crossings)
    fx = scene.camera.fx
    assert all(c.height_px > 1.6 * fx / 4.0 for c in scene.crossings if c.kind == "person")


def test_camera_shake_and_flicker_move_a_static_scene() -> None:
    kw = dict(duration_s=0.5, fps=20, seed=1, **SMALL, **CLEAN)
    still = _frames(None, **kw)
    assert all(np.array_equal(still[0], f) for f in still[1:])
    scene = Scene(None, params=SimParams(jitter_px=0.5, duration_s=0.5, **SMALL, **CLEAN))
    shaken = [f for _, _, f in scene.frames()]
    assert not np.array_equal(shaken[0], shaken[5])
    again = [f for _, _, f in scene.frames()]  # a scene replays identically
    assert all(np.array_equal(a, b) for a, b in zip(shaken, again, strict=True))
    kw["fps"] = 30  # 100 Hz light sampled at 30 fps beats (at 20 fps it would alias to DC)
    flick = np.array([f.mean() for f in _frames(None, flicker=0.1, exposure_s=0.0, **kw)])
    assert 0.02 < flick.std() / flick.mean() < 0.1


def test_robot_distractors_work_beside_the_sender() -> None:
    tr = _line(4.0, speed=0.0)
    scene = Scene(tr, distance=3.0, seed=4, params=SimParams(robots=2, **SMALL, **CLEAN))
    assert len(scene.robots) == 2
    for r in scene.robots:
        assert abs(r.window_px[0] - scene.window_px[0]) >= 0.25 * 320 - 1e-9
        assert r.depth > scene.distance
        v = np.linalg.norm(np.diff(r.path.xy, axis=0), axis=1) / np.diff(r.path.t)
        assert v.max() <= 0.25 + 1e-9
        assert (v < 1e-9).any()  # it stops and pauses
    gt = scene.ground_truth()
    assert len(gt.robots) == 2
    frames = []
    for i, _, f in scene.frames():
        if i in (0, 45, 90):
            frames.append(f)
        if i >= 90:
            break
    r = scene.robots[0]
    u, v = (int(c) for c in r.to_px(r.path.position(np.array(0.0))))
    changed = [np.abs(a.astype(int) - b.astype(int)).sum() for a, b in zip(frames, frames[1:],
                                                                         strict=False)]
    assert max(changed) > 0  # the robots move; the sender here holds still
    assert 0 <= u < 320 and 0 <= v < 240


def test_effector_drawer_hook_sees_the_tcp() -> None:
    seen: list[EffectorView] = []

    def led(canvas: np.ndarray, view: EffectorView) -> None:
        seen.append(view)
        cv2.circle(canvas, (int(round(view.u)), int(round(view.v))), 2, (0, 0, 255), -1)

    tr = _line(0.2, speed=0.0)
    frame = _frames(tr, window_px=(100.0, 80.0), effector_drawers=[led], lead_s=0.0,
                    tail_s=0.0, fps=10, **SMALL, **CLEAN)[0]
    assert seen and seen[0].px_per_m > 0
    b, g, r = (int(v) for v in frame[80, 100])
    assert r > 200 and g < 60 and b < 60


def test_led_on_the_end_effector_follows_its_schedule() -> None:
    from vbc_lbc.encoder import LedSchedule
    from vbc_sim.led import led_drawer

    # on for the first 0.5 s of the trajectory, then off
    schedule = LedSchedule(t=np.array([0.0, 0.5]), on=np.array([1, 0]), duration=1.0)
    tr = _line(1.0, speed=0.0)
    kw = dict(window_px=(160.0, 120.0), lead_s=0.0, tail_s=0.0, fps=10, exposure_s=0.1,
              distance=2.0, effector_margin_px=12, **SMALL, **CLEAN)
    lit = _frames(tr, effector_drawers=[led_drawer(schedule)], **kw)
    dark = _frames(tr, **kw)
    glow = [float(np.abs(a.astype(int) - b.astype(int)).sum()) for a, b in zip(lit, dark,
                                                                                strict=True)]
    assert min(glow[1:5]) > 1000  # lit
    assert max(glow[6:]) == 0  # off
    # frames 0 and 5 straddle an edge (exposure [-0.05, 0.05] and [0.45, 0.55]): half lit
    assert 0.3 * glow[1] < glow[5] < 0.8 * glow[1]
    assert 0.3 * glow[1] < glow[0] < 0.8 * glow[1]
    with pytest.raises(SimError):
        led_drawer(object())


def test_render_writes_video_and_ground_truth(tmp_path) -> None:
    lvus = [2, 1, 3]
    tr = encode(lvus, MotionParams(speed=0.25, dwell=0.05))
    gt = render(tr, tmp_path / "clip.mp4", meta={"text": "hi", "lvus": lvus}, fps=8,
                distance=2.5, lead_s=0.2, tail_s=0.2, **SMALL)
    assert gt.video is not None
    cap = cv2.VideoCapture(gt.video)
    n = 0
    while True:
        ok, f = cap.read()
        if not ok:
            break
        assert f.shape == (240, 320, 3)
        n += 1
    cap.release()
    assert n == gt.frame_count
    data = json.loads(ground_truth_path(tmp_path / "clip.mp4").read_text())
    assert data["meta"]["text"] == "hi"
    assert len(data["shifts"]) == len(lvus)
    assert [s["lvu"] for s in data["shifts"]] == lvus
    assert [t["kind"] for t in data["toggles"]] == ["open", "close"]
    frames = [s["frame_start"] for s in data["shifts"]]
    assert frames == sorted(frames) and frames[-1] < gt.frame_count
    px = Camera(320, 240).px_per_m(2.5)
    assert data["lvu_px"] == pytest.approx(0.05 * px)
    assert data["d_px"] == pytest.approx(0.1 / 3 * px)
    back = GroundTruth.load(ground_truth_path(tmp_path / "clip.mp4"))
    assert back.shifts == gt.shifts
    assert len(back.tcp_px) == gt.frame_count
    # the first frames show the TCP at the cross's top tip: d above the window centre
    u0, v0 = gt.roi_centre_px
    assert back.tcp_px[0] == pytest.approx([u0, v0 - gt.d_px], abs=0.01)


def test_ground_truth_frames_match_the_motion() -> None:
    tr = encode([4], MotionParams(speed=0.25))
    scene = Scene(tr, distance=1.5, fps=30, params=SimParams(**SMALL, **CLEAN, lead_s=0.3))
    gt = scene.ground_truth()
    shift = gt.shifts[0]
    frames = {}
    for i, _, f in scene.frames():
        if i >= shift["frame_start"] - 2:
            frames[i] = f
        if i > shift["frame_start"] + 4:
            break
    # inside the arc the picture changes frame to frame; in the dwell before it does not
    moving = np.abs(frames[shift["frame_start"] + 3].astype(int)
                    - frames[shift["frame_start"] + 4].astype(int)).sum()
    still = np.abs(frames[shift["frame_start"] - 2].astype(int)
                   - frames[shift["frame_start"] - 1].astype(int)).sum()
    assert moving > 0 and still == 0


def test_optical_flow_sees_each_cross_stroke_in_its_direction() -> None:
    """End to end: world y up -> image y down, strokes drawn where and when the truth says."""
    tr = encode([1], MotionParams(speed=0.25, dwell=0.1))
    scene = Scene(tr, distance=1.5, fps=30, params=SimParams(lead_s=0.2, **SMALL))
    gt = scene.ground_truth()
    strokes = [s for s in gt.segments if s["kind"] == "tc_open"]
    dis = cv2.DISOpticalFlow_create(cv2.DISOPTICAL_FLOW_PRESET_MEDIUM)
    flows, prev = {}, None
    for i, _, f in scene.frames():
        g = cv2.cvtColor(f, cv2.COLOR_BGR2GRAY)
        if prev is not None:
            fl = dis.calc(prev, g, None)
            u, v = (int(c) for c in gt.tcp_px[i])
            flows[i] = fl[v - 4 : v + 4, u - 4 : u + 4].reshape(-1, 2).mean(axis=0)
        prev = g
        if i > strokes[-1]["frame_end"]:
            break
    for s in strokes:
        meas = np.mean([flows[i] for i in range(s["frame_start"] + 1, s["frame_end"])], axis=0)
        want = np.array([s["end"][0] - s["start"][0], s["start"][1] - s["end"][1]])
        assert meas @ want / (np.linalg.norm(meas) * np.linalg.norm(want)) > 0.9


def test_plugin_spec_and_lvu_session(tmp_path) -> None:
    (spec,) = vbc_simulators()
    assert spec.name == "camera" and "mbc" in spec.modalities
    gt = render_session([1], tmp_path / "s.avi", motion={"speed": 0.25, "dwell": 0.05}, fps=5,
                        lead_s=0.0, tail_s=0.0, **SMALL)
    assert gt.codec == "MJPG" and gt.lvus == [1]


def test_custom_sender_model() -> None:
    class Dot:
        def bbox_px(self, tcp, to_px, px_per_m, margin_px=3.0):
            p = to_px(tcp).reshape(-1, 2)
            return (p[:, 0].min() - 5, p[:, 1].min() - 5, p[:, 0].max() + 5, p[:, 1].max() + 5)

        def draw(self, canvas, tcp, to_px, px_per_m, t=0.0, drawers=(), dt=0.0):
            u, v = to_px(tcp)
            cv2.circle(canvas, (int(round(u)), int(round(v))), 3, (255, 255, 255), -1)

    f = _frames(_line(0.1, 0.0), sender=Dot(), background="plain", window_px=(50.0, 60.0),
                fps=10, lead_s=0.0, tail_s=0.0, optics_blur_px=0.0, **SMALL, **CLEAN)[0]
    assert f[60, 50].min() == 255 and f[10, 10].max() == 128
    with pytest.raises(SimError, match="sender"):
        next(iter_frames(_line(0.1), sender=object(), **SMALL))


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"lighting": "sunset"}, "lighting"),
        ({"bogus": 1}, "unknown simulator option"),
        ({"background": "/nonexistent/bg.png"}, "background"),
        ({"distance": 0.0}, "distance"),
        ({"fps": 0}, "fps"),
        ({"distractors": -1}, "distractors"),
        ({"width": 321, "height": 240}, "even"),
    ],
)
def test_bad_options(kw: dict, match: str) -> None:
    with pytest.raises(SimError, match=match):
        next(iter_frames(_line(0.1), **{**SMALL, **kw}))


def test_render_rejects_a_path_without_video_extension(tmp_path) -> None:
    for name in ("clip.json", "clip"):
        with pytest.raises(SimError, match="extension"):
            render(_line(0.1), tmp_path / name, **SMALL)
    with pytest.raises(SimError, match="folder"):
        render(_line(0.1), tmp_path / "missing" / "clip.mp4", **SMALL)


def test_image_background(tmp_path) -> None:
    img = np.zeros((100, 300, 3), np.uint8)
    img[:, 150:] = 200
    path = tmp_path / "bg.png"
    cv2.imwrite(str(path), img)
    f = _frames(None, background=str(path), duration_s=0.05, fps=10, **SMALL, **CLEAN)[0]
    assert f[:, :100].mean() < 20 and f[:, -100:].mean() > 180
