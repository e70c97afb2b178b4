//! Logging through the host's callback, with the categories of the modelDescription.
//!
//! Errors are always reported (an error without its reason is useless to the host); warnings,
//! events and debug messages only when their category is enabled by `loggingOn` at
//! instantiation or by `fmi2SetDebugLogging`.

use crate::model::Log;
use fmi_sys::fmi2::*;
use std::collections::BTreeSet;
use std::ffi::CString;

pub const CAT_EVENTS: usize = 0;
pub const CAT_WARNING: usize = 1;
pub const CAT_ERROR: usize = 2;
pub const CAT_ALL: usize = 3;
/// The categories every modelDescription of this crate declares, in this order.
pub const CATEGORIES: [&str; 4] = ["logEvents", "logStatusWarning", "logStatusError", "logAll"];

pub struct Logger {
    callback: fmi2CallbackLogger,
    environment: fmi2ComponentEnvironment,
    instance_name: CString,
    enabled: [bool; 4],
    warned: BTreeSet<&'static str>,
    /// Set when a warning was logged during the current FMI call, so it can return fmi2Warning.
    pub warned_in_call: bool,
    /// Messages are also kept here (bounded) so tests can inspect them without a C callback.
    pub history: Vec<(fmi2Status, String)>,
}

const HISTORY_LIMIT: usize = 256;

impl Logger {
    pub fn new(
        callback: fmi2CallbackLogger,
        environment: fmi2ComponentEnvironment,
        instance_name: &str,
        logging_on: bool,
    ) -> Logger {
        Logger {
            callback,
            environment,
            instance_name: CString::new(instance_name.replace('\0', " ")).unwrap_or_default(),
            enabled: [logging_on; 4],
            warned: BTreeSet::new(),
            warned_in_call: false,
            history: Vec::new(),
        }
    }

    /// `fmi2SetDebugLogging`: an empty list switches every category.
    pub fn set_debug_logging(&mut self, on: bool, categories: &[String]) -> Result<(), String> {
        if categories.is_empty() {
            self.enabled = [on; 4];
            return Ok(());
        }
        for c in categories {
            match CATEGORIES.iter().position(|k| k == c) {
                Some(i) => self.enabled[i] = on,
                None => {
                    return Err(format!(
                        "unknown log category '{c}'; this FMU declares {}",
                        CATEGORIES.join(", ")
                    ))
                }
            }
        }
        Ok(())
    }

    pub fn is_enabled(&self, category: usize) -> bool {
        self.enabled[category] || self.enabled[CAT_ALL]
    }

    pub fn log(&mut self, status: fmi2Status, category: usize, message: &str) {
        let always = status == fmi2Status_fmi2Error || status == fmi2Status_fmi2Fatal;
        if !(always || self.is_enabled(category)) {
            return;
        }
        if status == fmi2Status_fmi2Warning {
            // FMI: fmi2Warning means the logger was called with the explanation.
            self.warned_in_call = true;
        }
        if self.history.len() < HISTORY_LIMIT {
            self.history.push((status, message.to_string()));
        }
        if let Some(cb) = self.callback {
            let cat = CString::new(CATEGORIES[category]).unwrap_or_default();
            let msg = CString::new(message.replace('\0', " ")).unwrap_or_default();
            // The message goes through "%s" so that a '%' in it is never read as a format.
            unsafe {
                cb(
                    self.environment,
                    self.instance_name.as_ptr(),
                    status,
                    cat.as_ptr(),
                    c"%s".as_ptr(),
                    msg.as_ptr(),
                );
            }
        }
    }

    pub fn error(&mut self, message: &str) {
        self.log(fmi2Status_fmi2Error, CAT_ERROR, message);
    }
    pub fn warning(&mut self, message: &str) {
        self.log(fmi2Status_fmi2Warning, CAT_WARNING, message);
    }
    pub fn clear_warned(&mut self) {
        self.warned.clear();
    }
}

impl Log for Logger {
    fn warn_once(&mut self, key: &'static str, message: &str) {
        // A warning nobody could see does not use up its "once".
        if self.is_enabled(CAT_WARNING) && self.warned.insert(key) {
            self.warning(message);
        }
    }
    fn event(&mut self, message: &str) {
        self.log(fmi2Status_fmi2OK, CAT_EVENTS, message);
    }
    fn debug(&mut self, message: &str) {
        self.log(fmi2Status_fmi2OK, CAT_ALL, message);
    }
}
