"""The camera simulator: frames of a sender following a TCP path, seen from ``distance``.

``iter_frames`` yields ``(index, t, frame_bgr_uint8)`` in memory; ``render`` writes a video and
its ground truth JSON. Per frame: copy the precomputed background, draw distractors and the
arm on their small bounding regions at several sub-frame instants over the exposure (motion
blur = the average of those drawings), optionally shake the camera, then apply the sensor
(gain, shot + read noise) and an MJPEG round trip. Frame ``i`` is exposed around clip time
``i / fps``; the trajectory starts ``lead_s`` seconds into the clip (the sender holds its
first pose before and its last pose after).
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from vbc_mbc.encoder import Trajectory
from vbc_video.writer import VideoWriteError, open_cv_writer

from vbc_core.params import Range, check_fields, check_table, param, spec
from vbc_core.progress import bar

from .arm import EffectorDrawer, SenderModel
from .background import make_background
from .camera import Camera
from .distractors import Crossing, schedule
from .errors import SimError
from .factors import (
    SceneFactors,
    body_kind,
    dress_people,
    dress_robots,
    make_sender,
    person_style,
    row_weights,
)
from .optics import (
    AutoExposure,
    LensDistortion,
    LensWarp,
    WindowView,
    backdrop_extent,
    warp_backdrop,
)
from .robots import RobotDistractor, robot_schedule
from .senders import ExtraSender, as_spec, clip_end, extra_truth, place, session_truth
from .senders import frame_of as frame_of  # the rule everyone uses (re-exported)
from .sensor import Lighting, Sensor, lighting_preset

log = logging.getLogger(__name__)

def _window_px(value: Any) -> tuple[float, float]:
    """``window_px`` as an ``(x, y)`` pair of finite pixel coordinates within +-1e5."""
    ok = (isinstance(value, (list, tuple)) and len(value) == 2
          and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                  and math.isfinite(v) and abs(v) <= 1e5 for v in value))
    if not ok:
        raise SimError("simulator parameter window_px must be an [x, y] pair of pixel "
                       f"coordinates, got {str(value)[:30]}", "window_px")
    return float(value[0]), float(value[1])


@dataclass(frozen=True)
class SimParams(SceneFactors):
    """Every realism knob of the simulator, with its default (see docs/simulator.md); the
    widened scene factors (arm makes, people, camera angle, lens, shutter, exposure) are
    :class:`~vbc_sim.factors.SceneFactors`'."""

    width: int = param(640, 16, 4096, unit="px")
    height: int = param(480, 16, 4096, unit="px")
    hfov_deg: float = param(60.0, 10.0, 170.0, unit="deg")
    #: Still time before the trajectory starts and after it ends (s).
    lead_s: float = param(1.0, 0.0, 60.0, unit="s")
    tail_s: float = param(1.0, 0.0, 60.0, unit="s")
    #: Clip length when there is no sender (trajectory None), s.
    duration_s: float = param(10.0, 0.0, 3600.0, lo_open=True, unit="s")
    #: Window centre in px; None = chosen from the seed within ``window_jitter`` of the centre.
    window_px: tuple[float, float] | None = None
    window_jitter: float = param(0.12, 0.0, 0.4)
    #: Arm base side: 1 lower right, -1 lower left.
    arm_side: int = 1
    elbow_follow: float = param(0.35, 0.0, 1.0)
    #: A custom sender body (a :class:`~vbc_sim.arm.SenderModel`); None = the UR-like arm.
    sender: SenderModel | None = None
    #: Exposure time (s), None = the lighting preset's; capped at 1/fps.
    exposure_s: float | None = param(None, 0.0, 1.0, kind=float, optional=True, unit="s")
    #: Sub-frame drawings are spaced at most this many px of TCP travel apart (motion blur).
    subsample_px: float = param(0.5, 0.0, 100.0, lo_open=True, unit="px")
    max_subsamples: int = param(16, 1, 256)
    #: Overrides of the lighting preset (None = preset value).
    illumination: float | None = param(None, 0.0, 100.0, kind=float, lo_open=True,
                                       optional=True)
    jpeg_quality: int | None = param(None, 1, 100, kind=int, optional=True)
    read_noise: float | None = param(None, 0.0, 1000.0, kind=float, optional=True)
    #: Multiplies the sensor noise (0 disables it; for tests only).
    noise_scale: float = param(1.0, 0.0, 100.0)
    #: JPEG round trip of each frame (the C270 streams MJPEG).
    compress: bool = param(True)
    #: Bayer (RGGB) colour filter + demosaicing: noise per photosite, as in a real webcam.
    bayer: bool = param(True)
    #: Camera shake: RMS of a mean-reverting random walk of the whole image, px (0 = tripod).
    jitter_px: float = param(0.0, 0.0, 50.0, unit="px")
    #: Fraction of distractors whose body crosses the sender's window row (right behind it).
    distractor_window_fraction: float = param(0.5, 0.0, 1.0)
    #: Fraction of distractors walking between the camera and the sender (they occlude it).
    distractor_front_fraction: float = param(0.0, 0.0, 1.0)
    #: Other robot arms doing pick-and-place behind the sender (straight strokes, stops).
    robots: int = param(0, 0, 20)
    #: Mains flicker of the room light: relative amplitude (0 = steady light) and frequency
    #: (100 Hz under 50 Hz mains), integrated over each exposure; it aliases to a slow beat.
    flicker: float = param(0.0, 0.0, 1.0, hi_open=True)
    flicker_hz: float = param(100.0, 0.0, 1000.0, lo_open=True, unit="Hz")
    #: Lens softness: Gaussian sigma (px) of the optics' blur (0 = pixel-sharp).
    optics_blur_px: float = param(0.8, 0.0, 20.0, unit="px")
    #: Extra drawers called on the end effector at every sub-frame (e.g. an LED).
    effector_drawers: tuple[EffectorDrawer, ...] = ()
    #: Extra margin around the arm's bounding box for what the drawers draw (px).
    effector_margin_px: float = param(0.0, 0.0, 500.0, unit="px")

    def __post_init__(self) -> None:
        check_fields(self, SimError, "simulator parameter")
        if self.arm_side not in (1, -1):
            raise SimError(f"simulator parameter arm_side must be 1 or -1, got {self.arm_side!r}",
                           "arm_side")
        if self.sender is not None and not isinstance(self.sender, SenderModel):
            raise SimError("sender must have bbox_px() and draw() (see vbc_sim.arm.SenderModel)")

    @classmethod
    def from_options(cls, options: dict[str, Any]) -> SimParams:
        """Build from keyword options; unknown names are a :class:`SimError`."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(options) - names)
        if unknown:
            raise SimError(f"unknown simulator option(s): {', '.join(unknown)}", unknown[0])
        opts = dict(options)
        if opts.get("window_px") is not None:
            opts["window_px"] = _window_px(opts["window_px"])
        if "effector_drawers" in opts:
            opts["effector_drawers"] = tuple(opts["effector_drawers"] or ())
        return cls(**opts)

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly fields (drawers by name)."""
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        out["effector_drawers"] = [getattr(d, "__name__", repr(d)) for d in self.effector_drawers]
        out["sender"] = None if self.sender is None else type(self.sender).__name__
        if out["window_px"] is not None:
            out["window_px"] = list(out["window_px"])
        return out


@dataclass
class GroundTruth:
    """What a clip contains, for tests and benchmarks (written as ``<video stem>.json``)."""

    fps: float
    distance: float
    lighting: str
    seed: int
    width: int
    height: int
    frame_count: int
    lead_s: float
    px_per_m: float
    roi_centre_px: list[float]
    meta: dict[str, Any] = field(default_factory=dict)
    lvus: list[int] = field(default_factory=list)
    r_c_px: float | None = None
    d_px: float | None = None
    lvu_px: float | None = None
    #: One entry per symbol: symbol, lvu, direction, t_start, t_end, frame_start, frame_end.
    shifts: list[dict[str, Any]] = field(default_factory=list)
    #: The opening and closing cross: kind, t_start, t_end, frame_start, frame_end.
    toggles: list[dict[str, Any]] = field(default_factory=list)
    #: Every encoder segment with clip times and frames.
    segments: list[dict[str, Any]] = field(default_factory=list)
    distractors: list[dict[str, Any]] = field(default_factory=list)
    #: Other robot arms in view: workspace centre px, depth, scale, base side.
    robots: list[dict[str, Any]] = field(default_factory=list)
    #: TCP position (px, mid-exposure) in every frame; empty without a sender.
    tcp_px: list[list[float]] = field(default_factory=list)
    #: Every sender in view, the first (the fields above) included: window_px, distance,
    #: px_per_m, side, start_s, end_s, lvus, r_c_px, d_px, lvu_px, segments, shifts, toggles
    #: (``vbc_sim.senders``); empty without a sender.
    senders: list[dict[str, Any]] = field(default_factory=list)
    #: The scene factors as drawn for this clip: the sender's make, the window's scale along
    #: its axes under the camera's angle, the homography, per-person styles (docs/simulator.md).
    scene: dict[str, Any] = field(default_factory=dict)
    options: dict[str, Any] = field(default_factory=dict)
    video: str | None = None
    codec: str | None = None

    def to_json(self, indent: int | None = 2) -> str:
        """The ground truth as JSON text."""
        return json.dumps(dataclasses.asdict(self), indent=indent, default=_json_default)

    def write(self, path: str | Path) -> Path:
        """Write :meth:`to_json` to ``path``."""
        path = Path(path)
        path.write_text(self.to_json() + "\n")
        return path

    @classmethod
    def from_json(cls, text: str) -> GroundTruth:
        """Parse what :meth:`to_json` wrote."""
        data = json.loads(text)
        names = {f.name for f in dataclasses.fields(cls)}
        return cls(**{k: v for k, v in data.items() if k in names})

    @classmethod
    def load(cls, path: str | Path) -> GroundTruth:
        """Read a ground-truth JSON file."""
        return cls.from_json(Path(path).read_text())


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if callable(obj):
        return getattr(obj, "__name__", repr(obj))
    raise TypeError(f"not JSON serialisable: {type(obj)}")


def ground_truth_path(video_path: str | Path) -> Path:
    """Where the ground truth of ``video_path`` lives: same folder and stem, ``.json``."""
    return Path(video_path).with_suffix(".json")


#: The scene options (``vbc simulate`` flags), each with its type and range (``vbc_core.params``).
#: Distance: below 0.5 m the symbol circle (r_c = 0.1 m, 111 px at 0.5 m) and the arm's reach
#: around it no longer fit the 480 rows of the frame; beyond 10 m a cross stroke (d = 3.3 cm) is
#: under 2 px, below the decoder's smallest cross (``cross_min_d``, 2.5 px), so nothing there can
#: be decoded. The decoder is benchmarked at 1-5 m (docs/decoder.md). Distractors: each one is
#: drawn on every frame, so the rendering time grows with their number; 50 is far beyond the
#: benchmark's crowds (2).
SCENE_OPTIONS: dict[str, Range] = {
    "distance": spec(3.0, 0.5, 10.0, unit="m"),
    "fps": spec(30.0, 1.0, 240.0, unit="Hz"),
    "distractors": spec(0, 0, 50),
    "seed": spec(0, 0, 2**32 - 1),
}


#: How far behind the sender's window plane the backdrop (the background image) stands, m:
#: beyond the passers-by (up to 3 m behind) and the other arms (up to 2 m), so that under a
#: camera angle it moves less than they do (parallax).
BACKDROP_M = 3.5


class Scene:
    """Everything fixed for one clip, computed once: camera, background, arm, distractors."""

    def __init__(
        self, trajectory: Trajectory | Any | None, *, distance: float = 3.0,
        lighting: str | Lighting | None = "nominal", fps: float = 30.0,
        background: str | Path | None = "texture", distractors: int = 0, seed: int = 0,
        params: SimParams | None = None, also: Sequence[Any] = (),
    ) -> None:
        given = {"distance": distance, "fps": fps, "distractors": distractors, "seed": seed}
        opts = check_table(SCENE_OPTIONS, given, SimError, "simulator option")
        distance, fps, distractors, seed = (opts[k] for k in given)
        p = params or SimParams()
        trajectory = _as_path(trajectory)
        lighting = "nominal" if lighting is None else lighting
        background = "texture" if background is None else background
        self.params, self.trajectory = p, trajectory
        self.distance, self.fps, self.seed = float(distance), float(fps), int(seed)
        self.lighting = lighting_preset(
            lighting, illumination=p.illumination, jpeg_quality=p.jpeg_quality,
            read_noise=p.read_noise, exposure_s=p.exposure_s,
        )
        self.exposure = min(self.lighting.exposure_s, 1.0 / self.fps)
        self.camera = Camera(p.width, p.height, p.hfov_deg)
        self.px_per_m = self.camera.px_per_m(self.distance)
        rng = np.random.default_rng([self.seed, 0x5CE])
        if p.window_px is not None:
            self.window_px = (float(p.window_px[0]), float(p.window_px[1]))
        else:
            jx, jy = rng.uniform(-p.window_jitter, p.window_jitter, 2)
            self.window_px = (p.width / 2 + jx * p.width, p.height / 2 + jy * p.height)
        self.view = WindowView(self.camera.fx, self.distance, self.window_px, p.azimuth_deg,
                               p.elevation_deg, p.roll_deg)
        self.lens = LensDistortion(p.lens_k1, p.lens_k2, self.camera.fx, p.width, p.height)
        self.lens.check()
        self.arm: SenderModel = p.sender or make_sender(p, self.seed)
        self.background = make_background(background, p.width, p.height, self.seed)
        self.background_name = str(background)
        if trajectory is not None:
            self.t0 = float(trajectory.t[0])
            span = trajectory.duration
        else:
            self.t0, span = 0.0, p.duration_s
        self.clip_duration = p.lead_s + span + (p.tail_s if trajectory is not None else 0.0)
        #: The other senders in view (``also``: SenderSpecs or Trajectories), farthest first.
        self.extra_senders: list[ExtraSender] = []
        if also:
            if trajectory is None:
                raise SimError("other senders (also) need a first sender")
            self.extra_senders = sorted(place(
                [as_spec(a) for a in also], seed=self.seed, width=p.width, height=p.height,
                fx=self.camera.fx, first=(self.window_px, self.px_per_m, p.arm_side),
                first_span=(p.lead_s, p.lead_s + span), window_jitter=p.window_jitter),
                key=lambda x: -x.distance)
            self.clip_duration = max(self.clip_duration, clip_end(self.extra_senders, p.tail_s))
        self.frame_count = max(1, int(math.floor(self.clip_duration * self.fps + 1e-9)) + 1)
        self.crossings: list[Crossing] = schedule(
            int(distractors), self.clip_duration, seed=self.seed, fx=self.camera.fx,
            width=p.width, height=p.height, sender_distance=self.distance,
            roi_centre=self.window_px, window_fraction=p.distractor_window_fraction,
            front_fraction=p.distractor_front_fraction,
            near_fraction=p.distractor_near_fraction,
        )
        self.crossings = dress_people(self.crossings, p.people, self.seed)
        self.robots: list[RobotDistractor] = robot_schedule(
            int(p.robots), self.clip_duration, seed=self.seed, fx=self.camera.fx,
            width=p.width, height=p.height, sender_distance=self.distance,
            sender_window_px=self.window_px if trajectory is not None else None,
        )
        self.robots = dress_robots(self.robots, p.robot_arms, self.seed)
        if self.view.oblique:  # one camera: everything in the cell is seen at its angle
            self._view_everything(background)
        self._layers = {
            front: (
                [c for c in self.crossings if c.in_front == front],
                np.array([c.t_start for c in self.crossings if c.in_front == front]),
                np.array([c.t_end for c in self.crossings if c.in_front == front]),
            )
            for front in (False, True)
        }
        #: Lens blur kernel radius; a drawn box is re-blurred from 2 radii around it.
        self._blur_r = int(math.ceil(3.0 * p.optics_blur_px))
        self.background_soft = self._soften(self.background)

    # -- geometry ----------------------------------------------------------------------

    def _view_everything(self, background: str | Path) -> None:
        """Put the other arms, the other senders, the passers-by and the backdrop in the
        camera's oblique view: each is laid out in the fronto-parallel camera's pixels on a
        plane parallel to the window at its own depth, and that plane's map
        (``WindowView.frontal_to_view``) takes it into the view, as one camera would see
        them (parallax included). The backdrop stands ``BACKDROP_M`` behind the window and
        is drawn over all of the region the view shows of it (``backdrop_extent``), so
        what a turned camera sees beyond the fronto-parallel frame is more wall, not a
        mirror image."""
        def warp(depth: float) -> tuple:
            g = self.view.frontal_to_view(depth)
            return tuple(tuple(float(v) for v in row) for row in g)

        self.robots = [dataclasses.replace(r, warp=warp(r.depth)) for r in self.robots]
        self.extra_senders = [dataclasses.replace(x, warp=warp(x.distance))
                              for x in self.extra_senders]
        self.crossings = [dataclasses.replace(c, warp=warp(c.depth_m)) for c in self.crossings]
        g = self.view.frontal_to_view(self.distance + BACKDROP_M)
        p = self.params
        extent = backdrop_extent(g, p.width, p.height)
        wide = make_background(background, p.width, p.height, self.seed, extent)
        self.background = warp_backdrop(wide, g, extent[:2], p.width, p.height)

    def to_px(self, xy: np.ndarray) -> np.ndarray:
        """Window-plane metres -> frame pixels before the lens (the camera's angle included)."""
        return self.view.to_px(xy)

    def clip_time(self, traj_time: float) -> float:
        """Clip time of a trajectory time."""
        return traj_time - self.t0 + self.params.lead_s

    # -- rendering ---------------------------------------------------------------------

    def _soften(self, img: np.ndarray) -> np.ndarray:
        """The lens blur of a whole image (BORDER_REFLECT_101 at the frame edges)."""
        if self.params.optics_blur_px <= 0:
            return img.copy()
        k = 2 * self._blur_r + 1
        return cv2.GaussianBlur(img, (k, k), self.params.optics_blur_px)

    def frames(self) -> Iterator[tuple[int, float, np.ndarray]]:
        """Yield ``(index, t, frame)`` for the whole clip (new arrays, safe to keep)."""
        p = self.params
        jitter_rng = np.random.default_rng([self.seed, 0x717])
        sensor = Sensor(self.lighting, p.width, p.height, noise_scale=p.noise_scale,
                        compress=p.compress, seed=self.seed, bayer=p.bayer)
        sharp = np.empty_like(self.background)
        soft = np.empty_like(self.background)
        shake = np.zeros(2)
        lens = LensWarp(self.lens) if self.lens.active else None
        auto = AutoExposure(p.auto_exposure, p.exposure_drift, self.fps, self.seed)
        for i in range(self.frame_count):
            t = i / self.fps
            np.copyto(sharp, self.background)
            rects = [self._draw_body(sharp, t, r.arm, r.path, 0.0, r.to_px, r.px_per_m)
                     for r in self.robots]
            rects += self._draw_distractors(sharp, t, front=False)
            rects += [self._draw_body(sharp, t, x.arm, x.path, x.offset, x.to_px, x.px_per_m)
                      for x in self.extra_senders if x.distance >= self.distance]
            if self.trajectory is not None:
                rects.append(self._draw_body(
                    sharp, t, self.arm, self.trajectory, self.t0 - p.lead_s, self.to_px,
                    self.px_per_m, p.effector_drawers, p.effector_margin_px))
            rects += [self._draw_body(sharp, t, x.arm, x.path, x.offset, x.to_px, x.px_per_m)
                      for x in self.extra_senders if x.distance < self.distance]
            rects += self._draw_distractors(sharp, t, front=True)
            frame = self._soften_rects(sharp, soft, rects)
            if p.jitter_px > 0:
                frame = self._shake(frame, shake, jitter_rng)
            if lens is not None:
                frame = lens.apply(frame)
            light = self._light(t) * (auto.gain(frame, t) if auto.active else 1.0)
            yield i, t, sensor.apply(frame, i, light)

    def _light(self, t: float) -> float:
        """Relative scene light over the exposure around ``t`` (1.0 without flicker)."""
        a, f = self.params.flicker, self.params.flicker_hz
        if a <= 0:
            return 1.0
        w = 2.0 * math.pi * f
        phase = self.seed % 97 * 0.1
        if self.exposure <= 0:
            return 1.0 + a * math.sin(w * t + phase)
        # mean of 1 + a sin(w s + phase) over [t - e/2, t + e/2]
        e = self.exposure
        return 1.0 + a * math.sin(w * t + phase) * math.sin(w * e / 2) / (w * e / 2)

    def _soften_rects(
        self, sharp: np.ndarray, soft: np.ndarray, rects: list[tuple[int, int, int, int] | None]
    ) -> np.ndarray:
        """The lens blur of ``sharp``: the pre-blurred background plus re-blurred drawn boxes.

        Exact (equal to blurring the whole frame): drawing changes pixels only inside a box,
        so only the box grown by the kernel radius ``r`` changes, and those pixels are blurred
        from a crop grown by ``2 r``, so the crop's own border never reaches them.
        """
        if self.params.optics_blur_px <= 0:
            return sharp
        np.copyto(soft, self.background_soft)
        h, w = sharp.shape[:2]
        r = self._blur_r
        k = 2 * r + 1
        sigma = self.params.optics_blur_px
        for box in rects:
            if box is None:
                continue
            x0, y0, x1, y1 = box
            ex0, ey0 = max(0, x0 - 2 * r), max(0, y0 - 2 * r)
            ex1, ey1 = min(w, x1 + 2 * r), min(h, y1 + 2 * r)
            blurred = cv2.GaussianBlur(sharp[ey0:ey1, ex0:ex1], (k, k), sigma)
            ix0, iy0, ix1, iy1 = max(0, x0 - r), max(0, y0 - r), min(w, x1 + r), min(h, y1 + r)
            soft[iy0:iy1, ix0:ix1] = blurred[iy0 - ey0 : iy1 - ey0, ix0 - ex0 : ix1 - ex0]
        return soft

    def _exposure_times(self, t: float, n: int) -> np.ndarray:
        """``n`` drawing instants over the frame's exposure (every row's, with a rolling
        shutter: its read-out time is added to the span)."""
        ro = self.params.rolling_shutter_s
        if ro > 0:
            return (np.array([t]) if n <= 1 else
                    np.linspace(t - (ro + self.exposure) / 2, t + (ro + self.exposure) / 2, n))
        if n <= 1 or self.exposure <= 0:
            return np.array([t])
        return t + self.exposure * (np.arange(n) / (n - 1) - 0.5)

    def _weights(self, t: float, times: np.ndarray) -> Callable[[int, int], np.ndarray] | None:
        """Per-row weights of the drawings at ``times`` under a rolling shutter (else None)."""
        ro = self.params.rolling_shutter_s
        if ro <= 0 or len(times) <= 1:
            return None
        return lambda y0, y1: row_weights(times, np.arange(y0, y1), t, self.params.height,
                                          self.exposure, ro)

    def _draw_distractors(
        self, frame: np.ndarray, t: float, front: bool
    ) -> list[tuple[int, int, int, int] | None]:
        crossings, starts, ends = self._layers[front]
        if not crossings:
            return []
        half = self.exposure / 2
        active = np.flatnonzero((starts <= t + half) & (ends >= t - half))
        rects = []
        for k in active:
            c = crossings[int(k)]
            blur_px = abs(c.speed_px) * (self.exposure + self.params.rolling_shutter_s)
            n = self._n_sub(blur_px)
            times = self._exposure_times(t, n)
            rects.append(_blur_draw(frame, c.bbox_px(float(times[0]), float(times[-1])), times,
                                    lambda canvas, ox, oy, ts, c=c: c.draw(canvas, ox, oy, ts),
                                    self._weights(t, times)))
        return rects

    def _n_sub(self, travel_px: float) -> int:
        return int(min(self.params.max_subsamples,
                       max(1, math.ceil(travel_px / self.params.subsample_px) + 1)))

    def _draw_body(
        self, frame: np.ndarray, t: float, body: SenderModel, path: Trajectory, offset: float,
        to_px: Callable[[np.ndarray], np.ndarray], px_per_m: float,
        drawers: Sequence[EffectorDrawer] = (), margin_px: float = 0.0,
    ) -> tuple[int, int, int, int] | None:
        """Draw an arm whose TCP follows ``path`` (path time = clip time + ``offset``)."""
        tau = t + offset
        span = self.exposure + self.params.rolling_shutter_s
        probe = path.position(tau + span * np.array([-0.5, -0.25, 0.0, 0.25, 0.5]))
        travel = float(np.sum(np.linalg.norm(np.diff(probe, axis=0), axis=1))) * px_per_m
        times = self._exposure_times(t, self._n_sub(travel))
        tcp = path.position(times + offset)
        box = body.bbox_px(tcp, to_px, px_per_m, 3.0 + margin_px)
        tcp_at = {float(ts): tcp[j] for j, ts in enumerate(times)}
        dt = self.exposure / len(times)

        def draw(canvas: np.ndarray, ox: float, oy: float, ts: float) -> None:
            off = np.array([ox, oy])
            body.draw(canvas, tcp_at[float(ts)], lambda m: to_px(m) - off, px_per_m,
                      ts + offset, drawers, dt)

        return _blur_draw(frame, box, times, draw, self._weights(t, times))

    def _shake(self, frame: np.ndarray, off: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Mean-reverting random walk of the image position (a desk-mounted webcam).

        ``off`` is the walk's state, updated in place.
        """
        a = 0.8
        off *= a
        off += math.sqrt(1 - a * a) * self.params.jitter_px * rng.standard_normal(2)
        m = np.array([[1.0, 0.0, off[0]], [0.0, 1.0, off[1]]], np.float32)
        return cv2.warpAffine(frame, m, (frame.shape[1], frame.shape[0]),
                              flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT101)

    # -- ground truth ------------------------------------------------------------------

    def ground_truth(self, meta: dict[str, Any] | None = None) -> GroundTruth:
        """The facts of this clip (independent of the frames, so it is exact)."""
        p = self.params
        gt = GroundTruth(
            fps=self.fps, distance=self.distance, lighting=self.lighting.name, seed=self.seed,
            width=p.width, height=p.height, frame_count=self.frame_count, lead_s=p.lead_s,
            px_per_m=self.px_per_m,
            roi_centre_px=[float(v) for v in self.lens.distort_points(np.array(self.window_px))],
            meta=dict(meta or {}), options=p.to_dict(),
        )
        gt.options.update(background=self.background_name, exposure_s=self.exposure,
                          lighting=dataclasses.asdict(self.lighting))
        gt.distractors = [
            {"kind": c.kind, "t_start": c.t_start, "t_end": c.t_end, "height_px": c.height_px,
             "crosses_window": c.crosses_window, "in_front": c.in_front} for c in self.crossings
        ]
        gt.robots = [
            {"window_px": [float(v) for v in r.to_px(np.zeros(2))], "depth_m": r.depth,
             "px_per_m": r.px_per_m,
             "side": r.arm.side, "arm": body_kind(r.arm)} for r in self.robots
        ]
        for rec, c in zip(gt.distractors, self.crossings, strict=True):
            rec.update(person_style(c) if c.kind == "person" else {"depth_m": c.depth_m})
        sx, sy = self.view.scale_px_per_m()
        gt.scene = {"arm": body_kind(self.arm), "background": self.background_name,
                    "people": p.people, "px_per_m_x": sx, "px_per_m_y": sy,
                    "lens_zoom": self.lens.zoom,
                    "homography": self.view.homography.round(9).tolist()}
        traj = self.trajectory
        if traj is None:
            return gt
        clip_t = np.arange(self.frame_count) / self.fps
        track = self.to_px(traj.position(clip_t - p.lead_s + self.t0))
        if p.rolling_shutter_s > 0:  # the TCP is seen when its row is read out
            rows = np.clip(track[:, 1], 0, p.height - 1)
            track = self.to_px(traj.position(clip_t + p.rolling_shutter_s * (
                rows / p.height - 0.5) - p.lead_s + self.t0))
        track = self.lens.distort_points(track)
        gt.tcp_px = np.round(track, 2).tolist()
        first = session_truth(traj, self.clip_time, self.fps, self.px_per_m)
        for key in ("lvus", "r_c_px", "d_px", "lvu_px", "segments", "shifts", "toggles"):
            setattr(gt, key, first[key])
        gt.senders = [{"window_px": list(self.window_px), "distance": self.distance,
                       "px_per_m": self.px_per_m, "side": getattr(self.arm, "side", p.arm_side),
                       "start_s": p.lead_s, "end_s": self.clip_time(float(traj.t[-1])),
                       **first}]
        gt.senders += [extra_truth(x, self.fps) for x in
                       sorted(self.extra_senders, key=lambda x: x.start_s)]
        return gt


def _as_path(path: Any) -> Trajectory | None:
    """A Trajectory from anything with ``t`` (N,) and ``xy`` (N, 2) (e.g. an executed path)."""
    if path is None or isinstance(path, Trajectory):
        return path
    if hasattr(path, "t") and hasattr(path, "xy"):
        try:
            return Trajectory(t=np.asarray(path.t), xy=np.asarray(path.xy))
        except ValueError as exc:
            raise SimError(f"invalid path to render: {exc}") from exc
    raise SimError(f"cannot render a {type(path).__name__}: it needs t and xy arrays")


def _blur_draw(
    frame: np.ndarray, box: tuple[float, float, float, float], times: np.ndarray,
    draw: Callable[[np.ndarray, float, float, float], None],
    weights: Callable[[int, int], np.ndarray] | None = None,
) -> tuple[int, int, int, int] | None:
    """Draw at each of ``times`` over the same background crop and average (motion blur).

    ``weights(y0, y1)``, when given (a rolling shutter), says how much each drawing counts in
    each of rows ``y0..y1`` (``(rows, len(times))``) instead of equally.
    Returns the pixel box drawn in (x0, y0, x1, y1), None when it is outside the frame.
    """
    h, w = frame.shape[:2]
    x0, y0 = max(0, int(math.floor(box[0]))), max(0, int(math.floor(box[1])))
    x1, y1 = min(w, int(math.ceil(box[2]))), min(h, int(math.ceil(box[3])))
    if x1 <= x0 or y1 <= y0:
        return None
    crop = frame[y0:y1, x0:x1]
    n = len(times)
    if n == 1:
        canvas = np.ascontiguousarray(crop)
        draw(canvas, float(x0), float(y0), float(times[0]))
        crop[...] = canvas
        return (x0, y0, x1, y1)
    base = crop.copy()
    if weights is not None:
        wts = weights(y0, y1)
        mix = np.zeros(base.shape, np.float32)
        canvas = np.empty_like(base)
        for k, ts in enumerate(times):
            np.copyto(canvas, base)
            draw(canvas, float(x0), float(y0), float(ts))
            mix += canvas * wts[:, k, None, None]
        crop[...] = np.clip(mix + 0.5, 0, 255).astype(np.uint8)
        return (x0, y0, x1, y1)
    canvas = np.empty_like(base)
    acc = np.zeros(base.shape, np.uint16)
    for ts in times:
        np.copyto(canvas, base)
        draw(canvas, float(x0), float(y0), float(ts))
        acc += canvas
    acc += n // 2
    acc //= n
    crop[...] = acc
    return (x0, y0, x1, y1)


def iter_frames(
    trajectory: Trajectory | None, *, distance: float = 3.0, lighting: str = "nominal",
    fps: float = 30.0, background: str | Path = "texture", distractors: int = 0, seed: int = 0,
    also: Sequence[Any] = (), **params: Any,
) -> Iterator[tuple[int, float, np.ndarray]]:
    """Frames ``(index, t, bgr_uint8)`` of a sender following ``trajectory`` (None: no sender).

    ``params`` are :class:`SimParams` fields; ``also``: other senders in view
    (:class:`~vbc_sim.senders.SenderSpec` or Trajectory each). Deterministic for a given seed.
    """
    scene = Scene(trajectory, distance=distance, lighting=lighting, fps=fps,
                  background=background, distractors=distractors, seed=seed,
                  params=SimParams.from_options(params), also=also)
    return scene.frames()


def check_options(**options: Any) -> tuple[dict[str, Any], SimParams]:
    """The scene options (:data:`SCENE_OPTIONS`, checked, defaults filled) and the
    :class:`SimParams` of ``options`` (what :func:`render` and :func:`iter_frames` take
    besides ``lighting``, ``background`` and ``meta``), or a :class:`SimError` naming the key."""
    scene = {k: v for k, v in options.items() if k in SCENE_OPTIONS}
    params = {k: v for k, v in options.items() if k not in SCENE_OPTIONS}
    return (check_table(SCENE_OPTIONS, scene, SimError, "simulator option"),
            SimParams.from_options(params))


def render(
    trajectory: Trajectory | None, out_path: str | Path | None, *,
    meta: dict[str, Any] | None = None, distance: float = 3.0, lighting: str = "nominal",
    fps: float = 30.0, background: str | Path = "texture", distractors: int = 0, seed: int = 0,
    sink: Any = None, truth_path: str | Path | None = None, progress: bool = False,
    also: Sequence[Any] = (), **params: Any,
) -> GroundTruth:
    """Write the clip to ``out_path`` and its :class:`GroundTruth` to ``<stem>.json``.

    ``sink`` (a ``vbc_core.interfaces.FrameSink``, e.g. a ROS 2 bag) also receives every
    frame with its time in seconds; with ``out_path=None`` it is the only output.
    ``truth_path`` overrides where the ground truth goes (needed without ``out_path``);
    ``progress``: a bar on stderr while it renders, on a terminal only. ``also``: other
    senders in view (see :func:`iter_frames`).
    """
    out = Path(out_path) if out_path is not None else None
    if out is None and sink is None:
        raise SimError("nothing to write: give a video path or a frame sink")
    if out is not None:
        if not out.parent.exists():
            raise SimError(f"output folder {out.parent} does not exist")
        if out.suffix.lower() == ".json" or not out.suffix:
            raise SimError("video path needs a video extension (.mkv, .mp4, .avi), "
                           f"got {out.name!r}")
    truth = Path(truth_path) if truth_path is not None else (
        ground_truth_path(out) if out is not None else None)
    if truth is None:
        raise SimError("rendering to a sink alone needs truth_path (where the ground truth goes)")
    scene = Scene(trajectory, distance=distance, lighting=lighting, fps=fps,
                  background=background, distractors=distractors, seed=seed,
                  params=SimParams.from_options(params), also=also)
    gt = scene.ground_truth(meta)
    writer = None
    if out is not None:
        try:
            writer, path, codec = open_cv_writer(out, scene.fps,
                                                 (scene.params.width, scene.params.height))
        except VideoWriteError as exc:
            raise SimError(str(exc)) from None
    try:
        with bar(gt.frame_count, progress, desc="simulate", unit="frame") as pbar:
            for _, t, frame in scene.frames():
                if writer is not None:
                    writer.write(frame)
                if sink is not None:
                    sink.write(frame, t)
                pbar.update(1)
    finally:
        if writer is not None:
            writer.release()
    if writer is not None:
        gt.video, gt.codec = str(path), codec
    gt.write(truth)
    log.info("rendered %d frames to %s", gt.frame_count,
             " and ".join(str(x) for x in (out, sink) if x is not None))
    return gt


def as_trajectory(session: Any, motion: dict[str, Any] | None = None) -> Trajectory | None:
    """Accept a Trajectory, a waypoint CSV path, None, or LVUs (ints / Symbols) to encode."""
    from vbc_mbc.encoder import encode, read_waypoints_csv
    from vbc_mbc.params import MotionParams

    if session is None or isinstance(session, Trajectory):
        return session
    if isinstance(session, (str, Path)):
        return read_waypoints_csv(session)
    if isinstance(session, Sequence):
        return encode(list(session), MotionParams.from_mapping(motion))
    raise SimError(f"cannot simulate a {type(session).__name__}; give LVUs or a Trajectory")
