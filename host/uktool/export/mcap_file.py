"""Write an export's messages into an MCAP file (JSON messages, jsonschema schemas)."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

from uktool.errors import UsageError
from uktool.export.messages import TOPICS, Message
from uktool.export.schemas import ENCODING, schema_bytes

PROFILE = ""  # no ROS profile: plain JSON messages
INSTALL = "pip install 'uktool[logs]' (or pip install mcap)"


# Write `messages` to `path` (one channel per topic that has messages); the count per topic.
def write_mcap(messages: list[Message], path: Path, metadata: dict[str, str]) -> dict[str, int]:
    try:
        from mcap.writer import Writer
    except ImportError:
        raise UsageError(f"export --mcap needs the mcap package: {INSTALL}") from None
    counts = Counter(m.topic for m in messages)
    with open(path, "wb") as f:
        writer = Writer(f)
        writer.start(profile=PROFILE, library="uktool")
        channels = {}
        for topic, name in TOPICS.items():
            if counts[topic]:
                sid = writer.register_schema(name, ENCODING, schema_bytes(name))
                channels[topic] = writer.register_channel(topic, "json", sid)
        writer.add_metadata("uktool", metadata)
        seq = Counter[str]()
        for m in messages:
            data = json.dumps(m.data, separators=(",", ":"), allow_nan=False).encode("utf-8")
            writer.add_message(channels[m.topic], m.log_time_ns, data, m.log_time_ns, seq[m.topic])
            seq[m.topic] += 1
        writer.finish()
    return {t: counts[t] for t in TOPICS if counts[t]}
