"""The conventions every renderer shares: the render modes, named once."""

from __future__ import annotations

import pytest

from micropatterns.core.conventions import MODE_NAMES, MODES, RenderMode, mode_id
from micropatterns.errors import MicropatternsError


def test_mode_names_follow_mp_mode():
    assert MODE_NAMES == ("unfiltered", "naive", "filtered", "reference", "temporal", "footprint")
    assert [int(MODES[n]) for n in MODE_NAMES] == [0, 1, 2, 3, 6, 7]
    assert MODES["ours"] is RenderMode.FILTERED and MODES["sample"] is RenderMode.UNFILTERED


@pytest.mark.parametrize("mode, want", [("ours", RenderMode.FILTERED), (3, RenderMode.REFERENCE),
                                        ("naive", RenderMode.NAIVE), (0, RenderMode.UNFILTERED),
                                        (6, RenderMode.TEMPORAL), ("temporal", RenderMode.TEMPORAL),
                                        ("footprint", RenderMode.FOOTPRINT), (7, RenderMode.FOOTPRINT)])
def test_mode_id_gives_the_enum(mode, want):
    got = mode_id(mode)
    assert got is want and isinstance(got, RenderMode)


@pytest.mark.parametrize("mode", [4, 5, -1, True, "moments", 2.0, None])
def test_mode_id_refuses_debug_and_unknown_modes(mode):
    with pytest.raises(MicropatternsError, match="unknown render mode"):
        mode_id(mode)
