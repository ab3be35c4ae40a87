//! driftlab, the application: the command line and (with the views) the desktop and web app.
//! It asks the engine and draws; it holds no science.

pub mod bench;
pub mod cli;
