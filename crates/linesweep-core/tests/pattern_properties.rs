//! Property tests of the sweep patterns over random boxes, direction sets, grids and layouts:
//! samples lie in the space, storage indices are injective (a bijection for `Contiguous`),
//! SnapToGrid covers every cell, lookups find the nearest sample, and ray counts match a
//! brute-force scan of the lattice.

mod common;

use common::{Case, case, cell_centres, directions, distance, layout, samples, uniform_grid};
use linesweep_core::pattern::{NO_RAY, PatternGeometry, SnapGeometry, UniformGeometry};
use linesweep_core::{
    BallSpace, BoxSpace, CellGrid, PatternKind, ProblemSpace, StorageLayout, SweepPattern, build_patterns,
};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;

/// Slack for floating-point positions and distances.
const TOL: f64 = 1e-9;

/// Most sample-to-cell distance evaluations per pattern in the brute-force nearest search,
/// so that large 3-D and 5-D cases check a subset of the cells and stay fast in debug builds.
const NEAREST_BUDGET: usize = 400_000;

fn config() -> ProptestConfig {
    ProptestConfig::with_cases(24)
}

fn uniform(case: &Case, space: &dyn ProblemSpace, grid: f64) -> Vec<SweepPattern> {
    build_patterns(&case.grid, space, &case.directions, PatternKind::Uniform { grid }, case.layout)
        .expect("valid Uniform inputs")
}

fn snap(case: &Case, spacing: u32) -> Vec<SweepPattern> {
    build_patterns(
        &case.grid,
        &case.grid.space(),
        &case.directions,
        PatternKind::SnapToGrid { spacing },
        case.layout,
    )
    .expect("valid SnapToGrid inputs")
}

fn uniform_geometry(pattern: &SweepPattern) -> &UniformGeometry {
    match pattern.geometry() {
        PatternGeometry::Uniform(g) => g,
        PatternGeometry::Snap(_) => panic!("expected a Uniform pattern"),
    }
}

fn snap_geometry(pattern: &SweepPattern) -> &SnapGeometry {
    match pattern.geometry() {
        PatternGeometry::Snap(g) => g,
        PatternGeometry::Uniform(_) => panic!("expected a SnapToGrid pattern"),
    }
}

/// Whether `p` lies in box `b` up to [`TOL`].
fn in_box(b: &BoxSpace, p: &[f64]) -> bool {
    p.iter().zip(b.min().iter().zip(b.max())).all(|(x, (lo, hi))| *x >= lo - TOL && *x <= hi + TOL)
}

/// Calls `f` with every integer point of the box `[lo, hi]` (inclusive per axis).
fn for_each_point(
    lo: &[i64],
    hi: &[i64],
    mut f: impl FnMut(&[i64]) -> Result<(), TestCaseError>,
) -> Result<(), TestCaseError> {
    if lo.iter().zip(hi).any(|(a, b)| a > b) {
        return Ok(());
    }
    let mut point = lo.to_vec();
    loop {
        f(&point)?;
        let mut axis = 0;
        loop {
            if axis == point.len() {
                return Ok(());
            }
            point[axis] += 1;
            if point[axis] <= hi[axis] {
                break;
            }
            point[axis] = lo[axis];
            axis += 1;
        }
    }
}

/// Storage indices of all samples are distinct and below `storage_len`; for `Contiguous` they
/// are exactly `0..storage_len`.
fn check_storage(pattern: &SweepPattern, layout: StorageLayout) -> Result<(), TestCaseError> {
    let len = pattern.storage_len() as usize;
    let mut used = vec![false; len];
    let mut count = 0u64;
    for (ray, step) in samples(pattern) {
        let index = pattern.storage_of(ray, step) as usize;
        prop_assert!(index < len, "ray {} step {}: storage {} >= {}", ray, step, index, len);
        prop_assert!(!used[index], "ray {} step {}: storage {} used twice", ray, step, index);
        used[index] = true;
        count += 1;
    }
    prop_assert_eq!(count, pattern.samples());
    match layout {
        StorageLayout::Contiguous => {
            prop_assert_eq!(pattern.stride(), 1);
            prop_assert_eq!(pattern.samples(), pattern.storage_len());
            prop_assert!(used.iter().all(|&u| u), "contiguous storage has holes");
        }
        StorageLayout::Interleaved { width } => prop_assert_eq!(pattern.stride(), width),
    }
    Ok(())
}

/// Brute force for a Uniform pattern: scans every lattice line within (and one beyond) the
/// ball around the anchor that holds `space`, over every step reaching that ball, counts the
/// lattice points inside `space`, and compares with the pattern's rays and lookup table.
fn check_uniform_rays(pattern: &SweepPattern, space: &dyn ProblemSpace) -> Result<(), TestCaseError> {
    let g = uniform_geometry(pattern);
    let n = g.anchor.len();
    let radius = space.bounds().half_diagonal() / g.grid + 1.0;
    let reach = radius.ceil() as i64;
    let mut found_rays = 0usize;
    for_each_point(&vec![-reach; n - 1], &vec![reach; n - 1], |coords| {
        let perp2: f64 = coords.iter().map(|&u| (u * u) as f64).sum();
        if perp2 > radius * radius {
            return Ok(());
        }
        let inside: Vec<i64> = (-reach..=reach).filter(|&k| space.contains(&g.position(coords, k))).collect();
        let ray = pattern.lattice().index(coords).map(|cell| pattern.cell_ray()[cell]).unwrap_or(NO_RAY);
        if inside.is_empty() {
            prop_assert!(
                is_neighbour_fallback(pattern, coords, ray),
                "lattice line {:?} misses the space but its table entry {:?} is not a neighbouring ray",
                coords,
                ray
            );
            return Ok(());
        }
        found_rays += 1;
        prop_assert_ne!(
            ray,
            NO_RAY,
            "lattice line {:?} has {} samples in the space but no ray",
            coords,
            inside.len()
        );
        let r = pattern.rays()[ray as usize];
        prop_assert_eq!(pattern.lattice().coords(r.lattice_cell as usize), coords.to_vec());
        prop_assert_eq!(
            inside.len() as i64,
            inside[inside.len() - 1] - inside[0] + 1,
            "samples of a line are contiguous"
        );
        prop_assert_eq!(
            (r.first_step as i64, r.steps as usize),
            (inside[0], inside.len()),
            "line {:?}",
            coords
        );
        Ok(())
    })?;
    prop_assert_eq!(found_rays, pattern.rays().len());
    Ok(())
}

/// Brute force for a SnapToGrid pattern: walks every layer of every lattice translate `w` in
/// a range one wider than the rounded base line can reach, with [`SnapGeometry::cell`], and
/// compares the in-box samples with the pattern's rays.
fn check_snap_rays(pattern: &SweepPattern) -> Result<(), TestCaseError> {
    let g = snap_geometry(pattern);
    let s = g.spacing;
    prop_assert_eq!(g.layers, (g.box_size[g.major] + s - 1) / s);
    let (mut w_lo, mut w_hi) = (Vec::new(), Vec::new());
    for axis in g.minor_axes() {
        let offsets: Vec<i64> = (0..g.layers).map(|t| g.base_offset(axis, s * t)).collect();
        let (r_min, r_max) = (*offsets.iter().min().unwrap(), *offsets.iter().max().unwrap());
        w_lo.push((-r_max).div_euclid(s) - 1);
        w_hi.push((g.box_size[axis] - 1 - r_min).div_euclid(s) + 1);
    }
    let in_box = |cell: &[i64]| {
        (0..cell.len()).all(|a| cell[a] >= g.box_lo[a] && cell[a] < g.box_lo[a] + g.box_size[a])
    };
    let mut found_rays = 0usize;
    for_each_point(&w_lo, &w_hi, |w| {
        let inside: Vec<i64> = (-1..=g.layers).filter(|&t| in_box(&g.cell(w, t))).collect();
        let ray = pattern.lattice().index(w).map(|cell| pattern.cell_ray()[cell]).unwrap_or(NO_RAY);
        if inside.is_empty() {
            prop_assert!(
                is_neighbour_fallback(pattern, w, ray),
                "translate {:?} misses the box but its table entry {:?} is not a neighbouring ray",
                w,
                ray
            );
            return Ok(());
        }
        found_rays += 1;
        prop_assert_ne!(ray, NO_RAY, "translate {:?} has {} samples in the box but no ray", w, inside.len());
        let r = pattern.rays()[ray as usize];
        prop_assert_eq!(pattern.lattice().coords(r.lattice_cell as usize), w.to_vec());
        prop_assert_eq!(
            inside.len() as i64,
            inside[inside.len() - 1] - inside[0] + 1,
            "samples of a ray are contiguous"
        );
        prop_assert_eq!(
            (r.first_step as i64, r.steps as usize),
            (inside[0], inside.len()),
            "translate {:?}",
            w
        );
        Ok(())
    })?;
    prop_assert_eq!(found_rays, pattern.rays().len());
    Ok(())
}

/// The cells whose centres the brute-force nearest search checks: all of them when that fits
/// [`NEAREST_BUDGET`], else every corner cell plus an evenly strided subset.
fn checked_cells(grid: &CellGrid, samples: usize) -> Vec<usize> {
    let cells = grid.len();
    let budget = (NEAREST_BUDGET / samples.max(1)).max(1);
    if cells <= budget {
        return (0..cells).collect();
    }
    let n = grid.dim();
    let mut chosen: Vec<usize> = (0..1usize << n)
        .map(|corner| {
            let coords: Vec<i64> =
                (0..n).map(|a| if corner >> a & 1 == 1 { grid.dims()[a] as i64 - 1 } else { 0 }).collect();
            grid.linear(&coords)
        })
        .collect();
    chosen.extend((0..cells).step_by(cells.div_ceil(budget)));
    chosen.sort_unstable();
    chosen.dedup();
    chosen
}

proptest! {
    #![proptest_config(config())]

    /// Uniform: samples lie in the box and storage indices are injective.
    #[test]
    fn uniform_samples_in_space_and_storage_injective(case in case(12), grid in uniform_grid()) {
        let space = case.grid.space();
        for pattern in uniform(&case, &space, grid) {
            for (ray, step) in samples(&pattern) {
                let p = pattern.sample_position(ray, step);
                prop_assert!(in_box(&space, &p), "ray {} step {} at {:?} is outside", ray, step, p);
            }
            check_storage(&pattern, case.layout)?;
        }
    }

    /// SnapToGrid of any spacing: samples are cell centres in the box and storage indices
    /// are injective.
    #[test]
    fn snap_samples_in_space_and_storage_injective(case in case(12), spacing in 1u32..=3) {
        let space = case.grid.space();
        for pattern in snap(&case, spacing) {
            for (ray, step) in samples(&pattern) {
                let p = pattern.sample_position(ray, step);
                prop_assert!(in_box(&space, &p), "ray {} step {} at {:?} is outside", ray, step, p);
                prop_assert!(p.iter().all(|x| x.fract() == 0.5), "{:?} is not a cell centre", p);
            }
            check_storage(&pattern, case.layout)?;
        }
    }

    /// SnapToGrid spacing 1: every cell is the cell of exactly one sample per direction, and
    /// every point of the cell (its centre, or any other point) looks up exactly that sample,
    /// directly or through `project` and `storage_index_preprojected`.
    #[test]
    fn snap_spacing_one_covers_every_cell_once(case in case(12), offset in prop::collection::vec(0.0..1.0f64, 5)) {
        for pattern in snap(&case, 1) {
            let mut owner = vec![None; case.grid.len()];
            for (ray, step) in samples(&pattern) {
                let p = pattern.sample_position(ray, step);
                let cell = case.grid.linear(&case.grid.cell_of(&p).expect("sample in the grid"));
                prop_assert!(owner[cell].is_none(), "cell {} sampled twice", cell);
                owner[cell] = Some(pattern.storage_of(ray, step));
            }
            for (cell, centre) in cell_centres(&case.grid).enumerate() {
                prop_assert!(owner[cell].is_some(), "cell {} is never sampled", cell);
                prop_assert_eq!(pattern.storage_index(&centre), owner[cell], "centre {:?}", centre);
                prop_assert_eq!(
                    pattern.storage_index_preprojected(&pattern.project(&centre)),
                    owner[cell],
                    "centre {:?} projected to {:?}", centre, pattern.project(&centre)
                );
                let inner: Vec<f64> = centre.iter().zip(&offset).map(|(c, o)| c - 0.5 + o).collect();
                prop_assert_eq!(pattern.storage_index(&inner), owner[cell], "point {:?}", inner);
            }
        }
    }

    /// SnapToGrid spacing 2 and 3: no two samples share a cell, and a sample's cell looks up
    /// that sample.
    #[test]
    fn snap_coarse_spacing_samples_distinct_cells(case in case(12), spacing in 2u32..=3) {
        for pattern in snap(&case, spacing) {
            let mut seen = vec![false; case.grid.len()];
            for (ray, step) in samples(&pattern) {
                let p = pattern.sample_position(ray, step);
                let cell = case.grid.linear(&case.grid.cell_of(&p).expect("sample in the grid"));
                prop_assert!(!seen[cell], "cell {} sampled twice", cell);
                seen[cell] = true;
                prop_assert_eq!(pattern.storage_index(&p), Some(pattern.storage_of(ray, step)), "sample at {:?}", p);
            }
        }
    }

    /// Uniform: cell centres look up the sample at their nearest lattice point, which is the
    /// nearest sample of all.
    ///
    /// `storage_index` rounds the projected point to the nearest lattice point and clamps the
    /// step to that lattice line's samples. Only when that lattice point lies in the space is
    /// it a sample, and only then can the result be asserted to be within half a lattice
    /// diagonal (`grid * sqrt(n) / 2`) of the point and the nearest sample: near a corner or
    /// edge of the box the nearest lattice point can fall outside, and the clamped sample is
    /// then farther away along the line.
    ///
    /// A lattice line that misses the space has no ray, so when the rounded lattice line misses
    /// the space the lookup returns `None`, and that is the only way to get `None`. It is not
    /// rare near the boundary (about 6% of the cell centres of these small random boxes), and
    /// in most such cases a sample of a neighbouring lattice line does lie within half a
    /// lattice diagonal of the centre: the half-diagonal ball around a point holds several
    /// lattice points, and the nearest one can be outside while another is inside. So "None
    /// only when no sample is within half a lattice diagonal" does not hold; what holds is
    /// asserted below. (With spaces this small and a coarse grid there may even be no sample
    /// near a cell at all, but there is always at least one: the anchor, the centre of the
    /// bounds, is a lattice point.)
    #[test]
    fn uniform_storage_index_finds_nearest_sample(case in case(12), grid in uniform_grid()) {
        let space = case.grid.space();
        let n = case.grid.dim();
        let half_diagonal = grid * (n as f64).sqrt() / 2.0;
        for pattern in uniform(&case, &space, grid) {
            let g = uniform_geometry(&pattern);
            let mut position_of = vec![None; pattern.storage_len() as usize];
            let mut positions = Vec::new();
            for (ray, step) in samples(&pattern) {
                position_of[pattern.storage_of(ray, step) as usize] = Some(positions.len());
                positions.push(pattern.sample_position(ray, step));
            }
            for cell in checked_cells(&case.grid, positions.len()) {
                let centre: Vec<f64> = case.grid.coords(cell).iter().map(|&c| c as f64 + 0.5).collect();
                let nearest = positions.iter().map(|q| distance(q, &centre)).fold(f64::INFINITY, f64::min);
                let rounded: Vec<i64> = pattern.project(&centre).iter().map(|x| x.round() as i64).collect();
                let lattice_point = g.position(&rounded[1..], rounded[0]);
                let Some(index) = pattern.storage_index(&centre) else {
                    prop_assert!(!space.contains(&lattice_point), "centre {:?}: None with its lattice point inside", centre);
                    let reach = (space.half_diagonal() / grid).ceil() as i64 + 1;
                    let line_hits = (-reach..=reach).any(|k| space.contains(&g.position(&rounded[1..], k)));
                    prop_assert!(!line_hits, "centre {:?}: None although lattice line {:?} meets the space", centre, &rounded[1..]);
                    continue;
                };
                let found = &positions[position_of[index as usize].expect("storage index of a sample")];
                if space.contains(&lattice_point) {
                    prop_assert!(distance(found, &lattice_point) < TOL, "centre {:?}: found {:?}, lattice point {:?}", centre, found, lattice_point);
                    prop_assert!(distance(found, &centre) <= half_diagonal + TOL);
                    prop_assert!((distance(found, &centre) - nearest).abs() < TOL, "centre {:?}: found at {} but nearest at {}", centre, distance(found, &centre), nearest);
                }
            }
        }
    }

    /// Uniform: ray count, first steps and lengths match a brute-force lattice scan.
    #[test]
    fn uniform_rays_match_brute_force(case in case(12), grid in uniform_grid()) {
        let space = case.grid.space();
        for pattern in uniform(&case, &space, grid) {
            check_uniform_rays(&pattern, &space)?;
        }
    }

    /// SnapToGrid: ray count, first steps and lengths match a brute-force walk of the layers.
    #[test]
    fn snap_rays_match_brute_force(case in case(12), spacing in 1u32..=3) {
        for pattern in snap(&case, spacing) {
            check_snap_rays(&pattern)?;
        }
    }

    /// Uniform over a ball in 2-D and 3-D: every sample lies in the ball, storage is injective,
    /// and rays match the brute-force scan.
    #[test]
    fn uniform_ball_samples_in_ball(
        (dim, directions) in (2usize..=3).prop_flat_map(|dim| (Just(dim), directions(dim, 12))),
        centre in prop::collection::vec(0.0..20.0f64, 3),
        radius in 0.3..10.0f64,
        grid in uniform_grid(),
        layout in layout(),
    ) {
        let ball = BallSpace::new(centre[..dim].to_vec(), radius).unwrap();
        let case = Case { grid: CellGrid::new(vec![20; dim]).unwrap(), directions, layout };
        for pattern in uniform(&case, &ball, grid) {
            for (ray, step) in samples(&pattern) {
                let p = pattern.sample_position(ray, step);
                prop_assert!(distance(&p, &centre[..dim]) <= radius + TOL, "ray {} step {} at {:?} is outside", ray, step, p);
            }
            check_storage(&pattern, case.layout)?;
            check_uniform_rays(&pattern, &ball)?;
        }
    }

    /// Uniform: `project` then `storage_index_preprojected` agrees with `storage_index`, at cell
    /// centres and at arbitrary points in and around the box.
    #[test]
    fn uniform_preprojected_matches_storage_index(
        case in case(12),
        grid in uniform_grid(),
        points in prop::collection::vec(prop::collection::vec(-2.0..26.0f64, 5), 16),
    ) {
        let space = case.grid.space();
        let n = case.grid.dim();
        for pattern in uniform(&case, &space, grid) {
            for p in cell_centres(&case.grid).chain(points.iter().map(|p| p[..n].to_vec())) {
                prop_assert_eq!(pattern.storage_index_preprojected(&pattern.project(&p)), pattern.storage_index(&p), "point {:?}", p);
            }
        }
    }
}

/// SnapToGrid spacing 1 with directions whose rational steps put the exact base line of some
/// layers half-way between two cells, e.g. (2, 1): `project` then
/// `storage_index_preprojected` still finds each cell centre's own sample.
#[test]
fn snap_preprojected_half_way_base_line_finds_the_cells_sample() {
    let cases: [(Vec<u32>, Vec<Vec<f64>>); 2] = [
        (
            vec![9, 7],
            vec![vec![2.0, 1.0], vec![-2.0, 1.0], vec![1.0, -2.0], vec![-1.0, -2.0], vec![4.0, 3.0]],
        ),
        (vec![6, 5, 7], vec![vec![4.0, 2.0, 1.0], vec![-1.0, 4.0, -2.0], vec![2.0, -2.0, 4.0]]),
    ];
    for (dims, vectors) in cases {
        let grid = CellGrid::new(dims).unwrap();
        let directions = linesweep_core::DirectionSet::from_vectors(grid.dim(), &vectors).unwrap();
        let case = Case { grid, directions, layout: StorageLayout::Contiguous };
        for pattern in snap(&case, 1) {
            for centre in cell_centres(&case.grid) {
                let projected = pattern.project(&centre);
                assert_eq!(
                    pattern.storage_index_preprojected(&projected),
                    pattern.storage_index(&centre),
                    "direction {:?}, centre {centre:?} projected to {projected:?}",
                    pattern.direction()
                );
            }
        }
    }
}

/// A lattice cell whose own line misses the space either has no ray ([`NO_RAY`]) or borrows
/// the ray of a neighbouring lattice cell (each coordinate within one step).
fn is_neighbour_fallback(pattern: &SweepPattern, coords: &[i64], ray: u32) -> bool {
    if ray == NO_RAY {
        return true;
    }
    let own = pattern.lattice().coords(pattern.rays()[ray as usize].lattice_cell as usize);
    own.as_slice() != coords && own.iter().zip(coords).all(|(a, b)| (a - b).abs() <= 1)
}
