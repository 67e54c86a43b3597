//! The ship's track over the whole cruise, and every file of a cruise:
//! `cruise.toml`, PD0, CTD, navigation, shipboard ADCP and the truth.

use std::fmt::Write as _;

use ladcp_compass::CompassModel;
use ladcp_sadcp::{SadcpCell, SadcpData, SadcpProfile};
use ladcp_units::UtcTime;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::scenario::{CastSpec, Cruise, Frame, gauss};
use crate::{CastOutput, SimError};

/// Metres per degree of latitude on a sphere of radius 6371 km.
const M_PER_DEG: f64 = 6_371_000.0 * std::f64::consts::PI / 180.0;

/// On station before and after each cast, s.
const ON_STATION_S: f64 = 600.0;

/// SADCP averaging interval, s.
const SADCP_S: f64 = 300.0;

fn offset_position(lat_deg: f64, lon_deg: f64, xy_m: [f64; 2]) -> (f64, f64) {
    (
        lat_deg + xy_m[1] / M_PER_DEG,
        lon_deg + xy_m[0] / (M_PER_DEG * lat_deg.to_radians().cos()),
    )
}

/// The ship at one instant: position, and which stations' ocean it is over.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ShipAt {
    pub lat_deg: f64,
    pub lon_deg: f64,
    /// Ocean blend: (cast a, cast b, fraction of b).
    pub ocean: (usize, usize, f64),
}

/// The ship's track over the cruise: on station, casting, steaming.
pub(crate) struct Track<'a> {
    cruise: &'a Cruise,
    /// Per cast: position at the end of the cast.
    ends: Vec<(f64, f64)>,
}

impl<'a> Track<'a> {
    pub fn new(cruise: &'a Cruise) -> Self {
        let ends = cruise
            .casts
            .iter()
            .map(|c| {
                let xy = c.motion.ship.ship_position(c.motion.duration_s());
                offset_position(c.lat_deg, c.lon_deg, xy)
            })
            .collect();
        Track { cruise, ends }
    }

    /// First and last instants of the cruise (10 minutes around the casts).
    pub fn span(&self) -> (UtcTime, UtcTime) {
        let casts = &self.cruise.casts;
        let first = casts
            .first()
            .map_or(UtcTime(0.0), |c| c.start - ON_STATION_S);
        let last = casts
            .last()
            .map_or(UtcTime(0.0), |c| c.end() + ON_STATION_S);
        (first, last)
    }

    pub fn at(&self, t: UtcTime) -> ShipAt {
        let casts = &self.cruise.casts;
        // The last cast starting before t (on station before the first one).
        let i = casts.partition_point(|c| c.start <= t).saturating_sub(1);
        let Some(c) = casts.get(i) else {
            return ShipAt {
                lat_deg: f64::NAN,
                lon_deg: f64::NAN,
                ocean: (0, 0, 0.0),
            };
        };
        let here = |lat_deg, lon_deg| ShipAt {
            lat_deg,
            lon_deg,
            ocean: (i, i, 0.0),
        };
        if t <= c.start {
            return here(c.lat_deg, c.lon_deg);
        }
        if t <= c.end() {
            let (lat, lon) = offset_position(
                c.lat_deg,
                c.lon_deg,
                c.motion.ship.ship_position(t - c.start),
            );
            return here(lat, lon);
        }
        let (lat0, lon0) = self.ends[i];
        let Some(next) = casts.get(i + 1) else {
            return here(lat0, lon0);
        };
        let (t0, t1) = (c.end() + ON_STATION_S, next.start - ON_STATION_S);
        if t <= t0 {
            return here(lat0, lon0);
        }
        let f = ((t - t0) / (t1 - t0)).clamp(0.0, 1.0);
        ShipAt {
            lat_deg: lat0 + f * (next.lat_deg - lat0),
            lon_deg: lon0 + f * (next.lon_deg - lon0),
            ocean: (i, i + 1, f),
        }
    }
}

fn sink_file(
    sink: &mut dyn FnMut(&str, &[u8]) -> std::io::Result<()>,
    name: &str,
    bytes: &[u8],
) -> Result<(), SimError> {
    sink(name, bytes).map_err(|source| SimError::Sink {
        file: name.to_string(),
        source,
    })
}

fn pd0(file: &str, ensembles: &[ladcp_rdi::Ensemble]) -> Result<Vec<u8>, SimError> {
    let mut out = Vec::new();
    for (i, e) in ensembles.iter().enumerate() {
        ladcp_rdi::encode_into(e, &mut out).map_err(|source| SimError::Encode {
            file: file.to_string(),
            ensemble: i + 1,
            source,
        })?;
    }
    Ok(out)
}

fn round(x: f64, digits: i32) -> f64 {
    let k = 10f64.powi(digits);
    (x * k).round() / k
}

/// Paths of one cast's files.
fn cast_paths(c: &CastSpec) -> [String; 3] {
    [
        format!("raw/{}_dn.000", c.id),
        format!("raw/{}_up.000", c.id),
        format!("ctd/{}.{}", c.id, if c.ctd_csv { "csv" } else { "cnv" }),
    ]
}

pub(crate) fn write_files(
    cruise: &Cruise,
    sink: &mut dyn FnMut(&str, &[u8]) -> std::io::Result<()>,
) -> Result<(), SimError> {
    let track = Track::new(cruise);
    sink_file(sink, "README.md", readme(cruise).as_bytes())?;
    sink_file(sink, "cruise.toml", cruise_toml(cruise).as_bytes())?;
    let mut truth = Vec::with_capacity(cruise.casts.len());
    for (i, c) in cruise.casts.iter().enumerate() {
        let out = cruise.simulate_cast(i)?;
        let [down, up, ctd] = cast_paths(c);
        sink_file(sink, &down, &pd0(&down, &out.down)?)?;
        if let Some(e) = &out.up {
            sink_file(sink, &up, &pd0(&up, e)?)?;
        }
        let mut rng = ChaCha8Rng::seed_from_u64(cruise.noise_seed ^ 0xC7D);
        rng.set_stream(i as u64 + 1);
        let scans = ctd_scans(cruise, &track, c, &mut rng);
        let text = if c.ctd_csv {
            ctd_csv(c, &scans)
        } else {
            ctd_cnv(cruise, c, &scans)
        };
        sink_file(sink, &ctd, text.as_bytes())?;
        sink_file(
            sink,
            &format!("truth/profiles/{}.csv", c.id),
            truth_profile(c).as_bytes(),
        )?;
        let max_depth_m = scans.iter().map(|s| s.depth_m).fold(0.0, f64::max);
        truth.push(truth_cast(cruise, c, &out, max_depth_m));
    }
    let fixes = nav_fixes(cruise, &track);
    sink_file(sink, "nav/nav.csv", nav_csv(&fixes).as_bytes())?;
    sink_file(sink, "nav/nav.nmea", nav_nmea(&fixes).as_bytes())?;
    if cruise.sadcp {
        let data = sadcp(cruise, &track);
        let year = data
            .profiles
            .first()
            .map_or(2000, |p| p.time.to_civil().year);
        let nc =
            ladcp_sadcp::write_codas_nc(&data, year, &cruise.name, "os150nb").map_err(|e| {
                SimError::Write {
                    file: "sadcp/sadcp.nc".into(),
                    source: Box::new(e),
                }
            })?;
        sink_file(sink, "sadcp/sadcp.nc", &nc)?;
        let mut csv = format!(
            "# synthetic shipboard ADCP of cruise {}: 5-minute averages of the true ocean plus noise (ladcp-sim)\n",
            cruise.name
        )
        .into_bytes();
        ladcp_sadcp::write_csv(&data, &mut csv).map_err(|e| SimError::Write {
            file: "sadcp/sadcp.csv".into(),
            source: Box::new(e),
        })?;
        sink_file(sink, "sadcp/sadcp.csv", &csv)?;
    }
    let file = TruthFile {
        cruise: TruthCruise {
            name: cruise.name.clone(),
            scenario: cruise.scenario.name().to_string(),
            seed: cruise.seed,
            noise_seed: (cruise.noise_seed != cruise.seed).then_some(cruise.noise_seed),
            frame: match cruise.frame {
                Frame::Beam => "beam",
                Frame::Earth => "earth",
            }
            .to_string(),
            noise: cruise.noise,
            ping_interval_s: cruise.ping_interval_s,
            gps_noise_m: cruise.gps_noise_m,
            sadcp_noise_m_s: cruise.sadcp_noise_m_s,
        },
        cast: truth,
    };
    let body = toml::to_string(&file).map_err(|e| SimError::Write {
        file: "truth/truth.toml".into(),
        source: Box::new(e),
    })?;
    let text = format!(
        "# The truth of synthetic cruise {} (ladcp-sim, scenario {}, seed {}).\n\
         # a_deg, b_deg: first harmonic of H_true - H_meas (magnetic) versus H_meas,\n\
         # H_err = a sin(H_meas) + b cos(H_meas); clock offsets are LADCP clock minus true time.\n{body}",
        cruise.name,
        cruise.scenario.name(),
        cruise.seed
    );
    sink_file(sink, "truth/truth.toml", text.as_bytes())
}

fn readme(cruise: &Cruise) -> String {
    format!(
        "# Synthetic cruise {name}\n\n\
         Generated by `cargo xtask fixtures --scenario {sc} --seed {seed}` (crate `ladcp-sim`);\n\
         do not edit, regenerate. `cruise.toml` is the cruise; `truth/` holds what the\n\
         simulator used (see `docs/sim.md`). {n} casts; PD0 in beam coordinates, CTD as\n\
         SBE `.cnv` (odd casts) or CSV (even casts), navigation as CSV and NMEA, shipboard\n\
         ADCP as CODAS NetCDF-3 and CSV.\n",
        name = cruise.name,
        sc = cruise.scenario.name(),
        seed = cruise.seed,
        n = cruise.casts.len()
    )
}

fn cruise_toml(cruise: &Cruise) -> String {
    let mut s = format!(
        "# Synthetic cruise generated by `cargo xtask fixtures --scenario {} --seed {}`\n\
         # (ladcp-sim); the truth it used is in truth/. Do not edit: regenerate.\n\
         [cruise]\nname = \"{}\"\n\n[nav]\npath = \"nav/nav.csv\"\n",
        cruise.scenario.name(),
        cruise.seed,
        cruise.name
    );
    if cruise.sadcp {
        s.push_str("\n[sadcp]\npath = \"sadcp/sadcp.nc\"\n");
    }
    for c in &cruise.casts {
        let [down, up, ctd] = cast_paths(c);
        let _ = write!(s, "\n[[cast]]\nid = \"{}\"\ndown = \"{down}\"\n", c.id);
        if cruise.up.is_some() && c.uplooker {
            let _ = writeln!(s, "up = \"{up}\"");
        }
        let _ = writeln!(s, "ctd = \"{ctd}\"");
        if let Some(g) = cruise.groups.get(c.group) {
            let _ = writeln!(s, "group = \"{}\"", g.name);
        }
    }
    s
}

/// One CTD scan.
struct Scan {
    t_s: f64,
    depth_m: f64,
    pressure_dbar: f64,
    temperature_deg_c: f64,
    salinity_psu: f64,
    lat_deg: f64,
    lon_deg: f64,
}

fn gps_noise(cruise: &Cruise, rng: &mut ChaCha8Rng, lat: f64, lon: f64) -> (f64, f64) {
    if !cruise.noise {
        return (lat, lon);
    }
    let xy = [
        cruise.gps_noise_m * gauss(rng),
        cruise.gps_noise_m * gauss(rng),
    ];
    offset_position(lat, lon, xy)
}

fn ctd_scans(cruise: &Cruise, track: &Track<'_>, c: &CastSpec, rng: &mut ChaCha8Rng) -> Vec<Scan> {
    let n = c.motion.duration_s().floor() as u32;
    (0..=n)
        .map(|k| {
            let t_s = f64::from(k);
            let depth_m = c.motion.package(t_s).depth_m;
            // p_from_z is defined for any z <= 5 m; depths here are >= 2 m.
            let p = gsw::conversions::p_from_z(-depth_m, c.lat_deg, None, None).unwrap_or(f64::NAN);
            let ship = track.at(c.start + t_s);
            let (lat_deg, lon_deg) = gps_noise(cruise, rng, ship.lat_deg, ship.lon_deg);
            Scan {
                t_s,
                depth_m,
                pressure_dbar: p,
                temperature_deg_c: c.temperature_deg_c(depth_m),
                salinity_psu: c.salinity_psu(depth_m),
                lat_deg,
                lon_deg,
            }
        })
        .collect()
}

const MONTHS: [&str; 12] = [
    "Jan", "Feb", "Mar", "Apr", "May", "Jun", "Jul", "Aug", "Sep", "Oct", "Nov", "Dec",
];

/// `May 09 2017 02:11:24`, with `gap` between the date and the time.
fn sbe_time(t: UtcTime, gap: &str) -> String {
    let c = t.to_civil();
    let m = MONTHS
        .get(c.month.saturating_sub(1) as usize)
        .copied()
        .unwrap_or("Jan");
    format!(
        "{m} {:02} {}{gap}{:02}:{:02}:{:02}",
        c.day,
        c.year,
        c.hour,
        c.minute,
        c.second.floor() as u32
    )
}

fn nmea_angle(v: f64, deg_digits: usize, pos: char, neg: char) -> (String, char) {
    // Integer 1e-5 minutes, so rounding never gives 60 minutes.
    let units = (v.abs() * 60.0 * 1e5).round() as u64;
    let (deg, min) = (units / 6_000_000, units % 6_000_000);
    let text = format!(
        "{deg:0w$}{:02}.{:05}",
        min / 100_000,
        min % 100_000,
        w = deg_digits
    );
    (text, if v < 0.0 { neg } else { pos })
}

fn ctd_cnv(cruise: &Cruise, c: &CastSpec, scans: &[Scan]) -> String {
    // The header position in degrees and minutes to 0.01', as Seasave writes it.
    let header = |v: f64, w: usize, pos: char, neg: char| {
        let units = (v.abs() * 6000.0).round() as u64;
        let m = units % 6000;
        let hemisphere = if v < 0.0 { neg } else { pos };
        format!(
            "{:0w$} {:02}.{:02} {hemisphere}",
            units / 6000,
            m / 100,
            m % 100
        )
    };
    let start = sbe_time(c.start, " ");
    let span = |f: &dyn Fn(&Scan) -> f64| {
        let lo = scans.iter().map(f).fold(f64::INFINITY, f64::min);
        let hi = scans.iter().map(f).fold(f64::NEG_INFINITY, f64::max);
        (lo, hi)
    };
    let mut h = String::new();
    let mut line = |s: String| {
        h.push_str(&s);
        h.push_str("\r\n");
    };
    line("* Sea-Bird SBE 9 Data File:".into());
    line(format!(
        "* FileName = C:\\data\\{}\\{}_{}.hex",
        cruise.name, cruise.name, c.id
    ));
    line("* Software Version Seasave V 7.26.7.107".into());
    line("* Temperature SN = 5237".into());
    line("* Conductivity SN = 3860".into());
    line(format!("* System UpLoad Time = {start}"));
    line(format!(
        "* NMEA Latitude = {}",
        header(c.lat_deg, 2, 'N', 'S')
    ));
    line(format!(
        "* NMEA Longitude = {}",
        header(c.lon_deg, 3, 'E', 'W')
    ));
    line(format!("* NMEA UTC (Time) = {}", sbe_time(c.start, "  ")));
    line("* Store Lat/Lon Data = Append to Every Scan".into());
    line(format!("* System UTC = {start}"));
    line(format!(
        "** Synthetic cast {} of cruise {} (ladcp-sim); truth in truth/truth.toml",
        c.id, cruise.name
    ));
    line("# nquan = 7".into());
    line(format!("# nvalues = {}", scans.len()));
    line("# units = specified".into());
    let names = [
        "timeS: Time, Elapsed [seconds]",
        "prDM: Pressure, Digiquartz [db]",
        "t090C: Temperature [ITS-90, deg C]",
        "sal00: Salinity, Practical [PSU]",
        "latitude: Latitude [deg]",
        "longitude: Longitude [deg]",
        "flag: ",
    ];
    for (i, n) in names.iter().enumerate() {
        line(format!("# name {i} = {n}"));
    }
    let spans = [
        (span(&|s| s.t_s), 3),
        (span(&|s| s.pressure_dbar), 3),
        (span(&|s| s.temperature_deg_c), 4),
        (span(&|s| s.salinity_psu), 4),
        (span(&|s| s.lat_deg), 5),
        (span(&|s| s.lon_deg), 5),
    ];
    for (i, ((lo, hi), d)) in spans.iter().enumerate() {
        line(format!("# span {i} = {lo:10.d$}, {hi:10.d$}", d = *d));
    }
    line("# span 6 = 0.0000e+00, 0.0000e+00".into());
    line("# interval = seconds: 1".into());
    line(format!("# start_time = {start} [NMEA time, header]"));
    line("# bad_flag = -9.990e-29".into());
    line("# file_type = ascii".into());
    line("*END*".into());
    for s in scans {
        line(format!(
            "{:11.3} {:10.3} {:10.4} {:10.4} {:10.5} {:10.5} 0.0000e+00",
            s.t_s, s.pressure_dbar, s.temperature_deg_c, s.salinity_psu, s.lat_deg, s.lon_deg
        ));
    }
    h
}

fn ctd_csv(c: &CastSpec, scans: &[Scan]) -> String {
    let mut s = format!(
        "# synthetic CTD cast {} (ladcp-sim): 1 Hz, pressure from depth by TEOS-10 p_from_z\n\
         time,pressure_dbar,temperature_degC,salinity_psu,lat,lon\n",
        c.id
    );
    for x in scans {
        let _ = writeln!(
            s,
            "{},{:.3},{:.4},{:.4},{:.6},{:.6}",
            (c.start + x.t_s).to_iso8601(),
            x.pressure_dbar,
            x.temperature_deg_c,
            x.salinity_psu,
            x.lat_deg,
            x.lon_deg
        );
    }
    s
}

fn truth_profile(c: &CastSpec) -> String {
    let mut s = String::from("depth_m,u_m_s,v_m_s\n");
    for z in 0..=c.bottom_depth_m.floor() as u32 {
        let [u, v] = c.ocean.velocity(f64::from(z));
        let _ = writeln!(s, "{z},{u:.6},{v:.6}");
    }
    s
}

/// One GPS fix: time, position, speed over ground (m/s) and course (deg).
struct Fix {
    time: UtcTime,
    lat_deg: f64,
    lon_deg: f64,
    speed_m_s: f64,
    course_deg: f64,
}

fn nav_fixes(cruise: &Cruise, track: &Track<'_>) -> Vec<Fix> {
    let (t0, t1) = track.span();
    let t0 = UtcTime((t0.0 / cruise.nav_interval_s).ceil() * cruise.nav_interval_s);
    let mut rng = ChaCha8Rng::seed_from_u64(cruise.noise_seed ^ 0x6E5);
    let n = ((t1 - t0) / cruise.nav_interval_s).floor() as u64;
    (0..=n)
        .map(|k| {
            let time = t0 + cruise.nav_interval_s * k as f64;
            let p = track.at(time);
            let q = track.at(time + 1.0);
            let dy = (q.lat_deg - p.lat_deg) * M_PER_DEG;
            let dx = (q.lon_deg - p.lon_deg) * M_PER_DEG * p.lat_deg.to_radians().cos();
            let (lat_deg, lon_deg) = gps_noise(cruise, &mut rng, p.lat_deg, p.lon_deg);
            Fix {
                time,
                lat_deg,
                lon_deg,
                speed_m_s: dx.hypot(dy),
                course_deg: dx.atan2(dy).to_degrees().rem_euclid(360.0),
            }
        })
        .collect()
}

fn nav_csv(fixes: &[Fix]) -> String {
    let mut s = String::from("# synthetic GPS fixes (ladcp-sim)\ntime,lat,lon\n");
    for f in fixes {
        let _ = writeln!(
            s,
            "{},{:.6},{:.6}",
            f.time.to_iso8601(),
            f.lat_deg,
            f.lon_deg
        );
    }
    s
}

fn nmea_sentence(body: &str) -> String {
    let sum = body.bytes().fold(0u8, |a, b| a ^ b);
    format!("${body}*{sum:02X}\r\n")
}

fn nav_nmea(fixes: &[Fix]) -> String {
    let mut s = String::new();
    for f in fixes {
        let c = f.time.to_civil();
        let hms = format!(
            "{:02}{:02}{:02}.00",
            c.hour,
            c.minute,
            c.second.round() as u32
        );
        let (lat, ns) = nmea_angle(f.lat_deg, 2, 'N', 'S');
        let (lon, ew) = nmea_angle(f.lon_deg, 3, 'E', 'W');
        let date = format!("{:02}{:02}{:02}", c.day, c.month, c.year.rem_euclid(100));
        let knots = f.speed_m_s * 3600.0 / 1852.0;
        s.push_str(&nmea_sentence(&format!(
            "GPRMC,{hms},A,{lat},{ns},{lon},{ew},{knots:.1},{:.1},{date},,,D",
            f.course_deg
        )));
        s.push_str(&nmea_sentence(&format!(
            "GPGGA,{hms},{lat},{ns},{lon},{ew},2,09,0.9,15.0,M,50.0,M,,"
        )));
    }
    s
}

fn sadcp(cruise: &Cruise, track: &Track<'_>) -> SadcpData {
    let (t0, t1) = track.span();
    let t0 = UtcTime((t0.0 / SADCP_S).ceil() * SADCP_S);
    let mut rng = ChaCha8Rng::seed_from_u64(cruise.noise_seed ^ 0x5AD);
    let n = ((t1 - t0) / SADCP_S).floor() as u64;
    let sd = if cruise.noise {
        cruise.sadcp_noise_m_s
    } else {
        0.0
    };
    let casts = &cruise.casts;
    let profiles = (0..n)
        .map(|k| {
            let centre = t0 + SADCP_S * (k as f64 + 0.5);
            let here = track.at(centre);
            let (a, b, f) = here.ocean;
            let bottom = match (casts.get(a), casts.get(b)) {
                (Some(x), Some(y)) => x.bottom_depth_m + f * (y.bottom_depth_m - x.bottom_depth_m),
                _ => 0.0,
            };
            // 8 m cells from 21 m; none where the bottom's side lobes reach
            // (the deepest 15 % of a 30-degree sonar's range).
            let cells = (0..48)
                .map(|c| 21.0 + 8.0 * f64::from(c))
                .filter(|&d| d < 0.85 * bottom)
                .map(|depth_m| {
                    let mut uv = [0.0; 2];
                    for j in 0..10 {
                        let t = centre - 0.5 * SADCP_S + 15.0 + 30.0 * f64::from(j);
                        let s = track.at(t);
                        let (a, b, f) = s.ocean;
                        if let (Some(x), Some(y)) = (casts.get(a), casts.get(b)) {
                            let v = x.ocean.blend(&y.ocean, f, depth_m);
                            uv[0] += v[0] / 10.0;
                            uv[1] += v[1] / 10.0;
                        }
                    }
                    SadcpCell {
                        depth_m,
                        u_m_s: round(uv[0] + sd * gauss(&mut rng), 4),
                        v_m_s: round(uv[1] + sd * gauss(&mut rng), 4),
                    }
                })
                .collect();
            SadcpProfile {
                time: centre,
                lat_deg: round(here.lat_deg, 6),
                lon_deg: round(here.lon_deg, 6),
                duration_s: SADCP_S,
                cells,
            }
        })
        .collect();
    SadcpData {
        profiles,
        diagnostics: Default::default(),
    }
}

#[derive(Serialize)]
struct TruthFile {
    cruise: TruthCruise,
    cast: Vec<TruthCast>,
}

#[derive(Serialize)]
struct TruthCruise {
    name: String,
    scenario: String,
    seed: u64,
    /// Only where it differs from `seed`.
    #[serde(skip_serializing_if = "Option::is_none")]
    noise_seed: Option<u64>,
    frame: String,
    noise: bool,
    ping_interval_s: f64,
    gps_noise_m: f64,
    sadcp_noise_m_s: f64,
}

#[derive(Serialize)]
struct TruthCast {
    id: String,
    lat: f64,
    lon: f64,
    start_time: String,
    end_time: String,
    bottom_depth_m: f64,
    max_depth_m: f64,
    declination_deg: f64,
    horizontal_nt: f64,
    clock_offset_s: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    clock_offset_up_s: Option<f64>,
    ship_u_m_s: f64,
    ship_v_m_s: f64,
    package_lag_s: f64,
    heading_pattern: String,
    spin_period_s: f64,
    compass_group: String,
    spurious_nt: f64,
    spurious_alpha_deg: f64,
    field_r: f64,
    #[serde(flatten)]
    compass: CompassModel,
    a_deg: f64,
    b_deg: f64,
    amplitude_deg: f64,
    phase_deg: f64,
    offset_deg: f64,
    /// The uplooker's mounting and the first harmonic of its own compass
    /// error (versus its own measured heading), on casts with one.
    #[serde(skip_serializing_if = "Option::is_none")]
    up_mount_deg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    up_a_deg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    up_b_deg: Option<f64>,
}

fn truth_cast(cruise: &Cruise, c: &CastSpec, out: &CastOutput, max_depth_m: f64) -> TruthCast {
    let group = cruise.groups.get(c.group);
    let s = out.harmonic.sinusoid;
    let spurious_nt = c.spurious_nt;
    let ship = c.motion.ship.mean_m_s;
    TruthCast {
        id: c.id.clone(),
        lat: round(c.lat_deg, 6),
        lon: round(c.lon_deg, 6),
        start_time: c.start.to_iso8601(),
        end_time: c.end().to_iso8601_millis(),
        bottom_depth_m: round(c.bottom_depth_m, 2),
        max_depth_m: round(max_depth_m, 2),
        declination_deg: round(out.declination_deg, 4),
        horizontal_nt: round(out.horizontal_nt, 1),
        clock_offset_s: c.clock_offset_s,
        clock_offset_up_s: out.up.as_ref().map(|_| c.clock_offset_up_s),
        ship_u_m_s: round(ship[0], 4),
        ship_v_m_s: round(ship[1], 4),
        package_lag_s: round(c.motion.ship.lag_s, 1),
        heading_pattern: c.motion.heading.kind.to_string(),
        spin_period_s: if c.motion.heading.rate_deg_s == 0.0 {
            0.0
        } else {
            round(360.0 / c.motion.heading.rate_deg_s, 2)
        },
        compass_group: group.map_or(String::new(), |g| g.name.clone()),
        spurious_nt: round(spurious_nt, 1),
        spurious_alpha_deg: round(c.spurious_alpha_deg, 6),
        field_r: round(spurious_nt / out.horizontal_nt, 6),
        compass: out.compass.clone(),
        a_deg: round(s.a_deg, 6),
        b_deg: round(s.b_deg, 6),
        amplitude_deg: round(s.amplitude_deg(), 6),
        phase_deg: round(s.phase_deg(), 6),
        offset_deg: round(out.harmonic.offset_deg, 6),
        up_mount_deg: cruise
            .up
            .as_ref()
            .filter(|_| out.up.is_some())
            .map(|u| u.mount_deg),
        up_a_deg: out.up_harmonic.map(|h| round(h.sinusoid.a_deg, 6)),
        up_b_deg: out.up_harmonic.map(|h| round(h.sinusoid.b_deg, 6)),
    }
}
