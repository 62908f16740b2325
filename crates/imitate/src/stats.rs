//! Statistics across seeds, as the rliable practice recommends for few runs: the interquartile
//! mean and percentile-bootstrap confidence intervals.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Arithmetic mean (NaN for no values).
pub fn mean(xs: &[f64]) -> f64 {
    if xs.is_empty() {
        return f64::NAN;
    }
    xs.iter().sum::<f64>() / xs.len() as f64
}

/// Interquartile mean: the mean of the values left after removing `floor(n / 4)` from each
/// end of the sorted sample (`scipy.stats.trim_mean(x, 0.25)`, rliable's IQM).
pub fn iqm(xs: &[f64]) -> f64 {
    if xs.is_empty() {
        return f64::NAN;
    }
    let mut v = xs.to_vec();
    v.sort_by(f64::total_cmp);
    let cut = v.len() / 4;
    mean(&v[cut..v.len() - cut])
}

/// Percentile-bootstrap confidence interval of `statistic` at level `1 - alpha` from
/// `resamples` resamples drawn with a generator seeded by `seed`. Percentiles use numpy's
/// linear rule. With fewer than two values the interval is the value itself.
pub fn bootstrap_ci(
    xs: &[f64],
    statistic: fn(&[f64]) -> f64,
    resamples: usize,
    alpha: f64,
    seed: u64,
) -> (f64, f64) {
    if xs.len() < 2 {
        let v = statistic(xs);
        return (v, v);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut stats: Vec<f64> = (0..resamples)
        .map(|_| {
            let sample: Vec<f64> = (0..xs.len())
                .map(|_| xs[rng.random_range(0..xs.len())])
                .collect();
            statistic(&sample)
        })
        .collect();
    stats.sort_by(f64::total_cmp);
    (
        percentile(&stats, alpha / 2.0),
        percentile(&stats, 1.0 - alpha / 2.0),
    )
}

/// Confidence interval of `mean(a) - mean(b)` for independent samples, by resampling each.
pub fn bootstrap_diff_ci(
    a: &[f64],
    b: &[f64],
    resamples: usize,
    alpha: f64,
    seed: u64,
) -> (f64, f64) {
    if a.is_empty() || b.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut draw = |x: &[f64]| {
        mean(
            &(0..x.len())
                .map(|_| x[rng.random_range(0..x.len())])
                .collect::<Vec<_>>(),
        )
    };
    let mut d: Vec<f64> = (0..resamples).map(|_| draw(a) - draw(b)).collect();
    d.sort_by(f64::total_cmp);
    (
        percentile(&d, alpha / 2.0),
        percentile(&d, 1.0 - alpha / 2.0),
    )
}

/// The `q`-percentile (0..1) of sorted values, linear interpolation.
pub fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let h = (sorted.len() - 1) as f64 * q;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(sorted.len() - 1);
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}
