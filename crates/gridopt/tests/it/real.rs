//! The fast evaluation against the naive full reprocess, on the real cast
//! WS1501 FS04 (TEST_CAST_004) and its cruise's shipboard ADCP.

use ladcp_compass::{NoCorrection, Planar};
use ladcp_gridopt::parts::{RotationSeries, Scratch};
use ladcp_gridopt::{CastProblem, cast_problem};
use ladcp_io::ctd::read_ctd;
use ladcp_io::nav::read_nav;
use ladcp_sadcp::{
    CastSadcp, CompareOptions, ComparisonPlan, WindowOptions, read_path, select_cast,
};
use ladcp_shear::{CastInputs, CastResult, Config, Deltas, invert, process_cast};

const DATA: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../../shared/data/casts/TEST_CAST_004/"
);

fn processed() -> (CastResult, CastSadcp) {
    let pd0 = |f: &str| {
        ladcp_rdi::decode_file(std::path::Path::new(&format!("{DATA}{f}")))
            .unwrap()
            .ensembles
    };
    let (down, up) = (pd0("TEST_CAST_004_01m.000"), pd0("TEST_CAST_004_01s.000"));
    let ctd = read_ctd(
        &std::fs::read(format!("{DATA}TEST_CAST_time_004.cnv")).unwrap(),
        "ctd",
    )
    .unwrap();
    let nav = read_nav(
        &std::fs::read(format!("{DATA}WS1501_nav.csv")).unwrap(),
        "nav",
    )
    .unwrap();
    let inputs = CastInputs {
        down: &down,
        up: Some(&up),
        ctd: Some(&ctd),
        nav: Some(&nav),
        correction: &NoCorrection,
        reference: &[],
    };
    let result = process_cast(&inputs, &Config::default()).unwrap();
    let sadcp = read_path(std::path::Path::new(&format!("{DATA}WS1501_sadcp.nc"))).unwrap();
    let s = &result.summary;
    let windows = select_cast(
        &sadcp,
        s.start_time,
        s.end_time,
        s.lat_deg,
        s.lon_deg,
        &WindowOptions::default(),
    )
    .unwrap();
    (result, windows)
}

/// The naive path: apply the correction to every ensemble, invert again
/// with the same editing, compare the new down/up profiles with the SADCP.
fn naive(result: &CastResult, sadcp: &CastSadcp, correction: impl Fn(f64) -> f64) -> f64 {
    let deltas = Deltas::from_fn(&result.cast, result.summary.declination_deg, |h| {
        correction(h.heading_deg)
    });
    let sol = invert(
        &result.cast,
        &result.profiles.mask,
        &deltas,
        &Config::default().inversion,
    )
    .unwrap();
    let plan = ComparisonPlan::new(
        &sol.down.depth_m,
        &sol.up.depth_m,
        &sadcp.start,
        &sadcp.end,
        &CompareOptions::default(),
    )
    .unwrap();
    plan.metrics(
        &sol.down.u_m_s,
        &sol.down.v_m_s,
        &sol.up.u_m_s,
        &sol.up.v_m_s,
    )
    .unwrap()
    .mean_diff_magnitude_m_s
}

#[test]
fn fast_evaluation_equals_naive_reprocess_on_a_real_cast() {
    let (result, sadcp) = processed();
    let problem: CastProblem = cast_problem(
        "004",
        "g",
        &result,
        &Config::default().inversion,
        Some(&sadcp),
        &CompareOptions::default(),
        ladcp_gridopt::parts::DEFAULT_MAX_HARMONIC,
        None,
    )
    .unwrap();
    let mut scratch = Scratch::default();
    // Uncorrected: the fast path reproduces the processed profiles' score.
    let before = problem.cost(0.0, 0.0, 1e-13, &mut scratch).unwrap();
    assert!(
        (before - naive(&result, &sadcp, |_| 0.0)).abs() < 1e-9,
        "{before}"
    );
    // Random sinusoids up to 70 degrees (fixed LCG, reproducible).
    let mut state = 99u64;
    let mut rnd = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    for _ in 0..6 {
        let (amp, phase) = (70.0 * rnd(), 360.0 * rnd());
        let (a, b) = (
            amp * phase.to_radians().cos(),
            amp * phase.to_radians().sin(),
        );
        let fast = problem.cost(a, b, 1e-13, &mut scratch).unwrap();
        let slow = naive(&result, &sadcp, |h| {
            a * h.to_radians().sin() + b * h.to_radians().cos()
        });
        // The brief's bound: 1e-6 m/s at every candidate.
        assert!(
            (fast - slow).abs() < 1e-6,
            "A {a} B {b}: fast {fast} naive {slow}"
        );
    }
    // The exact 2-D model through its DFT series.
    let p = Planar::new(0.6, 130.0).unwrap();
    let series = RotationSeries::from_fn(|h| p.correction_deg(h), 256, 0, 1e-12).unwrap();
    let mut buf = (Vec::new(), Vec::new());
    let fast = problem.cost_series(&series, &mut buf).unwrap();
    let slow = naive(&result, &sadcp, |h| p.correction_deg(h));
    assert!(
        (fast - slow).abs() < 1e-6,
        "exact model: fast {fast} naive {slow}"
    );
}
