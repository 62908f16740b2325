//! `imitate train --algo bc|dagger`'s flags of the behaviour-cloning fit (BC's own, and the
//! one DAgger refits every round), each overriding one field of [`BcConfig::default`].

use anyhow::{bail, Result};
use imitate::imitation::bc::BcConfig;
use imitate::nn::Activation;

use super::off_policy_args::default;
use super::train::{flag_value, shared_default};

#[derive(clap::Args)]
pub struct BcArgs {
    #[arg(long, value_delimiter = ',', help = default(
        "BC/DAgger: hidden widths of the cloned policy (comma separated)",
        BcConfig::default().hidden))]
    bc_hidden: Option<Vec<usize>>,
    #[arg(long, value_enum, help = shared_default(
        "BC/DAgger: the cloned policy's hidden non-linearity",
        flag_value(BcConfig::default().activation)))]
    bc_activation: Option<Activation>,
    #[arg(long, help = default("BC/DAgger: minibatch size", BcConfig::default().batch_size))]
    bc_batch: Option<usize>,
    #[arg(long, help = default("BC/DAgger: Adam learning rate", BcConfig::default().lr))]
    bc_lr: Option<f64>,
}

impl BcArgs {
    /// Whether any flag was given.
    fn any(&self) -> bool {
        self.bc_hidden.is_some()
            || self.bc_activation.is_some()
            || self.bc_batch.is_some()
            || self.bc_lr.is_some()
    }

    /// Applies the flags given to the BC fit of the method (`None`: a method without one,
    /// which refuses them). The configuration is checked later, with the rest of the run's.
    pub fn apply(&self, bc: Option<&mut BcConfig>) -> Result<()> {
        let Some(bc) = bc else {
            if self.any() {
                bail!("--bc-* are for --algo bc and --algo dagger");
            }
            return Ok(());
        };
        if let Some(h) = &self.bc_hidden {
            bc.hidden = h.clone();
        }
        bc.activation = self.bc_activation.unwrap_or(bc.activation);
        bc.batch_size = self.bc_batch.unwrap_or(bc.batch_size);
        bc.lr = self.bc_lr.unwrap_or(bc.lr);
        Ok(())
    }
}
