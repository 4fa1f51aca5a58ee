//! The start check (issue 13, `navigate::search` and the retreat of
//! `navigate::recover`): a world whose cable end rests on the face below
//! from the start pose, on the shipped paper_block B net, or lies against
//! the wall beside it, on A's, read from `dlonet run --json --trace`.
//!
//! In two of the sweep's level-1 worlds of B (seeds found by settling
//! every trial world of `dlonet sweep --seed 1` at the start and
//! classifying it), the end lies on F1 before anything moves; the net's
//! 31 start particles all hang free, their end 17.5 mm (sd 5.8 mm) above
//! F1 along the start's -z approach. The reference is the net file's
//! record of that approach:
//! - the first approach meets no change and runs its whole reach, the
//!   end on F1 throughout (the trace's true situation);
//! - the check backs off along the approach until the end leaves the face,
//!   then on by the approach's recorded mean landing distance, and the
//!   gripper ends straight above the task's start by the check's whole
//!   travel;
//! - from there the same approach lands on F1 within 3 sd (plus a guarded
//!   move's 1 mm increment) of the recorded landing distance: the world
//!   looks as the net's particles did.

use serde_json::Value;

mod binary;
use binary::{dlonet, ok, s};

fn vector(v: &Value) -> [f64; 3] {
    let p = v.as_array().expect("a vector");
    std::array::from_fn(|i| p[i].as_f64().expect("a number"))
}

/// The start's plain approaches along `direction` onto `aim` in the net,
/// with a press or without: (link, landing mean, sd), m, in link order.
fn start_links(net: &Value, direction: [f64; 3], aim: &str, pressed: bool) -> Vec<(u64, f64, f64)> {
    let start = net["start"].as_u64().unwrap();
    net["links"]
        .as_array()
        .unwrap()
        .iter()
        .enumerate()
        .filter(|(_, l)| {
            l["source"].as_u64() == Some(start)
                && vector(&l["step"]["direction"]).iter().zip(direction).all(|(a, b)| (a - b).abs() < 1e-12)
                && l["aim"] == aim
                && l["press"].is_null() != pressed
                && l["step"]["orientation"].is_null()
        })
        .map(|(i, link)| {
            let landed = link["outcomes"]
                .as_array()
                .unwrap()
                .iter()
                .find(|o| o["target"] == link["intended"])
                .expect("its intended outcome");
            (i as u64, landed["distance_mean"].as_f64().unwrap(), landed["distance_sd"].as_f64().unwrap())
        })
        .collect()
}

/// The start's plain -z approach onto F1 in B's net.
fn start_approach(net: &Value) -> (u64, f64, f64) {
    start_links(net, [0.0, 0.0, -1.0], "F1", false)[0]
}

/// `dlonet run` of paper_block's shipped net `net_file` in the world of
/// `seed` at `level`: the report's steps and the trace's step lines, one
/// per step.
fn run_net(net_file: &str, seed: &str, level: &str, trace: &std::path::Path) -> (Vec<Value>, Vec<Value>) {
    let out = dlonet(
        &[
            "run",
            "scenes/paper_block",
            net_file,
            "--seed",
            seed,
            "--level",
            level,
            "--json",
            "--trace",
            s(trace),
        ],
        None,
    );
    ok(&out);
    let report: Value = serde_json::from_slice(&out.stdout).expect("the run's JSON");
    let steps = report["steps"].as_array().unwrap().clone();
    let text = std::fs::read_to_string(trace).expect("trace");
    let lines: Vec<Value> = text
        .lines()
        .map(|l| serde_json::from_str::<Value>(l).unwrap())
        .filter(|l| l["step"].is_u64())
        .collect();
    assert_eq!(lines.len(), steps.len(), "one trace line per step");
    // These worlds' ends lie on a face from the start: the in-hand
    // calibration reads a cable that does not hang free and corrects
    // nothing, so the start is the task's.
    assert_eq!(steps[0]["kind"], "calibrate", "{}", steps[0]);
    assert_eq!(steps[0]["status"], "rejected", "{}", steps[0]);
    (steps[1..].to_vec(), lines[1..].to_vec())
}

/// [`run_net`] on B's net.
fn run_b(seed: &str, level: &str, trace: &std::path::Path) -> (Vec<Value>, Vec<Value>) {
    run_net("nets/paper_block-B.net.json", seed, level, trace)
}

/// What a start check that moved the start must show: the end `end`
/// left the face `face` as the check backed off along unit `away`, went
/// on by the approach's recorded landing distance, the start moved by
/// the check's whole travel along `away`, and the same approach from
/// there landed on `face` within 3 sd (plus a guarded move's 1 mm) of the
/// recording (link `approach`, landing mean and sd, m).
struct Moved {
    end: &'static str,
    face: &'static str,
    away: [f64; 3],
    approach: u64,
    landing: f64,
    sd: f64,
}

impl Moved {
    /// Checks step `i` (the start check) and the next of a run's `steps`
    /// and trace `lines`, the task's start at `start`.
    fn check(&self, seed: &str, steps: &[Value], lines: &[Value], i: usize, start: [f64; 3]) {
        let (check, next) = (&steps[i], &steps[i + 1]);
        assert_eq!(check["status"], "situation_changed", "the end left the face: {check}");
        let free = format!("{}/N", self.end);
        assert!(check["true_situation"].as_str().unwrap().contains(&free), "{check}");
        let (lift, travel) = (check["distance_m"].as_f64().unwrap(), check["travel_m"].as_f64().unwrap());
        let landing = self.landing;
        assert!(
            (travel - lift - landing).abs() < 1e-6,
            "seed {seed}: on by {} m, not {landing}",
            travel - lift
        );
        let at = vector(&lines[i]["gripper"]["position"]);
        for k in 0..3 {
            let moved = at[k] - start[k];
            assert!(
                (moved - self.away[k] * travel).abs() < 1e-6,
                "seed {seed}: moved {moved} m along axis {k}"
            );
        }
        assert_eq!(next["kind"], "link", "{next}");
        assert_eq!(
            next["link"].as_u64(),
            Some(self.approach),
            "the same approach from the new start: {next}"
        );
        assert_eq!(next["status"], "situation_changed", "{next}");
        let d = next["distance_m"].as_f64().unwrap();
        assert!(
            (d - landing).abs() <= 3.0 * self.sd + 1e-3,
            "seed {seed}: landed after {d} m, net {landing} +- {}",
            self.sd
        );
        let on = format!("{}/{}", self.end, self.face);
        assert!(next["true_situation"].as_str().unwrap().contains(&on), "{next}");
    }
}

#[test]
fn an_end_resting_on_the_face_at_the_start_moves_the_start_up() {
    let net_file = "nets/paper_block-B.net.json";
    let root = binary::root();
    let net: Value = serde_json::from_str(&std::fs::read_to_string(root.join(net_file)).unwrap()).unwrap();
    let (approach, landing, sd) = start_approach(&net);
    // The task's start (scene.toml).
    let start = [-0.06, -0.06, 0.104853];
    let dir = binary::temp("start", "resting");
    for seed in ["12592318969495435438", "6226180084572406617"] {
        let (steps, lines) = run_b(seed, "1", &dir.join(format!("{seed}.jsonl")));

        let i = steps.iter().position(|st| st["kind"] == "start_check").expect("a start check");
        let (missed, check) = (&steps[i - 2], &steps[i]);
        // A `link` step: F1 leaves the touch-down search no shift to try.
        assert_eq!(missed["kind"], "link", "seed {seed}: {missed}");
        assert_eq!(missed["link"].as_u64(), Some(approach), "{missed}");
        assert_eq!(missed["status"], "max_distance", "{missed}");
        assert!(missed["true_situation"].as_str().unwrap().ends_with("V_E/F1"), "on F1 throughout: {missed}");

        let lift = check["distance_m"].as_f64().unwrap();
        assert!(lift > 0.0 && lift < 0.03, "seed {seed}: lifted off after {lift} m");
        let moved = Moved { end: "V_E", face: "F1", away: [0.0, 0.0, 1.0], approach, landing, sd };
        moved.check(seed, &steps, &lines, i, start);
    }
}

/// A level-2 world of B whose end rests on F1 so firmly that the first
/// approach stops on the wrench guard (no miss, so no start check there):
/// the recovery's guarded descent onto the start meets the face, and the
/// start moves up by where the end touched plus the recorded landing
/// distance. The start's approach, blamed for leading out of the net, is
/// back in the policy from the new start, and lands within 3 sd of the
/// recording, its sd doubled at level 2 (plus 1 mm).
#[test]
fn a_retreat_that_meets_the_face_coming_down_moves_the_start_up() {
    let net_file = "nets/paper_block-B.net.json";
    let root = binary::root();
    let net: Value = serde_json::from_str(&std::fs::read_to_string(root.join(net_file)).unwrap()).unwrap();
    let (approach, landing, sd) = start_approach(&net);
    let start = [-0.06, -0.06, 0.104853];
    let dir = binary::temp("start", "descent");
    let seed = "11549492106660923295";
    let (steps, lines) = run_b(seed, "2", &dir.join("descent.jsonl"));
    let (first, recovery, next) = (&steps[0], &steps[1], &steps[2]);
    assert_eq!(first["link"].as_u64(), Some(approach), "{first}");
    assert!(first["true_situation"].as_str().unwrap().ends_with("V_E/F1"), "{first}");
    assert_eq!(recovery["kind"], "recovery", "{recovery}");
    assert!(recovery["motion"].as_str().unwrap().contains("met a face coming down"), "{recovery}");
    let at = vector(&lines[1]["gripper"]["position"]);
    let up = [at[0] - start[0], at[1] - start[1], at[2] - start[2]];
    assert!(up[0].abs() < 1e-6 && up[1].abs() < 1e-6, "{up:?}");
    assert!(
        up[2] > landing && up[2] < landing + 0.03,
        "{up:?}: touched above the start, then up by {landing}"
    );
    assert_eq!(next["link"].as_u64(), Some(approach), "the blamed approach again: {next}");
    assert_eq!(next["status"], "situation_changed", "{next}");
    let d = next["distance_m"].as_f64().unwrap();
    assert!(
        (d - landing).abs() <= 3.0 * 2.0 * sd + 1e-3,
        "landed after {d} m, net {landing} +- {sd} at level 1"
    );
}

/// A level-2 world of B whose end rests against the wall F4, not on F1:
/// the -z approach slides down the wall and runs its reach, the check
/// lifts the end past the wall's top, which reads as leaving a face, and
/// the start moves up. The approach misses again from there, so the move
/// is undone: the next return goes to the task's own start, and the
/// approach does not run again.
#[test]
fn a_start_moved_for_the_wrong_face_is_moved_back() {
    let net: Value = serde_json::from_str(
        &std::fs::read_to_string(binary::root().join("nets/paper_block-B.net.json")).unwrap(),
    )
    .unwrap();
    let (approach, ..) = start_approach(&net);
    let start = [-0.06, -0.06, 0.104853];
    let dir = binary::temp("start", "undone");
    let (steps, lines) = run_b("12498448901043739827", "2", &dir.join("undone.jsonl"));
    assert!(steps[0]["true_situation"].as_str().unwrap().ends_with("V_E/F4"), "{}", steps[0]);
    let checks: Vec<usize> = (0..steps.len()).filter(|&i| steps[i]["kind"] == "start_check").collect();
    assert!(checks.len() >= 2, "{checks:?}");
    let (moved, undone) = (checks[0], checks[1]);
    assert_eq!(steps[moved]["status"], "situation_changed", "{}", steps[moved]);
    assert_eq!(steps[undone]["status"], "undone", "{}", steps[undone]);
    // Between them, the same approach from the moved start, missed.
    let again = &steps[undone - 2];
    assert_eq!(again["link"].as_u64(), Some(approach), "{again}");
    assert_eq!(again["status"], "max_distance", "{again}");
    // The next return ends at the task's start.
    let back = (undone + 1..steps.len()).find(|&i| steps[i]["kind"] == "return").expect("a return");
    let at = vector(&lines[back]["gripper"]["position"]);
    assert!((0..3).all(|k| (at[k] - start[k]).abs() < 1e-6), "{at:?}");
    // The approach is left out for the rest of the trial.
    for st in &steps[undone + 1..] {
        if st["kind"] == "link" || st["kind"] == "search" {
            assert_ne!(st["link"].as_u64(), Some(approach), "{st}");
        }
    }
}

/// Two level-1 worlds of A (sweep seed 1, trials 14 and 55) whose wall F4
/// stands so close (the block 4.5 and 5.5 mm toward the start, turned 3.9
/// and 2.0 degrees) that the end lies against it from the start, which
/// hangs it 13 mm from F4 in the model: the start's +y approach onto F4
/// meets no change and runs on until the gripper meets the wall. The check
/// backs off along the approach until the end leaves the wall, then on by
/// the approach's recorded landing distance, and the start moves back
/// (-y) by that travel; the same approach from there lands on F4 within 3
/// sd (plus 1 mm) of the recording, and the trial goes on to the goal.
#[test]
fn an_end_lying_against_the_wall_at_the_start_moves_the_start_back() {
    let net_file = "nets/paper_block-A.net.json";
    let net: Value =
        serde_json::from_str(&std::fs::read_to_string(binary::root().join(net_file)).unwrap()).unwrap();
    // The +y approach onto F4 comes with two presses: either may be chosen.
    let approaches = start_links(&net, [0.0, 1.0, 0.0], "F4", true);
    let start = [-0.11, 0.0, 0.0624];
    let dir = binary::temp("start", "wall");
    for seed in ["6944868869610087358", "12498448901043739827"] {
        let (steps, lines) = run_net(net_file, seed, "1", &dir.join(format!("{seed}.jsonl")));
        let first = &steps[0];
        let &(approach, landing, sd) =
            approaches.iter().find(|a| first["link"].as_u64() == Some(a.0)).expect("a +y approach onto F4");
        assert_eq!(first["status"], "gripper_collision", "{first}");
        assert!(first["true_situation"].as_str().unwrap().starts_with("V_S/F4"), "{first}");
        let i = steps.iter().position(|st| st["kind"] == "start_check").expect("a start check");
        let moved = Moved { end: "V_S", face: "F4", away: [0.0, -1.0, 0.0], approach, landing, sd };
        moved.check(seed, &steps, &lines, i, start);
    }
}
