//! A symmetric multigrid V-cycle for 5-point operators on masked grids, used as the
//! preconditioner of the Laplace reference's conjugate gradients.
//!
//! A level is a symmetric positive definite matrix on the active cells of a `width x height`
//! grid whose off-diagonal entries couple 4-neighbours only: `A_ii = diag_i`, `A_ij = -w`.
//! The next level aggregates 2x2 blocks of cells (piecewise-constant prolongation P, Galerkin
//! coarse operator `P^T A P`), which keeps the 5-point structure on any mask. Smoothing is
//! Gauss–Seidel, forward before and backward after the coarse correction, and the coarsest
//! level is solved by dense Cholesky, so the cycle is a symmetric positive definite
//! preconditioner.

/// No neighbour / inactive cell.
const NONE: u32 = u32::MAX;
/// The coarsest level has at most this many unknowns.
const COARSEST: usize = 256;
/// Gauss–Seidel sweeps before and after the coarse correction.
const SMOOTHING: usize = 2;

/// One level: the operator on its active cells.
#[derive(Debug, Clone)]
pub(super) struct Level {
    width: usize,
    height: usize,
    /// Grid cell of each unknown.
    cells: Vec<usize>,
    /// Diagonal entry per unknown.
    pub(super) diag: Vec<f64>,
    /// Neighbour unknown per direction (-x, +x, -y, +y), or NONE.
    pub(super) neighbours: Vec<[u32; 4]>,
    /// Coupling weight per direction (`A_ij = -weight`).
    pub(super) weights: Vec<[f64; 4]>,
}

impl Level {
    /// A level on `width x height` cells whose unknowns sit at `cells` (increasing), with
    /// diagonal `diag` and couplings of 1 between 4-neighbouring unknowns.
    pub(super) fn unit_links(width: usize, height: usize, cells: Vec<usize>, diag: Vec<f64>) -> Self {
        let mut index = vec![NONE; width * height];
        for (i, &c) in cells.iter().enumerate() {
            index[c] = i as u32;
        }
        let mut neighbours = Vec::with_capacity(cells.len());
        let mut weights = Vec::with_capacity(cells.len());
        for &c in &cells {
            let (x, y) = (c % width, c / width);
            let n = [
                if x > 0 { index[c - 1] } else { NONE },
                if x + 1 < width { index[c + 1] } else { NONE },
                if y > 0 { index[c - width] } else { NONE },
                if y + 1 < height { index[c + width] } else { NONE },
            ];
            neighbours.push(n);
            weights.push(n.map(|j| if j == NONE { 0.0 } else { 1.0 }));
        }
        Self { width, height, cells, diag, neighbours, weights }
    }

    /// Number of unknowns.
    pub(super) fn len(&self) -> usize {
        self.cells.len()
    }

    /// `y = A x`.
    pub(super) fn apply(&self, x: &[f64], y: &mut [f64]) {
        for i in 0..self.len() {
            let mut v = self.diag[i] * x[i];
            for k in 0..4 {
                let j = self.neighbours[i][k];
                if j != NONE {
                    v -= self.weights[i][k] * x[j as usize];
                }
            }
            y[i] = v;
        }
    }

    fn relax(&self, i: usize, b: &[f64], x: &mut [f64]) {
        let mut v = b[i];
        for k in 0..4 {
            let j = self.neighbours[i][k];
            if j != NONE {
                v += self.weights[i][k] * x[j as usize];
            }
        }
        x[i] = v / self.diag[i];
    }

    /// The 2x2-aggregated level `P^T A P` and the aggregate of each unknown.
    fn coarsen(&self) -> (Level, Vec<u32>) {
        let (cw, ch) = (self.width.div_ceil(2), self.height.div_ceil(2));
        let coarse_cell = |c: usize| (c / self.width / 2) * cw + (c % self.width) / 2;
        let mut index = vec![NONE; cw * ch];
        for &c in &self.cells {
            index[coarse_cell(c)] = 0;
        }
        let mut cells = Vec::new();
        for (cc, slot) in index.iter_mut().enumerate() {
            if *slot == 0 {
                *slot = cells.len() as u32;
                cells.push(cc);
            }
        }
        let aggregate: Vec<u32> = self.cells.iter().map(|&c| index[coarse_cell(c)]).collect();
        let n = cells.len();
        let mut diag = vec![0.0; n];
        let mut weights = vec![[0.0; 4]; n];
        let mut neighbours = vec![[NONE; 4]; n];
        for i in 0..self.len() {
            let a = aggregate[i] as usize;
            diag[a] += self.diag[i];
            for k in 0..4 {
                let j = self.neighbours[i][k];
                if j == NONE {
                    continue;
                }
                let b = aggregate[j as usize];
                if b as usize == a {
                    diag[a] -= self.weights[i][k];
                } else {
                    neighbours[a][k] = b;
                    weights[a][k] += self.weights[i][k];
                }
            }
        }
        (Level { width: cw, height: ch, cells, diag, neighbours, weights }, aggregate)
    }

    /// The dense lower Cholesky factor of the level's matrix (row-major `n x n`).
    fn cholesky(&self) -> Vec<f64> {
        let n = self.len();
        let mut a = vec![0.0; n * n];
        for i in 0..n {
            a[i * n + i] = self.diag[i];
            for k in 0..4 {
                let j = self.neighbours[i][k];
                if j != NONE {
                    a[i * n + j as usize] -= self.weights[i][k];
                }
            }
        }
        for j in 0..n {
            let mut d = a[j * n + j];
            for k in 0..j {
                d -= a[j * n + k] * a[j * n + k];
            }
            let d = d.max(f64::MIN_POSITIVE).sqrt();
            a[j * n + j] = d;
            for i in j + 1..n {
                let mut v = a[i * n + j];
                for k in 0..j {
                    v -= a[i * n + k] * a[j * n + k];
                }
                a[i * n + j] = v / d;
            }
        }
        a
    }
}

/// The hierarchy: levels, aggregates between them and the coarsest factor.
#[derive(Debug, Clone)]
pub(super) struct Multigrid {
    levels: Vec<Level>,
    aggregates: Vec<Vec<u32>>,
    coarsest: Vec<f64>,
}

impl Multigrid {
    /// Coarsens `fine` until at most [`COARSEST`] unknowns remain.
    pub(super) fn new(fine: Level) -> Self {
        let mut levels = vec![fine];
        let mut aggregates = Vec::new();
        loop {
            let last = levels.last().expect("at least the fine level");
            if last.len() <= COARSEST || (last.width == 1 && last.height == 1) {
                break;
            }
            let (coarse, aggregate) = last.coarsen();
            aggregates.push(aggregate);
            levels.push(coarse);
        }
        let coarsest = levels.last().expect("at least the fine level").cholesky();
        Self { levels, aggregates, coarsest }
    }

    /// The fine level.
    pub(super) fn fine(&self) -> &Level {
        &self.levels[0]
    }

    /// Number of levels.
    pub(super) fn depth(&self) -> usize {
        self.levels.len()
    }

    /// `x = M^-1 b`: one V-cycle from zero.
    pub(super) fn precondition(&self, b: &[f64], x: &mut [f64]) {
        self.cycle(0, b, x);
    }

    fn cycle(&self, l: usize, b: &[f64], x: &mut [f64]) {
        let level = &self.levels[l];
        if l + 1 == self.levels.len() {
            self.solve_coarsest(b, x);
            return;
        }
        x.fill(0.0);
        for _ in 0..SMOOTHING {
            for i in 0..level.len() {
                level.relax(i, b, x);
            }
        }
        let mut r = vec![0.0; level.len()];
        level.apply(x, &mut r);
        let aggregate = &self.aggregates[l];
        let mut rc = vec![0.0; self.levels[l + 1].len()];
        for i in 0..level.len() {
            rc[aggregate[i] as usize] += b[i] - r[i];
        }
        let mut ec = vec![0.0; rc.len()];
        self.cycle(l + 1, &rc, &mut ec);
        for i in 0..level.len() {
            x[i] += ec[aggregate[i] as usize];
        }
        for _ in 0..SMOOTHING {
            for i in (0..level.len()).rev() {
                level.relax(i, b, x);
            }
        }
    }

    fn solve_coarsest(&self, b: &[f64], x: &mut [f64]) {
        let n = b.len();
        let l = &self.coarsest;
        for i in 0..n {
            let mut v = b[i];
            for k in 0..i {
                v -= l[i * n + k] * x[k];
            }
            x[i] = v / l[i * n + i];
        }
        for i in (0..n).rev() {
            let mut v = x[i];
            for k in i + 1..n {
                v -= l[k * n + i] * x[k];
            }
            x[i] = v / l[i * n + i];
        }
    }
}
