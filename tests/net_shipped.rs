//! The nets shipped in `nets/` (issue 12): each matches the scene it names
//! (its fingerprints are the scene's and cable's today), and for
//! paper_block the transition sequence of Fig. 7, as the taught programs
//! (from demonstrations, an independent source) carry it, is a path of the
//! net built from the CAD model alone.

use std::path::{Path, PathBuf};

use dlonet::contact::{guiding, ContactSituation, Stability};
use dlonet::exec::SceneSource;
use dlonet::net::{load, Net, Region};
use dlonet::pbd::{Command, Program};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn shipped() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(root().join("nets"))
        .expect("nets/")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.to_string_lossy().ends_with(".net.json"))
        .collect();
    files.sort();
    files
}

fn load_shipped(scene: &str, task: &str) -> (SceneSource, Net) {
    let source = SceneSource::load(&root().join(format!("scenes/{scene}/scene.toml"))).expect("scene");
    let net =
        load(&root().join(format!("nets/{scene}-{task}.net.json")), Some(source.nominal())).expect("net");
    (source, net)
}

#[test]
fn every_shipped_net_matches_its_scene() {
    let files = shipped();
    let names: Vec<String> =
        files.iter().map(|p| p.file_name().unwrap().to_string_lossy().into_owned()).collect();
    for want in [
        "paper_block-A.net.json",
        "paper_block-B.net.json",
        "u_channel-insert.net.json",
        "unguided_hole-insert.net.json",
    ] {
        assert!(names.iter().any(|n| n == want), "nets/{want} is not shipped");
    }
    for (file, name) in files.iter().zip(&names) {
        let (scene, task) = name.trim_end_matches(".net.json").rsplit_once('-').expect("<scene>-<task>");
        let (_, net) = load_shipped(scene, task);
        assert_eq!(net.header.scene, scene, "{}", file.display());
        assert_eq!(net.header.task, task, "{}", file.display());
        assert_eq!(net.header.build.samples, 32, "{}: K", file.display());
        assert_eq!(net.header.build.level, 1.0, "{}: level", file.display());
    }
}

/// The guiding situations a program moves through, in order: after every
/// step, its target's guiding part, the states it only passes (T, I)
/// left out, neighbouring repeats merged. Transfers hold their situation
/// and add nothing.
fn program_route(program: &Program) -> Vec<String> {
    let end = program.grip.end;
    let mut route: Vec<String> = Vec::new();
    for step in &program.steps {
        if step.command == Command::Open {
            continue;
        }
        let s: ContactSituation = step.situation.parse().expect("a situation");
        let part = guiding(s.manipulated_part(end));
        if part.iter().any(|state| state.stability() != Stability::Stable) {
            continue;
        }
        let text = part.iter().map(ToString::to_string).collect::<Vec<_>>().join(" ∧ ");
        if route.last() != Some(&text) {
            route.push(text);
        }
    }
    route
}

/// Whether `route` is a path of `net` from its start: a chain of links,
/// each with particles reaching a node of the next situation, whose last
/// node is inside the goal's hole or has a link with particles reaching
/// the goal (Fig. 7's last transfer pushes the end into the bore). Returns
/// the nodes of one such chain.
fn route_in_net(net: &Net, route: &[String], hole: &str) -> Option<Vec<usize>> {
    let mut frontier: Vec<Vec<usize>> = vec![vec![net.start]];
    assert_eq!(net.nodes[net.start].situation, route[0], "the start");
    for want in route.iter().skip(1) {
        let mut next = Vec::new();
        for chain in &frontier {
            let at = *chain.last().unwrap();
            for l in net.links.iter().filter(|l| l.source == at) {
                for o in l.outcomes.iter().filter(|o| o.count > 0 && o.target != at) {
                    if net.nodes[o.target].situation == *want && !chain.contains(&o.target) {
                        let mut c = chain.clone();
                        c.push(o.target);
                        next.push(c);
                    }
                }
            }
        }
        next.sort();
        next.dedup();
        if next.is_empty() {
            return None;
        }
        frontier = next;
    }
    let in_hole = |n: usize| net.nodes[n].goal || net.nodes[n].region == Region::InHole(hole.to_string());
    frontier.into_iter().find(|chain| {
        let at = *chain.last().unwrap();
        in_hole(at)
            || net
                .links
                .iter()
                .filter(|l| l.source == at)
                .any(|l| l.outcomes.iter().any(|o| o.count > 0 && net.nodes[o.target].goal))
    })
}

#[test]
fn the_fig7_transition_sequences_are_paths_of_the_paper_block_nets() {
    for (task, hole) in [("A", "A"), ("B", "B")] {
        let (_, net) = load_shipped("paper_block", task);
        let program =
            Program::load(&root().join(format!("scenes/paper_block/program_{}.json", task.to_lowercase())))
                .expect("program");
        let route = program_route(&program);
        assert!(route.len() >= 4, "task {task}: route {route:?}");
        let found = route_in_net(&net, &route, hole);
        assert!(found.is_some(), "task {task}: Fig. 7's route {route:?} is no path of the net");
    }
}

/// u_channel's pivoted pushes (issue 13, `net::align`), read against the
/// scene's bore as written in scene.toml (opening centre (0.2, 0.006,
/// 0.021), axis +x, 12 mm along y, 22 mm along z; goal depth 10 mm): each
/// starts from a node whose particles' mean end lies in front of the
/// opening, at least the goal's depth before it; it turns the gripper, from
/// its source's one orientation, about an axis across the bore's, by a
/// whole number of the grip's 3-degree steps, at most three, stretched by
/// its plain twin's reach over the reach less 20 mm (a seated push, of
/// fixed length: not stretched); and the turn brings
/// the mean end's secant closer to the axis.
#[test]
fn u_channels_pivots_line_the_end_up_with_the_bore() {
    use nalgebra::{Quaternion, UnitQuaternion, Vector3};
    let (_, net) = load_shipped("u_channel", "insert");
    let quat = |q: [f64; 4]| UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]));
    let mut pivots = 0;
    for link in net.links.iter().filter(|l| l.step.orientation_words.starts_with("pivoted")) {
        pivots += 1;
        let node = &net.nodes[link.source];
        let n = node.particles.len() as f64;
        let mean = |f: &dyn Fn(&dlonet::net::Particle) -> Vector3<f64>| {
            node.particles.iter().map(f).sum::<Vector3<f64>>() / n
        };
        let end = mean(&|p| Vector3::from(p.nodes[0]));
        assert!(end.x <= 0.2 - 0.01, "node {}: end at {end:?}", link.source);
        assert!(
            (end.y - 0.006).abs() <= 0.006 + 0.0025 && (end.z - 0.021).abs() <= 0.011 + 0.0025,
            "{end:?}"
        );
        let from = quat(node.particles[0].gripper.quaternion);
        let to = quat(link.step.orientation.expect("a pivot turns the gripper"));
        let turn = to * from.inverse();
        let axis = turn.axis().expect("a turn");
        assert!(axis.x.abs() < 1e-9, "the turn's axis is across the bore's: {axis:?}");
        let seated = link.step.fixed_distance_m.is_some();
        let twin = net
            .links
            .iter()
            .find(|l| {
                l.source == link.source
                    && l.aim == link.aim
                    && l.step.orientation.is_none()
                    && l.step.fixed_distance_m.is_some() == seated
                    && l.press.is_some() == link.press.is_some()
            })
            .expect("the plain push beside it");
        // A push the guard ends is pivoted whole 20 mm short of its reach;
        // a seated one, a transfer, at its length.
        let max = twin.step.max_distance_m;
        let stretch = if seated { 1.0 } else { max / (max - 0.02) };
        let steps = turn.angle().to_degrees() / 3.0 / stretch;
        assert!((steps - steps.round()).abs() < 1e-6 && (1.0..=3.0).contains(&steps.round()), "{steps}");
        // Toward the axis: the secant from the third node to the end
        // (16 mm of cable, about where the body meets the mouth), turned.
        let secant =
            mean(&|p| (Vector3::from(p.nodes[0]) - Vector3::from(p.nodes[2])).normalize()).normalize();
        assert!((turn * secant).x > secant.x, "{secant:?}");
    }
    assert!(pivots >= 2, "{pivots} pivoted pushes");
}

/// paper_block B's seated pushes (issue 13, `net::align`), read against
/// bore B as scene.toml writes it (opening at x = 0.20, axis +x, 60 mm
/// deep; goal 10 mm deep, so the seating depth is 10 + 50 / 2 = 35 mm):
/// each is a transfer aimed at no feature whose length, along its
/// direction's share of the axis, takes its source's mean end to
/// x = 0.235, rounded up to a whole millimetre.
#[test]
fn paper_block_b_seats_the_end_halfway_down_bore_b() {
    use nalgebra::Vector3;
    let (_, net) = load_shipped("paper_block", "B");
    let mut seated = 0;
    for link in net.links.iter().filter(|l| l.step.direction_words.contains("to seat the end")) {
        let fixed = link.step.fixed_distance_m.expect("a seated push has a fixed length");
        assert_eq!(link.aim, None);
        if link.step.orientation.is_some() {
            continue; // pivoted as well: its chord is part of the way
        }
        seated += 1;
        let node = &net.nodes[link.source];
        let n = node.particles.len() as f64;
        let end =
            node.particles.iter().map(|p| Vector3::from(*p.nodes.last().unwrap())).sum::<Vector3<f64>>() / n;
        let along = Vector3::from(link.step.direction).normalize().x;
        let needed = (0.235 - end.x) / along;
        assert!(
            fixed >= needed - 1e-9 && fixed < needed + 0.001,
            "link from node {}: {fixed} for {needed}",
            link.source
        );
    }
    assert!(seated >= 2, "{seated} seated pushes");
}
