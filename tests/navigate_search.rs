//! The touch-down search of `navigate::search` (issue 13) on the shipped
//! u_channel net, read from `dlonet run --trace` over seeds 1 to 16 (six
//! of whose worlds miss the floor on the first approach; in seed 1 the
//! search runs out still missing):
//! - a missed approach (a `search` step) is followed by a return back along
//!   it to where that attempt began, a return to the node's pose shifted
//!   across, and the same link again;
//! - the shift for -z onto the floor F1 is the stretch of floor the
//!   cable's centre has between where the end would land (the node's
//!   particles' mean end, straight down) and a wall, each way along y: the
//!   walls' inner faces at y = +-0.012 less the cable's 2.5 mm radius,
//!   nearer wall first (hand-derived from the scene, with the particles
//!   read from the net file);
//! - after a search runs out still missed, neither the link nor its press
//!   variants (same source, direction, orientation and aim) run again in
//!   the trial (on the net without its turned approaches, where seed 1's
//!   search runs out).

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use serde_json::Value;

mod binary;
use binary::{dlonet, ok, s};

fn vector(v: &Value) -> [f64; 3] {
    let p = v.as_array().expect("a vector");
    std::array::from_fn(|i| p[i].as_f64().expect("a number"))
}

fn position(line: &Value) -> [f64; 3] {
    vector(&line["gripper"]["position"])
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// Whether a return's words say it is the last shift of its search ("k of k").
fn last_of_a_search(motion: &str) -> bool {
    let Some(at) = motion.find("touch-down search ") else { return false };
    let words: Vec<&str> = motion[at..].split_whitespace().collect();
    words.len() >= 5 && words[2] == words[4]
}

/// Runs seeds 1 to 16 on `net_file` and checks every touch-down search
/// in their traces; returns how many searches ran, and how many ran out
/// still missing.
fn check_searches(net_file: &str, tag: &str) -> (usize, usize) {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let net: Value = serde_json::from_str(&std::fs::read_to_string(root.join(net_file)).unwrap()).unwrap();
    let links = net["links"].as_array().unwrap();
    let same_approach = |a: &Value, b: &Value| {
        a["source"] == b["source"]
            && a["step"]["direction"] == b["step"]["direction"]
            && a["step"]["orientation"] == b["step"]["orientation"]
            && a["aim"] == b["aim"]
    };
    let dir = binary::temp("search", tag);
    let (mut searches, mut ran_out) = (0, 0);
    for seed in 1..=16 {
        let trace = dir.join(format!("{seed}.jsonl"));
        ok(&dlonet(
            // In the model's own terms: the search's shifts are checked
            // against the net's homes, which a calibration would move.
            &[
                "run",
                "scenes/u_channel",
                net_file,
                "--seed",
                &seed.to_string(),
                "--calibrate",
                "off",
                "--trace",
                s(&trace),
            ],
            None,
        ));
        let text = std::fs::read_to_string(&trace).expect("trace");
        let lines: Vec<Value> = text.lines().map(|l| serde_json::from_str(l).expect("a JSON line")).collect();
        // The task's start (scene.toml), where the trial's first link begins.
        let start = [0.05, -0.01, 0.09];
        let steps: Vec<&Value> = lines.iter().filter(|l| l["step"].is_u64()).collect();
        for (i, st) in steps.iter().enumerate() {
            let motion = st["motion"].as_str().unwrap_or_default();
            if !motion.contains("touch-down search") {
                continue;
            }
            searches += 1;
            // From the start, the start check comes between the way back
            // and the shifted return; in these worlds the end was free at
            // the start (an approach the gripper's collision stopped may
            // have met something with the end as it stopped).
            let checked = steps[i - 1]["kind"] == "start_check";
            let o = usize::from(checked);
            let (missed, back, next) = (steps[i - 2 - o], steps[i - 1 - o], steps[i + 1]);
            if checked {
                let check = steps[i - 1];
                assert_eq!(check["status"], "max_distance", "seed {seed}: {check}");
                assert!(sub(position(check), position(back)).iter().all(|d| d.abs() < 1e-9), "{check}");
                for at_start in [back, check] {
                    assert!(at_start["true_situation"].as_str().unwrap().starts_with("V_S/N"), "{at_start}");
                }
                if missed["status"] == "max_distance" {
                    assert!(missed["true_situation"].as_str().unwrap().starts_with("V_S/N"), "{missed}");
                }
            }
            assert_eq!(missed["kind"], "search", "seed {seed}: {missed}");
            assert!(
                ["gripper_collision", "max_distance"].contains(&missed["status"].as_str().unwrap()),
                "{missed}"
            );
            assert_eq!(back["motion"], "back along the approach to where it began", "{back}");
            let began = if i >= 3 + o { position(steps[i - 3 - o]) } else { start };
            assert!(sub(position(back), began).iter().all(|d| d.abs() < 1e-9), "seed {seed}: {back}");
            assert!(["link", "search"].contains(&next["kind"].as_str().unwrap()), "{next}");
            assert_eq!(next["link"], missed["link"], "the same approach again: {next}");

            let link = &links[missed["link"].as_u64().unwrap() as usize];
            if link["aim"] != "F1" || vector(&link["step"]["direction"]) != [0.0, 0.0, -1.0] {
                continue;
            }
            let particles =
                net["nodes"][link["source"].as_u64().unwrap() as usize]["particles"].as_array().unwrap();
            let n = particles.len() as f64;
            let mean = |f: &dyn Fn(&Value) -> f64| particles.iter().map(f).sum::<f64>() / n;
            // A turned approach turns each end about its gripper.
            let quat = |v: &Value| {
                let q = v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect::<Vec<_>>();
                UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]))
            };
            let end = |p: &Value| {
                let g = Vector3::from(vector(&p["gripper"]["position"]));
                let e = Vector3::from(vector(&p["nodes"][0]));
                match link["step"]["orientation"].is_array() {
                    true => {
                        g + quat(&link["step"]["orientation"])
                            * quat(&p["gripper"]["quaternion"]).inverse()
                            * (e - g)
                    }
                    false => e,
                }
            };
            let end_y = mean(&|p| end(p).y);
            let home = [0, 1, 2].map(|k| mean(&|p| p["gripper"]["position"][k].as_f64().unwrap()));
            let (to_left, to_right) = (0.012 - 0.0025 - end_y, 0.012 - 0.0025 + end_y);
            let shift = sub(position(st), home);
            let first = motion.contains("search 1 of");
            let expected = match (first, to_left <= to_right) {
                (true, true) | (false, false) => -to_left,
                _ => to_right,
            };
            // Across the approach, mostly along y (the cable's and the
            // channel's spread tilt the axis a few degrees); whatever the
            // tilt, the stretch ends at the wall, so its y part is exact.
            assert!(shift[2].abs() < 1e-9 && shift[0].abs() < 0.2 * shift[1].abs(), "seed {seed}: {shift:?}");
            assert!((shift[1] - expected).abs() < 5e-4, "seed {seed}: {shift:?} against {expected}");
        }
        // A search that ran out still missed leaves its approach out.
        for (i, st) in steps.iter().enumerate() {
            let last_try = st["kind"] == "link"
                && i >= 1
                && steps[i - 1]["motion"].as_str().is_some_and(last_of_a_search)
                && ["gripper_collision", "max_distance"].contains(&st["status"].as_str().unwrap());
            if !last_try {
                continue;
            }
            ran_out += 1;
            let banned = &links[st["link"].as_u64().unwrap() as usize];
            for later in &steps[i + 1..] {
                if later["kind"] == "link" || later["kind"] == "search" {
                    let l = &links[later["link"].as_u64().unwrap() as usize];
                    assert!(!same_approach(l, banned), "seed {seed}: {later} after a search ran out");
                }
            }
        }
    }
    (searches, ran_out)
}

#[test]
fn a_missed_approach_is_tried_again_beside_it() {
    let (searches, _) = check_searches("nets/u_channel-insert.net.json", "shipped");
    assert!(searches >= 2, "{searches} touch-down searches");
}

/// With its turned approaches out of reach (every particle of theirs
/// counted lost to the gripper, so that the policy never takes them), the shipped net's plain approach
/// misses more often, and in seed 1 its search runs out.
#[test]
fn a_search_that_runs_out_leaves_its_approach_out() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut net: Value =
        serde_json::from_str(&std::fs::read_to_string(root.join("nets/u_channel-insert.net.json")).unwrap())
            .unwrap();
    let mut turned = 0;
    for l in net["links"].as_array_mut().unwrap() {
        if l["step"]["orientation"].is_array() {
            let arrived: u64 =
                l["outcomes"].as_array().unwrap().iter().map(|o| o["count"].as_u64().unwrap()).sum();
            let lost = l["risks"]["gripper_collision"].as_u64().unwrap();
            l["risks"]["gripper_collision"] = Value::from(lost + arrived);
            l["outcomes"] = Value::Array(Vec::new());
            turned += 1;
        }
    }
    assert!(turned >= 1, "the shipped net has turned approaches");
    let file = binary::temp("search", "plain").join("plain.net.json");
    std::fs::write(&file, serde_json::to_string(&net).unwrap()).unwrap();
    let (searches, ran_out) = check_searches(s(&file), "plain-trials");
    assert!(searches >= 2 && ran_out >= 1, "{searches} touch-down searches, {ran_out} ran out");
}
