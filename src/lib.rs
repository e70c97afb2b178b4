//! hevfmu: hybrid-electric vehicle plant and controller models as FMI 2.0 co-simulation FMUs.
//!
//! Layout: `components/` pure physics; `plants/` pure-Rust plants composing components;
//! `models/` one file per FMU wiring variables to components; `fmi2/` the only FFI code;
//! `packaging` writes `.fmu` archives; `runner/` hosts FMUs and co-simulates SSP systems;
//! `ann/` trains the data-driven engine model; `studies/` reproduces the papers' results;
//! `analysis/` compares models with measurements and `report/` renders HTML reports.
pub mod analysis;
pub mod ann;
pub mod bench;
pub mod components;
pub mod effects;
pub mod fmi2;
pub mod model;
pub mod models;
pub mod packaging;
pub mod plants;
pub mod plot;
pub mod report;
pub mod runner;
pub mod studies;
