mod common;
use common::*;
use linesweep_core::pattern::PatternGeometry;
use linesweep_core::*;
use proptest::prelude::*;
use proptest::strategy::ValueTree;
use proptest::test_runner::TestRunner;

#[test]
fn explore() {
    let mut runner = TestRunner::deterministic();
    let (mut none, mut none_near, mut none_inside, mut some_inside_bad, mut total, mut lattice_out_some) = (0, 0, 0, 0, 0, 0);
    for _ in 0..300 {
        let case = case(6).new_tree(&mut runner).unwrap().current();
        let grid = (0.4..2.0f64).new_tree(&mut runner).unwrap().current();
        let space = case.grid.space();
        let n = case.grid.dim();
        let hd = grid * (n as f64).sqrt() / 2.0;
        let pats = build_patterns(&case.grid, &space, &case.directions, PatternKind::Uniform { grid }, case.layout).unwrap();
        for pattern in &pats {
            let PatternGeometry::Uniform(g) = pattern.geometry() else { panic!() };
            let mut pos = std::collections::HashMap::new();
            let mut all = Vec::new();
            for (ray, step) in samples(pattern) { pos.insert(pattern.storage_of(ray, step), pattern.sample_position(ray, step)); all.push(pattern.sample_position(ray, step)); }
            if all.len() * case.grid.len() > 2_000_000 { continue; }
            for c in cell_centres(&case.grid) {
                total += 1;
                let nearest = all.iter().map(|q| distance(q, &c)).fold(f64::INFINITY, f64::min);
                let r: Vec<i64> = pattern.project(&c).iter().map(|x| x.round() as i64).collect();
                let lp = g.position(&r[1..], r[0]);
                let inside = space.contains(&lp);
                match pattern.storage_index(&c) {
                    None => { none += 1; if nearest <= hd { none_near += 1; } if inside { none_inside += 1; } }
                    Some(i) => {
                        let f = &pos[&i];
                        if inside && ((distance(f, &c) - nearest).abs() > 1e-9 || distance(f, &lp) > 1e-9) { some_inside_bad += 1; println!("bad {:?} {:?} {:?}", c, f, lp); }
                        if !inside { lattice_out_some += 1; }
                    }
                }
            }
        }
    }
    println!("total {total} none {none} none_near {none_near} none_inside {none_inside} some_inside_bad {some_inside_bad} lattice_out_some {lattice_out_some}");
}
