"""The MBC decoder as a staged pipeline (``--decoder staged``).

Each stage is a small module that owns its state and has a narrow interface
(``update(...)`` / ``reset()``, plain values in and out), so that it can be tested alone:

* ``frames``      -- the frame buffer the look-back reads (grey frames, their times and indices);
* ``search``      -- full-frame search: flow, gate, tracks and cross candidates;
* ``window``      -- the locked window: the sender's tool point per frame, sub-pixel, cut into
  :class:`~vbc_mbc.stages.types.ToolStroke` moves at its rests;
* ``calibration`` -- per-session fits from the opening cross (and the first arcs): the window
  plane's centre and axes, one LVU's angle, the sender's own clock;
* ``reader``      -- pure: tool strokes in, LVU events out; no pixels;
* ``lookback``    -- a pure function that runs fresh stages over buffered frames;
* ``pipeline``    -- ``StagedDecoder``, the short coordinator behind ``process`` / ``finish``.
"""
