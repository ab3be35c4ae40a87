//! Training in the `driftlab-torch` helper, one seed after another: the loop that `driftlab
//! train` and the window's Calibrators panel share.

use std::path::Path;

use anyhow::{bail, Context, Result};
use driftlab_engine::calib::helper::{self, SequenceRef, TrainRequest};
use driftlab_engine::calib::{ModelMeta, TrainConfig, TrainObserver, SEED_PREFIX};
use driftlab_engine::Sequence;

/// Writes `sequences` in the EuRoC layout under `dir` for the helper to read (numbers in
/// round-trip form: it reads the same values, and so the same data checksums).
pub fn write_for_helper(sequences: &[&Sequence], dir: &Path) -> Result<Vec<SequenceRef>> {
    sequences
        .iter()
        .enumerate()
        .map(|(i, seq)| {
            // The folder's name is the sequence's name, as the metadata records it.
            let path = dir.join(i.to_string()).join(&seq.name);
            driftlab_engine::dataset::write_euroc(seq, &path).with_context(|| format!("writing {} for training", seq.name))?;
            Ok(SequenceRef { path, source: seq.source.clone() })
        })
        .collect()
}

/// The seeds of a spec such as `--seeds` or the app's seeds field: `0-4`, `0,3,7`, or both
/// (`0-2,9`), each once, in the order named.
pub fn parse_seeds(spec: &str) -> Result<Vec<u64>> {
    let mut seeds = Vec::new();
    for part in spec.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let range = match part.split_once('-') {
            Some((a, b)) => {
                let range = || format!("seeds {part}: not a range of seeds");
                let (a, b): (u64, u64) = (a.trim().parse().with_context(range)?, b.trim().parse().with_context(range)?);
                if b < a || b - a >= 1000 {
                    bail!("seeds {part}: a range from low to high, at most 1000 seeds");
                }
                a..=b
            }
            None => {
                let s: u64 = part.parse().with_context(|| format!("seeds {part}: not a seed"))?;
                s..=s
            }
        };
        for s in range {
            if !seeds.contains(&s) {
                seeds.push(s);
            }
        }
    }
    if seeds.is_empty() {
        bail!("seeds {spec:?}: names no seed");
    }
    Ok(seeds)
}

/// One seed's training in a run of several: which, and the helper's request for it.
pub struct SeedRun {
    /// Its place in the run, from 0.
    pub index: usize,
    /// Seeds in the run.
    pub count: usize,
    /// The seed.
    pub seed: u64,
    /// What the helper is asked: this seed's folder and the gyroscope it reads.
    pub request: TrainRequest,
}

/// What a run of seeds left.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SeedsTrained {
    /// The seeds trained, in order; a cancelled seed counts (its last checkpoint is kept).
    pub trained: Vec<u64>,
    /// Seeds asked for.
    pub count: usize,
    /// Whether the run was cancelled.
    pub cancelled: bool,
}

impl SeedsTrained {
    /// What a cancel left, where it left fewer seeds than asked.
    pub fn cancel_note(&self) -> Option<String> {
        (self.cancelled && self.count > 1 && self.trained.len() < self.count)
            .then(|| format!("cancelled: {} of {} seeds trained; the ensemble holds those", self.trained.len(), self.count))
    }
}

/// Trains `template` once per seed, in turn, in the helper. With `ensemble`, seed k writes
/// `template.out/seedk/` and, where `template.gyro` (the gyroscope folder the accelerometer
/// reads) is an ensemble too, reads its `seedk/`: each accelerometer seed learns on the output
/// of the gyroscope seed it will be averaged with. Otherwise one seed writes `template.out`.
/// `observe` makes each seed's observer: its cancel stops that seed after the current epoch
/// (its checkpoint kept) and starts no other, so the folder holds the seeds trained so far.
/// `done` hears of each seed as it ends. A seed that fails is an error naming it.
pub fn train_seeds<O: TrainObserver>(
    template: &TrainRequest,
    seeds: &[u64],
    ensemble: bool,
    mut observe: impl FnMut(&SeedRun) -> O,
    mut done: impl FnMut(&SeedRun, &ModelMeta),
) -> Result<SeedsTrained> {
    if seeds.is_empty() || (!ensemble && seeds.len() > 1) {
        bail!("{} seeds: one network, or an ensemble of at least one", seeds.len());
    }
    let mut trained = SeedsTrained { trained: Vec::new(), count: seeds.len(), cancelled: false };
    for (index, &seed) in seeds.iter().enumerate() {
        let member = |dir: &Path| if ensemble { dir.join(format!("{SEED_PREFIX}{seed}")) } else { dir.to_path_buf() };
        let gyro = template.gyro.as_deref().map(|g| if member(g).is_dir() { member(g) } else { g.to_path_buf() });
        let request =
            TrainRequest { config: TrainConfig { seed, ..template.config.clone() }, gyro, out: member(&template.out), ..template.clone() };
        let run = SeedRun { index, count: seeds.len(), seed, request };
        let observer = observe(&run);
        let result = helper::train(&run.request, &observer);
        trained.cancelled = observer.cancelled();
        drop(observer);
        let meta = result.with_context(|| format!("training the {} calibrator (seed {seed})", template.sensor.key()))?;
        trained.trained.push(seed);
        done(&run, &meta);
        if trained.cancelled {
            break;
        }
    }
    Ok(trained)
}
