//! The heading correction a cast supports by itself: the one under which
//! its pings agree best with each other ([`fit_consistency`]).
//!
//! The inversion explains every kept bin as the ocean at the bin's depth
//! minus the package velocity of its ping. A ping's package velocity
//! absorbs any error common to its bins, but not a rotation of the shear
//! across them: where the package turns during a cast, a compass error that
//! depends on heading rotates the shear seen at one heading differently from
//! the shear seen at another, and the same water no longer looks the same.
//! The inversion's chi-square, as a function of the heading correction, is
//! therefore smallest near the true correction, without the shipboard ADCP.
//! It says nothing where the package held one heading (the curvature, and
//! so the sigma, shows that), and nothing about a heading-independent
//! rotation (the declination), which it leaves alone.
//!
//! The correction is the exact 2-D model ([`Planar`]: a spurious field
//! fixed to the package in a horizontal earth field), parameterised by
//! `(x, y) = (r cos alpha, r sin alpha)`, whose first order is the seed's
//! sinusoid `A = x`, `B = y` (radians). Where the cast has an uplooker, the
//! constant rotation of its velocities against the downlooker's is a third
//! parameter: estimated before the correction was known, it carries the
//! heading error (`docs/heading.md`, "Two heads, one compass").
//!
//! The fit is Newton's method on a quadratic through a central composite
//! design of one inversion each, wide until it converges and then narrow
//! (the editing mask and the system are fixed; only the bins' rotation
//! changes). The system is the inversion's on cells of half its size
//! ([`ConsistencyConfig::cells_per_cell`]). The covariance is the
//! larger, in every direction, of the curvature estimate (twice the inverse
//! Hessian of the chi-square scaled to one per degree of freedom at the
//! minimum: the bins' own scatter sets the noise, rows independent) and a
//! sandwich whose scores are summed over blocks of consecutive pings (rows
//! of nearby pings see the same water and package motion; on real casts
//! their errors are not independent).

use ladcp_compass::{Planar, Sinusoid, first_harmonic};

use crate::invert::{InversionConfig, InversionError, System, misfit, misfit_chi2};
use crate::process::{CastResult, HeadingChanges};

/// How [`fit_consistency`] searches.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConsistencyConfig {
    /// Half-width of the design in `A` and `B`, degrees. Default 3.
    pub step_deg: f64,
    /// Half-width of the design in the uplooker's rotation, degrees.
    /// Default 1.
    pub up_step_deg: f64,
    /// Largest move of `(A, B)` per Newton step, degrees. Default 15.
    pub max_move_deg: f64,
    /// Newton steps at most on the wide design. Default 6.
    pub max_iterations: usize,
    /// Half-width of the design in `A` and `B` once the wide design has
    /// converged, degrees. Default 1. A quadratic through a design of
    /// half-width `h` puts the minimum off by about `h^2 f''' / (6 f'')`;
    /// where the chi-square is far from quadratic (the exact model at large
    /// `r`) the 3-degree design left noise-free casts 0.1-0.2 degree off,
    /// several of their sigmas. The narrow design is refined for at most
    /// three more steps, and the wide one's minimum is kept where the narrow
    /// one finds no curvature.
    pub refine_step_deg: f64,
    /// Cells of the fit's ocean per cell of the inversion's (`dz_m`, or the
    /// downlooker's cell size). Default 2. The inversion's ocean is constant
    /// within a cell, so a bin off the cell's centre carries the shear
    /// across that offset as misfit, which the correction then partly
    /// explains: on noise-free simulated casts with 16-m cells, half-cells
    /// cut the misfit at the true correction by three and the correction's
    /// bias with it. The profiles are not affected: this is the fit's own
    /// system.
    pub cells_per_cell: usize,
    /// Consecutive ensembles per block of the sandwich covariance. Default
    /// 100 (about two minutes of pings): the bins of nearby pings see the
    /// same water and package motion, so their errors are not independent.
    pub block_ensembles: usize,
}

impl Default for ConsistencyConfig {
    fn default() -> Self {
        ConsistencyConfig {
            step_deg: 3.0,
            up_step_deg: 1.0,
            max_move_deg: 15.0,
            max_iterations: 6,
            refine_step_deg: 1.0,
            cells_per_cell: 2,
            block_ensembles: 100,
        }
    }
}

/// The correction a cast supports by itself ([`fit_consistency`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ConsistencyFit {
    /// The exact 2-D correction at the minimum.
    pub planar: Planar,
    /// Its first harmonic `A`, degrees.
    pub a_deg: f64,
    /// Its first harmonic `B`, degrees.
    pub b_deg: f64,
    /// Covariance of `(A, B)`, degrees squared (aa, ab, bb), the
    /// uplooker's rotation marginalised.
    pub cov_deg2: [f64; 3],
    /// The uplooker's rotation beyond the one its velocities carry,
    /// degrees (`None` without an uplooker).
    pub up_rotation_deg: Option<f64>,
    /// The inversion's chi-square per degree of freedom at the minimum.
    pub chi2_per_dof: f64,
    /// Newton steps taken.
    pub iterations: usize,
    /// Whether the last step was below a third of the design's width.
    pub converged: bool,
}

impl ConsistencyFit {
    /// 1-sigma of `A` and `B`, degrees.
    pub fn sigma_deg(&self) -> (f64, f64) {
        (self.cov_deg2[0].sqrt(), self.cov_deg2[2].sqrt())
    }
}

/// Why [`fit_consistency`] gave no fit.
#[derive(Debug, thiserror::Error)]
pub enum ConsistencyError {
    /// The inversion failed at a design point.
    #[error("inversion: {0}")]
    Inversion(#[from] InversionError),
    /// The chi-square has no minimum the design can see: no curvature (the
    /// package held one heading), or a saddle.
    #[error("the inversion's misfit has no curvature in the heading correction")]
    NoCurvature,
}

/// The largest `r` the search moves to (the 2-D model needs `r < 1`).
const MAX_R: f64 = 0.95;

/// The heading correction under which the pings of processed cast `r`
/// agree best (module docs), with its covariance. `r` is a result of the
/// uncorrected processing, or of any: the correction found is the one to
/// apply on top of its measured headings, declination included as `r`
/// had it.
pub fn fit_consistency(
    r: &CastResult,
    inv_cfg: &InversionConfig,
    cfg: &ConsistencyConfig,
) -> Result<ConsistencyFit, ConsistencyError> {
    let fine = InversionConfig {
        dz_m: Some(
            inv_cfg.dz_m.unwrap_or(r.cast.down_setup.cell_m) / cfg.cells_per_cell.max(1) as f64,
        ),
        ..inv_cfg.clone()
    };
    let sys = System::new(&r.cast, &r.profiles.mask, &fine)?;
    let has_up = r.cast.up_setup.is_some() && r.cast.ensembles.iter().any(|e| e.up.is_some());
    let n = if has_up { 3 } else { 2 };
    // The heading changes under parameters `p`.
    let deltas_at = |p: [f64; 3]| {
        let planar = planar_of(p[0], p[1]);
        let mut deltas = HeadingChanges {
            correction: &planar,
            declination_deg: r.summary.declination_deg,
        }
        .of(&r.cast);
        if has_up {
            for d in &mut deltas.up_deg {
                *d += p[2];
            }
        }
        deltas
    };
    // The inversion under parameters `p`: its chi-square per degree of
    // freedom and every bin row's residual (u, v), m/s; or the chi-square
    // alone.
    let eval = |p: [f64; 3]| -> Result<(f64, Vec<(f64, f64)>), ConsistencyError> {
        Ok(misfit(&r.cast, &sys, &deltas_at(p))?)
    };
    let chi2 = |p: [f64; 3]| -> Result<f64, ConsistencyError> {
        Ok(misfit_chi2(&r.cast, &sys, &deltas_at(p))?)
    };
    let wide = [
        cfg.step_deg.to_radians(),
        cfg.step_deg.to_radians(),
        cfg.up_step_deg,
    ];
    let narrow = [
        cfg.refine_step_deg.to_radians(),
        cfg.refine_step_deg.to_radians(),
        cfg.up_step_deg * cfg.refine_step_deg / cfg.step_deg,
    ];
    let dof = degrees_of_freedom(&sys, r);
    let start = newton(
        &chi2,
        [0.0; 3],
        wide,
        n,
        cfg.max_iterations,
        cfg.max_move_deg,
    )?
    .ok_or(ConsistencyError::NoCurvature)?;
    // The narrow design from the wide one's minimum; the wide one's where
    // the narrow one sees no curvature.
    let refined = if start.converged && narrow[0] < wide[0] {
        newton(&chi2, start.center, narrow, n, 3, cfg.max_move_deg)?
    } else {
        None
    };
    let h = if refined.is_some() { narrow } else { wide };
    let iterations = start.iterations + refined.map_or(0, |m| m.iterations);
    let Minimum {
        center,
        c0,
        hess,
        converged,
        ..
    } = refined.unwrap_or(start);
    // At the last design (centred one step before `center`): the
    // chi-square scaled to one per degree of freedom there.
    let scale = dof / c0.max(f64::MIN_POSITIVE);
    let Some(inv) = inverse(&hess, n) else {
        return Err(ConsistencyError::NoCurvature);
    };
    // cov = 2 (scale H)^-1 in (x, y); (x, y) in radians.
    let curvature = [
        2.0 * inv[0][0] / scale,
        2.0 * inv[0][1] / scale,
        2.0 * inv[1][1] / scale,
    ];
    let (chi2_per_dof, r0) = eval(center)?;
    let blocks = block_sandwich(&eval, &r0, center, h, n, &sys, cfg.block_ensembles)?;
    // The larger of the two in every direction.
    let cxy = match blocks {
        Some(b) => larger_in_every_direction(curvature, b).unwrap_or(curvature),
        None => curvature,
    };
    if !(cxy[0] > 0.0 && cxy[2] > 0.0) {
        return Err(ConsistencyError::NoCurvature);
    }
    let planar = planar_of(center[0], center[1]);
    let fh = |x: f64, y: f64| {
        let p = planar_of(x, y);
        first_harmonic(|hd| p.correction_deg(hd), 720).sinusoid
    };
    let Sinusoid { a_deg, b_deg } = fh(center[0], center[1]);
    // The first harmonic's Jacobian in (x, y), by central differences.
    let e = 1e-4;
    let d = |dx: f64, dy: f64| {
        let p = fh(center[0] + dx, center[1] + dy);
        let m = fh(center[0] - dx, center[1] - dy);
        (
            (p.a_deg - m.a_deg) / (2.0 * e),
            (p.b_deg - m.b_deg) / (2.0 * e),
        )
    };
    let (jax, jbx) = d(e, 0.0);
    let (jay, jby) = d(0.0, e);
    let cov_deg2 = [
        jax * jax * cxy[0] + 2.0 * jax * jay * cxy[1] + jay * jay * cxy[2],
        jax * jbx * cxy[0] + (jax * jby + jay * jbx) * cxy[1] + jay * jby * cxy[2],
        jbx * jbx * cxy[0] + 2.0 * jbx * jby * cxy[1] + jby * jby * cxy[2],
    ];
    Ok(ConsistencyFit {
        planar,
        a_deg,
        b_deg,
        cov_deg2,
        up_rotation_deg: has_up.then_some(center[2]),
        chi2_per_dof,
        iterations,
        converged,
    })
}

/// The smallest covariance (xx, xy, yy) at least as large as both `c1` and
/// `c2` in every direction, in the eigenbasis of `c2` relative to `c1`:
/// with `c1 = L L^T` and `L^-1 c2 L^-T = V diag(l) V^T`, it is `L V
/// diag(max(l, 1)) V^T L^T`. (Taking the larger variance per parameter
/// with one of the two correlations can be smaller than both along a
/// diagonal: a vane's sandwich correlated 0.98 made a 5.8-degree sigma
/// per parameter a 0.2-degree one along `A + B`.) `None` unless `c1` is
/// positive definite.
fn larger_in_every_direction(c1: [f64; 3], c2: [f64; 3]) -> Option<[f64; 3]> {
    // Cholesky of c1: [[l11, 0], [l21, l22]].
    let det = c1[0] * c1[2] - c1[1] * c1[1];
    if c1[0].is_nan() || c1[0] <= 0.0 || det.is_nan() || det <= 0.0 {
        return None;
    }
    let l11 = c1[0].sqrt();
    let l21 = c1[1] / l11;
    let l22 = (det / c1[0]).sqrt();
    // M = L^-1 c2 L^-T, symmetric 2 x 2.
    let (i11, i21, i22) = (1.0 / l11, -l21 / (l11 * l22), 1.0 / l22);
    let m11 = i11 * i11 * c2[0];
    let m12 = i11 * (i21 * c2[0] + i22 * c2[1]);
    let m22 = i21 * i21 * c2[0] + 2.0 * i21 * i22 * c2[1] + i22 * i22 * c2[2];
    // Its eigenvalues and the angle of its first eigenvector.
    let (mean, half) = (
        0.5 * (m11 + m22),
        (0.25 * (m11 - m22).powi(2) + m12 * m12).sqrt(),
    );
    let (e1, e2) = ((mean + half).max(1.0), (mean - half).max(1.0));
    let t = 0.5 * (2.0 * m12).atan2(m11 - m22);
    let (c, s) = (t.cos(), t.sin());
    // N = V diag(e) V^T, then L N L^T.
    let n11 = e1 * c * c + e2 * s * s;
    let n12 = (e1 - e2) * c * s;
    let n22 = e1 * s * s + e2 * c * c;
    let out = [
        l11 * l11 * n11,
        l11 * (l21 * n11 + l22 * n12),
        l21 * l21 * n11 + 2.0 * l21 * l22 * n12 + l22 * l22 * n22,
    ];
    out.iter().all(|v| v.is_finite()).then_some(out)
}

/// Where [`newton`] stopped: the minimum, and the last design's chi-square
/// at its centre and Hessian.
#[derive(Clone, Copy)]
struct Minimum {
    center: [f64; 3],
    c0: f64,
    hess: [[f64; 3]; 3],
    iterations: usize,
    converged: bool,
}

/// Newton's method on quadratics through central composite designs of
/// half-widths `h` from `center`: at most `max_iterations` steps, each of
/// at most `max_move_deg` in `(A, B)`, until a step is below a third of the
/// design in every parameter. `None` where a design is not positive
/// definite (no curvature, or a saddle).
fn newton(
    chi2: &impl Fn([f64; 3]) -> Result<f64, ConsistencyError>,
    mut center: [f64; 3],
    h: [f64; 3],
    n: usize,
    max_iterations: usize,
    max_move_deg: f64,
) -> Result<Option<Minimum>, ConsistencyError> {
    let mut iterations = 0;
    loop {
        iterations += 1;
        let (c0, grad, hess) = quadratic(chi2, center, h, n)?;
        let Some(step) = newton_step(&grad, &hess, n) else {
            return Ok(None);
        };
        let mv = step[0].hypot(step[1]).to_degrees();
        let f = (max_move_deg / mv).min(1.0);
        let converged = step.iter().zip(&h).take(n).all(|(s, h)| s.abs() < h / 3.0);
        for k in 0..n {
            center[k] += f * step[k];
        }
        let rr = center[0].hypot(center[1]);
        if rr > MAX_R {
            center[0] *= MAX_R / rr;
            center[1] *= MAX_R / rr;
        }
        if converged || iterations >= max_iterations {
            return Ok(Some(Minimum {
                center,
                c0,
                hess,
                iterations,
                converged,
            }));
        }
    }
}

/// The sandwich covariance (xx, xy, yy) of the minimum at `c` (whose bin
/// residuals are `r0`), with the
/// bin rows' scores summed over blocks of `block` consecutive used
/// ensembles: `H^-1 V H^-1`, `H = sum_j w_j D_j^T D_j` (Gauss-Newton, `D_j`
/// the derivative of row `j`'s residual by central differences of
/// half-width `h`), `V = B / (B - 1) sum_b s_b s_b^T`, `s_b = sum_{j in b}
/// w_j D_j^T r_j`. With independent rows it is the curvature estimate;
/// errors shared by nearby pings widen it. `None` for fewer than 5 blocks.
fn block_sandwich(
    eval: &impl Fn([f64; 3]) -> Result<(f64, Vec<(f64, f64)>), ConsistencyError>,
    r0: &[(f64, f64)],
    c: [f64; 3],
    h: [f64; 3],
    n: usize,
    sys: &System,
    block: usize,
) -> Result<Option<[f64; 3]>, ConsistencyError> {
    let n_blocks = sys.used.len().div_ceil(block.max(1));
    if n_blocks < 5 {
        return Ok(None);
    }
    let mut d: Vec<Vec<(f64, f64)>> = Vec::with_capacity(n);
    for k in 0..n {
        let (mut p, mut m) = (c, c);
        p[k] += h[k];
        m[k] -= h[k];
        let (_, rp) = eval(p)?;
        let (_, rm) = eval(m)?;
        d.push(
            rp.iter()
                .zip(&rm)
                .map(|(a, b)| ((a.0 - b.0) / (2.0 * h[k]), (a.1 - b.1) / (2.0 * h[k])))
                .collect(),
        );
    }
    let mut hh = [[0.0; 3]; 3];
    let mut scores = vec![[0.0; 3]; n_blocks];
    for (j, row) in sys.rows.iter().enumerate() {
        let w = row.w2;
        let b = row.ens / block.max(1);
        for k in 0..n {
            let dk = d[k][j];
            scores[b][k] += w * (dk.0 * r0[j].0 + dk.1 * r0[j].1);
            for l in 0..n {
                let dl = d[l][j];
                hh[k][l] += w * (dk.0 * dl.0 + dk.1 * dl.1);
            }
        }
    }
    let Some(inv) = inverse(&hh, n) else {
        return Ok(None);
    };
    let nb = n_blocks as f64;
    let mut v = [[0.0; 3]; 3];
    for s in &scores {
        for k in 0..n {
            for l in 0..n {
                v[k][l] += s[k] * s[l] * nb / (nb - 1.0);
            }
        }
    }
    // cov = inv v inv, the (x, y) block.
    let cov = |a: usize, b: usize| {
        let mut t = 0.0;
        for k in 0..n {
            for l in 0..n {
                t += inv[a][k] * v[k][l] * inv[l][b];
            }
        }
        t
    };
    Ok(Some([cov(0, 0), cov(0, 1), cov(1, 1)]))
}

/// The 2-D model of `(x, y) = (r cos alpha, r sin alpha)`.
fn planar_of(x: f64, y: f64) -> Planar {
    let r = x.hypot(y).min(MAX_R);
    let alpha = y.atan2(x).to_degrees().rem_euclid(360.0);
    // r < 1 and a finite angle: never an error.
    Planar::new(r, alpha).unwrap_or_else(|_| Planar::new(0.0, 0.0).expect("r = 0"))
}

/// The inversion's degrees of freedom (as its chi-square per degree of
/// freedom counts them).
fn degrees_of_freedom(sys: &System, r: &CastResult) -> f64 {
    let d = &r.profiles.inversion.diagnostics;
    let n_rows = 2 * (sys.rows.len() + d.n_bottom_track_rows + sys.refs.len() + sys.smooth.len())
        + if d.barotropic_residual_m.is_some() {
            2
        } else {
            0
        };
    let n_unknowns = 2 * (sys.m + sys.used.len());
    n_rows.saturating_sub(n_unknowns).max(1) as f64
}

type Quadratic = (f64, [f64; 3], [[f64; 3]; 3]);

/// Value, gradient and Hessian at `c` of the quadratic through the central
/// composite design of half-widths `h` in the first `n` parameters: the
/// centre, `c +- h_i e_i`, and `c + h_i e_i + h_j e_j` (exactly determined).
fn quadratic(
    f: &impl Fn([f64; 3]) -> Result<f64, ConsistencyError>,
    c: [f64; 3],
    h: [f64; 3],
    n: usize,
) -> Result<Quadratic, ConsistencyError> {
    let at = |d: &[(usize, f64)]| {
        let mut p = c;
        for &(i, s) in d {
            p[i] += s * h[i];
        }
        f(p)
    };
    let f0 = at(&[])?;
    let mut g = [0.0; 3];
    let mut hh = [[0.0; 3]; 3];
    for i in 0..n {
        let (fp, fm) = (at(&[(i, 1.0)])?, at(&[(i, -1.0)])?);
        g[i] = (fp - fm) / (2.0 * h[i]);
        hh[i][i] = (fp - 2.0 * f0 + fm) / (h[i] * h[i]);
    }
    for i in 0..n {
        for j in i + 1..n {
            let fij = at(&[(i, 1.0), (j, 1.0)])?;
            let v = (fij
                - f0
                - h[i] * g[i]
                - h[j] * g[j]
                - 0.5 * h[i] * h[i] * hh[i][i]
                - 0.5 * h[j] * h[j] * hh[j][j])
                / (h[i] * h[j]);
            hh[i][j] = v;
            hh[j][i] = v;
        }
    }
    Ok((f0, g, hh))
}

/// `-H^-1 g` in the first `n` parameters, `None` unless `H` is positive
/// definite there.
fn newton_step(g: &[f64; 3], h: &[[f64; 3]; 3], n: usize) -> Option<[f64; 3]> {
    let inv = inverse(h, n)?;
    let mut s = [0.0; 3];
    for i in 0..n {
        s[i] = -(0..n).map(|j| inv[i][j] * g[j]).sum::<f64>();
    }
    Some(s)
}

/// The inverse of the leading `n x n` block of `h` (`n` of 2 or 3), `None`
/// unless that block is positive definite.
fn inverse(h: &[[f64; 3]; 3], n: usize) -> Option<[[f64; 3]; 3]> {
    let mut out = [[0.0; 3]; 3];
    if n == 2 {
        let det = h[0][0] * h[1][1] - h[0][1] * h[1][0];
        if !(h[0][0] > 0.0 && det > 0.0) {
            return None;
        }
        out[0][0] = h[1][1] / det;
        out[1][1] = h[0][0] / det;
        out[0][1] = -h[0][1] / det;
        out[1][0] = -h[1][0] / det;
        return Some(out);
    }
    // Positive definite: the leading minors are positive.
    let m2 = h[0][0] * h[1][1] - h[0][1] * h[1][0];
    let cof = |i: usize, j: usize| {
        let r: Vec<usize> = (0..3).filter(|&k| k != i).collect();
        let c: Vec<usize> = (0..3).filter(|&k| k != j).collect();
        let m = h[r[0]][c[0]] * h[r[1]][c[1]] - h[r[0]][c[1]] * h[r[1]][c[0]];
        if (i + j).is_multiple_of(2) { m } else { -m }
    };
    let det = (0..3).map(|j| h[0][j] * cof(0, j)).sum::<f64>();
    if !(h[0][0] > 0.0 && m2 > 0.0 && det > 0.0) {
        return None;
    }
    for (i, row) in out.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = cof(j, i) / det;
        }
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    // The larger of two covariances in every direction, checked on paper
    // and against its definition: of diag(9, 9) and a sandwich of sigma 2
    // correlated 0.99 (variance 7.96 along (1, 1) / sqrt 2, 0.04 across),
    // it is diag(9, 9) itself; the larger variance per parameter with the
    // sandwich's correlation would have been 0.09 across. For three other
    // pairs, u^T C u is at least both u^T c1 u and u^T c2 u in every
    // direction u, and at most their sum.
    #[test]
    fn the_larger_covariance_is_larger_in_every_direction() {
        let c2 = [4.0, 0.99 * 4.0, 4.0];
        let c = larger_in_every_direction([9.0, 0.0, 9.0], c2).expect("positive definite");
        assert!(
            (c[0] - 9.0).abs() < 1e-9 && c[1].abs() < 1e-9 && (c[2] - 9.0).abs() < 1e-9,
            "{c:?}"
        );
        let q = |m: [f64; 3], u: (f64, f64)| {
            m[0] * u.0 * u.0 + 2.0 * m[1] * u.0 * u.1 + m[2] * u.1 * u.1
        };
        let pairs = [
            ([1.0, 0.3, 2.0], [3.0, -1.0, 0.5]),
            ([0.2, 0.0, 5.0], [4.0, 3.9, 4.0]),
            ([2.0, 1.9, 2.0], [1.0, -0.5, 1.0]),
        ];
        for (c1, c2) in pairs {
            let c = larger_in_every_direction(c1, c2).expect("positive definite");
            for k in 0..360 {
                let t = f64::from(k).to_radians();
                let u = (t.cos(), t.sin());
                let (a, b, m) = (q(c1, u), q(c2, u), q(c, u));
                assert!(
                    m >= a.max(b) * (1.0 - 1e-9),
                    "{c1:?} {c2:?} at {k}: {m} < {a}, {b}"
                );
            }
            // Not larger than the sum of the two.
            let sum = [c1[0] + c2[0], c1[1] + c2[1], c1[2] + c2[2]];
            for k in 0..360 {
                let t = f64::from(k).to_radians();
                let u = (t.cos(), t.sin());
                assert!(q(c, u) <= q(sum, u) * (1.0 + 1e-9));
            }
        }
    }

    // The exact quadratic is recovered by the design: f = 1 + g.p + p'Hp/2.
    #[test]
    fn the_design_recovers_a_quadratic_and_its_minimum() {
        let hh = [[4.0, 1.0, 0.5], [1.0, 3.0, -0.2], [0.5, -0.2, 2.0]];
        let g0 = [0.3, -0.7, 0.2];
        let f = |p: [f64; 3]| -> Result<f64, ConsistencyError> {
            let mut v = 1.0;
            for i in 0..3 {
                v += g0[i] * p[i];
                for j in 0..3 {
                    v += 0.5 * p[i] * hh[i][j] * p[j];
                }
            }
            Ok(v)
        };
        let (f0, g, h) = quadratic(&f, [0.0; 3], [0.1, 0.2, 0.05], 3).expect("finite");
        assert!((f0 - 1.0).abs() < 1e-12);
        for i in 0..3 {
            assert!((g[i] - g0[i]).abs() < 1e-9, "{g:?}");
            for j in 0..3 {
                assert!((h[i][j] - hh[i][j]).abs() < 1e-8, "{h:?}");
            }
        }
        // One Newton step lands on the minimum: H s = -g.
        let s = newton_step(&g, &h, 3).expect("positive definite");
        for i in 0..3 {
            let r: f64 = (0..3).map(|j| hh[i][j] * s[j]).sum::<f64>() + g0[i];
            assert!(r.abs() < 1e-9);
        }
        assert!(newton_step(&g, &[[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]], 3).is_none());
    }
}
