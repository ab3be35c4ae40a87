//! One file per subcommand, each a thin call into the engine and the window's code; none imports
//! another (what they share is in [`crate::args`]).

pub mod allan;
pub mod bench;
pub mod calibrate;
pub mod eval;
pub mod export;
pub mod figures;
pub mod merge;
pub mod open;
#[cfg(feature = "rerun")]
pub mod record;
pub mod train;
