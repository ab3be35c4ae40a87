//! Reading summaries: telling a summary from other JSON by its first keys, finding the summaries a
//! path holds, and reading and accepting them on a worker (refusing a recording loaded twice in
//! the merge's own words), before the state takes them in.

use std::collections::HashMap;
use std::io::Read as _;
use std::path::{Path, PathBuf};

use driftlab_engine::fleet::{self, Checksums, Fleet, Grouping, MergeRule, SummaryFile};

use crate::model::message::{Level, Message};
use crate::platform::inbox::FileBytes;
use crate::platform::jobs::JobObserver;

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
pub(super) enum Input {
    /// A file; `listed`: found in a folder (skipped with a note when it is no summary), rather
    /// than given and already seen to be one.
    Path { path: PathBuf, listed: bool },
    /// Bytes a browser handed over.
    File(FileBytes),
}

impl Input {
    /// What messages and the list call it: the path, or the file's name.
    pub(super) fn name(&self) -> String {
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
pub(super) fn summaries_at(path: &Path) -> (Vec<Input>, bool) {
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
    pub(super) summaries: Vec<(String, SummaryFile)>,
    /// How many of them are new.
    pub(super) added: usize,
    /// Files that could not be read or were refused, and files skipped.
    pub(super) messages: Vec<Message>,
    /// The merge by the rule the worker was given (`None` when nothing changed).
    pub(super) merged: Option<(MergeRule, Result<Fleet, String>)>,
}

pub(super) fn error(text: String) -> Message {
    Message { level: Level::Error, text }
}

/// Reads `inputs` and merges them with `existing` (see [`accept`]), then by `rule`.
pub(super) fn read(inputs: Vec<Input>, existing: Vec<(String, SummaryFile)>, rule: MergeRule, obs: &JobObserver) -> Read {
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
pub(super) struct Accepted {
    /// The summaries kept: those before, then the new ones accepted.
    pub(super) summaries: Vec<(String, SummaryFile)>,
    /// How many of them are new.
    pub(super) added: usize,
    /// Why each refused file was refused.
    pub(super) refused: Vec<String>,
    /// The merge of them all as one fleet (`None` when it failed).
    pub(super) fleet: Option<Fleet>,
}

/// `existing` with `batch` after it, refusing each file of `batch` that holds a recording
/// already there or twice (equal checksums), in the merge's own words ([`fleet::duplicate`],
/// both files named) without a merge per file; then the merge of them all as one fleet,
/// refusing any file it still names.
pub(super) fn accept(existing: Vec<(String, SummaryFile)>, batch: Vec<(String, SummaryFile)>, rule: &MergeRule) -> Accepted {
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
