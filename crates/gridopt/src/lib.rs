//! The search for the heading-dependent compass error `A sin(H) + B cos(H)`
//! that best reconciles each LADCP cast with the shipboard ADCP.
//!
//! Angles are degrees, headings clockwise from north; see `docs/conventions.md`.
//!
//! # Brief overview
//!
//! The crate root is what a driver needs:
//!
//! - [`cast_problem`]: one processed cast and its SADCP windows to a
//!   [`CastProblem`], the cast's compared cells as a function of any
//!   heading correction.
//! - [`fit()`]: the one heading-model call: a cruise's cast problems and a
//!   [`Model`] (`auto` chooses per group by leave-one-cast-out misfit:
//!   the most parsimonious within one standard error of the least) to a
//!   [`CruiseFit`]: each cast's [`Correction`], its sigma, [`Flag`]s and
//!   whether it is applied ([`Apply`], [`Why`]), per group a [`GroupFit`],
//!   and the field of the `field` model ([`FieldFit`]).
//!
//! The building blocks, for a caller that searches or models one piece at
//! a time, are in [`parts`]:
//!
//! - [`parts::HarmonicResponse`]: a cast's compared profile cells as a
//!   linear function of the per-ensemble rotations, reduced to heading
//!   moments, so that any heading-only correction is evaluated without
//!   reprocessing.
//! - [`parts::RotationSeries`]: the Fourier series of `cos(delta(H))` and
//!   `sin(delta(H))`, closed-form (Bessel) for the sinusoid, by DFT for any
//!   other heading-only model.
//! - [`parts::search`]: the seed's method on a cruise: raw fields, running
//!   mean over neighbouring casts within groups, refined minimum,
//!   uncertainty, flags.
//! - [`parts::fit_exact`], [`parts::fit_field`]: the exact 2-D model per
//!   cast and one package field per group.
//!
//! # Example
//!
//! ```
//! use ladcp_gridopt::parts::{EntryResponse, HarmonicResponse, RotationSeries};
//!
//! // Two ensembles at headings 0 and 90 degrees; one output cell, y = u of
//! // a unit eastward velocity rotated clockwise by delta: u' = cos(delta).
//! let entries = EntryResponse {
//!     heading_deg: &[0.0, 90.0],
//!     p: &[0.5, 0.5],
//!     q: &[0.0, 0.0],
//!     base: &[0.0],
//! };
//! let r = HarmonicResponse::new(&entries, 16, false).unwrap();
//! let mut y = [0.0];
//! r.evaluate(&RotationSeries::sinusoid(0.0, 0.0, 60.0, 1e-15), &mut y);
//! assert!((y[0] - 60f64.to_radians().cos()).abs() < 1e-12);
//! ```
#![deny(missing_docs)]

mod breaks;
mod cast;
mod fit;
mod models;
mod response;
mod search;
mod simd;

pub use breaks::BreakTest;
pub use cast::{CastProblemError, cast_problem};
pub use fit::{
    Apply, Correction, CruiseFit, Evidence, FitError, GroupFit, Model, UnknownName, Why, fit,
};
pub use models::FieldFit;
pub use search::{CastProblem, CastSearch, Flag, SearchConfig};

/// The building blocks of [`fit()`]: the harmonic response of one cast, the
/// seed's grid search on its own, the per-cast and per-group models, and
/// the comparison and uncertainty pieces they share.
pub mod parts {
    pub use crate::breaks::{BREAK_RATIO, MIN_IMPROVEMENT_M_S};
    pub use crate::cast::SadcpObjective;
    pub use crate::models::{MAX_R, PlanarFit, fit_exact, fit_field};
    pub use crate::response::{
        DEFAULT_MAX_HARMONIC, EntryResponse, HarmonicResponse, ResponseError, RotationSeries,
        SINUSOID_MAX_HARMONIC, SinusoidBasis,
    };
    pub use crate::search::{
        Comparison, Field, Objective, Scratch, heading_coverage, search, windows,
    };
}
