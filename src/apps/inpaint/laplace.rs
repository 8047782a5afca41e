//! The reference: the exact discrete Laplace solution (thesis eq. 6.2 at convergence).
//!
//! Unknown pixels solve the 5-point equation `sum over in-image neighbours q of (u_q - u_p) =
//! 0`, with known pixels fixed at their values (Dirichlet) and a zero gradient across the
//! image border (a neighbour outside the image is left out, which is the Neumann condition
//! of the cell-centred discretisation). Every channel is solved separately, in f64, by
//! conjugate gradients preconditioned with an aggregation multigrid V-cycle
//! (`multigrid`) until `||b - A x|| <= tolerance ||b||` (recomputed at the end).
//! The system is positive definite whenever a pixel is known: every connected set of unknown
//! pixels smaller than the image borders on a known one.

use rayon::prelude::*;
use serde::Serialize;

use super::InpaintError;
use super::mask::{Mask, Region};
use super::multigrid::{Level, Multigrid};
use super::problem::{Problem, problem};
use crate::io::Raster;

/// Stopping rule of the solver.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LaplaceOptions {
    /// Relative residual `||b - A x|| / ||b||` to reach (default 1e-6).
    pub tolerance: f64,
    /// Most conjugate-gradient iterations per channel before giving up (default 500).
    pub max_iterations: usize,
}

impl Default for LaplaceOptions {
    fn default() -> Self {
        Self { tolerance: 1e-6, max_iterations: 500 }
    }
}

/// A solved image and how the solve went.
#[derive(Debug, Clone)]
pub struct LaplaceOutput {
    /// The input with its unknown pixels replaced by the solution.
    pub image: Raster,
    /// What the solve did.
    pub report: LaplaceReport,
}

/// Figures of a solve.
#[derive(Debug, Clone, Serialize)]
pub struct LaplaceReport {
    /// Unknown pixels (the size of the system).
    pub unknowns: usize,
    /// The region the system lives on (the swept region of the sweep), `None` when nothing
    /// is unknown.
    pub region: Option<Region>,
    /// Multigrid levels.
    pub levels: usize,
    /// Conjugate-gradient iterations per channel.
    pub iterations: Vec<usize>,
    /// Final relative residual per channel, recomputed from the solution.
    pub relative_residual: Vec<f64>,
    /// Wall time of the solve including setup, ms.
    pub wall_ms: f64,
}

/// Solves the discrete Laplace equation for the unknown pixels of `image`.
pub fn solve(image: &Raster, mask: &Mask, options: &LaplaceOptions) -> Result<LaplaceOutput, InpaintError> {
    let start = std::time::Instant::now();
    if !(options.tolerance > 0.0 && options.tolerance < 1.0) {
        return Err(InpaintError::Input(format!("tolerance {} must lie in (0, 1)", options.tolerance)));
    }
    let Some(p) = problem(image, mask)? else {
        let report = LaplaceReport {
            unknowns: 0,
            region: None,
            levels: 0,
            iterations: vec![0; image.channels as usize],
            relative_residual: vec![0.0; image.channels as usize],
            wall_ms: start.elapsed().as_secs_f64() * 1e3,
        };
        return Ok(LaplaceOutput { image: image.clone(), report });
    };
    let system = System::new(&p);
    let mg = Multigrid::new(system.level.clone());
    let solved: Vec<(Vec<f64>, usize, f64)> = (0..p.channels)
        .into_par_iter()
        .map(|c| {
            let b = system.rhs(&p, c);
            pcg(&mg, &b, options)
        })
        .collect();
    if let Some((c, (_, iterations, residual))) =
        solved.iter().enumerate().find(|(_, (_, _, r))| r.is_nan() || *r > options.tolerance)
    {
        return Err(InpaintError::NotConverged {
            channel: c,
            iterations: *iterations,
            residual: *residual,
            tolerance: options.tolerance,
        });
    }
    let mut values = p.colours.clone();
    for (c, (x, _, _)) in solved.iter().enumerate() {
        for (i, &cell) in system.level_cells.iter().enumerate() {
            values[cell * p.channels + c] = x[i] as f32;
        }
    }
    let report = LaplaceReport {
        unknowns: system.level_cells.len(),
        region: Some(p.region),
        levels: mg.depth(),
        iterations: solved.iter().map(|s| s.1).collect(),
        relative_residual: solved.iter().map(|s| s.2).collect(),
        wall_ms: start.elapsed().as_secs_f64() * 1e3,
    };
    Ok(LaplaceOutput { image: p.paste(image, &values), report })
}

/// The linear system on the unknown cells of a problem region.
struct System {
    level: Level,
    /// Region cell of each unknown.
    level_cells: Vec<usize>,
}

impl System {
    fn new(p: &Problem) -> Self {
        let (w, h) = (p.width(), p.height());
        let cells: Vec<usize> = (0..w * h).filter(|&c| !p.known[c]).collect();
        let diag = cells.iter().map(|&c| p.image_neighbours(c).count() as f64).collect();
        Self { level: Level::unit_links(w, h, cells.clone(), diag), level_cells: cells }
    }

    /// Right-hand side of channel `c`: the sum of the known neighbours' values.
    fn rhs(&self, p: &Problem, c: usize) -> Vec<f64> {
        self.level_cells
            .iter()
            .map(|&cell| {
                p.image_neighbours(cell)
                    .filter(|&n| p.known[n])
                    .map(|n| p.colours[n * p.channels + c] as f64)
                    .sum()
            })
            .collect()
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Preconditioned conjugate gradients from zero: `(x, iterations, relative residual)`.
fn pcg(mg: &Multigrid, b: &[f64], options: &LaplaceOptions) -> (Vec<f64>, usize, f64) {
    let a = mg.fine();
    let n = b.len();
    let norm_b = dot(b, b).sqrt();
    let mut x = vec![0.0; n];
    if norm_b == 0.0 {
        return (x, 0, 0.0);
    }
    let mut r = b.to_vec();
    let mut z = vec![0.0; n];
    mg.precondition(&r, &mut z);
    let mut p = z.clone();
    let mut rz = dot(&r, &z);
    let mut q = vec![0.0; n];
    let mut iterations = 0;
    // Stop at half the tolerance: the recursive residual drifts from the true one in rounding.
    while iterations < options.max_iterations && dot(&r, &r).sqrt() > 0.5 * options.tolerance * norm_b {
        a.apply(&p, &mut q);
        let alpha = rz / dot(&p, &q);
        for i in 0..n {
            x[i] += alpha * p[i];
            r[i] -= alpha * q[i];
        }
        mg.precondition(&r, &mut z);
        let rz_next = dot(&r, &z);
        let beta = rz_next / rz;
        rz = rz_next;
        for i in 0..n {
            p[i] = z[i] + beta * p[i];
        }
        iterations += 1;
    }
    a.apply(&x, &mut q);
    let residual = b.iter().zip(&q).map(|(b, ax)| (b - ax) * (b - ax)).sum::<f64>().sqrt() / norm_b;
    (x, iterations, residual)
}
