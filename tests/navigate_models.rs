//! The closed loop's models against hand-derived references (issue 13):
//! the Bayes update of a belief on a hand-made 3-node net against
//! posteriors computed here from one-dimensional normal densities (not the
//! library's Cholesky path), value iteration on a hand-made MDP against
//! values derived by hand, and the QMDP choice on hand-made beliefs.

use dlonet::navigate::{Belief, NetIndex, Observation, Policy, SensorModel};
use dlonet::net::{BuildParams, Link, Net, NetHeader, Node, Outcome, Region, Risks};
use dlonet::pbd::{Command, ProgramStep};

fn node(situation: &str, goal: bool, via: Option<usize>) -> Node {
    Node {
        situation: situation.into(),
        region: Region::Open,
        pressed: false,
        goal,
        turn_deg: [0; 3],
        depth: 0,
        via,
        particles: Vec::new(),
    }
}

fn outcome(target: usize, count: usize, fz: f64, d: f64) -> Outcome {
    Outcome {
        target,
        count,
        wrench_mean: [0.0, 0.0, fz, 0.0, 0.0, 0.0],
        wrench_covariance: vec![0.0; 36],
        distance_mean: d,
        distance_sd: 0.0,
        gripper: None,
    }
}

/// A move along `dir` (words) from `source` applied to `trials` particles.
fn link(source: usize, dir: &str, trials: usize, outcomes: Vec<Outcome>) -> Link {
    let mut step = ProgramStep::still(Command::Move, String::new(), None);
    step.direction = [0.0, 0.0, -1.0];
    step.direction_words = dir.into();
    step.max_distance_m = 0.05;
    Link {
        source,
        step,
        press: None,
        aim: None,
        intended: None,
        class: None,
        trials,
        outcomes,
        risks: Risks::default(),
        successes: 0,
        success_interval: [0.0, 1.0],
        recognition: None,
    }
}

fn net(nodes: Vec<Node>, links: Vec<Link>) -> Net {
    Net {
        header: NetHeader {
            format: dlonet::net::NET_FORMAT.into(),
            scene: "hand".into(),
            task: "T".into(),
            scene_hash: String::new(),
            cable_hash: String::new(),
            build: BuildParams { samples: 10, level: 1.0, seed: 0, max_nodes: 1, max_depth: 1 },
        },
        start: 0,
        nodes,
        links,
    }
}

/// Γ(x) for x a positive integer or half-integer: (x - 1)!, or
/// (2m)! sqrt(pi) / (4^m m!) for x = m + 1/2.
fn gamma(x: f64) -> f64 {
    let fact = |n: u32| (1..=n).map(f64::from).product::<f64>();
    if x.fract() == 0.0 {
        fact(x as u32 - 1)
    } else {
        assert_eq!(x.fract(), 0.5);
        let m = (x - 0.5) as u32;
        fact(2 * m) * std::f64::consts::PI.sqrt() / (4f64.powi(m as i32) * fact(m))
    }
}

/// The density of a Student's t of `nu` degrees of freedom in
/// `r.len()` dimensions with diagonal covariance `var` (its scale
/// `var (nu - 2) / nu`) at residual `r`.
fn student_pdf(r: &[f64], var: &[f64], nu: f64) -> f64 {
    let d = r.len() as f64;
    let scale: Vec<f64> = var.iter().map(|v| v * (nu - 2.0) / nu).collect();
    let q: f64 = r.iter().zip(&scale).map(|(r, s)| r * r / s).sum();
    let det: f64 = scale.iter().product();
    gamma((nu + d) / 2.0) / (gamma(nu / 2.0) * (nu * std::f64::consts::PI).powf(d / 2.0) * det.sqrt())
        * (1.0 + q / nu).powf(-(nu + d) / 2.0)
}

/// An outcome of `n` particles read as the belief reads it: the wrench's
/// six axes (variances `wrench_var`) and the distance (variance `d_var`)
/// each a Student's t of `n - 1 + 7` degrees of freedom (the covariance's
/// particles' worth, `belief::PRIOR_DOF` = 7 of them the prior's).
fn outcome_pdf(n: f64, r: [f64; 6], wrench_var: [f64; 6], d: f64, d_var: f64) -> f64 {
    let nu = n - 1.0 + 7.0;
    student_pdf(&r, &wrench_var, nu) * student_pdf(&[d], &[d_var], nu)
}

/// Start node 0, link 0 from it: 6 of 10 particles to node 1 (1 N up,
/// 10 mm), 2 to node 2 (2 N, 20 mm), 2 lost.
fn three_nodes() -> Net {
    net(
        vec![node("A", false, None), node("B", false, Some(0)), node("C", true, Some(0))],
        vec![link(0, "negative Z", 10, vec![outcome(1, 6, 1.0, 0.010), outcome(2, 2, 2.0, 0.020)])],
    )
}

/// The posterior by hand: priors (6+1)/13, (2+1)/13, lost (2+1)/13; zero
/// outcome covariances, so each wrench variance is the floor (2 sd)^2;
/// distance sd 1 mm; Student's t of 12 and 8 degrees of freedom; outside
/// uniform over ±5 N, ±0.25 N m, [0, 50 mm].
fn hand_posterior(fz: f64, d: f64, report: Option<&str>) -> [f64; 4] {
    let (fv, tv) = (0.1f64.powi(2), 0.004f64.powi(2));
    let sig = |n: f64, mean_fz: f64, mean_d: f64| {
        outcome_pdf(n, [0.0, 0.0, fz - mean_fz, 0.0, 0.0, 0.0], [fv, fv, fv, tv, tv, tv], d - mean_d, 1e-6)
    };
    let outside_density = (1.0 / 10.0_f64).powi(3) * (1.0 / 0.5_f64).powi(3) / 0.05;
    // Observer: 3 situations, 0.9 right, 0.05 each wrong, 1/3 outside.
    let obs = |s: &str| match report {
        None => 1.0,
        Some(r) if r == s => 0.9,
        Some(_) => 0.05,
    };
    let w1 = 7.0 / 13.0 * sig(6.0, 1.0, 0.010) * obs("B");
    let w2 = 3.0 / 13.0 * sig(2.0, 2.0, 0.020) * obs("C");
    let wo = 3.0 / 13.0 * outside_density * if report.is_some() { 1.0 / 3.0 } else { 1.0 };
    let z = w1 + w2 + wo;
    [0.0, w1 / z, w2 / z, wo / z]
}

fn check(b: &Belief, want: [f64; 4]) {
    let got = [b.nodes[0], b.nodes[1], b.nodes[2], b.outside];
    for (g, w) in got.iter().zip(want) {
        assert!((g - w).abs() < 1e-9 * w.max(1e-300) + 1e-12, "got {got:?}, want {want:?}");
    }
}

#[test]
fn bayes_update_matches_hand_computed_posteriors() {
    let net = three_nodes();
    let index = NetIndex::new(&net);
    let sensors = SensorModel::default();
    let start = Belief::at(3, 0);
    for (fz, d) in [(1.1, 0.012), (1.6, 0.015), (1.9, 0.020), (0.0, 0.049)] {
        let obs = Observation {
            wrench: [0.0, 0.0, fz, 0.0, 0.0, 0.0],
            distance: d,
            situation: None,
            gripper: None,
        };
        let b = start.update(&net, &index, 0, &obs, &sensors);
        check(&b, hand_posterior(fz, d, None));
        assert!((b.nodes.iter().sum::<f64>() + b.outside - 1.0).abs() < 1e-12);
    }
    // The observer's report weighs in: a wrench between the outcomes, the
    // observer says C.
    let obs = Observation {
        wrench: [0.0, 0.0, 1.5, 0.0, 0.0, 0.0],
        distance: 0.015,
        situation: Some("C".into()),
        gripper: None,
    };
    let b = start.update(&net, &index, 0, &obs, &sensors);
    check(&b, hand_posterior(1.5, 0.015, Some("C")));
    // Far from both outcomes: outside the net.
    let obs = Observation {
        wrench: [3.0, 0.0, 1.0, 0.0, 0.0, 0.0],
        distance: 0.01,
        situation: None,
        gripper: None,
    };
    assert!(start.update(&net, &index, 0, &obs, &sensors).outside > 0.99);
}

#[test]
fn mass_on_a_node_without_the_motion_goes_outside() {
    let net = three_nodes();
    let index = NetIndex::new(&net);
    let b = Belief { nodes: vec![0.5, 0.5, 0.0], outside: 0.0 };
    let obs = Observation {
        wrench: [0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
        distance: 0.01,
        situation: None,
        gripper: None,
    };
    let post = b.update(&net, &index, 0, &obs, &SensorModel::default());
    // Prior: B 0.5 * 7/13, C 0.5 * 3/13, outside 0.5 + 0.5 * 3/13.
    let h = hand_posterior(1.0, 0.01, None);
    let (w1, wo) = (h[1] / (7.0 / 13.0), h[3] / (3.0 / 13.0));
    let (p1, po) = (0.5 * 7.0 / 13.0 * w1, (0.5 + 0.5 * 3.0 / 13.0) * wo);
    let w2 = h[2] / (3.0 / 13.0) * 0.5 * 3.0 / 13.0;
    let z = p1 + po + w2;
    assert!((post.nodes[1] - p1 / z).abs() < 1e-9 && (post.outside - po / z).abs() < 1e-9, "{post:?}");
}

/// Start 0, middle 1, goal 2, dead end 3:
/// a: 0 -> 1 (8/10), 3 (2/10), 10 mm; b: 0 -> 2 (5/10, 5 lost), 40 mm;
/// c: 1 -> 2 (9/10), 10 mm; d: 0 -> 1 (10/10) another way in to 1.
fn small_mdp() -> Net {
    net(
        vec![
            node("S", false, None),
            node("M", false, Some(0)),
            node("G", true, Some(2)),
            node("D", false, Some(0)),
        ],
        vec![
            link(0, "a", 10, vec![outcome(1, 8, 0.0, 0.010), outcome(3, 2, 0.0, 0.010)]),
            link(0, "b", 10, vec![outcome(2, 5, 0.0, 0.040)]),
            link(1, "c", 10, vec![outcome(2, 9, 0.0, 0.010)]),
            link(0, "d", 10, vec![outcome(1, 10, 0.0, 0.010)]),
        ],
    )
}

#[test]
fn value_iteration_matches_hand_derived_values() {
    let net = small_mdp();
    // H = 1: only b reaches the goal in one step from S.
    let p = Policy::new(&net, 1);
    assert!((p.value[0] - 0.5).abs() < 1e-12 && p.best[0] == Some(1), "{p:?}");
    assert!((p.value[1] - 0.9).abs() < 1e-12 && p.value[2] == 1.0 && p.value[3] == 0.0);
    // H = 2: a then c, 0.8 * 0.9 = 0.72 beats b's 0.5 and d's off-way
    // 0.5 (OFF_WAY) * 1.0 * 0.9 = 0.45.
    let p = Policy::new(&net, 2);
    assert!((p.value[0] - 0.72).abs() < 1e-12 && p.best[0] == Some(0), "{p:?}");
    assert!((p.q[3] - dlonet::navigate::policy::OFF_WAY * 0.9).abs() < 1e-12);
    assert!((p.q[1] - 0.5).abs() < 1e-12);
    // Expected motion of a: 10 mm + 0.8 * (c's 0.9 * 10 mm).
    assert!((p.link_motion[0] - (0.010 + 0.8 * 0.009)).abs() < 1e-12);
    // Without a, the best from S is b.
    let p = Policy::without(&net, 2, &[true, false, false, false]);
    assert!((p.value[0] - 0.5).abs() < 1e-12 && p.best[0] == Some(1));
}

/// Start S (node 0) and goal G (node 1), links a and b from S with these
/// outcomes, each of 10 particles.
fn start_and_goal(a: Vec<Outcome>, b: Vec<Outcome>) -> Net {
    net(
        vec![node("S", false, None), node("G", true, Some(0))],
        vec![link(0, "a", 10, a), link(0, "b", 10, b)],
    )
}

#[test]
fn a_stay_at_the_source_goes_on_with_another_link_not_a_retry() {
    // a: S stays (5/10) or reaches G (5/10), 10 mm; b: G 3/10 (7 lost),
    // 20 mm. In a fixed world a stay repeats, so after it the robot can only
    // go on with b: Q(a) = 0.5 + 0.5 * 0.3 = 0.65 at any horizon from 2
    // (independent retries would give 1 - 0.5^H).
    let net = start_and_goal(
        vec![outcome(0, 5, 0.0, 0.010), outcome(1, 5, 0.0, 0.010)],
        vec![outcome(1, 3, 0.0, 0.020)],
    );
    let p = Policy::new(&net, 1);
    assert!((p.q[0] - 0.5).abs() < 1e-12, "{p:?}");
    for h in [2, 10] {
        let p = Policy::new(&net, h);
        assert!((p.value[0] - 0.65).abs() < 1e-12 && p.best[0] == Some(0), "H = {h}: {p:?}");
        // Motion: 10 mm, and after a stay b's 0.3 * 20 mm.
        assert!((p.link_motion[0] - (0.010 + 0.5 * 0.3 * 0.020)).abs() < 1e-12, "{p:?}");
    }
    // Without b a stay ends the attempt.
    let p = Policy::without(&net, 10, &[false, true]);
    assert!((p.value[0] - 0.5).abs() < 1e-12, "{p:?}");
}

#[test]
fn two_links_that_stay_are_no_retries_of_each_other() {
    // a and b each stay 5 of 10 and reach G 5 of 10. In a fixed world: a;
    // if it stayed, b; if that stayed too, both are spent. 0.5 + 0.5 * 0.5
    // = 0.75 at every horizon from 2 (helper-21's case; counting b's own
    // stay as a way back to a gave 1 - 0.5^H).
    let net = start_and_goal(
        vec![outcome(0, 5, 0.0, 0.010), outcome(1, 5, 0.0, 0.010)],
        vec![outcome(0, 5, 0.0, 0.020), outcome(1, 5, 0.0, 0.020)],
    );
    for h in [2, 10] {
        let p = Policy::new(&net, h);
        assert!((p.value[0] - 0.75).abs() < 1e-12 && p.best[0] == Some(0), "H = {h}: {p:?}");
        // a's 10 mm, and after its stay b's 20 mm.
        assert!((p.link_motion[0] - (0.010 + 0.5 * 0.020)).abs() < 1e-12, "{p:?}");
    }
}

#[test]
fn ties_go_to_the_shorter_motion() {
    let net = net(
        vec![node("S", false, None), node("G", true, Some(0))],
        vec![
            link(0, "long", 10, vec![outcome(1, 10, 0.0, 0.030)]),
            link(0, "short", 10, vec![outcome(1, 10, 0.0, 0.020)]),
        ],
    );
    let p = Policy::new(&net, 3);
    assert_eq!(p.best[0], Some(1));
    assert_eq!(p.choose(&Belief::at(2, 0)), Some((1, 1.0)));
}

#[test]
fn qmdp_chooses_by_belief_times_q_of_the_links_own_source() {
    let net = small_mdp();
    let p = Policy::new(&net, 2);
    // Q: a 0.72 from S, c 0.9 from M.
    let b = Belief { nodes: vec![0.3, 0.7, 0.0, 0.0], outside: 0.0 };
    let (l, s) = p.choose(&b).expect("a link");
    assert_eq!(l, 2);
    assert!((s - 0.7 * 0.9).abs() < 1e-12);
    let b = Belief { nodes: vec![0.9, 0.1, 0.0, 0.0], outside: 0.0 };
    let (l, s) = p.choose(&b).expect("a link");
    assert_eq!(l, 0);
    assert!((s - 0.9 * 0.72).abs() < 1e-12);
    // All mass where no link has value: nothing to choose.
    let b = Belief { nodes: vec![0.0, 0.0, 0.0, 1.0], outside: 0.0 };
    assert_eq!(p.choose(&b), None);
}

/// The spread of a link's outcomes shrinks each outcome's covariance
/// toward the pooled one (issue 13, `belief::Spread`): by hand in the one
/// axis that varies. Outcome 1: 6 particles, fz variance 0.04; outcome 2:
/// 2 particles, none. Pooled over 5 + 1 degrees of freedom: 0.2 / 6. The
/// predictive variance ((n - 1) S + 7 P) / (n - 1 + 7) (1 + 1/n), plus the
/// sensor's 0.05^2.
#[test]
fn few_particles_borrow_the_pooled_spread() {
    let mut net = three_nodes();
    net.links[0].outcomes[0].wrench_covariance[14] = 0.04;
    let index = NetIndex::new(&net);
    let sensors = SensorModel::default();
    let pooled = 0.2 / 6.0;
    let var = |n: f64, s: f64| ((n - 1.0) * s + 7.0 * pooled) / (n - 1.0 + 7.0) * (1.0 + 1.0 / n) + 0.0025;
    let (v1, v2) = (var(6.0, 0.04), var(2.0, 0.0));
    let (fv, tv) = (0.1f64.powi(2), 0.004f64.powi(2));
    for (fz, d) in [(1.3, 0.012), (1.6, 0.016), (2.4, 0.020)] {
        let sig = |n: f64, mean_fz: f64, v: f64, mean_d: f64| {
            outcome_pdf(n, [0.0, 0.0, fz - mean_fz, 0.0, 0.0, 0.0], [fv, fv, v, tv, tv, tv], d - mean_d, 1e-6)
        };
        let w1 = 7.0 / 13.0 * sig(6.0, 1.0, v1, 0.010);
        let w2 = 3.0 / 13.0 * sig(2.0, 2.0, v2, 0.020);
        let wo = 3.0 / 13.0 * (1.0 / 10.0_f64).powi(3) * (1.0 / 0.5_f64).powi(3) / 0.05;
        let z = w1 + w2 + wo;
        let obs = Observation {
            wrench: [0.0, 0.0, fz, 0.0, 0.0, 0.0],
            distance: d,
            situation: None,
            gripper: None,
        };
        let b = Belief::at(3, 0).update(&net, &index, 0, &obs, &sensors);
        check(&b, [0.0, w1 / z, w2 / z, wo / z]);
        // A detour moving as link 0 does, from where the robot is, predicts
        // the same, with the whole net's pooled spread (here the same).
        let after = Belief::after_detour(&net, &index, &net.links[0], &obs, &sensors);
        check(&after, [0.0, w1 / z, w2 / z, wo / z]);
    }
}

/// Links from one node that move alike up to their press are one
/// approach; another aim, another source or another direction is not.
#[test]
fn press_variants_share_an_approach() {
    let mut pressed = link(0, "negative Z", 10, vec![]);
    pressed.press = Some(ProgramStep::still(Command::Move, String::new(), None));
    let mut aimed = link(0, "negative Z", 10, vec![]);
    aimed.aim = Some("F1".into());
    let mut sideways = link(0, "positive X", 10, vec![]);
    sideways.step.direction = [1.0, 0.0, 0.0];
    let links =
        vec![link(0, "negative Z", 10, vec![]), pressed, aimed, sideways, link(1, "negative Z", 10, vec![])];
    let net = net(vec![node("A", false, None), node("B", false, Some(0))], links);
    let index = NetIndex::new(&net);
    assert_eq!(index.same_approach(0), &[0, 1]);
    assert_eq!(index.same_approach(1), &[0, 1]);
    for l in 2..5 {
        assert_eq!(index.same_approach(l), &[l]);
    }
}

/// The gripper's stance gate (`navigate::stance`): outcome C's particles
/// stood 0.1 m from where B's did. With the robot's gripper where B's
/// stood, C's posterior mass (the hand computation's) goes outside, and B
/// keeps its own; with the gripper where C's stood, the reverse; with no
/// gripper reading, the hand posterior is unchanged.
#[test]
fn a_hypothesis_whose_particles_stood_elsewhere_goes_outside() {
    use dlonet::net::Stand;
    let mut net = three_nodes();
    let v = 0.004f64.powi(2);
    let cov = [v, 0.0, 0.0, 0.0, v, 0.0, 0.0, 0.0, v];
    net.links[0].outcomes[0].gripper = Some(Stand { mean: [0.0, 0.0, 0.1], covariance: cov });
    net.links[0].outcomes[1].gripper = Some(Stand { mean: [0.0, 0.0, 0.0], covariance: cov });
    let index = NetIndex::new(&net);
    let sensors = SensorModel::default();
    let (fz, d) = (1.6, 0.015);
    let read = |gripper| Observation {
        wrench: [0.0, 0.0, fz, 0.0, 0.0, 0.0],
        distance: d,
        situation: None,
        gripper,
    };
    let [a, b, c, out] = hand_posterior(fz, d, None);
    let start = Belief::at(3, 0);
    check(&start.update(&net, &index, 0, &read(None), &sensors), [a, b, c, out]);
    check(&start.update(&net, &index, 0, &read(Some([0.001, -0.002, 0.1])), &sensors), [a, b, 0.0, out + c]);
    check(&start.update(&net, &index, 0, &read(Some([0.0, 0.003, 0.001])), &sensors), [a, 0.0, c, out + b]);
}
