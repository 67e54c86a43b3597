//! One module per `ladcp` subcommand: its arguments and its `run`.

pub mod config;
pub mod magnetic;
pub mod pd0;
pub mod process;
pub(crate) mod report_reuse;
