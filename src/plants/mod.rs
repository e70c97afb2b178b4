//! Whole-vehicle plants composed from `crate::components`, still free of FMI types.
pub mod parallel_hev;
pub mod power_split_bus;
