//! Integration tests of ladcp-sim: the generator checked against physics
//! and geometry computed here independently, and its files read back with
//! the project's readers.

use std::collections::BTreeMap;

use ladcp_compass::geomagnetic_field;
use ladcp_rdi::{Attitude, BeamGeometry, Rotation};
use ladcp_sim::{BEAM_ANGLE_DEG, Cruise, Scenario};

mod scenarios;

/// The example's first cast (spinning, exact 2-D compass error), without noise.
fn one_cast(noise: bool) -> Cruise {
    let mut c = Cruise::build(Scenario::Example, 7).expect("example builds");
    c.casts.truncate(1);
    c.noise = noise;
    c
}

/// `c_instrument / c_water` of a ping: the instrument's sound speed (the
/// variable leader's) over the TEOS-10 sound speed of the cast's water at
/// the package, computed here from its T and S profiles.
fn sound_speed_ratio(spec: &ladcp_sim::CastSpec, e: &ladcp_rdi::Ensemble, depth_m: f64) -> f64 {
    let p = gsw::conversions::p_from_z(-depth_m, spec.lat_deg, None, None).unwrap();
    let sp = spec.salinity_psu(depth_m);
    let pt = ladcp_units::seawater::potential_temperature_deg_c(
        sp,
        spec.temperature_deg_c(depth_m),
        p,
        0.0,
    );
    let sa = gsw::conversions::sr_from_sp(sp);
    let ct = gsw::conversions::ct_from_pt(sa, pt).unwrap();
    let c_water = gsw::volume::sound_speed(sa, ct, p).unwrap();
    assert!((1400.0..1600.0).contains(&c_water), "{c_water}");
    f64::from(e.variable.sound_speed_m_s) / c_water
}

fn files(cruise: &Cruise) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    cruise
        .write_files(&mut |name, bytes| {
            out.insert(name.to_string(), bytes.to_vec());
            Ok(())
        })
        .expect("cruise writes");
    out
}

fn wrap_180(x: f64) -> f64 {
    (x + 180.0).rem_euclid(360.0) - 180.0
}

#[test]
fn noise_free_beams_give_back_the_water_velocity_relative_to_the_package() {
    let mut cruise = one_cast(false);
    // A depth-independent ocean, so that every beam's cell sees the same water.
    let ocean = &mut cruise.casts[0].ocean;
    ocean.barotropic_m_s = [0.23, -0.11];
    ocean.surface_m_s = [0.0, 0.0];
    ocean.fine_u.clear();
    ocean.fine_v.clear();
    let cast = cruise.simulate_cast(0).expect("cast simulates");
    let bottom = cruise.casts[0].bottom_depth_m;
    let geometry = BeamGeometry {
        beam_angle_deg: 20.0,
        convex: true,
    };
    let cos_b = BEAM_ANGLE_DEG.to_radians().cos();
    let mut compared = 0;
    for (e, p) in cast.down.iter().zip(&cast.pings) {
        let rot = Rotation::from_attitude(&Attitude {
            heading_deg: p.state.heading_deg,
            pitch_deg: p.state.pitch_deg,
            roll_deg: p.state.roll_deg,
            up: false,
        });
        // The instrument's velocities and distances are the true ones times
        // its sound speed over the water's.
        let scale = sound_speed_ratio(&cruise.casts[0], e, p.state.depth_m);
        let want = [
            0.23 - p.state.velocity_m_s[0],
            -0.11 - p.state.velocity_m_s[1],
            -p.state.velocity_m_s[2],
        ]
        .map(|x| scale * x);
        let h = bottom - p.state.depth_m;
        for k in 0..usize::from(e.fixed.n_cells) {
            // Cells clear of the bottom's side lobes (RDI: h cos(beam angle)).
            let far = (e.bin1_distance_m() + e.cell_size_m() * (k as f64 + 0.5)) / scale;
            let beams: Option<Vec<f64>> = (0..4).map(|b| e.velocity_m_s(k, b)).collect();
            let (Some(beams), true) = (beams, far < h * cos_b) else {
                continue;
            };
            let i = geometry.beam_to_instrument([beams[0], beams[1], beams[2], beams[3]]);
            let got = rot.instrument_to_earth([i[0], i[1], i[2]]);
            // Beam velocities are stored in whole mm/s: 0.5 mm/s per beam
            // becomes at most 1.46 mm/s in instrument x and y (1/(2 sin 20))
            // and 0.53 in z (1/(4 cos 20)); turning x and y to east and north
            // adds them with weights |cos h| + |sin h| <= sqrt 2 (2.07 mm/s),
            // and tilts of a few degrees add under 0.05 mm/s of z's.
            for c in 0..3 {
                assert!(
                    (got[c] - want[c]).abs() < 2.12e-3,
                    "cell {k} component {c}: {got:?} vs {want:?}"
                );
            }
            assert!(i[3].abs() < 2e-3, "error velocity {}", i[3]);
            compared += 1;
        }
    }
    assert!(compared > 5000, "only {compared} cells compared");
}

#[test]
fn pd0_heading_is_the_spurious_field_seen_by_the_compass() {
    let cruise = one_cast(false);
    let spec = &cruise.casts[0];
    let cast = cruise.simulate_cast(0).expect("cast simulates");
    let group = &cruise.groups[spec.group];
    // The field at the cast, independently of the simulator.
    let f = geomagnetic_field(spec.lat_deg, spec.lon_deg, 0.0, spec.start.decimal_year())
        .expect("igrf");
    let alpha = group.alpha_deg.to_radians();
    let mut max_err: f64 = 0.0;
    for (e, p) in cast.down.iter().zip(&cast.pings) {
        // Horizontal field in the package frame (forward, starboard): the
        // earth's, from magnetic north at -H_mag, plus the package's own.
        let hm = (p.state.heading_deg - f.declination_deg).to_radians();
        let forward = f.horizontal_nt * hm.cos() + group.spurious_nt * alpha.cos();
        let starboard = -f.horizontal_nt * hm.sin() + group.spurious_nt * alpha.sin();
        let reads = (-starboard).atan2(forward).to_degrees();
        max_err = max_err.max(wrap_180(e.heading_deg() - reads).abs());
    }
    // The PD0 heading is stored in 0.01 degree.
    assert!(max_err <= 0.005 + 1e-9, "max error {max_err} deg");
    // And the error is large: r = 0.35 gives up to asin(0.35) = 20.5 degrees.
    let worst = cast
        .pings
        .iter()
        .map(|p| wrap_180(p.magnetic_heading_deg - p.measured_heading_deg).abs())
        .fold(0.0, f64::max);
    assert!(worst > 15.0, "largest heading error {worst}");
}

#[test]
fn truth_first_harmonic_matches_a_fourier_integral_over_the_ensembles() {
    let cruise = one_cast(false);
    let all = files(&cruise);
    let truth: toml::Table =
        toml::from_str(std::str::from_utf8(&all["truth/truth.toml"]).unwrap()).unwrap();
    let t = &truth["cast"].as_array().unwrap()[0];
    assert_eq!(t["heading_pattern"].as_str(), Some("spin"));
    let cast = cruise.simulate_cast(0).unwrap();
    // (measured, true - measured) from the PD0 headings, sorted by measured
    // heading, integrated around the circle with the trapezoid rule.
    let mut pts: Vec<(f64, f64)> = cast
        .down
        .iter()
        .zip(&cast.pings)
        .map(|(e, p)| {
            (
                e.heading_deg(),
                wrap_180(p.magnetic_heading_deg - e.heading_deg()),
            )
        })
        .collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let first = pts[0];
    pts.push((first.0 + 360.0, first.1));
    let (mut a, mut b) = (0.0, 0.0);
    let mut widest: f64 = 0.0;
    for w in pts.windows(2) {
        let (h0, e0) = (w[0].0.to_radians(), w[0].1);
        let (h1, e1) = (w[1].0.to_radians(), w[1].1);
        widest = widest.max(h1 - h0);
        a += 0.5 * (e0 * h0.sin() + e1 * h1.sin()) * (h1 - h0);
        b += 0.5 * (e0 * h0.cos() + e1 * h1.cos()) * (h1 - h0);
    }
    let (a, b) = (a / std::f64::consts::PI, b / std::f64::consts::PI);
    assert!(
        widest < 5f64.to_radians(),
        "heading gap of {} deg",
        widest.to_degrees()
    );
    // Trapezoid error ~ gap^2/12 * |E''| with gaps < 5 degrees and |E''| ~
    // 40 degrees per rad^2: < 0.03 degree; headings are stored to 0.01 degree.
    let ta = t["a_deg"].as_float().unwrap();
    let tb = t["b_deg"].as_float().unwrap();
    assert!(
        (a - ta).abs() < 0.05 && (b - tb).abs() < 0.05,
        "fit ({a}, {b}) truth ({ta}, {tb})"
    );
    // To first order a = r cos(alpha), b = r sin(alpha) (in degrees).
    let r = t["field_r"].as_float().unwrap();
    let alpha = t["spurious_alpha_deg"].as_float().unwrap().to_radians();
    assert!((ta - (r * alpha.cos()).to_degrees()).abs() < 0.05 * r.to_degrees());
    assert!((tb - (r * alpha.sin()).to_degrees()).abs() < 0.05 * r.to_degrees());
}

/// Columns `timeS` and `prDM` of a `.cnv` body, and its `# start_time`.
fn cnv(text: &str) -> (String, Vec<(f64, f64)>) {
    let start = text
        .lines()
        .find_map(|l| l.strip_prefix("# start_time = "))
        .expect("start_time")
        .to_string();
    let body = text.split("*END*").nth(1).expect("*END*");
    let rows = body
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let v: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            (v[0], v[1])
        })
        .collect();
    (start, rows)
}

#[test]
fn ctd_pressure_gives_back_the_package_depth() {
    let mut cruise = Cruise::build(Scenario::Example, 3).unwrap();
    cruise.casts.truncate(2);
    cruise.noise = false;
    let all = files(&cruise);
    let spec = &cruise.casts[0];
    let (start, rows) = cnv(std::str::from_utf8(&all["ctd/001.cnv"]).unwrap());
    assert!(
        start.starts_with(&format!("Aug 20 2018 {:02}:", spec.start.to_civil().hour)),
        "{start}"
    );
    assert!(rows.len() > 600);
    for (t, p) in &rows {
        let depth = -gsw::conversions::z_from_p(*p, spec.lat_deg, 0.0, 0.0);
        // 0.001 dbar of rounding is 1 mm of depth.
        let want = spec.motion.package(*t).depth_m;
        assert!((depth - want).abs() < 2e-3, "t {t}: {depth} vs {want}");
    }
    // The second cast is written as CSV with absolute times.
    let spec = &cruise.casts[1];
    let text = std::str::from_utf8(&all["ctd/002.csv"]).unwrap();
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    assert_eq!(
        lines.next(),
        Some("time,pressure_dbar,temperature_degC,salinity_psu,lat,lon")
    );
    for l in lines.take(2000) {
        let f: Vec<&str> = l.split(',').collect();
        let t = ladcp_units::UtcTime::parse_iso8601(f[0]).unwrap() - spec.start;
        let p: f64 = f[1].parse().unwrap();
        let depth = -gsw::conversions::z_from_p(p, spec.lat_deg, 0.0, 0.0);
        assert!((depth - spec.motion.package(t).depth_m).abs() < 2e-3);
    }
}

#[test]
fn pd0_files_decode_with_no_defect_and_keep_the_clock_offset() {
    let cruise = one_cast(true);
    let all = files(&cruise);
    let cast = cruise.simulate_cast(0).unwrap();
    let decoded = ladcp_rdi::decode(&all["raw/001_dn.000"]);
    assert_eq!(decoded.counts.defects(), 0, "{:?}", decoded.counts);
    assert_eq!(decoded.ensembles.len(), cast.down.len());
    for (d, (e, p)) in decoded
        .ensembles
        .iter()
        .zip(cast.down.iter().zip(&cast.pings))
    {
        assert_eq!(d.variable, e.variable);
        assert_eq!(d.velocity, e.velocity);
        assert_eq!(d.bottom_track, e.bottom_track);
        // LADCP clock minus true time, to the clock's 0.01 s.
        let offset = d.unix_seconds().unwrap() - p.time.0;
        assert!(
            (offset - cruise.casts[0].clock_offset_s).abs() < 0.006,
            "{offset}"
        );
    }
    // Bottom track sees the bottom only in the last 300 m above it.
    let bottom = cruise.casts[0].bottom_depth_m;
    for (d, p) in decoded.ensembles.iter().zip(&cast.pings) {
        let bt = d.bottom_track.as_ref().unwrap();
        let h_true = bottom - p.state.depth_m;
        // The range the instrument's sound speed makes of that height.
        let h = h_true * sound_speed_ratio(&cruise.casts[0], d, p.state.depth_m);
        match bt.range_m() {
            [Some(r1), Some(r2), Some(r3), Some(r4)] => {
                assert!(h_true < 300.0);
                // RDI's BT range is vertical: a tilt t changes one beam's by
                // cos(20)/cos(20 +- t) - 1 (< 5 % for t < 6 degrees), and
                // opposite beams' changes cancel to first order, so their
                // mean stays within 0.5 % (plus the 20 cm range noise).
                for r in [r1, r2, r3, r4] {
                    assert!((r - h).abs() < 0.05 * h + 1.0, "range {r} height {h}");
                }
                let mean = 0.25 * (r1 + r2 + r3 + r4);
                assert!(
                    (mean - h).abs() < 0.005 * h + 0.5,
                    "mean range {mean} height {h}"
                );
            }
            _ => assert!(
                h_true >= 300.0 || h_true <= 2.0,
                "no bottom track at {h_true} m above the bottom"
            ),
        }
    }
}

#[test]
fn sadcp_reads_back_and_is_the_ocean_on_station() {
    let cruise = {
        let mut c = one_cast(false);
        c.casts.truncate(1);
        c
    };
    let all = files(&cruise);
    let nc = ladcp_sadcp::read_codas_nc(&all["sadcp/sadcp.nc"], "sadcp.nc").expect("nc reads");
    let csv = ladcp_sadcp::read_csv(&all["sadcp/sadcp.csv"][..], "sadcp.csv").expect("csv reads");
    assert_eq!(nc.profiles.len(), csv.profiles.len());
    let spec = &cruise.casts[0];
    let mut on_station = 0;
    for (a, b) in nc.profiles.iter().zip(&csv.profiles) {
        assert!((a.time.0 - b.time.0).abs() < 1e-3);
        assert_eq!(a.cells.len(), b.cells.len());
        if a.time.0 - 150.0 > spec.start.0 - 600.0 && a.time.0 + 150.0 < spec.end().0 + 600.0 {
            on_station += 1;
            for c in &a.cells {
                let [u, v] = spec.ocean.velocity(c.depth_m);
                // Rounded to 0.1 mm/s and stored as f32.
                assert!((c.u_m_s - u).abs() < 1e-4 && (c.v_m_s - v).abs() < 1e-4);
            }
        }
    }
    assert!(on_station >= 4);
}

fn nmea_checksum_ok(line: &str) -> bool {
    let Some((body, sum)) = line.trim_start_matches('$').split_once('*') else {
        return false;
    };
    let x = body.bytes().fold(0u8, |a, b| a ^ b);
    u8::from_str_radix(sum.trim(), 16) == Ok(x)
}

#[test]
fn navigation_csv_and_nmea_agree() {
    let cruise = one_cast(true);
    let all = files(&cruise);
    let nmea = std::str::from_utf8(&all["nav/nav.nmea"]).unwrap();
    let csv = std::str::from_utf8(&all["nav/nav.csv"]).unwrap();
    let gga: Vec<&str> = nmea.lines().filter(|l| l.starts_with("$GPGGA")).collect();
    assert!(nmea.lines().all(nmea_checksum_ok));
    let rows: Vec<&str> = csv.lines().skip(2).collect();
    assert_eq!(gga.len(), rows.len());
    for (g, r) in gga.iter().zip(&rows) {
        let f: Vec<&str> = g.split(',').collect();
        let lat = f[2][..2].parse::<f64>().unwrap() + f[2][2..].parse::<f64>().unwrap() / 60.0;
        let lon = -(f[4][..3].parse::<f64>().unwrap() + f[4][3..].parse::<f64>().unwrap() / 60.0);
        let c: Vec<f64> = r.split(',').skip(1).map(|x| x.parse().unwrap()).collect();
        // 1e-5 minutes in NMEA, 1e-6 degrees in CSV.
        assert!((lat - c[0]).abs() < 2e-6 && (lon - c[1]).abs() < 2e-6);
    }
    // GPS noise is 3 m: fixes stay within ~15 m of the true track.
    let spec = &cruise.casts[0];
    let t = spec.start + 300.0;
    let (lat, lon) = cruise.ship_position(t);
    let row = rows
        .iter()
        .find(|r| r.starts_with(&t.to_iso8601()))
        .expect("a fix at 5 minutes into the cast");
    let c: Vec<f64> = row.split(',').skip(1).map(|x| x.parse().unwrap()).collect();
    let dy = (c[0] - lat) * 111_195.0;
    let dx = (c[1] - lon) * 111_195.0 * lat.to_radians().cos();
    assert!(dx.hypot(dy) < 15.0, "{dx} {dy}");
}

#[test]
fn cruise_toml_names_every_file_written() {
    let cruise = Cruise::build(Scenario::Example, 1).unwrap();
    let mut c = cruise.clone();
    c.casts.truncate(3);
    let all = files(&c);
    let toml: toml::Table =
        toml::from_str(std::str::from_utf8(&all["cruise.toml"]).unwrap()).unwrap();
    for key in ["nav", "sadcp"] {
        let p = toml[key]["path"].as_str().unwrap();
        assert!(all.contains_key(p), "{p}");
    }
    let casts = toml["cast"].as_array().unwrap();
    assert_eq!(casts.len(), 3);
    for cast in casts {
        for key in ["down", "ctd"] {
            let p = cast[key].as_str().unwrap();
            assert!(all.contains_key(p), "{p}");
        }
    }
    // Deterministic: the same seed gives the same bytes.
    assert_eq!(files(&c), all);
}

#[test]
fn another_noise_seed_draws_the_same_cruise_with_other_noise() {
    let a = one_cast(true);
    let mut b = a.clone();
    b.noise_seed = a.seed + 1;
    let (ca, cb) = (a.simulate_cast(0).unwrap(), b.simulate_cast(0).unwrap());
    // The same package, ocean and compass: every ping's truth is equal ...
    assert_eq!(ca.pings.len(), cb.pings.len());
    for (p, q) in ca.pings.iter().zip(&cb.pings) {
        assert_eq!(p.state.heading_deg, q.state.heading_deg);
        assert_eq!(p.measured_heading_deg, q.measured_heading_deg);
    }
    assert_eq!(ca.harmonic.sinusoid.a_deg, cb.harmonic.sinusoid.a_deg);
    // ... the recorded headings (0.3 degree of compass noise) are not.
    let differ = ca
        .down
        .iter()
        .zip(&cb.down)
        .filter(|(x, y)| x.variable.heading_cdeg != y.variable.heading_cdeg)
        .count();
    assert!(differ > ca.down.len() / 2, "{differ} of {}", ca.down.len());
    // The truth names the noise seed only where it differs from the seed.
    let truth = |c: &Cruise| String::from_utf8(files(c)["truth/truth.toml"].clone()).unwrap();
    assert!(!truth(&a).contains("noise_seed"));
    assert!(truth(&b).contains(&format!("noise_seed = {}", a.seed + 1)));
}
