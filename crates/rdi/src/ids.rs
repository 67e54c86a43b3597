//! The PD0 ids, named once for the decoder and the encoder: the ensemble
//! header byte and the data-type ids of the blocks (little-endian `u16` at
//! the start of each block; RDI "WorkHorse Commands and Output Data
//! Format", section 5, and `spec/pd0-notes.md`).

/// First byte of an ensemble header (and the header id of RDI ensembles).
pub(crate) const HEADER: u8 = 0x7F;

/// Fixed leader (first profile).
pub(crate) const FIXED_LEADER: u16 = 0x0000;
/// Fixed leader of a second profile (interleaved modes).
pub(crate) const FIXED_LEADER_2: u16 = 0x0001;
/// Variable leader (first profile).
pub(crate) const VARIABLE_LEADER: u16 = 0x0080;
/// Variable leader of a second profile.
pub(crate) const VARIABLE_LEADER_2: u16 = 0x0081;
/// Velocity array (`i16` mm/s per bin and beam).
pub(crate) const VELOCITY: u16 = 0x0100;
/// Correlation magnitude array.
pub(crate) const CORRELATION: u16 = 0x0200;
/// Echo intensity array.
pub(crate) const ECHO: u16 = 0x0300;
/// Percent-good array.
pub(crate) const PERCENT_GOOD: u16 = 0x0400;
/// Status array.
pub(crate) const STATUS: u16 = 0x0500;
/// Bottom track.
pub(crate) const BOTTOM_TRACK: u16 = 0x0600;
/// Surface-layer leader.
pub(crate) const SURFACE_LEADER: u16 = 0x0010;
/// Surface-layer velocity.
pub(crate) const SURFACE_VELOCITY: u16 = 0x0110;
/// Surface-layer correlation.
pub(crate) const SURFACE_CORRELATION: u16 = 0x0210;
/// Surface-layer echo intensity.
pub(crate) const SURFACE_ECHO: u16 = 0x0310;
/// Surface-layer percent good.
pub(crate) const SURFACE_PERCENT_GOOD: u16 = 0x0410;
/// Vertical-beam (fifth beam) leader.
pub(crate) const BEAM5_LEADER: u16 = 0x0F01;
/// Vertical-beam velocity.
pub(crate) const BEAM5_VELOCITY: u16 = 0x0A00;
/// Vertical-beam correlation.
pub(crate) const BEAM5_CORRELATION: u16 = 0x0B00;
/// Vertical-beam echo intensity.
pub(crate) const BEAM5_ECHO: u16 = 0x0C00;
/// Vertical-beam percent good.
pub(crate) const BEAM5_PERCENT_GOOD: u16 = 0x0D00;
/// Vertical range (the altimeter of the fifth beam).
pub(crate) const VERTICAL_RANGE: u16 = 0x4100;
