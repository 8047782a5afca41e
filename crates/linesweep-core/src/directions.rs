//! Direction sets: well-spread unit vectors on S^(n-1) (thesis 5.4.1, 5.4.2).

use crate::error::{Result, SweepError};
use crate::rng::SplitMix64;
use crate::vector::{dot, normalized};

/// Options for [`DirectionSet::spread`].
#[derive(Debug, Clone, PartialEq)]
pub struct SpreadOptions {
    /// Seed of the random start positions and of the jitter.
    pub seed: u64,
    /// Treat `d` and `-d` as the same line: spread lines rather than directions
    /// (for apps that sweep both ways of a line at once).
    pub lines: bool,
    /// Stratified jitter as a fraction of the bound, which is half the distance to the
    /// nearest neighbour: 0 = none, 1 = the full bound (thesis 5.4.2).
    pub jitter: f64,
    /// Most repulsion iterations.
    pub max_iterations: usize,
}

impl Default for SpreadOptions {
    fn default() -> Self {
        Self { seed: 0x5eed, lines: false, jitter: 0.0, max_iterations: 4000 }
    }
}

/// A set of unit direction vectors in n dimensions, stored row by row.
#[derive(Debug, Clone, PartialEq)]
pub struct DirectionSet {
    dim: usize,
    data: Vec<f64>,
}

impl DirectionSet {
    /// Directions given by the caller; each is normalised. Zero or non-finite vectors are errors.
    pub fn from_vectors(dim: usize, vectors: &[Vec<f64>]) -> Result<Self> {
        if vectors.is_empty() {
            return Err(SweepError::NoDirections);
        }
        if dim == 0 {
            return Err(SweepError::InvalidDirection("dimension must be at least 1".into()));
        }
        let mut data = Vec::with_capacity(dim * vectors.len());
        for (i, v) in vectors.iter().enumerate() {
            if v.len() != dim {
                return Err(SweepError::DimensionMismatch {
                    what: "direction",
                    expected: dim,
                    found: v.len(),
                });
            }
            let u = normalized(v).ok_or_else(|| {
                SweepError::InvalidDirection(format!("direction {i} is zero or not finite: {v:?}"))
            })?;
            data.extend(u);
        }
        Ok(Self { dim, data })
    }

    /// `count` well-spread directions in `dim` dimensions by mutual repulsion
    /// (Coulomb energy on the sphere, minimised with a backtracking step), then jittered.
    pub fn spread(dim: usize, count: usize, options: &SpreadOptions) -> Result<Self> {
        if count == 0 {
            return Err(SweepError::NoDirections);
        }
        if dim == 0 {
            return Err(SweepError::InvalidDirection("dimension must be at least 1".into()));
        }
        if !(0.0..=1.0).contains(&options.jitter) {
            return Err(SweepError::InvalidDirection(format!(
                "jitter {} must lie in [0, 1]",
                options.jitter
            )));
        }
        if dim == 1 {
            return Self::spread_1d(count, options.lines);
        }
        let mut rng = SplitMix64::new(options.seed);
        let mut points: Vec<Vec<f64>> = (0..count)
            .map(|_| {
                loop {
                    let v: Vec<f64> = (0..dim).map(|_| rng.next_normal()).collect();
                    if let Some(u) = normalized(&v) {
                        break u;
                    }
                }
            })
            .collect();
        repel(&mut points, options.lines, options.max_iterations);
        if options.jitter > 0.0 {
            jitter(&mut points, options.lines, options.jitter, &mut rng);
        }
        Ok(Self { dim, data: points.concat() })
    }

    fn spread_1d(count: usize, lines: bool) -> Result<Self> {
        match (count, lines) {
            (1, _) => Ok(Self { dim: 1, data: vec![1.0] }),
            (2, false) => Ok(Self { dim: 1, data: vec![1.0, -1.0] }),
            _ => Err(SweepError::InvalidDirection(format!(
                "one dimension has only {} distinct {}; asked for {count}",
                if lines { 1 } else { 2 },
                if lines { "line" } else { "directions" }
            ))),
        }
    }

    /// Dimension n of each direction.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Number of directions.
    pub fn len(&self) -> usize {
        self.data.len() / self.dim
    }

    /// Whether the set is empty (never, for a constructed set).
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// Direction `i` as a unit vector.
    pub fn get(&self, i: usize) -> &[f64] {
        &self.data[i * self.dim..(i + 1) * self.dim]
    }

    /// Iterator over the directions.
    pub fn iter(&self) -> impl Iterator<Item = &[f64]> {
        self.data.chunks_exact(self.dim)
    }

    /// The smallest angle between two directions, in radians (for lines, between two lines).
    pub fn min_separation(&self, lines: bool) -> f64 {
        let mut best = f64::INFINITY;
        for i in 0..self.len() {
            for j in i + 1..self.len() {
                let c = dot(self.get(i), self.get(j));
                let c = if lines { c.abs() } else { c };
                best = best.min(c.clamp(-1.0, 1.0).acos());
            }
        }
        best
    }

    /// The set reordered for progressive results (thesis 8.1): each direction is followed by
    /// the remaining one most opposite to it, and each next pair is the one farthest from
    /// those already taken, so every prefix of even length is balanced and well spread.
    pub fn ordered_for_batches(&self) -> Self {
        let n = self.len();
        let mut used = vec![false; n];
        let mut order = Vec::with_capacity(n);
        while order.len() < n {
            let first = (0..n)
                .filter(|&i| !used[i])
                .max_by(|&a, &b| {
                    self.distance_to_taken(a, &order)
                        .total_cmp(&self.distance_to_taken(b, &order))
                        .then(b.cmp(&a))
                })
                .expect("an unused direction remains");
            used[first] = true;
            order.push(first);
            if let Some(partner) = (0..n).filter(|&j| !used[j]).min_by(|&a, &b| {
                dot(self.get(first), self.get(a)).total_cmp(&dot(self.get(first), self.get(b)))
            }) {
                used[partner] = true;
                order.push(partner);
            }
        }
        Self { dim: self.dim, data: order.iter().flat_map(|&i| self.get(i).to_vec()).collect() }
    }

    fn distance_to_taken(&self, i: usize, taken: &[usize]) -> f64 {
        taken.iter().map(|&j| 1.0 - dot(self.get(i), self.get(j))).fold(f64::INFINITY, f64::min)
    }
}

/// Coulomb energy of the configuration; for lines each point also repels the others' antipodes.
fn energy(points: &[Vec<f64>], lines: bool) -> f64 {
    let mut e = 0.0;
    for i in 0..points.len() {
        for j in i + 1..points.len() {
            let c = dot(&points[i], &points[j]);
            e += 1.0 / (2.0 - 2.0 * c).max(1e-24).sqrt();
            if lines {
                e += 1.0 / (2.0 + 2.0 * c).max(1e-24).sqrt();
            }
        }
    }
    e
}

/// Tangential Coulomb forces on every point.
fn forces(points: &[Vec<f64>], lines: bool) -> Vec<Vec<f64>> {
    let dim = points[0].len();
    let mut f = vec![vec![0.0; dim]; points.len()];
    for i in 0..points.len() {
        for j in 0..points.len() {
            if i == j {
                continue;
            }
            for sign in if lines { &[1.0, -1.0][..] } else { &[1.0][..] } {
                let diff: Vec<f64> = (0..dim).map(|k| points[i][k] - sign * points[j][k]).collect();
                let r2 = dot(&diff, &diff).max(1e-24);
                let scale = 1.0 / (r2 * r2.sqrt());
                f[i].iter_mut().zip(&diff).for_each(|(a, b)| *a += scale * b);
            }
        }
        let radial = dot(&f[i], &points[i]);
        let p = points[i].clone();
        f[i].iter_mut().zip(&p).for_each(|(a, b)| *a -= radial * b);
    }
    f
}

fn repel(points: &mut [Vec<f64>], lines: bool, max_iterations: usize) {
    if points.len() < 2 {
        return;
    }
    let mut step = 0.1;
    let mut e = energy(points, lines);
    for _ in 0..max_iterations {
        let f = forces(points, lines);
        let fmax = f.iter().map(|v| dot(v, v).sqrt()).fold(0.0, f64::max);
        if fmax < 1e-14 {
            break;
        }
        let trial: Vec<Vec<f64>> = points
            .iter()
            .zip(&f)
            .map(|(p, fi)| {
                let moved: Vec<f64> = p.iter().zip(fi).map(|(a, b)| a + step * b / fmax).collect();
                normalized(&moved).unwrap_or_else(|| p.clone())
            })
            .collect();
        let e_trial = energy(&trial, lines);
        if e_trial < e {
            points.clone_from_slice(&trial);
            e = e_trial;
            step = (step * 1.25).min(0.5);
        } else {
            step *= 0.5;
            if step < 1e-10 {
                break;
            }
        }
    }
}

fn jitter(points: &mut [Vec<f64>], lines: bool, amount: f64, rng: &mut SplitMix64) {
    let original = points.to_vec();
    for (i, p) in points.iter_mut().enumerate() {
        let nearest = original
            .iter()
            .enumerate()
            .filter(|&(j, _)| j != i)
            .map(|(_, q)| {
                let c = dot(&original[i], q);
                (if lines { c.abs() } else { c }).clamp(-1.0, 1.0).acos()
            })
            .fold(std::f64::consts::PI, f64::min);
        let bound = 0.5 * nearest * amount;
        let dim = p.len();
        let g: Vec<f64> = (0..dim).map(|_| rng.next_normal()).collect();
        let radial = dot(&g, p);
        let tangent: Vec<f64> = g.iter().zip(p.iter()).map(|(a, b)| a - radial * b).collect();
        let Some(t) = normalized(&tangent) else {
            continue;
        };
        // Uniform in the geodesic disc of radius `bound`, so the point cannot pass a neighbour.
        let angle = bound * rng.next_f64().powf(1.0 / (dim as f64 - 1.0).max(1.0));
        let moved: Vec<f64> = p.iter().zip(&t).map(|(a, b)| a * angle.cos() + b * angle.sin()).collect();
        *p = normalized(&moved).unwrap_or_else(|| p.clone());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_d_spread_is_even() {
        for k in [3, 8, 16, 33] {
            let set = DirectionSet::spread(2, k, &SpreadOptions::default()).unwrap();
            let gap = set.min_separation(false);
            let ideal = std::f64::consts::TAU / k as f64;
            assert!((gap - ideal).abs() <= 0.01 * ideal, "k={k}: gap {gap} vs {ideal}");
        }
    }

    #[test]
    fn three_d_twelve_is_an_icosahedron() {
        let set = DirectionSet::spread(3, 12, &SpreadOptions::default()).unwrap();
        let ico = (1.0f64 / 5.0f64.sqrt()).acos();
        let sep = set.min_separation(false);
        assert!((sep - ico).abs() <= 0.05 * ico, "{sep} vs {ico}");
    }

    #[test]
    fn lines_spread_over_half_circle() {
        let set = DirectionSet::spread(2, 8, &SpreadOptions { lines: true, ..Default::default() }).unwrap();
        let ideal = std::f64::consts::PI / 8.0;
        assert!((set.min_separation(true) - ideal).abs() < 0.01 * ideal);
    }

    #[test]
    fn jitter_is_seeded_and_bounded() {
        let opts = SpreadOptions { jitter: 1.0, ..Default::default() };
        let a = DirectionSet::spread(3, 20, &opts).unwrap();
        let b = DirectionSet::spread(3, 20, &opts).unwrap();
        assert_eq!(a, b);
        let straight = DirectionSet::spread(3, 20, &SpreadOptions::default()).unwrap();
        let nn = straight.min_separation(false);
        for (p, q) in a.iter().zip(straight.iter()) {
            assert!(dot(p, q).clamp(-1.0, 1.0).acos() <= 0.5 * nn * 1.5 + 1e-9);
        }
        assert_ne!(a, straight);
    }

    #[test]
    fn batch_order_pairs_opposites() {
        let set = DirectionSet::spread(2, 16, &SpreadOptions::default()).unwrap().ordered_for_batches();
        for pair in 0..8 {
            let c = dot(set.get(2 * pair), set.get(2 * pair + 1));
            assert!(c < -0.99, "pair {pair}: cos {c}");
        }
    }

    #[test]
    fn bad_input_is_an_error() {
        assert_eq!(DirectionSet::spread(2, 0, &SpreadOptions::default()), Err(SweepError::NoDirections));
        assert!(DirectionSet::from_vectors(2, &[vec![0.0, 0.0]]).is_err());
        assert!(DirectionSet::from_vectors(2, &[vec![f64::NAN, 1.0]]).is_err());
        assert!(DirectionSet::from_vectors(3, &[vec![1.0, 0.0]]).is_err());
    }
}
