//! What to load and how far to trust it: the options every loader reads, and the zip entries' inflation cap.

/// What one zip entry may inflate to before reading stops: a zip bomb (a few MB that inflate
/// to gigabytes) is refused with the cap it hit, not read into memory. Both caps are
/// configurable (the command line's `--max-inflate`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct InflateLimit {
    /// Bytes one entry may inflate to: by default 512 MiB (EuRoC's largest CSV is under 10 MB;
    /// an hour at 200 Hz is about 80 MB).
    pub bytes: u64,
    /// Times its compressed size one entry may inflate to, checked once it has inflated past
    /// [`InflateLimit::RATIO_FROM_BYTES`]: by default 100 (CSV text deflates 3 to 20 times).
    pub ratio: u64,
}

impl Default for InflateLimit {
    fn default() -> Self {
        InflateLimit { bytes: 512 << 20, ratio: 100 }
    }
}

impl InflateLimit {
    /// Below this many inflated bytes the ratio is not checked (small files may compress well).
    pub const RATIO_FROM_BYTES: u64 = 16 << 20;

    /// The caps of a specification such as `2GiB`, `1000x` or `2GiB,1000x`: a size (bytes, or
    /// with `KB`, `MB`, `GB`, `TB` in powers of 1000, `KiB`, `MiB`, `GiB`, `TiB` in powers of
    /// 1024) and/or a ratio (`Nx`); what it does not give keeps its default.
    pub fn parse(spec: &str) -> std::result::Result<InflateLimit, String> {
        let mut limit = InflateLimit::default();
        for part in spec.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            if let Some(ratio) = part.strip_suffix(['x', 'X']) {
                limit.ratio = ratio
                    .trim()
                    .parse::<u64>()
                    .ok()
                    .filter(|&r| r >= 1)
                    .ok_or_else(|| format!("{part:?}: a ratio is a whole number of at least 1 before `x` (for example 1000x)"))?;
                continue;
            }
            let digits = part.find(|c: char| !(c.is_ascii_digit() || c == '.')).unwrap_or(part.len());
            let (number, unit) = part.split_at(digits);
            if number.is_empty() {
                return Err(format!("{part:?}: not a size (for example 2GiB) or a ratio (for example 1000x)"));
            }
            let scale: u64 = match unit.trim().to_ascii_lowercase().as_str() {
                "" | "b" => 1,
                "k" | "kb" => 1_000,
                "m" | "mb" => 1_000_000,
                "g" | "gb" => 1_000_000_000,
                "t" | "tb" => 1_000_000_000_000,
                "kib" => 1 << 10,
                "mib" => 1 << 20,
                "gib" => 1 << 30,
                "tib" => 1 << 40,
                other => {
                    return Err(format!(
                        "{part:?}: unknown unit {other:?} (B, KB, MB, GB, TB, KiB, MiB, GiB, TiB, or a ratio such as 1000x)"
                    ))
                }
            };
            let value: f64 =
                number.parse().map_err(|_| format!("{part:?}: not a size (for example 2GiB) or a ratio (for example 1000x)"))?;
            let bytes = value * scale as f64;
            if !(1.0..u64::MAX as f64).contains(&bytes) {
                return Err(format!("{part:?}: a size must be at least 1 byte"));
            }
            limit.bytes = bytes as u64;
        }
        Ok(limit)
    }
}

/// How to read a sequence.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadOptions {
    /// Half-width of the smoothing differentiator that derives velocity from pose-only ground
    /// truth, seconds (a tapered local quadratic fit over ±this; at 200 Hz, 0.1 s turns 1 mm of
    /// position noise into about 0.12 m/s² of PGT acceleration noise).
    pub velocity_half_window_s: f64,
    /// Half-width of the fit that smooths pose-only orientation where it is noisy (see
    /// [`super::SMOOTH_ORIENTATION_ABOVE_RAD_S`]), seconds (a tapered local quartic over ±this; at
    /// 200 Hz, 0.2 s turns 0.1° of orientation noise into about 0.008 rad/s of
    /// PGT angular-rate noise, and keeps 98 % of a 3 Hz rotation; 0 leaves it unsmoothed).
    pub orientation_half_window_s: f64,
    /// Use a pose-only file (TUM `.txt`) even where the full 17-column state file exists.
    pub prefer_poses: bool,
    /// The IMU topic of a ROS bag or MCAP file; `None` takes the only `sensor_msgs/Imu` topic.
    pub imu_topic: Option<String>,
    /// The ground-truth topic of a ROS bag or MCAP file (PoseStamped, TransformStamped or
    /// Odometry); `None` takes the only one.
    pub pose_topic: Option<String>,
    /// Names of the sequences to read; empty reads all. A sequence's name is known from its
    /// folder, zip or recording name before reading, so the others are never read (only a zip's
    /// directory is, to name what it holds); they are listed in [`Loaded::skipped`].
    pub only: Vec<String>,
    /// What one zip entry may inflate to.
    pub max_inflate: InflateLimit,
}

impl LoadOptions {
    /// Whether the sequence named `name` is to be read.
    pub(super) fn wants(&self, name: &str) -> bool {
        self.only.is_empty() || self.only.iter().any(|n| n == name)
    }
}

impl Default for LoadOptions {
    fn default() -> Self {
        LoadOptions {
            velocity_half_window_s: 0.1,
            orientation_half_window_s: 0.2,
            prefer_poses: false,
            imu_topic: None,
            pose_topic: None,
            only: Vec::new(),
            max_inflate: InflateLimit::default(),
        }
    }
}
