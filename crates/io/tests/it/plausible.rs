//! Physical plausibility checks of the CTD and navigation readers: each
//! value outside its range is dropped and named (line, column), every other
//! one kept unchanged; a UTF-8 byte-order mark is accepted; quoted file
//! content never carries control bytes.

use ladcp_io::ctd::{CtdDefect, read_ctd};
use ladcp_io::nav::{NavDefect, read_nav};
use ladcp_units::UtcTime;

const EXAMPLE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures/example/");
const WS1501_NAV: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../../shared/data/casts/TEST_CAST_004/WS1501_nav.csv"
);

fn iso(text: &str) -> UtcTime {
    UtcTime::parse_iso8601(text).unwrap()
}

/// Replace field `col` (comma-separated) of 1-based line `line`.
fn set_field(text: &str, line: usize, col: usize, value: &str) -> String {
    let mut out = String::new();
    for (i, l) in text.split_inclusive('\n').enumerate() {
        if i + 1 == line {
            let end = l.trim_end_matches(['\r', '\n']);
            let mut f: Vec<&str> = end.split(',').collect();
            f[col] = value;
            out.push_str(&f.join(","));
            out.push_str(&l[end.len()..]);
        } else {
            out.push_str(l);
        }
    }
    out
}

#[test]
fn ctd_csv_implausible_values_are_dropped_and_named() {
    // Line 2 header; 3..=9 data. Pressure -5 and 12000 are the limits (kept).
    let text = "\u{feff}# c\n\
        time,pressure_dbar,temperature_degC,salinity_psu,lat,lon\n\
        2018-08-20T07:33:00Z,-5,7.0,35.0,61.3,-39.0\n\
        2018-08-20T07:33:01Z,1e9,7.0,35.0,61.3,-39.0\n\
        2018-08-20T07:33:02Z,-5.01,7.0,35.0,61.3,-39.0\n\
        1970-01-01T00:00:03Z,10,7.0,35.0,61.3,-39.0\n\
        2018-08-20T07:33:04Z,12000,7.0,35.0,95.0,-39.0\n\
        2018-08-20T07:33:05Z,11,7.0,35.0,61.3,361.0\n\
        2018-08-20T07:33:06Z,12,7.0,35.0,-90.0,360.0\n";
    let ctd = read_ctd(text.as_bytes(), "c.csv").unwrap();
    let t0 = iso("2018-08-20T07:33:00Z");
    assert_eq!(ctd.time, [t0, t0 + 4.0, t0 + 5.0, t0 + 6.0]);
    assert_eq!(ctd.pressure_dbar, [-5.0, 12000.0, 11.0, 12.0]);
    let lat = ctd.lat_deg.as_ref().unwrap();
    let lon = ctd.lon_deg.as_ref().unwrap();
    assert!(lat[1].is_nan() && lon[2].is_nan());
    assert_eq!((lat[0], lat[2], lat[3]), (61.3, 61.3, -90.0));
    assert_eq!((lon[0], lon[1], lon[3]), (-39.0, -39.0, 360.0));
    let got: Vec<(usize, bool, &CtdDefect)> = ctd
        .diagnostics
        .iter()
        .map(|d| (d.line, d.scan_dropped, &d.defect))
        .collect();
    let out = |column: &str, value, range| CtdDefect::OutOfRange {
        column: column.into(),
        value,
        range,
    };
    assert_eq!(
        got,
        [
            (4, true, &out("pressure_dbar", 1e9, (-5.0, 12000.0))),
            (5, true, &out("pressure_dbar", -5.01, (-5.0, 12000.0))),
            (6, true, &CtdDefect::TimeOutOfRange { time: UtcTime(3.0) }),
            (7, false, &out("lat", 95.0, (-90.0, 90.0))),
            (8, false, &out("lon", 361.0, (-180.0, 360.0))),
        ]
    );
    assert_eq!(
        ctd.diagnostics[0].to_string(),
        "line 4: column pressure_dbar: 1000000000 outside the possible range -5 to 12000 (scan dropped)"
    );
    assert_eq!(ctd.dropped_scans(), 3);
}

/// The example's cast 002 (CSV, 1 Hz): one pressure made 1e9 dbar and the
/// file given a byte-order mark. Exactly that scan goes, named; every
/// other scan is as read from the clean file.
#[test]
fn example_ctd_with_a_bom_and_one_absurd_pressure_loses_only_that_scan() {
    let clean = std::fs::read_to_string(format!("{EXAMPLE}ctd/002.csv")).unwrap();
    let want = read_ctd(clean.as_bytes(), "002.csv").unwrap();
    assert!(want.diagnostics.is_empty());
    let damaged = format!("\u{feff}{}", set_field(&clean, 1000, 1, "1e9"));
    let got = read_ctd(damaged.as_bytes(), "002.csv").unwrap();
    assert_eq!(got.diagnostics.len(), 1);
    assert_eq!(got.diagnostics[0].line, 1000);
    assert!(matches!(
        got.diagnostics[0].defect,
        CtdDefect::OutOfRange { value: 1e9, .. }
    ));
    // Line 1000 is data row 998 (a comment and the header first).
    let k = 997;
    let mut expect = want.clone();
    expect.time.remove(k);
    expect.pressure_dbar.remove(k);
    for c in [
        &mut expect.temperature_deg_c,
        &mut expect.salinity_psu,
        &mut expect.lat_deg,
        &mut expect.lon_deg,
    ] {
        c.as_mut().unwrap().remove(k);
    }
    expect.diagnostics = got.diagnostics.clone();
    assert_eq!(got, expect);
}

/// The example's cast 001 (`.cnv`) with a byte-order mark before `*`:
/// read as `.cnv`, identical to the file without it.
#[test]
fn cnv_with_a_bom_reads_as_without() {
    let clean = std::fs::read(format!("{EXAMPLE}ctd/001.cnv")).unwrap();
    let mut bom = b"\xEF\xBB\xBF".to_vec();
    bom.extend_from_slice(&clean);
    // The name does not say `.cnv`: the content (`*` after the mark) must.
    let got = read_ctd(&bom, "cast").unwrap();
    assert_eq!(got, read_ctd(&clean, "001.cnv").unwrap());
}

/// 5-minute fixes of a ship steaming north at 5 m/s (1500 m per fix, about
/// 0.01349 degrees at 30 N: 1 degree of latitude is 110 852 m there).
fn steaming(n: usize) -> Vec<(String, f64, f64)> {
    let t0 = iso("2015-01-13T06:00:00Z");
    (0..n)
        .map(|i| {
            let t = t0 + 300.0 * i as f64;
            (t.to_iso8601(), 30.0 + 1500.0 * i as f64 / 110_852.0, -80.0)
        })
        .collect()
}

fn nav_csv(fixes: &[(String, f64, f64)]) -> String {
    let mut s = String::from("time,lat,lon\n");
    for (t, lat, lon) in fixes {
        s.push_str(&format!("{t},{lat},{lon}\n"));
    }
    s
}

/// One outlier between consistent fixes (6 km off: 20 m/s over 5 min):
/// only it is dropped, named with the speed; its neighbours stay. An
/// outlier as the first fix, and as the last, the same.
#[test]
fn one_speed_outlier_drops_only_the_outlier() {
    for at in [0, 4, 9] {
        let mut fixes = steaming(10);
        fixes[at].2 += 0.06; // about 5.8 km east at 30 N
        let nav = read_nav(nav_csv(&fixes).as_bytes(), "n.csv").unwrap();
        let want: Vec<f64> = steaming(10)
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != at)
            .map(|(_, f)| f.1)
            .collect();
        assert_eq!(nav.lat_deg, want, "outlier at {at}");
        assert!(nav.lon_deg.iter().all(|&l| l == -80.0));
        assert_eq!(nav.diagnostics.len(), 1, "{:?}", nav.diagnostics);
        let d = &nav.diagnostics[0];
        assert_eq!(d.line, at + 2);
        let NavDefect::TooFast { speed_m_s, .. } = d.defect else {
            panic!("{d}");
        };
        // 5.8 km east and 1.5 km north in 300 s from a neighbour: about
        // 19-20 m/s (the exact value depends on the neighbour).
        assert!((15.0..25.0).contains(&speed_m_s), "{d}");
    }
}

/// A burst of two outliers, a step in the track, and 9.9 m/s steaming.
#[test]
fn bursts_are_dropped_steps_kept_and_reported_fast_ships_kept() {
    let mut fixes = steaming(10);
    fixes[3].2 += 0.1;
    fixes[4].2 += 0.1;
    let nav = read_nav(nav_csv(&fixes).as_bytes(), "n.csv").unwrap();
    assert_eq!(nav.time.len(), 8);
    let lines: Vec<usize> = nav.diagnostics.iter().map(|d| d.line).collect();
    assert_eq!(lines, [5, 6]);
    // From fix 5 on, the whole track is 48 km east: kept, the jump named.
    let mut fixes = steaming(10);
    // (48 km: more than 10 m/s over the 3 fixes looked ahead.)
    for f in &mut fixes[5..] {
        f.2 += 0.5;
    }
    let nav = read_nav(nav_csv(&fixes).as_bytes(), "n.csv").unwrap();
    assert_eq!(nav.time.len(), 10);
    assert_eq!(nav.diagnostics.len(), 1);
    assert_eq!(nav.diagnostics[0].line, 7);
    assert!(matches!(nav.diagnostics[0].defect, NavDefect::Jump { .. }));
    // 9.9 m/s (2970 m per 300 s) is no defect.
    let fast: Vec<(String, f64, f64)> = steaming(10)
        .into_iter()
        .enumerate()
        .map(|(i, f)| (f.0, 30.0 + 2970.0 * i as f64 / 110_852.0, f.2))
        .collect();
    let nav = read_nav(nav_csv(&fast).as_bytes(), "n.csv").unwrap();
    assert!(nav.diagnostics.is_empty() && nav.time.len() == 10);
}

#[test]
fn nav_times_outside_the_epoch_or_far_from_the_median_are_dropped() {
    let mut fixes = steaming(7);
    fixes[2].0 = "1975-01-13T06:10:00Z".into();
    fixes[5].0 = "2013-01-13T06:25:00Z".into(); // two years early
    let text = format!("\u{feff}{}", nav_csv(&fixes));
    let nav = read_nav(text.as_bytes(), "n.csv").unwrap();
    assert_eq!(nav.time.len(), 5);
    let got: Vec<(usize, &NavDefect)> = nav
        .diagnostics
        .iter()
        .map(|d| (d.line, &d.defect))
        .collect();
    assert_eq!(got.len(), 2, "{got:?}");
    assert_eq!(got[0].0, 4);
    assert!(matches!(got[0].1, NavDefect::TimeOutOfRange { .. }));
    assert_eq!(got[1].0, 7);
    assert!(matches!(got[1].1, NavDefect::FarFromMedian { .. }));
}

/// The WS1501 navigation (434 fixes, 5 min apart): clean, no check fires;
/// with a byte-order mark (the issue: "line 1: no time column") and one fix
/// moved 1 degree north, exactly that fix is dropped and every other is
/// unchanged.
#[test]
fn ws1501_nav_with_a_bom_and_one_outlier() {
    let clean = std::fs::read_to_string(WS1501_NAV).unwrap();
    let want = read_nav(clean.as_bytes(), "nav.csv").unwrap();
    assert!(want.diagnostics.is_empty(), "{:?}", want.diagnostics);
    assert_eq!(want.time.len(), 434);
    // Line 100 is fix 98 (a comment and the header first); its column order.
    let header: Vec<&str> = clean.lines().nth(1).unwrap().split(',').collect();
    let lat_col = header.iter().position(|h| h.trim() == "lat").unwrap();
    let line100: Vec<&str> = clean.lines().nth(99).unwrap().split(',').collect();
    let lat: f64 = line100[lat_col].trim().parse().unwrap();
    let damaged = set_field(&clean, 100, lat_col, &(lat + 1.0).to_string());
    let got = read_nav(format!("\u{feff}{damaged}").as_bytes(), "nav.csv").unwrap();
    assert_eq!(got.diagnostics.len(), 1, "{:?}", got.diagnostics);
    assert_eq!(got.diagnostics[0].line, 100);
    assert!(matches!(
        got.diagnostics[0].defect,
        NavDefect::TooFast { .. }
    ));
    let k = 97;
    let mut expect = want.clone();
    expect.time.remove(k);
    expect.lat_deg.remove(k);
    expect.lon_deg.remove(k);
    expect.diagnostics = got.diagnostics.clone();
    assert_eq!(got, expect);
}

/// The example's NMEA and CSV navigation: no check fires on the clean
/// files (the simulator's fixes are plausible).
#[test]
fn example_navigation_passes_every_check() {
    for f in ["nav.csv", "nav.nmea"] {
        let bytes = std::fs::read(format!("{EXAMPLE}nav/{f}")).unwrap();
        let nav = read_nav(&bytes, f).unwrap();
        assert!(
            nav.diagnostics.is_empty(),
            "{f}: {:?}",
            &nav.diagnostics[..1]
        );
    }
}

/// A checksum field with an escape sequence and binary bytes: the message
/// carries neither a control character nor more than the capped excerpt.
#[test]
fn an_nmea_checksum_warning_never_prints_control_bytes() {
    let mut line = b"$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*".to_vec();
    line.extend_from_slice(b"\x1b[2J\x07\xff\xfe\x00");
    line.extend(std::iter::repeat_n(b'Z', 500));
    line.extend_from_slice(
        b"\n$GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W*6A\n",
    );
    let nav = read_nav(&line, "t.nmea").unwrap();
    let text = nav.diagnostics[0].to_string();
    assert!(matches!(
        nav.diagnostics[0].defect,
        NavDefect::BadChecksum { .. }
    ));
    assert!(!text.chars().any(char::is_control), "{text:?}");
    assert!(text.contains("\\u{1b}[2J\\u{7}"), "{text}");
    assert!(text.len() < 150, "{} bytes: {text}", text.len());
    // The same for a CTD CSV value.
    let ctd = b"time,pressure_dbar\n2018-08-20T07:33:00Z,1\x1b]0;x\x07\n2018-08-20T07:33:01Z,2\n";
    let c = read_ctd(ctd, "c.csv").unwrap();
    let text = c.diagnostics[0].to_string();
    assert!(!text.chars().any(char::is_control), "{text:?}");
}
