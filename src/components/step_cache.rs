//! Factors that depend only on the step size and a few parameters (exponentials of a time
//! constant over the step), kept for the last key they were computed for. A plant steps with
//! one fixed internal step, so after the first step these cost a comparison instead of an
//! `exp` per component per step. (Also any other pure function of a key that is asked for
//! repeatedly with the same key.)
//!
//! The cache is not part of a component's state or parameters: cloning carries it along,
//! serialization skips it, and a fresh one simply recomputes on first use.

use std::cell::Cell;

#[derive(Clone, Debug)]
pub struct StepCache<K: Copy + PartialEq, T: Copy>(Cell<Option<(K, T)>>);

impl<K: Copy + PartialEq, T: Copy> Default for StepCache<K, T> {
    fn default() -> Self {
        Self(Cell::new(None))
    }
}

impl<K: Copy + PartialEq, T: Copy> StepCache<K, T> {
    /// The factors for `key`, computed by `compute` unless they were for the same key last time.
    #[inline]
    pub fn get(&self, key: K, compute: impl FnOnce() -> T) -> T {
        if let Some((k, v)) = self.0.get() {
            if k == key {
                return v;
            }
        }
        let v = compute();
        self.0.set(Some((key, v)));
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recomputes_only_when_the_key_changes() {
        let c: StepCache<f64, f64> = StepCache::default();
        let calls = Cell::new(0);
        let f = |x: f64| {
            calls.set(calls.get() + 1);
            (-x).exp()
        };
        assert_eq!(c.get(1e-3, || f(1e-3)), (-1e-3f64).exp());
        assert_eq!(c.get(1e-3, || f(1e-3)), (-1e-3f64).exp());
        assert_eq!(calls.get(), 1);
        assert_eq!(c.get(2e-3, || f(2e-3)), (-2e-3f64).exp());
        assert_eq!(calls.get(), 2);
        // A clone keeps the entry; a default one starts empty.
        let d = c.clone();
        d.get(2e-3, || f(2e-3));
        assert_eq!(calls.get(), 2);
    }
}
