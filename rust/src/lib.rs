//! wmr_fast: the tracking-error controller of a differential-drive robot, simulated in batches.
//!
//! The data path runs one way: a [`reference::Reference`] and a [`robot::Robot`] → a batch of
//! closed-loop rollouts ([`engine`] dispatches, [`kernel`] runs them, [`rollout`] holds the types
//! they share) → per-rollout metrics, or per-cell [`stats`] for a map. [`analysis`] gives the
//! linear answers for the same gains. Only `python` (behind the `python` feature) knows Python
//! exists.

pub mod analysis;
pub mod control;
pub mod engine;
pub mod error;
pub mod feasibility;
pub mod kernel;
pub mod math;
pub mod pool;
pub mod reference;
pub mod riccati;
pub mod robot;
pub mod rollout;
pub mod scenario;
pub mod stats;
pub mod threads;
pub mod tracking;

#[cfg(feature = "python")]
mod python;

// The validation tests use the crate by its name, as the integration tests they were.
#[cfg(test)]
extern crate self as wmr_fast;
// Hostile values through validation and step: a module of the unit tests, so that `cargo test`
// compiles the crate once (see Cargo.toml).
#[cfg(test)]
#[path = "../tests/validation.rs"]
mod validation;

pub use control::{Gains, Law};
pub use engine::simulate;
pub use error::{Result, WmrError};
pub use reference::Reference;
pub use robot::Robot;
pub use rollout::{Batch, Config, Criteria, Noise, Outcome, Simulation};
