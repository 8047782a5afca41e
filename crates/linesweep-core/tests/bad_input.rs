//! Bad input is a typed [`SweepError`], never a panic.

use linesweep_core::{
    BallSpace, BoxSpace, CellGrid, DirectionSet, PatternKind, SpreadOptions, StorageLayout, SweepError,
    SweepPattern, build_patterns,
};

const LAYOUT: StorageLayout = StorageLayout::Contiguous;

fn spread(dim: usize, count: usize) -> DirectionSet {
    DirectionSet::spread(dim, count, &SpreadOptions::default()).unwrap()
}

fn uniform(grid: f64) -> PatternKind {
    PatternKind::Uniform { grid }
}

#[test]
fn zero_directions() {
    let options = SpreadOptions::default();
    assert_eq!(DirectionSet::spread(2, 0, &options), Err(SweepError::NoDirections));
    assert_eq!(DirectionSet::spread(5, 0, &options), Err(SweepError::NoDirections));
    assert_eq!(DirectionSet::from_vectors(3, &[]), Err(SweepError::NoDirections));
}

#[test]
fn invalid_direction_sets() {
    let options = SpreadOptions::default();
    assert!(matches!(DirectionSet::spread(0, 3, &options), Err(SweepError::InvalidDirection(_))));
    assert!(matches!(DirectionSet::spread(1, 3, &options), Err(SweepError::InvalidDirection(_))));
    for jitter in [-0.1, 1.5, f64::NAN] {
        let options = SpreadOptions { jitter, ..SpreadOptions::default() };
        assert!(
            matches!(DirectionSet::spread(3, 4, &options), Err(SweepError::InvalidDirection(_))),
            "jitter {jitter}"
        );
    }
    assert!(matches!(DirectionSet::from_vectors(0, &[vec![]]), Err(SweepError::InvalidDirection(_))));
    assert!(matches!(DirectionSet::from_vectors(2, &[vec![0.0, 0.0]]), Err(SweepError::InvalidDirection(_))));
    assert!(matches!(
        DirectionSet::from_vectors(2, &[vec![f64::INFINITY, 1.0]]),
        Err(SweepError::InvalidDirection(_))
    ));
    assert_eq!(
        DirectionSet::from_vectors(3, &[vec![1.0, 0.0, 0.0], vec![1.0, 0.0]]),
        Err(SweepError::DimensionMismatch { what: "direction", expected: 3, found: 2 })
    );
}

#[test]
fn non_finite_or_non_positive_grid() {
    let grid = CellGrid::new(vec![8, 8]).unwrap();
    let directions = spread(2, 4);
    for g in [0.0, -0.0, -1.0, f64::INFINITY, f64::NEG_INFINITY, f64::NAN] {
        let result = build_patterns(&grid, &grid.space(), &directions, uniform(g), LAYOUT);
        assert!(
            matches!(result, Err(SweepError::InvalidGrid(x)) if x.to_bits() == g.to_bits()),
            "grid {g}: {result:?}"
        );
        let result = SweepPattern::uniform(&grid.space(), directions.get(0), g, LAYOUT);
        assert!(matches!(result, Err(SweepError::InvalidGrid(_))), "grid {g}: {result:?}");
    }
    let result =
        build_patterns(&grid, &grid.space(), &directions, PatternKind::SnapToGrid { spacing: 0 }, LAYOUT);
    assert_eq!(result, Err(SweepError::InvalidGrid(0.0)));
    let result = SweepPattern::snap_to_grid(&grid, &[0, 0], &[8, 8], directions.get(0), 0, LAYOUT);
    assert_eq!(result, Err(SweepError::InvalidGrid(0.0)));
}

/// A positive but tiny grid needs more lattice cells (or, in 1-D, more samples per ray)
/// than 32-bit indexing allows.
#[test]
fn tiny_grid_is_too_large() {
    for (dims, g) in [(vec![4], 1e-12), (vec![8, 8], 1e-300), (vec![8, 8, 8], 1e-6), (vec![4; 5], 1e-12)] {
        let grid = CellGrid::new(dims).unwrap();
        let directions = spread(grid.dim(), 2);
        let result = build_patterns(&grid, &grid.space(), &directions, uniform(g), LAYOUT);
        assert!(matches!(result, Err(SweepError::TooLarge(_))), "{}-D grid {g}: {result:?}", grid.dim());
    }
}

#[test]
fn empty_or_degenerate_box() {
    assert!(matches!(BoxSpace::new(vec![], vec![]), Err(SweepError::DegenerateSpace(_))));
    assert_eq!(
        BoxSpace::new(vec![0.0, 0.0], vec![1.0]),
        Err(SweepError::DimensionMismatch { what: "box maximum", expected: 2, found: 1 })
    );
    for (min, max) in [
        (vec![0.0, 0.0], vec![1.0, 0.0]),
        (vec![0.0, 2.0], vec![1.0, 1.0]),
        (vec![0.0, f64::NAN], vec![1.0, 1.0]),
        (vec![0.0, 0.0], vec![1.0, f64::INFINITY]),
        (vec![f64::NEG_INFINITY], vec![1.0]),
    ] {
        let result = BoxSpace::new(min.clone(), max.clone());
        assert!(matches!(result, Err(SweepError::DegenerateSpace(_))), "[{min:?}, {max:?}]: {result:?}");
    }
    assert!(matches!(BoxSpace::cells(&[]), Err(SweepError::DegenerateSpace(_))));
    assert!(matches!(BoxSpace::cells(&[4, 0]), Err(SweepError::DegenerateSpace(_))));
    for (centre, radius) in [(vec![0.0], 0.0), (vec![0.0, 0.0], -1.0), (vec![0.0], f64::NAN), (vec![], 1.0)] {
        let result = BallSpace::new(centre.clone(), radius);
        assert!(
            matches!(result, Err(SweepError::DegenerateSpace(_))),
            "ball {centre:?} {radius}: {result:?}"
        );
    }
    assert!(matches!(BallSpace::new(vec![f64::NAN, 0.0], 1.0), Err(SweepError::DegenerateSpace(_))));
}

#[test]
fn zero_size_grid_axis() {
    assert!(matches!(CellGrid::new(vec![]), Err(SweepError::DegenerateSpace(_))));
    assert!(matches!(CellGrid::new(vec![4, 0, 3]), Err(SweepError::DegenerateSpace(_))));
    assert!(matches!(CellGrid::new(vec![0]), Err(SweepError::DegenerateSpace(_))));
    assert!(matches!(CellGrid::new(vec![1 << 16, 1 << 16]), Err(SweepError::TooLarge(_))));
    let grid = CellGrid::new(vec![8, 8]).unwrap();
    let d = [1.0, 0.0];
    for (lo, size) in [([0, 0], [8, 0]), ([0, 0], [9, 8]), ([4, 0], [5, 8]), ([8, 0], [1, 8])] {
        let result = SweepPattern::snap_to_grid(&grid, &lo, &size, &d, 1, LAYOUT);
        assert!(matches!(result, Err(SweepError::DegenerateSpace(_))), "box {lo:?} + {size:?}: {result:?}");
    }
}

#[test]
fn dimension_mismatch() {
    let grid2 = CellGrid::new(vec![8, 8]).unwrap();
    let grid3 = CellGrid::new(vec![8, 8, 8]).unwrap();
    for kind in [uniform(1.0), PatternKind::SnapToGrid { spacing: 1 }] {
        assert_eq!(
            build_patterns(&grid2, &grid3.space(), &spread(2, 3), kind, LAYOUT),
            Err(SweepError::DimensionMismatch { what: "problem space", expected: 2, found: 3 })
        );
        assert_eq!(
            build_patterns(&grid2, &grid2.space(), &spread(3, 3), kind, LAYOUT),
            Err(SweepError::DimensionMismatch { what: "direction set", expected: 2, found: 3 })
        );
        assert_eq!(
            build_patterns(&grid3, &grid2.space(), &spread(2, 3), kind, LAYOUT),
            Err(SweepError::DimensionMismatch { what: "problem space", expected: 3, found: 2 })
        );
    }
    assert_eq!(
        SweepPattern::uniform(&grid2.space(), &[1.0, 0.0, 0.0], 1.0, LAYOUT),
        Err(SweepError::DimensionMismatch { what: "direction", expected: 2, found: 3 })
    );
    assert_eq!(
        SweepPattern::snap_to_grid(&grid2, &[0, 0], &[8, 8], &[1.0], 1, LAYOUT),
        Err(SweepError::DimensionMismatch { what: "direction", expected: 2, found: 1 })
    );
    assert_eq!(
        SweepPattern::snap_to_grid(&grid2, &[0], &[8, 8], &[1.0, 0.0], 1, LAYOUT),
        Err(SweepError::DimensionMismatch { what: "box corner", expected: 2, found: 1 })
    );
    assert_eq!(
        SweepPattern::snap_to_grid(&grid2, &[0, 0], &[8, 8, 8], &[1.0, 0.0], 1, LAYOUT),
        Err(SweepError::DimensionMismatch { what: "box size", expected: 2, found: 3 })
    );
}

#[test]
fn invalid_pattern_directions() {
    let grid = CellGrid::new(vec![8, 8]).unwrap();
    for d in [[0.0, 0.0], [f64::NAN, 1.0], [2.0, 0.0]] {
        let result = SweepPattern::uniform(&grid.space(), &d, 1.0, LAYOUT);
        assert!(matches!(result, Err(SweepError::InvalidDirection(_))), "Uniform {d:?}: {result:?}");
    }
    for d in [[0.0, 0.0], [f64::NAN, 1.0], [f64::INFINITY, 0.0]] {
        let result = SweepPattern::snap_to_grid(&grid, &[0, 0], &[8, 8], &d, 1, LAYOUT);
        assert!(matches!(result, Err(SweepError::InvalidDirection(_))), "SnapToGrid {d:?}: {result:?}");
    }
}

/// SnapToGrid sweeps the cell box of the space's bounds, which must be whole cells inside the
/// grid; its integer arithmetic limits the major axis to fewer than 2^18 cells.
#[test]
fn snap_to_grid_needs_a_cell_box() {
    let grid = CellGrid::new(vec![8, 8]).unwrap();
    let directions = spread(2, 3);
    let kind = PatternKind::SnapToGrid { spacing: 1 };
    let ball = BallSpace::new(vec![4.0, 4.0], 2.5).unwrap();
    let outside = BoxSpace::new(vec![-1.0, 0.0], vec![4.0, 4.0]).unwrap();
    let beyond = BoxSpace::new(vec![0.0, 0.0], vec![4.0, 9.0]).unwrap();
    for space in [&ball as &dyn linesweep_core::ProblemSpace, &outside, &beyond] {
        let result = build_patterns(&grid, space, &directions, kind, LAYOUT);
        assert!(matches!(result, Err(SweepError::DegenerateSpace(_))), "{result:?}");
    }
    let long = CellGrid::new(vec![1 << 18, 2]).unwrap();
    let result = SweepPattern::snap_to_grid(&long, &[0, 0], &[1 << 18, 2], &[1.0, 0.0], 1, LAYOUT);
    assert!(matches!(result, Err(SweepError::TooLarge(_))), "{result:?}");
}
