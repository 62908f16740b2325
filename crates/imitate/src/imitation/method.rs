//! The registry of named imitation methods. Each method is defined here once, with its
//! configuration; the command line (`imitate train --algo NAME`), `imitate reproduce`, the report
//! and every saved policy (`policy.json`'s `algo`) take names and configurations from it.
//! Command-line flags then override single fields of the configuration a method gives.
//!
//! | name               | what it is                                                        |
//! |--------------------|-------------------------------------------------------------------|
//! | `bc`               | behaviour cloning                                                 |
//! | `gail`             | plain GAIL: MLP discriminator, raw states everywhere              |
//! | `gail-1`           | the paper's ablation: attention discriminator only                |
//! | `gail-2`           | the paper's ablation: residual `paper` normalization only         |
//! | `gail-norm`        | the paper's method: both                                          |
//! | `gail-norm-robust` | `gail-norm` without the mid-range step (robust z-score); not in the paper |
//! | `gail-obsnorm`     | plain GAIL whose learner normalizes its observations with running statistics (SB3's `VecNormalize`); not in the paper |
//! | `airl`             | AIRL (Fu et al. 2018): a state-only reward and a potential, the `logit` reward; not in the paper |
//! | `dagger`           | DAgger: BC on the states the learner visits, labelled by a saved expert; not in the paper |
//! | `dac`              | DAC (Kostrikov et al. 2019): adversarial imitation with an off-policy SAC learner; not in the paper |
//! | `sqil`             | SQIL (Reddy et al. 2020): SAC with reward 1 on expert transitions, 0 on its own; not in the paper |

use super::adversarial::RewardForm;
use super::bc::BcConfig;
use super::dac::DacConfig;
use super::dagger::DaggerConfig;
use super::discriminator::DiscKind;
use super::gail::{GailConfig, DEFAULT_HISTORY};
use super::residual_state_norm::{NormMode, StateNormConfig};
use super::sqil::SqilConfig;
use crate::rl::PpoConfig;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};

/// A named imitation method (see the module's table).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(into = "&'static str", try_from = "String")]
pub enum Method {
    /// Behaviour cloning.
    Bc,
    /// Plain GAIL.
    Gail,
    /// GAIL-1: the attention discriminator only.
    Gail1,
    /// GAIL-2: residual `paper` normalization only.
    Gail2,
    /// GAIL-norm, the paper's method: both.
    GailNorm,
    /// GAIL-norm without the mid-range step (Eqs. 4-5): attention and the residual robust
    /// z-score. Not in the paper.
    GailNormRobust,
    /// Plain GAIL whose PPO learner normalizes the policy's and value function's observations
    /// with running statistics (SB3's `VecNormalize`), the field's usual practice; the
    /// discriminator sees raw states. Not in the paper.
    GailObsNorm,
    /// AIRL (Fu et al. 2018): the discriminator `log pi - f` with `f = g(s) + gamma h(s') -
    /// h(s)` ([`super::airl`]), the learner rewarded with its `logit`, `f - log pi`; `g` is the
    /// recovered reward, saved with the run. Not in the paper.
    Airl,
    /// DAgger (Ross et al. 2011): behaviour cloning on the aggregate of the demonstrations and
    /// the states its own rollouts visit, labelled by a saved expert. Not in the paper.
    Dagger,
    /// DAC (Kostrikov et al. 2019): a discriminator with a gradient penalty and absorbing
    /// states, trained on SAC's replay buffer, paying an off-policy SAC learner
    /// ([`super::dac`]). Continuous actions only. Not in the paper.
    Dac,
    /// SQIL (Reddy et al. 2020): SAC on minibatches half expert transitions (reward 1), half
    /// its own (reward 0) ([`super::sqil`]). Continuous actions only. Not in the paper.
    Sqil,
}

impl Method {
    /// Every method, BC first.
    pub const ALL: [Method; 11] = [
        Method::Bc,
        Method::Gail,
        Method::Gail1,
        Method::Gail2,
        Method::GailNorm,
        Method::GailNormRobust,
        Method::GailObsNorm,
        Method::Airl,
        Method::Dagger,
        Method::Dac,
        Method::Sqil,
    ];

    /// Its name in flags, paths, tables, plots and `policy.json`.
    pub fn name(self) -> &'static str {
        match self {
            Method::Bc => "bc",
            Method::Gail => "gail",
            Method::Gail1 => "gail-1",
            Method::Gail2 => "gail-2",
            Method::GailNorm => "gail-norm",
            Method::GailNormRobust => "gail-norm-robust",
            Method::GailObsNorm => "gail-obsnorm",
            Method::Airl => "airl",
            Method::Dagger => "dagger",
            Method::Dac => "dac",
            Method::Sqil => "sqil",
        }
    }

    /// One line on what it is (the command line's help).
    pub fn summary(self) -> &'static str {
        match self {
            Method::Bc => "behaviour cloning",
            Method::Gail => "plain GAIL (MLP discriminator, raw states)",
            Method::Gail1 => "GAIL with the attention discriminator only (the paper's GAIL-1)",
            Method::Gail2 => "GAIL with residual `paper` normalization only (the paper's GAIL-2)",
            Method::GailNorm => "the paper's method: residual `paper` normalization and attention",
            Method::GailNormRobust => "gail-norm without the mid-range step (robust z-score)",
            Method::GailObsNorm => "plain GAIL, the learner normalizing its observations",
            Method::Airl => "AIRL: a learned state-only reward and potential (Fu et al. 2018)",
            Method::Dagger => {
                "DAgger: BC on states it visits, labelled by a saved expert (--expert)"
            }
            Method::Dac => "DAC: adversarial imitation with an off-policy SAC learner",
            Method::Sqil => "SQIL: SAC paid 1 on expert transitions, 0 on its own",
        }
    }

    /// The method called `name`, if any.
    pub fn from_name(name: &str) -> Option<Self> {
        Method::ALL.into_iter().find(|m| m.name() == name)
    }

    /// Whether it trains a discriminator against a PPO learner, with a `gail` configuration
    /// (every method but BC, DAgger and the SAC-based DAC and SQIL).
    pub fn is_adversarial(self) -> bool {
        !matches!(
            self,
            Method::Bc | Method::Dagger | Method::Dac | Method::Sqil
        )
    }

    /// Whether its learner is SAC, off-policy (DAC and SQIL).
    pub fn is_off_policy(self) -> bool {
        matches!(self, Method::Dac | Method::Sqil)
    }

    /// Whether it learns from rewards a discriminator makes (the adversarial methods and DAC;
    /// SQIL's are 0 and 1), which the divergence guard bounds.
    pub fn learns_reward(self) -> bool {
        self.is_adversarial() || self == Method::Dac
    }

    /// DAC's configuration, for `dac`.
    pub fn dac_config(self) -> Option<DacConfig> {
        (self == Method::Dac).then(DacConfig::default)
    }

    /// SQIL's configuration, for `sqil`.
    pub fn sqil_config(self) -> Option<SqilConfig> {
        (self == Method::Sqil).then(SqilConfig::default)
    }

    /// BC's configuration, for `bc`.
    pub fn bc_config(self) -> Option<BcConfig> {
        (self == Method::Bc).then(BcConfig::default)
    }

    /// DAgger's configuration, for `dagger`.
    pub fn dagger_config(self) -> Option<DaggerConfig> {
        (self == Method::Dagger).then(DaggerConfig::default)
    }

    /// The adversarial configuration, with `ppo` as the learner's hyperparameters, for every
    /// method but `bc` and `dagger`. The method decides `ppo.normalize_obs`: on for `gail-obsnorm` only, so
    /// that every other learner sees raw observations, as the paper's GAIL (normalization is
    /// what the methods test, not part of the baseline).
    pub fn gail_config(self, mut ppo: PpoConfig) -> Option<GailConfig> {
        ppo.normalize_obs = self == Method::GailObsNorm;
        let attention = GailConfig {
            disc: DiscKind::Attention,
            history: DEFAULT_HISTORY,
            ..GailConfig::default()
        };
        let paper_norm = StateNormConfig::paper();
        let g = match self {
            Method::Bc | Method::Dagger | Method::Dac | Method::Sqil => return None,
            Method::Gail | Method::GailObsNorm => GailConfig::default(),
            Method::Airl => GailConfig {
                disc: DiscKind::Airl,
                reward: RewardForm::Logit,
                ..GailConfig::default()
            },
            Method::Gail1 => attention,
            Method::Gail2 => GailConfig {
                state_norm: paper_norm,
                ..GailConfig::default()
            },
            Method::GailNorm => GailConfig {
                state_norm: paper_norm,
                ..attention
            },
            Method::GailNormRobust => GailConfig {
                state_norm: StateNormConfig {
                    mode: NormMode::Robust,
                    ..paper_norm
                },
                ..attention
            },
        };
        Some(GailConfig { ppo, ..g })
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Method {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        Method::from_name(s).ok_or_else(|| {
            let known: Vec<&str> = Method::ALL.iter().map(|m| m.name()).collect();
            Error::Config(format!("unknown method `{s}`; known: {}", known.join(", ")))
        })
    }
}

impl From<Method> for &'static str {
    fn from(m: Method) -> Self {
        m.name()
    }
}

impl TryFrom<String> for Method {
    type Error = Error;
    fn try_from(s: String) -> Result<Self> {
        s.parse()
    }
}

#[cfg(feature = "clap")]
impl clap::ValueEnum for Method {
    fn value_variants<'a>() -> &'a [Self] {
        &Method::ALL
    }
    fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
        Some(clap::builder::PossibleValue::new(self.name()).help(self.summary()))
    }
}
