//! Inference: the NN variant of a whole sequence from a calibrator folder's two sensors (in pure
//! Rust from driftlab's own weights, or through the `driftlab-torch` helper for a TorchScript
//! module or `--engine torch`), the bundled sets, and a calibration a block per step.

use std::path::Path;

use super::network::BLOCK;
use super::sensor::{declared_kind, mean_rows, Engine, SensorCalibrator};
use super::weights::{GyroInput, META_FILE, TORCHSCRIPT_FILE, WEIGHTS_FILE};
use crate::dataset::Vec3;
use crate::error::{Error, Result};
use crate::signals::{Prepared, Sensor};

/// The rows both networks read, f32 as they were trained: specific force `ã`, then angular rate `ω`.
pub fn imu_rows(acc: &[Vec3], gyro: &[Vec3]) -> Vec<[f32; 6]> {
    acc.iter().zip(gyro).map(|(a, w)| [a.x, a.y, a.z, w.x, w.y, w.z].map(|x| x as f32)).collect()
}

/// Calibrated angular rate and specific force, each where its calibrator exists.
pub type Calibrated = (Option<Vec<Vec3>>, Option<Vec<Vec3>>);

/// The calibrators of a calibrator folder: `DIR/gyro/` and/or `DIR/acc/`.
#[derive(Debug, Default)]
pub struct Calibrators {
    /// The gyroscope calibrator (DIG), if any.
    pub gyro: Option<SensorCalibrator>,
    /// The accelerometer calibrator (Liu et al.), if any.
    pub acc: Option<SensorCalibrator>,
}

/// The calibrators of `$dir` (under `assets/calib/` as `$sub`): their `model.json` built into
/// the binary, and their weights too, except in the browser's build, which gets them from the
/// page ([`provide_bundled_weights`]): 1.2 MB that would not compress, a quarter of its download.
#[cfg(any(driftlab_pretrained, driftlab_pretrained_synthetic))]
macro_rules! bundled {
    ($dir:literal, $sub:literal, $set:expr) => {{
        macro_rules! asset {
            ($f:literal) => {
                include_bytes!(concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/calib/", $sub, $f))
            };
        }
        #[cfg(not(target_arch = "wasm32"))]
        let [gyro_weights, acc_weights]: [&[u8]; 2] = [asset!("gyro/weights.safetensors"), asset!("acc/weights.safetensors")];
        #[cfg(target_arch = "wasm32")]
        let [gyro_weights, acc_weights]: [&[u8]; 2] = {
            let Some([gyro, acc]) = FETCHED_WEIGHTS.get().map(|all| &all[$set as usize]) else {
                return Err(Error::file($dir, "the page has not given this build its weights (fetched beside the app)"));
            };
            [gyro.as_slice(), acc.as_slice()]
        };
        let gyro = SensorCalibrator::from_bytes(concat!($dir, "/gyro"), asset!("gyro/model.json"), gyro_weights)?;
        let acc = SensorCalibrator::from_bytes(concat!($dir, "/acc"), asset!("acc/model.json"), acc_weights)?;
        let calibrators = Calibrators { gyro: Some(gyro), acc: Some(acc) };
        calibrators.check()?;
        Ok(calibrators)
    }};
}

/// The bundled sets' weights as the page fetched them, by [`crate::provenance::BundledSet`], each `[gyro, acc]`.
#[cfg(target_arch = "wasm32")]
static FETCHED_WEIGHTS: std::sync::OnceLock<[[Vec<u8>; 2]; 2]> = std::sync::OnceLock::new();

/// Where each bundled set's weights are, relative to the page: `[[gyro, acc]; 2]` by
/// [`crate::provenance::BundledSet`] (`web/build.sh` copies them there).
pub const BUNDLED_WEIGHTS_URLS: [[&str; 2]; 2] = [
    ["calib/gyro/weights.safetensors", "calib/acc/weights.safetensors"],
    ["calib/synthetic/gyro/weights.safetensors", "calib/synthetic/acc/weights.safetensors"],
];

/// Gives the browser's build the bundled sets' weights (as [`BUNDLED_WEIGHTS_URLS`] lists them),
/// before anything asks for the sets; the first call counts. Each is checked against the checksum
/// its built-in `model.json` names when the set loads.
#[cfg(target_arch = "wasm32")]
pub fn provide_bundled_weights(weights: [[Vec<u8>; 2]; 2]) {
    FETCHED_WEIGHTS.set(weights).ok();
}

impl Calibrators {
    /// Loads `dir/gyro/` and `dir/acc/` (either may be absent, not both), checking that an
    /// accelerometer network trained on calibrated angular rate finds the gyroscope network it
    /// was trained with.
    pub fn load(dir: &Path) -> Result<Calibrators> {
        Calibrators::load_with(dir, Engine::Rust)
    }

    /// As [`Calibrators::load`], driftlab's own networks run by `engine`.
    pub fn load_with(dir: &Path, engine: Engine) -> Result<Calibrators> {
        let sub = |sensor: Sensor| -> Result<Option<SensorCalibrator>> {
            let d = dir.join(sensor.key());
            if d.is_dir() {
                SensorCalibrator::load_with(&d, sensor, engine).map(Some)
            } else {
                Ok(None)
            }
        };
        let calibrators = Calibrators { gyro: sub(Sensor::Gyro)?, acc: sub(Sensor::Acc)? };
        if calibrators.gyro.is_none() && calibrators.acc.is_none() {
            return Err(Error::file(dir.display(), "holds neither gyro/ nor acc/: not a calibrator folder"));
        }
        calibrators.check()?;
        Ok(calibrators)
    }

    /// The calibrators of a model folder given as files (a browser's picked folder, a zip's
    /// entries): `(path, bytes)` with paths ending in `gyro/model.json`, `acc/weights.safetensors`
    /// and so on. Loose `model.json` and `weights.safetensors` files with no folder are paired
    /// by the checksum the metadata names, and their sensor is the one the metadata says.
    pub fn from_files(name: &str, files: &[(String, Vec<u8>)]) -> Result<Calibrators> {
        let is = |path: &str, file: &str| path == file || path.ends_with(&format!("/{file}"));
        let metas: Vec<&(String, Vec<u8>)> = files.iter().filter(|(p, _)| is(p, META_FILE)).collect();
        let weights: Vec<&(String, Vec<u8>)> = files.iter().filter(|(p, _)| is(p, WEIGHTS_FILE)).collect();
        if metas.is_empty() {
            let pt = files.iter().any(|(p, _)| is(p, TORCHSCRIPT_FILE));
            return Err(Error::file(
                name,
                if pt {
                    format!("{TORCHSCRIPT_FILE} is a TorchScript module, which needs libtorch: open it in the desktop app")
                } else {
                    format!("no {META_FILE}: not a calibrator folder (it holds gyro/ and acc/ with {META_FILE} and {WEIGHTS_FILE})")
                },
            ));
        }
        let mut calibrators = Calibrators::default();
        for (meta_path, meta_bytes) in metas {
            let folder = meta_path.strip_suffix(META_FILE).unwrap_or("");
            let source = format!("{name}/{}", folder.trim_end_matches('/'));
            let calibrator = if declared_kind(&format!("{name}/{meta_path}"), meta_bytes)?.is_some() {
                SensorCalibrator::from_static_bytes(source.trim_end_matches('/'), meta_bytes)?
            } else {
                SensorCalibrator::native_from_files(name, meta_path, meta_bytes, folder, &weights)?
            };
            let slot = match calibrator.sensor() {
                Sensor::Gyro => &mut calibrators.gyro,
                Sensor::Acc => &mut calibrators.acc,
            };
            if slot.is_some() {
                return Err(Error::file(name, format!("two {} calibrators", calibrator.sensor().key())));
            }
            *slot = Some(calibrator);
        }
        calibrators.check()?;
        Ok(calibrators)
    }
}

impl Calibrators {
    /// The pretrained calibrators of the project's `assets/calib/`, built into the binary: for
    /// EuRoC's ADIS16448 (see the README for what they were trained on and what that means for
    /// other data).
    pub fn pretrained() -> Result<Calibrators> {
        #[cfg(driftlab_pretrained)]
        {
            bundled!("assets/calib", "", crate::provenance::BundledSet::Euroc)
        }
        #[cfg(not(driftlab_pretrained))]
        Err(Error::file("assets/calib", "this build holds no pretrained calibrators (assets/calib/ was empty when it was compiled)"))
    }

    /// The pretrained calibrators of `assets/calib/synthetic/`, built into the binary: trained on
    /// synthetic flights (seeds other than the built-in five) of the simulated ADIS16448, whose
    /// frame and errors are not EuRoC's.
    pub fn pretrained_synthetic() -> Result<Calibrators> {
        #[cfg(driftlab_pretrained_synthetic)]
        {
            bundled!("assets/calib/synthetic", "synthetic/", crate::provenance::BundledSet::Synthetic)
        }
        #[cfg(not(driftlab_pretrained_synthetic))]
        Err(Error::file("assets/calib/synthetic", "this build holds no pretrained calibrators for the synthetic flights"))
    }

    /// Whether each accelerometer calibrator gets the angular rate it was trained on: the
    /// gyroscope member of the same seed where both are ensembles of as many seeds, else the
    /// gyroscope calibrator as a whole.
    fn check(&self) -> Result<()> {
        let Some(acc) = &self.acc else { return Ok(()) };
        let paired = self.paired();
        for (k, member) in acc.members().iter().enumerate() {
            let Some(GyroInput::Calibrated { weights_sha256 }) = member.gyro_input() else { continue };
            let gyro =
                match &self.gyro {
                    None if weights_sha256.is_empty() => continue,
                    None => return Err(Error::file(
                        member.source().display(),
                        "the accelerometer network was trained on calibrated angular rate but there is no gyroscope calibrator beside it",
                    )),
                    Some(g) if paired => &g.members()[k],
                    Some(g) => g,
                };
            // A TorchScript module records no checksum: it reads whatever gyroscope is beside it.
            if !weights_sha256.is_empty() && gyro.weights_sha256() != weights_sha256 {
                return Err(Error::file(
                    member.source().display(),
                    format!(
                        "trained with the gyroscope weights {weights_sha256}, but {} holds {}",
                        gyro.source().display(),
                        gyro.weights_sha256()
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Whether gyroscope and accelerometer are ensembles of as many seeds, member k reading member k.
    fn paired(&self) -> bool {
        match (&self.gyro, &self.acc) {
            (Some(g), Some(a)) => g.members().len() > 1 && g.members().len() == a.members().len(),
            _ => false,
        }
    }

    /// Calibrated angular rate and specific force of whole recordings (`n` samples each; the
    /// networks are causal, so sample k depends on samples ≤ k only).
    pub fn calibrate(&self, gyro_raw: &[Vec3], acc_raw: &[Vec3]) -> Result<Calibrated> {
        Ok(self.calibrate_seeds(gyro_raw, acc_raw)?.mean)
    }

    /// As [`Calibrators::calibrate`], with each seed's output beside the ensemble's mean.
    pub fn calibrate_seeds(&self, gyro_raw: &[Vec3], acc_raw: &[Vec3]) -> Result<Seeded> {
        let mut calibration = Calibration::new(self, gyro_raw, acc_raw)?;
        while !calibration.step(self, usize::MAX)? {}
        Ok(calibration.finish_seeds())
    }

    /// Fills the NN variants of `prepared` (one value per interval, as RAW) with the
    /// calibrators' outputs over the whole sequence. Runs on the calling thread: call it off a
    /// UI thread, or step a [`Calibration`] instead.
    pub fn apply(&self, prepared: &mut Prepared) -> Result<()> {
        let calibrated = self.calibrate(&prepared.aligned.gyro_raw, &prepared.aligned.acc_raw)?;
        self.fill(prepared, calibrated)
    }

    /// Puts calibrated signals into `prepared`'s NN variants, with the networks' provenance.
    pub fn fill(&self, prepared: &mut Prepared, (gyro, acc): Calibrated) -> Result<()> {
        let m = prepared.aligned.len() - 1;
        for (calibrator, values) in [(&self.gyro, gyro), (&self.acc, acc)] {
            if let (Some(c), Some(mut v)) = (calibrator, values) {
                v.truncate(m);
                prepared.set_nn(c.sensor(), v)?;
                prepared.nn_networks.insert(c.sensor(), c.network());
            }
        }
        Ok(())
    }

    /// Runs these calibrators on `prepared` and keeps what they make under `name`, with each
    /// seed's output for an ensemble, for the side-by-side comparison
    /// ([`Prepared::calibrated`]); with `nn`, they also fill NN.
    pub fn apply_named(&self, name: &str, prepared: &mut Prepared, nn: bool) -> Result<()> {
        let seeded = self.calibrate_seeds(&prepared.aligned.gyro_raw, &prepared.aligned.acc_raw)?;
        let m = prepared.aligned.len() - 1;
        let cut = |(g, a): &Calibrated| -> Calibrated {
            let cut = |v: &Option<Vec<Vec3>>| v.as_ref().map(|v| v[..m.min(v.len())].to_vec());
            (cut(g), cut(a))
        };
        let present: Vec<&SensorCalibrator> = [&self.gyro, &self.acc].into_iter().flatten().collect();
        prepared.calibrated.push(crate::signals::CalibratedSignals {
            name: name.to_string(),
            nn,
            kinds: present.iter().map(|c| (c.sensor(), c.kind().key().to_string())).collect(),
            seeds: self.seeds(),
            networks: present.iter().map(|c| (c.sensor(), c.network())).collect(),
            signals: cut(&seeded.mean),
            per_seed: seeded.per_seed.iter().map(cut).collect(),
        });
        if nn {
            self.fill(prepared, seeded.mean)?;
        }
        Ok(())
    }

    /// The seeds of the ensemble (of the gyroscope's where both are), empty for one calibrator.
    pub fn seeds(&self) -> Vec<u64> {
        let of = |c: &Option<SensorCalibrator>| c.as_ref().filter(|c| c.members().len() > 1).map(SensorCalibrator::seeds);
        of(&self.gyro).or_else(|| of(&self.acc)).unwrap_or_default()
    }

    /// What the calibrators' plausibility checks warned of since last taken (see
    /// [`SensorCalibrator::take_warnings`]).
    pub fn take_warnings(&self) -> Vec<crate::error::Warning> {
        [&self.gyro, &self.acc].into_iter().flatten().flat_map(SensorCalibrator::take_warnings).collect()
    }
}

/// The calibrated signals of an ensemble's mean and of each of its seeds (`per_seed` is empty
/// for a single calibrator). Seed k pairs the gyroscope and accelerometer members k where both
/// are ensembles, else the one calibrator of the other sensor.
#[derive(Debug, Clone, Default)]
pub struct Seeded {
    /// The mean of the members' outputs: what fills NN.
    pub mean: Calibrated,
    /// Each seed's own output.
    pub per_seed: Vec<Calibrated>,
}

/// A calibration under way, a block of samples per step, so that a browser's single thread
/// keeps drawing and can cancel between steps. The gyroscope calibrators (every seed) run
/// first, as the accelerometer calibrators may read their output.
#[derive(Debug)]
pub struct Calibration {
    raw: Vec<[f32; 6]>,
    /// The rows the accelerometer member due reads: the raw ones with its angular rate.
    acc_inputs: Option<Vec<[f32; 6]>>,
    /// Outputs of each gyroscope member, then of each accelerometer member.
    gyro: Vec<Vec<[f32; 3]>>,
    acc: Vec<Vec<[f32; 3]>>,
    /// `(sensor, member)` in the order they run; `task` is the one due.
    tasks: Vec<(Sensor, usize)>,
    task: usize,
    /// Samples done of the task due.
    done: usize,
}

impl Calibration {
    /// Starts calibrating `n` samples with `calibrators` (the same must be passed to each step).
    pub fn new(calibrators: &Calibrators, gyro_raw: &[Vec3], acc_raw: &[Vec3]) -> Result<Calibration> {
        if gyro_raw.len() != acc_raw.len() {
            return Err(Error::Torch(format!("{} gyroscope and {} accelerometer samples", gyro_raw.len(), acc_raw.len())));
        }
        if gyro_raw.is_empty() {
            return Err(Error::Torch("no samples to calibrate".into()));
        }
        let count = |c: &Option<SensorCalibrator>| c.as_ref().map_or(0, |c| c.members().len());
        let (kg, ka) = (count(&calibrators.gyro), count(&calibrators.acc));
        let tasks = (0..kg).map(|k| (Sensor::Gyro, k)).chain((0..ka).map(|k| (Sensor::Acc, k))).collect();
        Ok(Calibration {
            raw: imu_rows(acc_raw, gyro_raw),
            acc_inputs: None,
            gyro: vec![Vec::new(); kg],
            acc: vec![Vec::new(); ka],
            tasks,
            task: 0,
            done: 0,
        })
    }

    /// Share of the work done, 0 to 1.
    pub fn fraction(&self) -> f64 {
        let n = self.raw.len() as f64;
        (self.task as f64 * n + self.done as f64) / (self.tasks.len().max(1) as f64 * n)
    }

    /// Runs about `samples` samples (at least one block) of the calibrator due; `true` when all
    /// is done. A calibrator that runs in the helper runs whole in one step.
    pub fn step(&mut self, calibrators: &Calibrators, samples: usize) -> Result<bool> {
        let Some(&(sensor, k)) = self.tasks.get(self.task) else { return Ok(true) };
        let parent = match sensor {
            Sensor::Gyro => calibrators.gyro.as_ref(),
            Sensor::Acc => calibrators.acc.as_ref(),
        };
        let Some(calibrator) = parent.and_then(|p| p.members().get(k)) else {
            return Err(Error::Torch("the calibrators changed during a calibration".into()));
        };
        if sensor == Sensor::Acc && self.acc_inputs.is_none() {
            self.acc_inputs = Some(self.acc_rows(calibrators, calibrator, k));
        }
        let inputs = match sensor {
            Sensor::Gyro => &self.raw,
            Sensor::Acc => self.acc_inputs.as_ref().unwrap_or(&self.raw),
        };
        let n = inputs.len();
        let end = n.min(self.done.saturating_add(samples.max(BLOCK)));
        let mut produced = Vec::new();
        if calibrator.engine() == Engine::Torch {
            produced = calibrator.run(inputs)?;
            self.done = n;
        } else {
            // Blocks are independent (each reads its own history): on all cores where there are several.
            let blocks: Vec<std::ops::Range<usize>> = (self.done..end).step_by(BLOCK).map(|s| s..(s + BLOCK).min(end)).collect();
            let outputs = crate::base::par::map(&blocks, |b| calibrator.run_range(inputs, b.clone()).unwrap_or_default());
            produced.extend(outputs.into_iter().flatten());
            self.done = end;
        }
        let out = match sensor {
            Sensor::Gyro => &mut self.gyro[k],
            Sensor::Acc => &mut self.acc[k],
        };
        out.extend(produced);
        if self.done < n {
            return Ok(false);
        }
        *out = calibrator.checked(std::mem::take(out), inputs)?;
        self.task += 1;
        self.done = 0;
        self.acc_inputs = None;
        Ok(self.task == self.tasks.len())
    }

    /// The rows accelerometer member `k` reads: the raw specific force with the angular rate it
    /// was trained on (the gyroscope member of its seed, the gyroscope ensemble's mean, or raw).
    fn acc_rows(&self, calibrators: &Calibrators, member: &SensorCalibrator, k: usize) -> Vec<[f32; 6]> {
        let reads_calibrated = matches!(member.gyro_input(), Some(GyroInput::Calibrated { .. }));
        let mut rows = self.raw.clone();
        if !reads_calibrated || self.gyro.is_empty() {
            return rows;
        }
        let mean;
        let rate: &[[f32; 3]] = if calibrators.paired() {
            &self.gyro[k]
        } else if self.gyro.len() == 1 {
            &self.gyro[0]
        } else {
            mean = mean_rows(&self.gyro);
            &mean
        };
        for (x, w) in rows.iter_mut().zip(rate) {
            x[3..].copy_from_slice(w);
        }
        rows
    }

    /// The calibrated signals (the mean of an ensemble's seeds), once [`Calibration::step`] said
    /// it is done.
    pub fn finish(self) -> Calibrated {
        self.finish_seeds().mean
    }

    /// The ensemble's mean and each seed's calibrated signals, once done.
    pub fn finish_seeds(self) -> Seeded {
        let vec3 =
            |v: &[[f32; 3]]| -> Vec<Vec3> { v.iter().map(|c| Vec3::new(f64::from(c[0]), f64::from(c[1]), f64::from(c[2]))).collect() };
        let mean = |members: &[Vec<[f32; 3]>]| -> Option<Vec<Vec3>> {
            match members {
                [] => None,
                [one] => Some(vec3(one)),
                many => {
                    let k = many.len() as f64;
                    Some(
                        (0..many[0].len())
                            .map(|i| Vec3::from_fn(|c, _| many.iter().map(|m| f64::from(m[i][c])).sum::<f64>() / k))
                            .collect(),
                    )
                }
            }
        };
        let seeds = self.gyro.len().max(self.acc.len());
        let pick = |members: &[Vec<[f32; 3]>], k: usize| -> Option<Vec<Vec3>> {
            match members.len() {
                0 => None,
                1 => Some(vec3(&members[0])),
                _ => members.get(k).map(|m| vec3(m)),
            }
        };
        let per_seed = if seeds > 1 { (0..seeds).map(|k| (pick(&self.gyro, k), pick(&self.acc, k))).collect() } else { Vec::new() };
        Seeded { mean: (mean(&self.gyro), mean(&self.acc)), per_seed }
    }
}
