//! The LADCP cast's text inputs: CTD time series ([`ctd`]: Sea-Bird `.cnv`
//! and the interchange CSV) and ship navigation ([`nav`]: CSV and NMEA).
//!
//! Every reader streams (one line at a time from a [`std::io::Read`]),
//! never fails as a whole on a recoverable defect (it returns what was read
//! plus typed diagnostics with the 1-based line), and names the file in
//! every error. Times are [`ladcp_units::UtcTime`]; positions are degrees
//! (latitude north, longitude east); see `docs/conventions.md`.
#![deny(missing_docs)]

pub mod ctd;
pub mod nav;
pub mod text;
