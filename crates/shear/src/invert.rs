//! The least-squares velocity inversion (Visbeck 2002, as in LDEO IX), solved
//! by eliminating the package velocities.
//!
//! # The problem
//!
//! Unknowns, for each horizontal component separately (same matrix, two
//! right-hand sides): the ocean velocity `x_k` on depth cells
//! `[k dz, (k + 1) dz)` and the package velocity `p_i` of each used
//! ensemble. Rows, each divided by its standard error `sigma`:
//!
//! | row | equation | sigma (config key) |
//! | --- | --- | --- |
//! | every kept bin `j` of ensemble `i` in cell `k` | `x_k - p_i = u_j` | `bin_sigma_m_s`, times `128 / c_j` with `weight_by_correlation` |
//! | every kept bottom-track value | `p_i = -u_bt,i` | `bottom_track_sigma_m_s` |
//! | barotropic (navigation) | `sum_i p_i dt_i = X_ship` | `barotropic_sigma_m` |
//! | reference velocity at depth `z` | `x_k(z) = u_ref` | the reference's own |
//! | smoothness, interior cells | `x_{k-1} - 2 x_k + x_{k+1} = 0` | `smoothness_sigma_m_s` |
//! | smoothness, in and at the edges of a gap | `x_{k+1} - x_k = 0` | `smoothness_sigma_m_s` |
//!
//! A gap is an interior run of cells with fewer bins than
//! `gap_min_fraction` of the median count (a layer of previous-ping
//! interference that every ensemble loses). Its cells carry no curvature
//! rows but slope rows from the cell above it to the cell below, so the
//! gap is filled by the straight line between its edges, which the bins of
//! the ensembles that straddle the gap tie to each other through their
//! package velocities. The minimum-curvature curve there followed the
//! edges' slopes, set by the ocean's fine structure, and overshot
//! (`docs/validation.md`, "Lab notes moved out of the code").
//!
//! `dt_i` is the time each used ensemble stands for (midpoints between used
//! ensembles, the first and last reaching to the cast's first and last
//! ensemble), so the barotropic row says that the package, which starts and
//! ends beneath the ship, moves as far as the ship over the cast.
//!
//! # The solution
//!
//! The normal matrix is `[[Axx, Axp], [Apx, D + w g g^T]]` with `D`
//! diagonal (each `p_i` couples only to its own bins and bottom track) and
//! `w g g^T` the dense barotropic row. Its inverse is applied by
//! Sherman-Morrison, and the package velocities are eliminated onto the
//! ocean unknowns: the Schur complement `S = Axx - Axp M^-1 Apx` is a small
//! dense symmetric positive definite matrix, factorised by Cholesky (faer).
//! `S^-1` is formed explicitly (the cells are few): it gives the exact
//! reciprocal 1-norm condition number and, scaled by the chi-square per
//! degree of freedom, the covariance of the ocean profile (the marginal
//! covariance of `x` in the full problem is exactly `S^-1`).
//!
//! Without navigation, bottom track or reference the mean of the profile is
//! undetermined; a row `mean(x) = 0` is added and the result is flagged
//! [`Referencing::Relative`]. A reciprocal condition number below
//! `min_rcond` is an error, never a silent profile.
//!
//! # Down-cast and up-cast profiles
//!
//! As in LDEO IX, the package velocities of the combined inversion are
//! added back to the bins: the down-cast (up-cast) profile in cell `k` is the
//! mean of `u_j + p_i`, weighted as the rows are, over the kept bins in that
//! cell of ensembles up to (after) the deepest one; its error is the
//! standard error of that mean.

use faer::linalg::solvers::{DenseSolveCore, Llt};
use faer::prelude::*;
use faer::{Mat, Side};
use serde::{Deserialize, Serialize};

use crate::cast::{Cast, Deltas, Looking, rotate};
use crate::edit::Mask;

/// Inversion parameters (the `[inversion]` section of `cruise.toml`).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct InversionConfig {
    /// Depth-cell size of the profile, metres; `None` (the default) uses the
    /// downlooker's cell size.
    pub dz_m: Option<f64>,
    /// Standard error of one bin's velocity, m/s. Default 0.05 (single-ping
    /// Workhorse noise of a few cm/s plus the package's motion within an
    /// ensemble). Only ratios of the sigmas change the profile; the errors
    /// are rescaled by the residual chi-square of their own component.
    pub bin_sigma_m_s: f64,
    /// Weight each bin by its correlation, as LDEO IX's correlation weights
    /// do (`ps.std_weight = 0`; its default weights super-ensembles by their
    /// scatter, which averaging single pings cannot give): the bin's
    /// standard error is
    /// `bin_sigma_m_s * 128 / c`, `c` its smallest beam correlation in
    /// counts (below 32 taken as 32). A Doppler estimate's variance grows
    /// as the echo decorrelates, and the bins near the end of the range,
    /// where correlation falls, are the noisiest; a good Workhorse echo
    /// correlates at about 128, so `bin_sigma_m_s` remains the error of a
    /// good bin. Default true. The down-cast and up-cast profiles are the
    /// same weighted means of their bins.
    pub weight_by_correlation: bool,
    /// Standard error of one bottom-track velocity, m/s. Default 0.02.
    pub bottom_track_sigma_m_s: f64,
    /// Standard error of the ship displacement over the cast, metres
    /// (navigation error and the package's offset from the ship at the
    /// start and end). Default 20.
    pub barotropic_sigma_m: f64,
    /// Standard error of the second difference of the profile between
    /// neighbouring cells (and, in a gap, of the first difference), m/s.
    /// Default 0.02. Looser, a sparsely sampled cell at the edge of a gap
    /// sets a slope that the fill carries on; tighter over-smooths; against
    /// the hundreds of bins of a sampled cell it is negligible (the runs:
    /// `docs/validation.md`, "Lab notes moved out of the code").
    pub smoothness_sigma_m_s: f64,
    /// Smallest accepted reciprocal 1-norm condition number of the reduced
    /// system. Default 1e-12.
    pub min_rcond: f64,
    /// A cell with fewer bins (inversion) or shear estimates (shear method)
    /// than this fraction of the median count over the cells with any is
    /// part of a gap. Default 0.25: a layer that every ensemble loses
    /// (previous-ping interference) leaves a few values at its edges, whose
    /// noise, integrated by the shear method, offset the whole profile
    /// below (`docs/validation.md`, "Lab notes moved out of the code").
    /// The inversion fills a gap by the straight line between its
    /// edges; the shear method bridges it with the velocity differences of
    /// the bin pairs that straddle it.
    pub gap_min_fraction: f64,
}

impl Default for InversionConfig {
    fn default() -> Self {
        InversionConfig {
            dz_m: None,
            bin_sigma_m_s: 0.05,
            weight_by_correlation: true,
            bottom_track_sigma_m_s: 0.02,
            barotropic_sigma_m: 20.0,
            smoothness_sigma_m_s: 0.02,
            min_rcond: 1e-12,
            gap_min_fraction: 0.25,
        }
    }
}

/// What fixes the depth-mean (barotropic) velocity of a profile.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Referencing {
    /// Ship navigation, with bottom track when `bottom_track` is true.
    Navigation {
        /// Bottom track was used as well.
        bottom_track: bool,
    },
    /// Bottom track alone (no navigation).
    BottomTrack,
    /// Reference velocities alone.
    Reference,
    /// Nothing: a relative profile with zero depth mean, not an absolute one.
    Relative,
}

/// A velocity profile on depth cells.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Profile {
    /// Cell centres, metres, increasing.
    pub depth_m: Vec<f64>,
    /// East velocity, m/s.
    pub u_m_s: Vec<f64>,
    /// North velocity, m/s.
    pub v_m_s: Vec<f64>,
    /// Standard error of `u`, m/s.
    pub u_err_m_s: Vec<f64>,
    /// Standard error of `v`, m/s.
    pub v_err_m_s: Vec<f64>,
    /// Number of bins that went into each cell.
    pub n_samples: Vec<usize>,
}

impl Profile {
    fn with_capacity(n: usize) -> Self {
        Profile {
            depth_m: Vec::with_capacity(n),
            u_m_s: Vec::with_capacity(n),
            v_m_s: Vec::with_capacity(n),
            u_err_m_s: Vec::with_capacity(n),
            v_err_m_s: Vec::with_capacity(n),
            n_samples: Vec::with_capacity(n),
        }
    }

    fn push(&mut self, depth_m: f64, u: f64, v: f64, ue: f64, ve: f64, n: usize) {
        self.depth_m.push(depth_m);
        self.u_m_s.push(u);
        self.v_m_s.push(v);
        self.u_err_m_s.push(ue);
        self.v_err_m_s.push(ve);
        self.n_samples.push(n);
    }

    /// Linear interpolation of `(u, v)` at `depth_m`; `None` outside the
    /// profile.
    pub fn at(&self, depth_m: f64) -> Option<(f64, f64)> {
        let n = self.depth_m.len();
        let first = *self.depth_m.first()?;
        let last = *self.depth_m.last()?;
        if !(first..=last).contains(&depth_m) {
            return None;
        }
        let k = self.depth_m.partition_point(|&z| z < depth_m).min(n - 1);
        if k == 0 {
            return Some((*self.u_m_s.first()?, *self.v_m_s.first()?));
        }
        let (z0, z1) = (self.depth_m[k - 1], self.depth_m[k]);
        let f = if z1 > z0 {
            (depth_m - z0) / (z1 - z0)
        } else {
            0.0
        };
        Some((
            self.u_m_s[k - 1] + f * (self.u_m_s[k] - self.u_m_s[k - 1]),
            self.v_m_s[k - 1] + f * (self.v_m_s[k] - self.v_m_s[k - 1]),
        ))
    }
}

/// Package velocity over ground per used ensemble.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PackageVelocity {
    /// Index of the ensemble in the cast.
    pub ensemble: Vec<usize>,
    /// East velocity, m/s.
    pub u_m_s: Vec<f64>,
    /// North velocity, m/s.
    pub v_m_s: Vec<f64>,
}

/// Conditioning and the residual of each kind of constraint.
#[derive(Debug, Clone, PartialEq)]
pub struct InversionDiagnostics {
    /// Depth cells solved for.
    pub n_cells: usize,
    /// Ensembles with at least one kept bin or bottom-track value.
    pub n_ensembles: usize,
    /// Bin rows.
    pub n_bin_rows: usize,
    /// Bottom-track rows.
    pub n_bottom_track_rows: usize,
    /// Reference-velocity rows.
    pub n_reference_rows: usize,
    /// What referenced the profile.
    pub referencing: Referencing,
    /// Reciprocal 1-norm condition number of the reduced system.
    pub rcond: f64,
    /// Smallest Cholesky pivot (squared diagonal of the factor).
    pub min_pivot: f64,
    /// RMS bin residual over both components, m/s.
    pub bin_residual_rms_m_s: f64,
    /// RMS bottom-track residual over both components, m/s.
    pub bottom_track_residual_rms_m_s: Option<f64>,
    /// Mean bottom-track residual (east, north), m/s: the package velocity
    /// minus what bottom track says it is, averaged over the bottom-track
    /// rows. A bias of the bottom track against the other constraints shows
    /// here and in [`Self::barotropic_residual_m`] with opposite signs.
    pub bottom_track_residual_mean_m_s: Option<(f64, f64)>,
    /// Barotropic residual (east, north), metres.
    pub barotropic_residual_m: Option<(f64, f64)>,
    /// RMS reference residual over both components, m/s.
    pub reference_residual_rms_m_s: Option<f64>,
    /// RMS of the smoothness rows (second differences of the profile
    /// between neighbouring cells; first differences in gaps) over both
    /// components, m/s.
    pub smoothness_residual_rms_m_s: Option<f64>,
    /// Mean of the down-cast minus the up-cast profile (east, north) over
    /// the cells both have, m/s.
    pub down_up_mean_m_s: Option<(f64, f64)>,
    /// RMS of the down-cast minus the up-cast profile over the cells both
    /// have and both components, m/s.
    pub down_up_rms_m_s: Option<f64>,
    /// Weighted residual sum of squares per degree of freedom (both
    /// components); the profile errors are scaled by its square root.
    pub chi2_per_dof: f64,
}

/// The result of the inversion for one cast.
#[derive(Debug, Clone, PartialEq)]
pub struct InversionSolution {
    /// The combined (full-cast) ocean profile.
    pub combined: Profile,
    /// The down-cast profile.
    pub down: Profile,
    /// The up-cast profile.
    pub up: Profile,
    /// The package velocity.
    pub package: PackageVelocity,
    /// Conditioning and residuals.
    pub diagnostics: InversionDiagnostics,
}

/// Why an inversion was not done.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InversionError {
    /// No bin survived editing.
    #[error("no usable bins after editing")]
    NoData,
    /// A configured value is out of range.
    #[error("inversion configuration: {key} = {value} is not allowed ({reason})")]
    Config {
        /// The key.
        key: &'static str,
        /// Its value.
        value: f64,
        /// Why.
        reason: &'static str,
    },
    /// The reduced system is singular or too ill-conditioned to trust.
    #[error("reduced system ill-conditioned: reciprocal condition {rcond:e} below {min_rcond:e}")]
    IllConditioned {
        /// The reciprocal condition number found.
        rcond: f64,
        /// The configured limit.
        min_rcond: f64,
    },
    /// A non-finite value reached the solver (a bug or a bad input value
    /// that editing let through).
    #[error("non-finite {what} in the inversion")]
    NotFinite {
        /// What was not finite.
        what: &'static str,
    },
    /// The kept bins span an impossible depth range (bad depths upstream).
    #[error("kept bins span {min_m} m to {max_m} m: more cells than a real cast has")]
    DepthRange {
        /// Top of the range, metres.
        min_m: f64,
        /// Bottom of the range, metres.
        max_m: f64,
    },
    /// The editing mask does not match the cast.
    #[error("editing mask does not match the cast (ensemble {ensemble})")]
    MaskMismatch {
        /// The first ensemble that does not match.
        ensemble: usize,
    },
}

/// More cells than any real cast has (12 km at 1 m): a depth error upstream.
const MAX_CELLS: usize = 12_000;

/// One kept bin.
#[derive(Debug, Clone, Copy)]
pub(crate) struct BinRow {
    /// Local cell index.
    pub cell: usize,
    /// Index into the used ensembles.
    pub ens: usize,
    /// The head.
    pub looking: Looking,
    /// Bin index in the head's ensemble.
    pub bin: usize,
    /// Belongs to the down-cast (ensemble index up to the deepest).
    pub down_cast: bool,
    /// Weight (1 / sigma^2) of the row.
    pub w2: f64,
}

/// The heading-independent part of the inversion: geometry, weights and the
/// factorised reduced system.
pub(crate) struct System {
    pub dz_m: f64,
    /// Global index of local cell 0.
    pub k0: i64,
    pub m: usize,
    /// Cast indices of the used ensembles.
    pub used: Vec<usize>,
    pub dt: Vec<f64>,
    /// Diagonal of the package block.
    pub d: Vec<f64>,
    /// Bin rows, grouped by used ensemble (CSR by `row_start`).
    pub rows: Vec<BinRow>,
    /// Each bin row's velocity (u, v) as measured, m/s.
    pub uv: Vec<(f64, f64)>,
    pub row_start: Vec<usize>,
    pub bt: Vec<bool>,
    pub w_bt2: f64,
    /// Barotropic weight squared (0 without navigation).
    pub w_g2: f64,
    /// `D^-1 g`.
    pub dinv_g: Vec<f64>,
    /// Sherman-Morrison factor `w / (1 + w g^T D^-1 g)`.
    pub sm_c: f64,
    /// Reference rows: (cell, weight squared, u, v).
    pub refs: Vec<(usize, f64, f64, f64)>,
    pub llt: Llt<f64>,
    pub s_inv: Mat<f64>,
    pub referencing: Referencing,
    pub rcond: f64,
    pub min_pivot: f64,
    pub w_s2: f64,
    /// Smoothness rows: (first cell, coefficients on it and the next cells).
    pub smooth: Vec<(usize, &'static [f64])>,
    pub w_rel2: f64,
    pub gap_min_fraction: f64,
}

/// The gaps of a profile: the interior runs (with counted cells above and
/// below) of cells whose count is below `min_n` ([`min_count`]), as index
/// ranges.
pub(crate) fn gap_runs(counts: &[usize], min_n: usize) -> Vec<std::ops::Range<usize>> {
    let enough: Vec<bool> = counts.iter().map(|&n| n >= min_n).collect();
    let mut runs = Vec::new();
    let mut k = 0;
    while k < counts.len() {
        if enough[k] {
            k += 1;
            continue;
        }
        let start = k;
        while k < counts.len() && !enough[k] {
            k += 1;
        }
        if start > 0 && k < counts.len() {
            runs.push(start..k);
        }
    }
    runs
}

/// The smallest count of a counted cell: `fraction` of the median count over
/// the cells with any, at least 1.
pub(crate) fn min_count(counts: &[usize], fraction: f64) -> usize {
    let mut nonzero: Vec<usize> = counts.iter().copied().filter(|&n| n > 0).collect();
    nonzero.sort_unstable();
    let median = nonzero.get(nonzero.len() / 2).copied().unwrap_or(0) as f64;
    ((fraction * median).ceil() as usize).max(1)
}

/// The smoothness rows of `m` cells with `gaps`: second differences
/// centred on every interior cell outside the gaps and their edges, first
/// differences from the cell above each gap to the cell below it.
fn smoothness_rows(m: usize, gaps: &[std::ops::Range<usize>]) -> Vec<(usize, &'static [f64])> {
    const CURVATURE: &[f64] = &[1.0, -2.0, 1.0];
    const SLOPE: &[f64] = &[-1.0, 1.0];
    let in_gap = |k: usize| gaps.iter().any(|g| g.contains(&k));
    let mut rows: Vec<(usize, &'static [f64])> = (1..m.saturating_sub(1))
        .filter(|&k| !(in_gap(k - 1) || in_gap(k) || in_gap(k + 1)))
        .map(|k| (k - 1, CURVATURE))
        .collect();
    for g in gaps {
        rows.extend((g.start - 1..g.end).map(|k| (k, SLOPE)));
    }
    rows
}

fn positive(key: &'static str, value: f64) -> Result<(), InversionError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(InversionError::Config {
            key,
            value,
            reason: "must be finite and positive",
        })
    }
}

/// The global cell of depth `z_m` with cells `dz_m` thick.
fn cell_of(z_m: f64, dz_m: f64) -> i64 {
    (z_m / dz_m).floor() as i64
}

/// The cell thickness, after the configuration and the mask are checked.
fn checked_dz_m(cast: &Cast, mask: &Mask, cfg: &InversionConfig) -> Result<f64, InversionError> {
    let dz_m = cfg.dz_m.unwrap_or(cast.down_setup.cell_m);
    positive("dz_m", dz_m)?;
    positive("bin_sigma_m_s", cfg.bin_sigma_m_s)?;
    positive("bottom_track_sigma_m_s", cfg.bottom_track_sigma_m_s)?;
    positive("barotropic_sigma_m", cfg.barotropic_sigma_m)?;
    positive("smoothness_sigma_m_s", cfg.smoothness_sigma_m_s)?;
    let n_ens = cast.ensembles.len();
    if mask.down.len() != n_ens || mask.up.len() != n_ens || mask.bottom_track.len() != n_ens {
        return Err(InversionError::MaskMismatch {
            ensemble: mask
                .down
                .len()
                .min(mask.up.len())
                .min(mask.bottom_track.len()),
        });
    }
    Ok(dz_m)
}

/// The global cells the kept bins span: the first, and how many.
fn cell_range(cast: &Cast, mask: &Mask, dz_m: f64) -> Result<(i64, usize), InversionError> {
    let mut kmin = i64::MAX;
    let mut kmax = i64::MIN;
    for (i, e) in cast.ensembles.iter().enumerate() {
        for looking in [Looking::Down, Looking::Up] {
            let Some(h) = e.head(looking) else { continue };
            let keep = mask.bins(i, looking);
            if keep.len() != h.bins.len() {
                return Err(InversionError::MaskMismatch { ensemble: i });
            }
            for (b, &k) in h.bins.iter().zip(keep) {
                if k {
                    let c = cell_of(b.depth_m, dz_m);
                    kmin = kmin.min(c);
                    kmax = kmax.max(c);
                }
            }
        }
    }
    if kmin > kmax {
        return Err(InversionError::NoData);
    }
    let m = usize::try_from(kmax - kmin + 1).map_err(|_| InversionError::NoData)?;
    if m > MAX_CELLS {
        return Err(InversionError::DepthRange {
            min_m: kmin as f64 * dz_m,
            max_m: (kmax + 1) as f64 * dz_m,
        });
    }
    Ok((kmin, m))
}

/// The kept bins as rows, grouped by the ensembles used (those with a kept
/// bin or bottom-track value).
struct Rows {
    /// Cast indices of the used ensembles.
    used: Vec<usize>,
    rows: Vec<BinRow>,
    /// Each row's bin velocity (u, v) as measured, m/s.
    uv: Vec<(f64, f64)>,
    /// Start of each used ensemble's rows (CSR), and the end.
    row_start: Vec<usize>,
    /// Whether each used ensemble has a kept bottom-track value.
    bt: Vec<bool>,
}

fn bin_rows(cast: &Cast, mask: &Mask, cfg: &InversionConfig, kmin: i64, dz_m: f64) -> Rows {
    let w_bin2 = cfg.bin_sigma_m_s.powi(-2);
    let bottom = cast.bottom_index();
    let mut used = Vec::new();
    let mut rows = Vec::new();
    let mut uv = Vec::new();
    let mut row_start = vec![0];
    let mut bt = Vec::new();
    for (i, e) in cast.ensembles.iter().enumerate() {
        let ens = used.len();
        let before = rows.len();
        for looking in [Looking::Down, Looking::Up] {
            let Some(h) = e.head(looking) else { continue };
            for (j, (b, &k)) in h.bins.iter().zip(mask.bins(i, looking)).enumerate() {
                if k {
                    let w2 = if cfg.weight_by_correlation {
                        w_bin2 * (f64::from(b.correlation.max(32)) / 128.0).powi(2)
                    } else {
                        w_bin2
                    };
                    rows.push(BinRow {
                        cell: (cell_of(b.depth_m, dz_m) - kmin) as usize,
                        ens,
                        looking,
                        bin: j,
                        down_cast: i <= bottom,
                        w2,
                    });
                    uv.push((b.u_m_s, b.v_m_s));
                }
            }
        }
        let has_bt = mask.bottom_track.get(i).copied().unwrap_or(false);
        if rows.len() > before || has_bt {
            used.push(i);
            bt.push(has_bt);
            row_start.push(rows.len());
        }
    }
    Rows {
        used,
        rows,
        uv,
        row_start,
        bt,
    }
}

/// The time each used ensemble stands for, seconds: from halfway to the
/// previous to halfway to the next (the cast's ends at the ends).
fn ensemble_durations_s(cast: &Cast, used: &[usize]) -> Result<Vec<f64>, InversionError> {
    let n = used.len();
    let time = |i: usize| cast.ensembles.get(i).map_or(0.0, |e| e.time.0);
    let t_start = cast.ensembles.first().map_or(0.0, |e| e.time.0);
    let t_end = cast.ensembles.last().map_or(0.0, |e| e.time.0);
    let dt: Vec<f64> = (0..n)
        .map(|a| {
            let lo = if a == 0 {
                t_start
            } else {
                0.5 * (time(used[a - 1]) + time(used[a]))
            };
            let hi = if a + 1 == n {
                t_end
            } else {
                0.5 * (time(used[a]) + time(used[a + 1]))
            };
            hi - lo
        })
        .collect();
    if dt.iter().any(|x| !x.is_finite()) {
        return Err(InversionError::NotFinite {
            what: "ensemble time",
        });
    }
    Ok(dt)
}

/// The reference rows (cell, weight squared, u, v) of the cast's reference
/// velocities inside the `m` cells from `kmin`.
fn reference_rows(cast: &Cast, kmin: i64, m: usize, dz_m: f64) -> Vec<(usize, f64, f64, f64)> {
    let mut refs = Vec::new();
    for r in &cast.reference {
        let c = cell_of(r.depth_m, dz_m) - kmin;
        if r.sigma_m_s > 0.0
            && r.u_m_s.is_finite()
            && r.v_m_s.is_finite()
            && (0..m as i64).contains(&c)
        {
            refs.push((c as usize, r.sigma_m_s.powi(-2), r.u_m_s, r.v_m_s));
        }
    }
    refs
}

/// The reduced system's Cholesky factor, inverse and conditioning.
struct Factor {
    llt: Llt<f64>,
    s_inv: Mat<f64>,
    rcond: f64,
    min_pivot: f64,
}

/// Factorise the reduced matrix `s`; an error when it is not finite or its
/// reciprocal 1-norm condition number is below `min_rcond`.
fn factorise(s: &Mat<f64>, min_rcond: f64) -> Result<Factor, InversionError> {
    if s.col_iter().any(|c| c.iter().any(|x| !x.is_finite())) {
        return Err(InversionError::NotFinite {
            what: "normal matrix",
        });
    }
    let norm1 = s
        .col_iter()
        .map(|c| c.iter().map(|x| x.abs()).sum::<f64>())
        .fold(0.0, f64::max);
    let llt = s
        .llt(Side::Lower)
        .map_err(|_| InversionError::IllConditioned {
            rcond: 0.0,
            min_rcond,
        })?;
    let l = llt.L();
    let min_pivot = (0..s.nrows())
        .map(|k| l[(k, k)] * l[(k, k)])
        .fold(f64::INFINITY, f64::min);
    let s_inv = llt.inverse();
    let inv_norm1 = s_inv
        .col_iter()
        .map(|c| c.iter().map(|x| x.abs()).sum::<f64>())
        .fold(0.0, f64::max);
    let rcond = 1.0 / (norm1 * inv_norm1);
    if !(rcond.is_finite() && rcond >= min_rcond) {
        return Err(InversionError::IllConditioned {
            rcond: if rcond.is_finite() { rcond } else { 0.0 },
            min_rcond,
        });
    }
    Ok(Factor {
        llt,
        s_inv,
        rcond,
        min_pivot,
    })
}

/// The package block of the normal equations: its diagonal `D` (bin and
/// bottom-track weights of each used ensemble), `D^-1 g` for the barotropic
/// row `g` (the ensemble durations) and the Sherman-Morrison factor.
struct PackageBlock {
    d: Vec<f64>,
    dinv_g: Vec<f64>,
    sm_c: f64,
}

fn package_block(rows: &Rows, dt: &[f64], w_bt2: f64, w_g2: f64) -> PackageBlock {
    let d: Vec<f64> = (0..rows.used.len())
        .map(|a| {
            let wb: f64 = rows.rows[rows.row_start[a]..rows.row_start[a + 1]]
                .iter()
                .map(|r| r.w2)
                .sum();
            wb + if rows.bt[a] { w_bt2 } else { 0.0 }
        })
        .collect();
    let dinv_g: Vec<f64> = dt.iter().zip(&d).map(|(g, d)| g / d).collect();
    let gdg: f64 = dt.iter().zip(&dinv_g).map(|(g, h)| g * h).sum();
    PackageBlock {
        d,
        dinv_g,
        sm_c: w_g2 / (1.0 + w_g2 * gdg),
    }
}

/// The cell-side rows added to the reduced matrix: smoothness (first cell,
/// coefficients) with its weight squared, references (cell, weight
/// squared, u, v), and the relative-profile weight squared (0 when
/// referenced).
struct CellRows<'a> {
    smooth: &'a [(usize, &'static [f64])],
    w_s2: f64,
    refs: &'a [(usize, f64, f64, f64)],
    w_rel2: f64,
}

/// The reduced matrix `S` of `m` cells: the cell block with the package
/// unknowns eliminated (Sherman-Morrison for the barotropic row), plus the
/// cell-side rows.
fn reduced_matrix(m: usize, rows: &Rows, pkg: &PackageBlock, extra: &CellRows) -> Mat<f64> {
    let mut a_dg = vec![0.0; m]; // Axp D^-1 g
    let mut cells: Vec<(usize, f64)> = Vec::new();
    // The bins' part is symmetric bit for bit (`w1 * w2 / d` is `w2 * w1
    // / d`, added in the same ensemble order to both elements): summed in
    // the upper triangle only (`upper[lo * m + hi]`), then mirrored.
    let mut upper = vec![0.0; m * m];
    for a in 0..rows.used.len() {
        cells.clear();
        for r in &rows.rows[rows.row_start[a]..rows.row_start[a + 1]] {
            upper[r.cell * m + r.cell] += r.w2;
            match cells.iter_mut().find(|(c, _)| *c == r.cell) {
                Some((_, w)) => *w -= r.w2,
                None => cells.push((r.cell, -r.w2)),
            }
        }
        let d = pkg.d[a];
        for (i, &(c1, w1)) in cells.iter().enumerate() {
            a_dg[c1] += w1 * pkg.dinv_g[a];
            for &(c2, w2) in &cells[i..] {
                upper[c1.min(c2) * m + c1.max(c2)] -= w1 * w2 / d;
            }
        }
    }
    let mut s = Mat::<f64>::zeros(m, m);
    for k1 in 0..m {
        for k2 in 0..m {
            let bins = upper[k1.min(k2) * m + k1.max(k2)];
            s[(k1, k2)] = bins + pkg.sm_c * a_dg[k1] * a_dg[k2];
        }
    }
    for &(k, coef) in extra.smooth {
        for (a, ca) in coef.iter().enumerate() {
            for (b, cb) in coef.iter().enumerate() {
                s[(k + a, k + b)] += extra.w_s2 * ca * cb;
            }
        }
    }
    for &(c, w2, _, _) in extra.refs {
        s[(c, c)] += w2;
    }
    if extra.w_rel2 > 0.0 {
        let f = extra.w_rel2 / (m * m) as f64;
        for k1 in 0..m {
            for k2 in 0..m {
                s[(k1, k2)] += f;
            }
        }
    }
    s
}

impl System {
    pub(crate) fn new(
        cast: &Cast,
        mask: &Mask,
        cfg: &InversionConfig,
    ) -> Result<Self, InversionError> {
        let dz_m = checked_dz_m(cast, mask, cfg)?;
        let w_bin2 = cfg.bin_sigma_m_s.powi(-2);
        let w_bt2 = cfg.bottom_track_sigma_m_s.powi(-2);
        let (kmin, m) = cell_range(cast, mask, dz_m)?;
        let rows = bin_rows(cast, mask, cfg, kmin, dz_m);
        let dt = ensemble_durations_s(cast, &rows.used)?;
        let w_g2 = if cast.ship_displacement.is_some() {
            cfg.barotropic_sigma_m.powi(-2)
        } else {
            0.0
        };
        let pkg = package_block(&rows, &dt, w_bt2, w_g2);
        let refs = reference_rows(cast, kmin, m, dz_m);
        let any_bt = rows.bt.iter().any(|&b| b);
        let referencing = if w_g2 > 0.0 {
            Referencing::Navigation {
                bottom_track: any_bt,
            }
        } else if any_bt {
            Referencing::BottomTrack
        } else if !refs.is_empty() {
            Referencing::Reference
        } else {
            Referencing::Relative
        };
        let mut bins_per_cell = vec![0usize; m];
        for r in &rows.rows {
            bins_per_cell[r.cell] += 1;
        }
        let min_bins = min_count(&bins_per_cell, cfg.gap_min_fraction);
        let smooth = smoothness_rows(m, &gap_runs(&bins_per_cell, min_bins));
        let extra = CellRows {
            smooth: &smooth,
            w_s2: cfg.smoothness_sigma_m_s.powi(-2),
            refs: &refs,
            w_rel2: if referencing == Referencing::Relative {
                w_bin2
            } else {
                0.0
            },
        };
        let f = factorise(&reduced_matrix(m, &rows, &pkg, &extra), cfg.min_rcond)?;
        let (w_s2, w_rel2) = (extra.w_s2, extra.w_rel2);
        Ok(System {
            dz_m,
            k0: kmin,
            m,
            used: rows.used,
            dt,
            d: pkg.d,
            rows: rows.rows,
            uv: rows.uv,
            row_start: rows.row_start,
            bt: rows.bt,
            w_bt2,
            w_g2,
            dinv_g: pkg.dinv_g,
            sm_c: pkg.sm_c,
            refs,
            llt: f.llt,
            s_inv: f.s_inv,
            referencing,
            rcond: f.rcond,
            min_pivot: f.min_pivot,
            w_s2,
            smooth,
            w_rel2,
            gap_min_fraction: cfg.gap_min_fraction,
        })
    }

    /// Depth of the centre of local cell `k`, metres.
    pub(crate) fn cell_depth_m(&self, k: usize) -> f64 {
        (self.k0 as f64 + k as f64 + 0.5) * self.dz_m
    }

    /// `M^-1 v` in place, with `M = D + w g g^T`.
    pub(crate) fn apply_m_inv(&self, v: &mut [f64]) {
        let dot: f64 = self.dinv_g.iter().zip(v.iter()).map(|(a, b)| a * b).sum();
        for ((x, d), h) in v.iter_mut().zip(&self.d).zip(&self.dinv_g) {
            *x = *x / d - self.sm_c * h * dot;
        }
    }

    /// `(Apx x)_i = -sum over bins of i of w x_cell`, for `N` vectors `x` in
    /// one pass over the rows.
    pub(crate) fn apx<const N: usize>(&self, x: [&[f64]; N], mut out: [&mut [f64]; N]) {
        for a in 0..self.row_start.len() - 1 {
            let mut s = [0.0; N];
            for r in &self.rows[self.row_start[a]..self.row_start[a + 1]] {
                for (s, x) in s.iter_mut().zip(&x) {
                    *s += r.w2 * x[r.cell];
                }
            }
            for (o, s) in out.iter_mut().zip(s) {
                o[a] = -s;
            }
        }
    }

    /// `(Axp q)_k`, for `N` vectors `q` in one pass over the rows.
    pub(crate) fn axp<const N: usize>(&self, q: [&[f64]; N], mut out: [&mut [f64]; N]) {
        out.iter_mut().for_each(|o| o.fill(0.0));
        for r in &self.rows {
            for (o, q) in out.iter_mut().zip(&q) {
                o[r.cell] -= r.w2 * q[r.ens];
            }
        }
    }
}

/// Rotated velocities of every bin row and bottom-track value.
pub(crate) struct Data {
    pub u: Vec<f64>,
    pub v: Vec<f64>,
    pub bt_u: Vec<f64>,
    pub bt_v: Vec<f64>,
}

impl Data {
    pub(crate) fn new(cast: &Cast, sys: &System, deltas: &Deltas) -> Self {
        let mut u = Vec::with_capacity(sys.rows.len());
        let mut v = Vec::with_capacity(sys.rows.len());
        let cs = |i: usize, looking: Looking| {
            let d = deltas.get(i, looking).to_radians();
            (d.cos(), d.sin())
        };
        let mut last: Option<(usize, Looking, f64, f64)> = None;
        for (r, &(bu, bv)) in sys.rows.iter().zip(&sys.uv) {
            let i = sys.used[r.ens];
            let (c, s) = match last {
                Some((li, ll, c, s)) if li == i && ll == r.looking => (c, s),
                _ => {
                    let (c, s) = cs(i, r.looking);
                    last = Some((i, r.looking, c, s));
                    (c, s)
                }
            };
            let (bu, bv) = rotate(bu, bv, c, s);
            u.push(bu);
            v.push(bv);
        }
        let mut bt_u = vec![0.0; sys.used.len()];
        let mut bt_v = vec![0.0; sys.used.len()];
        for (a, &i) in sys.used.iter().enumerate() {
            if sys.bt[a]
                && let Some(bt) = cast.ensembles[i].down.as_ref().and_then(|h| h.bottom_track)
            {
                let (c, s) = cs(i, Looking::Down);
                (bt_u[a], bt_v[a]) = rotate(bt.u_m_s, bt.v_m_s, c, s);
            }
        }
        Data { u, v, bt_u, bt_v }
    }
}

/// One component's solution.
struct Component {
    x: Vec<f64>,
    p: Vec<f64>,
}

/// The east and north solutions. The two problems share the design and the
/// weights, so each pass over the rows serves both (each component's sums
/// in the same order as alone).
fn solve_components(sys: &System, data: &Data, (dx, dy): (f64, f64)) -> (Component, Component) {
    let (n, m) = (sys.used.len(), sys.m);
    let (mut bxu, mut bxv) = (vec![0.0; m], vec![0.0; m]);
    let (mut bpu, mut bpv) = (vec![0.0; n], vec![0.0; n]);
    for ((r, &u), &v) in sys.rows.iter().zip(&data.u).zip(&data.v) {
        bxu[r.cell] += r.w2 * u;
        bxv[r.cell] += r.w2 * v;
        bpu[r.ens] -= r.w2 * u;
        bpv[r.ens] -= r.w2 * v;
    }
    for a in 0..n {
        if sys.bt[a] {
            bpu[a] -= sys.w_bt2 * data.bt_u[a];
            bpv[a] -= sys.w_bt2 * data.bt_v[a];
        }
        bpu[a] += sys.w_g2 * sys.dt[a] * dx;
        bpv[a] += sys.w_g2 * sys.dt[a] * dy;
    }
    for &(c, w2, u, v) in &sys.refs {
        bxu[c] += w2 * u;
        bxv[c] += w2 * v;
    }
    // r = bx - Axp M^-1 bp, both columns solved at once.
    let (mut mbu, mut mbv) = (bpu.clone(), bpv.clone());
    sys.apply_m_inv(&mut mbu);
    sys.apply_m_inv(&mut mbv);
    let (mut tu, mut tv) = (vec![0.0; m], vec![0.0; m]);
    sys.axp([&mbu, &mbv], [&mut tu, &mut tv]);
    let solve = |b: &[f64], t: &[f64]| {
        let mut rhs = Mat::<f64>::from_fn(m, 1, |k, _| b[k] - t[k]);
        sys.llt.solve_in_place(rhs.as_mut());
        rhs.col_as_slice(0).to_vec()
    };
    let (xu, xv) = (solve(&bxu, &tu), solve(&bxv, &tv));
    // p = M^-1 (bp - Apx x)
    let (mut pu, mut pv) = (vec![0.0; n], vec![0.0; n]);
    sys.apx([&xu, &xv], [&mut pu, &mut pv]);
    for (p, b) in [(&mut pu, &bpu), (&mut pv, &bpv)] {
        for (pi, b) in p.iter_mut().zip(b) {
            *pi = b - *pi;
        }
        sys.apply_m_inv(p);
    }
    (Component { x: xu, p: pu }, Component { x: xv, p: pv })
}

/// Per-cell accumulator for the down/up profiles and the shear method's
/// cell-mean shears: weighted sums (`w` the
/// rows' weights) for the mean, and sums in `w^2` for its standard error.
#[derive(Clone, Copy, Default)]
pub(crate) struct Acc {
    pub n: usize,
    sw: f64,
    su: f64,
    sv: f64,
    sw2: f64,
    sw2u: f64,
    sw2v: f64,
    sw2uu: f64,
    sw2vv: f64,
}

impl Acc {
    pub(crate) fn add(&mut self, w: f64, u: f64, v: f64) {
        let w2 = w * w;
        self.n += 1;
        self.sw += w;
        self.su += w * u;
        self.sv += w * v;
        self.sw2 += w2;
        self.sw2u += w2 * u;
        self.sw2v += w2 * v;
        self.sw2uu += w2 * u * u;
        self.sw2vv += w2 * v * v;
    }

    /// Weighted mean and its standard error (the sandwich estimate
    /// `sqrt(n / (n - 1) sum w^2 (x - mean)^2) / sum w`; for equal weights
    /// the standard error of the mean).
    pub(crate) fn mean(&self) -> ((f64, f64), (f64, f64)) {
        let (mu, mv) = (self.su / self.sw, self.sv / self.sw);
        let n = self.n as f64;
        let dev = |s2x: f64, s2xx: f64, m: f64| {
            let ss = (s2xx - 2.0 * m * s2x + m * m * self.sw2).max(0.0);
            (n / (n - 1.0) * ss).sqrt() / self.sw
        };
        (
            (mu, mv),
            (
                dev(self.sw2u, self.sw2uu, mu),
                dev(self.sw2v, self.sw2vv, mv),
            ),
        )
    }
}

/// The residuals of a solution, row kind by row kind.
struct Residuals {
    /// Every bin row's (u, v) residual (empty when not asked for).
    bins: Vec<(f64, f64)>,
    /// Sum of squares over the bin rows (both components), (m/s)^2.
    bin_ss: f64,
    /// Sum of squares over the bottom-track rows, and their count.
    bt_ss: f64,
    n_bt: usize,
    /// Sums of the bottom-track residuals (u, v), m/s.
    bt_sum: (f64, f64),
    /// The barotropic residual (east, north), metres, with navigation.
    baro: Option<(f64, f64)>,
    /// Sums of squares over the reference and smoothness rows.
    ref_ss: f64,
    smooth_ss: f64,
    /// The weighted residual sum of squares of the east and north problems.
    chi2_uv: [f64; 2],
}

fn residuals(
    sys: &System,
    data: &Data,
    cu: &Component,
    cv: &Component,
    (dx, dy): (f64, f64),
    keep_bins: bool,
) -> Residuals {
    let mut bins = Vec::with_capacity(if keep_bins { sys.rows.len() } else { 0 });
    // The east and north problems share the design and the weights: each
    // has its own residual chi-square, over half the degrees of freedom;
    // their sum is the inversion's.
    let mut chi2_uv = [0.0f64; 2];
    let mut bin_ss = 0.0;
    for ((r, u), v) in sys.rows.iter().zip(&data.u).zip(&data.v) {
        let ru = cu.x[r.cell] - cu.p[r.ens] - u;
        let rv = cv.x[r.cell] - cv.p[r.ens] - v;
        if keep_bins {
            bins.push((ru, rv));
        }
        bin_ss += ru * ru + rv * rv;
        chi2_uv[0] += r.w2 * ru * ru;
        chi2_uv[1] += r.w2 * rv * rv;
    }
    let mut bt_ss = 0.0;
    let (mut bt_su, mut bt_sv) = (0.0, 0.0);
    let mut n_bt = 0;
    for a in 0..sys.used.len() {
        if sys.bt[a] {
            let ru = cu.p[a] + data.bt_u[a];
            let rv = cv.p[a] + data.bt_v[a];
            bt_ss += ru * ru + rv * rv;
            chi2_uv[0] += sys.w_bt2 * ru * ru;
            chi2_uv[1] += sys.w_bt2 * rv * rv;
            bt_su += ru;
            bt_sv += rv;
            n_bt += 1;
        }
    }
    let baro = (sys.w_g2 > 0.0).then(|| {
        let ru = sys.dt.iter().zip(&cu.p).map(|(t, p)| t * p).sum::<f64>() - dx;
        let rv = sys.dt.iter().zip(&cv.p).map(|(t, p)| t * p).sum::<f64>() - dy;
        (ru, rv)
    });
    if let Some((ru, rv)) = baro {
        chi2_uv[0] += sys.w_g2 * ru * ru;
        chi2_uv[1] += sys.w_g2 * rv * rv;
    }
    let mut ref_ss = 0.0;
    for &(c, w2, u, v) in &sys.refs {
        let ru = cu.x[c] - u;
        let rv = cv.x[c] - v;
        ref_ss += ru * ru + rv * rv;
        chi2_uv[0] += w2 * ru * ru;
        chi2_uv[1] += w2 * rv * rv;
    }
    let mut smooth_ss = 0.0;
    for &(k, coef) in &sys.smooth {
        for (c2, x) in chi2_uv.iter_mut().zip([&cu.x, &cv.x]) {
            let s: f64 = coef.iter().zip(&x[k..]).map(|(c, x)| c * x).sum();
            smooth_ss += s * s;
            *c2 += sys.w_s2 * s * s;
        }
    }
    if sys.w_rel2 > 0.0 {
        for (c2, x) in chi2_uv.iter_mut().zip([&cu.x, &cv.x]) {
            let mean = x.iter().sum::<f64>() / sys.m as f64;
            *c2 += sys.w_rel2 * mean * mean;
        }
    }
    Residuals {
        bins,
        bin_ss,
        bt_ss,
        n_bt,
        bt_sum: (bt_su, bt_sv),
        baro,
        ref_ss,
        smooth_ss,
        chi2_uv,
    }
}

impl Residuals {
    /// The chi-square per degree of freedom, and the factors (east, north)
    /// the profile errors are scaled by.
    fn chi2_scale(&self, sys: &System) -> (f64, [f64; 2]) {
        let n_rows = 2 * (sys.rows.len() + self.n_bt + sys.refs.len() + sys.smooth.len())
            + if self.baro.is_some() { 2 } else { 0 };
        let n_unknowns = 2 * (sys.m + sys.used.len());
        let dof = n_rows.saturating_sub(n_unknowns).max(1);
        let chi2 = self.chi2_uv[0] + self.chi2_uv[1];
        let half_dof = (dof as f64 / 2.0).max(1.0);
        (
            chi2 / dof as f64,
            self.chi2_uv.map(|c| (c / half_dof).max(1e-30).sqrt()),
        )
    }
}

/// Consecutive used ensembles per block of [`block_variances`]: about two
/// minutes of pings, as the own-evidence fit's blocks
/// (`ConsistencyConfig::block_ensembles`).
const ERROR_BLOCK_ENSEMBLES: usize = 100;

/// The ocean profile's variance per cell (east, north) by a sandwich whose
/// scores are summed over blocks of [`ERROR_BLOCK_ENSEMBLES`] consecutive
/// ensembles (their bin and bottom-track rows; the navigation, smoothness
/// and reference rows are the prior the blocks share). The formal error,
/// `S^-1` scaled by the residual chi-square, takes every bin as an
/// independent sample of noise; the bins of nearby pings see the same
/// water and the same package motion, and the down-cast and up-cast pass
/// each depth minutes apart, so on a real cast their errors are not
/// independent and the formal error is several times too small
/// (`docs/validation.md`, "The inversion's stated error"). Block `b`'s
/// scores are `g_x` (bins: `w r` in their cells, `r = x - p - u` the
/// row's residual) and `g_p` (per ensemble: `-w r` over its bins plus
/// `w_bt (p + u_bt)`); its influence on the ocean unknowns is
/// `S^-1 (g_x - Axp M^-1 g_p)`, and the variance is `G / (G - 1)` times the
/// sum of the influences' squares over the `G` blocks. `None` for fewer
/// than 3 blocks.
fn block_variances(sys: &System, data: &Data, comps: [&Component; 2]) -> Option<[Vec<f64>; 2]> {
    let (n, m) = (sys.used.len(), sys.m);
    let g = n.div_ceil(ERROR_BLOCK_ENSEMBLES);
    if g < 3 {
        return None;
    }
    // M^-1 = D^-1 - sm_c (D^-1 g)(D^-1 g)^T: the block's own ensembles
    // through D^-1, and the barotropic row's coupling through the one
    // vector Axp D^-1 g.
    let mut axp_dinv_g = vec![0.0; m];
    sys.axp([&sys.dinv_g], [&mut axp_dinv_g]);
    let mut out = [vec![0.0; m], vec![0.0; m]];
    let (mut gx, mut infl) = (vec![0.0; m], vec![0.0; m]);
    for (c, comp) in comps.iter().enumerate() {
        let obs = if c == 0 { &data.u } else { &data.v };
        let bt = if c == 0 { &data.bt_u } else { &data.bt_v };
        for b in 0..g {
            let ens = b * ERROR_BLOCK_ENSEMBLES..((b + 1) * ERROR_BLOCK_ENSEMBLES).min(n);
            gx.fill(0.0);
            let mut g_dinv_gp = 0.0; // (D^-1 g) . g_p
            for a in ens {
                let rows = sys.row_start[a]..sys.row_start[a + 1];
                let mut gp = 0.0;
                for (r, o) in sys.rows[rows.clone()].iter().zip(&obs[rows.clone()]) {
                    let res = comp.x[r.cell] - comp.p[a] - o;
                    gx[r.cell] += r.w2 * res;
                    gp -= r.w2 * res;
                }
                if sys.bt[a] {
                    gp += sys.w_bt2 * (comp.p[a] + bt[a]);
                }
                g_dinv_gp += sys.dinv_g[a] * gp;
                // - Axp D^-1 g_p: Axp is minus the bins' weights.
                let q = gp / sys.d[a];
                for r in &sys.rows[rows] {
                    gx[r.cell] += r.w2 * q;
                }
            }
            // + sm_c (D^-1 g . g_p) Axp D^-1 g.
            for (x, v) in gx.iter_mut().zip(&axp_dinv_g) {
                *x += sys.sm_c * g_dinv_gp * v;
            }
            // S^-1 (g_x - Axp M^-1 g_p).
            for (k, v) in infl.iter_mut().enumerate() {
                *v = (0..m).map(|l| sys.s_inv[(k, l)] * gx[l]).sum();
            }
            for (o, v) in out[c].iter_mut().zip(&infl) {
                *o += v * v;
            }
        }
    }
    let f = g as f64 / (g as f64 - 1.0);
    for o in out.iter_mut() {
        o.iter_mut().for_each(|v| *v *= f);
    }
    Some(out)
}

/// The combined, down- and up-cast profiles of a solution, and the mean
/// and RMS of down minus up over the cells both have (m/s).
struct SolvedProfiles {
    combined: Profile,
    down: Profile,
    up: Profile,
    down_up_mean_m_s: Option<(f64, f64)>,
    down_up_rms_m_s: Option<f64>,
}

fn profiles(
    sys: &System,
    data: &Data,
    cu: &Component,
    cv: &Component,
    [scale_u, scale_v]: [f64; 2],
) -> SolvedProfiles {
    let mut combined = Profile::with_capacity(sys.m);
    let mut acc_d = vec![Acc::default(); sys.m];
    let mut acc_u = vec![Acc::default(); sys.m];
    for ((r, u), v) in sys.rows.iter().zip(&data.u).zip(&data.v) {
        let acc = if r.down_cast {
            &mut acc_d[r.cell]
        } else {
            &mut acc_u[r.cell]
        };
        acc.add(r.w2, u + cu.p[r.ens], v + cv.p[r.ens]);
    }
    let mut counts = vec![0usize; sys.m];
    for r in &sys.rows {
        counts[r.cell] += 1;
    }
    let blocks = block_variances(sys, data, [cu, cv]);
    for (k, &count) in counts.iter().enumerate() {
        let e = sys.s_inv[(k, k)].max(0.0).sqrt();
        let block = |c: usize| blocks.as_ref().map_or(0.0, |b| b[c][k].sqrt());
        combined.push(
            sys.cell_depth_m(k),
            cu.x[k],
            cv.x[k],
            (scale_u * e).max(block(0)),
            (scale_v * e).max(block(1)),
            count,
        );
    }
    let half = |acc: &[Acc]| {
        let mut p = Profile::with_capacity(sys.m);
        for (k, a) in acc.iter().enumerate() {
            if a.n == 0 {
                continue;
            }
            let ((mu, mv), (eu, ev)) = a.mean();
            let (eu, ev) = if a.n >= 2 {
                (eu, ev)
            } else {
                (combined.u_err_m_s[k], combined.v_err_m_s[k])
            };
            p.push(sys.cell_depth_m(k), mu, mv, eu, ev, a.n);
        }
        p
    };
    let down = half(&acc_d);
    let up = half(&acc_u);
    let (mut du_sum, mut dv_sum, mut dd_ss, mut n_du) = (0.0, 0.0, 0.0, 0usize);
    for (a, b) in acc_d.iter().zip(&acc_u) {
        if a.n > 0 && b.n > 0 {
            let (((ua, va), _), ((ub, vb), _)) = (a.mean(), b.mean());
            du_sum += ua - ub;
            dv_sum += va - vb;
            dd_ss += (ua - ub).powi(2) + (va - vb).powi(2);
            n_du += 1;
        }
    }
    let n_du_f = n_du as f64;
    SolvedProfiles {
        combined,
        down,
        up,
        down_up_mean_m_s: (n_du > 0).then(|| (du_sum / n_du_f, dv_sum / n_du_f)),
        down_up_rms_m_s: rms(dd_ss, n_du),
    }
}

/// The RMS over both components of `n` rows with sum of squares `ss`.
fn rms(ss: f64, n: usize) -> Option<f64> {
    (n > 0).then(|| (ss / (2 * n) as f64).sqrt())
}

/// The two components solved for a fixed editing outcome and heading
/// changes, with their data and residuals.
struct Solved {
    data: Data,
    cu: Component,
    cv: Component,
    res: Residuals,
}

fn solve_both(
    cast: &Cast,
    sys: &System,
    deltas: &Deltas,
    keep_bins: bool,
) -> Result<Solved, InversionError> {
    let data = Data::new(cast, sys, deltas);
    let disp = cast
        .ship_displacement
        .map_or((0.0, 0.0), |s| (s.east_m, s.north_m));
    let (cu, cv) = solve_components(sys, &data, disp);
    if cu
        .x
        .iter()
        .chain(&cv.x)
        .chain(&cu.p)
        .chain(&cv.p)
        .any(|x| !x.is_finite())
    {
        return Err(InversionError::NotFinite { what: "solution" });
    }
    let res = residuals(sys, &data, &cu, &cv, disp, keep_bins);
    Ok(Solved { data, cu, cv, res })
}

/// The chi-square per degree of freedom of the inversion for a fixed
/// editing outcome and heading changes, and every bin's residual (u, v),
/// m/s, in the order of `sys.rows`: [`solve`] without the profiles.
pub(crate) fn misfit(
    cast: &Cast,
    sys: &System,
    deltas: &Deltas,
) -> Result<(f64, Vec<(f64, f64)>), InversionError> {
    let res = solve_both(cast, sys, deltas, true)?.res;
    let (chi2_per_dof, _) = res.chi2_scale(sys);
    Ok((chi2_per_dof, res.bins))
}

/// [`misfit`]'s chi-square per degree of freedom alone (no residual is
/// kept).
pub(crate) fn misfit_chi2(
    cast: &Cast,
    sys: &System,
    deltas: &Deltas,
) -> Result<f64, InversionError> {
    Ok(solve_both(cast, sys, deltas, false)?.res.chi2_scale(sys).0)
}

/// The inversion for a fixed editing outcome and heading changes.
pub(crate) fn solve(
    cast: &Cast,
    sys: &System,
    deltas: &Deltas,
) -> Result<InversionSolution, InversionError> {
    let Solved { data, cu, cv, res } = solve_both(cast, sys, deltas, false)?;
    let (chi2_per_dof, scale) = res.chi2_scale(sys);
    let p = profiles(sys, &data, &cu, &cv, scale);
    let n_bt = res.n_bt;
    let diagnostics = InversionDiagnostics {
        n_cells: sys.m,
        n_ensembles: sys.used.len(),
        n_bin_rows: sys.rows.len(),
        n_bottom_track_rows: n_bt,
        n_reference_rows: sys.refs.len(),
        referencing: sys.referencing,
        rcond: sys.rcond,
        min_pivot: sys.min_pivot,
        bin_residual_rms_m_s: rms(res.bin_ss, sys.rows.len()).unwrap_or(0.0),
        bottom_track_residual_rms_m_s: rms(res.bt_ss, n_bt),
        bottom_track_residual_mean_m_s: (n_bt > 0)
            .then(|| (res.bt_sum.0 / n_bt as f64, res.bt_sum.1 / n_bt as f64)),
        barotropic_residual_m: res.baro,
        reference_residual_rms_m_s: rms(res.ref_ss, sys.refs.len()),
        smoothness_residual_rms_m_s: rms(res.smooth_ss, sys.smooth.len()),
        down_up_mean_m_s: p.down_up_mean_m_s,
        down_up_rms_m_s: p.down_up_rms_m_s,
        chi2_per_dof,
    };
    let package = PackageVelocity {
        ensemble: sys.used.clone(),
        u_m_s: cu.p,
        v_m_s: cv.p,
    };
    Ok(InversionSolution {
        combined: p.combined,
        down: p.down,
        up: p.up,
        package,
        diagnostics,
    })
}

/// The inversion for a fixed editing outcome: the "full reprocess" of one
/// set of heading changes.
pub fn invert(
    cast: &Cast,
    mask: &Mask,
    deltas: &Deltas,
    cfg: &InversionConfig,
) -> Result<InversionSolution, InversionError> {
    let sys = System::new(cast, mask, cfg)?;
    solve(cast, &sys, deltas)
}
