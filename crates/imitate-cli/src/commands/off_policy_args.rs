//! `imitate train --algo dac|sqil`'s flags of the SAC learner and of DAC's and SQIL's own
//! schedule, each overriding one field of the method's configuration.

use anyhow::{bail, Result};
use imitate::imitation::dac::DacConfig;
use imitate::imitation::sqil::SqilConfig;
use imitate::rl::sac::DISCRETE_TARGET_ENTROPY_SCALE;
use imitate::rl::SacConfig;

/// A flag's help with its default (`Debug`: widths print as a list).
pub(super) fn default(what: &str, value: impl std::fmt::Debug) -> String {
    format!("{what} [default: {value:?}]")
}

#[derive(clap::Args)]
pub struct OffPolicyArgs {
    #[arg(long, value_delimiter = ',', help = default(
        "DAC/SQIL: hidden widths of SAC's policy and Q-networks (comma separated)",
        SacConfig::default().hidden))]
    sac_hidden: Option<Vec<usize>>,
    #[arg(long, help = default(
        "DAC/SQIL: SAC's minibatch size", SacConfig::default().batch_size))]
    sac_batch: Option<usize>,
    #[arg(long, help = default(
        "DAC/SQIL: environment steps of random actions before SAC learns",
        SacConfig::default().learning_starts))]
    learning_starts: Option<u64>,
    #[arg(long, help = default(
        "DAC/SQIL: SAC's replay capacity in transitions", SacConfig::default().buffer_size))]
    sac_buffer: Option<usize>,
    #[arg(long, allow_negative_numbers = true, help = format!(
        "DAC/SQIL: the entropy SAC's temperature aims at, in the environment's action units \
         [default: minus the action dimension; discrete actions: {DISCRETE_TARGET_ENTROPY_SCALE} ln(n)]"))]
    target_entropy: Option<f64>,
    #[arg(long, help = default(
        "DAC/SQIL: each step's entropy bonus is alpha (-log pi - H), H the target entropy, \
         instead of -alpha log pi (the Lagrangian of SAC's entropy constraint), so ending an \
         episode neither escapes a negative bonus nor forfeits a positive one",
        SacConfig::default().soft_terminal))]
    soft_terminal: Option<bool>,
    #[arg(long, value_parser = parse_bounds, allow_hyphen_values = true,
        value_name = "LOW,HIGH", help =
        "DAC/SQIL: clamp the bootstrapped Q-value min Q'(s', a') of every TD target into \
         [LOW, HIGH], the values rewards in [r_min, r_max] can sum to, [r_min, r_max] / \
         (1 - gamma) (SQIL at gamma 0.99: 0,100) [default: unbounded]")]
    value_bounds: Option<[f64; 2]>,
    #[arg(long, help = default(
        "DAC: environment steps between discriminator updates", DacConfig::default().disc_every))]
    disc_every: Option<u64>,
    #[arg(long, help = default(
        "SQIL: the fraction of every minibatch drawn from the demonstrations",
        SqilConfig::default().expert_fraction))]
    expert_fraction: Option<f64>,
}

impl OffPolicyArgs {
    /// Whether a SAC flag was given.
    fn any_sac(&self) -> bool {
        self.sac_hidden.is_some()
            || self.sac_batch.is_some()
            || self.learning_starts.is_some()
            || self.sac_buffer.is_some()
            || self.target_entropy.is_some()
            || self.soft_terminal.is_some()
            || self.value_bounds.is_some()
    }

    /// `sac` with the SAC flags given applied.
    fn apply_sac(&self, sac: &mut SacConfig) {
        if let Some(h) = &self.sac_hidden {
            sac.hidden = h.clone();
        }
        sac.batch_size = self.sac_batch.unwrap_or(sac.batch_size);
        sac.learning_starts = self.learning_starts.unwrap_or(sac.learning_starts);
        sac.buffer_size = self.sac_buffer.unwrap_or(sac.buffer_size);
        if let Some(t) = self.target_entropy {
            sac.target_entropy = Some(t);
        }
        sac.soft_terminal = self.soft_terminal.unwrap_or(sac.soft_terminal);
        if self.value_bounds.is_some() {
            sac.value_bounds = self.value_bounds;
        }
    }

    /// Applies the flags to DAC's or SQIL's configuration, whichever is given; a flag of
    /// neither method (or of the other) is refused.
    pub fn apply(&self, dac: Option<&mut DacConfig>, sqil: Option<&mut SqilConfig>) -> Result<()> {
        match (dac, sqil) {
            (Some(d), _) => {
                if self.expert_fraction.is_some() {
                    bail!("--expert-fraction is for --algo sqil");
                }
                self.apply_sac(&mut d.sac);
                d.disc_every = self.disc_every.unwrap_or(d.disc_every);
            }
            (None, Some(q)) => {
                if self.disc_every.is_some() {
                    bail!("--disc-every is for --algo dac");
                }
                self.apply_sac(&mut q.sac);
                q.expert_fraction = self.expert_fraction.unwrap_or(q.expert_fraction);
            }
            (None, None) => {
                if self.any_sac() || self.disc_every.is_some() || self.expert_fraction.is_some() {
                    bail!(
                        "--sac-*, --learning-starts, --target-entropy, --soft-terminal, \
                         --value-bounds, --disc-every and --expert-fraction are for --algo dac \
                         and --algo sqil"
                    );
                }
            }
        }
        Ok(())
    }
}

/// Parses `LOW,HIGH` into two numbers; their order and finiteness are checked with the rest
/// of the SAC configuration.
fn parse_bounds(s: &str) -> Result<[f64; 2], String> {
    let parts: Vec<&str> = s.split(',').collect();
    let &[low, high] = parts.as_slice() else {
        return Err(format!("expected LOW,HIGH (two numbers), got {s:?}"));
    };
    let number = |x: &str| {
        x.trim()
            .parse::<f64>()
            .map_err(|e| format!("{x:?} is not a number: {e}"))
    };
    Ok([number(low)?, number(high)?])
}

#[cfg(test)]
mod tests {
    use super::parse_bounds;

    #[test]
    fn bounds_parse_two_numbers_and_refuse_anything_else() {
        assert_eq!(parse_bounds("0,100"), Ok([0.0, 100.0]));
        assert_eq!(parse_bounds("-1.5, 2e2"), Ok([-1.5, 200.0]));
        for bad in ["5", "0,100,5", "-1,x", "", ","] {
            assert!(parse_bounds(bad).is_err(), "{bad:?} was accepted");
        }
    }
}
