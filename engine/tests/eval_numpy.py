"""Independent reference of driftlab's RAW / PB / PGT evaluation (METHOD.md sections 2-4, 6), numpy only.

For one EuRoC sequence with full ground truth (mav0/imu0/data.csv and the 17-column
mav0/state_groundtruth_estimate0/data.csv) it computes what `driftlab eval --no-calib --json`
reports for the RAW, PB and PGT variants: signal error statistics, AVE/RVE, AOE/ROE, ATE over the
first 60 s and RTE with resets, for the 9 <acc>/<gyro> combinations of raw, pb and pgt, and the
mean provided biases. No densities, no NN. Written from the equations; the engine's code was read
only to settle the conventions METHOD.md leaves open (noted where they are used).
A sequence without imu0 gets its biases only (as driftlab reports it).

Usage: python eval_numpy.py SEQUENCE_DIR [--json OUT]    (OUT `-` or absent: stdout)
Needs only numpy; checked with numpy==2.4.6 on Python 3.11.
"""

import argparse
import json
import math
import os

import numpy as np

G = np.array([0.0, 0.0, -9.81])  # gravity in the world frame, m/s^2
WINDOWS_S = [1, 10, 20, 30, 40, 50, 60]
ATE_SPAN_S = 60.0
VARIANTS = ["raw", "pb", "pgt"]


def load(path, width):
    """A EuRoC CSV: '#' header, integer ns timestamps (int64: a float would lose the ns)."""
    rows = np.loadtxt(path, delimiter=",", comments="#", dtype=[("t", "i8"), ("x", "f8", (width,))], ndmin=1)
    if np.any(np.diff(rows["t"]) <= 0):
        raise SystemExit(f"{path}: timestamps must increase")
    return rows["t"], rows["x"]


def quat_to_mat(q):
    """Rotation matrices of quaternions (w, x, y, z), normalised first."""
    w, x, y, z = (q / np.linalg.norm(q, axis=-1, keepdims=True)).T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def slerp(q0, q1, f):
    """Slerp per row on the shorter arc (q and -q are the same rotation), of unit quaternions."""
    q0, q1 = (q / np.linalg.norm(q, axis=-1, keepdims=True) for q in (q0, q1))
    d = np.sum(q0 * q1, axis=-1, keepdims=True)
    q1 = np.where(d < 0, -q1, q1)
    omega = np.arccos(np.clip(np.abs(d), 0.0, 1.0))
    s = np.sin(omega)
    small = s < 1e-12  # equal states: plain lerp (normalised by quat_to_mat)
    s = np.where(small, 1.0, s)
    a = np.where(small, 1 - f, np.sin((1 - f) * omega) / s)
    b = np.where(small, f, np.sin(f * omega) / s)
    return a * q0 + b * q1


def exp_so3(phi):
    """Exp of rotation vectors (..., 3) by Rodrigues' formula."""
    theta = np.linalg.norm(phi, axis=-1)[..., None, None]
    k = np.zeros(phi.shape[:-1] + (3, 3))
    k[..., 0, 1], k[..., 0, 2], k[..., 1, 2] = -phi[..., 2], phi[..., 1], -phi[..., 0]
    k = k - np.swapaxes(k, -1, -2)
    safe = np.where(theta > 0, theta, 1.0)
    k = k / safe
    return np.eye(3) + np.sin(theta) * k + (1 - np.cos(theta)) * (k @ k)


def _sin_axis_cos(r):
    s = 0.5 * np.stack([r[..., 2, 1] - r[..., 1, 2], r[..., 0, 2] - r[..., 2, 0], r[..., 1, 0] - r[..., 0, 1]], -1)
    return s, 0.5 * (np.trace(r, axis1=-2, axis2=-1) - 1)


def angle(r):
    """|Log(r)| by atan2 (acos of the trace loses the tiny angles that errors are made of)."""
    s, c = _sin_axis_cos(r)
    return np.arctan2(np.linalg.norm(s, axis=-1), c)


def log_so3(r):
    """Log of rotation matrices; used on per-sample increments only, so never near pi."""
    s, c = _sin_axis_cos(r)
    sin = np.linalg.norm(s, axis=-1)
    theta = np.arctan2(sin, c)
    f = np.where(theta < 1e-6, 1 + theta * theta / 6, theta / np.where(sin > 0, sin, 1.0))
    return s * f[:, None]


def T(r):
    """Transpose of each matrix (the inverse of a rotation)."""
    return np.swapaxes(r, -1, -2)


def cumulate(start, steps):
    """start, start + s0, (start + s0) + s1, ...: a running sum along axis -2, in order."""
    return np.cumsum(np.concatenate([start[..., None, :], steps], axis=-2), axis=-2)


def rms(sq_sum, count):
    return math.sqrt(sq_sum / max(count, 1))


def lag_of(window_s, median_dt):
    # Seconds to samples by the median interval, rounded half away from zero (Rust's round).
    return int(math.floor(window_s / median_dt + 0.5))


def position_sq_errors(truth, q_est, accs, dt, period, length):
    """Sum over samples 0..length of |p_hat - p|^2 for each acceleration in `accs`, the state
    reset to the ground truth at every multiple of `period` (RTE; period >= length: ATE).
    Orientation between resets is R_s Q_s^T Q_k, Q the angular rate integrated from sample 0."""
    r_t, v_t, p_t = (x[:length] for x in truth)
    q = q_est[:length]
    nseg = -(-length // period)
    starts = np.arange(nseg) * period
    seg = np.arange(length) // period
    r_hat = q if nseg == 1 else (r_t[starts] @ T(q[starts]))[seg] @ q
    wa = np.einsum("kij,akj->aki", r_hat[:-1], accs[:, : length - 1]) + G  # world acceleration
    h = dt[: length - 1, None]
    pad = nseg * period - (length - 1)  # no step leaves the last sample; pad to whole segments
    steps = lambda x: np.pad(x, ((0, 0), (0, pad), (0, 0))).reshape(len(accs), nseg, period, 3)
    wa_s, h_s = steps(wa), steps(np.broadcast_to(h, wa.shape))
    v_hat = cumulate(np.broadcast_to(v_t[starts], wa_s.shape[:2] + (3,)), (wa_s * h_s)[:, :, :-1])
    p_hat = cumulate(np.broadcast_to(p_t[starts], v_hat.shape[:2] + (3,)),
                     (v_hat * h_s + 0.5 * wa_s * h_s * h_s)[:, :, :-1])
    err = p_hat.reshape(len(accs), -1, 3)[:, :length] - p_t
    return np.sum(err * err, axis=(1, 2))


def evaluate(seq_dir):
    name = os.path.basename(os.path.normpath(seq_dir))
    gt_path = os.path.join(seq_dir, "mav0/state_groundtruth_estimate0/data.csv")
    if not os.path.exists(gt_path):
        raise SystemExit(f"{gt_path}: not found (pose-only ground truth is out of this reference's scope)")
    gt_t, gt = load(gt_path, 16)
    # Biases: the mean over the ground-truth states as loaded (not the IMU-cropped ones).
    biases = {"gyro_mean": gt[:, 10:13].mean(0).tolist(), "acc_mean": gt[:, 13:16].mean(0).tolist()}
    imu_path = os.path.join(seq_dir, "mav0/imu0/data.csv")
    if not os.path.exists(imu_path):
        return {"name": name, "imu_samples": 0, "duration_s": (gt_t[-1] - gt_t[0]) * 1e-9, "biases": biases}
    imu_t, imu = load(imu_path, 6)

    # Section 3: IMU samples inside the ground truth's span; truth interpolated at each.
    keep = (imu_t >= gt_t[0]) & (imu_t <= gt_t[-1])
    imu_t, imu = imu_t[keep], imu[keep]
    n = len(imu_t)
    time_s = (imu_t - imu_t[0]) * 1e-9
    dt = np.diff(time_s)
    j = np.clip(np.searchsorted(gt_t, imu_t, side="left") - 1, 0, len(gt_t) - 2)  # gt[j] < t <= gt[j+1]
    f = np.clip((imu_t - gt_t[j]) / (gt_t[j + 1] - gt_t[j]), 0.0, 1.0)[:, None]
    lerp = lambda c: gt[j, c] * (1 - f) + gt[j + 1, c] * f
    pos, vel, bw, ba = lerp(slice(0, 3)), lerp(slice(7, 10)), lerp(slice(10, 13)), lerp(slice(13, 16))
    rot = quat_to_mat(slerp(gt[j, 3:7], gt[j + 1, 3:7], f))

    # Section 2: one value per interval (sample k drives k -> k+1), so n - 1 of each.
    gyro = {"raw": imu[:-1, :3], "pb": imu[:-1, :3] - bw[:-1],
            "pgt": log_so3(T(rot[:-1]) @ rot[1:]) / dt[:, None]}
    acc = {"raw": imu[:-1, 3:], "pb": imu[:-1, 3:] - ba[:-1],
           "pgt": np.einsum("kji,kj->ki", rot[:-1], (vel[1:] - vel[:-1]) / dt[:, None] - G)}

    median_dt = float(np.partition(dt, len(dt) // 2)[len(dt) // 2])  # the upper median
    lags = {str(w): lag_of(w, median_dt) for w in WINDOWS_S}
    windowed = lambda fn: {w: (fn(l) if 0 < l < n else None) for w, l in lags.items()}

    out = {"name": name, "imu_samples": n, "duration_s": float(time_s[-1]), "signals": {}}
    for sensor, sig in (("gyro", gyro), ("acc", acc)):
        out["signals"][sensor] = {v: {"mean": (sig[v] - sig["pgt"]).mean(0).tolist(),
                                      "var": (sig[v] - sig["pgt"]).var(0).tolist()} for v in ("raw", "pb")}

    # Section 6.2: velocity with GT orientation; orientation from each angular rate.
    def rve(v_hat, l):
        e = (vel[l:] - vel[:-l]) - (v_hat[l:] - v_hat[:-l])
        return rms(np.sum(e * e), n - l)

    velocity = {"ave": {}, "rve": {}}
    for v in ("raw", "pb"):
        v_hat = cumulate(vel[0], (np.einsum("kij,kj->ki", rot[:-1], acc[v]) + G) * dt[:, None])
        velocity["ave"][v] = rms(np.sum((vel - v_hat) ** 2), n)
        velocity["rve"][v] = windowed(lambda l: rve(v_hat, l))

    inc = exp_so3(np.stack([gyro[v] for v in VARIANTS], 1) * dt[:, None, None])  # (n-1, 3 variants, 3, 3)
    q = np.empty((n, len(VARIANTS), 3, 3))
    q[0] = rot[0]
    for k in range(n - 1):  # the one true recursion: R_k = R_{k-1} Exp(w_{k-1} dt)
        q[k + 1] = q[k] @ inc[k]
    q_est = {v: q[:, i] for i, v in enumerate(VARIANTS)}

    def roe(r_hat, l):
        d_true, d_est = T(rot[:-l]) @ rot[l:], T(r_hat[:-l]) @ r_hat[l:]
        return math.degrees(rms(np.sum(angle(T(d_true) @ d_est) ** 2), n - l))

    orientation = {"aoe_deg": {}, "roe_deg": {}}
    for v in ("raw", "pb"):
        orientation["aoe_deg"][v] = math.degrees(rms(np.sum(angle(T(rot) @ q_est[v]) ** 2), n))
        orientation["roe_deg"][v] = windowed(lambda l: roe(q_est[v], l))

    # Section 6.3: position, every acceleration with every angular rate.
    truth = (rot, vel, pos)
    accs = np.stack([acc[v] for v in VARIANTS])
    ate_len = max(int(np.searchsorted(time_s, ATE_SPAN_S + 1e-9, side="right")), 1)  # t <= 60 s
    position = {"ate_60s": {}, "rte": {}}
    for g in VARIANTS:
        ate = position_sq_errors(truth, q_est[g], accs, dt, ate_len, ate_len)
        rte = windowed(lambda l: position_sq_errors(truth, q_est[g], accs, dt, l, n))
        for i, a in enumerate(VARIANTS):
            position["ate_60s"][f"{a}/{g}"] = rms(ate[i], ate_len)
            position["rte"][f"{a}/{g}"] = {w: (None if s is None else rms(s[i], n)) for w, s in rte.items()}

    out.update(velocity=velocity, orientation=orientation, position=position, biases=biases)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sequence", help="a EuRoC sequence folder (the one holding mav0/)")
    ap.add_argument("--json", default="-", help="output file, '-' for stdout")
    args = ap.parse_args()
    text = json.dumps({"sequences": [evaluate(args.sequence)]}, indent=1)
    if args.json == "-":
        print(text)
    else:
        with open(args.json, "w") as fh:
            fh.write(text + "\n")


if __name__ == "__main__":
    main()
