//! End-to-end processing of the real cast AB1705_004: PD0 decoding of both
//! heads, CTD parsing, clock offset, assembly, editing, inversion, shear
//! method; single-threaded.
//!
//! `cargo bench -p ladcp-shear --bench process`

use ladcp_compass::NoCorrection;
use ladcp_io::ctd::read_ctd;
use ladcp_shear::{CastInputs, Config, process_cast};

const DATA: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../../shared/data/casts/AB1705_004/"
);

fn main() {
    faer::set_global_parallelism(faer::Par::Seq);
    divan::main();
}

struct Bytes {
    down: Vec<u8>,
    up: Vec<u8>,
    ctd: Vec<u8>,
}

fn bytes() -> Bytes {
    let read = |n: &str| std::fs::read(format!("{DATA}{n}")).expect("shared data");
    Bytes {
        down: read("AB1705_004_01m.000"),
        up: read("AB1705_004_01s.000"),
        ctd: read("AB1705_time_004.cnv"),
    }
}

#[divan::bench(sample_count = 20)]
fn ab1705_004_end_to_end(bencher: divan::Bencher) {
    let b = bytes();
    bencher.bench(|| {
        let down = ladcp_rdi::decode(&b.down).ensembles;
        let up = ladcp_rdi::decode(&b.up).ensembles;
        let ctd = read_ctd(&b.ctd, "AB1705_time_004.cnv").expect("ctd");
        let inputs = CastInputs {
            down: &down,
            up: Some(&up),
            ctd: Some(&ctd),
            nav: None,
            correction: &NoCorrection,
            reference: &[],
        };
        process_cast(&inputs, &Config::default()).expect("processes")
    });
}

#[divan::bench(sample_count = 20)]
fn ab1705_004_profiles_only(bencher: divan::Bencher) {
    let b = bytes();
    let down = ladcp_rdi::decode(&b.down).ensembles;
    let up = ladcp_rdi::decode(&b.up).ensembles;
    let ctd = read_ctd(&b.ctd, "AB1705_time_004.cnv").expect("ctd");
    let inputs = CastInputs {
        down: &down,
        up: Some(&up),
        ctd: Some(&ctd),
        nav: None,
        correction: &NoCorrection,
        reference: &[],
    };
    let r = process_cast(&inputs, &Config::default()).expect("processes");
    let cfg = Config::default();
    bencher.bench(|| {
        ladcp_shear::process_profiles(&r.cast, &cfg.editing, &cfg.inversion, &r.deltas)
            .expect("profiles")
    });
}

#[divan::bench(sample_count = 20)]
fn ab1705_004_heading_response(bencher: divan::Bencher) {
    let r = processed();
    let cfg = Config::default();
    bencher.bench(|| {
        ladcp_shear::heading_response(
            &r.cast,
            &r.profiles.mask,
            &cfg.inversion,
            &ladcp_shear::ResponseSpec::default(),
        )
        .expect("response")
    });
}

/// AB1705_004 processed (uncorrected), as a heading fit's first pass.
fn processed() -> ladcp_shear::CastResult {
    let b = bytes();
    let down = ladcp_rdi::decode(&b.down).ensembles;
    let up = ladcp_rdi::decode(&b.up).ensembles;
    let ctd = read_ctd(&b.ctd, "AB1705_time_004.cnv").expect("ctd");
    let inputs = CastInputs {
        down: &down,
        up: Some(&up),
        ctd: Some(&ctd),
        nav: None,
        correction: &NoCorrection,
        reference: &[],
    };
    process_cast(&inputs, &Config::default()).expect("processes")
}

/// The cast's own heading correction (`fit_consistency`) with the default
/// design (`design = "default"`), and with session 9's (`"wide-only"`: the
/// 3-degree design alone, the inversion's own cells) as the reference.
#[divan::bench(sample_count = 10, args = ["default", "wide-only"])]
fn ab1705_004_consistency_fit(bencher: divan::Bencher, design: &str) {
    let r = processed();
    let cfg = Config::default();
    let c = match design {
        "default" => ladcp_shear::ConsistencyConfig::default(),
        _ => ladcp_shear::ConsistencyConfig {
            refine_step_deg: 3.0,
            cells_per_cell: 1,
            ..Default::default()
        },
    };
    bencher.bench(|| ladcp_shear::fit_consistency(&r, &cfg.inversion, &c).expect("a minimum"));
}
