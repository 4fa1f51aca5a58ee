//! The trials of exploration and of the spiral baseline as a sweep runs
//! them, the closed loop's hook, and the fit's error against the world's
//! sampled pose (reports only: the robot never sees it).

use nalgebra::Vector3;
use serde::Serialize;

use super::{explore, guard_for, spiral_search, Exploration, ExploreFailure, Explorer, FitError};
use crate::exec::{Perturbation, PerturbedWorld, SceneSource, ROBOT_SPEED};
use crate::explore::ExploreError;
use crate::skills::GuardSettings;
use crate::sweep::{FitErrorRecord, TrialError, TrialResult};

/// The fitted pose's error against the world's perturbation (for reports
/// only: the robot never sees it). `start_offset` is the end's true offset
/// from the gripper at the start minus the nominal one, m.
pub fn fit_error(
    ex: &Explorer,
    e: &Exploration,
    truth: &Perturbation,
    start_offset: Vector3<f64>,
) -> Option<FitError> {
    let fit = e.fit.as_ref()?;
    let plane = ex.face.plane;
    let t = ex.true_pose(truth);
    let yaw = t.yaw;
    let (dx, dy) = (fit.pose.x - t.x, fit.pose.y - t.y);
    let shift = e.end_shift.unwrap_or_default();
    let dev = [start_offset.dot(&plane.e1) - shift[0], start_offset.dot(&plane.e2) - shift[1]];
    Some(FitError {
        translation_mm: (dx * dx + dy * dy).sqrt() * 1e3,
        yaw_deg: (fit.pose.yaw - yaw).to_degrees().abs(),
        end_relative_mm: ((dx + dev[0]).powi(2) + (dy + dev[1]).powi(2)).sqrt() * 1e3,
    })
}

fn record(
    ex: &Explorer,
    e: &Exploration,
    pw: &PerturbedWorld,
    start_offset: Vector3<f64>,
) -> Option<FitErrorRecord> {
    fit_error(ex, e, &pw.perturbation, start_offset).map(|f| FitErrorRecord {
        translation_mm: f.translation_mm,
        yaw_deg: f.yaw_deg,
        end_relative_mm: f.end_relative_mm,
    })
}

/// The end's true offset from the gripper minus the nominal (reports only).
fn true_deviation(ex: &Explorer, pw: &PerturbedWorld) -> Vector3<f64> {
    let (p, _) = pw.end_point(ex.task.grip.end);
    p.coords - pw.gripper_pose().translation.vector - ex.end_offset
}

fn trial(
    source: &SceneSource,
    task: &str,
    level: f64,
    seed: u64,
    run: fn(&Explorer, &mut PerturbedWorld, &GuardSettings, f64) -> Exploration,
) -> Result<TrialResult, TrialError> {
    let clock = std::time::Instant::now();
    let ex = Explorer::cached(source, task)?;
    let guard = guard_for(source, &ex.task);
    let mut pw = source.perturbed_world(ex.task.grip, &ex.task.start, level, seed)?;
    let r = pw.settle()?;
    let deviation = true_deviation(&ex, &pw);
    let e = if r.status == crate::sim::StepStatus::Converged {
        run(&ex, &mut pw, &guard, level)
    } else {
        Exploration::empty(Some(ExploreFailure::SimulationFailed))
    };
    let success = pw.goal_holds(&ex.task.name).unwrap_or(false);
    let failure = match (success, e.failure) {
        (true, _) => None,
        (false, Some(f)) => Some(f.name()),
        (false, None) => Some("goal_not_reached".to_string()),
    };
    Ok(TrialResult {
        success,
        failure,
        motion_m: e.motion_m,
        robot_time_s: e.motion_m / ROBOT_SPEED + e.dwell_s,
        wall_s: clock.elapsed().as_secs_f64(),
        fit: record(&ex, &e, &pw, deviation),
        explored: None,
        localisation: crate::sweep::Localisation::default(),
    })
}

/// What a trial without the net runs from the task's start.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Search {
    /// Exploration ([`explore`]).
    Explore,
    /// The spiral baseline ([`spiral_search`]; the sweep's `spiral`).
    Spiral,
}

/// One trial of `search` for task `task` in the world of (`level`, `seed`).
pub fn search_trial(
    source: &SceneSource,
    task: &str,
    level: f64,
    seed: u64,
    search: Search,
) -> Result<TrialResult, TrialError> {
    let run = match search {
        Search::Explore => explore,
        Search::Spiral => spiral_search,
    };
    trial(source, task, level, seed, run)
}

/// The closed loop's hook: exploration from where the robot is, with the
/// fit's error for the report; None where exploration does not apply (the
/// goal is no hole, or its face does not face up: the loop goes on as
/// without the hook).
pub fn from_loop(
    source: &SceneSource,
    task: &str,
    pw: &mut PerturbedWorld,
    guard: &GuardSettings,
) -> Result<Option<(Exploration, Option<FitErrorRecord>)>, ExploreError> {
    let ex = Explorer::cached(source, task)?;
    if matches!(ex.failure, Some(ExploreFailure::NoHoleGoal | ExploreFailure::FaceNotUpward)) {
        return Ok(None);
    }
    let deviation = true_deviation(&ex, pw);
    let e = explore(&ex, pw, guard, pw.perturbation.level);
    let f = record(&ex, &e, pw, deviation);
    Ok(Some((e, f)))
}
