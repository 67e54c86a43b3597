//! The products of a cruise, as plain data: what is written to NetCDF,
//! plotted and put in the report.
//!
//! These types know nothing of the processing crates; the driver converts
//! its results into them. Every series is a plain `Vec<f64>` with the unit
//! in its name; a missing value is `NaN`. Velocities are m/s, `u` east and
//! `v` north; depth is metres, positive down; angles are degrees; times are
//! [`UtcTime`]. Parallel vectors (`depth_m`, `u_m_s`, ...) have equal
//! lengths; the writers check this and report a mismatch instead of
//! guessing.

use ladcp_units::UtcTime;

/// One velocity profile on its own depth levels.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct VelocityProfile {
    /// Depth of each level, m, positive down, increasing.
    pub depth_m: Vec<f64>,
    /// Eastward velocity, m/s.
    pub u_m_s: Vec<f64>,
    /// Northward velocity, m/s.
    pub v_m_s: Vec<f64>,
    /// Standard error of `u_m_s`, m/s (`NaN` when not estimated).
    pub u_err_m_s: Vec<f64>,
    /// Standard error of `v_m_s`, m/s (`NaN` when not estimated).
    pub v_err_m_s: Vec<f64>,
    /// Number of bin velocities (samples) in each level; empty when not
    /// counted.
    pub n_samples: Vec<u32>,
}

impl VelocityProfile {
    /// Number of depth levels.
    pub fn len(&self) -> usize {
        self.depth_m.len()
    }

    /// True when the profile has no levels.
    pub fn is_empty(&self) -> bool {
        self.depth_m.is_empty()
    }

    /// The first series whose length differs from `depth_m`'s, if any.
    pub fn mismatch(&self) -> Option<(&'static str, usize)> {
        let n = self.depth_m.len();
        [
            ("u_m_s", self.u_m_s.len()),
            ("v_m_s", self.v_m_s.len()),
            ("u_err_m_s", self.u_err_m_s.len()),
            ("v_err_m_s", self.v_err_m_s.len()),
            ("n_samples", self.n_samples.len()),
        ]
        .into_iter()
        .find(|&(name, len)| len != n && !(name == "n_samples" && len == 0))
    }
}

/// Which solution a [`VelocityProfile`] is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ProfileKind {
    /// The final absolute profile (the one in `profiles/<cast>.csv`).
    Combined,
    /// Down-cast only.
    Down,
    /// Up-cast only.
    Up,
    /// Shear method (integrated shear, referenced like the final profile).
    Shear,
    /// Referenced by bottom track alone (near the bottom).
    BottomTrack,
}

impl ProfileKind {
    /// All kinds, in the order they are written and plotted.
    pub const ALL: [ProfileKind; 5] = [
        ProfileKind::Combined,
        ProfileKind::Down,
        ProfileKind::Up,
        ProfileKind::Shear,
        ProfileKind::BottomTrack,
    ];

    /// Short name used in file variables (`u_down`) and figure legends.
    pub fn key(self) -> &'static str {
        match self {
            ProfileKind::Combined => "combined",
            ProfileKind::Down => "down",
            ProfileKind::Up => "up",
            ProfileKind::Shear => "shear",
            ProfileKind::BottomTrack => "bt",
        }
    }

    /// Human-readable name.
    pub fn label(self) -> &'static str {
        match self {
            ProfileKind::Combined => "combined (final)",
            ProfileKind::Down => "down-cast",
            ProfileKind::Up => "up-cast",
            ProfileKind::Shear => "shear method",
            ProfileKind::BottomTrack => "bottom track",
        }
    }
}

/// The profiles of a cast; any of them may be absent.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Profiles {
    /// The final absolute profile.
    pub combined: Option<VelocityProfile>,
    /// Down-cast only.
    pub down: Option<VelocityProfile>,
    /// Up-cast only.
    pub up: Option<VelocityProfile>,
    /// Shear method.
    pub shear: Option<VelocityProfile>,
    /// Bottom-track referenced.
    pub bottom_track: Option<VelocityProfile>,
}

impl Profiles {
    /// The profile of one kind, when present.
    pub fn get(&self, kind: ProfileKind) -> Option<&VelocityProfile> {
        match kind {
            ProfileKind::Combined => self.combined.as_ref(),
            ProfileKind::Down => self.down.as_ref(),
            ProfileKind::Up => self.up.as_ref(),
            ProfileKind::Shear => self.shear.as_ref(),
            ProfileKind::BottomTrack => self.bottom_track.as_ref(),
        }
    }

    /// The present, non-empty profiles in [`ProfileKind::ALL`] order.
    pub fn iter(&self) -> impl Iterator<Item = (ProfileKind, &VelocityProfile)> {
        ProfileKind::ALL
            .into_iter()
            .filter_map(|k| self.get(k).filter(|p| !p.is_empty()).map(|p| (k, p)))
    }
}

/// SADCP velocity averaged over a time window (at the start or the end of a
/// cast), per depth cell.
#[derive(Clone, Debug, PartialEq)]
pub struct SadcpWindow {
    /// Start of the averaging window.
    pub start: UtcTime,
    /// End of the averaging window.
    pub end: UtcTime,
    /// Depth of each cell, m, positive down.
    pub depth_m: Vec<f64>,
    /// Mean eastward velocity, m/s.
    pub u_m_s: Vec<f64>,
    /// Mean northward velocity, m/s.
    pub v_m_s: Vec<f64>,
    /// Standard deviation of the averaged `u`, m/s.
    pub u_std_m_s: Vec<f64>,
    /// Standard deviation of the averaged `v`, m/s.
    pub v_std_m_s: Vec<f64>,
    /// Number of SADCP profiles averaged in each cell.
    pub n: Vec<u32>,
}

/// Package position relative to the ship, over time.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Track {
    /// Sample times.
    pub time: Vec<UtcTime>,
    /// Eastward displacement of the package from the ship, m.
    pub x_east_m: Vec<f64>,
    /// Northward displacement of the package from the ship, m.
    pub y_north_m: Vec<f64>,
}

/// Package attitude over time, as used in processing.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AttitudeSeries {
    /// Sample times.
    pub time: Vec<UtcTime>,
    /// Heading, degrees clockwise from north.
    pub heading_deg: Vec<f64>,
    /// Pitch, degrees.
    pub pitch_deg: Vec<f64>,
    /// Roll, degrees.
    pub roll_deg: Vec<f64>,
}

impl AttitudeSeries {
    /// Tilt from the vertical, degrees: `atan(hypot(tan pitch, tan roll))`.
    pub fn tilt_deg(&self) -> Vec<f64> {
        self.pitch_deg
            .iter()
            .zip(&self.roll_deg)
            .map(|(p, r)| {
                p.to_radians()
                    .tan()
                    .hypot(r.to_radians().tan())
                    .atan()
                    .to_degrees()
            })
            .collect()
    }
}

/// The LADCP-SADCP comparison of one cast: SADCP minus LADCP (the sign of the seed's Table 2), averaged over
/// the compared depth cells of both windows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SadcpComparison {
    /// Mean eastward difference, m/s.
    pub du_m_s: f64,
    /// Mean northward difference, m/s.
    pub dv_m_s: f64,
    /// Mean magnitude of the vector difference, m/s.
    pub err_m_s: f64,
    /// Number of depth cells compared.
    pub n_compared: u32,
}

impl SadcpComparison {
    /// A comparison with nothing compared: all `NaN`, `n_compared` 0.
    pub const NONE: SadcpComparison = SadcpComparison {
        du_m_s: f64::NAN,
        dv_m_s: f64::NAN,
        err_m_s: f64::NAN,
        n_compared: 0,
    };
}

/// The heading-error field of one cast over a grid of (A, B), with
/// `H_err = A sin(H_meas) + B cos(H_meas)`.
///
/// Fields are stored row-major with A slow and B fast:
/// `raw_m_s[i_a * b_deg.len() + i_b]` is the value at
/// `(a_deg[i_a], b_deg[i_b])`.
#[derive(Clone, Debug, PartialEq)]
pub struct ErrorField {
    /// The A axis, degrees, increasing.
    pub a_deg: Vec<f64>,
    /// The B axis, degrees, increasing.
    pub b_deg: Vec<f64>,
    /// Mean LADCP-SADCP vector difference magnitude of this cast alone, m/s.
    pub raw_m_s: Vec<f64>,
    /// The same after the running mean over neighbouring casts, m/s.
    pub smoothed_m_s: Vec<f64>,
    /// The chosen A (minimum of the smoothed field, refined), degrees.
    pub chosen_a_deg: f64,
    /// The chosen B, degrees.
    pub chosen_b_deg: f64,
    /// One-sigma uncertainty of the chosen A, degrees (`NaN` when unknown).
    pub a_err_deg: f64,
    /// One-sigma uncertainty of the chosen B, degrees (`NaN` when unknown).
    pub b_err_deg: f64,
}

impl ErrorField {
    /// Value of `field` at grid node `(i_a, i_b)`, if in range.
    pub fn at(&self, field: &[f64], i_a: usize, i_b: usize) -> Option<f64> {
        if i_b >= self.b_deg.len() {
            return None;
        }
        field.get(i_a * self.b_deg.len() + i_b).copied()
    }

    /// True when both fields have `a_deg.len() * b_deg.len()` values.
    pub fn is_consistent(&self) -> bool {
        let n = self.a_deg.len() * self.b_deg.len();
        self.raw_m_s.len() == n && self.smoothed_m_s.len() == n
    }
}

/// Everything about one cast that is written and plotted.
#[derive(Clone, Debug, PartialEq)]
pub struct CastProduct {
    /// Cruise name.
    pub cruise: String,
    /// Cast identifier.
    pub id: String,
    /// Latitude, decimal degrees north.
    pub lat_deg: f64,
    /// Longitude, decimal degrees east.
    pub lon_deg: f64,
    /// Start of the cast.
    pub start: UtcTime,
    /// End of the cast.
    pub end: UtcTime,
    /// Deepest package depth, m.
    pub max_depth_m: f64,
    /// Bottom depth, m (`NaN` when the bottom was not seen).
    pub bottom_depth_m: f64,
    /// Magnetic declination applied, degrees east.
    pub declination_deg: f64,
    /// Free-text remarks shown in the products (e.g. "referenced by bottom
    /// track alone").
    pub notes: Vec<String>,
    /// The velocity profiles.
    pub profiles: Profiles,
    /// SADCP average over the window at the start of the cast.
    pub sadcp_start: Option<SadcpWindow>,
    /// SADCP average over the window at the end of the cast.
    pub sadcp_end: Option<SadcpWindow>,
    /// Package track relative to the ship.
    pub track: Track,
    /// Package attitude.
    pub attitude: AttitudeSeries,
    /// Heading-error field, when heading fitting ran for this cast.
    pub error_field: Option<ErrorField>,
    /// LADCP-SADCP comparison before the heading correction.
    pub before: Option<SadcpComparison>,
    /// LADCP-SADCP comparison after the heading correction.
    pub after: Option<SadcpComparison>,
    /// Profile diagnostics, `(name, value)` with the unit in the name: the
    /// residual of each constraint and the barotropic velocity of each
    /// reference (NetCDF global attributes of the cast file).
    pub diagnostics: Vec<(String, f64)>,
    /// Where the cast's products came from.
    pub provenance: Provenance,
    /// Warnings for the user, in words (logs, report, NetCDF `comment`).
    pub warnings: Vec<String>,
}

/// Where a product came from: software, input files, settings and the
/// processing decisions (global attributes of the NetCDF files).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Provenance {
    /// Every input file, with its role and checksum.
    pub inputs: Vec<InputFile>,
    /// The effective configuration, TOML.
    pub configuration_toml: String,
    /// LADCP clock minus CTD clock, s (`NaN` when unknown).
    pub clock_offset_s: f64,
    /// How the clock offset was found, in words.
    pub clock_offset_method: String,
    /// Correlation of package w with -dp/dt at the offset (`NaN` when the
    /// offset was configured).
    pub clock_offset_correlation: f64,
    /// Where the declination came from (`IGRF-14 ...` or `configured`).
    pub declination_model: String,
    /// The instruments (one per head).
    pub instruments: Vec<Instrument>,
    /// The editing settings, TOML.
    pub editing_settings: String,
    /// What the editing removed, in words.
    pub editing_counts: String,
    /// The SADCP-constrained final inversion, in words: `none`, or how
    /// many SADCP cells constrained the profile and with which standard
    /// error (`[sadcp] constraint_sigma_m_s`).
    pub sadcp_constraint: String,
    /// The heading correction of the cast, when a fit ran.
    pub heading: Option<HeadingRecord>,
}

/// One input file.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct InputFile {
    /// What it is (`down`, `up`, `ctd`, `nav`, `sadcp`).
    pub role: String,
    /// Its path as configured.
    pub path: String,
    /// SHA-256 of its bytes, lowercase hex.
    pub sha256: String,
}

/// One ADCP head.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Instrument {
    /// `downlooker` or `uplooker`.
    pub head: String,
    /// Serial number (empty when the PD0 does not carry one).
    pub serial: String,
    /// Nominal frequency, kHz (`NaN` when unknown).
    pub frequency_khz: f64,
    /// Setup in words: cells, cell size, blank, pings, firmware.
    pub setup: String,
}

/// The heading correction of one cast as decided by the fit.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct HeadingRecord {
    /// The model (`sinusoid`, `exact`, `field`).
    pub model: String,
    /// Fitted coefficient A, degrees.
    pub a_deg: f64,
    /// Fitted coefficient B, degrees.
    pub b_deg: f64,
    /// One-sigma uncertainty of A, degrees (`NaN` when unknown).
    pub sigma_a_deg: f64,
    /// One-sigma uncertainty of B, degrees (`NaN` when unknown).
    pub sigma_b_deg: f64,
    /// Flags, by name (`low_flow`, ...).
    pub flags: Vec<String>,
    /// Whether it was applied to the profiles.
    pub applied: bool,
    /// Why (not).
    pub why: String,
}

/// The heading correction found for one cast.
#[derive(Clone, Debug, PartialEq)]
pub struct HeadingResult {
    /// Cast identifier (as in [`CastProduct::id`]).
    pub cast: String,
    /// Instrument-configuration group the running mean was restricted to.
    pub group: String,
    /// Coefficient A applied, degrees.
    pub a_deg: f64,
    /// Coefficient B applied, degrees.
    pub b_deg: f64,
    /// `hypot(A, B)`, degrees.
    pub amplitude_deg: f64,
    /// `atan2(B, A)`, degrees in `[0, 360)`.
    pub phase_deg: f64,
    /// Comparison with the SADCP without the correction.
    pub before: SadcpComparison,
    /// Comparison with the SADCP with the correction.
    pub after: SadcpComparison,
    /// Great-circle distance from the cast to the magnetic dip pole, km.
    pub dip_pole_distance_km: f64,
    /// Why the minimum is doubtful (empty when well defined).
    pub flags: Vec<String>,
    /// Whether the correction was applied, and why (not): `applied
    /// (supported by the data)`, `not applied (does not beat its own
    /// noise)`, ... (`docs/heading.md`, the apply rule). When not applied,
    /// `a_deg` and `b_deg` are the fitted correction and the profiles are
    /// uncorrected.
    pub decision: String,
}

/// LADCP-SADCP difference statistics over a set of casts (the seed's
/// Table 2 form): differences are SADCP minus LADCP (the sign of the seed's Table 2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DiffStats {
    /// Mean eastward difference, m/s.
    pub mean_du_m_s: f64,
    /// Mean northward difference, m/s.
    pub mean_dv_m_s: f64,
    /// Mean magnitude of the vector difference, m/s.
    pub mean_magnitude_m_s: f64,
    /// Root mean square eastward difference, m/s.
    pub rms_du_m_s: f64,
    /// Root mean square northward difference, m/s.
    pub rms_dv_m_s: f64,
    /// Number of casts in the statistics.
    pub n: u32,
}

/// One row of the Table 2 statistics: a group of casts, before and after.
#[derive(Clone, Debug, PartialEq)]
pub struct Table2Row {
    /// Group name (`all` for the whole cruise).
    pub group: String,
    /// Without the heading correction.
    pub before: DiffStats,
    /// With the heading correction.
    pub after: DiffStats,
}

/// Everything about a cruise that is written and plotted.
#[derive(Clone, Debug, PartialEq)]
pub struct CruiseProduct {
    /// Cruise name.
    pub name: String,
    /// The casts, in station order.
    pub casts: Vec<CastProduct>,
    /// Heading results, one per fitted cast, in station order.
    pub heading: Vec<HeadingResult>,
    /// Table 2 statistics per group.
    pub table2: Vec<Table2Row>,
    /// The cruise-wide inputs and configuration (the casts' own are in
    /// each [`CastProduct::provenance`]).
    pub provenance: Provenance,
}

impl CruiseProduct {
    /// The heading result of cast `id`, when there is one.
    pub fn heading_of(&self, id: &str) -> Option<&HeadingResult> {
        self.heading.iter().find(|h| h.cast == id)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tilt_combines_pitch_and_roll() {
        let att = AttitudeSeries {
            time: vec![UtcTime(0.0); 3],
            heading_deg: vec![0.0; 3],
            pitch_deg: vec![0.0, 10.0, 45.0],
            roll_deg: vec![0.0, 0.0, 45.0],
        };
        let t = att.tilt_deg();
        // Pure pitch: tilt equals pitch. 45/45: tan^2 + tan^2 = 2, so
        // tilt = atan(sqrt 2) = 54.7356 degrees (spherical geometry of a
        // unit axis tipped 45 degrees about two perpendicular axes).
        assert!(t[0].abs() < 1e-12);
        assert!((t[1] - 10.0).abs() < 1e-12);
        assert!((t[2] - 2f64.sqrt().atan().to_degrees()).abs() < 1e-12);
        assert!((t[2] - 54.7356).abs() < 1e-4);
    }

    #[test]
    fn profiles_iterate_present_ones_in_order() {
        let p = VelocityProfile {
            depth_m: vec![10.0],
            u_m_s: vec![0.1],
            v_m_s: vec![0.2],
            u_err_m_s: vec![0.01],
            v_err_m_s: vec![0.01],
            n_samples: vec![3],
        };
        let profiles = Profiles {
            up: Some(p.clone()),
            combined: Some(p.clone()),
            shear: Some(VelocityProfile::default()),
            ..Profiles::default()
        };
        let kinds: Vec<_> = profiles.iter().map(|(k, _)| k).collect();
        assert_eq!(kinds, vec![ProfileKind::Combined, ProfileKind::Up]);
        assert_eq!(p.mismatch(), None);
        let bad = VelocityProfile {
            v_err_m_s: vec![],
            ..p
        };
        assert_eq!(bad.mismatch(), Some(("v_err_m_s", 0)));
    }

    #[test]
    fn error_field_indexing_is_a_slow_b_fast() {
        let f = ErrorField {
            a_deg: vec![-1.0, 0.0, 1.0],
            b_deg: vec![10.0, 20.0],
            raw_m_s: (0..6).map(f64::from).collect(),
            smoothed_m_s: vec![0.0; 6],
            chosen_a_deg: 0.0,
            chosen_b_deg: 10.0,
            a_err_deg: 0.1,
            b_err_deg: 0.1,
        };
        assert!(f.is_consistent());
        assert_eq!(f.at(&f.raw_m_s, 2, 1), Some(5.0));
        assert_eq!(f.at(&f.raw_m_s, 1, 0), Some(2.0));
        assert_eq!(f.at(&f.raw_m_s, 0, 2), None);
        assert_eq!(f.at(&f.raw_m_s, 3, 0), None);
    }
}
