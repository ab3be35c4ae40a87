//! The first column: its unit, declared or inferred from the stamps' magnitude and spacing,
//! and timestamps parsed exactly to the nanosecond.

use std::collections::VecDeque;

use crate::error::{Error, Result, Warning};

use super::fields::{parse_f64, split};
use super::Line;

/// Unit of the first column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TimeUnit {
    /// EuRoC: integer nanoseconds (or a spreadsheet's `1.40363657975856E+018`).
    Nanoseconds,
    /// TUM: decimal seconds.
    Seconds,
    /// Integer (or decimal) microseconds.
    Microseconds,
    /// Declared nanoseconds (EuRoC's `#timestamp [ns]`), unless the stamps' magnitude and
    /// spacing say seconds or microseconds: then converted, with a warning naming the unit
    /// (files rewritten by other tools keep the header but not the unit). See [`infer_unit`].
    NanosecondsOrInferred,
}

/// How many data rows [`settle_unit`] looks at: enough for a robust median step.
pub(super) const UNIT_SAMPLE_ROWS: usize = 1000;

/// The unit of a file declaring nanoseconds, from its first data rows (see [`infer_unit`]);
/// a conversion is warned, an ambiguous file refused.
pub(super) fn settle_unit(path: &str, ahead: &VecDeque<Line>, warnings: &mut Vec<Warning>) -> Result<TimeUnit> {
    let stamps: Vec<(usize, &str, f64)> = ahead
        .iter()
        .filter_map(|line| {
            let first = split(&line.text).next()?;
            parse_f64(first).filter(|v| v.is_finite()).map(|value| (line.number, first, value))
        })
        .collect();
    let mut steps: Vec<f64> = stamps.windows(2).map(|w| w[1].2 - w[0].2).collect();
    if steps.is_empty() {
        return Ok(TimeUnit::Nanoseconds);
    }
    let mid = steps.len() / 2;
    let step = *steps.select_nth_unstable_by(mid, f64::total_cmp).1;
    let (line, first, value) = stamps[0];
    // A step as written, without the digits f64 invents at 1.4e9 s.
    let step_text = ((step * 1e6).round() / 1e6).to_string();
    match infer_unit(value, step) {
        Ok(TimeUnit::Nanoseconds) => Ok(TimeUnit::Nanoseconds),
        Ok(unit) => {
            let (name, seconds) = if unit == TimeUnit::Seconds { ("seconds", step) } else { ("microseconds", step * 1e-6) };
            warnings.push(Warning::new(
                path,
                Some(line),
                format!(
                    "timestamps are in {name}, not the nanoseconds EuRoC files declare (first `{first}`, median step {step_text} = {:.0} Hz): converted to nanoseconds",
                    1.0 / seconds
                ),
            ));
            Ok(unit)
        }
        Err(reason) => {
            Err(Error::parse(path, line, format!("cannot tell the timestamps' unit (first `{first}`, median step {step_text}): {reason}")))
        }
    }
}

/// The unit of timestamps declared as nanoseconds, from the first stamp's value and the median
/// step between stamps (both as written in the file).
///
/// Nanoseconds stand while their step is a plausible sample interval (100 µs to 10 s). Otherwise
/// microseconds or seconds are taken where their step is one of 100 µs to 1 s (1 Hz to 10 kHz;
/// the two ranges exclude each other), and nanoseconds stay where neither fits. Refused as
/// ambiguous: a step plausible in nanoseconds and in microseconds where only microseconds date
/// the first stamp to 2000–2100 (a microsecond epoch clock at 1–10 Hz, or a nanosecond clock
/// at 1–10 kHz running for weeks).
pub fn infer_unit(first: f64, median_step: f64) -> std::result::Result<TimeUnit, String> {
    let interval = |step_s: f64, lo: f64, hi: f64| (lo..=hi).contains(&step_s);
    let epoch = |t_s: f64| (9.46e8..=4.1e9).contains(&t_s);
    if median_step <= 0.0 {
        return Ok(TimeUnit::Nanoseconds);
    }
    let as_us = interval(median_step * 1e-6, 1e-4, 1.0);
    if interval(median_step * 1e-9, 1e-4, 10.0) {
        if as_us && epoch(first * 1e-6) && !epoch(first * 1e-9) {
            return Err(format!(
                "nanoseconds at {:.0} Hz or microseconds since 1970 at {:.1} Hz; rewrite them in nanoseconds",
                1e9 / median_step,
                1e6 / median_step
            ));
        }
        return Ok(TimeUnit::Nanoseconds);
    }
    if as_us {
        Ok(TimeUnit::Microseconds)
    } else if interval(median_step, 1e-4, 1.0) {
        Ok(TimeUnit::Seconds)
    } else {
        Ok(TimeUnit::Nanoseconds)
    }
}

/// Parses a timestamp exactly: integer nanoseconds, decimal seconds (digits after the point
/// kept to the nanosecond, not rounded through f64), or scientific notation.
pub fn parse_time(field: &str, unit: TimeUnit) -> Option<i64> {
    let field = field.trim();
    let (scale, digits): (i64, usize) = match unit {
        TimeUnit::Nanoseconds | TimeUnit::NanosecondsOrInferred => (1, 0),
        TimeUnit::Microseconds => (1_000, 3),
        TimeUnit::Seconds => (1_000_000_000, 9),
    };
    let plain = field.bytes().all(|b| b.is_ascii_digit() || b == b'.') && field.bytes().filter(|&b| b == b'.').count() <= 1;
    if plain && !field.is_empty() {
        let (int, frac) = field.split_once('.').unwrap_or((field, ""));
        let int: i64 = if int.is_empty() { 0 } else { int.parse().ok()? };
        let mut ns = int.checked_mul(scale)?;
        let kept = &frac[..frac.len().min(digits)];
        if !kept.is_empty() {
            let frac_ns: i64 = kept.parse().ok()?;
            ns = ns.checked_add(frac_ns * 10i64.pow((digits - kept.len()) as u32))?;
        }
        return Some(ns);
    }
    let value: f64 = field.parse().ok()?;
    let ns = value * scale as f64;
    (0.0..9.2e18).contains(&ns).then(|| ns.round() as i64)
}
