//! The touch-down search of `navigate::search` (issue 13) on the shipped
//! u_channel net, read from `dlonet run --trace`: after an approach from
//! the start that met nothing, the robot goes back the way it came, then
//! to the start pose shifted across the approach by the length the step
//! names, then runs the same link again; the two shifts of a search are
//! opposite (twice that length apart, square to the approach's line). In
//! the worlds of seeds 13 and 16 approaches from the start miss (found by
//! running seeds 1 to 30): 13's +x toward the end wall, 16's -z onto the
//! floor.

use serde_json::Value;

mod binary;
use binary::{dlonet, ok, s};

fn position(line: &Value) -> [f64; 3] {
    let p = line["gripper"]["position"].as_array().expect("gripper position");
    std::array::from_fn(|i| p[i].as_f64().expect("a number"))
}

#[test]
fn a_missed_approach_is_tried_again_beside_it() {
    for seed in ["13", "16"] {
        let dir = binary::temp("search", seed);
        let trace = dir.join("t.jsonl");
        let net = "nets/u_channel-insert.net.json";
        ok(&dlonet(&["run", "scenes/u_channel", net, "--seed", seed, "--trace", s(&trace)], None));
        let text = std::fs::read_to_string(&trace).expect("trace");
        let lines: Vec<Value> = text.lines().map(|l| serde_json::from_str(l).expect("a JSON line")).collect();
        let steps: Vec<&Value> = lines.iter().filter(|l| l["step"].is_u64()).collect();
        let mut searches = Vec::new();
        for (i, st) in steps.iter().enumerate() {
            let motion = st["motion"].as_str().unwrap_or_default();
            let Some(k) = motion.find("touch-down search ") else { continue };
            let (missed, back, next) = (steps[i - 2], steps[i - 1], steps[i + 1]);
            assert_eq!(missed["kind"], "link", "{missed}");
            assert!(
                ["gripper_collision", "max_distance"].contains(&missed["status"].as_str().unwrap()),
                "{missed}"
            );
            assert_eq!(back["motion"], "back along the approach to where it began", "{back}");
            assert_eq!(next["kind"], "link", "{next}");
            assert_eq!(next["link"], missed["link"], "the same approach again: {next}");
            let said: f64 =
                motion[motion.find("shifted ").unwrap() + 8..].split(' ').next().unwrap().parse().unwrap();
            // The approach's own line: from where it began to where it stopped.
            let (from, to) = (position(back), position(missed));
            let along = [to[0] - from[0], to[1] - from[1], to[2] - from[2]];
            searches.push((motion[k..].to_string(), position(st), said, along));
        }
        assert!(!searches.is_empty(), "seed {seed}: no touch-down search");
        // Shifted either way from the same pose: the two ends of a search
        // are twice the shift apart, square to the approach.
        let mut pairs = 0;
        for w in searches.windows(2) {
            if w[0].0.starts_with("touch-down search 1") && w[1].0.starts_with("touch-down search 2") {
                let (p, q) = (w[0].1, w[1].1);
                let d = [p[0] - q[0], p[1] - q[1], p[2] - q[2]];
                let a = w[0].3;
                let dot = (0..3).map(|i| d[i] * a[i]).sum::<f64>();
                let norm = |v: &[f64; 3]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
                assert!(dot.abs() < 1e-9 * norm(&a), "across the approach {a:?}: {d:?}");
                let length = norm(&d) * 1e3;
                assert!((length - 2.0 * w[0].2).abs() <= 1.0 + 1e-9, "{length} mm apart, each {} mm", w[0].2);
                pairs += 1;
            }
        }
        assert!(pairs > 0, "seed {seed}: no search went both ways");
    }
}
