//! The few ROS message layouts driftlab reads, decoded by hand: ROS 1 serialization (little
//! endian, packed) and ROS 2 CDR (either endianness; each primitive aligned to its size,
//! counted from the payload after the 4-byte encapsulation header).
//!
//! By hand because the layouts are small and fixed, and the crates that decode them from the
//! message definition at run time carry far more than these five types need.

/// A message type driftlab understands, whatever the ROS version's spelling.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum MsgType {
    /// `sensor_msgs/Imu`.
    Imu,
    /// `geometry_msgs/PoseStamped`.
    PoseStamped,
    /// `geometry_msgs/TransformStamped` (EuRoC's Vicon marker poses).
    TransformStamped,
    /// `nav_msgs/Odometry`.
    Odometry,
    /// `geometry_msgs/PointStamped` (EuRoC's Leica prism: positions only).
    PointStamped,
}

impl MsgType {
    /// `sensor_msgs/Imu` (ROS 1) and `sensor_msgs/msg/Imu` (ROS 2) alike.
    pub(crate) fn from_name(name: &str) -> Option<MsgType> {
        let (package, rest) = name.split_once('/')?;
        let ty = rest.strip_prefix("msg/").unwrap_or(rest);
        Some(match (package, ty) {
            ("sensor_msgs", "Imu") => MsgType::Imu,
            ("geometry_msgs", "PoseStamped") => MsgType::PoseStamped,
            ("geometry_msgs", "TransformStamped") => MsgType::TransformStamped,
            ("nav_msgs", "Odometry") => MsgType::Odometry,
            ("geometry_msgs", "PointStamped") => MsgType::PointStamped,
            _ => return None,
        })
    }
}

/// How a message's bytes are laid out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Encoding {
    /// ROS 1 serialization (`.bag`, or MCAP channels with encoding `ros1`).
    Ros1,
    /// OMG CDR as ROS 2 writes it (MCAP channels with encoding `cdr`).
    Cdr,
}

/// What one message holds that driftlab uses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Decoded {
    /// `header.stamp`, ns.
    pub stamp_ns: i64,
    /// Imu: ω xyz, a xyz. Poses: p xyz, q wxyz (then, for Odometry, twist.linear xyz in the
    /// child frame). PointStamped: p xyz.
    pub values: [f64; 10],
    /// How many of `values` are set.
    pub width: usize,
}

/// Decodes `data` as `ty`; the reason when the bytes do not hold one.
pub(crate) fn decode(ty: MsgType, encoding: Encoding, data: &[u8]) -> Result<Decoded, String> {
    let mut r = Reader::new(encoding, data)?;
    let stamp_ns = r.header()?;
    let mut out = Decoded { stamp_ns, values: [0.0; 10], width: 0 };
    let mut push = |v: f64| {
        out.values[out.width] = v;
        out.width += 1;
    };
    match ty {
        MsgType::Imu => {
            let layout = ImuLayout::after_header(&mut r, stamp_ns)?;
            let (angular_velocity, linear_acceleration) = layout.read(data);
            angular_velocity.into_iter().chain(linear_acceleration).for_each(&mut push);
        }
        MsgType::PoseStamped | MsgType::TransformStamped | MsgType::Odometry => {
            if ty != MsgType::PoseStamped {
                r.string()?; // child_frame_id
            }
            // Position xyz, then the quaternion as xyzw on the wire, stored wxyz.
            let v: [f64; 7] = [r.f64()?, r.f64()?, r.f64()?, r.f64()?, r.f64()?, r.f64()?, r.f64()?];
            [v[0], v[1], v[2], v[6], v[3], v[4], v[5]].into_iter().for_each(&mut push);
            if ty == MsgType::Odometry {
                r.skip_f64(36)?; // pose covariance
                for _ in 0..3 {
                    push(r.f64()?); // twist.linear
                }
                r.skip_f64(3 + 36)?; // twist.angular, covariance
            }
        }
        MsgType::PointStamped => {
            for _ in 0..3 {
                push(r.f64()?);
            }
        }
    }
    Ok(out)
}

/// Where one `sensor_msgs/Imu` message keeps its float64 fields: byte offsets into the
/// message's bytes as stored (CDR's 4-byte encapsulation header included), and their byte order.
/// The one description of the Imu layout: [`decode`] reads through it, the rewriter patches
/// through it, so the fields it does not name (header, orientation and its covariance, any
/// padding) stay byte for byte.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct ImuLayout {
    /// `header.stamp`, ns.
    pub stamp_ns: i64,
    big_endian: bool,
    /// `angular_velocity` xyz, then its covariance (9, row-major).
    angular_velocity: usize,
    angular_velocity_covariance: usize,
    /// `linear_acceleration` xyz, then its covariance (9, row-major).
    linear_acceleration: usize,
    linear_acceleration_covariance: usize,
}

impl ImuLayout {
    /// The layout of `data`, a `sensor_msgs/Imu` in `encoding`; the reason when the bytes do
    /// not hold one.
    pub(crate) fn of(encoding: Encoding, data: &[u8]) -> Result<ImuLayout, String> {
        let mut r = Reader::new(encoding, data)?;
        let stamp_ns = r.header()?;
        ImuLayout::after_header(&mut r, stamp_ns)
    }

    fn after_header(r: &mut Reader<'_>, stamp_ns: i64) -> Result<ImuLayout, String> {
        r.f64_run(4)?; // orientation xyzw
        r.f64_run(9)?; // orientation_covariance
        Ok(ImuLayout {
            stamp_ns,
            big_endian: r.big_endian,
            angular_velocity: r.f64_run(3)?,
            angular_velocity_covariance: r.f64_run(9)?,
            linear_acceleration: r.f64_run(3)?,
            linear_acceleration_covariance: r.f64_run(9)?,
        })
    }

    fn get(&self, data: &[u8], at: usize) -> f64 {
        let mut b = [0u8; 8];
        b.copy_from_slice(&data[at..at + 8]);
        if self.big_endian {
            f64::from_be_bytes(b)
        } else {
            f64::from_le_bytes(b)
        }
    }

    fn put(&self, data: &mut [u8], at: usize, v: f64) {
        let b = if self.big_endian { v.to_be_bytes() } else { v.to_le_bytes() };
        data[at..at + 8].copy_from_slice(&b);
    }

    /// (angular_velocity, linear_acceleration) of the message this layout was read from.
    pub(crate) fn read(&self, data: &[u8]) -> ([f64; 3], [f64; 3]) {
        let three = |at: usize| [0, 1, 2].map(|k| self.get(data, at + 8 * k));
        (three(self.angular_velocity), three(self.linear_acceleration))
    }

    /// Writes `angular_velocity` and `linear_acceleration` into `data` (the message this
    /// layout was read from) in its own byte order, and, where `variances` are given
    /// ((rad/s)², (m/s²)² per axis), their covariance matrices: the variances on the diagonal,
    /// zero elsewhere. Every other byte stays as it was.
    pub(crate) fn write(
        &self,
        data: &mut [u8],
        angular_velocity: [f64; 3],
        linear_acceleration: [f64; 3],
        variances: Option<([f64; 3], [f64; 3])>,
    ) {
        for k in 0..3 {
            self.put(data, self.angular_velocity + 8 * k, angular_velocity[k]);
            self.put(data, self.linear_acceleration + 8 * k, linear_acceleration[k]);
        }
        if let Some((gyro, acc)) = variances {
            for (at, diagonal) in [(self.angular_velocity_covariance, gyro), (self.linear_acceleration_covariance, acc)] {
                for i in 0..9 {
                    let v = if i % 4 == 0 { diagonal[i / 4] } else { 0.0 };
                    self.put(data, at + 8 * i, v);
                }
            }
        }
    }
}

/// A cursor over one message's bytes.
struct Reader<'a> {
    data: &'a [u8],
    pos: usize,
    encoding: Encoding,
    big_endian: bool,
}

impl<'a> Reader<'a> {
    fn new(encoding: Encoding, data: &'a [u8]) -> Result<Self, String> {
        let mut r = Reader { data, pos: 0, encoding, big_endian: false };
        if encoding == Encoding::Cdr {
            // Encapsulation: 0x0000 CDR big endian, 0x0001 CDR little endian; options follow.
            match data.get(..4) {
                Some([0, 0, _, _]) => r.big_endian = true,
                Some([0, 1, _, _]) => {}
                Some([a, b, _, _]) => {
                    return Err(format!("CDR encapsulation 0x{a:02x}{b:02x} is not plain CDR (ROS 2 writes 0x0000 or 0x0001)"))
                }
                _ => return Err(format!("{} bytes: too short for the CDR encapsulation header", data.len())),
            }
            r.data = &data[4..];
        }
        Ok(r)
    }

    fn take<const N: usize>(&mut self) -> Result<[u8; N], String> {
        if self.encoding == Encoding::Cdr {
            self.pos = self.pos.div_ceil(N) * N;
        }
        let bytes = self.data.get(self.pos..self.pos.saturating_add(N)).ok_or_else(|| self.short(N))?;
        self.pos += N;
        let mut out = [0u8; N];
        out.copy_from_slice(bytes);
        if self.big_endian {
            out.reverse();
        }
        Ok(out)
    }

    fn short(&self, n: usize) -> String {
        format!(
            "message ends at byte {} of its payload, {n} more needed: not the layout of its type (truncated, or another version of it?)",
            self.data.len()
        )
    }

    fn u32(&mut self) -> Result<u32, String> {
        self.take::<4>().map(u32::from_le_bytes)
    }

    fn f64(&mut self) -> Result<f64, String> {
        self.take::<8>().map(f64::from_le_bytes)
    }

    /// Skips `n` float64s in a row (aligned once: each is its size), returning where the first
    /// lies in the message's bytes as stored.
    fn f64_run(&mut self, n: usize) -> Result<usize, String> {
        let first = if self.encoding == Encoding::Cdr { self.pos.div_ceil(8) * 8 } else { self.pos };
        self.skip_f64(n)?;
        let header = if self.encoding == Encoding::Cdr { 4 } else { 0 };
        Ok(first + header)
    }

    fn skip_f64(&mut self, n: usize) -> Result<(), String> {
        for _ in 0..n {
            self.f64()?;
        }
        Ok(())
    }

    /// Skips a string (u32 length, then bytes; CDR counts its terminating NUL).
    fn string(&mut self) -> Result<(), String> {
        let len = self.u32()? as usize;
        if self.data.len() - self.pos < len {
            return Err(format!("string of {len} bytes at byte {} runs past the message's end", self.pos));
        }
        self.pos += len;
        Ok(())
    }

    /// `std_msgs/Header` (ROS 1: seq, stamp, frame_id; ROS 2: stamp, frame_id), its stamp in ns.
    fn header(&mut self) -> Result<i64, String> {
        let stamp_ns = match self.encoding {
            Encoding::Ros1 => {
                self.u32()?; // seq
                let (sec, nsec) = (self.u32()?, self.u32()?);
                i64::from(sec) * 1_000_000_000 + i64::from(nsec)
            }
            Encoding::Cdr => {
                let (sec, nsec) = (self.u32()? as i32, self.u32()?);
                i64::from(sec) * 1_000_000_000 + i64::from(nsec)
            }
        };
        self.string()?;
        Ok(stamp_ns)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Serializes in either encoding, as a ROS writer lays the fields out.
    struct Writer {
        out: Vec<u8>,
        cdr: bool,
    }
    impl Writer {
        fn new(cdr: bool) -> Self {
            Writer { out: if cdr { vec![0, 1, 0, 0] } else { Vec::new() }, cdr }
        }
        fn pad(&mut self, n: usize) {
            if self.cdr {
                while !(self.out.len() - 4).is_multiple_of(n) {
                    self.out.push(0xAA);
                }
            }
        }
        fn u32(&mut self, v: u32) {
            self.pad(4);
            self.out.extend(v.to_le_bytes());
        }
        fn f64(&mut self, v: f64) {
            self.pad(8);
            self.out.extend(v.to_le_bytes());
        }
        fn string(&mut self, s: &str) {
            self.u32((s.len() + usize::from(self.cdr)) as u32);
            self.out.extend(s.as_bytes());
            if self.cdr {
                self.out.push(0);
            }
        }
        fn header(&mut self, sec: u32, nsec: u32, frame: &str) {
            if !self.cdr {
                self.u32(7);
            }
            self.u32(sec);
            self.u32(nsec);
            self.string(frame);
        }
    }

    fn imu(cdr: bool, frame: &str) -> Vec<u8> {
        let mut w = Writer::new(cdr);
        w.header(1_403_715_273, 262_142_976, frame);
        for v in [0.0, 0.0, 0.0, 1.0] {
            w.f64(v);
        }
        (0..9).for_each(|_| w.f64(-1.0));
        [0.1, 0.2, 0.3].into_iter().for_each(|v| w.f64(v));
        (0..9).for_each(|_| w.f64(0.0));
        [9.0, 0.5, -0.25].into_iter().for_each(|v| w.f64(v));
        (0..9).for_each(|_| w.f64(0.0));
        w.out
    }

    #[test]
    fn imu_in_both_encodings_and_every_alignment() {
        // Frame ids of 0 to 8 characters move the doubles through every alignment.
        for frame in ["", "a", "ab", "abc", "imu4", "imu_5", "imu0_6", "imu0__7", "imu0___8"] {
            for cdr in [false, true] {
                let enc = if cdr { Encoding::Cdr } else { Encoding::Ros1 };
                let d = decode(MsgType::Imu, enc, &imu(cdr, frame)).expect("decodes");
                assert_eq!(d.stamp_ns, 1_403_715_273_262_142_976);
                assert_eq!(&d.values[..d.width], &[0.1, 0.2, 0.3, 9.0, 0.5, -0.25], "{frame} cdr {cdr}");
            }
        }
    }

    #[test]
    fn imu_fields_are_patched_in_place_and_nothing_else() {
        for frame in ["", "a", "ab", "abc", "imu4", "imu_5", "imu0_6", "imu0__7", "imu0___8"] {
            for cdr in [false, true] {
                let enc = if cdr { Encoding::Cdr } else { Encoding::Ros1 };
                let original = imu(cdr, frame);
                let layout = ImuLayout::of(enc, &original).expect("layout");
                assert_eq!(layout.read(&original), ([0.1, 0.2, 0.3], [9.0, 0.5, -0.25]));
                let mut patched = original.clone();
                layout.write(&mut patched, [1.5, -2.5, 3.5], [-4.0, 5.0, 6.25], Some(([1e-4, 2e-4, 3e-4], [0.1, 0.2, 0.3])));
                let d = decode(MsgType::Imu, enc, &patched).expect("decodes");
                assert_eq!((d.stamp_ns, &d.values[..6]), (1_403_715_273_262_142_976, &[1.5, -2.5, 3.5, -4.0, 5.0, 6.25][..]));
                assert_eq!(patched.len(), original.len());
                // The covariances: the variances on the diagonals, zero elsewhere; 8 doubles
                // apart from the vectors they follow.
                let at = |f: usize, k: usize| f64::from_le_bytes(patched[f + 8 * k..f + 8 * k + 8].try_into().expect("8"));
                let gyro_cov = layout.angular_velocity + 24;
                let acc_cov = layout.linear_acceleration + 24;
                assert_eq!((gyro_cov, acc_cov), (layout.angular_velocity_covariance, layout.linear_acceleration_covariance));
                assert_eq!((0..9).map(|k| at(gyro_cov, k)).collect::<Vec<_>>(), [1e-4, 0.0, 0.0, 0.0, 2e-4, 0.0, 0.0, 0.0, 3e-4]);
                assert_eq!((0..9).map(|k| at(acc_cov, k)).collect::<Vec<_>>(), [0.1, 0.0, 0.0, 0.0, 0.2, 0.0, 0.0, 0.0, 0.3]);
                // Header, orientation and its covariance, padding: untouched.
                assert_eq!(patched[..layout.angular_velocity], original[..layout.angular_velocity], "{frame} cdr {cdr}");
                // Without variances the covariances stay as they were.
                let mut kept = original.clone();
                layout.write(&mut kept, [1.5, -2.5, 3.5], [-4.0, 5.0, 6.25], None);
                assert_eq!(kept[gyro_cov..gyro_cov + 72], original[gyro_cov..gyro_cov + 72]);
                assert_eq!(kept[acc_cov..], original[acc_cov..]);
            }
        }
        // Big-endian CDR is written big-endian.
        let mut be = vec![0u8, 0, 0, 0];
        be.extend(3u32.to_be_bytes());
        be.extend(4u32.to_be_bytes());
        be.extend(1u32.to_be_bytes());
        be.push(0);
        while !(be.len() - 4).is_multiple_of(8) {
            be.push(0);
        }
        (0..37).for_each(|k| be.extend(f64::from(k).to_be_bytes()));
        let layout = ImuLayout::of(Encoding::Cdr, &be).expect("layout");
        assert_eq!(layout.read(&be), ([13.0, 14.0, 15.0], [25.0, 26.0, 27.0]));
        layout.write(&mut be, [0.5, 0.25, 0.125], [1.0, 2.0, 3.0], None);
        let d = decode(MsgType::Imu, Encoding::Cdr, &be).expect("decodes");
        assert_eq!(&d.values[..6], &[0.5, 0.25, 0.125, 1.0, 2.0, 3.0]);
        assert_eq!(be[layout.angular_velocity..layout.angular_velocity + 8], 0.5f64.to_be_bytes());
    }

    #[test]
    fn odometry_and_transform_reorder_the_quaternion() {
        for cdr in [false, true] {
            let mut w = Writer::new(cdr);
            w.header(2, 5, "world");
            w.string("imu");
            [1.0, 2.0, 3.0, 0.1, 0.2, 0.3, 0.9].into_iter().for_each(|v| w.f64(v));
            (0..36).for_each(|_| w.f64(0.0));
            [4.0, 5.0, 6.0, 7.0, 8.0, 9.0].into_iter().for_each(|v| w.f64(v));
            (0..36).for_each(|_| w.f64(0.0));
            let enc = if cdr { Encoding::Cdr } else { Encoding::Ros1 };
            let d = decode(MsgType::Odometry, enc, &w.out).expect("decodes");
            assert_eq!(d.stamp_ns, 2_000_000_005);
            assert_eq!(&d.values[..d.width], &[1.0, 2.0, 3.0, 0.9, 0.1, 0.2, 0.3, 4.0, 5.0, 6.0]);
        }
    }

    #[test]
    fn big_endian_cdr_and_bad_bytes_are_told() {
        let mut w = Writer::new(true);
        w.out = vec![0, 0, 0, 0];
        w.out.extend(3u32.to_be_bytes());
        w.out.extend(4u32.to_be_bytes());
        w.out.extend(1u32.to_be_bytes());
        w.out.push(0);
        w.pad(8);
        [1.0f64, 2.0, 3.0].iter().for_each(|v| w.out.extend(v.to_be_bytes()));
        let d = decode(MsgType::PointStamped, Encoding::Cdr, &w.out).expect("decodes");
        assert_eq!((d.stamp_ns, &d.values[..3]), (3_000_000_004, &[1.0, 2.0, 3.0][..]));
        let full = imu(false, "imu0");
        for cut in 0..full.len() {
            assert!(decode(MsgType::Imu, Encoding::Ros1, &full[..cut]).is_err(), "cut at {cut}");
        }
        assert!(decode(MsgType::Imu, Encoding::Cdr, &[0x00, 0x03, 0, 0]).expect_err("PL_CDR").contains("not plain CDR"));
        assert_eq!(MsgType::from_name("sensor_msgs/msg/Imu"), Some(MsgType::Imu));
        assert_eq!(MsgType::from_name("geometry_msgs/TransformStamped"), Some(MsgType::TransformStamped));
        assert_eq!(MsgType::from_name("sensor_msgs/Image"), None);
    }
}
