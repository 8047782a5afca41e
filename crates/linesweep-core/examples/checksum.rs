use linesweep_core::*;
fn main() {
    let grid = CellGrid::new(vec![256; 3]).unwrap();
    let dirs = DirectionSet::spread(3, 64, &SpreadOptions::default()).unwrap();
    for kind in [PatternKind::SnapToGrid { spacing: 1 }, PatternKind::Uniform { grid: 1.0 }, PatternKind::Uniform { grid: 0.7 }] {
        let pats = build_patterns(&grid, &grid.space(), &dirs, kind, StorageLayout::Interleaved { width: 32 }).unwrap();
        let mut h: u64 = 0xcbf29ce484222325;
        for p in &pats {
            for r in p.rays() {
                for v in [r.lattice_cell as u64, r.first_step as u64, r.steps as u64, r.offset as u64] {
                    h = (h ^ v).wrapping_mul(0x100000001b3);
                }
            }
            for &c in p.cell_ray() { h = (h ^ c as u64).wrapping_mul(0x100000001b3); }
            h = (h ^ p.storage_len()).wrapping_mul(0x100000001b3);
        }
        println!("{kind:?} {h:016x}");
    }
}
