//! A cast from real files: assembly of the PD0 ensembles with the CTD and
//! navigation, and the whole processing ([`process_cast`]).
//!
//! # Steps
//!
//! 1. Each head's PD0 ensembles: orientation and serial number checked
//!    (a file from another instrument than configured is an error); beam
//!    velocities screened by correlation and percent good, then the 4-beam or
//!    RDI 3-beam solution and the instrument-to-earth rotation with the
//!    MEASURED attitude (`ladcp-rdi`); earth-coordinate files are taken as
//!    they are. A heading bias the instrument was set to add (`EB`) is
//!    removed from the headings and from earth-coordinate velocities
//!    ([`ProcessingConfig::remove_heading_bias`]). Bin vertical ranges are `(bin-1 distance + j cell) cos(tilt)`.
//! 2. Clock offset, LADCP minus CTD ([`crate::lag`]), from the package's
//!    vertical velocity (minus the mean `w` of the downlooker's good bins) and
//!    the CTD pressure; or the configured offset. The uplooker's own
//!    offset likewise from its own `w` (the heads' clocks differ by
//!    seconds); configured or without a CTD, the downlooker's. Times are
//!    then on the CTD clock.
//! 3. Package depth: TEOS-10 `z_from_p` of the CTD pressure (a 5-scan running
//!    median removes single spikes) at the ensemble times; ensembles outside
//!    the CTD record or shallower than `min_pressure_dbar` are not part of
//!    the cast. Without a CTD: the integral of the package's vertical
//!    velocity, with the linear drift removed that brings it back to the
//!    surface at the end.
//! 4. Sound speed: with CTD temperature and salinity, each head's velocities
//!    and ranges are scaled by `c_CTD / c_instrument` at the package, with
//!    that head's own `c_instrument` (TEOS-10 sound speed from the in-situ
//!    temperature's potential temperature; reference salinity stands for
//!    absolute salinity: errors in `c` below 0.05 m/s).
//! 5. Uplooker ensembles are matched, on the CTD clock, to the nearest
//!    downlooker ensemble within half the downlooker's median ensemble
//!    interval. The uplooker is put on the downlooker's compass, ping by
//!    ping (`up_compass_from_down`: its velocities rotated by the
//!    downlooker's heading at its ping time plus the heads' mean heading
//!    difference, minus its own heading). The compass offset between the
//!    heads that remains is estimated after
//!    both heads' heading changes (step 7): the uplooker's bins against the
//!    ocean and package velocity of a downlooker-only inversion (at the
//!    uplooker's ping time), and removed from the uplooker's velocities
//!    (its heading stays the compass reading whose error they carry).
//! 6. Navigation (a navigation file, else the CTD's per-scan positions)
//!    gives the ship displacement over the cast and the position; without
//!    it, or with a gap at the start or end of the cast, the profile is
//!    referenced by bottom track alone (logged), and the position comes from
//!    the CTD header.
//! 7. Heading change per head and ensemble: the compass correction of the
//!    measured attitude plus the declination (IGRF-14 at the cast's
//!    position and time, or configured); then editing, the inversion, the
//!    shear method and the bottom-track profile.

use ladcp_compass::{Attitude, HeadingCorrection, geomagnetic_field, wrap_180};
use ladcp_rdi::{BeamGeometry, CoordinateSystem, Rotation};
use ladcp_units::UtcTime;
use serde::{Deserialize, Serialize};

use crate::Profiles;
use crate::cast::{
    Bin, BottomTrack, Cast, Deltas, Ensemble, HeadEnsemble, HeadSetup, Looking, ReferenceVelocity,
    ShipDisplacement, median, rotate,
};
use crate::edit::{EditConfig, Mask, edit};
use crate::events::{CastWarning, LogEvent};
use crate::invert::{InversionConfig, InversionError, Profile};
use crate::lag::{ClockOffset, LagConfig, LagError, estimate_clock_offset};
use ladcp_io::ctd::CtdSeries;
use ladcp_io::nav::NavSeries;

/// Cast-assembly parameters (the `[processing]` section of `cruise.toml`).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct ProcessingConfig {
    /// LADCP clock minus CTD clock, seconds, to use instead of estimating
    /// it. Default: estimate.
    pub clock_offset_s: Option<f64>,
    /// Declination, degrees east, to use instead of IGRF-14. Default: IGRF.
    pub declination_deg: Option<f64>,
    /// Remove the heading bias an instrument was set to add to its
    /// headings (RDI's `EB` command, the fixed leader's heading bias), so
    /// that headings are the compass's own (magnetic) readings and the
    /// declination is applied once, here (docs/conventions.md, "Headings").
    /// Default true. False keeps the stored headings as they are, for an
    /// `EB` that corrected something other than the declination (and then
    /// set `declination_deg` accordingly).
    pub remove_heading_bias: bool,
    /// Smallest beam correlation accepted before the beam-to-earth
    /// transform, counts. Default 64.
    pub beam_min_correlation: u8,
    /// Smallest beam percent good accepted before the transform. Default 1
    /// (single-ping LADCP ensembles store 0 or 100).
    pub beam_min_percent_good: u8,
    /// Shallowest CTD pressure counted as part of the cast, dbar. Default 3.
    pub min_pressure_dbar: f64,
    /// Estimate and remove the compass offset between up- and downlooker.
    /// Default true.
    pub up_down_offset: bool,
    /// Remove the estimated up/down offset only where it is at least this
    /// many of its standard errors from zero ([`UpDownOffset`]); 0 removes
    /// every estimate. Default 3: removing an offset that is not there
    /// costs as much as keeping one of the same size that is
    /// (docs/heading.md, "Two heads, one compass").
    pub up_down_offset_min_sigmas: f64,
    /// Put the uplooker on the downlooker's compass, ping by ping: rotate
    /// its velocities by the downlooker's heading (interpolated to the
    /// uplooker's ping time) plus the heads' mean heading difference (their
    /// mounting), minus its own heading. The two compasses' deviations
    /// differ and depend on heading (each sees the package's field from its
    /// own mounting), so one constant offset between them leaves opposite
    /// rotations where the package holds different headings, and a heading
    /// correction of each head's own reading is not one function of the
    /// package's heading. Default true: the heads are then one rigid
    /// instrument with one compass, whose correction the heading fit
    /// estimates (docs/validation.md, "Real-cast offset"). False keeps each
    /// head on its own compass. Heads mounted alike (mean heading
    /// difference within [`MOUNTED_ALIKE_DEG`]) stay on their own
    /// compasses either way: their compasses err alike at a heading.
    pub up_compass_from_down: bool,
    /// Set by a heading fit for its uncorrected first pass (not a
    /// configuration key): heads mounted alike get no up/down compass
    /// offset, which estimated before the correction carries the heading
    /// error (docs/heading.md, "Two heads, one compass").
    #[serde(skip)]
    pub first_pass_of_fit: bool,
    /// Longest navigation gap interpolated across at the start and end of
    /// the cast, seconds. Default 600.
    pub nav_max_gap_s: f64,
    /// Correct velocities and ranges with the CTD's sound speed. Default
    /// true.
    pub sound_speed_correction: bool,
}

impl Default for ProcessingConfig {
    fn default() -> Self {
        ProcessingConfig {
            clock_offset_s: None,
            declination_deg: None,
            remove_heading_bias: true,
            beam_min_correlation: 64,
            beam_min_percent_good: 1,
            min_pressure_dbar: 3.0,
            up_down_offset: true,
            up_down_offset_min_sigmas: 3.0,
            up_compass_from_down: true,
            first_pass_of_fit: false,
            nav_max_gap_s: 600.0,
            sound_speed_correction: true,
        }
    }
}

/// Everything [`process_cast`] is configured by.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Config {
    /// Cast assembly.
    pub processing: ProcessingConfig,
    /// Editing.
    pub editing: EditConfig,
    /// Inversion.
    pub inversion: InversionConfig,
    /// Clock-offset estimation.
    pub lag: LagConfig,
    /// Leave out the barotropic velocity of each reference alone (two more
    /// inversions of a cast with navigation and bottom track): the result's
    /// and the log's [`BarotropicReferences`] then hold the final
    /// profile's only. For a pass whose results only feed a heading fit
    /// (the driver's first pass of `heading`). Default false.
    pub skip_barotropic_references: bool,
}

/// The data of one cast.
#[derive(Clone, Copy)]
pub struct CastInputs<'a> {
    /// The downlooker's ensembles, in file order.
    pub down: &'a [ladcp_rdi::Ensemble],
    /// The uplooker's ensembles, if any.
    pub up: Option<&'a [ladcp_rdi::Ensemble]>,
    /// The CTD time series, if any.
    pub ctd: Option<&'a CtdSeries>,
    /// Ship navigation, if any (else the CTD's per-scan positions are used
    /// when it has them).
    pub nav: Option<&'a NavSeries>,
    /// The compass correction applied to both heads.
    pub correction: &'a dyn HeadingCorrection,
    /// Optional reference velocities (SADCP) as constraints.
    pub reference: &'a [ReferenceVelocity],
}

/// Why a cast was not processed.
#[derive(Debug, thiserror::Error)]
pub enum CastError {
    /// A head has no usable ensemble.
    #[error("{head:?}looker: no ensemble with a valid time and velocities")]
    NoEnsembles {
        /// The head.
        head: Looking,
    },
    /// A PD0 file's orientation is not the head's.
    #[error(
        "{head:?}looker file: {n_wrong} of {n} ensembles face the other way (a file from a different instrument?)"
    )]
    Orientation {
        /// The head.
        head: Looking,
        /// Ensembles facing the wrong way.
        n_wrong: usize,
        /// Ensembles.
        n: usize,
    },
    /// A PD0 file mixes instruments.
    #[error(
        "{head:?}looker file: ensemble {ensemble} has serial number {found}, the file started with {first}"
    )]
    MixedInstruments {
        /// The head.
        head: Looking,
        /// Index of the first ensemble from another instrument.
        ensemble: usize,
        /// The first serial number.
        first: u32,
        /// The other.
        found: u32,
    },
    /// The beam angle is unknown.
    #[error("{head:?}looker: beam angle unknown in the fixed leader")]
    BeamAngle {
        /// The head.
        head: Looking,
    },
    /// The clock offset could not be determined.
    #[error("clock offset: {0}")]
    Lag(#[from] LagError),
    /// No ensemble falls inside the CTD record.
    #[error(
        "no LADCP ensemble overlaps the CTD record deeper than {min_pressure_dbar} dbar (clock offset {offset_s} s)"
    )]
    NoCtdOverlap {
        /// The offset used.
        offset_s: f64,
        /// The pressure limit.
        min_pressure_dbar: f64,
    },
    /// No position for the declination and depth.
    #[error(
        "no position: neither navigation, CTD positions nor a CTD header position, and no configured declination"
    )]
    NoPosition,
    /// IGRF failed (position or date out of range).
    #[error("declination: {0}")]
    Declination(#[source] ladcp_compass::CompassError),
    /// The profile computation failed.
    #[error("profile: {0}")]
    Profile(#[from] InversionError),
}

/// The summary row of a cast (interchange `summary.csv`).
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// First ensemble of the cast (CTD clock).
    pub start_time: UtcTime,
    /// Last ensemble of the cast.
    pub end_time: UtcTime,
    /// Latitude, degrees north.
    pub lat_deg: f64,
    /// Longitude, degrees east.
    pub lon_deg: f64,
    /// Maximum package depth, metres.
    pub max_depth_m: f64,
    /// Sea-floor depth seen by bottom track, metres.
    pub bottom_depth_m: Option<f64>,
    /// Ensembles in the cast.
    pub n_ensembles: usize,
    /// LADCP clock minus CTD clock, seconds.
    pub clock_offset_s: f64,
    /// Declination applied, degrees east.
    pub declination_deg: f64,
}

/// The depth-mean (barotropic) velocity of the combined profile, east and
/// north in m/s, referenced each way the cast allows, with the same editing
/// and heading changes: an offset of one reference against the other shows
/// as a difference here.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BarotropicReferences {
    /// The final profile's (every constraint the cast has).
    pub final_m_s: (f64, f64),
    /// Referenced by navigation alone (bottom track left out); `None`
    /// without navigation.
    pub navigation_only_m_s: Option<(f64, f64)>,
    /// Referenced by bottom track alone (navigation left out); `None`
    /// without bottom track.
    pub bottom_track_only_m_s: Option<(f64, f64)>,
}

impl BarotropicReferences {
    /// The depth mean of `combined` only, no reference left out.
    fn final_only(combined: &Profile) -> Self {
        BarotropicReferences {
            final_m_s: depth_mean(combined),
            navigation_only_m_s: None,
            bottom_track_only_m_s: None,
        }
    }

    /// Re-invert the cast without each reference in turn.
    fn new(
        cast: &Cast,
        mask: &Mask,
        deltas: &Deltas,
        cfg: &InversionConfig,
        combined: &Profile,
    ) -> Self {
        let mean = depth_mean;
        let final_m_s = mean(combined);
        let has_nav = cast.ship_displacement.is_some();
        let has_bt = mask.bottom_track.iter().any(|&b| b);
        let navigation_only_m_s = match (has_nav, has_bt) {
            (true, false) => Some(final_m_s),
            (true, true) => {
                let mut m = mask.clone();
                m.bottom_track.iter_mut().for_each(|b| *b = false);
                crate::invert(cast, &m, deltas, cfg)
                    .ok()
                    .map(|s| mean(&s.combined))
            }
            _ => None,
        };
        let bottom_track_only_m_s = match (has_nav, has_bt) {
            (false, true) => Some(final_m_s),
            (true, true) => {
                let no_nav = Cast {
                    ship_displacement: None,
                    ..cast.clone()
                };
                crate::invert(&no_nav, mask, deltas, cfg)
                    .ok()
                    .map(|s| mean(&s.combined))
            }
            _ => None,
        };
        BarotropicReferences {
            final_m_s,
            navigation_only_m_s,
            bottom_track_only_m_s,
        }
    }
}

/// The mean of a profile's u and v over its cells, m/s.
fn depth_mean(p: &Profile) -> (f64, f64) {
    let n = p.u_m_s.len().max(1) as f64;
    (
        p.u_m_s.iter().sum::<f64>() / n,
        p.v_m_s.iter().sum::<f64>() / n,
    )
}

/// Everything the processing of one cast produced.
#[derive(Debug, Clone, PartialEq)]
pub struct CastResult {
    /// The summary row.
    pub summary: Summary,
    /// The assembled cast (for [`crate::heading_response`]).
    pub cast: Cast,
    /// The heading changes applied.
    pub deltas: Deltas,
    /// The profiles and the editing outcome.
    pub profiles: Profiles,
    /// Ocean velocity from the bottom-tracking ensembles alone (`u_bin -
    /// u_bt`, cell means), when there was bottom track.
    pub bottom_track_profile: Option<Profile>,
    /// The clock offset and how it was found.
    pub clock: ClockOffset,
    /// The up/down compass offset estimated for the uplooker (`None`: not
    /// estimated), and whether it was removed.
    pub up_down_offset: Option<UpDownOffset>,
    /// The barotropic velocity from each reference separately.
    pub barotropic: BarotropicReferences,
    /// True time of each ensemble's uplooker ping, seconds (NaN without
    /// one): what the up/down offset of [`crate::reprocess_cast`] needs.
    pub up_time_s: Vec<f64>,
    /// The steps taken and their diagnostics, in order (rendered one line
    /// each by their `Display`).
    pub log: Vec<LogEvent>,
}

impl CastResult {
    /// The final absolute profile (interchange `profiles/<cast>.csv`): the
    /// combined inversion.
    pub fn final_profile(&self) -> &Profile {
        &self.profiles.inversion.combined
    }

    /// The heads' mean heading difference (uplooker minus downlooker,
    /// degrees: their mounting) and whether the uplooker was put on the
    /// downlooker's compass (heads mounted apart), as step 5 logged them;
    /// `None` where it did not look (no uplooker, too few pings, or
    /// `up_compass_from_down = false`).
    pub fn mounting(&self) -> Option<(f64, bool)> {
        self.log.iter().find_map(|e| match e {
            LogEvent::UpOnDownCompass {
                mean_deg, applied, ..
            } => Some((*mean_deg, *applied)),
            _ => None,
        })
    }

    /// The up/down compass offset removed from the uplooker's velocities,
    /// degrees clockwise (`None`: none removed).
    pub fn up_down_offset_deg(&self) -> Option<f64> {
        self.up_down_offset.and_then(|o| o.removed_deg())
    }
}

/// The compass offset between the heads (step 5), estimated as the
/// rotation of the uplooker's velocities onto what the downlooker alone
/// predicts for them (step 5 of [`process_cast`]), with its standard error.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct UpDownOffset {
    /// The estimate, degrees clockwise.
    pub offset_deg: f64,
    /// Its standard error, degrees: a jackknife over
    /// [`UpDownOffset::BLOCKS`] layers of the package's depth, so that what
    /// the downlooker-only profile gets wrong at a depth (shared by the
    /// down- and up-cast passing it, and by many pings) enters it, not
    /// only the pings' noise.
    pub sigma_deg: f64,
    /// Whether it was removed: it is at least `up_down_offset_min_sigmas`
    /// standard errors from zero.
    pub removed: bool,
}

impl UpDownOffset {
    /// Layers of the package's depth the jackknife leaves out one at a time.
    pub const BLOCKS: usize = 20;

    /// The offset removed, degrees (`None`: kept, within its noise).
    pub fn removed_deg(&self) -> Option<f64> {
        self.removed.then_some(self.offset_deg)
    }
}

/// One head's ensembles converted, on the LADCP clock.
struct HeadSeries {
    time_s: Vec<f64>,
    sound_speed_m_s: Vec<f64>,
    heads: Vec<HeadEnsemble>,
    /// Package vertical velocity (up) of each ensemble, m/s ([`package_w`]).
    package_w_m_s: Vec<f64>,
    setup: HeadSetup,
    /// The instrument's heading bias (`EB`) removed from the stored
    /// headings, degrees, when it was not zero (the first ensemble's).
    heading_bias_deg: Option<f64>,
}

impl HeadSeries {
    /// The log events of this head's conversion.
    fn events(&self, looking: Looking) -> impl Iterator<Item = LogEvent> {
        let head = LogEvent::Head {
            looking,
            n_ensembles: self.heads.len(),
            beam_angle_deg: self.setup.beam_angle_deg,
            cell_m: self.setup.cell_m,
            ensemble_interval_s: self.setup.ping_interval_s,
        };
        let bias = self
            .heading_bias_deg
            .map(|bias_deg| LogEvent::HeadingBiasRemoved { looking, bias_deg });
        std::iter::once(head).chain(bias)
    }
}

fn check_instrument(ens: &[ladcp_rdi::Ensemble], head: Looking) -> Result<(), CastError> {
    let n = ens.len();
    let n_wrong = ens
        .iter()
        .filter(|e| e.fixed.is_up_looking() != (head == Looking::Up))
        .count();
    if 2 * n_wrong > n {
        return Err(CastError::Orientation { head, n_wrong, n });
    }
    let first = ens.iter().find_map(|e| e.fixed.serial_number);
    if let Some(first) = first {
        for (i, e) in ens.iter().enumerate() {
            if let Some(s) = e.fixed.serial_number
                && s != first
            {
                return Err(CastError::MixedInstruments {
                    head,
                    ensemble: i,
                    first,
                    found: s,
                });
            }
        }
    }
    Ok(())
}

fn convert_head(
    ens: &[ladcp_rdi::Ensemble],
    head: Looking,
    cfg: &ProcessingConfig,
) -> Result<HeadSeries, CastError> {
    check_instrument(ens, head)?;
    let mut time_s = Vec::with_capacity(ens.len());
    let mut sound = Vec::with_capacity(ens.len());
    let mut heads = Vec::with_capacity(ens.len());
    let mut setup = None;
    let mut heading_bias_deg = None;
    for e in ens {
        let (Some(t), Some(vel)) = (e.unix_seconds(), e.velocity.as_ref()) else {
            continue;
        };
        if time_s.last().is_some_and(|&l: &f64| t <= l) {
            continue; // clock jump backwards: keep the series increasing
        }
        let geom =
            BeamGeometry::from_fixed_leader(&e.fixed).ok_or(CastError::BeamAngle { head })?;
        // The heading bias the instrument added: beam velocities are
        // turned to earth with the compass's own heading, and earth
        // velocities, which the instrument turned with the biased one, are
        // turned back by the bias.
        let bias_deg = if cfg.remove_heading_bias {
            f64::from(e.fixed.heading_bias_cdeg) / 100.0
        } else {
            0.0
        };
        if bias_deg != 0.0 && heading_bias_deg.is_none() {
            heading_bias_deg = Some(bias_deg);
        }
        let (cos_b, sin_b) = (
            (-bias_deg).to_radians().cos(),
            (-bias_deg).to_radians().sin(),
        );
        let att = ladcp_rdi::Attitude {
            heading_deg: (e.heading_deg() - bias_deg).rem_euclid(360.0),
            pitch_deg: e.pitch_deg(),
            roll_deg: e.roll_deg(),
            up: head == Looking::Up,
        };
        let rot = Rotation::from_attitude(&att);
        let coord = e.fixed.coordinate_system();
        let nb = usize::from(e.fixed.n_beams).min(4);
        let h = HeadEnsemble {
            heading_deg: att.heading_deg,
            pitch_deg: att.pitch_deg,
            roll_deg: att.roll_deg,
            bins: Vec::new(),
            bottom_track: None,
        };
        let cos_tilt = h.tilt_deg().to_radians().cos();
        let mut h = h;
        let cell = e.fixed.cell_size_m();
        let bin1 = e.fixed.bin1_distance_m();
        for j in 0..vel.n_cells {
            let corr = |b: usize| {
                e.correlation
                    .as_ref()
                    .and_then(|c| c.get(j, b))
                    .unwrap_or(0)
            };
            let pg = |b: usize| {
                e.percent_good
                    .as_ref()
                    .and_then(|c| c.get(j, b))
                    .unwrap_or(100)
            };
            let range = (bin1 + j as f64 * cell) * cos_tilt;
            let mut bin = Bin {
                range_m: range,
                depth_m: f64::NAN,
                u_m_s: f64::NAN,
                v_m_s: f64::NAN,
                w_m_s: f64::NAN,
                err_m_s: f64::NAN,
                correlation: (0..nb).map(corr).min().unwrap_or(0),
                percent_good: 100,
                echo_counts: mean_echo(e, j, nb),
            };
            match coord {
                CoordinateSystem::Beam if nb == 4 => {
                    let beams: [Option<f64>; 4] = std::array::from_fn(|b| {
                        e.velocity_m_s(j, b).filter(|_| {
                            corr(b) >= cfg.beam_min_correlation
                                && pg(b) >= cfg.beam_min_percent_good
                        })
                    });
                    let used: Vec<usize> = (0..4).filter(|&b| beams[b].is_some()).collect();
                    if let Some(iv) = geom.beam_to_instrument_3(beams) {
                        let [u, v, w] = rot.instrument_to_earth(iv.xyz);
                        bin.u_m_s = u;
                        bin.v_m_s = v;
                        bin.w_m_s = w;
                        bin.err_m_s = iv.error.unwrap_or(f64::NAN);
                        bin.correlation = used.iter().map(|&b| corr(b)).min().unwrap_or(0);
                    } else {
                        bin.percent_good = 0;
                    }
                }
                CoordinateSystem::Earth => {
                    let c = |b| e.velocity_m_s(j, b).unwrap_or(f64::NAN);
                    (bin.u_m_s, bin.v_m_s) = rotate(c(0), c(1), cos_b, sin_b);
                    bin.w_m_s = c(2);
                    bin.err_m_s = c(3);
                    // Earth-coordinate percent good: 3-beam plus 4-beam solutions.
                    bin.percent_good = pg(0).saturating_add(pg(3)).min(100);
                }
                _ => {}
            }
            h.bins.push(bin);
        }
        h.bottom_track = e
            .bottom_track
            .as_ref()
            .and_then(|bt| bottom_track(bt, coord, nb, &geom, &rot, (cos_b, sin_b)));
        if setup.is_none() {
            setup = Some(HeadSetup {
                beam_angle_deg: geom.beam_angle_deg,
                cell_m: cell,
                ping_interval_s: None,
            });
        }
        time_s.push(t);
        sound.push(e.variable.sound_speed_m_s());
        heads.push(h);
    }
    let mut setup = setup.ok_or(CastError::NoEnsembles { head })?;
    let mut dts: Vec<f64> = time_s.windows(2).map(|w| w[1] - w[0]).collect();
    setup.ping_interval_s = median(&mut dts);
    Ok(HeadSeries {
        time_s,
        sound_speed_m_s: sound,
        package_w_m_s: heads.iter().map(package_w).collect(),
        heads,
        setup,
        heading_bias_deg,
    })
}

/// The echo intensity of cell `j`, mean over the first `nb` beams, counts
/// (`None` without an echo block).
fn mean_echo(e: &ladcp_rdi::Ensemble, j: usize, nb: usize) -> Option<f64> {
    let echo = e.echo.as_ref()?;
    let counts: Vec<f64> = (0..nb)
        .filter_map(|b| echo.get(j, b))
        .map(f64::from)
        .collect();
    (!counts.is_empty()).then(|| counts.iter().sum::<f64>() / counts.len() as f64)
}

/// A ping's bottom track in earth coordinates with the measured attitude
/// (`rot`), an earth-coordinate file's turned back by the instrument's
/// heading bias (`(cos, sin)` of minus the bias), and its mean vertical
/// range over the beams that detected the bottom (at least three).
fn bottom_track(
    bt: &ladcp_rdi::BottomTrack,
    coord: CoordinateSystem,
    nb: usize,
    geom: &BeamGeometry,
    rot: &Rotation,
    (cos_b, sin_b): (f64, f64),
) -> Option<BottomTrack> {
    let ranges = bt.range_m();
    let vels = bt.velocity_m_s();
    let good: Vec<f64> = ranges
        .iter()
        .flatten()
        .copied()
        .filter(|r| *r > 0.0)
        .collect();
    if good.len() < 3 {
        return None;
    }
    let range = good.iter().sum::<f64>() / good.len() as f64;
    let [u, v, w] = match coord {
        CoordinateSystem::Beam if nb == 4 => geom
            .beam_to_instrument_3(vels)
            .map(|iv| rot.instrument_to_earth(iv.xyz))?,
        CoordinateSystem::Earth => match vels {
            [Some(u), Some(v), Some(w), _] => {
                let (u, v) = rotate(u, v, cos_b, sin_b);
                [u, v, w]
            }
            _ => return None,
        },
        _ => return None,
    };
    range.is_finite().then_some(BottomTrack {
        u_m_s: u,
        v_m_s: v,
        w_m_s: w,
        range_m: range,
    })
}

/// Package vertical velocity (up) of each ensemble: minus the mean `w` of
/// its bins 2 to 6 with finite values.
fn package_w(h: &HeadEnsemble) -> f64 {
    let ws: Vec<f64> = h
        .bins
        .iter()
        .skip(1)
        .take(5)
        .map(|b| b.w_m_s)
        .filter(|w| w.is_finite())
        .collect();
    if ws.is_empty() {
        f64::NAN
    } else {
        -ws.iter().sum::<f64>() / ws.len() as f64
    }
}

fn running_median5(y: &[f64]) -> Vec<f64> {
    (0..y.len())
        .map(|i| {
            let lo = i.saturating_sub(2);
            let hi = (i + 3).min(y.len());
            let mut w = y[lo..hi].to_vec();
            median(&mut w).unwrap_or(y[i])
        })
        .collect()
}

/// Process one cast from its decoded files: the seven steps of the module
/// documentation, each a function below.
pub fn process_cast(inputs: &CastInputs, cfg: &Config) -> Result<CastResult, CastError> {
    let pc = &cfg.processing;
    let mut log = Vec::new();
    let heads = convert_heads(inputs, pc, &mut log)?; // 1
    let clocks = clock_offsets(&heads, inputs.ctd, cfg, &mut log)?; // 2
    let ctd_nav = ctd_navigation(inputs, &mut log);
    let nav = inputs.nav.or(ctd_nav.as_ref());
    let depth = package_depth(
        &heads.down,
        clocks.down.offset_s,
        inputs.ctd,
        nav,
        pc,
        &mut log,
    )?; // 3
    let sound = sound_speed_at_package(&depth, inputs.ctd, pc); // 4
    let matched = match_uplooker(&heads, &depth, &sound, clocks.up_offset_s); // 5
    let span = matched.span().ok_or(CastError::NoCtdOverlap {
        offset_s: clocks.down.offset_s,
        min_pressure_dbar: pc.min_pressure_dbar,
    })?;
    log.push(LogEvent::Span {
        start: span.0,
        end: span.1,
        n_ensembles: matched.ensembles.len(),
        n_with_up: matched.ensembles.iter().filter(|e| e.up.is_some()).count(),
    });
    let navigation = navigate(nav, inputs.ctd, span, pc, &mut log); // 6
    let declination_deg = declination(pc, &navigation)?; // 7
    log.push(LogEvent::Declination { declination_deg });
    let mut cast = Cast {
        down_setup: heads.down.setup.clone(),
        up_setup: heads.up.as_ref().map(|u| u.setup.clone()),
        ensembles: matched.ensembles,
        ship_displacement: navigation.ship_displacement,
        reference: inputs.reference.to_vec(),
    };
    let headings = HeadingChanges {
        correction: inputs.correction,
        declination_deg,
    };
    let up_down_offset = align_uplooker(&mut cast, &matched.up_time_s, &headings, cfg, &mut log);
    let deltas = headings.of(&cast);
    let computed = compute_profiles(&cast, &deltas, None, cfg, &mut log)?;
    let summary = Summary {
        start_time: span.0,
        end_time: span.1,
        lat_deg: navigation.position.map_or(f64::NAN, |p| p.0),
        lon_deg: navigation.position.map_or(f64::NAN, |p| p.1),
        max_depth_m: cast.max_depth_m(),
        bottom_depth_m: cast.bottom_depth_m(),
        n_ensembles: cast.ensembles.len(),
        clock_offset_s: clocks.down.offset_s,
        declination_deg,
    };
    Ok(CastResult {
        summary,
        cast,
        deltas,
        profiles: computed.profiles,
        bottom_track_profile: computed.bottom_track_profile,
        clock: clocks.down,
        up_down_offset,
        barotropic: computed.barotropic,
        up_time_s: matched.up_time_s,
        log,
    })
}

/// Step 1: both heads' ensembles converted.
struct Heads {
    down: HeadSeries,
    up: Option<HeadSeries>,
}

fn convert_heads(
    inputs: &CastInputs,
    pc: &ProcessingConfig,
    log: &mut Vec<LogEvent>,
) -> Result<Heads, CastError> {
    let down = convert_head(inputs.down, Looking::Down, pc)?;
    log.extend(down.events(Looking::Down));
    let up = match inputs.up {
        Some(u) => {
            let h = convert_head(u, Looking::Up, pc)?;
            log.extend(h.events(Looking::Up));
            Some(h)
        }
        None => None,
    };
    Ok(Heads { down, up })
}

/// Step 2: each head's clock offset, LADCP minus CTD.
struct Clocks {
    /// The downlooker's, and how it was found.
    down: ClockOffset,
    /// The uplooker's, seconds (the downlooker's when not estimated).
    up_offset_s: f64,
}

fn clock_offsets(
    heads: &Heads,
    ctd: Option<&CtdSeries>,
    cfg: &Config,
    log: &mut Vec<LogEvent>,
) -> Result<Clocks, CastError> {
    let down = &heads.down;
    let down_clock = match (cfg.processing.clock_offset_s, ctd) {
        (Some(o), _) => {
            log.push(LogEvent::ClockConfigured { offset_s: o });
            ClockOffset::configured(o)
        }
        (None, Some(ctd)) => {
            let ct: Vec<f64> = ctd.time.iter().map(|t| t.0).collect();
            let c = estimate_clock_offset(
                &down.time_s,
                &down.package_w_m_s,
                &ct,
                &ctd.pressure_dbar,
                &cfg.lag,
            )?;
            if let Some(est) = &c.estimate {
                log.push(LogEvent::ClockEstimated {
                    offset_s: c.offset_s,
                    method: est.method,
                    correlation: est.correlation,
                    n_windows_used: est.n_windows_used,
                    spread_s: est.spread_s,
                });
            }
            c
        }
        (None, None) => {
            log.push(LogEvent::NoCtdClock);
            ClockOffset::configured(0.0)
        }
    };
    let offset = down_clock.offset_s;
    // The uplooker's own clock: from its w against the CTD as well (its
    // clock drifts independently); configured or without a CTD, the
    // downlooker's.
    let up_offset_s = match (&heads.up, cfg.processing.clock_offset_s, ctd) {
        (Some(u), None, Some(ctd)) => {
            let ct: Vec<f64> = ctd.time.iter().map(|t| t.0).collect();
            match estimate_clock_offset(
                &u.time_s,
                &u.package_w_m_s,
                &ct,
                &ctd.pressure_dbar,
                &cfg.lag,
            ) {
                Ok(c) => {
                    log.push(LogEvent::UpClockEstimated {
                        offset_s: c.offset_s,
                    });
                    c.offset_s
                }
                Err(e) => {
                    log.push(LogEvent::UpClockNotEstimated { error: e });
                    offset
                }
            }
        }
        _ => offset,
    };
    Ok(Clocks {
        down: down_clock,
        up_offset_s,
    })
}

/// Without a navigation file, the CTD's per-scan positions as navigation
/// (when it has them).
fn ctd_navigation(inputs: &CastInputs, log: &mut Vec<LogEvent>) -> Option<NavSeries> {
    let ctd = inputs.ctd.filter(|_| inputs.nav.is_none())?;
    if ctd.lat_deg.is_none() || ctd.lon_deg.is_none() {
        return None;
    }
    let nav = NavSeries::from_ctd(ctd).ok()?;
    log.push(LogEvent::NavigationFromCtd);
    Some(nav)
}

/// Step 3: the package depth at each downlooker ensemble and the
/// ensembles of the cast.
struct PackageDepth {
    /// Each downlooker ensemble's time on the CTD clock, seconds.
    true_time_s: Vec<f64>,
    /// Package depth at each, metres (NaN outside the CTD record).
    depth_m: Vec<f64>,
    /// The ensembles of the cast, in order.
    in_cast: Vec<usize>,
}

fn package_depth(
    down: &HeadSeries,
    offset_s: f64,
    ctd: Option<&CtdSeries>,
    nav: Option<&NavSeries>,
    pc: &ProcessingConfig,
    log: &mut Vec<LogEvent>,
) -> Result<PackageDepth, CastError> {
    let true_t: Vec<f64> = down.time_s.iter().map(|t| t - offset_s).collect();
    let (depth, keep): (Vec<f64>, Vec<bool>) = match ctd {
        Some(ctd) => {
            let ct: Vec<f64> = ctd.time.iter().map(|t| t.0).collect();
            let p = running_median5(&ctd.pressure_dbar);
            let lat = ctd.header_position.map_or(0.0, |p| p.0);
            true_t
                .iter()
                .map(|&t| match ladcp_units::interp::linear(&ct, &p, t) {
                    Some(pr) => {
                        let lat = nav
                            .and_then(|n| n.interpolate(UtcTime(t)))
                            .map_or(lat, |x| x.0);
                        (
                            -gsw::conversions::z_from_p(pr, lat, 0.0, 0.0),
                            pr >= pc.min_pressure_dbar,
                        )
                    }
                    None => (f64::NAN, false),
                })
                .unzip()
        }
        None => {
            let (z, end) = integrated_depth(&down.package_w_m_s, &true_t);
            log.push(LogEvent::DepthFromW { end_drift_m: end });
            let n = z.len();
            (z, vec![true; n])
        }
    };
    let idx: Vec<usize> = (0..true_t.len()).filter(|&i| keep[i]).collect();
    // The cast: from the first to the last ensemble in the water.
    let (Some(&first), Some(&last)) = (idx.first(), idx.last()) else {
        return Err(CastError::NoCtdOverlap {
            offset_s,
            min_pressure_dbar: pc.min_pressure_dbar,
        });
    };
    let in_cast: Vec<usize> = (first..=last).filter(|&i| depth[i].is_finite()).collect();
    Ok(PackageDepth {
        true_time_s: true_t,
        depth_m: depth,
        in_cast,
    })
}

/// Depth from the integral of the package's vertical velocity `pkg_w`
/// (up, m/s) at times `t` (s), less the linear drift that brings it back to
/// the surface at the end; and that end drift, metres.
fn integrated_depth(pkg_w: &[f64], t: &[f64]) -> (Vec<f64>, f64) {
    let mut z = vec![0.0; t.len()];
    for i in 1..z.len() {
        let w = 0.5 * (pkg_w[i].clamp(-5.0, 5.0) + pkg_w[i - 1].clamp(-5.0, 5.0));
        let w = if w.is_finite() { w } else { 0.0 };
        z[i] = z[i - 1] - w * (t[i] - t[i - 1]);
    }
    let (t0, t1) = (
        t.first().copied().unwrap_or(0.0),
        t.last().copied().unwrap_or(0.0),
    );
    let end = z.last().copied().unwrap_or(0.0);
    for (zi, t) in z.iter_mut().zip(t) {
        *zi -= end * (t - t0) / (t1 - t0).max(1.0);
    }
    (z, end)
}

/// Step 4: the CTD's sound speed at the package for each ensemble of the
/// cast, from which each head's factor `c_CTD / c_instrument` is made with
/// that head's own sound speed (the heads may use different settings).
struct SoundSpeed {
    /// One per [`PackageDepth::in_cast`] ensemble, m/s; NaN without a
    /// correction (factor 1).
    ctd_m_s: Vec<f64>,
}

impl SoundSpeed {
    /// The factor `c_CTD / c_instrument` for the `k`th in-cast ensemble of a
    /// head whose instrument used `instrument_m_s`; 1 where either is
    /// missing or implausible.
    fn factor(&self, k: usize, instrument_m_s: f64) -> f64 {
        let c = self.ctd_m_s[k];
        if c.is_finite() && instrument_m_s > 1000.0 {
            c / instrument_m_s
        } else {
            1.0
        }
    }
}

fn sound_speed_at_package(
    depth: &PackageDepth,
    ctd: Option<&CtdSeries>,
    pc: &ProcessingConfig,
) -> SoundSpeed {
    let ctd_at = |i: usize| -> f64 {
        let Some(ctd) = ctd.filter(|_| pc.sound_speed_correction) else {
            return f64::NAN;
        };
        let (Some(tt), Some(ss)) = (&ctd.temperature_deg_c, &ctd.salinity_psu) else {
            return f64::NAN;
        };
        let k = ctd
            .time
            .partition_point(|x| x.0 < depth.true_time_s[i])
            .min(ctd.time.len().saturating_sub(1));
        let (Some(&t), Some(&sp), Some(&p)) = (tt.get(k), ss.get(k), ctd.pressure_dbar.get(k))
        else {
            return f64::NAN;
        };
        // Reference salinity for absolute salinity: the regional anomaly
        // (< 0.03 g/kg) changes c by < 0.05 m/s.
        let sa = gsw::conversions::sr_from_sp(sp);
        let pt = ladcp_units::seawater::potential_temperature_deg_c(sp, t, p, 0.0);
        gsw::conversions::ct_from_pt(sa, pt)
            .and_then(|ct| gsw::volume::sound_speed(sa, ct, p))
            .ok()
            .filter(|c| c.is_finite())
            .unwrap_or(f64::NAN)
    };
    SoundSpeed {
        ctd_m_s: depth.in_cast.iter().map(|&i| ctd_at(i)).collect(),
    }
}

/// Step 5: the cast's ensembles, each head placed at its depth with the
/// sound-speed factor, the uplooker matched on the true clock.
struct Matched {
    ensembles: Vec<Ensemble>,
    /// True time of each ensemble's uplooker ping (NaN without one).
    up_time_s: Vec<f64>,
}

impl Matched {
    /// The first and last ensemble's times.
    fn span(&self) -> Option<(UtcTime, UtcTime)> {
        Some((self.ensembles.first()?.time, self.ensembles.last()?.time))
    }
}

fn match_uplooker(
    heads: &Heads,
    depth: &PackageDepth,
    sound: &SoundSpeed,
    up_offset_s: f64,
) -> Matched {
    let down = &heads.down;
    let half_dt = 0.5 * down.setup.ping_interval_s.unwrap_or(1.0);
    let n = depth.in_cast.len();
    let mut ensembles = Vec::with_capacity(n);
    let mut up_time: Vec<f64> = Vec::with_capacity(n);
    for (k, &i) in depth.in_cast.iter().enumerate() {
        let z = depth.depth_m[i];
        let t_true = depth.true_time_s[i];
        // On the true clock: the heads' clocks differ by seconds.
        let up_head = heads.up.as_ref().and_then(|u| {
            let t = t_true + up_offset_s;
            let next = u.time_s.partition_point(|&x| x < t);
            let best = [next.wrapping_sub(1), next]
                .into_iter()
                .filter(|&j| j < u.time_s.len())
                .min_by(|&a, &b| (u.time_s[a] - t).abs().total_cmp(&(u.time_s[b] - t).abs()))?;
            ((u.time_s[best] - t).abs() <= half_dt).then(|| {
                up_time.push(u.time_s[best] - up_offset_s);
                let f = sound.factor(k, u.sound_speed_m_s[best]);
                place(u.heads[best].clone(), z, -1.0, f)
            })
        });
        if up_head.is_none() {
            up_time.push(f64::NAN);
        }
        ensembles.push(Ensemble {
            time: UtcTime(t_true),
            depth_m: z,
            down: Some(place(
                down.heads[i].clone(),
                z,
                1.0,
                sound.factor(k, down.sound_speed_m_s[i]),
            )),
            up: up_head,
        });
    }
    Matched {
        ensembles,
        up_time_s: up_time,
    }
}

/// A head's ensemble at package depth `z` (m), its bins `sign` (+1 down)
/// along its ranges, velocities and ranges scaled by the sound-speed
/// factor `f`.
fn place(mut h: HeadEnsemble, z: f64, sign: f64, f: f64) -> HeadEnsemble {
    for b in &mut h.bins {
        b.range_m *= f;
        b.depth_m = z + sign * b.range_m;
        b.u_m_s *= f;
        b.v_m_s *= f;
        b.w_m_s *= f;
        b.err_m_s *= f;
    }
    if let Some(bt) = &mut h.bottom_track {
        bt.u_m_s *= f;
        bt.v_m_s *= f;
        bt.w_m_s *= f;
        bt.range_m *= f;
    }
    h
}

/// Step 6: the ship displacement over the cast and the cast's position.
struct Navigation {
    ship_displacement: Option<ShipDisplacement>,
    /// Latitude and longitude, degrees.
    position: Option<(f64, f64)>,
    /// The middle of the cast.
    t_mid: UtcTime,
}

fn navigate(
    nav: Option<&NavSeries>,
    ctd: Option<&CtdSeries>,
    (t_start, t_end): (UtcTime, UtcTime),
    pc: &ProcessingConfig,
    log: &mut Vec<LogEvent>,
) -> Navigation {
    let mut ship_displacement = None;
    if let Some(n) = nav {
        match n.ship_velocity(t_start, t_end, pc.nav_max_gap_s) {
            Ok(sv) => {
                let dur = t_end - t_start;
                ship_displacement = Some(ShipDisplacement {
                    east_m: sv.u_m_s * dur,
                    north_m: sv.v_m_s * dur,
                });
                log.push(LogEvent::ShipDisplacement {
                    east_m: sv.u_m_s * dur,
                    north_m: sv.v_m_s * dur,
                    n_fixes: sv.n_fixes,
                });
            }
            Err(e) => log.push(LogEvent::NavigationUnusable {
                reason: e.to_string(),
            }),
        }
    }
    let t_mid = UtcTime(0.5 * (t_start.0 + t_end.0));
    let position = nav
        .and_then(|n| n.interpolate_within(t_mid, pc.nav_max_gap_s))
        .or_else(|| ctd.and_then(|c| c.header_position));
    Navigation {
        ship_displacement,
        position,
        t_mid,
    }
}

/// Step 7, first: the declination, degrees east, configured or IGRF-14's
/// at the cast's position and time.
fn declination(pc: &ProcessingConfig, nav: &Navigation) -> Result<f64, CastError> {
    match (pc.declination_deg, nav.position) {
        (Some(d), _) => Ok(d),
        (None, Some((lat, lon))) => Ok(geomagnetic_field(lat, lon, 0.0, nav.t_mid.decimal_year())
            .map_err(CastError::Declination)?
            .declination_deg),
        (None, None) => Err(CastError::NoPosition),
    }
}

/// The heading change of each head and ensemble: the compass correction of
/// its measured attitude plus the declination.
pub(crate) struct HeadingChanges<'a> {
    pub(crate) correction: &'a dyn HeadingCorrection,
    pub(crate) declination_deg: f64,
}

impl HeadingChanges<'_> {
    pub(crate) fn of(&self, cast: &Cast) -> Deltas {
        Deltas::from_fn(cast, self.declination_deg, |h| {
            self.correction.correction_deg(&Attitude {
                heading_deg: h.heading_deg,
                pitch_deg: h.pitch_deg,
                roll_deg: h.roll_deg,
            })
        })
    }
}

/// The second half of step 5, after the heading changes: the uplooker put on
/// the downlooker's compass (if configured), and the compass offset between
/// the heads that remains estimated and removed from the uplooker's
/// velocities where it stands out of its noise. Returns the estimate
/// (`None`: not estimated).
pub(crate) fn align_uplooker(
    cast: &mut Cast,
    up_time_s: &[f64],
    headings: &HeadingChanges,
    cfg: &Config,
    log: &mut Vec<LogEvent>,
) -> Option<UpDownOffset> {
    let pc = &cfg.processing;
    // Up/down compass offset, between the CORRECTED velocities: the raw
    // ones of the two heads differ by the heading-dependent compass error
    // at their own (different) ping times, which is not an offset.
    let mut alike = false;
    if pc.up_compass_from_down
        && let Some(m) = up_compass_from_down(cast, up_time_s)
    {
        alike = !m.applied;
        log.push(LogEvent::UpOnDownCompass {
            mean_deg: m.mean_deg,
            rms_deg: m.rms_deg,
            n_pings: m.n,
            applied: m.applied,
        });
    }
    if !pc.up_down_offset || cast.up_setup.is_none() || (alike && pc.first_pass_of_fit) {
        return None;
    }
    // The offset rotates the uplooker's velocities only: its heading
    // stays the compass reading whose error they carry, so the heading
    // correction is still evaluated at that reading and one estimate is
    // exact (a corrected cast is then the same whatever compass error
    // the correction removes: `tests/it/injection.rs` in `ladcp`).
    let o = offset_under(cast, up_time_s, headings, cfg)?;
    if let Some(d) = o.removed_deg() {
        rotate_uplooker(cast, d);
    }
    log.push(LogEvent::UpDownOffset(o));
    Some(o)
}

/// Rotate the uplooker's velocities of `cast` by `offset_deg` (clockwise).
fn rotate_uplooker(cast: &mut Cast, offset_deg: f64) {
    let (c, s) = (offset_deg.to_radians().cos(), offset_deg.to_radians().sin());
    for h in cast.ensembles.iter_mut().filter_map(|e| e.up.as_mut()) {
        for b in &mut h.bins {
            (b.u_m_s, b.v_m_s) = rotate(b.u_m_s, b.v_m_s, c, s);
        }
    }
}

/// Step 7, last: editing, the inversion, the shear method, the barotropic
/// velocity from each reference and the bottom-track profile.
pub(crate) struct Computed {
    pub(crate) profiles: Profiles,
    pub(crate) barotropic: BarotropicReferences,
    pub(crate) bottom_track_profile: Option<Profile>,
}

/// The profiles of `cast` under `deltas`, its outliers judged under
/// `judge` ([`crate::process_profiles_judged_under`]; `None`: `deltas`).
pub(crate) fn compute_profiles(
    cast: &Cast,
    deltas: &Deltas,
    judge: Option<&Deltas>,
    cfg: &Config,
    log: &mut Vec<LogEvent>,
) -> Result<Computed, CastError> {
    let profiles = crate::process_profiles_judged_under(
        cast,
        &cfg.editing,
        &cfg.inversion,
        deltas,
        judge.unwrap_or(deltas),
    )?;
    let d = &profiles.inversion.diagnostics;
    log.push(LogEvent::Editing(profiles.mask.counts));
    log.push(LogEvent::Inversion(Box::new(d.clone())));
    if d.referencing == crate::Referencing::Relative {
        log.push(LogEvent::Warning(CastWarning::RelativeOnly));
    }
    let barotropic = if cfg.skip_barotropic_references {
        BarotropicReferences::final_only(&profiles.inversion.combined)
    } else {
        BarotropicReferences::new(
            cast,
            &profiles.mask,
            deltas,
            &cfg.inversion,
            &profiles.inversion.combined,
        )
    };
    log.push(LogEvent::Constraints {
        diagnostics: Box::new(d.clone()),
        barotropic,
    });
    let bottom_track_profile = bottom_track_profile(
        cast,
        &profiles.mask,
        deltas,
        profiles.inversion.combined.depth_m.as_slice(),
    );
    Ok(Computed {
        profiles,
        barotropic,
        bottom_track_profile,
    })
}

/// The up/down compass offset of a processed cast's uplooker once the
/// heading correction `correction` is applied: what the corrected
/// processing would estimate, and whether it would remove it, from the
/// uplooker as it was assembled (the rotation `r`'s velocities already
/// carry, [`CastResult::up_down_offset_deg`], taken back out). `None`
/// without an uplooker or with too few bins. The uplooker's pings are
/// taken at their ensembles' times.
///
/// A heading fit needs it for heads mounted apart: their offset estimated
/// before the correction is known carries the heading error, and the fit
/// follows the uplooker's rotation closely (docs/heading.md, "Two heads,
/// one compass"). [`with_up_down_offset`] assembles the cast with it.
pub fn up_down_offset_under(
    r: &CastResult,
    correction: &dyn HeadingCorrection,
    cfg: &Config,
) -> Option<UpDownOffset> {
    r.cast.up_setup.as_ref()?;
    let headings = HeadingChanges {
        correction,
        declination_deg: r.summary.declination_deg,
    };
    // The estimate rotates with the uplooker exactly (the argument of a
    // sum whose uplooker factor turns by the rotation), so the cast's own
    // rotation is added back rather than undone in its velocities.
    let carried = r.up_down_offset_deg().unwrap_or(0.0);
    let o = up_down_offset_estimate(&r.cast, &[], &headings, cfg)?;
    Some(gated(
        UpDownOffset {
            offset_deg: o.offset_deg + carried,
            ..o
        },
        &cfg.processing,
    ))
}

/// The up/down compass offset of `cast`'s uplooker under the heading
/// changes `headings`, over the bins the editing keeps ([`up_down_offset`]),
/// and whether it is removed (`up_down_offset_min_sigmas`).
fn offset_under(
    cast: &Cast,
    up_time_s: &[f64],
    headings: &HeadingChanges,
    cfg: &Config,
) -> Option<UpDownOffset> {
    let o = up_down_offset_estimate(cast, up_time_s, headings, cfg)?;
    Some(gated(o, &cfg.processing))
}

/// [`up_down_offset`] over the bins the editing keeps.
fn up_down_offset_estimate(
    cast: &Cast,
    up_time_s: &[f64],
    headings: &HeadingChanges,
    cfg: &Config,
) -> Option<UpDownOffset> {
    let mask = edit(cast, &cfg.editing);
    up_down_offset(cast, &mask, &headings.of(cast), up_time_s, &cfg.inversion)
}

/// `o`, removed where it is at least `up_down_offset_min_sigmas` standard
/// errors from zero.
fn gated(o: UpDownOffset, pc: &ProcessingConfig) -> UpDownOffset {
    UpDownOffset {
        removed: o.offset_deg.abs() >= pc.up_down_offset_min_sigmas * o.sigma_deg,
        ..o
    }
}

/// `r` with its outliers judged again under the heading correction
/// `correction` (its declination `r`'s) and its profiles made again with
/// that mask under `r`'s own heading changes: the cast a heading fit's
/// second round takes as its evidence. Outliers judged under the measured
/// headings are the bins that disagree with those headings, so the first
/// round's mask pulls the fit towards the measured headings
/// (`docs/heading.md`, "The fit's second round"). `r`'s log is kept as it was.
pub fn judged_under(
    r: &CastResult,
    correction: &dyn HeadingCorrection,
    cfg: &Config,
) -> Result<CastResult, CastError> {
    let judge = HeadingChanges {
        correction,
        declination_deg: r.summary.declination_deg,
    }
    .of(&r.cast);
    let computed = compute_profiles(&r.cast, &r.deltas, Some(&judge), cfg, &mut Vec::new())?;
    Ok(CastResult {
        profiles: computed.profiles,
        barotropic: computed.barotropic,
        bottom_track_profile: computed.bottom_track_profile,
        ..r.clone()
    })
}

/// `r` with its uplooker assembled with the up/down offset `offset`
/// instead of its own (its velocities turned by the difference of the two
/// removed rotations, and `offset` recorded): the cast as processing that
/// found `offset` would have assembled it ([`up_down_offset_under`]).
pub fn with_up_down_offset(r: &CastResult, offset: UpDownOffset) -> CastResult {
    let mut out = r.clone();
    let turn = offset.removed_deg().unwrap_or(0.0) - r.up_down_offset_deg().unwrap_or(0.0);
    if turn != 0.0 {
        rotate_uplooker(&mut out.cast, turn);
    }
    out.up_down_offset = Some(offset);
    out
}

/// What [`up_compass_from_down`] found.
struct CompassDifference {
    /// Circular mean of the uplooker's heading minus the downlooker's at the
    /// same time, degrees: the heads' mounting difference.
    mean_deg: f64,
    /// RMS of the ping-by-ping difference about that mean, degrees.
    rms_deg: f64,
    /// Uplooker pings with a downlooker heading on each side.
    n: usize,
    /// Whether the uplooker was put on the downlooker's compass (false:
    /// the heads are mounted alike and keep their own compasses).
    applied: bool,
}

/// Largest mean heading difference (uplooker minus downlooker, degrees) of
/// heads taken as mounted alike. Two compasses mounted alike see a package
/// field from the same direction and err alike at the same heading; 5
/// degrees mounted apart, two compasses with a 20-degree error differ by
/// `2 x 20 x sin(2.5) = 1.7` degrees at most, about what the up/down offset
/// estimated from uncorrected velocities misses by (docs/validation.md,
/// "Real-cast offset").
pub const MOUNTED_ALIKE_DEG: f64 = 5.0;

/// Put the uplooker on the downlooker's compass (see
/// [`ProcessingConfig::up_compass_from_down`]). Each uplooker ping with
/// downlooker pings on both sides within 5 s gets the downlooker's heading
/// `H_d` linearly interpolated (across north) to its ping time
/// `up_time_s[i]` (true clock; NaN: the ensemble's own time); with `m` the
/// circular mean of `H_u - H_d`, its velocities are rotated by
/// `H_d + m - H_u` (the heading change that makes its earth transform use
/// `H_d + m`) and its heading becomes `H_d`, the compass whose error its
/// velocities now carry, so a compass correction of a heading is applied
/// to the heads alike. Pings without that interpolation keep their own
/// compass. `None` (nothing changed) with fewer than 50 such pings.
fn up_compass_from_down(cast: &mut Cast, up_time_s: &[f64]) -> Option<CompassDifference> {
    let wrap = |x: f64| (x + 180.0).rem_euclid(360.0) - 180.0;
    let ens = &cast.ensembles;
    let down_heading_at = |i: usize| -> Option<f64> {
        let e = ens.get(i)?;
        let h0 = e.down.as_ref()?.heading_deg;
        let t = up_time_s.get(i).copied().filter(|t| t.is_finite());
        let Some(t) = t else { return Some(h0) };
        let j = if t >= e.time.0 {
            i + 1
        } else {
            i.checked_sub(1)?
        };
        let ej = ens.get(j)?;
        let h1 = ej.down.as_ref()?.heading_deg;
        let dt = ej.time.0 - e.time.0;
        if dt == 0.0 || dt.abs() > 5.0 {
            return None;
        }
        Some(h0 + (t - e.time.0) / dt * wrap(h1 - h0))
    };
    let pairs: Vec<Option<(f64, f64)>> = (0..ens.len())
        .map(|i| {
            let hu = ens[i].up.as_ref()?.heading_deg;
            let hd = down_heading_at(i)?;
            Some((hd, wrap(hu - hd)))
        })
        .collect();
    let (mut c, mut s, mut n) = (0.0, 0.0, 0usize);
    for (_, d) in pairs.iter().flatten() {
        c += d.to_radians().cos();
        s += d.to_radians().sin();
        n += 1;
    }
    if n < 50 {
        return None;
    }
    let mean_deg = s.atan2(c).to_degrees();
    let ss: f64 = pairs
        .iter()
        .flatten()
        .map(|(_, d)| wrap(mean_deg - d).powi(2))
        .sum();
    let applied = mean_deg.abs() > MOUNTED_ALIKE_DEG;
    if applied {
        for (e, pair) in cast.ensembles.iter_mut().zip(&pairs) {
            let (Some(h), Some((hd, d))) = (&mut e.up, pair) else {
                continue;
            };
            let r = wrap(mean_deg - d);
            let (cr, sr) = (r.to_radians().cos(), r.to_radians().sin());
            for b in &mut h.bins {
                (b.u_m_s, b.v_m_s) = rotate(b.u_m_s, b.v_m_s, cr, sr);
            }
            h.heading_deg = hd.rem_euclid(360.0);
        }
    }
    Some(CompassDifference {
        mean_deg,
        rms_deg: (ss / n as f64).sqrt(),
        n,
        applied,
    })
}

/// The rotation (clockwise, degrees) that best maps the uplooker's relative
/// velocities, rotated by their heading changes, onto what the downlooker
/// alone predicts for them: the ocean of a downlooker-only inversion at the
/// bin's depth minus that inversion's package velocity, interpolated to the
/// uplooker's ping time `up_time_s[i]` (true clock; NaN: the ensemble's).
/// `-arg(sum z_pred conj z_up)` with `z = u + i v` over the kept up bins,
/// and its jackknife standard error: the sum left without each of
/// [`UpDownOffset::BLOCKS`] equal layers of the package's depth in turn,
/// each holding the down- and the up-cast through it (not yet judged:
/// `removed` is false). Leaving out stretches of time instead split the
/// error of the downlooker-only profile at a depth between the two
/// passes, which the jackknife then took as independent: on simulated
/// casts whose true offset is zero the standard error came out too small
/// on the casts most sensitive to it. Its calibration on simulated
/// casts whose true offset is zero is in `docs/validation.md`, "Session
/// 17".
///
/// Comparing the bins nearest the package instead (above against below)
/// is biased by an ocean whose velocity turns with depth, and comparing at
/// the downlooker's ping time by a package velocity that turns in time.
fn up_down_offset(
    cast: &Cast,
    mask: &Mask,
    deltas: &Deltas,
    up_time_s: &[f64],
    inv_cfg: &InversionConfig,
) -> Option<UpDownOffset> {
    let mut down_only = cast.clone();
    down_only.up_setup = None;
    for e in &mut down_only.ensembles {
        e.up = None;
    }
    let mut dmask = mask.clone();
    for m in &mut dmask.up {
        m.iter_mut().for_each(|k| *k = false);
    }
    let sol = crate::invert(&down_only, &dmask, deltas, inv_cfg).ok()?;
    let pkg = &sol.package;
    let p_at = |i: usize| {
        let a = pkg.ensemble.binary_search(&i).ok()?;
        Some((*pkg.u_m_s.get(a)?, *pkg.v_m_s.get(a)?))
    };
    // z_pred * conj(z_up), summed per layer of the package's depth.
    let mut blocks = [(0.0f64, 0.0f64); UpDownOffset::BLOCKS];
    let mut n = 0usize;
    let max_depth_m = cast
        .ensembles
        .iter()
        .filter(|e| e.up.is_some())
        .map(|e| e.depth_m)
        .fold(0.0f64, f64::max);
    for (i, e) in cast.ensembles.iter().enumerate() {
        let Some(h) = &e.up else { continue };
        let b = (e.depth_m.max(0.0) / max_depth_m * UpDownOffset::BLOCKS as f64) as usize;
        let block = &mut blocks[b.min(UpDownOffset::BLOCKS - 1)];
        let Some((pu, pv)) = p_at(i) else { continue };
        let t = up_time_s.get(i).copied().unwrap_or(f64::NAN);
        let (pu, pv) = if t.is_finite() {
            let j = if t >= e.time.0 {
                i + 1
            } else {
                i.wrapping_sub(1)
            };
            match (p_at(j), cast.ensembles.get(j)) {
                (Some((uj, vj)), Some(ej)) if ej.time.0 != e.time.0 => {
                    let f = (t - e.time.0) / (ej.time.0 - e.time.0);
                    (pu + f * (uj - pu), pv + f * (vj - pv))
                }
                _ => continue,
            }
        } else {
            (pu, pv)
        };
        let r = deltas.get(i, Looking::Up).to_radians();
        let (c, s) = (r.cos(), r.sin());
        for (b, &k) in h.bins.iter().zip(mask.bins(i, Looking::Up)) {
            let Some((xu, xv)) = sol.combined.at(b.depth_m).filter(|_| k) else {
                continue;
            };
            let (uu, vu) = rotate(b.u_m_s, b.v_m_s, c, s);
            let (ud, vd) = (xu - pu, xv - pv);
            block.0 += ud * uu + vd * vu;
            block.1 += vd * uu - ud * vu;
            n += 1;
        }
    }
    let (re, im) = blocks
        .iter()
        .fold((0.0, 0.0), |(a, b), x| (a + x.0, b + x.1));
    if n < 50 || re.hypot(im) == 0.0 {
        return None;
    }
    let offset_deg = -im.atan2(re).to_degrees();
    // Leave one layer out (only layers that hold up bins count).
    let held: Vec<f64> = blocks
        .iter()
        .filter(|x| x.0 != 0.0 || x.1 != 0.0)
        .map(|x| offset_deg + wrap_180(-(im - x.1).atan2(re - x.0).to_degrees() - offset_deg))
        .collect();
    let k = held.len() as f64;
    let mean = held.iter().sum::<f64>() / k;
    let sigma_deg = if held.len() >= 2 {
        ((k - 1.0) / k * held.iter().map(|x| (x - mean).powi(2)).sum::<f64>()).sqrt()
    } else {
        f64::INFINITY
    };
    Some(UpDownOffset {
        offset_deg,
        sigma_deg,
        removed: false,
    })
}

/// Cell means of `u_bin - u_bt` over the bottom-tracking ensembles, on the
/// given cell centres.
fn bottom_track_profile(
    cast: &Cast,
    mask: &Mask,
    deltas: &Deltas,
    cells: &[f64],
) -> Option<Profile> {
    let dz = match cells {
        [a, b, ..] => b - a,
        _ => return None,
    };
    let z0 = cells.first()? - 0.5 * dz;
    let mut acc = vec![(0usize, 0.0, 0.0, 0.0, 0.0); cells.len()];
    for (i, e) in cast.ensembles.iter().enumerate() {
        if !mask.bottom_track.get(i).copied().unwrap_or(false) {
            continue;
        }
        let Some(bt) = e.down.as_ref().and_then(|h| h.bottom_track) else {
            continue;
        };
        let dd = deltas.get(i, Looking::Down).to_radians();
        let (bu, bv) = rotate(bt.u_m_s, bt.v_m_s, dd.cos(), dd.sin());
        for looking in [Looking::Down, Looking::Up] {
            let Some(h) = e.head(looking) else { continue };
            let d = deltas.get(i, looking).to_radians();
            for (b, &k) in h.bins.iter().zip(mask.bins(i, looking)) {
                let c = ((b.depth_m - z0) / dz).floor();
                if !k || c < 0.0 || c as usize >= cells.len() {
                    continue;
                }
                let (u, v) = rotate(b.u_m_s, b.v_m_s, d.cos(), d.sin());
                let a = &mut acc[c as usize];
                a.0 += 1;
                a.1 += u - bu;
                a.2 += v - bv;
                a.3 += (u - bu).powi(2);
                a.4 += (v - bv).powi(2);
            }
        }
    }
    let mut p = Profile::default();
    for (z, a) in cells.iter().zip(&acc) {
        if a.0 < 2 {
            continue;
        }
        let n = a.0 as f64;
        let (mu, mv) = (a.1 / n, a.2 / n);
        p.depth_m.push(*z);
        p.u_m_s.push(mu);
        p.v_m_s.push(mv);
        p.u_err_m_s
            .push((((a.3 - n * mu * mu) / (n - 1.0)).max(0.0) / n).sqrt());
        p.v_err_m_s
            .push((((a.4 - n * mv * mv) / (n - 1.0)).max(0.0) / n).sqrt());
        p.n_samples.push(a.0);
    }
    (!p.depth_m.is_empty()).then_some(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    // A known rotation of the uplooker's velocities (its compass 7 degrees
    // off the downlooker's) is found against the downlooker-only profile,
    // in an ocean whose velocity turns with depth (which biased the old
    // nearest-bins comparison) and a package descending 1 m per ensemble.
    #[test]
    fn up_down_offset_recovers_a_known_rotation() {
        let setup = HeadSetup {
            beam_angle_deg: 20.0,
            cell_m: 8.0,
            ping_interval_s: None,
        };
        let (c, s) = ((-7f64).to_radians().cos(), (-7f64).to_radians().sin());
        let ensembles: Vec<Ensemble> = (0..300)
            .map(|i| {
                let t = i as f64;
                // Package motion dominates the relative velocity.
                let (pu, pv) = (0.3 * (t / 20.0).sin(), 0.25 * (t / 27.0).cos());
                let head = |sign: f64, rot: bool| HeadEnsemble {
                    heading_deg: 0.0,
                    pitch_deg: 0.0,
                    roll_deg: 0.0,
                    bins: (0..6)
                        .map(|j| {
                            let z = 100.0 + t + sign * 8.0 * (j as f64 + 1.0);
                            // 0.15 m/s turning through 90 degrees per 300 m.
                            let a = z / 300.0 * std::f64::consts::FRAC_PI_2;
                            let (u, v) = (0.15 * a.cos() - pu, 0.15 * a.sin() - pv);
                            let (u, v) = if rot { rotate(u, v, c, s) } else { (u, v) };
                            Bin {
                                range_m: 8.0 * (j as f64 + 1.0),
                                depth_m: z,
                                u_m_s: u,
                                v_m_s: v,
                                w_m_s: 0.0,
                                err_m_s: 0.0,
                                correlation: 120,
                                percent_good: 100,
                                echo_counts: None,
                            }
                        })
                        .collect(),
                    bottom_track: None,
                };
                Ensemble {
                    time: UtcTime(t),
                    depth_m: 100.0 + t,
                    down: Some(head(1.0, false)),
                    up: Some(head(-1.0, true)),
                }
            })
            .collect();
        let cast = Cast {
            down_setup: setup.clone(),
            up_setup: Some(setup),
            ensembles,
            ship_displacement: None,
            reference: Vec::new(),
        };
        let mask = edit(&cast, &EditConfig::default());
        let d = up_down_offset(
            &cast,
            &mask,
            &Deltas::uniform(&cast, 0.0),
            &[],
            &InversionConfig::default(),
        )
        .expect("offset");
        // Exact data: the downlooker-only profile is exact up to its
        // smoothness term (negligible on 8 m cells), so the rotation is
        // found to 0.1 degree, every layer of the cast agrees on it, and
        // it is removed.
        assert!((d.offset_deg - 7.0).abs() < 0.1, "{d:?}");
        assert!(d.sigma_deg < 0.1, "{d:?}");
        assert!(gated(d, &ProcessingConfig::default()).removed);
    }

    // The gate: an estimate within `up_down_offset_min_sigmas` of its
    // standard errors from zero is kept, one beyond it removed, and 0
    // removes every estimate.
    #[test]
    fn an_up_down_offset_within_its_noise_is_kept() {
        let pc = ProcessingConfig::default();
        let o = |offset_deg: f64| UpDownOffset {
            offset_deg,
            sigma_deg: 0.4,
            removed: false,
        };
        let edge = pc.up_down_offset_min_sigmas * 0.4;
        assert!(!gated(o(edge - 0.01), &pc).removed);
        assert!(gated(o(-edge - 0.01), &pc).removed);
        assert_eq!(
            gated(o(-edge - 0.01), &pc).removed_deg(),
            Some(-edge - 0.01)
        );
        assert_eq!(gated(o(0.3), &pc).removed_deg(), None);
        let always = ProcessingConfig {
            up_down_offset_min_sigmas: 0.0,
            ..pc
        };
        assert!(gated(o(0.01), &always).removed);
    }

    /// An uplooker mounted `mount_deg` from the downlooker whose compass
    /// deviates from the downlooker's by 3 sin(H) degrees, pinging 0.5 s
    /// after it while the package turns 1.5 degrees per second (two whole
    /// turns), each head seeing (0.3, -0.1) m/s in its own frame; and the
    /// uplooker's ping times.
    fn turning_cast(mount_deg: f64) -> (Cast, Vec<f64>) {
        let (u0, v0) = TURNING_FLOW;
        let hd = |t: f64| (10.0 + 1.5 * t).rem_euclid(360.0);
        let dev = |h: f64| 3.0 * h.to_radians().sin();
        let setup = HeadSetup {
            beam_angle_deg: 20.0,
            cell_m: 8.0,
            ping_interval_s: Some(1.0),
        };
        let head = |heading_deg: f64, rot_deg: f64| {
            let (c, s) = (rot_deg.to_radians().cos(), rot_deg.to_radians().sin());
            let (u, v) = rotate(u0, v0, c, s);
            HeadEnsemble {
                heading_deg,
                pitch_deg: 0.0,
                roll_deg: 0.0,
                bins: vec![Bin {
                    range_m: 8.0,
                    depth_m: 100.0,
                    u_m_s: u,
                    v_m_s: v,
                    w_m_s: 0.0,
                    err_m_s: 0.0,
                    correlation: 120,
                    percent_good: 100,
                    echo_counts: None,
                }],
                bottom_track: None,
            }
        };
        let n = 480;
        let up_time: Vec<f64> = (0..n).map(|i| i as f64 + 0.5).collect();
        let ensembles: Vec<Ensemble> = (0..n)
            .map(|i| {
                let t = i as f64;
                let h_up_ping = hd(t + 0.5);
                Ensemble {
                    time: UtcTime(t),
                    depth_m: 100.0,
                    down: Some(head(hd(t), 0.0)),
                    up: Some(head(h_up_ping + mount_deg + dev(h_up_ping), dev(h_up_ping))),
                }
            })
            .collect();
        let cast = Cast {
            down_setup: setup.clone(),
            up_setup: Some(setup),
            ensembles,
            ship_displacement: None,
            reference: Vec::new(),
        };
        (cast, up_time)
    }

    const TURNING_FLOW: (f64, f64) = (0.3, -0.1);

    // Mounted 40 degrees apart: on the downlooker's compass the uplooker's
    // velocities are the downlooker's frame's to rounding, up to the
    // constant mean of the deviation (left for the constant offset), and
    // its heading is the downlooker's at its ping.
    #[test]
    fn uplooker_on_the_downlooker_compass_removes_a_heading_dependent_deviation() {
        let (u0, v0) = TURNING_FLOW;
        let hd = |t: f64| (10.0 + 1.5 * t).rem_euclid(360.0);
        let (mut cast, up_time) = turning_cast(40.0);
        let n = cast.ensembles.len();
        let m = up_compass_from_down(&mut cast, &up_time).expect("pairs");
        assert!(m.applied);
        // Two whole turns: the deviation averages out of the mean
        // difference to its value at the ends, a small fraction of a degree.
        let rest = m.mean_deg - 40.0;
        assert!(rest.abs() < 0.3, "{}", m.mean_deg);
        assert!((m.rms_deg - 3.0 / 2f64.sqrt()).abs() < 0.2, "{}", m.rms_deg);
        let (c, s) = (rest.to_radians().cos(), rest.to_radians().sin());
        let (eu, ev) = rotate(u0, v0, c, s);
        // The last ensemble has no downlooker ping after its uplooker ping
        // and keeps the uplooker's compass.
        for (i, e) in cast.ensembles.iter().enumerate().take(n - 1) {
            let h = e.up.as_ref().expect("up");
            let b = h.bins[0];
            assert!(
                (b.u_m_s - eu).abs() < 1e-9 && (b.v_m_s - ev).abs() < 1e-9,
                "{i}"
            );
            let dh = (h.heading_deg - hd(i as f64 + 0.5) + 180.0).rem_euclid(360.0) - 180.0;
            assert!(dh.abs() < 1e-9, "{i}: {}", h.heading_deg);
        }
    }

    // Mounted 2 degrees apart (within MOUNTED_ALIKE_DEG): the heads keep
    // their own compasses, the uplooker's ensembles untouched, and the
    // mounting is still reported.
    #[test]
    fn heads_mounted_alike_keep_their_own_compasses() {
        let (mut cast, up_time) = turning_cast(2.0);
        let before = cast.clone();
        let m = up_compass_from_down(&mut cast, &up_time).expect("pairs");
        assert!(!m.applied);
        assert!((m.mean_deg - 2.0).abs() < 0.3, "{}", m.mean_deg);
        assert!((m.rms_deg - 3.0 / 2f64.sqrt()).abs() < 0.2, "{}", m.rms_deg);
        assert_eq!(cast, before);
    }

    // The configuration sections parse from TOML with every key defaulted
    // and unknown keys rejected, naming the key.
    #[test]
    fn config_sections_default_and_reject_unknown_keys() {
        let p: ProcessingConfig = toml::from_str("clock_offset_s = 2.5").expect("parses");
        assert_eq!(p.clock_offset_s, Some(2.5));
        assert_eq!(
            p.beam_min_correlation,
            ProcessingConfig::default().beam_min_correlation
        );
        let e: EditConfig = toml::from_str("outlier_sigmas = []").expect("parses");
        assert!(e.outlier_sigmas.is_empty() && e.first_bins == 1);
        let i: InversionConfig = toml::from_str("").expect("parses");
        assert_eq!(i, InversionConfig::default());
        let err = toml::from_str::<EditConfig>("max_tilt = 20.0")
            .expect_err("unknown key")
            .to_string();
        assert!(err.contains("max_tilt"), "{err}");
    }
}
