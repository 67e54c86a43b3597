//! The shear method (Fischer & Visbeck 1993; the UH method).
//!
//! For every ensemble and head, the vertical shear between neighbouring kept
//! bins, `(u_j+1 - u_j) / (z_j+1 - z_j)`, is assigned to the cell of its
//! mid-depth, weighted by the inverse of the sum of the two bins' variances
//! (the inversion's row weights); the cell means are integrated down from
//! the top cell, which is exact for a shear constant within each cell. A
//! cell with fewer shears than `gap_min_fraction` of the median count is
//! empty. An interior run of empty cells (a gap: previous-ping
//! interference) is bridged by the bin pairs of single ensembles that
//! straddle it: their velocity difference, less the integrated shear
//! between each bin and the gap, is the velocity step across the gap,
//! spread evenly over it (zero shear instead would offset the whole profile
//! below the gap; `docs/validation.md`, "Lab notes"). The relative profile `U_rel` is then referenced per component:
//!
//! - with navigation, the barotropic constraint: the package velocity of
//!   ensemble `i` is `U_rel(z_j) + c - u_j` averaged over its bins (or `-u_bt`
//!   for an ensemble with bottom track and no bins), and
//!   `sum_i p_i dt_i = X_ship` gives the constant `c`;
//! - with navigation and bottom track, also the bottom track: its constant
//!   (below) sees the integration error near the bottom, where the
//!   navigation's sees its time-weighted mean. The error accumulates down
//!   from the top like a random walk (the cells' variances below), so their
//!   difference says how far the walk has gone, and each cell gets the
//!   walk's conditional mean given it ([`brownian_bridge`]; the navigation
//!   constant's own error, `barotropic_sigma_m` over the cast's duration,
//!   and the bottom track's scatter are weighed in; what it gains is in
//!   `docs/validation.md`, "Lab notes");
//! - without navigation, bottom track: `c` is the mean over bottom-tracking
//!   ensembles of `-u_bt - mean_j(U_rel(z_j) - u_j)`;
//! - with neither, `c` makes the depth mean zero (a relative profile).
//!
//! The error of a cell is the accumulated standard error of the integrated
//! cell-mean shears (a random walk), plus that of the referencing constant
//! (not reduced for the bottom track's second reference: an upper bound).

use crate::cast::{Cast, Deltas, ShipDisplacement};
use crate::invert::{Acc, Data, InversionError, Profile, Referencing, System, gap_runs, min_count};

/// A cell's mean shear and its variance: du/dz, dv/dz (1/s), and their
/// variances.
type CellShear = (f64, f64, f64, f64);

/// A value per cell (or ensemble) for u and v.
type PerCell = (f64, f64);

/// The shears of the bin pairs accumulated per cell, and the cells with
/// too few of them (the gaps, and the ends of the profile).
struct Cells {
    acc: Vec<Acc>,
    min_n: usize,
    gaps: Vec<std::ops::Range<usize>>,
}

impl Cells {
    /// Whether cell `k` has enough shears and lies in no gap.
    fn enough(&self, k: usize) -> bool {
        self.acc[k].n >= self.min_n && !self.gaps.iter().any(|g| g.contains(&k))
    }
}

/// What the referencing reads: the system and its data, per ensemble the
/// mean of `U_rel(z_j) - u_j` over its bins, the cells' accumulated
/// variances, and the bottom-track constants (per ensemble, and their mean
/// with its variance).
struct Refs<'a> {
    sys: &'a System,
    data: &'a Data,
    mean: &'a [Option<(f64, f64)>],
    var: &'a [(f64, f64)],
    bt_refs: &'a [(usize, f64, f64)],
    bt_c: Option<((f64, f64), (f64, f64))>,
}

/// The shear-method profile on the inversion's cells.
pub(crate) fn shear_profile(
    cast: &Cast,
    sys: &System,
    deltas: &Deltas,
) -> Result<(Profile, Referencing), InversionError> {
    let data = Data::new(cast, sys, deltas);
    let m = sys.m;
    let cells = accumulate(cast, sys, &data);
    // Cells with too few shears at the ends of the profile are empty too.
    let enough = |k: usize| cells.enough(k);
    if !(0..m).any(enough) {
        return Err(InversionError::NoData);
    }
    let s = cell_shears(cast, sys, &data, &cells);
    let (urel, var) = integrate(&s, sys.dz_m);
    let mean = ensemble_means(sys, &data, &urel);
    let (bt_refs, bt_c) = bottom_track_constants(sys, &data, &mean);
    let refs = Refs {
        sys,
        data: &data,
        mean: &mean,
        var: &var,
        bt_refs: &bt_refs,
        bt_c,
    };
    let mut reference = Referencing::Relative;
    let mut c = None;
    // The velocity added to each cell on top of the constant: the
    // bottom-track bridge (see `navigation_constant`).
    let mut bridge = vec![(0.0, 0.0); m];
    if let Some((nav, used_bt, bt_bridge)) = cast
        .ship_displacement
        .and_then(|sd| navigation_constant(&refs, sd))
    {
        c = Some(nav);
        reference = Referencing::Navigation {
            bottom_track: used_bt,
        };
        if let Some(b) = bt_bridge {
            bridge = b;
        }
    }
    let acc = &cells.acc;
    if c.is_none()
        && let Some((bt, _)) = bt_c
    {
        c = Some(bt);
        reference = Referencing::BottomTrack;
    }
    let (cu, cv) = c.unwrap_or_else(|| {
        let mu = urel.iter().map(|x| x.0).sum::<f64>() / m as f64;
        let mv = urel.iter().map(|x| x.1).sum::<f64>() / m as f64;
        (-mu, -mv)
    });
    // The constant's error: the profile's mean error, which the referencing
    // does not remove.
    let mean_var = |f: fn(&(f64, f64)) -> f64| var.iter().map(f).sum::<f64>() / m as f64;
    let (cvu, cvv) = (mean_var(|x| x.0), mean_var(|x| x.1));
    let mut p = Profile::default();
    for k in 0..m {
        if !enough(k) && (k == 0 || k + 1 == m) {
            continue;
        }
        p.depth_m.push(sys.cell_depth_m(k));
        p.u_m_s.push(urel[k].0 + cu + bridge[k].0);
        p.v_m_s.push(urel[k].1 + cv + bridge[k].1);
        p.u_err_m_s.push((var[k].0 + cvu).sqrt());
        p.v_err_m_s.push((var[k].1 + cvv).sqrt());
        p.n_samples.push(acc[k].n);
    }
    if p.u_m_s.iter().chain(&p.v_m_s).any(|x| !x.is_finite()) {
        return Err(InversionError::NotFinite {
            what: "shear profile",
        });
    }
    Ok((p, reference))
}

/// The vertical shear of every pair of neighbouring kept bins, accumulated
/// in the cell of its mid-depth (see the module documentation).
fn accumulate(cast: &Cast, sys: &System, data: &Data) -> Cells {
    let m = sys.m;
    let mut acc = vec![Acc::default(); m];
    // Rows are grouped by ensemble and head, in bin order.
    for (a, w) in sys.rows.windows(2).enumerate() {
        let (r1, r2) = (w[0], w[1]);
        if r1.ens != r2.ens || r1.looking != r2.looking || r2.bin != r1.bin + 1 {
            continue;
        }
        let i = sys.used[r1.ens];
        let Some(h) = cast.ensembles[i].head(r1.looking) else {
            continue;
        };
        let (z1, z2) = (h.bins[r1.bin].depth_m, h.bins[r2.bin].depth_m);
        let dzb = z2 - z1;
        if dzb.abs() < 1e-6 {
            continue;
        }
        let su = (data.u[a + 1] - data.u[a]) / dzb;
        let sv = (data.v[a + 1] - data.v[a]) / dzb;
        let zm = 0.5 * (z1 + z2);
        let k = ((zm / sys.dz_m).floor() as i64 - sys.k0).clamp(0, m as i64 - 1) as usize;
        // The difference of two bins has the sum of their variances.
        acc[k].add(1.0 / (1.0 / r1.w2 + 1.0 / r2.w2), su, sv);
    }
    let counts: Vec<usize> = acc.iter().map(|a| a.n).collect();
    let min_n = min_count(&counts, sys.gap_min_fraction);
    let gaps = gap_runs(&counts, min_n);
    Cells { acc, min_n, gaps }
}

/// The cells' mean shears and variances: measured where a cell has enough
/// shears, bridged across the gaps straddled by bin pairs, zero elsewhere.
fn cell_shears(cast: &Cast, sys: &System, data: &Data, cells: &Cells) -> Vec<CellShear> {
    let m = sys.m;
    let (acc, gaps) = (&cells.acc, &cells.gaps);
    let enough = |k: usize| cells.enough(k);
    // Cell means and their variances; zero shear in the empty cells.
    let mut s = vec![(0.0, 0.0, 0.0, 0.0); m];
    for k in (0..m).filter(|&k| enough(k)) {
        let ((mu, mv), (eu, ev)) = acc[k].mean();
        let (vu, vv) = if acc[k].n >= 2 {
            (eu * eu, ev * ev)
        } else {
            (mu * mu + mv * mv, mu * mu + mv * mv)
        };
        s[k] = (mu, mv, vu, vv);
    }
    // Bridge each gap with one shear (the inversion's straight line): the
    // velocity difference of two consecutive kept bins of an ensemble whose
    // span overlaps the gap, less the integrated shear of the cells of the
    // span outside it, is that shear times the overlap. Without such pairs
    // the gap is left empty: the velocity is carried across unchanged.
    let steps = gap_shears(cast, sys, data, cells, &s);
    let mut bridged = vec![false; m];
    for (g, step) in gaps.iter().zip(steps) {
        if let Some(step) = step {
            for k in g.clone() {
                s[k] = step;
                bridged[k] = true;
            }
        }
    }
    // Other empty cells (the ends of the profile, gaps without straddling
    // pairs): zero shear, with the larger variance of the cells on either
    // side.
    for k in 0..m {
        if enough(k) || bridged[k] {
            continue;
        }
        let var_at = |c: Option<usize>| c.map_or((0.0, 0.0), |c: usize| (s[c].2, s[c].3));
        let below = (0..k).rev().find(|&c| enough(c));
        let above = (k + 1..m).find(|&c| enough(c));
        let (vb, va) = (var_at(below), var_at(above));
        s[k] = (0.0, 0.0, vb.0.max(va.0), vb.1.max(va.1));
    }
    s
}

/// The shear of each gap from the bin pairs that straddle it (`None` with
/// fewer than two such pairs), given the cells' shears `s` outside it.
fn gap_shears(
    cast: &Cast,
    sys: &System,
    data: &Data,
    cells: &Cells,
    s: &[CellShear],
) -> Vec<Option<CellShear>> {
    let m = sys.m;
    let gaps = &cells.gaps;
    let enough = |k: usize| cells.enough(k);
    let dz = sys.dz_m;
    let top_of = |k: usize| (sys.k0 + k as i64) as f64 * dz;
    let cell_at = |z: f64| ((z / dz).floor() as i64 - sys.k0).clamp(0, m as i64 - 1) as usize;
    // The cell shears integrated from depth z1 to z2 (z1 < z2).
    let integral = |z1: f64, z2: f64| -> (f64, f64) {
        (cell_at(z1)..=cell_at(z2)).fold((0.0, 0.0), |(iu, iv), k| {
            let len = (z2.min(top_of(k) + dz) - z1.max(top_of(k))).max(0.0);
            (iu + len * s[k].0, iv + len * s[k].1)
        })
    };
    gaps.iter()
        .map(|g| {
            let (gtop, gbot) = (top_of(g.start), top_of(g.end));
            let mut step = Acc::default();
            for (a, w) in sys.rows.windows(2).enumerate() {
                let (r1, r2) = (w[0], w[1]);
                if r1.ens != r2.ens || r1.looking != r2.looking {
                    continue;
                }
                let i = sys.used[r1.ens];
                let Some(h) = cast.ensembles[i].head(r1.looking) else {
                    continue;
                };
                // Shallow and deep bin of the pair.
                let (mut p1, mut p2) =
                    ((h.bins[r1.bin].depth_m, a), (h.bins[r2.bin].depth_m, a + 1));
                if p1.0 > p2.0 {
                    std::mem::swap(&mut p1, &mut p2);
                }
                // The part of the pair's span inside the gap, and the shear
                // integrated over the rest of it.
                let overlap = p2.0.min(gbot) - p1.0.max(gtop);
                let (k1, k2) = (cell_at(p1.0), cell_at(p2.0));
                if overlap <= 0.0 || (k1..=k2).any(|k| !g.contains(&k) && !enough(k)) {
                    continue;
                }
                let (au, av) = if p1.0 < gtop {
                    integral(p1.0, gtop)
                } else {
                    (0.0, 0.0)
                };
                let (bu, bv) = if p2.0 > gbot {
                    integral(gbot, p2.0)
                } else {
                    (0.0, 0.0)
                };
                let du = data.u[p2.1] - data.u[p1.1] - au - bu;
                let dv = data.v[p2.1] - data.v[p1.1] - av - bv;
                // Least squares for the gap's shear: each pair weighted by its
                // overlap squared over the variance of its difference.
                let w = overlap * overlap / (1.0 / r1.w2 + 1.0 / r2.w2);
                step.add(w, du / overlap, dv / overlap);
            }
            (step.n >= 2).then(|| {
                let ((mu, mv), (eu, ev)) = step.mean();
                (mu, mv, eu * eu, ev * ev)
            })
        })
        .collect()
}

/// Integrate the cells' shears from the top: `U_rel` at the centre of each
/// cell and its accumulated variance.
fn integrate(s: &[CellShear], dz: f64) -> (Vec<PerCell>, Vec<PerCell>) {
    let m = s.len();
    // U at the centre of cell k.
    let mut urel = vec![(0.0, 0.0); m];
    let mut var = vec![(0.0, 0.0); m];
    let (mut tu, mut tv, mut wu, mut wv) = (0.0, 0.0, 0.0, 0.0);
    for k in 0..m {
        let (su, sv, vu, vv) = s[k];
        urel[k] = (tu + 0.5 * dz * su, tv + 0.5 * dz * sv);
        var[k] = (wu + 0.25 * dz * dz * vu, wv + 0.25 * dz * dz * vv);
        tu += dz * su;
        tv += dz * sv;
        wu += dz * dz * vu;
        wv += dz * dz * vv;
    }

    (urel, var)
}

/// Per ensemble: the mean of `U_rel(z_j) - u_j` over its bins (`None`
/// without bins).
fn ensemble_means(sys: &System, data: &Data, urel: &[(f64, f64)]) -> Vec<Option<(f64, f64)>> {
    let n = sys.used.len();
    let mut mean = vec![None; n];
    for (a, slot) in mean.iter_mut().enumerate() {
        let rows = sys.row_start[a]..sys.row_start[a + 1];
        if rows.is_empty() {
            continue;
        }
        let nb = rows.len() as f64;
        let (mut mu, mut mv) = (0.0, 0.0);
        for r in rows {
            let (uu, vv) = urel[sys.rows[r].cell];
            mu += uu - data.u[r];
            mv += vv - data.v[r];
        }
        *slot = Some((mu / nb, mv / nb));
    }
    mean
}

/// The bottom-track constants of the bottom-tracking ensembles with bins
/// (ensemble, u, v), and their mean with its variance.
#[allow(clippy::type_complexity)]
fn bottom_track_constants(
    sys: &System,
    data: &Data,
    mean: &[Option<(f64, f64)>],
) -> (Vec<(usize, f64, f64)>, Option<((f64, f64), (f64, f64))>) {
    // Per bottom-tracking ensemble with bins, the constant
    // `-u_bt - mean_j(U_rel(z_j) - u_j)`; their mean and its variance.
    let bt_refs: Vec<(usize, f64, f64)> = mean
        .iter()
        .enumerate()
        .filter_map(|(a, mean_a)| {
            let (mu, mv) = (*mean_a)?;
            sys.bt[a].then(|| (a, -data.bt_u[a] - mu, -data.bt_v[a] - mv))
        })
        .collect();
    let bt_c = (!bt_refs.is_empty()).then(|| {
        let nb = bt_refs.len() as f64;
        let (su, sv) = bt_refs
            .iter()
            .fold((0.0, 0.0), |(p, q), r| (p + r.1 / nb, q + r.2 / nb));
        let spread = |f: fn(&(usize, f64, f64)) -> f64, m: f64| {
            bt_refs.iter().map(|r| (f(r) - m).powi(2)).sum::<f64>() / (nb - 1.0).max(1.0) / nb
        };
        ((su, sv), (spread(|r| r.1, su), spread(|r| r.2, sv)))
    });
    (bt_refs, bt_c)
}

/// The navigation constant (the barotropic constraint) and, with two or
/// more bottom-tracking ensembles, the bottom-track bridge on top of it
/// ([`brownian_bridge`]; whether it was used, and its per-cell velocity).
/// `None` when no ensemble has bins.
#[allow(clippy::type_complexity)]
fn navigation_constant(
    refs: &Refs,
    sd: ShipDisplacement,
) -> Option<((f64, f64), bool, Option<Vec<(f64, f64)>>)> {
    let Refs {
        sys,
        data,
        mean,
        var,
        bt_refs,
        bt_c,
    } = *refs;
    let m = sys.m;
    let (mut xu, mut xv, mut t) = (sd.east_m, sd.north_m, 0.0);
    for (a, mean_a) in mean.iter().enumerate() {
        match *mean_a {
            Some((mu, mv)) => {
                xu -= sys.dt[a] * mu;
                xv -= sys.dt[a] * mv;
                t += sys.dt[a];
            }
            None => {
                xu += sys.dt[a] * data.bt_u[a];
                xv += sys.dt[a] * data.bt_v[a];
            }
        }
    }
    if t <= 0.0 {
        return None;
    }
    let nav = (xu / t, xv / t);
    let mut used_bt = false;
    let mut bridge = None;
    if let (Some((bt, bt_var)), true) = (bt_c, bt_refs.len() >= 2) {
        // Each cell's share of the time-weighted bins (navigation) and
        // of the bottom-tracking ensembles' bins.
        let (mut w_nav, mut w_bt) = (vec![0.0; m], vec![0.0; m]);
        for (a, mean_a) in mean.iter().enumerate() {
            if mean_a.is_none() {
                continue;
            }
            let rows = &sys.rows[sys.row_start[a]..sys.row_start[a + 1]];
            let share = 1.0 / rows.len() as f64;
            for r in rows {
                w_nav[r.cell] += sys.dt[a] / t * share;
            }
        }
        for &(a, _, _) in bt_refs {
            let rows = &sys.rows[sys.row_start[a]..sys.row_start[a + 1]];
            let share = 1.0 / (rows.len() * bt_refs.len()) as f64;
            for r in rows {
                w_bt[r.cell] += share;
            }
        }
        // The navigation constant's own error: the displacement's
        // sigma over the cast's duration.
        let nav_var = if sys.w_g2 > 0.0 {
            1.0 / (sys.w_g2 * t * t)
        } else {
            0.0
        };
        let corr_u = brownian_bridge(
            &var.iter().map(|v| v.0).collect::<Vec<_>>(),
            (&w_nav, nav_var),
            (&w_bt, bt_var.0),
            bt.0 - nav.0,
        );
        let corr_v = brownian_bridge(
            &var.iter().map(|v| v.1).collect::<Vec<_>>(),
            (&w_nav, nav_var),
            (&w_bt, bt_var.1),
            bt.1 - nav.1,
        );
        if let (Some(cu), Some(cv)) = (corr_u, corr_v) {
            bridge = Some(cu.into_iter().zip(cv).collect());
            used_bt = true;
        }
    }
    Some((nav, used_bt, bridge))
}

/// The best linear correction of a navigation-referenced shear-method
/// profile by bottom track, per cell, for one component.
///
/// The integrated cell shears carry an error `e` that accumulates down from
/// the top cell like a random walk: `Cov(e_k, e_l) = V[min(k, l)]`, `V` the
/// accumulated variance of each cell. The navigation constant removes the
/// time-weighted mean error of the bins, `<e>_nav` (cell weights `w_nav`),
/// and has an error of its own of variance `nav_var` (the ship
/// displacement's sigma over the cast's duration: the package is not quite
/// beneath the ship at the start and the end). The bottom-track constant
/// sees `<e>_bt` (weights `w_bt`, the bins of the bottom-tracking
/// ensembles) with variance `bt_var`. Their difference `d` (bottom track
/// less navigation) measures `D = <e>_bt - <e>_nav` plus both constants'
/// errors, and the correction of cell `k` is
/// `d (Cov(e_k - <e>_nav, D) + nav_var) / (Var(D) + nav_var + bt_var)`:
/// the conditional mean of the profile's error. For a walk of equal steps
/// and an exact bottom track it is the Brownian bridge; where the walk is
/// small against the navigation's error (a shallow cast) it moves the whole
/// profile to the bottom track's constant. `None` when the denominator is
/// not positive.
fn brownian_bridge(
    v: &[f64],
    (w_nav, nav_var): (&[f64], f64),
    (w_bt, bt_var): (&[f64], f64),
    d: f64,
) -> Option<Vec<f64>> {
    // C[k] = sum_l w[l] V[min(k, l)], by prefix sums.
    let cov_with = |w: &[f64]| -> Vec<f64> {
        let m = v.len();
        let mut below = vec![0.0; m + 1]; // sum_{l < k} w[l] V[l]
        for k in 0..m {
            below[k + 1] = below[k] + w[k] * v[k];
        }
        let mut above = vec![0.0; m + 1]; // sum_{l >= k} w[l]
        for k in (0..m).rev() {
            above[k] = above[k + 1] + w[k];
        }
        (0..m).map(|k| below[k] + v[k] * above[k]).collect()
    };
    let (c_nav, c_bt) = (cov_with(w_nav), cov_with(w_bt));
    let dot = |w: &[f64], c: &[f64]| w.iter().zip(c).map(|(a, b)| a * b).sum::<f64>();
    let (s_nn, s_bb, s_nb) = (dot(w_nav, &c_nav), dot(w_bt, &c_bt), dot(w_nav, &c_bt));
    let var_d = s_bb - 2.0 * s_nb + s_nn + nav_var + bt_var;
    if !(var_d > 0.0 && var_d.is_finite() && d.is_finite()) {
        return None;
    }
    Some(
        (0..v.len())
            .map(|k| d * (c_bt[k] - c_nav[k] - s_nb + s_nn + nav_var) / var_d)
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::brownian_bridge;

    // A walk of equal steps over `m` cells (V[k] = k + 1), navigation
    // weighting every cell equally, bottom track seeing only the deepest
    // cell, both exact: the conditional mean of a Brownian motion on [0, L]
    // given its mean and its end value, relative to the mean, is
    // d (3 z^2 / (2 L^2) - 1/2) (from Cov(W(z), W(L)) = z,
    // Cov(W(z), mean W) = z - z^2 / (2 L), Var(mean W) = L / 3). The
    // discrete walk of 2000 cells matches it within 1e-3 of d.
    #[test]
    fn the_bridge_of_an_equal_step_walk_is_the_brownian_bridge() {
        let m = 2000;
        let v: Vec<f64> = (0..m).map(|k| (k + 1) as f64).collect();
        let w_nav = vec![1.0 / m as f64; m];
        let mut w_bt = vec![0.0; m];
        w_bt[m - 1] = 1.0;
        let d = 0.1;
        let c = brownian_bridge(&v, (&w_nav, 0.0), (&w_bt, 0.0), d).unwrap();
        for k in [0, m / 4, m / 2, 3 * m / 4, m - 1] {
            let z = (k + 1) as f64 / m as f64;
            let expected = d * (1.5 * z * z - 0.5);
            assert!(
                (c[k] - expected).abs() < 1e-3 * d,
                "{k}: {} vs {expected}",
                c[k]
            );
        }
        // At the bottom the profile takes the bottom track's constant.
        assert!((c[m - 1] - d).abs() < 1e-3 * d);
    }

    // Where the navigation constant's own error dwarfs the walk (a shallow
    // cast), the correction moves the whole profile to the bottom track's
    // constant; with the bottom track's error dwarfing both, it does nothing.
    // The walk's variance (at most 5e-9) is 5e-5 of the larger error's, so
    // both hold to 1e-4 of d.
    #[test]
    fn the_bridge_weighs_the_two_references_by_their_errors() {
        let m = 50;
        let v: Vec<f64> = (0..m).map(|k| 1e-10 * (k + 1) as f64).collect();
        let w_nav = vec![1.0 / m as f64; m];
        let w_bt: Vec<f64> = (0..m).map(|k| if k >= 40 { 0.1 } else { 0.0 }).collect();
        let d = 0.02;
        let shift = brownian_bridge(&v, (&w_nav, 1e-4), (&w_bt, 0.0), d).unwrap();
        assert!(shift.iter().all(|c| (c - d).abs() < 1e-4 * d), "{shift:?}");
        let none = brownian_bridge(&v, (&w_nav, 0.0), (&w_bt, 1e-4), d).unwrap();
        assert!(none.iter().all(|c| c.abs() < 1e-4 * d), "{none:?}");
    }
}
