//! The calibrators' network in libtorch, for training: the same variables and forward pass as
//! the engine's pure-Rust [`Net`](driftlab_engine::calib::Net), which the parity test checks.

use driftlab_engine::calib::network::INPUT_CHANNELS;
use driftlab_engine::calib::Architecture;
use driftlab_engine::Sensor;
use tch::nn::{self, ModuleT};
use tch::{Kind, Tensor};

const CHANNELS: i64 = INPUT_CHANNELS as i64;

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
        let mut c_in = CHANNELS;
        for (i, (&c_out, &dilation)) in architecture.channels.iter().zip(&architecture.dilations).enumerate() {
            let config = nn::ConvConfig { dilation, ..Default::default() };
            convs.push(nn::conv1d(path / format!("conv{i}"), c_in, c_out, architecture.kernel, config));
            let bn = nn::BatchNormConfig { momentum: architecture.batch_norm_momentum, ..Default::default() };
            norms.push(nn::batch_norm1d(path / format!("bn{i}"), c_out, bn));
            c_in = c_out;
        }
        let head = nn::conv1d(path / "head", c_in, 3, 1, Default::default());
        let input_mean = path.zeros_no_train("input_mean", &[CHANNELS]);
        let input_std = path.ones_no_train("input_std", &[CHANNELS]);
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

    /// Starts from a static calibration `x̂ = A x̃ + b`: the matrix from `A` (`C̃ = A − I`, or
    /// `Ĉ = A`) and the head's bias so that `σ y = b` (gyroscope) or `σ y = −A⁻¹ b`
    /// (accelerometer, whose `ε̂` is subtracted before `Ĉ`), the head's weights zero: the network
    /// outputs the static fit until it learns what the fit leaves.
    pub fn init_from_static(&mut self, a: &[[f64; 3]; 3], b: &[f64; 3]) -> std::result::Result<(), String> {
        let m = nalgebra::Matrix3::from_fn(|i, j| a[i][j]);
        let b = nalgebra::Vector3::from(*b);
        let (matrix, offset) = match self.architecture.sensor {
            Sensor::Gyro => (m - nalgebra::Matrix3::identity(), b),
            Sensor::Acc => (m, -(m.try_inverse().ok_or("the static fit's matrix is singular")? * b)),
        };
        let scale = self.architecture.output_scale;
        let flat: Vec<f32> = (0..3).flat_map(|i| (0..3).map(move |j| matrix[(i, j)] as f32)).collect();
        let head_bias: Vec<f32> = (0..3).map(|k| (offset[k] / scale[k]) as f32).collect();
        let device = self.matrix.device();
        tch::no_grad(|| {
            self.matrix.copy_(&Tensor::from_slice(&flat).reshape([3, 3]).to_device(device));
            let _ = self.head.ws.zero_();
            if let Some(bs) = self.head.bs.as_mut() {
                bs.copy_(&Tensor::from_slice(&head_bias).to_device(device));
            }
        });
        Ok(())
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
