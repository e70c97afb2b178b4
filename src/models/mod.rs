//! One file per FMU: maps the variables of its XML to components and wires them.

pub mod driver;
pub mod parallel_hev;
pub mod parallel_hev_pms;
pub mod power_split_bus;
pub mod power_split_controller;
pub mod vehicle_body;

use crate::fmi2::instance::{new_slave, SlaveOps};
use crate::fmi2::vars::ModelInfo;
use crate::model::{Model, Resources};

/// What the FMI layer and the packager need to know about one model.
pub struct Entry {
    pub info: fn() -> &'static ModelInfo,
    pub new_slave: fn(&Resources) -> Result<Box<dyn SlaveOps>, String>,
    pub resource_files: fn() -> Vec<(&'static str, &'static [u8])>,
    pub documentation: fn() -> &'static str,
    pub audit_scenarios: fn() -> Vec<Vec<(&'static str, f64)>>,
}

const fn entry<M: Model>() -> Entry {
    Entry {
        info: M::info,
        new_slave: new_slave::<M>,
        resource_files: M::resource_files,
        documentation: M::documentation,
        audit_scenarios: M::audit_scenarios,
    }
}

/// Every model this library provides; fmi2Instantiate picks one by GUID.
pub static REGISTRY: &[Entry] = &[
    entry::<vehicle_body::VehicleBody>(),
    entry::<driver::Driver>(),
    entry::<parallel_hev_pms::ParallelHevPms>(),
    entry::<parallel_hev::ParallelHev>(),
    entry::<power_split_bus::PowerSplitBus>(),
    entry::<power_split_controller::PowerSplitController>(),
];

pub fn find_by_guid(guid: &str) -> Option<&'static Entry> {
    REGISTRY.iter().find(|e| (e.info)().guid == guid)
}

pub fn find_by_name(name: &str) -> Option<&'static Entry> {
    REGISTRY.iter().find(|e| (e.info)().model_name == name)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fmi2::vars::{Causality, Kind, Start, Store};
    use crate::model::NullLog;

    /// Every variable of every XML is handled by its model: parameters and inputs are read,
    /// outputs are written, over the model's audit scenarios.
    #[test]
    fn every_xml_variable_is_handled_by_its_model() {
        for e in REGISTRY {
            let info = (e.info)();
            let res = Resources::embedded(&(e.resource_files)());
            let mut reads = Vec::new();
            let mut writes = Vec::new();
            let scenarios = (e.audit_scenarios)();
            for scenario in scenarios {
                let mut slave = (e.new_slave)(&res).expect("instantiate");
                let mut log = NullLog::default();
                for (name, value) in &scenario {
                    let v = info
                        .variable_by_name(name)
                        .expect("scenario names a variable");
                    let s = slave.store_mut();
                    match v.kind {
                        Kind::Real => s.real[v.slot] = *value,
                        Kind::Integer => s.integer[v.slot] = *value as i32,
                        Kind::Boolean => s.boolean[v.slot] = *value != 0.0,
                        Kind::String => {}
                    }
                }
                slave.initialize(&mut log).expect("initialize");
                let h = slave.max_internal_step_s();
                for i in 0..200 {
                    slave.step(i as f64 * h, h, &mut log).expect("step");
                }
                slave.update_outputs(&mut log);
                let st: &Store = slave.store();
                reads.extend(st.audit.reads.borrow().iter().copied());
                writes.extend(st.audit.writes.borrow().iter().copied());
            }
            for v in info.variables {
                let key = (v.kind, v.slot);
                if v.is_model_input() {
                    assert!(
                        reads.contains(&key),
                        "{}: `{}` is never read by the model",
                        info.model_name,
                        v.name
                    );
                    // fmi2DoStep scans only the computed variables for NaN and infinity
                    // (`Instance::first_non_finite`): that is sound only while the model
                    // never writes a parameter or input.
                    assert!(
                        !writes.contains(&key),
                        "{}: `{}` is a {:?} but the model writes it",
                        info.model_name,
                        v.name,
                        v.causality
                    );
                } else if matches!(v.causality, Causality::Output | Causality::Local) {
                    assert!(
                        writes.contains(&key),
                        "{}: `{}` is never written by the model",
                        info.model_name,
                        v.name
                    );
                }
            }
        }
    }

    #[test]
    fn start_values_respect_declared_ranges() {
        for e in REGISTRY {
            let info = (e.info)();
            for v in info.variables {
                let x = match v.start {
                    Start::Real(x) => x,
                    Start::Integer(i) => i as f64,
                    _ => continue,
                };
                assert!(
                    v.min.map(|m| x >= m).unwrap_or(true),
                    "{}: start below min",
                    v.name
                );
                assert!(
                    v.max.map(|m| x <= m).unwrap_or(true),
                    "{}: start above max",
                    v.name
                );
            }
        }
    }
}
