//! Closed-loop success with the situation observer off and on, on the
//! sweep's own trial seeds (so that the figures pair with `dlonet sweep
//! --strategies net`): `cargo run --release --example closed_loop_rate --
//! SCENE NET LEVEL TRIALS [--expand] [--observer off|on|both]`.
//! Prints one line per observer setting: trials, successes, rate, Wilson
//! 95 % interval, localisation accuracy (link steps after which the
//! belief's most likely node is the true one), failures by cause, wall
//! time. `--expand` lets the last recovery expand the net online first.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

use rayon::prelude::*;

use dlonet::exec::{wilson_interval, SceneSource};
use dlonet::navigate::run::localisation;
use dlonet::navigate::{run_trial, Navigator, RunOptions};
use dlonet::sweep::{net_seeds, trial_seeds, Localisation, DEFAULT_SWEEP_SEED};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let usage = "usage: closed_loop_rate SCENE NET LEVEL TRIALS [--expand] [--observer off|on|both]";
    if args.len() < 5 {
        return Err(usage.into());
    }
    let mut expand = false;
    let mut observers = vec![false, true];
    let mut rest = args[5..].iter();
    while let Some(a) = rest.next() {
        match (a.as_str(), rest.as_slice().first().map(String::as_str)) {
            ("--expand", _) => expand = true,
            ("--observer", Some(v)) => {
                observers = match v {
                    "off" => vec![false],
                    "on" => vec![true],
                    "both" => vec![false, true],
                    _ => return Err(usage.into()),
                };
                rest.next();
            }
            _ => return Err(usage.into()),
        }
    }
    let source = SceneSource::load(&PathBuf::from(&args[1]))?;
    let net = dlonet::net::load(&PathBuf::from(&args[2]), Some(source.nominal()))?;
    let level: f64 = args[3].parse()?;
    let trials: usize = args[4].parse()?;
    let seeds = trial_seeds(DEFAULT_SWEEP_SEED, 1, trials, &net_seeds(&net)).remove(0);
    let nav = Navigator::new(&net, None);
    for observer in observers {
        let clock = Instant::now();
        let opts = RunOptions { observer, expand, ..RunOptions::default() };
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
        let loc = results.iter().map(localisation).fold(Localisation::default(), |a, b| a + b);
        let (located, steps) = (loc.located, loc.links);
        let motion = results.iter().map(|r| r.motion_length_m).sum::<f64>() / trials.max(1) as f64;
        println!(
            "observer {}: {ok}/{trials} = {:.2} [{lo:.2}, {hi:.2}], localised {located}/{steps}, mean motion {motion:.3} m, failures {causes:?}, wall {:.1} s",
            if observer { "situation" } else { "off" },
            ok as f64 / trials.max(1) as f64,
            clock.elapsed().as_secs_f64()
        );
    }
    Ok(())
}
