//! Teledyne RDI PD0 decoding, encoding and beam geometry.
//!
//! This crate knows the instrument and nothing of oceanography: it turns PD0
//! bytes into typed [`Ensemble`]s (and back), and transforms velocities
//! between beam, instrument and earth coordinates as RDI documents them.
//!
//! # Brief overview
//!
//! - [`decode`] (bytes), [`decode_file`] (a path; errors name the file) and
//!   the streaming [`Decoder`] (any [`std::io::Read`], yielding
//!   `Result<Ensemble, Diagnostic>` in input order) never fail on bad data:
//!   they verify each record's checksum and data-type offsets, resynchronise
//!   byte by byte on the next header after junk, corrupt or truncated
//!   records, skip other record types (`7F 79` waves packets) by their length,
//!   and report every defect once as a [`Diagnostic`] with its byte offset and
//!   [`DefectKind`], counted in [`DefectCounts`]. [`decode_strict`] and
//!   [`decode_file_strict`] fail on the first defect instead.
//! - Data types are decoded by id and by the length the offset table gives,
//!   never by firmware version: optional leader and bottom-track fields are
//!   `Option`s present when the block holds them, the rest of a block is kept
//!   in its `extra` bytes, unknown data types are kept raw in
//!   [`Ensemble::unknown`], and the configuration (cells, cell size,
//!   orientation, set of data types) may change from ensemble to ensemble.
//!   A checksummed record whose leaders are missing or implausibly long (a
//!   real corrupt file has a record whose checksum matches by chance) is
//!   reported as [`DefectKind::Invalid`] and rescanned, so no ensemble inside
//!   it is lost. Bytes after an array's cells (RDI's two reserved bytes) are
//!   not kept.
//! - [`encode`] writes an ensemble as a valid PD0 record; decoding it gives
//!   the same [`Ensemble`] back (except `offset`). [`Ensemble::new`] builds
//!   one from leaders and arrays (for simulators).
//! - [`BeamGeometry`], [`Rotation`] and [`gimbal_pitch_deg`]: the 4-beam
//!   Janus beam/instrument transforms (and 3-beam solution) and the
//!   instrument/earth rotation for down- and up-looking heads.
//!
//! # Units and conventions
//!
//! Struct fields hold the integers as stored (their unit is in the name:
//! `_cm`, `_dm`, `_cdeg` = 0.01 degree, `_mm_s`, `_da_pa` = decapascal);
//! accessors convert at the boundary: metres, m/s, degrees, dbar, degC, and
//! [`Rtc::unix_seconds`] (seconds since 1970-01-01 UTC; the instrument clock
//! is taken as UTC). Bad velocity ([`BAD_VELOCITY`], -32768) is `None` in the
//! accessors. Arrays are cells x beams, 0-based in the API (beam 1 is index 0).
//! Heading is degrees clockwise from (magnetic) north; the geometry module
//! states its frames.
//!
//! # Example
//!
//! ```
//! use ladcp_rdi::{decode, encode, CellBeam, Ensemble, FixedLeader, VariableLeader};
//!
//! let fixed = FixedLeader { n_beams: 4, n_cells: 2, cell_size_cm: 800, ..FixedLeader::default() };
//! let variable = VariableLeader { number_lsb: 7, heading_cdeg: 12345, ..VariableLeader::default() };
//! let velocity = CellBeam::new(2, 4, vec![100, -200, 300, -32768, 0, 1, 2, 3]);
//! let ensemble = Ensemble::new(fixed, variable, velocity, None, None, None);
//!
//! let mut bytes = b"junk".to_vec();
//! bytes.extend(encode(&ensemble).unwrap());
//! let decoded = decode(&bytes);
//! assert_eq!(decoded.ensembles.len(), 1);
//! assert_eq!(decoded.counts.junk, 1);
//! let e = &decoded.ensembles[0];
//! assert_eq!(e.offset, 4);
//! assert_eq!(e.number(), 7);
//! assert_eq!(e.heading_deg(), 123.45);
//! assert_eq!(e.velocity_m_s(0, 1), Some(-0.2));
//! assert_eq!(e.velocity_m_s(0, 3), None);
//! assert_eq!(e.cell_size_m(), 8.0);
//! ```
#![deny(missing_docs)]

mod decode;
mod encode;
mod ensemble;
mod geometry;
mod ids;

pub use decode::{
    BlockProblem, Decoded, Decoder, DefectCounts, DefectKind, Diagnostic, FileError, InvalidReason,
    StrictError, decode, decode_file, decode_file_strict, decode_strict,
};
pub use encode::{EncodeError, encode, encode_into};
pub use ensemble::{
    BAD_VELOCITY, BottomTrack, CellBeam, CoordinateSystem, Ensemble, FixedLeader, Rtc,
    SurfaceLayer, VariableLeader, VerticalBeam, VerticalRange,
};
pub use geometry::{Attitude, BeamGeometry, InstrumentVelocity, Rotation, gimbal_pitch_deg};
