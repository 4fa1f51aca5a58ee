//! The in-hand calibration (`navigate::hand`): the held cable's end read
//! from the wrench it hangs with, against the true end of the simulated
//! world it was read in.
//!
//! The worlds are level-1 draws of the scenes' own uncertainty models, on
//! seeds used nowhere else (700 000 on). The references:
//! - the true end: where the world's simulated cable has its end, in the
//!   gripper frame, against the robot's nominal model's end there;
//! - the corrected start: the same world with the gripper at the
//!   calibrated start, whose end should sit where the model's end is;
//! - a cable whose end rests on a face carries less than its weight in
//!   the hand, which no free hanging cable does.

use dlonet::exec::SceneSource;
use dlonet::navigate::hand::{chi2_999, read_at_rest, true_end, HandModel, ROLL};
use dlonet::navigate::SensorModel;
use nalgebra::{Point3, Translation3, Vector3};
use rand::rngs::ChaCha8Rng;
use rand::SeedableRng;

fn scene(name: &str) -> SceneSource {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes").join(name);
    SceneSource::load(&dir).expect("the shipped scene loads")
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

type End = (Point3<f64>, Vector3<f64>);

fn apart(a: &End, b: &End) -> (f64, f64) {
    ((a.0 - b.0).norm(), a.1.angle(&b.1).to_degrees())
}

/// Per world of `task`: (estimated end against the true one, the model's
/// end against the true one, the true end at the corrected start against
/// the model's end), each (m, deg); worlds whose reading was rejected are
/// left out, and counted; last, the end estimated from the first reading
/// alone against the true one. As a trial does: a reading at the start,
/// if it is explained one with the hand rolled by `ROLL`, both together
/// or else the first.
fn errors(scene_name: &str, task: &str, worlds: u64) -> (Vec<[(f64, f64); 4]>, usize) {
    let src = scene(scene_name);
    let task = src.nominal().task(task).expect("the task").clone();
    let sensors = SensorModel::default();
    let model = HandModel::new(&src, task.grip, task.start, 1.0, &sensors);
    let mut out = Vec::new();
    let mut rejected = 0;
    for seed in 700_000..700_000 + worlds {
        let mut pw = src.perturbed_world(task.grip, &task.start, 1.0, seed).expect("a world");
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let reading = read_at_rest(&mut pw, &sensors, &mut rng, &mut Default::default())
            .expect("settles")
            .expect("converges");
        let truth = true_end(&pw, task.grip);
        let rolled = task.start * nalgebra::UnitQuaternion::from_axis_angle(&Vector3::x_axis(), ROLL);
        pw.move_gripper(&rolled).expect("rolls");
        let second = read_at_rest(&mut pw, &sensors, &mut rng, &mut Default::default())
            .expect("settles")
            .expect("converges");
        let both = [(task.start, reading), (rolled, second)];
        let first = model.calibrate(&both[..1]).expect("runs").expect("the nominal cable hangs");
        let mut c = model.calibrate(&both).expect("runs").expect("the nominal cable hangs");
        if !c.accepted || !first.accepted {
            c = first.clone();
        }
        if !c.accepted {
            rejected += 1;
            continue;
        }
        let mut moved =
            src.perturbed_world(task.grip, &(task.start * c.correction), 1.0, seed).expect("a world");
        moved.settle().expect("settles");
        // The corrected world's end in the frame the model commanded.
        let commanded = task.start;
        let (tip, tangent) = moved.end_point(task.grip.end);
        let corrected = (commanded.inverse() * tip, commanded.inverse_transform_vector(&tangent));
        out.push([
            apart(&c.end, &truth),
            apart(&c.nominal_end, &truth),
            apart(&corrected, &c.nominal_end),
            apart(&first.end, &truth),
        ]);
    }
    (out, rejected)
}

#[test]
fn the_calibrated_end_is_nearer_the_true_end_than_the_model_s_and_the_correction_brings_it_back() {
    // B holds the cable 0.12 m from its end, A 0.06 m: a rest curvature
    // bends B's end four times as far, so the model's error is larger
    // there and the reading's share of it too.
    // The last: whether the cable is held inclined. Held straight down
    // (unguided_hole), the rolled hand turns it about the vertical, and
    // the second reading tells nothing new.
    for (scene_name, task, factor, inclined) in [
        ("paper_block", "B", 0.5, true),
        ("paper_block", "A", 1.0, true),
        ("unguided_hole", "insert", 1.0, false),
    ] {
        let (e, rejected) = errors(scene_name, task, 30);
        assert!(rejected <= 3, "{scene_name} {task}: {rejected} of 30 readings rejected");
        let est_mm = median(e.iter().map(|x| x[0].0).collect());
        let est_deg = median(e.iter().map(|x| x[0].1).collect());
        let nom_mm = median(e.iter().map(|x| x[1].0).collect());
        let nom_deg = median(e.iter().map(|x| x[1].1).collect());
        let corrected_mm = median(e.iter().map(|x| x[2].0).collect());
        let corrected_deg = median(e.iter().map(|x| x[2].1).collect());
        let one_mm = median(e.iter().map(|x| x[3].0).collect());
        let one_deg = median(e.iter().map(|x| x[3].1).collect());
        let msg = format!(
            "{scene_name} {task}: estimated {:.1} mm {:.1} deg, model {:.1} mm {:.1} deg, corrected {:.1} mm {:.1} deg",
            est_mm * 1e3,
            est_deg,
            nom_mm * 1e3,
            nom_deg,
            corrected_mm * 1e3,
            corrected_deg
        );
        eprintln!("{msg}; one reading {:.1} mm {:.1} deg; {rejected} rejected", one_mm * 1e3, one_deg);
        // The rolled hand's reading tells the curvature from the sag.
        let (mm_bound, deg_bound) = if inclined { (one_mm, one_deg) } else { (one_mm + 2e-4, one_deg + 0.2) };
        assert!(est_mm < mm_bound && est_deg < deg_bound, "{msg}: one reading {one_mm} m {one_deg} deg");
        assert!(est_mm < factor * nom_mm && est_deg < factor * nom_deg, "{msg}");
        // The correction moves the true end as far toward the model's as
        // the estimate knows it: to within the estimate's own error (the
        // hanging shape follows the turned hand, which the fixed-point
        // steps account for).
        assert!(corrected_mm < nom_mm && corrected_deg < nom_deg, "{msg}");
        assert!(corrected_mm < 1.5 * est_mm + 1e-3 && corrected_deg < 1.5 * est_deg + 0.5, "{msg}");
    }
}

#[test]
fn an_end_resting_on_the_face_is_not_read_as_a_free_cable() {
    // B's end hangs about 20 mm above F1 at the start: 40 mm lower, the
    // end lies on F1 and the face carries part of the cable's weight.
    let src = scene("paper_block");
    let task = src.nominal().task("B").expect("task B").clone();
    let low = Translation3::new(0.0, 0.0, -0.04) * task.start;
    let sensors = SensorModel::default();
    let mut pw = src.perturbed_world(task.grip, &low, 0.0, 1).expect("the nominal world");
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let reading = read_at_rest(&mut pw, &sensors, &mut rng, &mut Default::default())
        .expect("settles")
        .expect("converges");
    assert!(!pw.world.state.contacts.is_empty(), "the end should rest on F1 40 mm below the start");
    let c = HandModel::new(&src, task.grip, low, 1.0, &sensors)
        .calibrate(&[(low, reading)])
        .expect("runs")
        .expect("hangs");
    assert!(c.chi2 > chi2_999(6), "chi2 {:.1}", c.chi2);
    assert!(!c.accepted);
    assert_eq!(c.correction, nalgebra::Isometry3::identity());
}

#[test]
fn at_level_zero_the_model_is_the_world_and_nothing_is_corrected() {
    let src = scene("paper_block");
    let task = src.nominal().task("B").expect("task B").clone();
    let sensors = SensorModel::default();
    let mut pw = src.perturbed_world(task.grip, &task.start, 0.0, 3).expect("the nominal world");
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let reading = read_at_rest(&mut pw, &sensors, &mut rng, &mut Default::default())
        .expect("settles")
        .expect("converges");
    let c = HandModel::new(&src, task.grip, task.start, 0.0, &sensors)
        .calibrate(&[(task.start, reading)])
        .expect("runs")
        .expect("hangs");
    assert_eq!(c.cable.0, [0.0; 6]);
    let (mm, deg) = c.offset();
    assert!(mm < 1e-9 && deg < 1e-6, "{mm} m {deg} deg");
    // The nominal world's end is the model's end.
    let (m, d) = apart(&c.nominal_end, &true_end(&pw, task.grip));
    assert!(m < 1e-6 && d < 1e-3, "{m} m {d} deg");
}

mod binary;

/// `dlonet run` on the shipped B net: with the calibration (the default)
/// the trial opens with a `calibrate` step, and the gripper stands where
/// the correction puts it, not at the task's start; without it, the first
/// step is a link.
#[test]
fn a_trial_calibrates_first_and_stands_at_the_corrected_start() {
    let dir = binary::temp("hand", "run");
    let start = Vector3::new(-0.06, -0.06, 0.104853);
    let position = |l: &serde_json::Value| {
        let p = l["gripper"]["position"].as_array().expect("a position");
        Vector3::from_fn(|i, _| p[i].as_f64().expect("a number"))
    };
    for (calibrate, first) in [("on", "calibrate"), ("off", "link")] {
        let trace = dir.join(format!("{calibrate}.jsonl"));
        let args = [
            "run",
            "scenes/paper_block",
            "nets/paper_block-B.net.json",
            "--seed",
            "5",
            "--calibrate",
            calibrate,
        ];
        binary::ok(&binary::dlonet(&[&args[..], &["--trace", binary::s(&trace)]].concat(), None));
        let text = std::fs::read_to_string(&trace).expect("trace");
        let lines: Vec<serde_json::Value> = text
            .lines()
            .map(|l| serde_json::from_str::<serde_json::Value>(l).expect("a JSON line"))
            .filter(|l| l["step"].is_u64())
            .collect();
        assert_eq!(lines[0]["kind"], first, "{}", lines[0]);
        if calibrate == "on" {
            // World seed 5's end hangs 9 mm and 5 degrees from the model's:
            // the corrected start is millimetres from the task's.
            assert_eq!(lines[0]["status"], "corrected", "{}", lines[0]);
            let moved = (position(&lines[0]) - start).norm();
            assert!((0.001..0.05).contains(&moved), "moved {moved} m");
        }
    }
}
