//! driftlab's command line: the subcommands' shared arguments ([`args`]), one file per
//! subcommand ([`commands`]) and the parser that dispatches to them ([`cli`]). It asks the
//! engine, and the window's crate for figures and the window; it holds no science.

#[cfg(not(target_arch = "wasm32"))]
pub mod args;
#[cfg(not(target_arch = "wasm32"))]
pub mod cli;
#[cfg(not(target_arch = "wasm32"))]
pub mod commands;
