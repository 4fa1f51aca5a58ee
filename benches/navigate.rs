//! One localisation + policy step of the closed loop (issue 13) on a
//! synthetic net of 10 000 nodes and 30 000 links: the belief's update
//! after a link (predict, correct by the wrench and distance likelihoods,
//! normalise), its top nodes and entropy, and the QMDP choice of the next
//! link. Value iteration depends on the net alone and is computed once
//! per net ([`Policy::new`], benched separately); target for the step:
//! <= 100 us.

use criterion::{criterion_group, criterion_main, Criterion};
use dlonet::navigate::{Belief, NetIndex, Observation, Policy, SensorModel};
use dlonet::net::{BuildParams, Link, Net, NetHeader, Node, Outcome, Region, Risks, Stand};
use dlonet::pbd::{Command, ProgramStep};
use std::hint::black_box;

const NODES: usize = 10_000;

/// A layered net: node i has three links (directions 0, 1, 2), each to two
/// or three of the next nodes with different wrench signatures; the last
/// 100 nodes are goals.
fn synthetic() -> Net {
    let nodes = (0..NODES)
        .map(|i| Node {
            situation: format!("V_S/F{}", i % 97),
            region: Region::Open,
            pressed: false,
            goal: i >= NODES - 100,
            turn_deg: [0; 3],
            depth: 0,
            via: (i > 0).then(|| 3 * (i - 1)),
            particles: Vec::new(),
        })
        .collect();
    let mut links = Vec::new();
    for i in 0..NODES - 100 {
        for d in 0..3 {
            let mut step = ProgramStep::still(Command::Move, String::new(), None);
            step.direction = [0.0, 0.0, -1.0];
            step.direction_words = format!("direction {d}");
            step.max_distance_m = 0.05;
            let k = 2 + (i + d) % 2;
            let outcomes = (0..k)
                .map(|j| {
                    let mut cov = vec![0.0; 36];
                    for a in 0..6 {
                        cov[7 * a] = if a < 3 { 0.01 } else { 1e-5 };
                    }
                    Outcome {
                        target: (i + 1 + d + j * 3).min(NODES - 1),
                        count: 10 - 3 * j,
                        wrench_mean: [0.1 * j as f64, 0.0, 1.0 + 0.5 * j as f64, 0.0, 0.01, 0.0],
                        wrench_covariance: cov,
                        distance_mean: 0.01 + 0.005 * j as f64,
                        distance_sd: 0.002,
                        // Each outcome stood somewhere (1 cm apart), 3 mm sd.
                        gripper: Some(Stand {
                            mean: [0.01 * j as f64, 0.0, 0.1],
                            covariance: [9e-6, 0.0, 0.0, 0.0, 9e-6, 0.0, 0.0, 0.0, 9e-6],
                        }),
                    }
                })
                .collect();
            links.push(Link {
                source: i,
                step,
                press: None,
                aim: None,
                intended: None,
                class: None,
                trials: 32,
                outcomes,
                risks: Risks::default(),
                successes: 0,
                success_interval: [0.0, 1.0],
                recognition: None,
            });
        }
    }
    Net {
        header: NetHeader {
            format: dlonet::net::NET_FORMAT.into(),
            scene: "synthetic".into(),
            task: "T".into(),
            scene_hash: String::new(),
            cable_hash: String::new(),
            build: BuildParams { samples: 32, level: 1.0, seed: 0, max_nodes: NODES, max_depth: 20 },
        },
        start: 0,
        nodes,
        links,
    }
}

fn bench(c: &mut Criterion) {
    let net = synthetic();
    let index = NetIndex::new(&net);
    let policy = Policy::new(&net, 20);
    let sensors = SensorModel::default();
    // A belief split over a few nodes, as after an ambiguous observation,
    // within the horizon's reach of the goal.
    let at = NODES - 115;
    let mut belief = Belief::at(NODES, at);
    belief.nodes[at] = 0.6;
    belief.nodes[at + 1] = 0.3;
    belief.nodes[at + 2] = 0.1;
    let obs = Observation {
        wrench: [0.05, 0.0, 1.2, 0.0, 0.01, 0.0],
        distance: 0.012,
        situation: None,
        gripper: Some([0.002, 0.001, 0.1]),
    };
    let (link, _) = policy.choose(&belief).expect("a link");
    c.bench_function("navigate step (update + top + entropy + QMDP), 10k nodes", |b| {
        b.iter(|| {
            let post = black_box(&belief).update(&net, &index, black_box(link), &obs, &sensors);
            let top = post.top(3);
            let h = post.entropy();
            let next = policy.choose(&post);
            black_box((top, h, next))
        })
    });
    let mut g = c.benchmark_group("navigate precompute");
    g.sample_size(10);
    g.bench_function("value iteration H = 20, 10k nodes", |b| b.iter(|| Policy::new(black_box(&net), 20)));
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
