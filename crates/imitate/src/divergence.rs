//! The divergence guard: bounds on losses, trained weights and learned rewards beyond which
//! training stops. Non-finite values are refused where they arise ([`Error::NonFinite`]); this
//! catches the finite blow-ups before them (a discriminator learning rate of `1e6` gives weights
//! near `1e7` and a value loss near `1e17`, all finite). Every algorithm goes through
//! [`DivergenceGuard::check`]: the experiments layer's training loop after each iteration and
//! before any checkpoint, behaviour cloning after each epoch.

use crate::trainer::Row;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};

/// Bounds on what a healthy run produces; one exceeded stops training with
/// [`Error::Diverged`]. The defaults sit two orders of magnitude or more above the largest
/// values of the committed experiments: value losses up to `8e11` and mean GAIL rewards up to
/// `2e5` (`gail-norm` and `gail-2` on CartPole, whose mid-range stretches the inputs; a single
/// reward reached `4.5e4` in a rerun of the worst seed) and trained weights up to `15` (the
/// Humanoid expert's policy; `2` in that rerun).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DivergenceGuard {
    /// Bound on the magnitude of every loss of a metrics row (its columns named `*loss`).
    pub max_loss: f64,
    /// Bound on the largest magnitude among the trained parameters (policy, value, Q and
    /// discriminator networks; not the state normalization's coefficients).
    pub max_abs_weight: f64,
    /// Bound on the largest magnitude of a learned reward (the discriminator's, in the
    /// adversarial methods; the environment's rewards are not checked).
    pub max_abs_reward: f64,
}

impl Default for DivergenceGuard {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// What a learner holds after an iteration, for the guard (beyond its metrics row).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Vitals {
    /// The largest magnitude among its trained parameters.
    pub max_abs_weight: f64,
    /// The largest magnitude of the rewards it learned from, where it learns the reward.
    pub max_abs_reward: Option<f64>,
}

/// Where in training a check happens, for the error: `iteration 7`, `epoch 3`.
#[derive(Debug, Clone, Copy)]
pub struct At<'a> {
    /// `iteration` or `epoch`.
    pub unit: &'a str,
    /// Its number, from 1.
    pub n: u64,
}

impl DivergenceGuard {
    /// The default bounds (see the type's documentation for why these).
    pub const DEFAULT: Self = Self {
        max_loss: 1e14,
        max_abs_weight: 1e5,
        max_abs_reward: 1e8,
    };

    /// Refuses a bound that is not a positive finite number (`config.json` cannot hold
    /// infinity).
    pub fn validate(&self) -> Result<()> {
        for (field, v) in self.fields() {
            if !(v > 0.0 && v.is_finite()) {
                return Err(Error::Config(format!(
                    "divergence.{field} must be a positive finite number (a huge one such as 1e300 \
                     turns the check off), got {v}"
                )));
            }
        }
        Ok(())
    }

    /// The bounds with their field names.
    fn fields(&self) -> [(&'static str, f64); 3] {
        [
            ("max_loss", self.max_loss),
            ("max_abs_weight", self.max_abs_weight),
            ("max_abs_reward", self.max_abs_reward),
        ]
    }

    /// Fails with [`Error::Diverged`] on the first of `row`'s losses, `vitals`' largest weight
    /// or reward that exceeds its bound (strictly: a value at the bound passes).
    pub fn check(&self, row: &Row, vitals: &Vitals, at: At<'_>) -> Result<()> {
        let losses = row.0.iter().filter(|(name, _)| name.ends_with("loss"));
        for (name, v) in losses {
            exceeds(name, v.abs(), self.max_loss, "max_loss", at)?;
        }
        let w = vitals.max_abs_weight;
        exceeds(
            "largest |weight|",
            w,
            self.max_abs_weight,
            "max_abs_weight",
            at,
        )?;
        if let Some(r) = vitals.max_abs_reward {
            exceeds(
                "largest |reward|",
                r,
                self.max_abs_reward,
                "max_abs_reward",
                at,
            )?;
        }
        Ok(())
    }
}

/// [`Error::Diverged`] if `value > bound`.
fn exceeds(what: &str, value: f64, bound: f64, field: &str, at: At<'_>) -> Result<()> {
    if value > bound {
        return Err(Error::Diverged {
            what: what.into(),
            value,
            bound,
            at: format!("{} {}", at.unit, at.n),
            field: format!("divergence.{field}, flag --{}", field.replace('_', "-")),
        });
    }
    Ok(())
}

/// The largest magnitude in `values` (0 for none; NaN is left to the non-finite checks).
pub fn max_abs<'a>(values: impl IntoIterator<Item = &'a [f32]>) -> f64 {
    values
        .into_iter()
        .flatten()
        .fold(0.0f32, |m, &x| m.max(x.abs())) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    const AT: At<'static> = At {
        unit: "iteration",
        n: 3,
    };

    fn guard() -> DivergenceGuard {
        DivergenceGuard {
            max_loss: 10.0,
            max_abs_weight: 20.0,
            max_abs_reward: 30.0,
        }
    }

    fn row(loss: f64) -> Row {
        let mut r = Row::default();
        r.push("ep_return_mean", 1e30);
        r.push("value_loss", loss);
        r
    }

    fn vitals(w: f64, r: f64) -> Vitals {
        Vitals {
            max_abs_weight: w,
            max_abs_reward: Some(r),
        }
    }

    #[test]
    fn each_bound_trips_exactly_above_it() {
        let g = guard();
        let healthy = vitals(20.0, 30.0);
        assert!(g.check(&row(10.0), &healthy, AT).is_ok());
        assert!(g.check(&row(-10.0), &healthy, AT).is_ok());
        let above = |x: f64| x * (1.0 + 1e-12);
        let cases = [
            (
                g.check(&row(above(-10.0)), &healthy, AT),
                "value_loss",
                "max_loss",
            ),
            (
                g.check(&row(1.0), &vitals(above(20.0), 0.0), AT),
                "weight",
                "max_abs_weight",
            ),
            (
                g.check(&row(1.0), &vitals(0.0, above(30.0)), AT),
                "reward",
                "max_abs_reward",
            ),
        ];
        for (res, what, field) in cases {
            let msg = res.expect_err(field).to_string();
            assert!(msg.contains(what), "{msg}");
            assert!(msg.contains(&format!("divergence.{field}")), "{msg}");
            assert!(
                msg.contains(&format!("--{}", field.replace('_', "-"))),
                "{msg}"
            );
            assert!(msg.contains("iteration 3"), "{msg}");
        }
    }

    #[test]
    fn unlearned_rewards_and_other_columns_are_not_bounded() {
        let v = Vitals {
            max_abs_weight: 1.0,
            max_abs_reward: None,
        };
        assert!(guard().check(&row(1.0), &v, AT).is_ok());
    }

    #[test]
    fn refuses_nonsensical_bounds() {
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let g = DivergenceGuard {
                max_abs_weight: bad,
                ..guard()
            };
            let msg = g.validate().expect_err("refused").to_string();
            assert!(msg.contains("divergence.max_abs_weight"), "{msg}");
        }
        assert!(DivergenceGuard::default().validate().is_ok());
    }

    #[test]
    fn old_configurations_get_the_defaults() {
        #[derive(Deserialize)]
        struct Old {
            #[serde(default)]
            divergence: DivergenceGuard,
        }
        let old: Old = serde_json::from_str("{}").expect("parses");
        assert_eq!(old.divergence, DivergenceGuard::default());
    }

    #[test]
    fn max_abs_takes_the_largest_magnitude() {
        let (a, b) = ([1.0f32, -7.5], [3.0f32]);
        assert_eq!(max_abs([&a[..], &b[..]]), 7.5);
        assert_eq!(max_abs(std::iter::empty()), 0.0);
    }
}
