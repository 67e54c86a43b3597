//! From a processed cast (`ladcp-shear`) and its SADCP windows
//! (`ladcp-sadcp`) to the [`CastProblem`] the search works on.

use ladcp_sadcp::{CastSadcp, CompareOptions, ComparisonPlan, Metrics};
use ladcp_shear::{
    CastResult, ConsistencyConfig, InversionConfig, ProfileKind, ResponseSpec, fit_consistency,
    heading_response,
};

use crate::response::{HarmonicResponse, RotationSeries};
use crate::search::{CastProblem, Comparison, Objective, heading_coverage};

/// Why a cast could not be set up for the search.
#[derive(Debug, thiserror::Error)]
pub enum CastProblemError {
    /// The comparison could not be planned.
    #[error("comparison: {0}")]
    Compare(#[from] ladcp_sadcp::CompareError),
    /// The linear response could not be built.
    #[error("heading response: {0}")]
    Response(#[from] ladcp_shear::InversionError),
    /// The response arrays were inconsistent.
    #[error("heading moments: {0}")]
    Moments(#[from] crate::response::ResponseError),
}

impl From<Metrics> for Comparison {
    fn from(m: Metrics) -> Self {
        Comparison {
            mean_magnitude_m_s: m.mean_diff_magnitude_m_s,
            mean_du_m_s: m.mean_du_m_s,
            mean_dv_m_s: m.mean_dv_m_s,
            rms_du_m_s: m.rms_du_m_s,
            rms_dv_m_s: m.rms_dv_m_s,
            n_compared: m.n_compared,
        }
    }
}

/// The seed's criterion for one cast: its down-cast profile against the
/// start window and its up-cast profile against the end window, scored by
/// `ladcp-sadcp`'s [`ComparisonPlan`] on the profiles' own grids.
pub struct SadcpObjective {
    plan: ComparisonPlan,
    down_len: usize,
    up_len: usize,
    /// Response cells (`u` of each, then `v`): K.
    k: usize,
    /// For each compared grid cell of the down/up profile: its grid index
    /// and its output cell in the response (`None`: no LADCP data there).
    down: Vec<(usize, Option<usize>)>,
    up: Vec<(usize, Option<usize>)>,
}

impl SadcpObjective {
    fn metrics(&self, y: &[f64], work: &mut Vec<f64>) -> Option<Metrics> {
        let (dl, ul) = (self.down_len, self.up_len);
        work.resize(2 * (dl + ul), f64::NAN);
        let (du, rest) = work.split_at_mut(dl);
        let (dv, rest) = rest.split_at_mut(dl);
        let (uu, uv) = rest.split_at_mut(ul);
        // Only the planned cells are read by the plan; write every one of
        // them, so that nothing of another cast's call can leak in.
        for (cells, us, vs) in [(&self.down, du, dv), (&self.up, uu, uv)] {
            for &(i, o) in cells {
                let (u, v) = o.map_or((f64::NAN, f64::NAN), |o| (y[o], y[self.k + o]));
                us[i] = u;
                vs[i] = v;
            }
        }
        let (du, rest) = work.split_at(dl);
        let (dv, rest) = rest.split_at(dl);
        let (uu, uv) = rest.split_at(ul);
        self.plan.metrics(du, dv, uu, uv).ok()
    }
}

impl Objective for SadcpObjective {
    fn cost(&self, y: &[f64], work: &mut Vec<f64>) -> f64 {
        self.metrics(y, work)
            .map_or(f64::NAN, |m| m.mean_diff_magnitude_m_s)
    }

    fn compare(&self, y: &[f64]) -> Comparison {
        self.metrics(y, &mut Vec::new())
            .map(Comparison::from)
            .unwrap_or_default()
    }

    fn residuals(&self, y: &[f64]) -> Vec<Vec<(f64, f64)>> {
        let mut work = Vec::new();
        if self.metrics(y, &mut work).is_none() {
            return Vec::new();
        }
        let (dl, ul) = (self.down_len, self.up_len);
        let (du, rest) = work.split_at(dl);
        let (dv, rest) = rest.split_at(dl);
        let (uu, uv) = rest.split_at(ul);
        self.plan
            .differences(du, dv, uu, uv)
            .map(|[d, u]| vec![d, u])
            .unwrap_or_default()
    }
}

/// Root-mean-square horizontal speed of the water relative to the package,
/// m/s, from the downlooker's bin nearest the package in every ensemble.
pub(crate) fn relative_flow_m_s(result: &CastResult) -> f64 {
    let (sum, n) = result
        .cast
        .ensembles
        .iter()
        .filter_map(|e| {
            e.down
                .as_ref()?
                .bins
                .iter()
                .find(|b| b.u_m_s.is_finite() && b.v_m_s.is_finite())
        })
        .fold((0.0, 0usize), |(s, n), b| {
            (s + b.u_m_s * b.u_m_s + b.v_m_s * b.v_m_s, n + 1)
        });
    if n == 0 { 0.0 } else { (sum / n as f64).sqrt() }
}

/// Set up one cast for the search, keeping heading harmonics up to
/// `max_harmonic` ([`crate::parts::SINUSOID_MAX_HARMONIC`] for the sinusoid,
/// [`crate::parts::DEFAULT_MAX_HARMONIC`] for the exact and field models). `sadcp` is `None` when the cast has no
/// SADCP overlap: it is then part of the search (its neighbours' fields and
/// the cruise-wide model give it a correction) but flagged. With
/// `consistency`, the cast's own consistency fit is made too
/// ([`CastProblem::consistency`]).
#[allow(clippy::too_many_arguments)]
pub fn cast_problem(
    id: &str,
    group: &str,
    result: &CastResult,
    inv_cfg: &InversionConfig,
    sadcp: Option<&CastSadcp>,
    options: &CompareOptions,
    max_harmonic: usize,
    consistency: Option<&ConsistencyConfig>,
) -> Result<CastProblem, CastProblemError> {
    let headings: Vec<f64> = result
        .cast
        .ensembles
        .iter()
        .flat_map(|e| e.down.iter().chain(e.up.iter()).map(|h| h.heading_deg))
        .collect();
    let own = consistency.map(|c| fit_consistency(result, inv_cfg, c));
    let mut problem = CastProblem {
        id: id.to_string(),
        group: group.to_string(),
        declination_deg: result.summary.declination_deg,
        flow_m_s: relative_flow_m_s(result),
        heading_coverage: heading_coverage(&headings),
        horizontal_nt: {
            let s = &result.summary;
            ladcp_compass::geomagnetic_field(s.lat_deg, s.lon_deg, 0.0, s.start_time.decimal_year())
                .ok()
                .map(|f| f.horizontal_nt)
                .filter(|h| h.is_finite() && *h > 0.0)
        },
        compared: None,
        // A cast without the curvature to say anything has no fit: the
        // models' corrections stand alone there.
        consistency_error: own
            .as_ref()
            .and_then(|o| o.as_ref().err())
            .map(|e| e.to_string()),
        consistency: own.and_then(Result::ok),
    };
    let Some(sadcp) = sadcp else {
        return Ok(problem);
    };
    let inv = &result.profiles.inversion;
    let plan = ComparisonPlan::new(
        &inv.down.depth_m,
        &inv.up.depth_m,
        &sadcp.start,
        &sadcp.end,
        options,
    )?;
    let spec = ResponseSpec {
        down: true,
        up: true,
        combined: false,
        max_depth_m: options.max_depth_m + 1.0,
    };
    let resp = heading_response(&result.cast, &result.profiles.mask, inv_cfg, &spec)?;
    let cells = resp.cells();
    let k = cells.len();
    let find = |kind: ProfileKind, depth_m: f64| {
        cells
            .iter()
            .position(|c| c.kind == kind && (c.depth_m - depth_m).abs() < 1e-6)
    };
    let map = |kind, depths: &[f64], idx: &[usize]| -> Vec<(usize, Option<usize>)> {
        idx.iter()
            .map(|&i| (i, depths.get(i).and_then(|&z| find(kind, z))))
            .collect()
    };
    let objective = SadcpObjective {
        down: map(ProfileKind::Down, &inv.down.depth_m, plan.down_cells()),
        up: map(ProfileKind::Up, &inv.up.depth_m, plan.up_cells()),
        down_len: inv.down.depth_m.len(),
        up_len: inv.up.depth_m.len(),
        plan,
        k,
    };
    let n_ent = resp.entries().len();
    // P_e = [alpha; beta] (and Q_e = [beta; -alpha], implied).
    let mut p = Vec::with_capacity(n_ent * 2 * k);
    for e in 0..n_ent {
        if let Some((alpha, beta)) = resp.entry_vectors(e) {
            p.extend_from_slice(alpha);
            p.extend_from_slice(beta);
        }
    }
    let heading_deg: Vec<f64> = resp.entries().iter().map(|e| e.heading_deg).collect();
    let harmonic = HarmonicResponse::rotational(&heading_deg, &p, resp.constant(), max_harmonic)?;
    // A comparison without a single compared cell (no LADCP data in the
    // SADCP's depth range) is no comparison: the cast is flagged, never
    // fitted to nothing.
    let mut y = vec![0.0; harmonic.n_out()];
    harmonic.evaluate(
        &RotationSeries::sinusoid(0.0, 0.0, problem.declination_deg, 1e-15),
        &mut y,
    );
    if objective.compare(&y).n_compared > 0 {
        problem.compared = Some((harmonic, Box::new(objective)));
    }
    Ok(problem)
}
