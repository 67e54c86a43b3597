//! Models beyond the seed's sinusoid: the exact 2-D spurious-field model per
//! cast, and one physical field for a whole group of casts.

use ladcp_compass::Planar;
use rayon::prelude::*;
use serde::Serialize;

use crate::response::RotationSeries;
use crate::search::{
    CastProblem, Comparison, SearchConfig, hessian, meat_of, nelder_mead, sandwich_covariance,
    within_cast_correlation,
};

/// Largest relative strength the fits may reach: at `r -> 1` the compass
/// stops seeing every heading and the correction's series stops converging.
pub const MAX_R: f64 = 0.95;

/// Polar scan of the per-cast exact fit (r steps, alpha steps): coarse, as
/// the start from the cast's sinusoid result is usually close.
const EXACT_SCAN: (usize, usize) = (8, 12);
/// Polar scan of the group field fit: about 0.08 in r (as `S / H_min`),
/// 15 degrees (finer scans found the same minimum on north-atlantic group
/// B and cost the `big` cruise's field fit 13 s instead of 5).
const FIELD_SCAN: (usize, usize) = (12, 24);

/// The heading-correction series of the exact 2-D model, `None` when `r` is
/// out of range or the series does not converge within the response's harmonics.
fn planar_series(r: f64, alpha_deg: f64, max_harmonic: usize, tol: f64) -> Option<RotationSeries> {
    let p = Planar::new(r, alpha_deg).ok()?;
    RotationSeries::from_fn(|h| p.correction_deg(h), max_harmonic, 0, tol)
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
/// and a single local search from a start taken from the sinusoid fit was
/// seen to stop on the `MAX_R` bound with a total criterion 37 % above the
/// truth's (north-atlantic group B with instrument noise), hence the scan.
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
/// sandwich, which takes casts as independent, does not (north-atlantic
/// group B: field 1.8 sandwich sigmas from the truth).
fn field_jackknife(
    compared: &[usize],
    (x, alpha_deg): (f64, f64),
    cost: &(impl Fn(&[usize], f64, f64, &mut (Vec<f64>, Vec<f64>)) -> f64 + Sync),
) -> Option<[f64; 3]> {
    let g = compared.len().min(10);
    if g < 3 {
        return None;
    }
    let a0 = alpha_deg.to_radians();
    let start = [x * a0.cos(), x * a0.sin()];
    let fits: Vec<(f64, f64)> = (0..g)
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
            (xb, alpha_deg + da)
        })
        .collect();
    let n = g as f64;
    let (mx, ma) = fits
        .iter()
        .fold((0.0, 0.0), |(p, q), f| (p + f.0 / n, q + f.1 / n));
    let scale = (n - 1.0) / n;
    let mut c = [0.0; 3];
    for f in &fits {
        c[0] += scale * (f.0 - mx).powi(2);
        c[1] += scale * (f.0 - mx) * (f.1 - ma);
        c[2] += scale * (f.1 - ma).powi(2);
    }
    Some(c)
}

/// Per cast, the exact 2-D model fitted to its smoothed criterion (the mean
/// over its running-mean window), started from the first-order mapping of
/// the sinusoid result `(a_deg, b_deg)` of the same cast.
pub fn fit_exact(
    casts: &[CastProblem],
    windows: &[Vec<usize>],
    sinusoid: &[(f64, f64)],
    cfg: &SearchConfig,
) -> Vec<Option<PlanarFit>> {
    (0..casts.len())
        .into_par_iter()
        .map(|j| {
            let win = &windows[j];
            if win.is_empty() {
                return None;
            }
            let n_harm = win.iter().map(|&k| casts[k].max_harmonic()).min()?;
            let mut buf = (Vec::new(), Vec::new());
            let mut f = |r: f64, alpha: f64| -> f64 {
                let Some(series) = planar_series(r, alpha, n_harm, cfg.series_tol) else {
                    return f64::INFINITY;
                };
                win.iter()
                    .filter_map(|&k| casts[k].cost_series(&series, &mut buf))
                    .sum::<f64>()
                    / win.len() as f64
            };
            let (a, b) = sinusoid[j];
            let start = (
                a.to_radians().hypot(b.to_radians()).min(0.9),
                b.atan2(a).to_degrees(),
            );
            let (r, alpha_deg) = fit_planar(&[start], EXACT_SCAN, &mut f);
            let p = Planar::new(r, alpha_deg).ok()?;
            let (a_deg, b_deg) = first_harmonic_of(&p);
            let after = planar_series(r, alpha_deg, n_harm, cfg.series_tol)
                .and_then(|s| casts[j].compare_series(&s));
            Some(PlanarFit {
                id: casts[j].id.clone(),
                r,
                alpha_deg,
                a_deg,
                b_deg,
                after,
                sigma_deg: None,
            })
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
    /// show: [`crate::sandwich`]); `None` where the criterion has no
    /// positive-definite curvature (a field not determined by the data).
    pub sigma: Option<(f64, f64)>,
    /// The within-cast correlation the uncertainty used.
    pub within_cast_correlation: f64,
    /// Per cast of the group (every cast, compared or not): id, r, (A, B) first harmonic, comparison after.
    pub casts: Vec<PlanarFit>,
}

/// Fit one spurious field per group to the sum of the raw criteria of the
/// group's compared casts. `horizontal_nt[j]` is the earth's horizontal
/// intensity at cast `j`. Casts without comparison (or flagged) inherit the
/// physically consistent `r_j = S / H_j` of their group.
pub fn fit_field(
    casts: &[CastProblem],
    horizontal_nt: &[f64],
    start: (f64, f64),
    cfg: &SearchConfig,
) -> Vec<FieldFit> {
    let mut groups: Vec<&str> = Vec::new();
    for c in casts {
        if !groups.contains(&c.group.as_str()) {
            groups.push(&c.group);
        }
    }
    groups
        .par_iter()
        .map(|&g| {
            let members: Vec<usize> = (0..casts.len()).filter(|&k| casts[k].group == g).collect();
            let compared: Vec<usize> = members
                .iter()
                .copied()
                .filter(|&k| casts[k].compared.is_some())
                .collect();
            let h_min = members
                .iter()
                .map(|&k| horizontal_nt[k])
                .fold(f64::INFINITY, f64::min);
            // Optimise over (S / H_min) so that the r of the weakest-field cast
            // stays below MAX_R; r_j = x * H_min / H_j. The mean criterion of
            // the casts `subset`:
            let cost = |subset: &[usize], x: f64, alpha: f64, buf: &mut (Vec<f64>, Vec<f64>)| {
                let mut total = 0.0;
                for &k in subset {
                    let r = x * h_min / horizontal_nt[k];
                    let n_harm = casts[k].max_harmonic();
                    let Some(series) = planar_series(r, alpha, n_harm, cfg.series_tol) else {
                        return f64::INFINITY;
                    };
                    total += casts[k].cost_series(&series, buf).unwrap_or(0.0);
                }
                total / subset.len().max(1) as f64
            };
            let mut buf = (Vec::new(), Vec::new());
            let mut f = |x: f64, alpha: f64| cost(&compared, x, alpha, &mut buf);
            let (x, alpha_deg) = if compared.is_empty() {
                (0.0, 0.0)
            } else {
                fit_planar(&[start], FIELD_SCAN, &mut f)
            };
            let strength_nt = x * h_min;
            // Uncertainty of (x, alpha) by the sandwich over the compared
            // casts; steps 0.005 in x (about 1 % of a typical r) and one
            // degree in alpha. For a field near zero the derivatives are
            // taken at x = hx, so that no step reaches a negative strength.
            let (hx, ha) = (0.005, 1.0);
            let xc = x.max(hx);
            let (_, hessian) = hessian(&mut f, (xc, alpha_deg), (hx, ha));
            let meats: Vec<_> = compared
                .iter()
                .filter_map(|&k| {
                    let res = |x: f64, alpha: f64| {
                        let r = x * h_min / horizontal_nt[k];
                        let series =
                            planar_series(r, alpha, casts[k].max_harmonic(), cfg.series_tol)?;
                        casts[k].residuals_series(&series)
                    };
                    meat_of(res, (xc, alpha_deg), (hx, ha))
                })
                .collect();
            let rho = within_cast_correlation(&meats);
            let sandwich = sandwich_covariance(hessian, &meats, compared.len(), rho)
                .filter(|c| c.iter().all(|v| v.is_finite()));
            let jack = field_jackknife(&compared, (x, alpha_deg), &cost);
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
            // (A, B) of a cast as a function of (x, alpha), and its sigma.
            let ab = |k: usize, x: f64, alpha: f64| {
                Planar::new((x * h_min / horizontal_nt[k]).min(MAX_R), alpha)
                    .map(|p| first_harmonic_of(&p))
                    .ok()
            };
            let sigma_of = |k: usize| -> Option<(f64, f64)> {
                let [cxx, cxa, caa] = cov?;
                let d = |p: Option<(f64, f64)>, q: Option<(f64, f64)>, h: f64| {
                    let (p, q) = (p?, q?);
                    Some(((p.0 - q.0) / (2.0 * h), (p.1 - q.1) / (2.0 * h)))
                };
                let jx = d(ab(k, xc + hx, alpha_deg), ab(k, xc - hx, alpha_deg), hx)?;
                let ja = d(ab(k, xc, alpha_deg + ha), ab(k, xc, alpha_deg - ha), ha)?;
                let var = |gx: f64, ga: f64| gx * gx * cxx + 2.0 * gx * ga * cxa + ga * ga * caa;
                Some((
                    var(jx.0, ja.0).max(0.0).sqrt(),
                    var(jx.1, ja.1).max(0.0).sqrt(),
                ))
            };
            let per_cast = members
                .iter()
                .map(|&k| {
                    let r = (strength_nt / horizontal_nt[k]).min(MAX_R);
                    // An invalid horizontal intensity (not finite, not positive)
                    // makes r NaN: the cast is listed with NaN coefficients, not dropped.
                    let (a_deg, b_deg) = Planar::new(r, alpha_deg)
                        .map(|p| first_harmonic_of(&p))
                        .unwrap_or((f64::NAN, f64::NAN));
                    let after =
                        planar_series(r, alpha_deg, casts[k].max_harmonic(), cfg.series_tol)
                            .and_then(|s| casts[k].compare_series(&s));
                    PlanarFit {
                        id: casts[k].id.clone(),
                        r,
                        alpha_deg,
                        a_deg,
                        b_deg,
                        after,
                        sigma_deg: sigma_of(k),
                    }
                })
                .collect();
            FieldFit {
                group: g.to_string(),
                strength_nt,
                alpha_deg,
                n_casts: compared.len(),
                sigma: cov.map(|[cxx, _, caa]| (h_min * cxx.sqrt(), caa.sqrt())),
                within_cast_correlation: rho,
                casts: per_cast,
            }
        })
        .collect()
}
