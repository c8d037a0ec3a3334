//! Emission: kernel expressions -> symbolica's optimized instruction stream (CSE, Horner)
//! -> Rust tokens with `quote!` -> `syn` -> `prettyplease`.

use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};
use symbolica::atom::{Atom, AtomCore};
use symbolica::evaluate::{Instruction, OptimizationSettings, Slot};

use crate::derive::{ArgGroup, KernelIr};
use crate::model::{var, Model};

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
pub struct Lowered {
    pub body: TokenStream,
    pub ops: OpCount,
    pub temps: usize,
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

fn lit(v: f64) -> Result<TokenStream, String> {
    if !v.is_finite() {
        return Err(format!("non-finite constant {v} in a kernel"));
    }
    let l = Literal::f64_unsuffixed(v.abs());
    Ok(if v < 0.0 { quote!((-#l)) } else { quote!(#l) })
}

/// Lower a kernel's expressions through symbolica's evaluator to Rust statements.
pub fn lower_kernel(k: &KernelIr) -> Result<Lowered, String> {
    let params: Vec<Atom> = k.args.iter().map(|a| var(&a.name)).collect();
    let ev = Atom::evaluator_multiple(&k.exprs, &params)
        .optimization_settings(OptimizationSettings::default().cores(1))
        .build()
        .map_err(|e| format!("building the evaluator: {e}"))?;
    let ev = ev.map_coeff(&|c| c.re.to_f64());
    let ins = ev.export_instructions();
    if !ins.sub_evaluators.is_empty() {
        return Err("sub-evaluators are not supported".into());
    }
    let mut ops = OpCount::default();
    let mut written_out = vec![false; k.exprs.len()];
    let slot = |s: &Slot| -> Result<TokenStream, String> {
        Ok(match s {
            Slot::Param(i) => {
                let id = format_ident!("{}", k.args[*i].name);
                quote!(#id)
            }
            Slot::Const(i) => lit(ins.constants[*i])?,
            Slot::Temp(i) => {
                let id = format_ident!("t{}", i);
                quote!(#id)
            }
            Slot::Out(i) => {
                let id = format_ident!("o{}", i);
                quote!(#id)
            }
        })
    };
    let target = |s: &Slot, written: &mut Vec<bool>| -> Result<TokenStream, String> {
        match s {
            Slot::Temp(i) => {
                let id = format_ident!("t{}", i);
                Ok(quote!(#id))
            }
            Slot::Out(i) => {
                written[*i] = true;
                let id = format_ident!("o{}", i);
                Ok(quote!(#id))
            }
            other => Err(format!("instruction writes to {other:?}")),
        }
    };
    let mut stmts = Vec::new();
    for inst in &ins.instructions {
        let st = match inst {
            Instruction::Add(o, args, _) => {
                ops.adds += args.len().saturating_sub(1);
                let a: Vec<TokenStream> = args.iter().map(&slot).collect::<Result<_, _>>()?;
                let o = target(o, &mut written_out)?;
                let e = join(&a, quote!(+));
                quote!(let #o = #e;)
            }
            Instruction::Mul(o, args, _) => {
                ops.muls += args.len().saturating_sub(1);
                let a: Vec<TokenStream> = args.iter().map(&slot).collect::<Result<_, _>>()?;
                let o = target(o, &mut written_out)?;
                let e = join(&a, quote!(*));
                quote!(let #o = #e;)
            }
            Instruction::Pow(o, b, e, _) => {
                let b = slot(b)?;
                let o = target(o, &mut written_out)?;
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
                ops.pows += 1;
                let (b, e) = (slot(b)?, slot(e)?);
                let o = target(o, &mut written_out)?;
                quote!(let #o = #b.powf(#e);)
            }
            Instruction::Fun(o, f, _) => {
                ops.funcs += 1;
                let (s, _tags, args) = &**f;
                let name = s.get_name().rsplit("::").next().unwrap_or("").to_string();
                if args.len() != 1 {
                    return Err(format!("function `{name}` with {} arguments", args.len()));
                }
                let a = slot(&args[0])?;
                let m = match name.as_str() {
                    "sin" | "cos" | "exp" | "sqrt" | "abs" => format_ident!("{}", name),
                    "log" => format_ident!("ln"),
                    other => return Err(format!("function `{other}` has no Rust lowering")),
                };
                let o = target(o, &mut written_out)?;
                quote!(let #o = #a.#m();)
            }
            Instruction::Assign(o, v) => {
                let v = slot(v)?;
                let o = target(o, &mut written_out)?;
                quote!(let #o = #v;)
            }
            other => {
                return Err(format!(
                    "branching instruction {other:?}: kernels must be straight-line"
                ))
            }
        };
        stmts.push(st);
    }
    if let Some(i) = written_out.iter().position(|w| !w) {
        return Err(format!("output `{}` was never written", k.outputs[i].0));
    }
    Ok(Lowered {
        body: quote!(#(#stmts)*),
        ops,
        temps: ins.temporary_count,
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
) -> Result<(String, Vec<(String, OpCount)>), String> {
    let mut items = Vec::new();
    let mut counts = Vec::new();

    // Params struct.
    let pfields = model.parameters.iter().map(|p| {
        let id = format_ident!("{}", p.name);
        let d = format!(
            " {} [{}], typical value {}.",
            p.doc,
            if p.unit.is_empty() { "-" } else { &p.unit },
            p.typical
        );
        quote!(#[doc = #d] pub #id: f64,)
    });
    let ptyp = model.parameters.iter().map(|p| {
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

    for k in kernels {
        let low = lower_kernel(k).map_err(|e| format!("kernel `{}`: {e}", k.name))?;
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
        let out_assign = k.outputs.iter().enumerate().map(|(i, (n, _))| {
            let id = format_ident!("{}", n);
            let o = format_ident!("o{}", i);
            quote!(#id: #o,)
        });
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
        let body = low.body;
        let (a, m, d, f, p) = (ops.adds, ops.muls, ops.divs, ops.funcs, ops.pows);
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
            #[inline]
            #[allow(unused_variables, non_snake_case)]
            pub fn #fname(params: &Params, input: &#in_ty) -> #out_ty {
                let Params { #(#pnames),* } = *params;
                let #in_ty { #(#in_names),* } = *input;
                // intermediate terms, then outputs
                #body
                #out_ty { #(#out_assign)* }
            }
        });
        counts.push((k.name.clone(), ops));
    }
    let file: syn::File = syn::parse2(quote!(#(#items)*))
        .map_err(|e| format!("generated code does not parse: {e}"))?;
    let body = prettyplease::unparse(&file);
    let header = format!(
        "// @generated by shoal-codegen from `{rel_path}` (model `{}`).\n// Do not edit: edit the model file and rebuild.\n\n",
        model.name
    );
    Ok((format!("{header}{body}"), counts))
}
