//! The scenarios real cruises need (`field-change`, `high-latitude`,
//! `heading-patterns`, `uplooker`), each checked against physics worked out
//! here: the field the compass sees, IGRF's horizontal intensity along the
//! track, the heading coverage of each pattern, the uplooker's mounting.

use std::collections::BTreeMap;

use ladcp_compass::geomagnetic_field;
use ladcp_sim::model::{Winch, WinchPlan};
use ladcp_sim::{CastSpec, Cruise, Scenario};

fn wrap_180(x: f64) -> f64 {
    (x + 180.0).rem_euclid(360.0) - 180.0
}

fn build(s: Scenario) -> Cruise {
    Cruise::build(s, Scenario::DEFAULT_SEED).expect("scenario builds")
}

/// A 150 m deep cast instead of the drawn one (the heading physics does not
/// depend on depth; debug-build tests stay short), without noise.
fn shallow(cruise: &mut Cruise) {
    cruise.noise = false;
    for c in &mut cruise.casts {
        c.motion.winch = Winch::new(&WinchPlan {
            surface_depth_m: 3.0,
            soak_depth_m: 10.0,
            soak_s: 30.0,
            max_depth_m: 150.0,
            down_m_s: 1.0,
            up_m_s: 1.0,
            bottom_stop_s: 30.0,
            ramp_s: 10.0,
        });
    }
}

fn horizontal_nt(c: &CastSpec) -> (f64, f64) {
    let f = geomagnetic_field(c.lat_deg, c.lon_deg, 0.0, c.start.decimal_year()).expect("igrf");
    (f.horizontal_nt, f.declination_deg)
}

/// The heading a compass reads when its forward axis points to true
/// heading `heading_deg` and a field of `s_nt` at `alpha_deg` from that
/// axis adds to the earth's (horizontal `h_nt`, declination `decl_deg`):
/// the direction of the sum in the instrument frame (forward, starboard).
fn reads(heading_deg: f64, decl_deg: f64, h_nt: f64, s_nt: f64, alpha_deg: f64) -> f64 {
    let hm = (heading_deg - decl_deg).to_radians();
    let a = alpha_deg.to_radians();
    let forward = h_nt * hm.cos() + s_nt * a.cos();
    let starboard = -h_nt * hm.sin() + s_nt * a.sin();
    (-starboard).atan2(forward).to_degrees()
}

/// The largest difference of a cast's PD0 headings (down, or up with its
/// mounting) from what [`reads`] gives with the cast's field.
fn worst_heading_miss(cruise: &Cruise, i: usize, up: bool, mount_deg: f64) -> f64 {
    let spec = &cruise.casts[i];
    let (h, decl) = horizontal_nt(spec);
    let out = cruise.simulate_cast(i).expect("cast simulates");
    let (ens, pings) = if up {
        (out.up.expect("an uplooker"), out.up_pings)
    } else {
        (out.down, out.pings)
    };
    assert!(!ens.is_empty());
    ens.iter()
        .zip(&pings)
        .map(|(e, p)| {
            let want = reads(
                p.state.heading_deg + mount_deg,
                decl,
                h,
                spec.spurious_nt,
                spec.spurious_alpha_deg - mount_deg,
            );
            wrap_180(e.heading_deg() - want).abs()
        })
        .fold(0.0, f64::max)
}

#[test]
fn field_change_magnetises_a_part_and_swaps_the_battery_before_cast_9() {
    let mut cruise = build(Scenario::FieldChange);
    assert_eq!(cruise.casts.len(), 16);
    assert!(
        cruise.casts.iter().all(|c| c.group == 0),
        "one compass group"
    );
    let (h0, _) = horizontal_nt(&cruise.casts[0]);
    // The field stated in docs/sim.md, summed here as vectors (forward,
    // starboard) in units of H0: before the swap 0.3 at 50 degrees, after it
    // 0.15 at 250; plus a part growing by 0.02 per cast at 140 degrees.
    let xy = |s: f64, a: f64| [s * a.to_radians().cos(), s * a.to_radians().sin()];
    let mut vectors = Vec::new();
    for (i, c) in cruise.casts.iter().enumerate() {
        let base = if i < 8 {
            xy(0.3, 50.0)
        } else {
            xy(0.15, 250.0)
        };
        let part = xy(0.02 * i as f64, 140.0);
        let want = [base[0] + part[0], base[1] + part[1]];
        let got = xy(c.spurious_nt / h0, c.spurious_alpha_deg);
        // The simulator takes H0 at the cruise start, ten minutes before
        // the first cast: secular variation changes H by far less than 1e-6.
        assert!(
            (got[0] - want[0]).abs() < 1e-6 && (got[1] - want[1]).abs() < 1e-6,
            "cast {}: {got:?} vs {want:?}",
            c.id
        );
        vectors.push(got);
    }
    // Where the field changes: by 0.02 H0 from cast to cast, except at the swap.
    for (i, w) in vectors.windows(2).enumerate() {
        let step = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
        if i + 1 == 8 {
            assert!(step > 0.3, "swap step {step}");
        } else {
            assert!(
                (step - 0.02).abs() < 1e-6,
                "step {step} after cast {}",
                i + 1
            );
        }
    }
    // Strength and direction both change: r from about 0.18 to 0.33, the
    // direction over more than 100 degrees.
    let s: Vec<f64> = cruise.casts.iter().map(|c| c.spurious_nt / h0).collect();
    let smax = s.iter().copied().fold(0.0, f64::max);
    let smin = s.iter().copied().fold(1.0, f64::min);
    assert!(smax / smin > 1.7, "strength {smin}..{smax}");
    let turn = wrap_180(cruise.casts[15].spurious_alpha_deg - cruise.casts[0].spurious_alpha_deg);
    assert!(turn.abs() > 100.0, "turned {turn}");
    // And the compass reads that cast's field, on both sides of the swap.
    shallow(&mut cruise);
    for i in [7, 8] {
        let miss = worst_heading_miss(&cruise, i, false, 0.0);
        // The PD0 heading is stored in 0.01 degree.
        assert!(miss <= 0.005 + 1e-9, "cast {i}: {miss} deg");
    }
}

#[test]
fn high_latitude_carries_one_field_to_r_0_9() {
    let mut cruise = build(Scenario::HighLatitude);
    let s0 = cruise.casts[0].spurious_nt;
    let mut r = Vec::new();
    for c in &cruise.casts {
        assert_eq!(c.spurious_nt, s0, "one constant field");
        assert_eq!(c.spurious_alpha_deg, cruise.casts[0].spurious_alpha_deg);
        let (h, _) = horizontal_nt(c);
        r.push(c.spurious_nt / h);
    }
    // S is set to 0.3 H at the first station at the cruise start (ten
    // minutes before the first cast; secular variation is far below 1e-6).
    assert!((r[0] - 0.3).abs() < 1e-6, "r {r:?}");
    // H falls towards the magnetic pole: r grows along the track to about
    // 0.9 (the brief's range 0.3 to 0.9; IGRF-14 at the track's end).
    assert!(r.windows(2).all(|w| w[1] > w[0]), "r {r:?}");
    let last = r[r.len() - 1];
    assert!((0.85..0.95).contains(&last), "r at the end {last}");
    // At r = 0.9 the compass errs by up to asin(0.9) = 64 degrees, and
    // still reads the sum of the two fields.
    shallow(&mut cruise);
    let n = cruise.casts.len();
    let miss = worst_heading_miss(&cruise, n - 1, false, 0.0);
    assert!(miss <= 0.005 + 1e-9, "{miss} deg");
    let out = cruise.simulate_cast(n - 1).unwrap();
    let worst = out
        .pings
        .iter()
        .map(|p| wrap_180(p.magnetic_heading_deg - p.measured_heading_deg).abs())
        .fold(0.0, f64::max);
    assert!(worst > 55.0, "largest error {worst}");
}

/// True headings of a cast's pattern every 1.3 s (the ping interval).
fn headings(c: &CastSpec) -> Vec<f64> {
    let n = (c.motion.duration_s() / 1.3) as usize;
    (0..n)
        .map(|k| c.motion.heading.heading_deg(1.3 * k as f64))
        .collect()
}

#[test]
fn heading_patterns_give_uniform_spin_narrow_vane_and_random_walk_wander() {
    let cruise = build(Scenario::HeadingPatterns);
    let mut count = BTreeMap::new();
    let mut steps = Vec::new();
    for c in &cruise.casts {
        let p = &c.motion.heading;
        *count.entry(p.kind).or_insert(0) += 1;
        let h = headings(c);
        match p.kind {
            "spin" => {
                // 1-5 min per turn over casts of more than 50 min: at least
                // 10 turns, so each 30-degree sector holds 1/12 of the pings
                // within an incomplete turn's share (1/10) plus the wobble.
                let mut bins = [0usize; 12];
                for x in &h {
                    bins[(x / 30.0) as usize % 12] += 1;
                }
                for b in bins {
                    let f = b as f64 / h.len() as f64;
                    assert!(
                        (f - 1.0 / 12.0).abs() < 0.5 / 12.0,
                        "cast {} {bins:?}",
                        c.id
                    );
                }
            }
            "vane" => {
                // Two harmonics of at most 20 degrees each about the heading
                // they oscillate around (the start heading minus their value
                // at 0): never more than 40 degrees from it.
                let centre = p.start_deg - p.harmonics.iter().map(|x| x.value(0.0)).sum::<f64>();
                for x in &h {
                    assert!(wrap_180(x - centre).abs() <= 40.0 + 1e-9, "cast {}", c.id);
                }
            }
            "wander" => {
                assert!(p.harmonics.is_empty() && p.rate_deg_s == 0.0);
                assert_eq!(p.walk_step_s, 20.0);
                // The walk covers the whole cast and starts at the start heading.
                assert!(p.walk_step_s * (p.walk_deg.len() - 1) as f64 >= c.motion.duration_s());
                assert!((p.heading_deg(0.0) - p.start_deg).abs() < 1e-9);
                for (k, w) in p.walk_deg.windows(2).enumerate().take(20) {
                    // At a knot the heading is start + walk; half way, the mean.
                    let t = 20.0 * k as f64;
                    let at = p.heading_deg(t);
                    assert!(wrap_180(at - p.start_deg - w[0]).abs() < 1e-9);
                    let mid = p.heading_deg(t + 10.0);
                    assert!(wrap_180(mid - p.start_deg - 0.5 * (w[0] + w[1])).abs() < 1e-9);
                }
                steps.extend(p.walk_deg.windows(2).map(|w| w[1] - w[0]));
            }
            other => panic!("pattern {other}"),
        }
    }
    assert_eq!(count.get("spin"), Some(&6));
    assert_eq!(count.get("vane"), Some(&6));
    assert_eq!(count.get("wander"), Some(&6));
    // The walk's steps: mean 0, standard deviation 9 degrees. Over n > 800
    // steps the sample standard deviation is within 9/sqrt(2n) < 0.23 degree
    // (1 sigma) and the mean within 9/sqrt(n) < 0.32: 4 sigma bounds.
    let n = steps.len() as f64;
    assert!(n > 800.0, "{n} steps");
    let mean = steps.iter().sum::<f64>() / n;
    let sd = (steps.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    assert!(mean.abs() < 1.3, "mean step {mean}");
    assert!((sd - 9.0).abs() < 0.9, "step sd {sd}");
}

#[test]
fn uplooker_sees_the_same_package_field_from_its_mounting() {
    let mut cruise = build(Scenario::Uplooker);
    let mount = cruise.up.as_ref().expect("an uplooker").mount_deg;
    assert_eq!(mount, 45.0);
    let with: Vec<bool> = cruise.casts.iter().map(|c| c.uplooker).collect();
    assert_eq!(with.iter().filter(|&&x| x).count(), 10, "{with:?}");
    cruise.casts.truncate(3);
    shallow(&mut cruise);
    // Down: the field at alpha from the package's forward axis. Up: the
    // same field at alpha - 45 from its own forward axis, which points 45
    // degrees clockwise of the package's.
    assert!(worst_heading_miss(&cruise, 0, false, 0.0) <= 0.005 + 1e-9);
    assert!(worst_heading_miss(&cruise, 0, true, mount) <= 0.005 + 1e-9);
    // So, as a function of its own measured heading, the uplooker's error is
    // the downlooker's 45 degrees on: A sin(H - 45) + B cos(H - 45).
    let out = cruise.simulate_cast(0).unwrap();
    let (a, b) = (out.harmonic.sinusoid.a_deg, out.harmonic.sinusoid.b_deg);
    let up = out.up_harmonic.expect("uplooker harmonic").sinusoid;
    let m = mount.to_radians();
    // Both are 720-point trapezoid integrals of the same curve shifted by
    // a whole number of points (45 degrees = 90 points): equal to rounding.
    assert!((up.a_deg - (a * m.cos() + b * m.sin())).abs() < 1e-6);
    assert!((up.b_deg - (b * m.cos() - a * m.sin())).abs() < 1e-6);
    // Cast 3 has no uplooker: no file, no `up` key, no uplooker truth.
    assert!(cruise.simulate_cast(2).unwrap().up.is_none());
    let mut all = BTreeMap::new();
    cruise
        .write_files(&mut |name, bytes| {
            all.insert(name.to_string(), bytes.to_vec());
            Ok(())
        })
        .unwrap();
    let toml: toml::Table = toml::from_str(std::str::from_utf8(&all["cruise.toml"]).unwrap())
        .expect("cruise.toml parses");
    let casts = toml["cast"].as_array().unwrap();
    let ups: Vec<bool> = casts.iter().map(|c| c.get("up").is_some()).collect();
    assert_eq!(ups, [true, true, false]);
    assert!(all.contains_key("raw/001_up.000") && !all.contains_key("raw/003_up.000"));
    let truth: toml::Table =
        toml::from_str(std::str::from_utf8(&all["truth/truth.toml"]).unwrap()).unwrap();
    let t = truth["cast"].as_array().unwrap();
    assert_eq!(t[0]["up_mount_deg"].as_float(), Some(45.0));
    assert!(t[2].get("up_mount_deg").is_none() && t[2].get("up_a_deg").is_none());
}
