//! Model against measurements: reading measurement files, error metrics, the windows where the
//! model fails, and the `compare` workflow tying them to a simulation.

pub mod compare;
pub mod diagnose;
pub mod lone;
pub mod measurements;
pub mod metrics;
pub mod progress;
pub mod sensor;
pub mod stats;
pub mod sweep;
pub mod synth;
pub mod windows;
