//! Shipboard ADCP (SADCP) input and the LADCP-SADCP comparison.
//!
//! The seed method judges every heading correction of a lowered ADCP by how
//! well the corrected LADCP profile agrees with the ship's ADCP where both
//! measure the same water: the upper few hundred metres, at the start and at
//! the end of the cast. This crate reads SADCP products as cruises deliver
//! them, picks the averages that go with a cast, and computes that comparison
//! and its cruise statistics.
//!
//! # Units and conventions
//!
//! - Velocities m/s, `u` east, `v` north (absolute, earth frame); depths
//!   metres, positive down; positions decimal degrees, north and east
//!   positive; distances km; see `docs/conventions.md`.
//! - Times are [`UtcTime`] and always the **centre** of the averaging
//!   interval. CODAS stamps the *end* of each interval: [`read_codas_nc`]
//!   subtracts half of `ensemble_seconds` (300 s when absent) once, and
//!   [`write_codas_nc`] adds it back. The CSV form is already centred.
//! - Differences are **SADCP - LADCP**, as in the seed's Table 2.
//!
//! # Brief overview
//!
//! - Reading: [`read_codas_nc`] (CODAS short-form NetCDF-3), [`read_csv`]
//!   (long form, one row per profile and cell), [`read_mat`] (the CODAS
//!   MATLAB v5 `adp` structure), and [`read_path`] choosing by extension.
//!   All return [`SadcpData`]: profiles in increasing time, each with its
//!   *good* cells only (fill values and `pflag != 0` removed), increasing
//!   depth, plus [`ReadDiagnostics`] counting what was left out. A profile
//!   with no good cell is kept (its time and position are real) and counted.
//!   Every error names the file and the variable (NetCDF, MATLAB) or the
//!   line and column (CSV). A damaged CSV row is skipped and named in
//!   [`ReadDiagnostics::damaged_rows`]; the CSV reader streams.
//! - Plausibility: a cell whose |u| or |v| exceeds [`MAX_SPEED_M_S`] is
//!   dropped (the rest of its profile kept), a latitude outside -90..90 or
//!   longitude outside -180..360 degrees is set missing, and a profile whose
//!   time is outside [`TIME_RANGE`] (1980 to 2100) is dropped; NetCDF and
//!   MATLAB name each in [`ReadDiagnostics::implausible`] (profile and cell
//!   index, variable), the CSV reader skips the row and names it in
//!   [`ReadDiagnostics::damaged_rows`]. A UTF-8 byte-order mark before the
//!   CSV header is accepted.
//! - Writing, for synthetic cruises: [`write_codas_nc`] in exactly the form
//!   [`read_codas_nc`] reads, and [`write_csv`].
//! - A cast: [`select_cast`] averages the profiles of the first and the last
//!   `window_minutes` of the cast into two [`SadcpWindow`]s (per depth cell:
//!   mean, standard deviation, count) and checks the ship's positions against
//!   the cast's. A window is also the plain reference profile the driver may
//!   hand to `ladcp-shear` as an optional inversion constraint (off whenever
//!   the comparison judges a correction, so the judge is not the witness).
//! - The comparison: a [`ComparisonPlan`], built once per cast from the
//!   LADCP depth grids and the two windows, holds the SADCP interpolated
//!   onto the LADCP grid; [`ComparisonPlan::metrics`] then scores any
//!   down-cast/up-cast profile pair without allocating ([`Metrics`]).
//!   [`CruiseStats`] pools many casts as in the seed's Table 2.
//!
//! # Definitions
//!
//! - **Window.** The start window is `[start, start + N]`, the end window
//!   `[end - N, end]` (each clipped to the cast; `N` = 20 minutes by
//!   default). A profile belongs to a window when its averaging interval
//!   `(t - d/2, t + d/2)` overlaps the window by more than zero length, so
//!   an average that began before the cast but ran into it counts: the ship
//!   is on station and its water is the water the LADCP sees first. Casts
//!   shorter than `2 N` have overlapping windows.
//! - **Cells of a window.** Profiles are averaged per depth (depths equal to
//!   1 cm form one cell). If the SADCP depth grid changes inside a window,
//!   the window's cells are the union of both grids, each cell with its own
//!   count: nothing is interpolated or invented at this stage.
//! - **Position check.** The largest great-circle distance (spherical Earth,
//!   `ladcp_units::geo::EARTH_RADIUS_KM`, IGRF's 6371.2 km) between the cast position and any selected profile
//!   position; past `max_distance_km` (default 5 km) a [`PositionWarning`]
//!   with that distance is returned.
//! - **Common depths.** The comparison uses the LADCP grid. Its depths in
//!   `[top, bottom]` are compared, where `top` is the window's shallowest
//!   cell (or `min_depth_m`, whichever is deeper) and `bottom` the shallowest
//!   of `max_depth_m` (default 400 m), the window's deepest cell, and the
//!   deepest LADCP depth with data (found per call: the comparison never
//!   reaches below the LADCP data). The SADCP is interpolated linearly
//!   between two adjacent window cells only when they are at most 1.5 times
//!   the window's median cell spacing apart: it is never extrapolated and
//!   never bridges a missing cell.
//! - **Left out.** An LADCP depth inside the range where either side lacks
//!   data (the SADCP cannot be interpolated, or the LADCP `u` or `v` is NaN)
//!   is left out and counted in [`Metrics::n_left_out`], never filled.
//! - **Pooling.** [`Metrics`] pools the down-cast/start and up-cast/end
//!   comparisons by cell: every compared cell weighs the same. The option of
//!   comparing the combined profile against both windows is a plan built with
//!   the same grid twice, scored with the same slices twice.
//!   [`CruiseStats`] pools all compared cells of all casts the same way.
//!
//! # Example
//!
//! ```
//! use ladcp_sadcp::{
//!     select_cast, CompareOptions, ComparisonPlan, SadcpCell, SadcpData, SadcpProfile,
//!     WindowOptions,
//! };
//! use ladcp_units::UtcTime;
//!
//! // Ten 5-minute SADCP profiles of a uniform 0.5 m/s eastward flow.
//! let t0 = UtcTime::parse_iso8601("2015-01-13T10:00:00Z").unwrap();
//! let profiles = (0..10)
//!     .map(|k| SadcpProfile {
//!         time: t0 + 300.0 * f64::from(k),
//!         lat_deg: 26.99,
//!         lon_deg: -79.62,
//!         duration_s: 300.0,
//!         cells: (0..30)
//!             .map(|c| SadcpCell { depth_m: 25.0 + 10.0 * f64::from(c), u_m_s: 0.5, v_m_s: 0.0 })
//!             .collect(),
//!     })
//!     .collect();
//! let data = SadcpData { profiles, diagnostics: Default::default() };
//!
//! // A 40-minute cast at the same place.
//! let cast = select_cast(&data, t0, t0 + 2400.0, 26.99, -79.62, &WindowOptions::default())?;
//! assert!(cast.position_warning.is_none());
//!
//! // LADCP profiles on an 8 m grid that read 0.1 m/s too slow.
//! let grid: Vec<f64> = (0..100).map(|i| 8.0 * i as f64).collect();
//! let plan = ComparisonPlan::new(&grid, &grid, &cast.start, &cast.end, &CompareOptions::default())?;
//! let u = vec![0.4; grid.len()];
//! let v = vec![0.0; grid.len()];
//! let m = plan.metrics(&u, &v, &u, &v)?;
//! assert!((m.mean_du_m_s - 0.1).abs() < 1e-12); // SADCP - LADCP
//! assert!((m.mean_diff_magnitude_m_s - 0.1).abs() < 1e-12);
//! assert!(m.n_compared > 0 && m.n_left_out == 0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![deny(missing_docs)]

mod codas;
mod compare;
mod mat;
mod table;
mod window;

use std::path::Path;

pub use codas::{read_codas_nc, write_codas_nc};
pub use compare::{
    ALL_GROUPS, CompareError, CompareOptions, ComparisonPlan, CruiseStats, GroupStats, Metrics,
    table2,
};
pub use ladcp_units::UtcTime;
pub use mat::read_mat;
pub use table::{CsvRowDefect, CsvRowDiagnostic, read_csv, write_csv};
pub use window::{
    CastSadcp, PositionWarning, SadcpWindow, SelectError, WindowCell, WindowOptions, select_cast,
};

/// Averaging length assumed when a file does not give one, seconds.
pub const DEFAULT_DURATION_S: f64 = 300.0;

/// One good SADCP depth cell.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SadcpCell {
    /// Depth of the cell centre, m, positive down.
    pub depth_m: f64,
    /// Eastward absolute velocity, m/s.
    pub u_m_s: f64,
    /// Northward absolute velocity, m/s.
    pub v_m_s: f64,
}

/// One SADCP average profile.
#[derive(Clone, Debug, PartialEq)]
pub struct SadcpProfile {
    /// Centre of the averaging interval.
    pub time: UtcTime,
    /// Ship latitude, degrees north; NaN when the file has none.
    pub lat_deg: f64,
    /// Ship longitude, degrees east; NaN when the file has none.
    pub lon_deg: f64,
    /// Length of the averaging interval, s.
    pub duration_s: f64,
    /// Good cells only, in increasing depth; empty when every cell was
    /// flagged or missing.
    pub cells: Vec<SadcpCell>,
}

/// What a reader left out, counted (nothing is dropped silently).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ReadDiagnostics {
    /// Profiles returned (including those without good cells).
    pub n_profiles: usize,
    /// Good cells returned.
    pub n_good_cells: usize,
    /// Cells whose `u`, `v` or depth is a fill value or missing (and not flagged).
    pub n_fill_cells: usize,
    /// Cells rejected by a nonzero `pflag` (NetCDF only).
    pub n_flagged_cells: usize,
    /// Profiles with no good cell at all.
    pub n_all_flagged_profiles: usize,
    /// Profiles dropped because their time is a fill value (NetCDF, MATLAB).
    pub n_bad_time_profiles: usize,
    /// Profiles kept without a position (latitude or longitude missing).
    pub n_no_position_profiles: usize,
    /// Damaged rows skipped, with their lines (CSV only).
    pub damaged_rows: Vec<CsvRowDiagnostic>,
    /// Values outside their plausible range, with their profile and cell
    /// indexes and variable (NetCDF and MATLAB; the CSV reader names such
    /// rows in `damaged_rows`), in file order: a cell's velocity drops the
    /// cell, a position is set missing, a time drops the profile.
    pub implausible: Vec<Implausible>,
}

/// The largest plausible |u| or |v| of an SADCP cell, m/s: faster than the
/// strongest ocean currents (the Gulf Stream and Agulhas reach about 2.5).
pub const MAX_SPEED_M_S: f64 = 5.0;

/// The times an SADCP profile can carry (UTC, half-open): 1980-01-01 to
/// 2100-01-01, the one range of every reader (`ladcp_io::text`).
pub use ladcp_io::text::TIME_RANGE;

/// A value of a NetCDF or MATLAB SADCP file outside its plausible range,
/// left out by the reader.
#[derive(Clone, Debug, PartialEq)]
pub struct Implausible {
    /// 0-based index of the profile along the file's time dimension.
    pub profile: usize,
    /// 0-based index of the depth cell, for a cell's value.
    pub cell: Option<usize>,
    /// The file's variable (`u`, `adp.lat`, ...).
    pub variable: &'static str,
    /// The value found (for a time, seconds since 1970 UTC).
    pub value: f64,
    /// The range allowed, inclusive.
    pub range: (f64, f64),
}

impl std::fmt::Display for Implausible {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "profile {}", self.profile)?;
        if let Some(j) = self.cell {
            write!(f, ", cell {j}")?;
        }
        write!(f, ": variable `{}`: ", self.variable)?;
        let is_time = self.range == (TIME_RANGE.0.0, TIME_RANGE.1.0);
        let dropped = match self.cell {
            Some(_) => "cell dropped",
            None if is_time => "profile dropped",
            None => "position set missing",
        };
        if is_time {
            let (a, b) = TIME_RANGE;
            write!(f, "time {} outside {a} to {b}", UtcTime(self.value))?;
        } else {
            let (a, b) = self.range;
            write!(f, "{} outside the plausible range {a} to {b}", self.value)?;
        }
        write!(f, " ({dropped})")
    }
}

impl ReadDiagnostics {
    /// Every defect named by line or index, as text: the damaged CSV rows,
    /// then the implausible values of a NetCDF or MATLAB file (a reader
    /// gives one kind or the other), each in file order.
    pub fn defects(&self) -> impl Iterator<Item = String> + '_ {
        let rows = self.damaged_rows.iter().map(ToString::to_string);
        rows.chain(self.implausible.iter().map(ToString::to_string))
    }

    /// Whether a cell's `u` and `v` (variables `names`) are within
    /// [`MAX_SPEED_M_S`]; each one beyond is recorded.
    fn cell_plausible(
        &mut self,
        k: usize,
        j: usize,
        uv: [f64; 2],
        names: [&'static str; 2],
    ) -> bool {
        let mut ok = true;
        for (value, variable) in uv.into_iter().zip(names) {
            if value.abs() > MAX_SPEED_M_S {
                ok = false;
                self.implausible.push(Implausible {
                    profile: k,
                    cell: Some(j),
                    variable,
                    value,
                    range: (-MAX_SPEED_M_S, MAX_SPEED_M_S),
                });
            }
        }
        ok
    }

    /// Whether profile `k`'s time (variable `names[0]`) is in
    /// [`TIME_RANGE`] (recorded if not); a latitude (`names[1]`) outside
    /// -90..90 or longitude (`names[2]`) outside -180..360 degrees is
    /// recorded and set missing.
    fn profile_plausible(
        &mut self,
        k: usize,
        p: &mut SadcpProfile,
        names: [&'static str; 3],
    ) -> bool {
        if !(p.time.0 >= TIME_RANGE.0.0 && p.time.0 < TIME_RANGE.1.0) {
            self.implausible.push(Implausible {
                profile: k,
                cell: None,
                variable: names[0],
                value: p.time.0,
                range: (TIME_RANGE.0.0, TIME_RANGE.1.0),
            });
            return false;
        }
        for (x, variable, range) in [
            (&mut p.lat_deg, names[1], (-90.0, 90.0)),
            (&mut p.lon_deg, names[2], (-180.0, 360.0)),
        ] {
            if x.is_finite() && !(range.0..=range.1).contains(x) {
                self.implausible.push(Implausible {
                    profile: k,
                    cell: None,
                    variable,
                    value: *x,
                    range,
                });
                *x = f64::NAN;
            }
        }
        true
    }
}

/// SADCP profiles of a cruise, in increasing time, and what reading left out.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SadcpData {
    /// The profiles, strictly increasing in time.
    pub profiles: Vec<SadcpProfile>,
    /// Counts of fill values, flagged cells and defective profiles.
    pub diagnostics: ReadDiagnostics,
}

/// Why an SADCP file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file could not be opened or read.
    #[error("{file}: cannot read: {source}")]
    Io {
        /// File name.
        file: String,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The bytes are not a NetCDF-3 classic or 64-bit-offset file.
    #[error("{file}: not a readable NetCDF-3 file: {reason}")]
    NotNetcdf {
        /// File name.
        file: String,
        /// What the NetCDF parser said.
        reason: String,
    },
    /// A NetCDF or MATLAB variable is missing or malformed.
    #[error("{file}: variable `{variable}`: {reason}")]
    Variable {
        /// File name.
        file: String,
        /// Variable (or attribute) name.
        variable: String,
        /// What is wrong.
        reason: String,
    },
    /// A CSV header or record is malformed.
    #[error("{file}: line {line}: {reason}")]
    CsvLine {
        /// File name.
        file: String,
        /// One-based line number.
        line: u64,
        /// What is wrong.
        reason: String,
    },
    /// A CSV field is malformed.
    #[error("{file}: line {line}, column `{column}`: {reason}")]
    CsvField {
        /// File name.
        file: String,
        /// One-based line number.
        line: u64,
        /// Column name.
        column: String,
        /// What is wrong.
        reason: String,
    },
    /// A MATLAB v5 file is not in the layout this reader knows.
    #[error("{file}: byte {offset}: {reason}")]
    Mat {
        /// File name.
        file: String,
        /// Byte offset of the element.
        offset: usize,
        /// What is wrong.
        reason: String,
    },
    /// The extension is none of `.nc`, `.csv`, `.mat`.
    #[error("{file}: unknown SADCP format (expected .nc, .csv or .mat)")]
    UnknownFormat {
        /// File name.
        file: String,
    },
}

/// Why an SADCP file could not be written.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    /// The NetCDF library refused the data set. Its errors hold `Rc`s (not
    /// `Send`, so no source of an error that crosses threads), and one type
    /// of them has no `Display`: their message is kept.
    #[error("netcdf: {0}")]
    Netcdf(String),
    /// Writing to the output failed.
    #[error("cannot write: {0}")]
    Io(#[from] std::io::Error),
    /// The profiles cannot be written in this form.
    #[error("profile {index}: {reason}")]
    Profile {
        /// Profile index.
        index: usize,
        /// What is wrong.
        reason: String,
    },
}

/// Read an SADCP file by its extension: `.nc` CODAS NetCDF-3, `.csv` long
/// form, `.mat` CODAS MATLAB v5.
pub fn read_path(path: &Path) -> Result<SadcpData, ReadError> {
    let name = path.display().to_string();
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let io = |source| ReadError::Io {
        file: name.clone(),
        source,
    };
    match ext.as_deref() {
        Some("nc") => read_codas_nc(&std::fs::read(path).map_err(io)?, &name),
        Some("mat") => read_mat(&std::fs::read(path).map_err(io)?, &name),
        Some("csv") => read_csv(std::fs::File::open(path).map_err(io)?, &name),
        _ => Err(ReadError::UnknownFormat { file: name }),
    }
}

/// Sort cells by depth and refuse duplicate depths (returned on failure, so
/// that the reader can say where).
fn finish_cells(cells: &mut [SadcpCell]) -> Result<(), f64> {
    cells.sort_by(|a, b| a.depth_m.total_cmp(&b.depth_m));
    match cells.windows(2).find(|w| w[0].depth_m == w[1].depth_m) {
        Some(w) => Err(w[0].depth_m),
        None => Ok(()),
    }
}

/// Fill in the totals of a reader's diagnostics from its profiles.
fn finish_diagnostics(data: &mut SadcpData) {
    let d = &mut data.diagnostics;
    d.n_profiles = data.profiles.len();
    d.n_good_cells = data.profiles.iter().map(|p| p.cells.len()).sum();
    d.n_all_flagged_profiles = data.profiles.iter().filter(|p| p.cells.is_empty()).count();
    d.n_no_position_profiles = data
        .profiles
        .iter()
        .filter(|p| !p.lat_deg.is_finite() || !p.lon_deg.is_finite())
        .count();
}
