//! The reference: the generalised winding number (Jacobson et al. 2013) at every voxel centre,
//! inside where w >= 0.5, multithreaded on the CPU in `f64`.
//!
//! [`winding_numbers`] sums every triangle's solid angle (van Oosterom and Strackee) at every
//! voxel: exact for any mesh, `O(voxels x triangles)`. For a closed, consistently oriented mesh
//! the winding number is the signed count of surface crossings along any ray from the point,
//! so [`winding_numbers_by_crossings`] counts them along each x-row of voxel centres instead:
//! the same numbers, `O(rows x triangles per row)`. [`reference()`] picks the applicable one.

use rayon::prelude::*;

use super::InsideError;
use super::grid::VoxelGrid;
use super::mesh::{Mesh, cross, dot, sub};

/// Which evaluation [`reference()`] used.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum WindingMethod {
    /// Solid angles of all triangles summed at each voxel.
    SolidAngles,
    /// Signed crossings along x-rows (closed, consistently oriented meshes).
    Crossings,
}

/// Winding numbers of the cleaned `mesh` at every voxel centre of `grid`, x fastest, and the
/// method used: crossings for a closed oriented mesh, solid angles otherwise.
pub fn reference(mesh: &Mesh, grid: &VoxelGrid) -> Result<(Vec<f32>, WindingMethod), InsideError> {
    let (mesh, facts) = mesh.cleaned()?;
    Ok(if facts.oriented_closed {
        (winding_numbers_by_crossings(&mesh, grid)?, WindingMethod::Crossings)
    } else {
        (winding_numbers(&mesh, grid), WindingMethod::SolidAngles)
    })
}

/// Occupancy from winding numbers: 1 where w >= 0.5.
pub fn occupancy(winding: &[f32]) -> Vec<u8> {
    winding.iter().map(|&w| u8::from(w >= 0.5)).collect()
}

fn triangles_f64(mesh: &Mesh) -> Vec<[[f64; 3]; 3]> {
    (0..mesh.triangles.len()).map(|i| mesh.corners(i).map(|p| p.map(f64::from))).collect()
}

/// Solid angle of triangle `t` seen from `p`, over 4 pi.
fn solid_angle_fraction(t: &[[f64; 3]; 3], p: [f64; 3]) -> f64 {
    let (a, b, c) = (sub(t[0], p), sub(t[1], p), sub(t[2], p));
    let (la, lb, lc) = (dot(a, a).sqrt(), dot(b, b).sqrt(), dot(c, c).sqrt());
    let num = dot(a, cross(b, c));
    let den = la * lb * lc + dot(a, b) * lc + dot(a, c) * lb + dot(b, c) * la;
    num.atan2(den) / (2.0 * std::f64::consts::PI)
}

/// Generalised winding number at every voxel centre by summing solid angles.
pub fn winding_numbers(mesh: &Mesh, grid: &VoxelGrid) -> Vec<f32> {
    let tris = triangles_f64(mesh);
    let [nx, ny, _] = grid.dims;
    let mut out = vec![0f32; grid.len()];
    out.par_chunks_mut(nx as usize).enumerate().for_each(|(row, slot)| {
        let (j, k) = (row as u32 % ny, row as u32 / ny);
        for (i, w) in slot.iter_mut().enumerate() {
            let p = grid.centre([i as u32, j, k]);
            *w = tris.iter().map(|t| solid_angle_fraction(t, p)).sum::<f64>() as f32;
        }
    });
    out
}

/// Sign of the 2-D edge function of `p -> q` at the origin, with the symbolic perturbation
/// of the origin by (d1, d2), 0 < d2 << d1, for an exact zero; 0 for a point edge.
fn perturbed_side(p: [f64; 2], q: [f64; 2], p_key: [f32; 3], q_key: [f32; 3]) -> i32 {
    let e = if key_less(p_key, q_key) { p[0] * q[1] - p[1] * q[0] } else { -(q[0] * p[1] - q[1] * p[0]) };
    if e != 0.0 {
        return if e > 0.0 { 1 } else { -1 };
    }
    let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
    if dy < 0.0 || (dy == 0.0 && dx > 0.0) {
        1
    } else if dy > 0.0 || dx < 0.0 {
        -1
    } else {
        0
    }
}

fn key_less(a: [f32; 3], b: [f32; 3]) -> bool {
    a.iter().zip(&b).find(|(x, y)| x != y).is_some_and(|(x, y)| x < y)
}

/// Generalised winding number of a closed, consistently oriented mesh at every voxel centre,
/// as the signed number of crossings of the x-row before the centre (a crossing whose normal
/// points against +x enters: +1).
pub fn winding_numbers_by_crossings(mesh: &Mesh, grid: &VoxelGrid) -> Result<Vec<f32>, InsideError> {
    if !mesh.is_oriented_closed() {
        return Err(InsideError::Input(
            "winding numbers by crossings need a closed, consistently oriented mesh".into(),
        ));
    }
    let [nx, ny, nz] = grid.dims;
    let row_y = |j: u32| grid.origin[1] + (j as f64 + 0.5) * grid.voxel[1];
    let row_z = |k: u32| grid.origin[2] + (k as f64 + 0.5) * grid.voxel[2];
    let span = |lo: f64, hi: f64, axis: usize, n: u32| {
        let a = ((lo - grid.origin[axis]) / grid.voxel[axis] - 0.5).ceil().max(0.0);
        let b = ((hi - grid.origin[axis]) / grid.voxel[axis] - 0.5).floor().min(n as f64 - 1.0);
        (a as u32, b as i64)
    };
    let mut rows: Vec<Vec<u32>> = vec![Vec::new(); (ny * nz) as usize];
    for (i, t) in mesh.triangles.iter().enumerate() {
        let c = t.map(|v| mesh.positions[v as usize]);
        let lo = |a: usize| c.iter().map(|p| p[a] as f64).fold(f64::INFINITY, f64::min);
        let hi = |a: usize| c.iter().map(|p| p[a] as f64).fold(f64::NEG_INFINITY, f64::max);
        let (j0, j1) = span(lo(1), hi(1), 1, ny);
        let (k0, k1) = span(lo(2), hi(2), 2, nz);
        for k in k0 as i64..=k1 {
            for j in j0 as i64..=j1 {
                rows[(k as u32 * ny + j as u32) as usize].push(i as u32);
            }
        }
    }
    let mut out = vec![0f32; grid.len()];
    out.par_chunks_mut(nx as usize).zip(rows.par_iter()).enumerate().for_each(|(row, (slot, candidates))| {
        let (y, z) = (row_y(row as u32 % ny), row_z(row as u32 / ny));
        let mut crossings: Vec<(f64, i32)> = Vec::new();
        for &i in candidates {
            let keys = mesh.triangles[i as usize].map(|v| mesh.positions[v as usize]);
            let c = keys.map(|p| p.map(f64::from));
            let flat = c.map(|p| [p[1] - y, p[2] - z]);
            let s = [
                perturbed_side(flat[1], flat[2], keys[1], keys[2]),
                perturbed_side(flat[2], flat[0], keys[2], keys[0]),
                perturbed_side(flat[0], flat[1], keys[0], keys[1]),
            ];
            if s[0] == 0 || s[0] != s[1] || s[0] != s[2] {
                continue;
            }
            let n = cross(sub(c[1], c[0]), sub(c[2], c[0]));
            if n[0] == 0.0 {
                continue;
            }
            let x = c[0][0] - (n[1] * (y - c[0][1]) + n[2] * (z - c[0][2])) / n[0];
            crossings.push((x, if n[0] < 0.0 { 1 } else { -1 }));
        }
        crossings.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (mut w, mut next) = (0i32, 0usize);
        for (i, slot) in slot.iter_mut().enumerate() {
            let x = grid.origin[0] + (i as f64 + 0.5) * grid.voxel[0];
            while next < crossings.len() && crossings[next].0 < x {
                w += crossings[next].1;
                next += 1;
            }
            *slot = w as f32;
        }
    });
    Ok(out)
}
