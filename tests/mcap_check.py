#!/usr/bin/env python3
"""Reads a `wavegate station --record` MCAP file with PyPI's `mcap` (another reader than
ours) and prints a JSON summary: every channel with its schema and message count, the
frames, the commands, the time span, the `wavegate` metadata.

    python3 tests/mcap_check.py FILE [--frames N] [--commands M]

Every message is read in log-time order and parsed as JSON; each one must carry every field
its channel's JSON Schema lists; each image must be mono8 with `step * height` bytes of
base64 data; the commands' `seq` must increase. With `--frames` / `--commands`, the counts
must be exactly those. Exit 0 when all holds, 1 when something does not (the reason on
stderr), 2 when the file cannot be read. Needs `pip install mcap`.
"""

import argparse
import base64
import hashlib
import json
import sys

try:
    from mcap.reader import make_reader
except ImportError:
    print("mcap_check: the Python package `mcap` is missing: pip install mcap", file=sys.stderr)
    sys.exit(2)

TOPICS = {
    "/wavegate/image": "foxglove.RawImage",
    "/wavegate/scan": "foxglove.LaserScan",
    "/wavegate/force": "wavegate.Force",
    "/wavegate/person": "wavegate.Person",
    "/wavegate/link": "wavegate.Link",
    "/wavegate/state": "wavegate.StationFrame",
    "/wavegate/command": "wavegate.CommandDatagram",
    "/wavegate/input": "wavegate.OperatorInput",
    "/wavegate/event": "wavegate.PersonEvent",
}


class Bad(Exception):
    """The file is readable but not what a recording must be."""


def check(path, frames=None, commands=None):
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        if summary is None:
            raise Bad("no summary section (the recording was cut short)")
        channels = {}
        required = {}
        for ch in summary.channels.values():
            schema = summary.schemas.get(ch.schema_id)
            if schema is None:
                raise Bad(f"{ch.topic}: no schema")
            if ch.message_encoding != "json" or schema.encoding != "jsonschema":
                raise Bad(f"{ch.topic}: {ch.message_encoding} / {schema.encoding}, "
                          "expected json / jsonschema")
            props = json.loads(schema.data).get("properties", {})
            required[ch.topic] = sorted(props)
            channels[ch.topic] = {"schema": schema.name, "messages": 0}
        for topic, name in TOPICS.items():
            if topic not in channels:
                raise Bad(f"no {topic} channel")
            if channels[topic]["schema"] != name:
                raise Bad(f"{topic}: schema {channels[topic]['schema']}, expected {name}")
        metadata = {}
        for m in reader.iter_metadata():
            metadata[m.name] = dict(m.metadata)
        last_time = None
        seqs = []
        first_frame = last_frame = None
        start = end = None
        for _schema, channel, message in reader.iter_messages(log_time_order=True):
            topic = channel.topic
            if last_time is not None and message.log_time < last_time:
                raise Bad(f"{topic}: log time goes back at {message.log_time}")
            last_time = message.log_time
            start = message.log_time if start is None else start
            end = message.log_time
            try:
                value = json.loads(message.data)
            except ValueError as e:
                raise Bad(f"{topic}: a message is not JSON ({e})") from e
            missing = [k for k in required.get(topic, []) if k not in value]
            if missing:
                raise Bad(f"{topic}: a message lacks {missing}")
            if topic in channels:
                channels[topic]["messages"] += 1
            if topic == "/wavegate/image":
                if value["encoding"] != "mono8":
                    raise Bad(f"an image is {value['encoding']}, expected mono8")
                pixels = base64.b64decode(value["data"], validate=True)
                if len(pixels) != value["step"] * value["height"]:
                    raise Bad(f"an image has {len(pixels)} bytes for "
                              f"{value['step']}x{value['height']}")
                digest = hashlib.sha256(pixels).hexdigest()
                first_frame = first_frame or digest
                last_frame = digest
            elif topic == "/wavegate/command":
                seqs.append(value["seq"])
    if any(b <= a for a, b in zip(seqs, seqs[1:])):
        raise Bad("the commands' seq does not increase")
    n_frames = channels["/wavegate/image"]["messages"]
    n_commands = channels["/wavegate/command"]["messages"]
    if frames is not None and n_frames != frames:
        raise Bad(f"{n_frames} frames, expected {frames}")
    if commands is not None and n_commands != commands:
        raise Bad(f"{n_commands} commands, expected {commands}")
    return {
        "file": path,
        "channels": channels,
        "frames": n_frames,
        "commands": n_commands,
        "first_frame_sha256": first_frame,
        "last_frame_sha256": last_frame,
        "duration_s": (end - start) / 1e9 if start is not None else 0.0,
        "metadata": metadata,
    }


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("file")
    p.add_argument("--frames", type=int)
    p.add_argument("--commands", type=int)
    a = p.parse_args()
    try:
        result = check(a.file, a.frames, a.commands)
    except Bad as e:
        print(f"mcap_check: {a.file}: {e}", file=sys.stderr)
        return 1
    except Exception as e:  # the mcap reader's own errors: an unreadable file
        print(f"mcap_check: {a.file}: cannot read it ({type(e).__name__}: {e})", file=sys.stderr)
        return 2
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
