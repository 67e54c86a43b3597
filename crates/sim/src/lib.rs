//! Synthetic LADCP cruises with known truth, written in the real formats.
//!
//! Real LADCP casts with a known compass error do not exist, so this crate
//! is a forward model: an ocean, a ship, a package on a wire and a compass
//! disturbed by a field fixed to the package, measured through the real
//! Workhorse beam geometry (`ladcp-rdi`) and written exactly as the
//! instruments and tools write them: PD0, SBE `.cnv` or CSV CTD files, GPS
//! CSV and NMEA, CODAS NetCDF-3 and CSV shipboard ADCP, a `cruise.toml`,
//! and beside it the truth (`truth/truth.toml`, `truth/profiles/<cast>.csv`)
//! in the layout `shared/spec/interchange.md` fixes.
//!
//! # Units and conventions
//!
//! Velocities m/s (u east, v north, w up), depths metres positive down,
//! headings degrees clockwise from north, times [`UtcTime`]; see
//! `docs/conventions.md`. The PD0 heading is magnetic, as a compass reads
//! it: measured = compass model (`ladcp-compass`) of the true magnetic
//! heading = true heading - declination (IGRF-14). The truth's `a_deg`,
//! `b_deg` are the first harmonic of the true correction
//! `H_true - H_meas` as a function of the measured heading.
//!
//! # Brief overview
//!
//! - [`Scenario`] names a cruise (`example`, `north-atlantic`, `big`, and
//!   issue 16's `field-change`, `high-latitude`, `heading-patterns`,
//!   `uplooker`);
//!   [`Cruise::build`] draws all its parameters from a seed with ChaCha8, so
//!   the same seed gives the same bytes.
//! - [`Cruise::simulate_cast`] runs one cast: the decoded-form ensembles of
//!   each instrument and the truth of every ping ([`PingTruth`]).
//! - [`Cruise::write_files`] produces every file of the cruise, in a fixed
//!   order, into a sink (the caller writes them to disk or compares them).
//! - The physics (closed-form ship, package, winch, heave and attitude
//!   motion) is in [`model`]'s types; `docs/sim.md` gives each parameter, its
//!   default and its source.
//!
//! # Example
//!
//! ```
//! use ladcp_sim::{Cruise, Scenario};
//!
//! let mut cruise = Cruise::build(Scenario::Example, 1)?;
//! cruise.casts.truncate(1);
//! let cast = cruise.simulate_cast(0)?;
//! assert_eq!(cast.down.len(), cast.pings.len());
//! // Every ensemble is 1.3 s after the previous one on the LADCP clock.
//! let t: Vec<f64> = cast.down.iter().filter_map(|e| e.unix_seconds()).collect();
//! assert!((t[1] - t[0] - 1.3).abs() < 0.006);
//!
//! let mut names = Vec::new();
//! cruise.write_files(&mut |name, _bytes| {
//!     names.push(name.to_string());
//!     Ok(())
//! })?;
//! assert!(names.contains(&"cruise.toml".to_string()));
//! assert!(names.contains(&"truth/truth.toml".to_string()));
//! # Ok::<(), ladcp_sim::SimError>(())
//! ```
#![deny(missing_docs)]

mod instrument;
pub mod model;
mod scenario;
mod write;

use ladcp_compass::{CompassModel, FirstHarmonic};
use ladcp_rdi::Ensemble;
use ladcp_units::UtcTime;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

pub use instrument::{BEAM_ANGLE_DEG, BOTTOM_TRACK_RANGE_M, Instrument, PingTruth};
pub use scenario::{CastSpec, CompassGroup, CompassKind, Cruise, Frame, Scenario};

/// Why a cruise could not be simulated or written.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// No scenario of that name.
    #[error(
        "unknown scenario `{0}` (known: example, north-atlantic, big, field-change, \
         high-latitude, heading-patterns, uplooker)"
    )]
    UnknownScenario(String),
    /// A parameter outside what the models accept.
    #[error("{0}")]
    Parameter(String),
    /// A compass or geomagnetic-field model refused its parameters.
    #[error("{context}: {source}")]
    Compass {
        /// Where (cast, model).
        context: String,
        /// The model's error.
        source: ladcp_compass::CompassError,
    },
    /// A time of the scenario does not parse.
    #[error("{context}: {source}")]
    Time {
        /// Which time.
        context: String,
        /// The parser's error.
        source: ladcp_units::TimeError,
    },
    /// The PD0 encoder refused an ensemble.
    #[error("{file}: ensemble {ensemble}: {source}")]
    Encode {
        /// The file being written.
        file: String,
        /// The ensemble, 1-based.
        ensemble: usize,
        /// The encoder's error.
        source: ladcp_rdi::EncodeError,
    },
    /// A writer of another crate refused the data.
    #[error("{file}: {source}")]
    Write {
        /// The file being written.
        file: String,
        /// The writer's error.
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// The sink failed.
    #[error("{file}: {source}")]
    Sink {
        /// The file being written.
        file: String,
        /// The sink's error.
        source: std::io::Error,
    },
}

/// One simulated cast.
#[derive(Clone, Debug)]
pub struct CastOutput {
    /// Down-looker ensembles, in ping order.
    pub down: Vec<Ensemble>,
    /// Up-looker ensembles, if fitted.
    pub up: Option<Vec<Ensemble>>,
    /// Truth of each down-looker ping.
    pub pings: Vec<PingTruth>,
    /// Truth of each up-looker ping.
    pub up_pings: Vec<PingTruth>,
    /// The compass model of the cast's downlooker.
    pub compass: CompassModel,
    /// The compass model of its uplooker (the same package field seen from
    /// the uplooker's mounting), if the cast has one.
    pub up_compass: Option<CompassModel>,
    /// First harmonic of the uplooker's true correction versus its own
    /// measured heading, if the cast has one.
    pub up_harmonic: Option<FirstHarmonic>,
    /// Declination at the cast (IGRF-14), degrees east.
    pub declination_deg: f64,
    /// Horizontal intensity of the earth's field at the cast, nT.
    pub horizontal_nt: f64,
    /// First harmonic of the true correction versus measured heading.
    pub harmonic: FirstHarmonic,
}

/// Offset of the first down-looker ping after the cast start, s.
const FIRST_PING_S: f64 = 0.5;

/// Offset of the up-looker's pings after the down-looker's, s.
const UP_LAG_S: f64 = 0.65;

impl Cruise {
    /// Simulate cast `index`.
    pub fn simulate_cast(&self, index: usize) -> Result<CastOutput, SimError> {
        let cast = self
            .casts
            .get(index)
            .ok_or_else(|| SimError::Parameter(format!("no cast {index}")))?;
        let compass = self.compass_model(cast)?;
        let up_inst = self.up.as_ref().filter(|_| cast.uplooker);
        let up_compass = up_inst
            .map(|u| self.compass_model_mounted(cast, u.mount_deg))
            .transpose()?;
        let f = scenario::field(cast.lat_deg, cast.lon_deg, cast.start)?;
        let ctx = instrument::PingContext {
            cast,
            compass: &compass,
            declination_deg: f.declination_deg,
            frame: self.frame,
            noise: self.noise,
            ping_interval_s: self.ping_interval_s,
        };
        let mut rng = ChaCha8Rng::seed_from_u64(self.noise_seed ^ 0x5EED_AD0C);
        rng.set_stream(index as u64 + 1);
        let n_pings = ((cast.motion.duration_s() - FIRST_PING_S - UP_LAG_S) / self.ping_interval_s)
            .floor()
            .max(0.0) as u32;
        let run = |inst: &Instrument,
                   ctx: &instrument::PingContext<'_>,
                   rng: &mut ChaCha8Rng,
                   lag: f64,
                   offset: f64| {
            (0..n_pings)
                .map(|k| {
                    let t = FIRST_PING_S + lag + self.ping_interval_s * f64::from(k);
                    instrument::ping(inst, ctx, rng, t, offset, k + 1)
                })
                .collect::<Result<Vec<_>, _>>()
                .map(|v| v.into_iter().unzip::<_, _, Vec<_>, Vec<_>>())
        };
        let (down, pings) = run(&self.down, &ctx, &mut rng, 0.0, cast.clock_offset_s)?;
        let (up, up_pings) = match (up_inst, &up_compass) {
            (Some(inst), Some(c)) => {
                let up_ctx = instrument::PingContext { compass: c, ..ctx };
                let (e, p) = run(inst, &up_ctx, &mut rng, UP_LAG_S, cast.clock_offset_up_s)?;
                (Some(e), p)
            }
            _ => (None, Vec::new()),
        };
        let pitch = cast.motion.pitch_mean_deg;
        let roll = cast.motion.roll_mean_deg;
        Ok(CastOutput {
            down,
            up,
            pings,
            up_pings,
            harmonic: compass.first_harmonic(pitch, roll),
            up_harmonic: up_compass.as_ref().map(|c| c.first_harmonic(pitch, roll)),
            up_compass,
            compass,
            declination_deg: f.declination_deg,
            horizontal_nt: f.horizontal_nt,
        })
    }

    /// Every file of the cruise, as (path relative to the cruise folder,
    /// bytes), handed to `sink` in a fixed order.
    pub fn write_files(
        &self,
        sink: &mut dyn FnMut(&str, &[u8]) -> std::io::Result<()>,
    ) -> Result<(), SimError> {
        write::write_files(self, sink)
    }
}

impl Cruise {
    /// The ship's true position (latitude, longitude, degrees) at a time of
    /// the cruise: on station, drifting during casts, steaming between.
    pub fn ship_position(&self, time: UtcTime) -> (f64, f64) {
        let p = write::Track::new(self).at(time);
        (p.lat_deg, p.lon_deg)
    }
}
