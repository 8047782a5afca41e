//! `lscli ao --adapters`: the sweep spread over several devices (two devices of one adapter
//! here) gives the one-device result, and bad specs or combinations fail with one line.

use std::process::Command;

fn lscli(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_lscli")).arg("ao").args(args).output().unwrap()
}

fn report(args: &[&str]) -> serde_json::Value {
    let run = lscli(args);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    serde_json::from_slice(&run.stdout).unwrap()
}

#[test]
fn adapters_spread_the_sweep_and_match_one_device() {
    let one = report(&["--scene", "80x48", "--directions", "8", "--json"]);
    let two = report(&["--scene", "80x48", "--directions", "8", "--adapters", "2", "--json"]);
    assert_eq!(two["run"]["devices"], 2);
    assert_eq!(one["run"]["devices"], 1);
    let (a, b) = (one["mean_obscurance"].as_f64().unwrap(), two["mean_obscurance"].as_f64().unwrap());
    assert!((a - b).abs() < 1e-6, "{a} vs {b}");
    for (args, code) in [
        (vec!["--scene", "16x16", "--adapters", "0"], 2),
        (vec!["--scene", "16x16", "--adapters", "2", "--cpu"], 2),
        (vec!["--scene", "16x16", "--adapters", "2", "--method", "brute"], 2),
    ] {
        let run = lscli(&args);
        assert_eq!(run.status.code(), Some(code), "{args:?}");
        let stderr = String::from_utf8_lossy(&run.stderr);
        let lines: Vec<&str> = stderr.lines().filter(|l| l.starts_with("lscli:")).collect();
        assert_eq!(lines.len(), 1, "{args:?}: {stderr}");
    }
}
