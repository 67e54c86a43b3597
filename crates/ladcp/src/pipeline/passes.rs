//! Processing every cast of a cruise in parallel, with a heading
//! correction per cast, and the progress said while it runs.

use std::io::IsTerminal;
use std::sync::atomic::{AtomicUsize, Ordering};

use anyhow::Result;
use ladcp_compass::{HeadingCorrection, NoCorrection};
use ladcp_shear::{
    CastInputs, CastResult, Config as ShearConfig, ReferenceVelocity, ReprocessError, process_cast,
    reprocess_cast,
};
use rayon::prelude::*;

use crate::config::{CastConfig, Cruise};
use crate::provenance::{self, Sources};

use super::heading::{CastPart, cast_part};
use super::read::{CastFiles, CruiseInputs, read_cast};
use super::{CastFailure, CastOutcome, ReadError, Verbosity};

/// The shear configuration of one cast: the cruise's, with the cast's overrides.
pub fn shear_config(cruise: &Cruise, cast: &CastConfig) -> ShearConfig {
    let mut cfg = cruise.shear.clone();
    if let Some(o) = cast.clock_offset_s {
        cfg.processing.clock_offset_s = Some(o);
    }
    if let Some(d) = cast.declination_deg {
        cfg.processing.declination_deg = Some(d);
    }
    cfg
}

/// Process one cast with a heading correction and (for the SADCP-constrained
/// final inversion only) reference velocities.
pub fn process_one(
    cruise: &Cruise,
    cast: &CastConfig,
    files: &CastFiles,
    inputs: &CruiseInputs,
    correction: &dyn HeadingCorrection,
    reference: &[ReferenceVelocity],
) -> Result<CastResult, ladcp_shear::CastError> {
    let cast_inputs = CastInputs {
        down: &files.down,
        up: files.up.as_deref(),
        ctd: files.ctd.as_ref(),
        nav: inputs.nav.as_ref(),
        correction,
        reference,
    };
    process_cast(&cast_inputs, &shear_config(cruise, cast))
}

/// The one progress bar of a run (on a terminal, unless quiet): every
/// stage shows its name in it, the casts' passes their count.
static BAR: std::sync::OnceLock<indicatif::ProgressBar> = std::sync::OnceLock::new();

fn shared_bar(verbosity: Verbosity) -> Option<&'static indicatif::ProgressBar> {
    if verbosity == Verbosity::Quiet || !std::io::stderr().is_terminal() {
        return None;
    }
    Some(BAR.get_or_init(|| {
        let bar = indicatif::ProgressBar::new(0);
        bar.set_style(
            indicatif::ProgressStyle::with_template("{msg:>14} [{bar:30}] {pos}/{len} {elapsed}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
                .progress_chars("=> "),
        );
        bar
    }))
}

/// Shows stage `name` (fit, tables, products, ...) in the run's progress
/// bar, as one step of `steps`; [`progress_step`] advances it.
pub fn progress_stage(name: &str, steps: usize, verbosity: Verbosity) {
    if let Some(bar) = shared_bar(verbosity) {
        bar.reset();
        bar.set_length(steps as u64);
        bar.set_message(name.to_string());
    }
}

/// One step of the current stage done.
pub fn progress_step(verbosity: Verbosity) {
    if let Some(bar) = shared_bar(verbosity) {
        bar.inc(1);
    }
}

/// Clears the run's progress bar (the run is over).
pub fn progress_done(verbosity: Verbosity) {
    if let Some(bar) = shared_bar(verbosity) {
        bar.finish_and_clear();
    }
}

/// Says a line above the run's progress bar (or on standard error).
pub fn progress_println(line: &str, verbosity: Verbosity) {
    match shared_bar(verbosity) {
        Some(bar) => bar.println(line),
        None => eprintln!("{line}"),
    }
}

struct Progress {
    bar: Option<&'static indicatif::ProgressBar>,
    verbosity: Verbosity,
    /// The pass (`process`, `correct`, ...), which each line names: a
    /// heading fit processes every cast twice.
    what: String,
    done: AtomicUsize,
    total: usize,
}

impl Progress {
    fn new(what: &str, total: usize, verbosity: Verbosity) -> Self {
        progress_stage(&format!("{what} casts"), total, verbosity);
        Progress {
            bar: shared_bar(verbosity),
            verbosity,
            what: what.to_string(),
            done: AtomicUsize::new(0),
            total,
        }
    }

    fn cast(&self, line: &str) {
        let k = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        match &self.bar {
            Some(bar) => {
                bar.inc(1);
                if self.verbosity == Verbosity::Verbose {
                    bar.println(line);
                }
            }
            None if self.verbosity != Verbosity::Quiet => {
                eprintln!("[{k}/{} {}] {line}", self.total, self.what)
            }
            None => {}
        }
    }
}

/// One cast's outcome from its files (or why they could not be read); with
/// `for_products`, its result keeps of its cast only what the products
/// take ([`keep_for_products`]).
#[allow(clippy::too_many_arguments)]
fn outcome(
    cruise: &Cruise,
    cast: &CastConfig,
    files: Result<&CastFiles, &ReadError>,
    inputs: &CruiseInputs,
    correction: &dyn HeadingCorrection,
    reference: &[ReferenceVelocity],
    for_products: bool,
    progress: &Progress,
) -> CastOutcome {
    let (result, defects, sources) = match files {
        Ok(f) => {
            let mut sources = f.sources.clone();
            let result = process_one(cruise, cast, f, inputs, correction, reference)
                .map_err(CastFailure::from)
                .and_then(|mut r| {
                    check_coverage(cruise, cast, f, inputs, &r, &mut sources.warnings)?;
                    if for_products {
                        keep_for_products(&mut r);
                    }
                    Ok(r)
                });
            (result, f.defects.clone(), sources)
        }
        Err(e) => (Err(e.clone().into()), Vec::new(), Sources::default()),
    };
    progress.cast(&progress_line(cast, &result));
    CastOutcome {
        config: cast.clone(),
        result,
        defects,
        sources,
    }
}

/// What the progress says of a cast's outcome.
fn progress_line(cast: &CastConfig, result: &Result<CastResult, CastFailure>) -> String {
    match result {
        Ok(r) => format!(
            "cast {}: {} ensembles to {:.0} m, clock offset {:.1} s",
            cast.id, r.summary.n_ensembles, r.summary.max_depth_m, r.summary.clock_offset_s
        ),
        Err(e) => format!("cast {}: FAILED: {e}", cast.id),
    }
}

/// The input coverage checks of a processed cast (`docs/reliability.md`):
/// a CTD record that looks binned or does not cover the LADCP's in-water
/// period fails the cast (a warning with `[checks] force = true`); a
/// navigation record that does not cover the cast is a warning. Each names
/// the file.
fn check_coverage(
    cruise: &Cruise,
    cast: &CastConfig,
    files: &CastFiles,
    inputs: &CruiseInputs,
    r: &CastResult,
    warnings: &mut Vec<String>,
) -> Result<(), CastFailure> {
    if let (Some(ctd), Some(path)) = (&files.ctd, &cast.ctd) {
        let problems = [
            provenance::binned_ctd(ctd),
            provenance::ctd_coverage(ctd, r, &files.down),
        ];
        for why in problems.into_iter().flatten() {
            if !cruise.checks.force {
                return Err(CastFailure::Coverage {
                    file: path.clone(),
                    why,
                });
            }
            warnings.push(format!(
                "CTD file {}: {why} (processed anyway: [checks] force = true)",
                path.display()
            ));
        }
    }
    if let (Some(nav), Some(path)) = (&inputs.nav, &cruise.nav) {
        let s = &r.summary;
        if let Some(why) = provenance::nav_coverage(nav, s.start_time, s.end_time) {
            warnings.push(format!(
                "navigation file {} does not cover the cast: {why}",
                path.display()
            ));
        }
    }
    Ok(())
}

/// Every cast in parallel, `each` making its outcome, with one progress bar.
fn for_each_cast(
    cruise: &Cruise,
    what: &str,
    verbosity: Verbosity,
    each: impl Fn(usize, &CastConfig, &Progress) -> CastOutcome + Sync,
) -> Vec<CastOutcome> {
    let progress = Progress::new(what, cruise.casts.len(), verbosity);
    cruise
        .casts
        .par_iter()
        .enumerate()
        .map(|(k, cast)| each(k, cast, &progress))
        .collect()
}

/// Read and process every cast (in parallel), each with the correction
/// `correction(k)` for cast `k`, from files already read ([`read_all`](super::read_all):
/// one entry per cast). One failing cast does not stop the others.
pub fn process_all(
    cruise: &Cruise,
    inputs: &CruiseInputs,
    files: &[Result<CastFiles, ReadError>],
    correction: impl Fn(usize) -> Box<dyn HeadingCorrection> + Sync,
    what: &str,
    verbosity: Verbosity,
) -> Vec<CastOutcome> {
    for_each_cast(cruise, what, verbosity, |k, cast, progress| {
        let corr = correction(k);
        outcome(
            cruise,
            cast,
            files[k].as_ref(),
            inputs,
            corr.as_ref(),
            &[],
            false,
            progress,
        )
    })
}

/// As [`process_all`], but each cast's files are read from disk when its
/// turn comes and dropped when it is done, so memory holds the results and
/// only the casts in flight (one per thread), whatever the cruise's length.
pub fn process_streaming(
    cruise: &Cruise,
    inputs: &CruiseInputs,
    correction: impl Fn(usize) -> Box<dyn HeadingCorrection> + Sync,
    what: &str,
    verbosity: Verbosity,
) -> Vec<CastOutcome> {
    streaming_with(
        cruise,
        inputs,
        correction,
        |_| Vec::new(),
        false,
        what,
        verbosity,
    )
}

/// As [`process_streaming`], for the products alone (no heading fit
/// follows): each result keeps of its cast only what the products take
/// (`keep_for_products`: no bins), so that memory holds per cast its
/// results, not its pings. Its results cannot be fitted or processed again.
pub fn process_for_products(
    cruise: &Cruise,
    inputs: &CruiseInputs,
    correction: impl Fn(usize) -> Box<dyn HeadingCorrection> + Sync,
    what: &str,
    verbosity: Verbosity,
) -> Vec<CastOutcome> {
    streaming_with(
        cruise,
        inputs,
        correction,
        |_| Vec::new(),
        true,
        what,
        verbosity,
    )
}

/// The corrected pass: every cast of `first` (the uncorrected pass of
/// [`first_pass`], in cruise order) processed again with `correction(k)`
/// from its assembled cast ([`ladcp_shear::reprocess_cast`]: the same
/// result as from its files, without reading, decoding and assembling them
/// again), its defects and sources those of the first pass. A cast the
/// first pass could not process, or whose uplooker it already aligned (the
/// uplooker on the downlooker's compass), is read and processed from its
/// files ([`process_streaming`]'s way).
///
/// Memory: once a cast's corrected result is made, the first pass's
/// assembled cast is emptied (no ensembles, no references: its profiles,
/// summary and log stay) and the corrected result keeps of its cast only
/// what the products need (`keep_for_products`: no bins).
pub fn reprocess_all(
    cruise: &Cruise,
    inputs: &CruiseInputs,
    first: &mut [CastOutcome],
    correction: impl Fn(usize) -> Box<dyn HeadingCorrection> + Sync,
    what: &str,
    verbosity: Verbosity,
) -> Vec<CastOutcome> {
    let progress = Progress::new(what, cruise.casts.len(), verbosity);
    first
        .par_iter_mut()
        .zip(cruise.casts.par_iter())
        .enumerate()
        .map(|(k, (o, cast))| {
            let corr = correction(k);
            let again = o.result.as_mut().ok().and_then(|r| {
                let result = match reprocess_cast(r, corr.as_ref(), &shear_config(cruise, cast)) {
                    Ok(mut again) => {
                        r.cast.ensembles = Vec::new();
                        r.cast.reference = Vec::new();
                        keep_for_products(&mut again);
                        Ok(again)
                    }
                    Err(ReprocessError::Aligned) => return None,
                    Err(ReprocessError::Cast(e)) => Err(CastFailure::from(e)),
                };
                progress.cast(&progress_line(cast, &result));
                Some(result)
            });
            match again {
                Some(result) => CastOutcome {
                    config: cast.clone(),
                    result,
                    defects: o.defects.clone(),
                    sources: o.sources.clone(),
                },
                None => from_files(cruise, cast, inputs, corr.as_ref(), &[], true, &progress),
            }
        })
        .collect()
}

/// The first pass of a heading fit that the products follow: every cast
/// of `cruise` read and processed without correction as its turn comes
/// ([`process_streaming`]'s way, with the [`first_pass`] configuration),
/// its part of the fit ([`cast_part`]: its SADCP windows and cast problem)
/// made as soon as it is done, and its result then kept for the products
/// alone (`keep_for_products`: no bins). So memory holds per cast its
/// result and its cast problem, not its pings, whatever the cruise's
/// length. The fit is [`fit_parts`](super::fit_parts) with
/// [`first_again`] (its second round); the corrected pass reads the
/// casts' files again ([`corrected_pass`]).
pub fn first_pass_for_fit(
    cruise: &Cruise,
    inputs: &CruiseInputs,
    verbosity: Verbosity,
) -> Result<(Vec<CastOutcome>, Vec<CastPart>)> {
    let first = first_pass(cruise, true);
    let progress = Progress::new("process", cruise.casts.len(), verbosity);
    let both = first
        .casts
        .par_iter()
        .map(|cast| {
            let mut o = from_files(&first, cast, inputs, &NoCorrection, &[], false, &progress);
            let part = cast_part(cruise, inputs, &o)?;
            if let Ok(r) = &mut o.result {
                keep_for_products(r);
            }
            Ok((o, part))
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(both.into_iter().unzip())
}

/// Cast `k`'s result of [`first_pass_for_fit`] made again from its files,
/// in full (`None` if it fails): what the fit's second round takes of a
/// cast ([`fit_parts`](super::fit_parts)).
pub fn first_again<'a>(
    cruise: &Cruise,
    inputs: &CruiseInputs,
    k: usize,
) -> Option<std::borrow::Cow<'a, CastResult>> {
    let cast = cruise.casts.get(k)?;
    let files = read_cast(cast).ok()?;
    let first = first_pass(cruise, true);
    process_one(&first, cast, &files, inputs, &NoCorrection, &[])
        .ok()
        .map(std::borrow::Cow::Owned)
}

/// The corrected pass after a fit on [`first_pass_for_fit`]'s results
/// (`first`, in cruise order): every cast read and processed again from
/// its files with `correction(k)`, for the products alone (as
/// [`process_for_products`]: its result keeps no bins). A first-pass
/// result keeps no ensembles once its cast's corrected result is made
/// (the products take the corrected one; where it failed, the first), so
/// that the pass frees as it goes what it adds.
pub fn corrected_pass(
    cruise: &Cruise,
    inputs: &CruiseInputs,
    first: &mut [CastOutcome],
    correction: impl Fn(usize) -> Box<dyn HeadingCorrection> + Sync,
    verbosity: Verbosity,
) -> Vec<CastOutcome> {
    let progress = Progress::new("correct", cruise.casts.len(), verbosity);
    first
        .par_iter_mut()
        .zip(cruise.casts.par_iter())
        .enumerate()
        .map(|(k, (o, cast))| {
            let corr = correction(k);
            let again = from_files(cruise, cast, inputs, corr.as_ref(), &[], true, &progress);
            if let (Ok(r), Ok(_)) = (&mut o.result, &again.result) {
                r.cast.ensembles = Vec::new();
            }
            again
        })
        .collect()
}

/// A result reduced to what the products take of its cast once
/// its profiles are made: each ensemble's time and package depth and the
/// downlooker's heading, pitch and roll (the track and attitude of the
/// figures and the NetCDF), the ship's displacement. The bins, the bottom
/// track, the uplooker's ensembles and the references go (about nine
/// tenths of an assembled cast), so that the products hold per cast its
/// results, not its pings; the cast can no longer be processed again.
fn keep_for_products(r: &mut CastResult) {
    r.cast.reference = Vec::new();
    // The editing outcome per bin goes with the bins (its counts stay).
    let mask = &mut r.profiles.mask;
    (mask.down, mask.up, mask.bottom_track) = (Vec::new(), Vec::new(), Vec::new());
    for e in &mut r.cast.ensembles {
        e.up = None;
        if let Some(h) = &mut e.down {
            h.bins = Vec::new();
            h.bottom_track = None;
        }
    }
}

/// [`process_streaming`] with reference velocities `reference(k)` for cast
/// `k` (the SADCP-constrained pass; none elsewhere), its results for the
/// products alone when `for_products`.
fn streaming_with(
    cruise: &Cruise,
    inputs: &CruiseInputs,
    correction: impl Fn(usize) -> Box<dyn HeadingCorrection> + Sync,
    reference: impl Fn(usize) -> Vec<ReferenceVelocity> + Sync,
    for_products: bool,
    what: &str,
    verbosity: Verbosity,
) -> Vec<CastOutcome> {
    for_each_cast(cruise, what, verbosity, |k, cast, progress| {
        from_files(
            cruise,
            cast,
            inputs,
            correction(k).as_ref(),
            &reference(k),
            for_products,
            progress,
        )
    })
}

/// Read one cast's files and process them (a read failure is its outcome).
fn from_files(
    cruise: &Cruise,
    cast: &CastConfig,
    inputs: &CruiseInputs,
    correction: &dyn HeadingCorrection,
    reference: &[ReferenceVelocity],
    for_products: bool,
    progress: &Progress,
) -> CastOutcome {
    let files = read_cast(cast).map_err(ReadError::from);
    outcome(
        cruise,
        cast,
        files.as_ref(),
        inputs,
        correction,
        reference,
        for_products,
        progress,
    )
}

/// The shipboard ADCP over a processed cast as reference velocities for the
/// SADCP-constrained final inversion (`[sadcp] constraint_sigma_m_s`,
/// LDEO's `sadcpfac`): the SADCP profiles whose averaging intervals overlap
/// the cast, averaged per depth cell, each good cell one reference of the
/// configured standard error per component. Empty when the constraint is
/// not configured, the SADCP was not read, or it does not cover the cast
/// (the comparison windows' own warnings say why).
pub fn sadcp_references(
    cruise: &Cruise,
    inputs: &CruiseInputs,
    r: &CastResult,
) -> Vec<ReferenceVelocity> {
    let (Some(sigma_m_s), Some(data)) = (cruise.sadcp_constraint_sigma_m_s, &inputs.sadcp) else {
        return Vec::new();
    };
    let s = &r.summary;
    let options = ladcp_sadcp::WindowOptions {
        // One window as long as the cast: the SADCP averaged over it.
        window_minutes: ((s.end_time.0 - s.start_time.0) / 60.0).max(1.0 / 60.0),
        max_distance_km: cruise.heading.max_distance_km,
    };
    match ladcp_sadcp::select_cast(
        data,
        s.start_time,
        s.end_time,
        s.lat_deg,
        s.lon_deg,
        &options,
    ) {
        Ok(w) => w
            .start
            .cells
            .iter()
            .map(|c| ReferenceVelocity {
                depth_m: c.depth_m,
                u_m_s: c.u_m_s,
                v_m_s: c.v_m_s,
                sigma_m_s,
            })
            .collect(),
        Err(_) => Vec::new(),
    }
}

/// The final profiles with the SADCP as a constraint, when `[sadcp]
/// constraint_sigma_m_s` is set and the SADCP was read: every cast of
/// `outcomes` (the unconstrained pass, which gives each cast's time and
/// place) processed again with the same corrections and its
/// [`sadcp_references`]. `None` otherwise. The heading fit and its
/// comparisons never see these: they take the unconstrained pass.
pub fn constrained_pass(
    cruise: &Cruise,
    inputs: &CruiseInputs,
    outcomes: &[CastOutcome],
    correction: impl Fn(usize) -> Box<dyn HeadingCorrection> + Sync,
    verbosity: Verbosity,
) -> Option<Vec<CastOutcome>> {
    cruise.sadcp_constraint_sigma_m_s?;
    inputs.sadcp.as_ref()?;
    // A cast that failed fails again the same way, without references.
    let reference = |k: usize| match &outcomes[k].result {
        Ok(r) => sadcp_references(cruise, inputs, r),
        Err(_) => Vec::new(),
    };
    Some(streaming_with(
        cruise,
        inputs,
        correction,
        reference,
        true,
        "constrain",
        verbosity,
    ))
}

/// Process every cast without heading correction. For a heading fit
/// (`for_fit`), heads mounted alike estimate no up/down compass offset in
/// this first pass: estimated before the correction is known it carries
/// the heading error, and the fit follows the uplooker's rotation closely;
/// heads mounted alike need none. Heads mounted apart go on the
/// downlooker's compass with the offset estimated, and the fit estimates it
/// again under its correction (`fit_headings`). The corrected pass
/// ([`corrections`](super::corrections)) processes as configured
/// (docs/heading.md, "Two heads, one compass").
pub fn process_uncorrected(
    cruise: &Cruise,
    inputs: &CruiseInputs,
    files: &[Result<CastFiles, ReadError>],
    for_fit: bool,
    verbosity: Verbosity,
) -> Vec<CastOutcome> {
    process_all(
        &first_pass(cruise, for_fit),
        inputs,
        files,
        |_| Box::new(NoCorrection) as Box<dyn HeadingCorrection>,
        "process",
        verbosity,
    )
}

/// The configuration of the uncorrected pass: for a heading fit, marked as
/// its first pass (`first_pass_of_fit`: heads mounted alike get no up/down
/// offset, see [`process_uncorrected`]) and without the barotropic velocity
/// of each reference alone (`skip_barotropic_references`).
pub fn first_pass(cruise: &Cruise, for_fit: bool) -> Cruise {
    let mut first = cruise.clone();
    first.shear.processing.first_pass_of_fit = for_fit;
    // Its results feed the fit; the products take the corrected pass's,
    // which re-inverts without each reference ([`reprocess_all`]).
    first.shear.skip_barotropic_references = for_fit;
    first
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::convert::cast_product;

    /// The bundled example cruise and its inputs.
    fn example() -> (Cruise, CruiseInputs) {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../fixtures/example/cruise.toml");
        let cruise = Cruise::load(&path).unwrap();
        let inputs = super::super::read_inputs(&cruise, true).unwrap();
        (cruise, inputs)
    }

    /// The bins a result holds.
    fn bins(r: &CastResult) -> usize {
        r.cast
            .ensembles
            .iter()
            .flat_map(|e| [&e.down, &e.up])
            .flatten()
            .map(|h| h.bins.len())
            .sum()
    }

    /// The bins an outcome's result holds.
    fn bins_of(o: &CastOutcome) -> usize {
        o.result.as_ref().map_or(0, bins)
    }

    /// The first pass of a fit for the products keeps no bins; the fit on
    /// its parts is the fit on the first pass's results held in full, and
    /// its corrected pass (from the files) makes the products the held
    /// results' corrected pass (`reprocess_all`) makes, with the same
    /// sources.
    #[test]
    fn a_fit_on_the_parts_is_the_fit_on_the_held_results() {
        let (cruise, inputs) = example();
        let plain = fit_on_parts_and_held(&cruise, &inputs);
        // The second round with every corrected cast's outliers judged
        // again: the casts are made again from their files, or taken held,
        // and the fit moves.
        let mut rejudged = cruise.clone();
        rejudged.heading.rejudge_outliers = true;
        assert_ne!(fit_on_parts_and_held(&rejudged, &inputs), plain);
    }

    /// [`a_fit_on_the_parts_is_the_fit_on_the_held_results`] for one
    /// configuration; the corrections fitted.
    fn fit_on_parts_and_held(cruise: &Cruise, inputs: &CruiseInputs) -> String {
        let none = |_| Box::new(NoCorrection) as Box<dyn HeadingCorrection>;
        let (mut before, mut parts) = first_pass_for_fit(cruise, inputs, Verbosity::Quiet).unwrap();
        let first = first_pass(cruise, true);
        let mut held = process_streaming(&first, inputs, none, "process", Verbosity::Quiet);
        for (b, h) in before.iter().zip(&held) {
            assert_eq!(bins_of(b), 0, "cast {}", b.config.id);
            assert!(bins_of(h) > 1000, "cast {}", h.config.id);
        }
        let fit = super::super::fit_parts(cruise, inputs, &mut parts, |k| {
            first_again(cruise, inputs, k)
        })
        .unwrap();
        let fit_held = super::super::fit_headings(cruise, inputs, &held).unwrap();
        assert!(fit.applied.iter().flatten().count() > 1);
        assert_eq!(
            format!("{:?}", fit.applied),
            format!("{:?}", fit_held.applied)
        );
        let after = corrected_pass(
            cruise,
            inputs,
            &mut before,
            super::super::corrections(&fit),
            Verbosity::Quiet,
        );
        let after_held = reprocess_all(
            cruise,
            inputs,
            &mut held,
            super::super::corrections(&fit_held),
            "correct",
            Verbosity::Quiet,
        );
        for (a, h) in after.iter().zip(&after_held) {
            assert_eq!(a.sources, h.sources, "cast {}", a.config.id);
            let p = |o: &CastOutcome| {
                let r = o.result.as_ref().unwrap();
                format!("{:?}", cast_product(cruise, r, None, &o.sources, &[]))
            };
            assert_eq!(p(a), p(h), "cast {}", a.config.id);
        }
        format!("{:?}", fit.applied)
    }

    /// The corrected pass (and any pass for the products alone) keeps no bin of
    /// any cast, and the products it makes (track, attitude, the rest of
    /// the cast's product) are those of the full corrected result, made
    /// here by `reprocess_cast` directly.
    #[test]
    fn results_for_products_keep_no_bins_and_the_same_products() {
        let (cruise, inputs) = example();
        let none = |_| Box::new(NoCorrection) as Box<dyn HeadingCorrection>;
        let first = first_pass(&cruise, true);
        let mut before = process_streaming(&first, &inputs, none, "process", Verbosity::Quiet);
        let plain = process_for_products(&cruise, &inputs, none, "process", Verbosity::Quiet);
        // A pass that a fit may follow keeps its bins (the fit and the
        // corrected pass need them); a pass for the products alone does not.
        for (b, p) in before.iter().zip(&plain) {
            assert!(
                bins(b.result.as_ref().unwrap()) > 1000,
                "cast {}",
                b.config.id
            );
            assert_eq!(bins(p.result.as_ref().unwrap()), 0, "cast {}", p.config.id);
        }
        let full: Vec<CastResult> = before
            .iter()
            .zip(&cruise.casts)
            .map(|(o, c)| {
                let r = o.result.as_ref().unwrap();
                reprocess_cast(r, &NoCorrection, &shear_config(&cruise, c)).unwrap()
            })
            .collect();
        let after = reprocess_all(
            &cruise,
            &inputs,
            &mut before,
            none,
            "correct",
            Verbosity::Quiet,
        );
        assert_eq!(after.len(), cruise.casts.len());
        for (o, f) in after.iter().zip(&full) {
            let kept = o.result.as_ref().unwrap();
            assert_eq!(bins(kept), 0, "cast {}", o.config.id);
            assert!(bins(f) > 1000, "cast {}", o.config.id);
            let p = |r| cast_product(&cruise, r, None, &o.sources, &[]);
            let (pk, pf) = (p(kept), p(f));
            assert!(pf.track.time.len() > 100 && pf.attitude.time.len() > 100);
            // Debug prints every double exactly (and NaN as NaN, which `==`
            // would not equal).
            assert_eq!(format!("{pk:?}"), format!("{pf:?}"), "cast {}", o.config.id);
        }
    }
}
