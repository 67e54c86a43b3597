//! The profile methods on synthetic casts with a known truth.

use ladcp_shear::{
    Deltas, EditConfig, InversionConfig, InversionError, Referencing, edit, invert,
    process_profiles,
};

use crate::synth::{self, CELL_M, Spec, rms_error};

fn run(
    spec: &Spec,
    deltas: impl Fn(&ladcp_shear::Cast) -> Deltas,
) -> (ladcp_shear::Profiles, ladcp_shear::Cast) {
    let cast = synth::cast(spec);
    let d = deltas(&cast);
    let p = process_profiles(
        &cast,
        &EditConfig::default(),
        &InversionConfig::default(),
        &d,
    )
    .expect("synthetic cast processes");
    (p, cast)
}

// The bars: inversion within 2 cm/s RMS of the true profile and the
// shear method within 3 cm/s, per cast, over the water column. The noise
// (3 cm/s per bin, about 20 bins per cell per half cast) averages to well
// below 1 cm/s per cell, so these bars test the method, not luck.
#[test]
fn inversion_and_shear_recover_the_true_profile() {
    for seed in [1, 2, 3] {
        let spec = Spec {
            seed,
            ..Spec::default()
        };
        let (p, _) = run(&spec, |c| Deltas::uniform(c, 0.0));
        let inv = &p.inversion;
        let e = rms_error(
            &inv.combined.depth_m,
            &inv.combined.u_m_s,
            &inv.combined.v_m_s,
            CELL_M,
        );
        assert!(e < 0.02, "seed {seed}: inversion rms {e}");
        let s = rms_error(&p.shear.depth_m, &p.shear.u_m_s, &p.shear.v_m_s, CELL_M);
        assert!(s < 0.03, "seed {seed}: shear rms {s}");
        eprintln!("seed {seed}: inversion rms {e:.4} m/s, shear rms {s:.4} m/s");
        for half in [&inv.down, &inv.up] {
            let e = rms_error(&half.depth_m, &half.u_m_s, &half.v_m_s, CELL_M);
            assert!(e < 0.02, "seed {seed}: half-cast rms {e}");
        }
        // The profile reaches from near the surface to near the bottom.
        let top = inv.combined.depth_m.first().copied().unwrap_or(f64::NAN);
        let bottom = inv.combined.depth_m.last().copied().unwrap_or(f64::NAN);
        assert!(
            top < 3.0 * CELL_M && bottom > spec.bottom_m - 4.0 * CELL_M,
            "{top}..{bottom}"
        );
        assert_eq!(
            inv.diagnostics.referencing,
            Referencing::Navigation { bottom_track: true }
        );
        assert!(inv.diagnostics.rcond > 1e-8);
        // Errors are finite, positive and of the size of the actual error:
        // within a factor of 10 of the noise per cell (not an exact claim).
        for &u in &inv.combined.u_err_m_s {
            assert!(u.is_finite() && u > 1e-4 && u < 0.02, "{u}");
        }
        // The barotropic and bottom-track constraints are met within their
        // sigmas (20 m; 2 cm/s).
        let (bx, by) = inv
            .diagnostics
            .barotropic_residual_m
            .expect("navigation used");
        assert!(bx.hypot(by) < 20.0, "{bx} {by}");
        assert!(inv.diagnostics.bottom_track_residual_rms_m_s.expect("bt") < 0.02);
        // The residual of the bins is the bin noise (3 cm/s) within 20 %.
        let r = inv.diagnostics.bin_residual_rms_m_s;
        assert!((r - 0.03).abs() < 0.006, "bin residual {r}");
    }
}

// A 60 m layer without any bin (previous-ping interference edited out),
// centred where the ocean's shear is weakest (500 m, a crest of its 400 m
// wave: the true velocity changes by about 1 cm/s across the layer), in a
// cast with noisy bins. The cells at the layer's edges hold only a few
// noisy shears; they must not step the whole profile below (as they did
// on the `big` cruise, by 0.57 m/s): the shear method stays within its
// 3 cm/s bar and the inversion within 2 cm/s.
#[test]
fn a_gap_in_the_bins_does_not_step_the_shear_profile() {
    for seed in 1..=3 {
        let spec = Spec {
            seed,
            noise_m_s: 0.06,
            gap_m: Some((470.0, 530.0)),
            ..Spec::default()
        };
        let (p, _) = run(&spec, |c| Deltas::uniform(c, 0.0));
        let s = rms_error(&p.shear.depth_m, &p.shear.u_m_s, &p.shear.v_m_s, CELL_M);
        let c = &p.inversion.combined;
        let e = rms_error(&c.depth_m, &c.u_m_s, &c.v_m_s, CELL_M);
        eprintln!("seed {seed}: shear rms {s:.4}, inversion rms {e:.4} m/s");
        assert!(s < 0.03, "seed {seed}: shear rms {s}");
        assert!(e < 0.02, "seed {seed}: inversion rms {e}");
    }
}

// A 100 m layer without any bin across the steepest shear of the 400 m
// wave (550-650 m: between the cells at its edges the true velocity
// changes by (-0.145, +0.164) m/s). The shear method must carry that step
// across the gap from the bin pairs of the ensembles that straddle it
// (zero shear across the gap, as before, loses it and offsets the whole
// profile below by 22 cm/s): the step between the cells at the gap's edges
// is within 2 cm/s of the truth's (the bins' noise, 3 cm/s, averaged over
// hundreds of straddling pairs, is well below that). The
// inversion fills the gap with the straight line between its edges: every
// gap cell within the truth's largest departure from that line (2.4 cm/s
// for a sine of amplitude 8 cm/s over a quarter of its wavelength, less the
// part of v) plus 1 cm/s of noise.
#[test]
fn a_gap_at_a_steep_shear_is_bridged() {
    let (top, bottom) = (550.0, 650.0);
    for seed in 1..=3 {
        let spec = Spec {
            seed,
            gap_m: Some((top, bottom)),
            ..Spec::default()
        };
        let (p, _) = run(&spec, |c| Deltas::uniform(c, 0.0));
        let s = &p.shear;
        let at = |z: f64| {
            s.depth_m
                .iter()
                .position(|&d| (d - z).abs() < 0.5 * CELL_M)
                .expect("cell in the profile")
        };
        let (ka, kb) = (at(top - CELL_M), at(bottom + CELL_M));
        let (ta, tb) = (
            synth::cell_mean(s.depth_m[ka], CELL_M),
            synth::cell_mean(s.depth_m[kb], CELL_M),
        );
        let du = (s.u_m_s[kb] - s.u_m_s[ka]) - (tb.0 - ta.0);
        let dv = (s.v_m_s[kb] - s.v_m_s[ka]) - (tb.1 - ta.1);
        let rms = rms_error(&s.depth_m, &s.u_m_s, &s.v_m_s, CELL_M);
        eprintln!(
            "seed {seed}: true step {:+.3} {:+.3}, error of the step {du:+.4} {dv:+.4}, shear rms {rms:.4}",
            tb.0 - ta.0,
            tb.1 - ta.1
        );
        assert!(du.hypot(dv) < 0.02, "seed {seed}: step error {du} {dv}");
        assert!(rms < 0.03, "seed {seed}: shear rms {rms}");
        let c = &p.inversion.combined;
        for (k, &z) in c.depth_m.iter().enumerate() {
            if z > top && z < bottom {
                let (line_u, line_v) = {
                    let (a, b) = (
                        synth::cell_mean(top - 0.5 * CELL_M, CELL_M),
                        synth::cell_mean(bottom + 0.5 * CELL_M, CELL_M),
                    );
                    let f = (z - top + 0.5 * CELL_M) / (bottom - top + CELL_M);
                    (a.0 + f * (b.0 - a.0), a.1 + f * (b.1 - a.1))
                };
                let (tu, tv) = synth::cell_mean(z, CELL_M);
                let off = (tu - line_u).hypot(tv - line_v);
                let e = (c.u_m_s[k] - tu).hypot(c.v_m_s[k] - tv);
                assert!(
                    e < off + 0.01,
                    "seed {seed}: gap cell {z} m off by {e} (truth off its chord by {off})"
                );
            }
        }
    }
}

// A downlooker-only cast of 2000 m with noisy bins (8 cm/s): the shear
// method's integration error is a random walk from the top. Navigation
// alone fixes only its mean; bottom track, near the bottom, also sees its
// end, and the shear method uses both (the walk's conditional mean given
// the two). Over six seeds its squared error must be smaller with bottom
// track than without, by at least a tenth. A walk pinned at both ends has
// half the variance of one with only its mean removed, but the walk is
// only part of this error (the cells' own noise and the ocean's fine
// structure are the rest): 18 % here, 20 % over the `big` cruise's casts,
// whose worst cast goes from 3.8 to 2.3 cm/s. Navigation alone, as before,
// gives the same error with and without bottom track.
#[test]
fn bottom_track_references_the_shear_method_walk_at_the_bottom() {
    let (mut with_bt, mut without) = (0.0, 0.0);
    for seed in 1..=6 {
        for (bt, total) in [(true, &mut with_bt), (false, &mut without)] {
            let spec = Spec {
                seed,
                max_depth_m: 2000.0,
                bottom_m: 2080.0,
                uplooker: false,
                noise_m_s: 0.08,
                bottom_track: bt,
                ..Spec::default()
            };
            let (p, _) = run(&spec, |c| Deltas::uniform(c, 0.0));
            let expected = Referencing::Navigation { bottom_track: bt };
            assert_eq!(p.shear_referencing, expected);
            *total += rms_error(&p.shear.depth_m, &p.shear.u_m_s, &p.shear.v_m_s, CELL_M).powi(2);
        }
    }
    let (w, wo) = ((with_bt / 6.0).sqrt(), (without / 6.0).sqrt());
    eprintln!("shear RMS over seeds: {w:.4} with bottom track, {wo:.4} without");
    assert!(with_bt < 0.9 * without, "{w} vs {wo}");
}

// Bins whose noise grows as their correlation falls (1.9 times the first
// bin's at the last): weighting by correlation (the default) must give
// smaller errors than uniform weights, for the inversion and the shear
// method, summed over seeds (a single seed could go either way by chance;
// for optimal weights the expected squared error is smaller).
#[test]
fn correlation_weights_reduce_the_error_of_decorrelating_bins() {
    let (mut ew, mut eu, mut sw, mut su) = (0.0, 0.0, 0.0, 0.0);
    for seed in 1..=6 {
        let spec = Spec {
            seed,
            noise_m_s: 0.06,
            decorrelating: true,
            ..Spec::default()
        };
        let cast = synth::cast(&spec);
        let d = Deltas::uniform(&cast, 0.0);
        for (weighted, e, s) in [(true, &mut ew, &mut sw), (false, &mut eu, &mut su)] {
            let cfg = InversionConfig {
                weight_by_correlation: weighted,
                ..InversionConfig::default()
            };
            let p = process_profiles(&cast, &EditConfig::default(), &cfg, &d).unwrap();
            let c = &p.inversion.combined;
            *e += rms_error(&c.depth_m, &c.u_m_s, &c.v_m_s, CELL_M).powi(2);
            *s += rms_error(&p.shear.depth_m, &p.shear.u_m_s, &p.shear.v_m_s, CELL_M).powi(2);
        }
    }
    eprintln!(
        "inversion {:.4} vs {:.4}, shear {:.4} vs {:.4} m/s (RMS over seeds)",
        (ew / 6.0).sqrt(),
        (eu / 6.0).sqrt(),
        (sw / 6.0).sqrt(),
        (su / 6.0).sqrt()
    );
    assert!(ew < eu, "inversion: weighted {ew} vs uniform {eu}");
    assert!(sw < su, "shear: weighted {sw} vs uniform {su}");
}

// Rotating every velocity by a known angle (a compass 15 degrees off) and
// correcting with the opposite recovers the profile; leaving it uncorrected
// visibly does not (15 degrees of a 0.3 m/s flow is 8 cm/s).
#[test]
fn a_uniform_rotation_is_undone_by_its_correction() {
    let spec = Spec {
        compass_error: |_| 15.0,
        ..Spec::default()
    };
    let (good, _) = run(&spec, |c| Deltas::uniform(c, 15.0));
    let c = &good.inversion.combined;
    assert!(rms_error(&c.depth_m, &c.u_m_s, &c.v_m_s, CELL_M) < 0.02);
    let (bad, _) = run(&spec, |c| Deltas::uniform(c, 0.0));
    let c = &bad.inversion.combined;
    assert!(rms_error(&c.depth_m, &c.u_m_s, &c.v_m_s, CELL_M) > 0.03);
}

// Exact identity: with the editing outcome fixed, rotating the data by d and
// correcting by d gives the unrotated result to rounding.
#[test]
fn rotation_then_correction_is_exact_for_a_fixed_mask() {
    let plain = synth::cast(&Spec::default());
    let rotated = synth::cast(&Spec {
        compass_error: |_| -33.0,
        ..Spec::default()
    });
    let mask = edit(&plain, &EditConfig::default());
    let cfg = InversionConfig::default();
    let a = invert(&plain, &mask, &Deltas::uniform(&plain, 0.0), &cfg).expect("plain");
    let b = invert(&rotated, &mask, &Deltas::uniform(&rotated, -33.0), &cfg).expect("rotated");
    for (x, y) in a
        .combined
        .u_m_s
        .iter()
        .zip(&b.combined.u_m_s)
        .chain(a.down.v_m_s.iter().zip(&b.down.v_m_s))
    {
        assert!((x - y).abs() < 1e-10, "{x} {y}");
    }
}

// A known declination (magnetic headings, true = magnetic - 7.5 degrees)
// plus a heading-dependent compass error (A = 12, B = -8 degrees in the
// interchange convention) are both removed by Deltas::from_fn.
#[test]
fn declination_and_a_heading_dependent_error_are_removed() {
    fn err(h: f64) -> f64 {
        -7.5 + 12.0 * h.to_radians().sin() - 8.0 * h.to_radians().cos()
    }
    let spec = Spec {
        compass_error: err,
        ..Spec::default()
    };
    let (p, _) = run(&spec, |c| {
        Deltas::from_fn(c, -7.5, |h| {
            12.0 * h.heading_deg.to_radians().sin() - 8.0 * h.heading_deg.to_radians().cos()
        })
    });
    let c = &p.inversion.combined;
    assert!(rms_error(&c.depth_m, &c.u_m_s, &c.v_m_s, CELL_M) < 0.02);
    let s = &p.shear;
    assert!(rms_error(&s.depth_m, &s.u_m_s, &s.v_m_s, CELL_M) < 0.03);
}

// Without navigation the bottom track alone references the profile (the
// spec's "Without navigation"), still within the 2 cm/s bar.
#[test]
fn bottom_track_alone_references_the_profile() {
    let spec = Spec {
        navigation: false,
        ..Spec::default()
    };
    let (p, _) = run(&spec, |c| Deltas::uniform(c, 0.0));
    assert_eq!(
        p.inversion.diagnostics.referencing,
        Referencing::BottomTrack
    );
    assert_eq!(p.shear_referencing, Referencing::BottomTrack);
    let c = &p.inversion.combined;
    assert!(rms_error(&c.depth_m, &c.u_m_s, &c.v_m_s, CELL_M) < 0.02);
}

// With neither navigation nor bottom track nor reference, the mean is not
// determined: the result is flagged relative, finite, with zero depth
// mean, and its shape (truth minus its mean) is still right.
#[test]
fn no_reference_gives_a_flagged_relative_profile_not_nan() {
    let spec = Spec {
        navigation: false,
        bottom_track: false,
        ..Spec::default()
    };
    let (p, _) = run(&spec, |c| Deltas::uniform(c, 0.0));
    let inv = &p.inversion;
    assert_eq!(inv.diagnostics.referencing, Referencing::Relative);
    assert_eq!(p.shear_referencing, Referencing::Relative);
    let c = &inv.combined;
    assert!(
        c.u_m_s
            .iter()
            .chain(&c.v_m_s)
            .chain(&c.u_err_m_s)
            .all(|x| x.is_finite())
    );
    let n = c.u_m_s.len() as f64;
    let (mu, mv) = (
        c.u_m_s.iter().sum::<f64>() / n,
        c.v_m_s.iter().sum::<f64>() / n,
    );
    assert!(mu.abs() < 1e-6 && mv.abs() < 1e-6, "{mu} {mv}");
    let truth: Vec<(f64, f64)> = c
        .depth_m
        .iter()
        .map(|&z| synth::cell_mean(z, CELL_M))
        .collect();
    let tu = truth.iter().map(|t| t.0).sum::<f64>() / n;
    let tv = truth.iter().map(|t| t.1).sum::<f64>() / n;
    let ss: f64 = c
        .u_m_s
        .iter()
        .zip(&c.v_m_s)
        .zip(&truth)
        .map(|((u, v), t)| (u - (t.0 - tu)).powi(2) + (v - (t.1 - tv)).powi(2))
        .sum();
    assert!((ss / (2.0 * n)).sqrt() < 0.02);
}

// A reference velocity (SADCP-like) alone also references the profile.
#[test]
fn reference_velocities_alone_reference_the_profile() {
    let spec = Spec {
        navigation: false,
        bottom_track: false,
        reference_depths_m: (3..40).map(|k| 10.0 * k as f64).collect(),
        ..Spec::default()
    };
    let (p, _) = run(&spec, |c| Deltas::uniform(c, 0.0));
    assert_eq!(p.inversion.diagnostics.referencing, Referencing::Reference);
    let c = &p.inversion.combined;
    assert!(rms_error(&c.depth_m, &c.u_m_s, &c.v_m_s, CELL_M) < 0.02);
    assert!(
        p.inversion
            .diagnostics
            .reference_residual_rms_m_s
            .expect("refs")
            < 0.02
    );
}

// Every bin edited away: an error, not an empty or NaN profile.
#[test]
fn no_usable_bins_is_an_error() {
    let cast = synth::cast(&Spec::default());
    let cfg = EditConfig {
        min_correlation: 200,
        ..EditConfig::default()
    };
    let r = process_profiles(
        &cast,
        &cfg,
        &InversionConfig::default(),
        &Deltas::uniform(&cast, 0.0),
    );
    assert_eq!(r.err(), Some(InversionError::NoData));
    let mask = edit(&cast, &cfg);
    assert_eq!(mask.counts.kept, 0);
    assert!(mask.counts.correlation > 0);
}

// The editing rules count what they remove, and the side-lobe rule removes
// exactly the bins beyond h cos(20 deg) - 1 cell above the bottom.
#[test]
fn editing_counts_and_side_lobes() {
    let cast = synth::cast(&Spec::default());
    let mask = edit(&cast, &EditConfig::default());
    let c = mask.counts;
    let total: usize = cast
        .ensembles
        .iter()
        .map(|e| {
            e.down.as_ref().map_or(0, |h| h.bins.len()) + e.up.as_ref().map_or(0, |h| h.bins.len())
        })
        .sum();
    let sum = c.missing
        + c.first_bins
        + c.correlation
        + c.percent_good
        + c.error_velocity
        + c.max_speed
        + c.tilt
        + c.tilt_change
        + c.side_lobe_bottom
        + c.side_lobe_surface
        + c.previous_ping
        + c.outlier
        + c.kept;
    assert_eq!(sum, total);
    let n_heads = cast
        .ensembles
        .iter()
        .flat_map(|e| [e.down.as_ref(), e.up.as_ref()])
        .flatten()
        .count();
    assert_eq!(c.first_bins, n_heads);
    assert!(c.side_lobe_bottom > 0 && c.side_lobe_surface > 0);
    let bottom = cast.bottom_depth_m().expect("bottom seen");
    assert!((bottom - 1080.0).abs() < 1e-9);
    let cos_b = 20f64.to_radians().cos();
    for (i, e) in cast.ensembles.iter().enumerate() {
        let Some(h) = &e.down else { continue };
        for (j, b) in h.bins.iter().enumerate() {
            if j >= 1 && b.u_m_s.is_finite() {
                let contaminated = b.range_m > (bottom - e.depth_m) * cos_b - CELL_M;
                assert_eq!(mask.bins(i, ladcp_shear::Looking::Down)[j], !contaminated);
            }
        }
    }
}

// The identity the whole design rests on, checked against ladcp-rdi's own
// earth transform: changing the heading of RDI's R_z(heading) * R_tilt by d
// rotates the earth horizontal velocity clockwise by d (u' = u cos d + v sin
// d, v' = -u sin d + v cos d) and leaves w unchanged, for down- and
// up-looking heads at any tilt. Exact to rounding.
#[test]
fn heading_change_is_a_horizontal_rotation_of_rdi_earth_velocities() {
    use ladcp_rdi::{Attitude, Rotation};
    let mut state = 12345u64;
    let mut next = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    for _ in 0..200 {
        let att = Attitude {
            heading_deg: 360.0 * next(),
            pitch_deg: 30.0 * (next() - 0.5),
            roll_deg: 30.0 * (next() - 0.5),
            up: next() < 0.5,
        };
        let d = 180.0 * (next() - 0.5);
        let xyz = [next() - 0.5, next() - 0.5, next() - 0.5];
        let e0 = Rotation::from_attitude(&att).instrument_to_earth(xyz);
        let e1 = Rotation::from_attitude(&Attitude {
            heading_deg: att.heading_deg + d,
            ..att
        })
        .instrument_to_earth(xyz);
        let (u, v) = ladcp_shear::rotate(e0[0], e0[1], d.to_radians().cos(), d.to_radians().sin());
        assert!(
            (u - e1[0]).abs() < 1e-12 && (v - e1[1]).abs() < 1e-12 && (e0[2] - e1[2]).abs() < 1e-12
        );
    }
}

// A reduced system whose reciprocal condition number is below the
// configured limit is an error that reports the number, never a profile.
#[test]
fn ill_conditioning_is_an_error() {
    let cast = synth::cast(&Spec::default());
    let cfg = InversionConfig {
        min_rcond: 0.5,
        ..InversionConfig::default()
    };
    match process_profiles(
        &cast,
        &EditConfig::default(),
        &cfg,
        &Deltas::uniform(&cast, 0.0),
    ) {
        Err(InversionError::IllConditioned { rcond, min_rcond }) => {
            assert!(rcond > 0.0 && rcond < min_rcond)
        }
        other => panic!(
            "expected IllConditioned, got {:?}",
            other.map(|p| p.inversion.diagnostics)
        ),
    }
}

// Each component's error is its own: extra noise of 6 cm/s on the east
// component of every bin (a sign from a fixed pseudo-random sequence, so
// zero mean, independent between bins) on top of the synthetic cast's 3
// cm/s in both makes the bins' east scatter sqrt(3^2 + 6^2) = 6.7 cm/s
// against 3 north, and the east errors about 6.7 / 3 = 2.2 times the north
// ones (the bins dominate the chi-square). Bounds 1.8-2.7 leave room for
// the other constraints' share; without the extra noise the ratio is 1
// (bounds 0.8-1.25).
#[test]
fn the_east_and_north_errors_are_each_their_own() {
    let spec = Spec::default();
    let ratio = |cast: &ladcp_shear::Cast| {
        let d = Deltas::uniform(cast, 0.0);
        let p = process_profiles(
            cast,
            &EditConfig::default(),
            &InversionConfig::default(),
            &d,
        )
        .expect("synthetic cast processes");
        let c = &p.inversion.combined;
        let median = |x: &[f64]| {
            let mut x = x.to_vec();
            x.sort_by(f64::total_cmp);
            x[x.len() / 2]
        };
        median(&c.u_err_m_s) / median(&c.v_err_m_s)
    };
    let mut cast = synth::cast(&spec);
    let plain = ratio(&cast);
    assert!(
        (0.8..=1.25).contains(&plain),
        "without extra noise: {plain}"
    );
    let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
    for e in &mut cast.ensembles {
        for h in [e.down.as_mut(), e.up.as_mut()].into_iter().flatten() {
            for b in &mut h.bins {
                state = state
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1_442_695_040_888_963_407);
                b.u_m_s += if state >> 63 == 1 { 0.06 } else { -0.06 };
            }
        }
    }
    let noisy = ratio(&cast);
    eprintln!("median u_err / v_err: {plain:.3} plain, {noisy:.3} with east noise");
    assert!(
        (1.8..=2.7).contains(&noisy),
        "with 6 cm/s more east noise: {noisy}"
    );
}

// The stated errors of both profiles are the size of their actual errors,
// for every referencing: navigation with and without bottom track, bottom
// track alone, and none (the shear method's relative profile, judged
// without its depth mean). Over six seeds of a 3000-m cast (2000 m for the relative one)
// with 8 cm/s bin noise, the RMS error over the cells against the truth's
// cell means, over the RMS stated error, is within a factor of 1.6 of 1.
// The error is smooth over hundreds of metres (a walk pinned by the
// references), so six casts hold a few dozen independent values: a ratio
// known to some 25 %, and 1.6 leaves room for the truth's structure
// within a cell, which no error of the bins describes, and for the
// navigation's 20 m, which the synthetic navigation does not have. The
// shear method's walk of independent cell-mean shears, as stated before,
// was several times its actual error (`docs/validation.md`, "The shear
// method's stated error").
#[test]
fn stated_errors_are_the_actual_errors() {
    for (nav, bt, depth) in [
        (true, true, 3000.0),
        (true, false, 3000.0),
        (false, true, 3000.0),
        (false, false, 2000.0),
    ] {
        // (actual, stated) sums of squares: the shear method, the inversion.
        let mut sums = [(0.0, 0.0); 2];
        for seed in 1..=6 {
            let spec = Spec {
                seed,
                max_depth_m: depth,
                bottom_m: depth + 80.0,
                uplooker: false,
                noise_m_s: 0.08,
                navigation: nav,
                bottom_track: bt,
                ..Spec::default()
            };
            let (p, _) = run(&spec, |c| Deltas::uniform(c, 0.0));
            for (sum, prof) in sums.iter_mut().zip([&p.shear, &p.inversion.combined]) {
                let err: Vec<(f64, f64)> = (0..prof.depth_m.len())
                    .map(|k| {
                        let (tu, tv) = synth::cell_mean(prof.depth_m[k], CELL_M);
                        (prof.u_m_s[k] - tu, prof.v_m_s[k] - tv)
                    })
                    .collect();
                // A relative profile is defined up to its depth mean.
                let n = err.len() as f64;
                let (mu, mv) = if nav || bt {
                    (0.0, 0.0)
                } else {
                    err.iter()
                        .fold((0.0, 0.0), |(a, b), e| (a + e.0 / n, b + e.1 / n))
                };
                for (k, e) in err.iter().enumerate() {
                    sum.0 += (e.0 - mu).powi(2) + (e.1 - mv).powi(2);
                    sum.1 += prof.u_err_m_s[k].powi(2) + prof.v_err_m_s[k].powi(2);
                }
            }
        }
        for (name, (actual, stated)) in ["shear method", "inversion"].iter().zip(sums) {
            // The relative inversion's stated error includes its level,
            // which its `mean(x) = 0` row holds to `bin_sigma_m_s`: not the
            // error of its shape.
            if *name == "inversion" && !(nav || bt) {
                continue;
            }
            let ratio = (actual / stated).sqrt();
            eprintln!("navigation {nav}, bottom track {bt}: {name} actual / stated RMS {ratio:.2}");
            assert!(
                (1.0 / 1.6..=1.6).contains(&ratio),
                "navigation {nav}, bottom track {bt}: {name} actual / stated {ratio}"
            );
        }
    }
}
