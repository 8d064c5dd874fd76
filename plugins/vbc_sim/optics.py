"""Camera geometry and read-out beyond the ideal fronto-parallel pinhole.

A receiver's camera is rarely square to the sender's window: it sits off to a side
(azimuth), above or below (elevation) and is not level (roll), its cheap lens bends straight
lines (radial distortion), its CMOS sensor reads rows one after another (rolling shutter) and
its auto exposure hunts. Each is a per-clip precomputation here, so the per-frame cost is a
matrix product for points, one ``cv2.remap`` for the lens and a few extra sub-frame drawings
for the shutter:

* :class:`WindowView`: the one camera every object is seen through. The cell (the window
  plane and every plane parallel to it: the other arms' workspaces, the passers-by, the
  backdrop) is seen at ``azimuth_deg`` / ``elevation_deg`` (the cell rotated about the
  vertical and horizontal axes through the window centre, i.e. the camera orbiting it) and
  ``roll_deg`` (the image rotated about the window centre). ``homography`` maps window-plane
  metres to frame pixels; ``frontal_to_view(depth_m)`` maps the fronto-parallel camera's
  pixels of the plane ``depth_m`` from the camera to this view's, which is how objects drawn
  in fronto-parallel pixels (people, other arms, the backdrop) are put in the same view. The
  window centre stays at ``window_px``; at azimuth ``a`` a horizontal metre near the centre
  is ``cos(a)`` of a fronto-parallel one.
* :class:`LensDistortion`: Brown's radial model ``x_d = x_u (1 + k1 r^2 + k2 r^4)`` in
  normalised coordinates (``r`` in units of the focal length), applied to whole frames by a
  precomputed inverse map and to ground-truth points by the forward formula; under barrel
  distortion the frame is magnified just enough that its border shows rendered scene.
* :func:`row_times`: the read-out time of each row (rolling shutter), centred on the frame time.
* :class:`AutoExposure`: a gain that drifts slowly and answers a change of the scene's mean
  brightness (a bright object entering) with a first-order lag, as webcams' auto exposure does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from .errors import SimError


@dataclass(frozen=True)
class WindowView:
    """Window-plane metres (x right, y up, origin the window centre) -> frame pixels."""

    fx: float
    distance: float
    window_px: tuple[float, float]
    azimuth_deg: float = 0.0
    elevation_deg: float = 0.0
    roll_deg: float = 0.0

    @property
    def oblique(self) -> bool:
        """Whether this differs from the fronto-parallel view (a pure scale and shift)."""
        return bool(self.azimuth_deg or self.elevation_deg or self.roll_deg)

    @property
    def homography(self) -> np.ndarray:
        """The 3x3 matrix ``H`` with ``[u, v, 1] ~ H [x, y, 1]`` (window-plane metres)."""
        return self.plane_homography(self.distance)

    def plane_homography(self, depth_m: float) -> np.ndarray:
        """``H`` of the plane parallel to the window plane ``depth_m`` from the camera (along
        the window's normal), in metres about the point the fronto-parallel camera sees at
        ``window_px``: the cell rotates about the window centre, so the other planes move
        (parallax) as well as turn."""
        az, el = math.radians(self.azimuth_deg), math.radians(self.elevation_deg)
        ry = np.array([[math.cos(az), 0.0, math.sin(az)], [0.0, 1.0, 0.0],
                       [-math.sin(az), 0.0, math.cos(az)]])
        rx = np.array([[1.0, 0.0, 0.0], [0.0, math.cos(el), -math.sin(el)],
                       [0.0, math.sin(el), math.cos(el)]])
        r = ry @ rx
        # camera coordinates (x right, y up, z forward) of the plane's point (x, y):
        # x r1 + y r2 + (depth - D) r3 + D z (the cell turned about the window centre)
        origin = (depth_m - self.distance) * r[:, 2] + np.array([0.0, 0.0, self.distance])
        plane = np.column_stack([r[:, 0], r[:, 1], origin])
        # pinhole with the principal point at the window centre, image y pointing down
        k = np.array([[self.fx, 0.0, 0.0], [0.0, -self.fx, 0.0], [0.0, 0.0, 1.0]])
        c, s = math.cos(math.radians(self.roll_deg)), math.sin(math.radians(self.roll_deg))
        u0, v0 = self.window_px
        roll = np.array([[c, -s, u0], [s, c, v0], [0.0, 0.0, 1.0]])
        h = roll @ k @ plane
        return h / h[2, 2]

    def frontal_to_view(self, depth_m: float) -> np.ndarray | None:
        """The 3x3 map from the fronto-parallel camera's pixels of the plane ``depth_m`` from
        the camera to this view's pixels; None when the view is fronto-parallel (identity)."""
        if not self.oblique:
            return None
        s = self.fx / depth_m
        frontal = np.array([[s, 0.0, self.window_px[0]], [0.0, -s, self.window_px[1]],
                            [0.0, 0.0, 1.0]])
        g = self.plane_homography(depth_m) @ np.linalg.inv(frontal)
        return g / g[2, 2]

    def to_px(self, xy: np.ndarray) -> np.ndarray:
        """Window-plane metres ``(..., 2)`` -> frame pixels ``(..., 2)``."""
        xy = np.asarray(xy, np.float64)
        if not self.oblique:
            s = self.fx / self.distance
            return np.stack([self.window_px[0] + s * xy[..., 0],
                             self.window_px[1] - s * xy[..., 1]], axis=-1)
        h = self.homography
        x, y = xy[..., 0], xy[..., 1]
        w = h[2, 0] * x + h[2, 1] * y + h[2, 2]
        return np.stack([(h[0, 0] * x + h[0, 1] * y + h[0, 2]) / w,
                         (h[1, 0] * x + h[1, 1] * y + h[1, 2]) / w], axis=-1)

    def scale_px_per_m(self) -> tuple[float, float]:
        """Pixels per metre along the plane's x and y axes at the window centre."""
        e = 1e-4
        p0, px, py = self.to_px(np.array([[0.0, 0.0], [e, 0.0], [0.0, e]]))
        return (float(np.linalg.norm(px - p0) / e), float(np.linalg.norm(py - p0) / e))


#: Mapped coordinates are clipped to this many px: a point the view puts behind the camera
#: or near its horizon must not overflow OpenCV's fixed-point drawing.
FAR_PX = 1.0e5


def map_points(h: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Pixels ``pts`` ``(..., 2)`` through the homography ``h`` (clipped to +-1e5 px)."""
    pts = np.asarray(pts, np.float64)
    x, y = pts[..., 0], pts[..., 1]
    w = h[2, 0] * x + h[2, 1] * y + h[2, 2]
    w = np.where(w > 1e-6, w, 1e-6)  # behind the camera: far away, off the frame
    out = np.stack([(h[0, 0] * x + h[0, 1] * y + h[0, 2]) / w,
                    (h[1, 0] * x + h[1, 1] * y + h[1, 2]) / w], axis=-1)
    return np.clip(out, -FAR_PX, FAR_PX)


def plane_px(window_px: tuple[float, float], px_per_m: float, xy: np.ndarray,
             warp: Any = None) -> np.ndarray:
    """Metres ``(..., 2)`` on a plane parallel to the window plane (x right, y up, about the
    point the fronto-parallel camera sees at ``window_px``, ``px_per_m`` px per metre there)
    -> frame pixels of the view whose map of that plane is ``warp`` (None: fronto-parallel)."""
    xy = np.asarray(xy, np.float64)
    out = np.stack([window_px[0] + px_per_m * xy[..., 0],
                    window_px[1] - px_per_m * xy[..., 1]], axis=-1)
    return out if warp is None else map_points(np.asarray(warp, np.float64), out)


def local_scale(h: np.ndarray, pt: tuple[float, float]) -> float:
    """How much ``h`` magnifies lengths at pixel ``pt`` (the root of its Jacobian's
    determinant): what a drawing's line widths and radii are multiplied by."""
    e = 0.5
    p0, px, py = map_points(h, np.array([pt, (pt[0] + e, pt[1]), (pt[0], pt[1] + e)]))
    a, b = px - p0, py - p0
    return float(math.sqrt(abs(a[0] * b[1] - a[1] * b[0])) / e)


#: The most a backdrop is drawn beyond the frame, in frame sizes each side: near a view's
#: horizon the region it shows grows without bound.
BACKDROP_REACH = 3.0


def backdrop_extent(h: np.ndarray, width: int, height: int) -> tuple[int, int, int, int]:
    """The region ``(x0, y0, x1, y1)`` of a fronto-parallel backdrop (frame pixels) that the
    view ``h`` (``frontal_to_view``) shows in its ``width`` x ``height`` frame, holding the
    frame itself and bounded by :data:`BACKDROP_REACH`."""
    n = 64
    xs, ys = np.linspace(0.0, width, n), np.linspace(0.0, height, n)
    border = np.concatenate([np.column_stack([xs, np.zeros(n)]),
                             np.column_stack([xs, np.full(n, float(height))]),
                             np.column_stack([np.zeros(n), ys]),
                             np.column_stack([np.full(n, float(width)), ys])])
    q = map_points(np.linalg.inv(h), border)
    rx, ry = BACKDROP_REACH * width, BACKDROP_REACH * height
    x0 = int(math.floor(max(-rx, min(0.0, float(q[:, 0].min()) - 2))))
    y0 = int(math.floor(max(-ry, min(0.0, float(q[:, 1].min()) - 2))))
    x1 = int(math.ceil(min(width + rx, max(float(width), float(q[:, 0].max()) + 2))))
    y1 = int(math.ceil(min(height + ry, max(float(height), float(q[:, 1].max()) + 2))))
    return x0, y0, x1, y1


def warp_backdrop(img: np.ndarray, h: np.ndarray, origin: tuple[int, int], width: int,
                  height: int) -> np.ndarray:
    """The backdrop drawn for the fronto-parallel camera over a region starting at frame pixel
    ``origin`` (:func:`backdrop_extent`) as the view ``h`` sees it in its frame; should the
    view show beyond the region (past :data:`BACKDROP_REACH`), the drawing is mirrored."""
    shift = np.array([[1.0, 0.0, origin[0]], [0.0, 1.0, origin[1]], [0.0, 0.0, 1.0]])
    return cv2.warpPerspective(img, h @ shift, (width, height), flags=cv2.INTER_CUBIC,
                               borderMode=cv2.BORDER_REFLECT_101)


@dataclass(frozen=True)
class LensDistortion:
    """Radial distortion of a lens about the principal point (``k1``, ``k2``; fx in px)."""

    k1: float
    k2: float
    fx: float
    width: int
    height: int

    @property
    def active(self) -> bool:
        return bool(self.k1 or self.k2)

    def _undistort(self, d: np.ndarray) -> np.ndarray:
        """Normalised undistorted coordinates of normalised distorted ones ``d`` (..., 2):
        Newton's method on the radius (the model is radial)."""
        rd = np.sqrt(np.sum(d * d, axis=-1, keepdims=True))
        r = rd.copy()
        with np.errstate(all="ignore"):  # a folding lens diverges here; check() refuses it
            for _ in range(12):
                r2 = r * r
                f = r * (1.0 + self.k1 * r2 + self.k2 * r2 * r2) - rd
                fp = 1.0 + 3.0 * self.k1 * r2 + 5.0 * self.k2 * r2 * r2
                r = r - f / np.maximum(fp, 1e-3)
            return d * np.where(rd > 0, r / np.maximum(rd, 1e-12), 1.0)

    def check(self) -> None:
        """A :class:`SimError` when the frame's corners lie beyond what the lens can show
        (the distortion folds over before them: strong barrel distortion, a wide view)."""
        if not self.active:
            return
        corner = math.hypot(self.width / 2.0, self.height / 2.0) / self.fx
        ru = float(self._undistort(np.array([[corner, 0.0]]))[0, 0])
        if not math.isfinite(ru) or ru <= 0:
            ru = 10.0 * corner
        r = np.linspace(0.0, ru, 256)
        f = r * (1.0 + self.k1 * r**2 + self.k2 * r**4)
        fp = 1.0 + 3.0 * self.k1 * r**2 + 5.0 * self.k2 * r**4
        if abs(f[-1] - corner) > 1e-6 or np.any(fp <= 0):
            raise SimError(f"lens distortion k1={self.k1:g}, k2={self.k2:g} folds over before "
                           "the frame's corners: weaken it (or narrow hfov_deg)", "lens_k1")

    @property
    def zoom(self) -> float:
        """How much the distorted frame magnifies the pinhole image (>= 1).

        Barrel distortion makes the frame's border show what lies outside the rendered
        pinhole image; rather than invent it (a mirrored border would copy moving things
        into the corners), the frame is magnified until its whole border maps inside the
        rendered image, as a real lens's calibrated focal length absorbs it.
        """
        if not self.active:
            return 1.0
        w, h = self.width, self.height
        xs, ys = np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64)
        border = np.concatenate([np.column_stack([xs, np.zeros(w)]),
                                 np.column_stack([xs, np.full(w, h - 1.0)]),
                                 np.column_stack([np.zeros(h), ys]),
                                 np.column_stack([np.full(h, w - 1.0), ys])])
        c = np.array([w / 2.0, h / 2.0])
        u = np.abs(self._undistort((border - c) / self.fx)) * self.fx
        need = np.max(u / (c - 0.5), axis=0)
        return float(max(1.0, need.max()))

    def distort_points(self, pts: np.ndarray) -> np.ndarray:
        """Where undistorted (pinhole) pixel positions ``(..., 2)`` land in the frame."""
        pts = np.asarray(pts, np.float64)
        if not self.active:
            return pts
        c = np.array([self.width / 2.0, self.height / 2.0])
        n = (pts - c) / (self.fx / self.zoom)
        r2 = np.sum(n * n, axis=-1, keepdims=True)
        return c + n * (1.0 + self.k1 * r2 + self.k2 * r2 * r2) * self.fx

    def maps(self) -> tuple[np.ndarray, np.ndarray]:
        """``cv2.remap`` maps: for each frame pixel, the pinhole pixel it shows."""
        h, w = self.height, self.width
        c = np.array([w / 2.0, h / 2.0])
        yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
        d = np.stack([(xx - c[0]) / self.fx, (yy - c[1]) / self.fx], axis=-1)
        src = c + self._undistort(d) * self.fx / self.zoom
        return (np.ascontiguousarray(src[..., 0], np.float32),
                np.ascontiguousarray(src[..., 1], np.float32))


class LensWarp:
    """Applies a :class:`LensDistortion` to frames (maps made once per clip)."""

    def __init__(self, lens: LensDistortion) -> None:
        self.lens = lens
        m1, m2 = lens.maps()
        self._m1, self._m2 = cv2.convertMaps(m1, m2, cv2.CV_16SC2)
        self._out: np.ndarray | None = None

    def apply(self, frame: np.ndarray) -> np.ndarray:
        if self._out is None or self._out.shape != frame.shape:
            self._out = np.empty_like(frame)
        cv2.remap(frame, self._m1, self._m2, cv2.INTER_LINEAR, dst=self._out,
                  borderMode=cv2.BORDER_REPLICATE)
        return self._out


def row_times(t: float, rows: np.ndarray, height: int, readout_s: float) -> np.ndarray:
    """Read-out time of image rows ``rows`` for the frame at ``t`` (the middle row's is ``t``)."""
    return t + readout_s * (np.asarray(rows, np.float64) / height - 0.5)


class AutoExposure:
    """The webcam's auto exposure: a slowly drifting gain that answers bright objects.

    ``strength`` 0..1: how much of a change of the scene's mean level it compensates (0: a
    fixed exposure); it follows with a first-order lag of ``tau_s``. ``drift`` is the relative
    amplitude of a slow wander of the gain (two incommensurate periods of 7-23 s, seeded): the
    hunting real webcams show on a static scene. The gain multiplies the exposure, so it acts
    on the scene light before the sensor's noise (shot noise follows it).
    """

    def __init__(self, strength: float, drift: float, fps: float, seed: int,
                 tau_s: float = 0.6) -> None:
        self.strength, self.drift = float(strength), float(drift)
        rng = np.random.default_rng([seed, 0xAE])
        self._periods = rng.uniform(7.0, 23.0, 2)
        self._phases = rng.uniform(0.0, 2 * math.pi, 2)
        self._alpha = 1.0 - math.exp(-1.0 / (max(fps, 1e-6) * tau_s))
        self._ref: float | None = None
        self._level = 1.0

    @property
    def active(self) -> bool:
        return self.strength > 0 or self.drift > 0

    def gain(self, clean: np.ndarray, t: float) -> float:
        """The gain for the frame at clip time ``t`` whose clean image is ``clean`` (uint8)."""
        g = 1.0
        if self.strength > 0:
            mean = float(np.mean(clean[::8, ::8])) + 1.0
            if self._ref is None:
                self._ref = mean  # the first frame's level is the target
            target = (self._ref / mean) ** self.strength
            self._level += self._alpha * (target - self._level)
            g *= self._level
        if self.drift > 0:
            w = 2 * math.pi / self._periods
            g *= 1.0 + self.drift * 0.5 * float(np.sum(np.sin(w * t + self._phases)))
        return g
