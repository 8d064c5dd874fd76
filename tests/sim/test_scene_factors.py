"""The widened scene factors change the frames the way they claim to, and only when asked."""

from __future__ import annotations

import math

import numpy as np
import pytest
from vbc_bench.mbc import TIMING_KEYS, by_factor, clip_specs, draw_scene
from vbc_mbc.encoder import Trajectory, encode
from vbc_sim import EffectorView, SimError, iter_frames
from vbc_sim.optics import AutoExposure, LensDistortion
from vbc_sim.people import WalkingPerson
from vbc_sim.render import Scene, SimParams

from vbc_core.bench_messages import split_seed
from vbc_core.cli import main

SMALL = {"width": 320, "height": 240}
#: An ideal camera on a plain wall: no noise, no JPEG, no mosaic, no lens blur.
CLEAN = {"noise_scale": 0.0, "compress": False, "bayer": False, "optics_blur_px": 0.0,
         "exposure_s": 0.0}
GREEN = (0, 255, 0)


def _dot(canvas: np.ndarray, view: EffectorView) -> None:
    """Paints the TCP pure green (an unmistakable marker of where the sender draws it)."""
    import cv2

    cv2.circle(canvas, (int(round(view.u * 16)), int(round(view.v * 16))), 2 * 16, GREEN, -1,
               cv2.LINE_AA, 4)


def _green_centroids(frames: list[np.ndarray]) -> np.ndarray:
    out = []
    for f in frames:
        m = (f[..., 1] > 200) & (f[..., 0] < 60) & (f[..., 2] < 60)
        ys, xs = np.nonzero(m)
        out.append((xs.mean(), ys.mean()) if len(xs) else (np.nan, np.nan))
    return np.array(out)


def _cross_scene(**kw) -> Scene:
    return Scene(encode([1]), distance=1.0, background="plain", seed=3,
                 params=SimParams(**{**SMALL, **CLEAN, "window_px": (160.0, 120.0),
                                     "effector_drawers": (_dot,), "effector_margin_px": 4.0,
                                     **kw}))


def _extent(track: np.ndarray, axis: int) -> float:
    return float(np.nanmax(track[:, axis]) - np.nanmin(track[:, axis]))


@pytest.mark.parametrize("kind,angle,axis", [("azimuth_deg", 35.0, 0),
                                             ("elevation_deg", 20.0, 1)])
def test_camera_angle_foreshortens_the_cross_in_truth_and_pixels(kind, angle, axis):
    """Seen at azimuth a the window's horizontal strokes are cos(a) as long (elevation:
    vertical ones), in the ground truth's TCP track and in the drawn frames alike."""
    flat, tilted = _cross_scene(), _cross_scene(**{kind: angle})
    gt_flat, gt_tilt = flat.ground_truth(), tilted.ground_truth()
    a, b = gt_flat.toggles[0]["frame_start"], gt_flat.toggles[0]["frame_end"]
    truth_f = np.array(gt_flat.tcp_px)[a:b + 1]
    truth_t = np.array(gt_tilt.tcp_px)[a:b + 1]
    ratio = _extent(truth_t, axis) / _extent(truth_f, axis)
    assert ratio == pytest.approx(math.cos(math.radians(angle)), abs=0.03)
    # the other axis barely changes (perspective only)
    assert _extent(truth_t, 1 - axis) / _extent(truth_f, 1 - axis) == pytest.approx(1, abs=0.06)
    frames = [f for i, _, f in tilted.frames() if a <= i <= b]
    seen = _green_centroids(frames)
    assert np.nanmax(np.abs(seen - truth_t)) < 0.6
    assert abs(_extent(seen, axis) - _extent(truth_t, axis)) < 1.0
    assert gt_tilt.options[kind] == angle
    px = "px_per_m_x" if axis == 0 else "px_per_m_y"
    assert gt_tilt.scene[px] / gt_flat.scene[px] == pytest.approx(ratio, abs=0.03)


def test_lens_distortion_moves_points_as_the_model_says():
    """Barrel distortion (k1 < 0) pulls off-centre points in; truth and pixels agree."""
    sc = _cross_scene(lens_k1=-0.2, window_px=(70.0, 60.0))
    gt = sc.ground_truth()
    lens = LensDistortion(-0.2, 0.0, sc.camera.fx, 320, 240)
    assert gt.roi_centre_px == pytest.approx(list(lens.distort_points(np.array([70.0, 60.0]))))
    assert np.hypot(*(np.array(gt.roi_centre_px) - [70.0, 60.0])) > 2  # it does move
    frames = [f for i, _, f in sc.frames() if i % 10 == 0]
    seen = _green_centroids(frames)
    assert np.nanmax(np.abs(seen - np.array(gt.tcp_px)[::10])) < 0.8


def _passer(rolling: float) -> tuple[Scene, np.ndarray]:
    """One frame with a passer-by in the middle of the view, no sender."""
    sc = Scene(None, background="plain", distractors=1, seed=11,
               params=SimParams(**{**SMALL, **CLEAN, "duration_s": 12.0,
                                   "distractor_window_fraction": 1.0,
                                   "rolling_shutter_s": rolling}))
    c = next(c for c in sc.crossings if 0 < (c.t_start + c.t_end) / 2 < 12)
    want = int(round((c.t_start + c.t_end) / 2 * sc.fps))
    frame = next(f for i, _, f in sc.frames() if i == want)
    return sc, frame


def test_rolling_shutter_shears_a_moving_object():
    """Rows are read top to bottom, so a body moving sideways leans by speed x readout."""
    sc0, still = _passer(0.0)
    sc1, sheared = _passer(0.05)
    speed = sc1.crossings[0].speed_px

    def lean(frame: np.ndarray) -> float:
        m = np.any(frame != 128, axis=2)
        rows = np.flatnonzero(m.any(axis=1))
        top, bottom = rows[: len(rows) // 3], rows[-len(rows) // 3:]
        x_top = np.nonzero(m[top])[1].mean()
        x_bot = np.nonzero(m[bottom])[1].mean()
        return (x_bot - x_top) / (bottom.mean() - top.mean())

    expected = speed * 0.05 / 240  # px of shift per row
    assert lean(sheared) - lean(still) == pytest.approx(expected, rel=0.35)
    assert sc1.ground_truth().options["rolling_shutter_s"] == 0.05


def test_a_walking_persons_legs_move_relative_to_its_body():
    sc = Scene(None, background="plain", distractors=1, seed=4,
               params=SimParams(**{**SMALL, **CLEAN, "people": "articulated"}))
    person = next(c for c in sc.crossings if isinstance(c, WalkingPerson))
    ts = np.linspace(person.t_start, person.t_start + 1.5, 40)
    poses = [person.pose(float(t)) for t in ts]
    h = person.height_px
    ankle = np.array([p["near_ankle"][0] - p["hip"][0] for p in poses]) / h
    hand = np.array([p["near_hand"][0] - p["neck"][0] for p in poses]) / h
    hip_y = np.array([p["hip"][1] for p in poses]) / h
    assert np.ptp(ankle) > 0.25  # a stride: feet well ahead of and behind the hip
    assert np.ptp(hand) > 0.1
    assert np.corrcoef(ankle, hand)[0, 1] < -0.5  # the arm swings against its leg
    assert 0.01 < np.ptp(hip_y) < 0.05  # the body bobs a little
    far = np.array([p["far_ankle"][0] - p["hip"][0] for p in poses]) / h
    assert np.corrcoef(ankle, far)[0, 1] < -0.5  # the legs alternate
    gt = sc.ground_truth()
    assert any(d.get("style") == "articulated" for d in gt.distractors)


def test_auto_exposure_answers_a_bright_object_with_a_lag():
    ae = AutoExposure(strength=1.0, drift=0.0, fps=30.0, seed=0)
    dark, bright = np.full((48, 64, 3), 60, np.uint8), np.full((48, 64, 3), 120, np.uint8)
    assert ae.gain(dark, 0.0) == pytest.approx(1.0)
    gains = [ae.gain(bright, i / 30) for i in range(1, 91)]
    assert 0.9 < gains[0] < 1.0  # it starts to follow at once, but not all the way
    assert gains[-1] == pytest.approx(61 / 121, abs=0.02)  # 3 s later it has compensated
    drift = AutoExposure(strength=0.0, drift=0.2, fps=30.0, seed=1)
    g = [drift.gain(dark, t) for t in np.arange(0, 30, 0.5)]
    assert 0.1 < np.ptp(g) < 0.45 and np.max(np.abs(np.diff(g))) < 0.05  # slow wander


def test_exposure_drift_changes_frame_levels_only_when_asked():
    def levels(**kw) -> np.ndarray:
        return np.array([f.mean() for i, _, f in iter_frames(
            None, background="plain", duration_s=8.0, **SMALL, **CLEAN, **kw) if i % 30 == 0])

    assert np.ptp(levels()) == 0
    assert np.ptp(levels(exposure_drift=0.3)) > 10


@pytest.mark.parametrize("arm", ["ur", "industrial", "cobot"])
def test_each_arm_make_is_drawn_shaded_in_its_colours(arm):
    sc = Scene(encode([1]), distance=1.5, background="plain", seed=2,
               params=SimParams(**{**SMALL, **CLEAN, "arm": arm}))
    frame = next(f for i, _, f in sc.frames() if i == 0)
    m = np.any(frame != 128, axis=2)
    assert m.mean() > 0.03
    b, _g, r = (frame[..., k][m].astype(float).mean() for k in range(3))
    grey = frame.astype(float).mean(axis=2)[m]
    assert np.std(grey) > 20  # shading, highlights, dark rings: not a flat shape
    if arm == "industrial":
        assert r > b + 40  # orange
    elif arm == "cobot":
        assert np.percentile(grey, 75) > 200  # white
    assert sc.ground_truth().scene["arm"] == arm


def test_random_arm_and_room_are_seeded_and_recorded():
    def make(seed: int) -> tuple[str, np.ndarray]:
        sc = Scene(encode([1]), seed=seed, background="room",
                   params=SimParams(**SMALL, arm="random", noise_scale=0.0))
        return sc.ground_truth().scene["arm"], sc.background

    kinds = {make(s)[0] for s in range(12)}
    assert kinds == {"ur", "industrial", "cobot"}
    a, b = make(5), make(5)
    assert a[0] == b[0] and np.array_equal(a[1], b[1])
    assert not np.array_equal(make(6)[1], a[1])
    room = a[1].astype(float).mean(axis=2)
    assert np.abs(np.diff(room, axis=1)).mean() > 1.0  # fine texture, not flat paint


def test_every_factor_at_once_is_deterministic_per_seed():
    wide = {**draw_scene(7, 2), "distractor_near_fraction": 1.0}
    background = wide.pop("background")
    for key in TIMING_KEYS:  # the sender's timing is the bench's, not a simulator option
        wide.pop(key)

    path = Trajectory(t=np.linspace(0, 0.5, 51), xy=np.column_stack(
        [np.linspace(0, 0.1, 51), np.zeros(51)]))

    def frames(seed: int) -> list[np.ndarray]:
        return [f for i, _, f in iter_frames(path, seed=seed, distractors=2, lead_s=0.2,
                                             tail_s=0.2, background=background, **SMALL,
                                             **wide) if i % 3 == 0]

    a, b, c = frames(1), frames(1), frames(2)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert not all(np.array_equal(x, y) for x, y in zip(a, c, strict=True))


def test_people_right_behind_the_sender_are_just_behind_its_window():
    sc = Scene(encode([1]), distance=3.0, distractors=3, seed=1,
               params=SimParams(**SMALL, distractor_near_fraction=1.0))
    behind = [d for d in sc.ground_truth().distractors if not d["in_front"]]
    assert behind and all(3.15 <= d["depth_m"] <= 3.5 and d["crosses_window"] for d in behind)


@pytest.mark.parametrize("kw,key", [
    ({"azimuth_deg": 61.0}, "azimuth_deg"), ({"elevation_deg": -46.0}, "elevation_deg"),
    ({"roll_deg": 20.0}, "roll_deg"), ({"lens_k1": 0.5}, "lens_k1"),
    ({"rolling_shutter_s": -0.01}, "rolling_shutter_s"), ({"auto_exposure": 1.5}, "auto_exposure"),
    ({"arm": "kuka"}, "arm"), ({"people": "zombies"}, "people"),
    ({"distractor_near_fraction": float("nan")}, "distractor_near_fraction"),
])
def test_factor_bounds_are_refused_in_one_line(kw, key):
    with pytest.raises(SimError) as err:
        SimParams.from_options(kw)
    assert key in str(err.value) and "\n" not in str(err.value)


def test_simulate_refuses_a_factor_out_of_range_in_one_line(capsys, tmp_path):
    code = main(["simulate", "Atomic -> Halt", "--out", str(tmp_path / "x.mkv"),
                 "--azimuth", "75"])
    err = capsys.readouterr().err
    assert code != 0 and "azimuth_deg" in err and err.count("\n") == 1
    assert not (tmp_path / "x.mkv").exists()


def test_the_bench_draws_scenes_per_clip_and_split():
    msgs = [("M01", [1, 2], "")]
    dev = clip_specs(msgs, (1.0, 3.0), split_seed("dev"))
    val = clip_specs(msgs, (1.0, 3.0), split_seed("validation"))
    assert [s["scene"] for s in dev] == [s["scene"] for s in clip_specs(msgs, (1.0, 3.0), 0)]
    assert len({str(s["scene"]) for s in dev}) == len(dev)
    assert not {str(s["scene"]) for s in dev} & {str(s["scene"]) for s in val}
    for s in dev + val:
        sc = s["scene"]
        assert abs(sc["azimuth_deg"]) <= 40 and abs(sc["elevation_deg"]) <= 20
        SimParams.from_options({k: v for k, v in sc.items()
                                if k != "background" and k not in TIMING_KEYS})
        assert (sc["distractor_near_fraction"] > 0) <= (s["distractors"] > 0)
    assert all(s["scene"] == {} for s in clip_specs(msgs, (1.0,), 0, scenes="narrow"))


def test_per_factor_breakdown_groups_clips():
    def clip(ok: bool, az: float, arm: str, behind: bool) -> dict:
        return {"message_ok": ok, "correct": 2 if ok else 1, "shifts": 2,
                "scene": {"arm": arm, "azimuth_deg": az, "elevation_deg": 3.0,
                          "background": "room", "people_behind": behind,
                          "people_in_front": False, "robots": 0}}

    got = by_factor([clip(True, 5, "ur", False), clip(False, -35, "ur", True),
                     clip(True, 25, "cobot", True), {"message_ok": True, "correct": 1,
                                                     "shifts": 1}])
    assert got["arm"]["ur"] == {"clips": 2, "messages_ok": 1, "message_accuracy": 50.0,
                                "shift_accuracy": 75.0}
    assert set(got["azimuth_deg"]) == {"0-10", "20-30", "30-40"}
    assert got["people_behind"]["yes"]["clips"] == 2


def test_defaults_render_the_narrow_scene():
    """A clip made without any factor is the one it always was (the options are opt-in)."""
    tr = Trajectory(t=np.linspace(0, 1, 101), xy=np.column_stack([np.linspace(0, 0.1, 101),
                                                                   np.zeros(101)]))
    base = [f for _, _, f in iter_frames(tr, **SMALL, seed=3)]
    same = [f for _, _, f in iter_frames(tr, **SMALL, seed=3, arm="flat", people="simple",
                                         azimuth_deg=0.0, lens_k1=0.0, rolling_shutter_s=0.0,
                                         auto_exposure=0.0, exposure_drift=0.0)]
    assert all(np.array_equal(a, b) for a, b in zip(base, same, strict=True))


def test_a_lens_that_folds_over_inside_the_frame_is_refused():
    with pytest.raises(SimError, match="folds over") as err:
        Scene(encode([1]), params=SimParams(**SMALL, lens_k1=-0.3, lens_k2=-0.1))
    assert "\n" not in str(err.value)


def _drawn_box(frame: np.ndarray, empty: np.ndarray) -> tuple[int, int, int, int]:
    """The bounding box (x0, y0, x1, y1) of the pixels a frame draws over the empty view."""
    ys, xs = np.nonzero(np.abs(frame.astype(int) - empty.astype(int)).max(axis=-1) > 8)
    return int(xs.min()), int(ys.min()), int(xs.max()) + 1, int(ys.max()) + 1


def _no_sender(seed: int = 4, **kw) -> Scene:
    return Scene(None, distance=2.0, background="plain", seed=seed,
                 params=SimParams(**{**SMALL, **CLEAN, "window_px": (160.0, 120.0),
                                     "duration_s": 4.0, **kw}))


def _frame(scene: Scene, index: int) -> np.ndarray:
    for i, _, f in scene.frames():
        if i == index:
            return f
    raise AssertionError(index)


def test_other_arms_are_seen_at_the_cameras_angle():
    """One camera: another arm's workspace plane is parallel to the sender's window plane,
    so its horizontal lines meet the window's at the same vanishing point, and it is
    foreshortened (horizontal metres shorter than vertical ones), in its drawing and truth."""
    flat, tilted = _no_sender(robots=1), _no_sender(robots=1, azimuth_deg=40.0)
    r_flat, r_tilt = flat.robots[0], tilted.robots[0]
    far = np.array([-1.0e5, 0.0])  # the direction whose vanishing point is in front
    assert np.allclose(r_tilt.to_px(far), tilted.to_px(far), atol=0.5)
    e = 0.05
    pts = r_tilt.to_px(np.array([[0.0, 0.0], [e, 0.0], [0.0, e]]))
    ratio = np.linalg.norm(pts[1] - pts[0]) / np.linalg.norm(pts[2] - pts[0])
    assert 0.55 < ratio < 0.9
    assert np.allclose(flat.ground_truth().robots[0]["window_px"], r_flat.window_px)
    assert np.allclose(tilted.ground_truth().robots[0]["window_px"], pts[0])
    empty = _frame(_no_sender(), 30)
    a, b = _drawn_box(_frame(flat, 30), empty), _drawn_box(_frame(tilted, 30), empty)
    assert a != b  # the arm is drawn where the turned camera sees it


@pytest.mark.parametrize("seed,kind,people", [(0, "machine", "simple"),
                                               (2, "person", "articulated")])
def test_passers_by_are_seen_at_the_cameras_angle(seed, kind, people):
    """A passer-by is drawn through the view's map of its own plane: seen at azimuth 40 deg
    it is where and as big as that map puts it, and a rigid cart in the middle of the view
    is narrower for its height by about cos(40 deg) = 0.77, as the sender's window is."""
    def seen(az: float) -> tuple[tuple[int, int, int, int], tuple[float, ...]]:
        sc = Scene(None, distance=2.0, background="plain", seed=seed, distractors=1,
                   params=SimParams(**SMALL, **CLEAN, window_px=(160.0, 120.0),
                                    duration_s=4.0, people=people, azimuth_deg=az,
                                    distractor_window_fraction=1.0))
        c = sc.crossings[0]
        assert c.kind == kind
        # the frame in which it is seen in the middle (on the optical axis)
        index = min(range(sc.frame_count), key=lambda i: abs(
            sum(c.bbox_px(i / 30.0, i / 30.0)[0::2]) / 2 - 160.0))
        drawn = _drawn_box(_frame(sc, index), _frame(_no_sender(seed=seed, azimuth_deg=az),
                                                     index))
        return drawn, c.bbox_px(index / 30.0, index / 30.0)

    def aspect(box: tuple[float, ...]) -> float:
        return (box[2] - box[0]) / (box[3] - box[1])

    (flat, _), (turned, where) = seen(0.0), seen(40.0)
    # drawn inside the box the view's map gives, and filling most of its height
    assert where[0] - 1 <= turned[0] and turned[2] <= where[2] + 1
    assert turned[3] - turned[1] > 0.6 * (where[3] - where[1] - 4)
    if kind == "machine":
        assert 0.65 < aspect(turned) / aspect(flat) < 0.9


@pytest.mark.parametrize("kind,axis", [("azimuth_deg", 0), ("elevation_deg", 1)])
def test_the_backdrop_is_a_plane_seen_by_the_same_camera(tmp_path, kind, axis):
    """A backdrop of vertical stripes seen at an azimuth keeps its stripes vertical (a plane
    turned about the vertical axis), its stripes foreshortened; elevation: horizontal ones."""
    import cv2

    stripes = np.full((240, 320, 3), 200, np.uint8)
    if axis == 0:
        stripes[:, ::16] = 40
    else:
        stripes[::16, :] = 40
    path = tmp_path / "stripes.png"
    cv2.imwrite(str(path), stripes)

    def backdrop(angle: float) -> np.ndarray:
        sc = Scene(None, distance=2.0, background=path, seed=1,
                   params=SimParams(**SMALL, **CLEAN, window_px=(160.0, 120.0),
                                    duration_s=0.1, **{kind: angle}))
        img = sc.background.astype(float).mean(axis=-1)
        return img if axis == 0 else img.T

    flat, turned = backdrop(0.0), backdrop(30.0)
    assert not np.array_equal(flat, turned)
    # every row of the turned backdrop is the same profile: the stripes stay straight
    assert np.abs(turned[20] - turned[-20]).mean() < 3.0
    dark = (turned[len(turned) // 2] < 120).astype(int)
    edges = int(np.sum(np.diff(dark) == 1))
    assert edges > int(np.sum(np.diff((flat[len(flat) // 2] < 120).astype(int)) == 1))
