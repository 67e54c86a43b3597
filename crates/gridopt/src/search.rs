//! The seed's method: per-cast (A, B) error fields, a running mean over
//! neighbouring casts within instrument groups, and the minimum of each
//! smoothed field, refined below the grid spacing with an uncertainty and
//! flags for ill-defined minima.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::response::{HarmonicResponse, RotationSeries, SinusoidBasis};

/// How well a corrected LADCP cast agrees with the SADCP (SADCP - LADCP).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Comparison {
    /// Mean magnitude of the vector difference, m/s (the seed's criterion).
    pub mean_magnitude_m_s: f64,
    /// Mean u difference, m/s.
    pub mean_du_m_s: f64,
    /// Mean v difference, m/s.
    pub mean_dv_m_s: f64,
    /// RMS u difference, m/s.
    pub rms_du_m_s: f64,
    /// RMS v difference, m/s.
    pub rms_dv_m_s: f64,
    /// Depth cells compared.
    pub n_compared: usize,
}

/// The criterion of one cast: the profile cells `y` of its
/// [`HarmonicResponse`] (in that response's layout) against the SADCP.
pub trait Objective: Send + Sync {
    /// The criterion in m/s. It runs once per candidate: it must not
    /// allocate beyond growing `work`, a buffer the caller keeps per thread
    /// and shares between casts (so its contents on entry are arbitrary).
    fn cost(&self, y: &[f64], work: &mut Vec<f64>) -> f64;
    /// All comparison statistics for `y`.
    fn compare(&self, y: &[f64]) -> Comparison;
    /// The difference vectors `(du, dv)` of the compared cells for `y`, one
    /// sequence per profile in depth order, for their vertical correlation.
    /// The default (no sequences) treats the cells as independent.
    fn residuals(&self, _y: &[f64]) -> Vec<Vec<(f64, f64)>> {
        Vec::new()
    }
}

/// Effective number of independent cells among `n` compared cells whose
/// difference sequences are `seqs`: `n (1 - rho) / (1 + rho)`, with `rho` the
/// lag-one autocorrelation of the differences along depth (an AR(1) model;
/// pooled over both components and all sequences, each sequence's mean
/// removed), clamped to `[0, 0.95]`. Without sequences: `n`.
pub(crate) fn effective_cells(n: usize, seqs: &[Vec<(f64, f64)>]) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for seq in seqs.iter().filter(|s| s.len() > 2) {
        let m = seq.len() as f64;
        let (mu, mv) = seq
            .iter()
            .fold((0.0, 0.0), |(a, b), (u, v)| (a + u / m, b + v / m));
        for w in seq.windows(2) {
            num += (w[0].0 - mu) * (w[1].0 - mu) + (w[0].1 - mv) * (w[1].1 - mv);
        }
        for (u, v) in seq {
            den += (u - mu).powi(2) + (v - mv).powi(2);
        }
    }
    if den <= 0.0 {
        return n as f64;
    }
    let rho = (num / den).clamp(0.0, 0.95);
    n as f64 * (1.0 - rho) / (1.0 + rho)
}

/// One cast as the search sees it.
pub struct CastProblem {
    /// Cast identifier.
    pub id: String,
    /// Instrument group: the running mean never crosses groups.
    pub group: String,
    /// Declination added to every heading, degrees east.
    pub declination_deg: f64,
    /// Root-mean-square horizontal speed of the water relative to the
    /// package over the compared ensembles, m/s: a heading error `d` makes a
    /// velocity error of about `d * speed`, so without flow there is nothing
    /// to see.
    pub flow_m_s: f64,
    /// Fraction of 30-degree heading sectors that hold at least 2 % of the
    /// cast's ensembles (1 = all twelve).
    pub heading_coverage: f64,
    /// The earth's horizontal field intensity at the cast (IGRF at its
    /// position and start), nT; `None` where it is not known. The exact
    /// and field models take `r = S / H` from it.
    pub horizontal_nt: Option<f64>,
    /// Linear response and criterion; `None` when the cast has no SADCP
    /// comparison (it is flagged, and gets a correction only from its
    /// neighbours or a cruise-wide model).
    pub compared: Option<(HarmonicResponse, Box<dyn Objective>)>,
    /// The correction under which the cast's own pings agree best, without
    /// the SADCP ([`ladcp_shear::fit_consistency`]); `None` where it was not
    /// fitted or has no minimum.
    pub consistency: Option<ladcp_shear::ConsistencyFit>,
    /// Why the cast's own fit was tried and gave nothing (no curvature, an
    /// inversion that failed at a design point), in words for its log;
    /// `None` where it was fitted or not tried.
    pub consistency_error: Option<String>,
}

/// Reused buffers of one worker thread: a search allocates nothing per candidate.
#[derive(Default)]
pub struct Scratch {
    y: Vec<f64>,
    work: Vec<f64>,
    series: RotationSeries,
    bessel: Vec<f64>,
}

/// Fraction of 30-degree heading sectors holding at least 2 % of the headings.
pub fn heading_coverage(heading_deg: &[f64]) -> f64 {
    let mut counts = [0usize; 12];
    for h in heading_deg {
        let k = (h.rem_euclid(360.0) / 30.0) as usize;
        counts[k.min(11)] += 1;
    }
    let need = (0.02 * heading_deg.len() as f64).max(1.0);
    counts.iter().filter(|&&c| c as f64 >= need).count() as f64 / 12.0
}

/// Settings of the search, with the seed's choices as defaults.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SearchConfig {
    /// Smallest A and B on the grid, degrees.
    pub min_deg: f64,
    /// Largest A and B on the grid, degrees (70: every amplitude up to 70 at every phase).
    pub max_deg: f64,
    /// Grid spacing, degrees.
    pub step_deg: f64,
    /// Casts in the centred running mean (odd; shrinks at the ends of a group).
    pub window: usize,
    /// Refine the grid minimum with a continuous minimiser.
    pub refine: bool,
    /// Flag when fewer heading sectors than this fraction are sampled.
    pub min_heading_coverage: f64,
    /// Flag when the flow past the package is below this, m/s.
    pub min_flow_m_s: f64,
    /// Flag when the 1-sigma uncertainty of A or B exceeds this, degrees (a
    /// flat field). Default 0.7: A and B both within 2 degrees at 99 %
    /// (2.8 sigma each). A heading error of 2 degrees makes about 1 cm/s of
    /// velocity error at 0.3 m/s of flow past the package, the accuracy of a
    /// 5-minute shipboard ADCP average. With 1 degree (two sigma), the worse
    /// of A and B misses 2 degrees on about one cast or group in ten by
    /// chance alone (`docs/validation.md`, "Design notes from validation
    /// runs").
    pub max_sigma_deg: f64,
    /// Flag when the ratio of the principal curvatures exceeds this (a valley).
    pub max_curvature_ratio: f64,
    /// Truncation tolerance of the heading series (per coefficient sum).
    pub series_tol: f64,
    /// Combine each cast's correction with the one under which its own
    /// pings agree best (`docs/heading.md`, "The cast's own evidence").
    pub consistency: bool,
    /// Look for breaks in a group's package field (a battery or package
    /// swap) and keep the running mean from crossing them
    /// (`docs/heading.md`, "Breaks in the package field").
    pub detect_breaks: bool,
}

impl Default for SearchConfig {
    fn default() -> Self {
        SearchConfig {
            min_deg: -70.0,
            max_deg: 70.0,
            step_deg: 1.0,
            window: 5,
            refine: true,
            min_heading_coverage: 0.5,
            min_flow_m_s: 0.05,
            max_sigma_deg: 0.7,
            max_curvature_ratio: 25.0,
            series_tol: 1e-12,
            consistency: true,
            detect_breaks: true,
        }
    }
}

impl SearchConfig {
    /// The grid's axis values (the same for A and B).
    pub fn axis(&self) -> Vec<f64> {
        let n = ((self.max_deg - self.min_deg) / self.step_deg).round() as usize + 1;
        (0..n)
            .map(|k| self.min_deg + k as f64 * self.step_deg)
            .collect()
    }
}

/// Why a cast's minimum is not to be trusted.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Flag {
    /// No SADCP comparison for this cast.
    NoComparison,
    /// The package sampled too few headings.
    LowHeadingCoverage,
    /// Too little flow past the package.
    LowFlow,
    /// The smoothed field is flat at its minimum (large uncertainty).
    FlatField,
    /// The smoothed field is a valley: one direction is poorly constrained.
    ValleyField,
    /// The correction improves the smoothed criterion by less than its noise
    /// (`f0 / sqrt(n_eff)`, the scale of `uncertainty`), and (where it was
    /// combined with the cast's own evidence) its own sigma does not tell
    /// it from zero either: the data do not call for it.
    NoContrast,
    /// The minimum lies on the edge of the grid.
    OnGridEdge,
    /// The field model's casts are inconsistent with one field: its
    /// leave-one-cast-out misfit is significantly above one field per
    /// running-mean window's ([`crate::fit()`]).
    InconsistentField,
    /// The model's correction and the one the cast's own pings support
    /// ([`CastProblem::consistency`]) differ by more than their sigmas
    /// allow (chi-square of 2 degrees of freedom above 13.8, a 0.1 %
    /// chance): one of them is wrong, and the sigma is widened to cover
    /// both.
    OwnEvidenceDisagrees,
}

/// An (A, B) error field over the grid, m/s; row = A index, column = B index.
#[derive(Clone, Debug, Serialize)]
pub struct Field {
    /// Axis values, degrees (A rows and B columns).
    pub axis_deg: Vec<f64>,
    /// Values, `axis.len()^2`, row-major (A, B).
    pub values: Vec<f64>,
}

impl Field {
    fn argmin(&self) -> (usize, usize, f64) {
        grid_argmin(&self.values, self.axis_deg.len())
    }
}

/// Row, column and value of the smallest (non-NaN) value of a row-major
/// `n`-column grid.
fn grid_argmin(values: &[f64], n: usize) -> (usize, usize, f64) {
    let (k, v) =
        values.iter().enumerate().fold(
            (0, f64::INFINITY),
            |(bk, bv), (k, &v)| if v < bv { (k, v) } else { (bk, bv) },
        );
    (k / n, k % n, v)
}

/// The search result for one cast.
#[derive(Clone, Debug, Serialize)]
pub struct CastSearch {
    /// Cast identifier.
    pub id: String,
    /// Group.
    pub group: String,
    /// Its own error field, when it has a comparison.
    pub raw: Option<Field>,
    /// The running mean of the fields of its window.
    pub smoothed: Option<Field>,
    /// The casts whose fields went into the running mean (its window,
    /// [`windows`]), as indices into the cruise's cast problems.
    pub window: Vec<usize>,
    /// Grid minimum of the smoothed field, degrees.
    pub grid_min_deg: Option<(f64, f64)>,
    /// The chosen (A, B), degrees: refined minimum of the smoothed field.
    pub a_deg: f64,
    /// See `a_deg`.
    pub b_deg: f64,
    /// 1-sigma uncertainty of A and B, degrees: the larger of the
    /// sandwich estimate (`sigma_sandwich_deg`) and the leave-one-cast-out
    /// one (`sigma_jackknife_deg`), per component; the curvature estimate
    /// (`uncertainty`) when the sandwich cannot be formed.
    pub sigma_deg: Option<(f64, f64)>,
    /// Sandwich (M-estimator) standard errors of A and B, degrees, with the
    /// differences of one cast's cells correlated as the group's casts show
    /// (`sandwich`, `within_cast_correlation`).
    pub sigma_sandwich_deg: Option<(f64, f64)>,
    /// Mean dot product of the unit difference vectors of two different
    /// cells of one cast, pooled over the group's casts at their minima:
    /// 0 for independent cells, 1 when one error vector dominates them all.
    pub within_cast_correlation: f64,
    /// Leave-one-cast-out (jackknife) standard errors of A and B, degrees,
    /// over the casts of the running mean (at least 3).
    pub sigma_jackknife_deg: Option<(f64, f64)>,
    /// The refined minimum of the window without this cast, degrees: its
    /// out-of-sample correction (`None` when the window holds no other
    /// compared cast, or the cast has no comparison).
    pub held_out_deg: Option<(f64, f64)>,
    /// Effective number of independent compared cells in the window, after
    /// the vertical correlation of the differences (`effective_cells`).
    pub effective_cells: f64,
    /// Comparison without correction (declination only).
    pub before: Option<Comparison>,
    /// Comparison with the chosen correction.
    pub after: Option<Comparison>,
    /// Reasons not to trust the minimum; empty when well defined.
    pub flags: Vec<Flag>,
    /// The cast's segment of its group: 0, then one more after each
    /// detected break in the package field (running means stay within one).
    pub segment: usize,
    /// At the first cast after a detected break: the test that found it.
    pub break_before: Option<crate::breaks::BreakTest>,
}

impl CastSearch {
    /// Whether the minimum is well defined (no flags).
    pub fn well_defined(&self) -> bool {
        self.flags.is_empty()
    }
}

impl CastProblem {
    /// The criterion at the first-order correction (A, B), degrees; `None` without comparison.
    pub fn cost(&self, a_deg: f64, b_deg: f64, tol: f64, scratch: &mut Scratch) -> Option<f64> {
        let (resp, obj) = self.compared.as_ref()?;
        scratch
            .series
            .set_sinusoid(a_deg, b_deg, self.declination_deg, tol, &mut scratch.bessel);
        scratch.y.resize(resp.n_out(), 0.0);
        resp.evaluate(&scratch.series, &mut scratch.y);
        Some(obj.cost(&scratch.y, &mut scratch.work))
    }

    /// [`Self::cost`] at the (A, B) of `basis` (the same value bit for bit).
    pub fn cost_basis(&self, basis: &SinusoidBasis, scratch: &mut Scratch) -> Option<f64> {
        let (resp, obj) = self.compared.as_ref()?;
        scratch.series.set_from_basis(basis, self.declination_deg);
        scratch.y.resize(resp.n_out(), 0.0);
        resp.evaluate(&scratch.series, &mut scratch.y);
        Some(obj.cost(&scratch.y, &mut scratch.work))
    }

    /// The compared profile cells under the correction (A, B), degrees.
    pub fn corrected_cells(&self, a_deg: f64, b_deg: f64, tol: f64) -> Option<Vec<f64>> {
        let (resp, _) = self.compared.as_ref()?;
        let series = RotationSeries::sinusoid(a_deg, b_deg, self.declination_deg, tol);
        let mut y = vec![0.0; resp.n_out()];
        resp.evaluate(&series, &mut y);
        Some(y)
    }

    /// The full comparison at (A, B), degrees.
    pub fn compare(&self, a_deg: f64, b_deg: f64, tol: f64) -> Option<Comparison> {
        let y = self.corrected_cells(a_deg, b_deg, tol)?;
        Some(self.compared.as_ref()?.1.compare(&y))
    }
}

/// Every cast's raw error field on the grid, in parallel over casts and rows.
pub(crate) fn raw_fields(casts: &[CastProblem], cfg: &SearchConfig) -> Vec<Option<Field>> {
    let axis = cfg.axis();
    let n = axis.len();
    let jobs: Vec<(usize, usize)> = casts
        .iter()
        .enumerate()
        .filter(|(_, c)| c.compared.is_some())
        .flat_map(|(j, _)| (0..n).map(move |row| (j, row)))
        .collect();
    // The declination-free part of each grid point's series, once for
    // every cast (the Bessel functions are most of a candidate's series).
    let bases: Vec<SinusoidBasis> = (0..n * n)
        .into_par_iter()
        .map(|k| SinusoidBasis::new(axis[k / n], axis[k % n], cfg.series_tol))
        .collect();
    let rows: Vec<(usize, usize, Vec<f64>)> = jobs
        .par_iter()
        .map_init(Scratch::default, |buf, &(j, row)| {
            let vals = bases[row * n..(row + 1) * n]
                .iter()
                .map(|basis| casts[j].cost_basis(basis, buf).unwrap_or(f64::NAN))
                .collect();
            (j, row, vals)
        })
        .collect();
    let mut fields: Vec<Option<Field>> = casts
        .iter()
        .map(|c| {
            c.compared.as_ref().map(|_| Field {
                axis_deg: axis.clone(),
                values: vec![f64::NAN; n * n],
            })
        })
        .collect();
    for (j, row, vals) in rows {
        if let Some(f) = fields[j].as_mut() {
            f.values[row * n..(row + 1) * n].copy_from_slice(&vals);
        }
    }
    fields
}

/// The cruise's compass groups, in the order of their first casts.
pub(crate) fn group_order(casts: &[CastProblem]) -> Vec<&str> {
    let mut groups: Vec<&str> = Vec::new();
    for c in casts {
        if !groups.contains(&c.group.as_str()) {
            groups.push(&c.group);
        }
    }
    groups
}

/// For each cast, the indices of the casts of its running-mean window:
/// centred, `window` wide, within its group and its segment of the group
/// (`segment[k]`, cast `k`'s: a break in the package field ends a
/// segment; station order kept), shrinking at the ends of the segment,
/// and only casts that have a comparison.
pub fn windows(casts: &[CastProblem], segment: &[usize], window: usize) -> Vec<Vec<usize>> {
    let half = window / 2;
    casts
        .iter()
        .enumerate()
        .map(|(j, c)| {
            let group: Vec<usize> = (0..casts.len())
                .filter(|&k| casts[k].group == c.group && segment[k] == segment[j])
                .collect();
            let pos = group.iter().position(|&k| k == j).unwrap_or(0);
            let lo = pos.saturating_sub(half);
            let hi = (pos + half + 1).min(group.len());
            group[lo..hi]
                .iter()
                .copied()
                .filter(|&k| casts[k].compared.is_some())
                .collect()
        })
        .collect()
}

/// Run the seed's search on a cruise: raw fields, running mean, minimum,
/// refinement, uncertainty and flags.
pub fn search(casts: &[CastProblem], cfg: &SearchConfig) -> Vec<CastSearch> {
    let raw = raw_fields(casts, cfg);
    let (segment, break_tests) = crate::breaks::segments(casts, &raw, cfg);
    let wins = windows(casts, &segment, cfg.window);
    let axis = cfg.axis();
    let first: Vec<(CastSearch, Option<Pending>)> = (0..casts.len())
        .into_par_iter()
        .map(|j| search_cast(j, casts, &raw, &wins, &axis, cfg))
        .collect();
    // The within-cast correlation, pooled over each group's casts.
    let mut rho_of: std::collections::HashMap<String, f64> = Default::default();
    for (r, _) in &first {
        rho_of.entry(r.group.clone()).or_insert_with(|| {
            within_cast_correlation(
                first
                    .iter()
                    .filter(|(o, _)| o.group == r.group)
                    .filter_map(|(_, p)| p.as_ref()?.own.as_ref()),
            )
        });
    }
    first
        .into_iter()
        .enumerate()
        .map(|(j, (result, pending))| {
            let rho = rho_of.get(&result.group).copied().unwrap_or(0.0);
            CastSearch {
                segment: segment[j],
                break_before: break_tests[j],
                ..finish(result, pending, rho, cfg)
            }
        })
        .collect()
}

/// Cast `j`'s part of [`search`]: flags from its data, the running-mean
/// field of its window, the refined minimum, the curvature, contrast and
/// jackknife, and what the sandwich needs once the group's within-cast
/// correlation is known (`None`: nothing to fit).
fn search_cast(
    j: usize,
    casts: &[CastProblem],
    raw: &[Option<Field>],
    wins: &[Vec<usize>],
    axis: &[f64],
    cfg: &SearchConfig,
) -> (CastSearch, Option<Pending>) {
    let n = axis.len();
    let cast = &casts[j];
    let win = &wins[j];
    let mut flags = Vec::new();
    if cast.compared.is_none() {
        flags.push(Flag::NoComparison);
    }
    if cast.heading_coverage < cfg.min_heading_coverage {
        flags.push(Flag::LowHeadingCoverage);
    }
    if cast.flow_m_s < cfg.min_flow_m_s {
        flags.push(Flag::LowFlow);
    }
    let smoothed = (!win.is_empty()).then(|| {
        let mut values = vec![0.0; n * n];
        for &k in win {
            if let Some(f) = &raw[k] {
                for (v, x) in values.iter_mut().zip(&f.values) {
                    *v += x / win.len() as f64;
                }
            }
        }
        Field {
            axis_deg: axis.to_vec(),
            values,
        }
    });
    let mut result = CastSearch {
        id: cast.id.clone(),
        group: cast.group.clone(),
        raw: raw[j].clone(),
        smoothed: None,
        window: win.clone(),
        grid_min_deg: None,
        a_deg: 0.0,
        b_deg: 0.0,
        sigma_deg: None,
        sigma_sandwich_deg: None,
        within_cast_correlation: 0.0,
        sigma_jackknife_deg: None,
        held_out_deg: None,
        effective_cells: 0.0,
        before: cast.compare(0.0, 0.0, cfg.series_tol),
        after: None,
        flags,
        segment: 0,
        break_before: None,
    };
    let Some(sm) = smoothed else {
        return (result, None);
    };
    let (ia, ib, fmin) = sm.argmin();
    if !fmin.is_finite() {
        // No finite criterion anywhere: nothing to fit.
        result.flags.push(Flag::NoComparison);
        return (result, None);
    }
    let (ga, gb) = (axis[ia], axis[ib]);
    result.grid_min_deg = Some((ga, gb));
    if ia == 0 || ib == 0 || ia == n - 1 || ib == n - 1 {
        result.flags.push(Flag::OnGridEdge);
    }
    let objective = |a: f64, b: f64, buf: &mut Scratch| -> f64 {
        win.iter()
            .filter_map(|&k| casts[k].cost(a, b, cfg.series_tol, buf))
            .sum::<f64>()
            / win.len() as f64
    };
    let mut buf = Scratch::default();
    let (a, b) = if cfg.refine {
        let lo = cfg.min_deg;
        let hi = cfg.max_deg;
        let f =
            |x: [f64; 2], buf: &mut Scratch| objective(x[0].clamp(lo, hi), x[1].clamp(lo, hi), buf);
        let best = nelder_mead([ga, gb], cfg.step_deg, 1e-6, 400, |x| f(x, &mut buf));
        (best[0].clamp(lo, hi), best[1].clamp(lo, hi))
    } else {
        (ga, gb)
    };
    result.a_deg = a;
    result.b_deg = b;
    // Curvature by central differences, h = one grid step.
    let h = cfg.step_deg;
    let (f0, [faa, fab, fbb]) = hessian(|a, b| objective(a, b, &mut buf), (a, b), (h, h));
    let (mut n_cells, mut seqs) = (0, Vec::new());
    for &k in win {
        if let (Some(y), Some((_, obj))) = (
            casts[k].corrected_cells(a, b, cfg.series_tol),
            &casts[k].compared,
        ) {
            n_cells += obj.compare(&y).n_compared;
            seqs.extend(obj.residuals(&y));
        }
    }
    let n_eff = effective_cells(n_cells, &seqs);
    result.effective_cells = n_eff;
    let f_uncorrected = objective(0.0, 0.0, &mut buf);
    if f_uncorrected - f0 < f0 / n_eff.max(1.0).sqrt() {
        result.flags.push(Flag::NoContrast);
    }
    let (jack, held_out) = jackknife(
        j,
        win,
        raw,
        &sm,
        |skip, a, b, buf| {
            win.iter()
                .filter(|&&k| k != skip)
                .filter_map(|&k| casts[k].cost(a, b, cfg.series_tol, buf))
                .sum::<f64>()
                / (win.len() - 1) as f64
        },
        cfg,
        &mut buf,
    );
    result.sigma_jackknife_deg = jack;
    result.held_out_deg = held_out;
    let with_index: Vec<(usize, Meat)> = win
        .iter()
        .filter_map(|&k| Some((k, meat(&casts[k], a, b, h, cfg.series_tol)?)))
        .collect();
    let own = with_index.iter().find(|(k, _)| *k == j).map(|(_, m)| *m);
    let meats = with_index.into_iter().map(|(_, m)| m).collect();
    result.smoothed = Some(sm);
    result.after = cast.compare(a, b, cfg.series_tol);
    let pending = Pending {
        hessian: [faa, fab, fbb],
        f0,
        n_eff,
        n_window: win.len(),
        meats,
        own,
    };
    (result, Some(pending))
}

/// The uncertainty and the flags that depend on it, once the group's
/// within-cast correlation `rho` is known.
fn finish(
    mut result: CastSearch,
    pending: Option<Pending>,
    rho: f64,
    cfg: &SearchConfig,
) -> CastSearch {
    let Some(p) = pending else {
        return result;
    };
    result.within_cast_correlation = rho;
    let [faa, fab, fbb] = p.hessian;
    result.sigma_sandwich_deg = sandwich(p.hessian, &p.meats, p.n_window, rho);
    let (ja, jb) = result.sigma_jackknife_deg.unwrap_or((0.0, 0.0));
    match uncertainty(faa, fbb, fab, p.f0, p.n_eff) {
        Some((ca, cb, ratio)) => {
            let (sa, sb) = result.sigma_sandwich_deg.unwrap_or((ca, cb));
            let (sa, sb) = (sa.max(ja), sb.max(jb));
            result.sigma_deg = Some((sa, sb));
            if sa.max(sb) > cfg.max_sigma_deg {
                result.flags.push(Flag::FlatField);
            }
            if ratio > cfg.max_curvature_ratio {
                result.flags.push(Flag::ValleyField);
            }
        }
        None => result.flags.push(Flag::FlatField),
    }
    result
}

/// The value of `f` at `(a, b)` and its Hessian there (aa, ab, bb), by
/// central differences with steps `(ha, hb)`.
pub(crate) fn hessian(
    mut f: impl FnMut(f64, f64) -> f64,
    (a, b): (f64, f64),
    (ha, hb): (f64, f64),
) -> (f64, [f64; 3]) {
    let f0 = f(a, b);
    let faa = (f(a + ha, b) - 2.0 * f0 + f(a - ha, b)) / (ha * ha);
    let fbb = (f(a, b + hb) - 2.0 * f0 + f(a, b - hb)) / (hb * hb);
    let fab = (f(a + ha, b + hb) - f(a + ha, b - hb) - f(a - ha, b + hb) + f(a - ha, b - hb))
        / (4.0 * ha * hb);
    (f0, [faa, fab, fbb])
}

/// A value of A and one of B, degrees.
type Pair = (f64, f64);

/// What the second pass of [`search`] needs of one cast's window.
struct Pending {
    /// Hessian of the smoothed criterion at the minimum: aa, ab, bb.
    hessian: [f64; 3],
    f0: f64,
    n_eff: f64,
    n_window: usize,
    /// Every compared cast of the window, at the window's minimum.
    meats: Vec<Meat>,
    /// The cast itself, at its window's minimum (for the pooled correlation).
    own: Option<Meat>,
}

/// One cast's share of the sandwich covariance at a correction `x`: with
/// `d_k` the SADCP - LADCP difference of compared cell `k`,
/// `u_k = d_k / |d_k|` and `D_k = dd_k / dx` (2 x 2, by central
/// differences), the gradient of the cast's criterion `mean_k |d_k|` is
/// `mean_k g_k`, `g_k = D_k^T u_k`.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Meat {
    /// Compared cells.
    pub n: f64,
    /// `sum_k g_k g_k^T`: aa, ab, bb.
    pub gg: [f64; 3],
    /// `sum_k D_k^T D_k`: aa, ab, bb.
    pub dd: [f64; 3],
    /// `sum_k D_k`: the A column and the B column, each (u, v).
    pub sum_d: [[f64; 2]; 2],
    /// `|sum_k u_k|^2`.
    pub sum_u2: f64,
}

/// The [`Meat`] of `cast` at (A, B) = (`a`, `b`), degrees, with derivative
/// step `h` degrees; `None` without a comparison or compared cells.
pub(crate) fn meat(cast: &CastProblem, a: f64, b: f64, h: f64, tol: f64) -> Option<Meat> {
    let (_, obj) = cast.compared.as_ref()?;
    meat_of(
        |a, b| Some(obj.residuals(&cast.corrected_cells(a, b, tol)?).concat()),
        (a, b),
        (h, h),
    )
}

/// The [`Meat`] at parameters `(a, b)` of a cast whose compared cells'
/// differences at parameters `(p, q)` are `res(p, q)`, with derivative
/// steps `(ha, hb)`.
pub(crate) fn meat_of(
    res: impl Fn(f64, f64) -> Option<Vec<(f64, f64)>>,
    (a, b): (f64, f64),
    (ha, hb): (f64, f64),
) -> Option<Meat> {
    let r0 = res(a, b)?;
    let [ap, am, bp, bm] = [
        res(a + ha, b)?,
        res(a - ha, b)?,
        res(a, b + hb)?,
        res(a, b - hb)?,
    ];
    if r0.is_empty() || [&ap, &am, &bp, &bm].iter().any(|r| r.len() != r0.len()) {
        return None;
    }
    let mut m = Meat::default();
    let mut su = (0.0, 0.0);
    for (k, d) in r0.iter().enumerate() {
        let len = d.0.hypot(d.1);
        if !(len > 0.0 && len.is_finite()) {
            continue;
        }
        let u = (d.0 / len, d.1 / len);
        let diff = |p: &[(f64, f64)], q: &[(f64, f64)], h: f64| {
            ((p[k].0 - q[k].0) / (2.0 * h), (p[k].1 - q[k].1) / (2.0 * h))
        };
        let (da, db) = (diff(&ap, &am, ha), diff(&bp, &bm, hb));
        let g = (u.0 * da.0 + u.1 * da.1, u.0 * db.0 + u.1 * db.1);
        m.n += 1.0;
        m.gg[0] += g.0 * g.0;
        m.gg[1] += g.0 * g.1;
        m.gg[2] += g.1 * g.1;
        m.dd[0] += da.0 * da.0 + da.1 * da.1;
        m.dd[1] += da.0 * db.0 + da.1 * db.1;
        m.dd[2] += db.0 * db.0 + db.1 * db.1;
        m.sum_d[0][0] += da.0;
        m.sum_d[0][1] += da.1;
        m.sum_d[1][0] += db.0;
        m.sum_d[1][1] += db.1;
        su = (su.0 + u.0, su.1 + u.1);
    }
    (m.n > 0.0).then(|| {
        m.sum_u2 = su.0 * su.0 + su.1 * su.1;
        m
    })
}

/// Sandwich standard errors, degrees, of the minimiser of a window's
/// criterion `f(x) = (1 / n_window) sum_c mean_k |d_ck(x)|`:
/// `cov = H^-1 V H^-1`, with `H` its Hessian (aa, ab, bb; per degree^2)
/// and `V` the variance of its gradient,
/// `n_window^-2 sum_c n_c^-2 [sum_k g_k g_k^T + rho / 2 ((sum_k D_k)^T (sum_k D_k) - sum_k D_k^T D_k)]`
/// (see `Meat`). Casts are independent; within a cast the unit
/// differences of two cells have the mean dot product `rho`, isotropically
/// (`E[u_k u_l^T] = rho / 2 I`). With `rho = 0` this is the usual
/// heteroscedasticity-robust sandwich.
///
/// The LADCP profile's error over the compared depths is largely one
/// vector shared by the cells of both windows (the down-cast and the
/// up-cast profile share the package velocities of one inversion). Where a
/// correction moves the compared cells together, that vector moves the
/// minimum as one sample, not as `n_c`; counting cells as independent
/// misses it (`docs/validation.md`, "Lab notes moved out of the code").
/// `None` when `H` is not positive definite.
pub(crate) fn sandwich(
    hessian: [f64; 3],
    meats: &[Meat],
    n_window: usize,
    rho: f64,
) -> Option<(f64, f64)> {
    let [caa, _, cbb] = sandwich_covariance(hessian, meats, n_window, rho)?;
    Some((caa.sqrt(), cbb.sqrt()))
}

/// The covariance (aa, ab, bb) of [`sandwich`], in the parameters' units.
pub(crate) fn sandwich_covariance(
    hessian: [f64; 3],
    meats: &[Meat],
    n_window: usize,
    rho: f64,
) -> Option<[f64; 3]> {
    let [haa, hab, hbb] = hessian;
    let det = haa * hbb - hab * hab;
    if !(haa > 0.0 && hbb > 0.0 && det > 0.0) || meats.is_empty() {
        return None;
    }
    let mut v = [0.0; 3];
    for m in meats {
        let [ta, tb] = m.sum_d;
        let tt = [
            ta[0] * ta[0] + ta[1] * ta[1],
            ta[0] * tb[0] + ta[1] * tb[1],
            tb[0] * tb[0] + tb[1] * tb[1],
        ];
        for i in 0..3 {
            v[i] += (m.gg[i] + 0.5 * rho * (tt[i] - m.dd[i])) / (m.n * m.n);
        }
    }
    let w2 = (n_window as f64).powi(2);
    let [vaa, vab, vbb] = v.map(|x| x / w2);
    // H^-1 = [[hbb, -hab], [-hab, haa]] / det, and cov = H^-1 V H^-1.
    let (iaa, iab, ibb) = (hbb / det, -hab / det, haa / det);
    let cov_aa = iaa * (vaa * iaa + vab * iab) + iab * (vab * iaa + vbb * iab);
    let cov_ab = iaa * (vaa * iab + vab * ibb) + iab * (vab * iab + vbb * ibb);
    let cov_bb = iab * (vaa * iab + vab * ibb) + ibb * (vab * iab + vbb * ibb);
    (cov_aa >= 0.0 && cov_bb >= 0.0).then_some([cov_aa, cov_ab, cov_bb])
}

/// The mean dot product of the unit differences of two different cells of
/// one cast, pooled over `meats` (clamped to `[0, 1]`; 0 without pairs).
pub fn within_cast_correlation<'a>(meats: impl IntoIterator<Item = &'a Meat>) -> f64 {
    let (num, den) = meats.into_iter().fold((0.0, 0.0), |(a, b), m| {
        (a + m.sum_u2 - m.n, b + m.n * (m.n - 1.0))
    });
    if den > 0.0 {
        (num / den).clamp(0.0, 1.0)
    } else {
        0.0
    }
}

/// Leave-one-cast-out (jackknife) standard errors of the smoothed minimum
/// of window `win`, whose running mean is `smoothed`: for each cast left
/// out, the grid minimum of the mean of the other casts' raw fields, refined with
/// Nelder-Mead on `cost(skip, a, b)`; then `sqrt((m - 1) / m sum (x_i - mean)^2)`
/// per component (`None` for windows of fewer than 3 casts); and the
/// minimum without cast `own` (`None` when `own` is not in the window or
/// the window holds no other cast).
///
/// The curvature estimate ([`uncertainty`]) assumes differences that are
/// noise independent between (effective) cells. The LADCP profile's own
/// error is not: it is smooth over the compared depths, so a few cells'
/// worth of it can pull the minimum by many times the curvature sigma
/// (`docs/validation.md`, "Design notes from validation runs"). Errors
/// independent between casts show in the spread of the leave-one-out
/// minima whatever their vertical structure.
fn jackknife(
    own: usize,
    win: &[usize],
    raw: &[Option<Field>],
    smoothed: &Field,
    mut cost: impl FnMut(usize, f64, f64, &mut Scratch) -> f64,
    cfg: &SearchConfig,
    buf: &mut Scratch,
) -> (Option<Pair>, Option<Pair>) {
    let m = win.len();
    if m < 2 {
        return (None, None);
    }
    let (lo, hi) = (cfg.min_deg, cfg.max_deg);
    let axis = &smoothed.axis_deg;
    let mut minima = Vec::with_capacity(m);
    let mut values = vec![0.0; smoothed.values.len()];
    let mut held_out = None;
    for &skip in win {
        // The others' sum: the window's sum less the cast left out.
        let Some(left_out) = raw[skip].as_ref().map(|f| &f.values) else {
            return (None, None);
        };
        for ((v, s), x) in values.iter_mut().zip(&smoothed.values).zip(left_out) {
            *v = m as f64 * s - x;
        }
        let (ia, ib, _) = grid_argmin(&values, axis.len());
        let start = [axis[ia], axis[ib]];
        let x = if cfg.refine {
            nelder_mead(start, cfg.step_deg, 1e-6, 200, |x| {
                cost(skip, x[0].clamp(lo, hi), x[1].clamp(lo, hi), buf)
            })
        } else {
            start
        };
        let x = (x[0].clamp(lo, hi), x[1].clamp(lo, hi));
        if skip == own {
            held_out = Some(x);
        }
        minima.push(x);
    }
    if m < 3 {
        return (None, held_out);
    }
    let mean = |f: fn(&(f64, f64)) -> f64| minima.iter().map(f).sum::<f64>() / m as f64;
    let (ma, mb) = (mean(|x| x.0), mean(|x| x.1));
    let scale = (m as f64 - 1.0) / m as f64;
    let var_a = scale * minima.iter().map(|x| (x.0 - ma).powi(2)).sum::<f64>();
    let var_b = scale * minima.iter().map(|x| (x.1 - mb).powi(2)).sum::<f64>();
    (Some((var_a.sqrt(), var_b.sqrt())), held_out)
}

/// 1-sigma uncertainties of A and B, and the ratio of principal curvatures,
/// from the Hessian `H = [[faa, fab], [fab, fbb]]` (m/s per degree^2) of the
/// smoothed criterion at its minimum `f0` (m/s) over `n_cells` compared cells.
///
/// The criterion is the mean over cells of `|d_k|`, `d_k = s_k + J_k x`: a
/// noise `s_k` (isotropic, `sigma` per component) plus the systematic
/// difference a wrong correction `x` makes. For `|J_k x| << sigma`,
/// `E|s + e| = sigma sqrt(pi/2) (1 + |e|^2 / (4 sigma^2))`, so
/// `f0 = sigma sqrt(pi/2)` and `H = sqrt(pi/2) / (2 sigma n) sum J_k^T J_k`.
/// The minimiser of a mean of magnitudes is a spatial median, whose
/// covariance for Gaussian noise is `4/pi` times the least-squares one,
/// `sigma^2 (sum J^T J)^-1`; together: `cov = 2 f0 / (pi n) H^-1`.
/// `n_cells` counts independent cells: pass [`effective_cells`], which
/// discounts the vertical correlation of the differences. `None` when `H` is
/// not positive definite.
pub(crate) fn uncertainty(
    faa: f64,
    fbb: f64,
    fab: f64,
    f0: f64,
    n_cells: f64,
) -> Option<(f64, f64, f64)> {
    let det = faa * fbb - fab * fab;
    if !(faa > 0.0 && fbb > 0.0 && det > 0.0) {
        return None;
    }
    let scale = 2.0 * f0 / (std::f64::consts::PI * n_cells.max(1.0));
    let var_a = scale * fbb / det;
    let var_b = scale * faa / det;
    let tr = faa + fbb;
    let disc = ((faa - fbb).powi(2) + 4.0 * fab * fab).sqrt();
    let (l1, l2) = ((tr + disc) / 2.0, (tr - disc) / 2.0);
    Some((var_a.sqrt(), var_b.sqrt(), l1 / l2))
}

/// Nelder-Mead in two dimensions from `x0` with initial simplex size `step`,
/// until the simplex's spread in value is below `ftol` or `max_iter` steps.
pub(crate) fn nelder_mead(
    x0: [f64; 2],
    step: f64,
    ftol: f64,
    max_iter: usize,
    mut f: impl FnMut([f64; 2]) -> f64,
) -> [f64; 2] {
    let mut s = [x0, [x0[0] + step, x0[1]], [x0[0], x0[1] + step]];
    let mut v = [f(s[0]), f(s[1]), f(s[2])];
    let lerp =
        |a: [f64; 2], b: [f64; 2], t: f64| [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
    for _ in 0..max_iter {
        let mut idx = [0, 1, 2];
        idx.sort_by(|&i, &j| v[i].total_cmp(&v[j]));
        s = [s[idx[0]], s[idx[1]], s[idx[2]]];
        v = [v[idx[0]], v[idx[1]], v[idx[2]]];
        if (v[2] - v[0]).abs() < ftol
            && (s[2][0] - s[0][0]).abs().max((s[2][1] - s[0][1]).abs()) < 1e-4
        {
            break;
        }
        let c = lerp(s[0], s[1], 0.5);
        let xr = lerp(s[2], c, 2.0);
        let fr = f(xr);
        if fr < v[0] {
            let xe = lerp(s[2], c, 3.0);
            let fe = f(xe);
            if fe < fr {
                s[2] = xe;
                v[2] = fe;
            } else {
                s[2] = xr;
                v[2] = fr;
            }
        } else if fr < v[1] {
            s[2] = xr;
            v[2] = fr;
        } else {
            let xc = if fr < v[2] {
                lerp(s[2], c, 1.5)
            } else {
                lerp(s[2], c, 0.5)
            };
            let fc = f(xc);
            if fc < v[2].min(fr) {
                s[2] = xc;
                v[2] = fc;
            } else {
                for k in 1..3 {
                    s[k] = lerp(s[0], s[k], 0.5);
                    v[k] = f(s[k]);
                }
            }
        }
    }
    let best = (0..3).min_by(|&i, &j| v[i].total_cmp(&v[j])).unwrap_or(0);
    s[best]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nelder_mead_finds_a_rotated_quadratic_minimum() {
        let f = |x: [f64; 2]| {
            let (u, w) = (x[0] - 12.3, x[1] + 40.7);
            3.0 * u * u + 2.0 * u * w + 1.5 * w * w + 0.1
        };
        let m = nelder_mead([0.0, 0.0], 1.0, 1e-12, 1000, f);
        assert!(
            (m[0] - 12.3).abs() < 1e-4 && (m[1] + 40.7).abs() < 1e-4,
            "{m:?}"
        );
    }

    #[test]
    fn uncertainty_of_a_known_quadratic() {
        // f = f0 + 1/2 (k_a a^2 + k_b b^2): sigma_a^2 = 2 f0 / (pi n k_a).
        let (ka, kb, f0, n) = (0.004, 0.001, 0.02, 100.0);
        let (sa, sb, ratio) = uncertainty(ka, kb, 0.0, f0, n).unwrap();
        let scale = 2.0 * f0 / (std::f64::consts::PI * n);
        assert!((sa - (scale / ka).sqrt()).abs() < 1e-12);
        assert!((sb - (scale / kb).sqrt()).abs() < 1e-12);
        assert!((ratio - 4.0).abs() < 1e-12);
        assert!(uncertainty(ka, -kb, 0.0, f0, n).is_none());
    }

    /// The formula against a simulation: many noisy one-parameter problems
    /// `d_k = s_k + j_k x`, each minimised; the spread of the minimisers must
    /// match the sigma from the curvature of the expected criterion.
    #[test]
    fn uncertainty_matches_a_monte_carlo() {
        let n = 200;
        let sigma = 0.02;
        let mut state = 7u64;
        let mut gauss = || {
            let mut u = || {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
            };
            let (a, b) = (u(), u());
            (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
        };
        // j_k: the velocity change per degree, 1 cm/s per degree, direction varying.
        let j: Vec<(f64, f64)> = (0..n)
            .map(|k| ((k as f64).cos() * 0.01, (k as f64).sin() * 0.01))
            .collect();
        let mut minima = Vec::new();
        for _ in 0..300 {
            let s: Vec<(f64, f64)> = (0..n).map(|_| (sigma * gauss(), sigma * gauss())).collect();
            let f = |x: f64| {
                s.iter()
                    .zip(&j)
                    .map(|(s, j)| (s.0 + j.0 * x).hypot(s.1 + j.1 * x))
                    .sum::<f64>()
                    / n as f64
            };
            // Golden-section search on [-5, 5] degrees.
            let (mut a, mut b) = (-5.0f64, 5.0f64);
            let g = 0.618_033_988_75;
            for _ in 0..80 {
                let (c, d) = (b - g * (b - a), a + g * (b - a));
                if f(c) < f(d) { b = d } else { a = c }
            }
            minima.push(0.5 * (a + b));
        }
        let mean = minima.iter().sum::<f64>() / minima.len() as f64;
        let spread = (minima.iter().map(|m| (m - mean).powi(2)).sum::<f64>()
            / (minima.len() - 1) as f64)
            .sqrt();
        // Expected criterion: f0 = sigma sqrt(pi/2), H = sqrt(pi/2)/(2 sigma n) sum |j|^2.
        let f0 = sigma * (std::f64::consts::PI / 2.0).sqrt();
        let sum_j2: f64 = j.iter().map(|j| j.0 * j.0 + j.1 * j.1).sum();
        let h = (std::f64::consts::PI / 2.0).sqrt() / (2.0 * sigma * n as f64) * sum_j2;
        let (predicted, _, _) = uncertainty(h, h, 0.0, f0, n as f64).unwrap();
        // 300 samples estimate a standard deviation to about 4 %; allow 15 %.
        assert!(
            (spread / predicted - 1.0).abs() < 0.15,
            "spread {spread} predicted {predicted}"
        );
    }

    #[test]
    fn effective_cells_of_correlated_and_white_sequences() {
        // White alternating signs: rho < 0, clamped to 0, n unchanged.
        let white: Vec<(f64, f64)> = (0..100)
            .map(|k| if k % 2 == 0 { (1.0, -1.0) } else { (-1.0, 1.0) })
            .collect();
        assert_eq!(effective_cells(100, &[white]), 100.0);
        // An AR(1) sequence with rho = 0.8: n (1 - 0.8) / (1 + 0.8) = n / 9.
        let mut state = 3u64;
        let mut x = (0.0, 0.0);
        let ar: Vec<(f64, f64)> = (0..20_000)
            .map(|_| {
                let mut u = || {
                    state = state
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
                };
                x = (0.8 * x.0 + u(), 0.8 * x.1 + u());
                x
            })
            .collect();
        let n_eff = effective_cells(9000, &[ar]);
        // 20000 samples estimate rho to about 0.005: n_eff within 5 %.
        assert!((n_eff / 1000.0 - 1.0).abs() < 0.05, "{n_eff}");
        assert_eq!(effective_cells(50, &[]), 50.0);
    }

    #[test]
    fn coverage_counts_sectors() {
        let spinning: Vec<f64> = (0..3600).map(|k| k as f64 * 0.37).collect();
        assert_eq!(heading_coverage(&spinning), 1.0);
        // 200 to 209.5 degrees: all in the 180-210 sector.
        let vaning: Vec<f64> = (0..1000).map(|k| 200.0 + (k % 20) as f64 * 0.5).collect();
        assert_eq!(heading_coverage(&vaning), 1.0 / 12.0);
    }
}
