//! The linear response of the profiles to per-ensemble heading changes.
//!
//! Once the editing mask, the weights and the depth grid are fixed, every
//! profile value is linear in the rotated velocities, and rotating the
//! velocities of entry `e` (one head of one ensemble) by `delta_e` is
//! `u' = u cos + v sin`, `v' = -u sin + v cos`. So the selected profile
//! cells, stacked as `y = [u of every cell; v of every cell]` (length `2K`),
//! are exactly
//!
//! ```text
//! y(delta) = c + sum_e cos(delta_e) P_e + sin(delta_e) Q_e,
//! P_e = [alpha_e; beta_e],  Q_e = [beta_e; -alpha_e],
//! ```
//!
//! where `alpha_e[o]` (`beta_e[o]`) is output `o`'s linear functional applied
//! to entry `e`'s measured `u` (`v`) and `c` holds the parts that do not
//! rotate (navigation, reference velocities). The functionals are computed
//! by adjoint solves with the factorised reduced system: one batched solve
//! with `K` right-hand sides, not one solve per entry.

use faer::Mat;
use faer::prelude::*;

use crate::cast::{Cast, Looking};
use crate::invert::{BinRow, System};

/// Which profile a response output belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ProfileKind {
    /// The down-cast profile.
    Down,
    /// The up-cast profile.
    Up,
    /// The combined inversion profile.
    Combined,
}

/// One output cell of a [`HeadingResponse`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResponseCell {
    /// The profile.
    pub kind: ProfileKind,
    /// Depth of the cell centre, metres (as in that profile's `depth_m`).
    pub depth_m: f64,
}

/// One head of one ensemble whose rotation the profiles depend on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResponseEntry {
    /// Index of the ensemble in the cast.
    pub ensemble: usize,
    /// The head.
    pub looking: Looking,
    /// Measured heading, degrees.
    pub heading_deg: f64,
    /// Measured pitch, degrees.
    pub pitch_deg: f64,
    /// Measured roll, degrees.
    pub roll_deg: f64,
}

/// Which cells a response covers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResponseSpec {
    /// Include the down-cast profile's cells.
    pub down: bool,
    /// Include the up-cast profile's cells.
    pub up: bool,
    /// Include the combined profile's cells.
    pub combined: bool,
    /// Only cells with centres at most this deep, metres.
    pub max_depth_m: f64,
}

impl Default for ResponseSpec {
    /// Down-cast and up-cast cells at every depth (what the SADCP
    /// comparison at the start and end of a cast needs).
    fn default() -> Self {
        ResponseSpec {
            down: true,
            up: true,
            combined: false,
            max_depth_m: f64::INFINITY,
        }
    }
}

/// The selected profile cells as an exact function of the per-entry heading
/// changes (see the module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct HeadingResponse {
    entries: Vec<ResponseEntry>,
    cells: Vec<ResponseCell>,
    /// `[c_u; c_v]`, length 2K.
    constant: Vec<f64>,
    /// `alpha[e * K + o]`.
    alpha: Vec<f64>,
    /// `beta[e * K + o]`.
    beta: Vec<f64>,
}

impl HeadingResponse {
    pub(crate) fn new(cast: &Cast, sys: &System, spec: &ResponseSpec) -> Self {
        let m = sys.m;
        let n = sys.used.len();
        // Per-cell counts of the down and up halves, and the outputs.
        let mut n_half = [vec![0usize; m], vec![0usize; m]];
        // Sums of the rows' weights: the halves are weighted means.
        let mut w_half = [vec![0.0; m], vec![0.0; m]];
        for r in &sys.rows {
            n_half[usize::from(!r.down_cast)][r.cell] += 1;
            w_half[usize::from(!r.down_cast)][r.cell] += r.w2;
        }
        let (cells, outs) = outputs(sys, spec, &n_half);
        let kk = outs.len();

        // Rows of each (half, cell), for the output functionals.
        let mut cell_rows: [Vec<Vec<usize>>; 2] = [vec![Vec::new(); m], vec![Vec::new(); m]];
        for (j, r) in sys.rows.iter().enumerate() {
            cell_rows[usize::from(!r.down_cast)][r.cell].push(j);
        }
        // q_o = M^-1 o_p and t_o = o_x - Axp q_o.
        let mut q = vec![0.0; n * kk];
        let mut t = Mat::<f64>::zeros(m, kk);
        let mut tmp = vec![0.0; m];
        for (o, &(kind, k)) in outs.iter().enumerate() {
            let qo = &mut q[o * n..(o + 1) * n];
            match kind {
                ProfileKind::Combined => t[(k, o)] = 1.0,
                ProfileKind::Down | ProfileKind::Up => {
                    let half = usize::from(kind == ProfileKind::Up);
                    let wk = w_half[half][k];
                    for &j in &cell_rows[half][k] {
                        qo[sys.rows[j].ens] += sys.rows[j].w2 / wk;
                    }
                    sys.apply_m_inv(qo);
                    sys.axp([qo], [&mut tmp]);
                    for (kc, v) in tmp.iter().enumerate() {
                        t[(kc, o)] = -v;
                    }
                }
            }
        }
        // lambda = S^-1 t, all outputs at once.
        sys.llt.solve_in_place(t.as_mut());
        // q - mu, with mu = M^-1 Apx lambda.
        let mut lam = vec![0.0; m];
        let mut mu = vec![0.0; n];
        for o in 0..kk {
            lam.iter_mut().enumerate().for_each(|(k, l)| *l = t[(k, o)]);
            sys.apx([&lam], [&mut mu]);
            sys.apply_m_inv(&mut mu);
            for (qv, mv) in q[o * n..(o + 1) * n].iter_mut().zip(&mu) {
                *qv -= mv;
            }
        }

        let (entries, bt_entry, entry_of_row) = response_entries(cast, sys);
        let ne = entries.len();
        let mut alpha = vec![0.0; ne * kk];
        let mut beta = vec![0.0; ne * kk];
        let mut constant = vec![0.0; 2 * kk];
        let (dx, dy) = cast
            .ship_displacement
            .map_or((0.0, 0.0), |s| (s.east_m, s.north_m));
        // Row-major copies: lambda by cell, q - mu by ensemble, so that the
        // loop over rows runs over all outputs contiguously.
        let mut lam_rm = vec![0.0; m * kk];
        for o in 0..kk {
            for (k, v) in t.col_as_slice(o).iter().enumerate() {
                lam_rm[k * kk + o] = *v;
            }
        }
        let mut qm_rm = vec![0.0; n * kk];
        for o in 0..kk {
            for (a, v) in q[o * n..(o + 1) * n].iter().enumerate() {
                qm_rm[a * kk + o] = *v;
            }
        }
        let measured = |r: &BinRow| {
            cast.ensembles[sys.used[r.ens]]
                .head(r.looking)
                .and_then(|h| h.bins.get(r.bin))
                .map_or((0.0, 0.0), |b| (b.u_m_s, b.v_m_s))
        };
        for (r, &e) in sys.rows.iter().zip(&entry_of_row) {
            let (u, v) = measured(r);
            let lam = &lam_rm[r.cell * kk..(r.cell + 1) * kk];
            let qm = &qm_rm[r.ens * kk..(r.ens + 1) * kk];
            let al = &mut alpha[e * kk..(e + 1) * kk];
            for ((x, l), qv) in al.iter_mut().zip(lam).zip(qm) {
                *x += r.w2 * (l - qv) * u;
            }
            let be = &mut beta[e * kk..(e + 1) * kk];
            for ((x, l), qv) in be.iter_mut().zip(lam).zip(qm) {
                *x += r.w2 * (l - qv) * v;
            }
        }
        for (o, &(kind, k)) in outs.iter().enumerate() {
            // The bins averaged by a down/up output enter it directly too.
            if let Some(half) = match kind {
                ProfileKind::Down => Some(0),
                ProfileKind::Up => Some(1),
                ProfileKind::Combined => None,
            } {
                let wk = w_half[half][k];
                for &j in &cell_rows[half][k] {
                    let (u, v) = measured(&sys.rows[j]);
                    let e = entry_of_row[j];
                    let od = sys.rows[j].w2 / wk;
                    alpha[e * kk + o] += od * u;
                    beta[e * kk + o] += od * v;
                }
            }
            let qo = &q[o * n..(o + 1) * n];
            for a in 0..n {
                if let (true, Some(e)) = (sys.bt[a], bt_entry[a])
                    && let Some(bt) = cast.ensembles[sys.used[a]]
                        .down
                        .as_ref()
                        .and_then(|h| h.bottom_track)
                {
                    let coef = -sys.w_bt2 * qo[a];
                    alpha[e * kk + o] += coef * bt.u_m_s;
                    beta[e * kk + o] += coef * bt.v_m_s;
                }
                let g = sys.w_g2 * sys.dt[a] * qo[a];
                constant[o] += g * dx;
                constant[kk + o] += g * dy;
            }
            for &(c, w2, u, v) in &sys.refs {
                constant[o] += t[(c, o)] * w2 * u;
                constant[kk + o] += t[(c, o)] * w2 * v;
            }
        }
        HeadingResponse {
            entries,
            cells,
            constant,
            alpha,
            beta,
        }
    }

    /// The entries (heads of ensembles) in the order `evaluate` takes their
    /// heading changes, with their measured attitudes.
    pub fn entries(&self) -> &[ResponseEntry] {
        &self.entries
    }

    /// The output cells; `evaluate` writes `u` of each, then `v` of each.
    pub fn cells(&self) -> &[ResponseCell] {
        &self.cells
    }

    /// The heading-independent part `c`, length `2K`.
    pub fn constant(&self) -> &[f64] {
        &self.constant
    }

    /// `(alpha_e, beta_e)`, each of length `K`: `P_e = [alpha_e; beta_e]`,
    /// `Q_e = [beta_e; -alpha_e]`.
    pub fn entry_vectors(&self, e: usize) -> Option<(&[f64], &[f64])> {
        let k = self.cells.len();
        Some((
            self.alpha.get(e * k..(e + 1) * k)?,
            self.beta.get(e * k..(e + 1) * k)?,
        ))
    }

    /// `y(delta)` into `out` (length `2K`: `u` of every cell, then `v`),
    /// given one heading change per entry in radians. No allocation.
    ///
    /// # Panics
    /// If `delta_rad.len() != entries().len()` or `out.len() != 2 K`.
    pub fn evaluate(&self, delta_rad: &[f64], out: &mut [f64]) {
        let k = self.cells.len();
        assert_eq!(
            delta_rad.len(),
            self.entries.len(),
            "one heading change per entry"
        );
        assert_eq!(out.len(), 2 * k, "output of length 2K");
        out.copy_from_slice(&self.constant);
        let (ou, ov) = out.split_at_mut(k);
        for ((d, a), b) in delta_rad
            .iter()
            .zip(self.alpha.chunks_exact(k))
            .zip(self.beta.chunks_exact(k))
        {
            let (s, c) = d.sin_cos();
            for (((yu, yv), &al), &be) in ou.iter_mut().zip(ov.iter_mut()).zip(a).zip(b) {
                *yu += c * al + s * be;
                *yv += c * be - s * al;
            }
        }
    }
}

/// The output cells of `spec`, in order (down, up, combined; each by
/// depth), with their kind and cell index.
fn outputs(
    sys: &System,
    spec: &ResponseSpec,
    n_half: &[Vec<usize>; 2],
) -> (Vec<ResponseCell>, Vec<(ProfileKind, usize)>) {
    let mut cells = Vec::new();
    let mut outs: Vec<(ProfileKind, usize)> = Vec::new();
    for (kind, want) in [
        (ProfileKind::Down, spec.down),
        (ProfileKind::Up, spec.up),
        (ProfileKind::Combined, spec.combined),
    ] {
        if !want {
            continue;
        }
        for (k, (&nd, &nu)) in n_half[0].iter().zip(&n_half[1]).enumerate() {
            let z = sys.cell_depth_m(k);
            let present = match kind {
                ProfileKind::Down => nd > 0,
                ProfileKind::Up => nu > 0,
                ProfileKind::Combined => true,
            };
            if present && z <= spec.max_depth_m {
                cells.push(ResponseCell { kind, depth_m: z });
                outs.push((kind, k));
            }
        }
    }
    (cells, outs)
}

/// The entries, one per (used ensemble, head) with rows or bottom track;
/// per used ensemble the entry of its bottom track, and per row its entry.
#[allow(clippy::type_complexity)]
fn response_entries(
    cast: &Cast,
    sys: &System,
) -> (Vec<ResponseEntry>, Vec<Option<usize>>, Vec<usize>) {
    let n = sys.used.len();
    let mut entries = Vec::new();
    let mut entry_idx = vec![[None; 2]; n];
    let mut bt_entry = vec![None; n];
    for a in 0..n {
        let i = sys.used[a];
        let rows = &sys.rows[sys.row_start[a]..sys.row_start[a + 1]];
        for (slot, looking) in [Looking::Down, Looking::Up].into_iter().enumerate() {
            let has_rows = rows.iter().any(|r| r.looking == looking);
            let has_bt = looking == Looking::Down && sys.bt[a];
            if !(has_rows || has_bt) {
                continue;
            }
            let Some(h) = cast.ensembles[i].head(looking) else {
                continue;
            };
            if has_bt {
                bt_entry[a] = Some(entries.len());
            }
            entry_idx[a][slot] = Some(entries.len());
            entries.push(ResponseEntry {
                ensemble: i,
                looking,
                heading_deg: h.heading_deg,
                pitch_deg: h.pitch_deg,
                roll_deg: h.roll_deg,
            });
        }
    }
    let entry_of_row: Vec<usize> = sys
        .rows
        .iter()
        .map(|r| entry_idx[r.ens][usize::from(r.looking == Looking::Up)].unwrap_or(0))
        .collect();
    (entries, bt_entry, entry_of_row)
}
