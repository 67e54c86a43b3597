//! Casts from ladcp-sim, through the real file formats (PD0, SBE .cnv and
//! CSV CTD, GPS CSV), against the simulator's truth.

use std::collections::BTreeMap;

use ladcp_compass::{HeadingCorrection, NoCorrection};
use ladcp_io::ctd::read_ctd;
use ladcp_io::nav::read_nav;
use ladcp_shear::{CastInputs, Config, Profile, process_cast};

struct Truth {
    depth_m: Vec<f64>,
    u_m_s: Vec<f64>,
    v_m_s: Vec<f64>,
}

fn truth_profile(csv: &[u8]) -> Truth {
    let text = String::from_utf8_lossy(csv);
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).expect("column");
    let (cz, cu, cv) = (col("depth_m"), col("u_m_s"), col("v_m_s"));
    let mut t = Truth {
        depth_m: Vec::new(),
        u_m_s: Vec::new(),
        v_m_s: Vec::new(),
    };
    for l in lines {
        let f: Vec<f64> = l.split(',').map(|x| x.parse().expect("number")).collect();
        t.depth_m.push(f[cz]);
        t.u_m_s.push(f[cu]);
        t.v_m_s.push(f[cv]);
    }
    t
}

/// RMS (per component) of the profile minus the truth averaged over each
/// cell, m/s.
fn rms_vs_truth(p: &Profile, t: &Truth) -> f64 {
    let dz = p.depth_m[1] - p.depth_m[0];
    let (mut ss, mut n) = (0.0, 0);
    for ((z, u), v) in p.depth_m.iter().zip(&p.u_m_s).zip(&p.v_m_s) {
        let inside: Vec<usize> = (0..t.depth_m.len())
            .filter(|&k| (t.depth_m[k] - z).abs() < 0.5 * dz)
            .collect();
        if inside.is_empty() {
            continue;
        }
        let m = inside.len() as f64;
        let tu = inside.iter().map(|&k| t.u_m_s[k]).sum::<f64>() / m;
        let tv = inside.iter().map(|&k| t.v_m_s[k]).sum::<f64>() / m;
        ss += (u - tu).powi(2) + (v - tv).powi(2);
        n += 1;
    }
    assert!(n > 10);
    (ss / (2 * n) as f64).sqrt()
}

/// One simulated cast's decoded inputs.
struct CastFiles {
    down: Vec<ladcp_rdi::Ensemble>,
    up: Vec<ladcp_rdi::Ensemble>,
    ctd: ladcp_io::ctd::CtdSeries,
    nav: ladcp_io::nav::NavSeries,
}

/// Cast `id`'s heads, CTD (`.cnv` or CSV) and the cruise's navigation, from
/// a simulated cruise's files.
fn cast_files(files: &BTreeMap<String, Vec<u8>>, id: &str) -> CastFiles {
    let pd0 = |name: String| ladcp_rdi::decode(&files[&name]).ensembles;
    let ctd_name = files
        .keys()
        .find(|n| n.starts_with(&format!("ctd/{id}")))
        .expect("ctd file");
    CastFiles {
        down: pd0(format!("raw/{id}_dn.000")),
        up: pd0(format!("raw/{id}_up.000")),
        ctd: read_ctd(&files[ctd_name], ctd_name).expect("ctd"),
        nav: read_nav(&files["nav/nav.csv"], "nav.csv").expect("nav"),
    }
}

/// Every file of a simulated cruise, by its path, in memory.
fn files_of(cruise: &ladcp_sim::Cruise) -> BTreeMap<String, Vec<u8>> {
    let mut files = BTreeMap::new();
    cruise
        .write_files(&mut |name, bytes| {
            files.insert(name.to_string(), bytes.to_vec());
            Ok(())
        })
        .expect("files");
    files
}

// The bars on synthetic casts with true headings: inverse profile
// within 2 cm/s RMS of the true profile, shear method within 3 cm/s, clock
// offset within one ensemble (1.3 s); the same casts with the compass error
// (about 20 degrees here) left uncorrected visibly worse.
#[test]
fn simulated_casts_recover_the_truth() {
    let mut cruise = ladcp_sim::Cruise::build(ladcp_sim::Scenario::Example, 1).expect("cruise");
    cruise.casts.truncate(2);
    let files = files_of(&cruise);
    let truth: toml::Table =
        toml::from_str(&String::from_utf8_lossy(&files["truth/truth.toml"])).expect("truth");
    let casts = truth["cast"].as_array().expect("casts");
    let nav = read_nav(&files["nav/nav.csv"], "nav.csv").expect("nav");
    for (index, (id, ctd_name)) in [("001", "ctd/001.cnv"), ("002", "ctd/002.csv")]
        .into_iter()
        .enumerate()
    {
        let t = casts
            .iter()
            .find(|c| c["id"].as_str() == Some(id))
            .expect("truth of cast");
        let down = ladcp_rdi::decode(&files[&format!("raw/{id}_dn.000")]).ensembles;
        let ctd = read_ctd(&files[ctd_name], ctd_name).expect("ctd");
        let sim = cruise.simulate_cast(index).expect("simulate");
        let profile = truth_profile(&files[&format!("truth/profiles/{id}.csv")]);
        let run = |correction: &dyn HeadingCorrection, declination_deg: Option<f64>| {
            let inputs = CastInputs {
                down: &down,
                up: None,
                ctd: Some(&ctd),
                nav: Some(&nav),
                correction,
                reference: &[],
            };
            let mut cfg = Config::default();
            cfg.processing.declination_deg = declination_deg;
            process_cast(&inputs, &cfg).expect("processes")
        };
        let good = run(&sim.compass, None);
        let bad = run(&NoCorrection, None);
        let no_decl = run(&NoCorrection, Some(0.0));
        let offset_true = t["clock_offset_s"].as_float().expect("offset");
        let inv = rms_vs_truth(good.final_profile(), &profile);
        let shear = rms_vs_truth(&good.profiles.shear, &profile);
        let uncorrected = rms_vs_truth(bad.final_profile(), &profile);
        let raw = rms_vs_truth(no_decl.final_profile(), &profile);
        let decl_true = t["declination_deg"].as_float().expect("declination");
        eprintln!(
            "sim cast {id}: clock offset {:.2} s (truth {offset_true:.2}), declination {:.2} (truth {decl_true:.2}), inverse rms {inv:.4}, shear rms {shear:.4}, uncorrected inverse rms {uncorrected:.4}, and without declination {raw:.4} m/s",
            good.summary.clock_offset_s, good.summary.declination_deg
        );
        assert!((good.summary.clock_offset_s - offset_true).abs() < 1.3);
        // The simulator and we both evaluate IGRF-14 (ladcp-compass) at
        // nearly the same place and time: 0.1 degree.
        assert!((good.summary.declination_deg - decl_true).abs() < 0.1);
        assert!(inv < 0.02, "inverse rms {inv}");
        assert!(shear < 0.03, "shear rms {shear}");
        // A heading-dependent error on a spinning package mostly averages
        // out (first order; what is left is a ~3 % shrinking of the
        // relative velocity for 20 degrees): worse, but only slightly. A
        // uniform 20-degree error (no declination) rotates the whole
        // profile: its error is 2 sin(10 deg) = 0.35 of the true speed,
        // which dominates the noise here (the true speed is ~5 cm/s).
        assert!(uncorrected > inv, "uncorrected {uncorrected} vs {inv}");
        let speed = (profile
            .u_m_s
            .iter()
            .zip(&profile.v_m_s)
            .map(|(u, v)| u * u + v * v)
            .sum::<f64>()
            / profile.u_m_s.len() as f64)
            .sqrt();
        let expected = (inv * inv + (0.347 * speed).powi(2) / 2.0).sqrt();
        eprintln!(
            "  true rms speed {speed:.3} m/s, expected error without declination {expected:.4} m/s"
        );
        assert!(
            raw > 1.5 * inv && raw > 0.5 * expected,
            "no declination {raw} vs {inv}"
        );
    }
}

// A full-depth north-atlantic cast with an uplooker (cast 018: compass
// r = 0.85, the uplooker's clock 1.44 s off the downlooker's), noise-free,
// with the TRUE compass correction. Both simulated heads read the same
// compass, so the true up/down compass offset is 0. The old estimator
// (bins nearest the package, raw velocities, the downlooker's ping time)
// found -1.6 degrees, and removing it put the inversion 2.86 cm/s RMS off
// the truth; without the uplooker's clock offset its pings were matched
// 1.4 s off.
#[test]
fn uplooker_offset_and_clock_on_a_full_depth_cast() {
    let cast = Cast018::new(|_| {});
    let spec = &cast.spec;
    assert!((spec.clock_offset_up_s - spec.clock_offset_s).abs() > 1.0);
    let (inv, r) = cast.process(&Config::default());
    let o = r.up_down_offset.expect("offset estimated");
    let offset = o.offset_deg;
    eprintln!("cast 018: up/down offset {o:?}, inverse rms {inv:.4} m/s");
    // The uplooker's clock offset is estimated (log) and within one
    // ensemble of the truth; the clock of the downlooker as before.
    let up_clock = r
        .log
        .iter()
        .find_map(|e| match e {
            ladcp_shear::LogEvent::UpClockEstimated { offset_s } => Some(*offset_s),
            _ => None,
        })
        .expect("uplooker clock logged");
    assert!(
        (up_clock - spec.clock_offset_up_s).abs() < 0.65,
        "{up_clock}"
    );
    // What is left of the offset comes from the downlooker-only profile it
    // is measured against (1 cm/s off here): 0.5 degree of a relative
    // velocity of 0.5 m/s is 0.4 cm/s.
    assert!(offset.abs() < 0.5, "offset {offset}");
    // Noise-free with true headings: the downlooker-only example cruise
    // reaches 0.55 cm/s; 1 cm/s leaves room for the offset's remainder and
    // is a third of the old error.
    assert!(inv < 0.01, "inverse rms {inv}");
    // The heads are mounted alike (north-atlantic: mounting 0): each keeps
    // its own compass, and a heading fit's first pass estimates no offset.
    let (m, applied) = r.mounting().expect("mounting logged");
    assert!(m.abs() < 0.5 && !applied, "mounting {m}, applied {applied}");
    let mut first = Config::default();
    first.processing.first_pass_of_fit = true;
    let (_, f) = cast.process(&first);
    assert_eq!(f.up_down_offset, None);
}

// The up/down offset's gate on the same cast, with noise and the TRUE
// compass correction: an uplooker whose compass reads 1.5 degrees high
// (its velocities turned 1.5 degrees clockwise) has an offset of -1.5 to
// find, and removing it brings the profile nearer the truth than leaving
// it; without the bias, whatever is estimated stays within its noise and
// the cast is the one processed without an offset estimate at all.
#[test]
fn an_up_down_offset_is_removed_only_where_it_stands_out_of_its_noise() {
    let biased = Cast018::new(|c| {
        c.noise = true;
        c.up.as_mut().expect("uplooker").compass_bias_deg = 1.5;
    });
    let (inv, r) = biased.process(&Config::default());
    let o = r.up_down_offset.expect("offset estimated");
    let mut off = Config::default();
    off.processing.up_down_offset = false;
    let (inv_kept, _) = biased.process(&off);
    eprintln!("biased by 1.5 deg: {o:?}; inverse rms {inv:.4} m/s removed, {inv_kept:.4} kept");
    // Three standard errors: a 0.3 % chance of failing for a calibrated
    // one (its calibration over many casts: docs/validation.md, session 17).
    assert!(
        o.removed && (o.offset_deg + 1.5).abs() < 3.0 * o.sigma_deg,
        "{o:?}"
    );
    assert!(inv < inv_kept, "removed {inv}, kept {inv_kept}");

    let plain = Cast018::new(|c| c.noise = true);
    let (inv, r) = plain.process(&Config::default());
    let o = r.up_down_offset.expect("offset estimated");
    let (inv_off, _) = plain.process(&off);
    eprintln!("no bias: {o:?}; inverse rms {inv:.4} m/s, {inv_off:.4} without an estimate");
    assert!(!o.removed && r.up_down_offset_deg().is_none(), "{o:?}");
    assert_eq!(inv, inv_off);
}

/// The first harmonic `(A, B)` of cast `id` in a simulated cruise's truth.
fn true_first_harmonic(files: &BTreeMap<String, Vec<u8>>, id: &str) -> (f64, f64) {
    let truth: toml::Table =
        toml::from_str(&String::from_utf8_lossy(&files["truth/truth.toml"])).expect("truth");
    let t = truth["cast"]
        .as_array()
        .expect("casts")
        .iter()
        .find(|c| c["id"].as_str() == Some(id))
        .expect("truth of cast");
    let f = |k: &str| t[k].as_float().expect(k);
    (f("a_deg"), f("b_deg"))
}

/// A cast's own heading fit ([`own_fit_alone`]).
struct OwnFit {
    id: String,
    fit: ladcp_shear::ConsistencyFit,
    /// The truth's first harmonic `(A, B)`, degrees.
    truth: (f64, f64),
    /// The uncorrected processing the fit was made on.
    result: ladcp_shear::CastResult,
}

/// Cast `k` of `full` simulated alone (with or without noise), processed
/// without correction, and the correction its pings support by themselves
/// (`fit_consistency`, defaults), with its id and the truth's first
/// harmonic.
fn own_fit_alone(full: &ladcp_sim::Cruise, k: usize, noise: bool) -> OwnFit {
    let mut cruise = full.clone();
    cruise.noise = noise;
    cruise.casts = vec![full.casts[k].clone()];
    let id = cruise.casts[0].id.clone();
    let files = files_of(&cruise);
    let CastFiles { down, up, ctd, nav } = cast_files(&files, &id);
    let inputs = CastInputs {
        down: &down,
        up: Some(&up),
        ctd: Some(&ctd),
        nav: Some(&nav),
        correction: &NoCorrection,
        reference: &[],
    };
    let cfg = Config::default();
    let r = process_cast(&inputs, &cfg).expect("processes");
    let fit =
        ladcp_shear::fit_consistency(&r, &cfg.inversion, &Default::default()).expect("a minimum");
    let truth = true_first_harmonic(&files, &id);
    OwnFit {
        id,
        fit,
        truth,
        result: r,
    }
}

// The correction a cast supports by itself (`fit_consistency`: the pings
// agree best), from the UNCORRECTED processing, without the shipboard ADCP,
// against the simulator's truth, on north-atlantic casts (exact 2-D compass
// errors). Cast 018: spinning, r = 0.85, first harmonic of 44 degrees;
// and the first vane cast, one heading held. Noise-free, the spinning cast's
// minimum is the truth to 0.5 degree (the search's own resolution: a third
// of its 3-degree design, and the 2-D model at r = 0.85 against a first
// harmonic). With noise, the error is within 3 sigma per component (a
// 0.3 % chance each, were the sigma right). The vane's sigma is large:
// holding one heading, the cast cannot tell a heading-dependent error, and
// says so.
#[test]
fn a_cast_supports_its_own_heading_correction() {
    let full = ladcp_sim::Cruise::build(
        ladcp_sim::Scenario::NorthAtlantic,
        ladcp_sim::Scenario::DEFAULT_SEED,
    )
    .expect("cruise");
    let vane = full
        .casts
        .iter()
        .position(|c| c.motion.heading.kind == "vane")
        .expect("a vane cast");
    for (k, noise) in [(17, false), (17, true), (vane, true)] {
        let OwnFit {
            id,
            fit: f,
            truth: (a0, b0),
            ..
        } = own_fit_alone(&full, k, noise);
        let (sa, sb) = f.sigma_deg();
        let (ea, eb) = (f.a_deg - a0, f.b_deg - b0);
        eprintln!(
            "cast {id} (noise {noise}): ({:.2}, {:.2}) against ({a0:.2}, {b0:.2}), sigma ({sa:.2}, {sb:.2}), uplooker {:?}, {} steps",
            f.a_deg, f.b_deg, f.up_rotation_deg, f.iterations
        );
        assert!(f.converged);
        match (k, noise) {
            (17, false) => assert!(ea.hypot(eb) < 0.5, "({ea}, {eb})"),
            (17, true) => {
                assert!(ea.abs() < 3.0 * sa && eb.abs() < 3.0 * sb, "({ea}, {eb})");
                assert!(sa < 2.0 && sb < 2.0, "({sa}, {sb})");
            }
            _ => {
                assert!(ea.abs() < 3.0 * sa && eb.abs() < 3.0 * sb, "({ea}, {eb})");
                assert!(sa.max(sb) > 2.0, "vane ({sa}, {sb})");
            }
        }
    }
}

// No bias in the cast's own correction where the compass error is large:
// north-atlantic's (seed 13, not the fixtures') spinning casts 016-022 of
// its second group (r = 0.8-0.85, first harmonics of 36-44 degrees in A),
// noise-free, each fitted on its own. Their mean error is the fit's bias,
// as no noise averages it. With the 3-degree design alone and the
// inversion's 16-m cells it was -0.16 degree in A (each cast -0.1 to -0.2,
// two to four of their noise-free sigmas: the quadratic's third-order
// error and the ocean's shear across a cell); with the narrow design and
// half-cells it is -0.06. The bar, 0.1 degree in each component, is a
// tenth of the sigma these casts report with noise.
#[test]
fn a_cast_own_correction_is_unbiased_at_large_r() {
    let full = ladcp_sim::Cruise::build(ladcp_sim::Scenario::NorthAtlantic, 13).expect("cruise");
    let spins: Vec<usize> = (15..22)
        .filter(|&k| full.casts[k].motion.heading.kind == "spin")
        .collect();
    assert!(spins.len() >= 4, "{spins:?}");
    let (mut ea, mut eb) = (Vec::new(), Vec::new());
    for k in spins {
        let OwnFit {
            id,
            fit: f,
            truth: (a0, b0),
            ..
        } = own_fit_alone(&full, k, false);
        eprintln!(
            "cast {id}: ({:+.3}, {:+.3}) off ({a0:.2}, {b0:.2})",
            f.a_deg - a0,
            f.b_deg - b0
        );
        ea.push(f.a_deg - a0);
        eb.push(f.b_deg - b0);
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (ma, mb) = (mean(&ea), mean(&eb));
    eprintln!("mean error ({ma:+.3}, {mb:+.3}) degrees");
    assert!(ma.abs() < 0.1 && mb.abs() < 0.1, "({ma}, {mb})");
}

// Outliers judged under the measured headings are the bins that disagree
// with those headings, and removing them pulls a fit towards the measured
// headings: towards no correction. The heading fit's second round judges
// them under the first round's correction (`judged_under`). The same
// spinning casts as above (north-atlantic seed 13, first harmonics of
// 41-51 degrees), now with noise, each fitted on its own, then again with
// its outliers judged under its own first fit: the same pings, so the
// difference between the two fits is the mask's alone. Every cast's fit
// must move outwards (away from no correction), and the move must be a
// change of amplitude, not of phase (its mean tangential part under a
// quarter of its mean radial part). Judged under no correction, the cast
// is the uncorrected processing's exactly.
#[test]
fn outliers_judged_under_the_correction_do_not_shrink_it() {
    let full = ladcp_sim::Cruise::build(ladcp_sim::Scenario::NorthAtlantic, 13).expect("cruise");
    let cfg = Config::default();
    let spins: Vec<usize> = (15..22)
        .filter(|&k| full.casts[k].motion.heading.kind == "spin")
        .collect();
    assert!(spins.len() >= 4, "{spins:?}");
    let (mut radial_moves, mut tangential_moves) = (Vec::new(), Vec::new());
    for (n, k) in spins.into_iter().enumerate() {
        let own = own_fit_alone(&full, k, true);
        if n == 0 {
            let same = ladcp_shear::judged_under(&own.result, &NoCorrection, &cfg).expect("edits");
            assert_eq!(same.profiles, own.result.profiles);
        }
        let (a0, b0) = own.truth;
        let amp = a0.hypot(b0);
        // Components of a fit's error along the truth and across it, degrees.
        let parts = |f: &ladcp_shear::ConsistencyFit| {
            let (ea, eb) = (f.a_deg - a0, f.b_deg - b0);
            ((ea * a0 + eb * b0) / amp, (eb * a0 - ea * b0) / amp)
        };
        let again = ladcp_shear::judged_under(&own.result, &own.fit.planar, &cfg).expect("edits");
        let fit = ladcp_shear::fit_consistency(&again, &cfg.inversion, &Default::default())
            .expect("a minimum");
        let (r0, t0) = parts(&own.fit);
        let (r1, t1) = parts(&fit);
        eprintln!(
            "cast {}: amplitude {amp:.1}, error along {r0:+.3} -> {r1:+.3}, across {t0:+.3} -> {t1:+.3} deg; outliers {} -> {}",
            own.id, own.result.profiles.mask.counts.outlier, again.profiles.mask.counts.outlier,
        );
        radial_moves.push(r1 - r0);
        tangential_moves.push(t1 - t0);
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    assert!(radial_moves.iter().all(|&m| m > 0.0), "{radial_moves:?}");
    assert!(
        mean(&tangential_moves).abs() < 0.25 * mean(&radial_moves),
        "{radial_moves:?} {tangential_moves:?}"
    );
}

/// North-atlantic cast 018 (full depth, with an uplooker), noise-free,
/// simulated once after a change to the cruise, to be processed with true
/// headings under several configurations.
struct Cast018 {
    spec: ladcp_sim::CastSpec,
    files: CastFiles,
    compass: ladcp_compass::CompassModel,
    truth: Truth,
}

impl Cast018 {
    fn new(setup: impl Fn(&mut ladcp_sim::Cruise)) -> Self {
        let full = ladcp_sim::Cruise::build(
            ladcp_sim::Scenario::NorthAtlantic,
            ladcp_sim::Scenario::DEFAULT_SEED,
        )
        .expect("cruise");
        let mut cruise = full.clone();
        cruise.noise = false;
        cruise.casts = vec![full.casts[17].clone()];
        setup(&mut cruise);
        let spec = cruise.casts[0].clone();
        assert_eq!(spec.id, "018");
        let files = files_of(&cruise);
        Cast018 {
            spec,
            compass: cruise.simulate_cast(0).expect("simulate").compass,
            truth: truth_profile(&files["truth/profiles/018.csv"]),
            files: cast_files(&files, "018"),
        }
    }

    /// The cast processed with true headings under `cfg`, and the profile's
    /// RMS against the truth.
    fn process(&self, cfg: &Config) -> (f64, ladcp_shear::CastResult) {
        let CastFiles { down, up, ctd, nav } = &self.files;
        let inputs = CastInputs {
            down,
            up: Some(up),
            ctd: Some(ctd),
            nav: Some(nav),
            correction: &self.compass,
            reference: &[],
        };
        let r = process_cast(&inputs, cfg).expect("processes");
        (rms_vs_truth(r.final_profile(), &self.truth), r)
    }
}

// Each head's velocities and ranges are scaled by the CTD's sound speed
// over that head's own: cast 018 (full depth, noise-free, true headings)
// with the uplooker computing its sound speed from its own temperature at
// salinity 35 (1464-1487 m/s here) while the downlooker assumes 1500. With
// the downlooker's sound speed for both heads the uplooker's velocities
// were 1-2.5 % off the downlooker's and the profile 1.89 cm/s RMS off the
// truth; with each head's own it is the cast's both-at-1500 result (0.33
// cm/s) within 0.1 mm/s. Without any correction the heads disagree by the
// same 1-2.5 %, and the profile is off by as much again (1.83).
#[test]
fn each_head_is_corrected_with_its_own_sound_speed() {
    let alike_cast = Cast018::new(|_| {});
    let computing = Cast018::new(|c| c.up.as_mut().expect("uplooker").sound_speed_m_s = None);
    for (cast, computes) in [(&alike_cast, false), (&computing, true)] {
        let (lo, hi) = cast.files.up.iter().fold((u16::MAX, 0), |(lo, hi), e| {
            let c = e.variable.sound_speed_m_s;
            (lo.min(c), hi.max(c))
        });
        assert_eq!(computes, (lo, hi) != (1500, 1500), "{lo}..{hi}");
    }
    let run = |cast: &Cast018, correction: bool| {
        let mut cfg = Config::default();
        cfg.processing.sound_speed_correction = correction;
        cast.process(&cfg).0
    };
    let alike = run(&alike_cast, true);
    let own = run(&computing, true);
    let uncorrected = run(&computing, false);
    eprintln!(
        "cast 018: heads at 1500 m/s {alike:.4}, uplooker computing its own {own:.4}, uncorrected {uncorrected:.4} m/s"
    );
    // The bar of this noise-free cast (uplooker_offset_and_clock_...).
    assert!(own < 0.01, "{own}");
    // Only the range-cell sampling differs between the two runs (the
    // uplooker's cells sit 1-2.5 % farther out): 0.5 mm/s.
    assert!((own - alike).abs() < 5e-4, "{own} vs {alike}");
    assert!(uncorrected > 2.0 * own, "{uncorrected} vs {own}");
}

// Previous-ping interference is removed where the echo shows it and only
// there: cast 018 (full depth, noise-free, true headings) simulated without
// and with the previous ping's boundary echo (the bottom's in the
// downlooker, the surface's in the uplooker; 40 counts over the water's,
// velocities mostly the bottom's, correlation high: only this rule can
// remove them). Without it the layer, in range for the ~250 m above the
// depth `c dt / 2` (975 m) over the bottom, is kept; with it the rule
// removes the contaminated cells, and the profile is the clean cast's to
// within what the lost cells cost; kept (the rule told it sees nothing) the
// contamination spoils the profile.
#[test]
fn previous_ping_interference_is_removed_where_the_echo_shows_it() {
    let clean_cast = Cast018::new(|_| {});
    let interfered = Cast018::new(|c| {
        c.down.previous_ping_echo_counts = 40.0;
        c.up.as_mut().expect("uplooker").previous_ping_echo_counts = 40.0;
    });
    let run = |cast: &Cast018, excess: f64| {
        let mut cfg = Config::default();
        cfg.editing.ppi_echo_excess_counts = excess;
        let (rms, r) = cast.process(&cfg);
        let counts = r
            .log
            .iter()
            .find_map(|e| match e {
                ladcp_shear::LogEvent::Editing(c) => Some(*c),
                _ => None,
            })
            .expect("editing logged");
        (rms, counts)
    };
    let (clean, c0) = run(&clean_cast, 10.0);
    let (edited, c1) = run(&interfered, 10.0);
    let (kept, c2) = run(&interfered, 1000.0);
    let (always, c3) = run(&clean_cast, 0.0);
    eprintln!(
        "cast 018: clean {clean:.4} ({} removed, {} clear), interference edited {edited:.4} ({} removed, {} clear), kept {kept:.4}, layer always removed {always:.4} ({} removed) m/s",
        c0.previous_ping,
        c0.previous_ping_clear,
        c1.previous_ping,
        c1.previous_ping_clear,
        c3.previous_ping
    );
    // Nothing to remove: every ensemble with the layer in range is clear.
    assert_eq!(c0.previous_ping, 0);
    assert!(c0.previous_ping_clear > 100, "{}", c0.previous_ping_clear);
    // With the interference: removed, in (nearly) every such ensemble.
    assert!(c1.previous_ping > 0 && c1.previous_ping_clear < c0.previous_ping_clear / 10);
    assert_eq!(c2.previous_ping, 0);
    // The clean cast's bar (1 cm/s, as uplooker_offset_and_clock_...) holds
    // with the interference edited; kept, it does not.
    assert!(edited < 0.01, "{edited}");
    assert!(kept > 2.0 * edited, "{kept} vs {edited}");
}
