//! Action and observation spaces (Gymnasium's `Discrete` and `Box`).

use crate::EnvError;
use serde::{Deserialize, Serialize};

/// A Gymnasium space.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase")]
pub enum Space {
    /// `Discrete(n)`: the integers `0..n`.
    Discrete {
        /// Number of actions.
        n: usize,
    },
    /// `Box(low, high)`: a float32 vector, bounded per coordinate (bounds may be infinite).
    Box {
        /// Lower bounds, one per coordinate.
        low: Vec<f32>,
        /// Upper bounds, one per coordinate.
        high: Vec<f32>,
    },
}

impl Space {
    /// Width of one element as a flat vector: `n` coordinates for a box; 1 for a discrete space.
    pub fn flat_dim(&self) -> usize {
        match self {
            Space::Discrete { .. } => 1,
            Space::Box { low, .. } => low.len(),
        }
    }

    /// Number of discrete actions, or `None` for a box.
    pub fn discrete_n(&self) -> Option<usize> {
        match self {
            Space::Discrete { n } => Some(*n),
            Space::Box { .. } => None,
        }
    }

    /// Checks that `action` belongs to this space (in range, right width, finite).
    pub fn check(&self, action: &Action<'_>) -> Result<(), EnvError> {
        match (self, action) {
            (Space::Discrete { n }, Action::Discrete(a)) => {
                if *a < *n {
                    Ok(())
                } else {
                    Err(EnvError::InvalidAction(format!(
                        "discrete action {a} is outside Discrete({n})"
                    )))
                }
            }
            (Space::Box { low, high }, Action::Continuous(a)) => {
                if a.len() != low.len() {
                    return Err(EnvError::InvalidAction(format!(
                        "action has {} coordinates, the Box space has {}",
                        a.len(),
                        low.len()
                    )));
                }
                for (i, ((&x, &lo), &hi)) in a.iter().zip(low).zip(high).enumerate() {
                    if !x.is_finite() {
                        return Err(EnvError::InvalidAction(format!(
                            "action coordinate {i} is {x}, not finite"
                        )));
                    }
                    if x < lo || x > hi {
                        return Err(EnvError::InvalidAction(format!(
                            "action coordinate {i} = {x} is outside [{lo}, {hi}]"
                        )));
                    }
                }
                Ok(())
            }
            (Space::Discrete { n }, Action::Continuous(_)) => Err(EnvError::InvalidAction(
                format!("a continuous action was given to a Discrete({n}) space"),
            )),
            (Space::Box { .. }, Action::Discrete(_)) => Err(EnvError::InvalidAction(
                "a discrete action was given to a Box space".into(),
            )),
        }
    }
}

/// One action, borrowed so that stepping allocates nothing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Action<'a> {
    /// An element of a `Discrete` space.
    Discrete(usize),
    /// An element of a `Box` space.
    Continuous(&'a [f32]),
}
