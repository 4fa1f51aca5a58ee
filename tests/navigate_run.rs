//! `dlonet run` (issue 13) on paper_block task A with a small net (8
//! particles, built once): it runs to an end with the keys of DESIGN §12,
//! the same seed gives the same --json (wall time aside) on one and two
//! threads, the trace has one JSON line per step between its header and
//! end lines, and bad input exits 2.

use std::path::{Path, PathBuf};

mod binary;
use binary::{dlonet, ok, s};

use serde_json::Value;

/// A net of task A with 8 particles, built once.
fn net_a() -> &'static Path {
    binary::net_a("run", "8")
}

fn temp(test: &str) -> PathBuf {
    binary::temp("run", test)
}

fn run_json(seed: &str, observer: &str, threads: Option<&str>) -> Value {
    let o = dlonet(
        &[
            "run",
            "scenes/paper_block",
            s(net_a()),
            "--seed",
            seed,
            "--level",
            "1",
            "--observer",
            observer,
            "--json",
        ],
        threads,
    );
    ok(&o);
    let mut v: Value = serde_json::from_slice(&o.stdout).expect("json");
    assert!(v["wall_seconds"].as_f64().is_some_and(|w| w >= 0.0));
    v.as_object_mut().expect("object").remove("wall_seconds");
    v
}

#[test]
fn runs_to_an_end_deterministically() {
    for seed in ["3", "11"] {
        for observer in ["off", "situation"] {
            let a = run_json(seed, observer, Some("1"));
            let b = run_json(seed, observer, Some("2"));
            assert_eq!(a, b, "seed {seed}, observer {observer}: 1 vs 2 threads");
            assert_eq!(a, run_json(seed, observer, None), "seed {seed}: the same seed twice");
            let success = a["success"].as_bool().expect("success");
            assert_eq!(success, a["failure"].is_null(), "{a}");
            assert!(a["final_situation"].as_str().is_some_and(|s| !s.is_empty()));
            assert!(a["motion_length_m"].as_f64().is_some_and(|m| m >= 0.0));
            assert!(a["recoveries"].as_u64().is_some_and(|r| r <= 3));
            assert!(a["increments"].as_u64().is_some() && a["newton_iterations"].as_u64().is_some());
            let steps = a["steps"].as_array().expect("steps");
            assert!(!steps.is_empty());
            for st in steps {
                let belief = st["belief"].as_array().expect("belief");
                let total: f64 = belief.iter().map(|b| b["probability"].as_f64().unwrap()).sum::<f64>()
                    + st["outside"].as_f64().unwrap();
                assert!(total <= 1.0 + 1e-9, "{st}");
                assert!(belief.iter().all(|b| b["situation"].is_string() && b["node"].is_u64()));
                // The calibration at the start reads the wrench only.
                let reads_observer = st["kind"] != "calibrate";
                assert_eq!(st["observed_situation"].is_null(), observer == "off" || !reads_observer, "{st}");
            }
            if let Some(f) = a["failure"].as_str() {
                assert!(f.chars().all(|c| c.is_ascii_lowercase() || c == '_'), "{f}");
            }
            let kinds: Vec<&str> = steps.iter().map(|st| st["kind"].as_str().expect("kind")).collect();
            // At level 1 the robot first calibrates the cable in its hand,
            // and only then.
            assert_eq!(kinds[0], "calibrate", "{kinds:?}");
            assert!(!kinds[1..].contains(&"calibrate"), "{kinds:?}");
            assert!(
                kinds.iter().all(|k| [
                    "link",
                    "search",
                    "recovery",
                    "return",
                    "seat",
                    "expansion",
                    "calibrate"
                ]
                .contains(k)),
                "{kinds:?}"
            );
            // A trial that opened seated the end first: a push along bore A's
            // axis of at most min_depth + (depth - min_depth) / 2 = 10 + 15 mm.
            if a["failure"].is_null() || a["failure"] == "goal_not_reached" {
                let last = steps.last().expect("a step");
                assert_eq!(last["kind"], "seat", "{last}");
                assert!(
                    last["distance_m"].as_f64().is_some_and(|d| (0.0..=0.025 + 1e-9).contains(&d)),
                    "{last}"
                );
                assert!(last["link"].is_null(), "{last}");
            }
            assert_eq!(
                kinds.iter().filter(|k| **k == "seat").count(),
                usize::from(kinds.last() == Some(&"seat"))
            );
        }
    }
}

#[test]
fn trace_has_a_line_per_step() {
    let dir = temp("trace");
    let trace = dir.join("t.jsonl");
    let o = dlonet(
        &["run", "scenes/paper_block", s(net_a()), "--seed", "5", "--trace", s(&trace), "--json"],
        None,
    );
    ok(&o);
    let v: Value = serde_json::from_slice(&o.stdout).expect("json");
    let text = std::fs::read_to_string(&trace).expect("trace");
    let lines: Vec<Value> = text.lines().map(|l| serde_json::from_str(l).expect("a JSON line")).collect();
    // The header (the scene's identity, the world), a line per step, the end.
    assert_eq!(lines.len(), v["steps"].as_array().unwrap().len() + 2);
    assert_eq!(lines[0]["header"]["strategy"], "closed_loop");
    assert_eq!(lines[lines.len() - 1]["end"]["success"], v["success"]);
    for l in &lines[1..lines.len() - 1] {
        assert!(l["cable_nodes"].as_array().is_some_and(|n| n.len() > 2));
        assert!(l["gripper"]["position"].is_array() && l["wrench"].is_array() && l["belief"].is_array());
        assert!(l.get("true_node").is_some() && l.get("link").is_some());
    }
    // Without --json: a table naming the belief and the truth.
    let o = dlonet(&["run", "scenes/paper_block", s(net_a()), "--seed", "5"], None);
    ok(&o);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("belief:") && text.contains("true:") && text.contains("observed:"), "{text}");
}

fn exit2(args: &[&str], what: &str) {
    let o = dlonet(args, None);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains(what), "{args:?}: stderr {err:?} should name {what:?}");
}

#[test]
fn bad_input_exits_2() {
    let net = s(net_a());
    exit2(&["run", "scenes/paper_block", net, "--level", "-1"], "--level");
    exit2(&["run", "scenes/paper_block", net, "--level", "nan"], "--level");
    exit2(&["run", "scenes/paper_block", net, "--level", "1000"], "--level");
    exit2(&["run", "scenes/paper_block", net, "--observer", "camera"], "camera");
    exit2(&["run", "scenes/paper_block", "no/such.net.json"], "no/such.net.json");
    exit2(&["run", "no/such/scene", net], "no/such/scene");
    // A stale net: its scene fingerprint changed.
    let dir = temp("stale");
    let mut v: Value = serde_json::from_str(&std::fs::read_to_string(net_a()).unwrap()).unwrap();
    v["header"]["scene_hash"] = Value::from("0000000000000000");
    let stale = dir.join("stale.net.json");
    std::fs::write(&stale, v.to_string()).unwrap();
    exit2(&["run", "scenes/paper_block", s(&stale)], "scene");
    // Not a net at all.
    let junk = dir.join("junk.net.json");
    std::fs::write(&junk, "{ not json").unwrap();
    exit2(&["run", "scenes/paper_block", s(&junk)], "junk.net.json");
    // A trace that cannot be written.
    exit2(&["run", "scenes/paper_block", net, "--trace", "/no/such/dir/t.jsonl"], "/no/such/dir/t.jsonl");
}
