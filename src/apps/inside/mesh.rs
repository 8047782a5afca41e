//! Triangle meshes: OBJ loading with `tobj`, validation and cleaning, connectivity facts the
//! sweep and the references need (closed components, consistent orientation).

use std::collections::HashMap;
use std::path::Path;

use serde::Serialize;

use super::InsideError;

/// A triangle mesh in world units: vertex positions and index triples.
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    /// Vertex positions.
    pub positions: Vec<[f32; 3]>,
    /// Triangles as indices into `positions`.
    pub triangles: Vec<[u32; 3]>,
}

/// What [`Mesh::cleaned`] removed and found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct MeshFacts {
    /// Triangles of the input.
    pub input_triangles: usize,
    /// Triangles with zero area (repeated or collinear vertices), dropped.
    pub degenerate_removed: usize,
    /// Triangles over the same three vertex positions as an earlier one (either orientation),
    /// dropped: a doubled face would count two crossings and open a hole.
    pub duplicates_removed: usize,
    /// Triangles kept.
    pub triangles: usize,
    /// Connected components (triangles sharing a vertex position are connected).
    pub components: usize,
    /// Components whose every edge is shared by an even number of triangles (closed surfaces).
    pub closed_components: usize,
    /// Whether every edge is used equally often in both directions: a closed, consistently
    /// oriented surface, whose winding number is its signed crossing count.
    pub oriented_closed: bool,
}

impl Mesh {
    /// A mesh, checked: at least one triangle, indices in range, finite positions.
    pub fn new(positions: Vec<[f32; 3]>, triangles: Vec<[u32; 3]>) -> Result<Self, InsideError> {
        if let Some((i, p)) = positions.iter().enumerate().find(|(_, p)| p.iter().any(|c| !c.is_finite())) {
            return Err(InsideError::Input(format!("vertex {i} is not finite: {p:?}")));
        }
        if triangles.is_empty() {
            return Err(InsideError::Input("the mesh has no faces".into()));
        }
        if let Some((i, t)) =
            triangles.iter().enumerate().find(|(_, t)| t.iter().any(|&v| v as usize >= positions.len()))
        {
            return Err(InsideError::Input(format!(
                "triangle {i} {t:?} refers past the {} vertices",
                positions.len()
            )));
        }
        Ok(Self { positions, triangles })
    }

    /// The three corners of triangle `i`.
    pub fn corners(&self, i: usize) -> [[f32; 3]; 3] {
        self.triangles[i].map(|v| self.positions[v as usize])
    }

    /// Axis-aligned bounds `(min, max)` of the vertices the triangles use.
    pub fn bounds(&self) -> ([f32; 3], [f32; 3]) {
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        for t in &self.triangles {
            for &v in t {
                for a in 0..3 {
                    lo[a] = lo[a].min(self.positions[v as usize][a]);
                    hi[a] = hi[a].max(self.positions[v as usize][a]);
                }
            }
        }
        (lo, hi)
    }

    /// The mesh without degenerate and duplicate triangles, vertices welded by exact position,
    /// and the facts about it. Fails only when nothing is left.
    pub fn cleaned(&self) -> Result<(Mesh, MeshFacts), InsideError> {
        let mut ids: HashMap<[u32; 3], u32> = HashMap::new();
        let mut positions = Vec::new();
        let mut weld = |p: [f32; 3]| {
            // +0.0 and -0.0 are the same point.
            let key = p.map(|c| (c + 0.0).to_bits());
            *ids.entry(key).or_insert_with(|| {
                positions.push(p);
                positions.len() as u32 - 1
            })
        };
        let (mut degenerate, mut duplicates) = (0, 0);
        let mut seen = std::collections::HashSet::new();
        let mut triangles = Vec::new();
        for t in &self.triangles {
            let w = t.map(|v| weld(self.positions[v as usize]));
            let [a, b, c] = t.map(|v| self.positions[v as usize].map(f64::from));
            let (u, v) = (sub(b, a), sub(c, a));
            if w[0] == w[1] || w[1] == w[2] || w[0] == w[2] || cross(u, v) == [0.0; 3] {
                degenerate += 1;
                continue;
            }
            let mut key = w;
            key.sort_unstable();
            if !seen.insert(key) {
                duplicates += 1;
                continue;
            }
            triangles.push(w);
        }
        if triangles.is_empty() {
            return Err(InsideError::Input(format!(
                "all {} faces are degenerate or duplicates",
                self.triangles.len()
            )));
        }
        let mesh = Mesh { positions, triangles };
        let (component, components) = mesh.components();
        let closed = mesh.closed_components(&component, components);
        let facts = MeshFacts {
            input_triangles: self.triangles.len(),
            degenerate_removed: degenerate,
            duplicates_removed: duplicates,
            triangles: mesh.triangles.len(),
            components,
            closed_components: closed.iter().filter(|&&c| c).count(),
            oriented_closed: mesh.is_oriented_closed(),
        };
        Ok((mesh, facts))
    }

    /// Component index of every triangle (triangles sharing a vertex index are connected) and
    /// the number of components.
    pub fn components(&self) -> (Vec<u32>, usize) {
        let mut parent: Vec<u32> = (0..self.positions.len() as u32).collect();
        fn root(parent: &mut [u32], mut x: u32) -> u32 {
            while parent[x as usize] != x {
                parent[x as usize] = parent[parent[x as usize] as usize];
                x = parent[x as usize];
            }
            x
        }
        for t in &self.triangles {
            let r0 = root(&mut parent, t[0]);
            for &v in &t[1..] {
                let r = root(&mut parent, v);
                parent[r as usize] = r0;
            }
        }
        let mut index: HashMap<u32, u32> = HashMap::new();
        let component = self
            .triangles
            .iter()
            .map(|t| {
                let r = root(&mut parent, t[0]);
                let next = index.len() as u32;
                *index.entry(r).or_insert(next)
            })
            .collect();
        (component, index.len())
    }

    /// For each component, whether every edge of it is shared by an even number of triangles.
    pub fn closed_components(&self, component: &[u32], components: usize) -> Vec<bool> {
        let mut uses: HashMap<(u32, u32), (u32, u32)> = HashMap::new();
        for (i, t) in self.triangles.iter().enumerate() {
            for e in 0..3 {
                let (a, b) = (t[e], t[(e + 1) % 3]);
                uses.entry((a.min(b), a.max(b))).or_insert((0, component[i])).0 += 1;
            }
        }
        let mut closed = vec![true; components];
        for (count, c) in uses.values() {
            if count % 2 == 1 {
                closed[*c as usize] = false;
            }
        }
        closed
    }

    /// Whether every edge is traversed as often from a to b as from b to a.
    pub fn is_oriented_closed(&self) -> bool {
        let mut balance: HashMap<(u32, u32), i64> = HashMap::new();
        for t in &self.triangles {
            for e in 0..3 {
                let (a, b) = (t[e], t[(e + 1) % 3]);
                *balance.entry((a.min(b), a.max(b))).or_insert(0) += if a < b { 1 } else { -1 };
            }
        }
        balance.values().all(|&b| b == 0)
    }

    /// The mesh with `drop` triangles removed (indices into `triangles`).
    pub fn without(&self, drop: &[usize]) -> Mesh {
        let drop: std::collections::HashSet<usize> = drop.iter().copied().collect();
        Mesh {
            positions: self.positions.clone(),
            triangles: self
                .triangles
                .iter()
                .enumerate()
                .filter(|(i, _)| !drop.contains(i))
                .map(|(_, t)| *t)
                .collect(),
        }
    }
}

/// Loads every group of an OBJ file into one mesh (polygons fan-triangulated, points and lines
/// ignored), checked as [`Mesh::new`] checks.
pub fn load_obj(path: &Path) -> Result<Mesh, InsideError> {
    let options = tobj::LoadOptions {
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    let (models, _materials) = tobj::load_obj(path, &options)
        .map_err(|e| InsideError::Input(format!("cannot read {}: {e}", path.display())))?;
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    for model in &models {
        let m = &model.mesh;
        let base = positions.len() as u32;
        positions.extend(m.positions.chunks_exact(3).map(|p| [p[0], p[1], p[2]]));
        triangles.extend(m.indices.chunks_exact(3).map(|t| [base + t[0], base + t[1], base + t[2]]));
    }
    Mesh::new(positions, triangles).map_err(|e| match e {
        InsideError::Input(m) => InsideError::Input(format!("{}: {m}", path.display())),
        other => other,
    })
}

pub(crate) fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub(crate) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
