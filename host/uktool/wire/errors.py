"""The codec's own error types: decoding raises nothing else, whatever bytes arrive."""

from __future__ import annotations

from uktool.errors import DeviceError


class CodecError(DeviceError):
    """A frame or message could not be decoded or encoded."""


class CobsError(CodecError):
    """Malformed COBS data (a block running past the end, or a zero inside a frame)."""


class FrameError(CodecError):
    """A decoded frame is too short or too long."""


class CrcError(CodecError):
    """The frame's CRC-16 does not match its contents."""


class UnknownMessageError(CodecError):
    """A frame whose type id is not in the definition."""


class PayloadLengthError(CodecError):
    """A payload whose length does not fit the message layout."""


class FieldValueError(CodecError):
    """A field value that does not fit its wire type (encoding only)."""
