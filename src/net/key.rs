//! What identifies a node of the net (see [`super::Region`] and
//! [`super::Node`]): the guiding part of the contact situation, the
//! region, the preload, the goal, the gripper's turn.

use nalgebra::{Point3, UnitQuaternion};

use super::candidates::PRESS_FORCE;
use super::{Node, Region, Risks};
use crate::contact::{guiding, ContactSituation, ContactState};
use crate::exec::motion::Risk;
use crate::exec::PerturbedWorld;
use crate::scene::{Hole, Scene, Task};

impl Risks {
    /// Counts one particle lost to `risk`.
    pub fn count(&mut self, risk: Risk) {
        match risk {
            Risk::ForceLimit => self.force_limit += 1,
            Risk::GripperCollision => self.gripper_collision += 1,
            Risk::CableLost => self.cable_lost += 1,
            Risk::SimulationFailed => self.simulation_failed += 1,
        }
    }
}

/// The region of the manipulated end's centre `p` (see the docs of
/// [`super::Region`]): the named hole whose bore holds it, the one at
/// whose mouth it is, or open space.
pub fn region(scene: &Scene, p: &Point3<f64>) -> Region {
    if let Some(h) = scene.holes().iter().find(|h| h.depth_of(p).is_some()) {
        return Region::InHole(h.name.clone());
    }
    let r = scene.cable().radius;
    let at_mouth = |h: &&Hole| {
        let w = p - h.center;
        let v = h.axis.cross(&h.width_direction);
        let depth = w.dot(&h.axis);
        (-2.0 * r..0.0).contains(&depth)
            && w.dot(&h.width_direction).abs() <= h.size[0] / 2.0 + r
            && w.dot(&v).abs() <= h.size[1] / 2.0 + r
    };
    scene.holes().iter().find(at_mouth).map_or(Region::Open, |h| Region::Mouth(h.name.clone()))
}

/// The situation's manipulated part in the paper's notation (states
/// joined by ` ∧ `).
pub fn paper(states: &[ContactState]) -> String {
    states.iter().map(ToString::to_string).collect::<Vec<_>>().join(" ∧ ")
}

/// What identifies a node: the manipulated part's guiding states
/// ([`guiding`]), its region, whether the cable is pressed into its
/// contacts, whether the goal holds, and how the gripper is turned from
/// the task's start orientation.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct NodeKey {
    /// The guiding states in the paper's notation.
    pub situation: String,
    /// Where the end is.
    pub region: Region,
    /// Whether the cable is pressed into its contacts ([`pressed`]).
    pub pressed: bool,
    /// Whether the goal holds.
    pub goal: bool,
    /// The gripper's turn from the task's start orientation ([`turn_of`]).
    pub turn: [i32; 3],
}

impl Node {
    /// The node's key.
    pub fn key(&self) -> NodeKey {
        NodeKey {
            situation: self.situation.clone(),
            region: self.region.clone(),
            pressed: self.pressed,
            goal: self.goal,
            turn: self.turn_deg,
        }
    }
}

/// The gripper's turn from orientation `start` to `now` as a rotation
/// vector (world frame) in whole degrees. The same situation held at
/// another orientation is another node: the cable meets the next feature
/// at another angle, and the motions from there fare otherwise (a steeper
/// end jams at a bore's rim). The commanded orientations are exact, so
/// whole degrees only round away arithmetic.
pub fn turn_of(start: &UnitQuaternion<f64>, now: &UnitQuaternion<f64>) -> [i32; 3] {
    let v = (now * start.inverse()).scaled_axis();
    v.map(|a| a.to_degrees().round() as i32).into()
}

/// Whether a gripper wrench says the cable is pressed into its contacts:
/// the force is above the whole weight of the (nominal) cable by half a
/// press's target. A cable that only rests on its contacts loads the
/// gripper with at most its weight; one pressed to [`PRESS_FORCE`] is a
/// different state of the same situation (the next motion starts from a
/// preload), and the force sensor tells the two apart by 10 of its noise's
/// standard deviations (DESIGN §10: 0.05 N).
pub fn pressed(scene: &Scene, wrench: &[f64; 6]) -> bool {
    let f = (wrench[0].powi(2) + wrench[1].powi(2) + wrench[2].powi(2)).sqrt();
    f > scene.cable().weight() + PRESS_FORCE / 2.0
}

/// The node key of `pw`'s world in `situation`, the gripper feeling
/// `wrench`.
pub fn key_of(pw: &PerturbedWorld, task: &Task, situation: &ContactSituation, wrench: &[f64; 6]) -> NodeKey {
    let end = pw.world.model.grip.end;
    let (p, _) = pw.end_point(end);
    let env = &pw.world.env;
    NodeKey {
        situation: paper(&guiding(situation.manipulated_part(end))),
        region: region(env, &p),
        pressed: pressed(env, wrench),
        goal: pw.goal_holds(&task.name).unwrap_or(false),
        turn: turn_of(&task.start.rotation, &pw.gripper_pose().rotation),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_end_in_front_of_the_opening_by_less_than_a_diameter_is_at_the_mouth() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper_block");
        let scene = Scene::load(&dir).expect("paper_block loads");
        // Bore A as scene.toml writes it: opening centre (-0.115, 0.05,
        // 0.006) in F4's plane, axis +y, 20 mm along x, 12 mm along z;
        // the cable's radius 2.5 mm.
        let at = |x: f64, y: f64, z: f64| region(&scene, &Point3::new(x, y, z));
        let mouth = Region::Mouth("A".into());
        // An end resting on F1 against the wall's plane, its centre a
        // radius in front: at the mouth; a radius and a half: still; two
        // and a half: out on the floor.
        assert_eq!(at(-0.115, 0.0475, 0.0025), mouth);
        assert_eq!(at(-0.115, 0.05 - 0.00375, 0.0025), mouth);
        assert_eq!(at(-0.115, 0.05 - 0.00625, 0.0025), Region::Open);
        // Beside the opening by less than a radius: at it; by more: not.
        assert_eq!(at(-0.125 - 0.002, 0.0475, 0.0025), mouth);
        assert_eq!(at(-0.125 - 0.003, 0.0475, 0.0025), Region::Open);
        // Past the opening's plane: in the bore.
        assert_eq!(at(-0.115, 0.051, 0.0025), Region::InHole("A".into()));
    }
}
