//! Training and evaluation of the full-time ANN engine dynamic model (AEDM).
//!
//! * [`dataset`]: the cycle/part sample format and its CSV reader/writer.
//! * [`mod@train`]: Levenberg-Marquardt training as MATLAB's `trainlm`, hidden-neuron sweep, evaluation.
//! * [`cli`]: path-in, report-out helpers for the command-line front end.
//! * [`engine_cmd`]: `hevfmu engine generate|train|evaluate` with the shipped defaults.
pub mod cli;
pub mod dataset;
pub mod engine_cmd;
pub mod rng;
pub mod train;

pub use dataset::{read_dataset_csv, write_dataset_csv, Sample, Segment};
pub use train::{
    evaluate, mse_and_r, sweep, train, ErrorStats, EvalReport, SweepPoint, TrainOptions,
    TrainReport,
};

#[cfg(test)]
mod claim_tests;
