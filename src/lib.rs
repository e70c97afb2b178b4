//! hevfmu: hybrid-electric vehicle plant and controller models as FMI 2.0 co-simulation FMUs.
//!
//! Layout: `components/` pure physics; `models/` one file per FMU wiring variables to
//! components; `fmi2/` the only FFI code; `packaging` writes `.fmu` archives.
pub mod components;
pub mod fmi2;
pub mod model;
pub mod models;
pub mod packaging;
pub mod runner;
