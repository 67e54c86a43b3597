//! The `ladcp` driver: configuration, file orchestration and outputs.
//!
//! This is the only library crate that touches the file system by path or
//! parses a command line; the processing itself lives in the layered crates
//! below it (`ladcp-rdi`, `ladcp-compass`, `ladcp-shear`, `ladcp-sadcp`,
//! `ladcp-gridopt`). See `ARCHITECTURE.md`.
//!
//! # Example
//!
//! ```no_run
//! let cruise = ladcp::config::Cruise::load("fixtures/AB1705/cruise.toml".as_ref()).unwrap();
//! for cast in &cruise.casts {
//!     println!("{} {}", cast.id, cast.down.display());
//! }
//! ```
#![deny(missing_docs)]

pub mod api;
pub mod atomic;
pub mod castlog;
pub mod cmd;
pub mod config;
pub mod convert;
pub mod exports;
pub mod fields;
pub mod layout;
pub mod netcdf;
pub mod pipeline;
pub mod plot;
pub mod products;
pub mod provenance;
pub mod report;

/// Exit codes that scripts can rely on.
pub mod exit {
    /// Everything asked for was done.
    pub const OK: u8 = 0;
    /// The command failed: bad input data, I/O error.
    pub const FAILED: u8 = 1;
    /// Bad command line or configuration: nothing was processed.
    pub const USAGE: u8 = 2;
    /// Some casts failed and the others were processed; see the summary.
    pub const PARTIAL: u8 = 3;
}
