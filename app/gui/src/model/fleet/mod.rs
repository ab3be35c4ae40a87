//! The fleet: summaries written by `driftlab eval --summary`, opened in the window without their
//! raw data and tested together by [`driftlab_engine::fleet::merge`]; the Fleet view
//! ([`crate::panels::fleet`]) draws it.
//!
//! A summary is told from an evaluation report by its content (a top-level `schema`,
//! `statistic` or `checksum`), not by its name. What is opened — paths, a folder's `.json`
//! files, a browser's bytes — is read on a worker ([`Job`]); a bad file, or one the merge refuses
//! (the same recording twice), is named in the message bar and the others load. The merge runs
//! again when the test's controls change, never every frame.
//!
//! Here the state and what a finished read brings in; reading and accepting summaries in
//! `load`, the list's rows, order and selection in `list`.

mod list;
mod load;

use std::time::Duration;

use driftlab_engine::fleet::{Fleet, MergeRule, SummaryFile};

use crate::model::message::{Level, Message};
use crate::model::state::ViewKind;
use crate::model::workspace::Source;
use crate::platform::jobs::{Job, Progress};

pub use list::{reach, Reach, Row, Sort, SortKey};
use load::{accept, error, read, summaries_at, Accepted, Input};
pub use load::{looks_like_summary, Read};

/// The fleet loaded in the window: its summaries, the test's rule, the merge and the list's
/// order and selection.
pub struct FleetState {
    /// Every summary loaded, `(path or file name, summary)`, in the order read.
    pub summaries: Vec<(String, SummaryFile)>,
    /// The test the controls choose.
    pub rule: MergeRule,
    /// α while its slider is dragged: the rule takes it when the slider is let go.
    pub alpha_edit: Option<f64>,
    /// The merge of every summary by `merged_rule`.
    pub fleet: Option<Fleet>,
    merged_rule: Option<MergeRule>,
    /// Why the merge by the chosen rule failed (by unit, a recording of no unit).
    pub error: Option<String>,
    /// Per entry of `fleet`: what the list and the overview show of it.
    pub rows: Vec<Row>,
    /// The list's order.
    pub sort: Sort,
    order: Vec<usize>,
    sorted: Option<Sort>,
    /// The selected entry (index into `fleet.sequences`).
    pub selected: Option<usize>,
    /// A row the list scrolls to on its next frame.
    pub scroll_to: Option<usize>,
    /// Where the list was drawn last, points.
    pub list_rect: egui::Rect,
    /// The rows the list drew last (the visible ones, and one more).
    pub rows_drawn: std::ops::Range<usize>,
    reach: Option<(usize, Vec<(String, Reach)>)>,
    job: Option<Job<Read>>,
    pending: Vec<Input>,
    repaint: Option<egui::Context>,
}

impl Default for FleetState {
    fn default() -> Self {
        FleetState {
            summaries: Vec::new(),
            rule: MergeRule::default(),
            alpha_edit: None,
            fleet: None,
            merged_rule: None,
            error: None,
            rows: Vec::new(),
            sort: Sort::default(),
            order: Vec::new(),
            sorted: None,
            selected: None,
            scroll_to: None,
            list_rect: egui::Rect::NOTHING,
            rows_drawn: 0..0,
            reach: None,
            job: None,
            pending: Vec::new(),
            repaint: None,
        }
    }
}

impl FleetState {
    /// Takes what is for the fleet out of `sources` and starts reading it on a worker: files
    /// whose content is a summary (paths, or bytes), and the `.json` files of folders that are
    /// no sequence. Returns the rest, to open as sequences.
    pub fn take_summaries(&mut self, sources: Vec<Source>, repaint: Option<egui::Context>) -> Vec<Source> {
        let mut rest = Vec::new();
        let mut inputs = Vec::new();
        for source in sources {
            match source {
                Source::File(f) if looks_like_summary(&f.bytes) => inputs.push(Input::File(f)),
                Source::Path(path) => {
                    let (found, data) = summaries_at(&path);
                    inputs.extend(found);
                    if data {
                        rest.push(Source::Path(path));
                    }
                }
                other => rest.push(other),
            }
        }
        if !inputs.is_empty() {
            self.repaint = repaint.or(self.repaint.take());
            self.pending.extend(inputs);
            self.start();
        }
        rest
    }

    /// Starts reading what is pending, unless a read is running (it starts when that ends).
    fn start(&mut self) {
        if self.job.is_some() || self.pending.is_empty() {
            return;
        }
        let inputs = std::mem::take(&mut self.pending);
        let title = match &inputs[..] {
            [one] => format!("Reading {}", one.name()),
            _ => format!("Reading {} summaries", inputs.len()),
        };
        let (existing, rule) = (self.summaries.clone(), self.rule);
        self.job = Some(Job::start(&title, self.repaint.clone(), move |obs| read(inputs, existing, rule, obs)));
    }

    /// Adds summaries held in memory at once (no worker): refused files are returned as
    /// messages, as a read would put them in the message bar.
    pub fn add(&mut self, batch: Vec<(String, SummaryFile)>) -> Vec<Message> {
        let Accepted { summaries, added, refused, fleet } = accept(std::mem::take(&mut self.summaries), batch, &self.rule);
        let merged = fleet.filter(|f| f.outlier_rule == self.rule).map(|f| (self.rule, Ok(f)));
        self.install(Read { summaries, added, messages: Vec::new(), merged });
        refused.into_iter().map(error).collect()
    }

    fn install(&mut self, read: Read) {
        self.summaries = read.summaries;
        if read.added == 0 {
            return;
        }
        match read.merged {
            Some((rule, result)) if rule == self.rule => self.set_merged(rule, result),
            _ => self.merged_rule = None,
        }
        self.refresh();
    }

    /// Takes a finished read in: its messages into `messages`; the first summaries loaded show
    /// the Fleet view. Call every frame.
    pub fn poll(&mut self, messages: &mut Vec<Message>, view: &mut ViewKind) {
        let Some(job) = self.job.as_mut() else { return };
        let Some(read) = job.poll() else {
            if job.is_finished() {
                self.job = None;
                messages.push(error("the worker reading summaries stopped without a result".into()));
            }
            return;
        };
        self.job = None;
        self.take(read, messages, view);
        self.start();
    }

    /// Waits (up to `timeout`) for the reads to end and takes them in (tests and headless use).
    pub fn wait(&mut self, timeout: Duration, messages: &mut Vec<Message>, view: &mut ViewKind) {
        while let Some(mut job) = self.job.take() {
            if let Some(read) = job.wait(timeout) {
                self.take(read, messages, view);
            }
            self.start();
        }
    }

    fn take(&mut self, read: Read, messages: &mut Vec<Message>, view: &mut ViewKind) {
        let (added, before) = (read.added, self.summaries.len());
        messages.extend(read.messages.iter().cloned());
        self.install(read);
        if added > 0 {
            messages.push(Message {
                level: Level::Info,
                text: format!("{added} {} loaded into the Fleet view", if added == 1 { "summary" } else { "summaries" }),
            });
            if before == 0 {
                *view = ViewKind::Fleet;
            }
        }
    }

    /// Whether summaries are being read.
    pub fn busy(&self) -> bool {
        self.job.is_some()
    }

    /// The running read's title and progress.
    pub fn progress(&self) -> Option<(String, Progress)> {
        self.job.as_ref().map(|j| (j.title.clone(), j.progress()))
    }
}

/// `n` one-recording summaries, `(path, summary)`, copies of one real evaluation's (a synthetic
/// flight of 20 s) with their names (`r00000` …), checksums and biases varied: a deterministic
/// spread of ±0.5 mrad/s and ±0.5 mm/s² (a fixed low-discrepancy sequence) on the provided bias
/// and RAW − PGT. `units` labels (`unit00` …) are dealt in turn (one: all `unit`); every
/// `outlier_every`-th recording (none at 0) has its gyroscope's x offset by 5 mrad/s, about 17
/// spreads. What `driftlab bench` merges and `driftlab bench --ui` shows in the Fleet view.
pub fn varied_summaries(
    n: usize,
    units: usize,
    outlier_every: usize,
) -> anyhow::Result<Vec<(String, driftlab_engine::fleet::SummaryFile)>> {
    use driftlab_engine::dataset::synthetic;
    use driftlab_engine::fleet::SummaryFile;
    let seq = synthetic::generate(&synthetic::SyntheticConfig { duration_s: 20.0, ..synthetic::SyntheticConfig::adis16448(1) });
    let prepared = driftlab_engine::Prepared::new(&seq)?;
    let e = driftlab_engine::report::evaluate(&seq, &prepared, &driftlab_engine::EvalOptions::default());
    let one = SummaryFile::of(std::slice::from_ref(&seq), std::slice::from_ref(&e), Some("unit"));
    Ok((0..n)
        .map(|i| {
            let mut file = one.clone();
            let s = &mut file.sequences[0];
            s.name = format!("r{i:05}");
            s.checksums.ground_truth_sha256 = format!("{i:064x}");
            s.checksums.imu_sha256 = Some(format!("{i:064x}"));
            if units > 1 {
                s.unit.label = Some(format!("unit{:02}", i % units));
            }
            let shift = ((i as f64 * 0.618_033_988_75).fract() - 0.5) * 1e-3;
            let outlier = outlier_every > 0 && i % outlier_every == outlier_every / 2;
            for m in [&mut s.biases.provided, &mut s.biases.raw_error] {
                for (k, axes) in [&mut m.gyro, &mut m.acc].into_iter().enumerate() {
                    if let Some(axes) = axes {
                        axes.mean.iter_mut().for_each(|x| *x += shift);
                        if outlier && k == 0 {
                            axes.mean[0] += 5e-3;
                        }
                    }
                }
            }
            (format!("out/r{i:05}.json"), file)
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use driftlab_engine::fleet::Grouping;

    use super::*;

    #[test]
    fn summaries_are_told_by_their_keys_not_their_names() {
        assert!(looks_like_summary(b"{\n  \"schema\": 1,\n  \"driftlab_version\": \"0.1.0\""), "a truncated summary still is one");
        assert!(looks_like_summary(b"\xEF\xBB\xBF {\"driftlab_version\":\"x\",\"statistic\":\"s\"}"));
        assert!(
            !looks_like_summary(b"{\"sequences\":[{\"name\":\"a\",\"schema\":1}],\"bias_outlier_rule\":\"\"}"),
            "nested keys are not top-level"
        );
        assert!(!looks_like_summary(b"{\"note\":\"schema\",\"sequences\":[]}"), "a value is no key");
        assert!(!looks_like_summary(b"[{\"schema\":1}]"));
        assert!(!looks_like_summary(b"PK\x03\x04"));
        assert!(!looks_like_summary(b"{\"a\\\"schema\":1}"), "escaped quotes stay inside the string");
    }

    #[test]
    fn duplicates_are_refused_in_merges_words_and_the_rest_kept() {
        let files = varied_summaries(4, 2, 0).expect("summaries");
        let mut state = FleetState::default();
        assert!(state.add(files[..3].to_vec()).is_empty());
        assert_eq!(state.entries().len(), 3);
        // The third again under another name, with the fourth: the copy refused, the fourth kept.
        let copy = ("elsewhere/copy.json".to_string(), files[2].1.clone());
        let refused = state.add(vec![copy, files[3].clone()]);
        assert_eq!(refused.len(), 1, "{refused:?}");
        let text = &refused[0].text;
        assert!(text.contains("elsewhere/copy.json") && text.contains(&files[2].0) && text.contains("same recording"), "{text}");
        assert_eq!(state.summaries.len(), 4);
        assert_eq!(state.entries().len(), 4);
        // By unit: two units, each of two recordings, their lengths summed.
        state.rule.grouping = Grouping::ByUnit;
        state.refresh();
        assert_eq!(state.entries().iter().map(|e| e.name.as_str()).collect::<Vec<_>>(), ["unit00", "unit01"]);
        assert_eq!(state.rows.iter().map(|r| r.members).collect::<Vec<_>>(), [2, 2]);
        assert!((state.rows[0].duration_s - 2.0 * files[0].1.sequences[0].duration_s).abs() < 1e-9);
    }
}
