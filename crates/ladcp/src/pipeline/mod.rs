//! The cruise pipeline: read every input named by a [`Cruise`], process the
//! casts in parallel, fit the heading correction, and write the products.
//!
//! File reading and writing happen here and nowhere below: the library
//! crates get bytes and return data. One module per stage: [`read`] (the
//! input files), [`passes`] (processing every cast, in parallel), [`heading`]
//! (the heading fit and the SADCP comparisons), [`tables`] (the CSV tables
//! and logs).
//!
//! [`Cruise`]: crate::config::Cruise

pub mod heading;
pub mod passes;
pub mod read;
pub mod tables;

pub use heading::*;
pub use passes::*;
pub use read::*;
pub use tables::*;

use std::path::PathBuf;
use std::sync::Arc;

use ladcp_shear::{CastError, CastResult};

use crate::config::CastConfig;
use crate::provenance::Sources;

/// How much the pipeline says while it works.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verbosity {
    /// Errors only.
    Quiet,
    /// A line per cast (a progress bar on a terminal).
    Normal,
    /// Also each cast's processing log.
    Verbose,
}

/// One cast's outcome.
pub struct CastOutcome {
    /// The cast's configuration.
    pub config: CastConfig,
    /// The processing result, or why it failed.
    pub result: Result<CastResult, CastFailure>,
    /// Recoverable defects found while reading its files.
    pub defects: Vec<String>,
    /// Its files' checksums, its instruments and the input warnings.
    pub sources: Sources,
}

/// Why a cast has no result.
#[derive(Debug, thiserror::Error)]
pub enum CastFailure {
    /// Its files could not be read.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// Its processing failed.
    #[error(transparent)]
    Process(#[from] CastError),
    /// Its CTD record failed an input coverage check (`docs/reliability.md`)
    /// and `[checks] force` is false.
    #[error("CTD file {}: {why} (set [checks] force = true to process it anyway)", file.display())]
    Coverage {
        /// The CTD file.
        file: PathBuf,
        /// What is wrong with it.
        why: String,
    },
}

/// Why a cast's files could not be read: the reader's error with its
/// context (the file, and where in it), shared by every pass over the same
/// files ([`read_all`]).
#[derive(Debug, Clone)]
pub struct ReadError(pub Arc<anyhow::Error>);

impl std::fmt::Display for ReadError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:#}", self.0)
    }
}

impl std::error::Error for ReadError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.0.source()
    }
}

impl From<anyhow::Error> for ReadError {
    fn from(e: anyhow::Error) -> Self {
        ReadError(Arc::new(e))
    }
}
