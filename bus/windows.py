"""How far from the present a message may be and still be believed.

A sealed message (``bus/seal.py``) is the writer's, but it may be a copy re-published
later by anyone, and a process started by hand has no key to check seals with. So every
consumer also bounds what it accepts by the run's own clock, the tick: anything outside
these windows is refused, counted and recorded (``diag/rejected/<process>``), never
acted on, and nothing a consumer holds for later grows without bound.
"""

from __future__ import annotations

from ardoise.bus import keys

TICK_AHEAD = 4096  # a tick more than this ahead of the last one seen is refused [ticks]
LATE_TICKS = 4096  # a contribution older than this (realtime lateness, applied late by a replay's ledger) is refused: 4 s at 1 kHz [ticks]
SEQ_JUMP = 1 << 20  # a device's sample seq may not jump further than this past its last one
JOURNAL_AHEAD = 4096  # the recorder refuses a journal seq further than this past the last one handled
INBOX_PER_AGENT = LATE_TICKS + 2  # contributions the master holds per agent at most


def outside_open_tick(tick: int, now: int) -> str | None:
    """What a message stamped ``tick`` should have been stamped, while tick ``now`` is open: a tick
    no later than the next one and no more than ``LATE_TICKS`` old; None when it is inside."""
    if now - LATE_TICKS <= tick <= now + 1:
        return None
    return f"a tick in {now - LATE_TICKS}..{now + 1} (the open tick is {now})"


def tick_refusal(tick: int, last: int, writer: str) -> tuple[str, str] | None:
    """Why a ``tick`` message from ``writer`` must be refused by a process whose last tick is
    ``last`` (-1: none yet), as (expected, got); None when it is to be taken (``tick == last``
    is the master's resend of a stalled tick: answered again, not refused)."""
    if writer != keys.SIM:
        return f"a tick written by {keys.SIM}", f"one written by {writer}"
    if tick < last:
        return f"tick {last} or later (the last one seen)", f"tick {tick} (an old copy)"
    if last >= 0 and tick > last + TICK_AHEAD:
        return f"a tick in {last}..{last + TICK_AHEAD}", f"tick {tick}"
    return None
