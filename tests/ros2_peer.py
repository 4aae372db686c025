#!/usr/bin/env python3
"""An independent ROS 2 peer for wavegate's tests, on Eclipse Cyclone DDS (PyPI `cyclonedds`).

The message types are declared here from the ROS `.msg` definitions (ROS 2 Humble/Jazzy,
vision_msgs 4), not from wavegate's code, so a test that passes means two implementations
agree. ROS topic `/x/y` is DDS topic `rt/x/y`; type `pkg/Name` is `pkg::msg::dds_::Name_`.

Output: one JSON object per line on stdout. Floats are printed exactly (Python's shortest
round-trip repr, so parse them with a correctly rounded parser); `inf`, `-inf` and `nan`,
which JSON lacks, are the strings "inf", "-inf", "nan" (and are accepted so on input).

A topic is given as NAME:TYPE[:QOS], e.g. `/wavegate/scan:sensor_msgs/LaserScan` or
`/cmd_vel:Twist:reliable`; QOS is `best-effort` or `reliable` (default: best-effort for
sensor_msgs types, as ROS's sensor-data profile; reliable otherwise).

Run it inside a private network namespace (discovery multicasts on every interface); the
peer also binds Cyclone to the loopback interface only (LOOPBACK_ONLY below), and the
tests start wavegate with --ros-localhost-only, so nothing would leave even outside one:
    unshare --net sh -c 'ip link set lo up && ip link set lo multicast on &&
        ip route add 224.0.0.0/4 dev lo && exec python3 tests/ros2_peer.py listen ...'

Subcommands (each documented in its function's docstring): listen, publish,
publish-images, bench.
"""

import argparse
import collections.abc
import glob
import json
import math
import os
import struct
import subprocess
import sys
import threading
import time
import typing
import zlib
from dataclasses import dataclass, field, fields, is_dataclass
from fractions import Fraction

import cyclonedds.idl.types as t
from cyclonedds.core import Policy, Qos, ReadCondition, SampleState, ViewState, InstanceState, WaitSet
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds._clayer import ddspy_write
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration


# --- the messages, from their .msg files --------------------------------------------------

@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: t.int32
    nanosec: t.uint32


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time
    frame_id: str


@dataclass
class Image(IdlStruct, typename="sensor_msgs::msg::dds_::Image_"):
    header: Header
    height: t.uint32
    width: t.uint32
    encoding: str
    is_bigendian: t.uint8
    step: t.uint32
    data: t.sequence[t.uint8]


@dataclass
class ImageBytes(IdlStruct, typename="sensor_msgs::msg::dds_::Image_"):
    """`Image` with `data` as bytes: serialised only (see `Peer.write_image_fast`), never
    given to a Topic (its XTypes description would not build)."""
    header: Header
    height: t.uint32
    width: t.uint32
    encoding: str
    is_bigendian: t.uint8
    step: t.uint32
    data: bytes


@dataclass
class LaserScan(IdlStruct, typename="sensor_msgs::msg::dds_::LaserScan_"):
    header: Header
    angle_min: t.float32
    angle_max: t.float32
    angle_increment: t.float32
    time_increment: t.float32
    scan_time: t.float32
    range_min: t.float32
    range_max: t.float32
    ranges: t.sequence[t.float32]
    intensities: t.sequence[t.float32]


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: t.float64
    y: t.float64
    z: t.float64


@dataclass
class Twist(IdlStruct, typename="geometry_msgs::msg::dds_::Twist_"):
    linear: Vector3
    angular: Vector3


@dataclass
class Wrench(IdlStruct, typename="geometry_msgs::msg::dds_::Wrench_"):
    force: Vector3
    torque: Vector3


@dataclass
class WrenchStamped(IdlStruct, typename="geometry_msgs::msg::dds_::WrenchStamped_"):
    header: Header
    wrench: Wrench


@dataclass
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: t.float64
    y: t.float64
    z: t.float64


@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: t.float64
    y: t.float64
    z: t.float64
    w: t.float64


@dataclass
class Pose(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    position: Point
    orientation: Quaternion


@dataclass
class PoseWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::PoseWithCovariance_"):
    pose: Pose
    covariance: t.array[t.float64, 36]


@dataclass
class ObjectHypothesis(IdlStruct, typename="vision_msgs::msg::dds_::ObjectHypothesis_"):
    class_id: str
    score: t.float64


@dataclass
class ObjectHypothesisWithPose(IdlStruct, typename="vision_msgs::msg::dds_::ObjectHypothesisWithPose_"):
    hypothesis: ObjectHypothesis
    pose: PoseWithCovariance


@dataclass
class Point2D(IdlStruct, typename="vision_msgs::msg::dds_::Point2D_"):
    x: t.float64
    y: t.float64


@dataclass
class Pose2D(IdlStruct, typename="vision_msgs::msg::dds_::Pose2D_"):
    position: Point2D
    theta: t.float64


@dataclass
class BoundingBox2D(IdlStruct, typename="vision_msgs::msg::dds_::BoundingBox2D_"):
    center: Pose2D
    size_x: t.float64
    size_y: t.float64


@dataclass
class Detection2D(IdlStruct, typename="vision_msgs::msg::dds_::Detection2D_"):
    header: Header
    results: t.sequence[ObjectHypothesisWithPose]
    bbox: BoundingBox2D
    id: str


@dataclass
class Detection2DArray(IdlStruct, typename="vision_msgs::msg::dds_::Detection2DArray_"):
    header: Header
    detections: t.sequence[Detection2D]


# The types a topic may carry, by their ROS names.
TYPES = {
    "sensor_msgs/Image": Image,
    "sensor_msgs/LaserScan": LaserScan,
    "geometry_msgs/Twist": Twist,
    "geometry_msgs/WrenchStamped": WrenchStamped,
    "vision_msgs/Detection2DArray": Detection2DArray,
}


# --- JSON, exactly -----------------------------------------------------------------------

def to_plain(value):
    """A message as JSON-ready data: floats exact, non-finite ones as strings."""
    if is_dataclass(value):
        return {f.name: to_plain(getattr(value, f.name)) for f in fields(value)}
    if isinstance(value, (list, tuple)):
        return [to_plain(v) for v in value]
    if isinstance(value, (bytes, bytearray)):
        return list(value)
    if isinstance(value, float) and not math.isfinite(value):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
    return value


def from_plain(hint, value):
    """`value` (as `to_plain` writes it) as an instance of the field type `hint`."""
    if typing.get_origin(hint) is typing.Annotated:
        hint = typing.get_args(hint)[0]
    if is_dataclass(hint):
        hints = typing.get_type_hints(hint, include_extras=True)
        missing = {f.name for f in fields(hint)} - set(value)
        if missing:
            raise ValueError(f"{hint.__name__} without {sorted(missing)}")
        return hint(**{f.name: from_plain(hints[f.name], value[f.name]) for f in fields(hint)})
    if typing.get_origin(hint) in (list, collections.abc.Sequence):
        (inner,) = typing.get_args(hint)
        return [from_plain(inner, v) for v in value]
    if hint is float:
        return float(value)  # float("inf"), float("nan") too
    if hint is bytes:
        return bytes(value)
    return value


def dumps(obj):
    return json.dumps(obj, ensure_ascii=False, allow_nan=False, separators=(",", ":"))


def emit(obj):
    sys.stdout.write(dumps(obj) + "\n")
    sys.stdout.flush()


# --- topics and QoS ----------------------------------------------------------------------

@dataclass
class TopicSpec:
    name: str  # the ROS name, /wavegate/scan
    type_name: str  # sensor_msgs/LaserScan
    reliable: bool

    @property
    def cls(self):
        return TYPES[self.type_name]


def topic_spec(text):
    """NAME:TYPE[:QOS] (argparse type)."""
    parts = text.split(":")
    if len(parts) not in (2, 3):
        raise argparse.ArgumentTypeError(f"{text!r}: expected NAME:TYPE[:best-effort|reliable]")
    name, type_name = parts[0], parts[1]
    if "/" not in type_name:
        matches = [k for k in TYPES if k.endswith("/" + type_name)]
        type_name = matches[0] if len(matches) == 1 else type_name
    if type_name not in TYPES:
        raise argparse.ArgumentTypeError(f"type {type_name!r}: expected one of {', '.join(TYPES)}")
    if not name.startswith("/"):
        name = "/" + name
    if len(parts) == 3:
        if parts[2] not in ("best-effort", "reliable"):
            raise argparse.ArgumentTypeError(f"QoS {parts[2]!r}: expected best-effort or reliable")
        reliable = parts[2] == "reliable"
    else:
        reliable = not type_name.startswith("sensor_msgs/")
    return TopicSpec(name, type_name, reliable)


def qos(spec, depth):
    reliability = (Policy.Reliability.Reliable(duration(seconds=1)) if spec.reliable
                   else Policy.Reliability.BestEffort)
    return Qos(reliability, Policy.Durability.Volatile, Policy.History.KeepLast(depth))


# Cyclone on the loopback interface only (as ROS_LOCALHOST_ONLY=1 does for rmw_cyclonedds).
LOOPBACK_ONLY = ('<CycloneDDS><Domain id="any"><General><Interfaces>'
                 '<NetworkInterface name="lo"/></Interfaces></General></Domain></CycloneDDS>')


class Peer:
    """One DDS participant with readers and writers on ROS topics."""

    def __init__(self, domain, echo=True):
        os.environ.setdefault("CYCLONEDDS_URI", LOOPBACK_ONLY)
        self.dp = DomainParticipant(domain)
        self.echo = echo  # print each sample taken
        self.topics = {}
        self.readers = []  # (spec, reader)
        self.writers = {}  # ROS name -> (spec, writer)
        self.waitset = WaitSet(self.dp)
        self.counts = {}
        self.invalid = 0

    def _topic(self, spec):
        if spec.name not in self.topics:
            self.topics[spec.name] = Topic(self.dp, "rt" + spec.name, spec.cls)
        return self.topics[spec.name]

    def reader(self, spec):
        # A deep history: a slow print must not drop what came.
        r = DataReader(self.dp, self._topic(spec), qos=qos(spec, 1000))
        self.waitset.attach(ReadCondition(r, SampleState.Any | ViewState.Any | InstanceState.Any))
        self.readers.append((spec, r))
        self.counts[spec.name] = 0

    def writer(self, spec):
        self.writers[spec.name] = (spec, DataWriter(self.dp, self._topic(spec), qos=qos(spec, 10)))

    def wait_matched(self, seconds):
        """Every reader matched a writer and every writer a reader; prints the ready line."""
        end = time.monotonic() + seconds
        while True:
            unmatched = [s.name for s, r in self.readers if not r.get_matched_publications()]
            unmatched += [s.name for s, w in self.writers.values() if not w.get_matched_subscriptions()]
            if not unmatched:
                emit({"ready": True})
                return True
            if time.monotonic() > end:
                emit({"ready": False, "unmatched": unmatched})
                return False
            time.sleep(0.01)

    def take(self, wait):
        """Prints every valid sample that came (waiting at most `wait` s for one); returns them."""
        self.waitset.wait(duration(seconds=wait))
        got = []
        for spec, r in self.readers:
            for sample in r.take(N=100):
                if not sample.sample_info.valid_data:  # a writer left: no data
                    self.invalid += 1
                    continue
                self.counts[spec.name] += 1
                arrived = time.monotonic_ns()
                if self.echo:
                    emit({"topic": spec.name, "type": spec.type_name, "mono_ns": arrived,
                          "msg": to_plain(sample)})
                got.append((spec, sample, arrived))
        return got

    def write(self, topic, message):
        spec, w = self.writers[topic]
        w.write(message)

    def write_image_fast(self, topic, image):
        """Writes an Image as `write` does, serialised through `ImageBytes` (the same CDR:
        `uint8[]` and `bytes` are both a uint32 length and the bytes), which Cyclone's
        binding copies in one go: field by field a 640x480 frame takes 30 ms here, too slow
        to publish 30 Hz. Only the bench needs it."""
        spec, w = self.writers[topic]
        ser = ImageBytes(**{f.name: getattr(image, f.name) for f in fields(Image)}).serialize()
        ser = ser.ljust((len(ser) + 3) & ~3, b"\0")
        if ddspy_write(w._ref, ser) < 0:
            raise RuntimeError(f"write on {topic} failed")

    def done(self):
        emit({"done": True, "counts": self.counts, "invalid": self.invalid})


# --- images ------------------------------------------------------------------------------

def png_grey(path):
    """An 8-bit greyscale, non-interlaced PNG as (width, height, bytes)."""
    with open(path, "rb") as f:
        data = f.read()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError(f"{path}: not a PNG")
    pos, idat = 8, []
    width = height = None
    while pos < len(data):
        (n,) = struct.unpack(">I", data[pos:pos + 4])
        kind, body = data[pos + 4:pos + 8], data[pos + 8:pos + 8 + n]
        pos += 12 + n
        if kind == b"IHDR":
            width, height, depth, colour, _, _, interlace = struct.unpack(">IIBBBBB", body)
            if (depth, colour, interlace) != (8, 0, 0):
                raise ValueError(f"{path}: expected 8-bit grey, not interlaced")
        elif kind == b"IDAT":
            idat.append(body)
        elif kind == b"IEND":
            break
    raw = zlib.decompress(b"".join(idat))
    out, prev = bytearray(), bytearray(width)
    for y in range(height):
        kind = raw[y * (width + 1)]
        row = bytearray(raw[y * (width + 1) + 1:(y + 1) * (width + 1)])
        for x in range(width):
            a = row[x - 1] if x else 0
            b = prev[x]
            c = prev[x - 1] if x else 0
            if kind == 1:
                row[x] = (row[x] + a) & 255
            elif kind == 2:
                row[x] = (row[x] + b) & 255
            elif kind == 3:
                row[x] = (row[x] + (a + b) // 2) & 255
            elif kind == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                row[x] = (row[x] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
            elif kind != 0:
                raise ValueError(f"{path}: filter {kind}")
        out += row
        prev = row
    return width, height, bytes(out)


def scaled(width, height, grey, size):
    """Nearest-neighbour scaling of a grey plane to size (w, h)."""
    w, h = size
    xs = [x * width // w for x in range(w)]
    rows = [grey[y * width:(y + 1) * width] for y in range(height)]
    return b"".join(bytes(rows[y * height // h][x] for x in xs) for y in range(h))


def encoded(grey, width, encoding):
    """A grey plane in `encoding` (colour as R = G = B, YUV with neutral chroma); (step, data)."""
    if encoding == "mono8":
        return width, grey
    if encoding in ("rgb8", "bgr8"):
        return 3 * width, bytes(v for g in grey for v in (g, g, g))
    if encoding in ("yuyv", "yuv422_yuy2"):
        return 2 * width, bytes(v for g in grey for v in (g, 128))
    if encoding in ("yuv422", "uyvy"):
        return 2 * width, bytes(v for g in grey for v in (128, g))
    raise ValueError(f"encoding {encoding!r}")


def stamp(epoch, k, rate):
    """`epoch` s plus k / rate s, the nanoseconds rounded as Rust's Duration::from_secs_f64
    rounds the double k / rate (so a node's "time since the first stamp" is that Duration)."""
    ns = round(Fraction(k / rate) * 10**9)
    return Time(epoch + ns // 10**9, ns % 10**9)


def bad_images(epoch):
    """Three images a node must refuse: step, size and data length that disagree; a mono16
    one; a 20000x20000 one (claimed, with 16 bytes of data). Stamped from epoch + 1000 s."""
    def h(k):
        return Header(Time(epoch + 1000 + k, 0), "camera")
    return [
        ("data-length", Image(h(0), 96, 128, "mono8", 0, 128, bytes([7] * (128 * 96 - 5)))),
        ("encoding", Image(h(1), 96, 128, "mono16", 0, 256, bytes([7] * (256 * 96)))),
        ("too-large", Image(h(2), 20000, 20000, "mono8", 0, 20000, bytes([7] * 16))),
    ]


def load_frames(directory, size=None, limit=None):
    paths = sorted(glob.glob(os.path.join(directory, "*.png")))[:limit]
    if not paths:
        raise SystemExit(f"no PNG in {directory}")
    frames = []
    for p in paths:
        w, h, grey = png_grey(p)
        if size and size != (w, h):
            grey, (w, h) = scaled(w, h, grey, size), size
        frames.append((w, h, grey))
    return frames


# --- subcommands -------------------------------------------------------------------------

def cmd_listen(args):
    """listen --topic NAME:TYPE[:QOS] ... [--count N] [--seconds S]

    Subscribes to every topic, prints {"ready":true} once each reader has matched a writer
    (or {"ready":false,"unmatched":[...]} and exits 1 after --match-timeout), then one
    {"topic","type","mono_ns","msg"} line per valid sample (mono_ns: CLOCK_MONOTONIC at
    arrival), until every topic got N samples or S seconds passed; then {"done":true,...}.
    """
    peer = Peer(args.domain)
    for spec in args.topic:
        peer.reader(spec)
    if not peer.wait_matched(args.match_timeout):
        return 1
    end = time.monotonic() + args.seconds
    while time.monotonic() < end:
        peer.take(min(0.1, max(0.0, end - time.monotonic())))
        if args.count and all(n >= args.count for n in peer.counts.values()):
            break
    peer.done()
    return 0


def cmd_publish(args):
    """publish --topic NAME:TYPE[:QOS] ... --json FILE|- [--repeat N] [--interval S]

    Reads messages as JSON lines {"topic": NAME, "msg": {...}} (the fields as `listen`
    prints them; "inf"/"-inf"/"nan" for non-finite floats), creates a writer per topic,
    prints {"ready":true} once each writer has matched a reader, then writes the messages
    in order, the whole list --repeat times --interval s apart (a best-effort topic has no
    repair: a reader that matched late gets a later copy), and waits for the reliable
    writers' acknowledgements before leaving.
    """
    source = sys.stdin if args.json == "-" else open(args.json, encoding="utf-8")
    with source:
        lines = [json.loads(line) for line in source if line.strip()]
    peer = Peer(args.domain)
    for spec in args.topic:
        peer.writer(spec)
    messages = []
    for line in lines:
        if line["topic"] not in peer.writers:
            raise SystemExit(f"message for {line['topic']}: no --topic for it")
        spec, _ = peer.writers[line["topic"]]
        messages.append((spec.name, from_plain(spec.cls, line["msg"])))
    if not peer.wait_matched(args.match_timeout):
        return 1
    for k in range(args.repeat):
        if k:
            time.sleep(args.interval)
        for topic, message in messages:
            peer.write(topic, message)
        emit({"written": len(messages), "round": k})
    for spec, w in peer.writers.values():
        if spec.reliable:
            w.wait_for_acks(duration(seconds=5))
    emit({"done": True})
    return 0


def cmd_publish_images(args):
    """publish-images --topic /camera/image_raw --frames DIR --rate HZ [--encoding E]
                      [--listen NAME:TYPE[:QOS] ...] [--lockstep] [--bad-before K]
                      [--size WxH] [--count N] [--after S]

    Publishes the PNG frames of DIR (name order, 8-bit grey; --size scales them, nearest
    neighbour; --count cycles them) as sensor_msgs/Image in --encoding (mono8, rgb8, bgr8,
    yuv422, yuyv: the grey as R = G = B or with neutral chroma), frame k stamped
    --epoch + k/HZ s (see `stamp`), frame id "camera", HZ frames a second. With --listen
    the same participant reads those topics (their readers exist before the first image)
    and prints their samples as `listen` does; --lockstep publishes the next frame only
    once every listened topic has answered this one (matched by header stamp; at most
    --answer-timeout s), sending it again (at most --retries times) when nothing at all
    answered it. --bad-before K publishes the three images of `bad_images` before
    frame K. Prints {"ready":true} after the matches, {"published":k,"stamp":..,"mono_ns":..}
    per image, listens --after s more, then {"done":true,...}.
    """
    frames = load_frames(args.frames, args.size)
    peer = Peer(args.domain)
    # The readers first: a node learns of them before it learns of the image writer, so
    # its best-effort writers know them by the time it takes the first image (discovery
    # is not symmetric: our readers matching its writers does not mean the reverse).
    for spec in args.listen:
        peer.reader(spec)
    peer.writer(TopicSpec(args.topic, "sensor_msgs/Image", False))
    if not peer.wait_matched(args.match_timeout):
        return 1
    period = 1.0 / args.rate
    count = args.count or len(frames)
    encoded_frames = [(w, h) + encoded(g, w, args.encoding) for w, h, g in frames]
    answered = {}  # stamp -> topics that answered it

    def note(got):
        for spec, sample, _ in got:
            header = getattr(sample, "header", None)
            if header is not None:
                key = (header.stamp.sec, header.stamp.nanosec)
                answered.setdefault(key, set()).add(spec.name)

    start = time.monotonic()
    for k in range(count):
        if k == args.bad_before:
            for kind, image in bad_images(args.epoch):
                peer.write(args.topic, image)
                emit({"published_bad": kind, "stamp": to_plain(image.header.stamp)})
        w, h, step, data = encoded_frames[k % len(encoded_frames)]
        s = stamp(args.epoch, k, args.rate)
        image = Image(Header(s, "camera"), h, w, args.encoding, 0, step, data)
        # Paced on a fixed schedule (no drift from the time a write takes).
        delay = start + k * period - time.monotonic()
        while delay > 0:
            if peer.readers:
                note(peer.take(delay))
            else:
                time.sleep(delay)
            delay = start + k * period - time.monotonic()
        mono = time.monotonic_ns()
        peer.write(args.topic, image)
        emit({"published": k, "stamp": to_plain(s), "mono_ns": mono})
        if args.lockstep and peer.readers:
            want = {spec.name for spec, _ in peer.readers}
            for attempt in range(1 + args.retries):
                if attempt:
                    # No answer at all: the node never took the image (a best-effort sample
                    # sent before its reader knew our writer is dropped), so sending it
                    # again cannot step it twice.
                    peer.write(args.topic, image)
                    emit({"republished": k, "stamp": to_plain(s), "mono_ns": time.monotonic_ns()})
                end = time.monotonic() + args.answer_timeout
                while answered.get((s.sec, s.nanosec), set()) != want and time.monotonic() < end:
                    note(peer.take(0.05))
                if answered.get((s.sec, s.nanosec)):
                    break
            start = time.monotonic() - (k + 1) * period  # the schedule restarts after the answer
    end = time.monotonic() + args.after
    while time.monotonic() < end and peer.readers:
        note(peer.take(0.05))
    peer.done()
    return 0


def percentile(values, p):
    v = sorted(values)
    return v[min(len(v) - 1, int(math.ceil(p / 100 * len(v))) - 1)] if v else float("nan")


def cmd_bench(args):
    """bench --wavegate BIN --frames DIR [--size 640x480] [--rate 30] [--seconds 60]

    Starts `BIN --json hri --ros2 --robot .. --heading ..` (it must run in the same private
    network namespace), publishes the frames at --rate for --seconds as mono8, listens on
    /wavegate/scan (best-effort), /wavegate/force and /wavegate/person (reliable), and
    prints one {"bench":...} line: per image the time from publish to the scan's arrival
    and the node's own step time (`ms` of its JSON line), their difference (median, p99),
    and the reliable messages the node says it published against those received.
    """
    frames = load_frames(args.frames, args.size, args.limit)
    w, h, _ = frames[0]
    node = subprocess.Popen(
        [args.wavegate, "--json", "hri", "--ros2", "--ros-localhost-only", "--robot", args.robot, "--heading", str(args.heading),
         "--fps", str(args.rate), "--idle", "3000"],
        stdout=subprocess.PIPE, text=True)
    ready = json.loads(node.stdout.readline())
    assert ready.get("message") == "ready", ready
    # The node's JSON lines are read as they come: a pipe left unread fills at 64 KiB (about
    # 160 lines) and then blocks the node, which looked like lost images.
    node_lines = []
    reader = threading.Thread(target=lambda: node_lines.extend(node.stdout), daemon=True)
    reader.start()
    peer = Peer(args.domain, echo=False)
    for name, type_name, reliable in [("/wavegate/scan", "sensor_msgs/LaserScan", False),
                                      ("/wavegate/force", "geometry_msgs/WrenchStamped", True),
                                      ("/wavegate/person", "vision_msgs/Detection2DArray", True)]:
        peer.reader(TopicSpec(name, type_name, reliable))
    peer.writer(TopicSpec("/camera/image_raw", "sensor_msgs/Image", False))  # after them
    if not peer.wait_matched(args.match_timeout):
        node.kill()
        return 1
    images = [Image(Header(Time(0, 0), "camera"), fh, fw, "mono8", 0, fw, g) for fw, fh, g in frames]
    published = {}  # stamp -> CLOCK_MONOTONIC ns at publish
    arrivals = {"/wavegate/scan": {}, "/wavegate/force": {}, "/wavegate/person": {}}
    force_order = []  # the forces' stamps in arrival order (reliable, in order: one per step)

    def note(got):
        for spec, sample, arrived in got:
            key = (sample.header.stamp.sec, sample.header.stamp.nanosec)
            arrivals[spec.name][key] = arrived
            if spec.name == "/wavegate/force":
                force_order.append(key)

    count = int(args.seconds * args.rate)
    period = 1.0 / args.rate
    start = time.monotonic()
    for k in range(count):
        delay = start + k * period - time.monotonic()
        while delay > 0:
            note(peer.take(delay))
            delay = start + k * period - time.monotonic()
        image = images[k % len(images)]
        image.header.stamp = stamp(args.epoch, k, args.rate)
        published[(image.header.stamp.sec, image.header.stamp.nanosec)] = time.monotonic_ns()
        peer.write_image_fast("/camera/image_raw", image)
    end = time.monotonic() + 2
    while time.monotonic() < end:
        note(peer.take(0.05))
    node.send_signal(2)  # SIGINT: the node prints its summary
    node.wait(timeout=30)
    reader.join(timeout=30)
    lines = [json.loads(line) for line in node_lines]
    summary = lines[-1]
    steps = [line["ms"] for line in lines if "ms" in line and "frame" in line]
    # The i-th force answers the i-th stepped image: its stamp names the image.
    latency, step_ms, beyond = [], [], []
    for key, ms in zip(force_order, steps):
        if key in arrivals["/wavegate/scan"] and key in published:
            lat = (arrivals["/wavegate/scan"][key] - published[key]) / 1e6
            latency.append(lat)
            step_ms.append(ms)
            beyond.append(lat - ms)

    def fig(v):
        return {"median": round(percentile(v, 50), 2), "p99": round(percentile(v, 99), 2),
                "max": round(max(v), 2) if v else None, "n": len(v)}

    said = summary.get("published", {})
    emit({
        "bench": "hri --ros2",
        "size": f"{w}x{h}", "rate": args.rate, "seconds": args.seconds,
        "images_published": count, "images_received_by_node": summary.get("images"),
        "images_stepped": summary.get("stepped"), "scans_received": len(arrivals["/wavegate/scan"]),
        "publish_to_scan_ms": fig(latency), "node_step_ms": fig(step_ms),
        "publish_to_scan_minus_step_ms": fig(beyond),
        "reliable": {topic: {"published": said.get(topic), "received": len(arrivals[topic]),
                             "lost": (said.get(topic) or 0) - len(arrivals[topic])}
                     for topic in ("/wavegate/force", "/wavegate/person")},
        "node_summary": summary,
        "loadavg": open("/proc/loadavg").read().split()[:3],
    })
    return 0


def size_arg(text):
    w, _, h = text.partition("x")
    return int(w), int(h)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--domain", type=int, default=0, help="DDS domain (ROS_DOMAIN_ID)")
    p.add_argument("--match-timeout", type=float, default=30.0, help="s to wait for discovery")
    sub = p.add_subparsers(dest="command", required=True)

    s = sub.add_parser("listen", help=cmd_listen.__doc__.split("\n")[0])
    s.add_argument("--topic", type=topic_spec, action="append", required=True)
    s.add_argument("--count", type=int, default=0)
    s.add_argument("--seconds", type=float, default=30.0)
    s.set_defaults(run=cmd_listen)

    s = sub.add_parser("publish", help=cmd_publish.__doc__.split("\n")[0])
    s.add_argument("--topic", type=topic_spec, action="append", required=True)
    s.add_argument("--json", required=True, help="FILE of JSON lines, or - for stdin")
    s.add_argument("--repeat", type=int, default=1)
    s.add_argument("--interval", type=float, default=0.1)
    s.set_defaults(run=cmd_publish)

    s = sub.add_parser("publish-images", help=cmd_publish_images.__doc__.split("\n")[0])
    s.add_argument("--topic", default="/camera/image_raw")
    s.add_argument("--frames", required=True)
    s.add_argument("--rate", type=float, default=30.0)
    s.add_argument("--encoding", default="mono8",
                   choices=["mono8", "rgb8", "bgr8", "yuv422", "uyvy", "yuyv", "yuv422_yuy2"])
    s.add_argument("--epoch", type=int, default=1_700_000_000, help="s of frame 0's stamp")
    s.add_argument("--size", type=size_arg)
    s.add_argument("--count", type=int)
    s.add_argument("--listen", type=topic_spec, action="append", default=[])
    s.add_argument("--lockstep", action="store_true")
    s.add_argument("--answer-timeout", type=float, default=2.0)
    s.add_argument("--retries", type=int, default=5)
    s.add_argument("--bad-before", type=int, default=-1)
    s.add_argument("--after", type=float, default=1.0)
    s.set_defaults(run=cmd_publish_images)

    s = sub.add_parser("bench", help=cmd_bench.__doc__.split("\n")[0])
    s.add_argument("--wavegate", required=True)
    s.add_argument("--frames", required=True)
    s.add_argument("--size", type=size_arg)
    s.add_argument("--limit", type=int, help="frames of DIR read (then cycled)")
    s.add_argument("--rate", type=float, default=30.0)
    s.add_argument("--seconds", type=float, default=60.0)
    s.add_argument("--robot", default="320,400,30")
    s.add_argument("--heading", type=float, default=-90)
    s.add_argument("--epoch", type=int, default=1_700_000_000)
    s.set_defaults(run=cmd_bench)

    args = p.parse_args(argv)
    return args.run(args)


if __name__ == "__main__":
    sys.exit(main())
