//! Numeric text tables as EuRoC, TUM and spreadsheets write them: one timestamp and a fixed
//! number of values per row, comma- or white-space-separated.
//!
//! Hand-written rather than the `csv` crate: the rows are all numbers, and the rules for what
//! to skip (headers, spreadsheet junk, a truncated last line) need the raw line anyway.

use crate::error::{Error, Result, Warning};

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

/// Rows of a numeric table: timestamps apart, values row-major.
#[derive(Debug, Default)]
pub struct Rows {
    /// First column of each kept row, in nanoseconds.
    pub timestamp_ns: Vec<i64>,
    /// `width` values of each kept row, one after the other.
    pub values: Vec<f64>,
    /// Values per row (the timestamp not counted).
    pub width: usize,
    /// 1-based source line of each kept row.
    pub lines: Vec<u32>,
}

impl Rows {
    /// Number of kept rows.
    pub fn len(&self) -> usize {
        self.timestamp_ns.len()
    }
    /// Whether no row was kept.
    pub fn is_empty(&self) -> bool {
        self.timestamp_ns.is_empty()
    }
    /// The values of row `i`.
    pub fn row(&self, i: usize) -> &[f64] {
        &self.values[i * self.width..(i + 1) * self.width]
    }
    /// Keeps the rows whose values pass `keep`; returns the source lines of those dropped.
    pub fn retain(&mut self, mut keep: impl FnMut(&[f64]) -> bool) -> Vec<u32> {
        let width = self.width;
        let mut dropped = Vec::new();
        let mut kept = 0;
        for i in 0..self.len() {
            if keep(&self.values[i * width..(i + 1) * width]) {
                self.timestamp_ns[kept] = self.timestamp_ns[i];
                self.lines[kept] = self.lines[i];
                self.values.copy_within(i * width..(i + 1) * width, kept * width);
                kept += 1;
            } else {
                dropped.push(self.lines[i]);
            }
        }
        self.timestamp_ns.truncate(kept);
        self.lines.truncate(kept);
        self.values.truncate(kept * width);
        dropped
    }
}

/// How many fields the first data row has: tells 17-column state files from 8-column poses.
pub fn first_row_width(text: &[u8]) -> Option<usize> {
    lines(text).find_map(|(_, line)| {
        let fields: Vec<&str> = split(line).collect();
        let numeric = fields.first().is_some_and(|f| parse_f64(f).is_some());
        numeric.then_some(fields.len())
    })
}

/// Parses `text` (the contents of `path`) into rows of one timestamp and `width` values.
///
/// Skipped with a warning: comment/header lines (`#`, `%`, or a first field that is not a
/// number), rows whose values are all empty (spreadsheet junk), rows with a NaN or infinite
/// value, and a truncated last line. Refused with file, line and reason: text in a number
/// field of a data row, a data row with the wrong number of fields, a file with no data row.
/// Duplicate timestamps keep the first row (warned); a timestamp that goes backwards is refused.
/// [`TimeUnit::NanosecondsOrInferred`] first settles the unit from the stamps (see [`infer_unit`]).
pub fn parse(path: &str, text: &[u8], width: usize, unit: TimeUnit, warnings: &mut Vec<Warning>) -> Result<Rows> {
    let unit = match unit {
        TimeUnit::NanosecondsOrInferred => settle_unit(path, text, warnings)?,
        unit => unit,
    };
    let mut rows = Rows {
        width,
        timestamp_ns: Vec::with_capacity(text.len() / 64),
        values: Vec::with_capacity(text.len() / 64 * width),
        lines: Vec::with_capacity(text.len() / 64),
    };
    let mut skipped = Skipped::default();
    let total_lines = text.split(|&b| b == b'\n').count();
    let mut fields: Vec<&str> = Vec::with_capacity(width + 1);
    for (line_no, line) in lines(text) {
        fields.clear();
        fields.extend(split(line));
        let Some(first) = fields.first() else { continue };
        if first.starts_with('#') || first.starts_with('%') {
            continue;
        }
        if first.is_empty() || parse_f64(first).is_none() {
            skipped.junk(line_no, line);
            continue;
        }
        if fields[1..].iter().all(|f| f.is_empty()) {
            skipped.junk(line_no, line);
            continue;
        }
        if fields.len() != width + 1 {
            let is_last = line_no + 1 >= total_lines && !text.ends_with(b"\n");
            if is_last && fields.len() < width + 1 {
                warnings.push(Warning::new(
                    path,
                    Some(line_no),
                    format!("truncated last line ({} of {} fields): skipped", fields.len(), width + 1),
                ));
                continue;
            }
            return Err(Error::parse(path, line_no, format!("expected {} fields, found {}", width + 1, fields.len())));
        }
        let timestamp_ns =
            parse_time(first, unit).ok_or_else(|| Error::parse(path, line_no, format!("timestamp `{first}` is not a valid time")))?;
        let start = rows.values.len();
        let mut finite = true;
        for (column, field) in fields[1..].iter().enumerate() {
            match parse_f64(field) {
                Some(v) => {
                    finite &= v.is_finite();
                    rows.values.push(v);
                }
                None => {
                    return Err(Error::parse(path, line_no, format!("field {} (`{field}`) is not a number", column + 2)));
                }
            }
        }
        if !finite {
            rows.values.truncate(start);
            skipped.non_finite(line_no);
            continue;
        }
        if let Some(&last) = rows.timestamp_ns.last() {
            if timestamp_ns == last {
                rows.values.truncate(start);
                skipped.duplicate(line_no);
                continue;
            }
            if timestamp_ns < last {
                return Err(Error::parse(
                    path,
                    line_no,
                    format!(
                        "timestamp {timestamp_ns} ns goes back {:.6} s from the previous row: timestamps must increase",
                        (last - timestamp_ns) as f64 * 1e-9
                    ),
                ));
            }
        }
        rows.timestamp_ns.push(timestamp_ns);
        rows.lines.push(line_no as u32);
    }
    skipped.report(path, warnings);
    if rows.is_empty() {
        return Err(Error::file(path, format!("no data rows (expected a timestamp and {width} numbers per row)")));
    }
    Ok(rows)
}

/// How many data rows [`settle_unit`] looks at: enough for a robust median step.
const UNIT_SAMPLE_ROWS: usize = 1000;

/// The unit of a file declaring nanoseconds, from its first data rows (see [`infer_unit`]);
/// a conversion is warned, an ambiguous file refused.
fn settle_unit(path: &str, text: &[u8], warnings: &mut Vec<Warning>) -> Result<TimeUnit> {
    let mut stamps: Vec<(usize, &str, f64)> = Vec::new();
    for (line_no, line) in lines(text) {
        let mut fields = split(line);
        let Some(first) = fields.next() else { continue };
        let Some(value) = parse_f64(first).filter(|v| v.is_finite()) else { continue };
        if fields.all(|f| f.is_empty()) {
            continue;
        }
        stamps.push((line_no, first, value));
        if stamps.len() == UNIT_SAMPLE_ROWS {
            break;
        }
    }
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

/// Counts skipped rows, to report each kind once with its first line.
#[derive(Default)]
struct Skipped {
    junk: Vec<usize>,
    junk_example: String,
    non_finite: Vec<usize>,
    duplicate: Vec<usize>,
}

/// At most this many line numbers are listed in one warning.
const LISTED_LINES: usize = 10;

/// `2, 5, 9` (or `2, 5, 9, … (40 in all)` past [`LISTED_LINES`]).
pub fn list_lines(lines: impl IntoIterator<Item = usize>) -> String {
    let lines: Vec<usize> = lines.into_iter().collect();
    let mut text = lines.iter().take(LISTED_LINES).map(usize::to_string).collect::<Vec<_>>().join(", ");
    if lines.len() > LISTED_LINES {
        text.push_str(&format!(", … ({} in all)", lines.len()));
    }
    text
}

impl Skipped {
    fn junk(&mut self, line: usize, text: &str) {
        if self.junk.is_empty() {
            self.junk_example = text.chars().take(40).collect();
        }
        self.junk.push(line);
    }
    fn non_finite(&mut self, line: usize) {
        self.non_finite.push(line);
    }
    fn duplicate(&mut self, line: usize) {
        self.duplicate.push(line);
    }
    fn report(self, path: &str, warnings: &mut Vec<Warning>) {
        let plural = |n: usize| if n == 1 { "" } else { "s" };
        if let Some(&first) = self.junk.first() {
            let n = self.junk.len();
            warnings.push(Warning::new(
                path,
                Some(first),
                format!("skipped {n} line{} that are not data rows (first: `{}`)", plural(n), self.junk_example),
            ));
        }
        if let Some(&first) = self.non_finite.first() {
            let n = self.non_finite.len();
            warnings.push(Warning::new(
                path,
                Some(first),
                format!(
                    "skipped {n} row{} with NaN or infinite values (line{} {})",
                    plural(n),
                    plural(n),
                    list_lines(self.non_finite.iter().copied())
                ),
            ));
        }
        if let Some(&first) = self.duplicate.first() {
            let n = self.duplicate.len();
            warnings.push(Warning::new(path, Some(first), format!("skipped {n} row{} repeating the previous timestamp", plural(n))));
        }
    }
}

/// Lines with their 1-based numbers, `\r` trimmed, blank lines dropped. Invalid UTF-8 lines
/// come out as an empty-looking junk line rather than an error, so binary garbage is reported.
fn lines(text: &[u8]) -> impl Iterator<Item = (usize, &str)> {
    text.split(|&b| b == b'\n').enumerate().filter_map(|(i, raw)| {
        let raw = raw.strip_suffix(b"\r").unwrap_or(raw);
        let line = std::str::from_utf8(raw).unwrap_or("\u{fffd}").trim();
        (!line.is_empty()).then_some((i + 1, line))
    })
}

/// Fields of a line: commas if it has any, white space otherwise (runs of it count once).
fn split(line: &str) -> impl Iterator<Item = &str> {
    let comma = line.contains(',');
    line.split(move |c: char| if comma { c == ',' } else { c == ' ' || c == '\t' }).map(str::trim).filter(move |f| comma || !f.is_empty())
}

fn parse_f64(field: &str) -> Option<f64> {
    let field = field.trim();
    let first = *field.as_bytes().first()?;
    // `str::parse` also accepts "inf" and "nan"; only those spellings are let through as numbers,
    // so a word such as "infinity-ish" is still text in a number field.
    if !(first.is_ascii_digit() || matches!(first, b'-' | b'+' | b'.')) {
        return match field.to_ascii_lowercase().as_str() {
            "nan" | "inf" | "infinity" => field.parse().ok(),
            _ => None,
        };
    }
    field.parse().ok()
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timestamps_parse_exactly() {
        assert_eq!(parse_time("1403715273262142976", TimeUnit::Nanoseconds), Some(1403715273262142976));
        assert_eq!(parse_time("1.40363657975856E+018", TimeUnit::Nanoseconds), Some(1403636579758560000));
        assert_eq!(parse_time("1403715274.30214", TimeUnit::Seconds), Some(1403715274302140000));
        assert_eq!(parse_time("1403715274.302140001", TimeUnit::Seconds), Some(1403715274302140001));
        assert_eq!(parse_time("12", TimeUnit::Seconds), Some(12_000_000_000));
        assert_eq!(parse_time("x", TimeUnit::Seconds), None);
        assert_eq!(parse_time("-5", TimeUnit::Seconds), None);
    }

    #[test]
    fn units_follow_magnitude_and_spacing() {
        assert_eq!(parse_time("1403715524402140", TimeUnit::Microseconds), Some(1403715524402140000));
        assert_eq!(parse_time("1403715524402140.5", TimeUnit::Microseconds), Some(1403715524402140500));
        // EuRoC nanoseconds at 200 Hz, and a clock started at 0.
        assert_eq!(infer_unit(1.40371552440214e18, 5e6), Ok(TimeUnit::Nanoseconds));
        assert_eq!(infer_unit(0.0, 5e6), Ok(TimeUnit::Nanoseconds));
        // Seconds and microseconds at 200 Hz and at 20 Hz.
        assert_eq!(infer_unit(1403715524.40214, 0.005), Ok(TimeUnit::Seconds));
        assert_eq!(infer_unit(12.5, 0.05), Ok(TimeUnit::Seconds));
        assert_eq!(infer_unit(1.40371552440214e15, 5000.0), Ok(TimeUnit::Microseconds));
        assert_eq!(infer_unit(1.40371552440214e15, 50_000.0), Ok(TimeUnit::Microseconds));
        // A 10 Hz microsecond epoch clock is also a 10 kHz nanosecond one: refused.
        let err = infer_unit(1.40371552440214e15, 100_000.0).expect_err("ambiguous");
        assert!(err.contains("microseconds since 1970 at 10.0 Hz"), "{err}");
        // No unit gives a sample interval: the declared one.
        assert_eq!(infer_unit(1.0, 7.0), Ok(TimeUnit::Nanoseconds));

        let mut w = Vec::new();
        let rows =
            parse("f.csv", b"#t [ns],a\r\n1403715524.402140,1\r\n1403715524.407140,2\r\n", 1, TimeUnit::NanosecondsOrInferred, &mut w)
                .expect("parses");
        assert_eq!(rows.timestamp_ns, [1403715524402140000, 1403715524407140000]);
        assert_eq!(w.len(), 1, "{w:?}");
        assert_eq!(w[0].line, Some(2));
        assert!(w[0].message.starts_with("timestamps are in seconds"), "{}", w[0]);
    }

    #[test]
    fn retain_drops_rows_and_returns_their_lines() {
        let mut rows = parse("f.csv", b"1,1\n2,50\n3,2\n4,60\n", 1, TimeUnit::Nanoseconds, &mut Vec::new()).expect("parses");
        assert_eq!(rows.retain(|r| r[0] < 10.0), [2, 4]);
        assert_eq!(
            (rows.timestamp_ns.as_slice(), rows.values.as_slice(), rows.lines.as_slice()),
            ([1, 3].as_slice(), [1.0, 2.0].as_slice(), [1, 3].as_slice())
        );
        assert_eq!(list_lines(1..=12), "1, 2, 3, 4, 5, 6, 7, 8, 9, 10, … (12 in all)");
    }

    #[test]
    fn skips_headers_and_junk_and_refuses_text() {
        let text = b"#t,a,b\n1,2,3\n2,4,5\n,,\nStep: 0.005,,\n3,nan,1\n";
        let mut w = Vec::new();
        let rows = parse("f.csv", text, 2, TimeUnit::Nanoseconds, &mut w).expect("parses");
        assert_eq!(rows.len(), 2);
        assert_eq!(rows.row(1), &[4.0, 5.0]);
        assert_eq!(w.len(), 2, "{w:?}");
        assert_eq!(w[0].line, Some(4));
        assert_eq!(w[1].line, Some(6));

        let err = parse("f.csv", b"1,2,3\n2,x,5\n", 2, TimeUnit::Nanoseconds, &mut w).expect_err("text in a number");
        assert_eq!(err.to_string(), "f.csv:2: field 2 (`x`) is not a number");
        let err = parse("f.csv", b"1,2,3\n2,3\n3,4,5\n", 2, TimeUnit::Nanoseconds, &mut w).expect_err("short row");
        assert_eq!(err.to_string(), "f.csv:2: expected 3 fields, found 2");
        let err = parse("f.csv", b"2,2,3\n1,3,4\n", 2, TimeUnit::Nanoseconds, &mut w).expect_err("backwards");
        assert!(err.to_string().starts_with("f.csv:2: timestamp 1 ns goes back"), "{err}");
    }

    #[test]
    fn truncated_last_line_and_duplicates_are_warned() {
        let mut w = Vec::new();
        let rows = parse("f.csv", b"1,2,3\n1,2,3\n2,3,4\n3,4", 2, TimeUnit::Nanoseconds, &mut w).expect("parses");
        assert_eq!(rows.len(), 2);
        assert_eq!(w.len(), 2, "{w:?}");
    }
}
