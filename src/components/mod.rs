//! Pure physics: no FFI, no FMI types. Each component is unit-tested against hand calculations.
pub mod diesel_mve;
pub mod engine_ann;
pub mod mg_table;
pub mod planetary;
