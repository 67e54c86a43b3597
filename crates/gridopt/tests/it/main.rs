//! The search on toy cruises whose physics can be checked on paper.
//!
//! Each toy cast has `N_CELLS` depth cells, each seen by a run of
//! `PER_CELL` consecutive ensembles (as a package passing through a depth
//! does), an ocean velocity `U_k` per cell and a package moving with the
//! ship's steady drift plus a little noise, known as if from GPS. The ADCP
//! sees the relative velocity `U_k - p_i` in earth coordinates, but its
//! compass is wrong by `delta_true(H_meas)`, so the velocity it reports is
//! that vector rotated back by `delta_true` (counter-clockwise). The
//! "processing" estimates each cell as the mean of its ensembles'
//! re-rotated relative velocities plus their package velocities: exactly
//! linear in `cos(delta_i)`, `sin(delta_i)`. The criterion is the mean over
//! cells of the magnitude of the difference from a SADCP that is the true
//! `U_k` plus a known bias.

mod real;

use ladcp_compass::Planar;
use ladcp_gridopt::parts::{
    Comparison, EntryResponse, HarmonicResponse, Objective, fit_exact, fit_field, heading_coverage,
    search, windows,
};
use ladcp_gridopt::{Apply, CastProblem, Flag, Model, SearchConfig, Why};

const N_CELLS: usize = 40;
const PER_CELL: usize = 20;

struct Sadcp {
    u: Vec<f64>,
    v: Vec<f64>,
}

impl Objective for Sadcp {
    fn cost(&self, y: &[f64], _work: &mut Vec<f64>) -> f64 {
        self.compare(y).mean_magnitude_m_s
    }
    fn compare(&self, y: &[f64]) -> Comparison {
        let n = self.u.len();
        let mut c = Comparison {
            n_compared: n,
            ..Comparison::default()
        };
        for k in 0..n {
            let (du, dv) = (self.u[k] - y[2 * k], self.v[k] - y[2 * k + 1]);
            c.mean_magnitude_m_s += du.hypot(dv) / n as f64;
            c.mean_du_m_s += du / n as f64;
            c.mean_dv_m_s += dv / n as f64;
            c.rms_du_m_s += du * du / n as f64;
            c.rms_dv_m_s += dv * dv / n as f64;
        }
        c.rms_du_m_s = c.rms_du_m_s.sqrt();
        c.rms_dv_m_s = c.rms_dv_m_s.sqrt();
        c
    }
    fn residuals(&self, y: &[f64]) -> Vec<Vec<(f64, f64)>> {
        let d = (0..self.u.len())
            .map(|k| (self.u[k] - y[2 * k], self.v[k] - y[2 * k + 1]))
            .collect();
        vec![d]
    }
}

struct Toy {
    id: &'static str,
    group: &'static str,
    /// True correction as a function of measured heading, degrees.
    delta_true: Box<dyn Fn(f64) -> f64>,
    declination_deg: f64,
    /// Measured headings.
    headings: Vec<f64>,
    /// Package speed scale, m/s.
    speed: f64,
    ocean: (f64, f64),
}

fn lcg(state: &mut u64) -> f64 {
    *state = state
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (*state >> 11) as f64 / (1u64 << 53) as f64
}

fn ocean(t: &Toy, k: usize) -> (f64, f64) {
    let z = k as f64 / N_CELLS as f64;
    let shear = 0.5 * t.ocean.0.hypot(t.ocean.1);
    (t.ocean.0 * (1.0 - z), t.ocean.1 + shear * (6.0 * z).sin())
}

fn problem(t: &Toy, seed: u64, bias_u: f64) -> CastProblem {
    problem_biased(t, seed, (bias_u, 0.0))
}

/// A toy cast whose SADCP is the true ocean plus `bias` (u, v), m/s, at every cell.
fn problem_biased(t: &Toy, seed: u64, bias: (f64, f64)) -> CastProblem {
    let n = t.headings.len();
    assert_eq!(n, N_CELLS * PER_CELL);
    let n_out = 2 * N_CELLS;
    let mut s = seed;
    let (mut p, mut q) = (vec![0.0; n * n_out], vec![0.0; n * n_out]);
    let mut base = vec![0.0; n_out];
    let mut flow2 = 0.0;
    let w = 1.0 / PER_CELL as f64;
    for (i, &h) in t.headings.iter().enumerate() {
        let k = i / PER_CELL;
        let o = ocean(t, k);
        // Steady drift along x plus 5 cm/s of noise, times the speed scale.
        let pkg = (
            t.speed * (1.0 + 0.1 * (lcg(&mut s) - 0.5)),
            t.speed * (0.3 + 0.1 * (lcg(&mut s) - 0.5)),
        );
        let rel = (o.0 - pkg.0, o.1 - pkg.1);
        flow2 += rel.0 * rel.0 + rel.1 * rel.1;
        // Reported velocity: rel rotated counter-clockwise by the total true rotation.
        let d = (t.delta_true)(h) + t.declination_deg;
        let (sd, cd) = d.to_radians().sin_cos();
        let (um, vm) = (rel.0 * cd - rel.1 * sd, rel.0 * sd + rel.1 * cd);
        // u' = u cos + v sin, v' = -u sin + v cos.
        let row = i * n_out;
        p[row + 2 * k] = um * w;
        p[row + 2 * k + 1] = vm * w;
        q[row + 2 * k] = vm * w;
        q[row + 2 * k + 1] = -um * w;
        base[2 * k] += pkg.0 * w;
        base[2 * k + 1] += pkg.1 * w;
    }
    let resp = HarmonicResponse::new(
        &EntryResponse {
            heading_deg: &t.headings,
            p: &p,
            q: &q,
            base: &base,
        },
        256,
        false,
    )
    .unwrap();
    let (u, v): (Vec<f64>, Vec<f64>) = (0..N_CELLS)
        .map(|k| ocean(t, k))
        .map(|(u, v)| (u + bias.0, v + bias.1))
        .unzip();
    CastProblem {
        id: t.id.to_string(),
        group: t.group.to_string(),
        declination_deg: t.declination_deg,
        flow_m_s: (flow2 / n as f64).sqrt(),
        heading_coverage: heading_coverage(&t.headings),
        horizontal_nt: None,
        compared: Some((resp, Box::new(Sadcp { u, v }))),
        consistency: None,
        consistency_error: None,
    }
}

/// Toy casts whose SADCP is off by one vector of 1 cm/s in a random
/// direction at every cell (as a cast's smooth LADCP profile error over the
/// compared depths is); cast `k`'s noise from `seed(k)`.
fn offset_by_one_vector(
    toys: &[Toy],
    state: &mut u64,
    seed: impl Fn(usize) -> u64,
) -> Vec<CastProblem> {
    toys.iter()
        .enumerate()
        .map(|(k, t)| {
            let phi = 2.0 * std::f64::consts::PI * lcg(state);
            problem_biased(t, seed(k), (0.01 * phi.cos(), 0.01 * phi.sin()))
        })
        .collect()
}

fn spinning(n: usize, period: f64) -> Vec<f64> {
    (0..n)
        .map(|k| (k as f64 * 360.0 / period + 17.0) % 360.0)
        .collect()
}

/// Headings wandering slowly over 240 degrees and back, from `start_deg`.
fn wandering(n: usize, start_deg: f64) -> Vec<f64> {
    (0..n)
        .map(|k| {
            let x = std::f64::consts::PI * k as f64 / n as f64;
            (start_deg + 240.0 * x.sin()).rem_euclid(360.0)
        })
        .collect()
}

/// `n` toy casts of group "g" (ids "000", "001", ...) whose headings
/// wander, cast `k`'s from `start_step_deg * k`, at package speed `speed`,
/// with the sinusoid compass error `ab(k)` = (A, B) degrees.
fn wandering_toys(
    n: usize,
    start_step_deg: f64,
    speed: f64,
    ab: impl Fn(usize) -> (f64, f64),
) -> Vec<Toy> {
    (0..n)
        .map(|k| {
            let (a, b) = ab(k);
            Toy {
                id: Box::leak(format!("{k:03}").into_boxed_str()),
                group: "g",
                delta_true: sinusoid(a, b),
                declination_deg: 0.0,
                headings: wandering(N_CELLS * PER_CELL, start_step_deg * k as f64),
                speed,
                ocean: (0.2, -0.1),
            }
        })
        .collect()
}

fn sinusoid(a: f64, b: f64) -> Box<dyn Fn(f64) -> f64> {
    Box::new(move |h: f64| a * h.to_radians().sin() + b * h.to_radians().cos())
}

#[test]
fn recovers_a_known_sinusoid_and_respects_groups() {
    let mut toys = Vec::new();
    let ids = ["1", "2", "3", "4", "5", "6", "7", "8"];
    for (k, id) in ids.iter().enumerate() {
        let (group, a, b) = if k < 5 {
            ("A", 12.0, -20.0)
        } else {
            ("B", -30.0, 8.0)
        };
        toys.push(Toy {
            id,
            group,
            delta_true: sinusoid(a, b),
            declination_deg: -10.0 - k as f64,
            headings: spinning(N_CELLS * PER_CELL, 97.0 + k as f64),
            speed: 0.4,
            ocean: (0.2, -0.1),
        });
    }
    let casts: Vec<CastProblem> = toys
        .iter()
        .enumerate()
        .map(|(k, t)| problem(t, k as u64 + 1, 0.005))
        .collect();
    let w = windows(&casts, &[0; 8], 5);
    // Group B's first cast (index 5) averages only B casts: 5, 6, 7.
    assert_eq!(w[5], vec![5, 6, 7]);
    assert_eq!(w[2], vec![0, 1, 2, 3, 4]);
    let results = search(&casts, &SearchConfig::default());
    for (k, r) in results.iter().enumerate() {
        let (a, b) = if k < 5 { (12.0, -20.0) } else { (-30.0, 8.0) };
        assert!(r.well_defined(), "{}: {:?}", r.id, r.flags);
        // The 5 mm/s SADCP bias on ~0.4 m/s of flow biases the fit by at most
        // about 0.005/0.4 rad = 0.7 degrees.
        assert!(
            (r.a_deg - a).abs() < 0.7 && (r.b_deg - b).abs() < 0.7,
            "{}: {} {}",
            r.id,
            r.a_deg,
            r.b_deg
        );
        let before = r.before.unwrap().mean_magnitude_m_s;
        let after = r.after.unwrap().mean_magnitude_m_s;
        assert!(after < 0.0055 && before > 0.05, "{before} {after}");
        let (sa, sb) = r.sigma_deg.unwrap();
        assert!(sa > 0.0 && sa < 5.0 && sb > 0.0 && sb < 5.0);
    }
}

#[test]
fn uncertainty_covers_errors_shared_by_a_casts_cells() {
    // Each cast's comparison is off by one vector of 1 cm/s in a random
    // direction at every cell (as a smooth LADCP profile error over the
    // compared depths is), and has no cell-to-cell noise at all; the
    // package's heading wanders slowly, so a heading correction can mimic
    // part of such an error and the minima scatter from cast to cast. An
    // estimate that counts cells as independent misses that scatter. The
    // sandwich must see that the unit differences of one cast's cells are
    // (nearly) one vector: a within-cast correlation above 0.9 (exactly 1
    // for the offsets alone; the correction at the minimum adds a little
    // that varies along the cast). The errors over the casts with a full
    // window, scaled by their sigmas, must have an RMS near 1, for the
    // sandwich alone and for the reported sigma (the larger of it and the
    // leave-one-out estimate): within a factor 2, as a leave-one-out
    // estimate from 5 casts has a relative spread of about
    // 1 / sqrt(2 (5 - 1)) = 35 %, the sandwich's quadratic model is rough
    // where a degree of correction moves a cell by 7 mm/s against a 1 cm/s
    // offset, and neighbouring windows share 4 of their 5 casts.
    let (a_true, b_true) = (15.0, -8.0);
    let mut state = 99u64;
    let toys = wandering_toys(40, 37.0, 0.4, |_| (a_true, b_true));
    let casts = offset_by_one_vector(&toys, &mut state, |k| k as u64 + 7);
    let results = search(&casts, &SearchConfig::default());
    let (mut z2, mut z2_sandwich) = (Vec::new(), Vec::new());
    for r in results.iter().filter(|r| r.window.len() == 5) {
        assert!(
            r.within_cast_correlation > 0.9,
            "{}",
            r.within_cast_correlation
        );
        let (sa, sb) = r.sigma_deg.unwrap();
        let (ja, jb) = r.sigma_jackknife_deg.unwrap();
        let (wa, wb) = r.sigma_sandwich_deg.unwrap();
        assert!(sa == ja.max(wa) && sb == jb.max(wb));
        for ((e, s), w) in [(r.a_deg - a_true, sa), (r.b_deg - b_true, sb)]
            .into_iter()
            .zip([wa, wb])
        {
            z2.push((e / s).powi(2));
            z2_sandwich.push((e / w).powi(2));
        }
    }
    assert!(z2.len() >= 70, "{}", z2.len());
    let rms = |z: &[f64]| (z.iter().sum::<f64>() / z.len() as f64).sqrt();
    let (r, rw) = (rms(&z2), rms(&z2_sandwich));
    assert!(
        (0.5..2.0).contains(&rw),
        "RMS error / sandwich sigma = {rw}"
    );
    assert!((0.5..2.0).contains(&r), "RMS error / sigma = {r}");
}

/// A group of 16 toy casts (headings wandering, SADCP off by one 1 cm/s
/// vector per cast) whose compass error is `before` for the first
/// `change_at` casts and `after` from then on.
fn changing_group(
    seed: u64,
    change_at: usize,
    before: (f64, f64),
    after: (f64, f64),
) -> Vec<CastProblem> {
    let mut state = seed;
    let toys = wandering_toys(
        16,
        53.0,
        0.3,
        |k| {
            if k < change_at { before } else { after }
        },
    );
    offset_by_one_vector(&toys, &mut state, |k| seed + k as u64)
}

#[test]
fn a_change_of_package_field_is_found_where_it_is_and_not_crossed() {
    // The field changes by 25 degrees of (A, B) before cast 9 (index 8), as
    // in a battery swap. The break must be found there and nowhere else on
    // every one of four noise draws, the running means must stop at it,
    // and no cast's correction may be off by more than 2 degrees (the 1 cm/s
    // offsets on 0.3 m/s of flow move a 3-cast minimum by about 1 degree;
    // 1.7 was the worst seen). Without the search, the casts next to the
    // change average both fields: the worst cast must then be off by at
    // least half as much again (2.8-3.9 degrees against 1.2-1.7 seen).
    let (before, after) = ((10.0, 15.0), (-10.0, 0.0));
    for seed in [3, 17, 29, 41] {
        let casts = changing_group(seed, 8, before, after);
        let results = search(&casts, &SearchConfig::default());
        let breaks: Vec<&str> = results
            .iter()
            .filter(|r| r.break_before.is_some())
            .map(|r| r.id.as_str())
            .collect();
        assert_eq!(breaks, ["008"], "seed {seed}");
        let t = results[8].break_before.unwrap();
        assert!(t.ratio > ladcp_gridopt::parts::BREAK_RATIO && t.n_casts == 6);
        let mut found_worst = 0.0f64;
        for (k, r) in results.iter().enumerate() {
            assert_eq!(r.segment, usize::from(k >= 8), "seed {seed}, cast {k}");
            let (a, b) = if k < 8 { before } else { after };
            let e = (r.a_deg - a).hypot(r.b_deg - b);
            assert!(e < 2.0, "seed {seed}, cast {k}: error {e:.2} degrees");
            found_worst = found_worst.max(e);
        }
        let blind = search(
            &casts,
            &SearchConfig {
                detect_breaks: false,
                ..SearchConfig::default()
            },
        );
        let worst = blind
            .iter()
            .enumerate()
            .map(|(k, r)| {
                let (a, b) = if k < 8 { before } else { after };
                (r.a_deg - a).hypot(r.b_deg - b)
            })
            .fold(0.0, f64::max);
        assert!(
            worst > 1.5 * found_worst,
            "seed {seed}: {worst:.2} against {found_worst:.2}"
        );
    }
}

#[test]
fn an_unchanged_field_has_no_break() {
    // The same cruises with one field throughout: no break on any of eight
    // noise draws.
    for seed in [3, 17, 29, 41, 53, 67, 79, 97] {
        let casts = changing_group(seed, 16, (10.0, 15.0), (0.0, 0.0));
        let results = search(&casts, &SearchConfig::default());
        assert!(
            results
                .iter()
                .all(|r| r.break_before.is_none() && r.segment == 0),
            "seed {seed}: {:?}",
            results.iter().find(|r| r.break_before.is_some())
        );
    }
}

#[test]
fn flags_ill_defined_casts() {
    let vaning: Vec<f64> = (0..N_CELLS * PER_CELL)
        .map(|k| 200.0 + (k % 20) as f64 * 0.4)
        .collect();
    let toys = [
        Toy {
            id: "vane",
            group: "g",
            delta_true: sinusoid(10.0, 10.0),
            declination_deg: 0.0,
            headings: vaning,
            speed: 0.3,
            ocean: (0.3, 0.0),
        },
        Toy {
            id: "still",
            group: "h",
            delta_true: sinusoid(10.0, 10.0),
            declination_deg: 0.0,
            headings: spinning(N_CELLS * PER_CELL, 80.0),
            speed: 0.0,
            ocean: (0.0, 0.0),
        },
    ];
    let casts: Vec<CastProblem> = toys
        .iter()
        .enumerate()
        .map(|(k, t)| problem(t, k as u64 + 7, 0.005))
        .collect();
    let results = search(&casts, &SearchConfig::default());
    assert!(
        results[0].flags.contains(&Flag::LowHeadingCoverage),
        "{:?}",
        results[0].flags
    );
    // At one heading only the offset A sin H + B cos H is seen, so the
    // minimum wanders along a valley; here to the grid's edge.
    assert!(!results[0].well_defined());
    assert!(
        results[1].flags.contains(&Flag::LowFlow),
        "{:?}",
        results[1].flags
    );
    assert!(!results[1].well_defined());
    // No compass error at all, with a SADCP bias: whatever the minimum, it
    // improves the criterion by less than its noise, and is flagged so.
    let toy = Toy {
        id: "clean",
        group: "c",
        delta_true: sinusoid(0.0, 0.0),
        declination_deg: 0.0,
        headings: spinning(N_CELLS * PER_CELL, 90.0),
        speed: 0.3,
        ocean: (0.2, 0.1),
    };
    let clean = search(&[problem(&toy, 5, 0.005)], &SearchConfig::default());
    assert!(
        clean[0].flags.contains(&Flag::NoContrast),
        "{:?}",
        clean[0].flags
    );
    // A real error of 20 degrees on the same cast is a clear contrast.
    let toy = Toy {
        delta_true: sinusoid(12.0, -16.0),
        ..toy
    };
    let real = search(&[problem(&toy, 5, 0.005)], &SearchConfig::default());
    assert!(
        !real[0].flags.contains(&Flag::NoContrast),
        "{:?}",
        real[0].flags
    );
}

#[test]
fn exact_and_field_models_recover_the_physical_field() {
    // One spurious field of 9000 nT at 40 degrees; horizontal intensities
    // from 30000 nT down to 12000 nT along the track: r = 0.3 ... 0.75.
    let strength = 9000.0;
    let alpha = 40.0;
    let h_nt = [30000.0, 26000.0, 22000.0, 18000.0, 15000.0, 12000.0];
    let ids = ["1", "2", "3", "4", "5", "6"];
    let toys: Vec<Toy> = h_nt
        .iter()
        .zip(ids)
        .map(|(&h, id)| {
            let p = Planar::new(strength / h, alpha).unwrap();
            Toy {
                id,
                group: "g",
                delta_true: Box::new(move |hm| p.correction_deg(hm)),
                declination_deg: -20.0,
                headings: spinning(N_CELLS * PER_CELL, 111.0),
                speed: 0.4,
                ocean: (0.1, 0.25),
            }
        })
        .collect();
    // No SADCP bias here: the exact model must be recovered closely.
    let casts: Vec<CastProblem> = toys
        .iter()
        .enumerate()
        .map(|(k, t)| problem(t, k as u64 + 3, 0.0))
        .collect();
    let cfg = SearchConfig::default();
    // Exact model per cast, window 1 (each cast alone).
    let wins: Vec<Vec<usize>> = (0..casts.len()).map(|k| vec![k]).collect();
    let start: Vec<(f64, f64)> = vec![(10.0, 10.0); casts.len()];
    let exact = fit_exact(&casts, &wins, &h_nt, &start, &vec![0.0; casts.len()], &cfg);
    for (k, fit) in exact.iter().enumerate() {
        let fit = fit.as_ref().unwrap();
        let r_true = strength / h_nt[k];
        assert!(
            (fit.r - r_true).abs() < 2e-3,
            "{}: r {} vs {}",
            fit.id,
            fit.r,
            r_true
        );
        assert!(
            (fit.alpha_deg - alpha).abs() < 0.3,
            "{}: alpha {}",
            fit.id,
            fit.alpha_deg
        );
        assert!(fit.after.unwrap().mean_magnitude_m_s < 1e-3);
    }
    // Running-mean windows of 3 casts, over which r changes by up to 40 %:
    // one field for the window gives each cast its own r = S / H (within
    // 2e-3, as alone). One r for the window (every H equal) lands on one of
    // its casts' r (noise-free, each cast's criterion is a sharp V): right
    // for the centred windows, wrong at the track's ends, where the
    // window is the end cast and its neighbour (r 0.046 and 0.15 off).
    let wins = windows(&casts, &[0; 6], 3);
    let rho = vec![0.0; casts.len()];
    let physical = fit_exact(&casts, &wins, &h_nt, &start, &rho, &cfg);
    let one_r = fit_exact(&casts, &wins, &[1.0; 6], &start, &rho, &cfg);
    for (k, p) in physical.iter().enumerate() {
        let r_true = strength / h_nt[k];
        let p = p.as_ref().unwrap();
        assert!(
            (p.r - r_true).abs() < 2e-3,
            "{}: r {} vs {r_true}",
            p.id,
            p.r
        );
        assert!(
            (p.alpha_deg - alpha).abs() < 0.3,
            "{}: alpha {}",
            p.id,
            p.alpha_deg
        );
        assert!(p.sigma_deg.is_some(), "{}: no sigma", p.id);
    }
    for k in [0, 5] {
        let (r, r_true) = (one_r[k].as_ref().unwrap().r, strength / h_nt[k]);
        assert!((r - r_true).abs() > 0.03, "cast {k}: one r {r} vs {r_true}");
    }
    // From a start near the truth, and from one opposite it and near the
    // r bound (a local search from there stops on the bound or in the wrong
    // valley; the fit's polar scan must not depend on the start).
    for start in [(0.3, 0.0), (0.9, alpha + 180.0)] {
        let field = fit_field(&casts, &h_nt, start, &cfg);
        assert_eq!(field.len(), 1);
        let f = &field[0];
        assert!(
            (f.strength_nt - strength).abs() < 30.0,
            "start {start:?}: S = {}",
            f.strength_nt
        );
        assert!(
            (f.alpha_deg - alpha).abs() < 0.3,
            "start {start:?}: alpha = {}",
            f.alpha_deg
        );
        assert_eq!(f.casts.len(), 6);
    }
}

#[test]
fn field_uncertainty_covers_its_error() {
    // Ten casts of one group with a spurious field of 6000 nT at 70 degrees
    // (r = 0.2 ... 0.4 along the track), each compared with a SADCP that is
    // off by one vector of 1 cm/s in a random direction at every cell (the
    // error a cast's LADCP profile shares over the compared depths), the
    // package wandering slowly. Over independent realisations the field's
    // errors over its sigmas (strength and angle) must have an RMS near 1:
    // within a factor 2, as 16 values estimate an RMS to about 18 % and the
    // sandwich's quadratic model is rough where a degree of correction moves
    // a cell by 7 mm/s against the 1 cm/s offset. Every cast gets a
    // per-cast sigma of its (A, B).
    let (strength, alpha) = (6000.0, 70.0);
    let h_nt: Vec<f64> = (0..10).map(|k| 30000.0 - 1500.0 * k as f64).collect();
    let ids: Vec<String> = (0..10).map(|k| format!("{k}")).collect();
    let (mut z2, mut state) = (Vec::new(), 5u64);
    for realisation in 0..8u64 {
        let toys: Vec<Toy> = h_nt
            .iter()
            .zip(&ids)
            .enumerate()
            .map(|(k, (&h, id))| {
                let p = Planar::new(strength / h, alpha).unwrap();
                Toy {
                    id: Box::leak(id.clone().into_boxed_str()),
                    group: "g",
                    delta_true: Box::new(move |hm| p.correction_deg(hm)),
                    declination_deg: 0.0,
                    headings: wandering(
                        N_CELLS * PER_CELL,
                        53.0 * k as f64 + 11.0 * realisation as f64,
                    ),
                    speed: 0.4,
                    ocean: (0.2, -0.1),
                }
            })
            .collect();
        let casts = offset_by_one_vector(&toys, &mut state, |k| 100 * realisation + k as u64);
        let f = &fit_field(&casts, &h_nt, (0.3, 0.0), &SearchConfig::default())[0];
        let (ss, sa) = f.sigma.expect("a determined field");
        z2.push(((f.strength_nt - strength) / ss).powi(2));
        z2.push(((f.alpha_deg - alpha) / sa).powi(2));
        assert!(
            f.casts
                .iter()
                .all(|c| c.sigma_deg.is_some_and(|s| s.0 > 0.0 && s.1 > 0.0))
        );
    }
    let rms = (z2.iter().sum::<f64>() / z2.len() as f64).sqrt();
    eprintln!("field: RMS error / sigma = {rms:.3}");
    assert!((0.5..2.0).contains(&rms), "RMS error / sigma = {rms}");
}

/// Ten casts of one group, the package wandering, each SADCP off by one
/// random 1 cm/s vector; the compass error of cast `k` from `field(k)`
/// (strength nT, angle), with the earth's horizontal field 20000 nT
/// everywhere.
fn field_cruise(field: impl Fn(usize) -> (f64, f64), seed: u64) -> Vec<CastProblem> {
    let h_nt = 20000.0;
    let toys: Vec<Toy> = (0..10)
        .map(|k| {
            let (s, alpha) = field(k);
            let p = Planar::new(s / h_nt, alpha).unwrap();
            Toy {
                id: Box::leak(format!("{k:03}").into_boxed_str()),
                group: "g",
                delta_true: Box::new(move |hm| p.correction_deg(hm)),
                declination_deg: 0.0,
                headings: wandering(N_CELLS * PER_CELL, 53.0 * k as f64),
                speed: 0.4,
                ocean: (0.2, -0.1),
            }
        })
        .collect();
    let mut state = seed;
    let mut casts = offset_by_one_vector(&toys, &mut state, |k| seed * 100 + k as u64);
    for c in &mut casts {
        c.horizontal_nt = Some(h_nt);
    }
    casts
}

#[test]
fn auto_keeps_one_field_where_it_holds_and_rejects_it_where_it_changes() {
    let cfg = SearchConfig::default();
    // One field of 8000 nT at 70 degrees (r = 0.4) for every cast: the
    // casts are consistent with it, and the truth is within reach of the
    // field model, so `auto` must not reject it.
    let constant = field_cruise(|_| (8000.0, 70.0), 3);
    let fit = ladcp_gridopt::fit(&constant, Model::Auto, Apply::Supported, &cfg).unwrap();
    assert_eq!(fit.groups.len(), 1);
    let g = &fit.groups[0];
    assert_eq!(g.one_field, Some(true), "{:?}", g.notes);
    assert_eq!(g.held_out_m_s.len(), 3, "{:?}", g.held_out_m_s);
    // A battery swap after cast 5: 8000 nT at 70 degrees, then 12000 nT at
    // 200 degrees. One field fits neither half (its (A, B) is 10 degrees
    // and more off on every cast): the held-out test must reject it, and
    // `auto` must choose a per-window model.
    let swapped = field_cruise(
        |k| {
            if k < 5 {
                (8000.0, 70.0)
            } else {
                (12000.0, 200.0)
            }
        },
        3,
    );
    let fit = ladcp_gridopt::fit(&swapped, Model::Auto, Apply::Supported, &cfg).unwrap();
    let g = &fit.groups[0];
    assert_eq!(g.one_field, Some(false), "{:?}", g.notes);
    assert_ne!(g.model, Model::Field);
    assert!(
        g.notes
            .iter()
            .any(|n| n.contains("inconsistent with one field"))
    );
    // Asked for by name, the field model is flagged and not applied.
    let fit = ladcp_gridopt::fit(&swapped, Model::Field, Apply::Supported, &cfg).unwrap();
    for c in fit.casts.iter().flatten() {
        assert!(c.flags.contains(&Flag::InconsistentField), "{}", c.id);
        assert_eq!(c.why, Why::InconsistentField, "{}", c.id);
        assert!(!c.applied());
    }
}

#[test]
fn the_apply_rule_records_what_the_data_do_not_support() {
    let cfg = SearchConfig::default();
    // No compass error at all: whatever the fit finds is noise, and it
    // must not beat its own noise (the criterion's improvement from fitting
    // two parameters to noise is of order f0 / n_eff, the threshold
    // f0 / sqrt(n_eff)).
    let clean = field_cruise(|_| (0.0, 0.0), 5);
    let fit = ladcp_gridopt::fit(&clean, Model::Sinusoid, Apply::Supported, &cfg).unwrap();
    for c in fit.casts.iter().flatten() {
        assert_eq!(c.why, Why::NoContrast, "{}: {:?}", c.id, c.flags);
    }
    // A real error of r = 0.4 is supported on every cast ...
    let real = field_cruise(|_| (8000.0, 70.0), 5);
    let fit = ladcp_gridopt::fit(&real, Model::Sinusoid, Apply::Supported, &cfg).unwrap();
    assert!(fit.casts.iter().flatten().all(|c| c.applied()));
    // ... but not from three casts, fewer than the running-mean window of 5,
    let few: Vec<CastProblem> = field_cruise(|_| (8000.0, 70.0), 5)
        .into_iter()
        .take(3)
        .collect();
    let fit = ladcp_gridopt::fit(&few, Model::Sinusoid, Apply::Supported, &cfg).unwrap();
    for c in fit.casts.iter().flatten() {
        assert_eq!(c.why, Why::FewCasts { n: 3, window: 5 });
    }
    // unless asked for; and `never` applies nothing.
    let fit = ladcp_gridopt::fit(&few, Model::Sinusoid, Apply::Always, &cfg).unwrap();
    assert!(fit.casts.iter().flatten().all(|c| c.applied()));
    let fit = ladcp_gridopt::fit(&real, Model::Sinusoid, Apply::Never, &cfg).unwrap();
    assert!(fit.casts.iter().flatten().all(|c| !c.applied()));
    // The field model needs the earth's field at every cast.
    let mut unknown = real;
    unknown[4].horizontal_nt = None;
    let Err(e) = ladcp_gridopt::fit(&unknown, Model::Field, Apply::Supported, &cfg) else {
        panic!("a field fitted without the earth's field at cast 004");
    };
    assert!(e.to_string().contains("cast 004"), "{e}");
}
