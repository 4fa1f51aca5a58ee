//! The closed loop's online expansion (issue 13) starts from the net's
//! particles restored in their worlds: a particle of a shipped net,
//! restored from the file (positions to 0.1 µm, the gripper pose) and
//! settled, is in the situation and region of the node that holds it, and
//! in the node itself unless the node is pressed. Checked against the node
//! keys the builder wrote, for every particle of the first nodes of
//! paper_block A's net.
//!
//! A pressed node's preload is held by static friction, and a file's
//! particle carries no friction memory (the contacts' anchors): restored,
//! the cable slips and relaxes below the pressed threshold (on A, 23 of the
//! 183 particles here, all of pressed nodes). The expansion's outcomes from
//! such a particle start from the relaxed state.

use std::path::Path;

use dlonet::contact::StabilityParams;
use dlonet::exec::motion::observe;
use dlonet::exec::SceneSource;
use dlonet::navigate::expand::restore;
use dlonet::net::key::key_of;
use dlonet::net::load;
use dlonet::skills::GuardSettings;

#[test]
fn restored_particles_are_in_their_node() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let source = SceneSource::load(&root.join("scenes/paper_block/scene.toml")).expect("scene");
    let net = load(&root.join("nets/paper_block-A.net.json"), Some(source.nominal())).expect("net");
    let task = source.nominal().task(&net.header.task).expect("task").clone();
    let guard = GuardSettings {
        stability: Some(StabilityParams::nominal(source.nominal().cable(), task.grip.distance)),
        ..GuardSettings::default()
    };
    let (mut same, mut all, mut pressed) = (0, 0, 0);
    for node in net.nodes.iter().filter(|n| !n.particles.is_empty()).take(6) {
        for p in &node.particles {
            let mut pw = restore(&source, &net, &task, p).expect("restore").expect("settles");
            let r = pw.settle().expect("settle");
            let w = [
                r.wrench.force.x,
                r.wrench.force.y,
                r.wrench.force.z,
                r.wrench.torque.x,
                r.wrench.torque.y,
                r.wrench.torque.z,
            ];
            let key = key_of(&pw, &task, &observe(&pw, &guard), &w);
            all += 1;
            assert_eq!(
                (key.situation.as_str(), &key.region, key.goal),
                (node.situation.as_str(), &node.region, node.goal)
            );
            if node.pressed {
                pressed += 1;
            } else {
                same += usize::from(!key.pressed);
            }
        }
    }
    assert!(all - pressed >= 32 && pressed > 0, "{all} particles, {pressed} pressed");
    assert_eq!(
        same,
        all - pressed,
        "{same} of {} restored unpressed particles are in their node",
        all - pressed
    );
}
