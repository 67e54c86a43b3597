//! The cruise pipeline: read every input named by a [`Cruise`], process the
//! casts in parallel, fit the heading correction, and write the products.
//!
//! File reading and writing happen here and nowhere below: the library
//! crates get bytes and return data.

use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use anyhow::{Context, Result};
use ladcp_compass::{HeadingCorrection, NoCorrection, Sinusoid};
use ladcp_gridopt::{
    CastProblem, CastSearch as SearchResult, Correction, FieldFit, GroupFit, cast_problem,
};
use ladcp_io::ctd::{CtdSeries, read_ctd_from};
use ladcp_io::nav::{DEFAULT_MAX_GAP_S, NavSeries, read_nav_within};
use ladcp_sadcp::{
    CastSadcp, CompareOptions, ComparisonPlan, CruiseStats, Metrics, SadcpData, WindowOptions,
    select_cast,
};
use ladcp_shear::{CastInputs, CastResult, Config as ShearConfig, process_cast};
use ladcp_units::UtcTime;
use rayon::prelude::*;

use crate::atomic::{OutputError, write_bytes_atomic};
use crate::castlog::{cast_log, decision_line};
use crate::config::{CastConfig, Cruise, HeadingModel};
use crate::fields::CastFields;
use crate::layout::Layout;
use crate::provenance::{self, Sources};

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

/// The raw inputs of one cast, read and decoded.
pub struct CastFiles {
    /// Downlooker ensembles.
    pub down: Vec<ladcp_rdi::Ensemble>,
    /// Uplooker ensembles.
    pub up: Option<Vec<ladcp_rdi::Ensemble>>,
    /// CTD series.
    pub ctd: Option<CtdSeries>,
    /// Lines describing recoverable defects found while reading.
    pub defects: Vec<String>,
    /// The files' checksums and the instruments.
    pub sources: Sources,
}

/// The cruise-level inputs.
pub struct CruiseInputs {
    /// Navigation, when configured.
    pub nav: Option<NavSeries>,
    /// Shipboard ADCP, when configured.
    pub sadcp: Option<SadcpData>,
    /// Lines describing recoverable defects of the navigation and SADCP
    /// files (records skipped, with file and line). The fixes left out as
    /// outside the casts' time spans are counted in the navigation
    /// ([`NavSeries::outside_window`]).
    pub defects: Vec<String>,
}

/// One cast's outcome.
pub struct CastOutcome {
    /// The cast's configuration.
    pub config: CastConfig,
    /// The processing result, or why it failed.
    pub result: Result<CastResult, String>,
    /// Recoverable defects found while reading its files.
    pub defects: Vec<String>,
    /// Its files' checksums, its instruments and the input warnings.
    pub sources: Sources,
}

fn read_pd0(path: &Path, defects: &mut Vec<String>) -> Result<Vec<ladcp_rdi::Ensemble>> {
    let decoded = ladcp_rdi::decode_file(path)?;
    for d in &decoded.diagnostics {
        defects.push(format!("{}: {d}", path.display()));
    }
    anyhow::ensure!(
        !decoded.ensembles.is_empty(),
        "{}: no PD0 ensemble found in {} bytes",
        path.display(),
        decoded.bytes
    );
    Ok(decoded.ensembles)
}

/// Checks that most of a head's ensembles look the way the configuration
/// says (`up`): the PD0 orientation bit (its tilt switch). A file of the
/// other head is an error that suggests the swap.
fn check_orientation(path: &Path, ensembles: &[ladcp_rdi::Ensemble], up: bool) -> Result<()> {
    let wrong = ensembles.iter().filter(|e| e.is_up_looking() != up).count();
    if 2 * wrong > ensembles.len() {
        let (said, is) = if up { ("up", "down") } else { ("down", "up") };
        anyhow::bail!(
            "{}: given as the {said}looker, but {wrong} of {} ensembles look {is} (PD0 orientation): are `down` and `up` swapped?",
            path.display(),
            ensembles.len()
        );
    }
    Ok(())
}

/// Read the files of one cast.
pub fn read_cast(cast: &CastConfig) -> Result<CastFiles> {
    let mut defects = Vec::new();
    let down = read_pd0(&cast.down, &mut defects)?;
    check_orientation(&cast.down, &down, false)?;
    let up = cast
        .up
        .as_deref()
        .map(|p| read_pd0(p, &mut defects))
        .transpose()?;
    if let (Some(p), Some(up)) = (&cast.up, &up) {
        check_orientation(p, up, true)?;
    }
    let ctd = cast
        .ctd
        .as_deref()
        .map(|p| -> Result<CtdSeries> {
            let file =
                std::fs::File::open(p).with_context(|| format!("reading {}", p.display()))?;
            let series = read_ctd_from(file, &p.display().to_string())?;
            for d in &series.diagnostics {
                defects.push(format!("{}: {d}", p.display()));
            }
            Ok(series)
        })
        .transpose()?;
    let mut sources = Sources {
        instruments: vec![provenance::instrument("downlooker", &down)],
        ..Sources::default()
    };
    if let Some(up) = &up {
        sources
            .instruments
            .push(provenance::instrument("uplooker", up));
    }
    for (role, path) in [
        ("down", Some(&cast.down)),
        ("up", cast.up.as_ref()),
        ("ctd", cast.ctd.as_ref()),
    ] {
        if let Some(p) = path {
            sources.inputs.push(provenance::input_file(role, p)?);
        }
    }
    Ok(CastFiles {
        down,
        up,
        ctd,
        defects,
        sources,
    })
}

/// The time spans (UTC) in which the casts can use navigation: each cast's
/// downlooker ensemble times (streamed, not kept) less its clock offset
/// (LADCP minus CTD clock: the configured one; else, with a CTD, any in
/// the offset search range plus the per-window search), widened by the
/// longest navigation gap interpolated across (`nav_max_gap_s`, at least
/// [`DEFAULT_MAX_GAP_S`]) and a minute. Casts whose PD0 file cannot be
/// opened have none (they fail when read); `None` when no cast has one.
fn nav_spans(cruise: &Cruise) -> Option<Vec<(UtcTime, UtcTime)>> {
    let spans: Vec<(UtcTime, UtcTime)> = cruise
        .casts
        .par_iter()
        .filter_map(|cast| {
            let file = std::fs::File::open(&cast.down).ok()?;
            let (first, last) = ladcp_rdi::Decoder::new(std::io::BufReader::new(file))
                .filter_map(|e| e.ok()?.time().unix_seconds())
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), t| {
                    (a.min(t), b.max(t))
                });
            if first > last {
                return None;
            }
            let cfg = shear_config(cruise, cast);
            let (low, high) = match (cfg.processing.clock_offset_s, &cast.ctd) {
                (Some(o), _) => (o, o),
                (None, Some(_)) => {
                    let lag = &cfg.lag;
                    let half = lag.search_half_width_s.abs() + lag.window_search_s.abs();
                    (lag.search_center_s - half, lag.search_center_s + half)
                }
                (None, None) => (0.0, 0.0),
            };
            let margin = cfg.processing.nav_max_gap_s.max(DEFAULT_MAX_GAP_S) + 60.0;
            Some((UtcTime(first - high - margin), UtcTime(last - low + margin)))
        })
        .collect();
    (!spans.is_empty()).then_some(spans)
}

/// Read the cruise-level files, streaming: navigation only within the
/// casts' time spans (see `nav_spans`; all of it when none is known). Their
/// recoverable defects go to [`CruiseInputs::defects`] (the commands write
/// them to `logs/inputs.log` and count them on standard error).
pub fn read_cruise_inputs(cruise: &Cruise) -> Result<CruiseInputs> {
    read_inputs(cruise, true)
}

/// As [`read_cruise_inputs`]; when `sadcp_required` is false, a SADCP file
/// that cannot be read is a warning (in [`CruiseInputs::defects`] and on
/// standard error) and the cruise goes on without it.
pub fn read_inputs(cruise: &Cruise, sadcp_required: bool) -> Result<CruiseInputs> {
    let mut defects = Vec::new();
    let nav = cruise
        .nav
        .as_deref()
        .map(|p| -> Result<NavSeries> {
            let file =
                std::fs::File::open(p).with_context(|| format!("reading {}", p.display()))?;
            let name = p.display().to_string();
            let nav = match nav_spans(cruise) {
                Some(spans) => read_nav_within(file, &name, &spans)?,
                None => ladcp_io::nav::read_nav_from(file, &name)?,
            };
            for d in &nav.diagnostics {
                defects.push(format!("{name}: {d}"));
            }
            Ok(nav)
        })
        .transpose()?;
    let sadcp = match cruise
        .sadcp
        .as_deref()
        .map(|p| (p, ladcp_sadcp::read_path(p)))
    {
        None => None,
        Some((p, Ok(data))) => {
            for d in data.diagnostics.defects() {
                defects.push(format!("{}: {d}", p.display()));
            }
            Some(data)
        }
        Some((_, Err(e))) if !sadcp_required => {
            let line = format!("SADCP not used (not needed here): {e}");
            eprintln!("warning: {line}");
            defects.push(line);
            None
        }
        Some((_, Err(e))) => return Err(e.into()),
    };
    Ok(CruiseInputs {
        nav,
        sadcp,
        defects,
    })
}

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

/// Process one cast with a heading correction.
pub fn process_one(
    cruise: &Cruise,
    cast: &CastConfig,
    files: &CastFiles,
    inputs: &CruiseInputs,
    correction: &dyn HeadingCorrection,
) -> Result<CastResult, String> {
    let cast_inputs = CastInputs {
        down: &files.down,
        up: files.up.as_deref(),
        ctd: files.ctd.as_ref(),
        nav: inputs.nav.as_ref(),
        correction,
        reference: &[],
    };
    process_cast(&cast_inputs, &shear_config(cruise, cast)).map_err(|e| e.to_string())
}

struct Progress {
    bar: Option<indicatif::ProgressBar>,
    verbosity: Verbosity,
    done: AtomicUsize,
    total: usize,
}

impl Progress {
    fn new(what: &str, total: usize, verbosity: Verbosity) -> Self {
        let bar = (verbosity != Verbosity::Quiet && std::io::stderr().is_terminal()).then(|| {
            let bar = indicatif::ProgressBar::new(total as u64);
            bar.set_style(
                indicatif::ProgressStyle::with_template(
                    "{msg:>10} [{bar:30}] {pos}/{len} casts {elapsed}",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
                .progress_chars("=> "),
            );
            bar.set_message(what.to_string());
            bar
        });
        Progress {
            bar,
            verbosity,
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
            None if self.verbosity != Verbosity::Quiet => eprintln!("[{k}/{}] {line}", self.total),
            None => {}
        }
    }

    fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

/// One cast's outcome from its files (or why they could not be read).
fn outcome(
    cruise: &Cruise,
    cast: &CastConfig,
    files: Result<&CastFiles, &String>,
    inputs: &CruiseInputs,
    correction: &dyn HeadingCorrection,
    progress: &Progress,
) -> CastOutcome {
    let (result, defects, sources) = match files {
        Ok(f) => {
            let mut sources = f.sources.clone();
            let result = process_one(cruise, cast, f, inputs, correction).and_then(|r| {
                check_coverage(cruise, cast, f, inputs, &r, &mut sources.warnings)?;
                Ok(r)
            });
            (result, f.defects.clone(), sources)
        }
        Err(e) => (Err(e.clone()), Vec::new(), Sources::default()),
    };
    let line = match &result {
        Ok(r) => format!(
            "cast {}: {} ensembles to {:.0} m, clock offset {:.1} s",
            cast.id, r.summary.n_ensembles, r.summary.max_depth_m, r.summary.clock_offset_s
        ),
        Err(e) => format!("cast {}: FAILED: {e}", cast.id),
    };
    progress.cast(&line);
    CastOutcome {
        config: cast.clone(),
        result,
        defects,
        sources,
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
) -> Result<(), String> {
    if let (Some(ctd), Some(path)) = (&files.ctd, &cast.ctd) {
        let problems = [
            provenance::binned_ctd(ctd),
            provenance::ctd_coverage(ctd, r, &files.down),
        ];
        for why in problems.into_iter().flatten() {
            let line = format!("CTD file {}: {why}", path.display());
            if !cruise.checks.force {
                return Err(format!(
                    "{line} (set [checks] force = true to process it anyway)"
                ));
            }
            warnings.push(format!("{line} (processed anyway: [checks] force = true)"));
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
    let out = cruise
        .casts
        .par_iter()
        .enumerate()
        .map(|(k, cast)| each(k, cast, &progress))
        .collect();
    progress.finish();
    out
}

/// Read and process every cast (in parallel), each with the correction
/// `correction(k)` for cast `k`, from files already read ([`read_all`]:
/// one entry per cast). One failing cast does not stop the others.
pub fn process_all(
    cruise: &Cruise,
    inputs: &CruiseInputs,
    files: &[Result<CastFiles, String>],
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
    for_each_cast(cruise, what, verbosity, |k, cast, progress| {
        let files = read_cast(cast).map_err(|e| format!("{e:#}"));
        let corr = correction(k);
        outcome(
            cruise,
            cast,
            files.as_ref(),
            inputs,
            corr.as_ref(),
            progress,
        )
    })
}

/// Process every cast without heading correction. For a heading fit
/// (`for_fit`) with the uplooker on its own compass, the up/down compass
/// offset is not estimated in this first pass: estimated from uncorrected
/// velocities it absorbs part of the difference between the two compasses'
/// errors, and the fit would start from rotated uplooker data. With the
/// uplooker on the downlooker's compass both heads carry one compass error,
/// the offset is the mounting left after the heading difference, and the
/// first pass estimates it as the corrected pass does (without it the fit
/// would take the mean heading difference, which the compass errors move
/// by several degrees, as the mounting). The corrected pass
/// ([`corrections`]) estimates it as configured.
pub fn process_uncorrected(
    cruise: &Cruise,
    inputs: &CruiseInputs,
    files: &[Result<CastFiles, String>],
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

/// The configuration of the uncorrected pass: for a heading fit with the
/// uplooker on its own compass, without the up/down compass offset (see
/// [`process_uncorrected`]).
pub fn first_pass(cruise: &Cruise, for_fit: bool) -> Cruise {
    let mut first = cruise.clone();
    if for_fit && !first.shear.processing.up_compass_from_down {
        first.shear.processing.up_down_offset = false;
    }
    first
}

/// Read every cast's files in parallel; a cast whose files fail keeps its error.
pub fn read_all(cruise: &Cruise) -> Vec<Result<CastFiles, String>> {
    cruise
        .casts
        .par_iter()
        .map(|c| read_cast(c).map_err(|e| format!("{e:#}")))
        .collect()
}

fn num(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.6}")
    } else {
        String::new()
    }
}

fn opt(x: Option<f64>) -> String {
    x.map(num).unwrap_or_default()
}

/// `summary.csv` as the interchange spec fixes it, plus `status` and `error`.
pub fn summary_csv(outcomes: &[CastOutcome]) -> String {
    let mut s = String::from(
        "cast,start_time,end_time,lat,lon,max_depth_m,bottom_depth_m,n_ensembles,clock_offset_s,declination_deg,status,error\n",
    );
    for o in outcomes {
        match &o.result {
            Ok(r) => {
                let m = &r.summary;
                let _ = writeln!(
                    s,
                    "{},{},{},{},{},{},{},{},{},{},ok,",
                    csv_field(&o.config.id),
                    m.start_time.to_iso8601_millis(),
                    m.end_time.to_iso8601_millis(),
                    num(m.lat_deg),
                    num(m.lon_deg),
                    num(m.max_depth_m),
                    opt(m.bottom_depth_m),
                    m.n_ensembles,
                    num(m.clock_offset_s),
                    num(m.declination_deg),
                );
            }
            Err(e) => {
                let _ = writeln!(
                    s,
                    "{},,,,,,,,,,failed,{}",
                    csv_field(&o.config.id),
                    csv_field(e)
                );
            }
        }
    }
    s
}

/// One CSV field (RFC 4180): quoted when it holds a comma, a quote, a
/// line break or leading/trailing space, with quotes doubled; every text
/// round-trips through a CSV reader unchanged.
pub fn csv_field(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) || text.trim() != text {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

/// `profiles/<cast>.csv`: the final absolute profile.
pub fn profile_csv(r: &CastResult) -> String {
    let p = r.final_profile();
    let mut s = String::from("depth_m,u_m_s,v_m_s,u_err_m_s,v_err_m_s\n");
    for i in 0..p.depth_m.len() {
        let _ = writeln!(
            s,
            "{},{},{},{},{}",
            num(p.depth_m[i]),
            num(p.u_m_s[i]),
            num(p.v_m_s[i]),
            num(p.u_err_m_s[i]),
            num(p.v_err_m_s[i])
        );
    }
    s
}

/// Write `logs/inputs.log`: the cruise-wide inputs (navigation, SADCP) and
/// every recoverable defect found reading them, one `input defect:` line
/// each (the per-cast files' defects are in the cast logs).
pub fn write_inputs_log(out: &Layout, cruise: &Cruise, inputs: &CruiseInputs) -> Result<()> {
    let path = out.inputs_log();
    create_parent(&path)?;
    let mut log = format!("cruise {}\n", cruise.name);
    let shown = |p: &Option<PathBuf>| {
        p.as_ref()
            .map_or("none".into(), |p| p.display().to_string())
    };
    let _ = writeln!(log, "navigation {}", shown(&cruise.nav));
    if let Some(nav) = &inputs.nav {
        let _ = writeln!(
            log,
            "navigation: {} fixes kept, {} outside the casts' time spans not kept",
            nav.time.len(),
            nav.outside_window
        );
    }
    let _ = writeln!(log, "sadcp {}", shown(&cruise.sadcp));
    for d in &inputs.defects {
        let _ = writeln!(log, "input defect: {d}");
    }
    let _ = writeln!(log, "{} input defects", inputs.defects.len());
    Ok(write_bytes_atomic(&path, log.as_bytes())?)
}

/// Write `summary.csv`, `profiles/<cast>.csv` and `logs/<cast>.log` under
/// `out`; with a heading fit, each log says the cast's correction.
pub fn write_cast_tables(
    out: &Layout,
    cruise: &Cruise,
    outcomes: &[CastOutcome],
    fit: Option<&HeadingFit>,
) -> Result<()> {
    create_dir(&out.folder(&["profiles"])?)?;
    create_dir(&out.folder(&["logs"])?)?;
    for (k, o) in outcomes.iter().enumerate() {
        if let Ok(r) = &o.result {
            write_bytes_atomic(&out.profile_csv(&o.config.id)?, profile_csv(r).as_bytes())?;
        }
        let applied = fit.and_then(|f| f.applied.get(k)?.as_ref());
        write_bytes_atomic(
            &out.cast_log(&o.config.id)?,
            cast_log(cruise, o, applied).as_bytes(),
        )?;
    }
    write_bytes_atomic(&out.summary_csv(), summary_csv(outcomes).as_bytes())?;
    Ok(())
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
    pub windows: Vec<Result<CastSadcp, String>>,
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

/// Fit the heading correction on processed casts.
pub fn fit_headings(
    cruise: &Cruise,
    inputs: &CruiseInputs,
    outcomes: &[CastOutcome],
) -> Result<HeadingFit> {
    let sadcp = inputs.sadcp.as_ref().context(
        "heading fitting needs shipboard ADCP: add a [sadcp] section to the cruise file",
    )?;
    let h = &cruise.heading;
    let wopts = WindowOptions {
        window_minutes: h.window_minutes,
        max_distance_km: h.max_distance_km,
    };
    let copts = CompareOptions {
        min_depth_m: h.min_depth_m,
        max_depth_m: h.max_depth_m,
    };
    let windows_per_cast: Vec<Result<CastSadcp, String>> = outcomes
        .iter()
        .map(|o| match &o.result {
            Ok(r) => {
                let s = &r.summary;
                select_cast(
                    sadcp,
                    s.start_time,
                    s.end_time,
                    s.lat_deg,
                    s.lon_deg,
                    &wopts,
                )
                .map_err(|e| e.to_string())
                .and_then(|w| {
                    let top = h.min_depth_m.unwrap_or(f64::NEG_INFINITY);
                    let in_range = |cells: &[ladcp_sadcp::WindowCell]| {
                        cells
                            .iter()
                            .filter(|c| c.depth_m >= top && c.depth_m <= h.max_depth_m)
                            .count()
                    };
                    let good = in_range(&w.start.cells) + in_range(&w.end.cells);
                    if good > 0 && good < MIN_SADCP_CELLS {
                        Err(format!(
                            "the SADCP windows hold only {good} good cells above {} m \
                             (at least {MIN_SADCP_CELLS} are needed for a correction)",
                            h.max_depth_m
                        ))
                    } else if w.start.cells.is_empty() && w.end.cells.is_empty() {
                        Err(format!(
                            "the SADCP windows hold {} and {} profiles but no good cell \
                             (all flagged or fill values)",
                            w.start.n_profiles, w.end.n_profiles
                        ))
                    } else {
                        Ok(w)
                    }
                })
            }
            Err(_) => Err("cast not processed".to_string()),
        })
        .collect();
    // One problem per processed cast, built in parallel (the linear response
    // is the costly part). A cast whose comparison cannot be set up takes part
    // without one (flagged), and the reason replaces its windows.
    let max_harmonic = h.model.model().max_harmonic();
    let built: Vec<(usize, CastProblem, Option<String>)> = outcomes
        .par_iter()
        .enumerate()
        .filter_map(|(k, o)| {
            let r = o.result.as_ref().ok()?;
            let group = o.config.group.as_deref().unwrap_or("default");
            let make = |w| {
                cast_problem(
                    &o.config.id,
                    group,
                    r,
                    &cruise.shear.inversion,
                    w,
                    &copts,
                    max_harmonic,
                )
            };
            Some(match make(windows_per_cast[k].as_ref().ok()) {
                Ok(p) => (k, p, None),
                Err(e) => {
                    let p = make(None).ok()?;
                    (k, p, Some(format!("comparison not set up: {e}")))
                }
            })
        })
        .collect();
    let mut windows_per_cast = windows_per_cast;
    let mut cast_index = Vec::with_capacity(built.len());
    let mut problems: Vec<CastProblem> = Vec::with_capacity(built.len());
    for (k, p, why) in built {
        if let Some(why) = why {
            windows_per_cast[k] = Err(why);
        }
        cast_index.push(k);
        problems.push(p);
    }
    let fit = ladcp_gridopt::fit(&problems, h.model.model(), h.apply, &h.search)?;
    let mut applied: Vec<Option<Applied>> = vec![None; outcomes.len()];
    for (c, &k) in fit.casts.into_iter().zip(&cast_index) {
        applied[k] = c;
    }
    Ok(HeadingFit {
        search: fit.search,
        cast_index,
        applied,
        windows: windows_per_cast,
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
    /// Table 2, `(group, before, after)`: SADCP - LADCP pooled over the
    /// casts given a correction and compared both before and after, per
    /// group in cruise order, then `all` when there are several groups.
    pub table2: Vec<(String, CruiseStats, CruiseStats)>,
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
    let mut groups: Vec<String> = Vec::new();
    let mut pooled: Vec<(String, Metrics, Metrics)> = Vec::new();
    // Every compared cast, as its products are: a correction recorded but
    // not applied leaves the cast's "after" equal to its "before".
    for (k, o) in before.iter().enumerate() {
        if let (Some(b), Some(a)) = casts[k] {
            let g = group_of(o);
            if !groups.contains(&g) {
                groups.push(g.clone());
            }
            pooled.push((g, b, a));
        }
    }
    if groups.len() > 1 {
        groups.push("all".into());
    }
    let table2 = groups
        .into_iter()
        .map(|g| {
            let pool = |after: bool| {
                CruiseStats::pool(
                    pooled
                        .iter()
                        .filter(|(pg, _, _)| g == "all" || *pg == g)
                        .map(|(_, b, a)| if after { a } else { b }),
                )
            };
            let (b, a) = (pool(false), pool(true));
            (g, b, a)
        })
        .collect();
    Comparisons { casts, table2 }
}

/// `heading.csv` rows, `fields/` (the cruise's NetCDF, and CSV per cast
/// when `[output] field_csv`), and the Table 2 statistics, written under `out`.
pub fn write_heading(
    out: &Layout,
    cruise: &Cruise,
    before: &[CastOutcome],
    fit: &HeadingFit,
    cmp: &Comparisons,
) -> Result<String> {
    create_dir(&out.folder(&["fields"])?)?;
    let mut csv = String::from(
        "cast,a_deg,b_deg,amplitude_deg,phase_deg,err_before_m_s,err_after_m_s,n_compared,group,model,sigma_a_deg,sigma_b_deg,flags,applied,why,fitted_a_deg,fitted_b_deg\n",
    );
    let mut heading_log = format!("heading fit, model {}\n", fit.model.name());
    let mut fields = Vec::new();
    for g in &fit.groups {
        for note in &g.notes {
            let _ = writeln!(heading_log, "{note}");
        }
    }
    for (k, o) in before.iter().enumerate() {
        let Some(app) = &fit.applied[k] else { continue };
        // `a_deg`, `b_deg` are the coefficients applied (the interchange
        // spec): zero for a correction recorded but not applied, whose
        // fitted values are in `fitted_a_deg`, `fitted_b_deg`.
        let (a_applied, b_applied) = if app.applied() {
            (app.a_deg, app.b_deg)
        } else {
            (0.0, 0.0)
        };
        let s = Sinusoid {
            a_deg: a_applied,
            b_deg: b_applied,
        };
        let (mb, ma) = cmp.casts[k];
        let j = fit.cast_index.iter().position(|&c| c == k);
        let res = j.map(|j| &fit.search[j]);
        let group = group_of(o);
        let flags: Vec<String> = app.flags.iter().map(provenance::flag_name).collect();
        let (sa, sb) = app
            .sigma_deg
            .map_or((None, None), |(a, b)| (Some(a), Some(b)));
        let _ = writeln!(heading_log, "cast {}: {}", o.config.id, decision_line(app));
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            csv_field(&o.config.id),
            num(a_applied),
            num(b_applied),
            num(s.amplitude_deg()),
            num(s.phase_deg()),
            opt(mb.map(|m| m.mean_diff_magnitude_m_s)),
            opt(ma.map(|m| m.mean_diff_magnitude_m_s)),
            ma.map_or(0, |m| m.n_compared),
            csv_field(&group),
            app.model.name(),
            opt(sa),
            opt(sb),
            flags.join(";"),
            app.applied(),
            csv_field(&app.why.to_string()),
            num(app.a_deg),
            num(app.b_deg),
        );
        if let Some(search) = res {
            fields.push(CastFields {
                id: &o.config.id,
                search,
            });
        }
    }
    crate::fields::write_netcdf(&out.fields_netcdf(&cruise.name)?, &cruise.name, &fields)?;
    if cruise.output.field_csv {
        crate::fields::write_csv(out, &fields)?;
    }
    write_bytes_atomic(&out.heading_csv(), csv.as_bytes())?;
    create_dir(&out.folder(&["logs"])?)?;
    write_bytes_atomic(&out.heading_log(), heading_log.as_bytes())?;
    // Table 2: SADCP - LADCP pooled over the compared cells, per group and all.
    let mut table = String::from(
        "group,when,n_casts,n_cells,mean_du_m_s,mean_dv_m_s,mean_magnitude_m_s,rms_du_m_s,rms_dv_m_s\n",
    );
    let mut text = String::from(
        "group      when    casts  cells  mean u   mean v   mean |d|  rms u    rms v   (m/s, SADCP - LADCP)\n",
    );
    for (g, b, a) in &cmp.table2 {
        for (when, st) in [("before", b), ("after", a)] {
            let _ = writeln!(
                table,
                "{},{when},{},{},{},{},{},{},{}",
                csv_field(g),
                st.n_casts,
                st.n_cells,
                num(st.mean_du_m_s),
                num(st.mean_dv_m_s),
                num(st.mean_diff_magnitude_m_s),
                num(st.rms_du_m_s),
                num(st.rms_dv_m_s)
            );
            let _ = writeln!(
                text,
                "{:<10} {:<7} {:>5} {:>6} {:>8.4} {:>8.4} {:>8.4} {:>8.4} {:>8.4}",
                g,
                when,
                st.n_casts,
                st.n_cells,
                st.mean_du_m_s,
                st.mean_dv_m_s,
                st.mean_diff_magnitude_m_s,
                st.rms_du_m_s,
                st.rms_dv_m_s
            );
        }
    }
    write_bytes_atomic(&out.table2_csv(), table.as_bytes())?;
    Ok(text)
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

/// Creates a product folder, naming it when that fails.
pub fn create_dir(dir: &Path) -> Result<(), OutputError> {
    std::fs::create_dir_all(dir).map_err(|source| OutputError::Io {
        path: dir.to_path_buf(),
        source,
    })
}

fn create_parent(path: &Path) -> Result<(), OutputError> {
    path.parent().map_or(Ok(()), create_dir)
}
