//! CTD time series: Sea-Bird `.cnv` and CSV readers.
//!
//! Both readers return a [`CtdSeries`] whose scans are strictly increasing in
//! time, plus typed [`CtdDiagnostic`]s for every recoverable defect (with the
//! 1-based line number): a scan with the wrong number of fields, an
//! unparseable number, a missing time or pressure, or a time that does not
//! increase is dropped; an unparseable optional value (temperature,
//! salinity, position) becomes missing. Missing optional values are `NaN`
//! (the file's `# bad_flag`, an empty field or `NaN`). Errors that make the
//! file unusable ([`CtdError`]) name the file, the line and the column.
//!
//! Plausibility: a scan whose time is outside [`TIME_RANGE`] (1980 to 2100)
//! or whose pressure is outside [`PRESSURE_RANGE_DBAR`] (-5 to 12 000 dbar)
//! is dropped ([`CtdDefect::TimeOutOfRange`], [`CtdDefect::OutOfRange`]); a
//! per-scan latitude outside -90..90 or longitude outside -180..360 degrees
//! is set missing (the scan kept). A UTF-8 byte-order mark at the start is
//! removed; file content quoted in a diagnostic has its control characters
//! escaped and is cut after 48 characters.
//!
//! Reading streams: [`read_ctd_from`] takes one line at a time from its
//! reader, so memory holds the parsed scans, not the text; the `&[u8]`
//! functions are the same parsers over a byte slice. Lines end at `\n`
//! (a `\r` before it is removed).
//!
//! # Sea-Bird `.cnv`
//!
//! Header lines start with `*` or `#` and end at `*END*`; names are read as
//! bytes (the files are not always UTF-8). Columns come from
//! `# name N = code: description` (an index larger than the header read
//! so far is a header error). The time column is the first present of
//! `timeY` (seconds since 1970), `timeQ` (seconds since 2000-01-01),
//! `timeS` (seconds since the start time) and `timeJ` (day of the year with
//! fraction, 1.0 = 1 January 00:00 UTC of the start time's year); the
//! order prefers full resolution (`timeJ` is often the PC clock, whole
//! seconds). The start time is `# start_time`, else `* NMEA UTC (Time)`,
//! else `* System UTC`. Pressure is `prDM`, `prdM` or `prSM` (dbar),
//! temperature `t090C`, salinity `sal00`, positions `latitude`,
//! `longitude`; the header position comes from `* NMEA Latitude` /
//! `* NMEA Longitude` (`26 20.03 N`, `078 42.97 W`). The SBE `flag` column
//! is not interpreted. A `# nvalues` that differs from the number of data
//! lines is reported as [`CtdDefect::ScanCount`].
//!
//! # CSV
//!
//! The interchange table: `time` (ISO 8601 UTC) and `pressure_dbar`
//! required, `temperature_degC`, `salinity_psu`, `lat`, `lon` optional,
//! `#` comment lines before the header, columns in any order, extra columns
//! ignored. Fields are not quoted (a stray `"` never joins rows); a pair of
//! double quotes around a whole field is removed.

use std::fmt;
use std::io::{self, BufRead, BufReader, Read};

use ladcp_units::UtcTime;

use crate::text::{
    CsvHeaderError, CsvTable, Excerpt, Lines, TIME_RANGE, csv_number, excerpt, lossy,
    time_plausible,
};

/// A CTD time series on the CTD's clock, strictly increasing in time.
#[derive(Clone, Debug, PartialEq)]
pub struct CtdSeries {
    /// Scan times (UTC on the CTD's clock).
    pub time: Vec<UtcTime>,
    /// Pressure, dbar; always finite.
    pub pressure_dbar: Vec<f64>,
    /// In-situ temperature (ITS-90), degrees Celsius; `NaN` where missing.
    pub temperature_deg_c: Option<Vec<f64>>,
    /// Practical salinity (PSU); `NaN` where missing.
    pub salinity_psu: Option<Vec<f64>>,
    /// Per-scan latitude, degrees north; `NaN` where missing.
    pub lat_deg: Option<Vec<f64>>,
    /// Per-scan longitude, degrees east; `NaN` where missing.
    pub lon_deg: Option<Vec<f64>>,
    /// `(lat_deg, lon_deg)` from the `* NMEA Latitude/Longitude` header.
    pub header_position: Option<(f64, f64)>,
    /// The column the times came from (`timeS`, `timeJ`, ..., `time` for CSV).
    pub time_column: String,
    /// Recoverable defects, in file order.
    pub diagnostics: Vec<CtdDiagnostic>,
}

impl CtdSeries {
    /// Number of scans (lines) dropped because of a defect.
    pub fn dropped_scans(&self) -> usize {
        self.diagnostics.iter().filter(|d| d.scan_dropped).count()
    }
}

/// A recoverable defect of one line of a CTD file.
#[derive(Clone, Debug, PartialEq)]
pub struct CtdDiagnostic {
    /// 1-based line number in the file.
    pub line: usize,
    /// Whether the scan on that line was dropped (otherwise one value was
    /// set missing, or nothing was changed).
    pub scan_dropped: bool,
    /// What was wrong.
    pub defect: CtdDefect,
}

/// What was wrong with a line of a CTD file.
#[derive(Clone, Debug, PartialEq)]
pub enum CtdDefect {
    /// The line has the wrong number of fields.
    FieldCount {
        /// Fields found.
        found: usize,
        /// Fields expected.
        expected: usize,
    },
    /// A field is not a number (or, for CSV `time`, not an ISO 8601 time).
    BadNumber {
        /// Column name.
        column: String,
        /// The field as found (lossily decoded).
        text: String,
    },
    /// The time or pressure is missing (bad flag, empty or `NaN`).
    MissingValue {
        /// Column name.
        column: String,
    },
    /// The scan's time is not later than the previous kept scan's.
    TimeNotIncreasing {
        /// The previous kept scan's time.
        previous: UtcTime,
        /// This scan's time.
        time: UtcTime,
    },
    /// A value outside its physically possible range ([`PRESSURE_RANGE_DBAR`],
    /// latitude -90..90, longitude -180..360 degrees): for pressure the scan
    /// is dropped, for a position the value is set missing.
    OutOfRange {
        /// Column name.
        column: String,
        /// The value found.
        value: f64,
        /// The range allowed, inclusive.
        range: (f64, f64),
    },
    /// The scan's time lies outside [`TIME_RANGE`] (1980 to 2100 UTC).
    TimeOutOfRange {
        /// The time found.
        time: UtcTime,
    },
    /// `# nvalues` disagrees with the number of data lines found.
    ScanCount {
        /// `# nvalues` in the header.
        header: usize,
        /// Data lines found.
        found: usize,
    },
}

impl fmt::Display for CtdDiagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "line {}: ", self.line)?;
        match &self.defect {
            CtdDefect::FieldCount { found, expected } => {
                write!(f, "{found} fields, expected {expected}")?
            }
            CtdDefect::BadNumber { column, text } => {
                write!(f, "column {column}: bad value '{}'", Excerpt(text))?
            }
            CtdDefect::OutOfRange {
                column,
                value,
                range,
            } => write!(
                f,
                "column {column}: {value} outside the possible range {} to {}",
                range.0, range.1
            )?,
            CtdDefect::TimeOutOfRange { time } => write!(
                f,
                "time {time} outside {} to {}",
                TIME_RANGE.0, TIME_RANGE.1
            )?,
            CtdDefect::MissingValue { column } => write!(f, "column {column}: missing value")?,
            CtdDefect::TimeNotIncreasing { previous, time } => {
                write!(f, "time {time} is not after {previous}")?
            }
            CtdDefect::ScanCount { header, found } => {
                write!(f, "header says {header} scans, found {found} data lines")?
            }
        }
        f.write_str(if self.scan_dropped {
            " (scan dropped)"
        } else {
            ""
        })
    }
}

/// Why a CTD file cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum CtdError {
    /// The file could not be read.
    #[error("{name}: {source}")]
    Io {
        /// File name.
        name: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A header line is malformed.
    #[error("{name}: line {line}: {reason}")]
    BadHeader {
        /// File name.
        name: String,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// A required column is absent.
    #[error("{name}: line {line}: no {column} column")]
    MissingColumn {
        /// File name.
        name: String,
        /// The line where the column names are (last header line for `.cnv`).
        line: usize,
        /// The column (or the alternatives) looked for.
        column: String,
    },
    /// The times are relative but no start time is in the header.
    #[error(
        "{name}: column {column} needs a start time (# start_time, * NMEA UTC (Time) or * System UTC)"
    )]
    NoStartTime {
        /// File name.
        name: String,
        /// The time column.
        column: String,
    },
    /// The file is not UTF-8 where it must be (CSV).
    #[error("{name}: line {line}: not UTF-8")]
    NotUtf8 {
        /// File name.
        name: String,
        /// 1-based line number.
        line: usize,
    },
    /// No usable scan in the file.
    #[error("{name}: no usable scans ({dropped} dropped)")]
    NoScans {
        /// File name.
        name: String,
        /// Scans dropped by defects.
        dropped: usize,
    },
}

/// Read a CTD time series, Sea-Bird `.cnv` or CSV, deciding by content: a
/// file whose first non-blank byte is `*` or whose name ends in `.cnv` is
/// read as `.cnv`, anything else as CSV. `name` is used in errors.
pub fn read_ctd(bytes: &[u8], name: &str) -> Result<CtdSeries, CtdError> {
    ctd_from_lines(Lines::new(bytes), name)
}

/// [`read_ctd`] from a reader, streaming: one line at a time, so that
/// memory holds the parsed scans, not the text.
pub fn read_ctd_from(reader: impl Read, name: &str) -> Result<CtdSeries, CtdError> {
    ctd_from_lines(Lines::new(BufReader::new(reader)), name)
}

fn ctd_from_lines<R: BufRead>(mut lines: Lines<R>, name: &str) -> Result<CtdSeries, CtdError> {
    let first = lines
        .peek(|l| l.iter().all(u8::is_ascii_whitespace))
        .map_err(|e| io_error(name, e))?;
    let star = first.is_some_and(|l| l.trim_ascii_start().starts_with(b"*"));
    if star || name.to_ascii_lowercase().ends_with(".cnv") {
        cnv(lines, name)
    } else {
        ctd_csv(lines, name)
    }
}

fn io_error(name: &str, source: io::Error) -> CtdError {
    CtdError::Io {
        name: name.to_string(),
        source,
    }
}

/// The possible CTD pressures, dbar: a little below the surface (sensor
/// offset, a package on deck) to below the deepest trench.
pub const PRESSURE_RANGE_DBAR: (f64, f64) = (-5.0, 12_000.0);

fn parse_f64(bytes: &[u8]) -> Option<f64> {
    std::str::from_utf8(bytes).ok()?.trim().parse().ok()
}

/// How a `.cnv` time column maps to UTC.
#[derive(Clone, Copy)]
enum TimeKind {
    Unix,
    Since2000,
    Elapsed,
    JulianDay,
}

const TIME_CODES: [(&str, TimeKind); 4] = [
    ("timeY", TimeKind::Unix),
    ("timeQ", TimeKind::Since2000),
    ("timeS", TimeKind::Elapsed),
    ("timeJ", TimeKind::JulianDay),
];
const PRESSURE_CODES: [&str; 3] = ["prDM", "prdM", "prSM"];

/// `May 09 2017 02:11:24` (Sea-Bird header time), extra text ignored.
fn parse_sbe_time(text: &str) -> Option<UtcTime> {
    const MONTHS: [&str; 12] = [
        "jan", "feb", "mar", "apr", "may", "jun", "jul", "aug", "sep", "oct", "nov", "dec",
    ];
    let mut it = text.split_whitespace();
    let mon = it.next()?.to_ascii_lowercase();
    let month = MONTHS.iter().position(|m| mon.starts_with(m))? as u32 + 1;
    let day: u32 = it.next()?.parse().ok()?;
    let year: i32 = it.next()?.parse().ok()?;
    let mut hms = it.next()?.split(':');
    let hour: u32 = hms.next()?.parse().ok()?;
    let minute: u32 = hms.next()?.parse().ok()?;
    let second: f64 = hms.next()?.parse().ok()?;
    UtcTime::from_ymd_hms(year, month, day, hour, minute, second).ok()
}

/// `26 20.03 N` / `078 42.97 W` -> signed decimal degrees.
fn parse_sbe_position(text: &str) -> Option<f64> {
    let t = text.trim();
    let hemi = t.chars().last()?.to_ascii_uppercase();
    let sign = match hemi {
        'N' | 'E' => 1.0,
        'S' | 'W' => -1.0,
        _ => return None,
    };
    let mut it = t[..t.len() - 1].split_whitespace();
    let deg: f64 = it.next()?.parse().ok()?;
    let min: f64 = it.next()?.parse().ok()?;
    if it.next().is_some() || !(0.0..60.0).contains(&min) || deg < 0.0 {
        return None;
    }
    Some(sign * (deg + min / 60.0))
}

/// The text after the first `=` of a header line.
fn header_value(line: &[u8]) -> Option<&[u8]> {
    let eq = line.iter().position(|&b| b == b'=')?;
    line.get(eq + 1..)
}

fn header_value_str(line: &[u8]) -> String {
    lossy(header_value(line).unwrap_or_default())
}

/// Builds a series scan by scan, enforcing increasing time.
struct Builder {
    series: CtdSeries,
    /// The file's names of the pressure, latitude and longitude columns.
    names: [String; 3],
}

/// One scan's values: time, pressure, then the optional ones (NaN if missing).
struct Scan {
    time: UtcTime,
    pressure_dbar: f64,
    optional: [f64; 4],
}

impl Builder {
    fn new(
        present: [bool; 4],
        header_position: Option<(f64, f64)>,
        time_column: &str,
        names: [&str; 3],
    ) -> Self {
        let col = |p: bool| p.then(Vec::new);
        Builder {
            names: names.map(str::to_string),
            series: CtdSeries {
                time: Vec::new(),
                pressure_dbar: Vec::new(),
                temperature_deg_c: col(present[0]),
                salinity_psu: col(present[1]),
                lat_deg: col(present[2]),
                lon_deg: col(present[3]),
                header_position,
                time_column: time_column.to_string(),
                diagnostics: Vec::new(),
            },
        }
    }

    fn note(&mut self, line: usize, scan_dropped: bool, defect: CtdDefect) {
        self.series.diagnostics.push(CtdDiagnostic {
            line,
            scan_dropped,
            defect,
        });
    }

    /// Add a scan: dropped (with its diagnostic) when its time is outside
    /// [`TIME_RANGE`] or not after the last kept scan's, or its pressure
    /// outside [`PRESSURE_RANGE_DBAR`]; a latitude or longitude out of
    /// range is set missing.
    fn push(&mut self, line: usize, mut scan: Scan) {
        if !time_plausible(scan.time) {
            let d = CtdDefect::TimeOutOfRange { time: scan.time };
            return self.note(line, true, d);
        }
        let (lo, hi) = PRESSURE_RANGE_DBAR;
        if !(lo..=hi).contains(&scan.pressure_dbar) {
            let d = CtdDefect::OutOfRange {
                column: self.names[0].clone(),
                value: scan.pressure_dbar,
                range: PRESSURE_RANGE_DBAR,
            };
            return self.note(line, true, d);
        }
        for (k, range) in [(2, (-90.0, 90.0)), (3, (-180.0, 360.0))] {
            let v = scan.optional[k];
            if !v.is_nan() && !(range.0..=range.1).contains(&v) {
                let d = CtdDefect::OutOfRange {
                    column: self.names[k - 1].clone(),
                    value: v,
                    range,
                };
                self.note(line, false, d);
                scan.optional[k] = f64::NAN;
            }
        }
        let s = &mut self.series;
        if let Some(&previous) = s.time.last()
            && scan.time.0 <= previous.0
        {
            self.note(
                line,
                true,
                CtdDefect::TimeNotIncreasing {
                    previous,
                    time: scan.time,
                },
            );
            return;
        }
        s.time.push(scan.time);
        s.pressure_dbar.push(scan.pressure_dbar);
        let cols = [
            &mut s.temperature_deg_c,
            &mut s.salinity_psu,
            &mut s.lat_deg,
            &mut s.lon_deg,
        ];
        for (col, v) in cols.into_iter().zip(scan.optional) {
            if let Some(c) = col {
                c.push(v);
            }
        }
    }

    fn finish(self, name: &str) -> Result<CtdSeries, CtdError> {
        if self.series.time.is_empty() {
            return Err(CtdError::NoScans {
                name: name.to_string(),
                dropped: self.series.dropped_scans(),
            });
        }
        Ok(self.series)
    }
}

/// Read a Sea-Bird `.cnv` file (see the module documentation).
pub fn read_cnv(bytes: &[u8], name: &str) -> Result<CtdSeries, CtdError> {
    cnv(Lines::new(bytes), name)
}

/// What a `.cnv` header says, each item with the 1-based line it is on
/// (for messages).
struct CnvHeader {
    /// Column codes by index (`# name N = code: ...`).
    names: Vec<Option<String>>,
    nquan: Option<usize>,
    nvalues: Option<(usize, usize)>,
    bad_flag: Option<f64>,
    /// `# start_time`, `* NMEA UTC (Time)`, `* System UTC`.
    starts: [Option<(usize, String)>; 3],
    lat_text: Option<(usize, String)>,
    lon_text: Option<(usize, String)>,
    /// The line of `*END*`.
    end_line: usize,
}

/// The header of a `.cnv` file, read up to and with its `*END*` line.
fn cnv_header<R: BufRead>(lines: &mut Lines<R>, name: &str) -> Result<CnvHeader, CtdError> {
    let io = |e| io_error(name, e);
    let bad_header = |line, reason: String| CtdError::BadHeader {
        name: name.to_string(),
        line,
        reason,
    };
    let mut names: Vec<Option<String>> = Vec::new();
    let mut nquan: Option<usize> = None;
    let mut nvalues: Option<(usize, usize)> = None;
    let mut bad_flag: Option<f64> = None;
    let mut starts: [Option<(usize, String)>; 3] = [None, None, None];
    let mut lat_text: Option<(usize, String)> = None;
    let mut lon_text: Option<(usize, String)> = None;
    let mut end_line = None;
    let mut last_header = 0;
    let mut header_bytes = 0;
    while let Some((no, line)) = lines.next_line().map_err(io)? {
        header_bytes += line.len() + 1;
        if line.starts_with(b"*END*") {
            end_line = Some(no);
            break;
        }
        if !line.starts_with(b"*") && !line.starts_with(b"#") {
            if line.iter().all(u8::is_ascii_whitespace) {
                continue;
            }
            return Err(bad_header(
                no,
                "header line not starting with * or #".into(),
            ));
        }
        last_header = no;
        let body = &line[1..];
        let key = |k: &[u8]| body.trim_ascii_start().starts_with(k);
        if line.starts_with(b"#") && key(b"name ") {
            let rest = body.trim_ascii_start().get(5..).unwrap_or_default();
            let eq = rest.iter().position(|&b| b == b'=');
            let idx = eq
                .and_then(|e| parse_f64(&rest[..e]))
                // Every column below the index needs a header line of its
                // own: an index beyond the bytes read so far cannot be real
                // (and must not size an allocation); negative ones neither.
                .filter(|v| v.fract() == 0.0 && *v >= 0.0 && *v < header_bytes as f64);
            let (Some(eq), Some(idx)) = (eq, idx) else {
                return Err(bad_header(
                    no,
                    format!("malformed column name '{}'", excerpt(line)),
                ));
            };
            let def = &rest[eq + 1..];
            let code = def.split(|&b| b == b':').next().unwrap_or_default();
            let idx = idx as usize;
            if idx >= names.len() {
                names.resize(idx + 1, None);
            }
            if names[idx].is_some() {
                return Err(bad_header(no, format!("column {idx} named twice")));
            }
            names[idx] = Some(lossy(code.trim_ascii()));
        } else if line.starts_with(b"#") && key(b"nquan") {
            let v = header_value(body)
                .and_then(parse_f64)
                .filter(|v| v.fract() == 0.0 && *v >= 0.0);
            nquan = Some(v.ok_or_else(|| bad_header(no, "bad nquan".into()))? as usize);
        } else if line.starts_with(b"#") && key(b"nvalues") {
            let v = header_value(body)
                .and_then(parse_f64)
                .filter(|v| v.fract() == 0.0 && *v >= 0.0);
            nvalues = Some((
                no,
                v.ok_or_else(|| bad_header(no, "bad nvalues".into()))? as usize,
            ));
        } else if line.starts_with(b"#") && key(b"bad_flag") {
            let v = header_value(body).and_then(parse_f64);
            bad_flag = Some(v.ok_or_else(|| bad_header(no, "bad bad_flag".into()))?);
        } else if line.starts_with(b"#") && key(b"start_time") {
            starts[0] = Some((no, header_value_str(body)));
        } else if key(b"NMEA UTC") {
            starts[1] = Some((no, header_value_str(body)));
        } else if key(b"System UTC") {
            starts[2] = Some((no, header_value_str(body)));
        } else if key(b"NMEA Latitude") {
            lat_text = Some((no, header_value_str(body)));
        } else if key(b"NMEA Longitude") {
            lon_text = Some((no, header_value_str(body)));
        }
    }
    let Some(end_line) = end_line else {
        return Err(bad_header(last_header, "no *END* line".into()));
    };
    Ok(CnvHeader {
        names,
        nquan,
        nvalues,
        bad_flag,
        starts,
        lat_text,
        lon_text,
        end_line,
    })
}

/// The header's NMEA position (latitude, longitude), if it gives both.
#[allow(clippy::type_complexity)]
fn cnv_header_position(
    lat_text: Option<(usize, String)>,
    lon_text: Option<(usize, String)>,
    name: &str,
) -> Result<Option<(f64, f64)>, CtdError> {
    let bad_header = |line, reason: String| CtdError::BadHeader {
        name: name.to_string(),
        line,
        reason,
    };
    match (lat_text, lon_text) {
        (Some((lno, lat)), Some((ono, lon))) => {
            let lat = parse_sbe_position(&lat)
                .filter(|v| v.abs() <= 90.0)
                .ok_or_else(|| {
                    bad_header(lno, format!("bad NMEA latitude '{}'", Excerpt(lat.trim())))
                })?;
            let lon = parse_sbe_position(&lon)
                .filter(|v| v.abs() <= 180.0)
                .ok_or_else(|| {
                    bad_header(ono, format!("bad NMEA longitude '{}'", Excerpt(lon.trim())))
                })?;
            Ok(Some((lat, lon)))
        }
        _ => Ok(None),
    }
}

/// The start time a relative time column counts from: the first header
/// time present (`# start_time`, `* NMEA UTC`, `* System UTC`); unused
/// (zero) for the absolute columns.
fn cnv_start_time(
    kind: TimeKind,
    starts: &[Option<(usize, String)>; 3],
    time_name: &str,
    name: &str,
) -> Result<UtcTime, CtdError> {
    Ok(match kind {
        TimeKind::Elapsed | TimeKind::JulianDay => {
            let (no, text) =
                starts
                    .iter()
                    .flatten()
                    .next()
                    .ok_or_else(|| CtdError::NoStartTime {
                        name: name.to_string(),
                        column: time_name.to_string(),
                    })?;
            parse_sbe_time(text).ok_or_else(|| CtdError::BadHeader {
                name: name.to_string(),
                line: *no,
                reason: format!("bad start time '{}'", Excerpt(text.trim())),
            })?
        }
        _ => UtcTime(0.0),
    })
}

fn cnv<R: BufRead>(mut lines: Lines<R>, name: &str) -> Result<CtdSeries, CtdError> {
    let io = |e| io_error(name, e);
    let bad_header = |line, reason: String| CtdError::BadHeader {
        name: name.to_string(),
        line,
        reason,
    };
    let CnvHeader {
        names,
        nquan,
        nvalues,
        bad_flag,
        starts,
        lat_text,
        lon_text,
        end_line,
    } = cnv_header(&mut lines, name)?;
    let n_cols = nquan.unwrap_or(names.len());
    if names.len() != n_cols || names.iter().any(Option::is_none) {
        return Err(bad_header(
            end_line,
            format!(
                "nquan is {n_cols} but columns 0..{} are not all named",
                names.len()
            ),
        ));
    }
    let names: Vec<String> = names.into_iter().flatten().collect();
    let find = |code: &str| names.iter().position(|n| n == code);
    let missing = |column: String| CtdError::MissingColumn {
        name: name.to_string(),
        line: end_line,
        column,
    };
    let (time_idx, kind) = TIME_CODES
        .iter()
        .find_map(|&(c, k)| find(c).map(|i| (i, k)))
        .ok_or_else(|| missing("time (timeY, timeQ, timeS or timeJ)".into()))?;
    let pressure_idx = PRESSURE_CODES
        .iter()
        .find_map(|c| find(c))
        .ok_or_else(|| missing("pressure (prDM, prdM or prSM)".into()))?;
    let optional = [
        find("t090C"),
        find("sal00"),
        find("latitude"),
        find("longitude"),
    ];
    let time_name = names[time_idx].clone();

    let start = cnv_start_time(kind, &starts, &time_name, name)?;
    let year_start = UtcTime::from_ymd_hms(start.to_civil().year, 1, 1, 0, 0, 0.0)
        .map_err(|e| bad_header(end_line, e.to_string()))?;
    let to_time = |v: f64| match kind {
        TimeKind::Unix => UtcTime(v),
        TimeKind::Since2000 => UtcTime(946_684_800.0 + v),
        TimeKind::Elapsed => start + v,
        TimeKind::JulianDay => year_start + (v - 1.0) * ladcp_units::SECONDS_PER_DAY,
    };
    let header_position = cnv_header_position(lat_text, lon_text, name)?;
    let is_bad = |v: f64| bad_flag.is_some_and(|b| (v - b).abs() <= 1e-6 * b.abs()) || v.is_nan();

    let names3 = [names[pressure_idx].as_str(), "latitude", "longitude"];
    let mut b = Builder::new(
        optional.map(|o| o.is_some()),
        header_position,
        &time_name,
        names3,
    );
    let mut data_lines = 0;
    'scan: while let Some((no, line)) = lines.next_line().map_err(io)? {
        let fields: Vec<&[u8]> = line
            .split(u8::is_ascii_whitespace)
            .filter(|f| !f.is_empty())
            .collect();
        if fields.is_empty() {
            continue;
        }
        data_lines += 1;
        if fields.len() != n_cols {
            let d = CtdDefect::FieldCount {
                found: fields.len(),
                expected: n_cols,
            };
            b.note(no, true, d);
            continue;
        }
        let mut required = [0.0; 2];
        for (slot, idx) in required.iter_mut().zip([time_idx, pressure_idx]) {
            let column = names[idx].clone();
            match parse_f64(fields[idx]) {
                None => {
                    let text = lossy(fields[idx]);
                    b.note(no, true, CtdDefect::BadNumber { column, text });
                    continue 'scan;
                }
                Some(v) if is_bad(v) || !v.is_finite() => {
                    b.note(no, true, CtdDefect::MissingValue { column });
                    continue 'scan;
                }
                Some(v) => *slot = v,
            }
        }
        let mut values = [f64::NAN; 4];
        for (v, idx) in values.iter_mut().zip(optional) {
            let Some(idx) = idx else { continue };
            match parse_f64(fields[idx]) {
                Some(x) if !is_bad(x) && x.is_finite() => *v = x,
                Some(_) => {}
                None => {
                    let d = CtdDefect::BadNumber {
                        column: names[idx].clone(),
                        text: lossy(fields[idx]),
                    };
                    b.note(no, false, d);
                }
            }
        }
        let scan = Scan {
            time: to_time(required[0]),
            pressure_dbar: required[1],
            optional: values,
        };
        b.push(no, scan);
    }
    if let Some((no, header)) = nvalues
        && header != data_lines
    {
        let d = CtdDefect::ScanCount {
            header,
            found: data_lines,
        };
        b.note(no, false, d);
    }
    b.finish(name)
}

/// Read a CTD time series in the interchange CSV form (see the module
/// documentation).
pub fn read_ctd_csv(bytes: &[u8], name: &str) -> Result<CtdSeries, CtdError> {
    ctd_csv(Lines::new(bytes), name)
}

fn ctd_csv<R: BufRead>(lines: Lines<R>, name: &str) -> Result<CtdSeries, CtdError> {
    let mut table = CsvTable::new(lines).map_err(|e| match e {
        CsvHeaderError::Io(e) => io_error(name, e),
        CsvHeaderError::NotUtf8(line) => CtdError::NotUtf8 {
            name: name.to_string(),
            line,
        },
    })?;
    let n_columns = table.columns.len();
    let missing = |column: &str| CtdError::MissingColumn {
        name: name.to_string(),
        line: table.header_line.max(1),
        column: column.to_string(),
    };
    let time_idx = table.column("time").ok_or_else(|| missing("time"))?;
    let pressure_idx = table
        .column("pressure_dbar")
        .ok_or_else(|| missing("pressure_dbar"))?;
    let optional = ["temperature_degC", "salinity_psu", "lat", "lon"].map(|c| table.column(c));
    let mut b = Builder::new(
        optional.map(|o| o.is_some()),
        None,
        "time",
        ["pressure_dbar", "lat", "lon"],
    );
    let mut fields = Vec::new();
    'row: while let Some(no) = table.next_row(&mut fields).map_err(|e| io_error(name, e))? {
        if fields.len() == 1 && fields[0].is_empty() {
            continue;
        }
        if fields.len() < n_columns {
            let d = CtdDefect::FieldCount {
                found: fields.len(),
                expected: n_columns,
            };
            b.note(no, true, d);
            continue;
        }
        let text = fields[time_idx].as_str();
        if text.is_empty() {
            b.note(
                no,
                true,
                CtdDefect::MissingValue {
                    column: "time".into(),
                },
            );
            continue;
        }
        let Ok(time) = UtcTime::parse_iso8601(text) else {
            let d = CtdDefect::BadNumber {
                column: "time".into(),
                text: text.into(),
            };
            b.note(no, true, d);
            continue;
        };
        let pressure_dbar = match csv_number(&fields[pressure_idx]) {
            Some(Ok(v)) => v,
            bad => {
                let column = "pressure_dbar".to_string();
                let d = match bad {
                    None => CtdDefect::MissingValue { column },
                    _ => CtdDefect::BadNumber {
                        column,
                        text: fields[pressure_idx].clone(),
                    },
                };
                b.note(no, true, d);
                continue 'row;
            }
        };
        let mut values = [f64::NAN; 4];
        for ((v, idx), col) in
            values
                .iter_mut()
                .zip(optional)
                .zip(["temperature_degC", "salinity_psu", "lat", "lon"])
        {
            let Some(idx) = idx else { continue };
            match csv_number(&fields[idx]) {
                Some(Ok(x)) => *v = x,
                None => {}
                Some(Err(())) => {
                    let d = CtdDefect::BadNumber {
                        column: col.into(),
                        text: fields[idx].clone(),
                    };
                    b.note(no, false, d);
                }
            }
        }
        b.push(
            no,
            Scan {
                time,
                pressure_dbar,
                optional: values,
            },
        );
    }
    b.finish(name)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::text::tests::Trickle;

    const AB1705_TIME: &str = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/data/casts/AB1705_004/AB1705_time_004.cnv"
    );
    const AB1705_PROFILE: &str = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/data/casts/AB1705_004/AB1705_profile_004.cnv"
    );
    const TEST_CAST_TIME: &str = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/data/casts/TEST_CAST_004/TEST_CAST_time_004.cnv"
    );

    fn iso(text: &str) -> UtcTime {
        UtcTime::parse_iso8601(text).unwrap()
    }

    fn min_max(x: &[f64]) -> (f64, f64) {
        let finite = x.iter().copied().filter(|v| v.is_finite());
        let min = finite.clone().fold(f64::INFINITY, f64::min);
        (min, finite.fold(f64::NEG_INFINITY, f64::max))
    }

    /// Reference values are the file's own header lines (`# nvalues`,
    /// `# start_time`, `# span`, `* NMEA ...`), written by Seasave, not by us.
    #[test]
    fn ab1705_time_series_matches_its_header() {
        let bytes = std::fs::read(AB1705_TIME).unwrap();
        let ctd = read_ctd(&bytes, "AB1705_time_004.cnv").unwrap();
        assert!(ctd.diagnostics.is_empty(), "{:?}", ctd.diagnostics);
        assert_eq!(ctd.time.len(), 2345); // # nvalues = 2345
        assert_eq!(ctd.time_column, "timeS");
        // # start_time = May 09 2017 02:11:24; first timeS 0.479, last 2344.375
        // (span 1). 1 ms: the file's resolution.
        let start = iso("2017-05-09T02:11:24Z");
        assert!((ctd.time[0] - start - 0.479).abs() < 1e-3);
        assert!((ctd.time[2344] - start - 2344.375).abs() < 1e-3);
        // span 2 = 2.186, 691.583 (prDM); span 3 t090C, span 7 sal00,
        // span 9/10 latitude/longitude. Same decimal text, so 1e-9 is exact.
        let close = |(a, b): (f64, f64), (c, d): (f64, f64)| {
            assert!(
                (a - c).abs() < 1e-9 && (b - d).abs() < 1e-9,
                "{a} {b} vs {c} {d}"
            )
        };
        close(min_max(&ctd.pressure_dbar), (2.186, 691.583));
        close(
            min_max(ctd.temperature_deg_c.as_ref().unwrap()),
            (10.3609, 25.9438),
        );
        close(
            min_max(ctd.salinity_psu.as_ref().unwrap()),
            (35.2936, 36.9030),
        );
        close(min_max(ctd.lat_deg.as_ref().unwrap()), (26.33385, 26.34004));
        close(
            min_max(ctd.lon_deg.as_ref().unwrap()),
            (-78.71628, -78.71320),
        );
        // * NMEA Latitude = 26 20.03 N, * NMEA Longitude = 078 42.97 W
        let (lat, lon) = ctd.header_position.unwrap();
        assert!((lat - (26.0 + 20.03 / 60.0)).abs() < 1e-12);
        assert!((lon + (78.0 + 42.97 / 60.0)).abs() < 1e-12);
    }

    #[test]
    fn test_cast_time_series_has_header_position_only() {
        let f = std::fs::File::open(TEST_CAST_TIME).unwrap();
        let ctd = read_ctd_from(f, "TEST_CAST_time_004.cnv").unwrap();
        assert!(ctd.diagnostics.is_empty(), "{:?}", ctd.diagnostics);
        assert_eq!(ctd.time.len(), 2026); // # nvalues
        // # start_time = Jan 13 2015 06:07:54, timeS span 68.354 .. 2093.292
        // (the first 1629 scans were skipped by datcnv).
        let start = iso("2015-01-13T06:07:54Z");
        assert!((ctd.time[0] - start - 68.354).abs() < 1e-3);
        assert!((ctd.time[2025] - start - 2093.292).abs() < 1e-3);
        let (pmin, pmax) = min_max(&ctd.pressure_dbar);
        assert!((pmin - 3.792).abs() < 1e-9 && (pmax - 639.953).abs() < 1e-9);
        assert!(ctd.lat_deg.is_none() && ctd.lon_deg.is_none());
        let (lat, lon) = ctd.header_position.unwrap();
        assert!((lat - (26.0 + 59.67 / 60.0)).abs() < 1e-12);
        assert!((lon + (79.0 + 36.96 / 60.0)).abs() < 1e-12);
    }

    /// The binned profile (1379 bins, `# nvalues`) marks missing positions
    /// with `# bad_flag` (-9.990e-29), and its bin-mean `timeS` goes back 10
    /// times (pressure loops). `awk` over the kept bins counts 102 bad
    /// latitudes and 41 bad longitudes.
    #[test]
    fn bad_flag_values_are_missing() {
        let bytes = std::fs::read(AB1705_PROFILE).unwrap();
        let ctd = read_ctd(&bytes, "AB1705_profile_004.cnv").unwrap();
        assert_eq!(ctd.time.len(), 1369);
        assert_eq!(ctd.dropped_scans(), 10);
        assert!(
            ctd.diagnostics
                .iter()
                .all(|d| matches!(d.defect, CtdDefect::TimeNotIncreasing { .. }))
        );
        let nans = |x: &Option<Vec<f64>>| x.as_ref().unwrap().iter().filter(|v| v.is_nan()).count();
        assert_eq!(nans(&ctd.lat_deg), 102);
        assert_eq!(nans(&ctd.lon_deg), 41);
        let (pmin, pmax) = min_max(&ctd.pressure_dbar);
        assert!((pmin - 2.0).abs() < 1e-9 && (pmax - 691.0).abs() < 1e-9); // span 3
    }

    /// With `timeS` hidden, `timeJ` (day of 2017, 1.0 = 1 January) is used.
    /// In this file it is the PC clock in whole seconds, so it disagrees with
    /// `start_time + timeS` by up to 0.7 s (checked with awk) and repeats:
    /// awk counts 567 scans whose timeJ is not after the previous kept one.
    #[test]
    fn time_j_is_day_of_year_and_repeats_are_dropped() {
        let bytes = std::fs::read(AB1705_TIME).unwrap();
        let reference = read_ctd(&bytes, "ref").unwrap();
        let text = String::from_utf8_lossy(&bytes).replace("= timeS:", "= timeX:");
        let ctd = read_ctd(text.as_bytes(), "no-timeS.cnv").unwrap();
        assert_eq!(ctd.time_column, "timeJ");
        assert_eq!(ctd.time.len(), 2345 - 567);
        assert_eq!(ctd.dropped_scans(), 567);
        assert!(
            ctd.diagnostics
                .iter()
                .all(|d| matches!(d.defect, CtdDefect::TimeNotIncreasing { .. }))
        );
        // `*END*` is line 308; the second scan (line 310) repeats the first's timeJ.
        assert_eq!(ctd.diagnostics[0].line, 310);
        let dropped: Vec<usize> = ctd.diagnostics.iter().map(|d| d.line - 309).collect();
        let kept = (0..2345).filter(|i| !dropped.contains(i));
        for (t, j) in ctd.time.iter().zip(kept) {
            assert!(
                (*t - reference.time[j]).abs() < 1.0,
                "{t} vs {}",
                reference.time[j]
            );
        }
    }

    const BAD_CNV: &[u8] = b"* Sea-Bird SBE 9 Data File:\r
* NMEA Latitude = 26 20.03 N\r
* NMEA Longitude = 078 42.97 W\r
* System UTC = May 09 2017 02:11:27\r
# nquan = 3\r
# nvalues = 6\r
# name 0 = timeS: Time, Elapsed [seconds]\r
# name 1 = prDM: Pressure, Digiquartz [db]\r
# name 2 = t090C: Temperature [ITS-90, \xb0C]\r
# start_time = May 09 2017 02:11:24 [NMEA time, header]\r
# bad_flag = -9.990e-29\r
*END*\r
 0.0 5.0 20.0\r
 1.0 6.0\r
 2.0 7.x 20.0\r
 3.0 8.0 2o.0\r
 2.5 9.0 20.0\r
 4.0 -9.990e-29 20.0\r
 5.0 10.0 -9.990e-29\r
";

    #[test]
    fn cnv_defects_are_diagnosed_by_line() {
        let ctd = read_ctd(BAD_CNV, "bad.cnv").unwrap();
        let start = iso("2017-05-09T02:11:24Z");
        let secs: Vec<f64> = ctd.time.iter().map(|t| *t - start).collect();
        assert_eq!(secs, [0.0, 3.0, 5.0]);
        assert_eq!(ctd.pressure_dbar, [5.0, 8.0, 10.0]);
        let temp = ctd.temperature_deg_c.as_ref().unwrap();
        assert!(temp[0] == 20.0 && temp[1].is_nan() && temp[2].is_nan());
        let got: Vec<(usize, bool)> = ctd
            .diagnostics
            .iter()
            .map(|d| (d.line, d.scan_dropped))
            .collect();
        assert_eq!(
            got,
            [
                (14, true),
                (15, true),
                (16, false),
                (17, true),
                (18, true),
                (6, false)
            ]
        );
        assert_eq!(
            ctd.diagnostics[0].defect,
            CtdDefect::FieldCount {
                found: 2,
                expected: 3
            }
        );
        assert_eq!(
            ctd.diagnostics[1].defect,
            CtdDefect::BadNumber {
                column: "prDM".into(),
                text: "7.x".into()
            }
        );
        assert_eq!(
            ctd.diagnostics[4].defect,
            CtdDefect::MissingValue {
                column: "prDM".into()
            }
        );
        assert_eq!(
            ctd.diagnostics[5].defect,
            CtdDefect::ScanCount {
                header: 6,
                found: 7
            }
        );
        assert_eq!(ctd.dropped_scans(), 4);
        assert_eq!(
            ctd.diagnostics[2].to_string(),
            "line 16: column t090C: bad value '2o.0'"
        );
    }

    #[test]
    fn cnv_structural_errors_name_the_line() {
        let no_pressure = String::from_utf8_lossy(BAD_CNV).replace("prDM", "depSM");
        let e = read_ctd(no_pressure.as_bytes(), "a.cnv").unwrap_err();
        assert_eq!(
            e.to_string(),
            "a.cnv: line 12: no pressure (prDM, prdM or prSM) column"
        );
        let no_start = String::from_utf8_lossy(BAD_CNV)
            .replace("# start_time", "# xstart")
            .replace("* System UTC", "* Sys");
        let e = read_ctd(no_start.as_bytes(), "b.cnv").unwrap_err();
        assert!(matches!(e, CtdError::NoStartTime { .. }), "{e}");
        let bad_start =
            String::from_utf8_lossy(BAD_CNV).replace("May 09 2017 02:11:24", "Mai 09 2017");
        let e = read_ctd(bad_start.as_bytes(), "c.cnv").unwrap_err();
        assert!(
            e.to_string().starts_with("c.cnv: line 10: bad start time"),
            "{e}"
        );
        let no_end = String::from_utf8_lossy(BAD_CNV).replace("*END*", "# end");
        let e = read_ctd(no_end.as_bytes(), "d.cnv").unwrap_err();
        assert!(matches!(e, CtdError::BadHeader { .. }), "{e}");
        let empty = &BAD_CNV[..BAD_CNV.windows(5).position(|w| w == b"*END*").unwrap() + 7];
        let e = read_ctd(empty, "e.cnv").unwrap_err();
        assert_eq!(e.to_string(), "e.cnv: no usable scans (0 dropped)");
    }

    #[test]
    fn csv_defects_and_optional_columns() {
        let text = "# made by hand\n#\npressure_dbar, extra ,time,temperature_degC,lat\n\
            1.5,x,2017-05-09T02:11:24Z,20.1,26.3\n\
            2.5,x,2017-05-09T02:11:25Z,,NaN\n\
            3.5,x\n\
            abc,x,2017-05-09T02:11:27Z,20,26\n\
            4.5,x,2017-05-09T02:11:26.5Z,bad,26\n\
            5.5,x,2017-05-09T02:11:26.5Z,20,26\n\
            6.5,x,yesterday,20,26\n";
        let ctd = read_ctd(text.as_bytes(), "t.csv").unwrap();
        let start = iso("2017-05-09T02:11:24Z");
        let secs: Vec<f64> = ctd.time.iter().map(|t| *t - start).collect();
        assert_eq!(secs, [0.0, 1.0, 2.5]);
        assert_eq!(ctd.pressure_dbar, [1.5, 2.5, 4.5]);
        let temp = ctd.temperature_deg_c.as_ref().unwrap();
        assert!(temp[0] == 20.1 && temp[1].is_nan() && temp[2].is_nan());
        let lat = ctd.lat_deg.as_ref().unwrap();
        assert!(lat[0] == 26.3 && lat[1].is_nan() && lat[2] == 26.0);
        assert!(ctd.salinity_psu.is_none() && ctd.lon_deg.is_none());
        let got: Vec<(usize, bool)> = ctd
            .diagnostics
            .iter()
            .map(|d| (d.line, d.scan_dropped))
            .collect();
        assert_eq!(
            got,
            [(6, true), (7, true), (8, false), (9, true), (10, true)]
        );
        assert!(matches!(
            ctd.diagnostics[3].defect,
            CtdDefect::TimeNotIncreasing { .. }
        ));
        assert_eq!(
            ctd.diagnostics[1].defect,
            CtdDefect::BadNumber {
                column: "pressure_dbar".into(),
                text: "abc".into()
            }
        );
    }

    /// Streaming from a reader gives exactly the slice parser's result,
    /// whatever the read sizes.
    #[test]
    fn reading_from_a_trickling_reader_equals_the_slice_read() {
        let bytes = std::fs::read(AB1705_PROFILE).unwrap();
        let whole = read_ctd(&bytes, "p.cnv").unwrap();
        let streamed = read_ctd_from(Trickle(&bytes, 7), "p.cnv").unwrap();
        // Debug text: the profile's missing positions are NaN (not `==`).
        assert_eq!(format!("{streamed:?}"), format!("{whole:?}"));
        assert_eq!(streamed.dropped_scans(), 10);
        let csv = b"# c\ntime,pressure_dbar\n2017-05-09T02:11:24Z,1\nx\n2017-05-09T02:11:25Z,2\n";
        let whole = read_ctd(csv, "c.csv").unwrap();
        assert_eq!(whole.time.len(), 2);
        assert_eq!(whole.diagnostics[0].line, 4);
        assert_eq!(read_ctd_from(Trickle(csv, 3), "c.csv").unwrap(), whole);
    }

    #[test]
    fn csv_errors_name_file_line_and_column() {
        let e = read_ctd(
            b"# c\ntime,temperature_degC\n2017-05-09T02:11:24Z,1\n",
            "x.csv",
        )
        .unwrap_err();
        assert_eq!(e.to_string(), "x.csv: line 2: no pressure_dbar column");
        let e = read_ctd(b"# c\ntime,pressure_\xffdbar\n", "y.csv").unwrap_err();
        assert_eq!(e.to_string(), "y.csv: line 2: not UTF-8");
        // A bad byte in a data row drops that row only, reported at its line.
        let s = read_ctd(
            b"time,pressure_dbar\n2017-05-09T02:11:24Z,1\n2017-05-09T02:11:25Z,\xff\n",
            "y.csv",
        )
        .unwrap();
        assert_eq!(s.time.len(), 1);
        assert_eq!(s.diagnostics.len(), 1);
        assert_eq!(s.diagnostics[0].line, 3);
        assert!(s.diagnostics[0].scan_dropped);
        let e = read_ctd(b"", "z.csv").unwrap_err();
        assert_eq!(e.to_string(), "z.csv: line 1: no time column");
    }
}
