//! Numeric text tables as EuRoC, TUM and spreadsheets write them: one timestamp and a fixed
//! number of values per row, comma- or white-space-separated.
//!
//! Hand-written rather than the `csv` crate: the rows are all numbers, and the rules for what
//! to skip (headers, spreadsheet junk, a truncated last line) need the raw line anyway.
//!
//! Read as a stream ([`Table`]): rows are parsed as their lines arrive, and the text is never held
//! whole. What reading holds besides the kept rows is bounded: one line of at most
//! [`MAX_LINE_BYTES`], split into at most the row's fields and [`EXTRA_FIELDS`] more, and the
//! first [`UNIT_SAMPLE_ROWS`] data lines while the time unit is settled. The kept rows' vectors
//! grow by doubling and are trimmed when the file ends, so memory while reading stays under twice
//! the parsed rows plus that constant.

mod fields;
mod time;

use std::collections::VecDeque;
use std::io::BufRead;

use crate::error::{Error, Result, Warning};

use fields::{classify, parse_f64, split, Class};
pub use time::{infer_unit, parse_time, TimeUnit};
use time::{settle_unit, UNIT_SAMPLE_ROWS};

/// Longest line of a table, bytes: a row of 17 numbers needs under 500, a header about as
/// much. A longer line is refused (binary data, or a row of runaway fields), not held.
pub const MAX_LINE_BYTES: usize = 64 << 10;

/// Fields a line may have beyond its row's (the timestamp and `width` values) before splitting
/// stops and the row is refused: a line of a million commas is never split into a million
/// fields.
pub const EXTRA_FIELDS: usize = 2;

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
    Table::new("", text).first_row_width().ok().flatten()
}

/// Parses `text` (the contents of `path`) into rows of one timestamp and `width` values: a
/// [`Table`] over the bytes (see [`Table::parse`]).
pub fn parse(path: &str, text: &[u8], width: usize, unit: TimeUnit, warnings: &mut Vec<Warning>) -> Result<Rows> {
    Table::new(path, text).parse(width, unit, warnings)
}

/// One line of a table as read: its 1-based number, its text (`\r` and surrounding white space
/// trimmed), and whether a newline ended it (only the last line of a file may lack one).
#[derive(Debug, Default)]
struct Line {
    number: usize,
    text: String,
    terminated: bool,
}

/// A numeric text table read as a stream from `reader` (`path` names it in messages): lines are
/// read one at a time, at most [`MAX_LINE_BYTES`] each, and comment and junk lines are counted,
/// not kept.
pub struct Table<R> {
    path: String,
    reader: R,
    /// The line being read.
    buf: Vec<u8>,
    /// Lines read so far, blank ones included.
    line_number: usize,
    /// Data lines read ahead of [`Table::parse`] (the first row's width, the time unit's sample).
    ahead: VecDeque<Line>,
    skipped: Skipped,
    /// Fields a data row has, once [`Table::parse`] knows: words an overlong line's error.
    fields: Option<usize>,
}

impl<R: BufRead> Table<R> {
    /// A table to read from `reader`.
    pub fn new(path: &str, reader: R) -> Table<R> {
        Table {
            path: path.to_string(),
            reader,
            buf: Vec::new(),
            line_number: 0,
            ahead: VecDeque::new(),
            skipped: Skipped::default(),
            fields: None,
        }
    }

    /// Reads the next non-blank line from the reader into `line` (its text's buffer reused);
    /// `false` at the end.
    fn read_line(&mut self, line: &mut Line) -> Result<bool> {
        loop {
            self.buf.clear();
            let terminated = loop {
                let available = match self.reader.fill_buf() {
                    Ok(bytes) => bytes,
                    Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                    Err(e) => return Err(Error::file(&self.path, e.to_string())),
                };
                if available.is_empty() {
                    break false;
                }
                let room = MAX_LINE_BYTES + 1 - self.buf.len();
                let (taken, newline) = match memchr::memchr(b'\n', &available[..available.len().min(room)]) {
                    Some(i) => (i, true),
                    None => (available.len().min(room), false),
                };
                self.buf.extend_from_slice(&available[..taken]);
                self.reader.consume(taken + usize::from(newline));
                if newline {
                    break true;
                }
                if self.buf.len() > MAX_LINE_BYTES {
                    return Err(self.overlong());
                }
            };
            if !terminated && self.buf.is_empty() {
                return Ok(false);
            }
            self.line_number += 1;
            let raw = self.buf.strip_suffix(b"\r").unwrap_or(&self.buf);
            // Invalid UTF-8 comes out as an empty-looking junk line rather than an error, so
            // that binary garbage is reported.
            let text = std::str::from_utf8(raw).unwrap_or("\u{fffd}").trim();
            if !text.is_empty() {
                line.number = self.line_number;
                line.text.clear();
                line.text.push_str(text);
                line.terminated = terminated;
                return Ok(true);
            }
            if !terminated {
                return Ok(false);
            }
        }
    }

    /// Why the line being read is refused: past [`MAX_LINE_BYTES`], with the fields seen in it.
    fn overlong(&self) -> Error {
        let line = self.line_number + 1;
        let text = String::from_utf8_lossy(&self.buf);
        let seen = split(&text).count();
        match self.fields {
            Some(fields) if seen > fields + EXTRA_FIELDS => Error::parse(
                &self.path,
                line,
                format!(
                    "expected {fields} fields, found more than {} (a line longer than {} bytes): not a row of this table",
                    fields + EXTRA_FIELDS,
                    MAX_LINE_BYTES
                ),
            ),
            _ => Error::parse(
                &self.path,
                line,
                format!(
                    "a line longer than {MAX_LINE_BYTES} bytes ({seen} field{} in its first {MAX_LINE_BYTES}): not a text table of numbers (binary data?)",
                    if seen == 1 { "" } else { "s" }
                ),
            ),
        }
    }

    /// Reads the next data line (a first field that is a number, and some other field) into
    /// `line`, comment lines dropped and junk lines counted on the way; read-ahead lines first.
    /// `false` at the end.
    fn next_data(&mut self, line: &mut Line) -> Result<bool> {
        if let Some(ahead) = self.ahead.pop_front() {
            *line = ahead;
            return Ok(true);
        }
        while self.read_line(line)? {
            match classify(&line.text) {
                Class::Comment => {}
                Class::Junk => self.skipped.junk(line.number, &line.text),
                Class::Data => return Ok(true),
            }
        }
        Ok(false)
    }

    /// Reads ahead until `n` data lines wait (fewer at the end of the file).
    fn read_ahead(&mut self, n: usize) -> Result<()> {
        let mut read = VecDeque::new();
        std::mem::swap(&mut read, &mut self.ahead);
        while read.len() < n {
            let mut line = Line::default();
            if !self.next_data(&mut line)? {
                break;
            }
            read.push_back(line);
        }
        self.ahead = read;
        Ok(())
    }

    /// How many fields the first data row has (`None` for a table without one): tells 17-column
    /// state files from 8-column poses. Reads only up to that row.
    pub fn first_row_width(&mut self) -> Result<Option<usize>> {
        self.read_ahead(1)?;
        Ok(self.ahead.front().map(|line| split(&line.text).take(MAX_LINE_BYTES).count()))
    }

    /// Parses the table into rows of one timestamp and `width` values.
    ///
    /// Skipped with a warning: comment/header lines (`#`, `%`, or a first field that is not a
    /// number), rows whose values are all empty (spreadsheet junk), rows with a NaN or infinite
    /// value, and a truncated last line. Refused with file, line and reason: text in a number
    /// field of a data row, a data row with the wrong number of fields (splitting stops
    /// [`EXTRA_FIELDS`] past the row's), a line longer than [`MAX_LINE_BYTES`], a file with no
    /// data row, and whatever error the reader gives (a zip entry's cap, a corrupt entry).
    /// Duplicate timestamps keep the first row (warned); a timestamp that goes backwards is
    /// refused. [`TimeUnit::NanosecondsOrInferred`] first settles the unit from the stamps of
    /// the first [`UNIT_SAMPLE_ROWS`] rows (see [`infer_unit`]).
    pub fn parse(mut self, width: usize, unit: TimeUnit, warnings: &mut Vec<Warning>) -> Result<Rows> {
        let expected = width + 1;
        self.fields = Some(expected);
        let unit = match unit {
            TimeUnit::NanosecondsOrInferred => {
                self.read_ahead(UNIT_SAMPLE_ROWS)?;
                settle_unit(&self.path, &self.ahead, warnings)?
            }
            unit => unit,
        };
        let path = self.path.clone();
        let mut rows = Rows { width, ..Rows::default() };
        // One line buffer for the whole table, fields parsed as they are split: no allocation per row.
        let mut line = Line::default();
        while self.next_data(&mut line)? {
            let line_no = line.number;
            let start = rows.values.len();
            let (mut found, mut first, mut finite) = (0, "", true);
            // The first field that is not a number (index, text): reported once the count is right.
            let mut text: Option<(usize, &str)> = None;
            for field in split(&line.text).take(expected + EXTRA_FIELDS + 1) {
                if found == 0 {
                    first = field;
                } else if found < expected && text.is_none() {
                    match parse_f64(field) {
                        Some(v) => {
                            finite &= v.is_finite();
                            rows.values.push(v);
                        }
                        None => text = Some((found, field)),
                    }
                }
                found += 1;
            }
            if found != expected {
                rows.values.truncate(start);
                if !line.terminated && found < expected {
                    warnings.push(Warning::new(
                        &path,
                        Some(line_no),
                        format!("truncated last line ({found} of {expected} fields): skipped"),
                    ));
                    continue;
                }
                let found =
                    if found > expected + EXTRA_FIELDS { format!("more than {}", expected + EXTRA_FIELDS) } else { found.to_string() };
                return Err(Error::parse(&path, line_no, format!("expected {expected} fields, found {found}")));
            }
            let timestamp_ns =
                parse_time(first, unit).ok_or_else(|| Error::parse(&path, line_no, format!("timestamp `{first}` is not a valid time")))?;
            if let Some((index, field)) = text {
                return Err(Error::parse(&path, line_no, format!("field {} (`{field}`) is not a number", index + 1)));
            }
            if !finite {
                rows.values.truncate(start);
                self.skipped.non_finite(line_no);
                continue;
            }
            if let Some(&last) = rows.timestamp_ns.last() {
                if timestamp_ns == last {
                    rows.values.truncate(start);
                    self.skipped.duplicate(line_no);
                    continue;
                }
                if timestamp_ns < last {
                    return Err(Error::parse(
                        &path,
                        line_no,
                        format!(
                            "timestamp {timestamp_ns} ns goes back {:.6} s from the previous row: timestamps must increase",
                            (last - timestamp_ns) as f64 * 1e-9
                        ),
                    ));
                }
            }
            rows.timestamp_ns.push(timestamp_ns);
            rows.lines.push(u32::try_from(line_no).unwrap_or(u32::MAX));
        }
        std::mem::take(&mut self.skipped).report(&path, warnings);
        if rows.is_empty() {
            return Err(Error::file(&path, format!("no data rows (expected a timestamp and {width} numbers per row)")));
        }
        rows.timestamp_ns.shrink_to_fit();
        rows.values.shrink_to_fit();
        rows.lines.shrink_to_fit();
        Ok(rows)
    }
}

/// Counts skipped rows, to report each kind once with its first lines (a bounded record: a
/// file of a billion junk lines costs no more than one of ten).
#[derive(Default)]
struct Skipped {
    junk: LineList,
    junk_example: String,
    non_finite: LineList,
    duplicate: LineList,
}

/// The first [`LISTED_LINES`] line numbers of a kind, and how many there were in all.
#[derive(Default)]
struct LineList {
    first: Vec<usize>,
    count: usize,
}

impl LineList {
    fn push(&mut self, line: usize) {
        if self.first.len() < LISTED_LINES {
            self.first.push(line);
        }
        self.count += 1;
    }
    /// As [`list_lines`] writes them.
    fn list(&self) -> String {
        let mut text = self.first.iter().map(usize::to_string).collect::<Vec<_>>().join(", ");
        if self.count > self.first.len() {
            text.push_str(&format!(", … ({} in all)", self.count));
        }
        text
    }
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
        if self.junk.count == 0 {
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
        if let Some(&first) = self.junk.first.first() {
            let n = self.junk.count;
            warnings.push(Warning::new(
                path,
                Some(first),
                format!("skipped {n} line{} that are not data rows (first: `{}`)", plural(n), self.junk_example),
            ));
        }
        if let Some(&first) = self.non_finite.first.first() {
            let n = self.non_finite.count;
            warnings.push(Warning::new(
                path,
                Some(first),
                format!("skipped {n} row{} with NaN or infinite values (line{} {})", plural(n), plural(n), self.non_finite.list()),
            ));
        }
        if let Some(&first) = self.duplicate.first.first() {
            let n = self.duplicate.count;
            warnings.push(Warning::new(path, Some(first), format!("skipped {n} row{} repeating the previous timestamp", plural(n))));
        }
    }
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

    #[test]
    fn runaway_lines_are_refused_without_being_held() {
        // A line of commas: refused at its row's width + EXTRA_FIELDS fields, and past
        // MAX_LINE_BYTES without reading the rest.
        let mut w = Vec::new();
        let err = parse("f.csv", b"1,2,3\n2,1,1,1,1,1,1,1\n", 2, TimeUnit::Nanoseconds, &mut w).expect_err("too many fields");
        assert_eq!(err.to_string(), "f.csv:2: expected 3 fields, found more than 5");
        let commas = vec![b','; 3 * MAX_LINE_BYTES];
        let err = parse("f.csv", &commas, 6, TimeUnit::NanosecondsOrInferred, &mut w).expect_err("runaway fields");
        assert!(err.to_string().starts_with("f.csv:1: expected 7 fields, found more than 9"), "{err}");
        let nul = vec![0u8; 3 * MAX_LINE_BYTES];
        let err = parse("f.csv", &nul, 6, TimeUnit::Nanoseconds, &mut w).expect_err("binary");
        assert!(err.to_string().contains("longer than 65536 bytes") && err.to_string().contains("binary data"), "{err}");
        // A line just under the limit is still read (as junk here).
        let mut text = b"1,2,3\n2,3,4\n#".to_vec();
        text.extend(std::iter::repeat_n(b'x', MAX_LINE_BYTES - 1));
        text.extend(b"\n3,4,5\n");
        assert_eq!(parse("f.csv", &text, 2, TimeUnit::Nanoseconds, &mut w).expect("parses").len(), 3);
    }

    #[test]
    fn skipped_lines_are_counted_not_kept() {
        let mut text = String::from("1,1\n");
        for _ in 0..50 {
            text.push_str("1,1\n");
        }
        text.push_str("2,2\n");
        let mut w = Vec::new();
        let rows = parse("f.csv", text.as_bytes(), 1, TimeUnit::Nanoseconds, &mut w).expect("parses");
        assert_eq!(rows.len(), 2);
        assert_eq!(w.len(), 1);
        assert_eq!(w[0].to_string(), "f.csv:2: skipped 50 rows repeating the previous timestamp");
        let mut text = String::from("1,1\n");
        for k in 0..30 {
            text.push_str(&format!("{},nan\n", k + 2));
        }
        let err = parse("f.csv", format!("{text}40,1\n").as_bytes(), 1, TimeUnit::Nanoseconds, &mut w).map(|r| r.len());
        assert_eq!(err.expect("parses"), 2);
        assert!(w.last().expect("warned").message.ends_with("lines 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, … (30 in all))"), "{:?}", w.last());
    }

    #[test]
    fn a_stream_reads_like_its_bytes() {
        let text = b"#t,a\n1,5\n\n2,6\r\n3,7";
        let reader = std::io::BufReader::with_capacity(3, &text[..]);
        let mut table = Table::new("s.csv", reader);
        assert_eq!(table.first_row_width().expect("reads"), Some(2));
        let rows = table.parse(1, TimeUnit::Nanoseconds, &mut Vec::new()).expect("parses");
        assert_eq!(rows.timestamp_ns, [1, 2, 3]);
        assert_eq!(rows.lines, [2, 4, 5]);
    }
}
