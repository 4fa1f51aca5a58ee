//! A seeded family of demonstrations of paper_block's sub-tasks A and B, as
//! different people at a haptic device would record them: the shipped
//! `demo_a.csv` and `demo_b.csv` are two members drawn one way; teaching
//! must hold on all of them (issue 11).
//!
//! A member is the sub-task's script (the motions of the paper's §3, as
//! `tests/paper_example.rs` runs them) carried out in the nominal
//! simulation, which gives the waypoints: where a person feels a contact
//! through the haptic device the script asks the simulation where the
//! contact situation changes (a guarded move) and, like the person, goes on
//! a little (pressing about 1 cm after a new contact) before the next
//! motion. The waypoints are then drawn as a hand moves, every choice from
//! the seed ([`DemoStyle::draw`]):
//! - speed: a minimum-jerk profile per leg with a random time warp, 15-30
//!   mm/s per leg as shipped, times a speed factor of 0.5-2 for the whole
//!   demonstration (log-uniform);
//! - hesitations and pauses: a leg is interrupted with probability
//!   [`INTERRUPTION_PROBABILITY`] (the hand stops in mid-leg and goes on,
//!   standing still 0-2 s there), and a waypoint gets a pause of 0.2-2 s
//!   with the same probability, besides the shipped dwell of 0.15-0.4 s;
//!   most waypoints and many legs are in contact, so pauses happen inside
//!   contacts too;
//! - the presses after a contact and the free motions of the script vary
//!   by ±20 % (a person does not press exactly 1 cm), the push into bore A
//!   up to 20 % longer and on until the end is in as far as the goal
//!   wants (a person sees it go in), the one into bore B up to 20 % shorter
//!   (the shipped 10 cm end 4 mm before the bore's bottom);
//! - hand noise: a smooth tremor of 0.1-0.5 mm RMS per axis (four
//!   sinusoids of 0.5-3 Hz) and an angular wobble of 0.1-0.5 degrees RMS,
//!   with a slow drift of 0.1-0.5 mm and 0.1-0.5 degrees RMS (two
//!   sinusoids of 0.02-0.2 Hz, periods of 5-50 s);
//! - sampling at 20-100 Hz;
//! - with probability [`TOUCH_PROBABILITY`] an accidental touch during the
//!   free approach: the end comes down onto F1 0.2-1 mm past first
//!   contact (a haptic device renders the contact at once, and the hand
//!   turns back) and lifts 4-8 mm above where it touched before the real
//!   descent (A and B), or (A) the end bumps the wall F4, which is 11 mm
//!   beside it at the start, and the hand goes back to where it was. A touch by the cable's body cannot come first here: the
//!   stretch between gripper and end is straight but for its sag (at most
//!   q l^4 / 8 EI = 2.5 mm for task B's 12 cm), so while the 15 mm gripper
//!   sphere stays off a face the end is always nearer to it than the body
//!   (measured: pressing down after the end's contact lays the body on F1
//!   only after 26 mm in A and 55 mm in B, no longer a touch).
//!
//! The random draws come from three ChaCha8 streams of the seed: stream 0
//! in exactly the order of the generator that wrote the shipped files (so
//! that [`DemoStyle::shipped`] gives the shipped members with this
//! simulator), the style from stream [`STYLE_STREAM`], and everything the
//! shipped generator did not have (interruptions, pauses, variations,
//! drift) from stream [`VARIATION_STREAM`].

use std::f64::consts::PI;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};

use super::demo::{DemoSample, Demonstration};
use super::trace::goal_holds;
use crate::scene::{Scene, Task};
use crate::sim::{RodModel, SimError, World};
use crate::skills::{
    guarded_move, motion_direction, GuardSettings, MotionPrimitive, MoveStatus, SkillError, Slope,
};

/// The stream the style of a member is drawn from.
pub const STYLE_STREAM: u64 = 1;
/// The stream of the draws the shipped generator did not make.
pub const VARIATION_STREAM: u64 = 2;
/// The chance that a leg is interrupted, and that a waypoint gets a pause.
pub const INTERRUPTION_PROBABILITY: f64 = 0.35;
/// The chance of an accidental touch in a member.
pub const TOUCH_PROBABILITY: f64 = 0.5;

/// An accidental touch during the free approach.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Touch {
    /// Where: toward this direction until the end touches (−z: F1 below;
    /// +y: the wall F4 in task A).
    pub toward: [f64; 3],
    /// How far past first contact the hand goes, m.
    pub depth: f64,
    /// How far it backs off before going on, m, from the deepest point;
    /// None: back to where the touch began (a bump sideways, after which
    /// the script goes on from where it was).
    pub back: Option<f64>,
}

/// How one member of the family is drawn.
#[derive(Clone, Debug, PartialEq)]
pub struct DemoStyle {
    /// Factor on the shipped 15-30 mm/s per leg.
    pub speed_factor: f64,
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// Tremor, RMS per axis, m.
    pub tremor: f64,
    /// Wobble of the orientation, RMS per axis, rad.
    pub wobble: f64,
    /// Slow drift of the position, RMS per axis, m.
    pub drift: f64,
    /// Slow drift of the orientation, RMS per axis, rad.
    pub drift_angle: f64,
    /// Whether legs are interrupted and waypoints get pauses, and the
    /// script's presses and free motions vary.
    pub varied: bool,
    /// The accidental touch, if any.
    pub touch: Option<Touch>,
}

impl DemoStyle {
    /// The style the shipped demonstrations were drawn with: 50 Hz, the
    /// shipped speed, 0.3 mm and 0.2 degrees of tremor, no drift, no
    /// interruptions, and for B the dip onto F1 (0.5 mm, 6 mm back up).
    pub fn shipped(task: &str) -> Self {
        DemoStyle {
            speed_factor: 1.0,
            rate_hz: 50.0,
            tremor: 0.0003,
            wobble: 0.2f64.to_radians(),
            drift: 0.0,
            drift_angle: 0.0,
            varied: false,
            touch: (task == "B").then_some(Touch {
                toward: [0.0, 0.0, -1.0],
                depth: 0.0005,
                back: Some(0.006),
            }),
        }
    }

    /// The style of member `seed` of `task`'s family (see the module docs).
    pub fn draw(task: &str, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(STYLE_STREAM);
        let speed_factor = rng.random_range(0.5f64.ln()..2f64.ln()).exp();
        let rate_hz = rng.random_range(20.0..100.0);
        let tremor = rng.random_range(0.1e-3..0.5e-3);
        let wobble = rng.random_range(0.1f64..0.5).to_radians();
        let drift = rng.random_range(0.1e-3..0.5e-3);
        let drift_angle = rng.random_range(0.1f64..0.5).to_radians();
        let spots = touch_spots(task);
        let touch = (rng.random_bool(TOUCH_PROBABILITY) && !spots.is_empty()).then(|| {
            let toward = spots[rng.random_range(0..spots.len())];
            let depth = rng.random_range(0.2e-3..1e-3);
            // Down onto the floor and up above the touch; sideways and back.
            let lift = rng.random_range(4e-3..8e-3);
            Touch { toward, depth, back: (toward[2] < 0.0).then_some(depth + lift) }
        });
        DemoStyle { speed_factor, rate_hz, tremor, wobble, drift, drift_angle, varied: true, touch }
    }
}

/// Where a touch can happen in the free approach of `task`: the floor
/// below, and in A the wall beside the end.
fn touch_spots(task: &str) -> Vec<[f64; 3]> {
    match task {
        "A" => vec![[0.0, 0.0, -1.0], [0.0, 1.0, 0.0]],
        "B" => vec![[0.0, 0.0, -1.0]],
        _ => Vec::new(),
    }
}

/// A member of the family and what the generator knows about it.
#[derive(Clone, Debug)]
pub struct FamilyDemo {
    /// The demonstration (its file name `family:TASK:SEED`, lines numbered
    /// as [`Demonstration::to_csv`] writes them).
    pub demo: Demonstration,
    /// How it was drawn.
    pub style: DemoStyle,
    /// The time span of the accidental touch (from the start of the leg
    /// that makes it to the end of the one that backs off), s.
    pub touch_window: Option<(f64, f64)>,
    /// The spans the hand stands still at least 0.2 s inside a leg or at a
    /// waypoint (interruptions, pauses, dwells), s.
    pub pauses: Vec<(f64, f64)>,
}

/// Why a member cannot be made.
#[derive(Debug, thiserror::Error)]
pub enum FamilyError {
    /// Only paper_block's sub-tasks have a script.
    #[error("no demonstration script for scene `{scene}` task `{task}` (paper_block's A or B)")]
    NoScript {
        /// The scene's name.
        scene: String,
        /// The task asked for.
        task: String,
    },
    /// The cable of the task cannot be simulated.
    #[error("task {task}: {source}")]
    Cable {
        /// The task.
        task: String,
        /// The simulator's complaint.
        source: SimError,
    },
    /// A guarded move of the script is invalid.
    #[error("task {task}: {source}")]
    Skill {
        /// The task.
        task: String,
        /// The cause.
        source: SkillError,
    },
    /// The nominal simulation did not carry the script out.
    #[error("task {task}: script phase {phase}: the nominal simulation stopped with {status:?}")]
    Script {
        /// The task.
        task: String,
        /// The phase of the script.
        phase: usize,
        /// How the guarded move ended.
        status: MoveStatus,
    },
}

/// What the person does next.
#[derive(Clone, Copy, Debug)]
enum Phase {
    /// Move along `dir` (with `slope`) until the contact situation changes
    /// to a stable one, then `extra` metres on; `press` metres in the
    /// family (varied), where the shipped generator stopped at a contact a
    /// person would feel only by pressing a little.
    Until { dir: Vector3<f64>, slope: Slope, extra: f64, press: f64 },
    /// Move by this vector, its length varied in the family by a factor
    /// from this range (a person's free motion).
    By(Vector3<f64>, [f64; 2]),
    /// Stand still this long, s.
    Hold(f64),
    /// Where an accidental touch goes, if the member has one.
    TouchSlot,
    /// Back off a touch made along `toward`: by `by` m, or (None) to where
    /// the touch began.
    Back { toward: Vector3<f64>, by: Option<f64> },
    /// Push into the goal's bore by this vector; in the family up to 20 %
    /// further and on until the goal holds (a person sees the end go in),
    /// at most [`PUSH_ON_M`] more, then [`PRESS_ON_M`] beyond.
    PushIn(Vector3<f64>),
}

/// The most a member pushes on past its script's push for the goal, m.
pub const PUSH_ON_M: f64 = 0.02;
/// How far a member goes on past where the goal first holds, m.
pub const PRESS_ON_M: f64 = 0.002;

/// The motions of the paper's §3 for sub-task A or B of paper_block.
fn script(task: &str) -> Vec<Phase> {
    let v = Vector3::new;
    let until = |dir: Vector3<f64>, extra: f64| Phase::Until { dir, slope: Slope::None, extra, press: extra };
    match task {
        "A" => vec![
            Phase::Hold(0.6),
            Phase::TouchSlot,
            until(v(0.0, 0.0, -1.0), 0.01),
            until(v(0.0, 1.0, 0.0), 0.01),
            // Along E14 toward hole A until the end snaps into the bore (and
            // in the family 2 mm on: a person sees the end snap in; stopping
            // where it first does, hand noise may leave it on V148).
            Phase::Until { dir: v(-1.0, 0.0, 0.0), slope: Slope::None, extra: 0.0, press: 0.002 },
            // Push in, a little down under the bore's lintel.
            Phase::PushIn(v(0.0, 1.0, -0.6).normalize() * 0.01),
            Phase::Hold(0.5),
        ],
        "B" => vec![
            Phase::Hold(0.6),
            Phase::TouchSlot,
            until(v(0.0, 0.0, -1.0), 0.01),
            Phase::By(v(0.02, 0.0, 0.0), [0.8, 1.2]),
            Phase::Hold(0.8),
            // Up the ramp: the end passes E12 onto F2.
            until(v(1.0, 0.0, 0.0), 0.003),
            // Along F2's slope over E23 onto F3 (and 2 mm on, as after the snap in A).
            Phase::Until { dir: v(1.0, 0.0, 0.0), slope: Slope::FollowFace, extra: 0.0, press: 0.002 },
            until(v(0.0, 1.0, 0.0), 0.01),
            // Toward F4 and down at 45 degrees until the body is on the wall,
            // then down until it lies in the corner along E34; a person
            // presses each on by a couple of millimetres (at the first touch
            // the contact carries nothing, and the hand's drift undoes it).
            Phase::Until { dir: v(0.0, 1.0, -1.0), slope: Slope::None, extra: 0.0, press: 0.002 },
            Phase::Until { dir: v(0.0, 0.0, -1.0), slope: Slope::None, extra: 0.0, press: 0.002 },
            // Along E34 into bore B, pressing a little into the corner as a
            // hand does; not further: 10 cm bring the end within 4 mm of the
            // bore's bottom.
            Phase::By(v(0.10, 0.002, -0.005), [0.8, 1.0]),
            Phase::Hold(0.5),
        ],
        _ => Vec::new(),
    }
}

/// A waypoint of the hand and how the leg to it is drawn.
struct Waypoint {
    pose: Isometry3<f64>,
    /// Stand still after reaching it, s.
    dwell: f64,
    /// Go a little past it and come back.
    overshoot: bool,
    /// Part of the accidental touch.
    touch: bool,
}

/// The random sources of a member.
struct Draws {
    /// Stream 0, in the shipped generator's order.
    main: ChaCha8Rng,
    /// Stream [`VARIATION_STREAM`]; None when the style is not varied.
    variation: Option<ChaCha8Rng>,
}

impl Draws {
    /// A factor in [1 - spread, 1 + spread] when varied, else 1.
    fn factor(&mut self, spread: f64) -> f64 {
        self.between(1.0 - spread, 1.0 + spread)
    }

    /// A factor in [lo, hi] when varied, else 1.
    fn between(&mut self, lo: f64, hi: f64) -> f64 {
        self.variation.as_mut().map_or(1.0, |r| r.random_range(lo..=hi))
    }

    /// A stop of 0-2 s in mid-leg at a fraction of the leg, when the leg is interrupted.
    fn interruption(&mut self) -> Option<(f64, f64)> {
        let r = self.variation.as_mut()?;
        r.random_bool(INTERRUPTION_PROBABILITY).then(|| (r.random_range(0.2..0.8), r.random_range(0.0..2.0)))
    }

    /// A pause of 0.2-2 s at a waypoint, sometimes.
    fn pause(&mut self) -> f64 {
        let Some(r) = self.variation.as_mut() else { return 0.0 };
        if r.random_bool(INTERRUPTION_PROBABILITY) {
            r.random_range(0.2..2.0)
        } else {
            0.0
        }
    }
}

/// Makes member `seed` of the family of `task` in `scene` (paper_block).
pub fn family_demo(scene: Scene, task: &str, seed: u64) -> Result<FamilyDemo, FamilyError> {
    let style = DemoStyle::draw(task, seed);
    demo_with_style(scene, task, seed, &style)
}

/// The demonstration of `task` drawn with `style` from `seed`.
pub fn demo_with_style(
    scene: Scene,
    task: &str,
    seed: u64,
    style: &DemoStyle,
) -> Result<FamilyDemo, FamilyError> {
    let no_script = || FamilyError::NoScript { scene: scene.name().to_string(), task: task.to_string() };
    if scene.name() != "paper_block" || script(task).is_empty() {
        return Err(no_script());
    }
    let Some(t) = scene.task(task).cloned() else { return Err(no_script()) };
    let cable = |source| FamilyError::Cable { task: task.to_string(), source };
    let model = RodModel::new(scene.cable(), t.grip).map_err(cable)?;
    let mut world = World::new(scene, model, &t.start).map_err(cable)?;
    world.move_to(&t.start).map_err(cable)?;
    let mut draws = Draws { main: ChaCha8Rng::seed_from_u64(seed), variation: None };
    if style.varied {
        let mut r = ChaCha8Rng::seed_from_u64(seed);
        r.set_stream(VARIATION_STREAM);
        draws.variation = Some(r);
    }
    let points = waypoints(&mut world, &t, style, &mut draws)?;
    let drawn = draw(&points, style, &mut draws, t.grip.distance);
    let file = format!("family:{task}:{seed}");
    Ok(FamilyDemo {
        demo: Demonstration { file, samples: drawn.samples },
        style: style.clone(),
        touch_window: drawn.touch_window,
        pauses: drawn.pauses,
    })
}

/// How a press or push of the script may end: done, or where the force
/// grew beyond the guard's limit (a person stops pushing when it gets hard).
const PRESSED: &[MoveStatus] = &[MoveStatus::Transferred, MoveStatus::WrenchLimit];

/// The waypoints: each phase carried out in the nominal simulation.
fn waypoints(
    world: &mut World<Scene>,
    task: &Task,
    style: &DemoStyle,
    draws: &mut Draws,
) -> Result<Vec<Waypoint>, FamilyError> {
    let goal = &task.goal;
    let task = task.name.as_str();
    let settings = GuardSettings::default();
    // A touch's depth counts from first contact, found to a tenth of a millimetre.
    let fine = GuardSettings { increment: 1e-4, ..settings };
    let mut out = vec![Waypoint { pose: world.state.pose, dwell: 0.0, overshoot: false, touch: false }];
    let skill = |source| FamilyError::Skill { task: task.to_string(), source };
    let mut phases: Vec<(Phase, bool)> = Vec::new();
    for p in script(task) {
        match (p, style.touch) {
            (Phase::TouchSlot, Some(t)) => {
                let dir = Vector3::from(t.toward);
                phases.push((Phase::Until { dir, slope: Slope::None, extra: t.depth, press: t.depth }, true));
                phases.push((Phase::Back { toward: dir, by: t.back }, true));
            }
            (Phase::TouchSlot, None) => {}
            (p, _) => phases.push((p, false)),
        }
    }
    let mut touched_from = world.state.pose.translation.vector;
    for (k, (phase, touch)) in phases.into_iter().enumerate() {
        let guard = if touch && style.varied { &fine } else { &settings };
        let run = |world: &mut World<Scene>, p: MotionPrimitive, want: &[MoveStatus]| {
            let o = guarded_move(world, &p, guard).map_err(skill)?;
            if want.contains(&o.status) {
                Ok(())
            } else {
                Err(FamilyError::Script { task: task.to_string(), phase: k, status: o.status })
            }
        };
        match phase {
            Phase::Hold(s) => {
                if let Some(w) = out.last_mut() {
                    w.dwell += s;
                }
                continue;
            }
            Phase::TouchSlot => continue,
            Phase::Until { dir, slope, extra, press } => {
                touched_from = world.state.pose.translation.vector;
                let p = MotionPrimitive::guarded(dir, 0.0, 0.12).with_slope(slope);
                let d = motion_direction(world, &p).map_err(skill)?;
                run(world, p, &[MoveStatus::SituationChanged])?;
                let extra = match (touch, style.varied) {
                    (false, true) => press * draws.factor(0.2),
                    _ => extra,
                };
                run(world, MotionPrimitive::transfer(d, extra), PRESSED)?;
            }
            Phase::By(shift, [lo, hi]) => {
                let shift = shift * draws.between(lo, hi);
                run(world, MotionPrimitive::transfer(shift, shift.norm()), PRESSED)?;
            }
            Phase::Back { toward, by } => {
                let shift = match by {
                    Some(d) => -toward * d,
                    None => touched_from - world.state.pose.translation.vector,
                };
                run(world, MotionPrimitive::transfer(shift, shift.norm()), PRESSED)?;
            }
            Phase::PushIn(shift) => {
                let shift = shift * draws.between(1.0, 1.2);
                run(world, MotionPrimitive::transfer(shift, shift.norm()), PRESSED)?;
                if style.varied {
                    let d = shift.normalize();
                    let mut on = 0.0;
                    while !goal_holds(world, goal) && on < PUSH_ON_M {
                        run(world, MotionPrimitive::transfer(d, 1e-3), PRESSED)?;
                        on += 1e-3;
                    }
                    run(world, MotionPrimitive::transfer(d, PRESS_ON_M), PRESSED)?;
                }
            }
        }
        let mut dwell = draws.main.random_range(0.15..0.4);
        let mut overshoot = draws.main.random_bool(0.6);
        if touch && style.varied {
            // The hand turns back at once: a pause at the touch would make it no accident.
            (dwell, overshoot) = (0.0, false);
        }
        let pause = if touch { 0.0 } else { draws.pause() };
        out.push(Waypoint { pose: world.state.pose, dwell: dwell + pause, overshoot, touch });
    }
    Ok(out)
}

/// A smooth signal: a few sinusoids per axis with random frequencies and phases.
struct Wave {
    parts: Vec<[(f64, f64, f64); 3]>,
}

impl Wave {
    /// `parts` sinusoids per axis of frequencies in `hz` and RMS `rms` per axis.
    fn new(rng: &mut ChaCha8Rng, rms: f64, parts: usize, hz: std::ops::Range<f64>) -> Self {
        // RMS of a sum of sinusoids of amplitude a: sqrt(parts a^2 / 2).
        let a = rms * (2.0 / parts as f64).sqrt();
        let parts = (0..parts)
            .map(|_| {
                [0, 1, 2]
                    .map(|_| (a, 2.0 * PI * rng.random_range(hz.clone()), rng.random_range(0.0..2.0 * PI)))
            })
            .collect();
        Wave { parts }
    }

    fn at(&self, t: f64) -> Vector3<f64> {
        let mut v = Vector3::zeros();
        for p in &self.parts {
            for (k, (a, w, phi)) in p.iter().enumerate() {
                v[k] += a * (w * t + phi).sin();
            }
        }
        v
    }
}

/// Minimum-jerk progress in [0, 1].
fn min_jerk(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
}

/// One stretch of the hand's motion: from `a` to `b` in `duration` s with a time `warp`.
#[derive(Clone, Copy)]
struct Stretch {
    a: Isometry3<f64>,
    b: Isometry3<f64>,
    duration: f64,
    warp: f64,
}

/// The drawn samples and where the touch and the pauses are.
struct Drawn {
    samples: Vec<DemoSample>,
    touch_window: Option<(f64, f64)>,
    pauses: Vec<(f64, f64)>,
}

fn between(a: &Isometry3<f64>, b: &Isometry3<f64>, f: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(a.translation.vector.lerp(&b.translation.vector, f)),
        a.rotation.slerp(&b.rotation, f),
    )
}

/// The hand's path through the waypoints, sampled at the style's rate.
fn draw(points: &[Waypoint], style: &DemoStyle, draws: &mut Draws, lever: f64) -> Drawn {
    let mut stretches: Vec<Stretch> = Vec::new();
    let mut pauses = Vec::new();
    let mut touch_window: Option<(f64, f64)> = None;
    let still = |p: Isometry3<f64>, duration: f64| Stretch { a: p, b: p, duration, warp: 0.0 };
    let elapsed = |s: &[Stretch]| s.iter().map(|x| x.duration).sum::<f64>();
    let mut at = points[0].pose;
    if points[0].dwell > 0.0 {
        stretches.push(still(at, points[0].dwell));
        pauses.push((0.0, points[0].dwell));
    }
    for w in &points[1..] {
        let leg_start = elapsed(&stretches);
        let shift = w.pose.translation.vector - at.translation.vector;
        let angle = at.rotation.angle_to(&w.pose.rotation);
        let length = shift.norm() + lever * angle;
        let speed = draws.main.random_range(0.015..0.030) * style.speed_factor;
        let warp = draws.main.random_range(-0.4..0.4);
        let duration = (length / speed).max(0.3 / style.speed_factor.max(1.0));
        let past = (w.overshoot && shift.norm() > 0.01).then(|| {
            Isometry3::from_parts(
                Translation3::from(
                    w.pose.translation.vector + shift.normalize() * draws.main.random_range(0.0005..0.0015),
                ),
                w.pose.rotation,
            )
        });
        let target = past.unwrap_or(w.pose);
        let interruption = if w.touch { None } else { draws.interruption() };
        match interruption {
            Some((u, stop)) => {
                let mid = between(&at, &target, u);
                stretches.push(Stretch { a: at, b: mid, duration: duration * u, warp });
                if stop > 0.0 {
                    let t0 = elapsed(&stretches);
                    stretches.push(still(mid, stop));
                    if stop >= 0.2 {
                        pauses.push((t0, t0 + stop));
                    }
                }
                stretches.push(Stretch { a: mid, b: target, duration: duration * (1.0 - u), warp });
            }
            None => stretches.push(Stretch { a: at, b: target, duration, warp }),
        }
        if past.is_some() {
            stretches.push(Stretch { a: target, b: w.pose, duration: 0.25, warp: 0.0 });
        }
        let t0 = elapsed(&stretches);
        stretches.push(still(w.pose, w.dwell));
        if w.dwell >= 0.2 {
            pauses.push((t0, t0 + w.dwell));
        }
        if w.touch {
            let end = elapsed(&stretches);
            touch_window = Some(touch_window.map_or((leg_start, end), |(a, _)| (a, end)));
        }
        at = w.pose;
    }
    let tremor = Wave::new(&mut draws.main, style.tremor, 4, 0.5..3.0);
    let wobble = Wave::new(&mut draws.main, style.wobble, 4, 0.5..3.0);
    let (drift, drift_angle) = match draws.variation.as_mut() {
        Some(r) => (
            Some(Wave::new(r, style.drift, 2, 0.02..0.2)),
            Some(Wave::new(r, style.drift_angle, 2, 0.02..0.2)),
        ),
        None => (None, None),
    };
    let total = elapsed(&stretches);
    let n = (total * style.rate_hz).floor() as usize;
    let mut samples = Vec::with_capacity(n + 1);
    let (mut k, mut t0) = (0, 0.0);
    for i in 0..=n {
        let t = i as f64 / style.rate_hz;
        while k + 1 < stretches.len() && t > t0 + stretches[k].duration {
            t0 += stretches[k].duration;
            k += 1;
        }
        let Stretch { a, b, duration, warp } = stretches[k];
        // A time warp keeps the progress monotone (|warp| < 1) but uneven.
        let s = if duration > 0.0 { ((t - t0) / duration).clamp(0.0, 1.0) } else { 1.0 };
        let s = s + warp * (2.0 * PI * s).sin() / (2.0 * PI);
        let f = min_jerk(s);
        let mut p = a.translation.vector.lerp(&b.translation.vector, f) + tremor.at(t);
        let mut turn = wobble.at(t + 17.0);
        if let (Some(d), Some(da)) = (&drift, &drift_angle) {
            p += d.at(t);
            turn += da.at(t + 31.0);
        }
        let q = UnitQuaternion::from_scaled_axis(turn) * a.rotation.slerp(&b.rotation, f);
        samples.push(DemoSample { t, pose: Isometry3::from_parts(Translation3::from(p), q), line: i + 2 });
    }
    Drawn { samples, touch_window, pauses }
}
