//! The calibrators' network (METHOD.md §5): a 1-D dilated causal convolutional network over a
//! window of past IMU samples, with the sensor-specific output of DIG (gyroscope) or of Liu et
//! al. (accelerometer). [`Architecture`] describes it; [`Net`] runs it in pure Rust, the one
//! forward pass of the desktop, the command line and the browser (libtorch trains it, in the
//! `driftlab-torch` helper).

use serde::{Deserialize, Serialize};

use crate::signals::Sensor;

/// Input channels of both networks, in this order: specific force `ã` (m/s²), then angular rate
/// `ω` (rad/s). The accelerometer network reads the calibrated angular rate where a gyroscope
/// calibrator exists (as Liu et al. do), the raw one otherwise.
pub const INPUT_CHANNELS: usize = 6;

/// The architecture of one calibrator: every field a hyperparameter, defaults the papers'.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Architecture {
    /// Which sensor the network calibrates.
    pub sensor: Sensor,
    /// Output channels of the dilated convolutions: 16, 32, 64, 128.
    pub channels: Vec<i64>,
    /// Kernel size of every dilated convolution: 7.
    pub kernel: i64,
    /// Dilation of each dilated convolution: 1, 4, 16, 64.
    pub dilations: Vec<i64>,
    /// Dropout after each GELU: 0.1.
    pub dropout: f64,
    /// Momentum of the running statistics of batch normalisation: 0.1.
    pub batch_norm_momentum: f64,
    /// `σ`, the scale of the network's 3 output channels, per axis. Gyroscope: `(1°, 2°, 5°)/s`
    /// in rad/s (DIG). Accelerometer: 0.1 m/s² per axis (our choice: the papers give none; it
    /// is about the size of the ADIS16448's biases, so the network's outputs start near 1).
    pub output_scale: [f64; 3],
    /// Standard deviation of the initial `C̃` of the gyroscope (`0.05·randn`, DIG); the
    /// accelerometer's `Ĉ` starts at the identity and ignores this.
    pub matrix_init_std: f64,
}

impl Architecture {
    /// DIG's gyroscope network.
    pub fn gyro() -> Self {
        Architecture {
            sensor: Sensor::Gyro,
            channels: vec![16, 32, 64, 128],
            kernel: 7,
            dilations: vec![1, 4, 16, 64],
            dropout: 0.1,
            batch_norm_momentum: 0.1,
            output_scale: [1f64.to_radians(), 2f64.to_radians(), 5f64.to_radians()],
            matrix_init_std: 0.05,
        }
    }

    /// Liu et al.'s accelerometer network: "the same kind of dilated network".
    pub fn acc() -> Self {
        Architecture { sensor: Sensor::Acc, output_scale: [0.1; 3], matrix_init_std: 0.0, ..Architecture::gyro() }
    }

    /// The default architecture of `sensor`.
    pub fn for_sensor(sensor: Sensor) -> Self {
        match sensor {
            Sensor::Gyro => Architecture::gyro(),
            Sensor::Acc => Architecture::acc(),
        }
    }

    /// Past samples each output sees besides its own: `Σ (kernel − 1)·dilation` (510 by
    /// default). Saturates rather than overflows; [`Architecture::check`] refuses one over
    /// [`MAX_RECEPTIVE_FIELD`], so for a checked architecture it is exact.
    pub fn receptive_field(&self) -> i64 {
        self.checked_receptive_field().and_then(|rf| i64::try_from(rf).ok()).unwrap_or(i64::MAX)
    }

    /// The receptive field with checked arithmetic: `None` where it overflows (or a size is
    /// negative).
    pub fn checked_receptive_field(&self) -> Option<u64> {
        let taps = u64::try_from(self.kernel.checked_sub(1)?).ok()?;
        self.dilations.iter().try_fold(0u64, |sum, &d| sum.checked_add(taps.checked_mul(u64::try_from(d).ok()?)?))
    }

    /// Values of the widest layer's output for one block of [`BLOCK`] samples with the receptive
    /// field's history: what the forward pass holds at a time, per layer.
    fn block_values(&self) -> Option<u64> {
        let widest = self.channels.iter().try_fold(INPUT_CHANNELS as u64, |m, &c| Some(m.max(u64::try_from(c).ok()?)))?;
        (BLOCK as u64).checked_add(self.checked_receptive_field()?)?.checked_mul(widest)
    }

    /// Why the architecture cannot be built, if so. Every size is bounded before anything is
    /// allocated for it: at most [`MAX_LAYERS`] layers of at most [`MAX_CHANNELS`] channels, a
    /// kernel of at most [`MAX_KERNEL`] taps, a receptive field of at most
    /// [`MAX_RECEPTIVE_FIELD`] samples, and at most [`MAX_BLOCK_VALUES`] values in one layer's
    /// output for a block; arithmetic that would overflow is refused.
    pub fn check(&self) -> std::result::Result<(), String> {
        if self.channels.is_empty() || self.channels.len() != self.dilations.len() {
            return Err(format!("{} channel counts for {} dilations", self.channels.len(), self.dilations.len()));
        }
        if self.kernel < 1 || self.channels.iter().chain(&self.dilations).any(|&c| c < 1) {
            return Err("kernel, channels and dilations must be positive".into());
        }
        if self.channels.len() > MAX_LAYERS {
            return Err(format!("{} layers, more than the {MAX_LAYERS} this build runs", self.channels.len()));
        }
        if let Some(&c) = self.channels.iter().find(|&&c| c > MAX_CHANNELS) {
            return Err(format!("{c} channels in a layer, more than the {MAX_CHANNELS} this build runs"));
        }
        if self.kernel > MAX_KERNEL {
            return Err(format!("kernel of {} taps, more than the {MAX_KERNEL} this build runs", self.kernel));
        }
        let Some(rf) = self.checked_receptive_field() else {
            return Err(format!("the receptive field Σ (kernel − 1)·dilation overflows (dilations {:?}): not a size", self.dilations));
        };
        if rf > MAX_RECEPTIVE_FIELD {
            return Err(format!(
                "receptive field of {rf} samples (kernel {}, dilations {:?}), more than the {MAX_RECEPTIVE_FIELD} this build runs (about 11 minutes at 200 Hz)",
                self.kernel, self.dilations
            ));
        }
        match self.block_values() {
            Some(values) if values <= MAX_BLOCK_VALUES => {}
            _ => {
                return Err(format!(
                    "a block of {BLOCK} samples with the receptive field's {rf} of history through the widest layer holds more than {MAX_BLOCK_VALUES} values ({} MiB): too large to run",
                    (MAX_BLOCK_VALUES * 4) >> 20
                ))
            }
        }
        if !(0.0..1.0).contains(&self.dropout) {
            return Err(format!("dropout {} outside [0, 1)", self.dropout));
        }
        if self.output_scale.iter().any(|s| !s.is_finite()) {
            return Err("output scale not finite".into());
        }
        Ok(())
    }
}

/// Most dilated layers an architecture may have.
pub const MAX_LAYERS: usize = 64;
/// Most channels one layer may have.
pub const MAX_CHANNELS: i64 = 4096;
/// Most taps a kernel may have.
pub const MAX_KERNEL: i64 = 1024;
/// Longest receptive field, samples: 2¹⁷ (the default networks' is 510).
pub const MAX_RECEPTIVE_FIELD: u64 = 1 << 17;
/// Most values (f32) one layer's output may hold for a block: 2²⁴, 64 MiB (the default
/// networks' widest holds 0.6 million).
pub const MAX_BLOCK_VALUES: u64 = 1 << 24;

/// Epsilon of batch normalisation (libtorch's default, with which the networks were trained).
const BATCH_NORM_EPS: f32 = 1e-5;

/// One dilated causal convolution with its batch normalisation and GELU, or the 1×1 head.
#[derive(Debug, Clone)]
struct Layer {
    c_in: usize,
    c_out: usize,
    kernel: usize,
    dilation: usize,
    /// `[kernel][c_in][c_out]`: tap `j` is a `c_in × c_out` matrix on the sample `j·dilation`
    /// later than the tap-0 sample (libtorch stores `[c_out][c_in][kernel]`).
    weight: Vec<f32>,
    bias: Vec<f32>,
    /// Batch normalisation in evaluation mode as `x·scale + shift`, then GELU; `None` for the head.
    norm: Option<(Vec<f32>, Vec<f32>)>,
}

impl Layer {
    /// Output rows of `input` (`rows × c_in`, time-major): `rows − (kernel − 1)·dilation` rows.
    fn forward(&self, input: &[f32]) -> Vec<f32> {
        let rows_in = input.len() / self.c_in;
        let rows = rows_in - (self.kernel - 1) * self.dilation;
        let mut out: Vec<f32> = Vec::with_capacity(rows * self.c_out);
        for _ in 0..rows {
            out.extend_from_slice(&self.bias);
        }
        // One accumulating matrix product per tap, straight on the shifted rows of the input:
        // no im2col copy. One network on all of V1_01_easy, one core, same run: 75 ms so with
        // matrixmultiply, 99 ms so and 132 ms with im2col with the `gemm` crate, 215 ms with
        // candle's conv1d; libtorch takes about as long as this (both networks, one thread).
        // Against the machine (2 cores with AVX2 and FMA, no AVX-512): matrixmultiply's kernel
        // does 75 GFLOP/s per core on these shapes (4096×64 by 64×128 per tap, measured alone),
        // so both networks' 8.8 GFLOP on V1_01_easy need at least 59 ms on both cores; they
        // take 90 ms, 98 GFLOP/s, 65 % of that rate. The rest is the batch norm and GELU pass
        // (SSE2, the build's baseline: 1.4 ns per value, 14 M values), packing, and the
        // accelerometer network waiting for the gyroscope network's output, which it reads.
        for j in 0..self.kernel {
            let a = &input[j * self.dilation * self.c_in..];
            let w = &self.weight[j * self.c_in * self.c_out..(j + 1) * self.c_in * self.c_out];
            sgemm_acc(rows, self.c_in, self.c_out, a, w, &mut out);
        }
        if let Some((scale, shift)) = &self.norm {
            for row in out.chunks_exact_mut(self.c_out) {
                for ((x, s), t) in row.iter_mut().zip(scale).zip(shift) {
                    *x = gelu(*x * s + t);
                }
            }
        }
        out
    }
}

/// `c += a·b` for row-major `a` (`m × k`, the first `m·k` values), `b` (`k × n`) and `c` (`m × n`),
/// through ndarray's matrixmultiply kernels.
fn sgemm_acc(m: usize, k: usize, n: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
    use ndarray::{ArrayView2, ArrayViewMut2};
    let shape = "matrix sizes agree by construction";
    let a = ArrayView2::from_shape((m, k), &a[..m * k]).expect(shape);
    let b = ArrayView2::from_shape((k, n), &b[..k * n]).expect(shape);
    let mut c = ArrayViewMut2::from_shape((m, n), &mut c[..m * n]).expect(shape);
    ndarray::linalg::general_mat_mul(1.0, &a, &b, 1.0, &mut c);
}

/// GELU with the exact error function, as libtorch's `gelu("none")`.
fn gelu(x: f32) -> f32 {
    0.5 * x * (1.0 + erf(x * std::f32::consts::FRAC_1_SQRT_2))
}

/// The error function in f32: a rational approximation on [−4, 4] (Eigen's, error below 4·10⁻⁷;
/// outside, ±1 in f32). Only multiplications and one division, so it vectorises: the libm
/// `erff` cost 7 times as much as all of the network's matrix products.
fn erf(x: f32) -> f32 {
    let x = x.clamp(-4.0, 4.0);
    let x2 = x * x;
    let mut p = -2.726_142_3e-10_f32;
    for c in [2.770_681_4e-8, -2.101_024e-6, -5.692_506_4e-5, -7.349_906e-4, -2.954_6e-3, -1.609_603_3e-2] {
        p = p * x2 + c;
    }
    let mut q = -1.456_607_2e-5_f32;
    for c in [-2.133_740_6e-4, -1.682_827e-3, -7.373_329e-3, -1.426_474e-2] {
        q = q * x2 + c;
    }
    x * p / q
}

/// A calibrator network with its weights, run in pure Rust (f32, as trained).
///
/// Its variables, as libtorch names them in the weights file: `input_mean`, `input_std` (6
/// each, fixed at training from the training set), `conv{i}.weight|bias`,
/// `bn{i}.weight|bias|running_mean|running_var` for each dilated block, `head.weight|bias` (the
/// 1×1 convolution to 3 channels), `output_scale` (`σ`, fixed) and `matrix` (`C̃` or `Ĉ`).
#[derive(Debug, Clone)]
pub struct Net {
    architecture: Architecture,
    input_mean: [f32; 6],
    input_std: [f32; 6],
    layers: Vec<Layer>,
    head: Layer,
    output_scale: [f32; 3],
    /// Row-major `C̃` (gyroscope) or `Ĉ` (accelerometer).
    matrix: [f32; 9],
}

/// What gives the f32 values of a variable of a given shape, or why not.
pub(crate) type Variables<'a> = dyn FnMut(&str, &[usize]) -> std::result::Result<Vec<f32>, String> + 'a;

/// Samples of output per block of the forward pass: big enough that the receptive field's
/// overlap costs little (the last layer none, the others under 5 %), small enough that a block
/// is one step of the browser's frame loop.
pub const BLOCK: usize = 4096;

impl Net {
    /// Builds the network of `architecture` from its variables (`get(name, shape)` gives the
    /// f32 values of a variable of that shape, or why not).
    pub(crate) fn from_variables(architecture: &Architecture, get: &mut Variables<'_>) -> std::result::Result<Net, String> {
        architecture.check()?;
        let kernel = architecture.kernel as usize;
        let mut layers = Vec::new();
        let mut c_in = INPUT_CHANNELS;
        for (i, (&c_out, &dilation)) in architecture.channels.iter().zip(&architecture.dilations).enumerate() {
            let c_out = c_out as usize;
            let torch_weight = get(&format!("conv{i}.weight"), &[c_out, c_in, kernel])?;
            let bias = get(&format!("conv{i}.bias"), &[c_out])?;
            let gamma = get(&format!("bn{i}.weight"), &[c_out])?;
            let beta = get(&format!("bn{i}.bias"), &[c_out])?;
            let mean = get(&format!("bn{i}.running_mean"), &[c_out])?;
            let var = get(&format!("bn{i}.running_var"), &[c_out])?;
            let scale: Vec<f32> = gamma.iter().zip(&var).map(|(g, v)| g / (v + BATCH_NORM_EPS).sqrt()).collect();
            let shift = beta.iter().zip(&mean).zip(&scale).map(|((b, m), s)| b - m * s).collect();
            layers.push(Layer {
                c_in,
                c_out,
                kernel,
                dilation: dilation as usize,
                weight: taps(&torch_weight, c_out, c_in, kernel),
                bias,
                norm: Some((scale, shift)),
            });
            c_in = c_out;
        }
        let head_weight = get("head.weight", &[3, c_in, 1])?;
        let head = Layer {
            c_in,
            c_out: 3,
            kernel: 1,
            dilation: 1,
            weight: taps(&head_weight, 3, c_in, 1),
            bias: get("head.bias", &[3])?,
            norm: None,
        };
        let array = |v: Vec<f32>| -> [f32; 6] { std::array::from_fn(|i| v[i]) };
        let input_mean = array(get("input_mean", &[6])?);
        let input_std = array(get("input_std", &[6])?);
        if input_std.iter().any(|&s| s <= 0.0) {
            return Err("input_std holds a value that is not positive".into());
        }
        let scale = get("output_scale", &[3])?;
        let matrix = get("matrix", &[3, 3])?;
        Ok(Net {
            architecture: architecture.clone(),
            input_mean,
            input_std,
            layers,
            head,
            output_scale: [scale[0], scale[1], scale[2]],
            matrix: std::array::from_fn(|i| matrix[i]),
        })
    }

    /// The architecture it was built with.
    pub fn architecture(&self) -> &Architecture {
        &self.architecture
    }

    /// The normalisation its weights carry: `input_mean`, `input_std` and `output_scale`.
    pub fn normalisation(&self) -> ([f32; 6], [f32; 6], [f32; 3]) {
        (self.input_mean, self.input_std, self.output_scale)
    }

    /// The calibrated signal of the samples `range` of `inputs` (rows of `ã` then `ω`, raw
    /// units, a whole recording oldest first). Each output depends on its own row and the
    /// receptive field's rows before it, the first row replicated before the start (libtorch's
    /// replication padding), so blocks computed apart equal the whole computed at once.
    pub fn forward_range(&self, inputs: &[[f32; 6]], range: std::ops::Range<usize>) -> Vec<[f32; 3]> {
        let rf = self.architecture.receptive_field() as usize;
        let mut h: Vec<f32> = Vec::with_capacity((range.len() + rf) * INPUT_CHANNELS);
        for k in range.start..range.end + rf {
            let row = &inputs[k.saturating_sub(rf)];
            h.extend((0..6).map(|c| (row[c] - self.input_mean[c]) / self.input_std[c]));
        }
        for layer in &self.layers {
            h = layer.forward(&h);
        }
        let y = self.head.forward(&h);
        let (s, m) = (&self.output_scale, &self.matrix);
        y.chunks_exact(3)
            .zip(&inputs[range])
            .map(|(y, x)| match self.architecture.sensor {
                // ω̂ = (I + C̃) ω̃ + diag(σ) y.
                Sensor::Gyro => {
                    std::array::from_fn(|r| x[3 + r] + m[3 * r] * x[3] + m[3 * r + 1] * x[4] + m[3 * r + 2] * x[5] + s[r] * y[r])
                }
                // â = Ĉ (ã − ε̂), ε̂ = diag(σ) y.
                Sensor::Acc => {
                    let e: [f32; 3] = std::array::from_fn(|c| x[c] - s[c] * y[c]);
                    std::array::from_fn(|r| m[3 * r] * e[0] + m[3 * r + 1] * e[1] + m[3 * r + 2] * e[2])
                }
            })
            .collect()
    }

    /// The calibrated signal of every sample of `inputs`, block by block.
    pub fn forward(&self, inputs: &[[f32; 6]]) -> Vec<[f32; 3]> {
        let mut out = Vec::with_capacity(inputs.len());
        for start in (0..inputs.len()).step_by(BLOCK) {
            out.extend(self.forward_range(inputs, start..(start + BLOCK).min(inputs.len())));
        }
        out
    }
}

/// libtorch's `[c_out][c_in][kernel]` as `[kernel][c_in][c_out]`.
fn taps(torch: &[f32], c_out: usize, c_in: usize, kernel: usize) -> Vec<f32> {
    let mut w = vec![0.0; torch.len()];
    for o in 0..c_out {
        for i in 0..c_in {
            for j in 0..kernel {
                w[(j * c_in + i) * c_out + o] = torch[(o * c_in + i) * kernel + j];
            }
        }
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn erf_matches_the_series() {
        // erf by its Taylor series in f64, converging for |x| ≤ 4 with enough terms.
        let reference = |x: f64| -> f64 {
            let (mut term, mut sum) = (x, x);
            for n in 1..200 {
                term *= -x * x / n as f64;
                sum += term / (2 * n + 1) as f64;
            }
            sum * 2.0 / std::f64::consts::PI.sqrt()
        };
        let mut worst = 0.0f64;
        for i in -4000..=4000 {
            let x = i as f64 / 1000.0;
            worst = worst.max((f64::from(erf(x as f32)) - reference(x)).abs());
        }
        assert!(worst < 5e-7, "erf differs from the series by {worst}");
        assert!((erf(9.0) - 1.0).abs() < 2e-7 && erf(9.0) == erf(4.0));
        assert_eq!(erf(-9.0), -erf(9.0));
    }

    /// A direct evaluation of one output of a dilated causal network, sample by sample.
    fn direct(net: &Net, inputs: &[[f32; 6]], k: usize) -> [f32; 3] {
        let rf = net.architecture.receptive_field() as usize;
        let mut rows: Vec<Vec<f32>> = (0..=rf)
            .map(|i| {
                let row = inputs[(k + i).saturating_sub(rf)];
                (0..6).map(|c| (row[c] - net.input_mean[c]) / net.input_std[c]).collect()
            })
            .collect();
        for layer in net.layers.iter().chain([&net.head]) {
            let span = (layer.kernel - 1) * layer.dilation;
            rows = (span..rows.len())
                .map(|t| {
                    (0..layer.c_out)
                        .map(|o| {
                            let mut acc = layer.bias[o];
                            for j in 0..layer.kernel {
                                for (i, x) in rows[t - span + j * layer.dilation].iter().enumerate() {
                                    acc += x * layer.weight[(j * layer.c_in + i) * layer.c_out + o];
                                }
                            }
                            match &layer.norm {
                                Some((s, t)) => gelu(acc * s[o] + t[o]),
                                None => acc,
                            }
                        })
                        .collect()
                })
                .collect();
        }
        let y = &rows[0];
        let x = inputs[k];
        std::array::from_fn(|r| x[3 + r] + (0..3).map(|c| net.matrix[3 * r + c] * x[3 + c]).sum::<f32>() + net.output_scale[r] * y[r])
    }

    fn random_net(architecture: &Architecture) -> Net {
        let mut state = 7u64;
        let mut next = move || {
            state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            ((state >> 40) as f32 / (1u64 << 24) as f32) - 0.5
        };
        Net::from_variables(architecture, &mut |name, shape| {
            let n: usize = shape.iter().product();
            Ok((0..n).map(|_| if name.ends_with("var") || name.ends_with("std") { 1.0 + next().abs() } else { next() }).collect())
        })
        .expect("build")
    }

    #[test]
    fn blocks_equal_a_direct_evaluation_and_each_other() {
        let architecture = Architecture { channels: vec![4, 5], dilations: vec![1, 3], kernel: 3, ..Architecture::gyro() };
        let net = random_net(&architecture);
        let inputs: Vec<[f32; 6]> = (0..50).map(|k| std::array::from_fn(|c| ((k * 7 + c * 3) % 11) as f32 * 0.1 - 0.4)).collect();
        let whole = net.forward_range(&inputs, 0..inputs.len());
        for k in [0, 1, 5, 13, 49] {
            let d = direct(&net, &inputs, k);
            for r in 0..3 {
                assert!((whole[k][r] - d[r]).abs() < 1e-5, "sample {k}: {} vs {}", whole[k][r], d[r]);
            }
        }
        let mut pieces = net.forward_range(&inputs, 0..7);
        pieces.extend(net.forward_range(&inputs, 7..31));
        pieces.extend(net.forward_range(&inputs, 31..50));
        assert_eq!(pieces, whole, "blocks differ from the whole");
        // Causal: changing the future changes nothing before it.
        let mut later = inputs.clone();
        later[40] = [9.0; 6];
        assert_eq!(net.forward_range(&later, 0..40), whole[..40].to_vec());
    }

    #[test]
    fn sizes_are_checked_before_anything_is_allocated() {
        let with = |dilations: Vec<i64>| Architecture { dilations, ..Architecture::gyro() };
        assert_eq!(Architecture::gyro().receptive_field(), 510);
        assert!(Architecture::gyro().check().is_ok());
        let err = with(vec![1, 4, 16, 1 << 62]).check().expect_err("overflows");
        assert!(err.contains("overflows"), "{err}");
        assert_eq!(with(vec![1, 4, 16, 1 << 62]).receptive_field(), i64::MAX, "saturates, never wraps");
        let err = with(vec![1, 4, 16, 1_000_000]).check().expect_err("too long");
        assert!(err.contains("receptive field of 6000126 samples"), "{err}");
        assert!(with(vec![1, 4, 16, 1000]).check().is_ok(), "a long but bounded field runs");
        let wide = Architecture { channels: vec![16, 32, 64, 4096], dilations: vec![1, 4, 16, 4000], ..Architecture::gyro() };
        let err = wide.check().expect_err("too many values");
        assert!(err.contains("too large to run"), "{err}");
        let err = Architecture { channels: vec![16, 32, 64, 1 << 40], ..Architecture::gyro() }.check().expect_err("channels");
        assert!(err.contains("channels in a layer"), "{err}");
    }
}
