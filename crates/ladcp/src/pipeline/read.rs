//! Reading a cruise's input files: each cast's PD0 and CTD files, and the
//! cruise-wide navigation and SADCP.

use std::path::Path;

use anyhow::{Context, Result};
use ladcp_io::ctd::{CtdSeries, read_ctd_from};
use ladcp_io::nav::{DEFAULT_MAX_GAP_S, NavSeries, read_nav_within};
use ladcp_sadcp::SadcpData;
use ladcp_units::UtcTime;
use rayon::prelude::*;

use crate::config::{CastConfig, Cruise};
use crate::provenance::{self, Sources};

use super::ReadError;
use super::passes::shear_config;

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

/// A head's ensembles and the SHA-256 of the bytes they were decoded from.
fn read_pd0(path: &Path, defects: &mut Vec<String>) -> Result<(Vec<ladcp_rdi::Ensemble>, String)> {
    let (decoded, sha256) =
        provenance::read_hashed(path, |r| Ok(ladcp_rdi::Decoder::new(r).into_decoded()))?;
    for d in &decoded.diagnostics {
        defects.push(format!("{}: {d}", path.display()));
    }
    anyhow::ensure!(
        !decoded.ensembles.is_empty(),
        "{}: no PD0 ensemble found in {} bytes",
        path.display(),
        decoded.bytes
    );
    Ok((decoded.ensembles, sha256))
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
    let mut inputs = Vec::new();
    let (down, sha256) = read_pd0(&cast.down, &mut defects)?;
    inputs.push(provenance::input_record("down", &cast.down, sha256));
    check_orientation(&cast.down, &down, false)?;
    let up = match cast.up.as_deref() {
        Some(p) => {
            let (up, sha256) = read_pd0(p, &mut defects)?;
            inputs.push(provenance::input_record("up", p, sha256));
            check_orientation(p, &up, true)?;
            Some(up)
        }
        None => None,
    };
    let ctd = cast
        .ctd
        .as_deref()
        .map(|p| -> Result<CtdSeries> {
            let (series, sha256) =
                provenance::read_hashed(p, |r| Ok(read_ctd_from(r, &p.display().to_string())?))?;
            inputs.push(provenance::input_record("ctd", p, sha256));
            for d in &series.diagnostics {
                defects.push(format!("{}: {d}", p.display()));
            }
            Ok(series)
        })
        .transpose()?;
    let mut sources = Sources {
        instruments: vec![provenance::instrument("downlooker", &down)],
        inputs,
        ..Sources::default()
    };
    if let Some(up) = &up {
        sources
            .instruments
            .push(provenance::instrument("uplooker", up));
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

/// Read every cast's files in parallel; a cast whose files fail keeps its error.
pub fn read_all(cruise: &Cruise) -> Vec<Result<CastFiles, ReadError>> {
    cruise
        .casts
        .par_iter()
        .map(|c| read_cast(c).map_err(ReadError::from))
        .collect()
}
