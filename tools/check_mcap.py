#!/usr/bin/env python3
"""Independent check of a wirecal log with the PyPI `mcap` reader (pinned: mcap==1.6.0).

Reads the summary, iterates EVERY message, checks that each channel's count
matches the summary statistics, that every message is JSON-encoded with a
jsonschema schema and parses as JSON, and that the channels a log must have
are present. Exits 0 if all holds, 1 otherwise (with the reasons on stderr).

    python3 tools/check_mcap.py LOG.mcap [--truth]

--truth also requires the /truth/* channels (a simulated log).
"""

import json
import sys
from collections import Counter

from mcap.reader import make_reader

REQUIRED = [
    "/run/metadata",
    "/joint/command",
    "/joint/encoder",
    "/wire/counts",
    "/wire/length",
    "/tf",
    "/wires/scene",
]
TRUTH = ["/truth/params", "/truth/gripper", "/truth/wire"]


def check(path, want_truth):
    problems = []
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        if summary is None or summary.statistics is None:
            return ["the log has no summary statistics"]
        expected = {
            summary.channels[cid].topic: n
            for cid, n in summary.statistics.channel_message_counts.items()
        }
        counted = Counter()
        for schema, channel, message in reader.iter_messages():
            counted[channel.topic] += 1
            if channel.message_encoding != "json" or schema is None or schema.encoding != "jsonschema":
                problems.append(f"{channel.topic}: expected json messages with a jsonschema schema")
                continue
            try:
                json.loads(message.data)
            except ValueError as e:
                problems.append(f"{channel.topic} message {message.sequence}: not JSON: {e}")
        for topic, n in expected.items():
            if counted[topic] != n:
                problems.append(f"{topic}: summary counts {n} messages, read {counted[topic]}")
        for topic in set(counted) - set(expected):
            problems.append(f"{topic}: {counted[topic]} messages the summary does not count")
        for topic in REQUIRED + (TRUTH if want_truth else []):
            if topic not in expected:
                problems.append(f"missing channel {topic}")
        for schema in summary.schemas.values():
            try:
                json.loads(schema.data)
            except ValueError as e:
                problems.append(f"schema {schema.name}: not JSON: {e}")
        total = sum(counted.values())
        print(f"{path}: {total} messages on {len(counted)} channels, "
              f"{len(summary.chunk_indexes)} chunks, "
              f"{len(summary.schemas)} schemas: "
              + ", ".join(f"{t} {n}" for t, n in sorted(counted.items())))
    return problems


def main(argv):
    args = [a for a in argv[1:] if not a.startswith("--")]
    if len(args) != 1:
        print(__doc__, file=sys.stderr)
        return 2
    try:
        problems = check(args[0], "--truth" in argv)
    except Exception as e:  # a reader error is a failed check, not a crash
        problems = [f"reading failed: {type(e).__name__}: {e}"]
    for p in problems:
        print(f"check_mcap: {p}", file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
