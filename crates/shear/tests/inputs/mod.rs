//! The CTD and navigation readers and the clock offset through the public
//! API, as the driver chains them: files opened as readers, navigation from
//! the CTD's own positions, the offset from real ensembles.

use std::fs::File;

use ladcp_io::ctd::read_ctd_from;
use ladcp_io::nav::{NavSeries, read_nav_from};
use ladcp_shear::lag::{LagConfig, LagMethod, estimate_clock_offset};
use ladcp_units::UtcTime;

fn open(path: &str) -> File {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data/casts/");
    File::open(format!("{dir}{path}")).unwrap()
}

/// Distance on a 6371 km sphere, m (coarser than the readers' WGS84 plane).
fn distance_m(a: (f64, f64), b: (f64, f64)) -> f64 {
    let north = (b.0 - a.0).to_radians() * 6_371_000.0;
    let east = (b.1 - a.1).to_radians() * 6_371_000.0 * a.0.to_radians().cos();
    north.hypot(east)
}

/// The CTD header's NMEA position (`26 20.03 N`, `078 42.97 W`, written at
/// the start of recording) and the GPS position appended to the first scan
/// are two readings of one place: within 40 m (the header's 0.01' steps are
/// 18 m of latitude and 17 m of longitude, and the scan comes 0.5 s later).
#[test]
fn ab1705_header_position_matches_the_per_scan_positions() {
    let ctd = read_ctd_from(
        open("AB1705_004/AB1705_time_004.cnv"),
        "AB1705_time_004.cnv",
    )
    .unwrap();
    let nav = NavSeries::from_ctd(&ctd).unwrap();
    let first = nav.interpolate(ctd.time[0]).unwrap();
    let header = ctd.header_position.unwrap();
    assert!(distance_m(header, first) < 40.0, "{header:?} vs {first:?}");
    // Nothing beyond the scans: no extrapolation.
    assert!(nav.interpolate(ctd.time[0] - 1.0).is_none());
}

/// WS1501's 5-minute fixes bracket cast FS04 (06:09:02 to 06:42:47: the
/// header start time 06:07:54 plus timeS 68.4 s to 2093.3 s) without a gap;
/// the ship's drift over the cast from them is that of a ship holding
/// station in the Florida Current: under 1 m/s, with an uncertainty
/// dominated by the spacing of the fixes.
#[test]
fn ws1501_navigation_covers_the_cast() {
    let nav = read_nav_from(open("TEST_CAST_004/WS1501_nav.csv"), "WS1501_nav.csv").unwrap();
    let ctd = read_ctd_from(
        open("TEST_CAST_004/TEST_CAST_time_004.cnv"),
        "TEST_CAST_time_004.cnv",
    )
    .unwrap();
    let (start, end) = (ctd.time[0], ctd.time[ctd.time.len() - 1]);
    assert_eq!(
        start,
        UtcTime::parse_iso8601("2015-01-13T06:09:02.354Z").unwrap()
    );
    let v = nav.ship_velocity(start, end, 600.0).unwrap();
    assert!(v.u_m_s.hypot(v.v_m_s) < 1.0, "{v:?}");
    assert!(v.n_fixes >= 8, "{v:?}"); // 35 min of 5-minute fixes, plus one each side
    assert!(v.u_err_m_s > 0.0 && v.u_err_m_s < 0.2, "{v:?}");
}

/// The clock offset of AB1705 004 from its PD0 file and CTD: the package w
/// (minus the ensemble-mean w of bins 2-6 from the four beams) against
/// -dp/dt. The windows (heave) decide, agree within 0.3 s, and the result
/// lies within one ensemble of the offset the LADCP's own pressure sensor
/// gives (3.80 s; see the unit test in `lag`).
#[test]
fn ab1705_clock_offset_from_the_pd0_file() {
    let mut bytes = Vec::new();
    std::io::Read::read_to_end(&mut open("AB1705_004/AB1705_004_01m.000"), &mut bytes).unwrap();
    let decoded = ladcp_rdi::decode(&bytes);
    let (mut t, mut w) = (Vec::new(), Vec::new());
    for e in &decoded.ensembles {
        let (Some(ts), Some(angle)) = (e.unix_seconds(), e.fixed.beam_angle_deg()) else {
            continue;
        };
        let cells: Vec<f64> = (1..6)
            .filter_map(|c| (0..4).map(|b| e.velocity_m_s(c, b)).sum::<Option<f64>>())
            .map(|s| s / (4.0 * angle.to_radians().cos()))
            .collect();
        t.push(ts);
        w.push(-cells.iter().sum::<f64>() / cells.len() as f64); // NaN when empty: missing
    }
    let ctd = read_ctd_from(open("AB1705_004/AB1705_time_004.cnv"), "cnv").unwrap();
    let ct: Vec<f64> = ctd.time.iter().map(|t| t.0).collect();
    let got =
        estimate_clock_offset(&t, &w, &ct, &ctd.pressure_dbar, &LagConfig::default()).unwrap();
    let e = got.estimate.unwrap();
    assert_eq!(e.method, LagMethod::Windows);
    assert!(e.spread_s < 0.3 && e.correlation > 0.99, "{e:?}");
    assert!((got.offset_s - 3.80).abs() < 1.27, "{}", got.offset_s);
}
