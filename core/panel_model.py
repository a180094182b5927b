"""The master agent panel's model (paper, Figure 10), without a terminal or a bus.

:class:`PanelModel` holds what the master applied (its ``ControlState`` and the
latest tick) and turns each operator action into the ``ControlRequest`` that asks
for it; ``panel.py`` draws it and sends the requests.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ardoise.bus import messages as m
from ardoise.errors import ArdoiseError

SENDER = "panel"  # the ``sender`` of every request the panel sends


class PanelError(ArdoiseError):
    """An action the panel cannot turn into a request (no control state yet, unknown agent)."""


@dataclass(frozen=True)
class Row:
    """One line of the agent table."""

    agent: str
    rate: int  # λ_i: the agent acts on ticks t with t % rate == 0 [ticks]
    paused: bool
    activity_hz: float | None  # 1 / (λ_i · tick period), in sim time [Hz]; None until the period is known

    @property
    def state(self) -> str:
        return "Pause" if self.paused else "Work"


class PanelModel:
    """What the panel knows of a run, and the request each action asks for.

    Each action is computed from the state the master applied (the one on
    screen): pressing ``+`` twice within one tick asks for the same rate twice.
    Messages older than the ones held (by tick) are ignored, so a late-join
    answer never overwrites a live update.
    """

    def __init__(self, run: str, sender: str = SENDER) -> None:
        self.run = run
        self.sender = sender
        self._control: m.ControlState | None = None
        self._tick: m.Tick | None = None
        self._rejection: m.Rejection | None = None

    # -- what arrives from the bus --------------------------------------------------------
    def on_control(self, msg: m.ControlState) -> bool:
        """Take a control state; True if it changed what the panel shows."""
        if self._control is not None and (msg.tick < self._control.tick or msg == self._control):
            return False
        self._control = msg
        return True

    def on_tick(self, msg: m.Tick) -> bool:
        if self._tick is not None and (msg.tick < self._tick.tick or msg == self._tick):
            return False
        self._tick = msg
        return True

    def on_rejection(self, msg: m.Rejection) -> bool:
        self._rejection = msg
        return True

    # -- what it shows -------------------------------------------------------------------------
    @property
    def control(self) -> m.ControlState | None:
        return self._control

    @property
    def tick(self) -> int:
        """The last tick seen (-1 before any)."""
        seen = [x.tick for x in (self._tick, self._control) if x is not None]
        return max(seen, default=-1)

    @property
    def ended(self) -> bool:
        """The master announced its last tick."""
        return self._tick is not None and self._tick.stop

    @property
    def tick_period_ns(self) -> int | None:
        t = self._tick
        return t.sim_time_ns // t.tick if t is not None and t.tick > 0 else None

    def agents(self) -> list[str]:
        """The agents, in launch order (the order the master applies them in)."""
        return list(self._control.agents) if self._control is not None else []

    def rows(self) -> list[Row]:
        period = self.tick_period_ns
        out = []
        for name, a in self._control.agents.items() if self._control is not None else ():
            hz = None if period is None or a.paused else 1e9 / (period * a.rate)
            out.append(Row(name, a.rate, a.paused, hz))
        return out

    def header(self) -> str:
        parts = [f"run {self.run}", f"tick {self.tick}" if self.tick >= 0 else "no tick yet"]
        if self._control is not None:
            parts += [f"Δ_pos {self._control.delta_pos:g} m", f"Δ_or {self._control.delta_or:g} rad"]
        if self.ended:
            parts.append("run ended")
        return "   ".join(parts)

    def rejection_line(self) -> str:
        r = self._rejection
        if r is None:
            return ""
        return f"refused by {r.by} (#{r.count}): {r.key} from {r.writer}: {r.got}"

    # -- actions: the request each one sends --------------------------------------------------
    def _agent(self, agent: str) -> m.AgentControl:
        control = self._require()
        a = control.agents.get(agent)
        if a is None:
            raise PanelError(f"unknown agent {agent!r}; agents: {', '.join(control.agents)}")
        return a

    def _require(self) -> m.ControlState:
        if self._control is None:
            raise PanelError(f"no control state from run {self.run!r} yet")
        return self._control

    def _request(self, **fields: Any) -> m.ControlRequest:
        return m.ControlRequest(tick=self.tick, sender=self.sender, **fields)

    def toggle(self, agent: str) -> m.ControlRequest:
        """Pause ``agent`` if it works, make it work if it is paused."""
        return self._request(agent=agent, paused=not self._agent(agent).paused)

    def rate(self, agent: str, step: int) -> m.ControlRequest | None:
        """λ_i + ``step``, never below 1; None when that changes nothing (already at 1)."""
        a = self._agent(agent)
        rate = max(1, a.rate + step)
        return None if rate == a.rate else self._request(agent=agent, rate=rate)

    def scale_delta_pos(self, factor: float) -> m.ControlRequest:
        """Δ_pos × ``factor`` (2.0 doubles it, 0.5 halves it)."""
        return self._request(delta_pos=self._require().delta_pos * _factor(factor))

    def scale_delta_or(self, factor: float) -> m.ControlRequest:
        """Δ_or × ``factor``."""
        return self._request(delta_or=self._require().delta_or * _factor(factor))


def _factor(factor: float) -> float:
    if not (factor > 0 and factor != float("inf")):
        raise PanelError(f"a Δ scale factor must be finite and > 0, got {factor}")
    return factor


def describe(req: m.ControlRequest) -> str:
    """``operator: paused=True`` — a request, for people."""
    fields = {f: getattr(req, f) for f in ("rate", "paused", "delta_pos", "delta_or") if getattr(req, f) is not None}
    what = ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in fields.items())
    return f"{req.agent}: {what}" if req.agent else what


# --- the terminal UI ------------------------------------------------------------------------
