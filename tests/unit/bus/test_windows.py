"""The tick window: what a process takes as the sim's tick."""

from __future__ import annotations

from ardoise.bus import windows


def test_the_next_ticks_and_a_resend_are_taken() -> None:
    assert windows.tick_refusal(0, -1, "sim") is None  # the first tick seen, whatever it is
    assert windows.tick_refusal(8, 7, "sim") is None
    assert windows.tick_refusal(7, 7, "sim") is None  # the master's resend of a stalled tick
    assert windows.tick_refusal(7 + windows.TICK_AHEAD, 7, "sim") is None


def test_old_copies_far_ticks_and_other_writers_are_refused() -> None:
    assert windows.tick_refusal(6, 7, "sim") == ("tick 7 or later (the last one seen)", "tick 6 (an old copy)")
    assert windows.tick_refusal(8 + windows.TICK_AHEAD, 7, "sim") == (f"a tick in 7..{7 + windows.TICK_AHEAD}", f"tick {8 + windows.TICK_AHEAD}")
    assert windows.tick_refusal(8, 7, "sim (unauthenticated)") == ("a tick written by sim", "one written by sim (unauthenticated)")
