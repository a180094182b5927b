"""The tick protocol without the bus: who is due, how requests combine, live control, the barrier."""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest

from ardoise.bus import messages as m
from ardoise.sim.tick import Barrier, apply_request, clip_norm, combine, due_agents

DP, DO = 0.01, 0.02  # Δ_pos [m], Δ_or [rad]


def control(**agents: m.AgentControl) -> m.ControlState:
    return m.ControlState(tick=0, delta_pos=DP, delta_or=DO, agents=agents)


def contribution(agent: str, tick: int = 0, **deltas: m.Motion) -> m.Contribution:
    return m.Contribution(tick=tick, agent=agent, deltas={k.replace("__", "/"): v for k, v in deltas.items()})


def request(**fields: object) -> m.ControlRequest:
    return m.ControlRequest(tick=5, sender="test", **fields)  # type: ignore[arg-type]


# --- due_agents ---------------------------------------------------------------------------------


def test_rate_is_a_period_in_ticks() -> None:
    """An agent of rate 3 acts on ticks 0, 3, 6, 9 and no other."""
    ctl = control(a=m.AgentControl(rate=3))
    assert [t for t in range(10) if due_agents(t, ["a"], ctl)] == [0, 3, 6, 9]


def test_rate_one_acts_every_tick() -> None:
    """An agent of rate 1 is due on every tick."""
    ctl = control(a=m.AgentControl(rate=1))
    assert all(due_agents(t, ["a"], ctl) == ["a"] for t in range(5))


def test_paused_agents_are_never_due() -> None:
    """A paused agent is due on no tick, whatever its rate."""
    ctl = control(a=m.AgentControl(rate=1, paused=True), b=m.AgentControl(rate=2))
    assert [due_agents(t, ["a", "b"], ctl) for t in range(4)] == [["b"], [], ["b"], []]


def test_due_agents_keep_the_fixed_order() -> None:
    """Due agents come in the order given (the launch file's), not the control state's."""
    ctl = control(a=m.AgentControl(), b=m.AgentControl(), c=m.AgentControl())
    assert due_agents(0, ["c", "a", "b"], ctl) == ["c", "a", "b"]


def test_agents_without_control_are_not_due() -> None:
    """An agent named in the order but absent from the control state is skipped."""
    assert due_agents(0, ["ghost", "a"], control(a=m.AgentControl())) == ["a"]


# --- clip_norm ----------------------------------------------------------------------------------


def test_clip_norm_leaves_short_vectors() -> None:
    """A vector of norm at most the limit comes back unchanged."""
    assert clip_norm((0.3, 0.4, 0.0)).tolist() == [0.3, 0.4, 0.0]
    assert clip_norm((0.0, 0.0, 0.0)).tolist() == [0.0, 0.0, 0.0]


def test_clip_norm_scales_long_vectors_to_the_limit() -> None:
    """A vector longer than the limit is scaled down to it, keeping its direction."""
    assert np.allclose(clip_norm((3.0, 4.0, 0.0)), (0.6, 0.8, 0.0), rtol=0, atol=1e-15)
    assert np.allclose(clip_norm((0.0, 0.0, -10.0), limit=2.0), (0.0, 0.0, -2.0), rtol=0, atol=1e-15)


# --- combine --------------------------------------------------------------------------------------


def test_combine_scales_by_delta_pos_and_delta_or() -> None:
    """A request is in Δ units: translation × Δ_pos [m], rotation × Δ_or [rad]."""
    out = combine([contribution("a", motion__leader=m.Motion(translation=(0.5, 0.0, 0.0), rotation=(0.0, 0.0, 0.25)))], control())
    assert out["motion/leader"].translation.tolist() == [0.5 * DP, 0.0, 0.0]
    assert out["motion/leader"].rotation.tolist() == [0.0, 0.0, 0.25 * DO]


def test_combine_clips_each_request_to_norm_one() -> None:
    """Each request's translation and rotation are clipped to norm 1 before scaling."""
    out = combine([contribution("a", motion__leader=m.Motion(translation=(30.0, 40.0, 0.0), rotation=(0.0, -7.0, 0.0)))], control())
    assert np.allclose(out["motion/leader"].translation, (0.6 * DP, 0.8 * DP, 0.0), rtol=0, atol=1e-15)
    assert np.allclose(out["motion/leader"].rotation, (0.0, -DO, 0.0), rtol=0, atol=1e-15)


def test_combine_clips_before_summing() -> None:
    """Two full requests in one direction give two Δ steps: each is clipped, not the sum."""
    big = m.Motion(translation=(5.0, 0.0, 0.0))
    out = combine([contribution("a", motion__leader=big), contribution("b", motion__leader=big)], control())
    assert out["motion/leader"].translation.tolist() == [2 * DP, 0.0, 0.0]


def test_combine_sums_in_the_order_given() -> None:
    """Requests on one key add up left to right: ((a + b) + c) in floating point."""
    values = [(0.1, 0.7, -0.3), (0.2, 1e-9, 0.3), (0.3, -0.7, 1e-12)]
    out = combine([contribution(n, motion__leader=m.Motion(translation=v)) for n, v in zip("abc", values)], control())
    a, b, c = (np.asarray(v) * DP for v in values)
    assert out["motion/leader"].translation.tobytes() == ((a + b) + c).tobytes()


def test_combine_keeps_keys_apart() -> None:
    """Requests on different keys are combined separately; keys nobody wrote are absent."""
    out = combine(
        [
            contribution("a", motion__leader=m.Motion(translation=(1.0, 0.0, 0.0)), motion__box=m.Motion(rotation=(0.0, 0.0, 1.0))),
            contribution("b", motion__box=m.Motion(rotation=(0.0, 0.0, 1.0))),
        ],
        control(),
    )
    assert sorted(out) == ["motion/box", "motion/leader"]
    assert out["motion/box"].rotation.tolist() == [0.0, 0.0, 2 * DO]
    assert out["motion/leader"].rotation.tolist() == [0.0, 0.0, 0.0]


def test_combine_of_nothing_is_empty() -> None:
    """No contributions, or only empty ones, displace nothing."""
    assert combine([], control()) == {}
    assert combine([contribution("a"), contribution("b")], control()) == {}


def test_combine_is_deterministic() -> None:
    """The same contributions give bitwise the same displacements, call after call."""
    rng = np.random.default_rng(7)
    contributions = [
        contribution(
            f"agent{i}",
            motion__leader=m.Motion(translation=tuple(rng.normal(size=3).tolist()), rotation=tuple(rng.normal(size=3).tolist())),
        )
        for i in range(20)
    ]
    first, second = combine(contributions, control()), combine(list(contributions), control())
    for key in first:
        assert first[key].translation.tobytes() == second[key].translation.tobytes()
        assert first[key].rotation.tobytes() == second[key].rotation.tobytes()


# --- apply_request ---------------------------------------------------------------------------------


def two_agents() -> m.ControlState:
    return control(a=m.AgentControl(rate=1), b=m.AgentControl(rate=3))


def test_request_changes_rate() -> None:
    """A rate request changes that agent's rate only, at the tick given, with no refusal."""
    state, refusal = apply_request(two_agents(), request(agent="a", rate=4), tick=6)
    assert refusal == ""
    assert state == m.ControlState(tick=6, delta_pos=DP, delta_or=DO, agents={"a": m.AgentControl(rate=4), "b": m.AgentControl(rate=3)})


def test_request_pauses_and_resumes() -> None:
    """paused=True pauses an agent keeping its rate; paused=False makes it work again."""
    paused, _ = apply_request(two_agents(), request(agent="b", paused=True), tick=1)
    assert paused.agents["b"] == m.AgentControl(rate=3, paused=True)
    working, _ = apply_request(paused, request(agent="b", paused=False), tick=2)
    assert working.agents["b"] == m.AgentControl(rate=3, paused=False)


def test_request_changes_deltas() -> None:
    """delta_pos and delta_or requests replace Δ_pos and Δ_or; fields left None stay."""
    state, refusal = apply_request(two_agents(), request(delta_pos=0.05), tick=1)
    assert (refusal, state.delta_pos, state.delta_or) == ("", 0.05, DO)
    state, _ = apply_request(state, request(delta_or=0.5), tick=2)
    assert (state.delta_pos, state.delta_or) == (0.05, 0.5)


def test_request_does_not_mutate_the_old_state() -> None:
    """The state before a request is left as it was."""
    before = two_agents()
    apply_request(before, request(agent="a", rate=9, delta_pos=1.0), tick=1)
    assert before == two_agents()


def test_unknown_agent_is_refused() -> None:
    """A request for an agent not in the run is refused, listing the agents; the state is unchanged."""
    before = two_agents()
    state, refusal = apply_request(before, request(agent="zed", rate=2), tick=1)
    assert state is before
    assert refusal == "unknown agent 'zed'; agents: a, b"


@pytest.mark.parametrize("rate", [0, -3])
def test_rate_below_one_is_refused(rate: int) -> None:
    """A rate below 1 is refused: it is a period in ticks."""
    before = two_agents()
    state, refusal = apply_request(before, request(agent="a", rate=rate), tick=1)
    assert state is before
    assert refusal == f"rate must be an integer >= 1 (a period in ticks), got {rate}"


@pytest.mark.parametrize(
    ("fields", "shown"),
    [
        ({"delta_pos": math.nan}, "nan, 0.02"),
        ({"delta_pos": math.inf}, "inf, 0.02"),
        ({"delta_or": -math.inf}, "0.01, -inf"),
        ({"delta_or": 0.0}, "0.01, 0.0"),
        ({"delta_pos": -0.1}, "-0.1, 0.02"),
    ],
)
def test_non_finite_or_non_positive_delta_is_refused(fields: dict, shown: str) -> None:
    """Δ_pos and Δ_or must be finite and > 0; otherwise the request is refused with both values."""
    before = two_agents()
    state, refusal = apply_request(before, request(**fields), tick=1)
    assert state is before
    assert refusal == f"delta_pos and delta_or must be finite and > 0, got {shown}"


def test_refused_delta_leaves_the_agent_change_undone() -> None:
    """A request refused for its delta does not apply its agent change either."""
    before = two_agents()
    state, refusal = apply_request(before, request(agent="a", rate=5, delta_pos=math.nan), tick=1)
    assert state is before and refusal


def test_rate_without_agent_is_refused() -> None:
    """rate or paused without an agent is refused."""
    for fields in ({"rate": 2}, {"paused": True}):
        state, refusal = apply_request(two_agents(), request(**fields), tick=1)
        assert refusal == "rate and paused need an agent"


# --- Barrier ------------------------------------------------------------------------------------------


def test_barrier_completes_on_the_last_arrival_only() -> None:
    """arrive() says True exactly once: for the arrival that completes the armed set."""
    barrier = Barrier()
    barrier.arm(["a@0", "b@0", "device:d@0"])
    assert [barrier.arrive(x) for x in ("b@0", "a@0")] == [False, False]
    assert barrier.waiting == ["device:d@0"]
    assert not barrier.complete()
    assert barrier.arrive("device:d@0") is True
    assert barrier.complete() and barrier.waiting == []


def test_barrier_ignores_what_it_does_not_wait_for() -> None:
    """Items not armed, duplicates and items of another tick change nothing."""
    barrier = Barrier()
    barrier.arm(["a@1"])
    assert barrier.arrive("a@0") is False
    assert barrier.arrive("z@1") is False
    assert barrier.waiting == ["a@1"]
    assert barrier.arrive("a@1") is True
    assert barrier.arrive("a@1") is False


def test_empty_barrier_is_complete() -> None:
    """A tick nobody is due at is complete as soon as it is armed."""
    barrier = Barrier()
    barrier.arm([])
    assert barrier.complete()


def test_barrier_arrivals_from_many_threads_complete_it_once() -> None:
    """Concurrent arrivals: exactly one thread sees the completion."""

    barrier = Barrier()
    items = [f"agent{i}@7" for i in range(64)]
    barrier.arm(items)
    completions = []
    threads = [threading.Thread(target=lambda x=x: completions.append(barrier.arrive(x))) for x in items]
    for t in threads:
        t.start()
    for t in threads:
        t.join(10)
    assert completions.count(True) == 1 and barrier.complete()
