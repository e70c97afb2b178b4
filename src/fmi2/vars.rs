//! Variable metadata (generated from the XML by build.rs) and the typed value store.

use serde::{Deserialize, Serialize};
use std::ops::{Index, IndexMut};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Real,
    Integer,
    Boolean,
    String,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Causality {
    Parameter,
    CalculatedParameter,
    Input,
    Output,
    Local,
    Independent,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variability {
    Constant,
    Fixed,
    Tunable,
    Discrete,
    Continuous,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Initial {
    Exact,
    Approx,
    Calculated,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Start {
    None,
    Real(f64),
    Integer(i32),
    Boolean(bool),
    String(&'static str),
}

/// One row of the generated variable table.
#[derive(Debug)]
pub struct VariableInfo {
    pub name: &'static str,
    pub value_reference: u32,
    pub kind: Kind,
    pub is_enumeration: bool,
    /// Index into the store vector of this variable's kind.
    pub slot: usize,
    pub causality: Causality,
    pub variability: Variability,
    pub initial: Option<Initial>,
    pub start: Start,
    pub unit: Option<&'static str>,
    pub min: Option<f64>,
    pub max: Option<f64>,
    pub description: &'static str,
}

impl VariableInfo {
    /// Whether the variable carries a value the host may set before initialization ends
    /// (FMI 2.0 section 4.2.4: variables with initial = exact/approx, and inputs).
    pub fn settable_before_init(&self) -> bool {
        self.variability != Variability::Constant
            && (self.causality == Causality::Input
                || matches!(self.initial, Some(Initial::Exact) | Some(Initial::Approx))
                || self.causality == Causality::Parameter)
    }
    /// Settable between communication steps: inputs and tunable parameters.
    pub fn settable_between_steps(&self) -> bool {
        self.causality == Causality::Input
            || (self.causality == Causality::Parameter && self.variability == Variability::Tunable)
    }
    /// Read by the model (parameters and inputs), as opposed to computed by it.
    pub fn is_model_input(&self) -> bool {
        matches!(self.causality, Causality::Parameter | Causality::Input)
    }
}

/// One entry of a model's effect catalogue (`VendorAnnotations/Tool[@name="hevfmu"]/Effects`):
/// a physical effect the plant can switch on with the Boolean parameter `flag`.
#[derive(Debug)]
pub struct EffectInfo {
    pub name: &'static str,
    /// The Boolean parameter `effect_<name>` that switches it on.
    pub flag: &'static str,
    /// Real parameters a fit of this effect may adjust.
    pub parameters: &'static [&'static str],
    /// Outputs the effect mainly acts on.
    pub signals: &'static [&'static str],
    pub description: &'static str,
}

/// A named configuration: which effects are on (e.g. the paper's model).
#[derive(Debug)]
pub struct PresetInfo {
    pub name: &'static str,
    pub effects: &'static [&'static str],
}

/// Everything the FMI layer needs to know about one model, generated from its XML.
#[derive(Debug)]
pub struct ModelInfo {
    pub model_name: &'static str,
    pub model_identifier: &'static str,
    pub guid: &'static str,
    pub model_description_xml: &'static str,
    pub variables: &'static [VariableInfo],
    pub log_categories: &'static [&'static str],
    pub n_real: usize,
    /// The Real variables the model computes (outputs, locals, calculated parameters) have
    /// the slots `0..n_computed_real`; parameters and inputs come after them.
    pub n_computed_real: usize,
    pub n_integer: usize,
    pub n_boolean: usize,
    pub n_string: usize,
    /// The effect catalogue of the model (empty when it declares none).
    pub effects: &'static [EffectInfo],
    pub presets: &'static [PresetInfo],
}

impl ModelInfo {
    pub fn variable_by_vr(&self, vr: u32) -> Option<&'static VariableInfo> {
        // Tables are small (< a few hundred rows) and value references are dense and sorted in
        // the XML, so try the direct index before scanning.
        let vars = self.variables;
        if let Some(v) = vars.get(vr.wrapping_sub(1) as usize) {
            if v.value_reference == vr {
                return Some(v);
            }
        }
        vars.iter().find(|v| v.value_reference == vr)
    }
    pub fn variable_by_name(&self, name: &str) -> Option<&'static VariableInfo> {
        self.variables.iter().find(|v| v.name == name)
    }
    pub fn effect(&self, name: &str) -> Option<&'static EffectInfo> {
        self.effects.iter().find(|e| e.name == name)
    }
    pub fn preset(&self, name: &str) -> Option<&'static PresetInfo> {
        self.presets.iter().find(|p| p.name == name)
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RealVar(pub usize);
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct IntegerVar(pub usize);
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BooleanVar(pub usize);
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StringVar(pub usize);

/// Values of all variables of one instance, by kind and slot. Models read parameters and inputs
/// and write outputs through the typed handles generated from the XML.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Store {
    pub real: Vec<f64>,
    pub integer: Vec<i32>,
    pub boolean: Vec<bool>,
    pub string: Vec<String>,
    #[cfg(test)]
    #[serde(skip)]
    pub audit: audit::Audit,
}

impl Store {
    /// A store holding the start values of every variable (calculated ones start at zero).
    pub fn with_start_values(info: &ModelInfo) -> Store {
        let mut s = Store {
            real: vec![0.0; info.n_real],
            integer: vec![0; info.n_integer],
            boolean: vec![false; info.n_boolean],
            string: vec![String::new(); info.n_string],
            #[cfg(test)]
            audit: audit::Audit::new(info),
        };
        for v in info.variables {
            match v.start {
                Start::None => {}
                Start::Real(x) => s.real[v.slot] = x,
                Start::Integer(x) => s.integer[v.slot] = x,
                Start::Boolean(x) => s.boolean[v.slot] = x,
                Start::String(x) => s.string[v.slot] = x.to_string(),
            }
        }
        s
    }
    /// Asserts that the store holds `n_real`, `n_integer` and `n_boolean` values, which it
    /// always does for its model (the store is built from the model's table, and a
    /// deserialized one is checked). Called with the model's generated `N_*` constants before
    /// a run of writes through handles, it lets the optimiser drop the bounds check of each
    /// of them: one test instead of one per value, and no spilling of the values to the stack
    /// to keep the possible panics in program order.
    #[inline(always)]
    pub fn assert_sizes(&self, n_real: usize, n_integer: usize, n_boolean: usize) {
        assert!(
            self.real.len() >= n_real
                && self.integer.len() >= n_integer
                && self.boolean.len() >= n_boolean,
            "the value store does not fit the model"
        );
    }
    pub fn str(&self, v: StringVar) -> &str {
        #[cfg(test)]
        self.audit.read(Kind::String, v.0);
        &self.string[v.0]
    }
    pub fn set_str(&mut self, v: StringVar, value: &str) {
        #[cfg(test)]
        self.audit.write(Kind::String, v.0);
        value.clone_into(&mut self.string[v.0]);
    }
    /// Test support: set a Real or Boolean (non-zero = true) variable by name.
    #[cfg(test)]
    pub fn set_number_by_name(&mut self, info: &ModelInfo, name: &str, x: f64) {
        let var = info
            .variable_by_name(name)
            .unwrap_or_else(|| panic!("no variable {name}"));
        match var.kind {
            Kind::Real => self.real[var.slot] = x,
            Kind::Boolean => self.boolean[var.slot] = x != 0.0,
            k => panic!("{name}: {k:?} is neither Real nor Boolean"),
        }
    }
}

macro_rules! store_index {
    ($handle:ty, $field:ident, $t:ty, $kind:expr) => {
        impl Index<$handle> for Store {
            type Output = $t;
            #[inline]
            fn index(&self, h: $handle) -> &$t {
                #[cfg(test)]
                self.audit.read($kind, h.0);
                &self.$field[h.0]
            }
        }
        impl IndexMut<$handle> for Store {
            #[inline]
            fn index_mut(&mut self, h: $handle) -> &mut $t {
                #[cfg(test)]
                self.audit.write($kind, h.0);
                &mut self.$field[h.0]
            }
        }
    };
}
store_index!(RealVar, real, f64, Kind::Real);
store_index!(IntegerVar, integer, i32, Kind::Integer);
store_index!(BooleanVar, boolean, bool, Kind::Boolean);

#[cfg(test)]
pub mod audit {
    //! Records which slots a model reads and writes, so a test can prove that every variable of
    //! the XML is handled by the model.
    use super::{Kind, ModelInfo};
    use std::cell::RefCell;

    #[derive(Clone, Debug, Default, PartialEq)]
    pub struct Audit {
        pub reads: RefCell<Vec<(Kind, usize)>>,
        pub writes: RefCell<Vec<(Kind, usize)>>,
    }
    impl Audit {
        pub fn new(_info: &ModelInfo) -> Audit {
            Audit::default()
        }
        pub fn read(&self, k: Kind, slot: usize) {
            let mut r = self.reads.borrow_mut();
            if !r.contains(&(k, slot)) {
                r.push((k, slot));
            }
        }
        pub fn write(&self, k: Kind, slot: usize) {
            let mut w = self.writes.borrow_mut();
            if !w.contains(&(k, slot)) {
                w.push((k, slot));
            }
        }
    }
}
