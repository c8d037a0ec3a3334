//! Emission: kernel expressions -> symbolica's optimized instruction stream (CSE, Horner)
//! -> Rust tokens with `quote!` -> `syn` -> `prettyplease`.

use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};
use symbolica::atom::{Atom, AtomCore};
use symbolica::evaluate::{Instruction, OptimizationSettings, Slot};

use crate::derive::{ArgGroup, KernelIr};
use crate::model::{var, Model};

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

/// Expressions and argument names of a lowered kernel: all that its lowering depends on.
type LoweringKey = (Vec<Atom>, Vec<String>);

thread_local! {
    /// [`lower_kernel`]'s results for the model being generated.
    static LOWERED: std::cell::RefCell<std::collections::HashMap<LoweringKey, Lowered>> =
        Default::default();
}

/// Forget [`lower_kernel`]'s remembered results (the pipeline calls it before each model).
pub fn clear_lowered() {
    LOWERED.with(|m| m.borrow_mut().clear());
}

/// Lower a kernel's expressions through symbolica's evaluator to Rust statements.
///
/// Remembered per model, keyed by the expressions and the argument names (all the lowering
/// reads): the form choice lowers each candidate to count its operations, and the emitter then
/// lowers the chosen one again; candidates that coincide (a per-output choice that picked the
/// same form for every output) are lowered once.
pub fn lower_kernel(k: &KernelIr) -> Result<Lowered, EmitError> {
    let key: LoweringKey = (
        k.exprs.clone(),
        k.args.iter().map(|a| a.name.clone()).collect(),
    );
    if let Some(l) = LOWERED.with(|m| m.borrow().get(&key).cloned()) {
        return Ok(l);
    }
    let l = lower_kernel_uncached(k)?;
    LOWERED.with(|m| m.borrow_mut().insert(key, l.clone()));
    Ok(l)
}

fn lower_kernel_uncached(k: &KernelIr) -> Result<Lowered, EmitError> {
    let params: Vec<Atom> = k.args.iter().map(|a| var(&a.name)).collect();
    let ev = Atom::evaluator_multiple(&k.exprs, &params)
        .optimization_settings(OptimizationSettings::default().cores(1))
        .build()
        .map_err(|e| EmitError::Evaluator(e.to_string()))?;
    let ev = ev.map_coeff(&|c| c.re.to_f64());
    let ins = ev.export_instructions();
    if !ins.sub_evaluators.is_empty() {
        return Err(EmitError::SubEvaluators);
    }
    let mut ops = OpCount::default();
    // Single assignment: every instruction result gets a fresh name `t<N>`; a slot that the
    // evaluator reuses is renamed, and outputs are read from the last name written to them.
    let mut fresh = 0usize;
    let mut temp_name: std::collections::HashMap<usize, proc_macro2::Ident> =
        std::collections::HashMap::new();
    let mut out_name: Vec<Option<proc_macro2::Ident>> = vec![None; k.exprs.len()];
    let slot = |s: &Slot,
                temp_name: &std::collections::HashMap<usize, proc_macro2::Ident>,
                out_name: &[Option<proc_macro2::Ident>]|
     -> Result<TokenStream, EmitError> {
        Ok(match s {
            Slot::Param(i) => {
                let id = format_ident!("{}", k.args[*i].name);
                quote!(#id)
            }
            Slot::Const(i) => lit(ins.constants[*i])?,
            Slot::Temp(i) => {
                let id = temp_name
                    .get(i)
                    .ok_or_else(|| EmitError::ReadBeforeWrite(format!("temporary {i}")))?;
                quote!(#id)
            }
            Slot::Out(i) => {
                let id = out_name[*i]
                    .as_ref()
                    .ok_or_else(|| EmitError::ReadBeforeWrite(format!("output {i}")))?;
                quote!(#id)
            }
        })
    };
    // One sin/cos pair per angle: every input whose sine or cosine the kernel takes, or that
    // enters an angle sum `a + b` whose sine or cosine it takes, gets one `sin_cos` at the top
    // (`crate::model::sin_cos`, the runtime's, vectorized across a batch's lanes); the sum's
    // sine and cosine then come from the addition formulas (4 multiplications, 2 additions)
    // instead of another call.
    let is_trig = |f: &str| f == "sin" || f == "cos";
    let fun_name =
        |f: &symbolica::atom::Symbol| f.get_name().rsplit("::").next().unwrap_or("").to_string();
    let key = |s: &Slot| format!("{s:?}");
    let sum_of_two = |args: &[Slot]| match args {
        [Slot::Param(i), Slot::Param(j)] if i != j => Some((*i, *j)),
        _ => None,
    };
    let mut angles = std::collections::BTreeSet::new();
    {
        let mut def: std::collections::HashMap<String, (usize, usize)> = Default::default();
        for inst in &ins.instructions {
            let written = match inst {
                Instruction::Add(o, args, _) => {
                    match sum_of_two(args) {
                        Some(p) => def.insert(key(o), p),
                        None => def.remove(&key(o)),
                    };
                    continue;
                }
                Instruction::Fun(o, f, _) => {
                    let (sym, _tags, args) = &**f;
                    if is_trig(&fun_name(sym)) && args.len() == 1 {
                        match &args[0] {
                            Slot::Param(i) => {
                                angles.insert(*i);
                            }
                            a => {
                                if let Some(&(i, j)) = def.get(&key(a)) {
                                    angles.insert(i);
                                    angles.insert(j);
                                }
                            }
                        }
                    }
                    o
                }
                Instruction::Mul(o, ..)
                | Instruction::Pow(o, ..)
                | Instruction::Powf(o, ..)
                | Instruction::Assign(o, _) => o,
                _ => continue,
            };
            def.remove(&key(written));
        }
    }
    let mut stmts = Vec::new();
    let mut trig: std::collections::HashMap<usize, (proc_macro2::Ident, proc_macro2::Ident)> =
        Default::default();
    for &i in &angles {
        let (sn, cs) = (format_ident!("t{}", fresh), format_ident!("t{}", fresh + 1));
        fresh += 2;
        ops.funcs += 1;
        let a = format_ident!("{}", k.args[i].name);
        // the runtime's `sin_cos` (one implementation for `f64` and for a batch's lanes)
        stmts.push(quote!(let (#sn, #cs) = crate::model::sin_cos(#a);));
        trig.insert(i, (sn, cs));
    }
    let mut def: std::collections::HashMap<String, (usize, usize)> = Default::default();
    let mut target = |s: &Slot,
                      temp_name: &mut std::collections::HashMap<usize, proc_macro2::Ident>,
                      out_name: &mut Vec<Option<proc_macro2::Ident>>|
     -> Result<TokenStream, EmitError> {
        let id = format_ident!("t{}", fresh);
        fresh += 1;
        match s {
            Slot::Temp(i) => {
                temp_name.insert(*i, id.clone());
            }
            Slot::Out(i) => out_name[*i] = Some(id.clone()),
            other => return Err(EmitError::BadTarget(format!("{other:?}"))),
        }
        Ok(quote!(#id))
    };
    for inst in &ins.instructions {
        let st = match inst {
            Instruction::Add(o, args, _) => {
                match sum_of_two(args) {
                    Some(p) => def.insert(key(o), p),
                    None => def.remove(&key(o)),
                };
                ops.adds += args.len().saturating_sub(1);
                let a: Vec<TokenStream> = args
                    .iter()
                    .map(|a| slot(a, &temp_name, &out_name))
                    .collect::<Result<_, _>>()?;
                let o = target(o, &mut temp_name, &mut out_name)?;
                let e = join(&a, quote!(+));
                quote!(let #o = #e;)
            }
            Instruction::Mul(o, args, _) => {
                def.remove(&key(o));
                ops.muls += args.len().saturating_sub(1);
                let a: Vec<TokenStream> = args
                    .iter()
                    .map(|a| slot(a, &temp_name, &out_name))
                    .collect::<Result<_, _>>()?;
                let o = target(o, &mut temp_name, &mut out_name)?;
                let e = join(&a, quote!(*));
                quote!(let #o = #e;)
            }
            Instruction::Pow(o, b, e, _) => {
                def.remove(&key(o));
                let b = slot(b, &temp_name, &out_name)?;
                let o = target(o, &mut temp_name, &mut out_name)?;
                match *e {
                    -1 => {
                        ops.divs += 1;
                        quote!(let #o = 1.0 / #b;)
                    }
                    2 => {
                        ops.muls += 1;
                        quote!(let #o = #b * #b;)
                    }
                    -2 => {
                        ops.muls += 1;
                        ops.divs += 1;
                        quote!(let #o = 1.0 / (#b * #b);)
                    }
                    e => {
                        ops.pows += 1;
                        let e = e as i32;
                        quote!(let #o = #b.powi(#e);)
                    }
                }
            }
            Instruction::Powf(o, b, e, _) => {
                def.remove(&key(o));
                ops.pows += 1;
                let (b, e) = (
                    slot(b, &temp_name, &out_name)?,
                    slot(e, &temp_name, &out_name)?,
                );
                let o = target(o, &mut temp_name, &mut out_name)?;
                quote!(let #o = #b.powf(#e);)
            }
            Instruction::Fun(o, f, _) => {
                let (s, _tags, args) = &**f;
                let name = fun_name(s);
                let pair = |i: &usize| trig.get(i).expect("every trigonometric angle is paired");
                let from_pairs = match (args.as_slice(), name.as_str()) {
                    ([Slot::Param(i)], "sin") => {
                        let s = &pair(i).0;
                        Some(quote!(#s))
                    }
                    ([Slot::Param(i)], "cos") => {
                        let c = &pair(i).1;
                        Some(quote!(#c))
                    }
                    ([a], f) if is_trig(f) => def.get(&key(a)).map(|(i, j)| {
                        let ((si, ci), (sj, cj)) = (pair(i), pair(j));
                        ops.muls += 2;
                        ops.adds += 1;
                        if f == "sin" {
                            quote!(#si * #cj + #ci * #sj)
                        } else {
                            quote!(#ci * #cj - #si * #sj)
                        }
                    }),
                    _ => None,
                };
                def.remove(&key(o));
                if let Some(e) = from_pairs {
                    let o = target(o, &mut temp_name, &mut out_name)?;
                    stmts.push(quote!(let #o = #e;));
                    continue;
                }
                ops.funcs += 1;
                if args.len() != 1 {
                    return Err(EmitError::Arity {
                        name,
                        arity: args.len(),
                    });
                }
                let a = slot(&args[0], &temp_name, &out_name)?;
                let m = match name.as_str() {
                    "sin" | "cos" | "exp" | "sqrt" | "abs" => format_ident!("{}", name),
                    "log" => format_ident!("ln"),
                    other => return Err(EmitError::NoLowering(other.to_string())),
                };
                let o = target(o, &mut temp_name, &mut out_name)?;
                quote!(let #o = #a.#m();)
            }
            Instruction::Assign(o, v) => {
                def.remove(&key(o));
                let v = slot(v, &temp_name, &out_name)?;
                let o = target(o, &mut temp_name, &mut out_name)?;
                quote!(let #o = #v;)
            }
            other => return Err(EmitError::Branching(format!("{other:?}"))),
        };
        stmts.push(st);
    }
    let mut outs = Vec::new();
    for (i, o) in out_name.into_iter().enumerate() {
        outs.push(o.ok_or_else(|| EmitError::NeverWritten(k.outputs[i].0.clone()))?);
    }
    Ok(Lowered {
        body: quote!(#(#stmts)*),
        ops,
        temps: fresh - outs.len(),
        outs,
    })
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

/// Emit the Rust source of a whole model.
pub fn emit_model(
    model: &Model,
    kernels: &[KernelIr],
    rel_path: &str,
) -> Result<(String, Vec<(String, OpCount)>), EmitError> {
    crate::model::enter(&format!("shoal_model_{}", model.name));
    let mut items = Vec::new();
    let mut counts = Vec::new();

    // Params struct.
    let pfields = model
        .param_order
        .iter()
        .map(|&i| &model.parameters[i])
        .map(|p| {
            let id = format_ident!("{}", p.name);
            let d = format!(
                " {} [{}], typical value {}.",
                p.doc,
                if p.unit.is_empty() { "-" } else { &p.unit },
                p.typical
            );
            quote!(#[doc = #d] pub #id: f64,)
        });
    let ptyp = model
        .param_order
        .iter()
        .map(|&i| &model.parameters[i])
        .map(|p| {
            let id = format_ident!("{}", p.name);
            let v = lit(p.typical).unwrap_or_else(|_| quote!(0.0));
            quote!(#id: #v,)
        });
    let pdoc = format!(" Parameters of model `{}`. {}", model.name, model.doc);
    items.push(quote! {
        #[doc = #pdoc]
        #[derive(Debug, Clone, Copy, PartialEq)]
        pub struct Params { #(#pfields)* }
        impl Params {
            /// The typical values declared in the model file.
            pub const TYPICAL: Params = Params { #(#ptyp)* };
        }
        impl Default for Params {
            fn default() -> Self { Self::TYPICAL }
        }
        /// Operation counts of a generated kernel, after common-subexpression elimination.
        #[derive(Debug, Clone, Copy, PartialEq, Eq)]
        pub struct OpCount { pub adds: usize, pub muls: usize, pub divs: usize, pub funcs: usize, pub pows: usize }
        impl OpCount {
            /// All operations together.
            pub const fn total(&self) -> usize { self.adds + self.muls + self.divs + self.funcs + self.pows }
        }
    });
    let pnames: Vec<_> = model
        .parameters
        .iter()
        .map(|p| format_ident!("{}", p.name))
        .collect();
    // the runtime's coupling kernels (the free platform's hot path) get a batched form too
    let coupling_kernels: Vec<usize> = model
        .runtime
        .iter()
        .flat_map(|rt| rt.modes.iter().filter_map(|m| m.coupling))
        .collect();
    let mut any_lanes = false;

    for (ki, k) in kernels.iter().enumerate() {
        let t_lower = std::time::Instant::now();
        let low = lower_kernel(k).map_err(|e| EmitError::Kernel {
            kernel: k.name.clone(),
            error: Box::new(e),
        })?;
        if crate::verbose() {
            eprintln!(
                "{rel_path}: kernel `{}` lowered (CSE, Horner) in {:.3} s: {} operations",
                k.name,
                t_lower.elapsed().as_secs_f64(),
                low.ops.total()
            );
        }
        let base = camel(&k.name);
        let in_ty = format_ident!("{}In", base);
        let out_ty = format_ident!("{}Out", base);
        let fname = format_ident!("{}", k.name);
        let ops_name = format_ident!("{}_OPS", k.name.to_uppercase());
        let state: Vec<_> = k
            .args
            .iter()
            .filter(|a| a.group == ArgGroup::State)
            .collect();
        let in_fields = state.iter().map(|a| {
            let id = format_ident!("{}", a.name);
            let d = if a.unit.is_empty() {
                format!(" {}.", a.doc)
            } else {
                format!(" {} [{}].", a.doc, a.unit)
            };
            quote!(#[doc = #d] pub #id: f64,)
        });
        let in_names: Vec<_> = state.iter().map(|a| format_ident!("{}", a.name)).collect();
        let out_fields = k.outputs.iter().map(|(n, d)| {
            let id = format_ident!("{}", n);
            let d = format!(" {d}.");
            quote!(#[doc = #d] pub #id: f64,)
        });
        let out_assign: Vec<TokenStream> = k
            .outputs
            .iter()
            .zip(&low.outs)
            .map(|((n, _), o)| {
                let id = format_ident!("{}", n);
                quote!(#id: #o,)
            })
            .collect();
        let ops = low.ops;
        let mut doc = Vec::new();
        if !k.doc.is_empty() {
            doc.push(k.doc.clone());
            doc.push(String::new());
        }
        doc.push("Computes:".into());
        for f in &k.formula {
            doc.push(format!("- `{f}`"));
        }
        doc.push(String::new());
        doc.push(format!(
            "Inputs: the parameters and `{}`: {}.",
            in_ty,
            state
                .iter()
                .map(|a| format!("`{}`", a.name))
                .collect::<Vec<_>>()
                .join(", ")
        ));
        doc.push(format!(
            "Outputs (`{}`): {}.",
            out_ty,
            k.outputs
                .iter()
                .map(|(n, _)| format!("`{n}`"))
                .collect::<Vec<_>>()
                .join(", ")
        ));
        doc.push(String::new());
        doc.push(format!(
            "Operation count after CSE: {} ({} add, {} mul, {} div, {} function calls, {} powers); {} intermediate terms.",
            ops.total(),
            ops.adds,
            ops.muls,
            ops.divs,
            ops.funcs,
            ops.pows,
            low.temps
        ));
        let fdoc = doc_lines(&doc);
        let in_doc = format!(" Inputs of [`{}`].", k.name);
        let out_doc = format!(" Outputs of [`{}`].", k.name);
        let ops_doc = format!(" Operation count of [`{}`].", k.name);
        let body = low.body.clone();
        let (a, m, d, f, p) = (ops.adds, ops.muls, ops.divs, ops.funcs, ops.pows);
        // a coupling kernel with a batched form is always inlined into the glue that calls it (it
        // has two callers, `coupling_into` and the kernel-by-name evaluator; without this the
        // former calls it out of line once the batched glue's fallback calls `coupling_into`)
        let inline = if coupling_kernels.contains(&ki) && ops.total() <= LANES_MAX_OPS {
            quote!(#[inline(always)])
        } else {
            quote!(#[inline])
        };
        items.push(quote! {
            #[doc = #in_doc]
            #[derive(Debug, Clone, Copy, PartialEq, Default)]
            pub struct #in_ty { #(#in_fields)* }
            #[doc = #out_doc]
            #[derive(Debug, Clone, Copy, PartialEq, Default)]
            pub struct #out_ty { #(#out_fields)* }
            #[doc = #ops_doc]
            pub const #ops_name: OpCount = OpCount { adds: #a, muls: #m, divs: #d, funcs: #f, pows: #p };
            #fdoc
            #inline
            #[allow(unused_variables, non_snake_case)]
            pub fn #fname(params: &Params, input: &#in_ty) -> #out_ty {
                let Params { #(#pnames),* } = *params;
                let #in_ty { #(#in_names),* } = *input;
                // intermediate terms, then outputs
                #body
                #out_ty { #(#out_assign)* }
            }
        });
        if coupling_kernels.contains(&ki) && ops.total() <= LANES_MAX_OPS {
            any_lanes = true;
            let lin_ty = format_ident!("{}InLanes", base);
            let lout_ty = format_ident!("{}OutLanes", base);
            let lfname = format_ident!("{}_lanes", k.name);
            let out_names: Vec<_> = k
                .outputs
                .iter()
                .map(|(n, _)| format_ident!("{}", n))
                .collect();
            let louts = &low.outs;
            let ldoc = format!(
                " [`{}`] for `crate::model::LANES` robots at once, one per lane: the same statements on a lane type `L` (`crate::model::Lanes`, or `crate::model::Wide` inside an AVX function), bit for bit the scalar kernel's results per lane.",
                k.name
            );
            let lin_doc = format!(" Inputs of [`{}_lanes`], one robot per lane.", k.name);
            let lout_doc = format!(" Outputs of [`{}_lanes`], one robot per lane.", k.name);
            items.push(quote! {
                #[doc = #lin_doc]
                #[derive(Debug, Clone, Copy, PartialEq, Default)]
                pub struct #lin_ty<L = crate::model::Lanes> { #(pub #in_names: L,)* }
                impl<L: crate::model::LaneOps> #lin_ty<L> {
                    /// One robot's inputs per lane.
                    #[inline(always)]
                    pub fn from_lanes(i: [&#in_ty; crate::model::LANES]) -> Self {
                        #lin_ty { #(#in_names: L::new([i[0].#in_names, i[1].#in_names, i[2].#in_names, i[3].#in_names]),)* }
                    }
                }
                #[doc = #lout_doc]
                #[derive(Debug, Clone, Copy, PartialEq, Default)]
                pub struct #lout_ty<L = crate::model::Lanes> { #(pub #out_names: L,)* }
                impl<L: crate::model::LaneOps> #lout_ty<L> {
                    /// Lane `l`'s outputs.
                    #[inline(always)]
                    pub fn lane(&self, l: usize) -> #out_ty {
                        #out_ty { #(#out_names: self.#out_names.get(l),)* }
                    }
                }
                #[doc = #ldoc]
                #[inline(always)]
                #[allow(unused_variables, non_snake_case)]
                pub fn #lfname<L: crate::model::LaneOps>(params: &ParamsLanes<L>, input: &#lin_ty<L>) -> #lout_ty<L>
                where
                    f64: core::ops::Add<L, Output = L> + core::ops::Sub<L, Output = L> + core::ops::Mul<L, Output = L> + core::ops::Div<L, Output = L>,
                {
                    let ParamsLanes { #(#pnames),* } = *params;
                    let #lin_ty { #(#in_names),* } = *input;
                    #body
                    #lout_ty { #(#out_names: crate::model::IntoLanes::into_lanes(#louts),)* }
                }
            });
        }
        counts.push((k.name.clone(), ops));
    }
    if any_lanes {
        items.push(quote! {
            /// [`Params`] of `crate::model::LANES` robots, one per lane.
            #[derive(Debug, Clone, Copy, PartialEq, Default)]
            pub struct ParamsLanes<L = crate::model::Lanes> { #(pub #pnames: L,)* }
            impl<L: crate::model::LaneOps> ParamsLanes<L> {
                /// One robot's parameters per lane.
                #[inline(always)]
                pub fn from_lanes(p: [&Params; crate::model::LANES]) -> Self {
                    ParamsLanes { #(#pnames: L::new([p[0].#pnames, p[1].#pnames, p[2].#pnames, p[3].#pnames]),)* }
                }
            }
        });
    }
    let kinds: Vec<&str> = model.kernels.iter().map(|k| k.kind.name()).collect();
    items.push(emit_runtime(model, kernels, &counts, &kinds)?);
    let file: syn::File =
        syn::parse2(quote!(#(#items)*)).map_err(|e| EmitError::Parse(e.to_string()))?;
    let body = prettyplease::unparse(&file);
    let header = format!(
        "// @generated by shoal-codegen from `{rel_path}` (model `{}`).\n// Do not edit: edit the model file and rebuild.\n\n",
        model.name
    );
    Ok((format!("{header}{body}"), counts))
}

/// How the runtime glue supplies each kernel input from its slices.
fn glue_input(
    model: &Model,
    rt: &crate::model::Runtime,
    k: &KernelIr,
    chart_first: bool,
) -> Result<Vec<(proc_macro2::Ident, TokenStream)>, EmitError> {
    use crate::model::{derivative_name, velocity_name};
    let chart = &model.charts[rt.chart];
    let mut fields = Vec::new();
    for a in k.args.iter().filter(|a| a.group == ArgGroup::State) {
        let n = a.name.as_str();
        let id = format_ident!("{}", n);
        let coord = model.coordinates.iter().position(|q| q == n);
        let cvel = chart.velocities.iter().position(|u| u == n);
        let cacc = chart
            .velocities
            .iter()
            .position(|u| derivative_name(u) == n);
        let qvel = model.coordinates.iter().position(|q| velocity_name(q) == n);
        let qacc = model
            .coordinates
            .iter()
            .position(|q| crate::model::acceleration_name(q) == n);
        let inp = model.inputs.iter().position(|i| i.name == n);
        let plat = |i: usize| -> Option<TokenStream> {
            let (vel, acc) = rt.platform?;
            if let Some(a) = vel.iter().position(|&v| v == i) {
                return Some(quote!(vel[#a]));
            }
            acc.iter().position(|&v| v == i).map(|a| quote!(acc[#a]))
        };
        let e = if let Some(i) = coord {
            quote!(q[#i])
        } else if let (true, Some(k)) = (chart_first, cvel) {
            quote!(u[#k])
        } else if let Some(i) = qvel {
            quote!(qd[#i])
        } else if let Some(k) = cvel {
            quote!(u[#k])
        } else if let Some(k) = cacc {
            quote!(ud[#k])
        } else if let Some(i) = qacc {
            quote!(qdd[#i])
        } else if let Some(e) = inp.and_then(plat) {
            e
        } else {
            return Err(EmitError::Unsuppliable {
                kernel: k.name.clone(),
                input: n.to_string(),
                chart: chart.name.clone(),
            });
        };
        fields.push((id, e));
    }
    Ok(fields)
}

fn kernel_call(
    model: &Model,
    rt: &crate::model::Runtime,
    k: &KernelIr,
    chart_first: bool,
) -> Result<TokenStream, EmitError> {
    let fields = glue_input(model, rt, k, chart_first)?
        .into_iter()
        .map(|(id, e)| quote!(#id: #e,));
    let in_ty = format_ident!("{}In", camel(&k.name));
    let f = format_ident!("{}", k.name);
    Ok(quote!(#f(&Params::from_slice(p), &#in_ty { #(#fields)* })))
}

fn out_field(k: &KernelIr, name: &str) -> Result<proc_macro2::Ident, EmitError> {
    if k.outputs.iter().any(|(n, _)| n == name) {
        Ok(format_ident!("{}", name))
    } else {
        Err(EmitError::NoOutput {
            kernel: k.name.clone(),
            output: name.to_string(),
        })
    }
}

fn s_lit(s: &str) -> TokenStream {
    quote!(#s)
}

/// The model descriptor and the `crate::model::Model` implementation of a model with a
/// `[runtime]` section: glue from the runtime's slices to the generated kernels.
pub fn emit_runtime(
    model: &Model,
    kernels: &[KernelIr],
    counts: &[(String, OpCount)],
    kinds: &[&str],
) -> Result<TokenStream, EmitError> {
    use crate::model::{derivative_name, velocity_name};
    let Some(rt) = &model.runtime else {
        return Ok(quote!());
    };
    let chart = &model.charts[rt.chart];
    // descriptor
    let coords = model
        .coordinates
        .iter()
        .zip(&model.coordinate_units)
        .map(|(q, u)| {
            let d = format!("coordinate `{q}`");
            quote!(crate::model::Quantity { name: #q, unit: #u, doc: #d },)
        });
    let vels = chart.velocities.iter().zip(&chart.units).map(|(v, u)| {
        let d = format!("velocity `{v}` of chart `{}`", chart.name);
        quote!(crate::model::Quantity { name: #v, unit: #u, doc: #d },)
    });
    let params = model.param_order.iter().map(|&i| {
        let p = &model.parameters[i];
        let (n, d, u) = (&p.name, &p.doc, &p.unit);
        let t = lit(p.typical).unwrap_or_else(|_| quote!(0.0));
        let bound = |v: f64| match v {
            f64::INFINITY => quote!(f64::INFINITY),
            f64::NEG_INFINITY => quote!(f64::NEG_INFINITY),
            v => lit(v).unwrap_or_else(|_| quote!(f64::NAN)),
        };
        let (lo, hi, pos) = (bound(p.min), bound(p.max), p.positive);
        quote!(crate::model::ParamInfo {
            name: #n, doc: #d, unit: #u, typical: #t, min: #lo, max: #hi, positive: #pos
        },)
    });
    let inputs = model.inputs.iter().map(|i| {
        let (n, u, d) = (&i.name, &i.unit, &i.doc);
        quote!(crate::model::Quantity { name: #n, unit: #u, doc: #d },)
    });
    let kinfo = kernels
        .iter()
        .zip(counts)
        .zip(kinds)
        .map(|((k, (_, c)), kind)| {
            let (n, d) = (&k.name, &k.doc);
            let t = c.total();
            let ins = k
                .args
                .iter()
                .filter(|a| a.group == ArgGroup::State)
                .map(|a| s_lit(&a.name));
            let outs = k.outputs.iter().map(|(o, _)| s_lit(o));
            quote!(crate::model::KernelInfo { name: #n, kind: #kind, doc: #d, ops: #t, inputs: &[#(#ins),*], outputs: &[#(#outs),*] },)
        });
    // every kernel by its index, on slices in the order of its `inputs` and `outputs`
    let call_arms = kernels.iter().enumerate().map(|(j, k)| {
        let f = format_ident!("{}", k.name);
        let in_ty = format_ident!("{}In", camel(&k.name));
        let fields = k
            .args
            .iter()
            .filter(|a| a.group == ArgGroup::State)
            .enumerate()
            .map(|(i, a)| {
                let id = format_ident!("{}", a.name);
                quote!(#id: x[#i],)
            });
        let outs = k.outputs.iter().enumerate().map(|(i, (o, _))| {
            let id = format_ident!("{}", o);
            quote!(out[#i] = o.#id;)
        });
        quote!(#j => { let o = #f(&Params::from_slice(p), &#in_ty { #(#fields)* }); #(#outs)* })
    });
    let modes = rt.modes.iter().map(|m| {
        let c: Vec<usize> = m.prescribed.iter().map(|p| p.0).collect();
        let v: Vec<usize> = m.prescribed.iter().map(|p| p.1).collect();
        let b = &m.bordered;
        let cp = m.coupling.is_some();
        quote!(crate::model::ModeInfo { coordinates: &[#(#c),*], velocities: &[#(#v),*], bordered: &[#(#b),*], coupling: #cp },)
    });
    let [px, py] = rt.position;
    let heading = match rt.heading {
        Some(h) => quote!(Some(#h)),
        None => quote!(None),
    };
    let platform = rt.platform.is_some();
    let energy = rt.energy.is_some();
    let cons = model.constraints.iter().map(|(n, _)| s_lit(n));
    // declaration-order index of each parameter
    let decl_index = |i: usize| model.param_order.iter().position(|&j| j == i).unwrap_or(0);
    let diss = rt.dissipation.iter().map(|&i| decl_index(i));
    let (points, links, wheels): (Vec<String>, _, _) = match rt.draw {
        Some(d) => match &model.kernels[d].kind {
            crate::model::KernelKind::Points { points } => (
                points.iter().map(|p| p.0.clone()).collect(),
                rt.links.clone(),
                rt.wheels.clone(),
            ),
            _ => (Vec::new(), Vec::new(), Vec::new()),
        },
        None => (Vec::new(), Vec::new(), Vec::new()),
    };
    let links = links.iter().map(|(a, b)| quote!((#a, #b),));
    let wheels = wheels.iter().map(|(a, b)| quote!((#a, #b),));
    let control = match &rt.control {
        Some(c) => {
            let (j, jv, s) = (c.joint, c.joint_velocity, c.speed);
            quote!(Some(crate::model::ControlInfo { joint: #j, joint_velocity: #jv, speed: #s }))
        }
        None => quote!(None),
    };
    let (mname, mdoc, msrc, cname) = (&model.name, &model.doc, &model.path, &chart.name);
    let shorthand = match &rt.shorthand {
        Some(sh) => {
            let h = sh.head.map(decl_index);
            let t = sh.tail.map(decl_index);
            let sp = sh.spring.map(decl_index);
            let j = sh.joint;
            let (h0, h1, h2, t0, t1, t2, s0, s1) =
                (h[0], h[1], h[2], t[0], t[1], t[2], sp[0], sp[1]);
            quote!(Some(crate::model::ShorthandInfo { head: [#h0, #h1, #h2], tail: [#t0, #t1, #t2], spring: [#s0, #s1], joint: #j }))
        }
        None => quote!(None),
    };

    // Params::from_slice in declaration order
    let from_fields = model.param_order.iter().enumerate().map(|(j, &i)| {
        let id = format_ident!("{}", model.parameters[i].name);
        quote!(#id: p[#j],)
    });
    let to_fields = model.param_order.iter().map(|&i| {
        let id = format_ident!("{}", model.parameters[i].name);
        quote!(self.#id,)
    });
    let np = model.parameters.len();

    // rates and coupling, per mode
    let mut rate_arms = Vec::new();
    let mut coupling_arms = Vec::new();
    let mut lanes_arms = Vec::new();
    for (mi, m) in rt.modes.iter().enumerate() {
        let ak = &kernels[m.accelerations];
        let call = kernel_call(model, rt, ak, true)?;
        let mut sets = Vec::new();
        for (kk, u) in chart.velocities.iter().enumerate() {
            if m.prescribed.iter().any(|p| p.1 == kk) {
                continue;
            }
            let f = out_field(ak, &derivative_name(u))?;
            sets.push(quote!(udot[#kk] = o.#f;));
        }
        for (i, q) in model.coordinates.iter().enumerate() {
            let f = out_field(ak, &velocity_name(q))?;
            sets.push(quote!(qdot[#i] = o.#f;));
        }
        rate_arms.push(quote!(#mi => { let o = #call; #(#sets)* }));
        if let (Some(ck), Some((vel, acc))) = (m.coupling, rt.platform) {
            let ck = &kernels[ck];
            let call = kernel_call(model, rt, ck, true)?;
            let an: Vec<&str> = acc.iter().map(|&a| model.inputs[a].name.as_str()).collect();
            let vn: Vec<&str> = vel.iter().map(|&a| model.inputs[a].name.as_str()).collect();
            let mut sets = Vec::new();
            // the same into a batch's `LaneCoupling` (structure of arrays)
            let mut lsets = Vec::new();
            for (kk, u) in chart.velocities.iter().enumerate() {
                // every entry below the chart's size is written (the caller may reuse `c`)
                if m.prescribed.iter().any(|p| p.1 == kk) {
                    let d = derivative_name(u);
                    let fx = out_field(ck, &format!("dp_{}_{d}", vn[0]))?;
                    let fy = out_field(ck, &format!("dp_{}_{d}", vn[1]))?;
                    sets.push(quote!(c.udot0[#kk] = ud[#kk]; c.udot_da[#kk] = [0.0, 0.0]; c.dp_dud[#kk] = [o.#fx, o.#fy];));
                    lsets.push(quote!(c.udot0[#kk] = ud[#kk]; c.udot_da[#kk] = [[0.0; crate::model::LANES]; 2]; c.dp_dud[#kk] = [o.#fx.to_array(), o.#fy.to_array()];));
                    continue;
                }
                let d = derivative_name(u);
                let f0 = out_field(ck, &format!("{d}_0"))?;
                let fx = out_field(ck, &format!("{d}_{}", an[0]))?;
                let fy = out_field(ck, &format!("{d}_{}", an[1]))?;
                sets.push(quote!(c.udot0[#kk] = o.#f0; c.udot_da[#kk] = [o.#fx, o.#fy]; c.dp_dud[#kk] = [0.0, 0.0];));
                lsets.push(quote!(c.udot0[#kk] = o.#f0.to_array(); c.udot_da[#kk] = [o.#fx.to_array(), o.#fy.to_array()]; c.dp_dud[#kk] = [[0.0; crate::model::LANES]; 2];));
            }
            for (a, vname) in vn.iter().enumerate() {
                let pm = out_field(ck, &format!("p_{vname}"))?;
                let d0 = out_field(ck, &format!("dp_{vname}_0"))?;
                let dx = out_field(ck, &format!("dp_{vname}_{}", an[0]))?;
                let dy = out_field(ck, &format!("dp_{vname}_{}", an[1]))?;
                sets.push(quote!(c.momentum[#a] = o.#pm; c.dp0[#a] = o.#d0; c.dp_da[#a] = [o.#dx, o.#dy];));
                lsets.push(quote!(c.momentum[#a] = o.#pm.to_array(); c.dp0[#a] = o.#d0.to_array(); c.dp_da[#a] = [o.#dx.to_array(), o.#dy.to_array()];));
            }
            for (i, q) in model.coordinates.iter().enumerate() {
                let f = out_field(ck, &velocity_name(q))?;
                sets.push(quote!(c.qdot[#i] = o.#f;));
                lsets.push(quote!(c.qdot[#i] = o.#f.to_array();));
            }
            coupling_arms.push(quote!(#mi => {
                let o = #call;
                #(#sets)*
                true
            }));
            if counts
                .iter()
                .any(|(n, o)| n == &ck.name && o.total() <= LANES_MAX_OPS)
            {
                let fields = glue_input(model, rt, ck, true)?;
                // each input's lanes: a state entry's row of the batch, or a splat velocity
                let lfields = fields
                    .iter()
                    .map(|(id, e)| quote!(#id: crate::model::IntoLanes::into_lanes(#e),));
                let base = camel(&ck.name);
                let lin_ty = format_ident!("{}InLanes", base);
                let lf = format_ident!("{}_lanes", ck.name);
                lanes_arms.push(quote!(#mi => {
                    /// This mode's batch on lane type `L`.
                    #[inline(always)]
                    #[allow(unused_variables)]
                    fn arm<L: crate::model::LaneOps>(p: [&[f64]; crate::model::LANES], s: &crate::model::LaneState, vel: [f64; 2], c: &mut crate::model::LaneCoupling)
                    where
                        f64: core::ops::Add<L, Output = L> + core::ops::Sub<L, Output = L> + core::ops::Mul<L, Output = L> + core::ops::Div<L, Output = L>,
                    {
                        let ps = [Params::from_slice(p[0]), Params::from_slice(p[1]), Params::from_slice(p[2]), Params::from_slice(p[3])];
                        let (q, u, ud, qdd) = (&s.q, &s.u, &s.ud, &s.qdd);
                        let o = #lf::<L>(
                            &ParamsLanes::from_lanes([&ps[0], &ps[1], &ps[2], &ps[3]]),
                            &#lin_ty { #(#lfields)* },
                        );
                        #(#lsets)*
                    }
                    /// [`arm`] on [`crate::model::Wide`], compiled for AVX.
                    #[cfg(target_arch = "x86_64")]
                    #[target_feature(enable = "avx")]
                    fn arm_wide(p: [&[f64]; crate::model::LANES], s: &crate::model::LaneState, vel: [f64; 2], c: &mut crate::model::LaneCoupling) {
                        arm::<crate::model::Wide>(p, s, vel, c)
                    }
                    // x86_64: AVX where the processor has it, else each robot through the
                    // scalar kernel (one batched form to compile, not two); elsewhere the
                    // portable lanes
                    #[cfg(target_arch = "x86_64")]
                    {
                        if crate::model::lanes::wide() {
                            // SAFETY: `wide()` is true only where the processor has AVX
                            unsafe { arm_wide(p, s, vel, c) };
                            return true;
                        }
                        crate::model::coupling_batch_scalar(self, mode, p, s, vel, c)
                    }
                    #[cfg(not(target_arch = "x86_64"))]
                    {
                        arm::<crate::model::Lanes>(p, s, vel, c);
                        true
                    }
                }));
            }
        }
    }
    let energy_body = match rt.energy {
        Some(e) => {
            let k = &kernels[e];
            let call = kernel_call(model, rt, k, false)?;
            let kin = out_field(k, "kinetic")?;
            let pot = if k.outputs.iter().any(|(n, _)| n == "potential") {
                quote!(o.potential)
            } else {
                quote!(0.0)
            };
            quote!(let o = #call; Some((o.#kin, #pot)))
        }
        None => quote!(None),
    };
    let residual_body = match rt.residuals {
        Some(r) => {
            let k = &kernels[r];
            let call = kernel_call(model, rt, k, false)?;
            let sets = model.constraints.iter().enumerate().map(|(j, (n, _))| {
                let f = format_ident!("{}", n);
                quote!(out[#j] = o.#f;)
            });
            quote!(let o = #call; #(#sets)* true)
        }
        None => quote!(false),
    };
    let draw_body = match rt.draw {
        Some(d) => {
            let k = &kernels[d];
            let call = kernel_call(model, rt, k, false)?;
            let sets = points.iter().enumerate().map(|(j, n)| {
                let fx = format_ident!("{}_x", n);
                let fy = format_ident!("{}_y", n);
                let (a, b) = (2 * j, 2 * j + 1);
                quote!(out[#a] = o.#fx; out[#b] = o.#fy;)
            });
            quote!(let o = #call; #(#sets)* true)
        }
        None => quote!(false),
    };
    let reg_call = kernel_call(model, rt, &kernels[rt.regularity], true)?;
    let (heading_body, turn_body) = match &rt.control {
        Some(c) => {
            let hk = &kernels[c.heading];
            let hcall = kernel_call(model, rt, hk, true)?;
            let h: Vec<_> = hk
                .outputs
                .iter()
                .map(|(n, _)| format_ident!("{}", n))
                .collect();
            let (h0, h1, h2) = (&h[0], &h[1], &h[2]);
            let tk = &kernels[c.turn];
            let tcall = kernel_call(model, rt, tk, true)?;
            let t: Vec<_> = tk
                .outputs
                .iter()
                .map(|(n, _)| format_ident!("{}", n))
                .collect();
            let (t0, t1, t2, t3) = (&t[0], &t[1], &t[2], &t[3]);
            (
                quote!(let o = #hcall; Some([o.#h0, o.#h1, o.#h2])),
                quote!(let o = #tcall; Some(crate::model::Turn { rate: o.#t0, d_joint: o.#t1, d_joint_rate: o.#t2, d_speed: o.#t3 })),
            )
        }
        None => (quote!(None), quote!(None)),
    };
    // the fused heading step: the free mode's rates affine in the platform acceleration, the
    // heading's control-affine terms and the turn rate's partials from one kernel call
    let step_body = match (&rt.control, rt.platform) {
        (Some(c), Some((_, acc))) if c.step.is_some() => {
            let (fk, rk) = c.step.expect("matched");
            let fk_ir = &kernels[fk];
            let call = kernel_call(model, rt, fk_ir, true)?;
            let (rn, hn, tn) = (
                &kernels[rk].name,
                &kernels[c.heading].name,
                &kernels[c.turn].name,
            );
            let an: Vec<&str> = acc.iter().map(|&a| model.inputs[a].name.as_str()).collect();
            let mut sets = Vec::new();
            for (kk, u) in chart.velocities.iter().enumerate() {
                let d = derivative_name(u);
                let f0 = out_field(fk_ir, &format!("{rn}_{d}_0"))?;
                let fx = out_field(fk_ir, &format!("{rn}_{d}_{}", an[0]))?;
                let fy = out_field(fk_ir, &format!("{rn}_{d}_{}", an[1]))?;
                sets.push(quote!(s.udot0[#kk] = o.#f0; s.udot_da[#kk] = [o.#fx, o.#fy];));
            }
            for (i, q) in model.coordinates.iter().enumerate() {
                let f = out_field(fk_ir, &format!("{rn}_{}", velocity_name(q)))?;
                sets.push(quote!(s.qdot[#i] = o.#f;));
            }
            let h = kernels[c.heading]
                .outputs
                .iter()
                .map(|(n, _)| out_field(fk_ir, &format!("{hn}_{n}")))
                .collect::<Result<Vec<_>, _>>()?;
            let t = kernels[c.turn]
                .outputs
                .iter()
                .map(|(n, _)| out_field(fk_ir, &format!("{tn}_{n}")))
                .collect::<Result<Vec<_>, _>>()?;
            let (h0, h1, h2) = (&h[0], &h[1], &h[2]);
            let (t0, t1, t2, t3) = (&t[0], &t[1], &t[2], &t[3]);
            quote! {
                let o = #call;
                #(#sets)*
                s.heading = [o.#h0, o.#h1, o.#h2];
                s.turn = crate::model::Turn { rate: o.#t0, d_joint: o.#t1, d_joint_rate: o.#t2, d_speed: o.#t3 };
                true
            }
        }
        _ => quote!(false),
    };
    Ok(quote! {
        impl Params {
            /// Parameters from a slice in declaration order (the order of [`DESCRIPTOR`]`.params`).
            #[inline(always)]
            pub fn from_slice(p: &[f64]) -> Params { Params { #(#from_fields)* } }
            /// The parameters as a slice in declaration order.
            pub fn to_vec(&self) -> Vec<f64> { vec![#(#to_fields)*] }
            /// Number of parameters.
            pub const COUNT: usize = #np;
        }
        /// What the runtime knows about this model (generated from its model file).
        pub static DESCRIPTOR: crate::model::Descriptor = crate::model::Descriptor {
            name: #mname,
            doc: #mdoc,
            source: #msrc,
            coordinates: &[#(#coords)*],
            velocities: &[#(#vels)*],
            chart: #cname,
            params: &[#(#params)*],
            inputs: &[#(#inputs)*],
            kernels: &[#(#kinfo)*],
            modes: &[#(#modes)*],
            position: [#px, #py],
            heading: #heading,
            platform: #platform,
            energy: #energy,
            constraints: &[#(#cons),*],
            dissipation: &[#(#diss),*],
            points: &[#(#points),*],
            links: &[#(#links)*],
            wheels: &[#(#wheels)*],
            control: #control,
            shorthand: #shorthand,
        };
        /// This model, for the runtime (see `crate::model::Model`).
        #[derive(Debug, Clone, Copy, Default)]
        pub struct Runtime;
        /// The instance the runtime's registry holds.
        pub static MODEL: Runtime = Runtime;
        #[allow(unused_variables)]
        impl crate::model::Model for Runtime {
            fn descriptor(&self) -> &'static crate::model::Descriptor { &DESCRIPTOR }
            fn call_kernel(&self, kernel: usize, p: &[f64], x: &[f64], out: &mut [f64]) {
                match kernel {
                    #(#call_arms)*
                    _ => panic!("kernel {kernel} out of range"),
                }
            }
            #[inline]
            fn rates(&self, mode: usize, p: &[f64], q: &[f64], u: &[f64], ud: &[f64], qdd: &[f64], vel: [f64; 2], acc: [f64; 2], qdot: &mut [f64], udot: &mut [f64]) {
                match mode {
                    #(#rate_arms)*
                    _ => panic!("mode {mode} out of range"),
                }
            }
            #[inline(never)]
            fn coupling_into(&self, mode: usize, p: &[f64], q: &[f64], u: &[f64], ud: &[f64], qdd: &[f64], vel: [f64; 2], c: &mut crate::model::Coupling) -> bool {
                match mode {
                    #(#coupling_arms)*
                    _ => false,
                }
            }
            #[allow(unused_variables)]
            fn coupling_batch(&self, mode: usize, p: [&[f64]; crate::model::LANES], s: &crate::model::LaneState, vel: [f64; 2], c: &mut crate::model::LaneCoupling) -> bool {
                match mode {
                    #(#lanes_arms)*
                    _ => crate::model::coupling_batch_scalar(self, mode, p, s, vel, c),
                }
            }
            fn energy(&self, p: &[f64], q: &[f64], qd: &[f64], vel: [f64; 2]) -> Option<(f64, f64)> { #energy_body }
            fn residuals(&self, p: &[f64], q: &[f64], qd: &[f64], out: &mut [f64]) -> bool { #residual_body }
            fn draw(&self, p: &[f64], q: &[f64], out: &mut [f64]) -> bool { #draw_body }
            fn regularity(&self, p: &[f64], q: &[f64]) -> f64 { #reg_call.det }
            fn heading_affine(&self, p: &[f64], q: &[f64], u: &[f64]) -> Option<[f64; 3]> { #heading_body }
            fn turn(&self, p: &[f64], q: &[f64], u: &[f64]) -> Option<crate::model::Turn> { #turn_body }
            #[inline]
            fn heading_step(&self, p: &[f64], q: &[f64], u: &[f64], vel: [f64; 2], s: &mut crate::model::HeadingStep) -> bool { #step_body }
        }
    })
}
