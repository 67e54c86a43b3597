//! Linear interpolation in a table, written once.

/// Linear interpolation of `y(x)` at `at` in a table whose `x` increases:
/// `None` outside `[x[0], x[n-1]]`, with fewer than two points, or when the
/// lengths differ; between two equal `x` the first `y`. A missing (NaN)
/// neighbour gives NaN.
pub fn linear(x: &[f64], y: &[f64], at: f64) -> Option<f64> {
    if x.len() < 2 || y.len() != x.len() {
        return None;
    }
    let (&x0, &x1) = (x.first()?, x.last()?);
    if !(x0..=x1).contains(&at) {
        return None;
    }
    let k = x.partition_point(|&v| v < at).clamp(1, x.len() - 1);
    let (a, b) = (x[k - 1], x[k]);
    let f = if b > a { (at - a) / (b - a) } else { 0.0 };
    Some(y[k - 1] + f * (y[k] - y[k - 1]))
}

/// [`linear`] with `at` held inside the table: the first `y` before it,
/// the last after it; `None` only for fewer than two points or differing
/// lengths.
pub fn linear_clamped(x: &[f64], y: &[f64], at: f64) -> Option<f64> {
    let (&x0, &x1) = (x.first()?, x.last()?);
    linear(x, y, at.clamp(x0.min(x1), x1.max(x0)))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A straight line is reproduced exactly at the nodes and to rounding
    /// between them (1e-12); outside, `None`, or the end values clamped.
    #[test]
    fn straight_lines_and_ends() {
        let x = [0.0, 1.0, 3.0, 4.0];
        let y: Vec<f64> = x.iter().map(|v| 2.0 * v - 1.0).collect();
        for (at, want) in [(0.0, -1.0), (0.5, 0.0), (2.0, 3.0), (4.0, 7.0)] {
            assert!((linear(&x, &y, at).unwrap() - want).abs() < 1e-12, "{at}");
        }
        assert_eq!(linear(&x, &y, -0.1), None);
        assert_eq!(linear(&x, &y, 4.1), None);
        assert_eq!(linear(&x[..1], &y[..1], 0.0), None);
        assert_eq!(linear(&x, &y[..3], 1.0), None);
        assert_eq!(linear_clamped(&x, &y, -5.0), Some(-1.0));
        assert_eq!(linear_clamped(&x, &y, 9.0), Some(7.0));
        assert!(
            linear(&x, &[0.0, f64::NAN, 1.0, 2.0], 0.5)
                .unwrap()
                .is_nan()
        );
    }
}
