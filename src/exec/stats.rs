//! Success-rate statistics for batches of seeded trials (DESIGN §11).

/// The Wilson score interval of a success rate: `successes` out of
/// `trials`, at the normal quantile `z` (1.96 for 95 %). Returns
/// (low, high) within [0, 1]; (0, 1) for no trials.
pub fn wilson_interval(successes: usize, trials: usize, z: f64) -> (f64, f64) {
    if trials == 0 {
        return (0.0, 1.0);
    }
    let n = trials as f64;
    let p = successes.min(trials) as f64 / n;
    let z2 = z * z;
    let centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n);
    let half = z / (1.0 + z2 / n) * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_matches_hand_derived_values() {
        // 0 of n: the upper end is z^2 / (n + z^2) (the square root term
        // equals the centre); 1.96^2 = 3.8416.
        let (lo, hi) = wilson_interval(0, 100, 1.96);
        assert_eq!(lo, 0.0);
        assert!((hi - 3.8416 / 103.8416).abs() < 1e-12);
        // n of n mirrors it.
        let (lo, hi) = wilson_interval(100, 100, 1.96);
        assert!((lo - 100.0 / 103.8416).abs() < 1e-12 && (hi - 1.0).abs() < 1e-12);
        // 50 of 100: centre 0.5, half-width 1.96 * sqrt(0.25/100 + 3.8416/40000) / 1.038416.
        let (lo, hi) = wilson_interval(50, 100, 1.96);
        let half = 1.96 * (0.0025f64 + 3.8416 / 40000.0).sqrt() / 1.038416;
        assert!((lo - (0.5 - half)).abs() < 1e-12 && (hi - (0.5 + half)).abs() < 1e-12);
        assert!((lo - 0.4038).abs() < 1e-4, "{lo}"); // the usual table value
        assert_eq!(wilson_interval(0, 0, 1.96), (0.0, 1.0));
    }
}
