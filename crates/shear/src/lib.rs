//! Absolute LADCP velocity profiles from ensembles: cast assembly, editing,
//! the shear method and the least-squares inversion, and the exact linear
//! response of the profiles to heading corrections.
//!
//! # Units and conventions
//!
//! Velocities are m/s (`u` east, `v` north, `w` up), depths metres positive
//! down, times [`ladcp_units::UtcTime`] on the CTD clock, angles degrees
//! unless a name ends in `_rad`; see `docs/conventions.md`. Bin velocities in
//! a [`Cast`] are in earth coordinates rotated with the MEASURED heading;
//! a heading change `delta` (compass correction plus declination, per head
//! and ensemble: [`Deltas`]) rotates them clockwise:
//! `u' = u cos delta + v sin delta`, `v' = -u sin delta + v cos delta`.
//!
//! # Brief overview
//!
//! - [`process_cast`]: a cast from its decoded PD0 files, CTD series and
//!   navigation (read by `ladcp-io`; clock offset by [`lag`]) to the summary
//!   row, the profiles (down, up, combined, shear method, bottom track), the
//!   editing counts and the log as typed events ([`LogEvent`], worded by
//!   their `Display`); configured by [`Config`] (the `[processing]`,
//!   `[editing]` and `[inversion]` sections: [`ProcessingConfig`],
//!   [`EditConfig`], [`InversionConfig`]).
//! - [`Cast`]: ensembles of the down- and uplooker matched in time, package
//!   depth, bins, bottom track, ship displacement, optional references.
//! - [`edit`] applies the editing rules ([`EditConfig`]) and counts what
//!   each removed; [`process_profiles`] adds the outlier passes, the
//!   inversion ([`invert`], [`InversionConfig`]) and the shear method.
//! - [`heading_response`]: for a fixed editing outcome, the down- and
//!   up-cast profile cells as `c + sum_e cos(delta_e) P_e + sin(delta_e) Q_e`,
//!   so that any heading correction is evaluated without reprocessing.
//!
//! # Example
//!
//! A cast in a uniform 0.2 m/s eastward current, the package drifting with
//! it, 100 m of ship drift east:
//!
//! ```
//! use ladcp_shear::*;
//! use ladcp_units::UtcTime;
//!
//! let setup = HeadSetup { beam_angle_deg: 20.0, cell_m: 8.0, ping_interval_s: None };
//! let ensembles = (0..=500)
//!     .map(|i| {
//!         let depth_m = 10.0 + if i <= 250 { i as f64 } else { (500 - i) as f64 };
//!         let bins = (0..12)
//!             .map(|j| Bin {
//!                 range_m: 8.0 * (j as f64 + 1.0),
//!                 depth_m: depth_m + 8.0 * (j as f64 + 1.0),
//!                 u_m_s: 0.0, // ocean 0.2 minus package 0.2
//!                 v_m_s: 0.0,
//!                 w_m_s: 0.0,
//!                 err_m_s: 0.0,
//!                 correlation: 120,
//!                 percent_good: 100,
//!                 echo_counts: None,
//!             })
//!             .collect();
//!         Ensemble {
//!             time: UtcTime(1.0e9 + i as f64),
//!             depth_m,
//!             down: Some(HeadEnsemble { heading_deg: 0.0, pitch_deg: 1.0, roll_deg: 1.0, bins, bottom_track: None }),
//!             up: None,
//!         }
//!     })
//!     .collect();
//! let cast = Cast {
//!     down_setup: setup,
//!     up_setup: None,
//!     ensembles,
//!     ship_displacement: Some(ShipDisplacement { east_m: 100.0, north_m: 0.0 }),
//!     reference: Vec::new(),
//! };
//! let p = process_profiles(&cast, &EditConfig::default(), &InversionConfig::default(), &Deltas::uniform(&cast, 0.0))?;
//! for u in &p.inversion.combined.u_m_s {
//!     assert!((u - 0.2).abs() < 1e-6);
//! }
//! # Ok::<(), InversionError>(())
//! ```
#![deny(missing_docs)]

mod cast;
mod consistency;
mod edit;
mod events;
mod invert;
pub mod lag;
mod process;
mod reprocess;
mod response;
mod shearmethod;

pub use cast::{
    Bin, BottomTrack, Cast, Deltas, Ensemble, HeadEnsemble, HeadSetup, Looking, ReferenceVelocity,
    ShipDisplacement, rotate,
};
pub use consistency::{ConsistencyConfig, ConsistencyError, ConsistencyFit, fit_consistency};
pub use edit::{EditConfig, EditCounts, Mask, edit};
pub use events::{CastWarning, LogEvent};
pub use invert::{
    InversionConfig, InversionDiagnostics, InversionError, InversionSolution, PackageVelocity,
    Profile, Referencing, invert,
};
pub use process::{
    BarotropicReferences, CastError, CastInputs, CastResult, Config, MOUNTED_ALIKE_DEG,
    ProcessingConfig, Summary, UpDownOffset, judged_under, process_cast, up_down_offset_under,
    with_up_down_offset,
};
pub use reprocess::{ReprocessError, reprocess_cast};
pub use response::{HeadingResponse, ProfileKind, ResponseCell, ResponseEntry, ResponseSpec};

use invert::System;

/// The profiles of one cast and the editing outcome that made them.
#[derive(Debug, Clone, PartialEq)]
pub struct Profiles {
    /// The final editing mask (after the outlier passes), with its counts.
    pub mask: Mask,
    /// The inversion's combined, down-cast and up-cast profiles.
    pub inversion: InversionSolution,
    /// The shear-method profile.
    pub shear: Profile,
    /// What referenced the shear-method profile.
    pub shear_referencing: Referencing,
}

/// Edit, remove outliers of the inversion residual (one pass per
/// [`EditConfig::outlier_sigmas`]), invert, and apply the shear method.
pub fn process_profiles(
    cast: &Cast,
    edit_cfg: &EditConfig,
    inv_cfg: &InversionConfig,
    deltas: &Deltas,
) -> Result<Profiles, InversionError> {
    process_profiles_judged_under(cast, edit_cfg, inv_cfg, deltas, deltas)
}

/// [`process_profiles`] with the outlier passes judging the residuals
/// under the heading changes `judge` and the profiles made under `deltas`.
/// A heading fit's evidence needs it: outliers judged under headings that
/// are off are the bins that disagree with those headings, so a mask made
/// under the measured headings pulls a fit towards them
/// (`docs/heading.md`, "The fit's second round").
pub fn process_profiles_judged_under(
    cast: &Cast,
    edit_cfg: &EditConfig,
    inv_cfg: &InversionConfig,
    deltas: &Deltas,
    judge: &Deltas,
) -> Result<Profiles, InversionError> {
    let mut mask = edit(cast, edit_cfg);
    for &k in &edit_cfg.outlier_sigmas {
        let sys = System::new(cast, &mask, inv_cfg)?;
        // The residuals alone: the profiles and their errors are the last pass's.
        let (_, res) = invert::misfit(cast, &sys, judge)?;
        // Magnitudes of the residual vectors, so that the rule does not
        // depend on the orientation of the axes.
        let n = res.len().max(1) as f64;
        let sigma = (res.iter().map(|(u, v)| u * u + v * v).sum::<f64>() / n).sqrt();
        let limit = k * sigma;
        for (r, (ru, rv)) in sys.rows.iter().zip(&res) {
            if ru.hypot(*rv) > limit {
                let i = sys.used[r.ens];
                if let Some(slot) = mask.bins_mut(i, r.looking).and_then(|b| b.get_mut(r.bin)) {
                    *slot = false;
                    mask.counts.outlier += 1;
                    mask.counts.kept -= 1;
                }
            }
        }
    }
    let sys = System::new(cast, &mask, inv_cfg)?;
    let inversion = invert::solve(cast, &sys, deltas)?;
    let (shear, shear_referencing) = shearmethod::shear_profile(cast, &sys, deltas)?;
    Ok(Profiles {
        mask,
        inversion,
        shear,
        shear_referencing,
    })
}

/// The shear-method profile for a fixed editing outcome.
pub fn shear_method(
    cast: &Cast,
    mask: &Mask,
    deltas: &Deltas,
    inv_cfg: &InversionConfig,
) -> Result<(Profile, Referencing), InversionError> {
    let sys = System::new(cast, mask, inv_cfg)?;
    shearmethod::shear_profile(cast, &sys, deltas)
}

/// The linear response of the inversion's profiles to per-entry heading
/// changes, for a fixed editing outcome: it equals [`invert`] with the same
/// mask at every [`Deltas`] (see [`HeadingResponse`]).
pub fn heading_response(
    cast: &Cast,
    mask: &Mask,
    inv_cfg: &InversionConfig,
    spec: &ResponseSpec,
) -> Result<HeadingResponse, InversionError> {
    let sys = System::new(cast, mask, inv_cfg)?;
    Ok(HeadingResponse::new(cast, &sys, spec))
}
