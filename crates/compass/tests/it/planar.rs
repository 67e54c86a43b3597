//! The 2-D model against a direct vector construction, its expansions, the
//! first-order sinusoid and the first-harmonic fit.

use std::f64::consts::PI;

use ladcp_compass::{
    Planar, Sinusoid, compass_math_deg, field_angle_expansion_deg, field_magnitude_expansion,
    first_harmonic, magnitude_coefficient, wrap_180,
};
use proptest::prelude::*;

/// The truth, built from vectors: earth horizontal field of unit strength
/// towards magnetic north; the package's forward and starboard axes at true
/// heading `h_deg`; the spurious field `r` at `alpha_deg` clockwise from
/// forward. The compass resolves the total field on its own axes and reads
/// the heading of its forward axis from the direction it takes for north.
/// Returns (measured heading, total field magnitude).
fn vector_compass(r: f64, alpha_deg: f64, h_deg: f64) -> (f64, f64) {
    let h = h_deg.to_radians();
    // (north, east) components of the package axes.
    let forward = [h.cos(), h.sin()];
    let starboard = [-h.sin(), h.cos()];
    let a = alpha_deg.to_radians();
    let spurious = [
        r * (a.cos() * forward[0] + a.sin() * starboard[0]),
        r * (a.cos() * forward[1] + a.sin() * starboard[1]),
    ];
    let total = [1.0 + spurious[0], spurious[1]];
    let along = total[0] * forward[0] + total[1] * forward[1];
    let across = total[0] * starboard[0] + total[1] * starboard[1];
    // The field lies `-H_meas` clockwise from forward: H_meas = atan2(-across, along).
    let measured = (-across).atan2(along).to_degrees().rem_euclid(360.0);
    (measured, total[0].hypot(total[1]))
}

/// Worked by hand: r = 0.1 to starboard (alpha 90), heading magnetic north.
/// The total field (1, 0.1) points atan(0.1) = 5.7106 degrees east of
/// magnetic north, so the compass reads 360 - 5.7106 and the correction is
/// +5.7106 degrees; the sinusoid's B = r (rad) = 5.7296 degrees is its first
/// order.
#[test]
fn sign_of_the_correction_worked_by_hand() {
    let p = Planar::new(0.1, 90.0).unwrap();
    let m = p.measured_from_true_deg(0.0);
    assert!((m - (360.0 - 0.1_f64.atan().to_degrees())).abs() < 1e-12);
    assert!((p.correction_deg(m) - 0.1_f64.atan().to_degrees()).abs() < 1e-12);
    let s = p.first_order();
    assert!(s.a_deg.abs() < 1e-12 && (s.b_deg - 0.1_f64.to_degrees()).abs() < 1e-12);
}

#[test]
fn r_of_one_or_more_is_rejected() {
    for r in [1.0, 1.5, -0.1, f64::NAN] {
        let e = Planar::new(r, 0.0).unwrap_err();
        assert!(e.to_string().starts_with("r = "), "{e}");
    }
    assert!(
        Sinusoid {
            a_deg: 60.0,
            b_deg: 0.0
        }
        .to_planar()
        .is_err()
    );
}

/// The documented r > 1 behaviour, from the vector construction: the compass
/// reading stays within asin(1/r) of -alpha for every true heading.
#[test]
fn beyond_r_one_the_compass_sees_only_a_sector() {
    for (r, alpha) in [(1.5_f64, 30.0_f64), (3.0, -100.0), (1.01, 200.0)] {
        let half_width = (1.0 / r).asin().to_degrees();
        let mut widest = 0.0_f64;
        for i in 0..3600 {
            let (m, _) = vector_compass(r, alpha, f64::from(i) * 0.1);
            widest = widest.max(wrap_180(m + alpha).abs());
        }
        assert!(
            widest <= half_width + 1e-9,
            "r {r}: {widest} > {half_width}"
        );
        assert!(
            widest > half_width - 0.1,
            "r {r}: the sector edge is reached"
        );
    }
}

proptest! {
    /// The same physics built in mathematical angles (counter-clockwise from
    /// east, as the seed's appendix works): package forward at theta, the
    /// spurious field at alpha_m = -alpha counter-clockwise from forward, the
    /// earth field at 90 degrees. The compass's perceived north lies at the
    /// total field's math angle; the forward axis is theta_meas = theta -
    /// (that angle - 90) in math angles. Converted with `compass_math_deg`,
    /// it is the compass-convention model (1e-10 degrees).
    #[test]
    fn math_convention_construction_converts_to_ours(r in 0.0..0.95_f64, alpha in -180.0..180.0_f64, h in 0.0..360.0_f64) {
        let theta = compass_math_deg(h).to_radians();
        let alpha_m = (-alpha).to_radians();
        let total = [r * (theta + alpha_m).cos(), 1.0 + r * (theta + alpha_m).sin()];
        let north_m = total[1].atan2(total[0]);
        let theta_meas = theta - (north_m - std::f64::consts::FRAC_PI_2);
        let measured = compass_math_deg(theta_meas.to_degrees());
        let p = Planar::new(r, alpha).unwrap();
        prop_assert!(wrap_180(p.measured_from_true_deg(h) - measured).abs() < 1e-10);
        prop_assert!((compass_math_deg(compass_math_deg(h)) - h).abs() < 1e-12);
    }

    /// Forward and inverse closed forms undo each other to 1e-11 degrees:
    /// each is a handful of roundings of O(1) trigonometry, worth about
    /// 1e-16 of a few hundred degrees apiece once in degrees (an ulp at 285
    /// degrees is 5.7e-14), and r <= 0.9 keeps the inverse's slope, at most
    /// 1 + r / sqrt(1 - r^2) = 3.1, from amplifying them further. A draw at
    /// r = 0.85 came back 1.04e-12 degrees off (18 ulps; kept in
    /// proptest-regressions), past the 1e-12 this test first asked.
    #[test]
    fn forward_and_inverse_are_inverses(r in 0.0..0.9_f64, alpha in -360.0..360.0_f64, h in 0.0..360.0_f64) {
        let p = Planar::new(r, alpha).unwrap();
        let back = p.true_from_measured_deg(p.measured_from_true_deg(h));
        prop_assert!(wrap_180(back - h).abs() < 1e-11, "{back} vs {h}");
        let fwd = p.measured_from_true_deg(p.true_from_measured_deg(h));
        prop_assert!(wrap_180(fwd - h).abs() < 1e-11, "{fwd} vs {h}");
    }

    /// The closed forms agree with the vector construction (1e-10 degrees:
    /// both are a few roundings of O(1) trigonometry).
    #[test]
    fn exact_forms_match_the_vector_construction(r in 0.0..0.99_f64, alpha in -180.0..180.0_f64, h in 0.0..360.0_f64) {
        let p = Planar::new(r, alpha).unwrap();
        let (measured, magnitude) = vector_compass(r, alpha, h);
        prop_assert!(wrap_180(p.measured_from_true_deg(h) - measured).abs() < 1e-10);
        prop_assert!(wrap_180(measured + p.correction_deg(measured) - h).abs() < 1e-9);
        prop_assert!((p.field_magnitude_at_true(h) - magnitude).abs() < 1e-12);
    }

    /// Each expansion's residual after the r^n term shrinks like r^(n+1):
    /// over r = 1e-1 .. 1e-4 (three decades) every tenfold step in r divides
    /// the residual by 10^(n+1), i.e. log10 of the ratio is n+1 within 0.25
    /// (the next term, at most r/|c_(n+1)| relative at r = 0.1, moves it by
    /// at most log10(1.6) = 0.2). psi is kept where the leading residual
    /// coefficient is at least 0.2 so that it is this term that is seen.
    #[test]
    fn angle_expansion_residual_shrinks_like_r_to_the_next_power(psi in 0.0..360.0_f64, n in 1u32..=3) {
        // Next coefficient of the series of atan2(r sin psi, 1 + r cos psi),
        // the imaginary part of log(1 + r e^(i psi)).
        let next = (f64::from(n + 1) * psi.to_radians()).sin() / f64::from(n + 1);
        prop_assume!(next.abs() >= 0.2);
        let residual = |r: f64| {
            let exact = (r * psi.to_radians().sin()).atan2(1.0 + r * psi.to_radians().cos());
            (exact - field_angle_expansion_deg(r, psi, n).to_radians()).abs()
        };
        for k in 1..=3 {
            let r = 10f64.powi(-k);
            let slope = (residual(r) / residual(r / 10.0)).log10();
            prop_assert!((slope - f64::from(n + 1)).abs() < 0.25, "n {} r {}: slope {}", n, r, slope);
        }
    }

    /// The same for the total field magnitude F = sqrt(1 + 2 r cos psi + r^2).
    /// F - 1 is formed without cancellation, x / (1 + sqrt(1 + x)) with
    /// x = 2 r cos psi + r^2, and compared with the series' terms k >= 1,
    /// so that residuals down to 1e-17 at r = 1e-4 are resolved. psi is kept
    /// where the next coefficient is at least 0.1 (the n = 3 one never
    /// exceeds 0.2), so the next-but-one term moves the first slope by at
    /// most log10(1.5) = 0.18; tolerance 0.3.
    #[test]
    fn magnitude_expansion_residual_shrinks_like_r_to_the_next_power(psi in 0.0..360.0_f64, n in 1u32..=3) {
        let (s, c) = psi.to_radians().sin_cos();
        // Next coefficients by hand: s^2/2, -c s^2/2, s^2 (5 c^2 - 1)/8.
        let next = [s * s / 2.0, -c * s * s / 2.0, s * s * (5.0 * c * c - 1.0) / 8.0][n as usize - 1];
        prop_assume!(next.abs() >= 0.2 * 0.5);
        let residual = |r: f64| {
            let x = 2.0 * r * c + r * r;
            let exact = x / (1.0 + (1.0 + x).sqrt());
            let series: f64 = (1..=n).map(|k| magnitude_coefficient(k, psi) * r.powi(k as i32)).sum();
            (exact - series).abs()
        };
        for k in 1..=3 {
            let r = 10f64.powi(-k);
            let slope = (residual(r) / residual(r / 10.0)).log10();
            prop_assert!((slope - f64::from(n + 1)).abs() < 0.3, "n {} r {}: slope {}", n, r, slope);
        }
        // The public sum is the same series with its leading 1.
        let r = 0.05_f64;
        let sum: f64 = 1.0 + (1..=n).map(|k| magnitude_coefficient(k, psi) * r.powi(k as i32)).sum::<f64>();
        prop_assert!((field_magnitude_expansion(r, psi, n) - sum).abs() < 1e-15);
    }

    /// As a function of the measured heading the error is asin(r sin(H + alpha))
    /// = r sin + r^3 sin^3 / 6 + ...: the first-order sinusoid's residual
    /// shrinks like r^3 (no r^2 term), checked over three decades.
    #[test]
    fn sinusoid_residual_in_measured_heading_is_third_order(alpha in 0.0..360.0_f64, h in 0.0..360.0_f64) {
        let s = (h + alpha).to_radians().sin();
        prop_assume!(s.abs() > 0.3);
        let residual = |r: f64| {
            let p = Planar::new(r, alpha).unwrap();
            (p.correction_deg(h) - p.first_order().correction_deg(h)).abs()
        };
        for k in 1..=3 {
            let r = 10f64.powi(-k);
            let slope = (residual(r) / residual(r / 10.0)).log10();
            prop_assert!((slope - 3.0).abs() < 0.05, "r {}: slope {}", r, slope);
        }
    }

    /// The trapezoid first harmonic of the exact error curve against its
    /// closed form, by integration by parts: the sin(H + alpha) coefficient
    /// of asin(r sin x) is (4 / (pi r)) (E(r) - (1 - r^2) K(r)) with complete
    /// elliptic integrals of modulus r (by the AGM here), at phase alpha and
    /// with zero mean. 1e-9 degrees: the AGM and the fit are both good to
    /// ~1e-13 relative for r <= 0.9.
    #[test]
    fn first_harmonic_of_exact_curve_matches_elliptic_integrals(r in 0.001..0.9_f64, alpha in 0.0..360.0_f64) {
        let p = Planar::new(r, alpha).unwrap();
        let fit = first_harmonic(|h| p.correction_deg(h), 720);
        let (k, e) = elliptic_k_e(r);
        let amplitude = (4.0 / (PI * r) * (e - (1.0 - r * r) * k)).to_degrees();
        prop_assert!((fit.sinusoid.amplitude_deg() - amplitude).abs() < 1e-9, "{} vs {}", fit.sinusoid.amplitude_deg(), amplitude);
        prop_assert!(wrap_180(fit.sinusoid.phase_deg() - alpha).abs() < 1e-9);
        prop_assert!(fit.offset_deg.abs() < 1e-12);
        // The linear map (A, B) = r (cos alpha, sin alpha) is its first order:
        // the fitted amplitude exceeds it by the factor 1 + r^2/8 + O(r^4).
        let linear = p.first_order();
        let excess = fit.sinusoid.amplitude_deg() / linear.amplitude_deg() - 1.0;
        prop_assert!((excess - r * r / 8.0).abs() < r.powi(4) / 8.0);
    }

    /// (A, B) <-> (r, alpha) and amplitude/phase round trips, and
    /// A sin H + B cos H = R sin(H + phi) (amplitudes below 57.3 degrees,
    /// where r < 1).
    #[test]
    fn sinusoid_maps_are_consistent(a in -40.0..40.0_f64, b in -40.0..40.0_f64, h in 0.0..360.0_f64) {
        let s = Sinusoid { a_deg: a, b_deg: b };
        let (amp, phase) = (s.amplitude_deg(), s.phase_deg());
        prop_assert!((0.0..360.0).contains(&phase));
        let back = Sinusoid::from_amplitude_phase(amp, phase);
        prop_assert!((back.a_deg - a).abs() < 1e-12 && (back.b_deg - b).abs() < 1e-12);
        let direct = amp * (h + phase).to_radians().sin();
        prop_assert!((s.correction_deg(h) - direct).abs() < 1e-12);
        let p = s.to_planar().unwrap();
        prop_assert!((p.r().to_degrees() - amp).abs() < 1e-12);
        let again = p.first_order();
        prop_assert!((again.a_deg - a).abs() < 1e-11 && (again.b_deg - b).abs() < 1e-11);
    }
}

/// Trapezoid first harmonic against a plain midpoint-rule integration of the
/// Fourier integrals (independent quadrature, 200 000 points: error ~1e-10).
#[test]
fn first_harmonic_matches_midpoint_quadrature() {
    let p = Planar::new(0.6, 250.0).unwrap();
    let fit = first_harmonic(|h| p.correction_deg(h), 720);
    let n = 200_000;
    let (mut a, mut b) = (0.0, 0.0);
    for j in 0..n {
        let h = 360.0 * (f64::from(j) + 0.5) / f64::from(n);
        a += p.correction_deg(h) * h.to_radians().sin();
        b += p.correction_deg(h) * h.to_radians().cos();
    }
    let (a, b) = (2.0 * a / f64::from(n), 2.0 * b / f64::from(n));
    assert!((fit.sinusoid.a_deg - a).abs() < 1e-8 && (fit.sinusoid.b_deg - b).abs() < 1e-8);
}

/// Complete elliptic integrals K(k), E(k) by the arithmetic-geometric mean.
fn elliptic_k_e(k: f64) -> (f64, f64) {
    let (mut a, mut g) = (1.0_f64, (1.0 - k * k).sqrt());
    let mut c_sum = 0.5 * k * k;
    let mut pow = 0.5;
    for _ in 0..40 {
        let c = 0.5 * (a - g);
        let (an, gn) = (0.5 * (a + g), (a * g).sqrt());
        a = an;
        g = gn;
        pow *= 2.0;
        c_sum += pow * c * c;
        if c.abs() < 1e-17 {
            break;
        }
    }
    let kk = PI / (2.0 * a);
    (kk, kk * (1.0 - c_sum))
}

// The 2-D model of a first harmonic is the model that harmonic came from:
// for fields from weak to strong at any angle, the first harmonic of
// `asin(r sin(H + alpha))` taken over a turn and inverted gives back r and
// alpha (to 1e-9: the bisection's 60 halvings and the 720-point Fourier
// sum, spectrally accurate for r < 0.9); an amplitude beyond 4 / pi
// radians, which no 2-D model reaches, is an error.
#[test]
fn a_first_harmonic_gives_back_its_2d_model() {
    for &(r, alpha) in &[(0.05, 10.0), (0.3, 135.0), (0.6, 250.0), (0.85, 330.0)] {
        let p = Planar::new(r, alpha).unwrap();
        let s = first_harmonic(|h| p.correction_deg(h), 720).sinusoid;
        let q = Planar::from_first_harmonic(&s).unwrap();
        assert!((q.r() - r).abs() < 1e-9, "{r} {}", q.r());
        let da = (q.alpha_deg() - alpha + 540.0).rem_euclid(360.0) - 180.0;
        assert!(da.abs() < 1e-9, "{alpha} {}", q.alpha_deg());
    }
    let too_big = Sinusoid {
        a_deg: 60.0,
        b_deg: 45.0,
    };
    assert!(Planar::from_first_harmonic(&too_big).is_err());
}
