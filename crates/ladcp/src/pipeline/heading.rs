//! The heading stage: SADCP windows per cast, the cast problems, the fit
//! (`ladcp_gridopt::fit`), and the SADCP comparisons before and after.

use anyhow::{Context, Result};
use ladcp_compass::{HeadingCorrection, NoCorrection};
use ladcp_gridopt::{
    CastProblem, CastSearch as SearchResult, Correction, FieldFit, GroupFit, cast_problem,
};
use ladcp_sadcp::{
    CastSadcp, CompareOptions, ComparisonPlan, GroupStats, Metrics, WindowOptions, select_cast,
    table2,
};
use ladcp_shear::CastResult;
use rayon::prelude::*;

use crate::config::{Cruise, HeadingModel};

use super::CastOutcome;
use super::read::CruiseInputs;

/// Why a processed cast has no SADCP comparison (its slot in
/// [`HeadingFit::windows`]); the cast still takes part in the fit, flagged.
#[derive(Debug, Clone, thiserror::Error)]
pub enum NoComparison {
    /// The SADCP could not be selected for the cast.
    #[error(transparent)]
    Select(#[from] ladcp_sadcp::SelectError),
    /// Too few good SADCP cells in the compared depth range.
    #[error(
        "the SADCP windows hold only {good} good cells above {max_depth_m} m (at least {needed} are needed for a correction)"
    )]
    TooFewCells {
        /// Good cells in the two windows.
        good: usize,
        /// Deepest depth compared, m.
        max_depth_m: f64,
        /// The least number for a correction.
        needed: usize,
    },
    /// Profiles in the windows, but every cell flagged or a fill value.
    #[error(
        "the SADCP windows hold {start_profiles} and {end_profiles} profiles but no good cell (all flagged or fill values)"
    )]
    NoGoodCell {
        /// Profiles in the start window.
        start_profiles: usize,
        /// Profiles in the end window.
        end_profiles: usize,
    },
    /// The cast itself failed.
    #[error("cast not processed")]
    NotProcessed,
    /// The comparison could not be set up on the processed cast.
    #[error("comparison not set up: {0}")]
    NotSetUp(#[source] std::sync::Arc<ladcp_gridopt::CastProblemError>),
}

/// The heading fit of a cruise.
pub struct HeadingFit {
    /// The search result per processed cast (station order), with its problem index.
    pub search: Vec<SearchResult>,
    /// Index into the cruise's casts of each search result.
    pub cast_index: Vec<usize>,
    /// The fitted correction of each cast of the cruise (None: not
    /// fitted), with whether it is applied and why
    /// ([`ladcp_gridopt::Correction::why`]).
    pub applied: Vec<Option<Applied>>,
    /// SADCP windows per cruise cast, or why there are none.
    pub windows: Vec<Result<CastSadcp, NoComparison>>,
    /// The model asked for (`auto`: each group's choice is in `groups`).
    pub model: HeadingModel,
    /// Per compass group: the model chosen, the models' out-of-sample
    /// misfits, the field test and the notes for the log.
    pub groups: Vec<GroupFit>,
    /// The fitted field of each group where the field model was fitted.
    pub field: Vec<FieldFit>,
}

/// A fitted correction of one cast (`ladcp-gridopt`'s): its model, (A, B),
/// sigma, flags and whether it is applied.
pub type Applied = Correction;

/// The fewest good SADCP window cells (start and end together, within the
/// compared depths) a cast's correction may rest on: one cell pair is one
/// vector difference, and the mean magnitude of a handful says nothing
/// about two coefficients against the SADCP's own centimetre noise.
pub const MIN_SADCP_CELLS: usize = 6;

/// Fit the heading correction on processed casts (the uncorrected first
/// pass, [`first_pass`](super::first_pass)), every cast's result held in
/// full: [`cast_part`] of each, then [`fit_parts`].
///
/// The first pass's evidence leans towards the measured headings: where a
/// cast's heads are mounted apart, its uplooker carries the up/down offset
/// estimated before the correction was known, and its outlier passes
/// removed the bins that disagree with the measured headings
/// (docs/heading.md, "Two heads, one compass" and "The fit's second
/// round"). So the casts with heads mounted apart have their offsets
/// estimated again under the first fit's correction, as the corrected pass
/// will estimate them, and their uplookers turned by the difference; with
/// `[heading] rejudge_outliers`, every cast the first fit corrects also has
/// its outliers judged again under its correction
/// ([`ladcp_shear::judged_under`]). The fit is then done once more.
pub fn fit_headings(
    cruise: &Cruise,
    inputs: &CruiseInputs,
    outcomes: &[CastOutcome],
) -> Result<HeadingFit> {
    sadcp_of(inputs)?;
    let mut parts = outcomes
        .par_iter()
        .map(|o| cast_part(cruise, inputs, o))
        .collect::<Result<Vec<_>>>()?;
    fit_parts(cruise, inputs, &mut parts, |k| {
        outcomes[k]
            .result
            .as_ref()
            .ok()
            .map(std::borrow::Cow::Borrowed)
    })
}

/// What the heading fit takes of one processed cast (of the first pass):
/// its SADCP windows (or why there are none), its problem, and whether its
/// heads are mounted apart (the second round turns its uplooker). Made
/// as soon as the cast's first pass is done, so that its pings need not be
/// held through the fit.
pub struct CastPart {
    config: crate::config::CastConfig,
    windows: Result<CastSadcp, NoComparison>,
    problem: Option<CastProblem>,
    heads_apart: bool,
}

/// The SADCP windows of a processed cast, or why it has none.
fn cast_windows(
    cruise: &Cruise,
    sadcp: &ladcp_sadcp::SadcpData,
    r: &CastResult,
) -> Result<CastSadcp, NoComparison> {
    let h = &cruise.heading;
    let wopts = WindowOptions {
        window_minutes: h.window_minutes,
        max_distance_km: h.max_distance_km,
    };
    let s = &r.summary;
    let w = select_cast(
        sadcp,
        s.start_time,
        s.end_time,
        s.lat_deg,
        s.lon_deg,
        &wopts,
    )?;
    let top = h.min_depth_m.unwrap_or(f64::NEG_INFINITY);
    let in_range = |cells: &[ladcp_sadcp::WindowCell]| {
        cells
            .iter()
            .filter(|c| c.depth_m >= top && c.depth_m <= h.max_depth_m)
            .count()
    };
    let good = in_range(&w.start.cells) + in_range(&w.end.cells);
    if good > 0 && good < MIN_SADCP_CELLS {
        Err(NoComparison::TooFewCells {
            good,
            max_depth_m: h.max_depth_m,
            needed: MIN_SADCP_CELLS,
        })
    } else if w.start.cells.is_empty() && w.end.cells.is_empty() {
        Err(NoComparison::NoGoodCell {
            start_profiles: w.start.n_profiles,
            end_profiles: w.end.n_profiles,
        })
    } else {
        Ok(w)
    }
}

/// The cruise's SADCP, which a heading fit needs.
fn sadcp_of(inputs: &CruiseInputs) -> Result<&ladcp_sadcp::SadcpData> {
    inputs
        .sadcp
        .as_ref()
        .context("heading fitting needs shipboard ADCP: add a [sadcp] section to the cruise file")
}

/// One cast's part of the heading fit from its first-pass outcome `o`. The
/// linear response is the costly part. A cast whose comparison cannot be
/// set up takes part without one (flagged), and the reason replaces its
/// windows; a cast not processed takes no part.
pub fn cast_part(cruise: &Cruise, inputs: &CruiseInputs, o: &CastOutcome) -> Result<CastPart> {
    let sadcp = sadcp_of(inputs)?;
    Ok(match &o.result {
        Ok(r) => part_of(cruise, sadcp, &o.config, r),
        Err(_) => CastPart {
            config: o.config.clone(),
            windows: Err(NoComparison::NotProcessed),
            problem: None,
            heads_apart: false,
        },
    })
}

/// [`cast_part`] of a processed cast `r`.
fn part_of(
    cruise: &Cruise,
    sadcp: &ladcp_sadcp::SadcpData,
    config: &crate::config::CastConfig,
    r: &CastResult,
) -> CastPart {
    let h = &cruise.heading;
    let copts = CompareOptions {
        min_depth_m: h.min_depth_m,
        max_depth_m: h.max_depth_m,
    };
    let mut windows = cast_windows(cruise, sadcp, r);
    let consistency = ladcp_shear::ConsistencyConfig::default();
    let group = config.group.as_deref().unwrap_or("default");
    let make = |w| {
        cast_problem(
            &config.id,
            group,
            r,
            &cruise.shear.inversion,
            w,
            &copts,
            h.model.model().max_harmonic(),
            h.search.consistency.then_some(&consistency),
        )
    };
    let problem = match make(windows.as_ref().ok()) {
        Ok(p) => Some(p),
        Err(e) => {
            let p = make(None).ok();
            if p.is_some() {
                windows = Err(NoComparison::NotSetUp(std::sync::Arc::new(e)));
            }
            p
        }
    };
    CastPart {
        config: config.clone(),
        windows,
        problem,
        heads_apart: heads_apart(r),
    }
}

/// The heading fit on every cast's part (`parts`, one per cast of the
/// cruise, in cruise order; [`cast_part`]), in two rounds where a cast
/// needs it (see [`fit_headings`]): such a cast's first-pass result
/// (`first(k)` for cast `k`: held, or made again from its files) has its
/// uplooker turned by its offset under the first round's correction where
/// its heads are mounted apart, its outliers judged again under that
/// correction with `[heading] rejudge_outliers`, and its part is made again
/// from it; the other casts keep theirs.
pub fn fit_parts<'a>(
    cruise: &Cruise,
    inputs: &CruiseInputs,
    parts: &mut [CastPart],
    first: impl Fn(usize) -> Option<std::borrow::Cow<'a, CastResult>> + Sync,
) -> Result<HeadingFit> {
    let sadcp = sadcp_of(inputs)?;
    let fit = fit_once(cruise, parts)?;
    let again: Vec<(usize, CastPart)> = {
        let correction = corrections(&fit);
        let rejudge = cruise.heading.rejudge_outliers;
        // The first pass's configuration: these results feed the fit alone.
        let judge_cfg = rejudge.then(|| super::first_pass(cruise, true).shear);
        let applied = |k: usize| fit.applied[k].as_ref().is_some_and(|a| a.applied());
        let again: Vec<usize> = (0..parts.len())
            .filter(|&k| parts[k].problem.is_some())
            .filter(|&k| parts[k].heads_apart || rejudge && applied(k))
            .collect();
        again
            .par_iter()
            .filter_map(|&k| {
                let r = first(k)?;
                let c = correction(k);
                let turned = if parts[k].heads_apart {
                    let o = ladcp_shear::up_down_offset_under(&r, c.as_ref(), &cruise.shear)?;
                    Some(ladcp_shear::with_up_down_offset(&r, o))
                } else {
                    None
                };
                let r = turned.as_ref().unwrap_or(&r);
                // Where the profiles fail again (as they did not in the
                // first pass), the first pass's editing stays.
                let judged = judge_cfg
                    .as_ref()
                    .filter(|_| applied(k))
                    .and_then(|cfg| ladcp_shear::judged_under(r, c.as_ref(), cfg).ok());
                let r = judged.as_ref().unwrap_or(r);
                Some((k, part_of(cruise, sadcp, &parts[k].config, r)))
            })
            .collect()
    };
    if again.is_empty() {
        return Ok(fit);
    }
    for (k, part) in again {
        parts[k] = part;
    }
    fit_once(cruise, parts)
}

/// Whether the uplooker of a processed cast went on the downlooker's
/// compass (heads mounted apart) with an up/down offset estimated (removed
/// or not: under the correction it may stand out of its noise).
fn heads_apart(r: &CastResult) -> bool {
    r.up_down_offset.is_some() && r.mounting().is_some_and(|m| m.1)
}

/// One fit of the heading correction on the casts' parts (their problems
/// lent to the fit and given back).
fn fit_once(cruise: &Cruise, parts: &mut [CastPart]) -> Result<HeadingFit> {
    let h = &cruise.heading;
    let (cast_index, problems): (Vec<usize>, Vec<CastProblem>) = parts
        .iter_mut()
        .enumerate()
        .filter_map(|(k, p)| Some((k, p.problem.take()?)))
        .unzip();
    let fit = ladcp_gridopt::fit(&problems, h.model.model(), h.apply, &h.search);
    for (&k, p) in cast_index.iter().zip(problems) {
        parts[k].problem = Some(p);
    }
    let fit = fit?;
    let mut applied: Vec<Option<Applied>> = vec![None; parts.len()];
    for (c, &k) in fit.casts.into_iter().zip(&cast_index) {
        applied[k] = c;
    }
    Ok(HeadingFit {
        search: fit.search,
        cast_index,
        applied,
        windows: parts.iter().map(|p| p.windows.clone()).collect(),
        model: h.model,
        field: fit.groups.iter().filter_map(|g| g.field.clone()).collect(),
        groups: fit.groups,
    })
}

/// The comparison of a processed cast with its SADCP windows.
pub fn compare(r: &CastResult, w: &CastSadcp, cruise: &Cruise) -> Option<Metrics> {
    let h = &cruise.heading;
    let copts = CompareOptions {
        min_depth_m: h.min_depth_m,
        max_depth_m: h.max_depth_m,
    };
    let inv = &r.profiles.inversion;
    let plan =
        ComparisonPlan::new(&inv.down.depth_m, &inv.up.depth_m, &w.start, &w.end, &copts).ok()?;
    plan.metrics(
        &inv.down.u_m_s,
        &inv.down.v_m_s,
        &inv.up.u_m_s,
        &inv.up.v_m_s,
    )
    .ok()
}

/// The compass group of a cast (`default` when the configuration has none).
pub fn group_of(o: &CastOutcome) -> String {
    o.config.group.clone().unwrap_or_else(|| "default".into())
}

/// The SADCP comparisons of a heading fit, computed once for `heading.csv`,
/// Table 2 and the products.
pub struct Comparisons {
    /// Per cast (indexed as the cruise's casts): LADCP - SADCP before and
    /// after the correction; `None` without windows or a result.
    pub casts: Vec<(Option<Metrics>, Option<Metrics>)>,
    /// Table 2 ([`ladcp_sadcp::table2`]): SADCP - LADCP pooled over the
    /// casts compared both before and after, per group in cruise order,
    /// then over all of them when there are several groups.
    pub table2: Vec<GroupStats>,
}

/// Compare every cast with its SADCP windows before (`before`) and after
/// (`after`) the correction of `fit`, and pool Table 2.
pub fn comparisons(
    cruise: &Cruise,
    before: &[CastOutcome],
    after: &[CastOutcome],
    fit: &HeadingFit,
) -> Comparisons {
    let metrics = |o: &CastOutcome, k: usize| {
        let w = fit.windows.get(k)?.as_ref().ok()?;
        compare(o.result.as_ref().ok()?, w, cruise)
    };
    let casts: Vec<(Option<Metrics>, Option<Metrics>)> = before
        .iter()
        .zip(after)
        .enumerate()
        .map(|(k, (b, a))| (metrics(b, k), metrics(a, k)))
        .collect();
    // Every compared cast, as its products are: a correction recorded but
    // not applied leaves the cast's "after" equal to its "before".
    let groups: Vec<String> = before.iter().map(group_of).collect();
    let table2 = table2(
        casts
            .iter()
            .zip(&groups)
            .filter_map(|((b, a), g)| Some((g.as_str(), (*b)?, (*a)?))),
    );
    Comparisons { casts, table2 }
}

/// The correction of each cast for the final reprocessing: the fitted one
/// where it is applied, or none.
pub fn corrections(fit: &HeadingFit) -> impl Fn(usize) -> Box<dyn HeadingCorrection> + Sync + '_ {
    move |k| {
        fit.applied[k].as_ref().filter(|a| a.applied()).map_or_else(
            || Box::new(NoCorrection) as Box<dyn HeadingCorrection>,
            |a| a.heading_correction(),
        )
    }
}
