//! Scenarios: the cruises the simulator knows, and how each cast's
//! parameters are drawn from a seed.

use ladcp_compass::{CompassModel, Planar, Sensor, Sinusoid, Spatial, geomagnetic_field};
use ladcp_units::UtcTime;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::SimError;
use crate::instrument::Instrument;
use crate::model::{
    CastMotion, Harmonic, HeadingPattern, OceanProfile, ShipMotion, Winch, WinchPlan,
};

/// The named cruises `cargo xtask fixtures` generates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scenario {
    /// The bundled example: 12 casts of 300-500 m on the shelf off south-east
    /// Greenland, downlooker only, shipboard ADCP, 10 casts with a spurious field.
    Example,
    /// About 24 full-depth casts from 45N 20W to 62N 38W in November 1997,
    /// down- and uplooker, two compass groups giving r from 0.2 to 0.85.
    NorthAtlantic,
    /// 150 casts of 800-2500 m, for benchmarks (generated, never committed).
    Big,
    /// 16 casts in the Irminger Sea whose package field changes along the
    /// cruise in one compass group: a part magnetised a little more at every
    /// cast, and a battery swap before cast 9 (breaks the one-field model).
    FieldChange,
    /// 16 casts with one constant package field from 55N 20W into Baffin
    /// Bay, so that r = S / H grows from 0.3 to about 0.9 as H falls.
    HighLatitude,
    /// 18 casts, six each of vane, spin and wander (a random walk): the
    /// package's heading pattern decides the heading coverage.
    HeadingPatterns,
    /// 15 casts, 10 with an uplooker mounted 45 degrees from the
    /// downlooker, whose compass sees the same package field.
    Uplooker,
}

impl Scenario {
    /// All scenarios, in the order `--help` lists them.
    pub const ALL: [Scenario; 7] = [
        Scenario::Example,
        Scenario::NorthAtlantic,
        Scenario::Big,
        Scenario::FieldChange,
        Scenario::HighLatitude,
        Scenario::HeadingPatterns,
        Scenario::Uplooker,
    ];

    /// The scenario of a name (`example`, `north-atlantic`, `big`,
    /// `field-change`, `high-latitude`, `heading-patterns`, `uplooker`).
    pub fn from_name(name: &str) -> Result<Self, SimError> {
        Self::ALL
            .into_iter()
            .find(|s| s.name() == name)
            .ok_or_else(|| SimError::UnknownScenario(name.to_string()))
    }

    /// The scenario's name.
    pub fn name(self) -> &'static str {
        match self {
            Scenario::Example => "example",
            Scenario::NorthAtlantic => "north-atlantic",
            Scenario::Big => "big",
            Scenario::FieldChange => "field-change",
            Scenario::HighLatitude => "high-latitude",
            Scenario::HeadingPatterns => "heading-patterns",
            Scenario::Uplooker => "uplooker",
        }
    }

    /// The seed the committed fixtures use.
    pub const DEFAULT_SEED: u64 = 1;
}

/// How the compass of a group of casts errs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CompassKind {
    /// A perfect compass.
    None,
    /// The exact 2-D spurious-field model (the default).
    Exact,
    /// The first-order sinusoid of the same field.
    Sinusoid,
    /// The 3-D model with a tilt-compensated compass; the field's vertical
    /// component is half its horizontal magnitude.
    ThreeD,
}

/// A compass group: casts that share one instrument set-up and (unless the
/// scenario changes it cast by cast, [`CastSpec::spurious_nt`]) one
/// spurious field fixed to the package.
#[derive(Clone, Debug, PartialEq)]
pub struct CompassGroup {
    /// Group name, written to the truth as `compass_group`.
    pub name: String,
    /// Model kind.
    pub kind: CompassKind,
    /// Horizontal magnitude of the spurious field in the package, nT.
    pub spurious_nt: f64,
    /// Its direction, degrees clockwise from the package's forward axis.
    pub alpha_deg: f64,
}

/// Everything that defines one simulated cast.
#[derive(Clone, Debug, PartialEq)]
pub struct CastSpec {
    /// Cast identifier (`001`, ...).
    pub id: String,
    /// Station latitude, degrees north (the ship's position at the start).
    pub lat_deg: f64,
    /// Station longitude, degrees east.
    pub lon_deg: f64,
    /// Cast start, true time (the CTD's clock).
    pub start: UtcTime,
    /// Water depth at the station, m.
    pub bottom_depth_m: f64,
    /// The ocean at the station.
    pub ocean: OceanProfile,
    /// Ship, package and attitude motion.
    pub motion: CastMotion,
    /// Index into [`Cruise::groups`].
    pub group: usize,
    /// Horizontal magnitude of the package's spurious field at this cast,
    /// nT (its group's, unless the scenario changes the field along the
    /// cruise).
    pub spurious_nt: f64,
    /// Its direction, degrees clockwise from the package's forward axis.
    pub spurious_alpha_deg: f64,
    /// The cast has an uplooker (only where [`Cruise::up`] is fitted).
    pub uplooker: bool,
    /// Downlooker clock minus true time, s (a multiple of 0.01 s).
    pub clock_offset_s: f64,
    /// Uplooker clock minus true time, s.
    pub clock_offset_up_s: f64,
    /// Surface and deep temperature (degC) and the e-folding depth (m).
    pub temperature: [f64; 3],
    /// Surface and deep salinity (PSU) and the e-folding depth (m).
    pub salinity: [f64; 3],
    /// Write the CTD as CSV (else as SBE `.cnv`).
    pub ctd_csv: bool,
}

impl CastSpec {
    /// Cast end (true time).
    pub fn end(&self) -> UtcTime {
        self.start + self.motion.duration_s()
    }

    /// Temperature at a depth, degC.
    pub fn temperature_deg_c(&self, depth_m: f64) -> f64 {
        let [s, d, e] = self.temperature;
        d + (s - d) * (-depth_m / e).exp()
    }

    /// Salinity at a depth, PSU.
    pub fn salinity_psu(&self, depth_m: f64) -> f64 {
        let [s, d, e] = self.salinity;
        d + (s - d) * (-depth_m / e).exp()
    }
}

/// Frame of the velocities written in the PD0 files.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Frame {
    /// Beam coordinates (as LADCPs are normally run).
    Beam,
    /// Earth coordinates, rotated by the instrument with its measured
    /// (magnetic, erroneous) heading and its tilts.
    Earth,
}

/// A whole simulated cruise: its casts and its instruments.
#[derive(Clone, Debug, PartialEq)]
pub struct Cruise {
    /// Cruise name (`[cruise] name`).
    pub name: String,
    /// The scenario it was drawn from.
    pub scenario: Scenario,
    /// The seed it was drawn with.
    pub seed: u64,
    /// The seed of its measurement noise and recording defects (pings, CTD,
    /// navigation, SADCP). [`Cruise::build`] sets it to `seed`; another
    /// value draws the same cruise (casts, ocean, ship, compass) with other
    /// noise.
    pub noise_seed: u64,
    /// The casts, in station order.
    pub casts: Vec<CastSpec>,
    /// Compass groups.
    pub groups: Vec<CompassGroup>,
    /// The down-looking instrument.
    pub down: Instrument,
    /// The up-looking instrument, if fitted (on the casts with
    /// [`CastSpec::uplooker`]).
    pub up: Option<Instrument>,
    /// Frame of the PD0 velocities.
    pub frame: Frame,
    /// Add measurement noise (off for exact tests).
    pub noise: bool,
    /// Ping interval of the LADCP, s.
    pub ping_interval_s: f64,
    /// GPS fix interval, s.
    pub nav_interval_s: f64,
    /// GPS position noise, m (standard deviation per coordinate).
    pub gps_noise_m: f64,
    /// Shipboard ADCP noise of one 5-minute average, m/s per component.
    pub sadcp_noise_m_s: f64,
    /// Ship speed between stations, m/s.
    pub transit_m_s: f64,
    /// Write shipboard ADCP files.
    pub sadcp: bool,
}

/// Standard normal deviate (Box-Muller; `rand` 0.9 has no normal law
/// without `rand_distr`).
pub(crate) fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.random::<f64>()
}

fn harmonics(rng: &mut ChaCha8Rng, n: usize, amp: (f64, f64), period: (f64, f64)) -> Vec<Harmonic> {
    (0..n)
        .map(|_| Harmonic {
            amplitude: uniform(rng, amp.0, amp.1),
            // Log-uniform periods, so short and long scales are equally likely.
            period: (uniform(rng, period.0.ln(), period.1.ln())).exp(),
            phase_rad: uniform(rng, 0.0, std::f64::consts::TAU),
        })
        .collect()
}

/// Ship heave as a narrow-band random sea: 12 random-phase components with
/// frequencies within +-35 % of a peak (period 6-10 s), weighted by a
/// Gaussian spectrum of relative width 0.15, scaled to an amplitude of
/// 0.15-0.4 m/s (the RMS of a sinusoid of that amplitude). A single
/// sinusoid would make the LADCP-CTD lag ambiguous by whole periods, which
/// real, broad-band heave is not.
fn heave_spectrum(rng: &mut ChaCha8Rng) -> Vec<Harmonic> {
    let amplitude = uniform(rng, 0.15, 0.4);
    let peak_hz = 1.0 / uniform(rng, 6f64.ln(), 10f64.ln()).exp();
    let mut parts: Vec<Harmonic> = (0..12)
        .map(|_| {
            let f = peak_hz * (1.0 + uniform(rng, -0.35, 0.35));
            let x = (f - peak_hz) / (0.15 * peak_hz);
            Harmonic {
                amplitude: (-0.25 * x * x).exp(),
                period: 1.0 / f,
                phase_rad: uniform(rng, 0.0, std::f64::consts::TAU),
            }
        })
        .collect();
    let norm = parts
        .iter()
        .map(|h| h.amplitude * h.amplitude)
        .sum::<f64>()
        .sqrt();
    for h in &mut parts {
        h.amplitude *= amplitude / norm;
    }
    parts
}

fn polar(speed: f64, dir_deg: f64) -> [f64; 2] {
    let d = dir_deg.to_radians();
    [speed * d.sin(), speed * d.cos()]
}

/// Parameters of one scenario that differ from the others.
struct Plan {
    name: &'static str,
    start: &'static str,
    from: (f64, f64),
    to: (f64, f64),
    n_casts: usize,
    /// (fraction along the track, bottom depth m), piecewise linear.
    bottom: &'static [(f64, f64)],
    bottom_jitter_m: f64,
    /// Ship drift speed range, m/s.
    drift_m_s: (f64, f64),
    soak_s: (f64, f64),
    nav_interval_s: f64,
    down_cells: u8,
    up: bool,
    /// Casts (by index) without the uplooker, where one is fitted.
    no_up: fn(usize) -> bool,
    /// Heading of the uplooker's forward axis from the package's, degrees.
    up_mount_deg: f64,
    /// Fixed heading patterns, one per cast (else drawn).
    patterns: Option<&'static [&'static str]>,
    /// `wander` is a random walk (else slow harmonics).
    walk_wander: bool,
}

/// The plan of a scenario's cruise: track, casts, bottom, drift, timing,
/// instruments (see `docs/sim.md`).
fn plan(scenario: Scenario) -> Plan {
    match scenario {
        Scenario::Example => Plan {
            name: "EXAMPLE",
            start: "2018-08-20T06:00:00Z",
            from: (61.30, -38.80),
            to: (62.00, -41.00),
            n_casts: 12,
            bottom: &[(0.0, 500.0), (0.4, 430.0), (1.0, 310.0)],
            bottom_jitter_m: 15.0,
            drift_m_s: (0.15, 0.45),
            soak_s: (40.0, 70.0),
            nav_interval_s: 20.0,
            down_cells: 12,
            up: false,
            no_up: always_up,
            up_mount_deg: 0.0,
            patterns: Some(&PATTERNS),
            walk_wander: false,
        },
        Scenario::NorthAtlantic => Plan {
            name: "NA1997",
            start: "1997-11-04T08:00:00Z",
            from: (45.0, -20.0),
            to: (62.0, -38.0),
            n_casts: 24,
            bottom: &[
                (0.0, 4600.0),
                (0.3, 4000.0),
                (0.45, 3200.0),
                (0.55, 2400.0),
                (0.7, 2900.0),
                (0.85, 2700.0),
                (1.0, 1800.0),
            ],
            bottom_jitter_m: 120.0,
            drift_m_s: (0.0, 0.5),
            soak_s: (60.0, 150.0),
            nav_interval_s: 10.0,
            down_cells: 20,
            up: true,
            no_up: always_up,
            up_mount_deg: 0.0,
            patterns: None,
            walk_wander: false,
        },
        Scenario::Big => Plan {
            name: "BIG",
            start: "2010-06-01T00:00:00Z",
            from: (40.0, -15.0),
            to: (63.0, -40.0),
            n_casts: 150,
            bottom: &[(0.0, 2500.0), (0.5, 800.0), (1.0, 2000.0)],
            bottom_jitter_m: 200.0,
            drift_m_s: (0.0, 0.5),
            soak_s: (60.0, 120.0),
            nav_interval_s: 30.0,
            down_cells: 16,
            up: false,
            no_up: always_up,
            up_mount_deg: 0.0,
            patterns: None,
            walk_wander: false,
        },
        Scenario::FieldChange => Plan {
            name: "FC2021",
            start: "2021-03-10T06:00:00Z",
            from: (59.0, -36.0),
            to: (60.5, -28.0),
            n_casts: 16,
            bottom: &[(0.0, 2200.0), (0.5, 2800.0), (1.0, 1600.0)],
            bottom_jitter_m: 100.0,
            drift_m_s: (0.0, 0.5),
            soak_s: (60.0, 120.0),
            nav_interval_s: 10.0,
            down_cells: 16,
            up: false,
            no_up: always_up,
            up_mount_deg: 0.0,
            patterns: None,
            walk_wander: false,
        },
        Scenario::HighLatitude => Plan {
            name: "HL2015",
            start: "2015-08-01T06:00:00Z",
            from: (HIGH_LATITUDE_FROM.0, HIGH_LATITUDE_FROM.1),
            to: (HIGH_LATITUDE_TO.0, HIGH_LATITUDE_TO.1),
            n_casts: 16,
            bottom: &[(0.0, 2400.0), (0.5, 2000.0), (1.0, 1200.0)],
            bottom_jitter_m: 100.0,
            drift_m_s: (0.0, 0.5),
            soak_s: (60.0, 120.0),
            nav_interval_s: 10.0,
            down_cells: 16,
            up: false,
            no_up: always_up,
            up_mount_deg: 0.0,
            patterns: None,
            walk_wander: false,
        },
        Scenario::HeadingPatterns => Plan {
            name: "HP2019",
            start: "2019-05-02T06:00:00Z",
            from: (50.0, -25.0),
            to: (56.0, -35.0),
            n_casts: 18,
            bottom: &[(0.0, 2500.0), (0.5, 2000.0), (1.0, 1500.0)],
            bottom_jitter_m: 100.0,
            drift_m_s: (0.0, 0.5),
            soak_s: (60.0, 120.0),
            nav_interval_s: 10.0,
            down_cells: 16,
            up: false,
            no_up: always_up,
            up_mount_deg: 0.0,
            patterns: Some(&HEADING_PATTERNS),
            walk_wander: true,
        },
        Scenario::Uplooker => Plan {
            name: "UL2022",
            start: "2022-06-05T06:00:00Z",
            from: (48.0, -20.0),
            to: (55.0, -30.0),
            n_casts: 15,
            bottom: &[(0.0, 2500.0), (0.5, 1800.0), (1.0, 1200.0)],
            bottom_jitter_m: 100.0,
            drift_m_s: (0.0, 0.5),
            soak_s: (60.0, 120.0),
            nav_interval_s: 10.0,
            down_cells: 16,
            up: true,
            // Every third cast without the uplooker (casts 3, 6, ...).
            no_up: |i| i % 3 == 2,
            up_mount_deg: UPLOOKER_MOUNT_DEG,
            patterns: None,
            walk_wander: false,
        },
    }
}

/// No cast goes without the uplooker.
fn always_up(_: usize) -> bool {
    false
}

impl Cruise {
    /// Draw a scenario's cruise from a seed (deterministic).
    pub fn build(scenario: Scenario, seed: u64) -> Result<Self, SimError> {
        let plan = plan(scenario);
        let start = UtcTime::parse_iso8601(plan.start).map_err(|source| SimError::Time {
            context: "start time".into(),
            source,
        })?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let groups = groups(scenario, &plan, start)?;
        let h_start = field(plan.from.0, plan.from.1, start)?.horizontal_nt;
        let transit_m_s = 5.0;
        let mut casts = Vec::with_capacity(plan.n_casts);
        let mut t = start;
        let mut previous: Option<(f64, f64)> = None;
        for i in 0..plan.n_casts {
            let f = i as f64 / (plan.n_casts - 1).max(1) as f64;
            let lat = plan.from.0 + f * (plan.to.0 - plan.from.0);
            let lon = plan.from.1 + f * (plan.to.1 - plan.from.1);
            if let (Some(p), Some(last)) = (previous, casts.last()) {
                let last: &CastSpec = last;
                let km = ladcp_compass::great_circle_distance_km(
                    ladcp_compass::GeoPoint {
                        lat_deg: p.0,
                        lon_deg: p.1,
                    },
                    ladcp_compass::GeoPoint {
                        lat_deg: lat,
                        lon_deg: lon,
                    },
                );
                // On station 10 minutes after the cast, steam, 10 minutes before the next.
                t = last.end() + 1200.0 + km * 1000.0 / transit_m_s;
                t = UtcTime((t.0 / 60.0).ceil() * 60.0);
            } else {
                t = t + 600.0;
            }
            previous = Some((lat, lon));
            let bottom = interpolate(plan.bottom, f)
                + plan.bottom_jitter_m * (2.0 * rng.random::<f64>() - 1.0);
            let group = group_of(scenario, i, plan.n_casts);
            let mut cast = draw_cast(&mut rng, &plan, i, lat, lon, t, bottom, group);
            if let Some(g) = groups.get(group) {
                let (s, a) = field_along_cruise(scenario, g, i, plan.n_casts, h_start);
                cast.spurious_nt = s;
                cast.spurious_alpha_deg = a;
            }
            cast.uplooker = plan.up && !(plan.no_up)(i);
            casts.push(cast);
        }
        Ok(Cruise {
            name: plan.name.to_string(),
            scenario,
            seed,
            noise_seed: seed,
            casts,
            groups,
            down: Instrument::wh150(plan.down_cells),
            up: plan.up.then(|| Instrument {
                mount_deg: plan.up_mount_deg,
                ..Instrument::wh300()
            }),
            frame: Frame::Beam,
            noise: true,
            ping_interval_s: 1.3,
            nav_interval_s: plan.nav_interval_s,
            gps_noise_m: 3.0,
            sadcp_noise_m_s: 0.015,
            transit_m_s,
            sadcp: true,
        })
    }

    /// The compass model of a cast's downlooker: the cast's spurious field
    /// over the earth's horizontal field (IGRF-14) at the cast's position
    /// and date.
    pub fn compass_model(&self, cast: &CastSpec) -> Result<CompassModel, SimError> {
        self.compass_model_mounted(cast, 0.0)
    }

    /// The compass model of an instrument whose forward axis points
    /// `mount_deg` clockwise from the package's: the same package field,
    /// seen at `alpha - mount_deg` from that instrument's forward axis (its
    /// horizontal direction on the earth, and so its deflection of the
    /// compass at a given package heading, is the downlooker's).
    pub fn compass_model_mounted(
        &self,
        cast: &CastSpec,
        mount_deg: f64,
    ) -> Result<CompassModel, SimError> {
        let g = self.groups.get(cast.group).ok_or_else(|| {
            SimError::Parameter(format!("cast {}: no compass group {}", cast.id, cast.group))
        })?;
        let f = field(cast.lat_deg, cast.lon_deg, cast.start)?;
        let r = cast.spurious_nt / f.horizontal_nt;
        let alpha_deg = (cast.spurious_alpha_deg - mount_deg).rem_euclid(360.0);
        let bad = |source: ladcp_compass::CompassError| SimError::Compass {
            context: format!("cast {}", cast.id),
            source,
        };
        Ok(match g.kind {
            CompassKind::None => CompassModel::None,
            CompassKind::Exact => CompassModel::Exact(Planar::new(r, alpha_deg).map_err(bad)?),
            CompassKind::Sinusoid => {
                let a = alpha_deg.to_radians();
                CompassModel::Sinusoid(Sinusoid {
                    a_deg: (r * a.cos()).to_degrees(),
                    b_deg: (r * a.sin()).to_degrees(),
                })
            }
            CompassKind::ThreeD => {
                let a = alpha_deg.to_radians();
                let s = cast.spurious_nt;
                CompassModel::Spatial(
                    Spatial::new(
                        [s * a.cos(), s * a.sin(), 0.5 * s],
                        f.horizontal_nt,
                        f.down_nt,
                        Sensor::TiltCompensated,
                    )
                    .map_err(bad)?,
                )
            }
        })
    }
}

/// IGRF-14 at sea level.
pub(crate) fn field(
    lat_deg: f64,
    lon_deg: f64,
    time: UtcTime,
) -> Result<ladcp_compass::FieldElements, SimError> {
    geomagnetic_field(lat_deg, lon_deg, 0.0, time.decimal_year()).map_err(|source| {
        SimError::Compass {
            context: "geomagnetic field".into(),
            source,
        }
    })
}

/// A `(fraction, value)` table at `f`, the end values held beyond it.
fn interpolate(table: &[(f64, f64)], f: f64) -> f64 {
    let (x, y): (Vec<f64>, Vec<f64>) = table.iter().copied().unzip();
    ladcp_units::interp::linear_clamped(&x, &y, f).unwrap_or(0.0)
}

fn group_of(scenario: Scenario, i: usize, n: usize) -> usize {
    match scenario {
        // The last two casts with a new, clean compass.
        Scenario::Example => usize::from(i + 2 >= n),
        // A compass swap half way.
        Scenario::NorthAtlantic => usize::from(2 * i >= n),
        Scenario::Big
        | Scenario::FieldChange
        | Scenario::HighLatitude
        | Scenario::HeadingPatterns
        | Scenario::Uplooker => 0,
    }
}

/// Where `high-latitude` starts and ends (latitude, longitude): from the
/// subpolar North Atlantic into northern Baffin Bay, where the IGRF
/// horizontal intensity is about a third of that at the start.
pub const HIGH_LATITUDE_FROM: (f64, f64) = (55.0, -20.0);
/// See [`HIGH_LATITUDE_FROM`].
pub const HIGH_LATITUDE_TO: (f64, f64) = (73.6, -63.3);

/// Heading of the `uplooker` scenario's uplooker forward axis, degrees
/// clockwise from the downlooker's.
pub const UPLOOKER_MOUNT_DEG: f64 = 45.0;

/// The cast of `field-change` before which the battery is swapped.
pub const FIELD_SWAP_CAST: usize = 8;

/// The package field at cast `i` of `n`, (magnitude nT, direction degrees
/// from the package's forward axis): the group's, except in `field-change`,
/// where a part magnetised a little more at every cast adds `0.02 H0` per
/// cast at 140 degrees (H0 the horizontal intensity at the first station),
/// and the battery swap before cast [`FIELD_SWAP_CAST`] replaces the
/// group's `0.3 H0` at 50 degrees by `0.15 H0` at 250 degrees.
fn field_along_cruise(
    scenario: Scenario,
    g: &CompassGroup,
    i: usize,
    _n: usize,
    h0_nt: f64,
) -> (f64, f64) {
    if scenario != Scenario::FieldChange {
        return (g.spurious_nt, g.alpha_deg);
    }
    let xy = |s: f64, a: f64| [s * a.to_radians().cos(), s * a.to_radians().sin()];
    let base = if i < FIELD_SWAP_CAST {
        xy(g.spurious_nt, g.alpha_deg)
    } else {
        xy(0.15 * h0_nt, 250.0)
    };
    let part = xy(0.02 * h0_nt * i as f64, 140.0);
    let (x, y) = (base[0] + part[0], base[1] + part[1]);
    (x.hypot(y), y.atan2(x).to_degrees().rem_euclid(360.0))
}

/// The groups of a scenario. Spurious fields are set from a target `r` at a
/// reference cast, so that the scenario's r range holds for any IGRF epoch.
fn groups(scenario: Scenario, plan: &Plan, start: UtcTime) -> Result<Vec<CompassGroup>, SimError> {
    let h_at = |f: f64| -> Result<f64, SimError> {
        let lat = plan.from.0 + f * (plan.to.0 - plan.from.0);
        let lon = plan.from.1 + f * (plan.to.1 - plan.from.1);
        Ok(field(lat, lon, start)?.horizontal_nt)
    };
    let g = |name: &str, kind, spurious_nt, alpha_deg| CompassGroup {
        name: name.to_string(),
        kind,
        spurious_nt,
        alpha_deg,
    };
    Ok(match scenario {
        Scenario::Example => vec![
            g("A", CompassKind::Exact, 0.35 * h_at(0.0)?, 40.0),
            g("B", CompassKind::None, 0.0, 0.0),
        ],
        Scenario::NorthAtlantic => vec![
            g("A", CompassKind::Exact, 0.2 * h_at(0.0)?, 60.0),
            g("B", CompassKind::Exact, 0.85 * h_at(1.0)?, 330.0),
        ],
        Scenario::Big => vec![g("A", CompassKind::Exact, 0.3 * h_at(0.0)?, 100.0)],
        Scenario::FieldChange => vec![g("A", CompassKind::Exact, 0.3 * h_at(0.0)?, 50.0)],
        Scenario::HighLatitude => vec![g("A", CompassKind::Exact, 0.3 * h_at(0.0)?, 300.0)],
        Scenario::HeadingPatterns => vec![g("A", CompassKind::Exact, 0.4 * h_at(0.0)?, 200.0)],
        Scenario::Uplooker => vec![g("A", CompassKind::Exact, 0.45 * h_at(0.0)?, 120.0)],
    })
}

const PATTERNS: [&str; 12] = [
    "spin", "spin", "wander", "spin", "vane", "spin", "spin", "wander", "spin", "spin", "vane",
    "spin",
];

/// `heading-patterns`: vane, spin, wander in turn, six of each.
const HEADING_PATTERNS: [&str; 18] = [
    "vane", "spin", "wander", "vane", "spin", "wander", "vane", "spin", "wander", "vane", "spin",
    "wander", "vane", "spin", "wander", "vane", "spin", "wander",
];

/// Random-walk wander: a knot every 20 s, steps of 9 degrees standard
/// deviation (a diffusion of 4 degrees squared per second, so the heading
/// spreads by about 120 degrees over a one-hour cast).
pub const WANDER_STEP_S: f64 = 20.0;
/// See [`WANDER_STEP_S`].
pub const WANDER_STEP_SD_DEG: f64 = 9.0;

#[allow(clippy::too_many_arguments)]
fn draw_cast(
    rng: &mut ChaCha8Rng,
    plan: &Plan,
    i: usize,
    lat_deg: f64,
    lon_deg: f64,
    start: UtcTime,
    bottom_depth_m: f64,
    group: usize,
) -> CastSpec {
    // Ocean: barotropic + surface-intensified + fine structure, scaled so
    // that no depth exceeds 0.5 m/s.
    let mut ocean = OceanProfile {
        barotropic_m_s: polar(uniform(rng, 0.0, 0.12), uniform(rng, 0.0, 360.0)),
        surface_m_s: polar(uniform(rng, 0.05, 0.3), uniform(rng, 0.0, 360.0)),
        decay_m: uniform(rng, 100.0, 500.0),
        fine_u: harmonics(rng, 3, (0.005, 0.03), (40.0, 400.0)),
        fine_v: harmonics(rng, 3, (0.005, 0.03), (40.0, 400.0)),
    };
    let peak = (0..=bottom_depth_m as usize)
        .step_by(5)
        .map(|z| {
            let [u, v] = ocean.velocity(z as f64);
            u.hypot(v)
        })
        .fold(0.0, f64::max);
    if peak > 0.5 {
        let k = 0.5 / peak;
        ocean.barotropic_m_s = ocean.barotropic_m_s.map(|x| x * k);
        ocean.surface_m_s = ocean.surface_m_s.map(|x| x * k);
        for h in ocean.fine_u.iter_mut().chain(ocean.fine_v.iter_mut()) {
            h.amplitude *= k;
        }
    }
    let drift = polar(
        uniform(rng, plan.drift_m_s.0, plan.drift_m_s.1),
        uniform(rng, 0.0, 360.0),
    );
    let lag_s = uniform(rng, 120.0, 300.0);
    let wire = uniform(rng, 10.0, 60.0);
    let wire_dir = uniform(rng, 0.0, 360.0);
    let ship = ShipMotion {
        mean_m_s: drift,
        fluct_u: harmonics(rng, 2, (0.02, 0.06), (300.0, 1500.0)),
        fluct_v: harmonics(rng, 2, (0.02, 0.06), (300.0, 1500.0)),
        lag_s,
        wire_offset_m: polar(wire, wire_dir),
    };
    let winch = Winch::new(&WinchPlan {
        surface_depth_m: 3.0,
        soak_depth_m: 10.0,
        soak_s: uniform(rng, plan.soak_s.0, plan.soak_s.1),
        max_depth_m: bottom_depth_m - uniform(rng, 8.0, 15.0),
        down_m_s: uniform(rng, 0.9, 1.2),
        up_m_s: uniform(rng, 1.0, 1.3),
        bottom_stop_s: uniform(rng, 30.0, 120.0),
        ramp_s: 30.0,
    });
    let heave = heave_spectrum(rng);
    let kind = if let Some(&p) = plan.patterns.and_then(|p| p.get(i)) {
        p
    } else {
        match rng.random_range(0..20) {
            0..12 => "spin",
            12..17 => "wander",
            _ => "vane",
        }
    };
    let start_deg = uniform(rng, 0.0, 360.0);
    let heading = match kind {
        "spin" => {
            let sign = if rng.random::<bool>() { 1.0 } else { -1.0 };
            HeadingPattern {
                kind,
                start_deg,
                rate_deg_s: sign * 360.0 / uniform(rng, 60.0, 300.0),
                harmonics: harmonics(rng, 1, (3.0, 15.0), (20.0, 60.0)),
                walk_deg: Vec::new(),
                walk_step_s: 0.0,
            }
        }
        "wander" if plan.walk_wander => {
            let n = (winch.duration_s() / WANDER_STEP_S).ceil() as usize + 1;
            let mut walk_deg = Vec::with_capacity(n);
            let mut x = 0.0;
            for _ in 0..n {
                walk_deg.push(x);
                x += WANDER_STEP_SD_DEG * gauss(rng);
            }
            HeadingPattern {
                kind,
                start_deg,
                rate_deg_s: 0.0,
                harmonics: Vec::new(),
                walk_deg,
                walk_step_s: WANDER_STEP_S,
            }
        }
        "wander" => HeadingPattern {
            kind,
            start_deg,
            rate_deg_s: 0.0,
            harmonics: harmonics(rng, 3, (40.0, 120.0), (400.0, 2400.0)),
            walk_deg: Vec::new(),
            walk_step_s: 0.0,
        },
        _ => HeadingPattern {
            kind,
            start_deg,
            rate_deg_s: 0.0,
            harmonics: harmonics(rng, 2, (5.0, 20.0), (60.0, 400.0)),
            walk_deg: Vec::new(),
            walk_step_s: 0.0,
        },
    };
    let motion = CastMotion {
        ship,
        winch,
        heave,
        heading,
        pitch_mean_deg: uniform(rng, -2.0, 3.0),
        pitch: harmonics(rng, 2, (0.5, 2.0), (4.0, 20.0)),
        roll_mean_deg: uniform(rng, -2.0, 2.0),
        roll: harmonics(rng, 2, (0.5, 2.0), (4.0, 20.0)),
    };
    let clock_offset_s = (uniform(rng, -40.0, 40.0) * 100.0).round() / 100.0;
    let clock_offset_up_s = clock_offset_s + (uniform(rng, -3.0, 3.0) * 100.0).round() / 100.0;
    // Upper-ocean temperature falls by about 0.45 degC per degree of latitude
    // in the subpolar North Atlantic; deep water is 2.5-3.5 degC.
    let t_surface = 15.0 - 0.45 * (lat_deg - 45.0) + uniform(rng, -0.5, 0.5);
    CastSpec {
        id: format!("{:03}", i + 1),
        lat_deg,
        lon_deg,
        start,
        bottom_depth_m,
        ocean,
        motion,
        group,
        spurious_nt: 0.0,
        spurious_alpha_deg: 0.0,
        uplooker: plan.up,
        clock_offset_s,
        clock_offset_up_s,
        temperature: [
            t_surface,
            uniform(rng, 2.5, 3.5),
            uniform(rng, 150.0, 400.0),
        ],
        salinity: [uniform(rng, 34.9, 35.4), 34.92, 300.0],
        ctd_csv: i % 2 == 1,
    }
}
