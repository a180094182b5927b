"""The key registry: expressions and topics, families, lookup, and what the recorder subscribes to."""

from __future__ import annotations

import pytest

from ardoise.bus import keys
from ardoise.bus import messages as m
from ardoise.bus.keys import Key, KeyFamily

FAMILY_IDS = [f.pattern for f in keys.FAMILIES]
KEY_IDS = [k.name for k in keys.KEYS]


def test_expr_prefixes_run_and_name() -> None:
    """Key.expr(run) is ``ardoise/<run>/<name>``."""
    assert keys.POSES.expr("trap-1") == "ardoise/trap-1/world/poses"


def test_topic_is_the_relative_name() -> None:
    """The MCAP topic of a key is its relative name."""
    assert keys.TICK.topic == "tick" and keys.CONTROL.topic == "control/state"


def test_str_is_the_name() -> None:
    """str(key) is its relative name, for messages."""
    assert str(keys.OUTCOME) == "run/outcome"


def test_family_call_fills_the_owner() -> None:
    """KeyFamily(owner) is a Key named after the pattern, with the family's type and flags."""
    key = keys.CONTRIBUTION("attraction")
    assert key == Key("agent/attraction/contribution", m.Contribution, blackboard=False, deterministic=True, writer="attraction")
    assert keys.INPUT("pad") == Key("input/pad", m.Input, blackboard=True, deterministic=True, writer="sim")
    assert keys.DEVICE("pad").deterministic is False


def test_family_call_returns_the_same_key_object() -> None:
    """Calling a family twice with one owner gives the identical Key (cached)."""
    assert keys.DEVICE("pad") is keys.DEVICE("pad")


@pytest.mark.parametrize("owner", ["", "a/b", "a*", "$x", "a@b"])
def test_invalid_owners_are_rejected(owner: str) -> None:
    """An owner that is empty or not a single plain key segment is refused, quoting it."""
    with pytest.raises(ValueError) as info:
        keys.CONTRIBUTION(owner)
    assert str(info.value) == f"owner must be a single key segment, got {owner!r}"


def test_owner_of_a_member() -> None:
    """KeyFamily.owner gives the owner segment of a member's name."""
    assert keys.CONTRIBUTION.owner("agent/repulsion/contribution") == "repulsion"
    assert keys.INPUT.owner("input/spacemouse") == "spacemouse"


@pytest.mark.parametrize(
    "name",
    ["agent//contribution", "agent/a/b/contribution", "agent/a/info", "xagent/a/contribution", "agent/a/contributions"],
)
def test_owner_of_a_non_member_is_none(name: str) -> None:
    """Names outside the family, with an empty or multi-segment owner, have no owner."""
    assert keys.CONTRIBUTION.owner(name) is None


def test_wildcard_matches_every_owner() -> None:
    """KeyFamily.wildcard(run) puts a ``*`` in the owner's place."""
    assert keys.CONTRIBUTION.wildcard("r") == "ardoise/r/agent/*/contribution"
    assert keys.INPUT.wildcard("r") == "ardoise/r/input/*"


@pytest.mark.parametrize("key", keys.KEYS, ids=KEY_IDS)
def test_lookup_every_registered_key(key: Key) -> None:
    """lookup(name) gives back each registered key."""
    assert keys.lookup(key.name) == key


@pytest.mark.parametrize("family", keys.FAMILIES, ids=FAMILY_IDS)
def test_lookup_every_family_member(family: KeyFamily) -> None:
    """lookup of a family member's name gives the family's key for that owner."""
    key = family("member-1")
    assert keys.lookup(key.name) == key
    assert keys.lookup(key.name).type is family.type


def test_lookup_prefers_the_registered_key_over_a_family() -> None:
    """``motion/leader`` is LEADER_MOTION itself, though it also fits ``motion/{}``."""
    assert keys.lookup("motion/leader") is keys.LEADER_MOTION


def test_lookup_error_lists_the_known_keys() -> None:
    """An unknown name raises KeyError listing every key and family pattern."""
    with pytest.raises(KeyError) as info:
        keys.lookup("world/posess")
    text = info.value.args[0]
    assert text.startswith("unknown key 'world/posess'; known keys: motion/leader, world/scene, world/poses")
    for k in keys.KEYS:
        assert k.name in text
    assert "agent/<name>/contribution" in text and "diag/log/<name>" in text


def test_lookup_of_a_bad_owner_raises_key_error() -> None:
    """lookup('input/a@b') raises KeyError like any other unknown name."""
    with pytest.raises(KeyError):
        keys.lookup("input/a@b")


def test_relative_strips_the_run_prefix() -> None:
    """relative(expr, run) gives the relative name; another run's expression is refused."""
    assert keys.relative("ardoise/r1/world/poses", "r1") == "world/poses"
    with pytest.raises(KeyError) as info:
        keys.relative("ardoise/r2/world/poses", "r1")
    assert info.value.args[0] == "key expression 'ardoise/r2/world/poses' is not under ardoise/r1/"


def test_recorded_exprs_exclude_agent_contributions() -> None:
    """The recorder subscribes to neither contributions nor motions: it takes them from the ledger."""
    exprs = keys.recorded_exprs("r")
    assert keys.CONTRIBUTION.wildcard("r") not in exprs
    assert keys.MOTION.wildcard("r") not in exprs
    assert keys.LEADER_MOTION.expr("r") not in exprs
    assert not any("contribution" in e for e in exprs)


def test_recorded_exprs_are_the_journal_and_what_is_not_deterministic() -> None:
    """The recorder subscribes to the journal and every non-deterministic key and family but its
    own ack; the deterministic keys (state, tick, outcome) come only in the journal."""
    exprs = keys.recorded_exprs("r")
    assert keys.JOURNAL.expr("r") in exprs
    for key in (keys.SCENE, keys.POSES, keys.COLLISION, keys.CONTROL, keys.OUTCOME, keys.TICK, keys.LEDGER):
        assert key.expr("r") not in exprs
    for family in (keys.DEVICE, keys.AGENT_INFO, keys.REJECTED, keys.LATENCY, keys.LOG):
        assert family.wildcard("r") in exprs
    for family in (keys.INPUT, keys.AGENT_MEMO, keys.PLANT, keys.CONTRIBUTION):
        assert family.wildcard("r") not in exprs
    assert keys.RECORDER_ACK.expr("r") not in exprs
    assert len(exprs) == len(set(exprs))


def test_liveliness_keys() -> None:
    """Liveliness tokens live under ``ardoise/<run>/alive/``."""
    assert keys.liveliness("r", "sim") == "ardoise/r/alive/sim"
    assert keys.liveliness_all("r") == "ardoise/r/alive/*"


def test_blackboard_keys_are_the_shared_state() -> None:
    """The blackboard is the world, the control state, the latched inputs, the agents' memos and the FMUs' outputs, nothing else."""
    shared = {k.name for k in keys.KEYS if k.blackboard} | {f.pattern for f in keys.FAMILIES if f.blackboard}
    assert {"world/scene", "world/poses", "world/collision", "control/state", "input/{}"} <= shared
    assert all(name.startswith(("world/", "input/")) or name in ("control/state", "agent/{}/memo", "plant/{}") for name in shared)


def test_diagnostics_are_not_deterministic() -> None:
    """Every ``diag/`` key is left out of replay's comparison."""
    diag = [k for k in keys.KEYS if k.name.startswith("diag/")] + [f for f in keys.FAMILIES if f.pattern.startswith("diag/")]
    assert diag and all(not k.deterministic for k in diag)


def test_every_key_names_its_one_writer() -> None:
    """Each key says who may write it: the sim its state and the tick protocol, the owner its own
    family's keys, the recorder its acknowledgement; only control requests are open to anyone."""
    assert keys.TICK.writer == keys.JOURNAL.writer == keys.OUTCOME.writer == keys.CONTROL.writer == "sim"
    assert keys.RECORDER_ACK.writer == "recorder"
    assert keys.CONTRIBUTION("a").writer == "a" and keys.DEVICE("pad").writer == "pad" and keys.REJECTED("x").writer == "x"
    assert keys.AGENT_MEMO("a").writer == "sim" and keys.INPUT("pad").writer == "sim" and keys.PLANT("f").writer == "sim"
    assert keys.CONTROL_REQUEST.may_write("anybody") and not keys.TICK.may_write("sim (unauthenticated)")
    assert [k.name for k in keys.KEYS if k.writer == ""] == [keys.LEADER_MOTION.name, keys.CONTROL_REQUEST.name]
