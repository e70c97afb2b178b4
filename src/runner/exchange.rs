//! Batched data exchange between FMUs: every connection's source value lives in one slot; reads
//! and writes are grouped per FMU and type so each exchange is one fmi2Get/Set call per FMU and
//! type, not one per connection (the FFI calls, not the copying, are what costs).
//!
//! A batch of inputs whose values are all bit-identical to what was last set is not set again:
//! an FMU keeps its inputs until they are set (FMI 2.0, section 2.1.7), so the call would change
//! nothing. Gear and engine-on signals, and every input while the car stands, mostly repeat.

use super::fmu::{CallError, Fmu, VarType};

/// One batched call: value references of one FMU and type, and the slot of each value.
#[derive(Clone, Debug, Default)]
struct Batch {
    vrs: Vec<u32>,
    slots: Vec<usize>,
    /// Writes only: the values last set (Real or Integer/Boolean), once `set_once` is true.
    last_f: Vec<f64>,
    last_i: Vec<i32>,
    set_once: bool,
    /// Reads only: the first slot when the slots are consecutive (`slots[k] = first + k`), so
    /// the values can be fetched straight into them without a copy through scratch.
    consecutive_from: Option<usize>,
}

impl Batch {
    fn find_consecutive(&mut self) {
        self.consecutive_from = self
            .slots
            .first()
            .copied()
            .filter(|&s0| self.slots.iter().enumerate().all(|(k, &s)| s == s0 + k));
    }
}

#[derive(Clone, Debug, Default)]
struct Plan {
    real: Batch,
    int: Batch,
    boolean: Batch,
}

pub struct Exchange {
    reals: Vec<f64>,
    ints: Vec<i32>,
    /// Per FMU: the outputs it feeds (read after it steps).
    reads: Vec<Plan>,
    /// Per FMU: its connected inputs (written before it steps).
    writes: Vec<Plan>,
    /// Per FMU: recorded variables, and where each goes in the row.
    records: Vec<Plan>,
    /// Per FMU: the recorded variables that are not connection sources (`record` fetches only
    /// these; the rest are the values `read_from` already fetched after the FMU's step).
    records_unconnected: Vec<Plan>,
    /// Recorded columns that are connection sources: (column, slot), Real and Integer/Boolean
    /// slots apart.
    records_from_reals: Vec<(usize, usize)>,
    records_from_ints: Vec<(usize, usize)>,
    /// Whether any FMU has recorded variables in `records_unconnected`.
    any_unconnected: bool,
    /// Recorded row (reals and integers alike as f64), in column order.
    pub row: Vec<f64>,
    scratch_f: Vec<f64>,
    scratch_i: Vec<i32>,
}

/// A source (fmu, vr, type) and a target (fmu, vr).
pub struct LinkSpec {
    pub from: usize,
    pub from_vr: u32,
    pub to: usize,
    pub to_vr: u32,
    pub ty: VarType,
}

impl Exchange {
    pub fn new(n_fmus: usize, links: &[LinkSpec], columns: &[(usize, u32, VarType)]) -> Exchange {
        let mut sources: Vec<(usize, u32, VarType)> = Vec::new();
        let mut reads = vec![Plan::default(); n_fmus];
        let mut writes = vec![Plan::default(); n_fmus];
        let mut n_real = 0;
        let mut n_int = 0;
        let mut source_slot = Vec::new();
        for l in links {
            let key = (l.from, l.from_vr, l.ty);
            let slot = match sources.iter().position(|s| *s == key) {
                Some(k) => source_slot[k],
                None => {
                    let slot = if l.ty == VarType::Real {
                        n_real += 1;
                        n_real - 1
                    } else {
                        n_int += 1;
                        n_int - 1
                    };
                    sources.push(key);
                    source_slot.push(slot);
                    let b = batch_of(&mut reads[l.from], l.ty);
                    b.vrs.push(l.from_vr);
                    b.slots.push(slot);
                    slot
                }
            };
            let b = batch_of(&mut writes[l.to], l.ty);
            b.vrs.push(l.to_vr);
            b.slots.push(slot);
        }
        for p in reads.iter_mut() {
            for b in [&mut p.real, &mut p.int, &mut p.boolean] {
                b.find_consecutive();
            }
        }
        for p in writes.iter_mut() {
            p.real.last_f = vec![0.0; p.real.vrs.len()];
            p.int.last_i = vec![0; p.int.vrs.len()];
            p.boolean.last_i = vec![0; p.boolean.vrs.len()];
        }
        let mut records = vec![Plan::default(); n_fmus];
        let mut records_unconnected = vec![Plan::default(); n_fmus];
        let mut records_from_reals = Vec::new();
        let mut records_from_ints = Vec::new();
        for (col, &(i, vr, ty)) in columns.iter().enumerate() {
            let b = batch_of(&mut records[i], ty);
            b.vrs.push(vr);
            b.slots.push(col);
            match sources.iter().position(|s| *s == (i, vr, ty)) {
                Some(k) if ty == VarType::Real => records_from_reals.push((col, source_slot[k])),
                Some(k) => records_from_ints.push((col, source_slot[k])),
                None => {
                    let b = batch_of(&mut records_unconnected[i], ty);
                    b.vrs.push(vr);
                    b.slots.push(col);
                }
            }
        }
        let widest = reads
            .iter()
            .chain(&writes)
            .chain(&records)
            .flat_map(|p| [p.real.vrs.len(), p.int.vrs.len(), p.boolean.vrs.len()])
            .max()
            .unwrap_or(0);
        let any_unconnected = records_unconnected
            .iter()
            .any(|p| !(p.real.vrs.is_empty() && p.int.vrs.is_empty() && p.boolean.vrs.is_empty()));
        Exchange {
            reals: vec![0.0; n_real],
            ints: vec![0; n_int],
            reads,
            writes,
            records,
            records_unconnected,
            any_unconnected,
            records_from_reals,
            records_from_ints,
            row: vec![0.0; columns.len()],
            scratch_f: vec![0.0; widest],
            scratch_i: vec![0; widest],
        }
    }

    /// Read the outputs of FMU `i` that feed connections.
    pub fn read_from(&mut self, fmus: &[Fmu], i: usize) -> Result<(), CallError> {
        let p = &self.reads[i];
        let f = &fmus[i];
        let n = p.real.vrs.len();
        if let Some(s0) = p.real.consecutive_from {
            f.get_real(&p.real.vrs, &mut self.reals[s0..s0 + n])?;
        } else if n > 0 {
            let buf = &mut self.scratch_f[..n];
            f.get_real(&p.real.vrs, buf)?;
            for (&s, &x) in p.real.slots.iter().zip(buf.iter()) {
                self.reals[s] = x;
            }
        }
        read_ints(&p.int, f, false, &mut self.ints, &mut self.scratch_i)?;
        read_ints(&p.boolean, f, true, &mut self.ints, &mut self.scratch_i)
    }

    /// Write the connected inputs of FMU `j` from the latest source values (a batch that
    /// repeats the values last set is skipped).
    pub fn write_to(&mut self, fmus: &mut [Fmu], j: usize) -> Result<(), CallError> {
        let p = &mut self.writes[j];
        let f = &mut fmus[j];
        let b = &mut p.real;
        if !b.vrs.is_empty() {
            // Bit patterns, not values: a NaN or a signed zero that changed is set again.
            let mut changed = !b.set_once;
            for (&s, last) in b.slots.iter().zip(b.last_f.iter_mut()) {
                let x = self.reals[s];
                changed |= x.to_bits() != last.to_bits();
                *last = x;
            }
            if changed {
                f.set_real(&b.vrs, &b.last_f)?;
                b.set_once = true;
            }
        }
        write_ints(&mut p.int, f, false, &self.ints)?;
        write_ints(&mut p.boolean, f, true, &self.ints)
    }

    /// Read every recorded variable into `row` from the FMUs (before the first step: in
    /// Jacobi mode the connection slots are not filled yet).
    pub fn record_all(&mut self, fmus: &[Fmu]) -> Result<(), CallError> {
        Self::fetch(
            &self.records,
            fmus,
            &mut self.row,
            &mut self.scratch_f,
            &mut self.scratch_i,
        )
    }

    /// Fill `row` after a communication step, once every FMU has stepped and its connected
    /// outputs have been read: those are copied from their slots (nothing has been set on that
    /// FMU since, so fetching them again would return the same values), the rest are fetched.
    pub fn record(&mut self, fmus: &[Fmu]) -> Result<(), CallError> {
        for &(col, slot) in &self.records_from_reals {
            self.row[col] = self.reals[slot];
        }
        for &(col, slot) in &self.records_from_ints {
            self.row[col] = self.ints[slot] as f64;
        }
        if !self.any_unconnected {
            return Ok(());
        }
        Self::fetch(
            &self.records_unconnected,
            fmus,
            &mut self.row,
            &mut self.scratch_f,
            &mut self.scratch_i,
        )
    }

    fn fetch(
        plans: &[Plan],
        fmus: &[Fmu],
        row: &mut [f64],
        scratch_f: &mut [f64],
        scratch_i: &mut [i32],
    ) -> Result<(), CallError> {
        for (i, p) in plans.iter().enumerate() {
            let f = &fmus[i];
            if !p.real.vrs.is_empty() {
                let buf = &mut scratch_f[..p.real.vrs.len()];
                f.get_real(&p.real.vrs, buf)?;
                for (k, &c) in p.real.slots.iter().enumerate() {
                    row[c] = buf[k];
                }
            }
            for (b, boolean) in [(&p.int, false), (&p.boolean, true)] {
                if b.vrs.is_empty() {
                    continue;
                }
                let buf = &mut scratch_i[..b.vrs.len()];
                if boolean {
                    f.get_boolean(&b.vrs, buf)?;
                } else {
                    f.get_integer(&b.vrs, buf)?;
                }
                for (k, &c) in b.slots.iter().enumerate() {
                    row[c] = buf[k] as f64;
                }
            }
        }
        Ok(())
    }
}

/// The Integer or Boolean outputs of `b` from `f` into their slots of `ints`.
#[inline]
fn read_ints(
    b: &Batch,
    f: &Fmu,
    boolean: bool,
    ints: &mut [i32],
    scratch: &mut [i32],
) -> Result<(), CallError> {
    let n = b.vrs.len();
    if n == 0 {
        return Ok(());
    }
    let (buf, copy) = match b.consecutive_from {
        Some(s0) => (&mut ints[s0..s0 + n], false),
        None => (&mut scratch[..n], true),
    };
    if boolean {
        f.get_boolean(&b.vrs, buf)?;
    } else {
        f.get_integer(&b.vrs, buf)?;
    }
    if copy {
        for (&s, &x) in b.slots.iter().zip(scratch.iter()) {
            ints[s] = x;
        }
    }
    Ok(())
}

/// Set the Integer or Boolean inputs of `b` on `f` from `ints`, unless they repeat the last set.
#[inline]
fn write_ints(b: &mut Batch, f: &mut Fmu, boolean: bool, ints: &[i32]) -> Result<(), CallError> {
    if b.vrs.is_empty() {
        return Ok(());
    }
    let mut changed = !b.set_once;
    for (&s, last) in b.slots.iter().zip(b.last_i.iter_mut()) {
        let x = ints[s];
        changed |= x != *last;
        *last = x;
    }
    if changed {
        if boolean {
            f.set_boolean(&b.vrs, &b.last_i)?;
        } else {
            f.set_integer(&b.vrs, &b.last_i)?;
        }
        b.set_once = true;
    }
    Ok(())
}

fn batch_of(p: &mut Plan, ty: VarType) -> &mut Batch {
    match ty {
        VarType::Real => &mut p.real,
        VarType::Integer => &mut p.int,
        // Strings are never connected or recorded (refused when the system is loaded).
        VarType::Boolean | VarType::String => &mut p.boolean,
    }
}
