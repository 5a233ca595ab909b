//! The `wmr-server baseline` command line, run as a user would.

use std::process::Command;

fn wmr(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_wmr-server")).args(args).output().expect("runs")
}

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("wmr-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn json_has_one_object_per_run_with_the_documented_fields() {
    let out = wmr(&["baseline", "--suite", "paper", "--controller", "both", "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    let rows: Vec<serde_json::Value> = text.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(rows.len(), 16);
    let plan = ["scenario", "controller", "reference", "direction", "trajectory"];
    let keys = plan.into_iter().chain(wmr_envs::metrics::HorizonMetrics::NAMES).chain(["settled_v", "settled_w"]);
    for key in keys {
        assert!(rows.iter().all(|r| r.get(key).is_some()), "missing {key}");
    }
    let first = &rows[0];
    assert_eq!(first["scenario"], "fig4-theta0");
    assert_eq!(first["direction"], "backward");
    assert_eq!(first["trajectory"], "24");
    assert!(rows.iter().all(|r| ["22", "24"].contains(&r["trajectory"].as_str().unwrap())));
}

#[test]
fn table_and_summary_are_printed() {
    let out = wmr(&[
        "baseline",
        "--scenario",
        "fig7-p2",
        "--controller",
        "stc",
        "--reference",
        "paper",
        "--reference",
        "centre",
    ]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("fig7-p2") && text.contains("quintic") && text.contains("success"), "{text}");
}

#[test]
fn bad_input_gets_an_error_naming_the_problem() {
    let out = wmr(&["baseline", "--scenario", "fig5"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("unknown scenario 'fig5'") && err.contains("fig7-p4"), "{err}");
    assert!(!err.contains("panicked"));

    let dir = tmp("bad");
    let bad = dir.join("bad.json");
    std::fs::write(&bad, r#"{"scenarios": [{"name": "x", "start": [1, 2, 0],}]}"#).unwrap();
    let out = wmr(&["baseline", "--scenarios", bad.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.json") && err.contains("line 1"), "{err}");

    std::fs::write(&bad, r#"{"scenarios": [{"name": "x", "start": [1, 2, 0], "tau": 0}]}"#).unwrap();
    let err = String::from_utf8_lossy(&wmr(&["baseline", "--scenarios", bad.to_str().unwrap()]).stderr).to_string();
    assert!(err.contains("scenario 'x'") && err.contains("tau"), "{err}");

    let out = wmr(&["baseline", "--scenarios", "/nonexistent/file.json"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/file.json"));
}

#[test]
fn scenario_file_defaults_and_traces() {
    let dir = tmp("file");
    let file = dir.join("s.json");
    std::fs::write(&file, r#"{"scenarios": [{"name": "mine", "start": [2, -1, 45], "goal": [0.5, 0.5, 120]}]}"#)
        .unwrap();
    let traces = dir.join("traces");
    let out = wmr(&[
        "baseline",
        "--scenarios",
        file.to_str().unwrap(),
        "--controller",
        "pi",
        "--reference",
        "centre",
        "--json",
        "--trace",
        traces.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let row: serde_json::Value = serde_json::from_str(String::from_utf8(out.stdout).unwrap().trim()).unwrap();
    assert_eq!(row["scenario"], "mine");
    assert!(row["final_centre_error_m"].as_f64().unwrap() < 0.01);
    assert!((row["settled_v"].as_f64().unwrap() + 0.1).abs() < 0.01, "paper's d is the default");
    let csv = std::fs::read_to_string(traces.join("mine-pi-centre.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next().unwrap(), "t,x,y,theta,z_x,z_y,zd_x,zd_y,v,w");
    assert_eq!(lines.count(), 6000 + 200 + 1, "[0, tau] plus the settling second, both ends");
}
