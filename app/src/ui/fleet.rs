//! The fleet: summaries written by `driftlab eval --summary`, opened in the window without their
//! raw data and tested together by [`driftlab_engine::fleet::merge`]; the Fleet view
//! ([`super::panels::fleet`]) draws it.
//!
//! A summary is told from an evaluation report by its content (a top-level `schema`,
//! `statistic` or `checksum`), not by its name. What is opened — paths, a folder's `.json`
//! files, a browser's bytes — is read on a worker ([`Job`]); a bad file, or one the merge refuses
//! (the same recording twice), is named in the message bar and the others load. The merge runs
//! again when the test's controls change, never every frame.

use std::collections::HashMap;
use std::io::Read as _;
use std::path::{Path, PathBuf};
use std::time::Duration;

use driftlab_engine::fleet::{self, Checksums, Fleet, FleetEntry, Grouping, MergeRule, SequenceSummary, SummaryFile};
use driftlab_engine::outliers::AXIS_KEYS;

use super::inbox::FileBytes;
use super::jobs::{Job, JobObserver, Progress};
use super::message::{Level, Message};
use super::state::ViewKind;
use super::workspace::Source;

/// Bytes of a file's start that tell a summary: its top-level keys come before its sequences.
const SNIFF_BYTES: usize = 4096;

/// Whether `bytes` look like a driftlab summary: a JSON object with a top-level `schema`,
/// `statistic` or `checksum` among the keys of its first 4 KiB, which a summary has and an
/// evaluation report (`driftlab eval --json`) or a merged fleet has not. A truncated or
/// otherwise broken summary looks like one too, so that [`SummaryFile::parse`] says what is
/// wrong with it.
pub fn looks_like_summary(bytes: &[u8]) -> bool {
    let bytes = &bytes[..bytes.len().min(SNIFF_BYTES)];
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let Some(start) = bytes.iter().position(|b| !b.is_ascii_whitespace()) else { return false };
    if bytes[start] != b'{' {
        return false;
    }
    let mut depth = 0usize;
    let mut i = start;
    while i < bytes.len() {
        match bytes[i] {
            b'{' | b'[' => depth += 1,
            b'}' | b']' => {
                depth = depth.saturating_sub(1);
                if depth == 0 {
                    return false;
                }
            }
            b'"' => {
                let begin = i + 1;
                let mut end = begin;
                while end < bytes.len() && bytes[end] != b'"' {
                    end += if bytes[end] == b'\\' { 2 } else { 1 };
                }
                if end >= bytes.len() {
                    return false;
                }
                let colon = bytes[end + 1..].iter().find(|b| !b.is_ascii_whitespace()) == Some(&b':');
                if depth == 1 && colon && matches!(&bytes[begin..end], b"schema" | b"statistic" | b"checksum") {
                    return true;
                }
                i = end;
            }
            _ => {}
        }
        i += 1;
    }
    false
}

/// A summary to read.
#[derive(Debug)]
enum Input {
    /// A file; `listed`: found in a folder (skipped with a note when it is no summary), rather
    /// than given and already seen to be one.
    Path { path: PathBuf, listed: bool },
    /// Bytes a browser handed over.
    File(FileBytes),
}

impl Input {
    /// What messages and the list call it: the path, or the file's name.
    fn name(&self) -> String {
        match self {
            Input::Path { path, .. } => path.display().to_string(),
            Input::File(f) => f.name.clone(),
        }
    }
}

/// Whether the file name ends in `.ext` (any case).
fn has_extension(path: &Path, exts: &[&str]) -> bool {
    path.extension().and_then(|e| e.to_str()).is_some_and(|e| exts.iter().any(|x| e.eq_ignore_ascii_case(x)))
}

/// The summaries a path holds: a file that is one, or the `.json` files of a folder that is no
/// sequence itself; and whether the path also holds data to load as sequences (a folder with
/// sequence folders, zips or bags beside its summaries).
fn summaries_at(path: &Path) -> (Vec<Input>, bool) {
    if path.is_file() {
        let mut start = Vec::with_capacity(SNIFF_BYTES);
        let read = std::fs::File::open(path).and_then(|f| f.take(SNIFF_BYTES as u64).read_to_end(&mut start));
        return if read.is_ok() && looks_like_summary(&start) {
            (vec![Input::Path { path: path.to_path_buf(), listed: false }], false)
        } else {
            (Vec::new(), true)
        };
    }
    if !path.is_dir() || path.join("mav0").is_dir() {
        return (Vec::new(), true);
    }
    let Ok(entries) = std::fs::read_dir(path) else { return (Vec::new(), true) };
    let mut json = Vec::new();
    let mut data = false;
    for entry in entries.flatten() {
        let p = entry.path();
        if p.is_dir() {
            data |= p.join("mav0").is_dir();
        } else if has_extension(&p, &["json"]) {
            json.push(p);
        } else {
            data |= has_extension(&p, &["zip", "bag", "mcap"]);
        }
    }
    if json.is_empty() {
        return (Vec::new(), true);
    }
    json.sort();
    (json.into_iter().map(|path| Input::Path { path, listed: true }).collect(), data)
}

/// What a worker read and merged.
#[derive(Debug)]
pub struct Read {
    /// Every summary kept: those loaded before, then the new ones accepted.
    summaries: Vec<(String, SummaryFile)>,
    /// How many of them are new.
    added: usize,
    /// Files that could not be read or were refused, and files skipped.
    messages: Vec<Message>,
    /// The merge by the rule the worker was given (`None` when nothing changed).
    merged: Option<(MergeRule, Result<Fleet, String>)>,
}

fn error(text: String) -> Message {
    Message { level: Level::Error, text }
}

/// Reads `inputs` and merges them with `existing` (see [`accept`]), then by `rule`.
fn read(inputs: Vec<Input>, existing: Vec<(String, SummaryFile)>, rule: MergeRule, obs: &JobObserver) -> Read {
    use driftlab_engine::progress::Observer as _;
    let mut messages = Vec::new();
    let mut batch = Vec::new();
    let total = inputs.len() as u64;
    for (i, input) in inputs.into_iter().enumerate() {
        if obs.is_cancelled() {
            messages.push(Message { level: Level::Info, text: "reading summaries: cancelled".into() });
            return Read { summaries: existing, added: 0, messages, merged: None };
        }
        let name = input.name();
        if i % 16 == 0 {
            obs.progress(i as u64, total, &format!("reading {name}"));
        }
        let (bytes, listed) = match input {
            Input::Path { path, listed } => {
                let bytes = driftlab_engine::files::check_input_file(&path, "driftlab summary", fleet::MAX_SUMMARY_BYTES)
                    .map_err(|e| e.to_string())
                    .and_then(|_| std::fs::read(&path).map_err(|e| format!("{name}: {e}")));
                (bytes, listed)
            }
            Input::File(f) => (Ok(f.bytes), false),
        };
        let bytes = match bytes {
            Ok(b) => b,
            Err(e) => {
                messages.push(error(e));
                continue;
            }
        };
        if listed && !looks_like_summary(&bytes) {
            messages.push(Message {
                level: Level::Info,
                text: format!("{name}: skipped, not a driftlab summary (no `schema`, `statistic` or `checksum`)"),
            });
            continue;
        }
        match SummaryFile::parse(&name, &bytes) {
            Ok(file) => batch.push((name, file)),
            Err(e) => messages.push(error(e.to_string())),
        }
    }
    obs.progress(total, total, "merging");
    let Accepted { summaries, added, refused, fleet } = accept(existing, batch, &rule);
    messages.extend(refused.into_iter().map(error));
    let merged = match fleet {
        _ if added == 0 => None,
        Some(f) if f.outlier_rule == rule => Some((rule, Ok(f))),
        _ => Some((rule, fleet::merge(&summaries, &rule).map_err(|e| e.to_string()))),
    };
    Read { summaries, added, messages, merged }
}

/// What [`accept`] kept.
struct Accepted {
    /// The summaries kept: those before, then the new ones accepted.
    summaries: Vec<(String, SummaryFile)>,
    /// How many of them are new.
    added: usize,
    /// Why each refused file was refused.
    refused: Vec<String>,
    /// The merge of them all as one fleet (`None` when it failed).
    fleet: Option<Fleet>,
}

/// `existing` with `batch` after it, refusing each file of `batch` that holds a recording
/// already there or twice (equal checksums), in the merge's own words ([`fleet::duplicate`],
/// both files named) without a merge per file; then the merge of them all as one fleet,
/// refusing any file it still names.
fn accept(existing: Vec<(String, SummaryFile)>, batch: Vec<(String, SummaryFile)>, rule: &MergeRule) -> Accepted {
    let check = MergeRule { grouping: Grouping::Fleet, ..*rule };
    // Each recording's checksums: the file (index into `all`) and the recording's name.
    let mut seen: HashMap<Checksums, (usize, String)> = HashMap::new();
    for (i, (_, file)) in existing.iter().enumerate() {
        for s in &file.sequences {
            seen.insert(s.checksums.clone(), (i, s.name.clone()));
        }
    }
    let keep = existing.len();
    let mut all = existing;
    let mut refused = Vec::new();
    'files: for (path, file) in batch {
        let mut mine: HashMap<&Checksums, &str> = HashMap::new();
        for s in &file.sequences {
            let other = match (seen.get(&s.checksums), mine.insert(&s.checksums, &s.name)) {
                (Some((j, other_name)), _) => Some((all[*j].0.as_str(), other_name.as_str())),
                (None, Some(other_name)) => Some((path.as_str(), other_name)),
                (None, None) => None,
            };
            if let Some((other_path, other_name)) = other {
                refused.push(fleet::duplicate(&path, &s.name, other_path, other_name).to_string());
                continue 'files;
            }
        }
        for s in &file.sequences {
            seen.insert(s.checksums.clone(), (all.len(), s.name.clone()));
        }
        all.push((path, file));
    }
    loop {
        match fleet::merge(&all, &check) {
            Ok(f) => return Accepted { added: all.len() - keep, summaries: all, refused, fleet: Some(f) },
            Err(e) => {
                let named = match &e {
                    driftlab_engine::Error::File { path, .. } => all[keep..].iter().rposition(|(p, _)| p == path).map(|i| keep + i),
                    _ => None,
                };
                refused.push(e.to_string());
                match named {
                    Some(i) => {
                        all.remove(i);
                    }
                    None => {
                        all.truncate(keep);
                        return Accepted { summaries: all, added: 0, refused, fleet: None };
                    }
                }
            }
        }
    }
}

/// A column of the list, and what it sorts by.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SortKey {
    /// The recording's name (the unit's, by unit).
    Name,
    /// The unit (the number of recordings, by unit).
    Unit,
    /// Length of the recordings, s.
    Duration,
    /// The examined value of axis k ([`AXIS_KEYS`]' order).
    Axis(usize),
    /// The smallest adjusted p over the axes tested.
    SmallestP,
    /// The axes flagged.
    Flagged,
}

impl SortKey {
    /// Every column, in the list's order.
    pub const ALL: [SortKey; 11] = [
        SortKey::Name,
        SortKey::Unit,
        SortKey::Duration,
        SortKey::Axis(0),
        SortKey::Axis(1),
        SortKey::Axis(2),
        SortKey::Axis(3),
        SortKey::Axis(4),
        SortKey::Axis(5),
        SortKey::SmallestP,
        SortKey::Flagged,
    ];
}

/// The list's order: a column, and which way.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sort {
    /// The column sorted by.
    pub key: SortKey,
    /// Largest first.
    pub descending: bool,
}

impl Default for Sort {
    fn default() -> Self {
        Sort { key: SortKey::Name, descending: false }
    }
}

/// Whether the raw data of a recording can be opened.
#[derive(Debug, Clone, PartialEq)]
pub enum Reach {
    /// At this path.
    Found(PathBuf),
    /// Not: why (the path not found, or the browser).
    Missing(String),
}

/// Where the raw data a summary names (its `source`) are, if this app can open them.
pub fn reach(source: &str) -> Reach {
    if cfg!(target_arch = "wasm32") {
        return Reach::Missing(format!(
            "{source}: a browser cannot open a recording from the path its summary names; open its EuRoC .zip instead"
        ));
    }
    // A sequence inside a zip is named `archive.zip!prefix`: the archive opens.
    let path = source.split_once('!').map_or(source, |(zip, _)| zip);
    if !path.is_empty() && Path::new(path).exists() {
        Reach::Found(PathBuf::from(path))
    } else {
        Reach::Missing(format!("path not found: {source}"))
    }
}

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

    /// Merges again where the rule changed since the last merge (the controls'); cheap otherwise.
    pub fn refresh(&mut self) {
        if self.summaries.is_empty() || self.merged_rule == Some(self.rule) {
            return;
        }
        let result = fleet::merge(&self.summaries, &self.rule).map_err(|e| e.to_string());
        self.set_merged(self.rule, result);
    }

    fn set_merged(&mut self, rule: MergeRule, result: Result<Fleet, String>) {
        let keep = self.selected.and_then(|i| self.fleet.as_ref()?.sequences.get(i)).map(|e| (e.name.clone(), e.unit.clone()));
        self.merged_rule = Some(rule);
        self.sorted = None;
        self.reach = None;
        match result {
            Ok(f) => {
                self.error = None;
                self.fleet = Some(f);
            }
            Err(e) => {
                self.error = Some(e);
                self.fleet = None;
            }
        }
        self.derive();
        self.selected = keep.and_then(|(name, unit)| self.entries().iter().position(|e| e.name == name && e.unit == unit));
        self.scroll_to = self.selected.and_then(|i| self.order().iter().position(|&j| j == i));
    }

    /// The rows of the entries: their lengths from their summaries, their values and flags.
    fn derive(&mut self) {
        let mut by_name: HashMap<(&str, &str), &SequenceSummary> = HashMap::new();
        for (path, file) in &self.summaries {
            for s in &file.sequences {
                by_name.insert((path.as_str(), s.name.as_str()), s);
            }
        }
        let mut rows = Vec::new();
        for e in self.fleet.iter().flat_map(|f| &f.sequences) {
            let names: Vec<&str> =
                if e.recordings.is_empty() { vec![e.name.as_str()] } else { e.recordings.iter().map(String::as_str).collect() };
            let duration_s = e
                .summaries
                .iter()
                .flat_map(|p| names.iter().filter_map(|n| by_name.get(&(p.as_str(), *n)).copied()))
                .filter(|s| e.recordings.is_empty() || s.unit.key() == e.unit)
                .map(|s| s.duration_s)
                .sum();
            rows.push(Row {
                duration_s,
                members: names.len(),
                values: std::array::from_fn(|k| e.examined.get(AXIS_KEYS[k]).copied().flatten()),
                flagged: std::array::from_fn(|k| e.biases.tests.get(AXIS_KEYS[k]).is_some_and(|c| c.flagged)),
                smallest_p: e.biases.p_adjusted.values().flatten().copied().reduce(f64::min),
            });
        }
        self.rows = rows;
    }

    /// The entries of the fleet (none when the merge failed).
    pub fn entries(&self) -> &[FleetEntry] {
        self.fleet.as_ref().map_or(&[], |f| &f.sequences[..])
    }

    /// Entry indices in the list's order (sorted again only when the sort or the merge changed).
    pub fn order(&mut self) -> &[usize] {
        if self.sorted != Some(self.sort) || self.order.len() != self.entries().len() || self.rows.len() != self.entries().len() {
            let mut order: Vec<usize> = (0..self.entries().len()).collect();
            let entries = self.entries();
            let key = self.sort.key;
            let rows = &self.rows;
            order.sort_by(|&a, &b| {
                let (ea, eb) = (&entries[a], &entries[b]);
                let (ra, rb) = (&rows[a], &rows[b]);
                let ordering = match key {
                    SortKey::Name => ea.name.cmp(&eb.name),
                    SortKey::Unit if !ea.recordings.is_empty() => ra.members.cmp(&rb.members),
                    SortKey::Unit => none_last(ea.unit.as_ref(), eb.unit.as_ref(), |x, y| x.cmp(y)),
                    SortKey::Duration => ra.duration_s.total_cmp(&rb.duration_s),
                    SortKey::Axis(k) => none_last(ra.values[k], rb.values[k], f64::total_cmp),
                    SortKey::SmallestP => none_last(ra.smallest_p, rb.smallest_p, f64::total_cmp),
                    // Most flagged axes last; among as many, the more deviant later.
                    SortKey::Flagged => ra
                        .flagged
                        .iter()
                        .filter(|f| **f)
                        .count()
                        .cmp(&rb.flagged.iter().filter(|f| **f).count())
                        .then_with(|| none_last(ra.smallest_p, rb.smallest_p, f64::total_cmp).reverse()),
                };
                let ordering = if self.sort.descending { ordering.reverse() } else { ordering };
                ordering.then_with(|| ea.name.cmp(&eb.name)).then(a.cmp(&b))
            });
            self.order = order;
            self.sorted = Some(self.sort);
        }
        &self.order
    }

    /// Sorts by `key`: ascending, or the other way when already sorted by it.
    pub fn sort_by(&mut self, key: SortKey) {
        self.sort = if self.sort.key == key { Sort { key, descending: !self.sort.descending } } else { Sort { key, descending: false } };
        self.scroll_to = self.selected.and_then(|i| self.order().iter().position(|&j| j == i));
    }

    /// Selects entry `index` (and scrolls the list to it).
    pub fn select(&mut self, index: usize) {
        self.selected = Some(index);
        self.scroll_to = self.order().iter().position(|&j| j == index);
    }

    /// The raw data of the selected entry's recordings: each one's source and whether it can
    /// be opened (checked once per selection).
    pub fn selected_reach(&mut self) -> &[(String, Reach)] {
        let Some(i) = self.selected else { return &[] };
        if self.reach.as_ref().is_none_or(|(j, _)| *j != i) {
            let sources = self.entries().get(i).map(|e| e.sources.clone()).unwrap_or_default();
            self.reach = Some((i, sources.into_iter().map(|s| (s.clone(), reach(&s))).collect()));
        }
        self.reach.as_ref().map_or(&[], |(_, r)| &r[..])
    }

    /// Distinct units among the recordings (those of no unit count as one).
    pub fn unit_count(&self) -> usize {
        let mut units: Vec<Option<String>> = self.summaries.iter().flat_map(|(_, f)| f.sequences.iter().map(|s| s.unit.key())).collect();
        units.sort();
        units.dedup();
        units.len()
    }

    /// Recordings in every summary.
    pub fn recording_count(&self) -> usize {
        self.summaries.iter().map(|(_, f)| f.sequences.len()).sum()
    }
}

/// `a` against `b` by `cmp`, an absent value after every present one.
fn none_last<T>(a: Option<T>, b: Option<T>, cmp: impl Fn(&T, &T) -> std::cmp::Ordering) -> std::cmp::Ordering {
    match (a, b) {
        (Some(a), Some(b)) => cmp(&a, &b),
        (Some(_), None) => std::cmp::Ordering::Less,
        (None, Some(_)) => std::cmp::Ordering::Greater,
        (None, None) => std::cmp::Ordering::Equal,
    }
}

/// What the list and the overview show of an entry, read once per merge.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Row {
    /// Length of its recordings, s.
    pub duration_s: f64,
    /// Its recordings (several by unit).
    pub members: usize,
    /// The examined value of each axis ([`AXIS_KEYS`]' order).
    pub values: [Option<f64>; 6],
    /// Whether each axis is flagged.
    pub flagged: [bool; 6],
    /// The smallest adjusted p over the axes tested, `None` where none was.
    pub smallest_p: Option<f64>,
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
