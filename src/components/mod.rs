//! Pure physics: no FFI, no FMI types. Each component is unit-tested against hand calculations.
pub mod battery;
pub mod body;
pub mod brake;
pub mod clutch;
pub mod dc_motor;
pub mod diesel_mve;
pub mod drive_cycle;
pub mod engine_ann;
pub mod engine_map;
pub mod gearbox;
pub mod interp;
pub mod mg_table;
pub mod planetary;
pub mod step_cache;
pub mod traction;
pub mod vehicle_body;
