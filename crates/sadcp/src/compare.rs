//! The LADCP-SADCP comparison of a cast and its cruise statistics.

use crate::SadcpWindow;

/// Depth range of the comparison.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CompareOptions {
    /// Shallowest depth compared, m; `None` (default): the window's
    /// shallowest good cell. The deeper of the two applies.
    pub min_depth_m: Option<f64>,
    /// Deepest depth compared, m (default 400); the window's deepest cell and
    /// the LADCP data limit it further.
    pub max_depth_m: f64,
}

impl Default for CompareOptions {
    fn default() -> Self {
        Self {
            min_depth_m: None,
            max_depth_m: 400.0,
        }
    }
}

/// Why a comparison could not be planned or scored.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum CompareError {
    /// An LADCP depth grid is not finite and strictly increasing.
    #[error("{profile} depth grid: depth {index} is not finite or does not increase")]
    BadGrid {
        /// `"down"` or `"up"`.
        profile: &'static str,
        /// Index of the offending depth.
        index: usize,
    },
    /// A velocity slice does not match its depth grid.
    #[error("{profile} profile: {found} values for a depth grid of {expected}")]
    Length {
        /// `"down u"`, `"down v"`, `"up u"` or `"up v"`.
        profile: &'static str,
        /// Length of the depth grid.
        expected: usize,
        /// Length of the slice.
        found: usize,
    },
}

/// One LADCP profile against one SADCP window: the LADCP cells in the depth
/// range and the SADCP interpolated to them (NaN where it cannot be).
#[derive(Clone, Debug, PartialEq)]
struct Leg {
    grid_len: usize,
    index: Vec<usize>,
    sadcp_u_m_s: Vec<f64>,
    sadcp_v_m_s: Vec<f64>,
}

impl Leg {
    fn new(
        profile: &'static str,
        depth_m: &[f64],
        window: &SadcpWindow,
        options: &CompareOptions,
    ) -> Result<Self, CompareError> {
        if let Some(index) = (0..depth_m.len())
            .find(|&i| !depth_m[i].is_finite() || (i > 0 && depth_m[i] <= depth_m[i - 1]))
        {
            return Err(CompareError::BadGrid { profile, index });
        }
        let mut leg = Leg {
            grid_len: depth_m.len(),
            index: Vec::new(),
            sadcp_u_m_s: Vec::new(),
            sadcp_v_m_s: Vec::new(),
        };
        let cells = &window.cells;
        let (Some(first), Some(last)) = (cells.first(), cells.last()) else {
            return Ok(leg);
        };
        let top = options
            .min_depth_m
            .map_or(first.depth_m, |m| m.max(first.depth_m));
        let bottom = options.max_depth_m.min(last.depth_m);
        let mut spacing: Vec<f64> = cells
            .windows(2)
            .map(|w| w[1].depth_m - w[0].depth_m)
            .collect();
        spacing.sort_by(f64::total_cmp);
        let max_gap_m = spacing.get(spacing.len() / 2).map_or(0.0, |m| 1.5 * m);
        for (i, &z) in depth_m.iter().enumerate() {
            if z < top || z > bottom {
                continue;
            }
            // cells[j - 1].depth <= z < cells[j].depth; j >= 1 because z >= top.
            let j = cells.partition_point(|c| c.depth_m <= z);
            let (u, v) = match (cells.get(j.wrapping_sub(1)), cells.get(j)) {
                (Some(a), _) if a.depth_m == z => (a.u_m_s, a.v_m_s),
                (Some(a), Some(b)) if b.depth_m - a.depth_m <= max_gap_m => {
                    let f = (z - a.depth_m) / (b.depth_m - a.depth_m);
                    (
                        a.u_m_s + f * (b.u_m_s - a.u_m_s),
                        a.v_m_s + f * (b.v_m_s - a.v_m_s),
                    )
                }
                _ => (f64::NAN, f64::NAN),
            };
            leg.index.push(i);
            leg.sadcp_u_m_s.push(u);
            leg.sadcp_v_m_s.push(v);
        }
        Ok(leg)
    }

    /// Call `f` with the SADCP - LADCP difference of every cell in range, in
    /// depth order (`None` where either side lacks data).
    fn for_each_difference(&self, u: &[f64], v: &[f64], mut f: impl FnMut(Option<(f64, f64)>)) {
        let has_data = |i: usize| u[i].is_finite() && v[i].is_finite();
        // The range never reaches below the deepest LADCP cell with data.
        let n_used = self
            .index
            .iter()
            .rposition(|&i| has_data(i))
            .map_or(0, |k| k + 1);
        for k in 0..n_used {
            let i = self.index[k];
            let du = self.sadcp_u_m_s[k] - u[i];
            let dv = self.sadcp_v_m_s[k] - v[i];
            f((du.is_finite() && dv.is_finite()).then_some((du, dv)));
        }
    }

    fn accumulate(&self, u: &[f64], v: &[f64], sums: &mut Sums) {
        self.for_each_difference(u, v, |d| match d {
            Some((du, dv)) => {
                sums.n += 1;
                sums.du += du;
                sums.dv += dv;
                sums.du2 += du * du;
                sums.dv2 += dv * dv;
                sums.magnitude += (du * du + dv * dv).sqrt();
            }
            None => sums.left_out += 1,
        });
    }
}

#[derive(Default)]
struct Sums {
    n: usize,
    left_out: usize,
    du: f64,
    dv: f64,
    du2: f64,
    dv2: f64,
    magnitude: f64,
}

/// The comparison of one cast, planned once from the LADCP depth grids and
/// the SADCP windows, then scored for any number of candidate profiles.
///
/// The SADCP is interpolated onto the LADCP grids here (see the crate
/// documentation for the depth range and the interpolation rule), so that
/// [`ComparisonPlan::metrics`] only reads the LADCP cells in the range and
/// never allocates.
#[derive(Clone, Debug, PartialEq)]
pub struct ComparisonPlan {
    down: Leg,
    up: Leg,
}

impl ComparisonPlan {
    /// Plan the comparison of the down-cast profile (depths `down_depth_m`)
    /// with the `start` window and the up-cast profile (`up_depth_m`) with
    /// the `end` window.
    ///
    /// For the combined profile against both windows, pass its grid twice
    /// and score it with the same slices twice.
    pub fn new(
        down_depth_m: &[f64],
        up_depth_m: &[f64],
        start: &SadcpWindow,
        end: &SadcpWindow,
        options: &CompareOptions,
    ) -> Result<Self, CompareError> {
        Ok(Self {
            down: Leg::new("down", down_depth_m, start, options)?,
            up: Leg::new("up", up_depth_m, end, options)?,
        })
    }

    /// Indices into the down-cast grid of the cells in the depth range: the
    /// only entries [`ComparisonPlan::metrics`] reads.
    pub fn down_cells(&self) -> &[usize] {
        &self.down.index
    }

    /// Indices into the up-cast grid of the cells in the depth range.
    pub fn up_cells(&self) -> &[usize] {
        &self.up.index
    }

    /// Score LADCP profiles on the planned grids: SADCP - LADCP differences
    /// pooled over all compared cells of both casts. NaN in `u` or `v`
    /// means no LADCP data. Does not allocate.
    pub fn metrics(
        &self,
        down_u_m_s: &[f64],
        down_v_m_s: &[f64],
        up_u_m_s: &[f64],
        up_v_m_s: &[f64],
    ) -> Result<Metrics, CompareError> {
        for (profile, expected, found) in [
            ("down u", self.down.grid_len, down_u_m_s.len()),
            ("down v", self.down.grid_len, down_v_m_s.len()),
            ("up u", self.up.grid_len, up_u_m_s.len()),
            ("up v", self.up.grid_len, up_v_m_s.len()),
        ] {
            if found != expected {
                return Err(CompareError::Length {
                    profile,
                    expected,
                    found,
                });
            }
        }
        let mut sums = Sums::default();
        self.down.accumulate(down_u_m_s, down_v_m_s, &mut sums);
        self.up.accumulate(up_u_m_s, up_v_m_s, &mut sums);
        let n = sums.n as f64;
        Ok(Metrics {
            n_compared: sums.n,
            n_left_out: sums.left_out,
            mean_diff_magnitude_m_s: sums.magnitude / n,
            mean_du_m_s: sums.du / n,
            mean_dv_m_s: sums.dv / n,
            rms_du_m_s: (sums.du2 / n).sqrt(),
            rms_dv_m_s: (sums.dv2 / n).sqrt(),
        })
    }
}

impl ComparisonPlan {
    /// The SADCP - LADCP difference `(du, dv)` of every compared cell, in
    /// depth order, of the down-cast and of the up-cast comparison (cells
    /// left out are skipped). The cells [`ComparisonPlan::metrics`] pools;
    /// for the vertical correlation of the differences. Allocates.
    pub fn differences(
        &self,
        down_u_m_s: &[f64],
        down_v_m_s: &[f64],
        up_u_m_s: &[f64],
        up_v_m_s: &[f64],
    ) -> Result<[Vec<(f64, f64)>; 2], CompareError> {
        // Same length checks as `metrics`.
        self.metrics(down_u_m_s, down_v_m_s, up_u_m_s, up_v_m_s)?;
        let collect = |leg: &Leg, u: &[f64], v: &[f64]| {
            let mut out = Vec::new();
            leg.for_each_difference(u, v, |d| out.extend(d));
            out
        };
        Ok([
            collect(&self.down, down_u_m_s, down_v_m_s),
            collect(&self.up, up_u_m_s, up_v_m_s),
        ])
    }
}

/// SADCP - LADCP differences of one cast, pooled over its compared cells.
/// Means and RMS are NaN when no cell was compared.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Metrics {
    /// Cells compared.
    pub n_compared: usize,
    /// Cells in the depth range left out because either side lacks data.
    pub n_left_out: usize,
    /// Mean magnitude of the vector difference, m/s (the seed's criterion).
    pub mean_diff_magnitude_m_s: f64,
    /// Mean eastward difference, m/s.
    pub mean_du_m_s: f64,
    /// Mean northward difference, m/s.
    pub mean_dv_m_s: f64,
    /// Root mean square of the eastward difference, m/s.
    pub rms_du_m_s: f64,
    /// Root mean square of the northward difference, m/s.
    pub rms_dv_m_s: f64,
}

/// Cruise statistics as in the seed's Table 2: SADCP - LADCP differences
/// pooled over every compared cell of a set of casts (each cell weighs the
/// same, so casts count by their number of compared cells). Compute one
/// before and one after a correction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CruiseStats {
    /// Casts with at least one compared cell.
    pub n_casts: usize,
    /// Cells compared over all casts.
    pub n_cells: usize,
    /// Mean eastward difference, m/s.
    pub mean_du_m_s: f64,
    /// Mean northward difference, m/s.
    pub mean_dv_m_s: f64,
    /// Mean magnitude of the vector difference, m/s.
    pub mean_diff_magnitude_m_s: f64,
    /// RMS eastward difference, m/s.
    pub rms_du_m_s: f64,
    /// RMS northward difference, m/s.
    pub rms_dv_m_s: f64,
}

impl CruiseStats {
    /// Pool per-cast metrics (casts without compared cells add nothing).
    pub fn pool<'a>(casts: impl IntoIterator<Item = &'a Metrics>) -> Self {
        let mut s = [0.0; 5];
        let (mut n_casts, mut n_cells) = (0, 0);
        for m in casts.into_iter().filter(|m| m.n_compared > 0) {
            let n = m.n_compared as f64;
            n_casts += 1;
            n_cells += m.n_compared;
            s[0] += n * m.mean_du_m_s;
            s[1] += n * m.mean_dv_m_s;
            s[2] += n * m.mean_diff_magnitude_m_s;
            s[3] += n * m.rms_du_m_s * m.rms_du_m_s;
            s[4] += n * m.rms_dv_m_s * m.rms_dv_m_s;
        }
        let n = n_cells as f64;
        Self {
            n_casts,
            n_cells,
            mean_du_m_s: s[0] / n,
            mean_dv_m_s: s[1] / n,
            mean_diff_magnitude_m_s: s[2] / n,
            rms_du_m_s: (s[3] / n).sqrt(),
            rms_dv_m_s: (s[4] / n).sqrt(),
        }
    }
}

/// One row pair of the seed's Table 2: a set of casts' [`CruiseStats`]
/// before and after the heading correction.
#[derive(Clone, Debug, PartialEq)]
pub struct GroupStats {
    /// The compass group, or [`ALL_GROUPS`] for every cast of a cruise with
    /// several groups.
    pub group: String,
    /// Pooled before the correction.
    pub before: CruiseStats,
    /// Pooled after it.
    pub after: CruiseStats,
}

/// The name of [`table2`]'s row over every group.
pub const ALL_GROUPS: &str = "all";

/// The seed's Table 2 for casts compared before and after a correction,
/// `(group, before, after)` each: per group in the order of first
/// appearance, then over every cast ([`ALL_GROUPS`]) when there are several
/// groups. Each row pools its casts with [`CruiseStats::pool`].
pub fn table2<'a>(casts: impl IntoIterator<Item = (&'a str, Metrics, Metrics)>) -> Vec<GroupStats> {
    let casts: Vec<(&str, Metrics, Metrics)> = casts.into_iter().collect();
    let mut groups: Vec<&str> = Vec::new();
    for (g, _, _) in &casts {
        if !groups.contains(g) {
            groups.push(g);
        }
    }
    let row = |group: &str, of: &dyn Fn(&str) -> bool| GroupStats {
        group: group.to_string(),
        before: CruiseStats::pool(casts.iter().filter(|c| of(c.0)).map(|c| &c.1)),
        after: CruiseStats::pool(casts.iter().filter(|c| of(c.0)).map(|c| &c.2)),
    };
    let mut rows: Vec<GroupStats> = groups.iter().map(|g| row(g, &|c| c == *g)).collect();
    if groups.len() > 1 {
        rows.push(row(ALL_GROUPS, &|_| true));
    }
    rows
}

#[cfg(test)]
mod table2_tests {
    use super::*;

    fn metrics(n: usize, du: f64) -> Metrics {
        Metrics {
            n_compared: n,
            n_left_out: 0,
            mean_diff_magnitude_m_s: du.abs(),
            mean_du_m_s: du,
            mean_dv_m_s: 0.0,
            rms_du_m_s: du.abs(),
            rms_dv_m_s: 0.0,
        }
    }

    /// Per group, cells weigh the same: group A's 3 cells at 0.1 m/s and 1
    /// at 0.5 m/s pool to (0.3 + 0.5) / 4 = 0.2 m/s; `all` adds B's 4 cells
    /// at -0.2 m/s: (0.8 - 0.8) / 8 = 0 m/s, after the groups.
    #[test]
    fn pools_per_group_then_all() {
        let rows = table2([
            ("A", metrics(3, 0.1), metrics(3, 0.0)),
            ("B", metrics(4, -0.2), metrics(4, 0.0)),
            ("A", metrics(1, 0.5), metrics(1, 0.0)),
        ]);
        let names: Vec<&str> = rows.iter().map(|r| r.group.as_str()).collect();
        assert_eq!(names, ["A", "B", ALL_GROUPS]);
        // Sums of a few binary fractions: exact to rounding (1e-12).
        assert!((rows[0].before.mean_du_m_s - 0.2).abs() < 1e-12);
        assert_eq!((rows[0].before.n_casts, rows[0].before.n_cells), (2, 4));
        assert!(rows[2].before.mean_du_m_s.abs() < 1e-12);
        assert_eq!(rows[2].after.n_cells, 8);
        // One group: no `all` row.
        let one = table2([("A", metrics(3, 0.1), metrics(3, 0.0))]);
        assert_eq!(one.len(), 1);
    }
}
