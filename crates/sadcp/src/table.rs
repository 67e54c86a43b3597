//! The SADCP CSV long form: one row per profile and depth cell.

use std::fmt;
use std::io::{BufReader, Read, Write};

use ladcp_io::text::{CsvHeaderError, CsvTable, Excerpt, Lines, csv_number};

use crate::{
    DEFAULT_DURATION_S, MAX_SPEED_M_S, ReadError, SadcpCell, SadcpData, SadcpProfile, UtcTime,
    finish_diagnostics,
};

/// The columns of the long form, in the order [`write_csv`] writes them.
const COLUMNS: [&str; 7] = [
    "time",
    "lat",
    "lon",
    "depth_m",
    "u_m_s",
    "v_m_s",
    "duration_s",
];

/// A damaged row of an SADCP CSV file, skipped by [`read_csv`].
#[derive(Clone, Debug, PartialEq)]
pub struct CsvRowDiagnostic {
    /// One-based line number.
    pub line: u64,
    /// What was wrong.
    pub defect: CsvRowDefect,
}

/// What was wrong with a row of an SADCP CSV file.
#[derive(Clone, Debug, PartialEq)]
pub enum CsvRowDefect {
    /// The row has another number of fields than the header.
    FieldCount {
        /// Fields found.
        found: usize,
        /// Fields in the header.
        expected: usize,
    },
    /// A field is not a time (`time`), not a finite number, out of range
    /// (`lat`, `lon`) or not a positive duration (`duration_s`).
    BadValue {
        /// Column name.
        column: &'static str,
        /// The field as found (lossily decoded).
        text: String,
    },
    /// The row's position or duration differs from the rest of its profile
    /// (the value most of the profile's rows share).
    DiffersInProfile {
        /// Column name (`lat`, `lon` or `duration_s`).
        column: &'static str,
        /// This row's value.
        value: f64,
        /// The profile's value.
        profile: f64,
    },
    /// Another row of the profile has the same depth (both are skipped:
    /// which one is damaged cannot be told).
    DuplicateDepth {
        /// The depth, m.
        depth_m: f64,
    },
    /// A velocity beyond [`MAX_SPEED_M_S`](crate::MAX_SPEED_M_S).
    OutOfRange {
        /// Column name (`u_m_s` or `v_m_s`).
        column: &'static str,
        /// The value found.
        value: f64,
        /// The range allowed, inclusive.
        range: (f64, f64),
    },
    /// The row's time is outside [`TIME_RANGE`](crate::TIME_RANGE) (1980 to 2100).
    TimeOutOfRange {
        /// The time found.
        time: UtcTime,
    },
    /// A single row whose time neither belongs to the profile around it
    /// nor lies between the profiles before and after it.
    OutOfOrder {
        /// The row's time.
        time: UtcTime,
    },
}

impl fmt::Display for CsvRowDiagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "line {}: ", self.line)?;
        match &self.defect {
            CsvRowDefect::FieldCount { found, expected } => {
                write!(f, "{found} fields, expected {expected}")?
            }
            CsvRowDefect::BadValue { column, text } => {
                write!(f, "column `{column}`: bad value '{}'", Excerpt(text))?
            }
            CsvRowDefect::OutOfRange {
                column,
                value,
                range,
            } => write!(
                f,
                "column `{column}`: {value} outside the plausible range {} to {}",
                range.0, range.1
            )?,
            CsvRowDefect::TimeOutOfRange { time } => {
                let (a, b) = crate::TIME_RANGE;
                write!(f, "time {time} outside {a} to {b}")?
            }
            CsvRowDefect::DiffersInProfile {
                column,
                value,
                profile,
            } => write!(
                f,
                "column `{column}`: {value} differs from {profile} of the rest of its profile"
            )?,
            CsvRowDefect::DuplicateDepth { depth_m } => {
                write!(f, "depth {depth_m} m twice in its profile")?
            }
            CsvRowDefect::OutOfOrder { time } => write!(
                f,
                "time {time} is out of order (neither in the profile around it nor between its neighbours)"
            )?,
        }
        f.write_str(" (row skipped)")
    }
}

/// One parsed row.
struct Row {
    line: u64,
    time: UtcTime,
    /// Latitude, longitude, duration (NaN position when missing).
    key: [f64; 3],
    /// `None` for a fill cell (depth, `u` or `v` missing).
    cell: Option<SadcpCell>,
}

/// Column indexes of the long form's fields in a file.
struct Columns {
    index: [usize; 6],
    duration: Option<usize>,
    n: usize,
}

fn parse_row(line: u64, fields: &[String], cols: &Columns) -> Result<Row, CsvRowDefect> {
    let field = |col: usize| fields.get(col).map(String::as_str).unwrap_or("");
    if fields.len() != cols.n {
        return Err(CsvRowDefect::FieldCount {
            found: fields.len(),
            expected: cols.n,
        });
    }
    let bad = |column, text: &str| CsvRowDefect::BadValue {
        column,
        text: text.to_string(),
    };
    let number = |col: usize, column: &'static str| -> Result<Option<f64>, CsvRowDefect> {
        csv_number(field(col))
            .transpose()
            .map_err(|()| bad(column, field(col)))
    };
    let [time_i, lat_i, lon_i, depth_i, u_i, v_i] = cols.index;
    let time_text = field(time_i);
    let time = UtcTime::parse_iso8601(time_text).map_err(|_| bad("time", time_text))?;
    let (t0, t1) = crate::TIME_RANGE;
    if !(time.0 >= t0.0 && time.0 < t1.0) {
        return Err(CsvRowDefect::TimeOutOfRange { time });
    }
    let lat_deg = number(lat_i, "lat")?.unwrap_or(f64::NAN);
    if lat_deg.abs() > 90.0 {
        return Err(bad("lat", field(lat_i)));
    }
    let lon_deg = number(lon_i, "lon")?.unwrap_or(f64::NAN);
    if !(-180.0..=360.0).contains(&lon_deg) && !lon_deg.is_nan() {
        return Err(bad("lon", field(lon_i)));
    }
    let duration_s = match cols.duration {
        Some(col) => match number(col, "duration_s")? {
            Some(d) if d <= 0.0 => return Err(bad("duration_s", field(col))),
            d => d.unwrap_or(DEFAULT_DURATION_S),
        },
        None => DEFAULT_DURATION_S,
    };
    let cell = match (
        number(depth_i, "depth_m")?,
        number(u_i, "u_m_s")?,
        number(v_i, "v_m_s")?,
    ) {
        (Some(depth_m), Some(u_m_s), Some(v_m_s)) => {
            for (value, column) in [(u_m_s, "u_m_s"), (v_m_s, "v_m_s")] {
                if value.abs() > MAX_SPEED_M_S {
                    let range = (-MAX_SPEED_M_S, MAX_SPEED_M_S);
                    return Err(CsvRowDefect::OutOfRange {
                        column,
                        value,
                        range,
                    });
                }
            }
            Some(SadcpCell {
                depth_m,
                u_m_s,
                v_m_s,
            })
        }
        _ => None,
    };
    Ok(Row {
        line,
        time,
        key: [lat_deg, lon_deg, duration_s],
        cell,
    })
}

/// Equal, or both missing.
fn same_value(x: f64, y: f64) -> bool {
    x == y || (x.is_nan() && y.is_nan())
}

/// Builds profiles from runs of rows with one time.
struct Profiles<'a> {
    name: &'a str,
    data: SadcpData,
}

impl Profiles<'_> {
    fn skip(&mut self, line: u64, defect: CsvRowDefect) {
        let d = CsvRowDiagnostic { line, defect };
        self.data.diagnostics.damaged_rows.push(d);
    }

    /// Add the profile of a run of rows, `next` the time of the run after it.
    fn push(&mut self, run: Vec<Row>, next: Option<UtcTime>) -> Result<(), ReadError> {
        let Some(first) = run.first() else {
            return Ok(());
        };
        let (time, line) = (first.time, first.line);
        let previous = self.data.profiles.last().map(|p| p.time);
        if previous.is_some_and(|p| time <= p)
            || (run.len() == 1 && next.is_some_and(|n| time >= n))
        {
            if run.len() == 1 {
                self.skip(line, CsvRowDefect::OutOfOrder { time });
                return Ok(());
            }
            return Err(ReadError::CsvField {
                file: self.name.to_string(),
                line,
                column: "time".into(),
                reason: format!(
                    "{time} is not after the previous profile's {}: the rows of a profile must \
                     lie together and profiles come in increasing time",
                    previous.unwrap_or(time)
                ),
            });
        }
        // The profile's position and duration: those most rows share (the
        // first such on a tie); a row with others is damaged.
        let same = |a: &[f64; 3], b: &[f64; 3]| a.iter().zip(b).all(|(&x, &y)| same_value(x, y));
        let key = if run.iter().all(|r| same(&r.key, &first.key)) {
            first.key
        } else {
            run.iter()
                .map(|r| (run.iter().filter(|o| same(&o.key, &r.key)).count(), r.key))
                .fold(
                    (0, [f64::NAN; 3]),
                    |best, c| if c.0 > best.0 { c } else { best },
                )
                .1
        };
        let mut cells: Vec<(SadcpCell, u64)> = Vec::with_capacity(run.len());
        for r in run {
            if let Some(k) = (0..3).find(|&k| !same_value(r.key[k], key[k])) {
                let column = ["lat", "lon", "duration_s"][k];
                let (value, profile) = (r.key[k], key[k]);
                self.skip(
                    r.line,
                    CsvRowDefect::DiffersInProfile {
                        column,
                        value,
                        profile,
                    },
                );
                continue;
            }
            match r.cell {
                Some(c) => cells.push((c, r.line)),
                None => self.data.diagnostics.n_fill_cells += 1,
            }
        }
        cells.sort_by(|a, b| a.0.depth_m.total_cmp(&b.0.depth_m).then(a.1.cmp(&b.1)));
        let mut kept = Vec::with_capacity(cells.len());
        for (i, &(c, line)) in cells.iter().enumerate() {
            let twin = |j: usize| {
                cells
                    .get(j)
                    .is_some_and(|o: &(SadcpCell, u64)| o.0.depth_m == c.depth_m)
            };
            if twin(i + 1) || i.checked_sub(1).is_some_and(twin) {
                self.skip(line, CsvRowDefect::DuplicateDepth { depth_m: c.depth_m });
            } else {
                kept.push(c);
            }
        }
        self.data.profiles.push(SadcpProfile {
            time,
            lat_deg: key[0],
            lon_deg: key[1],
            duration_s: key[2],
            cells: kept,
        });
        Ok(())
    }
}

/// Read the SADCP CSV long form, streaming (memory holds the profiles read
/// and two profiles' rows); `name` is used in errors.
///
/// Columns `time` (ISO 8601, centre of the averaging interval), `lat`,
/// `lon`, `depth_m`, `u_m_s`, `v_m_s`, optional `duration_s` (300 s when
/// absent or empty); `#` lines (and blank lines) before the header are
/// comments, extra columns are ignored, a missing number is an empty field
/// or `NaN`, fields are not quoted (a pair of quotes around a whole field
/// is removed). The rows of one profile share one time and lie together;
/// profiles come in increasing time, with one position and duration each.
/// A row whose depth, `u` or `v` is missing is a fill cell: counted, not
/// returned (a profile of such rows only is kept, without cells).
///
/// A damaged row is skipped and reported in
/// [`ReadDiagnostics::damaged_rows`](crate::ReadDiagnostics) with its line
/// (and column): another field count than the header's, a bad time or
/// number, a time outside [`TIME_RANGE`](crate::TIME_RANGE), a `u` or `v`
/// beyond [`MAX_SPEED_M_S`] (a fill cell is not checked), a latitude
/// beyond 90 or longitude outside -180..360 degrees, a
/// duration not positive, a position or duration other than the rest of
/// its profile's (the value most of its rows share), a depth twice in a
/// profile (both rows), or a single row whose time belongs neither to the
/// profile around it nor between the profiles before and after it. Blank
/// data lines are skipped. Errors (structure, not rows): the input cannot
/// be read, no header line, the header is not UTF-8 or lacks a required
/// column, and a profile of two or more rows whose time is not after the
/// previous profile's (rows not sorted by time, or a profile's rows apart).
pub fn read_csv<R: Read>(reader: R, name: &str) -> Result<SadcpData, ReadError> {
    let io = |source| ReadError::Io {
        file: name.to_string(),
        source,
    };
    let line_error = |line: usize, reason: String| ReadError::CsvLine {
        file: name.to_string(),
        line: line as u64,
        reason,
    };
    let mut table = CsvTable::new(Lines::new(BufReader::new(reader))).map_err(|e| match e {
        CsvHeaderError::Io(e) => io(e),
        CsvHeaderError::NotUtf8(no) => line_error(no, "the header is not UTF-8".into()),
    })?;
    if table.header_line == 0 {
        let last = table.lines_read().max(1);
        return Err(line_error(last, "no header line".into()));
    }
    let header_line = table.header_line;
    let mut index = [0usize; 6];
    for (slot, col) in index.iter_mut().zip(COLUMNS) {
        *slot = table
            .column(col)
            .ok_or_else(|| line_error(header_line, format!("no column `{col}` in the header")))?;
    }
    let cols = Columns {
        index,
        duration: table.column("duration_s"),
        n: table.columns.len(),
    };

    let mut out = Profiles {
        name,
        data: SadcpData::default(),
    };
    // The last two runs of rows with one time: a single row between two
    // parts of one profile is damaged, which only the row after it shows.
    let mut previous: Option<Vec<Row>> = None;
    let mut current: Vec<Row> = Vec::new();
    let mut fields = Vec::new();
    while let Some(no) = table.next_row(&mut fields).map_err(io)? {
        let line = no as u64;
        if fields.len() == 1 && fields[0].is_empty() {
            continue;
        }
        let row = match parse_row(line, &fields, &cols) {
            Ok(row) => row,
            Err(defect) => {
                out.skip(line, defect);
                continue;
            }
        };
        match current.first() {
            None => current.push(row),
            Some(c) if c.time == row.time => current.push(row),
            Some(c)
                if current.len() == 1
                    && previous.as_ref().is_some_and(|p| p[0].time == row.time) =>
            {
                let time = c.time;
                out.skip(c.line, CsvRowDefect::OutOfOrder { time });
                current = previous.take().unwrap_or_default();
                current.push(row);
            }
            Some(c) => {
                let time = c.time;
                if let Some(p) = previous.take() {
                    out.push(p, Some(time))?;
                }
                previous = Some(std::mem::replace(&mut current, vec![row]));
            }
        }
    }
    let time = current.first().map(|c| c.time);
    if let Some(p) = previous.take() {
        out.push(p, time)?;
    }
    out.push(current, None)?;
    let mut data = out.data;
    data.diagnostics.damaged_rows.sort_by_key(|d| d.line);
    finish_diagnostics(&mut data);
    Ok(data)
}

/// Write profiles in the CSV long form [`read_csv`] reads.
///
/// Times with milliseconds, numbers in Rust's shortest exact form (they read
/// back identically), missing positions as empty fields; a profile without
/// cells is one row with empty `depth_m`, `u_m_s`, `v_m_s`, so that its time
/// and position survive.
pub fn write_csv<W: Write>(data: &SadcpData, mut out: W) -> std::io::Result<()> {
    let num = |x: f64| {
        if x.is_finite() {
            x.to_string()
        } else {
            String::new()
        }
    };
    writeln!(out, "{}", COLUMNS.join(","))?;
    for p in &data.profiles {
        let head = format!(
            "{},{},{}",
            p.time.to_iso8601_millis(),
            num(p.lat_deg),
            num(p.lon_deg)
        );
        if p.cells.is_empty() {
            writeln!(out, "{head},,,,{}", num(p.duration_s))?;
        }
        for c in &p.cells {
            writeln!(
                out,
                "{head},{},{},{},{}",
                num(c.depth_m),
                num(c.u_m_s),
                num(c.v_m_s),
                num(p.duration_s)
            )?;
        }
    }
    out.flush()
}
