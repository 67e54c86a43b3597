//! The search for the heading-dependent compass error `A sin(H) + B cos(H)`
//! that best reconciles each LADCP cast with the shipboard ADCP.
//!
//! Angles are degrees, headings clockwise from north; see `docs/conventions.md`.
//!
//! # Brief overview
//!
//! - [`HarmonicResponse`]: a cast's compared profile cells as a linear
//!   function of the per-ensemble rotations, reduced to heading moments, so
//!   that any heading-only correction is evaluated without reprocessing.
//! - [`RotationSeries`]: the Fourier series of `cos(delta(H))` and
//!   `sin(delta(H))`, closed-form (Bessel) for the sinusoid, by DFT for any
//!   other heading-only model.
//! - [`search`]: the seed's method on a cruise: raw fields, running mean over
//!   neighbouring casts within groups, refined minimum, uncertainty, flags.
//! - [`fit()`]: the one heading-model call: a cruise's cast problems and a
//!   [`Model`] (`auto` chooses per group by leave-one-cast-out misfit) to
//!   each cast's [`Correction`], its sigma, flags and whether it is
//!   applied ([`Apply`]).
//!
//! # Example
//!
//! ```
//! use ladcp_gridopt::{HarmonicResponse, RotationSeries};
//!
//! // Two ensembles at headings 0 and 90 degrees; one output cell, y = u of
//! // a unit eastward velocity rotated clockwise by delta: u' = cos(delta).
//! let r = HarmonicResponse::new(&[0.0, 90.0], &[0.5, 0.5], &[0.0, 0.0], &[0.0], 16, false).unwrap();
//! let mut y = [0.0];
//! r.evaluate(&RotationSeries::sinusoid(0.0, 0.0, 60.0, 1e-15), &mut y);
//! assert!((y[0] - 60f64.to_radians().cos()).abs() < 1e-12);
//! ```
#![deny(missing_docs)]

mod cast;
mod fit;
mod models;
mod response;
mod search;

pub use cast::{CastProblemError, SadcpObjective, cast_problem, relative_flow_m_s};
pub use fit::{Apply, Correction, CruiseFit, FitError, GroupFit, Model, UnknownName, Why, fit};
pub use models::{FieldFit, MAX_R, PlanarFit, fit_exact, fit_field};
pub use response::{
    DEFAULT_MAX_HARMONIC, HarmonicResponse, ResponseError, RotationSeries, SINUSOID_MAX_HARMONIC,
    bessel_j_into, bessel_j_upto,
};
pub use search::{
    CastProblem, CastResult, Comparison, Field, Flag, Meat, Objective, Scratch, SearchConfig,
    effective_cells, heading_coverage, meat, meat_of, nelder_mead, raw_fields, sandwich,
    sandwich_covariance, search, uncertainty, windows, within_cast_correlation,
};
