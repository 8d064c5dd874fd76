"""``StagedDecoder.annotate`` (the overlay ``vbc decode --annotate`` writes): the session's
window drawn on a copy of the frame, the frame given left as it was."""

from __future__ import annotations

import numpy as np
from vbc_mbc.stages.pipeline import StagedDecoder

from vbc_core.lvu import Toggle

SESSION_GREEN = (0, 200, 0)  # the window's colour while a session is read


def test_the_overlay_draws_the_open_sessions_window_on_a_copy(session_clip) -> None:
    dec = StagedDecoder()
    grey0 = session_clip.grey[0][2]
    searching = dec.annotate(grey0)  # before any session: a colour copy, nothing boxed
    assert searching.shape == (*grey0.shape, 3)
    opening, i = None, 0
    for i, t, grey in session_clip.grey:
        opening = next((e for e in dec.process(grey, t, i)
                        if isinstance(e, Toggle) and e.info.get("opens")), None)
        if opening is not None:
            break
    assert opening is not None
    bgr = {j: f for j, _, f in session_clip.frames}[i]  # the colour frame it opened on
    before = bgr.copy()
    out = dec.annotate(bgr)
    assert np.array_equal(bgr, before) and out is not bgr and out.shape == bgr.shape
    x0, y0, x1, y1 = (int(v) for v in opening.info["window_px"])
    mid_y, mid_x = (y0 + y1) // 2, (x0 + x1) // 2
    # the window's four edges, green; the frame unchanged well outside it
    for y, x in ((mid_y, x0), (mid_y, x1 - 1), (y0, mid_x), (y1 - 1, mid_x)):
        assert tuple(int(v) for v in out[y, x]) == SESSION_GREEN
    assert np.array_equal(out[y1 + 5:], bgr[y1 + 5:])
