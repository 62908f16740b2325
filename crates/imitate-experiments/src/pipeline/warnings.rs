//! Warnings about setups that train without error but cannot give a useful result:
//! demonstrations too small for the method's minibatches. `imitate train` prints them and
//! records them in the run's `config.json` ([`crate::run::WARNINGS`]).

use super::TrainConfig;
use crate::Result;
use imitate::imitation::Demonstrations;

/// What is wrong with imitating `demos` under `config`, one sentence each (none for a sound
/// setup).
pub fn imitation_warnings(config: &TrainConfig, demos: &Demonstrations) -> Result<Vec<String>> {
    let n = demos.len();
    let mut out = Vec::new();
    if config.method.is_adversarial() {
        let batch = config.adversarial()?.disc_batch_size;
        if n < batch {
            out.push(format!(
                "the demonstrations ({}) hold {n} transition(s), fewer than one discriminator \
                 minibatch (gail.disc_batch_size = {batch}, --disc-batch): every minibatch \
                 repeats the same expert pairs, which the discriminator can tell apart without \
                 learning the expert's behaviour; record more episodes (imitate demos --episodes)",
                config.demos.display()
            ));
        }
    } else if config.method == imitate::imitation::Method::Bc {
        // DAgger's aggregate grows past its demonstrations from round 1.
        let bc = config.bc.clone().unwrap_or_default();
        // BC fits on the episodes not held out for validation.
        let train = (n as f64 * (1.0 - bc.val_fraction)).floor() as usize;
        if train < bc.batch_size {
            out.push(format!(
                "the demonstrations ({}) hold {n} transition(s), about {train} for training: \
                 fewer than one minibatch (bc.batch_size = {}), so each epoch is a single \
                 gradient step on a handful of states; record more episodes (imitate demos \
                 --episodes)",
                config.demos.display(),
                bc.batch_size
            ));
        }
    }
    Ok(out)
}
