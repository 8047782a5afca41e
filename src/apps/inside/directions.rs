//! Sweep directions whose snap rays are unions of a few straight lines through voxel centres.
//!
//! A SnapToGrid ray of step `s = (1, P1/Q, P2/Q)` (major axis first) visits at layer k the cell
//! `round(k P / Q)` off its base line, so its samples are not on one straight line; but the
//! samples `k = r, r + Q, r + 2Q, ...` are, for each residue r: a ray is Q straight "sub-lines"
//! through voxel centres. The inside test follows each sub-line exactly, so every vote is the
//! parity of a straight line through the voxel's own centre. Small denominators keep Q (and the
//! BVH queries per ray) small; the spread directions are moved to the nearest distinct
//! direction with slopes of denominator `Q`.

use linesweep_core::{DirectionSet, SpreadOptions};

use super::InsideError;

/// Largest snap denominator accepted (sub-lines per ray).
pub const MAX_DENOMINATOR: u32 = 16;

/// Every distinct direction `(Q, a, b)` (any axis order and signs, `|a|, |b| <= Q`) as a unit
/// vector, in a fixed order.
pub fn candidates(denominator: u32) -> Vec<[f64; 3]> {
    let q = denominator as i64;
    let mut primitive: Vec<[i64; 3]> = Vec::new();
    for x in -q..=q {
        for y in -q..=q {
            for z in -q..=q {
                let v = [x, y, z];
                if v.iter().map(|c| c.abs()).max() == Some(q) {
                    let g = v.iter().fold(0, |g, &c| gcd(g, c.abs()));
                    primitive.push(v.map(|c| c / g));
                }
            }
        }
    }
    primitive.sort_unstable();
    primitive.dedup();
    primitive
        .iter()
        .map(|v| {
            let n = (v.iter().map(|&c| (c * c) as f64).sum::<f64>()).sqrt();
            v.map(|c| c as f64 / n)
        })
        .collect()
}

fn gcd(a: i64, b: i64) -> i64 {
    if b == 0 { a } else { gcd(b, a % b) }
}

/// The smallest power-of-two denominator whose candidates number at least 1.5 times `count`.
pub fn auto_denominator(count: usize) -> u32 {
    let mut q = 1;
    while q < MAX_DENOMINATOR && candidates(q).len() * 2 < count * 3 {
        q *= 2;
    }
    q
}

/// `count` well-spread directions (seeded), each moved to the nearest not yet taken candidate
/// of `denominator` (a power of two), in the spread set's batch order.
pub fn snap_directions(count: usize, denominator: u32, seed: u64) -> Result<DirectionSet, InsideError> {
    if !denominator.is_power_of_two() || denominator > MAX_DENOMINATOR {
        return Err(InsideError::Input(format!(
            "snap denominator {denominator} must be a power of two up to {MAX_DENOMINATOR}"
        )));
    }
    let pool = candidates(denominator);
    if count > pool.len() {
        return Err(InsideError::Input(format!(
            "{count} directions need a larger snap denominator than {denominator} ({} directions available)",
            pool.len()
        )));
    }
    let spread =
        DirectionSet::spread(3, count, &SpreadOptions { seed, ..Default::default() })?.ordered_for_batches();
    let mut taken = vec![false; pool.len()];
    let mut chosen = Vec::with_capacity(count);
    for d in spread.iter() {
        let best = (0..pool.len())
            .filter(|&i| !taken[i])
            .max_by(|&i, &j| {
                let di: f64 = (0..3).map(|a| pool[i][a] * d[a]).sum();
                let dj: f64 = (0..3).map(|a| pool[j][a] * d[a]).sum();
                di.total_cmp(&dj).then(j.cmp(&i))
            })
            .expect("the pool holds more candidates than directions");
        taken[best] = true;
        chosen.push(pool[best].to_vec());
    }
    Ok(DirectionSet::from_vectors(3, &chosen)?)
}
