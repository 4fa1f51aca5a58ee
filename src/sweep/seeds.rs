//! Trial seeds: one per (level index, trial index), derived from the sweep
//! seed alone and the same for every strategy, so that strategies are
//! compared in the same worlds (paired trials).
//!
//! [`trial_seed`] is a chain of SplitMix64 finalisers over the sweep seed
//! (with a constant of its own, so that a sweep seed and a build seed of
//! the same value do not start alike), the level index and the trial
//! index. The seed of a (level, trial) does not depend on the number of
//! levels or trials, so a sweep with more trials extends a smaller one.
//!
//! Disjointness from a net's build ([`trial_seeds`]): a net's particle
//! seeds are `net::build::particle_seed(build_seed, k)` for k < samples,
//! also recorded in its nodes' particles. No construction can keep clear
//! of every build seed at once (for any k, `particle_seed(·, k)` reaches
//! every 64-bit value), so the check is explicit: with a net in the sweep,
//! every trial seed is tested against all of that net's particle seeds,
//! and against the trial seeds before it, and a seed found there is
//! replaced by the next of a fixed sequence ([`redraw`]) until it is
//! clear. The table is computed whole, in (level, trial) order, before any
//! shard picks its trials, so every shard and the unsharded run use the
//! same seeds. A replacement needs a 64-bit collision (about 1 in 10^15
//! for a sweep of 10^4 trials against a net of 10^3 particles), so in
//! practice the table is `trial_seed` itself.

use std::collections::BTreeSet;

/// The sweep seed when `--seed` is not given.
pub const DEFAULT_SWEEP_SEED: u64 = 1;

/// Mixed into the sweep seed first ("sweep" in ASCII).
const SWEEP_DOMAIN: u64 = 0x0073_7765_6570;

/// Mixed into a colliding seed to draw its replacement ("redraw").
const REDRAW_DOMAIN: u64 = 0x7265_6472_6177;

/// The SplitMix64 finaliser: a bijection of 64-bit words.
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The seed of trial `trial` at level index `level` of a sweep seeded
/// `sweep_seed`, before the check against a net ([`trial_seeds`]).
pub fn trial_seed(sweep_seed: u64, level: usize, trial: usize) -> u64 {
    const GAMMA: u64 = 0x9e37_79b9_7f4a_7c15;
    let z = mix(sweep_seed ^ SWEEP_DOMAIN);
    let z = mix(z ^ (level as u64 + 1).wrapping_mul(GAMMA));
    mix(z ^ (trial as u64 + 1).wrapping_mul(GAMMA.rotate_left(17)))
}

/// The replacement of a seed that collided.
pub fn redraw(seed: u64) -> u64 {
    mix(seed ^ REDRAW_DOMAIN)
}

/// The table of trial seeds, `[level][trial]`, for `levels` levels and
/// `trials` trials each: [`trial_seed`], with any seed that is in
/// `forbidden` (a net's particle seeds) or already in the table replaced
/// by [`redraw`] until it is neither. All seeds of the table are distinct
/// and none is in `forbidden`.
pub fn trial_seeds(
    sweep_seed: u64,
    levels: usize,
    trials: usize,
    forbidden: &BTreeSet<u64>,
) -> Vec<Vec<u64>> {
    let mut taken = BTreeSet::new();
    (0..levels)
        .map(|l| {
            (0..trials)
                .map(|t| {
                    let mut s = trial_seed(sweep_seed, l, t);
                    while forbidden.contains(&s) || taken.contains(&s) {
                        s = redraw(s);
                    }
                    taken.insert(s);
                    s
                })
                .collect()
        })
        .collect()
}

/// Every particle seed of `net`: the build's `particle_seed(seed, k)` for
/// k < samples, and every seed its nodes' particles record.
pub fn net_seeds(net: &crate::net::Net) -> BTreeSet<u64> {
    let b = &net.header.build;
    let mut seeds: BTreeSet<u64> =
        (0..b.samples).map(|k| crate::net::build::particle_seed(b.seed, k)).collect();
    seeds.extend(net.nodes.iter().flat_map(|n| n.particles.iter().map(|p| p.seed)));
    seeds
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mix_is_splitmix64() {
        // SplitMix64's first output for state 0 is the finaliser of the
        // golden gamma: 0xe220a8397b1dcdaf (the published reference value).
        assert_eq!(mix(0x9e37_79b9_7f4a_7c15), 0xe220_a839_7b1d_cdaf);
    }

    #[test]
    fn seeds_are_distinct_per_level_and_trial_and_stable_under_growth() {
        let t = trial_seeds(7, 3, 50, &BTreeSet::new());
        let all: BTreeSet<u64> = t.iter().flatten().copied().collect();
        assert_eq!(all.len(), 150);
        let small = trial_seeds(7, 2, 10, &BTreeSet::new());
        for (l, row) in small.iter().enumerate() {
            assert_eq!(row[..], t[l][..10]);
        }
        assert_ne!(trial_seeds(8, 1, 1, &BTreeSet::new())[0][0], t[0][0]);
    }

    #[test]
    fn a_seed_of_the_net_is_replaced() {
        let plain = trial_seeds(3, 2, 4, &BTreeSet::new());
        let forbidden: BTreeSet<u64> = [plain[0][1], plain[1][3]].into();
        let t = trial_seeds(3, 2, 4, &forbidden);
        assert_eq!(t[0][1], redraw(plain[0][1]));
        assert_eq!(t[1][3], redraw(plain[1][3]));
        assert_eq!((t[0][0], t[1][2]), (plain[0][0], plain[1][2]));
        assert!(t.iter().flatten().all(|s| !forbidden.contains(s)));
    }

    #[test]
    fn default_build_seeds_are_clear_of_default_trial_seeds() {
        // The particles of nets built with seeds 0..4 and up to 4096
        // samples against a sweep of 10 levels x 1000 trials (seed 1).
        let net: BTreeSet<u64> =
            (0..4u64).flat_map(|s| (0..4096).map(move |k| crate::net::build::particle_seed(s, k))).collect();
        let t = trial_seeds(DEFAULT_SWEEP_SEED, 10, 1000, &BTreeSet::new());
        assert!(t.iter().flatten().all(|s| !net.contains(s)));
    }
}
