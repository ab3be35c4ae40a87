//! Training a calibrator (METHOD.md §5): Adam (lr 0.01, weight decay 0.1) with cosine annealing
//! and warm restarts, one step per epoch on a batch of one random window per training span,
//! Gaussian noise and a random constant bias added to the inputs, the best checkpoint (lowest
//! validation loss) written atomically whenever it improves.

use std::path::Path;
use std::time::Instant;

use driftlab_engine::calib::split::{data_span, split, Span};
use driftlab_engine::calib::static_fit::{self, StaticKind};
use driftlab_engine::calib::weights::{save_meta, GyroInput, ModelMeta, FORMAT, VERSION};
use driftlab_engine::calib::NetInit;
use driftlab_engine::calib::{imu_rows, Architecture, EpochReport, SensorCalibrator, TrainConfig, TrainObserver};
use driftlab_engine::{Error, Prepared, Result, Sensor, Sequence, Variant};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tch::nn::{self, OptimizerConfig, VarStore};
use tch::{Device, Kind, Tensor};

use crate::losses::{gyro_loss, mean_variance_loss};
use crate::net::CalibNet;
use crate::weights::save_weights;
use crate::{rows_tensor, torch_err};

/// One prepared sequence as tensors on the training device.
struct SeqTensors {
    /// `[n, 6]` f32: `ã`, then `ω` (raw, or calibrated for the accelerometer network).
    inputs: Tensor,
    /// `[n − 1]` f64.
    dt_s: Tensor,
    /// `[n, 3, 3]` f64: ground-truth world_from_imu.
    rotations: Tensor,
    /// `[n − 1, 3]` f32: PGT acceleration.
    pgt_acc: Tensor,
}

fn rotations_tensor(p: &Prepared) -> Result<Tensor> {
    let flat: Vec<f64> =
        p.truth()?.world_from_imu.iter().flat_map(|r| r.matrix().transpose().iter().copied().collect::<Vec<_>>()).collect();
    Ok(Tensor::from_slice(&flat).reshape([p.aligned.len() as i64, 3, 3]))
}

fn vec3_tensor(values: &[driftlab_engine::Vec3]) -> Tensor {
    let flat: Vec<f32> = values.iter().flat_map(|v| [v.x as f32, v.y as f32, v.z as f32]).collect();
    Tensor::from_slice(&flat).reshape([values.len() as i64, 3])
}

fn seq_tensors(p: &Prepared, gyro: Option<&SensorCalibrator>, device: Device) -> Result<SeqTensors> {
    let rows = imu_rows(&p.aligned.acc_raw, &p.aligned.gyro_raw);
    let mut inputs = rows_tensor(&rows).squeeze_dim(0);
    if let Some(g) = gyro {
        // The angular rate the accelerometer network will read at inference: the engine's.
        let w_hat: Vec<f32> = g.run(&rows)?.into_iter().flatten().collect();
        let w_hat = Tensor::from_slice(&w_hat).reshape([rows.len() as i64, 3]);
        inputs = Tensor::cat(&[inputs.narrow(1, 0, 3), w_hat], 1);
    }
    Ok(SeqTensors {
        inputs: inputs.to_device(device),
        dt_s: Tensor::from_slice(&p.aligned.dt_s).to_device(device),
        rotations: rotations_tensor(p)?.to_device(device),
        pgt_acc: vec3_tensor(p.pgt(Sensor::Acc)?).to_device(device),
    })
}

/// The largest correction in the training data ([`ModelMeta::max_correction`]): `max |PGT −
/// RAW|` over the training spans' intervals and the three axes.
fn largest_correction(prepared: &[Prepared], spans: &[Span], sensor: Sensor) -> Option<f64> {
    let mut largest: Option<f64> = None;
    for span in spans {
        let p = &prepared[span.seq];
        let (Some(raw), Some(pgt)) = (p.signal(sensor, Variant::Raw), p.signal(sensor, Variant::Pgt)) else { continue };
        let end = span.range.end.min(raw.len()).min(pgt.len());
        for k in span.range.start.min(end)..end {
            let d = (pgt[k] - raw[k]).amax();
            largest = Some(largest.map_or(d, |l| l.max(d)));
        }
    }
    largest.filter(|l| l.is_finite())
}

/// Training-set mean and standard deviation of each input channel.
fn normalisation(data: &[SeqTensors], spans: &[Span]) -> ([f64; 6], [f64; 6]) {
    let parts: Vec<Tensor> =
        spans.iter().map(|s| data[s.seq].inputs.narrow(0, s.range.start as i64, s.range.len() as i64).to_kind(Kind::Double)).collect();
    let all = Tensor::cat(&parts, 0);
    let mean = all.mean_dim(0, false, Kind::Double);
    let std = all.std_dim(0, false, false);
    let mut m = [0.0; 6];
    let mut s = [1.0; 6];
    for c in 0..6 {
        m[c] = mean.double_value(&[c as i64]);
        // A channel that barely moves (a hovering synthetic flight) must not blow up.
        s[c] = std.double_value(&[c as i64]).max(1e-3);
    }
    (m, s)
}

/// The loss of the network's output on windows starting at `starts` of `spans`, `len` intervals each.
fn window_loss(
    sensor: Sensor,
    config: &TrainConfig,
    out: &Tensor,
    data: &[SeqTensors],
    spans: &[&Span],
    starts: &[usize],
    len: usize,
) -> Tensor {
    match sensor {
        Sensor::Gyro => {
            let inc = config.gyro_loss.increment as usize;
            let mut dts = Vec::new();
            let mut truths = Vec::new();
            for (span, &s) in spans.iter().zip(starts) {
                let d = &data[span.seq];
                dts.push(d.dt_s.narrow(0, s as i64, len as i64));
                let idx: Vec<i64> = (0..=len / inc).map(|j| (s + j * inc) as i64).collect();
                let r = d.rotations.index_select(0, &Tensor::from_slice(&idx).to_device(d.rotations.device()));
                let m = r.size()[0];
                truths.push(r.narrow(0, 0, m - 1).transpose(-2, -1).matmul(&r.narrow(0, 1, m - 1)));
            }
            gyro_loss(&config.gyro_loss, out, &Tensor::stack(&dts, 0), &Tensor::stack(&truths, 0))
        }
        Sensor::Acc => {
            let targets: Vec<Tensor> =
                spans.iter().zip(starts).map(|(span, &s)| data[span.seq].pgt_acc.narrow(0, s as i64, len as i64)).collect();
            mean_variance_loss(&config.acc_loss, out, &Tensor::stack(&targets, 0))
        }
    }
}

/// Inputs of windows: `rf` samples of history before each start (replicating the first sample
/// of the sequence where there is less), then `len` samples.
fn window_inputs(data: &[SeqTensors], spans: &[&Span], starts: &[usize], len: usize, rf: usize) -> Tensor {
    let parts: Vec<Tensor> = spans
        .iter()
        .zip(starts)
        .map(|(span, &s)| {
            let d = &data[span.seq];
            let idx: Vec<i64> = (0..len + rf).map(|i| (s + i) as i64 - rf as i64).map(|i| i.max(0)).collect();
            d.inputs.index_select(0, &Tensor::from_slice(&idx).to_device(d.inputs.device()))
        })
        .collect();
    Tensor::stack(&parts, 0)
}

/// The loss per term as reported: DIG's loss as is (a mean), the mean–variance loss per segment.
fn per_term(sensor: Sensor, config: &TrainConfig, loss: f64, windows: usize, len: usize) -> f64 {
    match sensor {
        Sensor::Gyro => loss,
        Sensor::Acc => loss / (windows * (len / config.acc_loss.segment.max(1) as usize)).max(1) as f64,
    }
}

/// Mean loss over whole validation spans, the network in evaluation mode.
fn validation_loss(sensor: Sensor, config: &TrainConfig, net: &CalibNet, data: &[SeqTensors], spans: &[Span], rf: usize) -> Option<f64> {
    let granule = config.granule(sensor);
    let mut total = 0.0;
    let mut count = 0;
    for span in spans {
        let len = span.intervals() / granule * granule;
        if len == 0 {
            continue;
        }
        let s = span.range.start;
        let loss = tch::no_grad(|| {
            let x = window_inputs(data, &[span], &[s], len, rf);
            let out = net.forward_with_context(&x, rf as i64, false);
            window_loss(sensor, config, &out, data, &[span], &[s], len).double_value(&[])
        });
        total += per_term(sensor, config, loss, 1, len);
        count += 1;
    }
    (count > 0).then(|| total / count as f64)
}

/// Trains the calibrator of `sensor` on `train` (validating on `validation`, or on what follows
/// the first [`TrainConfig::train_span_s`] of each training sequence when that is empty) and
/// writes the best checkpoint to `out_dir` (`weights.safetensors`, `model.json`) whenever it
/// improves. The accelerometer network reads the angular rate `gyro` calibrates, if given.
/// Uses CUDA where libtorch sees a device, the CPU otherwise; libtorch's thread count is the
/// caller's to set ([`crate::set_threads`]). The same seed and thread count give the same
/// weights on the CPU.
#[allow(clippy::too_many_arguments, reason = "each is one of the paper's inputs to training")]
pub fn train(
    sensor: Sensor,
    architecture: &Architecture,
    train: &[Sequence],
    validation: &[Sequence],
    gyro: Option<&SensorCalibrator>,
    config: &TrainConfig,
    out_dir: &Path,
    observer: &dyn TrainObserver,
) -> Result<ModelMeta> {
    // libtorch's random generator (initialisation, dropout, augmentation) is process-wide: one
    // training at a time keeps a seed's result independent of other work in the process.
    static TRAINING: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _one_at_a_time = TRAINING.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    let started = Instant::now();
    if train.is_empty() {
        return Err(Error::file(out_dir.display(), "no training sequence"));
    }
    // Validation on training data would pick the checkpoint that fits them best, and call it held out.
    if let Some(both) = train.iter().find(|t| validation.iter().any(|v| v.name == t.name)) {
        return Err(Error::file(
            out_dir.display(),
            format!("{} is named for both training and validation: validation must be data the network does not train on", both.name),
        ));
    }
    if architecture.sensor != sensor {
        return Err(Error::file(
            out_dir.display(),
            format!("a {} architecture cannot train the {} calibrator", architecture.sensor.key(), sensor.key()),
        ));
    }
    architecture.check().map_err(|why| Error::file(out_dir.display(), format!("architecture: {why}")))?;
    let gyro = if sensor == Sensor::Acc { gyro } else { None };
    let sequences: Vec<&Sequence> = train.iter().chain(validation).collect();
    let prepared = sequences.iter().map(|s| Prepared::with_truth(s)).collect::<Result<Vec<_>>>()?;
    let device = Device::cuda_if_available();
    let data = prepared.iter().map(|p| seq_tensors(p, gyro, device)).collect::<Result<Vec<_>>>()?;
    let (train_spans, val_spans) = split(&prepared, train.len(), config.train_span_s);

    let granule = config.granule(sensor);
    let shortest = train_spans.iter().map(Span::intervals).min().unwrap_or(0);
    let len = config.window.min(shortest) / granule * granule;
    if len == 0 {
        return Err(Error::file(
            &sequences[0].source,
            format!("training spans too short: {shortest} intervals, a window needs at least {granule}"),
        ));
    }
    let rf = architecture.receptive_field() as usize;

    tch::manual_seed(config.seed as i64);
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let vs = VarStore::new(device);
    let mut net = CalibNet::new(&vs.root(), architecture);
    let (mean, std) = normalisation(&data, &train_spans);
    net.set_normalisation(&mean, &std);
    if config.init != NetInit::Identity {
        let kind = if config.init == NetInit::Bias { StaticKind::Bias } else { StaticKind::Affine };
        let fit = static_fit::fit(kind, &static_fit::span_data(&prepared, &train_spans, sensor))
            .map_err(|why| Error::file(out_dir.display(), format!("starting from the {} fit: {why}", kind.key())))?;
        let (a, b, _) = fit;
        net.init_from_static(&std::array::from_fn(|i| std::array::from_fn(|j| a[(i, j)])), &b.into())
            .map_err(|why| Error::file(out_dir.display(), why))?;
    }
    let mut opt = nn::Adam { wd: config.weight_decay, ..Default::default() }.build(&vs, config.learning_rate).map_err(torch_err)?;

    let noise = Tensor::from_slice(&[
        config.acc_noise_std,
        config.acc_noise_std,
        config.acc_noise_std,
        config.gyro_noise_std,
        config.gyro_noise_std,
        config.gyro_noise_std,
    ])
    .to_kind(Kind::Float)
    .to_device(device);
    let bias = Tensor::from_slice(&[
        config.acc_bias_std,
        config.acc_bias_std,
        config.acc_bias_std,
        config.gyro_bias_std,
        config.gyro_bias_std,
        config.gyro_bias_std,
    ])
    .to_kind(Kind::Float)
    .to_device(device);

    let mut meta = ModelMeta {
        format: FORMAT.to_string(),
        version: VERSION,
        architecture: architecture.clone(),
        training: TrainConfig { window: len, ..config.clone() },
        input_mean: mean,
        input_std: std,
        gyro_input: match gyro {
            Some(g) => GyroInput::Calibrated { weights_sha256: g.weights_sha256().to_string() },
            None => GyroInput::Raw,
        },
        train: train_spans.iter().map(|s| data_span(sequences[s.seq], &prepared[s.seq], &s.range)).collect(),
        validation: val_spans.iter().map(|s| data_span(sequences[s.seq], &prepared[s.seq], &s.range)).collect(),
        epochs: 0,
        best_epoch: 0,
        final_train_loss: f64::NAN,
        final_validation_loss: None,
        best_loss: f64::INFINITY,
        cancelled: false,
        training_time_s: 0.0,
        weights_sha256: String::new(),
        max_correction: largest_correction(&prepared, &train_spans, sensor),
    };
    drop(prepared);

    let span_refs: Vec<&Span> = train_spans.iter().collect();
    let every = config.validate_every.max(1);
    for epoch in 0..config.epochs {
        let lr = config.learning_rate_at(epoch);
        opt.set_lr(lr);
        let starts: Vec<usize> = train_spans.iter().map(|s| rng.random_range(s.range.start..=s.range.end - 1 - len)).collect();
        let x = window_inputs(&data, &span_refs, &starts, len, rf);
        let b = x.size()[0];
        let x = &x + Tensor::randn(x.size(), (Kind::Float, device)) * &noise + Tensor::randn([b, 1, 6], (Kind::Float, device)) * &bias;
        let out = net.forward_with_context(&x, rf as i64, true);
        let loss = window_loss(sensor, config, &out, &data, &span_refs, &starts, len);
        opt.backward_step(&loss);
        let train_loss = per_term(sensor, config, loss.double_value(&[]), starts.len(), len);
        if !train_loss.is_finite() {
            return Err(Error::Torch(format!("training diverged at epoch {}: loss {train_loss}", epoch + 1)));
        }
        meta.epochs = epoch + 1;
        meta.final_train_loss = train_loss;
        // Read once: a cancel that arrived after this epoch's validation was skipped would end
        // training with weights that were never scored (a `best_loss` of ∞, written as null).
        let cancelled = observer.cancelled();
        let last = epoch + 1 == config.epochs || cancelled;
        let mut validation = None;
        if (epoch + 1) % every == 0 || last {
            validation = validation_loss(sensor, config, &net, &data, &val_spans, rf);
            meta.final_validation_loss = validation;
            // Without validation data the latest weights are the ones kept.
            let score = validation.unwrap_or(train_loss);
            if validation.is_none() || score < meta.best_loss {
                meta.best_loss = score;
                meta.best_epoch = epoch + 1;
                meta.training_time_s = started.elapsed().as_secs_f64();
                meta.weights_sha256 = save_weights(&vs, out_dir)?;
                save_meta(&meta, out_dir)?;
            }
        }
        observer.epoch(&EpochReport {
            epoch: epoch + 1,
            epochs: config.epochs,
            learning_rate: lr,
            train_loss,
            validation_loss: validation,
            best_loss: meta.best_loss,
            best_epoch: meta.best_epoch,
            elapsed_s: started.elapsed().as_secs_f64(),
        });
        if cancelled {
            meta.cancelled = epoch + 1 < config.epochs;
            break;
        }
    }
    meta.training_time_s = started.elapsed().as_secs_f64();
    if meta.weights_sha256.is_empty() {
        meta.weights_sha256 = save_weights(&vs, out_dir)?;
        meta.best_epoch = meta.epochs;
    }
    save_meta(&meta, out_dir)?;
    Ok(meta)
}

#[cfg(test)]
mod tests {
    use super::*;
    use driftlab_engine::dataset::synthetic::{generate, SyntheticConfig};
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// Says "cancelled" from the moment epoch `after` has been reported: between that epoch's
    /// (skipped) validation and the end of the epoch, as a click can land.
    struct CancelDuringReport {
        reported: AtomicUsize,
        after: usize,
    }

    impl TrainObserver for CancelDuringReport {
        fn epoch(&self, _: &EpochReport) {
            self.reported.fetch_add(1, Ordering::SeqCst);
        }
        fn cancelled(&self) -> bool {
            self.reported.load(Ordering::SeqCst) >= self.after
        }
    }

    #[test]
    fn a_cancel_between_validations_keeps_weights_with_a_loss() {
        let flight = generate(&SyntheticConfig { duration_s: 20.0, ..SyntheticConfig::adis16448(1) });
        let dir = tempfile::tempdir().expect("temp dir");
        // No validation data, and a validation every 10 epochs: the cancel comes at the third.
        let config = TrainConfig { epochs: 50, window: 2000, validate_every: 10, train_span_s: 90.0, ..TrainConfig::default() };
        let cancel = CancelDuringReport { reported: AtomicUsize::new(0), after: 3 };
        let meta = train(Sensor::Gyro, &Architecture::gyro(), &[flight], &[], None, &config, dir.path(), &cancel).expect("trains");
        assert!(meta.cancelled && meta.epochs < 10, "stopped at the cancel: {} epochs", meta.epochs);
        assert!(meta.best_loss.is_finite(), "the kept weights have a loss: {}", meta.best_loss);
        assert_eq!(meta.best_epoch, meta.epochs);
        // What was written loads: a loss of ∞ was written as null, which model.json refuses.
        SensorCalibrator::load(dir.path(), Sensor::Gyro).expect("the folder loads");
    }
}
