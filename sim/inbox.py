"""The master's inbox: contributions received and not applied yet, bounded.

A contribution is filed under (tick, agent), once. It is refused (and the reason
returned, for the master to record) when its tick is outside the window around the open
tick (``bus/windows.py``) or the inbox is full; a copy of one already held, or, in
lockstep, of an answer to a tick already closed (sent again after a stall), is dropped.
"""

from __future__ import annotations

import threading
from collections.abc import Iterable, Sequence
from typing import NamedTuple

from ardoise.bus import messages as m
from ardoise.bus import windows

Slot = tuple[int, str]  # (tick, agent)


class Offered(NamedTuple):
    """What became of an offered contribution: ``taken``, or refused (``expected``, ``got``)."""

    taken: bool
    refusal: tuple[str, str] | None = None


class Inbox:
    def __init__(self, agents: Sequence[str]) -> None:
        self.capacity = max(64, windows.INBOX_PER_AGENT * len(agents))
        self._items: dict[Slot, tuple[m.Contribution, bytes]] = {}
        self._lock = threading.Lock()
        self._closed = -1  # lockstep: answers to ticks up to this one are copies
        self.drop_closed = False  # lockstep: set by its driver (a replay may apply old answers late)

    def __len__(self) -> int:
        return len(self._items)

    def __contains__(self, slot: Slot) -> bool:
        return slot in self._items

    def offer(self, msg: m.Contribution, payload: bytes, now: int) -> Offered:
        """File ``msg`` (its bytes ``payload``) while tick ``now`` is the last opened."""
        outside = windows.outside_open_tick(msg.tick, now)
        if outside is not None:
            return Offered(False, (f"a contribution for {outside}", f"one for tick {msg.tick}"))
        slot = (msg.tick, msg.agent)
        with self._lock:
            if slot in self._items or (self.drop_closed and msg.tick <= self._closed):
                return Offered(False)  # a copy: silently dropped
            if len(self._items) >= self.capacity:
                return Offered(False, (f"room in the sim's inbox (at most {self.capacity} contributions held)", f"one for tick {msg.tick} with the inbox full"))
            self._items[slot] = (msg, payload)
        return Offered(True)

    def take(self, slots: Iterable[Slot], closing: int | None = None) -> list[tuple[m.Contribution, bytes]]:
        """The contributions of ``slots`` that are here, in that order, removed; ``closing``:
        the tick closed with them (copies of its answers are dropped from then on)."""
        with self._lock:
            if closing is not None:
                self._closed = closing
            return [self._items.pop(s) for s in slots if s in self._items]

    def take_up_to(self, t: int, rank: dict[str, int]) -> tuple[list[Slot], list[tuple[m.Contribution, bytes]]]:
        """Realtime: everything for ticks up to ``t``, oldest tick first, then in the fixed order."""
        with self._lock:
            slots = sorted((s for s in self._items if s[0] <= t), key=lambda s: (s[0], rank.get(s[1], 1 << 30)))
            return slots, [self._items.pop(s) for s in slots]

    def prune(self, t: int, agents: int) -> None:
        """Drop what can no longer be applied after tick ``t`` (a replay's answers its ledger never
        lists); looked at every 64 ticks, and only when more than the open tick's answers are held."""
        if t % 64 == 0 and len(self._items) > 2 * agents + 2:
            with self._lock:
                for slot in [s for s in self._items if s[0] < t - windows.LATE_TICKS]:
                    del self._items[slot]
