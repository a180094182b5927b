"""Who wrote a message: the writer's name, sealed with the run's key.

Every ardoise process tags what it puts with its name (a zenoh attachment). On its
own that name is a claim anybody on the bus can make, so a foreign client could
forge the sim's tick or the recorder's acknowledgement. The launcher therefore
draws a random key for each run and hands it to the processes it starts
(``ARDOISE_RUN_KEY``, in their environment only); each attachment then carries a
keyed BLAKE2b MAC over the key's name, the writer's name and the payload, as
Jupyter's messaging protocol signs each message with the key of its connection
file. A receiver that holds the run key believes a name only when its MAC checks;
a forged or unsealed claim becomes ``"<name> (unauthenticated)"``, which is never
a process name (a name is one key segment: no spaces), so every "written by the
sim?" test refuses it.

A copy of a real message keeps a valid seal: consumers bound what they accept by
tick and sequence windows (and the recorder records each deterministic key's
ticks once, in increasing order), so a copy is recognised as one.

Attachment bytes: ``name`` (unsealed) or ``b"\\x01" + mac[16] + name`` (sealed).
"""

from __future__ import annotations

import hashlib
import hmac
import os
import secrets
from pathlib import Path

from ardoise.errors import SpecError

ENV = "ARDOISE_RUN_KEY"  # the run key, hex, in the environment of the processes the launcher starts
_SEALED = 1
_MAC = 16
UNAUTHENTICATED = " (unauthenticated)"


def new_key() -> str:
    """A fresh run key, as the hex text the launcher passes on."""
    return secrets.token_hex(32)


def parse_key(text: str) -> bytes:
    """The key from its hex text; raises SpecError naming what was expected."""
    try:
        key = bytes.fromhex(text.strip())
    except ValueError:
        raise SpecError(f"{ENV}: expected 64 hex digits, got {len(text)} characters that are not all hex") from None
    if len(key) < 16:
        raise SpecError(f"{ENV}: expected a key of at least 16 bytes (32 hex digits), got {len(key)} bytes")
    return key


def derived_key(secret_file: Path, run_id: str) -> str:
    """A run key every host can compute alone: from a secret file all hosts hold (a secured
    run's users file, written by ``ardoise certs``) and the run id."""
    h = hashlib.blake2b(secret_file.read_bytes(), digest_size=32, person=b"ardoise-run-key")
    h.update(run_id.encode())
    return h.hexdigest()


class Seal:
    """Seals this process's attachments and checks the others', with one run key (or none)."""

    def __init__(self, key: bytes | None) -> None:
        self._key = key

    @classmethod
    def from_env(cls, environ: dict[str, str] | None = None) -> Seal:
        text = (os.environ if environ is None else environ).get(ENV, "")
        return cls(parse_key(text) if text else None)

    @property
    def keyed(self) -> bool:
        """True when this process holds the run key (then it checks every writer it reads)."""
        return self._key is not None

    def _mac(self, key_name: bytes, writer: bytes, payload: bytes) -> bytes:
        assert self._key is not None
        h = hashlib.blake2b(key=self._key, digest_size=_MAC)
        h.update(len(key_name).to_bytes(2, "little"))
        h.update(key_name)
        h.update(len(writer).to_bytes(2, "little"))
        h.update(writer)
        h.update(payload)
        return h.digest()

    def attach(self, key_name: bytes, writer: bytes, payload: bytes) -> bytes:
        """The attachment of ``payload`` put by ``writer`` on the key named ``key_name``."""
        if self._key is None:
            return writer
        return bytes((_SEALED,)) + self._mac(key_name, writer, payload) + writer

    def writer(self, key_name: bytes, attachment: bytes | None, payload: bytes) -> str:
        """The writer's name if this process may believe it, else the claim marked unauthenticated."""
        if attachment is None:
            return "unknown writer (no attachment)"
        sealed = len(attachment) > _MAC and attachment[0] == _SEALED
        name_bytes = attachment[1 + _MAC :] if sealed else attachment
        try:
            name = name_bytes.decode("utf-8")
        except UnicodeDecodeError:
            return "unknown writer (bad attachment)"
        if self._key is None:
            return name  # nothing to check against: every claim is believed (a process started by hand)
        if sealed and hmac.compare_digest(attachment[1 : 1 + _MAC], self._mac(key_name, name_bytes, payload)):
            return name
        return name + UNAUTHENTICATED
