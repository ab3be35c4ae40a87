//! What a line of a table holds: a comment, junk or data, and its fields split and parsed as
//! numbers.

/// What a line of a table is, whatever the table's width and time unit.
pub(super) enum Class {
    /// A header or comment: a first field starting with `#` or `%`.
    Comment,
    /// Not a data row: a first field that is not a number, or no other non-empty field.
    Junk,
    Data,
}

pub(super) fn classify(text: &str) -> Class {
    let mut fields = split(text);
    let Some(first) = fields.next() else { return Class::Comment };
    if first.starts_with('#') || first.starts_with('%') {
        Class::Comment
    } else if first.is_empty() || parse_f64(first).is_none() || fields.all(|f| f.is_empty()) {
        Class::Junk
    } else {
        Class::Data
    }
}

/// Fields of a line: commas if it has any, white space otherwise (runs of it count once).
pub(super) fn split(line: &str) -> Fields<'_> {
    Fields { rest: Some(line), comma: memchr::memchr(b',', line.as_bytes()).is_some() }
}

/// The fields of a line, trimmed, as [`split`] finds them: a search for the separator byte per
/// field (memchr for commas) rather than a predicate called per character.
pub(super) struct Fields<'a> {
    /// What is left of the line; `None` after its last field.
    rest: Option<&'a str>,
    comma: bool,
}

impl<'a> Iterator for Fields<'a> {
    type Item = &'a str;
    fn next(&mut self) -> Option<&'a str> {
        loop {
            let rest = self.rest?;
            let at = if self.comma { memchr::memchr(b',', rest.as_bytes()) } else { memchr::memchr2(b' ', b'\t', rest.as_bytes()) };
            // The separators are ASCII, so both sides of one are whole UTF-8.
            let (field, tail) = match at {
                Some(i) => (&rest[..i], Some(&rest[i + 1..])),
                None => (rest, None),
            };
            self.rest = tail;
            let field = field.trim();
            if self.comma || !field.is_empty() {
                return Some(field);
            }
        }
    }
}

pub(super) fn parse_f64(field: &str) -> Option<f64> {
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
    // lexical's correctly rounded parse: the same values as `str::parse`, in about half its time.
    lexical_core::parse(field.as_bytes()).ok()
}
