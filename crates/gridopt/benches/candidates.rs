//! One heading candidate on a typical cast, two ways: the fast evaluation
//! (heading moments of the linear response, `CastProblem::cost`) and the
//! naive full reprocess (`ladcp_shear::invert` with the cast's mask and the
//! candidate's rotations, then the SADCP comparison). The cast is the real
//! WS1501 FS04 (TEST_CAST_004, down- and uplooker) with its cruise's
//! shipboard ADCP, as in `tests/it/real.rs`. Single-threaded, so the
//! inverse of each time is candidates per second per core.
//!
//! `cargo bench -p ladcp-gridopt --bench candidates`

use ladcp_compass::NoCorrection;
use ladcp_gridopt::parts::{SINUSOID_MAX_HARMONIC, Scratch};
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

fn main() {
    faer::set_global_parallelism(faer::Par::Seq);
    divan::main();
}

fn processed() -> (CastResult, CastSadcp) {
    let pd0 = |f: &str| {
        ladcp_rdi::decode_file(std::path::Path::new(&format!("{DATA}{f}")))
            .expect("shared data")
            .ensembles
    };
    let (down, up) = (pd0("TEST_CAST_004_01m.000"), pd0("TEST_CAST_004_01s.000"));
    let read = |f: &str| std::fs::read(format!("{DATA}{f}")).expect("shared data");
    let ctd = read_ctd(&read("TEST_CAST_time_004.cnv"), "ctd").expect("ctd");
    let nav = read_nav(&read("WS1501_nav.csv"), "nav").expect("nav");
    let inputs = CastInputs {
        down: &down,
        up: Some(&up),
        ctd: Some(&ctd),
        nav: Some(&nav),
        correction: &NoCorrection,
        reference: &[],
    };
    let result = process_cast(&inputs, &Config::default()).expect("processes");
    let sadcp = read_path(std::path::Path::new(&format!("{DATA}WS1501_sadcp.nc"))).expect("sadcp");
    let s = &result.summary;
    let windows = select_cast(
        &sadcp,
        s.start_time,
        s.end_time,
        s.lat_deg,
        s.lon_deg,
        &WindowOptions::default(),
    )
    .expect("windows");
    (result, windows)
}

/// Candidates on a circle of amplitude 20 degrees, a new phase each call.
fn candidate(k: usize) -> (f64, f64) {
    let phase = (k as f64 * 7.0).to_radians();
    (20.0 * phase.cos(), 20.0 * phase.sin())
}

#[divan::bench]
fn fast_candidate(bencher: divan::Bencher) {
    let (result, sadcp) = processed();
    let problem: CastProblem = cast_problem(
        "004",
        "g",
        &result,
        &Config::default().inversion,
        Some(&sadcp),
        &CompareOptions::default(),
        SINUSOID_MAX_HARMONIC,
        None,
    )
    .expect("problem");
    let mut scratch = Scratch::default();
    let mut k = 0;
    bencher.bench_local(|| {
        k += 1;
        let (a, b) = candidate(k);
        problem.cost(a, b, 1e-12, &mut scratch)
    });
}

#[divan::bench(sample_count = 20)]
fn naive_candidate(bencher: divan::Bencher) {
    let (result, sadcp) = processed();
    let cfg = Config::default().inversion;
    let mut k = 0;
    bencher.bench_local(|| {
        k += 1;
        let (a, b) = candidate(k);
        let deltas = Deltas::from_fn(&result.cast, result.summary.declination_deg, |h| {
            let h = h.heading_deg.to_radians();
            a * h.sin() + b * h.cos()
        });
        let sol = invert(&result.cast, &result.profiles.mask, &deltas, &cfg).expect("inverts");
        let plan = ComparisonPlan::new(
            &sol.down.depth_m,
            &sol.up.depth_m,
            &sadcp.start,
            &sadcp.end,
            &CompareOptions::default(),
        )
        .expect("plan");
        plan.metrics(
            &sol.down.u_m_s,
            &sol.down.v_m_s,
            &sol.up.u_m_s,
            &sol.up.v_m_s,
        )
        .map(|m| m.mean_diff_magnitude_m_s)
    });
}

/// Building the cast's problem once (the linear response and its heading
/// moments): the fixed cost the fast path pays per cast.
#[divan::bench(sample_count = 10)]
fn cast_problem_setup(bencher: divan::Bencher) {
    let (result, sadcp) = processed();
    let cfg = Config::default().inversion;
    bencher.bench_local(|| {
        cast_problem(
            "004",
            "g",
            &result,
            &cfg,
            Some(&sadcp),
            &CompareOptions::default(),
            SINUSOID_MAX_HARMONIC,
            None,
        )
        .expect("problem")
    });
}

/// The heading moments alone (`HarmonicResponse::rotational`, as
/// `cast_problem` builds them) at the size of a big-cruise cast under
/// `auto`: 5000 entries (two heads of 2500 ensembles), 150 compared cells
/// (u and v of 75), every harmonic the exact and field models keep.
#[divan::bench(sample_count = 10)]
fn harmonic_moments(bencher: divan::Bencher) {
    use ladcp_gridopt::parts::{DEFAULT_MAX_HARMONIC, HarmonicResponse};
    let (n_ent, n_out) = (5000, 150);
    let mut state = 7u64;
    let mut rnd = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let heading_deg: Vec<f64> = (0..n_ent).map(|_| (rnd() + 0.5) * 360.0).collect();
    let p: Vec<f64> = (0..n_ent * n_out).map(|_| rnd()).collect();
    let base = vec![0.0; n_out];
    bencher.bench_local(|| {
        HarmonicResponse::rotational(&heading_deg, &p, &base, DEFAULT_MAX_HARMONIC)
            .expect("moments")
    });
}

/// The seed's search (`parts::search`: every cast's error field on the grid,
/// the running means, minima and sigmas) over 16 copies of the cast in one
/// group, without and with the search for breaks in the package field
/// (`detect_breaks`): what that search adds to a cruise's grid search
/// (14 boundaries tested once: identical casts give no break).
#[divan::bench(args = [false, true], sample_count = 5)]
fn search_16_casts(bencher: divan::Bencher, detect_breaks: bool) {
    let (result, sadcp) = processed();
    let inv = Config::default().inversion;
    let ids: Vec<String> = (0..16).map(|k| format!("{k:03}")).collect();
    let casts: Vec<CastProblem> = ids
        .iter()
        .map(|id| {
            cast_problem(
                id,
                "g",
                &result,
                &inv,
                Some(&sadcp),
                &CompareOptions::default(),
                SINUSOID_MAX_HARMONIC,
                None,
            )
            .map(|p| CastProblem {
                // Some earth field, as the break search reads each cast's
                // error field at its own (all equal here).
                horizontal_nt: Some(14_000.0),
                ..p
            })
            .expect("problem")
        })
        .collect();
    let cfg = ladcp_gridopt::SearchConfig {
        detect_breaks,
        ..Default::default()
    };
    bencher.bench_local(|| ladcp_gridopt::parts::search(&casts, &cfg));
}
