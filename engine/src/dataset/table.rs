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
pub fn parse(path: &str, text: &[u8], width: usize, unit: TimeUnit, warnings: &mut Vec<Warning>) -> Result<Rows> {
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

/// Counts skipped rows, to report each kind once with its first line.
#[derive(Default)]
struct Skipped {
    junk: Vec<usize>,
    junk_example: String,
    non_finite: Vec<usize>,
    duplicate: Vec<usize>,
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
            warnings.push(Warning::new(path, Some(first), format!("skipped {n} row{} with NaN or infinite values", plural(n))));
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
    let scale: i64 = match unit {
        TimeUnit::Nanoseconds => 1,
        TimeUnit::Seconds => 1_000_000_000,
    };
    let plain = field.bytes().all(|b| b.is_ascii_digit() || b == b'.') && field.bytes().filter(|&b| b == b'.').count() <= 1;
    if plain && !field.is_empty() {
        let (int, frac) = field.split_once('.').unwrap_or((field, ""));
        let int: i64 = if int.is_empty() { 0 } else { int.parse().ok()? };
        let mut ns = int.checked_mul(scale)?;
        let digits = if unit == TimeUnit::Seconds { 9 } else { 0 };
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
