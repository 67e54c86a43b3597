//! Writers against readers, and hand-made files with every defect the
//! readers must count or name.

use ladcp_sadcp::{ReadError, SadcpData, read_codas_nc, read_csv, write_codas_nc, write_csv};
use netcdf3::{DataSet, FileWriter, Version};

use crate::{data, profile, t};

/// A cruise whose depth grid changes (10 m cells from 30 m, then from 35 m
/// with a gap), with an all-flagged profile and one without a position.
fn cruise() -> SadcpData {
    let mut profiles = vec![
        profile(
            0.0,
            &[(30.0, 0.1, 0.9), (40.0, 0.12, 0.85), (50.0, -0.05, 0.8)],
        ),
        profile(300.0, &[(30.0, 0.11, 0.91), (40.0, 0.13, 0.86)]),
        profile(600.0, &[]),
        profile(
            900.0,
            &[(35.0, 0.2, 1.25), (45.0, 0.21, 1.5), (65.0, -1.75, 0.0)],
        ),
    ];
    profiles[1].lat_deg = f64::NAN;
    profiles[1].lon_deg = f64::NAN;
    data(profiles)
}

#[test]
fn codas_netcdf_round_trips_through_the_writer() {
    let original = cruise();
    let bytes = write_codas_nc(&original, 2015, "SIM01", "os75nb").unwrap();
    assert_eq!(&bytes[..4], b"CDF\x01");
    let back = read_codas_nc(&bytes, "sim.nc").unwrap();
    assert_eq!(back.profiles.len(), original.profiles.len());
    for (a, b) in original.profiles.iter().zip(&back.profiles) {
        // f64 decimal days of ~12: 2e-15 relative, i.e. well under 1e-5 s.
        assert!((a.time - b.time).abs() < 1e-5);
        assert_eq!(a.duration_s, b.duration_s);
        assert!(a.lat_deg == b.lat_deg || (a.lat_deg.is_nan() && b.lat_deg.is_nan()));
        assert_eq!(a.cells.len(), b.cells.len());
        for (c, d) in a.cells.iter().zip(&b.cells) {
            assert_eq!(c.depth_m, d.depth_m);
            // f32 storage: half a unit in the last place below 2 m/s is 6e-8.
            assert!((c.u_m_s - d.u_m_s).abs() <= 6e-8);
            assert!((c.v_m_s - d.v_m_s).abs() <= 6e-8);
        }
    }
    let d = back.diagnostics;
    assert_eq!(d.n_profiles, 4);
    assert_eq!(d.n_good_cells, 8);
    // depth_cell = 3, so 4 x 3 - 8 good = 4 padding cells are fill.
    assert_eq!(d.n_fill_cells, 4);
    assert_eq!(d.n_all_flagged_profiles, 1);
    assert_eq!(d.n_no_position_profiles, 1);
}

#[test]
fn codas_netcdf_keeps_per_profile_durations() {
    let mut c = cruise();
    c.profiles[3].duration_s = 120.0;
    let back = read_codas_nc(&write_codas_nc(&c, 2015, "x", "y").unwrap(), "sim.nc").unwrap();
    let durations: Vec<f64> = back.profiles.iter().map(|p| p.duration_s).collect();
    assert_eq!(durations, [300.0, 300.0, 300.0, 120.0]);
    assert!((back.profiles[3].time - c.profiles[3].time).abs() < 1e-5);
}

#[test]
fn csv_round_trips_exactly() {
    let original = cruise();
    let mut text = Vec::new();
    write_csv(&original, &mut text).unwrap();
    let back = read_csv(text.as_slice(), "sim.csv").unwrap();
    // Whole-second times and shortest-form numbers read back bit for bit
    // (compared as Debug text, which prints every f64 exactly and NaN as NaN).
    assert_eq!(
        format!("{:?}", back.profiles),
        format!("{:?}", original.profiles)
    );
    assert_eq!(back.diagnostics.n_all_flagged_profiles, 1);
    // The empty profile is one row of missing cells.
    assert_eq!(back.diagnostics.n_fill_cells, 1);
}

#[test]
fn csv_reader_takes_comments_free_column_order_extra_columns_and_missing_values() {
    let text = "\u{feff}# a comment\n# another\n\
        v_m_s,depth_m,extra,u_m_s,lon,lat,time\n\
        0.5,20,x,0.25,-79.5,27.0,2015-01-13T00:00:00Z\n\
        NaN,30,x,0.1,-79.5,27.0,2015-01-13T00:00:00Z\n\
        0.75,40,x,,-79.5,27.0,2015-01-13T00:00:00Z\n\
        -0.5,25,x,1.5,,,2015-01-13T00:05:00Z\n";
    let d = read_csv(text.as_bytes(), "t.csv").unwrap();
    assert_eq!(d.profiles.len(), 2);
    assert_eq!(d.profiles[0].cells.len(), 1);
    assert_eq!(d.profiles[0].cells[0].u_m_s, 0.25);
    assert_eq!(d.profiles[0].cells[0].v_m_s, 0.5);
    // No duration_s column: the interchange default of 300 s.
    assert_eq!(d.profiles[0].duration_s, 300.0);
    assert!(d.profiles[1].lat_deg.is_nan());
    assert_eq!(d.diagnostics.n_fill_cells, 2);
    assert_eq!(d.diagnostics.n_no_position_profiles, 1);
    assert_eq!(d.profiles[1].time - d.profiles[0].time, 300.0);
}

fn csv_error(text: &str) -> String {
    read_csv(text.as_bytes(), "bad.csv")
        .unwrap_err()
        .to_string()
}

/// The damaged rows of a read, as their messages.
fn csv_skipped(text: &str) -> (SadcpData, Vec<String>) {
    let d = read_csv(text.as_bytes(), "bad.csv").unwrap();
    let rows = d
        .diagnostics
        .damaged_rows
        .iter()
        .map(|r| r.to_string())
        .collect();
    (d, rows)
}

const HEADER: &str = "time,lat,lon,depth_m,u_m_s,v_m_s\n";

#[test]
fn csv_damaged_rows_are_skipped_and_named_by_line_and_column() {
    let (d, rows) = csv_skipped(&format!(
        "{HEADER}2015-01-13T00:00:00Z,27,-79,20,0.1,0.2\n2015-01-13T00:00:00Z,27,-79,30,0.1x,0.2\n\
         2015-01-13T00:00:00Z,27,-79,40,inf,0.2\n2015-13-13T00:00:00Z,27,-79,50,0.1,0.2\n\
         2015-01-13T00:00:00Z,27,-79,60,0.1\n2015-01-13T00:00:00Z,97,-79,70,0.1,0.2\n\
         2015-01-13T00:00:00Z,27,-79,80,0.3,0.4\n"
    ));
    assert_eq!(
        rows,
        [
            "line 3: column `u_m_s`: bad value '0.1x' (row skipped)",
            "line 4: column `u_m_s`: bad value 'inf' (row skipped)",
            "line 5: column `time`: bad value '2015-13-13T00:00:00Z' (row skipped)",
            "line 6: 5 fields, expected 6 (row skipped)",
            "line 7: column `lat`: bad value '97' (row skipped)",
        ]
    );
    // The intact rows 2 and 8: one profile of two cells.
    assert_eq!(d.profiles.len(), 1);
    let depths: Vec<f64> = d.profiles[0].cells.iter().map(|c| c.depth_m).collect();
    assert_eq!(depths, [20.0, 80.0]);
    assert_eq!(d.profiles[0].cells[1].v_m_s, 0.4);
    // Comment lines count in the line numbers.
    let (_, rows) = csv_skipped(&format!(
        "# one\n# two\n{HEADER}2015-01-13T00:00:00Z,27,-79,20,0.1,0.2\n2015-01-13T00:00:00Z,27,-79,30,0.1,2x\n"
    ));
    assert_eq!(
        rows,
        ["line 5: column `v_m_s`: bad value '2x' (row skipped)"]
    );
}

#[test]
fn csv_structural_errors_name_the_line() {
    let e = csv_error("# c\ntime,lat,lon,depth_m,u_m_s\n");
    assert_eq!(e, "bad.csv: line 2: no column `v_m_s` in the header");
    assert_eq!(csv_error("# only\n\n"), "bad.csv: line 2: no header line");
    assert_eq!(
        read_csv(&b"time,lat,lon,depth_m,u_\xffm_s,v_m_s\n"[..], "bad.csv")
            .unwrap_err()
            .to_string(),
        "bad.csv: line 1: the header is not UTF-8"
    );
    // Two profiles of two rows each, the second earlier: not sorted.
    let a = "2015-01-13T00:00:00Z,27,-79";
    let b = "2015-01-13T00:05:00Z,27,-79";
    let e = csv_error(&format!(
        "{HEADER}{b},20,0,0\n{b},30,0,0\n{a},20,0,0\n{a},30,0,0\n"
    ));
    assert!(e.starts_with("bad.csv: line 4, column `time`: "), "{e}");
}

#[test]
fn csv_rows_inconsistent_with_their_profile_are_skipped() {
    let a = "2015-01-13T00:00:00Z,27,-79";
    let b = "2015-01-13T00:05:00Z,27,-79";
    let c = "2015-01-13T00:10:00Z,27,-79";
    // A single row of time b inside profile a (a damaged time): skipped;
    // profile a keeps its other three rows.
    let (d, rows) = csv_skipped(&format!(
        "{HEADER}{a},20,0,0\n{b},30,0,0\n{a},30,0,0\n{a},40,0,0\n{c},20,0,0\n"
    ));
    assert_eq!(rows.len(), 1);
    assert!(
        rows[0].starts_with("line 3: time 2015-01-13T00:05:00"),
        "{}",
        rows[0]
    );
    assert_eq!(d.profiles.len(), 2);
    assert_eq!(d.profiles[0].cells.len(), 3);
    // A single row later than the next profile (profile a's last row
    // damaged to 00:15): skipped; a row between two profiles is a profile.
    let (d, rows) = csv_skipped(&format!(
        "{HEADER}{a},20,0,0\n2015-01-13T00:15:00Z,27,-79,30,0,0\n{c},20,0,0\n{c},30,0,0\n"
    ));
    assert_eq!(rows.len(), 1);
    assert!(
        rows[0].starts_with("line 3: time 2015-01-13T00:15:00"),
        "{}",
        rows[0]
    );
    assert_eq!(d.profiles.len(), 2);
    let (d, rows) = csv_skipped(&format!("{HEADER}{a},20,0,0\n{b},20,0,0\n{c},20,0,0\n"));
    assert!(rows.is_empty());
    assert_eq!(d.profiles.len(), 3);
    // One row's latitude differs from the two others of its profile.
    let (d, rows) = csv_skipped(&format!(
        "{HEADER}{a},20,0,0\n2015-01-13T00:00:00Z,27.5,-79,30,0,0\n{a},40,0,0\n"
    ));
    assert_eq!(
        rows,
        ["line 3: column `lat`: 27.5 differs from 27 of the rest of its profile (row skipped)"]
    );
    assert_eq!(d.profiles[0].lat_deg, 27.0);
    assert_eq!(d.profiles[0].cells.len(), 2);
    // Depth 20 twice: neither row can be trusted; 30 is kept.
    let (d, rows) = csv_skipped(&format!("{HEADER}{b},20,0,0\n{b},30,0,0\n{b},20,0.1,0\n"));
    assert_eq!(
        rows,
        [
            "line 2: depth 20 m twice in its profile (row skipped)",
            "line 4: depth 20 m twice in its profile (row skipped)"
        ]
    );
    assert_eq!(d.profiles[0].cells.len(), 1);
    assert_eq!(d.profiles[0].cells[0].depth_m, 30.0);
}

/// Write a hand-made CODAS-like file with netcdf3 directly.
fn hand_made(name: &str, build: impl Fn(&mut DataSet), write: impl Fn(&mut FileWriter)) -> Vec<u8> {
    let path =
        std::env::temp_dir().join(format!("ladcp-sadcp-it-{}-{name}.nc", std::process::id()));
    let mut ds = DataSet::new();
    build(&mut ds);
    {
        let mut w = FileWriter::open(&path).unwrap();
        w.set_def(&ds, Version::Classic, 0).unwrap();
        write(&mut w);
        w.close().unwrap();
    }
    let bytes = std::fs::read(&path).unwrap();
    std::fs::remove_file(&path).unwrap();
    bytes
}

/// Three profiles x 3 cells, `hours since`, a shared 1-D depth grid,
/// `u` with `_FillValue` -999, a 1e38 in `v`, `pflag`, a filled time, no
/// `ensemble_seconds`.
fn defects(ds: &mut DataSet) {
    ds.add_fixed_dim("time", 3).unwrap();
    ds.add_fixed_dim("depth_cell", 3).unwrap();
    ds.add_var_f64("time", &["time"]).unwrap();
    ds.add_var_attr_string("time", "units", "hours since 2015-01-13 00:00:00")
        .unwrap();
    ds.add_var_f64("lon", &["time"]).unwrap();
    ds.add_var_f64("lat", &["time"]).unwrap();
    ds.add_var_f32("depth", &["depth_cell"]).unwrap();
    for v in ["u", "v"] {
        ds.add_var_f32(v, &["time", "depth_cell"]).unwrap();
    }
    ds.add_var_attr_f32("u", "_FillValue", vec![-999.0])
        .unwrap();
    ds.add_var_i16("pflag", &["time", "depth_cell"]).unwrap();
}

fn defect_values(w: &mut FileWriter) {
    write_defects(w, [1.0, 1e38, 2.0]);
}

/// The values of [`defects`], skipping variables a test removed.
fn write_defects(w: &mut FileWriter, time: [f64; 3]) {
    let has = |w: &FileWriter, v: &str| w.data_set().is_some_and(|ds| ds.has_var(v));
    w.write_var_f64("time", &time).unwrap();
    w.write_var_f64("lon", &[-79.6, -79.6, 1e38]).unwrap();
    w.write_var_f64("lat", &[27.0, 27.0, 27.0]).unwrap();
    w.write_var_f32("depth", &[20.0, 30.0, 40.0]).unwrap();
    if has(w, "u") {
        #[rustfmt::skip]
        w.write_var_f32("u", &[
            0.5, -999.0, 0.25,
            9.0, 9.0, 9.0,
            0.5, 0.5, 0.5,
        ]).unwrap();
    }
    #[rustfmt::skip]
    w.write_var_f32("v", &[
        1.0, 1.0, 1e38,
        9.0, 9.0, 9.0,
        1.0, 1.0, 1.0,
    ]).unwrap();
    #[rustfmt::skip]
    w.write_var_i16("pflag", &[
        0, 0, 0,
        0, 0, 0,
        1, 2, 4,
    ]).unwrap();
}

#[test]
fn codas_defects_are_counted_and_intact_cells_kept() {
    let bytes = hand_made("defects", defects, defect_values);
    let d = read_codas_nc(&bytes, "defects.nc").unwrap();
    // Profile 2 has a fill time: dropped and counted; its cells are not looked at.
    assert_eq!(d.diagnostics.n_bad_time_profiles, 1);
    assert_eq!(d.profiles.len(), 2);
    // 01:00 is the end of a 300 s interval: centre 00:57:30.
    assert_eq!(d.profiles[0].time, t(3600.0 - 150.0));
    assert_eq!(d.profiles[0].cells.len(), 1);
    assert_eq!(d.profiles[0].cells[0].depth_m, 20.0);
    assert_eq!(d.profiles[0].cells[0].u_m_s, 0.5);
    assert!(d.profiles[1].cells.is_empty());
    assert!(d.profiles[1].lon_deg.is_nan());
    let g = d.diagnostics;
    assert_eq!(
        (g.n_fill_cells, g.n_flagged_cells, g.n_good_cells),
        (2, 3, 1)
    );
    assert_eq!(g.n_all_flagged_profiles, 1);
    assert_eq!(g.n_no_position_profiles, 1);
}

#[test]
fn codas_errors_name_the_file_and_the_variable() {
    let good = write_codas_nc(&cruise(), 2015, "x", "y").unwrap();
    for cut in [0, 3, 100, good.len() / 2, good.len() - 1] {
        let e = read_codas_nc(&good[..cut], "cut.nc").unwrap_err();
        assert!(e.to_string().starts_with("cut.nc: "), "{e}");
    }
    let missing_u = hand_made(
        "no-u",
        |ds| {
            defects(ds);
            ds.remove_var("u").unwrap();
        },
        defect_values,
    );
    let e = read_codas_nc(&missing_u, "no-u.nc").unwrap_err();
    assert!(
        matches!(&e, ReadError::Variable { variable, .. } if variable == "u"),
        "{e}"
    );
    assert_eq!(e.to_string(), "no-u.nc: variable `u`: missing");
    let bad_units = hand_made(
        "units",
        |ds| {
            defects(ds);
            ds.remove_var_attr("time", "units").unwrap();
            ds.add_var_attr_string("time", "units", "fortnights since 2015-01-01")
                .unwrap();
        },
        defect_values,
    );
    let e = read_codas_nc(&bad_units, "units.nc")
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("units.nc: variable `time`: units 'fortnights"),
        "{e}"
    );
    let backwards = hand_made("backwards", defects, |w| write_defects(w, [2.0, 1.0, 3.0]));
    let e = read_codas_nc(&backwards, "b.nc").unwrap_err().to_string();
    assert!(
        e.starts_with("b.nc: variable `time`: profile 1 at 2015-01-13T00:57:30"),
        "{e}"
    );
    let mut c = cruise();
    c.profiles.swap(0, 1);
    assert!(write_codas_nc(&c, 2015, "x", "y").is_err());
}

#[test]
fn damaged_real_files_give_errors_or_data_never_a_panic() {
    let nc = std::fs::read(crate::ws1501("WS1501_sadcp.nc")).unwrap();
    let mat = std::fs::read(crate::ws1501("WS1501_codas3_sadcp.mat")).unwrap();
    let csv = std::fs::read(crate::ws1501("WS1501_sadcp.csv")).unwrap();
    // Every 9th byte of the NetCDF header (1.4 kB) inverted in turn, and truncations.
    for i in (0..1400.min(nc.len())).step_by(9) {
        let mut b = nc.clone();
        b[i] ^= 0xff;
        let _ = read_codas_nc(&b, "damaged.nc");
    }
    for cut in (0..nc.len()).step_by(4999) {
        assert!(read_codas_nc(&nc[..cut], "cut.nc").is_err());
    }
    for i in (0..400).step_by(3).chain((400..mat.len()).step_by(997)) {
        let mut b = mat.clone();
        b[i] ^= 0xff;
        let _ = ladcp_sadcp::read_mat(&b, "damaged.mat");
    }
    // The compressed element holding `adp` ends at byte 77239 (8-byte tag at
    // 128 plus 77103 bytes); cuts after it leave `adp` whole.
    for cut in (0..77_239).step_by(2999) {
        assert!(ladcp_sadcp::read_mat(&mat[..cut], "cut.mat").is_err());
    }
    for i in (0..csv.len()).step_by(10_007) {
        let mut b = csv.clone();
        b[i] = b'x';
        let _ = read_csv(b.as_slice(), "damaged.csv");
    }
}

#[test]
fn ensemble_seconds_per_configuration_must_agree() {
    let with_configs = |seconds: [i32; 2]| {
        hand_made(
            &format!("configs-{}", seconds[1]),
            |ds| {
                defects(ds);
                ds.add_fixed_dim("num_configs", 2).unwrap();
                ds.add_var_i32("ensemble_seconds", &["num_configs"])
                    .unwrap();
            },
            move |w| {
                defect_values(w);
                w.write_var_i32("ensemble_seconds", &seconds).unwrap();
            },
        )
    };
    let d = read_codas_nc(&with_configs([120, 120]), "c.nc").unwrap();
    // End stamp 01:00 minus half of 120 s.
    assert_eq!(d.profiles[0].time, t(3600.0 - 60.0));
    assert_eq!(d.profiles[0].duration_s, 120.0);
    let e = read_codas_nc(&with_configs([120, 300]), "c.nc")
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("c.nc: variable `ensemble_seconds`: 2 differing values"),
        "{e}"
    );
}
