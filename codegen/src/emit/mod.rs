//! Emission: kernel expressions -> symbolica's optimized instruction stream (CSE, Horner)
//! -> Rust tokens with `quote!` -> `syn` -> `prettyplease`.
//!
//! Three stages, one file each:
//! - `lowering`: one kernel's expressions to straight-line, single-assignment statements
//!   (with its operation count);
//! - `kernels`: a whole model's module: its `Params`, each kernel's typed function, its docs;
//! - `glue`: the `Model` trait implementation the runtime calls (the descriptor and the
//!   dispatch from slices to the typed kernels).

mod glue;
mod kernels;
mod lowering;

pub use glue::emit_runtime;
pub use kernels::emit_model;
pub use lowering::{lower_kernel, Lowerings};

use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};
use symbolica::atom::{Atom, AtomCore};
use symbolica::evaluate::{Instruction, OptimizationSettings, Slot};

use crate::derive::{ArgGroup, KernelIr};
use crate::model::{Model, Namespace};

/// Why code could not be emitted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EmitError {
    #[error("non-finite constant {0} in a kernel")]
    NonFinite(f64),
    #[error("building the evaluator: {0}")]
    Evaluator(String),
    #[error("sub-evaluators are not supported")]
    SubEvaluators,
    #[error("{0} read before it is written")]
    ReadBeforeWrite(String),
    #[error("instruction writes to {0}")]
    BadTarget(String),
    #[error("function `{name}` with {arity} arguments")]
    Arity { name: String, arity: usize },
    #[error("function `{0}` has no Rust lowering")]
    NoLowering(String),
    #[error("branching instruction {0}: kernels must be straight-line")]
    Branching(String),
    #[error("output `{0}` was never written")]
    NeverWritten(String),
    #[error("kernel `{kernel}`: {error}")]
    Kernel {
        kernel: String,
        #[source]
        error: Box<EmitError>,
    },
    #[error("generated code does not parse: {0}")]
    Parse(String),
    #[error("kernel `{kernel}` takes `{input}`, which the runtime cannot supply (it knows the coordinates, the velocities of chart `{chart}`, the prescribed accelerations and the platform's motion from runtime.platform_velocity)")]
    Unsuppliable {
        kernel: String,
        input: String,
        chart: String,
    },
    #[error("kernel `{kernel}` has no output `{output}`")]
    NoOutput { kernel: String, output: String },
}

/// Operation counts of one emitted kernel.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct OpCount {
    pub adds: usize,
    pub muls: usize,
    pub divs: usize,
    pub funcs: usize,
    pub pows: usize,
}

impl OpCount {
    pub fn total(&self) -> usize {
        self.adds + self.muls + self.divs + self.funcs + self.pows
    }
}

/// One kernel lowered to straight-line code.
#[derive(Clone)]
pub struct Lowered {
    pub body: TokenStream,
    pub ops: OpCount,
    /// Intermediate (non-output) names, each assigned once.
    pub temps: usize,
    /// The name holding each output.
    pub outs: Vec<proc_macro2::Ident>,
    /// The statements that depend on the parameters alone (in order), and the others: `body`
    /// is both, interleaved as the evaluator ordered them.
    pub prelude: TokenStream,
    pub rest: TokenStream,
    /// The names the prelude defines.
    pub hoisted: Vec<proc_macro2::Ident>,
    /// The prelude's share of `ops`.
    pub prelude_ops: OpCount,
}

/// A kernel's inputs other than the parameters: its `<Kernel>In` fields, in order.
fn input_idents(k: &KernelIr) -> Vec<proc_macro2::Ident> {
    k.args
        .iter()
        .filter(|a| a.group == ArgGroup::State)
        .map(|a| format_ident!("{}", a.name))
        .collect()
}

/// A kernel's outputs: its `<Kernel>Out` fields, in order.
fn output_idents(k: &KernelIr) -> Vec<proc_macro2::Ident> {
    k.outputs
        .iter()
        .map(|(n, _)| format_ident!("{}", n))
        .collect()
}

fn camel(s: &str) -> String {
    s.split('_')
        .filter(|p| !p.is_empty())
        .map(|p| {
            let mut c = p.chars();
            match c.next() {
                Some(f) => f.to_ascii_uppercase().to_string() + c.as_str(),
                None => String::new(),
            }
        })
        .collect()
}

/// Coupling kernels up to this many operations (after CSE) also get a batched form over
/// `crate::model::LANES` robots (`<kernel>_lanes`); bigger ones would only add compile time.
pub const LANES_MAX_OPS: usize = 2_000;

fn lit(v: f64) -> Result<TokenStream, EmitError> {
    if !v.is_finite() {
        return Err(EmitError::NonFinite(v));
    }
    let l = Literal::f64_unsuffixed(v.abs());
    Ok(if v < 0.0 { quote!((-#l)) } else { quote!(#l) })
}

fn join(items: &[TokenStream], op: TokenStream) -> TokenStream {
    let mut out = TokenStream::new();
    for (i, it) in items.iter().enumerate() {
        if i > 0 {
            out.extend(op.clone());
        }
        out.extend(it.clone());
    }
    out
}

fn doc_lines(lines: &[String]) -> TokenStream {
    let attrs = lines.iter().map(|l| {
        let l = format!(" {l}");
        quote!(#[doc = #l])
    });
    quote!(#(#attrs)*)
}
