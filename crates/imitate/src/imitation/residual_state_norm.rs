//! Residual state normalization (the paper's Section 4, Eqs. 3-5, Figure 3, Algorithm 1
//! lines 12-18): states are normalized with statistics of the replay buffer R (expert plus
//! recent policy states), and the network sees `norm(s) + s`.
//!
//! The paper's formulas disagree with each other (Eq. 3 says mu = 0 and sigma = 1 "since robust
//! is chosen", Algorithm 1 computes a mean and a standard deviation, the text says median and
//! interquartile range), so each reading is a named [`NormMode`]:
//!
//! | mode | `norm(s)` per feature i |
//! |---|---|
//! | `none` | no normalization (and no residual): the network sees `s` |
//! | `zscore` | `(s_i - mean_i) / std_i` (Algorithm 1, line 13 and 16) |
//! | `robust` | `(s_i - median_i) / IQR_i`, `IQR = q75 - q25` (the text's robust z-score) |
//! | `paper` | `((s_i - median_i) / IQR_i) / m_i`, `m = (min + max) / 2` (Eqs. 3-5, the default) |
//!
//! Quantiles use numpy's default rule (linear interpolation between order statistics,
//! `h = (n - 1) q`); the standard deviation is the population one (`ddof = 0`, Algorithm 1).
//! The mid-range `m` is taken over the raw states (Algorithm 1, line 13), per feature by default
//! ([`MidRange::PerFeature`]) or over the whole set at once ([`MidRange::WholeSet`], the other
//! reading of "min_range(state)"). The paper says nothing of zero divisors: any divisor (std,
//! IQR or mid-range) whose magnitude is at most `eps` is replaced by 1, i.e. that step is skipped
//! for that feature, and the number of such *guarded* features is reported with each refresh.
//! A negative mid-range is kept as it is (it flips the feature's sign), as the formula says.
//!
//! With the residual connection, the input is `norm(s) + s`; without it, `norm(s)`. Both are
//! per-feature affine maps once the statistics are fixed, which is how the networks apply them
//! ([`NormStats::transform`]).

use crate::nn::InputTransform;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};

/// Which normalization (see the module's table).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum NormMode {
    /// No state normalization.
    None,
    /// (s - mean) / std.
    Zscore,
    /// (s - median) / IQR.
    Robust,
    /// ((s - median) / IQR) / mid-range, the paper's Eqs. 3-5.
    Paper,
}

impl std::str::FromStr for NormMode {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "none" => Ok(NormMode::None),
            "zscore" => Ok(NormMode::Zscore),
            "robust" => Ok(NormMode::Robust),
            "paper" => Ok(NormMode::Paper),
            other => Err(Error::Config(format!(
                "unknown state normalization `{other}`; known: none, zscore, robust, paper"
            ))),
        }
    }
}

/// Over what the mid-range of `paper` mode is taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum MidRange {
    /// One mid-range per feature.
    PerFeature,
    /// One mid-range for the whole state set.
    WholeSet,
}

/// Which networks see normalized states (the paper: all three).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct NormInputs {
    /// The policy.
    pub policy: bool,
    /// The value function.
    pub value: bool,
    /// The discriminator.
    pub disc: bool,
}

impl Default for NormInputs {
    fn default() -> Self {
        Self {
            policy: true,
            value: true,
            disc: true,
        }
    }
}

/// What the statistics are taken from.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum NormSource {
    /// The replay buffer R, the expert's states plus the policy's held, refreshed every
    /// iteration (the paper's Algorithm 1, lines 12-13).
    #[default]
    Replay,
    /// The demonstrations' states alone, fixed for the whole run (the observation
    /// normalization from expert statistics of Orsini et al. 2021).
    Expert,
}

impl NormSource {
    /// Whether it is the paper's (left out of `config.json`, which older files lack).
    pub fn is_replay(&self) -> bool {
        *self == NormSource::Replay
    }
}

/// The configuration of residual state normalization.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StateNormConfig {
    /// Which normalization.
    pub mode: NormMode,
    /// Feed `norm(s) + s` (true) or `norm(s)` (false).
    pub residual: bool,
    /// Scope of the mid-range (`paper` mode).
    pub midrange: MidRange,
    /// Divisors of at most this magnitude are replaced by 1 (so 0 is always guarded).
    pub eps: f64,
    /// Which networks get normalized input.
    pub inputs: NormInputs,
    /// What the statistics are taken from.
    #[serde(default, skip_serializing_if = "NormSource::is_replay")]
    pub source: NormSource,
}

impl Default for StateNormConfig {
    /// No normalization: plain GAIL.
    fn default() -> Self {
        Self {
            mode: NormMode::None,
            residual: true,
            midrange: MidRange::PerFeature,
            eps: 1e-6,
            inputs: NormInputs::default(),
            source: NormSource::Replay,
        }
    }
}

impl StateNormConfig {
    /// The paper's method: `paper` mode with the residual connection, for every network.
    pub fn paper() -> Self {
        Self {
            mode: NormMode::Paper,
            ..Self::default()
        }
    }

    /// Whether it changes anything.
    pub fn enabled(&self) -> bool {
        self.mode != NormMode::None
    }

    /// Checks the values.
    pub fn validate(&self) -> Result<()> {
        if !self.enabled() && !self.source.is_replay() {
            return Err(Error::Config(
                "state_norm.source (--norm-stats) expert: there is no state normalization to \
                 take statistics for (state_norm.mode none; --state-norm)"
                    .into(),
            ));
        }
        if !(self.eps >= 0.0 && self.eps.is_finite()) {
            return Err(Error::Config(format!(
                "state_norm.eps (--norm-eps) {}: expected a finite number at least 0",
                self.eps
            )));
        }
        Ok(())
    }
}

/// Statistics of one refresh: `norm(s)_i = (s_i - center_i) / (scale_i * midrange_i)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NormStats {
    /// Mean or median per feature (after guarding: used as is).
    pub center: Vec<f64>,
    /// Standard deviation or IQR per feature (1 where guarded).
    pub scale: Vec<f64>,
    /// Mid-range per feature (1 outside `paper` mode, and where guarded).
    pub midrange: Vec<f64>,
    /// Features whose scale was below `eps` and replaced by 1.
    pub guarded_scale: usize,
    /// Features whose mid-range was below `eps` and replaced by 1.
    pub guarded_midrange: usize,
    /// Number of states the statistics came from.
    pub n: usize,
}

/// The `q`-quantile of `values` with numpy's default linear interpolation. Reorders `values`.
/// Runs in linear time (selection, not sorting).
pub fn quantile(values: &mut [f64], q: f64) -> f64 {
    let n = values.len();
    assert!(n > 0, "quantile of an empty set");
    let h = (n - 1) as f64 * q;
    let lo = h.floor() as usize;
    let frac = h - lo as f64;
    let (_, &mut x_lo, upper) = values.select_nth_unstable_by(lo, f64::total_cmp);
    if frac == 0.0 || upper.is_empty() {
        return x_lo;
    }
    let x_hi = upper.iter().copied().fold(f64::INFINITY, f64::min);
    x_lo + frac * (x_hi - x_lo)
}

/// Computes the statistics of `states` (`n * dim`, row-major) for `config`.
pub fn compute_stats(states: &[f32], dim: usize, config: &StateNormConfig) -> Result<NormStats> {
    compute_stats_of(&[states], dim, config)
}

/// [`compute_stats`] of the union of several state sets (the expert's and the replay buffer's),
/// without concatenating them.
pub fn compute_stats_of(
    parts: &[&[f32]],
    dim: usize,
    config: &StateNormConfig,
) -> Result<NormStats> {
    let n = check_states(parts, dim)?;
    let mut stats = NormStats {
        center: vec![0.0; dim],
        scale: vec![1.0; dim],
        midrange: vec![1.0; dim],
        guarded_scale: 0,
        guarded_midrange: 0,
        n,
    };
    if config.mode == NormMode::None {
        return Ok(stats);
    }
    let (all_min, all_max) = feature_stats(parts, dim, config.mode, &mut stats);
    if config.midrange == MidRange::WholeSet {
        stats
            .midrange
            .iter_mut()
            .for_each(|m| *m = (all_min + all_max) / 2.0);
    }
    if config.mode != NormMode::Paper {
        stats.midrange.iter_mut().for_each(|m| *m = 1.0);
    }
    guard(&mut stats, config);
    Ok(stats)
}

/// The rows (states) of `parts`, one part after another.
fn rows<'a>(parts: &'a [&'a [f32]], dim: usize) -> impl Iterator<Item = &'a [f32]> + 'a {
    parts.iter().flat_map(move |p| p.chunks_exact(dim))
}

/// The number of states in `parts`, which must hold at least one, whole rows of width `dim`
/// only, every value finite.
fn check_states(parts: &[&[f32]], dim: usize) -> Result<usize> {
    let len: usize = parts.iter().map(|p| p.len()).sum();
    if dim == 0 || len == 0 || parts.iter().any(|p| p.len() % dim != 0) {
        return Err(Error::Config(format!(
            "state normalization needs at least one state of width {dim}, got {len} numbers"
        )));
    }
    if let Some((r, i)) = rows(parts, dim)
        .enumerate()
        .find_map(|(r, row)| row.iter().position(|v| !v.is_finite()).map(|i| (r, i)))
    {
        return Err(Error::NonFinite(format!(
            "state {r} feature {i} in the replay buffer"
        )));
    }
    Ok(len / dim)
}

/// Fills each feature's center, scale and per-feature mid-range into `stats` (whose `n` is
/// the number of states), unguarded; returns the minimum and maximum over all features.
fn feature_stats(
    parts: &[&[f32]],
    dim: usize,
    mode: NormMode,
    stats: &mut NormStats,
) -> (f64, f64) {
    let mut column = vec![0.0f64; stats.n];
    let (mut all_min, mut all_max) = (f64::INFINITY, f64::NEG_INFINITY);
    for i in 0..dim {
        for (c, row) in column.iter_mut().zip(rows(parts, dim)) {
            *c = row[i] as f64;
        }
        let (lo, hi) = column
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            });
        all_min = all_min.min(lo);
        all_max = all_max.max(hi);
        stats.midrange[i] = (lo + hi) / 2.0;
        let (center, scale) = center_and_scale(&mut column, mode);
        stats.center[i] = center;
        stats.scale[i] = scale;
    }
    (all_min, all_max)
}

/// One feature's center and scale: mean and standard deviation (divided by `n`) for
/// `zscore`, else median and interquartile range. Reorders `column`.
fn center_and_scale(column: &mut [f64], mode: NormMode) -> (f64, f64) {
    let n = column.len();
    match mode {
        NormMode::Zscore => {
            let mean = column.iter().sum::<f64>() / n as f64;
            let var = column.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
            (mean, var.sqrt())
        }
        _ => {
            let median = quantile(column, 0.5);
            let iqr = quantile(column, 0.75) - quantile(column, 0.25);
            (median, iqr)
        }
    }
}

/// Replaces by 1 every scale, and in `paper` mode every mid-range, at most `eps` in magnitude,
/// counting them.
fn guard(stats: &mut NormStats, config: &StateNormConfig) {
    for s in &mut stats.scale {
        if s.abs() <= config.eps {
            *s = 1.0;
            stats.guarded_scale += 1;
        }
    }
    if config.mode == NormMode::Paper {
        for m in &mut stats.midrange {
            if m.abs() <= config.eps {
                *m = 1.0;
                stats.guarded_midrange += 1;
            }
        }
    }
}

impl NormStats {
    /// `norm(s)` of one state, computed directly from the formulas (the reference for tests).
    pub fn normalize(&self, s: &[f32]) -> Vec<f64> {
        s.iter()
            .enumerate()
            .map(|(i, &x)| (x as f64 - self.center[i]) / self.scale[i] / self.midrange[i])
            .collect()
    }

    /// The network input as an affine map: `norm(s) + s` with `residual`, else `norm(s)`.
    pub fn transform(&self, residual: bool) -> Result<InputTransform> {
        let r = if residual { 1.0 } else { 0.0 };
        let (mut mul, mut add) = (Vec::new(), Vec::new());
        for i in 0..self.center.len() {
            let a = 1.0 / (self.scale[i] * self.midrange[i]);
            mul.push((a + r) as f32);
            add.push((-self.center[i] * a) as f32);
        }
        InputTransform::new(mul, add)
    }
}
