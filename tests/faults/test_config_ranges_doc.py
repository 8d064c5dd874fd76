"""docs/config-ranges.md holds every declared range exactly as the code declares it."""

from __future__ import annotations

from pathlib import Path

import pytest
from vbc_hybrid.decoder import DECODER_FIELDS as HYBRID
from vbc_lbc.decoder import DECODER_FIELDS as LBC
from vbc_lbc.params import LedParams
from vbc_mbc.params import MotionParams
from vbc_mbc.senders import SENDER_OPTIONS as MBC_SENDERS
from vbc_mbc.stages.calibration import CalibrationConfig
from vbc_mbc.stages.config import BufferConfig, LookBackConfig, SearchConfig, WindowConfig
from vbc_mbc.stages.reader import ReaderConfig
from vbc_sim.render import SCENE_OPTIONS, SimParams
from vbc_sim.senders import SENDER_OPTIONS as SIM_SENDERS

from vbc_core.params import ranges_doc

DOC = Path(__file__).resolve().parents[2] / "docs" / "config-ranges.md"


@pytest.mark.parametrize("spec", [MotionParams, LedParams, LBC, HYBRID,
                                  SCENE_OPTIONS, SimParams, ReaderConfig, CalibrationConfig,
                                  BufferConfig, SearchConfig, WindowConfig, LookBackConfig,
                                  MBC_SENDERS, SIM_SENDERS],
                         ids=["motion", "led", "lbc", "hybrid", "simulate", "sim-params",
                              "staged-reader", "staged-calibration", "staged-buffer",
                              "staged-search", "staged-window", "staged-lookback", "mbc-senders",
                              "sim-senders"])
def test_the_ranges_page_matches_the_code(spec):
    assert ranges_doc(spec) in DOC.read_text(encoding="utf-8"), (
        "docs/config-ranges.md is out of date: paste vbc_core.params.ranges_doc(...) again")
