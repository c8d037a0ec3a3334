//! One model's generation context: what the emission stages remember between that model's
//! kernels, passed explicitly (no thread-local state).
//!
//! The stages stay pure functions of their inputs; the session only memoizes them:
//! - the trigonometric normal form of each distinct expression ([`trig::normalize`]): a fused
//!   kernel repeats its parts' outputs, and several kernels share outputs;
//! - each lowered kernel ([`crate::emit::lower_kernel`]), keyed by its expressions and argument
//!   names: the form choice lowers every candidate to count its operations, and the emitter
//!   lowers the chosen one again.
//!
//! The symbolic derivation's memo (chart solutions shared between kernels) belongs to the
//! [`Model`] itself (`derive::cache_hits`), since it is a function of the model alone.

use std::collections::HashMap;

use symbolica::atom::Atom;

use crate::derive::KernelIr;
use crate::emit::{EmitError, Lowered, Lowerings};
use crate::model::{Model, Namespace};
use crate::trig;

/// The generation context of one model (see the module docs).
pub struct Session {
    namespace: Namespace,
    normal_forms: HashMap<Atom, Atom>,
    /// The lowering's memo (the emitter's own type; [`Session::lowerings`] lends it to
    /// [`crate::emit::emit_model`]).
    lowered: Lowerings,
}

impl Session {
    /// A fresh context for `model`: its namespace, nothing remembered.
    pub fn new(model: &Model) -> Self {
        Session {
            namespace: model.namespace.clone(),
            normal_forms: HashMap::new(),
            lowered: Lowerings::default(),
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

    /// [`crate::emit::lower_kernel`], remembered per expressions and argument names.
    pub fn lower(&mut self, k: &KernelIr) -> Result<Lowered, EmitError> {
        self.lowered.lower(&self.namespace, k)
    }

    /// The lowering's memo, for [`crate::emit::emit_model`].
    pub fn lowerings(&mut self) -> &mut Lowerings {
        &mut self.lowered
    }
}
