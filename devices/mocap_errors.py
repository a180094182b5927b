"""The error raised by the motion-capture readers (C3D, BVH) and mapping files."""

from __future__ import annotations

from ardoise.errors import ArdoiseError


class MocapError(ArdoiseError):
    """A motion-capture file or mapping does not hold what was expected.

    The message names the file, where the problem is (byte offset, frame or
    line, field), what was expected and what arrived.
    """
