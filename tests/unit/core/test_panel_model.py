"""The panel's model without a bus or a terminal: what it shows, and the request each key sends.

ControlState, Tick, Rejection ──▶ PanelModel ──▶ rows, header, status line
                                      │
               toggle / rate / scale ─┴──▶ ControlRequest (sender "panel")
"""

from __future__ import annotations

import pytest

from ardoise.bus import messages as m
from ardoise.panel_model import PanelError, PanelModel, Row, describe
from ardoise.sim.tick import apply_request

DP, DO = 0.01, 0.02  # Δ_pos [m], Δ_or [rad]
DT_NS = 10_000_000  # a 100 Hz tick [ns]


def trap_control(tick: int = 0, **changes: m.AgentControl) -> m.ControlState:
    """The trap scenario's agents in launch order: repulsion 1, attraction 2, operator 3."""
    agents = {"repulsion": m.AgentControl(rate=1), "attraction": m.AgentControl(rate=2), "operator": m.AgentControl(rate=3)}
    agents.update(changes)
    return m.ControlState(tick=tick, delta_pos=DP, delta_or=DO, agents=agents)


def tick(t: int, stop: bool = False) -> m.Tick:
    return m.Tick(tick=t, sim_time_ns=t * DT_NS, due=[], versions={}, stop=stop)


def model(control: m.ControlState | None = None, at: int = 40) -> PanelModel:
    p = PanelModel("trap")
    p.on_control(control or trap_control())
    p.on_tick(tick(at))
    return p


def test_rows_follow_launch_order() -> None:
    """Rows list the agents in the control state's (launch) order, with λ, Pause/Work and activity in sim-time Hz."""
    rows = model(trap_control(operator=m.AgentControl(rate=3, paused=True))).rows()
    assert [r.agent for r in rows] == ["repulsion", "attraction", "operator"]
    assert rows[1] == Row("attraction", 2, False, 50.0)
    assert (rows[2].state, rows[2].activity_hz, rows[0].state) == ("Pause", None, "Work")


def test_activity_is_unknown_before_the_tick_period() -> None:
    """Before a tick past 0 the tick period is unknown, so no Hz is shown."""
    assert [r.activity_hz for r in model(at=0).rows()] == [None, None, None]


def test_nothing_before_a_control_state() -> None:
    """Without a control state there are no rows, and an action says the run has not been seen."""
    p = PanelModel("trap")
    assert (p.rows(), p.agents(), p.tick, p.header()) == ([], [], -1, "run trap   no tick yet")
    with pytest.raises(PanelError, match="no control state from run 'trap' yet"):
        p.toggle("operator")


def test_header_shows_tick_deltas_and_end() -> None:
    """The header names the run, the current tick, Δ_pos and Δ_or, and says when the run ended."""
    p = model(at=123)
    assert p.header() == "run trap   tick 123   Δ_pos 0.01 m   Δ_or 0.02 rad"
    p.on_tick(tick(124, stop=True))
    assert p.ended and p.header().endswith("run ended")


def test_toggle_pauses_a_working_agent_and_resumes_a_paused_one() -> None:
    """`p` asks to pause a working agent and to make a paused one work, with sender "panel" and the last tick seen."""
    assert model().toggle("operator") == m.ControlRequest(tick=40, sender="panel", agent="operator", paused=True)
    paused = model(trap_control(operator=m.AgentControl(rate=3, paused=True)))
    assert paused.toggle("operator") == m.ControlRequest(tick=40, sender="panel", agent="operator", paused=False)


def test_rate_steps_by_one() -> None:
    """`+` and `-` ask for λ ± 1 of that agent only."""
    p = model()
    assert p.rate("attraction", +1) == m.ControlRequest(tick=40, sender="panel", agent="attraction", rate=3)
    assert p.rate("operator", -1) == m.ControlRequest(tick=40, sender="panel", agent="operator", rate=2)


def test_rate_never_below_one() -> None:
    """At λ = 1, `-` asks for nothing; a big step down stops at 1."""
    p = model()
    assert p.rate("repulsion", -1) is None
    assert p.rate("operator", -10) == m.ControlRequest(tick=40, sender="panel", agent="operator", rate=1)


def test_delta_scaling_halves_and_doubles() -> None:
    """`[`/`]` ask for Δ_pos halved/doubled, `{`/`}` for Δ_or; the other Δ is left unset."""
    p = model()
    assert p.scale_delta_pos(0.5) == m.ControlRequest(tick=40, sender="panel", delta_pos=0.005)
    assert p.scale_delta_pos(2.0) == m.ControlRequest(tick=40, sender="panel", delta_pos=0.02)
    assert p.scale_delta_or(0.5) == m.ControlRequest(tick=40, sender="panel", delta_or=0.01)
    assert p.scale_delta_or(2.0) == m.ControlRequest(tick=40, sender="panel", delta_or=0.04)


@pytest.mark.parametrize("factor", [0.0, -2.0, float("inf"), float("nan")])
def test_bad_delta_factor_is_refused(factor: float) -> None:
    """A scale factor that is not finite and > 0 raises, naming it."""
    with pytest.raises(PanelError, match="finite and > 0"):
        model().scale_delta_pos(factor)


def test_unknown_agent_lists_the_agents() -> None:
    """An action on an agent not in the run raises, listing the run's agents."""
    with pytest.raises(PanelError, match="unknown agent 'nobody'; agents: repulsion, attraction, operator"):
        model().rate("nobody", 1)


def test_every_request_is_accepted_by_the_master() -> None:
    """Each request the model makes is one the master's apply_request accepts, and it changes what it says."""
    p = model()
    control = p.control
    for req, check in (
        (p.toggle("operator"), lambda s: s.agents["operator"].paused),
        (p.rate("attraction", 1), lambda s: s.agents["attraction"].rate == 3),
        (p.scale_delta_pos(2.0), lambda s: s.delta_pos == 2 * DP),
        (p.scale_delta_or(0.5), lambda s: s.delta_or == DO / 2),
    ):
        state, refused = apply_request(control, req, tick=41)
        assert refused == "" and check(state)


def test_shows_what_the_master_applied_not_what_was_asked() -> None:
    """Asking changes nothing on screen; the next control state from the master does."""
    p = model()
    p.toggle("operator")
    assert p.rows()[2].paused is False
    assert p.on_control(trap_control(tick=41, operator=m.AgentControl(rate=3, paused=True)))
    assert p.rows()[2].paused is True


def test_older_messages_do_not_overwrite_newer_ones() -> None:
    """A late-join answer older than what is held (a control state or a tick) is ignored."""
    p = model(trap_control(tick=50, attraction=m.AgentControl(rate=5)), at=60)
    assert not p.on_control(trap_control(tick=0))
    assert not p.on_tick(tick(10))
    assert (p.rows()[1].rate, p.tick) == (5, 60)


def test_latest_rejection_is_the_status_line() -> None:
    """The latest rejection is shown: who refused it, what, from whom and why."""
    p = model()
    assert p.rejection_line() == ""
    for count, rate in ((1, 0), (2, -1)):
        p.on_rejection(
            m.Rejection(tick=-1, by="sim", key="control/request", writer="panel", expected="a valid control request", got=f"rate must be an integer >= 1 (a period in ticks), got {rate}", count=count)
        )
    assert p.rejection_line() == "refused by sim (#2): control/request from panel: rate must be an integer >= 1 (a period in ticks), got -1"


def test_describe_names_the_fields_set() -> None:
    """A request is described by its agent and the fields it sets."""
    assert describe(m.ControlRequest(tick=1, sender="panel", agent="operator", paused=True)) == "operator: paused=True"
    assert describe(m.ControlRequest(tick=1, sender="panel", delta_pos=0.005)) == "delta_pos=0.005"
