"""Checks a recording rewritten by driftlab against its input with rosbags' readers and
typestores (an implementation independent of driftlab's).

    python rewrite_check.py SPECS.json

SPECS: a list of {"input": path, "output": path, "topic": "/imu0", "added": "/imu0_calibrated" or null,
       "gyro_delta": [3], "acc_delta": [3], "gyro_var": [3] or null, "acc_var": [3] or null,
       "unchanged_before": ns}
The rewrite the spec describes: every IMU message stamped at or after `unchanged_before` has
angular_velocity + gyro_delta and linear_acceleration + acc_delta (float64 additions, so equal
bit for bit), and the variances on its covariance diagonals (zero elsewhere) where given; the
earlier ones are copied unchanged. Checked:
- the connections: the input's (by topic), each with its type, definition, digest and extension (callerid,
  latching; serialization format, QoS), plus in Add mode one on `added` alike for each IMU one;
- the messages, apart from the added topic: the input's, in the same order with the same
  timestamps, every non-IMU message's bytes identical;
- each IMU message decoded: header (seq, stamp, frame_id), orientation and its covariance as
  the input's, the new values and covariances as the spec says;
- in Add mode, the added topic: one message per IMU message, same timestamps, the rewritten
  values; the IMU topic itself: the input's bytes.
Prints one line of counts per spec; exits non-zero with the first difference.
"""

import json
import sys
from pathlib import Path

import numpy as np
from rosbags.rosbag1 import Reader as Reader1
from rosbags.rosbag2 import Reader as Reader2
from rosbags.typesys import Stores, get_typestore


CURRENT = ""


def fail(what):
    print(f"rewrite_check: {CURRENT}: {what}", file=sys.stderr)
    sys.exit(1)


def read(path):
    """(connections, [(topic, timestamp, raw)], decode) in the reader's order."""
    ros1 = path.suffix == ".bag"
    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    reader = Reader1(path) if ros1 else Reader2(path)
    with reader:
        conns = list(reader.connections)
        msgs = [(c.topic, t, bytes(raw)) for c, t, raw in reader.messages()]
    types = {c.topic: c.msgtype for c in conns}

    def decode(topic, raw):
        return store.deserialize_ros1(raw, types[topic]) if ros1 else store.deserialize_cdr(raw, types[topic])

    return conns, msgs, decode


def same_connection(a, b, topic):
    for field in ("msgtype", "msgdef", "digest", "ext"):
        if getattr(a, field) != getattr(b, field):
            fail(f"connection {topic}: {field} {getattr(b, field)!r}, the input's {getattr(a, field)!r}")


def check_imu(spec, old, new, where):
    if old.header.stamp.sec != new.header.stamp.sec or old.header.stamp.nanosec != new.header.stamp.nanosec:
        fail(f"{where}: header.stamp changed")
    if old.header.frame_id != new.header.frame_id or getattr(old.header, "seq", 0) != getattr(new.header, "seq", 0):
        fail(f"{where}: header frame_id or seq changed")
    q0, q1 = old.orientation, new.orientation
    if (q0.x, q0.y, q0.z, q0.w) != (q1.x, q1.y, q1.z, q1.w):
        fail(f"{where}: orientation changed")
    if not np.array_equal(old.orientation_covariance, new.orientation_covariance):
        fail(f"{where}: orientation_covariance changed")
    stamp = old.header.stamp.sec * 10**9 + old.header.stamp.nanosec
    rewritten = stamp >= spec["unchanged_before"]
    for name, delta, var in (
        ("angular_velocity", spec["gyro_delta"], spec["gyro_var"]),
        ("linear_acceleration", spec["acc_delta"], spec["acc_var"]),
    ):
        v0, v1 = getattr(old, name), getattr(new, name)
        want = [v0.x + delta[0], v0.y + delta[1], v0.z + delta[2]] if rewritten else [v0.x, v0.y, v0.z]
        if [v1.x, v1.y, v1.z] != want:
            fail(f"{where}: {name} {[v1.x, v1.y, v1.z]}, wanted {want}")
        c0, c1 = getattr(old, name + "_covariance"), getattr(new, name + "_covariance")
        cov = np.diag(var).reshape(9) if (rewritten and var is not None) else c0
        if not np.array_equal(c1, cov):
            fail(f"{where}: {name}_covariance {list(c1)}, wanted {list(cov)}")
    return rewritten


def check(spec):
    topic, added = spec["topic"], spec["added"]
    conns_in, msgs_in, decode_in = read(Path(spec["input"]))
    conns_out, msgs_out, decode_out = read(Path(spec["output"]))

    # Connections: the input's, then (Add) one on `added` per IMU connection (by topic: an
    # MCAP's summary lists its channels in no particular order).
    conns_in = sorted(conns_in, key=lambda c: c.topic)
    conns_out = sorted(conns_out, key=lambda c: c.topic)
    kept = [c for c in conns_out if c.topic != added]
    if [c.topic for c in kept] != [c.topic for c in conns_in]:
        fail(f"topics {[c.topic for c in kept]}, the input's {[c.topic for c in conns_in]}")
    for a, b in zip(conns_in, kept):
        same_connection(a, b, a.topic)
    extra = [c for c in conns_out if c.topic == added]
    imu_conns = [c for c in conns_in if c.topic == topic]
    if len(extra) != (len(imu_conns) if added else 0):
        fail(f"{len(extra)} connections on {added}, wanted {len(imu_conns) if added else 0}")
    for c in extra:
        same_connection(imu_conns[0], c, added)

    # Messages besides the added topic: the input's, in order.
    main_out = [m for m in msgs_out if m[0] != added]
    if len(main_out) != len(msgs_in):
        fail(f"{len(main_out)} messages, the input has {len(msgs_in)}")
    counts = {"copied": 0, "imu": 0, "rewritten": 0, "added": 0}
    imu_out = []
    for k, ((t0, s0, r0), (t1, s1, r1)) in enumerate(zip(msgs_in, main_out)):
        if (t0, s0) != (t1, s1):
            fail(f"message {k}: {t1} at {s1}, the input's is {t0} at {s0}")
        if t0 != topic or added:
            if r0 != r1:
                fail(f"message {k} ({t0}): bytes differ from the input's")
            counts["copied"] += 1
            if t0 == topic:
                imu_out.append((s0, r0))
            continue
        counts["imu"] += 1
        counts["rewritten"] += check_imu(spec, decode_in(t0, r0), decode_out(t1, r1), f"message {k} ({t0})")
    if added:
        extra_msgs = [m for m in msgs_out if m[0] == added]
        if [s for _, s, _ in extra_msgs] != [s for s, _ in imu_out]:
            fail(f"{added}: {len(extra_msgs)} messages, not at the times of the {len(imu_out)} of {topic}")
        for k, ((_, _, r1), (_, r0)) in enumerate(zip(extra_msgs, imu_out)):
            counts["imu"] += 1
            counts["rewritten"] += check_imu(spec, decode_in(topic, r0), decode_out(added, r1), f"{added} message {k}")
            counts["added"] += 1
    print(json.dumps(counts))


def main():
    global CURRENT
    for spec in json.loads(Path(sys.argv[1]).read_text()):
        CURRENT = spec["output"]
        check(spec)


if __name__ == "__main__":
    main()
