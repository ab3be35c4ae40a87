//! What the message bar says: errors (file, line, reason), warnings and notices.

/// A message to the user: an error (file, line, reason), a warning or a notice.
#[derive(Debug, Clone, PartialEq)]
pub struct Message {
    /// How serious.
    pub level: Level,
    /// The text.
    pub text: String,
}

/// How serious a [`Message`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Level {
    /// Something failed.
    Error,
    /// Something was skipped or repaired.
    Warning,
    /// Something was done.
    Info,
}
