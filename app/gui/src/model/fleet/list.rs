//! The list and the overview's rows: the columns and their order, the merge again when the rule
//! changes, each entry's row read once per merge, the sorted order, the selection and whether a
//! selected recording's raw data can be opened.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use driftlab_engine::fleet::{self, Fleet, FleetEntry, MergeRule, SequenceSummary};
use driftlab_engine::outliers::AXIS_KEYS;

use super::FleetState;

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

impl FleetState {
    /// Merges again where the rule changed since the last merge (the controls'); cheap otherwise.
    pub fn refresh(&mut self) {
        if self.summaries.is_empty() || self.merged_rule == Some(self.rule) {
            return;
        }
        let result = fleet::merge(&self.summaries, &self.rule).map_err(|e| e.to_string());
        self.set_merged(self.rule, result);
    }

    pub(super) fn set_merged(&mut self, rule: MergeRule, result: Result<Fleet, String>) {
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
