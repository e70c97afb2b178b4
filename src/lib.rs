//! hevfmu: hybrid-electric vehicle plant and controller models as FMI 2.0 co-simulation FMUs.
pub mod ann;
pub mod components;
