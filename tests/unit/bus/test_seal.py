"""The writer's seal: a name is believed only when its MAC over key, writer and payload checks."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from ardoise.bus.seal import ENV, Seal, derived_key, new_key, parse_key
from ardoise.errors import SpecError

KEY = parse_key(new_key())


def test_a_sealed_name_is_believed_by_a_holder_of_the_key() -> None:
    """What one process of the run seals, another checks: the name comes back as it was."""
    att = Seal(KEY).attach(b"tick", b"sim", b"payload")
    assert Seal(KEY).writer(b"tick", att, b"payload") == "sim"


def test_the_mac_is_an_independent_keyed_blake2b() -> None:
    """The 16-byte MAC is BLAKE2b keyed with the run key over length-prefixed key name and writer, then the payload."""
    att = Seal(KEY).attach(b"world/poses", b"sim", b"{}")
    h = hashlib.blake2b(b"\x0b\x00world/poses\x03\x00sim{}", key=KEY, digest_size=16)
    assert att == b"\x01" + h.digest() + b"sim"


@pytest.mark.parametrize(
    ("key", "payload", "claim"),
    [(b"tick", b"other payload", None), (b"recorder/ack", b"payload", None), (b"tick", b"payload", b"recorder")],
)
def test_a_changed_payload_key_or_name_is_unauthenticated(key: bytes, payload: bytes, claim: bytes | None) -> None:
    """A seal moved to another payload or key, or a name swapped under it, does not check."""
    att = Seal(KEY).attach(b"tick", b"sim", b"payload")
    if claim is not None:
        att = att[:17] + claim
    name = (claim or b"sim").decode()
    assert Seal(KEY).writer(key, att, payload) == f"{name} (unauthenticated)"


def test_an_unsealed_claim_or_another_runs_seal_is_unauthenticated() -> None:
    """A bare name (a foreign client) or a seal made with another key is marked, never believed."""
    assert Seal(KEY).writer(b"tick", b"sim", b"p") == "sim (unauthenticated)"
    other = Seal(parse_key(new_key())).attach(b"tick", b"sim", b"p")
    assert Seal(KEY).writer(b"tick", other, b"p") == "sim (unauthenticated)"


def test_without_a_key_every_claim_is_believed_and_nothing_is_sealed() -> None:
    """A process started by hand, with no run key, tags its name only and believes names (the old behaviour)."""
    assert Seal(None).attach(b"tick", b"sim", b"p") == b"sim"
    assert Seal(None).writer(b"tick", b"sim", b"p") == "sim"
    assert Seal(None).writer(b"tick", Seal(KEY).attach(b"tick", b"sim", b"p"), b"p") == "sim"


def test_missing_or_undecodable_attachments_are_named() -> None:
    assert Seal(KEY).writer(b"tick", None, b"p") == "unknown writer (no attachment)"
    assert Seal(KEY).writer(b"tick", b"\xff\xfe", b"p") == "unknown writer (bad attachment)"


@given(st.binary(max_size=300), st.binary(min_size=1, max_size=300))
def test_no_forgery_without_the_key(payload: bytes, attachment: bytes) -> None:
    """Whatever attachment a foreign client makes up, it is never believed as the sim's."""
    assert Seal(KEY).writer(b"tick", attachment, payload) != "sim"


def test_run_keys_from_the_environment_and_their_errors() -> None:
    text = new_key()
    assert Seal.from_env({ENV: text}).keyed and not Seal.from_env({}).keyed
    with pytest.raises(SpecError, match="ARDOISE_RUN_KEY: expected 64 hex digits, got 5 characters that are not all hex"):
        parse_key("zzzzz")
    with pytest.raises(SpecError, match="expected a key of at least 16 bytes .32 hex digits., got 2 bytes"):
        parse_key("abcd")


def test_hosts_derive_the_same_key_from_the_same_secret_and_run(tmp_path: Path) -> None:
    """Each host of a secured run computes the run key alone from the users file and the run id."""
    f = tmp_path / "users.txt"
    f.write_text("sim:pw\n")
    assert derived_key(f, "run-1") == derived_key(f, "run-1") != derived_key(f, "run-2")
    assert len(parse_key(derived_key(f, "run-1"))) == 32
