"""Writes the ROS 1 bags and ROS 2 MCAP files the bag readers are tested on, with rosbags (an
independent writer), from EuRoC CSV recordings.

    python ros_bags.py EUROC_DIR OUT_DIR [all|cli|tiny|imu-only|round-trip]

all: for V1_01_easy and V1_02_medium, OUT_DIR/<seq>/<format>/ holds one recording in each of
ros1-none, ros1-bz2, ros1-lz4 (.bag) and mcap-none, mcap-zstd, mcap-lz4 (a rosbag2 folder with
its .mcap), each with the topics
  /imu0            sensor_msgs/Imu            the IMU rows
  /pose            geometry_msgs/PoseStamped  the ground-truth poses
  /odom            nav_msgs/Odometry          the same poses, twist.linear = R^T v (child frame)
  /vicon           geometry_msgs/TransformStamped  marker poses world_from_imu * T_BS
  /leica/position  geometry_msgs/PointStamped the positions only
  /status          std_msgs/String            a type driftlab does not read
and a sensor.yaml with T_BS beside it; OUT_DIR/<seq>/csv_pose and csv_marker are EuRoC
folders with the same numbers as CSV (8-column IMU poses; vicon0 marker poses and T_BS).
OUT_DIR/disorder/V1_02_medium.bag has IMU messages written out of stamp order,
OUT_DIR/bad/mislabelled.bag an Imu topic whose messages are too short.
cli: OUT_DIR/cli/ambiguous.bag (10 s of V1_02_medium, /imu0 and /imu1, /pose).
tiny: OUT_DIR/tiny/ small files in every compression, seeds for the property tests.
imu-only: OUT_DIR/imu_only/V1_01_easy.bag and .mcap, V1_01_easy's IMU with no ground-truth topic.
round-trip: OUT_DIR/round_trip/V1_01_easy.bag and .mcap, with /imu0, /pose and /status.

Every number goes through float(text) and is written as a float64 field, so the readers must
give back the CSV loader's values bit for bit (the odometry's twist excepted: rotated there and
back). MCAP chunks: rosbags writes zstd itself; lz4 is its writer with the LZ4 frame compressor.
"""

import math
import shutil
import sys
from pathlib import Path

import lz4.frame
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import Writer as Writer2
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode, StoragePlugin
from rosbags.typesys import Stores, get_typestore

ROS1 = get_typestore(Stores.ROS1_NOETIC)
ROS2 = get_typestore(Stores.ROS2_HUMBLE)
FORMATS = ["ros1-none", "ros1-bz2", "ros1-lz4", "mcap-none", "mcap-zstd", "mcap-lz4"]

# A marker mounted like EuRoC's Vicon marker: about 110 degrees and 14 cm from the IMU.
T_BS_Q = (0.5, 0.5, -0.5, 0.5)  # w x y z, then normalised
T_BS_P = (0.069, -0.028, -0.124)


def rows(path):
    out = []
    for line in Path(path).read_text().splitlines():
        f = [x.strip() for x in line.split(",")]
        if not f or not f[0] or f[0].startswith("#"):
            continue
        out.append(f)
    return out


def qnorm(q):
    n = math.sqrt(sum(c * c for c in q))
    return tuple(c / n for c in q)


def qmul(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def rot(q, v, inverse=False):
    w, x, y, z = q
    if inverse:
        x, y, z = -x, -y, -z
    r = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ]
    return tuple(sum(r[i][k] * v[k] for k in range(3)) for i in range(3))


def t_bs_yaml():
    q = qnorm(T_BS_Q)
    cols = [rot(q, e) for e in ((1, 0, 0), (0, 1, 0), (0, 0, 1))]
    m = [[cols[c][r] for c in range(3)] + [T_BS_P[r]] for r in range(3)] + [[0.0, 0.0, 0.0, 1.0]]
    data = ", ".join(repr(float(v)) for row in m for v in row)
    return f"%YAML:1.0\nsensor_type: visual-inertial\n\nT_BS:\n  cols: 4\n  rows: 4\n  data: [{data}]\n"


def t_bs_from_yaml():
    """T_BS as the reader will apply it is read from the yaml; here only to make marker poses."""
    return qnorm(T_BS_Q), T_BS_P


class Messages:
    """One sequence's messages, per topic: (stamp_ns, ros1 bytes, cdr bytes)."""

    def __init__(self, imu, gt, crop_s=None):
        t0 = int(imu[0][0])
        keep = (lambda t: True) if crop_s is None else (lambda t: t - t0 <= crop_s * 1e9)
        self.imu = [r for r in imu if keep(int(r[0]))]
        self.gt = [r for r in gt if keep(int(r[0]))]

    @staticmethod
    def header(store, t, frame):
        Header = store.types["std_msgs/msg/Header"]
        Time = store.types["builtin_interfaces/msg/Time"]
        return Header(seq=0, stamp=Time(sec=t // 10**9, nanosec=t % 10**9), frame_id=frame) if store is ROS1 else Header(
            stamp=Time(sec=t // 10**9, nanosec=t % 10**9), frame_id=frame
        )

    @staticmethod
    def ser(store, msg, ty):
        return bytes(store.serialize_ros1(msg, ty) if store is ROS1 else store.serialize_cdr(msg, ty))

    def imu_msg(self, store, r):
        T = store.types
        import numpy as np

        t = int(r[0])
        w = [float(x) for x in r[1:4]]
        a = [float(x) for x in r[4:7]]
        msg = T["sensor_msgs/msg/Imu"](
            header=self.header(store, t, "imu4"),
            orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
            orientation_covariance=np.full(9, -1.0),
            angular_velocity=T["geometry_msgs/msg/Vector3"](x=w[0], y=w[1], z=w[2]),
            angular_velocity_covariance=np.zeros(9),
            linear_acceleration=T["geometry_msgs/msg/Vector3"](x=a[0], y=a[1], z=a[2]),
            linear_acceleration_covariance=np.zeros(9),
        )
        return t, self.ser(store, msg, "sensor_msgs/msg/Imu")

    def gt_msgs(self, store, r):
        """PoseStamped, Odometry, TransformStamped (marker), PointStamped of one state row."""
        import numpy as np

        T = store.types
        t = int(r[0])
        p = [float(x) for x in r[1:4]]
        q = [float(x) for x in r[4:8]]  # w x y z as written
        Point, Quat, Vec = T["geometry_msgs/msg/Point"], T["geometry_msgs/msg/Quaternion"], T["geometry_msgs/msg/Vector3"]
        pose = T["geometry_msgs/msg/Pose"](position=Point(x=p[0], y=p[1], z=p[2]), orientation=Quat(x=q[1], y=q[2], z=q[3], w=q[0]))
        out = {}
        out["/pose"] = self.ser(store, T["geometry_msgs/msg/PoseStamped"](header=self.header(store, t, "world"), pose=pose), "geometry_msgs/msg/PoseStamped")
        if len(r) >= 11:
            v = [float(x) for x in r[8:11]]
            vb = rot(qnorm(q), v, inverse=True)
            odom = T["nav_msgs/msg/Odometry"](
                header=self.header(store, t, "world"),
                child_frame_id="imu4",
                pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
                twist=T["geometry_msgs/msg/TwistWithCovariance"](
                    twist=T["geometry_msgs/msg/Twist"](linear=Vec(x=vb[0], y=vb[1], z=vb[2]), angular=Vec(x=0.0, y=0.0, z=0.0)),
                    covariance=np.zeros(36),
                ),
            )
            out["/odom"] = self.ser(store, odom, "nav_msgs/msg/Odometry")
        mp, mq = marker(p, q)
        tf = T["geometry_msgs/msg/TransformStamped"](
            header=self.header(store, t, "world"),
            child_frame_id="vicon/firefly_sbx/firefly_sbx",
            transform=T["geometry_msgs/msg/Transform"](
                translation=Vec(x=mp[0], y=mp[1], z=mp[2]), rotation=Quat(x=mq[1], y=mq[2], z=mq[3], w=mq[0])
            ),
        )
        out["/vicon"] = self.ser(store, tf, "geometry_msgs/msg/TransformStamped")
        pt = T["geometry_msgs/msg/PointStamped"](header=self.header(store, t, "world"), point=Point(x=p[0], y=p[1], z=p[2]))
        out["/leica/position"] = self.ser(store, pt, "geometry_msgs/msg/PointStamped")
        return t, out


def marker(p, q):
    """world_from_marker = world_from_imu * T_BS, from the normalised orientation."""
    qb, pb = t_bs_from_yaml()
    qn = qnorm(q)
    lever = rot(qn, pb)
    return [p[i] + lever[i] for i in range(3)], qmul(qn, qb)


TYPES = {
    "/imu0": "sensor_msgs/msg/Imu",
    "/imu1": "sensor_msgs/msg/Imu",
    "/pose": "geometry_msgs/msg/PoseStamped",
    "/odom": "nav_msgs/msg/Odometry",
    "/vicon": "geometry_msgs/msg/TransformStamped",
    "/leica/position": "geometry_msgs/msg/PointStamped",
    "/status": "std_msgs/msg/String",
}


def serialize_all(m, topics):
    """{format family: [(receive_ns, topic, bytes)]} in receive order (1 ms after the stamp)."""
    out = {}
    for fam, store in (("ros1", ROS1), ("cdr", ROS2)):
        msgs = []
        for r in m.imu:
            t, b = m.imu_msg(store, r)
            for name in ("/imu0", "/imu1"):
                if name in topics:
                    msgs.append((t + 1_000_000, name, b))
        for r in m.gt:
            t, d = m.gt_msgs(store, r)
            for name, b in d.items():
                if name in topics:
                    msgs.append((t + 1_000_000, name, b))
        if "/status" in topics:
            s = ROS1.types["std_msgs/msg/String"](data="ok") if store is ROS1 else ROS2.types["std_msgs/msg/String"](data="ok")
            for k in range(3):
                msgs.append((int(m.imu[0][0]) + k, "/status", m.ser(store, s, "std_msgs/msg/String")))
        msgs.sort(key=lambda x: x[0])
        out[fam] = msgs
    return out


def write(path, fmt, msgs, topics):
    if fmt.startswith("ros1"):
        w = Writer1(path)
        if fmt == "ros1-bz2":
            w.set_compression(Writer1.CompressionFormat.BZ2)
        elif fmt == "ros1-lz4":
            w.set_compression(Writer1.CompressionFormat.LZ4)
        w.open()
        conns = {t: w.add_connection(t, TYPES[t], typestore=ROS1) for t in topics}
        for t, topic, b in msgs["ros1"]:
            w.write(conns[topic], t, b)
        w.close()
        return path
    w = Writer2(path, version=9, storage_plugin=StoragePlugin.MCAP)
    if fmt != "mcap-none":
        w.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    w.open()
    if fmt == "mcap-lz4":
        w.storage.compression = "lz4"
        w.storage.compressor = lz4.frame.compress
    conns = {t: w.add_connection(t, TYPES[t], typestore=ROS2) for t in topics}
    for t, topic, b in msgs["cdr"]:
        w.write(conns[topic], t, b)
    w.close()
    return path / f"{path.name}.mcap"


def csv_folders(seq_dir, out, m):
    header_imu = "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n"
    imu_csv = header_imu + "".join(",".join(r[:7]) + "\n" for r in m.imu)
    pose = out / "csv_pose" / "mav0"
    (pose / "imu0").mkdir(parents=True)
    (pose / "imu0" / "data.csv").write_text(imu_csv)
    (pose / "state_groundtruth_estimate0").mkdir()
    (pose / "state_groundtruth_estimate0" / "data.csv").write_text("#t,px,py,pz,qw,qx,qy,qz\n" + "".join(",".join(r[:8]) + "\n" for r in m.gt))
    mk = out / "csv_marker" / "mav0"
    (mk / "imu0").mkdir(parents=True)
    (mk / "imu0" / "data.csv").write_text(imu_csv)
    (mk / "vicon0").mkdir()
    lines = []
    for r in m.gt:
        mp, mq = marker([float(x) for x in r[1:4]], [float(x) for x in r[4:8]])
        lines.append(",".join([r[0]] + [repr(float(v)) for v in list(mp) + list(mq)]) + "\n")
    (mk / "vicon0" / "data.csv").write_text("#t,px,py,pz,qw,qx,qy,qz\n" + "".join(lines))
    (mk / "vicon0" / "sensor.yaml").write_text(t_bs_yaml())
    full = out / "csv_full" / "mav0"
    (full / "imu0").mkdir(parents=True)
    (full / "imu0" / "data.csv").write_text(imu_csv)
    (full / "state_groundtruth_estimate0").mkdir()
    (full / "state_groundtruth_estimate0" / "data.csv").write_text("#t,p,q,v,bw,ba\n" + "".join(",".join(r[:17]) + "\n" for r in m.gt))


def load(euroc, seq, crop_s=None):
    d = Path(euroc) / seq / "mav0"
    return Messages(rows(d / "imu0" / "data.csv"), rows(d / "state_groundtruth_estimate0" / "data.csv"), crop_s)


def main():
    euroc, out, what = sys.argv[1], Path(sys.argv[2]), (sys.argv[3] if len(sys.argv) > 3 else "all")
    out.mkdir(parents=True, exist_ok=True)
    if what == "all":
        topics = ["/imu0", "/pose", "/odom", "/vicon", "/leica/position", "/status"]
        for seq in ("V1_01_easy", "V1_02_medium"):
            m = load(euroc, seq)
            msgs = serialize_all(m, topics)
            base = out / seq
            shutil.rmtree(base, ignore_errors=True)
            for fmt in FORMATS:
                d = base / fmt
                d.mkdir(parents=True)
                write(d / (f"{seq}.bag" if fmt.startswith("ros1") else seq), fmt, msgs, topics)
                target = d if fmt.startswith("ros1") else d / seq
                (target / "sensor.yaml").write_text(t_bs_yaml())
            csv_folders(euroc, base, m)
        # IMU messages out of stamp order: each pair of 100 swapped in the writing (receive) order.
        m = load(euroc, "V1_02_medium")
        msgs = serialize_all(m, ["/imu0", "/pose"])
        ros1 = msgs["ros1"]
        imu_idx = [i for i, x in enumerate(ros1) if x[1] == "/imu0"]
        for k in range(0, len(imu_idx) - 1, 100):
            i, j = imu_idx[k], imu_idx[k + 1]
            ros1[i], ros1[j] = (ros1[i][0], "/imu0", ros1[j][2]), (ros1[j][0], "/imu0", ros1[i][2])
        d = out / "disorder"
        shutil.rmtree(d, ignore_errors=True)
        d.mkdir(parents=True)
        write(d / "V1_02_medium.bag", "ros1-none", msgs, ["/imu0", "/pose"])
        # An Imu topic whose messages hold too few bytes (the 100th on): the reader names it.
        bad = out / "bad"
        shutil.rmtree(bad, ignore_errors=True)
        bad.mkdir(parents=True)
        m = load(euroc, "V1_02_medium", crop_s=5)
        msgs = serialize_all(m, ["/imu0", "/pose"])
        k = 0
        for i, x in enumerate(msgs["ros1"]):
            if x[1] == "/imu0":
                k += 1
                if k >= 100:
                    msgs["ros1"][i] = (x[0], x[1], x[2][:60])
        write(bad / "mislabelled.bag", "ros1-none", msgs, ["/imu0", "/pose"])
    if what == "cli":
        m = load(euroc, "V1_02_medium", crop_s=10)
        msgs = serialize_all(m, ["/imu0", "/imu1", "/pose"])
        d = out / "cli"
        shutil.rmtree(d, ignore_errors=True)
        d.mkdir(parents=True)
        write(d / "ambiguous.bag", "ros1-none", msgs, ["/imu0", "/imu1", "/pose"])
    if what == "tiny":
        m = load(euroc, "V1_02_medium", crop_s=0.25)
        msgs = serialize_all(m, ["/imu0", "/pose", "/status"])
        d = out / "tiny"
        shutil.rmtree(d, ignore_errors=True)
        d.mkdir(parents=True)
        for fmt in FORMATS:
            p = write(d / (f"{fmt}.bag" if fmt.startswith("ros1") else fmt), fmt, msgs, ["/imu0", "/pose", "/status"])
            if not fmt.startswith("ros1"):
                p.rename(d / f"{fmt}.mcap")
                shutil.rmtree(d / fmt)
    if what == "round-trip":
        # V1_01_easy with /imu0, /pose and /status: OUT_DIR/round_trip/V1_01_easy.bag and
        # OUT_DIR/round_trip/V1_01_easy.mcap (zstd chunks), for `driftlab calibrate`.
        m = load(euroc, "V1_01_easy")
        topics = ["/imu0", "/pose", "/status"]
        msgs = serialize_all(m, topics)
        d = out / "round_trip"
        shutil.rmtree(d, ignore_errors=True)
        d.mkdir(parents=True)
        write(d / "V1_01_easy.bag", "ros1-none", msgs, topics)
        p = write(d / "mcap", "mcap-zstd", msgs, topics)
        p.rename(d / "V1_01_easy.mcap")
        shutil.rmtree(d / "mcap")
    if what == "imu-only":
        # V1_01_easy's IMU with no ground-truth topic: OUT_DIR/imu_only/V1_01_easy.bag and
        # OUT_DIR/imu_only/V1_01_easy.mcap (zstd chunks).
        m = load(euroc, "V1_01_easy")
        msgs = serialize_all(m, ["/imu0", "/status"])
        d = out / "imu_only"
        shutil.rmtree(d, ignore_errors=True)
        d.mkdir(parents=True)
        write(d / "V1_01_easy.bag", "ros1-none", msgs, ["/imu0", "/status"])
        p = write(d / "mcap", "mcap-zstd", msgs, ["/imu0", "/status"])
        p.rename(d / "V1_01_easy.mcap")
        shutil.rmtree(d / "mcap")


if __name__ == "__main__":
    main()
