mod common;
use common::*;
use linesweep_core::*;

#[test]
fn explore_tie() {
    let grid = CellGrid::new(vec![8, 8]).unwrap();
    let dirs = DirectionSet::from_vectors(2, &[vec![2.0, 1.0], vec![-2.0, 1.0], vec![1.0, -2.0], vec![2.0, 3.0]]).unwrap();
    let pats = build_patterns(&grid, &grid.space(), &dirs, PatternKind::SnapToGrid { spacing: 1 }, StorageLayout::Contiguous).unwrap();
    for (d, pattern) in pats.iter().enumerate() {
        let mut bad = 0;
        for c in cell_centres(&grid) {
            if pattern.storage_index_preprojected(&pattern.project(&c)) != pattern.storage_index(&c) { bad += 1; if bad < 3 { println!("dir {d} centre {c:?} proj {:?} pre {:?} direct {:?} geom {:?}", pattern.project(&c), pattern.storage_index_preprojected(&pattern.project(&c)), pattern.storage_index(&c), match pattern.geometry() { linesweep_core::pattern::PatternGeometry::Snap(g) => g.nearest(&c), _ => None }); } }
        }
        println!("dir {d}: {bad} mismatches of {}", grid.len());
    }
    for spacing in [2, 3] {
        let pats = build_patterns(&grid, &grid.space(), &dirs, PatternKind::SnapToGrid { spacing }, StorageLayout::Contiguous).unwrap();
        for (d, pattern) in pats.iter().enumerate() {
            let none = cell_centres(&grid).filter(|c| pattern.storage_index(c).is_none()).count();
            println!("spacing {spacing} dir {d}: {none} None of {}", grid.len());
        }
    }
}
