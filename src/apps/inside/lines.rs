//! The line kernel of snap directions: Rust twin of `shaders/inside_lines.wgsl` (see that file
//! for the method), operation by operation in `f32` and `i32`.
//!
//! A snap direction of sub-line count L (see [`super::directions`]) sweeps every voxel centre
//! on exactly one straight line of integer step `d` (`|d[major]| = L`). Each line's hits are
//! found from the triangles' side: a triangle is tested only against the lines its projection
//! along `d` may cover, with the watertight test of [`super::intersect`]. Each line then walks
//! its hits in `(t, triangle)` order and votes for whole runs of samples between two hits;
//! outside runs cost nothing, since every voxel gets exactly one vote per direction and the
//! totals are known. The votes are those of the per-sample condenser of [`super::sweep`] over
//! the same sub-lines: same origins, same ray parameters, same crossing rule.

use std::sync::atomic::{AtomicU32, Ordering};

use bytemuck::{Pod, Zeroable};
use rayon::prelude::*;

use super::InsideError;
use super::bvh::MeshBvh;
use super::intersect::{Hit, MISS_T, NO_HIT, RayFrame, T_END, hit_enters, segment_agrees};

/// WGSL of the three passes (after `shaders/inside_triangle.wgsl`).
pub const LINES_WGSL: &str = include_str!("../../../shaders/inside_lines.wgsl");

/// Cells by which a triangle's projected bounds are grown before its candidate lines are
/// taken, so that rounding never drops a line the exact test hits.
pub const CANDIDATE_MARGIN: f32 = 0.05;

/// Votes of an abstaining sample in a word before [`finish_vote`] (counted in the high half).
pub const ABSTAIN: u32 = 0x10000;

/// One direction's lines as the kernel reads them (64 bytes, the WGSL `LineFrame`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct LineFrame {
    /// `d / L`, cell units: the ray direction of the triangle test.
    pub step: [f32; 3],
    /// L: sub-lines of the direction, `|d[major]|`.
    pub lines: u32,
    /// Integer step between consecutive samples of a line, cells.
    pub d: [i32; 3],
    /// Major axis.
    pub major: u32,
    /// Smallest first minor coordinate of the table.
    pub a_min: i32,
    /// Smallest second minor coordinate of the table.
    pub b_min: i32,
    /// Table extent along the first minor coordinate.
    pub a_count: u32,
    /// Table extent along the second minor coordinate.
    pub b_count: u32,
    /// Table entry of line `first_line` within its batch.
    pub table_base: u32,
    /// First of the direction's lines the batch holds.
    pub first_line: u32,
    /// End of the direction's lines the batch holds.
    pub end_line: u32,
    pad: u32,
}

/// The samples of a line: `first` is the `i` of sample 0 (cell `base + i d`), `count` how many.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Span {
    /// `i` of sample 0.
    pub first: i32,
    /// Samples in the box.
    pub count: i32,
}

/// `floor(a / b)` for `0 < b <= 16` and `|a| < 2^16`, in `f32` as in the shader: `(a + 1/2) / b`
/// lies at least `1/32` from every integer, far beyond the 2.5-ulp error GPUs allow an `f32`
/// division (exact division, as here, would not need the half; NVIDIA's needs it).
fn floor_div(a: i32, b: i32) -> i32 {
    debug_assert!(b > 0 && b <= 16 && a.abs() < 1 << 16, "floor_div({a}, {b})");
    ((a as f32 + 0.5) / b as f32).floor() as i32
}

fn ceil_div(a: i32, b: i32) -> i32 {
    -floor_div(-a, b)
}

/// WGSL `sign`: -1, 0 or 1.
fn sign(x: f32) -> f32 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// The two minor axes of `major`, in increasing order.
fn minor_axes(major: u32) -> [usize; 2] {
    [usize::from(major == 0), if major == 2 { 1 } else { 2 }]
}

impl LineFrame {
    /// The lines of the snap direction of step `step` (major component +-1) and `lines`
    /// sub-lines over a box of `dims` voxels, with its table at entry 0.
    pub fn new(step: [f32; 3], lines: u32, dims: [u32; 3]) -> Result<Self, InsideError> {
        let major = (0..3).find(|&a| step[a].abs() == 1.0).ok_or_else(|| {
            InsideError::Input(format!("snap step {step:?} has no major component of length 1"))
        })?;
        let l = lines as f32;
        let d: [i32; 3] = std::array::from_fn(|a| (step[a] * l) as i32);
        if (0..3).any(|a| d[a] as f32 != step[a] * l) {
            return Err(InsideError::Input(format!("snap step {step:?} is not a multiple of 1/{lines}")));
        }
        // Lines through box cells meet layer major = rho at cell c - k d with k d[major] in
        // [-(L - 1), n_major - 1]; their minor coordinates are c - k d over those k.
        let reach = (dims[major] as i64 - 1) / lines as i64;
        let (k_lo, k_hi) = if d[major] > 0 { (0, reach) } else { (-reach, 0) };
        let minor = minor_axes(major as u32);
        let range = |axis: usize| {
            let shifts = [k_lo * d[axis] as i64, k_hi * d[axis] as i64];
            let lo = -shifts[0].max(shifts[1]);
            let hi = dims[axis] as i64 - 1 - shifts[0].min(shifts[1]);
            (lo, hi - lo + 1)
        };
        let (a_min, a_count) = range(minor[0]);
        let (b_min, b_count) = range(minor[1]);
        let frame = Self {
            step,
            lines,
            d,
            major: major as u32,
            a_min: a_min as i32,
            b_min: b_min as i32,
            a_count: a_count as u32,
            b_count: b_count as u32,
            table_base: 0,
            first_line: 0,
            end_line: 0,
            pad: 0,
        };
        if frame.table_len() > u32::MAX as u64 / 2 {
            return Err(InsideError::Input(format!(
                "{} lines of one direction exceed 32-bit indexing; use a lower resolution",
                frame.table_len()
            )));
        }
        Ok(Self { end_line: frame.table_len() as u32, ..frame })
    }

    /// This frame holding only its lines `[first, end)`, at entry `table_base` of a batch.
    pub fn part(&self, table_base: u32, first: u32, end: u32) -> Self {
        Self { table_base, first_line: first, end_line: end, ..*self }
    }

    /// The lines of the direction's table: `L * a_count * b_count` (of which those without
    /// samples are skipped).
    pub fn table_len(&self) -> u64 {
        self.lines as u64 * self.a_count as u64 * self.b_count as u64
    }

    /// Lines with at least one sample in a box of `dims`: the voxels whose predecessor
    /// `c - d` is outside the box.
    pub fn line_count(&self, dims: [u32; 3]) -> u64 {
        let all: u64 = dims.iter().map(|&n| n as u64).product();
        let kept: u64 = (0..3).map(|a| (dims[a] as i64 - self.d[a].abs() as i64).max(0) as u64).product();
        all - kept
    }

    /// Expected hits of this direction's lines with `triangles` (box cells): L lines per unit
    /// of area of each triangle projected along `d` onto a layer.
    pub fn expected_hits(&self, triangles: &[[[f32; 3]; 3]]) -> f64 {
        let m = self.major as usize;
        let [a1, a2] = minor_axes(self.major);
        let project = |p: [f32; 3]| {
            let s = -(p[m] as f64) / self.d[m] as f64;
            [p[a1] as f64 + s * self.d[a1] as f64, p[a2] as f64 + s * self.d[a2] as f64]
        };
        let area: f64 = triangles
            .par_iter()
            .map(|c| {
                let [p, q, r] = c.map(project);
                0.5 * ((q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])).abs()
            })
            .sum();
        area * self.lines as f64
    }

    /// Cell of line `(rho, a, b)` in the layer `major = rho`.
    pub fn line_base(&self, rho: i32, a: i32, b: i32) -> [i32; 3] {
        let minor = minor_axes(self.major);
        let mut base = [0; 3];
        base[self.major as usize] = rho;
        base[minor[0]] = a;
        base[minor[1]] = b;
        base
    }

    /// Index of line `(rho, a, b)` among the direction's (`a`, `b` inside the table).
    pub fn line_index(&self, rho: i32, a: i32, b: i32) -> u32 {
        let row = rho as u32 * self.b_count + (b - self.b_min) as u32;
        row * self.a_count + (a - self.a_min) as u32
    }

    /// `(rho, a, b)` of the direction's line `index`.
    pub fn line_of(&self, index: u32) -> (i32, i32, i32) {
        let a = self.a_min + (index % self.a_count) as i32;
        let row = index / self.a_count;
        let b = self.b_min + (row % self.b_count) as i32;
        ((row / self.b_count) as i32, a, b)
    }
}

/// Samples of the line through `base` with step `d` in the box `[0, dims)`.
pub fn line_span(d: [i32; 3], base: [i32; 3], dims: [u32; 3]) -> Span {
    let mut lo = -i32::MAX;
    let mut hi = i32::MAX;
    for axis in 0..3 {
        let n = dims[axis] as i32;
        let (b, s) = (base[axis], d[axis]);
        if s > 0 {
            lo = lo.max(ceil_div(-b, s));
            hi = hi.min(floor_div(n - 1 - b, s));
        } else if s < 0 {
            lo = lo.max(ceil_div(b - (n - 1), -s));
            hi = hi.min(floor_div(b, -s));
        } else if b < 0 || b >= n {
            return Span { first: 0, count: 0 };
        }
    }
    Span { first: lo, count: (hi - lo + 1).max(0) }
}

/// The line kernel's inputs for one box (the grid or one z-slab of it).
#[derive(Debug, Clone)]
pub struct LineSweep<'a> {
    /// Triangles (grid cells, BVH order: ids as in the per-sample condenser).
    pub bvh: &'a MeshBvh,
    /// One frame per direction, tables at entry 0.
    pub frames: Vec<LineFrame>,
    /// Voxels of the box per axis.
    pub dims: [u32; 3],
    /// Corner of the box in the grid, cells.
    pub offset: [f32; 3],
    /// Ray parameter far before the box (hits must lie after it).
    pub t_start: f32,
    /// Whether hits set the bits by their facing and contradicting runs abstain.
    pub trust_normals: bool,
}

impl LineSweep<'_> {
    /// Voxels of the box.
    pub fn voxels(&self) -> u64 {
        self.dims.iter().map(|&n| n as u64).product()
    }

    /// Position of sample 0 of the line through `base`, grid cells.
    fn line_origin(&self, f: &LineFrame, base: [i32; 3], span: Span) -> [f32; 3] {
        std::array::from_fn(|a| ((base[a] + span.first * f.d[a]) as f32 + 0.5) + self.offset[a])
    }

    /// Twin of `collect_hits` for triangle `id` and frame `f`: `push(entry, t, id)` per hit.
    pub fn collect_hits(&self, f: &LineFrame, id: u32, mut push: impl FnMut(u32, f32, u32)) {
        let [v0, v1, v2] = self.bvh.corners(id as usize);
        let m = f.major as usize;
        let [a1, a2] = minor_axes(f.major);
        let df = f.d.map(|x| x as f32);
        // Corners in the centre plane of layer major = 0, shifted by -1/2 (see the shader).
        let q = [v0, v1, v2].map(|v| {
            let p: [f32; 3] = std::array::from_fn(|a| v[a] - self.offset[a]);
            let s = (0.5 - p[m]) / df[m];
            [(p[a1] + s * df[a1]) - 0.5, (p[a2] + s * df[a2]) - 0.5]
        });
        let turn =
            sign((q[1][0] - q[0][0]) * (q[2][1] - q[0][1]) - (q[1][1] - q[0][1]) * (q[2][0] - q[0][0]));
        let edge: [[f32; 3]; 3] = std::array::from_fn(|k| {
            let e = [q[(k + 1) % 3][0] - q[k][0], q[(k + 1) % 3][1] - q[k][1]];
            [e[0], e[1], -CANDIDATE_MARGIN * (e[0] * e[0] + e[1] * e[1]).sqrt()]
        });
        for rho in 0..f.lines as i32 {
            let r = rho as f32 / df[m];
            let offset = [r * df[a1], r * df[a2]];
            let lo: [f32; 2] = std::array::from_fn(|i| q[0][i].min(q[1][i]).min(q[2][i]) + offset[i]);
            let hi: [f32; 2] = std::array::from_fn(|i| q[0][i].max(q[1][i]).max(q[2][i]) + offset[i]);
            let a0 = ((lo[0] - CANDIDATE_MARGIN).ceil() as i32).max(f.a_min);
            let a_end = ((hi[0] + CANDIDATE_MARGIN).floor() as i32).min(f.a_min + f.a_count as i32 - 1);
            let b0 = ((lo[1] - CANDIDATE_MARGIN).ceil() as i32).max(f.b_min);
            let b_end = ((hi[1] + CANDIDATE_MARGIN).floor() as i32).min(f.b_min + f.b_count as i32 - 1);
            for b in b0..=b_end {
                for a in a0..=a_end {
                    let c = [a as f32 - offset[0], b as f32 - offset[1]];
                    let near = (0..3).all(|k| {
                        let w = [c[0] - q[k][0], c[1] - q[k][1]];
                        let side = turn * (edge[k][0] * w[1] - edge[k][1] * w[0]);
                        // NaN keeps the candidate, as in the shader.
                        side.partial_cmp(&edge[k][2]) != Some(std::cmp::Ordering::Less)
                    });
                    let index = f.line_index(rho, a, b);
                    if !near || index < f.first_line || index >= f.end_line {
                        continue;
                    }
                    let base = f.line_base(rho, a, b);
                    let span = line_span(f.d, base, self.dims);
                    if span.count == 0 {
                        continue;
                    }
                    let ray = RayFrame::new(self.line_origin(f, base, span), f.step);
                    let t = ray.triangle_t(v0, v1, v2);
                    if t != MISS_T && t > self.t_start && t < T_END {
                        push(f.table_base + index - f.first_line, t, id);
                    }
                }
            }
        }
    }

    /// Twin of `vote_lines` for table entry `entry` of frame `f`, whose hits are `hits` in
    /// `(t, triangle)` order: adds the line's votes to `votes`.
    pub fn vote_line(&self, f: &LineFrame, entry: u32, hits: &[Hit], votes: &[AtomicU32]) {
        if hits.is_empty() {
            return;
        }
        let (rho, a, b) = f.line_of(entry - f.table_base + f.first_line);
        let base = f.line_base(rho, a, b);
        let span = line_span(f.d, base, self.dims);
        if span.count == 0 {
            return;
        }
        let [nx, ny, _] = self.dims.map(|n| n as i32);
        let c0: [i32; 3] = std::array::from_fn(|k| base[k] + span.first * f.d[k]);
        let first = c0[0] + nx * (c0[1] + ny * c0[2]);
        let stride = f.d[0] + nx * (f.d[1] + ny * f.d[2]);
        let run = |from: i32, to: i32, vote: u32| {
            for m in from..to {
                votes[(first + m * stride) as usize].fetch_add(vote, Ordering::Relaxed);
            }
        };
        let spacing = f.lines as f32;
        let trust = self.trust_normals;
        let mut rest = hits.iter().copied();
        let mut next = || rest.next().unwrap_or(Hit { t: T_END, id: NO_HIT });
        let mut bits = 0u32;
        let mut h = next();
        let mut agrees = !trust || segment_agrees(self.bvh, 0, h.id, f.step);
        let mut m = 0;
        loop {
            let mut end = span.count;
            if h.id != NO_HIT {
                end = ((h.t / spacing).floor() + 1.0).clamp(0.0, span.count as f32) as i32;
            }
            if !agrees {
                run(m, end, ABSTAIN);
            } else if bits != 0 {
                run(m, end, 1);
            }
            m = m.max(end);
            if h.id == NO_HIT {
                break;
            }
            let bit = self.bvh.bit(h.id as usize);
            bits = match trust {
                true if hit_enters(self.bvh, h.id, f.step) => bits | bit,
                true => bits & !bit,
                false => bits ^ bit,
            };
            h = next();
            agrees = !trust || segment_agrees(self.bvh, bits, h.id, f.step);
        }
    }

    /// The votes of every direction on the CPU: per direction, all hits collected, sorted
    /// by line and `(t, triangle)`, each line voted, then [`finish_vote`].
    pub fn votes_cpu(&self) -> Vec<u32> {
        let votes: Vec<AtomicU32> = (0..self.voxels()).map(|_| AtomicU32::new(0)).collect();
        for f in &self.frames {
            let mut hits: Vec<(u32, Hit)> = (0..self.bvh.len() as u32)
                .into_par_iter()
                .flat_map_iter(|id| {
                    let mut found = Vec::new();
                    self.collect_hits(f, id, |entry, t, id| found.push((entry, Hit { t, id })));
                    found
                })
                .collect();
            hits.par_sort_unstable_by(|(e, h), (e2, h2)| {
                e.cmp(e2).then(h.t.partial_cmp(&h2.t).expect("hits are finite")).then(h.id.cmp(&h2.id))
            });
            let lines: Vec<&[(u32, Hit)]> = hits.chunk_by(|x, y| x.0 == y.0).collect();
            lines.par_iter().for_each(|line| {
                let sorted: Vec<Hit> = line.iter().map(|&(_, h)| h).collect();
                self.vote_line(f, line[0].0, &sorted, &votes);
            });
        }
        let directions = self.frames.len() as u32;
        votes.into_iter().map(|w| finish_vote(w.into_inner(), directions)).collect()
    }
}

/// Twin of `finish_votes`: `(directions - abstentions) << 16 | inside votes`.
pub fn finish_vote(w: u32, directions: u32) -> u32 {
    ((directions - (w >> 16)) << 16) | (w & 0xffff)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floor_div_is_the_exact_floor_over_its_whole_range() {
        for b in 1..=16 {
            for a in -(1 << 16) + 1..(1 << 16) {
                assert_eq!(super::floor_div(a, b), a.div_euclid(b), "floor({a} / {b})");
                assert_eq!(super::ceil_div(a, b), -(-a).div_euclid(b), "ceil({a} / {b})");
            }
        }
    }

    #[test]
    fn spans_are_the_box_cells_of_a_line() {
        let dims = [5, 4, 3];
        for d in [[2, 1, -1], [-2, 0, 1], [1, 0, 0], [-4, 3, 2]] {
            for base in [[0, 0, 0], [1, -3, 2], [-2, 5, 1], [4, 2, 7]] {
                let inside = |i: i32| (0..3).all(|a| (0..dims[a] as i32).contains(&(base[a] + i * d[a])));
                let cells: Vec<i32> = (-20..20).filter(|&i| inside(i)).collect();
                let span = line_span(d, base, dims);
                let expected: Vec<i32> = (span.first..span.first + span.count).collect();
                assert_eq!(cells, expected, "d {d:?} base {base:?}");
            }
        }
    }

    #[test]
    fn every_voxel_is_on_exactly_one_table_line() {
        let dims = [7, 5, 4];
        for (step, lines) in [([1.0, 0.5, -0.5], 2), ([-0.25, 1.0, 0.75], 4), ([0.0, 0.0, -1.0], 1)] {
            let f = LineFrame::new(step, lines, dims).unwrap();
            let mut seen = vec![0u32; 7 * 5 * 4];
            let mut lines_with_samples = 0;
            for index in 0..f.table_len() as u32 {
                let (rho, a, b) = f.line_of(index);
                assert_eq!(f.line_index(rho, a, b), index);
                let base = f.line_base(rho, a, b);
                let span = line_span(f.d, base, dims);
                lines_with_samples += u64::from(span.count > 0);
                for i in span.first..span.first + span.count {
                    let c: [i32; 3] = std::array::from_fn(|k| base[k] + i * f.d[k]);
                    seen[(c[0] + 7 * (c[1] + 5 * c[2])) as usize] += 1;
                }
            }
            assert!(seen.iter().all(|&n| n == 1), "step {step:?}: {seen:?}");
            assert_eq!(lines_with_samples, f.line_count(dims), "step {step:?}");
        }
    }
}
