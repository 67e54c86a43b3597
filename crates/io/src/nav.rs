//! Ship navigation: CSV and NMEA 0183 readers, interpolation with a gap
//! limit, and the ship's velocity over an interval.
//!
//! A [`NavSeries`] holds fixes sorted by time. Fixes with exactly the same
//! time are merged: the first (in file order) is kept; a later one at the
//! same position (within 1e-6 degrees, about 0.1 m) is counted in
//! [`NavSeries::merged_duplicates`] (an RMC and a GGA of the same second are
//! the usual case), one elsewhere is dropped with
//! [`NavDefect::ConflictingDuplicate`]. Every record that is not used gets a
//! [`NavDiagnostic`] with its 1-based line (and so does a kept fix after a
//! jump in the track, [`NavDefect::Jump`]); NMEA sentences other than GGA
//! and RMC are ignored.
//!
//! Reading streams ([`read_nav_from`], one line at a time: memory holds
//! the parsed fixes and diagnostics, not the text), and
//! [`read_nav_within`] keeps only the fixes inside given time spans,
//! counting the others in [`NavSeries::outside_window`].
//!
//! # NMEA 0183
//!
//! `$..GGA` and `$..RMC` of any talker (text before the `$`, e.g. a logger
//! time stamp, is ignored). The `*hh` checksum is checked where present. An
//! RMC gives date, time and (status `A`) a fix; a GGA gives time and (fix
//! quality not 0) a fix and takes its date from the last RMC; when the GGA's
//! time of day is more than 12 h before the RMC's it is on the next day (a
//! midnight rollover), more than 12 h after it on the previous day. A GGA
//! before any RMC is dropped ([`NavDefect::GgaBeforeRmc`]).
//!
//! # Plausibility
//!
//! A fix is dropped with a diagnostic when its latitude is outside -90..90
//! or its longitude outside -180..360 degrees (longitudes are then wrapped
//! to [-180, 180)), its time outside 1980..2100 ([`crate::text::TIME_RANGE`],
//! [`NavDefect::TimeOutOfRange`]) or more than [`MAX_DAYS_FROM_MEDIAN`] days
//! from the median time of the file's fixes ([`NavDefect::FarFromMedian`]).
//!
//! **Speed between fixes.** After sorting and merging, consecutive fixes
//! `a` (the last kept) and `b` agree when their distance is at most
//! [`MAX_SHIP_SPEED_M_S`] times their time apart plus
//! [`FIX_NOISE_ALLOWANCE_M`]. When `b` disagrees with `a`:
//! - if `a` is the first kept fix and disagrees with the fix `c` after `b`
//!   too, while `b` and `c` agree, `a` is the outlier and dropped
//!   ([`NavDefect::TooFast`]);
//! - else, if one of the next 3 fixes (`SPEED_LOOKAHEAD`) agrees with `a`,
//!   the track comes back: `b` is an outlier and dropped, so a single
//!   outlier between two consistent fixes is the only fix lost;
//! - else, if `b` agrees with none of the next fixes, `b` is dropped;
//! - else the track jumps between two parts that each agree with
//!   themselves: which is wrong cannot be told, `b` is kept and the jump
//!   reported ([`NavDefect::Jump`], the one diagnostic of a kept fix).
//!
//! # Geometry
//!
//! Displacements use a local tangent plane with the WGS84 radii of
//! curvature at the mean latitude: east `dx = N cos(lat) dlon`, north
//! `dy = M dlat`, with `M = a (1 - e^2) / (1 - e^2 sin^2 lat)^1.5` and
//! `N = a / (1 - e^2 sin^2 lat)^0.5`. Over a cast (a few km) the plane's
//! error is far below GPS noise. Longitude differences are taken modulo 360
//! (the shorter way), so tracks may cross the antimeridian.

use std::fmt;
use std::io::{self, BufRead, BufReader, Read};

use ladcp_units::UtcTime;
use ladcp_units::geo::wgs84_radii_m;

use crate::ctd::CtdSeries;
use crate::text::{CsvHeaderError, CsvTable, Excerpt, Lines, csv_number, time_plausible};

/// The default largest gap between fixes across which [`NavSeries::interpolate`]
/// interpolates, seconds: two 5-minute fixes apart.
pub const DEFAULT_MAX_GAP_S: f64 = 600.0;

/// The largest plausible ship speed between two fixes, m/s (about 19.4
/// knots; research vessels steam at 10-14 knots).
pub const MAX_SHIP_SPEED_M_S: f64 = 10.0;

/// The distance allowed on top of [`MAX_SHIP_SPEED_M_S`] times the time
/// between two fixes, m: the noise of two GPS fixes (a few metres each;
/// 1 Hz fixes of a ship at rest would otherwise imply several m/s).
pub const FIX_NOISE_ALLOWANCE_M: f64 = 30.0;

/// The largest distance of a fix's time from the median time of the
/// file's fixes, days: a navigation file of one cruise spans weeks; a
/// two-digit NMEA year or a damaged date lands years away.
pub const MAX_DAYS_FROM_MEDIAN: f64 = 366.0;

/// Fixes compared ahead when a fix implies a too high speed: up to this
/// many consecutive outliers are recognised as an excursion from the track.
const SPEED_LOOKAHEAD: usize = 3;

/// Ship positions sorted by time.
#[derive(Clone, Debug, PartialEq)]
pub struct NavSeries {
    /// Fix times, strictly increasing.
    pub time: Vec<UtcTime>,
    /// Latitude, degrees north.
    pub lat_deg: Vec<f64>,
    /// Longitude, degrees east, in [-180, 180).
    pub lon_deg: Vec<f64>,
    /// Fixes dropped because another fix with the same time and position
    /// came first.
    pub merged_duplicates: usize,
    /// Valid fixes left out because they lie outside the time spans asked
    /// for ([`read_nav_within`]); 0 when reading everything.
    pub outside_window: usize,
    /// Records not used, in file order.
    pub diagnostics: Vec<NavDiagnostic>,
}

/// A navigation record that was not used.
#[derive(Clone, Debug, PartialEq)]
pub struct NavDiagnostic {
    /// 1-based line in the file (for [`NavSeries::from_ctd`], the 1-based
    /// scan number).
    pub line: usize,
    /// What was wrong.
    pub defect: NavDefect,
}

/// What was wrong with a navigation record.
#[derive(Clone, Debug, PartialEq)]
pub enum NavDefect {
    /// The NMEA checksum does not match.
    BadChecksum {
        /// Checksum of the sentence's characters.
        computed: u8,
        /// The checksum field as found.
        found: String,
    },
    /// A GGA sentence before any RMC: it has no date.
    GgaBeforeRmc,
    /// The receiver reports no fix (GGA quality 0, RMC status not `A`, or
    /// empty position fields).
    NoFix,
    /// A field cannot be parsed or is out of range.
    BadField {
        /// Field (or column) name.
        field: &'static str,
        /// The field as found.
        text: String,
    },
    /// Too few fields.
    FieldCount {
        /// Fields found.
        found: usize,
        /// Fields needed.
        expected: usize,
    },
    /// A required value is missing (empty, `NaN`).
    MissingValue {
        /// Column name.
        column: &'static str,
    },
    /// Another fix with the same time but a different position came first.
    ConflictingDuplicate {
        /// The shared time.
        time: UtcTime,
    },
    /// A non-blank line that is not an NMEA sentence.
    NotNmea,
    /// The fix's time lies outside [`crate::text::TIME_RANGE`] (1980 to 2100).
    TimeOutOfRange {
        /// The time found.
        time: UtcTime,
    },
    /// The fix's time lies more than [`MAX_DAYS_FROM_MEDIAN`] days from
    /// the median time of the file's fixes (a damaged date).
    FarFromMedian {
        /// The time found.
        time: UtcTime,
        /// The median time of the fixes.
        median: UtcTime,
    },
    /// The fix implies a speed above [`MAX_SHIP_SPEED_M_S`] (plus the fix
    /// noise allowance) from the kept fix before it, and is the outlier
    /// (see [`NavSeries`]): dropped.
    TooFast {
        /// The implied speed, m/s.
        speed_m_s: f64,
        /// The line of the kept fix it was compared with.
        other_line: usize,
    },
    /// The one defect that does not drop its fix: it implies a speed above
    /// [`MAX_SHIP_SPEED_M_S`] from the kept fix before it, but the fixes
    /// after it agree with it and not with those before, so which side is
    /// wrong cannot be told: kept, and reported.
    Jump {
        /// The implied speed, m/s.
        speed_m_s: f64,
        /// The line of the kept fix before the jump.
        other_line: usize,
    },
}

impl fmt::Display for NavDiagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "line {}: ", self.line)?;
        match &self.defect {
            NavDefect::BadChecksum { computed, found } => {
                write!(
                    f,
                    "checksum {} does not match {computed:02X}",
                    Excerpt(found)
                )
            }
            NavDefect::GgaBeforeRmc => f.write_str("GGA before any RMC (no date)"),
            NavDefect::NoFix => f.write_str("no fix"),
            NavDefect::BadField { field, text } => {
                write!(f, "{field}: bad value '{}'", Excerpt(text))
            }
            NavDefect::TimeOutOfRange { time } => {
                let (a, b) = crate::text::TIME_RANGE;
                write!(f, "time {time} outside {a} to {b}")
            }
            NavDefect::FarFromMedian { time, median } => write!(
                f,
                "time {time} more than {MAX_DAYS_FROM_MEDIAN} days from the file's median time {median}"
            ),
            NavDefect::TooFast {
                speed_m_s,
                other_line,
            } => write!(
                f,
                "fix implies {speed_m_s:.1} m/s from the fix of line {other_line} (more than {MAX_SHIP_SPEED_M_S} m/s): dropped"
            ),
            NavDefect::Jump {
                speed_m_s,
                other_line,
            } => write!(
                f,
                "fix implies {speed_m_s:.1} m/s from the fix of line {other_line} (more than {MAX_SHIP_SPEED_M_S} m/s), and the fixes on both sides agree among themselves: kept, a jump in the track"
            ),
            NavDefect::FieldCount { found, expected } => {
                write!(f, "{found} fields, expected {expected}")
            }
            NavDefect::MissingValue { column } => write!(f, "column {column}: missing value"),
            NavDefect::ConflictingDuplicate { time } => {
                write!(f, "second fix at {time} with a different position")
            }
            NavDefect::NotNmea => f.write_str("not an NMEA sentence"),
        }
    }
}

/// Why navigation cannot be read or used.
#[derive(Debug, thiserror::Error)]
pub enum NavError {
    /// The file could not be read.
    #[error("{name}: {source}")]
    Io {
        /// File name.
        name: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A required CSV column is absent.
    #[error("{name}: line {line}: no {column} column")]
    MissingColumn {
        /// File name.
        name: String,
        /// Line of the header row.
        line: usize,
        /// The column.
        column: &'static str,
    },
    /// The CSV file is not UTF-8.
    #[error("{name}: line {line}: not UTF-8")]
    NotUtf8 {
        /// File name.
        name: String,
        /// 1-based line.
        line: usize,
    },
    /// No usable fix.
    #[error("{name}: no usable fixes ({dropped} records dropped)")]
    NoFixes {
        /// File name (or `ctd`).
        name: String,
        /// Records dropped by defects.
        dropped: usize,
    },
    /// The CTD series has no per-scan positions.
    #[error("the ctd series has no per-scan latitude and longitude")]
    NoCtdPositions,
    /// No fix within the gap limit around a time.
    #[error("no navigation at {time} (outside the fixes or in a gap longer than {max_gap_s} s)")]
    NoPosition {
        /// The time asked for.
        time: UtcTime,
        /// The gap limit used.
        max_gap_s: f64,
    },
    /// The interval is empty or reversed.
    #[error("interval from {start} to {end} is not positive")]
    BadInterval {
        /// Interval start.
        start: UtcTime,
        /// Interval end.
        end: UtcTime,
    },
    /// Too few fixes to estimate the fix noise.
    #[error("{n} fixes around the interval, need at least 3 to estimate the fix noise")]
    TooFewFixes {
        /// Fixes available.
        n: usize,
    },
}

/// The ship's mean velocity over an interval, from its displacement.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShipVelocity {
    /// Eastward velocity, m/s.
    pub u_m_s: f64,
    /// Northward velocity, m/s.
    pub v_m_s: f64,
    /// One-sigma uncertainty of `u_m_s` from the fix noise, m/s.
    pub u_err_m_s: f64,
    /// One-sigma uncertainty of `v_m_s` from the fix noise, m/s.
    pub v_err_m_s: f64,
    /// Estimated east position noise of one fix (includes unresolved ship
    /// motion between fixes), m.
    pub fix_noise_east_m: f64,
    /// Estimated north position noise of one fix, m.
    pub fix_noise_north_m: f64,
    /// Fixes used for the noise estimate.
    pub n_fixes: usize,
}

/// Longitude difference `b - a` in (-180, 180].
fn dlon_deg(a: f64, b: f64) -> f64 {
    let d = (b - a).rem_euclid(360.0);
    if d > 180.0 { d - 360.0 } else { d }
}

fn wrap_lon(lon: f64) -> f64 {
    (lon + 180.0).rem_euclid(360.0) - 180.0
}

/// Fixes with their source lines, before sorting.
#[derive(Default)]
struct Collector {
    fixes: Vec<(UtcTime, f64, f64, usize)>,
    diagnostics: Vec<NavDiagnostic>,
    /// Sorted, disjoint spans whose fixes are kept (all when `None`).
    keep: Option<Vec<(UtcTime, UtcTime)>>,
    outside: usize,
}

impl Collector {
    fn note(&mut self, line: usize, defect: NavDefect) {
        self.diagnostics.push(NavDiagnostic { line, defect });
    }

    fn fix(&mut self, line: usize, time: UtcTime, lat: f64, lon: f64) {
        if !time_plausible(time) {
            self.note(line, NavDefect::TimeOutOfRange { time });
        } else if !(-90.0..=90.0).contains(&lat) {
            let text = lat.to_string();
            self.note(line, NavDefect::BadField { field: "lat", text });
        } else if !lon.is_finite() || lon.abs() > 360.0 {
            let text = lon.to_string();
            self.note(line, NavDefect::BadField { field: "lon", text });
        } else if self.keep.as_ref().is_some_and(|k| {
            let i = k.partition_point(|s| s.1.0 < time.0);
            k.get(i).is_none_or(|s| time.0 < s.0.0)
        }) {
            self.outside += 1;
        } else {
            self.fixes.push((time, lat, wrap_lon(lon), line));
        }
    }

    fn finish(mut self, name: &str) -> Result<NavSeries, NavError> {
        self.fixes.sort_by(|a, b| a.0.0.total_cmp(&b.0.0));
        if let Some(&(median, ..)) = self.fixes.get(self.fixes.len() / 2) {
            let span_s = MAX_DAYS_FROM_MEDIAN * ladcp_units::SECONDS_PER_DAY;
            let diagnostics = &mut self.diagnostics;
            self.fixes.retain(|&(time, _, _, line)| {
                let near = (time - median).abs() <= span_s;
                if !near {
                    let defect = NavDefect::FarFromMedian { time, median };
                    diagnostics.push(NavDiagnostic { line, defect });
                }
                near
            });
        }
        let mut lines = Vec::with_capacity(self.fixes.len());
        let mut s = NavSeries {
            time: Vec::with_capacity(self.fixes.len()),
            lat_deg: Vec::with_capacity(self.fixes.len()),
            lon_deg: Vec::with_capacity(self.fixes.len()),
            merged_duplicates: 0,
            outside_window: self.outside,
            diagnostics: Vec::new(),
        };
        for &(t, lat, lon, line) in &self.fixes {
            if let (Some(&tl), Some(&la), Some(&lo)) =
                (s.time.last(), s.lat_deg.last(), s.lon_deg.last())
                && tl == t
            {
                if (la - lat).abs() <= 1e-6 && dlon_deg(lo, lon).abs() <= 1e-6 {
                    s.merged_duplicates += 1;
                } else {
                    self.diagnostics.push(NavDiagnostic {
                        line,
                        defect: NavDefect::ConflictingDuplicate { time: t },
                    });
                }
                continue;
            }
            s.time.push(t);
            s.lat_deg.push(lat);
            s.lon_deg.push(lon);
            lines.push(line);
        }
        s.drop_too_fast(&lines, &mut self.diagnostics);
        self.diagnostics.sort_by_key(|d| d.line);
        s.diagnostics = self.diagnostics;
        // Fixes that were all outside the spans asked for are no defect of
        // the file: an empty series, and each cast finds no navigation.
        if s.time.is_empty() && s.outside_window == 0 {
            return Err(NavError::NoFixes {
                name: name.to_string(),
                dropped: s.diagnostics.len(),
            });
        }
        Ok(s)
    }
}

/// Read navigation, NMEA or CSV: a name ending in `.nmea` or `.txt`, or a
/// first non-comment line containing `$`, means NMEA.
pub fn read_nav(bytes: &[u8], name: &str) -> Result<NavSeries, NavError> {
    nav_from_lines(Lines::new(bytes), name, Collector::default())
}

/// [`read_nav`] from a reader, streaming: one line at a time, so that
/// memory holds the parsed fixes (and diagnostics), not the text.
pub fn read_nav_from(reader: impl Read, name: &str) -> Result<NavSeries, NavError> {
    nav_from_lines(
        Lines::new(BufReader::new(reader)),
        name,
        Collector::default(),
    )
}

/// [`read_nav_from`] keeping only the fixes whose time lies in one of the
/// closed `spans` (UTC, in any order, may overlap), e.g. each cast's time
/// span with a margin: a whole-cruise 1 Hz file then costs memory for the
/// casts' fixes only. The valid fixes left out are counted in
/// [`NavSeries::outside_window`]; defective records are diagnosed wherever
/// they are. A file whose fixes all lie outside the spans gives an empty
/// series (not [`NavError::NoFixes`]).
pub fn read_nav_within(
    reader: impl Read,
    name: &str,
    spans: &[(UtcTime, UtcTime)],
) -> Result<NavSeries, NavError> {
    let mut keep: Vec<(UtcTime, UtcTime)> = spans.iter().filter(|s| s.0 <= s.1).copied().collect();
    keep.sort_by(|a, b| a.0.0.total_cmp(&b.0.0));
    let mut merged: Vec<(UtcTime, UtcTime)> = Vec::with_capacity(keep.len());
    for s in keep {
        match merged.last_mut() {
            Some(last) if s.0 <= last.1 => last.1 = UtcTime(last.1.0.max(s.1.0)),
            _ => merged.push(s),
        }
    }
    let c = Collector {
        keep: Some(merged),
        ..Collector::default()
    };
    nav_from_lines(Lines::new(BufReader::new(reader)), name, c)
}

fn nav_from_lines<R: BufRead>(
    mut lines: Lines<R>,
    name: &str,
    c: Collector,
) -> Result<NavSeries, NavError> {
    let lower = name.to_ascii_lowercase();
    let first = lines
        .peek(|l| {
            let l = l.trim_ascii();
            l.is_empty() || l.starts_with(b"#")
        })
        .map_err(|e| io_error(name, e))?;
    if lower.ends_with(".nmea")
        || lower.ends_with(".txt")
        || first.is_some_and(|l| l.contains(&b'$'))
    {
        nmea(lines, name, c)
    } else {
        nav_csv(lines, name, c)
    }
}

fn io_error(name: &str, source: io::Error) -> NavError {
    NavError::Io {
        name: name.to_string(),
        source,
    }
}

/// Read the interchange navigation CSV: `time` (ISO 8601 UTC), `lat`, `lon`.
pub fn read_nav_csv(bytes: &[u8], name: &str) -> Result<NavSeries, NavError> {
    nav_csv(Lines::new(bytes), name, Collector::default())
}

fn nav_csv<R: BufRead>(
    lines: Lines<R>,
    name: &str,
    mut c: Collector,
) -> Result<NavSeries, NavError> {
    let mut table = CsvTable::new(lines).map_err(|e| match e {
        CsvHeaderError::Io(e) => io_error(name, e),
        CsvHeaderError::NotUtf8(line) => NavError::NotUtf8 {
            name: name.to_string(),
            line,
        },
    })?;
    let col = |column: &'static str| {
        table.column(column).ok_or_else(|| NavError::MissingColumn {
            name: name.to_string(),
            line: table.header_line.max(1),
            column,
        })
    };
    let idx = [col("time")?, col("lat")?, col("lon")?];
    let n_columns = table.columns.len();
    let mut fields = Vec::new();
    'row: while let Some(line) = table.next_row(&mut fields).map_err(|e| io_error(name, e))? {
        if fields.len() == 1 && fields[0].is_empty() {
            continue;
        }
        if fields.len() < n_columns {
            let d = NavDefect::FieldCount {
                found: fields.len(),
                expected: n_columns,
            };
            c.note(line, d);
            continue;
        }
        let text = &fields[idx[0]];
        if text.is_empty() {
            c.note(line, NavDefect::MissingValue { column: "time" });
            continue;
        }
        let Ok(time) = UtcTime::parse_iso8601(text) else {
            let d = NavDefect::BadField {
                field: "time",
                text: text.clone(),
            };
            c.note(line, d);
            continue;
        };
        let mut pos = [0.0; 2];
        for ((p, &i), column) in pos.iter_mut().zip(&idx[1..]).zip(["lat", "lon"]) {
            match csv_number(&fields[i]) {
                Some(Ok(v)) => *p = v,
                None => {
                    c.note(line, NavDefect::MissingValue { column });
                    continue 'row;
                }
                Some(Err(())) => {
                    let text = fields[i].clone();
                    c.note(
                        line,
                        NavDefect::BadField {
                            field: column,
                            text,
                        },
                    );
                    continue 'row;
                }
            }
        }
        c.fix(line, time, pos[0], pos[1]);
    }
    c.finish(name)
}

/// `hhmmss[.sss]` -> seconds of the day.
fn nmea_time_of_day(text: &str) -> Option<f64> {
    let b = text.as_bytes();
    if b.len() < 6 || !b[..6].iter().all(u8::is_ascii_digit) {
        return None;
    }
    let h: f64 = text[0..2].parse().ok()?;
    let m: f64 = text[2..4].parse().ok()?;
    let s: f64 = text[4..].parse().ok()?;
    (h < 24.0 && m < 60.0 && s < 61.0).then_some(h * 3600.0 + m * 60.0 + s)
}

/// `ddmmyy` -> days since 1970 (years 80-99 are 19xx, 00-79 are 20xx).
fn nmea_date_days(text: &str) -> Option<i64> {
    if text.len() != 6 || !text.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    let d: u32 = text[0..2].parse().ok()?;
    let m: u32 = text[2..4].parse().ok()?;
    let y: i32 = text[4..6].parse().ok()?;
    let year = if y >= 80 { 1900 + y } else { 2000 + y };
    let t = UtcTime::from_ymd_hms(year, m, d, 0, 0, 0.0).ok()?;
    Some((t.0 / ladcp_units::SECONDS_PER_DAY).round() as i64)
}

/// `ddmm.mmmm`, `N` -> signed degrees; `Ok(None)` if both fields are empty.
fn nmea_coordinate(value: &str, hemi: &str, lat: bool) -> Result<Option<f64>, NavDefect> {
    let field = if lat { "lat" } else { "lon" };
    if value.is_empty() && hemi.is_empty() {
        return Ok(None);
    }
    let bad = || NavDefect::BadField {
        field,
        text: format!("{value},{hemi}"),
    };
    let v: f64 = value.parse().map_err(|_| bad())?;
    let deg = (v / 100.0).trunc();
    let min = v - 100.0 * deg;
    let sign = match (hemi, lat) {
        ("N", true) | ("E", false) => 1.0,
        ("S", true) | ("W", false) => -1.0,
        _ => return Err(bad()),
    };
    let out = sign * (deg + min / 60.0);
    let limit = if lat { 90.0 } else { 180.0 };
    if !(0.0..60.0).contains(&min) || out.abs() > limit {
        return Err(bad());
    }
    Ok(Some(out))
}

/// Read NMEA 0183 text (see the module documentation).
pub fn read_nmea(bytes: &[u8], name: &str) -> Result<NavSeries, NavError> {
    nmea(Lines::new(bytes), name, Collector::default())
}

fn nmea<R: BufRead>(
    mut lines: Lines<R>,
    name: &str,
    mut c: Collector,
) -> Result<NavSeries, NavError> {
    // Date of the last RMC: (days since 1970, its time of day in seconds).
    let mut date: Option<(i64, f64)> = None;
    while let Some((line, raw)) = lines.next_line().map_err(|e| io_error(name, e))? {
        let text = raw.trim_ascii();
        if text.is_empty() {
            continue;
        }
        let Some(start) = text.iter().position(|&b| b == b'$' || b == b'!') else {
            c.note(line, NavDefect::NotNmea);
            continue;
        };
        let sentence = &text[start + 1..];
        let (body, checksum) = match sentence.iter().position(|&b| b == b'*') {
            Some(i) => (&sentence[..i], Some(&sentence[i + 1..])),
            None => (sentence, None),
        };
        if let Some(found) = checksum {
            let computed = body.iter().fold(0u8, |a, &b| a ^ b);
            let ok = std::str::from_utf8(found)
                .ok()
                .and_then(|s| u8::from_str_radix(s.trim(), 16).ok())
                == Some(computed);
            if !ok {
                let found = String::from_utf8_lossy(found).into_owned();
                c.note(line, NavDefect::BadChecksum { computed, found });
                continue;
            }
        }
        let Ok(body) = std::str::from_utf8(body) else {
            c.note(line, NavDefect::NotNmea);
            continue;
        };
        let f: Vec<&str> = body.split(',').map(str::trim).collect();
        // Talker sentences only: `$` and a two-letter talker (`P...` is proprietary).
        let talker = text[start] == b'$' && f[0].len() == 5 && !f[0].starts_with('P');
        let kind = match f[0].get(2..) {
            Some("GGA") if talker => "GGA",
            Some("RMC") if talker => "RMC",
            _ => continue,
        };
        let expected = if kind == "GGA" { 7 } else { 10 };
        if f.len() < expected {
            let found = f.len();
            c.note(line, NavDefect::FieldCount { found, expected });
            continue;
        }
        let Some(tod) = nmea_time_of_day(f[1]) else {
            let text = f[1].to_string();
            c.note(
                line,
                NavDefect::BadField {
                    field: "time",
                    text,
                },
            );
            continue;
        };
        let (lat_i, valid) = if kind == "GGA" {
            (2, !f[6].is_empty() && f[6] != "0")
        } else {
            (3, f[2] == "A")
        };
        let day = if kind == "RMC" {
            let Some(days) = nmea_date_days(f[9]) else {
                let text = f[9].to_string();
                c.note(
                    line,
                    NavDefect::BadField {
                        field: "date",
                        text,
                    },
                );
                continue;
            };
            date = Some((days, tod));
            days
        } else {
            let Some((days, rmc_tod)) = date else {
                c.note(line, NavDefect::GgaBeforeRmc);
                continue;
            };
            let half_day = ladcp_units::SECONDS_PER_DAY / 2.0;
            days + i64::from(tod - rmc_tod < -half_day) - i64::from(tod - rmc_tod > half_day)
        };
        let pos = nmea_coordinate(f[lat_i], f[lat_i + 1], true)
            .and_then(|lat| Ok((lat, nmea_coordinate(f[lat_i + 2], f[lat_i + 3], false)?)));
        match pos {
            Err(d) => c.note(line, d),
            Ok((Some(lat), Some(lon))) if valid => {
                let t = UtcTime(day as f64 * ladcp_units::SECONDS_PER_DAY + tod);
                c.fix(line, t, lat, lon);
            }
            Ok(_) => c.note(line, NavDefect::NoFix),
        }
    }
    c.finish(name)
}

impl NavSeries {
    /// Distance between fixes `a` and `b` on the local tangent plane, m,
    /// and whether it is within [`MAX_SHIP_SPEED_M_S`] times their time
    /// apart plus [`FIX_NOISE_ALLOWANCE_M`].
    fn jump_m(&self, a: usize, b: usize) -> (f64, bool) {
        let lat_mid = 0.5 * (self.lat_deg[a] + self.lat_deg[b]);
        let (m_r, n_r) = wgs84_radii_m(lat_mid);
        let dx = dlon_deg(self.lon_deg[a], self.lon_deg[b]).to_radians()
            * n_r
            * lat_mid.to_radians().cos();
        let dy = (self.lat_deg[b] - self.lat_deg[a]).to_radians() * m_r;
        let d = dx.hypot(dy);
        let dt = (self.time[b] - self.time[a]).abs();
        (d, d <= MAX_SHIP_SPEED_M_S * dt + FIX_NOISE_ALLOWANCE_M)
    }

    /// Drop the fixes that imply a ship speed above [`MAX_SHIP_SPEED_M_S`]
    /// (see the module documentation, "Speed between fixes"); `lines` are
    /// the fixes' lines, for the diagnostics.
    fn drop_too_fast(&mut self, lines: &[usize], diagnostics: &mut Vec<NavDiagnostic>) {
        let n = self.time.len();
        let mut keep = vec![true; n];
        let (mut last, mut n_kept) = (None::<usize>, 0usize);
        let speed = |s: &Self, a: usize, b: usize| s.jump_m(a, b).0 / (s.time[b] - s.time[a]).abs();
        for i in 0..n {
            let Some(a) = last else {
                (last, n_kept) = (Some(i), 1);
                continue;
            };
            if self.jump_m(a, i).1 {
                (last, n_kept) = (Some(i), n_kept + 1);
                continue;
            }
            let ahead = i + 1..(i + 1 + SPEED_LOOKAHEAD).min(n);
            let note = |d: &mut Vec<NavDiagnostic>, at: usize, other: usize, jump: bool| {
                let (speed_m_s, other_line) = (speed(self, other, at), lines[other]);
                let defect = if jump {
                    NavDefect::Jump {
                        speed_m_s,
                        other_line,
                    }
                } else {
                    NavDefect::TooFast {
                        speed_m_s,
                        other_line,
                    }
                };
                d.push(NavDiagnostic {
                    line: lines[at],
                    defect,
                });
            };
            if n_kept == 1 && i + 1 < n && self.jump_m(i, i + 1).1 && !self.jump_m(a, i + 1).1 {
                // The first fix disagrees with the two after it, which agree.
                note(diagnostics, a, i, false);
                keep[a] = false;
                last = Some(i);
            } else if ahead.clone().any(|j| self.jump_m(a, j).1) {
                // The track comes back to `a`: `i` is (part of) an excursion.
                note(diagnostics, i, a, false);
                keep[i] = false;
            } else if !ahead.clone().any(|j| self.jump_m(i, j).1) {
                // `i` agrees with nothing around it.
                note(diagnostics, i, a, false);
                keep[i] = false;
            } else {
                note(diagnostics, i, a, true);
                (last, n_kept) = (Some(i), n_kept + 1);
            }
        }
        if keep.iter().all(|&k| k) {
            return;
        }
        let mut k = keep.iter();
        self.time.retain(|_| *k.next().unwrap_or(&true));
        let mut k = keep.iter();
        self.lat_deg.retain(|_| *k.next().unwrap_or(&true));
        let mut k = keep.iter();
        self.lon_deg.retain(|_| *k.next().unwrap_or(&true));
    }

    /// The CTD's per-scan positions as navigation (on the CTD's clock);
    /// scans without a position are dropped with a diagnostic naming the
    /// 1-based scan number.
    pub fn from_ctd(ctd: &CtdSeries) -> Result<NavSeries, NavError> {
        let (Some(lat), Some(lon)) = (&ctd.lat_deg, &ctd.lon_deg) else {
            return Err(NavError::NoCtdPositions);
        };
        let mut c = Collector::default();
        for (i, ((&t, &la), &lo)) in ctd.time.iter().zip(lat).zip(lon).enumerate() {
            if la.is_nan() {
                c.note(i + 1, NavDefect::MissingValue { column: "lat" });
            } else if lo.is_nan() {
                c.note(i + 1, NavDefect::MissingValue { column: "lon" });
            } else {
                c.fix(i + 1, t, la, lo);
            }
        }
        c.finish("ctd")
    }

    /// Position at `t` interpolated linearly between the fixes around it,
    /// if they are at most [`DEFAULT_MAX_GAP_S`] apart; `None` outside the
    /// fixes (never extrapolates) or in a longer gap.
    pub fn interpolate(&self, t: UtcTime) -> Option<(f64, f64)> {
        self.interpolate_within(t, DEFAULT_MAX_GAP_S)
    }

    /// [`NavSeries::interpolate`] with a given gap limit, seconds.
    pub fn interpolate_within(&self, t: UtcTime, max_gap_s: f64) -> Option<(f64, f64)> {
        let i = self.time.partition_point(|x| x.0 < t.0);
        if self.time.get(i) == Some(&t) {
            return Some((self.lat_deg[i], self.lon_deg[i]));
        }
        if i == 0 || i >= self.time.len() {
            return None;
        }
        let (t0, t1) = (self.time[i - 1], self.time[i]);
        if t1 - t0 > max_gap_s {
            return None;
        }
        let w = (t - t0) / (t1 - t0);
        let lat = self.lat_deg[i - 1] + w * (self.lat_deg[i] - self.lat_deg[i - 1]);
        let lon = self.lon_deg[i - 1] + w * dlon_deg(self.lon_deg[i - 1], self.lon_deg[i]);
        Some((lat, wrap_lon(lon)))
    }

    /// Intervals between consecutive fixes longer than `max_gap_s`.
    pub fn gaps(&self, max_gap_s: f64) -> Vec<(UtcTime, UtcTime)> {
        self.time
            .windows(2)
            .filter(|w| w[1] - w[0] > max_gap_s)
            .map(|w| (w[0], w[1]))
            .collect()
    }

    /// The ship's mean velocity from `start` to `end`: the displacement
    /// between the positions interpolated at both ends (gap limit
    /// `max_gap_s`) divided by the duration, on the local tangent plane of
    /// the module documentation.
    ///
    /// The uncertainty comes from the fix noise `sigma`, estimated from the
    /// fixes inside the interval and the one on each side: each interior
    /// fix is compared with the linear interpolation of its neighbours, the
    /// residual having variance `sigma^2 (1 + a^2 + b^2)` for interpolation
    /// weights `a`, `b`. An interpolated end position has at most variance
    /// `sigma^2`, so `u_err = sqrt(2) sigma / duration`. With sparse fixes
    /// `sigma` includes the ship's motion between fixes, which is what
    /// interpolating the ends misses.
    pub fn ship_velocity(
        &self,
        start: UtcTime,
        end: UtcTime,
        max_gap_s: f64,
    ) -> Result<ShipVelocity, NavError> {
        let duration_s = end - start;
        if duration_s.is_nan() || duration_s <= 0.0 {
            return Err(NavError::BadInterval { start, end });
        }
        let at = |time| {
            self.interpolate_within(time, max_gap_s)
                .ok_or(NavError::NoPosition { time, max_gap_s })
        };
        let (p0, p1) = (at(start)?, at(end)?);
        let lat_mid = 0.5 * (p0.0 + p1.0);
        let (m_r, n_r) = wgs84_radii_m(lat_mid);
        let east_per_deg = n_r * lat_mid.to_radians().cos() * std::f64::consts::PI / 180.0;
        let north_per_deg = m_r * std::f64::consts::PI / 180.0;
        let u_m_s = dlon_deg(p0.1, p1.1) * east_per_deg / duration_s;
        let v_m_s = (p1.0 - p0.0) * north_per_deg / duration_s;

        let first = self
            .time
            .partition_point(|x| x.0 < start.0)
            .saturating_sub(1);
        let last = (self.time.partition_point(|x| x.0 <= end.0) + 1).min(self.time.len());
        let n_fixes = last - first;
        if n_fixes < 3 {
            return Err(NavError::TooFewFixes { n: n_fixes });
        }
        let xy = |i: usize| {
            (
                dlon_deg(p0.1, self.lon_deg[i]) * east_per_deg,
                (self.lat_deg[i] - p0.0) * north_per_deg,
            )
        };
        let (mut sx, mut sy) = (0.0, 0.0);
        for i in first + 1..last - 1 {
            let (ta, tb, tc) = (self.time[i - 1], self.time[i], self.time[i + 1]);
            let a = (tc - tb) / (tc - ta);
            let b = 1.0 - a;
            let ((xa, ya), (xb, yb), (xc, yc)) = (xy(i - 1), xy(i), xy(i + 1));
            let gain = 1.0 + a * a + b * b;
            sx += (xb - a * xa - b * xc).powi(2) / gain;
            sy += (yb - a * ya - b * yc).powi(2) / gain;
        }
        let n_res = (n_fixes - 2) as f64;
        let (fix_noise_east_m, fix_noise_north_m) = ((sx / n_res).sqrt(), (sy / n_res).sqrt());
        Ok(ShipVelocity {
            u_m_s,
            v_m_s,
            u_err_m_s: std::f64::consts::SQRT_2 * fix_noise_east_m / duration_s,
            v_err_m_s: std::f64::consts::SQRT_2 * fix_noise_north_m / duration_s,
            fix_noise_east_m,
            fix_noise_north_m,
            n_fixes,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A seeded splitmix64 stream with Box-Muller normals: the tests' noise,
    /// independent of any random-number crate.
    struct TestRng(u64);

    impl TestRng {
        fn uniform(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        }

        fn normal(&mut self) -> f64 {
            let u = self.uniform().max(1e-300);
            (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * self.uniform()).cos()
        }
    }

    const WS1501_NAV: &str = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/data/casts/TEST_CAST_004/WS1501_nav.csv"
    );
    const TEST_CAST_TIME: &str = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/data/casts/TEST_CAST_004/TEST_CAST_time_004.cnv"
    );
    const AB1705_TIME: &str = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/data/casts/AB1705_004/AB1705_time_004.cnv"
    );

    fn iso(text: &str) -> UtcTime {
        UtcTime::parse_iso8601(text).unwrap()
    }

    /// Great-circle distance on a sphere of 6371 km, m: an independent
    /// (cruder) geometry than the reader's WGS84 plane.
    fn sphere_distance_m(a: (f64, f64), b: (f64, f64)) -> f64 {
        let (la, lb) = (a.0.to_radians(), b.0.to_radians());
        let dlon = (b.1 - a.1).to_radians();
        let h = ((lb - la) / 2.0).sin().powi(2) + la.cos() * lb.cos() * (dlon / 2.0).sin().powi(2);
        2.0 * 6_371_000.0 * h.sqrt().asin()
    }

    /// 436 lines: one comment, the header, 434 fixes (`wc -l`, `head`,
    /// `tail`). The CTD header of station FS04 gives the ship's position at
    /// the cast start (26 59.67 N, 079 36.96 W at 06:07:54); the 5-minute
    /// fixes interpolated there agree within 300 m (the ship holds station;
    /// the NMEA header has 0.01' = 18 m resolution, and the fixes are
    /// end-of-interval averages).
    #[test]
    fn ws1501_csv_reads_and_agrees_with_the_ctd_header_position() {
        let bytes = std::fs::read(WS1501_NAV).unwrap();
        let nav = read_nav(&bytes, "WS1501_nav.csv").unwrap();
        assert_eq!(nav.time.len(), 434);
        assert!(nav.diagnostics.is_empty() && nav.merged_duplicates == 0);
        assert_eq!(nav.time[0], iso("2015-01-12T12:27:05Z"));
        assert_eq!((nav.lat_deg[0], nav.lon_deg[0]), (25.771278, -80.173800));
        assert_eq!(nav.time[433], iso("2015-01-14T00:40:15Z"));
        let ctd = crate::ctd::read_ctd(&std::fs::read(TEST_CAST_TIME).unwrap(), "cnv").unwrap();
        let header = ctd.header_position.unwrap();
        let at_start = nav.interpolate(iso("2015-01-13T06:07:54Z")).unwrap();
        let d = sphere_distance_m(header, at_start);
        assert!(d < 300.0, "{d} m");
    }

    /// Checksums computed independently (Python, XOR of the characters
    /// between `$` and `*`); lines 1-2 are the NMEA standard's textbook
    /// GGA/RMC pair (checksums 47 and 6A); line 4 carries 00 instead of its
    /// checksum 41.
    const NMEA: &str = "\
$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47
$GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W*6A
$GPGGA,123520,4807.040,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*42
$GPGGA,123521,4807.042,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*00
$HEHDT,123.4,T*2B
this is not nmea
2015-01-13 06:00:00 $GNRMC,235959,A,4807.050,N,01131.000,E,022.4,084.4,230394,003.1,W*76
$INGGA,000001,4807.052,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*57
$GPGGA,123522,,,,,0,00,,,M,,M,,*63
$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,
$GPGGA,1235
";

    #[test]
    fn nmea_dates_checksums_rollover_and_duplicates() {
        let nav = read_nav(NMEA.as_bytes(), "track.nmea").unwrap();
        let times: Vec<String> = nav.time.iter().map(|t| t.to_iso8601()).collect();
        assert_eq!(
            times,
            [
                "1994-03-23T12:35:19Z",
                "1994-03-23T12:35:20Z",
                "1994-03-23T23:59:59Z",
                "1994-03-24T00:00:01Z", // GGA after midnight, RMC's date + 1
            ]
        );
        // 4807.038 N = 48 + 7.038/60; 01131.000 E = 11 + 31/60.
        assert!((nav.lat_deg[0] - (48.0 + 7.038 / 60.0)).abs() < 1e-12);
        assert!((nav.lon_deg[0] - (11.0 + 31.0 / 60.0)).abs() < 1e-12);
        assert!((nav.lat_deg[3] - (48.0 + 7.052 / 60.0)).abs() < 1e-12);
        // Line 10 (no checksum) repeats line 2's fix: merged.
        assert_eq!(nav.merged_duplicates, 1);
        let got: Vec<(usize, &NavDefect)> = nav
            .diagnostics
            .iter()
            .map(|d| (d.line, &d.defect))
            .collect();
        assert_eq!(
            got,
            [
                (1, &NavDefect::GgaBeforeRmc),
                (
                    4,
                    &NavDefect::BadChecksum {
                        computed: 0x41,
                        found: "00".into()
                    }
                ),
                (6, &NavDefect::NotNmea),
                (9, &NavDefect::NoFix),
                (
                    11,
                    &NavDefect::FieldCount {
                        found: 2,
                        expected: 7
                    }
                ),
            ]
        );
        assert_eq!(
            nav.diagnostics[1].to_string(),
            "line 4: checksum 00 does not match 41"
        );
    }

    #[test]
    fn csv_defects_and_errors_name_lines() {
        let text = "# c\ntime,lon,lat,extra\n\
            2015-01-13T06:00:00Z,-79.5,26.9,a\n\
            2015-01-13T06:05:00Z,,26.9,a\n\
            2015-01-13T06:10:00Z,-79.5\n\
            2015-01-13T06:15:00Z,-79.5,96.0,a\n\
            2015-01-13T06:03:00Z,-79.5,26.901,a\n\
            2015-01-13T06:03:00Z,-79.6,26.901,a\n";
        let nav = read_nav(text.as_bytes(), "n.csv").unwrap();
        assert_eq!(nav.time.len(), 2);
        assert_eq!(nav.lat_deg, [26.9, 26.901]); // sorted by time
        let lines: Vec<usize> = nav.diagnostics.iter().map(|d| d.line).collect();
        assert_eq!(lines, [4, 5, 6, 8]);
        assert!(matches!(
            nav.diagnostics[3].defect,
            NavDefect::ConflictingDuplicate { .. }
        ));
        let e = read_nav(b"# c\n# d\ntime,lat\n2015-01-13T06:00:00Z,1\n", "m.csv").unwrap_err();
        assert_eq!(e.to_string(), "m.csv: line 3: no lon column");
        let e = read_nav(b"$GPGGA,123522,,,,,0,00,,,M,,M,,*63\n", "x.nmea").unwrap_err();
        assert_eq!(e.to_string(), "x.nmea: no usable fixes (1 records dropped)");
    }

    /// Only the fixes inside the spans are kept, the others counted; the
    /// diagnostics are those of the whole file. With the spans around the
    /// first two seconds (12:35:19 and 12:35:20 on 23 March 1994, and the
    /// repeat of 12:35:19, merged), the evening RMC and the GGA after
    /// midnight are outside; with no span, all five valid records are.
    #[test]
    fn a_time_window_keeps_its_fixes_and_counts_the_others() {
        let whole = read_nav(NMEA.as_bytes(), "track.nmea").unwrap();
        let spans = [
            (iso("1994-03-23T12:35:20Z"), iso("1994-03-23T12:36:00Z")),
            (iso("1994-03-23T12:35:00Z"), iso("1994-03-23T12:35:19Z")),
            (iso("1994-03-23T13:00:00Z"), iso("1994-03-23T12:00:00Z")), // reversed: none
        ];
        let reader = crate::text::tests::Trickle(NMEA.as_bytes(), 5);
        let nav = read_nav_within(reader, "track.nmea", &spans).unwrap();
        assert_eq!(nav.time, whole.time[..2]);
        assert_eq!(nav.lat_deg, whole.lat_deg[..2]);
        assert_eq!(nav.outside_window, 2);
        assert_eq!(nav.merged_duplicates, 1);
        assert_eq!(nav.diagnostics, whole.diagnostics);
        let none = read_nav_within(NMEA.as_bytes(), "track.nmea", &[]).unwrap();
        assert!(none.time.is_empty());
        assert_eq!(none.outside_window, 5);
        // A file without a valid fix is still an error.
        let e = read_nav_within(&b"$GPGGA,1235\n"[..], "x.nmea", &[]).unwrap_err();
        assert_eq!(e.to_string(), "x.nmea: no usable fixes (1 records dropped)");
    }

    fn series(fixes: &[(f64, f64, f64)]) -> NavSeries {
        NavSeries {
            time: fixes.iter().map(|f| UtcTime(f.0)).collect(),
            lat_deg: fixes.iter().map(|f| f.1).collect(),
            lon_deg: fixes.iter().map(|f| f.2).collect(),
            merged_duplicates: 0,
            outside_window: 0,
            diagnostics: Vec::new(),
        }
    }

    #[test]
    fn interpolation_respects_gaps_and_the_antimeridian() {
        let nav = series(&[
            (0.0, 10.0, 179.9),
            (10.0, 10.2, -179.9),
            (20.0, 10.4, -179.7),
            (1000.0, 11.0, -179.0),
            (1010.0, 11.1, -179.0),
        ]);
        let (lat, lon) = nav.interpolate(UtcTime(5.0)).unwrap();
        assert!((lat - 10.1).abs() < 1e-12 && (lon.abs() - 180.0).abs() < 1e-9);
        assert_eq!(nav.interpolate(UtcTime(1010.0)), Some((11.1, -179.0)));
        assert_eq!(nav.interpolate(UtcTime(500.0)), None); // 980 s gap > 600 s
        assert!(nav.interpolate_within(UtcTime(500.0), 1000.0).is_some());
        assert_eq!(nav.interpolate(UtcTime(-0.1)), None); // never extrapolates
        assert_eq!(nav.interpolate(UtcTime(1010.1)), None);
        assert_eq!(nav.gaps(600.0), [(UtcTime(20.0), UtcTime(1000.0))]);
        let e = nav
            .ship_velocity(UtcTime(5.0), UtcTime(500.0), 600.0)
            .unwrap_err();
        assert!(matches!(e, NavError::NoPosition { .. }), "{e}");
    }

    /// Lengths of one degree on WGS84 at 30 degrees latitude, from the
    /// standard tables: 110 852 m of latitude, 96 486 m of longitude
    /// (rounded to 1 m, hence 2 m per degree of tolerance).
    #[test]
    fn ship_velocity_matches_tabulated_degree_lengths() {
        let hour = 3600.0;
        let north: Vec<(f64, f64, f64)> = (0..=3600)
            .map(|i| (f64::from(i), 29.5 + f64::from(i) / hour, -40.0))
            .collect();
        let v = series(&north)
            .ship_velocity(UtcTime(0.0), UtcTime(hour), 10.0)
            .unwrap();
        assert!(
            (v.v_m_s * hour - 110_852.0).abs() < 2.0,
            "{}",
            v.v_m_s * hour
        );
        assert!(v.u_m_s.abs() < 1e-9);
        // Exactly uniform motion: no fix noise.
        assert!(v.fix_noise_north_m < 1e-6 && v.v_err_m_s < 1e-9);
        let east: Vec<(f64, f64, f64)> = (0..=3600)
            .map(|i| (f64::from(i), 30.0, 179.5 + f64::from(i) / hour))
            .collect();
        let u = series(&east)
            .ship_velocity(UtcTime(0.0), UtcTime(hour), 10.0)
            .unwrap();
        assert!(
            (u.u_m_s * hour - 96_486.0).abs() < 2.0,
            "{}",
            u.u_m_s * hour
        );
    }

    /// 1 Hz fixes of a ship drifting at (0.3, -0.2) m/s with 3 m Gaussian
    /// noise per axis: the noise estimate comes out at 3 m (5 %: 3600
    /// residuals give a relative scatter near 1.2 %) and the velocity error
    /// is within 4 of its sigma (sqrt(2) 3 m / 3600 s = 1.2 mm/s).
    #[test]
    fn ship_velocity_uncertainty_follows_the_fix_noise() {
        let (lat0, lon0) = (26.3, -78.7);
        let (m_r, n_r) = wgs84_radii_m(lat0);
        let deg = 180.0 / std::f64::consts::PI;
        let mut rng = TestRng(11);
        let fixes: Vec<(f64, f64, f64)> = (0..=3600)
            .map(|i| {
                let t = f64::from(i);
                let x = 0.3 * t + 3.0 * rng.normal();
                let y = -0.2 * t + 3.0 * rng.normal();
                (
                    t,
                    lat0 + y / m_r * deg,
                    lon0 + x / (n_r * lat0.to_radians().cos()) * deg,
                )
            })
            .collect();
        let v = series(&fixes)
            .ship_velocity(UtcTime(0.0), UtcTime(3600.0), 10.0)
            .unwrap();
        assert!((v.fix_noise_east_m / 3.0 - 1.0).abs() < 0.05, "{v:?}");
        assert!((v.fix_noise_north_m / 3.0 - 1.0).abs() < 0.05, "{v:?}");
        let sigma = std::f64::consts::SQRT_2 * 3.0 / 3600.0;
        assert!((v.u_err_m_s / sigma - 1.0).abs() < 0.05);
        assert!(
            (v.u_m_s - 0.3).abs() < 4.0 * sigma && (v.v_m_s + 0.2).abs() < 4.0 * sigma,
            "{v:?}"
        );
        assert_eq!(v.n_fixes, 3601);
    }

    /// AB1705 004: the CTD's per-scan positions (2345 scans, all present).
    /// The ship's drift over the cast, checked against the first and last
    /// scans' positions on a 6371 km sphere (0.5 % apart from WGS84 here;
    /// 1 % tolerance).
    #[test]
    fn ab1705_ship_drift_from_ctd_positions() {
        let ctd = crate::ctd::read_ctd(&std::fs::read(AB1705_TIME).unwrap(), "cnv").unwrap();
        let nav = NavSeries::from_ctd(&ctd).unwrap();
        assert_eq!(nav.time.len(), 2345);
        assert!(nav.diagnostics.is_empty());
        let (t0, t1) = (nav.time[0], nav.time[2344]);
        let v = nav.ship_velocity(t0, t1, 10.0).unwrap();
        // First scan 26.33385 -78.71619, last 26.34004 -78.71320 (the file).
        let dt = t1 - t0;
        let north = sphere_distance_m((26.33385, -78.71619), (26.34004, -78.71619)) / dt;
        let east = sphere_distance_m((26.34004, -78.71619), (26.34004, -78.71320)) / dt;
        assert!((v.v_m_s / north - 1.0).abs() < 0.01, "{v:?} {north}");
        assert!((v.u_m_s / east - 1.0).abs() < 0.01, "{v:?} {east}");
        // 1e-5 degree (1 m) position steps: fix noise of order a metre.
        assert!(
            v.fix_noise_east_m < 2.0 && v.fix_noise_north_m < 2.0,
            "{v:?}"
        );
        let mut no_pos = ctd.clone();
        no_pos.lat_deg = None;
        assert!(matches!(
            NavSeries::from_ctd(&no_pos),
            Err(NavError::NoCtdPositions)
        ));
    }
}
