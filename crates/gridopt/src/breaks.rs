//! Changes of the package field within a compass group (a battery or
//! package swap, a part magnetised): boundaries where the casts just before
//! and just after fit their SADCP comparisons much better with a correction
//! per side than with one for all, against what the group's other
//! boundaries gain by that. The running mean of the error fields does not
//! cross such a break; without it the casts near the break take the mean
//! of two fields and are wrong by up to the whole change (`docs/heading.md`,
//! "Breaks in the package field").

use std::collections::HashMap;

use ladcp_compass::Planar;
use rayon::prelude::*;

use crate::models::MAX_R;
use crate::search::{CastProblem, Field, SearchConfig, group_order};

/// How many times the group's upper quartile a boundary's improvement
/// must be to be a break, and [`MIN_IMPROVEMENT_M_S`] the least it must be.
/// The scale of no change is taken from the group itself, as the noise of
/// the criterion differs from cruise to cruise by a factor of ten; both
/// thresholds were set from cruises with and without a change of field
/// (`docs/validation.md`, "Breaks in the package field").
pub const BREAK_RATIO: f64 = 4.0;

/// The least improvement of a break, m/s per cast: a quarter of a typical
/// criterion. Where the criterion hardly sees the correction, the sides'
/// minima wander far apart on noise alone and the group's quartile is
/// not always above them.
pub const MIN_IMPROVEMENT_M_S: f64 = 0.005;

/// Fewest testable boundaries in a group for its quartile to stand for no
/// change (a break raises the two or three boundaries around it).
const MIN_BOUNDARIES: usize = 6;

/// Why a boundary was taken for a break.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct BreakTest {
    /// How much lower, per cast, the criterion of the casts on both sides
    /// is with a correction per side than with one for all, m/s.
    pub improvement_m_s: f64,
    /// That over the upper quartile of the group's boundaries.
    pub ratio: f64,
    /// Casts in the test (both sides).
    pub n_casts: usize,
    /// The correction (A, B) of the casts before the boundary, degrees, as
    /// the first cast after it would see that field (scaled to its earth field).
    pub before_deg: (f64, f64),
    /// The same of the casts after it.
    pub after_deg: (f64, f64),
}

impl BreakTest {
    /// The break in words, for logs and reports.
    pub fn describe(&self) -> String {
        format!(
            "a break in the package field: a correction per side fits the {} casts around it {:.2} mm/s better per cast than one, {:.1} times the group's upper quartile; (A, B) about ({:.0}, {:.0}) degrees before, ({:.0}, {:.0}) after; the running means do not cross it",
            self.n_casts,
            1e3 * self.improvement_m_s,
            self.ratio,
            self.before_deg.0,
            self.before_deg.1,
            self.after_deg.0,
            self.after_deg.1,
        )
    }
}

/// First-harmonic amplitude (degrees) of the 2-D model against `r`, tabulated.
struct Amplitude {
    step: f64,
    deg: Vec<f64>,
}

impl Amplitude {
    fn new() -> Self {
        let n = 200;
        let step = MAX_R / n as f64;
        let deg = (0..=n)
            .map(|k| {
                Planar::new(k as f64 * step, 0.0).map_or(f64::NAN, |p| {
                    ladcp_compass::first_harmonic(|h| p.correction_deg(h), 720)
                        .sinusoid
                        .amplitude_deg()
                })
            })
            .collect();
        Amplitude { step, deg }
    }

    fn of_r(&self, r: f64) -> f64 {
        let x = r / self.step;
        let k = x.floor() as usize;
        if r.is_nan() || r < 0.0 || k + 1 >= self.deg.len() {
            return f64::NAN;
        }
        let f = x - k as f64;
        self.deg[k] * (1.0 - f) + self.deg[k + 1] * f
    }

    fn r_of(&self, amplitude_deg: f64) -> f64 {
        let k = self.deg.partition_point(|&a| a < amplitude_deg);
        if k == 0 {
            return 0.0;
        }
        if k >= self.deg.len() {
            return f64::NAN;
        }
        let (a0, a1) = (self.deg[k - 1], self.deg[k]);
        ((k - 1) as f64 + (amplitude_deg - a0) / (a1 - a0)) * self.step
    }
}

/// A cast's raw field at `(a, b)` degrees, bilinear between grid points;
/// infinite off the grid.
fn at(f: &Field, a: f64, b: f64) -> f64 {
    let axis = &f.axis_deg;
    let n = axis.len();
    if n < 2 {
        return f64::INFINITY;
    }
    let step = axis[1] - axis[0];
    let (x, y) = ((a - axis[0]) / step, (b - axis[0]) / step);
    let last = (n - 1) as f64;
    if !(x >= 0.0 && y >= 0.0 && x <= last && y <= last) {
        return f64::INFINITY;
    }
    let (i, j) = ((x as usize).min(n - 2), (y as usize).min(n - 2));
    let (fx, fy) = (x - i as f64, y - j as f64);
    let v = |i: usize, j: usize| f.values[i * n + j];
    let value = v(i, j) * (1.0 - fx) * (1.0 - fy)
        + v(i + 1, j) * fx * (1.0 - fy)
        + v(i, j + 1) * (1.0 - fx) * fy
        + v(i + 1, j + 1) * fx * fy;
    if value.is_nan() { f64::INFINITY } else { value }
}

/// The casts `sides` (indices, each with a raw field) resampled to the
/// earth field of cast `at`, so that one package field is one point of the
/// grid for all of them: cast `k`'s field is read at the first harmonic
/// the same field makes at its own horizontal intensity (`r_k = r H_at /
/// H_k`). Unscaled where an intensity is not known.
fn resampled(
    casts: &[CastProblem],
    raw: &[Option<Field>],
    sides: &[usize],
    at_cast: usize,
    grid: &Grid,
) -> Vec<Vec<f64>> {
    let known = |k: usize| casts[k].horizontal_nt.filter(|h| h.is_finite() && *h > 0.0);
    let scale: Option<Vec<f64>> = sides
        .iter()
        .map(|&k| Some(known(at_cast)? / known(k)?))
        .collect();
    sides
        .iter()
        .enumerate()
        .map(|(i, &k)| {
            let f = raw[k].as_ref().expect("sides hold compared casts");
            let axis = &f.axis_deg;
            let n = axis.len();
            (0..n * n)
                .map(|p| {
                    let (a, b) = (axis[p / n], axis[p % n]);
                    let (m, r) = grid.polar[p];
                    let factor = match &scale {
                        Some(s) if m > 0.0 => grid.amplitude.of_r(r * s[i]) / m,
                        _ => 1.0,
                    };
                    if factor.is_finite() {
                        at(f, a * factor, b * factor)
                    } else {
                        f64::INFINITY
                    }
                })
                .collect()
        })
        .collect()
}

/// The error fields' grid points as amplitude (degrees) and the 2-D
/// model's `r` of that first-harmonic amplitude, once for every boundary.
struct Grid {
    amplitude: Amplitude,
    polar: Vec<(f64, f64)>,
}

impl Grid {
    fn new(axis: &[f64]) -> Self {
        let amplitude = Amplitude::new();
        let n = axis.len();
        let polar = (0..n * n)
            .map(|p| {
                let m = axis[p / n].hypot(axis[p % n]);
                (m, if m > 0.0 { amplitude.r_of(m) } else { 0.0 })
            })
            .collect();
        Grid { amplitude, polar }
    }
}

/// The grid point of least summed criterion of fields `fields`, and that sum.
fn best(fields: &[Vec<f64>]) -> (usize, f64) {
    let n = fields.first().map_or(0, Vec::len);
    let mut best = (0, f64::INFINITY);
    for p in 0..n {
        let s: f64 = fields.iter().map(|f| f[p]).sum();
        if s < best.1 {
            best = (p, s);
        }
    }
    best
}

/// The improvement at the boundary between casts `before` and `after`
/// (each with a raw field): the least criterion of all of them under one
/// correction, less the least of each side under its own, per cast.
fn test_boundary(
    casts: &[CastProblem],
    raw: &[Option<Field>],
    before: &[usize],
    after: &[usize],
    grid: &Grid,
) -> Option<BreakTest> {
    let all: Vec<usize> = before.iter().chain(after).copied().collect();
    let fields = resampled(casts, raw, &all, after[0], grid);
    let nb = before.len();
    let (_, joint) = best(&fields);
    let (pb, sb) = best(&fields[..nb]);
    let (pa, sa) = best(&fields[nb..]);
    let improvement = (joint - sb - sa) / all.len() as f64;
    if !improvement.is_finite() {
        return None;
    }
    let axis = &raw[all[0]].as_ref()?.axis_deg;
    let n = axis.len();
    let grid = |p: usize| (axis[p / n], axis[p % n]);
    Some(BreakTest {
        improvement_m_s: improvement,
        ratio: f64::NAN,
        n_casts: all.len(),
        before_deg: grid(pb),
        after_deg: grid(pa),
    })
}

/// Where exactly a break found at position `p` of `compared` lies: of the
/// boundaries `p - 1`, `p`, `p + 1` (within the segment `lo..hi`), the one
/// that splits the casts around them (`reach + 1` each way) at least total
/// criterion. The test's centred sides favour no position, but its noise
/// can put the largest improvement one cast off.
fn locate(
    casts: &[CastProblem],
    raw: &[Option<Field>],
    compared: &[usize],
    (p, lo, hi, reach): (usize, usize, usize, usize),
    grid: &Grid,
) -> usize {
    let (b, e) = (p.saturating_sub(reach + 1).max(lo), (p + reach + 1).min(hi));
    let fields = resampled(casts, raw, &compared[b..e], compared[p], grid);
    let cost = |q: usize| best(&fields[..q - b]).1 + best(&fields[q - b..]).1;
    (p - 1..=p + 1)
        .filter(|&q| q > b && q < e)
        .map(|q| (q, cost(q)))
        .min_by(|x, y| x.1.total_cmp(&y.1))
        .map_or(p, |(q, _)| q)
}

/// Each cast's segment within its group (0, 1, ... in station order; a
/// break starts the next) and, at the first cast of each segment after the
/// first, the test that found the break. Only casts with a raw field take
/// part. A boundary is tested with up to `window / 2 + 1` compared casts
/// on each side and at least 2, within the segment found so far (so a
/// change after the first or before the last compared cast of a segment
/// is not seen); the largest improvement above [`BREAK_RATIO`] times the
/// group's upper quartile (and above [`MIN_IMPROVEMENT_M_S`]) is taken,
/// placed by [`locate`], and the search goes on within the parts. A group
/// with fewer than [`MIN_BOUNDARIES`] testable boundaries is not searched.
pub(crate) fn segments(
    casts: &[CastProblem],
    raw: &[Option<Field>],
    cfg: &SearchConfig,
) -> (Vec<usize>, Vec<Option<BreakTest>>) {
    let mut segment = vec![0; casts.len()];
    let mut tests = vec![None; casts.len()];
    if !cfg.detect_breaks {
        return (segment, tests);
    }
    let Some(axis) = raw.iter().flatten().next().map(|f| f.axis_deg.clone()) else {
        return (segment, tests);
    };
    let grid = Grid::new(&axis);
    let reach = cfg.window / 2 + 1;
    for g in group_order(casts) {
        let members: Vec<usize> = (0..casts.len()).filter(|&k| casts[k].group == g).collect();
        let compared: Vec<usize> = members
            .iter()
            .copied()
            .filter(|&k| raw[k].is_some())
            .collect();
        // Breaks as positions p in `compared` (a break before compared[p]).
        let mut cuts: Vec<usize> = Vec::new();
        let mut found: Vec<(usize, BreakTest)> = Vec::new();
        let mut memo: HashMap<(usize, usize, usize), Option<BreakTest>> = HashMap::new();
        let mut scale = None;
        loop {
            let bounds = |p: usize| {
                let lo = cuts.iter().copied().filter(|&c| c <= p).max().unwrap_or(0);
                let hi = cuts
                    .iter()
                    .copied()
                    .filter(|&c| c > p)
                    .min()
                    .unwrap_or(compared.len());
                (lo, hi)
            };
            // Each boundary's sides, and its test (kept from the last round
            // where the sides are the same).
            let sides: Vec<(usize, usize, usize)> = (2..compared.len().saturating_sub(1))
                .filter(|p| !cuts.contains(p))
                .filter_map(|p| {
                    let (lo, hi) = bounds(p - 1);
                    let (b, e) = (p.saturating_sub(reach).max(lo), (p + reach).min(hi));
                    (p - b >= 2 && e - p >= 2).then_some((b, p, e))
                })
                .collect();
            let fresh: Vec<_> = sides
                .par_iter()
                .filter(|s| !memo.contains_key(*s))
                .map(|&(b, p, e)| {
                    let t = test_boundary(casts, raw, &compared[b..p], &compared[p..e], &grid);
                    ((b, p, e), t)
                })
                .collect();
            memo.extend(fresh);
            let tested: Vec<(usize, BreakTest)> = sides
                .iter()
                .filter_map(|s| Some((s.1, memo.get(s).copied().flatten()?)))
                .collect();
            // The scale of no change: the upper quartile of the first
            // round, over the whole group.
            let m = *scale.get_or_insert_with(|| {
                let mut v: Vec<f64> = tested.iter().map(|(_, t)| t.improvement_m_s).collect();
                v.sort_by(f64::total_cmp);
                (v.len() >= MIN_BOUNDARIES).then(|| v[3 * (v.len() - 1) / 4])
            });
            let Some(m) = m.filter(|m| *m > 0.0) else {
                break;
            };
            let top = tested
                .into_iter()
                .map(|(p, t)| {
                    (
                        p,
                        BreakTest {
                            ratio: t.improvement_m_s / m,
                            ..t
                        },
                    )
                })
                .filter(|(_, t)| t.ratio > BREAK_RATIO && t.improvement_m_s > MIN_IMPROVEMENT_M_S)
                .max_by(|x, y| x.1.ratio.total_cmp(&y.1.ratio));
            let Some((p, t)) = top else { break };
            let (lo, hi) = bounds(p - 1);
            let q = locate(casts, raw, &compared, (p, lo, hi, reach), &grid);
            // The test as at the break's place (the same where `locate`
            // kept it).
            let (b, e) = (q.saturating_sub(reach).max(lo), (q + reach).min(hi));
            let t = test_boundary(casts, raw, &compared[b..q], &compared[q..e], &grid).map_or(
                t,
                |at| BreakTest {
                    ratio: at.improvement_m_s / m,
                    ..at
                },
            );
            cuts.push(q);
            found.push((q, t));
        }
        cuts.sort_unstable();
        for &k in &members {
            // A cast's segment: the breaks at or before it in station order.
            segment[k] = cuts.iter().filter(|&&p| compared[p] <= k).count();
        }
        for (p, t) in found {
            tests[compared[p]] = Some(t);
        }
    }
    (segment, tests)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_amplitude_table_inverts_and_matches_the_model() {
        // c1(r) of the 2-D model: r to first order (r in radians as
        // degrees), 4 / pi radians at r -> 1; the table's inverse within
        // 1e-3 of r (linear interpolation over steps of 0.00475).
        let t = Amplitude::new();
        assert!((t.of_r(0.01) - 0.01f64.to_degrees()).abs() < 1e-3);
        for r in [0.05, 0.3, 0.6, 0.9] {
            let p = Planar::new(r, 0.0).unwrap();
            let exact = ladcp_compass::first_harmonic(|h| p.correction_deg(h), 720)
                .sinusoid
                .amplitude_deg();
            assert!((t.of_r(r) - exact).abs() < 0.01, "r {r}");
            assert!((t.r_of(exact) - r).abs() < 1e-3, "r {r}");
        }
        assert!(t.r_of(80.0).is_nan());
    }

    #[test]
    fn bilinear_reproduces_a_plane_and_is_infinite_off_the_grid() {
        let axis: Vec<f64> = (0..5).map(|k| -2.0 + k as f64).collect();
        let values = (0..25)
            .map(|p| 3.0 * axis[p / 5] - 2.0 * axis[p % 5] + 1.0)
            .collect();
        let f = Field {
            axis_deg: axis,
            values,
        };
        assert!((at(&f, 0.3, -1.7) - (0.9 + 3.4 + 1.0)).abs() < 1e-12);
        assert!((at(&f, 2.0, 2.0) - (6.0 - 4.0 + 1.0)).abs() < 1e-12);
        assert!(at(&f, 2.1, 0.0).is_infinite());
    }
}
