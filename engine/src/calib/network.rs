//! The calibrators' network (METHOD.md §5): a 1-D dilated causal convolutional network over a
//! window of past IMU samples, with the sensor-specific output of DIG (gyroscope) or of Liu et
//! al. (accelerometer).

use serde::{Deserialize, Serialize};
use tch::nn::{self, ModuleT};
use tch::{Kind, Tensor};

use crate::signals::Sensor;

/// Input channels of both networks, in this order: specific force `ã` (m/s²), then angular rate
/// `ω` (rad/s). The accelerometer network reads the calibrated angular rate where a gyroscope
/// calibrator exists (as Liu et al. do), the raw one otherwise.
pub const INPUT_CHANNELS: i64 = 6;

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

    /// Past samples each output sees besides its own: `Σ (kernel − 1)·dilation` (510 by default).
    pub fn receptive_field(&self) -> i64 {
        self.dilations.iter().map(|d| (self.kernel - 1) * d).sum()
    }

    /// Why the architecture cannot be built, if so.
    pub fn check(&self) -> std::result::Result<(), String> {
        if self.channels.is_empty() || self.channels.len() != self.dilations.len() {
            return Err(format!("{} channel counts for {} dilations", self.channels.len(), self.dilations.len()));
        }
        if self.kernel < 1 || self.channels.iter().chain(&self.dilations).any(|&c| c < 1) {
            return Err("kernel, channels and dilations must be positive".into());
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

/// A calibrator network with its parameters in a [`nn::VarStore`].
///
/// Variables (the names in the weights file): `input_mean`, `input_std` (6 each, fixed at
/// training from the training set), `conv{i}.weight|bias`, `bn{i}.weight|bias|running_mean|
/// running_var` for each dilated block, `head.weight|bias` (the 1×1
/// convolution to 3 channels), `output_scale` (`σ`, fixed) and `matrix` (`C̃` or `Ĉ`, learned).
#[derive(Debug)]
pub struct CalibNet {
    architecture: Architecture,
    convs: Vec<nn::Conv1D>,
    norms: Vec<nn::BatchNorm>,
    head: nn::Conv1D,
    input_mean: Tensor,
    input_std: Tensor,
    output_scale: Tensor,
    matrix: Tensor,
}

impl CalibNet {
    /// Creates the variables of `architecture` under `path`, freshly initialised (convolutions
    /// as libtorch's default, `C̃ = 0.05·randn` for the gyroscope, `Ĉ = I` for the accelerometer).
    pub fn new(path: &nn::Path, architecture: &Architecture) -> CalibNet {
        let mut convs = Vec::new();
        let mut norms = Vec::new();
        let mut c_in = INPUT_CHANNELS;
        for (i, (&c_out, &dilation)) in architecture.channels.iter().zip(&architecture.dilations).enumerate() {
            let config = nn::ConvConfig { dilation, ..Default::default() };
            convs.push(nn::conv1d(path / format!("conv{i}"), c_in, c_out, architecture.kernel, config));
            let bn = nn::BatchNormConfig { momentum: architecture.batch_norm_momentum, ..Default::default() };
            norms.push(nn::batch_norm1d(path / format!("bn{i}"), c_out, bn));
            c_in = c_out;
        }
        let head = nn::conv1d(path / "head", c_in, 3, 1, Default::default());
        let input_mean = path.zeros_no_train("input_mean", &[INPUT_CHANNELS]);
        let input_std = path.ones_no_train("input_std", &[INPUT_CHANNELS]);
        let mut output_scale = path.zeros_no_train("output_scale", &[3]);
        let scale = Tensor::from_slice(&architecture.output_scale.map(|s| s as f32)).to_device(path.device());
        tch::no_grad(|| output_scale.copy_(&scale));
        let init = match architecture.sensor {
            Sensor::Gyro => Tensor::randn([3, 3], (Kind::Float, path.device())) * architecture.matrix_init_std,
            Sensor::Acc => Tensor::eye(3, (Kind::Float, path.device())),
        };
        let matrix = path.var_copy("matrix", &init);
        CalibNet { architecture: architecture.clone(), convs, norms, head, input_mean, input_std, output_scale, matrix }
    }

    /// The architecture it was built with.
    pub fn architecture(&self) -> &Architecture {
        &self.architecture
    }

    /// Sets the input normalisation (training-set mean and standard deviation per channel).
    pub fn set_normalisation(&mut self, mean: &[f64; 6], std: &[f64; 6]) {
        tch::no_grad(|| {
            self.input_mean.copy_(&Tensor::from_slice(&mean.map(|x| x as f32)).to_device(self.input_mean.device()));
            self.input_std.copy_(&Tensor::from_slice(&std.map(|x| x as f32)).to_device(self.input_std.device()));
        });
    }

    /// The learned 3×3 matrix: `C̃` (gyroscope, `ω̂ = (I + C̃) ω̃ + …`) or `Ĉ` (accelerometer).
    pub fn matrix(&self) -> &Tensor {
        &self.matrix
    }

    /// Calibrated signal for every sample of `x` (`[batch, n, 6]`, float, raw units), with the
    /// causal replication padding of the receptive field: `[batch, n, 3]`.
    pub fn forward_t(&self, x: &Tensor, train: bool) -> Tensor {
        self.forward_with_context(x, 0, train)
    }

    /// As [`CalibNet::forward_t`], but the first `context` samples of `x` are history only: the
    /// output covers the `n − context` samples after them.
    pub fn forward_with_context(&self, x: &Tensor, context: i64, train: bool) -> Tensor {
        let rf = self.architecture.receptive_field();
        let normalised = ((x - &self.input_mean) / &self.input_std).transpose(1, 2);
        let pad = (rf - context).max(0);
        let mut h = if pad > 0 { normalised.replication_pad1d([pad, 0]) } else { normalised };
        for (conv, norm) in self.convs.iter().zip(&self.norms) {
            h = norm.forward_t(&h.apply(conv), train).gelu("none").dropout(self.architecture.dropout, train);
        }
        let mut y = h.apply(&self.head).transpose(1, 2);
        let mut x = x.shallow_clone();
        // Without context no size enters the graph, so that a traced module takes any length.
        if context > 0 {
            let n = x.size()[1];
            y = y.narrow(1, y.size()[1] - (n - context), n - context);
            x = x.narrow(1, context, n - context);
        }
        match self.architecture.sensor {
            // ω̂ = (I + C̃) ω̃ + diag(σ) y, with row vectors: ω̃ (I + C̃)ᵀ.
            Sensor::Gyro => {
                let w = x.narrow(2, 3, 3);
                let gain = Tensor::eye(3, (Kind::Float, w.device())) + &self.matrix;
                w.matmul(&gain.transpose(0, 1)) + y * &self.output_scale
            }
            // â = Ĉ (ã − ε̂), ε̂ = diag(σ) y.
            Sensor::Acc => {
                let a = x.narrow(2, 0, 3);
                (a - y * &self.output_scale).matmul(&self.matrix.transpose(0, 1))
            }
        }
    }
}
