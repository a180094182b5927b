"""Errors raised by the 6-DOF device layer (spacenavd client, HID decoder, shaping).

Every message names what was expected and what arrived, so that a launch log is
enough to tell a missing daemon from a broken cable from a bad launch file.
"""

from __future__ import annotations

from ardoise.errors import ArdoiseError


class DeviceError(ArdoiseError):
    """Root of the device errors."""


class DeviceUnavailable(DeviceError):
    """The device or its daemon is not there (no socket, no hidapi, nothing plugged in)."""


class DeviceClosed(DeviceError):
    """The connection ended, possibly in the middle of a packet; the message says how far."""


class ProtocolError(DeviceError):
    """The daemon or the device sent bytes that do not follow its protocol."""


class BadSample(DeviceError):
    """A 6-DOF sample cannot be shaped: wrong length or a non-finite value."""
