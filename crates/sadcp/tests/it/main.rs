//! Integration tests of `ladcp-sadcp`: real WS1501 files, format round trips
//! and defects, cast selection, and the comparison metrics.

mod compare;
mod formats;
mod fuzz;
mod plausible;
mod real;
mod select;
mod sim;

use ladcp_sadcp::{SadcpCell, SadcpData, SadcpProfile, UtcTime};

/// A file of the real WS1501 cast folder.
fn ws1501(name: &str) -> std::path::PathBuf {
    std::path::PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/data/casts/TEST_CAST_004/"
    ))
    .join(name)
}

/// 2015-01-13T00:00:00Z plus `s` seconds.
fn t(s: f64) -> UtcTime {
    UtcTime::parse_iso8601("2015-01-13T00:00:00Z").unwrap() + s
}

/// A 300 s profile centred at `t(centre_s)` with the given cells.
fn profile(centre_s: f64, cells: &[(f64, f64, f64)]) -> SadcpProfile {
    SadcpProfile {
        time: t(centre_s),
        lat_deg: 26.99,
        lon_deg: -79.62,
        duration_s: 300.0,
        cells: cells
            .iter()
            .map(|&(depth_m, u_m_s, v_m_s)| SadcpCell {
                depth_m,
                u_m_s,
                v_m_s,
            })
            .collect(),
    }
}

fn data(profiles: Vec<SadcpProfile>) -> SadcpData {
    SadcpData {
        profiles,
        diagnostics: Default::default(),
    }
}
