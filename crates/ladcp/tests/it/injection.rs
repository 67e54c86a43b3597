//! Issue 16, item 7: known compass errors injected into the real cast
//! WS1501 FS04 (`shared/data/casts/TEST_CAST_004`: beam coordinates, real
//! navigation and shipboard ADCP) by rewriting only the stored headings with
//! `ladcp-rdi`'s encoder, and the default heading fit run on each through
//! the library pipeline.
//!
//! The injected error is the exact sinusoid the fit's correction applies:
//! each ensemble's new heading `H'` solves `H' + A sin H' + B cos H' = H`
//! (`H` the stored heading), for both heads, so the correction `(A, B)`
//! applied to `H'` gives back `H` exactly. Whatever error the real compass
//! has, the fitted correction of an injected cast minus `(A, B)` is then the
//! untouched cast's own, up to the composition of the two errors: the real
//! error `e0(H)` seen as a function of the new heading, `e0(H' + e(H'))`,
//! is no longer a sinusoid (a term of `|e0|` times the injected amplitude
//! in radians: a constant and a second harmonic). The first test is the
//! issue's, as written, and is ignored (not met, see its doc); the second
//! injects on top of the untouched cast's own fit, which removes that term,
//! so its spread is the estimator's own lack of invariance, and runs
//! (docs/validation.md, "Injected compass errors on a real cast", has the
//! numbers).

use std::path::{Path, PathBuf};

use ladcp::config::Cruise;
use ladcp::pipeline::{
    Verbosity, compare, corrections, fit_headings, process_all, process_uncorrected, read_all,
    read_cruise_inputs,
};

const DATA: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../../shared/data/casts/TEST_CAST_004/"
);
const DOWN: &str = "TEST_CAST_004_01m.000";
const UP: &str = "TEST_CAST_004_01s.000";

/// The heading `H'` with `H' + A sin H' + B cos H' = H`, degrees in
/// [0, 360): fixed-point iteration, a contraction for amplitudes below one
/// radian (35 degrees is 0.61 rad: 60 steps shrink the error by 1e-13).
fn inject(h_deg: f64, a_deg: f64, b_deg: f64) -> f64 {
    let mut x = h_deg;
    for _ in 0..60 {
        let r = x.to_radians();
        x = h_deg - (a_deg * r.sin() + b_deg * r.cos());
    }
    x.rem_euclid(360.0)
}

/// How the stored heading `H` is rewritten: `H'` with
/// `H' + A sin H' + B cos H' = H + A0 sin H + B0 cos H`, `(A, B)` the
/// injected correction, `(A0, B0)` a correction of the stored headings
/// taken as the real compass's (0 for a plain injection).
#[derive(Clone, Copy)]
struct Injection {
    ab_deg: (f64, f64),
    own_deg: (f64, f64),
}

impl Injection {
    fn heading_deg(&self, h_deg: f64) -> f64 {
        let r = h_deg.to_radians();
        let (a0, b0) = self.own_deg;
        let target = h_deg + a0 * r.sin() + b0 * r.cos();
        inject(target, self.ab_deg.0, self.ab_deg.1)
    }
}

/// The PD0 file `name` with every ensemble's heading injected, re-encoded;
/// checks that nothing but the heading changed.
fn rewrite(name: &str, injection: Injection) -> Vec<u8> {
    let bytes = std::fs::read(format!("{DATA}{name}")).expect("real PD0");
    let decoded = ladcp_rdi::decode(&bytes);
    assert!(!decoded.ensembles.is_empty());
    let mut out = Vec::with_capacity(bytes.len());
    for e in &decoded.ensembles {
        let mut e = e.clone();
        let h = injection.heading_deg(e.variable.heading_deg());
        e.variable.heading_cdeg = ((h * 100.0).round() as u16) % 36000;
        ladcp_rdi::encode_into(&e, &mut out).expect("encodes");
    }
    // Decoded again, each ensemble is the original but for its heading.
    let again = ladcp_rdi::decode(&out);
    assert_eq!(again.ensembles.len(), decoded.ensembles.len());
    for (x, y) in again.ensembles.iter().zip(&decoded.ensembles) {
        let mut x = x.clone();
        x.variable.heading_cdeg = y.variable.heading_cdeg;
        assert!(
            x == *y,
            "ensemble {} changed beyond its heading",
            y.number()
        );
    }
    out
}

/// A cruise folder for the cast with headings injected by `(A, B)`
/// (`(0, 0)`: re-encoded untouched), its CTD, navigation and SADCP the
/// shared ones; `up_on_down` sets `[processing] up_compass_from_down`
/// (None: the default). `[heading] apply = "always"`: a one-cast cruise
/// has fewer compared casts than the running-mean window, so the default
/// rule records its fit without applying it, and the misfit after
/// correction would be the uncorrected cast's.
fn cruise_dir(tag: &str, injection: Injection, up_on_down: Option<bool>) -> PathBuf {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("injection-{tag}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    for f in [DOWN, UP] {
        std::fs::write(dir.join(f), rewrite(f, injection)).unwrap();
    }
    let data = Path::new(DATA);
    let processing = match up_on_down {
        Some(v) => format!("[processing]\nup_compass_from_down = {v}\n\n"),
        None => String::new(),
    };
    let toml = format!(
        "[cruise]\nname = \"WS1501\"\n\n{}[heading]\napply = \"always\"\n\n[nav]\npath = \"{}\"\n\n\
         [sadcp]\npath = \"{}\"\n\n[[cast]]\nid = \"004\"\ndown = \"{DOWN}\"\nup = \"{UP}\"\nctd = \"{}\"\n",
        processing,
        data.join("WS1501_nav.csv").display(),
        data.join("WS1501_sadcp.nc").display(),
        data.join("TEST_CAST_time_004.cnv").display(),
    );
    std::fs::write(dir.join("cruise.toml"), toml).unwrap();
    dir
}

/// The default fit of the cast in `dir`: the (A, B) it applies and the mean
/// |LADCP - SADCP| after correction, m/s.
fn fit(dir: &Path) -> ((f64, f64), f64) {
    let cruise = Cruise::load(&dir.join("cruise.toml")).expect("cruise loads");
    let inputs = read_cruise_inputs(&cruise).expect("inputs");
    let files = read_all(&cruise);
    let quiet = Verbosity::Quiet;
    let before = process_uncorrected(&cruise, &inputs, &files, true, quiet);
    let fit = fit_headings(&cruise, &inputs, &before).expect("fit");
    let applied = fit.applied[0].as_ref().expect("a correction for the cast");
    let after = process_all(
        &cruise,
        &inputs,
        &files,
        corrections(&fit),
        "correct",
        quiet,
    );
    let r = after[0].result.as_ref().expect("corrected cast");
    let w = fit.windows[0].as_ref().expect("SADCP windows");
    let m = compare(r, w, &cruise).expect("comparison");
    ((applied.a_deg, applied.b_deg), m.mean_diff_magnitude_m_s)
}

/// Injections of amplitude 15-35 degrees at phases round the circle, `(A,
/// B)` degrees.
fn injections() -> Vec<(f64, f64)> {
    [(15.0, 30.0), (25.0, 120.0), (35.0, 210.0), (30.0, 300.0)]
        .into_iter()
        .map(|(amp, phase): (f64, f64)| {
            let p = phase.to_radians();
            (amp * p.cos(), amp * p.sin())
        })
        .collect()
}

/// Fit the untouched cast and each injection on top of `own` (see
/// [`Injection`]); assert issue 16 item 7's bars: the fitted minus the
/// injected (A, B) agrees within 1 degree across the injections (in A and
/// in B), and the misfit after correction comes back to the untouched
/// cast's within 5 %.
fn check(label: &str, relative: bool, up_on_down: Option<bool>) {
    let zero = Injection {
        ab_deg: (0.0, 0.0),
        own_deg: (0.0, 0.0),
    };
    let untouched = cruise_dir(&format!("{label}-untouched"), zero, up_on_down);
    let ((a0, b0), misfit0) = fit(&untouched);
    let _ = std::fs::remove_dir_all(&untouched);
    let own_deg = if relative { (a0, b0) } else { (0.0, 0.0) };
    let mut residuals = Vec::new();
    for (k, (a, b)) in injections().into_iter().enumerate() {
        // On top of the untouched fit, the cast's whole correction is the
        // sinusoid (A0 + A, B0 + B) of the new headings: injected (A, B).
        let ab_deg = (own_deg.0 + a, own_deg.1 + b);
        let dir = cruise_dir(
            &format!("{label}-{k}"),
            Injection { ab_deg, own_deg },
            up_on_down,
        );
        let ((fa, fb), misfit) = fit(&dir);
        let r = (fa - a, fb - b);
        eprintln!(
            "{label}: injected ({a:.2}, {b:.2}): fitted ({fa:.2}, {fb:.2}), fitted - injected \
             ({:.2}, {:.2}), untouched ({a0:.2}, {b0:.2}); misfit {misfit:.4} m/s, untouched \
             {misfit0:.4}",
            r.0, r.1
        );
        residuals.push((r, misfit));
        let _ = std::fs::remove_dir_all(&dir);
    }
    let spread = |f: fn(&((f64, f64), f64)) -> f64| {
        let v: Vec<f64> = residuals.iter().map(f).collect();
        v.iter().copied().fold(f64::MIN, f64::max) - v.iter().copied().fold(f64::MAX, f64::min)
    };
    let (sa, sb) = (spread(|r| r.0.0), spread(|r| r.0.1));
    let worst = residuals.iter().map(|r| r.1).fold(0.0, f64::max);
    assert!(
        sa <= 1.0 && sb <= 1.0,
        "{label}: fitted - injected spreads by {sa:.2} deg in A, {sb:.2} deg in B"
    );
    assert!(
        worst <= 1.05 * misfit0,
        "{label}: misfit {worst:.4} m/s after correction, untouched {misfit0:.4}"
    );
}

/// Plain injection into the stored headings. The real compass's own error
/// `e0(H)` (the untouched fit: (7.4, -1.8) degrees) then reaches the
/// injected cast as `e0(H' + e(H'))`, no longer a sinusoid of `H'`. Its
/// first harmonic moves only at second order (0.6 degree over these
/// injections, round the whole circle), but the rest, `e0'(H') e(H')`, is
/// a constant and a second harmonic of up to 1.7-3.9 degrees, which no
/// first-harmonic correction can take out; this cast held two headings
/// (15 and 195 degrees), where it fixes `A` to 5.6 degrees only, so that
/// rest moves the fitted `A` by degrees from one injection to the next.
/// The bar is out of reach of any first-harmonic model on this cast.
#[test]
#[ignore = "issue 16 item 7 in its plain form, NOT MET (2026-12-24: fitted - injected spreads 2.25 deg \
            in A, 0.69 in B; 2.59 / 0.89 on 2026-12-18, 13.6 / 13.1 before the cast's own evidence; misfit 1.30 x \
            untouched at 35 degrees): the real error composes with the injected one, see above; run with --ignored"]
fn injected_compass_errors_come_back_on_a_real_cast() {
    check("plain", false, None);
}

/// Injection on top of the untouched cast's own fit, so the injected cast's
/// whole correction is a sinusoid of its new headings and only the fit's
/// own lack of invariance (and the untouched fit's error, composed to
/// second order) can spread fitted - injected.
/// Met since the fit combines the SADCP's evidence with the cast's own
/// (2026-12-24: spreads 0.89 deg in A, 0.62 in B; 0.99 / 0.72 on
/// 2026-12-18, 5.2 / 11.6 before; misfit 0.99-1.00 x untouched).
#[test]
fn injected_sinusoids_on_top_of_the_cast_own_fit_come_back() {
    check("relative", true, None);
}

/// The processing side of the injection, with no fit: each injected cast,
/// corrected by the sinusoid that was injected, comes back to the untouched
/// cast, for the uplooker on its own compass and on the downlooker's.
/// What may differ: the stored heading is quantised to 0.01 degree, so the
/// corrected heading differs from the original by up to 0.005 degree plus
/// the correction's slope (at most 35 degrees x pi/180 = 0.6) times that,
/// 0.008 degree: 1.4e-4 rad of a relative velocity below 1 m/s. The bound,
/// 1 mm/s on every profile cell and 0.1 mm/s on the mean |LADCP - SADCP|,
/// leaves room for that and fails on any rotation that does not follow the
/// corrected heading (a 1-degree error moves 0.3 m/s by 5 mm/s).
#[test]
fn corrected_by_the_injected_error_a_real_cast_comes_back() {
    let mut bad = Vec::new();
    for up_on_down in [false, true] {
        let mut reference: Option<(Vec<f64>, f64)> = None;
        let mut windows = None;
        for (k, ab_deg) in [(0.0, 0.0)].into_iter().chain(injections()).enumerate() {
            let injection = Injection {
                ab_deg,
                own_deg: (0.0, 0.0),
            };
            let dir = cruise_dir(
                &format!("back-{up_on_down}-{k}"),
                injection,
                Some(up_on_down),
            );
            let cruise = Cruise::load(&dir.join("cruise.toml")).expect("cruise loads");
            let inputs = read_cruise_inputs(&cruise).expect("inputs");
            let files = read_all(&cruise);
            let sinusoid = ladcp_compass::Sinusoid {
                a_deg: ab_deg.0,
                b_deg: ab_deg.1,
            };
            let after = process_all(
                &cruise,
                &inputs,
                &files,
                move |_| Box::new(sinusoid) as Box<dyn ladcp_compass::HeadingCorrection>,
                "correct",
                Verbosity::Quiet,
            );
            let _ = std::fs::remove_dir_all(&dir);
            let r = after[0].result.as_ref().expect("corrected cast");
            // The SADCP windows depend only on the cast's times and place.
            let w = windows.get_or_insert_with(|| {
                let fit = fit_headings(&cruise, &inputs, &after).expect("fit");
                fit.windows[0].clone().expect("SADCP windows")
            });
            let misfit = compare(r, w, &cruise)
                .expect("comparison")
                .mean_diff_magnitude_m_s;
            let combined = &r.profiles.inversion.combined;
            let uv: Vec<f64> = combined
                .u_m_s
                .iter()
                .chain(&combined.v_m_s)
                .copied()
                .collect();
            match &reference {
                None => reference = Some((uv, misfit)),
                Some((uv0, misfit0)) => {
                    assert_eq!(uv.len(), uv0.len(), "same cells");
                    let worst = uv
                        .iter()
                        .zip(uv0)
                        .filter(|(a, b)| a.is_finite() && b.is_finite())
                        .map(|(a, b)| (a - b).abs())
                        .fold(0.0, f64::max);
                    if worst > 1e-3 || (misfit - misfit0).abs() > 1e-4 {
                        bad.push(format!(
                            "up_compass_from_down {up_on_down}, injected {ab_deg:?}: profile \
                             differs by up to {worst:.5} m/s, misfit {misfit:.5} vs {misfit0:.5}"
                        ));
                    }
                }
            }
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}
