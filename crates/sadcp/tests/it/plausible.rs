//! Physical plausibility checks of the SADCP readers: a cell's |u| or |v|
//! beyond 5 m/s drops that cell (not the profile), a position out of range
//! is set missing, a time outside 1980..2100 drops the profile; each is
//! named (profile and cell index and variable, or line and column), every
//! other value kept unchanged.

use ladcp_sadcp::{
    CsvRowDefect, Implausible, MAX_SPEED_M_S, SadcpData, read_codas_nc, read_csv, read_mat,
    write_codas_nc,
};

const EXAMPLE_SADCP: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures/example/sadcp/");

fn example_nc() -> SadcpData {
    let bytes = std::fs::read(format!("{EXAMPLE_SADCP}sadcp.nc")).unwrap();
    read_codas_nc(&bytes, "sadcp.nc").unwrap()
}

/// The case: `u = 50 m/s` in every cell of the example's SADCP.
/// Every cell is dropped and named; every profile stays, without cells
/// (the comparison windows then have no good cell: no correction).
#[test]
fn absurd_velocity_in_every_cell_drops_every_cell() {
    let clean = example_nc();
    assert!(clean.diagnostics.implausible.is_empty());
    let n_cells = clean.diagnostics.n_good_cells;
    assert!(n_cells > 100);
    let mut absurd = clean.clone();
    for p in &mut absurd.profiles {
        for c in &mut p.cells {
            c.u_m_s = 50.0;
        }
    }
    let bytes = write_codas_nc(&absurd, 2018, "x", "y").unwrap();
    let got = read_codas_nc(&bytes, "absurd.nc").unwrap();
    assert_eq!(got.profiles.len(), clean.profiles.len());
    assert!(got.profiles.iter().all(|p| p.cells.is_empty()));
    assert_eq!(got.diagnostics.implausible.len(), n_cells);
    assert!(
        got.diagnostics
            .implausible
            .iter()
            .all(|i| i.variable == "u" && i.value == 50.0 && i.cell.is_some())
    );
    assert_eq!(got.diagnostics.n_all_flagged_profiles, clean.profiles.len());
}

/// One cell of one profile at 5.5 m/s (v), another at exactly -5 m/s (kept),
/// one profile at latitude 999 (position set missing), one profile dated
/// 2150 (dropped): exactly those, named; every other value as in the clean
/// file.
#[test]
fn netcdf_implausible_values_are_named_and_only_they_dropped() {
    let clean = example_nc();
    let mut bad = clean.clone();
    bad.profiles[3].cells[2].v_m_s = 5.5;
    bad.profiles[4].cells[0].u_m_s = -MAX_SPEED_M_S;
    bad.profiles[5].lat_deg = 999.0;
    let last = bad.profiles.len() - 1;
    bad.profiles[last].time = ladcp_sadcp::UtcTime::parse_iso8601("2150-01-01T00:00:00Z").unwrap();
    let got = read_codas_nc(&write_codas_nc(&bad, 2018, "x", "y").unwrap(), "bad.nc").unwrap();
    let d = &got.diagnostics.implausible;
    assert_eq!(d.len(), 3, "{d:?}");
    assert_eq!(
        d[0],
        Implausible {
            profile: 3,
            cell: Some(2),
            variable: "v",
            value: 5.5,
            range: (-5.0, 5.0)
        }
    );
    assert_eq!(
        d[0].to_string(),
        "profile 3, cell 2: variable `v`: 5.5 outside the plausible range -5 to 5 (cell dropped)"
    );
    assert_eq!((d[1].profile, d[1].cell, d[1].variable), (5, None, "lat"));
    assert_eq!(
        (d[2].profile, d[2].cell, d[2].variable),
        (last, None, "time")
    );
    assert!(d[2].to_string().ends_with("(profile dropped)"), "{}", d[2]);
    let text: Vec<String> = got.diagnostics.defects().collect();
    assert_eq!(text.len(), 3);
    assert_eq!(text[0], d[0].to_string());

    let mut want = clean.clone();
    want.profiles[3].cells.remove(2);
    want.profiles[4].cells[0].u_m_s = -MAX_SPEED_M_S;
    want.profiles[5].lat_deg = f64::NAN;
    want.profiles.pop();
    assert_eq!(got.profiles.len(), want.profiles.len());
    for (k, (g, w)) in got.profiles.iter().zip(&want.profiles).enumerate() {
        assert_eq!(g.time, w.time, "profile {k}");
        assert_eq!(g.cells, w.cells, "profile {k}");
        assert_eq!(g.lon_deg, w.lon_deg, "profile {k}");
        assert!(
            g.lat_deg == w.lat_deg || (k == 5 && g.lat_deg.is_nan()),
            "profile {k}"
        );
    }
    assert_eq!(got.diagnostics.n_no_position_profiles, 1);
}

/// The example's SADCP as CSV, with a byte-order mark and one row's `u`
/// made 50 m/s: that row is named and skipped, every other returned.
#[test]
fn csv_row_with_an_absurd_velocity_is_named_and_skipped() {
    let text = std::fs::read_to_string(format!("{EXAMPLE_SADCP}sadcp.csv")).unwrap();
    let clean = read_csv(text.as_bytes(), "sadcp.csv").unwrap();
    assert!(clean.diagnostics.damaged_rows.is_empty());
    let header_line = text.lines().position(|l| l.starts_with("time,")).unwrap() + 1;
    let header: Vec<&str> = text
        .lines()
        .nth(header_line - 1)
        .unwrap()
        .split(',')
        .collect();
    let u_col = header.iter().position(|h| *h == "u_m_s").unwrap();
    let line = header_line + 100;
    let mut damaged = String::from("\u{feff}");
    let mut removed = None;
    for (i, l) in text.lines().enumerate() {
        if i + 1 == line {
            let mut f: Vec<&str> = l.split(',').collect();
            removed = Some((f[0].to_string(), f[3].parse::<f64>().unwrap()));
            f[u_col] = "-50";
            damaged.push_str(&f.join(","));
        } else {
            damaged.push_str(l);
        }
        damaged.push('\n');
    }
    let got = read_csv(damaged.as_bytes(), "sadcp.csv").unwrap();
    let rows = &got.diagnostics.damaged_rows;
    assert_eq!(rows.len(), 1);
    assert_eq!(rows[0].line, line as u64);
    assert_eq!(
        rows[0].defect,
        CsvRowDefect::OutOfRange {
            column: "u_m_s",
            value: -50.0,
            range: (-5.0, 5.0)
        }
    );
    // Every other cell as in the clean file.
    let (time, depth) = removed.unwrap();
    let time = ladcp_sadcp::UtcTime::parse_iso8601(&time).unwrap();
    let mut want = clean.clone();
    let p = want.profiles.iter_mut().find(|p| p.time == time).unwrap();
    p.cells.retain(|c| c.depth_m != depth);
    assert_eq!(got.profiles, want.profiles);
    assert_eq!(
        got.diagnostics.n_good_cells + 1,
        clean.diagnostics.n_good_cells
    );
}

/// A row dated 2150, and a row whose `u` carries terminal control bytes:
/// both named, the control bytes escaped in the message.
#[test]
fn csv_times_outside_the_epoch_and_control_bytes_are_named() {
    let text = "time,lat,lon,depth_m,u_m_s,v_m_s\n\
        2015-01-13T00:00:00Z,26.9,-79.6,20,0.1,0.2\n\
        2150-01-13T00:00:00Z,26.9,-79.6,20,0.1,0.2\n\
        2015-01-13T00:00:00Z,26.9,-79.6,30,\x1b[2J\x07,0.2\n";
    let got = read_csv(text.as_bytes(), "s.csv").unwrap();
    assert_eq!(got.profiles.len(), 1);
    let rows = &got.diagnostics.damaged_rows;
    assert_eq!(rows.len(), 2);
    assert_eq!(rows[0].line, 3);
    assert!(matches!(
        rows[0].defect,
        CsvRowDefect::TimeOutOfRange { .. }
    ));
    assert_eq!(
        rows[1].to_string(),
        "line 4: column `u_m_s`: bad value '\\u{1b}[2J\\u{7}' (row skipped)"
    );
}

/// The real WS1501 files (NetCDF and MATLAB) pass every check.
#[test]
fn real_ws1501_files_pass_every_check() {
    let nc = std::fs::read(crate::ws1501("WS1501_sadcp.nc")).unwrap();
    let nc = read_codas_nc(&nc, "nc").unwrap();
    assert!(nc.diagnostics.implausible.is_empty());
    assert!(nc.diagnostics.n_good_cells > 0);
    let mat = std::fs::read(crate::ws1501("WS1501_codas3_sadcp.mat")).unwrap();
    let mat = read_mat(&mat, "mat").unwrap();
    assert!(mat.diagnostics.implausible.is_empty());
    assert!(mat.diagnostics.n_good_cells > 0);
}
