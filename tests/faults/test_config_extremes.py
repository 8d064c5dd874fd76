"""Values at the ends of their declared ranges run: the ranges are ones the decoder can take.

Found by decoding a short clip with each MBC parameter alone at either end of its range
(docs/config-ranges.md; the legacy decoder then): a circle far larger than the frame
(``alpha`` 0.001, or a cross of 1000 px) shrank the session's working window under the 12 px
OpenCV's DIS accepts. The staged decoder, told that protocol, must take it too.
"""

from __future__ import annotations

import warnings

import pytest
from vbc_mbc.encoder import encode
from vbc_mbc.params import MotionParams
from vbc_mbc.stages.pipeline import StagedDecoder
from vbc_sim.render import iter_frames


@pytest.fixture(scope="module")
def frames():
    return list(iter_frames(encode([1], MotionParams()), distance=2.0, seed=1, lead_s=0.5,
                            tail_s=0.5))


def _decode(frames, protocol):
    decoder = StagedDecoder(protocol=MotionParams.from_mapping(protocol))
    events = []
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a RuntimeWarning is a failure too
        for index, t, frame in frames:
            events += decoder.process(frame, t, index)
        events += decoder.finish()
    return [type(e).__name__ for e in events]


def test_a_circle_larger_than_the_frame_decodes_without_error(frames):
    # no OpenCV error or RuntimeWarning escapes (the legacy decoder opened a session whose
    # window spanned the frame; the staged one, told that protocol, opens none: its
    # calibration refuses a cross that small for so large a circle)
    assert "SignalLost" not in _decode(frames, {"alpha": 0.001})
