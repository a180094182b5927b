"""The master's journal: its deterministic stream, for the recorder, with acknowledgements.

Every value the master publishes on a deterministic key, each tick, each step's ledger
and the outcome are added in the order produced and sent as one ``tick/journal`` message
every ``every`` ticks (and at the stop tick, and whenever the master waits). The recorder
acknowledges what it has written; a journal not acknowledged yet is kept, to be sent again
as the same bytes after a stall. ``caught_up`` is the back-pressure: the master opens tick
t only once the recorder has acknowledged t - ``window``.
"""

from __future__ import annotations

import threading

import msgspec

from ardoise.bus import keys
from ardoise.bus import messages as m
from ardoise.bus.blackboard import Bus


class Journal:
    def __init__(self, bus: Bus, enabled: bool, every: int, window: int, back_pressure: bool) -> None:
        self.bus, self.enabled, self.every, self.window = bus, enabled, max(1, every), window
        self.back_pressure = enabled and back_pressure
        self._entries: list[tuple[str, msgspec.Raw]] = []
        self._ticks = 0
        self._seq = 0
        self._unacked: list[tuple[int, bytes]] = []  # (tick open when sent, bytes)
        self._lock = threading.Lock()
        self.acked = -1  # the last tick the recorder has written
        self.arrived = threading.Event()  # an acknowledgement came

    def add(self, key: keys.Key[msgspec.Struct], payload: bytes) -> None:
        if self.enabled:
            self._entries.append((key.name, msgspec.Raw(payload)))

    def tick_added(self, tick: int, finished: bool) -> None:
        """A tick was added: send the journal when ``every`` ticks are in or the run is ending."""
        self._ticks += 1
        if finished or self._ticks >= self.every:
            self.flush(tick)

    def flush(self, tick: int) -> None:
        """Send what the recorder has not had yet (one bus message); ``tick`` is the open tick."""
        self._ticks = 0
        if self._entries:
            entries, self._entries = self._entries, []
            payload = self.bus.put(keys.JOURNAL, m.Journal(tick=tick, entries=entries, seq=self._seq), express=True)
            self._seq += 1
            with self._lock:
                self._unacked.append((tick, payload))

    def acknowledge(self, tick: int) -> None:
        self.acked = max(self.acked, tick)
        with self._lock:
            self._unacked = [j for j in self._unacked if j[0] > self.acked]
        self.arrived.set()

    def unacknowledged(self) -> list[bytes]:
        with self._lock:
            return [payload for _t, payload in self._unacked]

    def resend(self) -> None:
        """Send the unacknowledged journals again, as the same bytes (the recorder handles each once)."""
        for payload in self.unacknowledged():
            self.bus.put_raw(keys.JOURNAL, payload, express=True)

    def caught_up(self, t: int) -> bool:
        """Whether tick ``t`` may open: the recorder is at most ``window`` ticks behind."""
        return not self.back_pressure or self.acked >= t - self.window
