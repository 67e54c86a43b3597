//! A cast processed again with another heading correction from its first
//! processing's assembled cast ([`reprocess_cast`]): the heading change,
//! the uplooker alignment (up/down compass offset) and the profiles of
//! step 7 ([`crate::process_cast`]'s module documentation), without
//! decoding, merging and aligning its files again.

use ladcp_compass::HeadingCorrection;

use crate::events::LogEvent;
use crate::process::{
    CastError, CastResult, Config, HeadingChanges, Summary, align_uplooker, compute_profiles,
};

/// Why a cast cannot be processed again from its first processing.
#[derive(Debug, thiserror::Error)]
pub enum ReprocessError {
    /// The first processing changed the uplooker's velocities (an up/down
    /// compass offset removed, or the uplooker put on the downlooker's
    /// compass): its cast is no longer the assembled one. Process the cast
    /// from its files instead.
    #[error(
        "the first processing already aligned the uplooker (up/down offset or the downlooker's compass): process the cast from its files"
    )]
    Aligned,
    /// The profiles failed.
    #[error(transparent)]
    Cast(#[from] CastError),
}

/// `first` (a [`crate::process_cast`] result) processed again with
/// `correction` and `cfg`: the same as [`crate::process_cast`] of the
/// cast's files with that correction and configuration, bit for bit, when
/// `cfg`'s cast assembly (clock offset, beam screening, pressure limit,
/// sound speed, navigation gap) is the first processing's and the first
/// processing did not align the uplooker (no up/down offset removed, and
/// no uplooker put on the downlooker's compass, as for heads mounted alike
/// in a heading fit's first pass; else [`ReprocessError::Aligned`]).
/// Steps 1 to 6 and the declination are the first processing's (its log
/// up to the declination, its summary, clock offset and references); the
/// heading change, the uplooker's alignment as `cfg` says and the profiles
/// are made anew.
pub fn reprocess_cast(
    first: &CastResult,
    correction: &dyn HeadingCorrection,
    cfg: &Config,
) -> Result<CastResult, ReprocessError> {
    let aligned = first.up_down_offset_deg().is_some() || first.mounting().is_some_and(|m| m.1);
    let assembled = first
        .log
        .iter()
        .position(|e| matches!(e, LogEvent::Declination { .. }));
    let (false, Some(last)) = (aligned, assembled) else {
        return Err(ReprocessError::Aligned);
    };
    let mut log = first.log[..=last].to_vec();
    let mut cast = first.cast.clone();
    let headings = HeadingChanges {
        correction,
        declination_deg: first.summary.declination_deg,
    };
    let up_down_offset = align_uplooker(&mut cast, &first.up_time_s, &headings, cfg, &mut log);
    let deltas = headings.of(&cast);
    let computed = compute_profiles(&cast, &deltas, None, cfg, &mut log)?;
    let summary = Summary {
        max_depth_m: cast.max_depth_m(),
        bottom_depth_m: cast.bottom_depth_m(),
        n_ensembles: cast.ensembles.len(),
        ..first.summary.clone()
    };
    Ok(CastResult {
        summary,
        cast,
        deltas,
        profiles: computed.profiles,
        bottom_track_profile: computed.bottom_track_profile,
        clock: first.clock.clone(),
        up_down_offset,
        barotropic: computed.barotropic,
        up_time_s: first.up_time_s.clone(),
        log,
    })
}
