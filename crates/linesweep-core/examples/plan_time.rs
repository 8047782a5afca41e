use linesweep_core::*;
use std::time::Instant;
fn main() {
    let grid = CellGrid::new(vec![256; 3]).unwrap();
    let dirs = DirectionSet::spread(3, 4, &SpreadOptions::default()).unwrap();
    let pats = build_patterns(&grid, &grid.space(), &dirs, PatternKind::SnapToGrid { spacing: 1 }, StorageLayout::Contiguous).unwrap();
    let total: u64 = pats.iter().map(|p| p.storage_len()).sum();
    for div in [2u64, 4, 16] {
        let t = Instant::now();
        let plan = SweepPlan::new(&pats, 4, PlanLimits::binding(total * 4 / pats.len() as u64 / div)).unwrap();
        println!("div {div}: {} batches in {:?}", plan.batches.len(), t.elapsed());
    }
}
