//! Which samples train and which validate: one rule for the networks (trained in the helper)
//! and the static fits (in the engine), so that both record the same spans and checksums.

use std::ops::Range;

use crate::provenance::{span_sha256, DataSpan};
use crate::{Prepared, Sequence};

/// A stretch of one prepared sequence: samples `range`, intervals `range.start .. range.end − 1`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Span {
    /// Index of the sequence among those given.
    pub seq: usize,
    /// Samples of the aligned sequence.
    pub range: Range<usize>,
}

impl Span {
    /// Intervals (one value of each variant each) inside the span.
    pub fn intervals(&self) -> usize {
        self.range.len().saturating_sub(1)
    }
}

/// Splits sequences into training and validation spans. The first `n_train` of `prepared`
/// train; those after them, when any, validate whole and the training sequences train whole;
/// otherwise the first `train_span_s` seconds of each training sequence train and the rest
/// validates (both papers' split: 90 s).
pub fn split(prepared: &[Prepared], n_train: usize, train_span_s: f64) -> (Vec<Span>, Vec<Span>) {
    let mut train = Vec::new();
    let mut val = Vec::new();
    let explicit = prepared.len() > n_train;
    for (i, p) in prepared.iter().enumerate() {
        let n = p.aligned.len();
        if i >= n_train {
            val.push(Span { seq: i, range: 0..n });
        } else if explicit {
            train.push(Span { seq: i, range: 0..n });
        } else {
            let cut = p.aligned.time_s.partition_point(|&t| t < train_span_s).clamp(2, n);
            train.push(Span { seq: i, range: 0..cut });
            if n - cut > 1 {
                val.push(Span { seq: i, range: cut - 1..n });
            }
        }
    }
    (train, val)
}

/// The record of a span that `model.json` keeps: names, samples, times and the data's checksum.
pub fn data_span(seq: &Sequence, p: &Prepared, range: &Range<usize>) -> DataSpan {
    let a = &p.aligned;
    DataSpan {
        sequence: seq.name.clone(),
        source: seq.source.clone(),
        samples: [range.start, range.end],
        time_s: [a.time_s[range.start], a.time_s[range.end - 1]],
        sha256: span_sha256(&a.time_s, &a.gyro_raw, &a.acc_raw, a.truth.as_ref(), range.clone()),
    }
}
