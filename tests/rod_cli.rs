//! `dlonet rod` end to end: the binary's JSON against the elastica reference,
//! calibration round trips, and bad input (exit status 2, no panic).

mod common;

use std::process::Command;

use common::elastica;
use dlonet::dlo::GRAVITY;

fn dlonet(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_dlonet")).args(args).output().expect("binary runs")
}

fn json(args: &[&str]) -> serde_json::Value {
    let out = dlonet(args);
    assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("JSON on stdout")
}

fn tip(v: &serde_json::Value) -> [f64; 3] {
    let t = v["tip"].as_array().expect("tip array");
    [t[0].as_f64().expect("x"), t[1].as_f64().expect("y"), t[2].as_f64().expect("z")]
}

#[test]
fn cantilever_json_matches_the_elastica() {
    let v = json(&[
        "rod",
        "cantilever",
        "--length",
        "0.5",
        "--ei",
        "0.01",
        "--mass-per-length",
        "0.05",
        "--segments",
        "50",
        "--json",
    ]);
    let r = elastica(0.5, 0.01, 0.05 * GRAVITY, 0.0);
    let t = tip(&v);
    let err = ((t[0] - r.tip.0).powi(2) + t[1].powi(2) + (t[2] - r.tip.1).powi(2)).sqrt();
    assert!(err < 1e-3 * -r.tip.1, "tip {t:?} vs {:?}", r.tip);
    assert!(v["iterations"].as_u64().expect("iterations") >= 1);
    assert!(v["residual"].as_f64().expect("residual") < 1e-6 * 0.05 * 0.5 * GRAVITY);
    assert!(v["seconds"].as_f64().expect("seconds") > 0.0);
}

#[test]
fn cantilever_tip_load_matches_the_elastica() {
    let v = json(&[
        "rod",
        "cantilever",
        "--length",
        "0.4",
        "--ei",
        "0.004",
        "--mass-per-length",
        "0.04",
        "--tip-load",
        "0.05",
        "--json",
    ]);
    let r = elastica(0.4, 0.004, 0.04 * GRAVITY, 0.05);
    let t = tip(&v);
    let err = ((t[0] - r.tip.0).powi(2) + (t[2] - r.tip.1).powi(2)).sqrt();
    assert!(err < 1e-3 * -r.tip.1, "tip {t:?} vs {:?}", r.tip);
}

#[test]
fn calibrate_recovers_ei_from_an_elastica_sag() {
    // The sag of the exact elastica with EI = 0.01: calibration must find
    // that EI to about the discretisation error.
    let r = elastica(0.5, 0.01, 0.05 * GRAVITY, 0.0);
    let sag = format!("{}", -r.tip.1);
    let v =
        json(&["rod", "calibrate", "--length", "0.5", "--mass-per-length", "0.05", "--sag", &sag, "--json"]);
    let ei = v["ei"].as_f64().expect("ei");
    assert!((ei / 0.01 - 1.0).abs() < 2e-3, "EI {ei}");
}

#[test]
fn calibrate_round_trips_the_cantilever() {
    for ei in [0.002, 0.05] {
        let e = format!("{ei}");
        let c = json(&[
            "rod",
            "cantilever",
            "--length",
            "0.3",
            "--ei",
            &e,
            "--mass-per-length",
            "0.04",
            "--json",
        ]);
        let sag = format!("{}", -tip(&c)[2]);
        let v = json(&[
            "rod",
            "calibrate",
            "--length",
            "0.3",
            "--mass-per-length",
            "0.04",
            "--sag",
            &sag,
            "--json",
        ]);
        let found = v["ei"].as_f64().expect("ei");
        assert!((found / ei - 1.0).abs() < 1e-6, "{found} vs {ei}");
    }
}

#[test]
fn bad_rod_input_exits_with_status_2() {
    // One command line per case.
    let cases = [
        "rod cantilever --length 0.5 --ei -0.01 --mass-per-length 0.05",
        "rod cantilever --length NaN --ei 0.01 --mass-per-length 0.05",
        "rod cantilever --length 0 --ei 0.01 --mass-per-length 0.05",
        "rod cantilever --length 0.5 --ei 0.01 --mass-per-length 0.05 --segments 1",
        "rod cantilever --length 0.5 --ei 0.01 --mass-per-length 0.05 --tip-load inf",
        "rod calibrate --length 0.5 --mass-per-length 0.05 --sag 0.6",
        "rod calibrate --length 0.5 --mass-per-length 0.05 --sag -1",
        "rod calibrate --length 0.5 --mass-per-length 0 --sag 0.1",
        "rod cantilever --length abc --ei 0.01 --mass-per-length 0.05",
        "rod cantilever --length 0.5 --ei nan --mass-per-length 0.05",
        "rod cantilever --length 0.5 --ei 0.01 --mass-per-length -1",
        "rod cantilever --length 0.5 --ei 0.01 --mass-per-length 0.05 --segments 0",
        "rod cantilever --length 0.5 --ei 0.01 --mass-per-length 0.05 --tip-load NaN",
        "rod cantilever --length -0.5 --ei 0.01 --mass-per-length 0.05",
        "rod calibrate --length 0.5 --mass-per-length 0.05 --sag nan",
        "rod calibrate --length 0.5 --mass-per-length 0.05 --sag 0.1 --segments 1",
        // Past MAX_SEGMENTS: the solve would run out of precision, not fail fast.
        "rod cantilever --length 0.5 --ei 0.01 --mass-per-length 0.05 --segments 4000",
        "rod calibrate --length 0.5 --mass-per-length 0.05 --sag 0.1 --segments 100000000",
    ];
    for line in cases {
        let args: Vec<&str> = line.split_whitespace().collect();
        let out = dlonet(&args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
        assert!(!stderr.is_empty());
    }
}

/// A reader that stops early (`dlonet scene ... | head -1`) closes the pipe:
/// the command still ends normally, exit 0, without a panic over the
/// output nobody reads.
#[test]
fn a_closed_stdout_pipe_is_no_panic() {
    use std::process::{Command, Stdio};
    let root = env!("CARGO_MANIFEST_DIR");
    let mut child = Command::new(env!("CARGO_BIN_EXE_dlonet"))
        .args(["scene", &format!("{root}/scenes/paper_block/scene.toml")])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn dlonet");
    // Close the read end before the command has written anything.
    drop(child.stdout.take());
    let out = child.wait_with_output().expect("wait");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success() && !stderr.contains("panicked"), "{:?}: {stderr}", out.status);
}
