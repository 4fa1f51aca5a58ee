//! Closed-loop success with the situation observer off and on, on the
//! sweep's own trial seeds (so that the figures pair with `dlonet sweep
//! --strategies net`): `cargo run --release --example closed_loop_rate --
//! SCENE NET LEVEL TRIALS`. Prints one line per observer setting: trials,
//! successes, rate, Wilson 95 % interval, failures by cause, wall time.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

use rayon::prelude::*;

use dlonet::exec::{wilson_interval, SceneSource};
use dlonet::navigate::{run_trial, Navigator, RunOptions};
use dlonet::sweep::{net_seeds, trial_seeds, DEFAULT_SWEEP_SEED};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() != 5 {
        return Err("usage: closed_loop_rate SCENE NET LEVEL TRIALS".into());
    }
    let source = SceneSource::load(&PathBuf::from(&args[1]))?;
    let net = dlonet::net::load(&PathBuf::from(&args[2]), Some(source.nominal()))?;
    let level: f64 = args[3].parse()?;
    let trials: usize = args[4].parse()?;
    let seeds = trial_seeds(DEFAULT_SWEEP_SEED, 1, trials, &net_seeds(&net)).remove(0);
    let nav = Navigator::new(&net, None);
    for observer in [false, true] {
        let clock = Instant::now();
        let opts = RunOptions { observer, ..RunOptions::default() };
        let results: Vec<_> = seeds
            .par_iter()
            .map(|&s| run_trial(&source, &nav, level, s, &opts, None))
            .collect::<Result<_, _>>()?;
        let ok = results.iter().filter(|r| r.success).count();
        let mut causes: BTreeMap<String, usize> = BTreeMap::new();
        for r in &results {
            if let Some(f) = &r.failure {
                *causes.entry(f.clone()).or_default() += 1;
            }
        }
        let (lo, hi) = wilson_interval(ok, trials, 1.96);
        let motion = results.iter().map(|r| r.motion_length_m).sum::<f64>() / trials.max(1) as f64;
        println!(
            "observer {}: {ok}/{trials} = {:.2} [{lo:.2}, {hi:.2}], mean motion {motion:.3} m, failures {causes:?}, wall {:.1} s",
            if observer { "situation" } else { "off" },
            ok as f64 / trials.max(1) as f64,
            clock.elapsed().as_secs_f64()
        );
    }
    Ok(())
}
