//! The co-simulation runner: SSP/SSD parsing, safe unpacking, FMU loading (libloading), the
//! master algorithm and results.

pub mod archive;
pub mod exchange;
pub mod fmu;
pub mod master;
pub mod ssd;
