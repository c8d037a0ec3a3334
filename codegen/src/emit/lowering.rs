//! Lowering: one kernel's expressions through symbolica's evaluator (CSE, Horner) to
//! straight-line Rust statements, each temporary assigned once, with its operation count.

use super::*;
use std::collections::{BTreeSet, HashMap, HashSet};

/// Expressions and argument names of a lowered kernel: all that its lowering depends on.
type LoweringKey = (Vec<Atom>, Vec<String>);

/// [`lower_kernel`]'s results for one model, keyed by the expressions and the argument names
/// (all the lowering reads): the form choice lowers every candidate to count its operations,
/// and the emitter lowers the chosen one again.
#[derive(Default)]
pub struct Lowerings {
    done: HashMap<LoweringKey, Lowered>,
}

impl Lowerings {
    /// [`lower_kernel`], remembered.
    pub fn lower(&mut self, ns: &Namespace, k: &KernelIr) -> Result<Lowered, EmitError> {
        let key: LoweringKey = (
            k.exprs.clone(),
            k.args.iter().map(|a| a.name.clone()).collect(),
        );
        if let Some(l) = self.done.get(&key) {
            return Ok(l.clone());
        }
        let l = lower_kernel(ns, k)?;
        self.done.insert(key, l.clone());
        Ok(l)
    }
}

/// Lower a kernel's expressions through symbolica's evaluator to Rust statements; the
/// kernel's arguments are the symbols of namespace `ns`. A pure function of its inputs
/// ([`Lowerings::lower`] remembers its results for one model).
pub fn lower_kernel(ns: &Namespace, k: &KernelIr) -> Result<Lowered, EmitError> {
    let params: Vec<Atom> = k.args.iter().map(|a| ns.var(&a.name)).collect();
    let ev = Atom::evaluator_multiple(&k.exprs, &params)
        .optimization_settings(OptimizationSettings::default().cores(1))
        .build()
        .map_err(|e| EmitError::Evaluator(e.to_string()))?;
    let ev = ev.map_coeff(&|c| c.re.to_f64());
    let ins = ev.export_instructions();
    if !ins.sub_evaluators.is_empty() {
        return Err(EmitError::SubEvaluators);
    }
    let mut lw = Lowerer {
        k,
        constants: &ins.constants,
        fresh: 0,
        temp_name: HashMap::new(),
        out_name: vec![None; k.exprs.len()],
        ops: OpCount::default(),
        stmts: Vec::new(),
        trig: HashMap::new(),
        def: HashMap::new(),
        pure: HashSet::new(),
        hoisted: Vec::new(),
        prelude_ops: OpCount::default(),
    };
    lw.pair_angles(&trig_angles(&ins.instructions));
    for inst in &ins.instructions {
        lw.instruction(inst)?;
    }
    let Lowerer {
        stmts,
        ops,
        fresh,
        out_name,
        hoisted,
        prelude_ops,
        ..
    } = lw;
    let mut outs = Vec::new();
    for (i, o) in out_name.into_iter().enumerate() {
        outs.push(o.ok_or_else(|| EmitError::NeverWritten(k.outputs[i].0.clone()))?);
    }
    let prelude: Vec<&TokenStream> = stmts
        .iter()
        .zip(&hoisted)
        .filter(|(_, h)| !h.is_empty())
        .map(|(s, _)| s)
        .collect();
    let rest: Vec<&TokenStream> = stmts
        .iter()
        .zip(&hoisted)
        .filter(|(_, h)| h.is_empty())
        .map(|(s, _)| s)
        .collect();
    // the prepared struct keeps what the rest and the outputs read
    let mut read = HashSet::new();
    for st in &rest {
        idents((*st).clone(), &mut read);
    }
    let hoisted: Vec<Ident> = hoisted
        .into_iter()
        .flatten()
        .filter(|h| read.contains(&h.to_string()) || outs.contains(h))
        .collect();
    Ok(Lowered {
        body: quote!(#(#stmts)*),
        ops,
        temps: fresh - outs.len(),
        outs,
        prelude: quote!(#(#prelude)*),
        rest: quote!(#(#rest)*),
        hoisted,
        prelude_ops,
    })
}

type Ident = proc_macro2::Ident;

/// Every identifier in `ts`, into `out`.
fn idents(ts: TokenStream, out: &mut HashSet<String>) {
    for t in ts {
        match t {
            proc_macro2::TokenTree::Ident(i) => {
                out.insert(i.to_string());
            }
            proc_macro2::TokenTree::Group(g) => idents(g.stream(), out),
            _ => {}
        }
    }
}

fn is_trig(f: &str) -> bool {
    f == "sin" || f == "cos"
}

fn fun_name(f: &symbolica::atom::Symbol) -> String {
    f.get_name().rsplit("::").next().unwrap_or("").to_string()
}

fn key(s: &Slot) -> String {
    format!("{s:?}")
}

/// `a + b` of two distinct arguments: their indices.
fn sum_of_two(args: &[Slot]) -> Option<(usize, usize)> {
    match args {
        [Slot::Param(i), Slot::Param(j)] if i != j => Some((*i, *j)),
        _ => None,
    }
}

/// One sin/cos pair per angle: every input whose sine or cosine the kernel takes, or that
/// enters an angle sum `a + b` whose sine or cosine it takes, gets one `sin_cos` at the top
/// (`crate::model::sin_cos`, the runtime's, vectorized across a batch's lanes); the sum's
/// sine and cosine then come from the addition formulas (4 multiplications, 2 additions)
/// instead of another call. These are the angles, by argument index.
fn trig_angles(instructions: &[Instruction]) -> BTreeSet<usize> {
    let mut angles = BTreeSet::new();
    let mut def: HashMap<String, (usize, usize)> = Default::default();
    for inst in instructions {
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
    angles
}

/// The state of one kernel's lowering. Single assignment: every instruction result gets a
/// fresh name `t<N>`; a slot that the evaluator reuses is renamed, and outputs are read from
/// the last name written to them.
struct Lowerer<'a> {
    k: &'a KernelIr,
    constants: &'a [f64],
    fresh: usize,
    temp_name: HashMap<usize, Ident>,
    out_name: Vec<Option<Ident>>,
    ops: OpCount,
    stmts: Vec<TokenStream>,
    /// Each angle's `(sin, cos)` names.
    trig: HashMap<usize, (Ident, Ident)>,
    /// Slots that hold a sum of two arguments (for the addition formulas).
    def: HashMap<String, (usize, usize)>,
    /// Names whose value depends on the parameters (and constants) alone.
    pure: HashSet<Ident>,
    /// Per statement, the names it defines if it depends on the parameters alone (the
    /// prelude a prepared kernel computes once per parameter set), else empty.
    hoisted: Vec<Vec<Ident>>,
    /// The prelude's operations.
    prelude_ops: OpCount,
}

impl Lowerer<'_> {
    /// The `sin_cos` of each angle, at the top.
    fn pair_angles(&mut self, angles: &BTreeSet<usize>) {
        for &i in angles {
            let (sn, cs) = (
                format_ident!("t{}", self.fresh),
                format_ident!("t{}", self.fresh + 1),
            );
            self.fresh += 2;
            self.ops.funcs += 1;
            let a = format_ident!("{}", self.k.args[i].name);
            // the runtime's `sin_cos` (one implementation for `f64` and for a batch's lanes)
            self.stmts
                .push(quote!(let (#sn, #cs) = crate::model::sin_cos(#a);));
            if self.k.args[i].group == ArgGroup::Param {
                self.pure.insert(sn.clone());
                self.pure.insert(cs.clone());
                self.hoisted.push(vec![sn.clone(), cs.clone()]);
                self.prelude_ops.funcs += 1;
            } else {
                self.hoisted.push(Vec::new());
            }
            self.trig.insert(i, (sn, cs));
        }
    }

    /// A slot read: an argument, a constant, or the name last written to a temporary or an
    /// output.
    fn slot(&self, s: &Slot) -> Result<TokenStream, EmitError> {
        Ok(match s {
            Slot::Param(i) => {
                let id = format_ident!("{}", self.k.args[*i].name);
                quote!(#id)
            }
            Slot::Const(i) => lit(self.constants[*i])?,
            Slot::Temp(i) => {
                let id = self
                    .temp_name
                    .get(i)
                    .ok_or_else(|| EmitError::ReadBeforeWrite(format!("temporary {i}")))?;
                quote!(#id)
            }
            Slot::Out(i) => {
                let id = self.out_name[*i]
                    .as_ref()
                    .ok_or_else(|| EmitError::ReadBeforeWrite(format!("output {i}")))?;
                quote!(#id)
            }
        })
    }

    fn slots(&self, args: &[Slot]) -> Result<Vec<TokenStream>, EmitError> {
        args.iter().map(|a| self.slot(a)).collect()
    }

    /// Does a slot read depend on the parameters (and constants) alone?
    fn slot_pure(&self, s: &Slot) -> bool {
        match s {
            Slot::Param(i) => self.k.args[*i].group == ArgGroup::Param,
            Slot::Const(_) => true,
            Slot::Temp(i) => self.temp_name.get(i).is_some_and(|n| self.pure.contains(n)),
            Slot::Out(i) => self.out_name[*i]
                .as_ref()
                .is_some_and(|n| self.pure.contains(n)),
        }
    }

    /// Record the statement just pushed, which wrote the name last made by `target`: hoisted
    /// when `pure`, with the operations it added since `before`.
    fn record(&mut self, pure: bool, before: OpCount) {
        let name = format_ident!("t{}", self.fresh - 1);
        if pure {
            self.pure.insert(name.clone());
            self.hoisted.push(vec![name]);
            let o = self.ops;
            self.prelude_ops.adds += o.adds - before.adds;
            self.prelude_ops.muls += o.muls - before.muls;
            self.prelude_ops.divs += o.divs - before.divs;
            self.prelude_ops.funcs += o.funcs - before.funcs;
            self.prelude_ops.pows += o.pows - before.pows;
        } else {
            self.hoisted.push(Vec::new());
        }
    }

    /// A slot written: a fresh name.
    fn target(&mut self, s: &Slot) -> Result<TokenStream, EmitError> {
        let id = format_ident!("t{}", self.fresh);
        self.fresh += 1;
        match s {
            Slot::Temp(i) => {
                self.temp_name.insert(*i, id.clone());
            }
            Slot::Out(i) => self.out_name[*i] = Some(id.clone()),
            other => return Err(EmitError::BadTarget(format!("{other:?}"))),
        }
        Ok(quote!(#id))
    }

    /// One instruction as one statement.
    fn instruction(&mut self, inst: &Instruction) -> Result<(), EmitError> {
        let before = self.ops;
        let pure = match inst {
            Instruction::Add(_, args, _) | Instruction::Mul(_, args, _) => {
                args.iter().all(|a| self.slot_pure(a))
            }
            Instruction::Pow(_, b, _, _) | Instruction::Assign(_, b) => self.slot_pure(b),
            Instruction::Powf(_, b, e, _) => self.slot_pure(b) && self.slot_pure(e),
            _ => false,
        };
        let st = match inst {
            Instruction::Add(o, args, _) => {
                match sum_of_two(args) {
                    Some(p) => self.def.insert(key(o), p),
                    None => self.def.remove(&key(o)),
                };
                self.ops.adds += args.len().saturating_sub(1);
                let a = self.slots(args)?;
                let o = self.target(o)?;
                let e = join(&a, quote!(+));
                quote!(let #o = #e;)
            }
            Instruction::Mul(o, args, _) => {
                self.def.remove(&key(o));
                self.ops.muls += args.len().saturating_sub(1);
                let a = self.slots(args)?;
                let o = self.target(o)?;
                let e = join(&a, quote!(*));
                quote!(let #o = #e;)
            }
            Instruction::Pow(o, b, e, _) => {
                self.def.remove(&key(o));
                let b = self.slot(b)?;
                let o = self.target(o)?;
                match *e {
                    -1 => {
                        self.ops.divs += 1;
                        quote!(let #o = 1.0 / #b;)
                    }
                    2 => {
                        self.ops.muls += 1;
                        quote!(let #o = #b * #b;)
                    }
                    -2 => {
                        self.ops.muls += 1;
                        self.ops.divs += 1;
                        quote!(let #o = 1.0 / (#b * #b);)
                    }
                    e => {
                        self.ops.pows += 1;
                        let e = e as i32;
                        quote!(let #o = #b.powi(#e);)
                    }
                }
            }
            Instruction::Powf(o, b, e, _) => {
                self.def.remove(&key(o));
                self.ops.pows += 1;
                let (b, e) = (self.slot(b)?, self.slot(e)?);
                let o = self.target(o)?;
                quote!(let #o = #b.powf(#e);)
            }
            Instruction::Fun(o, f, _) => {
                let (s, _tags, args) = &**f;
                return self.function(o, fun_name(s), args);
            }
            Instruction::Assign(o, v) => {
                self.def.remove(&key(o));
                let v = self.slot(v)?;
                let o = self.target(o)?;
                quote!(let #o = #v;)
            }
            other => return Err(EmitError::Branching(format!("{other:?}"))),
        };
        self.stmts.push(st);
        self.record(pure, before);
        Ok(())
    }

    /// A function of one argument; the sine or cosine of an angle or of a sum of two from
    /// their `sin_cos` pairs.
    fn function(&mut self, o: &Slot, name: String, args: &[Slot]) -> Result<(), EmitError> {
        let before = self.ops;
        let pair_pure = |lw: &Self, i: &usize| {
            lw.trig
                .get(i)
                .is_some_and(|(s, c)| lw.pure.contains(s) && lw.pure.contains(c))
        };
        let pure = match (args, name.as_str()) {
            ([Slot::Param(i)], f) if is_trig(f) => pair_pure(self, i),
            ([a], f) if is_trig(f) => match self.def.get(&key(a)) {
                Some((i, j)) => pair_pure(self, i) && pair_pure(self, j),
                None => self.slot_pure(a),
            },
            ([a], _) => self.slot_pure(a),
            _ => false,
        };
        let from_pairs = {
            let pair = |i: &usize| {
                self.trig
                    .get(i)
                    .expect("every trigonometric angle is paired")
            };
            match (args, name.as_str()) {
                ([Slot::Param(i)], "sin") => {
                    let s = &pair(i).0;
                    Some(quote!(#s))
                }
                ([Slot::Param(i)], "cos") => {
                    let c = &pair(i).1;
                    Some(quote!(#c))
                }
                ([a], f) if is_trig(f) => self.def.get(&key(a)).map(|(i, j)| {
                    let ((si, ci), (sj, cj)) = (pair(i), pair(j));
                    if f == "sin" {
                        quote!(#si * #cj + #ci * #sj)
                    } else {
                        quote!(#ci * #cj - #si * #sj)
                    }
                }),
                _ => None,
            }
        };
        let summed = matches!(args, [a] if is_trig(&name) && !matches!(a, Slot::Param(_)))
            && from_pairs.is_some();
        if summed {
            self.ops.muls += 2;
            self.ops.adds += 1;
        }
        self.def.remove(&key(o));
        if let Some(e) = from_pairs {
            let o = self.target(o)?;
            self.stmts.push(quote!(let #o = #e;));
            self.record(pure, before);
            return Ok(());
        }
        self.ops.funcs += 1;
        if args.len() != 1 {
            return Err(EmitError::Arity {
                name,
                arity: args.len(),
            });
        }
        let a = self.slot(&args[0])?;
        let m = match name.as_str() {
            "sin" | "cos" | "exp" | "sqrt" | "abs" => format_ident!("{}", name),
            "log" => format_ident!("ln"),
            other => return Err(EmitError::NoLowering(other.to_string())),
        };
        let o = self.target(o)?;
        self.stmts.push(quote!(let #o = #a.#m();));
        self.record(pure, before);
        Ok(())
    }
}
