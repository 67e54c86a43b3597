//! What the products say about their inputs: checksums, instruments, the
//! input coverage checks, and processing results in words for the logs,
//! the report and the NetCDF attributes.

use std::fmt::Write as _;
use std::io::Read;
use std::path::Path;

use anyhow::{Context, Result};
use ladcp_io::ctd::CtdSeries;
use ladcp_io::nav::NavSeries;
use ladcp_shear::CastResult;
use ladcp_units::UtcTime;

use crate::products::{InputFile, Instrument};

/// A cast's inputs as the products record them, and the warnings found
/// while checking them.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Sources {
    /// The cast's own files (PD0 heads, CTD), with their checksums.
    pub inputs: Vec<InputFile>,
    /// The ADCP heads.
    pub instruments: Vec<Instrument>,
    /// Warnings in words (coverage of the inputs), for the log and report.
    pub warnings: Vec<String>,
}

/// A reader that hashes (SHA-256) every byte read through it, so that a
/// file's checksum is that of the bytes its parser read, in the same read.
pub struct Hashing<R> {
    inner: R,
    hasher: sha2::Sha256,
}

impl<R: Read> Hashing<R> {
    /// Hash what is read from `inner`.
    pub fn new(inner: R) -> Self {
        use sha2::Digest;
        Self {
            inner,
            hasher: sha2::Sha256::new(),
        }
    }

    /// Read what the parser left (a parser may stop before the end), and
    /// give the SHA-256 of all the bytes, lowercase hex.
    pub fn finish(mut self) -> std::io::Result<String> {
        use sha2::Digest;
        std::io::copy(&mut self, &mut std::io::sink())?;
        Ok(self
            .hasher
            .finalize()
            .iter()
            .fold(String::with_capacity(64), |mut s, b| {
                let _ = write!(s, "{b:02x}");
                s
            }))
    }
}

impl<R: Read> Read for Hashing<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        use sha2::Digest;
        let n = self.inner.read(buf)?;
        self.hasher.update(&buf[..n]);
        Ok(n)
    }
}

/// SHA-256 of a file's bytes, lowercase hex.
pub fn sha256_file(path: &Path) -> Result<String> {
    let ((), sha256) = read_hashed(path, |r| {
        std::io::copy(
            &mut std::io::BufReader::with_capacity(1 << 16, r),
            &mut std::io::sink(),
        )?;
        Ok(())
    })?;
    Ok(sha256)
}

/// Open `path` and parse it with `parse` through a [`Hashing`] reader: what
/// it made, and the SHA-256 of every byte of the file.
pub fn read_hashed<T>(
    path: &Path,
    parse: impl FnOnce(&mut Hashing<std::fs::File>) -> Result<T>,
) -> Result<(T, String)> {
    let context = || format!("reading {}", path.display());
    let mut reader = Hashing::new(std::fs::File::open(path).with_context(context)?);
    let value = parse(&mut reader)?;
    let sha256 = reader.finish().with_context(context)?;
    Ok((value, sha256))
}

/// One input file record (role, path as given, checksum).
pub fn input_file(role: &str, path: &Path) -> Result<InputFile> {
    Ok(input_record(role, path, sha256_file(path)?))
}

/// One input file record from a checksum already taken.
pub fn input_record(role: &str, path: &Path, sha256: String) -> InputFile {
    InputFile {
        role: role.to_string(),
        path: path.display().to_string(),
        sha256,
    }
}

/// The instrument of one head from its first ensemble's fixed leader.
pub fn instrument(head: &str, ensembles: &[ladcp_rdi::Ensemble]) -> Instrument {
    let Some(e) = ensembles.first() else {
        return Instrument {
            head: head.to_string(),
            frequency_khz: f64::NAN,
            ..Instrument::default()
        };
    };
    let f = &e.fixed;
    Instrument {
        head: head.to_string(),
        serial: f.serial_number.map(|s| s.to_string()).unwrap_or_default(),
        frequency_khz: f.frequency_khz().map_or(f64::NAN, f64::from),
        setup: format!(
            "{} cells of {:.2} m, blank {:.2} m, first cell at {:.2} m, {} pings per ensemble, {} beams at {} degrees, firmware {:.2}",
            f.n_cells,
            f.cell_size_m(),
            f.blank_m(),
            f.bin1_distance_m(),
            f.pings_per_ensemble,
            f.n_beams,
            f.beam_angle_deg()
                .map_or("unknown".into(), |a| format!("{a:.0}")),
            f.firmware()
        ),
    }
}

/// Why a CTD record looks binned: a profile averaged onto uniform pressure
/// steps (an SBE `*_profile_*.cnv`: the down-cast, sometimes followed by
/// the up-cast, each in one direction), not the scan time series the clock
/// offset and the package depth need. `None` when it looks like a time
/// series.
///
/// A time series of a lowered package has irregular pressure steps (ship
/// heave, winch speed); a binned profile has (nearly) every step of one
/// size. The test: at least 20 scans, and 90 % of the step sizes within
/// 2 % of the median step size (a bin's mean pressure scatters by a few
/// millibar about its nominal value).
pub fn binned_ctd(ctd: &CtdSeries) -> Option<String> {
    let p = &ctd.pressure_dbar;
    if p.len() < 20 {
        return None;
    }
    let steps: Vec<f64> = p.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
    let mut sorted = steps.clone();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[sorted.len() / 2];
    if median == 0.0 {
        return None;
    }
    let uniform = steps
        .iter()
        .filter(|s| (*s - median).abs() <= 0.02 * median.abs())
        .count();
    (10 * uniform >= 9 * steps.len()).then(|| {
        format!(
            "looks binned, not a time series: {uniform} of {} pressure steps are {median:.3} dbar (a `*_profile_*.cnv`-like file; give the scan time series)",
            steps.len()
        )
    })
}

/// Deepest pressure at which a record may begin or end and still count as
/// covering the cast from the surface, dbar: 10 % of the cast's deepest
/// pressure, at least 20 dbar (a CTD switched on at the surface soak).
fn surface_limit_dbar(max_dbar: f64) -> f64 {
    (0.1 * max_dbar).max(20.0)
}

/// Why the CTD record does not cover the LADCP's in-water period, or
/// `None` when it does. The LADCP records from deck to deck; on the CTD
/// clock (the cast's clock offset applied) its record must not outlast a
/// CTD record that begins or ends with the package still deep.
pub fn ctd_coverage(
    ctd: &CtdSeries,
    r: &CastResult,
    down: &[ladcp_rdi::Ensemble],
) -> Option<String> {
    let (Some(&t0), Some(&t1)) = (ctd.time.first(), ctd.time.last()) else {
        return Some("holds no scan".into());
    };
    let (p0, p1) = (ctd.pressure_dbar[0], *ctd.pressure_dbar.last()?);
    let max = ctd.pressure_dbar.iter().copied().fold(0.0, f64::max);
    let limit = surface_limit_dbar(max);
    let offset = r.clock.offset_s;
    let times = down.iter().filter_map(|e| e.time().unix_seconds());
    let (first, last) = times.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), t| {
        (a.min(t - offset), b.max(t - offset))
    });
    let mut why = Vec::new();
    if p0 > limit && first < t0.0 {
        why.push(format!(
            "it begins at {} at {p0:.0} dbar, {:.0} s after the LADCP record",
            t0.to_iso8601(),
            t0.0 - first
        ));
    }
    if p1 > limit && last > t1.0 {
        why.push(format!(
            "it ends at {} at {p1:.0} dbar, {:.0} s before the LADCP record",
            t1.to_iso8601(),
            last - t1.0
        ));
    }
    (!why.is_empty()).then(|| {
        format!(
            "does not cover the LADCP's in-water period: {} (deepest {max:.0} dbar)",
            why.join("; ")
        )
    })
}

/// Why the navigation does not cover a cast, or `None`: its fixes must
/// reach from the cast's start to its end (the ship displacement over the
/// cast references the profile).
pub fn nav_coverage(nav: &NavSeries, start: UtcTime, end: UtcTime) -> Option<String> {
    let (Some(&a), Some(&b)) = (nav.time.first(), nav.time.last()) else {
        return Some(format!(
            "no fix from {} to {}",
            start.to_iso8601(),
            end.to_iso8601()
        ));
    };
    let mut why = Vec::new();
    if a.0 > start.0 {
        why.push(format!(
            "first fix {} after the cast start {}",
            a.to_iso8601(),
            start.to_iso8601()
        ));
    }
    if b.0 < end.0 {
        why.push(format!(
            "last fix {} before the cast end {}",
            b.to_iso8601(),
            end.to_iso8601()
        ));
    }
    (!why.is_empty()).then(|| why.join("; "))
}

/// Why the SADCP record does not cover a comparison window `[from, to]`,
/// or `None` when it does: the averaging intervals of its first and last
/// profiles must bracket the window.
pub fn sadcp_coverage(first: UtcTime, last: UtcTime, from: UtcTime, to: UtcTime) -> Option<String> {
    (first.0 > from.0 || last.0 < to.0).then(|| {
        format!(
            "the SADCP record ({} to {}) does not cover the window {} to {}",
            first.to_iso8601(),
            last.to_iso8601(),
            from.to_iso8601(),
            to.to_iso8601()
        )
    })
}

/// A heading-fit flag (by its [`flag_name`]) in words (`docs/heading.md`).
pub fn flag_words(flag: &str) -> String {
    let words = match flag {
        "NoComparison" => "no SADCP comparison for this cast",
        "LowHeadingCoverage" => "the package sampled too few headings",
        "LowFlow" => "too little flow past the package to see the compass error",
        "FlatField" => "the misfit is flat at its minimum: A and B are poorly determined",
        "ValleyField" => "the misfit is a valley: one combination of A and B is poorly determined",
        "NoContrast" => "the correction improves the fit by less than its noise",
        "OnGridEdge" => "the minimum lies on the edge of the (A, B) grid",
        "InconsistentField" => "the casts are inconsistent with one spurious field",
        other => return other.to_string(),
    };
    words.to_string()
}

/// The documented name of a heading-fit flag (`LowFlow`, `docs/heading.md`
/// and the `flags` column of `heading.csv`).
pub fn flag_name(flag: &ladcp_gridopt::Flag) -> String {
    let snake = serde_json::to_value(flag)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default();
    snake
        .split('_')
        .map(|w| {
            let mut c = w.chars();
            c.next()
                .map(|f| f.to_ascii_uppercase().to_string() + c.as_str())
                .unwrap_or_default()
        })
        .collect()
}

/// The clock offset's method in words and its correlation (`NaN` when
/// configured).
pub fn clock_words(r: &CastResult) -> (String, f64) {
    match &r.clock.estimate {
        Some(e) => (
            match e.method {
                ladcp_shear::lag::LagMethod::Windows => format!(
                    "estimated from package w against -dp/dt of the CTD, median of {} windows (spread {:.2} s)",
                    e.n_windows_used, e.spread_s
                ),
                ladcp_shear::lag::LagMethod::FullCast => {
                    "estimated from package w against -dp/dt of the CTD over the full cast".into()
                }
            },
            e.correlation,
        ),
        None => ("configured (or no CTD)".into(), f64::NAN),
    }
}

/// The SADCP warnings of a heading fit's casts, added to each processed
/// cast's [`Sources::warnings`]: a comparison window the SADCP record does
/// not cover, or a cast without a comparison, naming the file and window.
pub fn add_sadcp_warnings(
    path: &Path,
    data: &ladcp_sadcp::SadcpData,
    windows: &[std::result::Result<ladcp_sadcp::CastSadcp, crate::pipeline::NoComparison>],
    outcomes: &mut [crate::pipeline::CastOutcome],
) {
    // Each profile averages `duration_s` centred on its time.
    let (first, last) = data
        .profiles
        .iter()
        .map(|p| {
            let half = if p.duration_s.is_finite() {
                0.5 * p.duration_s
            } else {
                0.0
            };
            (p.time.0 - half, p.time.0 + half)
        })
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), (lo, hi)| {
            (a.min(lo), b.max(hi))
        });
    for (o, w) in outcomes.iter_mut().zip(windows) {
        if o.result.is_err() {
            continue;
        }
        let file = path.display();
        match w {
            Ok(w) => {
                for (name, win) in [("start", &w.start), ("end", &w.end)] {
                    if let Some(why) =
                        sadcp_coverage(UtcTime(first), UtcTime(last), win.from, win.to)
                    {
                        o.sources.warnings.push(format!(
                            "SADCP file {file}, window at the cast {name}: {why}"
                        ));
                    }
                }
            }
            Err(e) => o.sources.warnings.push(format!(
                "SADCP file {file}: no comparison for this cast: {e}"
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// FIPS 180-2's first example: SHA-256 of "abc". A parser that reads
    /// one byte and stops still gets the checksum of every byte.
    #[test]
    fn a_checksum_is_of_every_byte_however_far_the_parser_read() {
        let abc = "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad";
        let mut r = Hashing::new(&b"abc"[..]);
        let mut one = [0u8; 1];
        r.read_exact(&mut one).unwrap();
        assert_eq!(r.finish().unwrap(), abc);
        let mut r = Hashing::new(&b"abc"[..]);
        std::io::copy(&mut r, &mut std::io::sink()).unwrap();
        assert_eq!(r.finish().unwrap(), abc);
    }
}
