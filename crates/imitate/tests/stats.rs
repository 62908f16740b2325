//! The statistics of the report against hand-computed examples.

use imitate::stats::{bootstrap_ci, bootstrap_diff_ci, iqm, mean, percentile};

#[test]
fn interquartile_mean_trims_a_quarter_from_each_end() {
    assert_eq!(iqm(&[1.0, 2.0, 3.0, 4.0, 100.0]), 3.0); // drops 1 and 100
    assert_eq!(iqm(&[4.0, 1.0, 3.0, 2.0]), 2.5); // drops 1 and 4
    assert_eq!(iqm(&[8.0, 7.0, 6.0, 5.0, 4.0, 3.0, 2.0, 1.0]), 4.5); // keeps 3..=6
    assert_eq!(iqm(&[5.0]), 5.0);
    assert_eq!(iqm(&[1.0, 9.0]), 5.0); // nothing trimmed below 4 values
    assert!(iqm(&[]).is_nan());
}

#[test]
fn percentiles_interpolate_linearly() {
    let v = [1.0, 2.0, 3.0, 4.0];
    assert_eq!(percentile(&v, 0.25), 1.75);
    assert_eq!(percentile(&v, 0.5), 2.5);
    assert_eq!(percentile(&v, 1.0), 4.0);
    assert_eq!(percentile(&v, 0.0), 1.0);
}

#[test]
fn bootstrap_intervals_behave() {
    assert_eq!(bootstrap_ci(&[0.7; 5], mean, 1000, 0.05, 0), (0.7, 0.7));
    assert_eq!(bootstrap_ci(&[0.3], mean, 1000, 0.05, 0), (0.3, 0.3));
    // Two values: every resample mean is 0, 0.5 or 1, with probabilities 1/4, 1/2, 1/4, so the
    // 95% interval is [0, 1].
    assert_eq!(bootstrap_ci(&[0.0, 1.0], mean, 10_000, 0.05, 1), (0.0, 1.0));
    // The same seed gives the same interval; the interval holds the mean.
    let xs = [0.1, 0.4, 0.35, 0.8, 0.55];
    let a = bootstrap_ci(&xs, mean, 5000, 0.05, 7);
    assert_eq!(a, bootstrap_ci(&xs, mean, 5000, 0.05, 7));
    assert!(a.0 < mean(&xs) && mean(&xs) < a.1 && a.0 >= 0.1 && a.1 <= 0.8);
    let (lo, hi) = bootstrap_diff_ci(&[0.9, 0.95, 1.0], &[0.1, 0.2, 0.15], 5000, 0.05, 3);
    assert!(lo > 0.6 && hi < 0.9, "[{lo}, {hi}]");
    let (lo, hi) = bootstrap_diff_ci(&[0.1, 0.9, 0.5], &[0.2, 0.8, 0.5], 5000, 0.05, 3);
    assert!(lo < 0.0 && hi > 0.0, "overlapping samples: [{lo}, {hi}]");
}
