//! The real casts in shared/data/casts: physics that can be checked against
//! independent readings (the data README's bottom depths and positions, the
//! CTD's own pressure record, the cruise's shipboard ADCP).

use ladcp_compass::NoCorrection;
use ladcp_io::ctd::{CtdSeries, read_ctd};
use ladcp_io::nav::{NavSeries, read_nav};
use ladcp_shear::{
    CastError, CastInputs, CastResult, CastWarning, Config, EditConfig, InversionConfig, LogEvent,
    Looking, ProcessingConfig, Profile, ProfileKind, Referencing, ResponseSpec, heading_response,
    invert, process_cast,
};
use ladcp_units::UtcTime;

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data/casts/");

fn pd0(path: &str) -> Vec<ladcp_rdi::Ensemble> {
    ladcp_rdi::decode_file(std::path::Path::new(&format!("{DATA}{path}")))
        .expect("pd0 file")
        .ensembles
}

fn ctd(path: &str) -> CtdSeries {
    let bytes = std::fs::read(format!("{DATA}{path}")).expect("ctd file");
    read_ctd(&bytes, path).expect("ctd parses")
}

fn nav(path: &str) -> NavSeries {
    let bytes = std::fs::read(format!("{DATA}{path}")).expect("nav file");
    read_nav(&bytes, path).expect("nav parses")
}

/// The decoded files of one cast.
pub struct Files {
    pub down: Vec<ladcp_rdi::Ensemble>,
    pub up: Vec<ladcp_rdi::Ensemble>,
    pub ctd: CtdSeries,
}

pub fn ab1705() -> Files {
    Files {
        down: pd0("AB1705_004/AB1705_004_01m.000"),
        up: pd0("AB1705_004/AB1705_004_01s.000"),
        ctd: ctd("AB1705_004/AB1705_time_004.cnv"),
    }
}

fn test_cast() -> Files {
    Files {
        down: pd0("TEST_CAST_004/TEST_CAST_004_01m.000"),
        up: pd0("TEST_CAST_004/TEST_CAST_004_01s.000"),
        ctd: ctd("TEST_CAST_004/TEST_CAST_time_004.cnv"),
    }
}

fn inputs<'a>(f: &'a Files, nav: Option<&'a NavSeries>) -> CastInputs<'a> {
    CastInputs {
        down: &f.down,
        up: Some(&f.up),
        ctd: Some(&f.ctd),
        nav,
        correction: &NoCorrection,
        reference: &[],
    }
}

fn run(f: &Files, nav: Option<&NavSeries>) -> CastResult {
    process_cast(&inputs(f, nav), &Config::default()).expect("cast processes")
}

fn finite(p: &Profile) -> bool {
    p.u_m_s
        .iter()
        .chain(&p.v_m_s)
        .chain(&p.u_err_m_s)
        .chain(&p.v_err_m_s)
        .all(|x| x.is_finite())
}

/// RMS over common depths of the vector difference, per component, m/s.
fn rms_diff(a: &Profile, b: &Profile, max_depth_m: f64) -> f64 {
    let (mut ss, mut n) = (0.0, 0);
    for (k, &z) in a.depth_m.iter().enumerate() {
        if z > max_depth_m {
            continue;
        }
        if let Some(j) = b.depth_m.iter().position(|&y| (y - z).abs() < 1e-6) {
            ss += (a.u_m_s[k] - b.u_m_s[j]).powi(2) + (a.v_m_s[k] - b.v_m_s[j]).powi(2);
            n += 1;
        }
    }
    assert!(n > 10, "too few common cells");
    (ss / (2 * n) as f64).sqrt()
}

fn ctd_max_depth_m(c: &CtdSeries, lat: f64) -> f64 {
    let p = c.pressure_dbar.iter().copied().fold(f64::MIN, f64::max);
    -gsw::conversions::z_from_p(p, lat, 0.0, 0.0)
}

// AB1705 004: the README gives the bottom at about 704 m and the position
// about 26.34 N 78.71 W. Checked: the clock offset is found with a high
// correlation; bottom track is used and sees the bottom within 15 m of the
// README's depth (a sounding, not our number); the package depth reaches
// the CTD's own deepest pressure; the profile is complete to within a cell
// of that depth; down- and up-cast profiles agree within a few cm/s.
#[test]
fn ab1705_004_complete_profile_to_the_bottom() {
    let f = ab1705();
    let r = run(&f, None);
    let est = r
        .clock
        .estimate
        .as_ref()
        .expect("offset estimated, not configured");
    assert!(est.correlation > 0.9, "lag correlation {}", est.correlation);
    let s = &r.summary;
    assert!(
        (s.lat_deg - 26.34).abs() < 0.05 && (s.lon_deg + 78.71).abs() < 0.05,
        "{s:?}"
    );
    let bottom = s.bottom_depth_m.expect("bottom seen");
    assert!((bottom - 704.0).abs() < 15.0, "bottom {bottom}");
    assert!((s.max_depth_m - ctd_max_depth_m(&f.ctd, s.lat_deg)).abs() < 2.0);
    // Florida Straits / Bahamas: declination 6 to 9 degrees west in 2017.
    assert!(
        (-9.0..-6.0).contains(&s.declination_deg),
        "{}",
        s.declination_deg
    );
    let inv = &r.profiles.inversion;
    assert_eq!(
        inv.diagnostics.referencing,
        Referencing::Navigation { bottom_track: true }
    );
    assert!(inv.diagnostics.n_bottom_track_rows > 100);
    let c = r.final_profile();
    assert!(finite(c) && finite(&inv.down) && finite(&inv.up));
    let dz = c.depth_m[1] - c.depth_m[0];
    assert!(
        c.depth_m[0] < 2.0 * dz,
        "profile starts at {}",
        c.depth_m[0]
    );
    assert!(
        *c.depth_m.last().unwrap() >= s.max_depth_m - dz,
        "profile ends at {:?}",
        c.depth_m.last()
    );
    let du = rms_diff(&inv.down, &inv.up, f64::INFINITY);
    let sh = rms_diff(c, &r.profiles.shear, f64::INFINITY);
    assert!(
        r.profiles.mask.counts.bottom_track_rejected > 0,
        "a false bottom near the surface is rejected"
    );
    let bt = r
        .bottom_track_profile
        .as_ref()
        .expect("bottom-track profile");
    let btd = rms_diff(c, bt, f64::INFINITY);
    eprintln!(
        "AB1705_004: lag {:.2} s (r = {:.3}), bottom {bottom:.0} m, down-up rms {du:.3} m/s, inverse-shear rms {sh:.3} m/s, inverse-bt rms {btd:.3} m/s ({} cells)",
        r.summary.clock_offset_s,
        est.correlation,
        bt.depth_m.len()
    );
    // A few cm/s: the up-cast samples the water 30 to 60 minutes after the
    // down-cast; single-cast LADCP accuracy is about 3 to 5 cm/s.
    assert!(du < 0.05, "down-up rms {du}");
    assert!(sh < 0.05, "inverse-shear rms {sh}");
    // The bottom-track profile is an independent estimate near the bottom
    // (package velocity from bottom track instead of the inversion).
    assert!(btd < 0.03, "inverse-bt rms {btd}");
}

/// SADCP cell means (depth, u, v) over the profiles inside the interval.
fn sadcp_mean(start: UtcTime, end: UtcTime) -> Vec<(f64, f64, f64)> {
    let text = std::fs::read_to_string(format!("{DATA}TEST_CAST_004/WS1501_sadcp.csv"))
        .expect("sadcp csv");
    let mut acc: Vec<(f64, f64, f64, usize)> = Vec::new();
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).expect("column");
    let (ct, cz, cu, cv) = (col("time"), col("depth_m"), col("u_m_s"), col("v_m_s"));
    for l in lines {
        let f: Vec<&str> = l.split(',').collect();
        let t = UtcTime::parse_iso8601(f[ct]).expect("time");
        if t.0 < start.0 || t.0 > end.0 {
            continue;
        }
        let (z, u, v): (f64, f64, f64) = (
            f[cz].parse().unwrap(),
            f[cu].parse().unwrap_or(f64::NAN),
            f[cv].parse().unwrap_or(f64::NAN),
        );
        if !(u.is_finite() && v.is_finite()) {
            continue;
        }
        match acc.iter_mut().find(|a| a.0 == z) {
            Some(a) => {
                a.1 += u;
                a.2 += v;
                a.3 += 1;
            }
            None => acc.push((z, u, v, 1)),
        }
    }
    acc.iter()
        .map(|a| (a.0, a.1 / a.3 as f64, a.2 / a.3 as f64))
        .collect()
}

/// Mean magnitude of the vector difference from the SADCP over the cast
/// (5-minute profiles averaged), upper 400 m, and the cells compared.
fn sadcp_difference(r: &CastResult) -> (f64, usize) {
    let sadcp = sadcp_mean(r.summary.start_time, r.summary.end_time);
    let (mut sum, mut nn) = (0.0, 0);
    for &(z, u, v) in &sadcp {
        if z > 400.0 {
            continue;
        }
        if let Some((lu, lv)) = r.final_profile().at(z) {
            sum += (lu - u).hypot(lv - v);
            nn += 1;
        }
    }
    assert!(nn >= 20, "{nn} cells compared");
    (sum / nn as f64, nn)
}

// TEST_CAST_004 (WS1501 FS04, Florida Current): with navigation and without
// any (bottom track alone), the lag is found in the heave windows, the
// Florida Current is strongly northward near the surface and weakens with
// depth, the two referencings agree, and the profile matches the cruise's
// shipboard ADCP (not used as a constraint) in the upper 400 m.
#[test]
fn test_cast_004_florida_current_with_and_without_navigation() {
    let f = test_cast();
    let n = nav("TEST_CAST_004/WS1501_nav.csv");
    let with = run(&f, Some(&n));
    let without = run(&f, None);
    let est = with.clock.estimate.as_ref().expect("estimated");
    assert!(est.correlation > 0.9 && est.n_windows_used >= 3, "{est:?}");
    assert_eq!(
        with.profiles.inversion.diagnostics.referencing,
        Referencing::Navigation { bottom_track: true }
    );
    assert_eq!(
        without.profiles.inversion.diagnostics.referencing,
        Referencing::BottomTrack
    );
    assert!(
        without
            .log
            .iter()
            .any(|e| matches!(e, LogEvent::Declination { .. }))
    );
    let bottom = with.summary.bottom_depth_m.expect("bottom seen");
    assert!((bottom - 653.0).abs() < 15.0, "bottom {bottom}");
    let c = with.final_profile();
    assert!(finite(c));
    let dz = c.depth_m[1] - c.depth_m[0];
    assert!(*c.depth_m.last().unwrap() >= with.summary.max_depth_m - dz);
    let (u100, v100) = c.at(100.0).expect("100 m in profile");
    let (_, v500) = c.at(500.0).expect("500 m in profile");
    assert!(v100 > 0.8 && u100.abs() < 0.3, "at 100 m: {u100} {v100}");
    assert!(
        v100 - v500 > 0.3,
        "northward flow weakens with depth: {v100} vs {v500}"
    );

    let nav_vs_bt = rms_diff(c, without.final_profile(), f64::INFINITY);
    let du = rms_diff(
        &with.profiles.inversion.down,
        &with.profiles.inversion.up,
        f64::INFINITY,
    );

    let (mean_diff, nn) = sadcp_difference(&with);
    eprintln!(
        "TEST_CAST_004: lag {:.2} s (r = {:.3}, {} windows), bottom {bottom:.0} m, v(100 m) {v100:.2} m/s, nav vs bt-only rms {nav_vs_bt:.4} m/s, down-up rms {du:.3} m/s, |LADCP - SADCP| mean {mean_diff:.3} m/s over {nn} cells",
        with.summary.clock_offset_s, est.correlation, est.n_windows_used
    );
    // Both referencings are valid over the whole cast (bottom track reached
    // every cell through the package velocities): within 2 cm/s.
    assert!(nav_vs_bt < 0.02, "{nav_vs_bt}");
    assert!(du < 0.06, "down-up rms {du}");
    // LADCP-SADCP agreement of 3-5 cm/s is typical; 10 cm/s allows for the
    // SADCP's 5-minute, 10 m averages in a 1.2 m/s jet.
    assert!(mean_diff < 0.10, "mean vector difference {mean_diff}");
}

// On a real cast the linear response equals the full reprocess (same mask)
// at a large sinusoidal correction, to 1e-9 m/s.
#[test]
fn response_equals_reprocess_on_a_real_cast() {
    let f = ab1705();
    let r = run(&f, None);
    let cfg = InversionConfig::default();
    let resp = heading_response(&r.cast, &r.profiles.mask, &cfg, &ResponseSpec::default())
        .expect("response");
    let (a, b) = (-50.0f64, 45.0f64);
    let decl = r.summary.declination_deg;
    let h_err = |h: f64| a * h.to_radians().sin() + b * h.to_radians().cos();
    let deltas = ladcp_shear::Deltas::from_fn(&r.cast, decl, |h| h_err(h.heading_deg));
    let delta_rad: Vec<f64> = resp
        .entries()
        .iter()
        .map(|e| (decl + h_err(e.heading_deg)).to_radians())
        .collect();
    let k = resp.cells().len();
    let mut y = vec![0.0; 2 * k];
    resp.evaluate(&delta_rad, &mut y);
    let full = invert(&r.cast, &r.profiles.mask, &deltas, &cfg).expect("reprocess");
    assert!(resp.entries().iter().any(|e| e.looking == Looking::Up));
    for (o, cell) in resp.cells().iter().enumerate() {
        let p = if cell.kind == ProfileKind::Down {
            &full.down
        } else {
            &full.up
        };
        let j = p
            .depth_m
            .iter()
            .position(|&z| (z - cell.depth_m).abs() < 1e-9)
            .expect("cell");
        assert!((y[o] - p.u_m_s[j]).abs() < 1e-9 && (y[k + o] - p.v_m_s[j]).abs() < 1e-9);
    }
}

// Bad input gives a clear error or a documented fallback, never a panic or
// NaN: the uplooker's file given as the downlooker's; a clock offset that
// leaves no CTD overlap; CTD pressure spikes; a navigation gap.
#[test]
fn bad_inputs_error_or_fall_back() {
    let f = test_cast();
    let swapped = CastInputs {
        down: &f.up,
        ..inputs(&f, None)
    };
    assert!(matches!(
        process_cast(&swapped, &Config::default()),
        Err(CastError::Orientation {
            head: Looking::Down,
            ..
        })
    ));

    let far = Config {
        processing: ProcessingConfig {
            clock_offset_s: Some(86_400.0),
            ..ProcessingConfig::default()
        },
        ..Config::default()
    };
    let e = process_cast(&inputs(&f, None), &far).err();
    assert!(matches!(e, Some(CastError::NoCtdOverlap { .. })), "{e:?}");

    // Spikes of +80 dbar in 1 % of the scans: removed by the despiking of
    // the lag and the running median of the depth; the profile stays within
    // 2 cm/s of the clean one.
    let clean = run(&f, None);
    let mut spiky = Files {
        down: f.down.clone(),
        up: f.up.clone(),
        ctd: f.ctd.clone(),
    };
    for p in spiky.ctd.pressure_dbar.iter_mut().step_by(97) {
        *p += 80.0;
    }
    let r = run(&spiky, None);
    assert!(finite(r.final_profile()));
    let d = rms_diff(clean.final_profile(), r.final_profile(), f64::INFINITY);
    assert!(d < 0.02, "spikes changed the profile by {d}");

    // Navigation ending before the cast does: referenced by bottom track,
    // and the log says so.
    let mut short = nav("TEST_CAST_004/WS1501_nav.csv");
    let cut = short
        .time
        .partition_point(|t| t.0 < clean.summary.start_time.0 + 600.0);
    short.time.truncate(cut);
    short.lat_deg.truncate(cut);
    short.lon_deg.truncate(cut);
    let r = run(&f, Some(&short));
    assert_eq!(
        r.profiles.inversion.diagnostics.referencing,
        Referencing::BottomTrack
    );
    assert!(
        r.log
            .iter()
            .any(|e| matches!(e, LogEvent::NavigationUnusable { .. })),
        "{:?}",
        r.log
    );
    assert!(finite(r.final_profile()));
    let _ = EditConfig::default();
}

// Without a CTD the package depth comes from the integrated vertical
// velocity, closed at the surface at both ends. TEST_CAST_004 with its
// navigation and no CTD: the deepest point agrees with the CTD's within 5 %
// (the error of integrating w over 35 minutes), and the profile with the
// CTD's within 5 cm/s RMS over the common cells.
#[test]
fn test_cast_004_without_ctd() {
    let f = test_cast();
    let n = nav("TEST_CAST_004/WS1501_nav.csv");
    let with_ctd = run(&f, Some(&n));
    let no_ctd = CastInputs {
        ctd: None,
        ..inputs(&f, Some(&n))
    };
    let r = process_cast(&no_ctd, &Config::default()).expect("processes without a CTD");
    let zmax = ctd_max_depth_m(&f.ctd, 27.0);
    let d = (r.summary.max_depth_m - zmax).abs();
    let rms = rms_diff(with_ctd.final_profile(), r.final_profile(), f64::INFINITY);
    eprintln!(
        "TEST_CAST_004 without CTD: max depth {:.0} m (CTD {zmax:.0} m), rms vs with CTD {rms:.3} m/s",
        r.summary.max_depth_m
    );
    assert!(
        d < 0.05 * zmax,
        "max depth {} vs {zmax}",
        r.summary.max_depth_m
    );
    assert!(finite(r.final_profile()));
    assert!(rms < 0.05, "{rms}");
}

// With neither navigation nor bottom track the cast gets a relative
// profile only, flagged as such in the diagnostics and the log; its shape
// (minus the depth mean) is that of the referenced profile.
#[test]
fn test_cast_004_relative_profile_without_navigation_or_bottom_track() {
    let f = test_cast();
    let referenced = run(&f, None);
    let mut cfg = Config::default();
    cfg.editing.use_bottom_track = false;
    let r = process_cast(&inputs(&f, None), &cfg).expect("processes");
    assert_eq!(
        r.profiles.inversion.diagnostics.referencing,
        Referencing::Relative
    );
    assert_eq!(r.profiles.shear_referencing, Referencing::Relative);
    assert!(
        r.log
            .iter()
            .any(|e| e.warning() == Some(CastWarning::RelativeOnly))
    );
    assert!(finite(r.final_profile()));
    let demean = |p: &Profile| {
        let n = p.u_m_s.len() as f64;
        let (mu, mv) = (
            p.u_m_s.iter().sum::<f64>() / n,
            p.v_m_s.iter().sum::<f64>() / n,
        );
        Profile {
            u_m_s: p.u_m_s.iter().map(|u| u - mu).collect(),
            v_m_s: p.v_m_s.iter().map(|v| v - mv).collect(),
            ..p.clone()
        }
    };
    let d = rms_diff(
        &demean(referenced.final_profile()),
        &demean(r.final_profile()),
        f64::INFINITY,
    );
    assert!(d < 0.02, "shape differs by {d}");
}
// Navigation alone (bottom track switched off) against bottom track alone
// (no navigation): two independent referencings of the same cast. Each
// should fix the depth mean to a few cm/s (GPS positions 5 minutes apart
// and a few tens of metres off over a 2000 s cast; bottom track over the
// 300 ensembles near the bottom), so they must agree within 4 cm/s RMS;
// the SADCP, not used as a constraint, is a third, independent judge.
// On AB1705_004 (CTD positions every scan) navigation alone must agree with
// navigation plus bottom track within 2 cm/s.
#[test]
fn navigation_alone_and_bottom_track_alone_agree() {
    let f = test_cast();
    let n = nav("TEST_CAST_004/WS1501_nav.csv");
    let bt_only = run(&f, None);
    let mut cfg = Config::default();
    cfg.editing.use_bottom_track = false;
    let nav_only = process_cast(&inputs(&f, Some(&n)), &cfg).expect("processes");
    assert_eq!(
        nav_only.profiles.inversion.diagnostics.referencing,
        Referencing::Navigation {
            bottom_track: false
        }
    );
    let d = rms_diff(
        bt_only.final_profile(),
        nav_only.final_profile(),
        f64::INFINITY,
    );
    let (s_bt, _) = sadcp_difference(&bt_only);
    let (s_nav, _) = sadcp_difference(&nav_only);
    eprintln!(
        "TEST_CAST_004: nav-only vs bt-only rms {d:.4} m/s; |LADCP - SADCP| bt-only {s_bt:.3}, nav-only {s_nav:.3} m/s"
    );
    assert!(d < 0.04, "{d}");
    assert!(s_nav < 0.10 && s_bt < 0.10);

    let f = ab1705();
    let both = run(&f, None);
    let nav_only = process_cast(&inputs(&f, None), &cfg).expect("processes");
    let d = rms_diff(
        both.final_profile(),
        nav_only.final_profile(),
        f64::INFINITY,
    );
    eprintln!("AB1705_004: nav-only vs nav+bt rms {d:.4} m/s");
    assert!(d < 0.02, "{d}");
}

/// Mean magnitude of the vector difference SADCP - LADCP over the cast
/// (5-minute profiles averaged), upper 400 m, and its mean per component
/// (east, north), m/s.
fn sadcp_offset(r: &CastResult) -> (f64, (f64, f64)) {
    let sadcp = sadcp_mean(r.summary.start_time, r.summary.end_time);
    let (mut sum, mut su, mut sv, mut nn) = (0.0, 0.0, 0.0, 0);
    for &(z, u, v) in &sadcp {
        if z > 400.0 {
            continue;
        }
        if let Some((lu, lv)) = r.final_profile().at(z) {
            sum += (u - lu).hypot(v - lv);
            su += u - lu;
            sv += v - lv;
            nn += 1;
        }
    }
    assert!(nn >= 20, "{nn} cells compared");
    let n = nn as f64;
    (sum / n, (su / n, sv / n))
}

// Issue 22: TEST_CAST_004 against the cruise's shipboard ADCP (upper 400 m,
// the SADCP averaged over the cast and not a constraint), with navigation
// and bottom track, and with bottom track alone. The uplooker on the
// downlooker's compass removes the depth-independent offset that one
// constant up/down compass offset left (docs/validation.md, "Real-cast
// offset"). Tolerances are the issue's goals: a mean offset of at most
// 0.5 cm/s per component (SADCP 5-minute averages of a 1.3 m/s jet are
// themselves good to about 1 cm/s, so an offset below that is as far as
// this comparison can judge), and 2.5 cm/s mean difference with bottom
// track alone.
#[test]
fn test_cast_004_against_its_sadcp_without_offset() {
    let f = test_cast();
    let n = nav("TEST_CAST_004/WS1501_nav.csv");
    let both = run(&f, Some(&n));
    let bt_only = run(&f, None);
    let (m_both, (du, dv)) = sadcp_offset(&both);
    let (m_bt, (bu, bv)) = sadcp_offset(&bt_only);
    eprintln!(
        "TEST_CAST_004 SADCP - LADCP: navigation + bottom track mean |dV| {m_both:.4} m/s, mean ({du:+.4}, {dv:+.4}); bottom track only {m_bt:.4} m/s, mean ({bu:+.4}, {bv:+.4})"
    );
    assert!(
        du.abs() <= 0.005 && dv.abs() <= 0.005,
        "offset ({du}, {dv})"
    );
    assert!(m_bt <= 0.025, "bottom track only {m_bt}");
    // The barotropic velocity of each reference is reported, and the two
    // references agree within 2.5 cm/s: the navigation's 5-minute fixes
    // interpolated at the cast's ends (20 m each over 2000 s: 1.4 cm/s) and
    // a degree of compass error, which turns the bottom-track reference
    // (1.2 m/s of flow: 2 cm/s) but not the navigation's, in quadrature.
    let b = both.barotropic;
    let (nu, nv) = b.navigation_only_m_s.expect("navigation-only barotropic");
    let (tu, tv) = b
        .bottom_track_only_m_s
        .expect("bottom-track-only barotropic");
    assert!((nu - tu).hypot(nv - tv) < 0.025, "{b:?}");
    let (fu, fv) = b.final_m_s;
    let (ou, ov) = bt_only.barotropic.final_m_s;
    // Bottom track alone is the bottom-track-only re-inversion of the cast
    // with navigation (same mask): to rounding.
    assert!(
        (tu - ou).abs() < 1e-3 && (tv - ov).abs() < 1e-3,
        "{b:?} {ou} {ov}"
    );
    assert!(fu.is_finite() && fv.is_finite());
}

// With navigation and bottom track, TEST_CAST_004 against its SADCP: the
// issue's goal is 2.0 cm/s mean |SADCP - LADCP| and is not met yet
// (docs/validation.md, "Real-cast offset": 2.81 cm/s before the uplooker
// was put on the downlooker's compass, 2.20 after). This guards what is
// reached: 2.3 cm/s, the measured 2.20 plus 0.1 cm/s for the SADCP's
// 5-minute averaging and the build's floating point; the bar is to be
// lowered to 2.0 when the remaining depth-dependent difference is found.
#[test]
fn test_cast_004_against_its_sadcp_as_reached() {
    let f = test_cast();
    let n = nav("TEST_CAST_004/WS1501_nav.csv");
    let (m, _) = sadcp_offset(&run(&f, Some(&n)));
    eprintln!("TEST_CAST_004 navigation + bottom track: mean |SADCP - LADCP| {m:.4} m/s");
    assert!(m <= 0.023, "{m}");
}

// TEST_CAST_004's heads are mounted 94 degrees apart: the uplooker goes on
// the downlooker's compass, and a heading fit's first pass estimates the
// offset that remains as the corrected pass does (docs/heading.md, "Two
// heads, one compass").
#[test]
fn test_cast_004_heads_mounted_apart_share_the_downlooker_compass() {
    let f = test_cast();
    let r = run(&f, None);
    let (m, applied) = r.mounting().expect("mounting logged");
    assert!(
        (m + 94.0).abs() < 5.0 && applied,
        "mounting {m}, applied {applied}"
    );
    let mut first = Config::default();
    first.processing.first_pass_of_fit = true;
    let fp = process_cast(&inputs(&f, None), &first).expect("processes");
    assert_eq!(fp.up_down_offset, r.up_down_offset);
    // The offset stands out of its noise (2.77 +- 0.45 degrees when this
    // was written) and is removed.
    let o = r.up_down_offset.expect("offset estimated");
    assert!(o.removed && o.offset_deg.abs() > 4.0 * o.sigma_deg, "{o:?}");
    // Under the same (no) correction, the offset found again is the one
    // removed, up to the uplooker's pings taken at their ensembles' times;
    // with the cast's uplooker turned by 3 degrees more, it is 3 degrees
    // more, and the cast assembled with it is turned back. The estimate is
    // linear in a rotation of the uplooker (0.05 degree for the ping
    // times, measured 0.014).
    let cfg = Config::default();
    let again = ladcp_shear::up_down_offset_under(&r, &NoCorrection, &cfg).expect("offset");
    eprintln!("offset {o:?}, found again {again:?}");
    assert!((again.offset_deg - o.offset_deg).abs() < 0.05, "{again:?}");
    assert!((again.sigma_deg - o.sigma_deg).abs() < 0.05, "{again:?}");
    let more = ladcp_shear::UpDownOffset {
        offset_deg: o.offset_deg + 3.0,
        ..o
    };
    let turned = ladcp_shear::with_up_down_offset(&r, more);
    assert_eq!(turned.up_down_offset_deg(), Some(o.offset_deg + 3.0));
    let back = ladcp_shear::up_down_offset_under(&turned, &NoCorrection, &cfg).expect("offset");
    assert!(
        (back.offset_deg - again.offset_deg).abs() < 1e-6,
        "{back:?} {again:?}"
    );
    // Kept (within its noise), the cast's uplooker is turned back to none.
    let kept = ladcp_shear::with_up_down_offset(
        &turned,
        ladcp_shear::UpDownOffset {
            removed: false,
            ..more
        },
    );
    assert_eq!(kept.up_down_offset_deg(), None);
    let none = ladcp_shear::up_down_offset_under(&kept, &NoCorrection, &cfg).expect("offset");
    assert!(
        (none.offset_deg - again.offset_deg).abs() < 1e-6,
        "{none:?} {again:?}"
    );
}

/// A cast processed again from its first processing's assembled cast
/// (`reprocess_cast`) is the cast processed from its files with the new
/// correction, bit for bit (no tolerance: the same arithmetic on the same
/// assembled cast), with the up/down compass offset estimated anew; a first
/// processing that aligned the uplooker is refused.
#[test]
fn reprocessing_the_assembled_cast_is_processing_the_files() {
    let f = test_cast();
    let nav = nav("TEST_CAST_004/WS1501_nav.csv");
    // An unaligned first pass, as the driver's heading fit makes it for
    // heads mounted alike: each head on its own compass, no up/down offset,
    // no barotropic velocity of each reference alone. (This cast's heads
    // are mounted apart: its fit's first pass aligns them, and the
    // corrected pass reads its files again.)
    let mut first_cfg = Config::default();
    first_cfg.processing.up_compass_from_down = false;
    first_cfg.processing.up_down_offset = false;
    first_cfg.skip_barotropic_references = true;
    let first = process_cast(&inputs(&f, Some(&nav)), &first_cfg).expect("first pass");
    assert!(first.up_down_offset.is_none());
    assert!(first.barotropic.navigation_only_m_s.is_none());
    let correction = ladcp_compass::Sinusoid {
        a_deg: 4.0,
        b_deg: -7.5,
    };
    let cfg = Config::default();
    let again = ladcp_shear::reprocess_cast(&first, &correction, &cfg).expect("reprocesses");
    let from_files = process_cast(
        &CastInputs {
            correction: &correction,
            ..inputs(&f, Some(&nav))
        },
        &cfg,
    )
    .expect("corrected pass");
    assert!(from_files.up_down_offset.is_some(), "offset estimated");
    assert!(from_files.barotropic.navigation_only_m_s.is_some());
    // Compared by their Debug text: every double printed exactly (shortest
    // round trip) and NaN equal to NaN, which `==` would not take.
    let (a, b) = (format!("{again:?}"), format!("{from_files:?}"));
    if a != b {
        let at = a.bytes().zip(b.bytes()).take_while(|(x, y)| x == y).count();
        let context = |s: &str| s[at.saturating_sub(200)..(at + 200).min(s.len())].to_string();
        panic!(
            "differ at byte {at}:\n{}\n---\n{}",
            context(&a),
            context(&b)
        );
    }
    assert!(matches!(
        ladcp_shear::reprocess_cast(&from_files, &correction, &cfg),
        Err(ladcp_shear::ReprocessError::Aligned)
    ));
}

/// The cast's files as an instrument set to add a heading bias of
/// `bias_cdeg` (RDI's `EB`) would have stored them: headings plus the bias,
/// the bias in the fixed leader, and (`earth`) velocities turned to earth
/// coordinates with the biased heading, in the format's 1 mm/s units. The
/// earth transform uses `ladcp-rdi`'s geometry and rotation, as the
/// instrument's firmware does; four-beam solutions only.
fn as_stored(ens: &[ladcp_rdi::Ensemble], bias_cdeg: i16, earth: bool) -> Vec<ladcp_rdi::Ensemble> {
    use ladcp_rdi::{Attitude, BeamGeometry, Rotation};
    let mut out = ens.to_vec();
    for e in &mut out {
        let heading_cdeg =
            (i32::from(e.variable.heading_cdeg) + i32::from(bias_cdeg)).rem_euclid(36000);
        e.variable.heading_cdeg = heading_cdeg as u16;
        e.fixed.heading_bias_cdeg = bias_cdeg;
        if !earth {
            continue;
        }
        let geom = BeamGeometry::from_fixed_leader(&e.fixed).expect("beam angle");
        let rot = Rotation::from_attitude(&Attitude {
            heading_deg: e.heading_deg(),
            pitch_deg: e.pitch_deg(),
            roll_deg: e.roll_deg(),
            up: e.fixed.is_up_looking(),
        });
        let to_earth = |beams: [Option<f64>; 4]| -> Option<[i16; 4]> {
            let iv = geom
                .beam_to_instrument_3(beams)
                .filter(|_| beams.iter().all(Option::is_some))?;
            let [u, v, w] = rot.instrument_to_earth(iv.xyz);
            Some([u, v, w, iv.error.unwrap_or(0.0)].map(|x| (x * 1000.0).round() as i16))
        };
        if let Some(bt) = e.bottom_track.as_mut() {
            bt.velocity_mm_s = to_earth(bt.velocity_m_s()).unwrap_or([i16::MIN; 4]);
        }
        let Some(vel) = e.velocity.as_ref() else {
            continue;
        };
        let mut data = vec![i16::MIN; vel.data.len()];
        for j in 0..vel.n_cells {
            if let Some(x) = to_earth(std::array::from_fn(|b| e.velocity_m_s(j, b))) {
                data[j * vel.n_beams..j * vel.n_beams + 4].copy_from_slice(&x);
            }
        }
        e.velocity = ladcp_rdi::CellBeam::new(vel.n_cells, vel.n_beams, data);
        e.fixed.coord_transform = (e.fixed.coord_transform & !0x18) | 0x18;
    }
    out
}

fn run_as_stored(
    f: &Files,
    nav: &NavSeries,
    bias_cdeg: i16,
    earth: bool,
    remove: bool,
) -> CastResult {
    let down = as_stored(&f.down, bias_cdeg, earth);
    let up = as_stored(&f.up, bias_cdeg, earth);
    let mut cfg = Config::default();
    cfg.processing.remove_heading_bias = remove;
    let inputs = CastInputs {
        down: &down,
        up: Some(&up),
        ctd: Some(&f.ctd),
        nav: Some(nav),
        correction: &NoCorrection,
        reference: &[],
    };
    process_cast(&inputs, &cfg).expect("cast processes")
}

/// Largest difference of two profiles' components over their common cells, m/s.
fn max_diff(a: &Profile, b: &Profile) -> f64 {
    assert_eq!(a.depth_m, b.depth_m);
    a.u_m_s
        .iter()
        .zip(&b.u_m_s)
        .chain(a.v_m_s.iter().zip(&b.v_m_s))
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

// An instrument set to add a heading bias (RDI's `EB`, often the
// declination) stores biased headings, and in earth coordinates velocities
// turned with them. The bias is removed where the files are read, so the
// declination is applied once: the cast processes as if the bias were 0.
// Beam coordinates: the same stored numbers but the headings, so the
// profile is the same to rounding (1e-9 m/s). Earth coordinates: both
// versions are rounded to the format's 1 mm/s, differently, so they agree
// to within that rounding (1 mm/s; a profile cell averages many bins). Keeping
// the bias turns the profile by 7.5 degrees: centimetres in the 1.3 m/s
// Florida Current, far beyond either tolerance.
#[test]
fn an_instruments_heading_bias_is_removed_once() {
    let f = test_cast();
    let n = nav("TEST_CAST_004/WS1501_nav.csv");
    let plain = run(&f, Some(&n));
    let biased = run_as_stored(&f, &n, 750, false, true);
    let d = max_diff(plain.final_profile(), biased.final_profile());
    assert!(d < 1e-9, "beam coordinates: {d} m/s");
    assert!(biased.log.iter().any(|e| matches!(
        e,
        LogEvent::HeadingBiasRemoved { looking: Looking::Up, bias_deg } if *bias_deg == 7.5
    )));
    assert!(
        !plain
            .log
            .iter()
            .any(|e| matches!(e, LogEvent::HeadingBiasRemoved { .. }))
    );
    let kept = run_as_stored(&f, &n, 750, false, false);
    let d = max_diff(plain.final_profile(), kept.final_profile());
    assert!(d > 0.05, "bias kept: {d} m/s");

    let earth = run_as_stored(&f, &n, 0, true, true);
    let earth_biased = run_as_stored(&f, &n, 750, true, true);
    let d = max_diff(earth.final_profile(), earth_biased.final_profile());
    assert!(d < 0.001, "earth coordinates: {d} m/s");
    let earth_kept = run_as_stored(&f, &n, 750, true, false);
    let d = max_diff(earth.final_profile(), earth_kept.final_profile());
    assert!(d > 0.05, "earth coordinates, bias kept: {d} m/s");
}

/// RMS over the cells both profiles have of `a - b` (u and v), and the RMS
/// of `sqrt(err_a^2 + err_b^2)` over them: their difference and what their
/// stated errors say it should be.
fn difference_and_stated(a: &Profile, b: &Profile) -> (f64, f64) {
    let (mut d2, mut e2, mut n) = (0.0, 0.0, 0);
    for (k, z) in a.depth_m.iter().enumerate() {
        let Some(j) = b.depth_m.iter().position(|y| (y - z).abs() < 1e-6) else {
            continue;
        };
        d2 += (a.u_m_s[k] - b.u_m_s[j]).powi(2) + (a.v_m_s[k] - b.v_m_s[j]).powi(2);
        e2 += a.u_err_m_s[k].powi(2)
            + b.u_err_m_s[j].powi(2)
            + a.v_err_m_s[k].powi(2)
            + b.v_err_m_s[j].powi(2);
        n += 1;
    }
    assert!(n >= 20, "{n} cells in common");
    ((d2 / n as f64).sqrt(), (e2 / n as f64).sqrt())
}

/// Half the RMS of down-cast minus up-cast over the cells both have (u and
/// v), and the RMS stated error of `combined` over them.
fn half_difference_and_stated(down: &Profile, up: &Profile, combined: &Profile) -> (f64, f64) {
    let (mut d2, mut e2, mut n) = (0.0, 0.0, 0);
    for (k, z) in down.depth_m.iter().enumerate() {
        let at = |p: &Profile| p.depth_m.iter().position(|y| (y - z).abs() < 1e-6);
        let (Some(j), Some(c)) = (at(up), at(combined)) else {
            continue;
        };
        d2 += (0.5 * (down.u_m_s[k] - up.u_m_s[j])).powi(2)
            + (0.5 * (down.v_m_s[k] - up.v_m_s[j])).powi(2);
        e2 += combined.u_err_m_s[c].powi(2) + combined.v_err_m_s[c].powi(2);
        n += 1;
    }
    assert!(n >= 20, "{n} cells in common");
    ((d2 / n as f64).sqrt(), (e2 / n as f64).sqrt())
}

// On the real casts the stated errors are the size of what the data show:
// the inversion's profile against the shear method's (an independent
// integration of the same bins; both profiles' errors in quadrature), and
// half the difference between the inversion's down-cast and up-cast
// profiles (the same water minutes to an hour apart) against the combined
// profile's error. Their RMS over the RMS stated error is within a factor
// of 2 of 1: real bins share errors that no sigma of independent bins
// describes, so the stated errors come from the data (the shear method's
// from its pairs' scatter, the inversion's from a sandwich over two-minute
// blocks of pings), and 2 is as close as two casts can tell. The
// inversion's formal error alone was about a third of half the difference
// between its halves on TEST_CAST_004 (`docs/validation.md`, "The
// inversion's stated error").
#[test]
fn real_stated_errors_are_the_size_of_the_differences() {
    let tc = test_cast();
    let n = nav("TEST_CAST_004/WS1501_nav.csv");
    for (name, r) in [
        ("TEST_CAST_004", run(&tc, Some(&n))),
        ("AB1705_004", run(&ab1705(), None)),
    ] {
        let inv = &r.profiles.inversion;
        for (what, (d, e)) in [
            (
                "inversion - shear method",
                difference_and_stated(&inv.combined, &r.profiles.shear),
            ),
            (
                "(down-cast - up-cast) / 2",
                half_difference_and_stated(&inv.down, &inv.up, &inv.combined),
            ),
        ] {
            eprintln!("{name} {what}: RMS {d:.4} m/s, stated {e:.4} m/s");
            assert!((0.5..=2.0).contains(&(d / e)), "{name} {what}: {d} vs {e}");
        }
    }
}
