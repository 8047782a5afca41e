//! Error measures of the AO tests (included with `#[path]` by the test files that use both).

/// RMSE of `a` against `b` over the pixels where both are finite.
pub(crate) fn rmse(a: &[f32], b: &[f32]) -> f64 {
    let (sum, n) = a
        .iter()
        .zip(b)
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .fold((0.0, 0usize), |(s, n), (x, y)| (s + ((x - y) as f64).powi(2), n + 1));
    (sum / n.max(1) as f64).sqrt()
}

/// Largest |a - b|; NaN on one side only counts as infinite.
pub(crate) fn max_error(a: &[f32], b: &[f32]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| match (x.is_nan(), y.is_nan()) {
            (true, true) => 0.0,
            (false, false) => ((x - y) as f64).abs(),
            _ => f64::INFINITY,
        })
        .fold(0.0, f64::max)
}
