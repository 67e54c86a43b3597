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
//!   walk's conditional mean given it ([`bridge_coefficients`]; the navigation
//!   constant's own error, `barotropic_sigma_m` over the cast's duration,
//!   and the bottom track's scatter are weighed in; what it gains is in
//!   `docs/validation.md`, "Lab notes");
//! - without navigation, bottom track: `c` is the mean over bottom-tracking
//!   ensembles of `-u_bt - mean_j(U_rel(z_j) - u_j)`;
//! - with neither, `c` makes the depth mean zero (a relative profile).
//!
//! The error of a cell is the standard deviation of the profile's error
//! there for independent bin errors, the profile and its referencing taken
//! as the linear functions of the bins they are ([`stated_variance`]); the
//! bins' noise is their pairs' scatter about the cells' mean shears.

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
    /// Every bin pair's shear, in row order.
    pairs: Vec<Pair>,
}

/// One bin pair's shear `(u[row + 1] - u[row]) / dzb`, averaged in `cell`
/// with weight `w` (the inverse of the sum of its bins' variances).
struct Pair {
    row: usize,
    cell: usize,
    w: f64,
    dzb: f64,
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
    let mut consts = Vec::new();
    // The velocity added to each cell on top of the constant: the
    // bottom-track bridge (see `navigation_constant`).
    let mut bridge = vec![(0.0, 0.0); m];
    if let Some(nc) = cast
        .ship_displacement
        .and_then(|sd| navigation_constant(&refs, sd))
    {
        c = Some(nc.nav);
        reference = Referencing::Navigation {
            bottom_track: nc.bridge.is_some(),
        };
        if let Some(b) = nc.bridge {
            bridge = b;
        }
        consts = nc.constants;
    }
    let acc = &cells.acc;
    if c.is_none()
        && let Some((bt, _)) = bt_c
    {
        c = Some(bt);
        reference = Referencing::BottomTrack;
        consts = vec![bottom_track_constant(sys, &bt_refs)];
    }
    let (cu, cv) = c.unwrap_or_else(|| {
        let mu = urel.iter().map(|x| x.0).sum::<f64>() / m as f64;
        let mv = urel.iter().map(|x| x.1).sum::<f64>() / m as f64;
        (-mu, -mv)
    });
    if c.is_none() {
        consts = vec![Constant {
            direct: vec![0.0; sys.rows.len()],
            w: vec![1.0 / m as f64; m],
            noise_var: 0.0,
            mu: [vec![1.0; m], vec![1.0; m]],
        }];
    }
    let (eu, ev) = stated_errors(sys, &data, &cells, &s, &consts);
    let mut p = Profile::default();
    for k in 0..m {
        if !enough(k) && (k == 0 || k + 1 == m) {
            continue;
        }
        p.depth_m.push(sys.cell_depth_m(k));
        p.u_m_s.push(urel[k].0 + cu + bridge[k].0);
        p.v_m_s.push(urel[k].1 + cv + bridge[k].1);
        p.u_err_m_s.push(eu[k]);
        p.v_err_m_s.push(ev[k]);
        p.n_samples.push(acc[k].n);
    }
    if p.u_m_s.iter().chain(&p.v_m_s).any(|x| !x.is_finite()) {
        return Err(InversionError::NotFinite {
            what: "shear profile",
        });
    }
    Ok((p, reference))
}

/// The stated errors (u, v) of the shear-method profile's cells, m/s
/// ([`stated_variance`]): the bins' noise is the pairs' scatter about their
/// cells' mean shears (per component, pooled over the cells, each pair
/// weighted by its prior weight), in proportion to each bin's prior
/// variance (the inversion's row weights).
fn stated_errors(
    sys: &System,
    data: &Data,
    cells: &Cells,
    s: &[CellShear],
    consts: &[Constant],
) -> (Vec<f64>, Vec<f64>) {
    let m = sys.m;
    let dz = sys.dz_m;
    let measured = |k: usize| cells.enough(k);
    let mut sw = vec![0.0; m];
    for p in cells.pairs.iter().filter(|p| measured(p.cell)) {
        sw[p.cell] += p.w;
    }
    let mut pair_gain = vec![None; sys.rows.len()];
    let (mut ssu, mut ssv, mut n) = (0.0, 0.0, 0usize);
    for p in cells.pairs.iter().filter(|p| measured(p.cell)) {
        pair_gain[p.row] = Some((p.cell, dz * p.w / (sw[p.cell] * p.dzb)));
        let (su, sv) = (s[p.cell].0, s[p.cell].1);
        ssu += p.w * (data.u[p.row + 1] - data.u[p.row] - p.dzb * su).powi(2);
        ssv += p.w * (data.v[p.row + 1] - data.v[p.row] - p.dzb * sv).powi(2);
        n += 1;
    }
    let dof = n
        .saturating_sub((0..m).filter(|&k| measured(k)).count())
        .max(1) as f64;
    let (s2u, s2v) = (ssu / dof, ssv / dof);
    // The walk of the cells whose shear is not their pairs' mean.
    let (mut vxu, mut vxv) = (vec![0.0; m], vec![0.0; m]);
    let (mut wu, mut wv) = (0.0, 0.0);
    for k in 0..m {
        let (vu, vv) = if measured(k) {
            (0.0, 0.0)
        } else {
            (s[k].2, s[k].3)
        };
        vxu[k] = wu + 0.25 * dz * dz * vu;
        vxv[k] = wv + 0.25 * dz * dz * vv;
        wu += dz * dz * vu;
        wv += dz * dz * vv;
    }
    let sigma2 = |s2: f64| -> Vec<f64> { sys.rows.iter().map(|r| s2 / r.w2).collect() };
    let var_u = stated_variance(m, &pair_gain, &sigma2(s2u), &vxu, consts, 0);
    let var_v = stated_variance(m, &pair_gain, &sigma2(s2v), &vxv, consts, 1);
    (
        var_u.into_iter().map(f64::sqrt).collect(),
        var_v.into_iter().map(f64::sqrt).collect(),
    )
}

/// The vertical shear of every pair of neighbouring kept bins, accumulated
/// in the cell of its mid-depth (see the module documentation).
fn accumulate(cast: &Cast, sys: &System, data: &Data) -> Cells {
    let m = sys.m;
    let mut acc = vec![Acc::default(); m];
    let mut pairs = Vec::new();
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
        let w = 1.0 / (1.0 / r1.w2 + 1.0 / r2.w2);
        acc[k].add(w, su, sv);
        pairs.push(Pair {
            row: a,
            cell: k,
            w,
            dzb,
        });
    }
    let counts: Vec<usize> = acc.iter().map(|a| a.n).collect();
    let min_n = min_count(&counts, sys.gap_min_fraction);
    let gaps = gap_runs(&counts, min_n);
    Cells {
        acc,
        min_n,
        gaps,
        pairs,
    }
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
/// ([`bridge_coefficients`]; its per-cell velocity), with the constants it
/// is made of as the stated errors need them. `None` when no ensemble has
/// bins.
fn navigation_constant(refs: &Refs, sd: ShipDisplacement) -> Option<NavConstant> {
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
    // Each cell's share of the time-weighted bins, each bin's own weight
    // in the constant, and the constant's error of its own: the
    // displacement's sigma over the cast's duration, and the bottom track
    // of the ensembles without bins.
    let (mut w_nav, mut direct) = (vec![0.0; m], vec![0.0; sys.rows.len()]);
    let mut noise_var = 0.0;
    for (a, mean_a) in mean.iter().enumerate() {
        let rows = sys.row_start[a]..sys.row_start[a + 1];
        if mean_a.is_none() {
            if sys.bt[a] {
                noise_var += (sys.dt[a] / t).powi(2) / sys.w_bt2;
            }
            continue;
        }
        let share = 1.0 / rows.len() as f64;
        for r in rows {
            w_nav[sys.rows[r].cell] += sys.dt[a] / t * share;
            direct[r] = sys.dt[a] / t * share;
        }
    }
    let nav_var = if sys.w_g2 > 0.0 {
        1.0 / (sys.w_g2 * t * t)
    } else {
        0.0
    };
    let mut navigation = Constant {
        direct,
        w: w_nav,
        noise_var: noise_var + nav_var,
        mu: [vec![1.0; m], vec![1.0; m]],
    };
    let mut out = NavConstant {
        nav,
        bridge: None,
        constants: Vec::new(),
    };
    if let (Some((bt, bt_var)), true) = (bt_c, bt_refs.len() >= 2) {
        let bottom = bottom_track_constant(sys, bt_refs);
        let lambda = |comp: fn(&(f64, f64)) -> f64, bt_var: f64| {
            bridge_coefficients(
                &var.iter().map(comp).collect::<Vec<_>>(),
                (&navigation.w, nav_var),
                (&bottom.w, bt_var),
            )
        };
        let (du, dv) = (bt.0 - nav.0, bt.1 - nav.1);
        if let (Some(lu), Some(lv), true) = (
            lambda(|v| v.0, bt_var.0),
            lambda(|v| v.1, bt_var.1),
            du.is_finite() && dv.is_finite(),
        ) {
            out.bridge = Some(lu.iter().zip(&lv).map(|(a, b)| (a * du, b * dv)).collect());
            navigation.mu = [
                lu.iter().map(|l| 1.0 - l).collect(),
                lv.iter().map(|l| 1.0 - l).collect(),
            ];
            out.constants.push(Constant {
                mu: [lu, lv],
                ..bottom
            });
        }
    }
    out.constants.insert(0, navigation);
    Some(out)
}

/// What [`navigation_constant`] gives: the constant, the bottom-track
/// bridge where it was made, and the constants the profile is made of.
struct NavConstant {
    nav: (f64, f64),
    bridge: Option<Vec<(f64, f64)>>,
    constants: Vec<Constant>,
}

/// A referencing constant as the stated errors see it: `C = sum_b
/// direct[b] u_b - sum_k w[k] U_rel(k)` over the bin rows `b` and the cells
/// `k`, plus an error of its own of variance `noise_var`, and added to cell
/// `k` of the profile times `mu[component][k]`.
struct Constant {
    direct: Vec<f64>,
    w: Vec<f64>,
    noise_var: f64,
    mu: [Vec<f64>; 2],
}

/// The bottom-track constant, the mean over the bottom-tracking ensembles
/// with bins of `-u_bt - mean_j(U_rel(z_j) - u_j)`, as a [`Constant`]
/// entering every cell once (its bottom-track velocities' error: their
/// sigma, `bottom_track_sigma_m_s`, over their number).
fn bottom_track_constant(sys: &System, bt_refs: &[(usize, f64, f64)]) -> Constant {
    let m = sys.m;
    let (mut w, mut direct) = (vec![0.0; m], vec![0.0; sys.rows.len()]);
    let nb = bt_refs.len() as f64;
    for &(a, _, _) in bt_refs {
        let rows = sys.row_start[a]..sys.row_start[a + 1];
        let share = 1.0 / (rows.len() as f64 * nb);
        for r in rows {
            w[sys.rows[r].cell] += share;
            direct[r] = share;
        }
    }
    Constant {
        direct,
        w,
        noise_var: 1.0 / (sys.w_bt2 * nb),
        mu: [vec![1.0; m], vec![1.0; m]],
    }
}

/// The best linear correction of a navigation-referenced shear-method
/// profile by bottom track, per cell, for one component, per unit of their
/// difference.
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
/// errors, and the correction of cell `k` is `d` times
/// `(Cov(e_k - <e>_nav, D) + nav_var) / (Var(D) + nav_var + bt_var)`:
/// the conditional mean of the profile's error. For a walk of equal steps
/// and an exact bottom track it is the Brownian bridge; where the walk is
/// small against the navigation's error (a shallow cast) it moves the whole
/// profile to the bottom track's constant. `None` when the denominator is
/// not positive.
fn bridge_coefficients(
    v: &[f64],
    (w_nav, nav_var): (&[f64], f64),
    (w_bt, bt_var): (&[f64], f64),
) -> Option<Vec<f64>> {
    let (c_nav, c_bt) = (walk_cov_with(v, w_nav), walk_cov_with(v, w_bt));
    let (s_nn, s_bb, s_nb) = (dot(w_nav, &c_nav), dot(w_bt, &c_bt), dot(w_nav, &c_bt));
    let var_d = s_bb - 2.0 * s_nb + s_nn + nav_var + bt_var;
    if !(var_d > 0.0 && var_d.is_finite()) {
        return None;
    }
    Some(
        (0..v.len())
            .map(|k| (c_bt[k] - c_nav[k] - s_nb + s_nn + nav_var) / var_d)
            .collect(),
    )
}

/// `C[k] = sum_l w[l] V[min(k, l)]`, the covariance of a walk of
/// accumulated variances `V` at cell `k` with its `w`-weighted mean, by
/// prefix sums.
fn walk_cov_with(v: &[f64], w: &[f64]) -> Vec<f64> {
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
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The variance, per cell, of one component of the shear-method profile
/// `U(k) = U_rel(k) + sum_r mu_r[k] C_r` (the [`Constant`]s `consts`), for
/// bins whose errors are independent with variances `sigma2` (per row).
///
/// `U_rel` is linear in the bins: the shear of pair `p` (rows `b`, `b + 1`)
/// enters its cell's mean with weight `w_p / sum w`, and that mean enters
/// `U_rel(k)` times `dz` below the cell and `dz / 2` at its centre. A bin
/// is the deep end of one pair and the shallow end of the next, so its
/// error enters two neighbouring shears with opposite signs and cancels
/// from the integral where both are in one cell: the profile's error is
/// not the walk of independent cell-mean shears, whose variance grows with
/// the number of cells (`docs/validation.md`, "The shear method's stated
/// error"). Each bin's coefficient in `U_rel(k)` is a step function of `k`
/// with at most two steps, so the sums over bins are formed in one pass
/// (difference arrays over the cells). The cells whose shear does not come
/// from their own pairs (gaps, the ends) keep the walk of their stated
/// variances `vx` (accumulated, `Cov = vx[min(k, l)]`).
fn stated_variance(
    m: usize,
    pair_gain: &[Option<(usize, f64)>],
    sigma2: &[f64],
    vx: &[f64],
    consts: &[Constant],
    comp: usize,
) -> Vec<f64> {
    let nr = consts.len();
    // T_r(c) = w_r[c] / 2 + sum_{k > c} w_r[k]: the weight in C_r of a
    // shear of cell c, per unit of its step.
    let steps: Vec<Vec<f64>> = consts
        .iter()
        .map(|c| {
            let mut t = vec![0.0; m];
            let mut after = 0.0;
            for k in (0..m).rev() {
                t[k] = 0.5 * c.w[k] + after;
                after += c.w[k];
            }
            t
        })
        .collect();
    // Difference arrays of sum_b sigma2 alpha^2 and sum_b sigma2 alpha rho_r
    // over the cells, and the sums sum_b sigma2 rho_r rho_s.
    let mut aa = vec![0.0; m + 1];
    let mut ar = vec![vec![0.0; m + 1]; nr];
    let mut rr = vec![vec![0.0; nr]; nr];
    let mut rho = vec![0.0; nr];
    for b in 0..sigma2.len() {
        // The bin's terms: the first bin of pair b, the second of pair b - 1.
        let mut terms: [(usize, f64); 2] = [(0, 0.0); 2];
        let mut n = 0;
        if let Some((c, g)) = pair_gain[b] {
            terms[n] = (c, -g);
            n += 1;
        }
        if b > 0
            && let Some((c, g)) = pair_gain[b - 1]
        {
            terms[n] = (c, g);
            n += 1;
        }
        let terms = &mut terms[..n];
        terms.sort_by_key(|t| t.0);
        let s2 = sigma2[b];
        for (r, c) in consts.iter().enumerate() {
            rho[r] = c.direct[b] - terms.iter().map(|&(k, a)| a * steps[r][k]).sum::<f64>();
        }
        for r in 0..nr {
            for q in 0..nr {
                rr[r][q] += s2 * rho[r] * rho[q];
            }
        }
        // alpha(k): 0 above the first step's cell, half the step at its
        // cell, the whole step below.
        let mut add = |lo: usize, hi: usize, alpha: f64| {
            if lo >= hi || alpha == 0.0 {
                return;
            }
            aa[lo] += s2 * alpha * alpha;
            aa[hi] -= s2 * alpha * alpha;
            for r in 0..nr {
                ar[r][lo] += s2 * alpha * rho[r];
                ar[r][hi] -= s2 * alpha * rho[r];
            }
        };
        let (mut cum, mut from) = (0.0, 0);
        let mut i = 0;
        while i < terms.len() {
            let c = terms[i].0;
            let mut step = 0.0;
            while i < terms.len() && terms[i].0 == c {
                step += terms[i].1;
                i += 1;
            }
            add(from, c, cum);
            add(c, c + 1, cum + 0.5 * step);
            cum += step;
            from = c + 1;
        }
        add(from, m, cum);
    }
    let cwx: Vec<Vec<f64>> = consts.iter().map(|c| walk_cov_with(vx, &c.w)).collect();
    let wcw: Vec<Vec<f64>> = consts
        .iter()
        .map(|c| cwx.iter().map(|x| dot(&c.w, x)).collect())
        .collect();
    let (mut sa, mut sr) = (0.0, vec![0.0; nr]);
    (0..m)
        .map(|k| {
            sa += aa[k];
            for r in 0..nr {
                sr[r] += ar[r][k];
            }
            let mu = |r: usize| consts[r].mu[comp][k];
            let mut v = sa + vx[k];
            for r in 0..nr {
                v += 2.0 * mu(r) * (sr[r] - cwx[r][k]) + mu(r) * mu(r) * consts[r].noise_var;
                for q in 0..nr {
                    v += mu(r) * mu(q) * (rr[r][q] + wcw[r][q]);
                }
            }
            v.max(0.0)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::bridge_coefficients;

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
        let c: Vec<f64> = bridge_coefficients(&v, (&w_nav, 0.0), (&w_bt, 0.0))
            .unwrap()
            .iter()
            .map(|l| l * d)
            .collect();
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
        let shift = bridge_coefficients(&v, (&w_nav, 1e-4), (&w_bt, 0.0)).unwrap();
        let shift: Vec<f64> = shift.iter().map(|l| l * d).collect();
        assert!(shift.iter().all(|c| (c - d).abs() < 1e-4 * d), "{shift:?}");
        let none = bridge_coefficients(&v, (&w_nav, 0.0), (&w_bt, 1e-4)).unwrap();
        let none: Vec<f64> = none.iter().map(|l| l * d).collect();
        assert!(none.iter().all(|c| c.abs() < 1e-4 * d), "{none:?}");
    }
}
