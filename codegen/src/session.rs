//! One model's generation context: what the emission stages remember between that model's
//! kernels, passed explicitly (no thread-local state).
//!
//! The stages stay pure functions of their inputs; the session only memoizes them:
//! - the trigonometric normal form of each distinct expression ([`trig::normalize`]): a fused
//!   kernel repeats its parts' outputs, and several kernels share outputs;
//! - each lowered kernel ([`emit::lower_kernel`]), keyed by its expressions and argument
//!   names: the form choice lowers every candidate to count its operations, and the emitter
//!   lowers the chosen one again.
//!
//! The symbolic derivation's memo (chart solutions shared between kernels) belongs to the
//! [`Model`] itself (`derive::cache_hits`), since it is a function of the model alone.

use std::collections::HashMap;

use symbolica::atom::Atom;

use crate::derive::KernelIr;
use crate::emit::{self, EmitError, Lowered};
use crate::model::{Model, Namespace};
use crate::trig;

/// Expressions and argument names of a lowered kernel: all that its lowering depends on.
type LoweringKey = (Vec<Atom>, Vec<String>);

/// The generation context of one model (see the module docs).
pub struct Session {
    namespace: Namespace,
    normal_forms: HashMap<Atom, Atom>,
    lowered: HashMap<LoweringKey, Lowered>,
}

impl Session {
    /// A fresh context for `model`: its namespace, nothing remembered.
    pub fn new(model: &Model) -> Self {
        Session {
            namespace: model.namespace.clone(),
            normal_forms: HashMap::new(),
            lowered: HashMap::new(),
        }
    }

    /// The namespace of the model's symbols.
    pub fn namespace(&self) -> &Namespace {
        &self.namespace
    }

    /// [`trig::normalize`], remembered: the same result, computed once per distinct expression.
    pub fn normalize(&mut self, e: &Atom) -> Atom {
        if let Some(n) = self.normal_forms.get(e) {
            return n.clone();
        }
        let n = trig::normalize(e);
        self.normal_forms.insert(e.clone(), n.clone());
        n
    }

    /// [`emit::lower_kernel`], remembered per expressions and argument names.
    pub fn lower(&mut self, k: &KernelIr) -> Result<Lowered, EmitError> {
        let key: LoweringKey = (
            k.exprs.clone(),
            k.args.iter().map(|a| a.name.clone()).collect(),
        );
        if let Some(l) = self.lowered.get(&key) {
            return Ok(l.clone());
        }
        let l = emit::lower_kernel(&self.namespace, k)?;
        self.lowered.insert(key, l.clone());
        Ok(l)
    }
}
