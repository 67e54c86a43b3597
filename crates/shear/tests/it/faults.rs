//! Numerical robustness on the real TEST_CAST_004 files: casts that leave
//! the inversion rank-deficient or ill-conditioned give a diagnosed error
//! or a finite, flagged solution, never NaN or absurd speeds. (No bottom
//! track and no navigation is `real::test_cast_004_relative_profile_...`;
//! an ill-conditioned reduced system is `profiles::ill_conditioning_is_an_error`.)

use ladcp_compass::NoCorrection;
use ladcp_io::ctd::{CtdSeries, read_ctd};
use ladcp_shear::{CastInputs, CastResult, Config, Referencing, process_cast};

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data/casts/");

fn files() -> (
    Vec<ladcp_rdi::Ensemble>,
    Vec<ladcp_rdi::Ensemble>,
    CtdSeries,
) {
    let pd0 = |p: &str| {
        ladcp_rdi::decode_file(std::path::Path::new(&format!("{DATA}{p}")))
            .unwrap()
            .ensembles
    };
    let ctd = std::fs::read(format!("{DATA}TEST_CAST_004/TEST_CAST_time_004.cnv")).unwrap();
    (
        pd0("TEST_CAST_004/TEST_CAST_004_01m.000"),
        pd0("TEST_CAST_004/TEST_CAST_004_01s.000"),
        read_ctd(&ctd, "TEST_CAST_time_004.cnv").unwrap(),
    )
}

/// Ocean currents above 5 m/s do not exist (the Florida Current peaks near
/// 2 m/s); anything faster, or NaN, is a numerical failure.
fn sane(r: &CastResult) {
    let p = r.final_profile();
    assert!(!p.depth_m.is_empty());
    for x in p.u_m_s.iter().chain(&p.v_m_s) {
        assert!(x.is_finite() && x.abs() < 5.0, "velocity {x} m/s");
    }
    for x in p.u_err_m_s.iter().chain(&p.v_err_m_s) {
        assert!(!x.is_nan(), "error estimate is NaN");
    }
}

/// A cast of a few ensembles: either refused with a diagnosed error, or a
/// finite profile marked as relative (nothing references it).
#[test]
fn a_cast_of_a_few_ensembles_is_refused_or_flagged() {
    let (down, up, ctd) = files();
    let mut cfg = Config::default();
    // The CTD's clock is the LADCP's here (few ensembles cannot be lagged).
    cfg.processing.clock_offset_s = Some(0.0);
    // Mid-cast, where the CTD reads far below the surface.
    for n in [1, 3, 8, 30] {
        let inputs = CastInputs {
            down: &down[900..900 + n],
            up: Some(&up[900..900 + n]),
            ctd: Some(&ctd),
            nav: None,
            correction: &NoCorrection,
            reference: &[],
        };
        match process_cast(&inputs, &cfg) {
            Ok(r) => {
                sane(&r);
                let d = &r.profiles.inversion.diagnostics;
                assert!(d.n_ensembles <= n);
                assert!(
                    d.referencing == Referencing::Relative || d.rcond > cfg.inversion.min_rcond,
                    "{n} ensembles: {d:?}"
                );
            }
            Err(e) => {
                let text = e.to_string();
                assert!(!text.is_empty());
                eprintln!("{n} ensembles: {text}");
            }
        }
    }
}

/// A package that never moves (the CTD reads one pressure all cast):
/// without lagging, every ensemble sits at one depth, so the inversion has
/// a handful of cells. The result is an error, or a profile confined to
/// that depth (plus the instrument's range), finite.
#[test]
fn a_package_that_never_moves_is_refused_or_confined() {
    let (down, up, mut ctd) = files();
    for p in ctd.pressure_dbar.iter_mut() {
        *p = 100.0;
    }
    let inputs = CastInputs {
        down: &down,
        up: Some(&up),
        ctd: Some(&ctd),
        nav: None,
        correction: &NoCorrection,
        reference: &[],
    };
    // Estimating the clock offset needs the package to move.
    let Err(e) = process_cast(&inputs, &Config::default()) else {
        panic!("a motionless CTD cannot be lagged");
    };
    assert!(e.to_string().contains("clock offset"), "{e}");
    let mut cfg = Config::default();
    cfg.processing.clock_offset_s = Some(0.0);
    match process_cast(&inputs, &cfg) {
        Ok(r) => {
            sane(&r);
            // 100 dbar is 99 m; the heads see at most ~150 m either way.
            let p = r.final_profile();
            assert!(
                p.depth_m.iter().all(|z| *z < 99.0 + 200.0),
                "{:?}",
                p.depth_m
            );
        }
        Err(e) => eprintln!("motionless package: {e}"),
    }
}
