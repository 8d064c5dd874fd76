"""A session opened on a probe's cross gets a window over where the probe's window saw the
sender too, when that is far from where its integrated motion put it (``probe_widen``)."""

from __future__ import annotations

from collections import deque
from types import SimpleNamespace

import numpy as np
import pytest
from vbc_mbc.config import DecoderConfigError, MBCDecoderConfig
from vbc_mbc.decoder import MBCDecoder, _Probe
from vbc_mbc.toggle import CROSS_DIRECTIONS, CrossFit, roi_radius

from vbc_core.lvu import Toggle

D = 6.0  # px: a cross at about 3 m


def _opened(monkeypatch: pytest.MonkeyPatch, cfg: MBCDecoderConfig, seen: tuple[float, float]
            ) -> tuple[MBCDecoder, list]:
    """The session a probe at (320, 240) opens on its cross (frames 10-40) when its window
    saw the sender ``seen`` px from where it put it, on every frame of the cross."""
    monkeypatch.setattr(MBCDecoder, "_look_back", lambda self, *a, **k: False)
    dec = MBCDecoder(cfg)
    dec._shape = (480, 640)
    lock = dec._make_lock(1, np.array([320.0, 240.0]), D, 4.0, 0.0, D)
    lock.anchors = deque((f, seen[0], seen[1], True) for f in range(5, 45))
    # each stroke lasting what a cross stroke takes at the protocol's speed (0.3 s: the
    # session's clock is calibrated on them)
    strokes = tuple(SimpleNamespace(frame_start=f, frame_end=f + 4, t_start=f / 30,
                                    t_end=f / 30 + 0.3, rho=D, dx=D * u[0], dy=D * u[1])
                    for f, u in zip(range(10, 40, 5), CROSS_DIRECTIONS[1:], strict=True))
    probe = _Probe(lock=lock, track_id=1, size=4.0, min_n_full=0.0, t_expire=9.0)
    probe.ready = CrossFit(centre=(0.0, 0.0), d=D, residual=0.02, strokes=strokes)
    events: list = []
    dec._commit_probe(probe, 1.4, 42, events)
    return dec, events


@pytest.mark.parametrize("seen", [(14.0, -3.0), (-2.0, 11.0)])
def test_the_window_covers_where_the_sender_was_seen(monkeypatch: pytest.MonkeyPatch,
                                                      seen: tuple[float, float]) -> None:
    r = roi_radius(D, MBCDecoderConfig().alpha)
    assert max(map(abs, seen)) > 0.6 * r  # far: more than probe_widen R
    plain, _ = _opened(monkeypatch, MBCDecoderConfig(probe_widen=0.0), seen)
    wide, events = _opened(monkeypatch, MBCDecoderConfig(), seen)
    assert plain._lock is not None and wide._lock is not None
    x0, y0, x1, y1 = plain._lock.box
    # The plain window moved by where the sender was seen, and the widened window holds both.
    moved = (x0 + seen[0], y0 + seen[1], x1 + seen[0], y1 + seen[1])
    wx0, wy0, wx1, wy1 = wide._lock.box
    for a0, a1 in ((x0, x1), (moved[0], moved[2])):
        assert wx0 <= a0 + 1 and a1 - 1 <= wx1
    for a0, a1 in ((y0, y1), (moved[1], moved[3])):
        assert wy0 <= a0 + 1 and a1 - 1 <= wy1
    # Same circle, same integrated position: only the window changed.
    assert wide._lock.radius == plain._lock.radius
    assert np.allclose(wide._lock.pos, plain._lock.pos)
    opening = [e for e in events if isinstance(e, Toggle)]
    assert opening and opening[0].info["opens"]


def test_a_near_sighting_leaves_the_window_alone(monkeypatch: pytest.MonkeyPatch) -> None:
    r = roi_radius(D, MBCDecoderConfig().alpha)
    seen = (0.5 * r, -0.3 * r)  # within probe_widen (0.6 R) on both axes
    plain, _ = _opened(monkeypatch, MBCDecoderConfig(probe_widen=0.0), seen)
    near, _ = _opened(monkeypatch, MBCDecoderConfig(), seen)
    assert plain._lock is not None and near._lock is not None
    assert near._lock.box == plain._lock.box


def test_probe_widen_must_not_be_negative() -> None:
    with pytest.raises(DecoderConfigError):
        MBCDecoderConfig(probe_widen=-0.1)
    assert MBCDecoderConfig(probe_widen=0.0).probe_widen == 0.0
