"""ROS bags in and out (``vbc_ros``, through ``rosbags``): image conversions, the bag frame
source (header stamps, topics), and a simulated session through a bag and back."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

pytest.importorskip("rosbags")

from rosbags.rosbag2 import StoragePlugin, Writer  # noqa: E402
from vbc_ros.bag import (  # noqa: E402
    COMPRESSED,
    IMAGE,
    BagError,
    BagFrameSink,
    BagSource,
    _typestore,
    read_events,
)
from vbc_ros.images import (  # noqa: E402
    ImageError,
    bgr_to_compressed,
    bgr_to_image_fields,
    compressed_to_bgr,
    image_to_bgr,
)

from vbc_core.cli import main  # noqa: E402

RNG = np.random.default_rng(3)
BGR = RNG.integers(0, 256, (6, 8, 3), dtype=np.uint8)


# -- conversions ---------------------------------------------------------------------------
@pytest.mark.parametrize("encoding, pixels, expect", [
    ("bgr8", BGR, BGR),
    ("rgb8", BGR[:, :, ::-1], BGR),
    ("bgra8", np.dstack([BGR, np.full(BGR.shape[:2], 7, np.uint8)]), BGR),
    ("rgba8", np.dstack([BGR[:, :, ::-1], np.zeros(BGR.shape[:2], np.uint8)]), BGR),
    ("mono8", BGR[:, :, 1], np.repeat(BGR[:, :, 1:2], 3, axis=2)),
])
def test_image_encodings_give_bgr(encoding, pixels, expect):
    h, w = pixels.shape[:2]
    step = pixels[0].size
    frame = image_to_bgr(h, w, encoding, step, np.ascontiguousarray(pixels).reshape(-1))
    assert frame.dtype == np.uint8 and frame.shape == (h, w, 3)
    assert np.array_equal(frame, expect)


@pytest.mark.parametrize("bigendian", [False, True])
def test_mono16_shows_its_high_byte(bigendian):
    values = RNG.integers(0, 65536, (4, 5), dtype=np.uint16)
    data = values.astype(">u2" if bigendian else "<u2").tobytes()
    frame = image_to_bgr(4, 5, "mono16", 10, data, is_bigendian=bigendian)
    assert np.array_equal(frame[:, :, 0], (values >> 8).astype(np.uint8))


@pytest.mark.parametrize("encoding, code", [("yuv422", cv2.COLOR_YUV2BGR_UYVY),
                                            ("yuv422_yuy2", cv2.COLOR_YUV2BGR_YUY2),
                                            ("yuyv", cv2.COLOR_YUV2BGR_YUY2)])
def test_yuv422_layouts(encoding, code):
    packed = RNG.integers(16, 240, (4, 6, 2), dtype=np.uint8)
    frame = image_to_bgr(4, 6, encoding, 12, packed.reshape(-1))
    assert np.array_equal(frame, cv2.cvtColor(packed, code))
    # the two layouts differ: reading one as the other gives another picture
    other = "yuyv" if encoding == "yuv422" else "yuv422"
    assert not np.array_equal(frame, image_to_bgr(4, 6, other, 12, packed.reshape(-1)))


@settings(max_examples=40, deadline=None)
@given(h=st.integers(1, 9), w=st.integers(1, 9), pad=st.integers(0, 5),
       seed=st.integers(0, 2**16))
def test_padded_rows_are_read_at_their_step(h, w, pad, seed):
    frame = np.random.default_rng(seed).integers(0, 256, (h, w, 3), dtype=np.uint8)
    step = 3 * w + pad
    buf = np.full((h, step), 255, np.uint8)
    buf[:, :3 * w] = frame.reshape(h, -1)
    assert np.array_equal(image_to_bgr(h, w, "bgr8", step, buf.reshape(-1)), frame)
    fields = bgr_to_image_fields(frame, "rgb8")
    back = image_to_bgr(fields["height"], fields["width"], "rgb8", fields["step"],
                        fields["data"])
    assert np.array_equal(back, frame)


def test_compressed_png_is_exact_and_jpeg_close():
    smooth = cv2.GaussianBlur(np.repeat(BGR, 8, axis=0).repeat(8, axis=1), (9, 9), 3)
    fmt, data = bgr_to_compressed(smooth, "png")
    assert np.array_equal(compressed_to_bgr(fmt, data), smooth)
    fmt, data = bgr_to_compressed(smooth, "jpeg", quality=95)
    err = np.abs(compressed_to_bgr("rgb8; jpeg compressed bgr8", data).astype(int) - smooth)
    assert err.mean() < 3.0


@pytest.mark.parametrize("call, needle", [
    (lambda: image_to_bgr(2, 2, "bayer_rggb8", 2, bytes(4)), "unsupported image encoding"),
    (lambda: image_to_bgr(4, 4, "bgr8", 12, bytes(20)), "does not hold 4x4 bgr8"),
    (lambda: compressed_to_bgr("jpeg", b"not a jpeg"), "corrupt jpeg"),
    (lambda: compressed_to_bgr("tiff", b"x"), "unsupported compressed image format"),
])
def test_bad_images_say_what_is_wrong(call, needle):
    with pytest.raises(ImageError, match=needle):
        call()


# -- the bag source ------------------------------------------------------------------------
def _write_bag(path: Path, topics: dict[str, str], stamps: list[float], delay: float,
               storage=StoragePlugin.SQLITE3, received: list[float] | None = None) -> None:
    """A bag with ``topics`` (name -> msgtype), one frame per stamp on each, received
    ``delay`` s after each stamp or at ``received`` (the frame's value is its index)."""
    ts = _typestore()
    T = ts.types
    with Writer(path, version=8, storage_plugin=storage) as w:
        conns = {name: w.add_connection(name, kind, typestore=ts)
                 for name, kind in topics.items()}
        for i, s in enumerate(stamps):
            ns = int(round(s * 1e9))
            header = T["std_msgs/msg/Header"](
                stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9),
                frame_id="cam")
            frame = np.full((4, 6, 3), i * 10, np.uint8)
            for name, kind in topics.items():
                if kind == IMAGE:
                    msg = T[IMAGE](header=header, **bgr_to_image_fields(frame))
                else:
                    fmt, data = bgr_to_compressed(frame, "png")
                    msg = T[COMPRESSED](header=header, format=fmt, data=data)
                got = int(round(received[i] * 1e9)) if received else ns + int(delay * 1e9)
                w.write(conns[name], got, ts.serialize_cdr(msg, kind))


@pytest.mark.parametrize("storage", [StoragePlugin.SQLITE3, StoragePlugin.MCAP])
def test_frame_times_are_the_header_stamps(tmp_path, storage):
    t0 = 1_700_000_000.25
    stamps = [t0, t0 + 0.1, t0 + 0.2, t0 + 0.3]
    bag = tmp_path / "run"
    _write_bag(bag, {"/cam": IMAGE}, stamps, delay=0.7, storage=storage)
    with BagSource(bag) as src:
        frames = list(src)
        assert (src.width, src.height, src.frame_count) == (6, 4, 4)
        assert src.fps == pytest.approx(10.0)
        assert src.time_origin == pytest.approx(t0)
    assert [i for i, _, _ in frames] == [0, 1, 2, 3]
    assert [t for _, t, _ in frames] == pytest.approx([0.0, 0.1, 0.2, 0.3], abs=1e-6)
    assert [int(f[0, 0, 0]) for _, _, f in frames] == [0, 10, 20, 30]


def test_topics_are_chosen_or_refused_with_one_line(tmp_path, capsys):
    bag = tmp_path / "two"
    _write_bag(bag, {"/cam/raw": IMAGE, "/cam/compressed": COMPRESSED}, [5.0, 5.1], 0.0)
    with pytest.raises(BagError, match="several image topics, give --topic "
                                       r"\(/cam/compressed, /cam/raw\)"):
        BagSource(bag)
    with BagSource(bag, topic="/cam/compressed") as src:
        assert [int(f[0, 0, 0]) for _, _, f in src] == [0, 10]
    code = main(["decode", str(bag), "--topic", "/nope", "--no-progress"])
    err = capsys.readouterr().err
    assert code == 1 and err.count("\n") == 1 and "no image topic '/nope'" in err


def test_a_frame_out_of_time_order_is_skipped(tmp_path):
    bag = tmp_path / "jumpy"
    # received in this order, but the third was taken before the second
    _write_bag(bag, {"/cam": IMAGE}, [10.0, 10.1, 10.05, 10.2], 0.0,
               received=[10.0, 10.1, 10.2, 10.3])
    with BagSource(bag) as src:
        assert [int(f[0, 0, 0]) for _, _, f in src] == [0, 10, 30]


def test_a_bag_is_never_overwritten(tmp_path):
    (tmp_path / "out").mkdir()
    with pytest.raises(BagError, match="exists already"):
        BagFrameSink(tmp_path / "out")


# -- a simulated session through a bag and back (the CLI) -------------------------------------
@pytest.fixture(scope="module")
def halt_bag(halt_render):
    """``vbc simulate "Atomic -> Halt" --out-bag``: the shortest session, at 2 m (rendered
    once with the video of tests/conftest.py's halt_clip)."""
    assert halt_render["bag"] is not None and halt_render["bag"].is_dir()
    return halt_render["bag"]


def _decode_to_bag(bag: Path, tmp_path: Path, capsys) -> tuple[list[dict], list]:
    events = tmp_path / "events"
    code = main(["decode", str(bag), "--json", "--no-progress", "--out-bag", str(events)])
    out = capsys.readouterr().out
    assert code == 0
    return [json.loads(x) for x in out.splitlines()], read_events(events)


def test_a_simulated_session_in_an_image_bag_decodes(halt_bag, tmp_path, capsys):
    with BagSource(halt_bag) as src:
        assert src.topic == "/camera/image_raw" and src.msgtype == IMAGE
        origin = src.time_origin
        truth = json.loads(halt_bag.with_suffix(".json").read_text())
        assert src.frame_count == truth["frame_count"]
    lines, in_bag = _decode_to_bag(halt_bag, tmp_path, capsys)
    assert [e["text"] for e in lines if e["event"] == "message"] == ["Atomic -> Halt"]
    # the events bag holds every JSON line, stamped on the camera's clock
    assert [e for _, e in in_bag] == lines
    for ns, e in in_bag:
        assert ns == pytest.approx((origin + e["t"]) * 1e9, abs=2e3)


def test_a_simulated_session_in_a_compressed_bag_decodes(halt_bag, tmp_path, capsys):
    jpeg = tmp_path / "halt_jpeg"
    with BagSource(halt_bag) as src, \
            BagFrameSink(jpeg, format="jpeg", topic="/camera/image_raw/compressed",
                         storage="mcap", time_origin=src.time_origin) as sink:
        for _, t, frame in src:
            sink.write(frame, t)
    with BagSource(jpeg) as src:
        assert src.msgtype == COMPRESSED
    lines, in_bag = _decode_to_bag(jpeg, tmp_path, capsys)
    assert [e["text"] for e in lines if e["event"] == "message"] == ["Atomic -> Halt"]
    assert [e["text"] for _, e in in_bag if e["event"] == "message"] == ["Atomic -> Halt"]


def test_an_existing_events_bag_is_refused_before_decoding(halt_bag, tmp_path, capsys):
    taken = tmp_path / "events"
    taken.mkdir()
    code = main(["decode", str(halt_bag), "--json", "--no-progress", "--out-bag", str(taken)])
    out, err = capsys.readouterr()
    assert code == 1 and out == "" and err.count("\n") == 1 and "exists already" in err
    assert list(taken.iterdir()) == []  # nothing written into it


def test_simulate_needs_a_video_or_a_bag(capsys):
    assert main(["simulate", "Atomic -> Halt"]) == 2
    assert capsys.readouterr().err.strip() == "vbc: error: give --out VIDEO and/or --out-bag BAG"
