//! Models beyond the seed's sinusoid: the exact 2-D spurious-field model per
//! cast, and one physical field for a whole group of casts.

use ladcp_compass::Planar;
use rayon::prelude::*;
use serde::Serialize;

use crate::response::RotationSeries;
use crate::search::{
    CastProblem, Comparison, SearchConfig, group_order, hessian, meat_of, nelder_mead,
    sandwich_covariance, within_cast_correlation,
};

/// Largest relative strength the fits may reach: at `r -> 1` the compass
/// stops seeing every heading and the correction's series stops converging.
pub const MAX_R: f64 = 0.95;

/// Polar scan of the per-cast exact fit (r steps, alpha steps): coarse, as
/// the start from the cast's sinusoid result is usually close.
const EXACT_SCAN: (usize, usize) = (8, 12);
/// Polar scan of the group field fit: about 0.08 in r (as `S / H_min`),
/// 15 degrees (why this resolution: `docs/validation.md`, "Design notes
/// from validation runs").
const FIELD_SCAN: (usize, usize) = (12, 24);

/// The heading-correction series of the exact 2-D model, `None` when `r` is
/// out of range or the series does not converge within the response's harmonics.
///
/// The correction is `delta = asin(r sin psi)`, `psi = H + alpha`, so
/// `sin delta = r sin psi` is one harmonic and `cos delta = sqrt(1 - r^2
/// sin^2 psi)` is analytic in the strip `|Im psi| < acosh(1 / r)`: its
/// harmonics fall off as `q^n`, `q = (1 - sqrt(1 - r^2)) / r`. The series
/// is sampled for the harmonics that reach `tol` (8 to spare; 23 at
/// r = 0.3, 56 at r = 0.85) rather than for all the response has, which
/// makes it several times cheaper; its own tail check still decides, and
/// the full number is tried where that check fails.
pub(crate) fn planar_series(
    r: f64,
    alpha_deg: f64,
    max_harmonic: usize,
    tol: f64,
) -> Option<RotationSeries> {
    let p = Planar::new(r, alpha_deg).ok()?;
    let q = (1.0 - (1.0 - r * r).max(0.0).sqrt()) / r;
    let needed = if q > 0.0 && q < 1.0 {
        (tol.ln() / q.ln()).ceil().max(1.0) as usize + 8
    } else {
        1
    };
    let n = needed.min(max_harmonic);
    let (r, alpha) = (p.r(), p.alpha_deg());
    RotationSeries::planar(r, alpha, n, tol).or_else(|| {
        (n < max_harmonic)
            .then(|| RotationSeries::planar(r, alpha, max_harmonic, tol))
            .flatten()
    })
}

impl CastProblem {
    /// The criterion under a heading-only correction series (declination added here).
    pub fn cost_series(
        &self,
        series: &RotationSeries,
        buf: &mut (Vec<f64>, Vec<f64>),
    ) -> Option<f64> {
        let (resp, obj) = self.compared.as_ref()?;
        buf.0.resize(resp.n_out(), 0.0);
        resp.evaluate(&series.rotated(self.declination_deg), &mut buf.0);
        Some(obj.cost(&buf.0, &mut buf.1))
    }

    /// The full comparison under a heading-only correction series.
    pub fn compare_series(&self, series: &RotationSeries) -> Option<Comparison> {
        let (resp, obj) = self.compared.as_ref()?;
        let mut y = vec![0.0; resp.n_out()];
        resp.evaluate(&series.rotated(self.declination_deg), &mut y);
        Some(obj.compare(&y))
    }

    /// The compared cells' differences under a heading-only correction series.
    pub fn residuals_series(&self, series: &RotationSeries) -> Option<Vec<(f64, f64)>> {
        let (resp, obj) = self.compared.as_ref()?;
        let mut y = vec![0.0; resp.n_out()];
        resp.evaluate(&series.rotated(self.declination_deg), &mut y);
        Some(obj.residuals(&y).concat())
    }

    fn max_harmonic(&self) -> usize {
        self.compared.as_ref().map_or(0, |(r, _)| r.max_harmonic())
    }
}

/// An exact 2-D fit: relative strength and angle of the spurious field.
#[derive(Clone, Debug, Serialize)]
pub struct PlanarFit {
    /// Cast identifier.
    pub id: String,
    /// Relative strength `r = |b| / |B_h|`.
    pub r: f64,
    /// Angle of the spurious field, degrees clockwise from the package's forward axis.
    pub alpha_deg: f64,
    /// First harmonic (A, B) of the fitted correction, degrees, for heading.csv.
    pub a_deg: f64,
    /// See `a_deg`.
    pub b_deg: f64,
    /// The cast's comparison with this correction.
    pub after: Option<Comparison>,
    /// 1-sigma uncertainty of `a_deg` and `b_deg`, degrees, where the fit
    /// gives one (the field model: the group's field uncertainty carried to
    /// this cast).
    pub sigma_deg: Option<(f64, f64)>,
    /// The cast's criterion, m/s, under the field fitted without it (the
    /// exact model: its window without it; the field model: its group
    /// without its block of the jackknife): its out-of-sample misfit.
    /// `None` without a comparison or where nothing is left to fit.
    pub held_out_m_s: Option<f64>,
}

fn first_harmonic_of(p: &Planar) -> (f64, f64) {
    let fh = ladcp_compass::first_harmonic(|h| p.correction_deg(h), 720);
    (fh.sinusoid.a_deg, fh.sinusoid.b_deg)
}

/// Minimise `f(r, alpha)` over `r <= MAX_R`: evaluate `f` at `starts` and on
/// a polar scan (`r` in steps of `MAX_R / scan_r` from `MAX_R / (2 scan_r)`,
/// `alpha` in steps of `360 / scan_alpha` degrees), then polish the three
/// best points with Nelder-Mead in Cartesian coordinates
/// `(r cos alpha, r sin alpha)` (no wrap-around) and keep the lowest.
///
/// The criterion of a group of casts has local minima (each vane cast only
/// constrains the correction at its own heading, a curve in `(r, alpha)`),
/// and a single local search from a start taken from the sinusoid fit can
/// stop on the `MAX_R` bound far above the truth's criterion, hence the
/// scan (`docs/validation.md`, "Design notes from validation runs").
fn fit_planar(
    starts: &[(f64, f64)],
    (scan_r, scan_alpha): (usize, usize),
    mut f: impl FnMut(f64, f64) -> f64,
) -> (f64, f64) {
    let polar = |x: [f64; 2]| {
        let r = x[0].hypot(x[1]).min(MAX_R);
        (r, x[1].atan2(x[0]).to_degrees().rem_euclid(360.0))
    };
    let cartesian = |(r, a): (f64, f64)| {
        let a = a.to_radians();
        [r * a.cos(), r * a.sin()]
    };
    let mut g = |x: [f64; 2]| {
        let (r, a) = polar(x);
        f(r, a)
    };
    let scan = (0..scan_r).flat_map(|i| {
        let r = MAX_R * (i as f64 + 0.5) / scan_r as f64;
        (0..scan_alpha).map(move |k| (r, 360.0 * k as f64 / scan_alpha as f64))
    });
    let mut points: Vec<(f64, [f64; 2])> = Vec::new();
    for p in starts.iter().copied().chain(scan) {
        let x = cartesian(p);
        points.push((g(x), x));
    }
    points.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut best = (f64::INFINITY, [0.0, 0.0]);
    for &(_, x0) in points.iter().take(3) {
        let x = nelder_mead(x0, 0.02, 1e-9, 400, &mut g);
        let v = g(x);
        if v < best.0 {
            best = (v, x);
        }
    }
    polar(best.1)
}

/// Delete-a-block jackknife covariance (xx, x alpha, alpha alpha) of the
/// field fit at `(x, alpha_deg)` over the `compared` casts: the casts in
/// station order are cut into `min(n, 10)` contiguous blocks, the fit is
/// redone without each block by Nelder-Mead from the full fit, and
/// `(G - 1) / G sum (theta_g - mean)(theta_g - mean)^T`. `None` for fewer
/// than 3 blocks. It sees errors that neighbouring casts share and the
/// sandwich, which takes casts as independent, does not
/// (`docs/validation.md`, "Design notes from validation runs").
///
/// Also returns each block's fit, `(first, end)` of the block in
/// `compared` with its `(x, alpha)`: the out-of-sample fit of the block's
/// casts (for 2 casts too, where no covariance is formed).
fn field_jackknife(
    compared: &[usize],
    (x, alpha_deg): (f64, f64),
    cost: &(impl Fn(&[usize], f64, f64, &mut (Vec<f64>, Vec<f64>)) -> f64 + Sync),
) -> (Option<[f64; 3]>, Vec<HeldOut>) {
    let g = compared.len().min(10);
    if g < 2 {
        return (None, Vec::new());
    }
    let a0 = alpha_deg.to_radians();
    let start = [x * a0.cos(), x * a0.sin()];
    let fits: Vec<HeldOut> = (0..g)
        .into_par_iter()
        .map(|b| {
            let (lo, hi) = (b * compared.len() / g, (b + 1) * compared.len() / g);
            let subset: Vec<usize> = compared[..lo]
                .iter()
                .chain(&compared[hi..])
                .copied()
                .collect();
            let mut buf = (Vec::new(), Vec::new());
            let c = nelder_mead(start, 0.01, 1e-10, 300, |c| {
                let (r, a) = (c[0].hypot(c[1]).min(MAX_R), c[1].atan2(c[0]).to_degrees());
                cost(&subset, r, a, &mut buf)
            });
            let xb = c[0].hypot(c[1]).min(MAX_R);
            // The angle as a difference from the full fit's, in (-180, 180].
            let da = (c[1].atan2(c[0]).to_degrees() - alpha_deg + 540.0).rem_euclid(360.0) - 180.0;
            HeldOut {
                casts: compared[lo..hi].to_vec(),
                x: xb,
                alpha_deg: alpha_deg + da,
            }
        })
        .collect();
    if g < 3 {
        return (None, fits);
    }
    let n = g as f64;
    let (mx, ma) = fits
        .iter()
        .fold((0.0, 0.0), |(p, q), f| (p + f.x / n, q + f.alpha_deg / n));
    let scale = (n - 1.0) / n;
    let mut c = [0.0; 3];
    for f in &fits {
        c[0] += scale * (f.x - mx).powi(2);
        c[1] += scale * (f.x - mx) * (f.alpha_deg - ma);
        c[2] += scale * (f.alpha_deg - ma).powi(2);
    }
    (Some(c), fits)
}

/// A field fitted without some casts: their out-of-sample field.
#[derive(Clone, Debug)]
struct HeldOut {
    /// The casts left out (indices into the cruise's casts).
    casts: Vec<usize>,
    /// Strength over the estimate's `h_ref`, and angle, degrees.
    x: f64,
    alpha_deg: f64,
}

/// One spurious field fitted to some casts of a group: cast `k` has
/// `r_k = x h_ref / H_k`, `H_k` its earth's horizontal intensity, so that
/// `x h_ref` is the field's strength in nT (or, with every `H_k` equal, `x`
/// is the common `r`).
struct FieldEstimate {
    /// Strength over `h_ref`.
    x: f64,
    alpha_deg: f64,
    /// The smallest `H_k` of the fitted casts, nT: `x <= MAX_R` keeps every
    /// fitted cast's `r` within bounds.
    h_ref: f64,
    /// Covariance of `(x, alpha)` (xx, x alpha, alpha alpha): the larger of
    /// the sandwich and the jackknife per parameter, with the sandwich's
    /// correlation (the field's own uncertainty, as reported). `None` where
    /// the criterion has no positive-definite curvature.
    cov: Option<[f64; 3]>,
    /// The sandwich's covariance of `(x, alpha)` alone, carried to a cast's
    /// `(A, B)` by [`FieldEstimate::for_cast`].
    sandwich: Option<[f64; 3]>,
    /// The within-cast correlation the covariance used.
    rho: f64,
    /// The fits without each block of casts (the jackknife's).
    held_out: Vec<HeldOut>,
}

/// Derivative steps of the field's uncertainty: 0.005 in `x` (about 1 % of
/// a typical r) and one degree in alpha.
const FIELD_STEP: (f64, f64) = (0.005, 1.0);

/// Fit one field to the casts `subset` (each with a comparison) by the mean
/// of their criteria, from `starts` (in `(x, alpha)`) and a polar `scan`,
/// with its uncertainty: a sandwich over the casts (the cells of one cast
/// correlated by `rho`, or by the casts' own pooled correlation when
/// `None`) and a delete-a-block jackknife, the larger of the two per
/// parameter. `None` for an empty subset.
fn estimate_field(
    casts: &[CastProblem],
    subset: &[usize],
    horizontal_nt: &[f64],
    starts: &[(f64, f64)],
    scan: (usize, usize),
    rho: Option<f64>,
    cfg: &SearchConfig,
) -> Option<FieldEstimate> {
    if subset.is_empty() {
        return None;
    }
    let h_ref = subset
        .iter()
        .map(|&k| horizontal_nt[k])
        .fold(f64::INFINITY, f64::min);
    let series = |k: usize, x: f64, alpha: f64| {
        let r = x * h_ref / horizontal_nt[k];
        planar_series(r, alpha, casts[k].max_harmonic(), cfg.series_tol)
    };
    // The mean criterion of the casts `some`.
    let cost = |some: &[usize], x: f64, alpha: f64, buf: &mut (Vec<f64>, Vec<f64>)| {
        let mut total = 0.0;
        for &k in some {
            let Some(s) = series(k, x, alpha) else {
                return f64::INFINITY;
            };
            total += casts[k].cost_series(&s, buf).unwrap_or(0.0);
        }
        total / some.len().max(1) as f64
    };
    let mut buf = (Vec::new(), Vec::new());
    let mut f = |x: f64, alpha: f64| cost(subset, x, alpha, &mut buf);
    let (x, alpha_deg) = fit_planar(starts, scan, &mut f);
    // For a field near zero the derivatives are taken at x = hx, so that no
    // step reaches a negative strength.
    let (hx, ha) = FIELD_STEP;
    let xc = x.max(hx);
    let (_, hessian) = hessian(&mut f, (xc, alpha_deg), (hx, ha));
    let meats: Vec<_> = subset
        .iter()
        .filter_map(|&k| {
            let res = |x: f64, alpha: f64| casts[k].residuals_series(&series(k, x, alpha)?);
            meat_of(res, (xc, alpha_deg), (hx, ha))
        })
        .collect();
    let rho = rho.unwrap_or_else(|| within_cast_correlation(&meats));
    let sandwich = sandwich_covariance(hessian, &meats, subset.len(), rho)
        .filter(|c| c.iter().all(|v| v.is_finite()));
    let (jack, held_out) = field_jackknife(subset, (x, alpha_deg), &cost);
    // The larger of the two, per parameter, keeping the sandwich's
    // correlation between them.
    let cov = match (sandwich, jack) {
        (Some([sxx, sxa, saa]), Some([jxx, _, jaa])) => {
            let (vx, va) = (sxx.max(jxx), saa.max(jaa));
            let c = Some(sxa / (sxx * saa).sqrt())
                .filter(|c| c.is_finite())
                .unwrap_or(0.0);
            Some([vx, c * (vx * va).sqrt(), va])
        }
        (s, _) => s,
    };
    Some(FieldEstimate {
        x,
        alpha_deg,
        h_ref,
        cov,
        sandwich,
        rho,
        held_out,
    })
}

impl FieldEstimate {
    /// The field's strength, nT (with every `H_k` equal to 1: the common r).
    fn strength_nt(&self) -> f64 {
        self.x * self.h_ref
    }

    /// The estimate as cast `k` sees it (any cast of the group, fitted or
    /// not), with `(A, B)`, their sigma and the comparison after. An invalid
    /// horizontal intensity (not finite, not positive) makes r NaN: the cast
    /// is listed with NaN coefficients, not dropped.
    fn for_cast(
        &self,
        casts: &[CastProblem],
        k: usize,
        horizontal_nt: &[f64],
        cfg: &SearchConfig,
    ) -> PlanarFit {
        // Not `f64::min`, which would turn a NaN into MAX_R.
        let r_at = |x: f64| {
            let r = x * self.h_ref / horizontal_nt[k];
            if r > MAX_R { MAX_R } else { r }
        };
        let ab = |x: f64, alpha: f64| {
            Planar::new(r_at(x), alpha)
                .map(|p| first_harmonic_of(&p))
                .ok()
        };
        let (hx, ha) = FIELD_STEP;
        let (xc, alpha) = (self.x.max(hx), self.alpha_deg);
        // The sandwich, carried to (A, B) by the Jacobian of the first
        // harmonic in (x, alpha).
        let sandwich = (|| {
            let [cxx, cxa, caa] = self.sandwich?;
            let d = |p: Option<(f64, f64)>, q: Option<(f64, f64)>, h: f64| {
                let (p, q) = (p?, q?);
                Some(((p.0 - q.0) / (2.0 * h), (p.1 - q.1) / (2.0 * h)))
            };
            let jx = d(ab(xc + hx, alpha), ab(xc - hx, alpha), hx)?;
            let ja = d(ab(xc, alpha + ha), ab(xc, alpha - ha), ha)?;
            let var = |gx: f64, ga: f64| gx * gx * cxx + 2.0 * gx * ga * cxa + ga * ga * caa;
            Some((
                var(jx.0, ja.0).max(0.0).sqrt(),
                var(jx.1, ja.1).max(0.0).sqrt(),
            ))
        })();
        // The jackknife, of the blocks' fits as this cast sees them: in
        // (A, B) itself, not carried from (x, alpha). The larger of the two
        // is taken per component of (A, B), the reported basis, as the
        // sinusoid's search does: the larger per parameter of (x, alpha),
        // carried, is not the larger in (A, B) and can be twice it where
        // the blocks' fits move along one direction of (A, B)
        // (`docs/validation.md`, "The exact model's sigma in its reported
        // basis").
        let jackknife = (|| {
            let g = self.held_out.len();
            if g < 3 {
                return None;
            }
            let fits: Vec<(f64, f64)> = self
                .held_out
                .iter()
                .map(|h| ab(h.x, h.alpha_deg))
                .collect::<Option<_>>()?;
            let n = g as f64;
            let (ma, mb) = fits
                .iter()
                .fold((0.0, 0.0), |(p, q), f| (p + f.0 / n, q + f.1 / n));
            let scale = (n - 1.0) / n;
            let (va, vb) = fits.iter().fold((0.0, 0.0), |(p, q), f| {
                (
                    p + scale * (f.0 - ma).powi(2),
                    q + scale * (f.1 - mb).powi(2),
                )
            });
            Some((va.sqrt(), vb.sqrt()))
        })();
        let sigma_deg = match (sandwich, jackknife) {
            (Some(s), Some(j)) => Some((s.0.max(j.0), s.1.max(j.1))),
            (s, _) => s,
        };
        let r = r_at(self.x);
        let (a_deg, b_deg) = ab(self.x, alpha).unwrap_or((f64::NAN, f64::NAN));
        let after = planar_series(r, alpha, casts[k].max_harmonic(), cfg.series_tol)
            .and_then(|s| casts[k].compare_series(&s));
        let held_out_m_s = self
            .held_out
            .iter()
            .find(|h| h.casts.contains(&k))
            .and_then(|h| {
                let s = planar_series(
                    r_at(h.x),
                    h.alpha_deg,
                    casts[k].max_harmonic(),
                    cfg.series_tol,
                )?;
                casts[k].cost_series(&s, &mut (Vec::new(), Vec::new()))
            });
        PlanarFit {
            id: casts[k].id.clone(),
            r,
            alpha_deg: alpha,
            a_deg,
            b_deg,
            after,
            sigma_deg,
            held_out_m_s,
        }
    }
}

/// Per cast, the exact 2-D model fitted to the smoothed criterion of its
/// running-mean window (`windows[j]`, the compared casts of it), in the
/// physical form the field model uses: one spurious field for the window,
/// so that each of its casts has `r_k = S / H_k` (`horizontal_nt[k]`, the
/// earth's horizontal intensity at cast `k`). The seed's running mean of
/// one `(A, B)` for five casts is wrong by as much as `r` changes over them
/// (`docs/validation.md`, "Design notes from validation runs"); one field
/// is not. Where a
/// window's intensities are not all known (not finite, not positive), its
/// casts share one `r`.
///
/// Started from the first-order mapping of the cast's sinusoid result
/// `sinusoid[j] = (a_deg, b_deg)`; the uncertainty is the field model's
/// over the window (sandwich with the cells of a cast correlated by
/// `rho[j]`, the search's pooled value, and leave-one-cast-out), carried
/// to the cast's `(A, B)`. `None` when the window has no compared cast.
pub fn fit_exact(
    casts: &[CastProblem],
    windows: &[Vec<usize>],
    horizontal_nt: &[f64],
    sinusoid: &[(f64, f64)],
    rho: &[f64],
    cfg: &SearchConfig,
) -> Vec<Option<PlanarFit>> {
    (0..casts.len())
        .into_par_iter()
        .map(|j| {
            let subset: Vec<usize> = windows[j]
                .iter()
                .copied()
                .filter(|&k| casts[k].compared.is_some())
                .collect();
            let known = subset
                .iter()
                .chain([&j])
                .all(|&k| horizontal_nt[k].is_finite() && horizontal_nt[k] > 0.0);
            let ones;
            let h: &[f64] = if known {
                horizontal_nt
            } else {
                ones = vec![1.0; casts.len()];
                &ones
            };
            let (a, b) = sinusoid[j];
            let r = a.to_radians().hypot(b.to_radians()).min(0.9);
            let h_ref = subset.iter().map(|&k| h[k]).fold(f64::INFINITY, f64::min);
            let start = ((r * h[j] / h_ref).min(0.9), b.atan2(a).to_degrees());
            let est = estimate_field(casts, &subset, h, &[start], EXACT_SCAN, Some(rho[j]), cfg)?;
            Some(est.for_cast(casts, j, h, cfg))
        })
        .collect()
}

/// One spurious field for a group: strength `S` (nT) and angle, so that cast
/// `j` with horizontal intensity `H_j` (IGRF at its position and date) has
/// `r_j = S / H_j`.
#[derive(Clone, Debug, Serialize)]
pub struct FieldFit {
    /// The group.
    pub group: String,
    /// Spurious horizontal field strength, nT.
    pub strength_nt: f64,
    /// Its angle, degrees clockwise from the package's forward axis.
    pub alpha_deg: f64,
    /// Casts with a comparison that went into the fit.
    pub n_casts: usize,
    /// 1-sigma uncertainty of `strength_nt` and `alpha_deg` (sandwich, the
    /// group's casts independent, the cells of one cast correlated as they
    /// show: `sandwich`; or the delete-a-block jackknife where
    /// larger); `None` where the criterion has no positive-definite
    /// curvature (a field not determined by the data).
    pub sigma: Option<(f64, f64)>,
    /// The within-cast correlation the uncertainty used.
    pub within_cast_correlation: f64,
    /// Per cast of the group (every cast, compared or not): id, r, (A, B) first harmonic, comparison after.
    pub casts: Vec<PlanarFit>,
}

/// Fit one spurious field per group to the mean of the raw criteria of the
/// group's compared casts, from `start` (r at the weakest-field compared
/// cast, alpha) and a polar scan. `horizontal_nt[j]` is the earth's
/// horizontal intensity at cast `j`; a cast whose intensity is not known
/// (not finite, not positive) stays out of the fit and is listed with NaN
/// coefficients. Casts without comparison (or flagged) inherit the
/// physically consistent `r_j = S / H_j` of their group.
pub fn fit_field(
    casts: &[CastProblem],
    horizontal_nt: &[f64],
    start: (f64, f64),
    cfg: &SearchConfig,
) -> Vec<FieldFit> {
    group_order(casts)
        .par_iter()
        .map(|&g| {
            let members: Vec<usize> = (0..casts.len()).filter(|&k| casts[k].group == g).collect();
            let compared: Vec<usize> = members
                .iter()
                .copied()
                .filter(|&k| {
                    let h = horizontal_nt[k];
                    casts[k].compared.is_some() && h.is_finite() && h > 0.0
                })
                .collect();
            let est = estimate_field(
                casts,
                &compared,
                horizontal_nt,
                &[start],
                FIELD_SCAN,
                None,
                cfg,
            )
            .unwrap_or(FieldEstimate {
                x: 0.0,
                alpha_deg: 0.0,
                h_ref: 1.0,
                cov: None,
                sandwich: None,
                rho: 0.0,
                held_out: Vec::new(),
            });
            FieldFit {
                group: g.to_string(),
                strength_nt: if compared.is_empty() {
                    0.0
                } else {
                    est.strength_nt()
                },
                alpha_deg: est.alpha_deg,
                n_casts: compared.len(),
                sigma: est
                    .cov
                    .map(|[cxx, _, caa]| (est.h_ref * cxx.sqrt(), caa.sqrt())),
                within_cast_correlation: est.rho,
                casts: members
                    .iter()
                    .map(|&k| est.for_cast(casts, k, horizontal_nt, cfg))
                    .collect(),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_planar_series_keeps_what_the_full_series_keeps() {
        // Sampling for the harmonics that r needs must not change the
        // series: the same harmonics kept, each coefficient within 1e-13
        // (two FFT sizes round differently; the series' tolerance is 1e-12).
        for r in [0.02, 0.2, 0.3, 0.5, 0.7, 0.85, 0.93] {
            for alpha in [0.0, 77.0, 250.0] {
                let short = planar_series(r, alpha, 96, 1e-12).unwrap();
                let p = Planar::new(r, alpha).unwrap();
                let full = RotationSeries::from_fn(|h| p.correction_deg(h), 96, 0, 1e-12).unwrap();
                assert_eq!(short.len(), full.len(), "r {r} alpha {alpha}");
                for (s, f) in [
                    (&short.alpha, &full.alpha),
                    (&short.beta, &full.beta),
                    (&short.gamma, &full.gamma),
                    (&short.eta, &full.eta),
                ] {
                    for (n, (x, y)) in s.iter().zip(f).enumerate() {
                        assert!(
                            (x - y).abs() < 1e-13,
                            "r {r} alpha {alpha} n {n}: {x} vs {y}"
                        );
                    }
                }
            }
        }
    }
}
