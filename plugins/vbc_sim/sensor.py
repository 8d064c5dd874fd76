"""The image sensor and the webcam's processing: light level, noise, exposure, compression.

Noise is modelled physically per pixel and channel: the clean scene value becomes a number
of photo-electrons (proportional to the illumination), gets shot noise (Poisson, variance =
mean) and read noise, and is amplified back by the camera's auto gain to an output level.
In dim light fewer electrons are collected and the gain is higher, so the same scene comes
out darker *and* noisier, which is the failure mode the decoder must survive. Each frame is
then JPEG-encoded and decoded (the C270 streams MJPEG).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import cv2
import numpy as np

from .errors import SimError


@dataclass(frozen=True)
class Lighting:
    """A lighting condition and how the webcam responds to it."""

    name: str
    #: Scene illumination relative to a lit office (1.0).
    illumination: float
    #: Output brightness the auto gain reaches, relative to nominal (it saturates in the dark).
    brightness: float
    #: Photo-electrons a white pixel collects at illumination 1.0.
    full_well: float = 4000.0
    #: Read noise, electrons RMS.
    read_noise: float = 6.0
    #: Exposure time, s (capped at the frame interval by the renderer).
    exposure_s: float = 1.0 / 60.0
    #: JPEG quality of the MJPEG stream, 1..100.
    jpeg_quality: int = 85

    def __post_init__(self) -> None:
        if self.illumination <= 0 or self.brightness <= 0 or self.full_well <= 0:
            raise SimError("lighting illumination, brightness and full_well must be > 0")
        if self.read_noise < 0 or self.exposure_s < 0:
            raise SimError("lighting read_noise and exposure_s must be >= 0")
        if not 1 <= int(self.jpeg_quality) <= 100:
            raise SimError(f"jpeg_quality must be in [1, 100], got {self.jpeg_quality}")


LIGHTING = {
    "nominal": Lighting("nominal", illumination=1.0, brightness=1.0, exposure_s=1.0 / 60.0),
    # dim: calibrated so that noise alone makes DIS see ~0.55 px/frame, a 5 m sender's flow
    "dim": Lighting("dim", illumination=0.18, brightness=0.6, exposure_s=1.0 / 30.0),
}


def lighting_preset(name: str | Lighting, **overrides: float) -> Lighting:
    """A named preset (``nominal`` or ``dim``) with optional field overrides."""
    if isinstance(name, Lighting):
        base = name
    else:
        try:
            base = LIGHTING[name]
        except KeyError:
            raise SimError(
                f"unknown lighting {name!r} (choose from {', '.join(LIGHTING)})"
            ) from None
    clean = {k: v for k, v in overrides.items() if v is not None}
    return replace(base, **clean) if clean else base


class Sensor:
    """Applies the lighting's noise and the MJPEG compression to clean frames, reusing buffers.

    With ``bayer`` (the default, as in the C270) the clean frame is sampled through an RGGB
    colour filter mosaic, noise is added per photosite, and the camera's demosaicing
    (OpenCV's edge-aware method) rebuilds the colour image, so noise is spatially and
    chromatically correlated like a real webcam's and sharp edges get colour fringes.
    Without it, every pixel and channel gets independent noise.

    The per-level noise RMS is a 256-entry lookup table (the clean frame is uint8), so a
    frame costs one LUT, one Gaussian draw per sample, a multiply and a fused gain-add.
    Gaussian samples come from OpenCV's RNG (4x faster than numpy's here), re-seeded from
    ``(seed, frame index)`` for every frame, so clips are deterministic whatever else runs.
    """

    def __init__(
        self, lighting: Lighting, width: int, height: int, *, noise_scale: float = 1.0,
        compress: bool = True, seed: int = 0, bayer: bool = True,
    ) -> None:
        if noise_scale < 0:
            raise SimError(f"noise_scale must be >= 0, got {noise_scale}")
        self.lighting = lighting
        self.compress = compress
        self.noise_scale = noise_scale
        self.seed = int(seed)
        self.bayer = bayer
        if bayer and (width % 2 or height % 2):
            raise SimError(f"a Bayer sensor needs even dimensions, got {width}x{height}")
        c = lighting.illumination * lighting.full_well / 255.0  # electrons per clean DN
        k = lighting.brightness * 255.0 / (lighting.illumination * lighting.full_well)  # DN/e-
        s2 = noise_scale * noise_scale
        self._a = c * k * k * s2
        self._b = (lighting.read_noise * k) ** 2 * s2
        levels = np.arange(256, dtype=np.float64)
        self._lut_sd = np.sqrt(self._a * levels + self._b).astype(np.float32).reshape(1, 256)
        shape = (height, width, 3)
        self._shape = shape
        plane = (height, width) if bayer else shape
        self._mosaic = np.empty((height, width), np.uint8)
        self._sd = np.empty(plane, np.float32)
        self._n = np.empty(plane, np.float32)
        self._n2d = self._n.reshape(height, -1)  # one channel: randn fills every sample
        self._params = [int(cv2.IMWRITE_JPEG_QUALITY), int(lighting.jpeg_quality)]

    def noise_sd(self, level: float) -> float:
        """Output noise (DN RMS) at clean scene level ``level`` (0..255), before JPEG."""
        return float(np.sqrt(self._a * level + self._b))

    def apply(self, clean: np.ndarray, index: int, light: float = 1.0) -> np.ndarray:
        """A new uint8 frame: gain + shot/read noise + JPEG round trip of ``clean``.

        ``light`` scales the scene light for this frame (flicker); the auto gain is too slow
        to follow it, so the output level and the noise follow the light.
        """
        if clean.dtype != np.uint8 or clean.shape != self._shape:
            raise SimError(f"sensor expects a {self._shape} uint8 frame")
        gain = float(self.lighting.brightness * light)
        if self.bayer:
            m = self._mosaic  # RGGB; BGR channel indices: R 2, G 1, B 0
            m[0::2, 0::2] = clean[0::2, 0::2, 2]
            m[0::2, 1::2] = clean[0::2, 1::2, 1]
            m[1::2, 0::2] = clean[1::2, 0::2, 1]
            m[1::2, 1::2] = clean[1::2, 1::2, 0]
            clean = m
        if self.noise_scale > 0:
            if light != 1.0:
                levels = np.arange(256, dtype=np.float64) * light
                lut_sd = np.sqrt(self._a * levels + self._b).astype(np.float32).reshape(1, 256)
            else:
                lut_sd = self._lut_sd
            state = np.random.SeedSequence([self.seed, 0x401CE, int(index)]).generate_state(1)
            cv2.setRNGSeed(int(state[0] & 0x7FFFFFFF))
            cv2.randn(self._n2d, 0.0, 1.0)
            cv2.LUT(clean, lut_sd, dst=self._sd)
            cv2.multiply(self._sd, self._n, dst=self._sd)
            # gain * clean + noise, rounded and saturated to uint8, in one pass
            out = cv2.addWeighted(clean, gain, self._sd, 1.0, 0.0, dtype=cv2.CV_8U)
        else:
            out = cv2.convertScaleAbs(clean, alpha=gain)
        if self.bayer:
            out = cv2.cvtColor(out, cv2.COLOR_BayerBG2BGR_EA)
        if self.compress:
            ok, buf = cv2.imencode(".jpg", out, self._params)
            if not ok:
                raise RuntimeError("JPEG encoding failed")
            out = cv2.imdecode(buf, cv2.IMREAD_COLOR)
        return out
