//! Net files (issue 12, DESIGN §9 and §13): a net written and read back is
//! the same net; a file that is truncated, of another format version, of
//! another scene or cable, with a link to a node that does not exist or
//! with statistics that are no numbers is refused with an error naming the
//! file and what is wrong.

use std::path::{Path, PathBuf};

use dlonet::net::file::{cable_fingerprint, scene_fingerprint};
use dlonet::net::{
    load, save, BuildParams, Link, Net, NetError, NetHeader, Node, Outcome, Particle, Region, Risks,
    NET_FORMAT,
};
use dlonet::pbd::{PoseRecord, Program};
use dlonet::scene::Scene;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn scene(name: &str) -> Scene {
    Scene::load(&root().join("scenes").join(name).join("scene.toml")).expect("scene")
}

/// A small net of paper_block's task A: the start, and the first
/// establishing move of the shipped program with two of three particles
/// reaching V_S/F1 and one lost to the force guard.
fn net(scene: &Scene) -> Net {
    let program = Program::load(&root().join("scenes/paper_block/program_a.json")).expect("program");
    let particle = |seed: u64, z: f64| Particle {
        seed,
        nodes: (0..=scene.cable().segments).map(|i| [0.01 * i as f64, 0.0, z]).collect(),
        gripper: PoseRecord { position: [0.0, 0.0, z], quaternion: [1.0, 0.0, 0.0, 0.0] },
    };
    let node = |situation: &str, depth: usize, particles: Vec<Particle>| Node {
        situation: situation.into(),
        region: Region::Open,
        pressed: false,
        via: None,
        goal: false,
        // Deeper nodes held turned: the turn goes through the file too.
        turn_deg: if depth > 0 { [0, 7, -2] } else { [0; 3] },
        depth,
        particles,
    };
    let mut cov = vec![0.0; 36];
    cov[0] = 1e-4;
    Net {
        header: NetHeader {
            format: NET_FORMAT.into(),
            scene: scene.name().into(),
            task: "A".into(),
            scene_hash: scene_fingerprint(scene),
            cable_hash: cable_fingerprint(scene.cable()),
            build: BuildParams { samples: 3, level: 1.0, seed: 7, max_nodes: 10, max_depth: 4 },
        },
        start: 0,
        nodes: vec![
            node("V_S/N ∧ E/N ∧ E/G", 0, (0..3).map(|s| particle(s, 0.2)).collect()),
            node("V_S/F1 ∧ E/N ∧ E/G", 1, (0..2).map(|s| particle(s, 0.1)).collect()),
        ],
        links: vec![Link {
            source: 0,
            step: program.steps[1].clone(),
            press: None,
            aim: Some("F1".into()),
            intended: Some(1),
            class: program.steps[1].transition,
            trials: 3,
            outcomes: vec![Outcome {
                target: 1,
                count: 2,
                wrench_mean: [0.0, 0.0, 0.4, 0.0, 0.01, 0.0],
                wrench_covariance: cov,
                distance_mean: 0.021,
                distance_sd: 0.002,
                gripper: None,
            }],
            risks: Risks { force_limit: 1, ..Risks::default() },
            successes: 2,
            success_interval: [0.21, 0.94],
            recognition: None,
        }],
    }
}

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dlonet-net-file-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir.join(name)
}

/// Writes the net's JSON after `edit`, and loads it against paper_block.
fn load_edited(name: &str, edit: impl Fn(&mut serde_json::Value)) -> (String, Result<Net, NetError>) {
    let s = scene("paper_block");
    let mut v = serde_json::to_value(net(&s)).expect("json");
    edit(&mut v);
    let path = temp(name);
    std::fs::write(&path, serde_json::to_string_pretty(&v).expect("text")).expect("write");
    let r = load(&path, Some(&s));
    let _ = std::fs::remove_file(&path);
    (path.display().to_string(), r)
}

fn message(file: &str, r: Result<Net, NetError>, needles: &[&str]) {
    let e = r.expect_err("the file must be refused");
    let m = e.to_string();
    assert!(m.contains(file), "{m}");
    for n in needles {
        assert!(m.contains(n), "{m} lacks {n:?}");
    }
}

#[test]
fn a_net_written_and_read_back_is_the_same_net() {
    let s = scene("paper_block");
    let n = net(&s);
    let path = temp("round.net.json");
    save(&n, &path).expect("save");
    let back = load(&path, Some(&s)).expect("load");
    assert_eq!(back, n);
    // Writing again gives the same bytes (deterministic output).
    let first = std::fs::read(&path).expect("read");
    save(&back, &path).expect("save");
    assert_eq!(std::fs::read(&path).expect("read"), first);
    let _ = std::fs::remove_file(&path);
}

#[test]
fn fingerprints_tell_scenes_and_cables_apart_and_ignore_nothing_they_depend_on() {
    let (a, b) = (scene("paper_block"), scene("u_channel"));
    assert_eq!(scene_fingerprint(&a), scene_fingerprint(&scene("paper_block")));
    assert_ne!(scene_fingerprint(&a), scene_fingerprint(&b));
    let mut stiffer = a.cable().clone();
    assert_eq!(cable_fingerprint(&stiffer), cable_fingerprint(a.cable()));
    stiffer.bending_stiffness *= 1.0 + 1e-12;
    assert_ne!(cable_fingerprint(&stiffer), cable_fingerprint(a.cable()));
}

#[test]
fn a_truncated_file_is_refused_at_its_end() {
    let s = scene("paper_block");
    let path = temp("truncated.net.json");
    let text = serde_json::to_string_pretty(&net(&s)).expect("text");
    std::fs::write(&path, &text[..text.len() / 2]).expect("write");
    let r = load(&path, Some(&s));
    let _ = std::fs::remove_file(&path);
    message(&path.display().to_string(), r, &["line", "EOF"]);
}

#[test]
fn another_format_version_is_refused_by_name() {
    let (file, r) = load_edited("version.net.json", |v| v["header"]["format"] = "dlonet-net/0".into());
    message(&file, r, &["dlonet-net/0", NET_FORMAT, "rebuild"]);
}

#[test]
fn a_net_of_another_scene_or_cable_is_stale() {
    let other = scene("u_channel");
    let (file, r) =
        load_edited("scene.net.json", |v| v["header"]["scene_hash"] = scene_fingerprint(&other).into());
    message(&file, r, &["stale", "scene", &scene_fingerprint(&other)]);
    let mut cable = scene("paper_block").cable().clone();
    cable.friction += 0.1;
    let (file, r) =
        load_edited("cable.net.json", |v| v["header"]["cable_hash"] = cable_fingerprint(&cable).into());
    message(&file, r, &["stale", "cable"]);
}

#[test]
fn a_link_to_a_missing_node_is_refused_by_its_path() {
    let (file, r) = load_edited("missing.net.json", |v| v["links"][0]["outcomes"][0]["target"] = 5.into());
    message(&file, r, &["links[0].outcomes[0].target", "node 5 does not exist"]);
    let (file, r) = load_edited("source.net.json", |v| v["links"][0]["source"] = 2.into());
    message(&file, r, &["links[0].source"]);
}

#[test]
fn statistics_that_are_no_numbers_or_do_not_add_up_are_refused() {
    // JSON has no NaN: a writer that wrote one made a file no parser takes.
    let s = scene("paper_block");
    let path = temp("nan.net.json");
    let text = serde_json::to_string_pretty(&net(&s)).expect("text").replace("0.021", "NaN");
    std::fs::write(&path, text).expect("write");
    let r = load(&path, Some(&s));
    let _ = std::fs::remove_file(&path);
    message(&path.display().to_string(), r, &["line"]);
    // null where a number belongs (what serde_json writes for NaN).
    let (file, r) = load_edited("null.net.json", |v| {
        v["links"][0]["outcomes"][0]["distance_sd"] = serde_json::Value::Null
    });
    message(&file, r, &["line", "f64"]);
    // Counts that do not add up, an interval outside [0, 1].
    let (file, r) = load_edited("count.net.json", |v| v["links"][0]["trials"] = 4.into());
    message(&file, r, &["links[0].trials", "4 trials"]);
    let (file, r) = load_edited("interval.net.json", |v| {
        v["links"][0]["success_interval"] = serde_json::json!([0.5, 1.5])
    });
    message(&file, r, &["links[0].success_interval"]);
}

#[test]
fn a_failed_write_leaves_the_earlier_file_intact() {
    let s = scene("paper_block");
    let path = temp("kept.net.json");
    save(&net(&s), &path).expect("save");
    let before = std::fs::read(&path).expect("read");
    // A net that cannot be written (its target is a directory's child that
    // does not exist) fails without touching anything else.
    let missing_dir = path.with_file_name("no-such-dir").join("x.net.json");
    assert!(matches!(save(&net(&s), &missing_dir), Err(NetError::Write { .. })));
    assert_eq!(std::fs::read(&path).expect("read"), before);
    let _ = std::fs::remove_file(&path);
}
