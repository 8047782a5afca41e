//! Small dense-vector helpers on `&[f64]` used by the pattern math in any dimension.

/// Dot product.
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Euclidean length.
pub fn length(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}

/// `a` scaled to unit length; `None` for a zero or non-finite vector.
pub fn normalized(a: &[f64]) -> Option<Vec<f64>> {
    let l = length(a);
    (l.is_finite() && l > 0.0).then(|| a.iter().map(|x| x / l).collect())
}

/// An orthonormal basis whose first vector is the unit vector `d`; the others are
/// Gram–Schmidt completions against the coordinate axes, taken in order of increasing |d_i|.
pub fn orthonormal_basis(d: &[f64]) -> Vec<Vec<f64>> {
    let n = d.len();
    let mut basis = vec![d.to_vec()];
    let mut axes: Vec<usize> = (0..n).collect();
    axes.sort_by(|&a, &b| d[a].abs().total_cmp(&d[b].abs()).then(a.cmp(&b)));
    for axis in axes {
        if basis.len() == n {
            break;
        }
        let mut v = vec![0.0; n];
        v[axis] = 1.0;
        for b in &basis {
            let p = dot(&v, b);
            v.iter_mut().zip(b).for_each(|(x, y)| *x -= p * y);
        }
        if let Some(u) = normalized(&v).filter(|_| length(&v) > 1e-9) {
            basis.push(u);
        }
    }
    basis
}
