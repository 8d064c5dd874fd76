"""Blob extraction from flow fields, the change gate and OFC tracking."""

from __future__ import annotations

import math

import numpy as np
import pytest
from vbc_mbc.gate import ChangeGate, estimate_noise
from vbc_mbc.ofc import Blob, BlobExtractor, BlobParams, OFCTracker


def _field(h: int = 120, w: int = 160) -> np.ndarray:
    return np.zeros((h, w, 2), np.float32)


def test_a_moving_square_becomes_one_blob_with_its_velocity() -> None:
    f = _field()
    f[40:60, 50:80] = (1.5, -0.5)
    blobs = BlobExtractor().extract(f)
    assert len(blobs) == 1
    b = blobs[0]
    assert (b.vx, b.vy) == pytest.approx((1.5, -0.5), abs=0.05)
    assert b.magnitude == pytest.approx(math.hypot(1.5, 0.5), abs=0.05)
    assert b.angle == pytest.approx(math.atan2(-0.5, 1.5), abs=0.02)
    assert b.cx == pytest.approx(64.5, abs=1.0) and b.cy == pytest.approx(49.5, abs=1.0)


def test_two_movers_and_noise() -> None:
    rng = np.random.default_rng(0)
    f = rng.normal(0, 0.02, (120, 160, 2)).astype(np.float32)
    f[10:30, 10:30] = (0.0, 2.0)
    f[70:100, 100:140] = (-1.0, 0.0)
    blobs = BlobExtractor().extract(f)
    assert len(blobs) == 2
    assert blobs[0].vx == pytest.approx(-1.0, abs=0.05)
    assert blobs[1].vy == pytest.approx(2.0, abs=0.05)


def test_peak_measure_reads_the_fastest_part_of_an_arm() -> None:
    f = _field()
    f[50:60, 20:100, 1] = np.linspace(0.2, 1.0, 80, dtype=np.float32)  # a swinging link
    f[45:65, 100:120] = (0.0, 1.0)
    mean = BlobExtractor(BlobParams(measure="mean")).extract(f)[0]
    peak = BlobExtractor(BlobParams(measure="peak", peak_fraction=0.8)).extract(f)[0]
    assert peak.vy > mean.vy
    assert peak.vy == pytest.approx(1.0, abs=0.1)


def test_peak_cone_ignores_flow_smeared_along_a_background_line() -> None:
    # Measured on M10 at 5 m (frame 170): the tool moved up-left at (-0.32, -0.45) px/frame
    # over a dark horizontal background line, and DIS smeared the wrist's pixels on it into
    # a fast sideways (-0.95, -0.08), 37 degrees off the blob's mean flow: the fastest part
    # of the blob, so "peak" read it.
    f = _field()
    f[40:50, 40:50] = (-0.30, -0.42)  # the tool
    f[40:60, 50:70] = (-0.15, -0.21)  # the links, slower towards the elbow
    f[34:40, 40:50] = (-0.95, -0.08)  # the smear along the line
    true = math.atan2(-0.42, -0.30)

    def peak(cone: float) -> Blob:
        return BlobExtractor(BlobParams(measure="peak", peak_fraction=0.8,
                                        peak_cone_deg=cone)).extract(f)[0]

    plain, coned = peak(0), peak(30)
    assert abs(math.atan2(plain.vy, plain.vx) - true) > math.radians(30)
    assert math.atan2(coned.vy, coned.vx) == pytest.approx(true, abs=math.radians(3))
    assert math.hypot(coned.vx, coned.vy) == pytest.approx(math.hypot(0.30, 0.42), rel=0.05)
    # Without a stray part the cone changes nothing.
    f[34:40, 40:50] = (-0.30, -0.42)
    a, b = peak(0), peak(30)
    assert (a.vx, a.vy) == pytest.approx((b.vx, b.vy), abs=1e-9)


def test_gate_masks_flow_where_nothing_changed() -> None:
    f = _field()
    f[40:60, 50:80] = (1.0, 0.0)
    gate = np.zeros((120, 160), np.uint8)
    assert BlobExtractor().extract(f, gate) == []
    gate[30:70, 40:90] = 1
    assert len(BlobExtractor().extract(f, gate)) == 1


def test_change_gate_finds_a_mover_in_noise() -> None:
    rng = np.random.default_rng(3)
    g = ChangeGate(lag=2, k=3.0)
    out = None
    for i in range(4):
        img = np.clip(100 + rng.normal(0, 3, (80, 100)), 0, 255).astype(np.uint8)
        img[30:50, 10 + 5 * i:30 + 5 * i] = 220
        out = g.update(img)
    assert out is not None
    assert out[40, 35] == 1
    assert out[10:20, 60:90].mean() < 0.02
    assert g.noise == pytest.approx(3 * math.sqrt(2), rel=0.2)


def test_noise_estimate_ignores_movers() -> None:
    rng = np.random.default_rng(4)
    a = np.clip(100 + rng.normal(0, 2, (90, 90)), 0, 255).astype(np.uint8)
    b = np.clip(100 + rng.normal(0, 2, (90, 90)), 0, 255).astype(np.uint8)
    b[:30, :30] = 250
    assert estimate_noise(a, b) == pytest.approx(2 * math.sqrt(2), rel=0.15)


def test_noise_estimate_ignores_a_mover_filling_much_of_the_frame() -> None:
    """A person walking past a sender at 1 m fills a third of the frame: its textured
    pixels' differences must not pass for noise (a clipped standard deviation of the whole
    frame started from their spread and stayed several times too high)."""
    rng = np.random.default_rng(5)
    for size in ((480, 640), (96, 128)):  # a full frame, and a window at working scale
        h, w = size
        a = np.clip(100 + rng.normal(0, 1.5, size), 0, 255).astype(np.uint8)
        b = np.clip(100 + rng.normal(0, 1.5, size), 0, 255).astype(np.uint8)
        texture = rng.integers(40, 220, (h, w // 2 + 8)).astype(np.uint8)
        a[:, :w * 2 // 5] = texture[:, :w * 2 // 5]
        b[:, :w * 2 // 5] = texture[:, 6:6 + w * 2 // 5]  # moved 6 px
        assert estimate_noise(a, b) == pytest.approx(1.5 * math.sqrt(2), rel=0.15), size


def test_tracker_keeps_identity_through_a_dwell_and_forgets_after_the_gap() -> None:
    f = _field()
    f[40:60, 50:70] = (1.0, 0.0)
    ex, tr = BlobExtractor(), OFCTracker(t_t=22.5, max_gap=0.5)
    first = tr.update(ex.extract(f), 0.0, 0)[0][0].id
    f2 = _field()
    f2[40:60, 56:76] = (1.0, 0.0)
    assert tr.update([], 0.2, 6) == []
    assert tr.update(ex.extract(f2), 0.3, 9)[0][0].id == first
    tr.update([], 1.0, 30)
    assert tr.tracks == {}


def _blob(cx: float, cy: float, half: int, vx: float = 1.0) -> Blob:
    """A square blob of side 2 * half centred on (cx, cy)."""
    side = 2 * half
    return Blob(cx=cx, cy=cy, area=side * side, magnitude=abs(vx), angle=0.0, vx=vx, vy=0.0,
                bbox=(int(cx) - half, int(cy) - half, side, side), n=side * side)


def test_a_noise_speck_on_the_centre_does_not_steal_the_arm() -> None:
    # The arm's centroid jumped 18 px (another part of it moves fastest now) while a speck
    # sits right on the old centre: the arm keeps its track, the speck starts none.
    tr = OFCTracker(t_t=11.0)
    arm = tr.update([_blob(100, 100, 10)], 0.0, 0)[0][0]
    pairs = tr.update([_blob(101, 100, 2), _blob(118, 100, 6)], 0.1, 3)
    assert [(t.id, b.cx) for t, b in pairs] == [(arm.id, 118)]
    assert list(tr.tracks) == [arm.id]


def test_a_small_remnant_does_not_shrink_the_reach() -> None:
    # The last blob of a stroke is tiny; the next stroke starts 25 px away, still the arm.
    tr = OFCTracker(t_t=11.0)
    arm = tr.update([_blob(100, 100, 20)], 0.0, 0)[0][0]
    tr.update([_blob(96, 100, 1)], 0.1, 1)
    pairs = tr.update([_blob(121, 100, 3)], 0.3, 5)
    assert [t.id for t, _ in pairs] == [arm.id]


def test_two_tracks_on_one_mover_become_one() -> None:
    # A rival track born next to an idle one (the arm dwelt, then its centroid jumped) is
    # dropped once the two meet: the older track keeps the history.
    tr = OFCTracker(t_t=11.0)
    old = tr.update([_blob(100, 100, 2)], 0.0, 0)[0][0]
    for k in range(1, 4):
        tr.update([_blob(100, 100, 2)], 0.1 * k, k)
    tr.update([_blob(140, 100, 2)], 0.5, 5)
    tr.update([_blob(105, 100, 2), _blob(133, 100, 2)], 0.6, 6)
    assert old.id in tr.tracks and len(tr.tracks) == 2
    for k in range(7, 12):
        tr.update([_blob(100, 100, 2), _blob(max(107, 133 - 8 * (k - 6)), 100, 2)], 0.1 * k, k)
    assert list(tr.tracks) == [old.id]


def test_far_movers_still_get_their_own_tracks() -> None:
    tr = OFCTracker(t_t=11.0)
    tr.update([_blob(100, 100, 5)], 0.0, 0)
    tr.update([_blob(100, 100, 5), _blob(200, 100, 5)], 0.1, 1)
    assert len(tr.tracks) == 2


def test_bad_measure_name() -> None:
    with pytest.raises(ValueError):
        BlobExtractor(BlobParams(measure="median"))


def _sender_and_passer_by(k: int) -> np.ndarray:
    """Frame k: a small sender moving down at 0.4 px/frame; from frame 4 on a person (big,
    3 px/frame to the left, behind the sender) walks across it, their flow regions touching."""
    f = _field(120, 200)
    if k >= 4:
        x = 82 - 12 * (k - 4)
        f[20:100, max(0, x - 30):max(0, x + 30)] = (-3.0, 0.0)
    f[50:62, 94:106] = (0.0, 0.4)  # the sender is in front of the person
    return f


@pytest.mark.parametrize("split", [True, False])
def test_a_sender_behind_which_a_person_passes_keeps_its_own_motion(split: bool) -> None:
    ex, tr = BlobExtractor(), OFCTracker(t_t=11.0)
    sender = None
    reads = []
    for k in range(12):
        f = _sender_and_passer_by(k)
        pairs = tr.update(ex.extract(f), 0.1 * k, k, ex.split if split else None)
        if sender is None:
            sender = pairs[0][0]
        got = {t.id: b for t, b in pairs}
        if k >= 4 and sender.id in got:
            reads.append((got[sender.id].vx, got[sender.id].vy))
    assert reads, "the sender's track got nothing while the person passed"
    own = [abs(vx) < 0.2 and vy == pytest.approx(0.4, abs=0.1) for vx, vy in reads]
    if split:
        # Told apart from the person: its own motion, never the person's.
        assert sender.id in tr.tracks and all(own)
    else:
        assert not all(own)


@pytest.mark.parametrize("origin", [(40, 30), (41, 31)])
def test_blobs_of_a_crop_are_those_of_the_whole_field(origin: tuple[int, int]) -> None:
    """The search extracts blobs from the padded box of changed pixels only: in frame
    coordinates, the same blobs (and the same split of a merged one) as from the whole
    field, whose flow is zero outside the box."""
    rng = np.random.default_rng(5)
    full = _field(120, 200)
    full[50:62, 94:106] = (0.0, 0.4)  # the sender...
    full[40:90, 60:94] = (-3.0, 0.0)  # ...and a person right behind it, touching
    full[45:60, 140:150] = rng.normal(0.0, 1.5, (15, 10, 2))
    ox, oy = origin
    crop = full[oy:oy + 80, ox:ox + 140].copy()
    assert not full[:oy].any() and not full[:, :ox].any()  # nothing outside the crop
    whole, part = BlobExtractor(), BlobExtractor()
    a, b = whole.extract(full), part.extract(crop, origin=origin)
    assert len(a) == len(b) >= 2
    for x, y in zip(a, b, strict=True):
        assert (x.bbox, x.area, x.n, x.label) == (y.bbox, y.area, y.n, y.label)
        assert (x.cx, x.cy, x.vx, x.vy) == pytest.approx((y.cx, y.cy, y.vx, y.vy))
    box = (92, 48, 108, 64)
    (pa, va), (pb, vb) = whole.split(a[0], box, (0.0, 0.4), 3), part.split(b[0], box, (0.0, 0.4), 3)
    assert pa is not None and pb is not None and va == pytest.approx(vb)
    assert (pa.bbox, pa.n) == (pb.bbox, pb.n) and (pa.cx, pa.cy) == pytest.approx((pb.cx, pb.cy))


def test_an_empty_crop_has_no_blobs() -> None:
    ex = BlobExtractor()
    assert ex.extract(np.zeros((0, 0, 2), np.float32), origin=(3, 4)) == []
    assert ex.last_mask is None and ex.last_labels is None
