//! The runtime glue: the `Model` trait implementation of a model with a `[runtime]` section
//! (its descriptor, and the dispatch from the runtime's slices to the typed kernels).

use super::*;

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

/// Where the prepared values of the runtime's hot kernels sit in a prepared parameter slice
/// (`crate::model::Model::prepare`: the parameters, then each kernel's `<Kernel>Prepared`
/// values in this order).
#[derive(Default)]
struct Layout {
    /// `(kernel, offset after the parameters, its batched form has a prepared form)`.
    entries: Vec<(String, usize, bool)>,
}

impl Layout {
    /// The kernels the runtime calls on every right-hand side or step (each mode's rates and
    /// coupling, the chart's regularity, the heading law's kernels) that have a prepared form.
    fn of(
        rt: &crate::model::Runtime,
        kernels: &[KernelIr],
        prepared: &[(String, usize, bool)],
    ) -> Layout {
        let mut hot: Vec<usize> = Vec::new();
        for m in &rt.modes {
            hot.push(m.accelerations);
            hot.extend(m.coupling);
        }
        hot.push(rt.regularity);
        if let Some(c) = &rt.control {
            hot.extend([c.heading, c.turn]);
            hot.extend(c.step.map(|s| s.0));
        }
        let mut layout = Layout::default();
        let mut off = 0;
        for j in hot {
            let name = &kernels[j].name;
            if layout.entries.iter().any(|e| &e.0 == name) {
                continue;
            }
            if let Some((_, n, lanes)) = prepared.iter().find(|p| &p.0 == name) {
                layout.entries.push((name.clone(), off, *lanes));
                off += n;
            }
        }
        layout
    }

    fn get(&self, kernel: &str) -> Option<(usize, bool)> {
        self.entries
            .iter()
            .find(|e| e.0 == kernel)
            .map(|e| (e.1, e.2))
    }

    /// `Model::prepare`'s body: the parameters, then each kernel's prepared values.
    fn prepare_body(&self) -> TokenStream {
        let calls = self.entries.iter().map(|(k, _, _)| {
            let pf = format_ident!("prepare_{}", k);
            quote!(#pf(&ps).extend_into(&mut v);)
        });
        quote! {
            let ps = Params::from_slice(p);
            let mut v = Vec::with_capacity(Params::COUNT + PREPARED_LEN);
            v.extend_from_slice(&p[..Params::COUNT]);
            #(#calls)*
            debug_assert_eq!(v.len(), Params::COUNT + PREPARED_LEN);
            v
        }
    }

    /// The number of prepared values after the parameters.
    fn len(&self) -> TokenStream {
        let lens = self.entries.iter().map(|(k, _, _)| {
            let t = format_ident!("{}Prepared", camel(k));
            quote!(+ #t::LEN)
        });
        quote!(0 #(#lens)*)
    }
}

/// A call of kernel `k` from the runtime's slices. With a prepared form in `layout`, the call
/// reads the kernel's prepared values where `p` is a prepared parameter slice (longer than the
/// parameters), and evaluates the plain kernel otherwise: the same results, bit for bit.
fn kernel_call(
    model: &Model,
    rt: &crate::model::Runtime,
    k: &KernelIr,
    chart_first: bool,
    layout: &Layout,
) -> Result<TokenStream, EmitError> {
    let fields = glue_input(model, rt, k, chart_first)?
        .into_iter()
        .map(|(id, e)| quote!(#id: #e,));
    let in_ty = format_ident!("{}In", camel(&k.name));
    let f = format_ident!("{}", k.name);
    Ok(match layout.get(&k.name) {
        None => quote!(#f(&Params::from_slice(p), &#in_ty { #(#fields)* })),
        Some((off, _)) => {
            let fp = format_ident!("{}_prepared", k.name);
            let prep_ty = format_ident!("{}Prepared", camel(&k.name));
            quote!({
                let ps = Params::from_slice(p);
                let input = #in_ty { #(#fields)* };
                if p.len() > Params::COUNT {
                    #fp(&ps, &#prep_ty::from_slice(&p[Params::COUNT + #off..]), &input)
                } else {
                    #f(&ps, &input)
                }
            })
        }
    })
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
    prepared: &[(String, usize, bool)],
) -> Result<TokenStream, EmitError> {
    let Some(rt) = &model.runtime else {
        return Ok(quote!());
    };
    let layout = Layout::of(rt, kernels, prepared);
    let prepare_body = layout.prepare_body();
    let prepared_len = layout.len();
    let params_impl = params_impl(model);
    let descriptor = descriptor(model, rt, kernels, counts, kinds);
    let call_arms = call_arms(kernels);
    let lanes_call_arms = lanes_call_arms(model, kernels, counts);
    // rates and coupling, per mode
    let mut rate_arms = Vec::new();
    let mut coupling_arms = Vec::new();
    let (mut batch_items, mut batch_arms, mut interleaved_arms) =
        (Vec::new(), Vec::new(), Vec::new());
    for (mi, m) in rt.modes.iter().enumerate() {
        rate_arms.push(rate_arm(model, rt, kernels, mi, m, &layout)?);
        if let (Some(ck), Some(platform)) = (m.coupling, rt.platform) {
            let ck = &kernels[ck];
            let (arm, lanes) = coupling_arm(model, rt, ck, mi, m, platform, &layout)?;
            coupling_arms.push(arm);
            if counts
                .iter()
                .any(|(n, o)| n == &ck.name && o.total() <= LANES_MAX_OPS)
            {
                let arm = lanes_arm(model, rt, ck, mi, lanes, &layout)?;
                batch_items.push(arm.items);
                batch_arms.push(arm.batch);
                interleaved_arms.push(arm.interleaved);
            }
        }
    }
    let (energy_body, residual_body, draw_body) = optional_bodies(model, rt, kernels)?;
    let reg_call = kernel_call(model, rt, &kernels[rt.regularity], true, &layout)?;
    let (heading_body, turn_body) = control_bodies(model, rt, kernels, &layout)?;
    let step_body = step_body(model, rt, kernels, &layout)?;
    Ok(quote! {
        #params_impl
        #descriptor
        /// The number of values [`Runtime`]'s `prepare` appends to the parameters: the
        /// prepared values of the kernels the runtime calls on every step.
        pub const PREPARED_LEN: usize = #prepared_len;
        /// This model, for the runtime (see `crate::model::Model`).
        #[derive(Debug, Clone, Copy, Default)]
        pub struct Runtime;
        #(#batch_items)*
        /// The instance the runtime's registry holds.
        pub static MODEL: Runtime = Runtime;
        #[allow(unused_variables)]
        impl crate::model::Model for Runtime {
            fn descriptor(&self) -> &'static crate::model::Descriptor { &DESCRIPTOR }
            fn prepare(&self, p: &[f64]) -> Vec<f64> { #prepare_body }
            fn call_kernel(&self, kernel: usize, p: &[f64], x: &[f64], out: &mut [f64]) {
                match kernel {
                    #(#call_arms)*
                    _ => panic!("kernel {kernel} out of range"),
                }
            }
            fn call_kernel_lanes(&self, kernel: usize, p: &[f64], x: &[[f64; crate::model::LANES]], out: &mut [[f64; crate::model::LANES]]) -> bool {
                match kernel {
                    #(#lanes_call_arms)*
                    _ => false,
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
                    #(#batch_arms)*
                    _ => crate::model::coupling_batch_scalar(self, mode, p, s, vel, c),
                }
            }
            #[allow(unused_variables)]
            fn coupling_batch_interleaved(&self, mode: usize, p: &[f64], s: &crate::model::LaneState, vel: [f64; 2], c: &mut crate::model::LaneCoupling) -> bool {
                match mode {
                    #(#interleaved_arms)*
                    _ => false,
                }
            }
            fn energy(&self, p: &[f64], q: &[f64], qd: &[f64], vel: [f64; 2]) -> Option<(f64, f64)> { #energy_body }
            fn residuals(&self, p: &[f64], q: &[f64], qd: &[f64], out: &mut [f64]) -> bool { #residual_body }
            fn draw(&self, p: &[f64], q: &[f64], out: &mut [f64]) -> bool { #draw_body }
            fn regularity(&self, p: &[f64], q: &[f64]) -> f64 { (#reg_call).det }
            fn heading_affine(&self, p: &[f64], q: &[f64], u: &[f64]) -> Option<[f64; 3]> { #heading_body }
            fn turn(&self, p: &[f64], q: &[f64], u: &[f64]) -> Option<crate::model::Turn> { #turn_body }
            #[inline]
            fn heading_step(&self, p: &[f64], q: &[f64], u: &[f64], vel: [f64; 2], s: &mut crate::model::HeadingStep) -> bool { #step_body }
        }
    })
}

/// `Params::from_slice`, `to_vec` and `COUNT`, in declaration order.
fn params_impl(model: &Model) -> TokenStream {
    let from_fields = model.param_order.iter().enumerate().map(|(j, &i)| {
        let id = format_ident!("{}", model.parameters[i].name);
        quote!(#id: p[#j],)
    });
    let to_fields = model.param_order.iter().map(|&i| {
        let id = format_ident!("{}", model.parameters[i].name);
        quote!(self.#id,)
    });
    let np = model.parameters.len();

    quote! {
        impl Params {
            /// Parameters from a slice in declaration order (the order of [`DESCRIPTOR`]`.params`).
            #[inline(always)]
            pub fn from_slice(p: &[f64]) -> Params { Params { #(#from_fields)* } }
            /// The parameters as a slice in declaration order.
            pub fn to_vec(&self) -> Vec<f64> { vec![#(#to_fields)*] }
            /// Number of parameters.
            pub const COUNT: usize = #np;
        }
    }
}

/// The `DESCRIPTOR` static: what the runtime knows about the model.
fn descriptor(
    model: &Model,
    rt: &crate::model::Runtime,
    kernels: &[KernelIr],
    counts: &[(String, OpCount)],
    kinds: &[&str],
) -> TokenStream {
    let chart = &model.charts[rt.chart];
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
    let (control, shorthand) = roles(model, rt);
    let geometry = geometry_info(model);
    let (mname, mdoc, msrc, cname) = (&model.name, &model.doc, &model.path, &chart.name);
    quote! {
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
            geometry: #geometry,
        };
    }
}

/// The descriptor's `geometry` entry.
fn geometry_info(model: &Model) -> TokenStream {
    let Some(g) = &model.geometry else {
        return quote!(None);
    };
    let shape = &g.shape;
    let (g0, g1, g2) = (g.group[0], g.group[1], g.group[2]);
    let [fx, fy, fh] = &g.frame_text;
    let opt = |k: Option<usize>| match k {
        Some(k) => quote!(Some(#k)),
        None => quote!(None),
    };
    let (conn, sing, frame, partials) = (g.connection, g.singular, g.frame, g.connection_partials);
    let (curv, gamma, rate) = (opt(g.curvature), opt(g.gamma), opt(g.momentum_rate));
    let momentum = match g.momentum {
        Some((c, f)) => {
            let chart = &model.charts[c];
            let (cn, fv) = (&chart.name, &chart.velocities[f]);
            quote!(Some((#cn, #fv)))
        }
        None => quote!(None),
    };
    quote!(Some(crate::model::GeometryInfo {
        shape: &[#(#shape),*],
        group: [#g0, #g1, #g2],
        frame: [#fx, #fy, #fh],
        connection: #conn,
        curvature: #curv,
        gamma: #gamma,
        momentum_rate: #rate,
        singular: #sing,
        frame_kernel: #frame,
        connection_partials: #partials,
        momentum: #momentum,
    }))
}

/// The descriptor's `control` and `shorthand` entries (parameters by declaration-order index).
fn roles(model: &Model, rt: &crate::model::Runtime) -> (TokenStream, TokenStream) {
    let decl_index = |i: usize| model.param_order.iter().position(|&j| j == i).unwrap_or(0);
    let control = match &rt.control {
        Some(c) => {
            let (j, jv, s) = (c.joint, c.joint_velocity, c.speed);
            quote!(Some(crate::model::ControlInfo { joint: #j, joint_velocity: #jv, speed: #s }))
        }
        None => quote!(None),
    };
    let shorthand = match &rt.shorthand {
        Some(sh) => {
            let h = sh.head.map(decl_index);
            let t = sh.tail.map(decl_index);
            let sp = sh.spring.map(decl_index);
            let (j, jv) = (sh.joint, sh.joint_velocity);
            let (h0, h1, h2, t0, t1, t2, s0, s1) =
                (h[0], h[1], h[2], t[0], t[1], t[2], sp[0], sp[1]);
            quote!(Some(crate::model::ShorthandInfo { head: [#h0, #h1, #h2], tail: [#t0, #t1, #t2], spring: [#s0, #s1], joint: #j, joint_velocity: #jv }))
        }
        None => quote!(None),
    };

    (control, shorthand)
}

/// `call_kernel`'s arms: every kernel by its index, on slices in the order of its `inputs`
/// and `outputs`.
fn call_arms(kernels: &[KernelIr]) -> Vec<TokenStream> {
    kernels
        .iter()
        .enumerate()
        .map(|(j, k)| {
            let f = format_ident!("{}", k.name);
            let in_ty = format_ident!("{}In", camel(&k.name));
            let fields = input_idents(k)
                .into_iter()
                .enumerate()
                .map(|(i, id)| quote!(#id: x[#i],));
            let outs = output_idents(k)
                .into_iter()
                .enumerate()
                .map(|(i, id)| quote!(out[#i] = o.#id;));
            quote!(#j => { let o = #f(&Params::from_slice(p), &#in_ty { #(#fields)* }); #(#outs)* })
        })
        .collect()
}

/// `call_kernel_lanes`' arms: the geometric kernels with a batched form, one parameter set in
/// every lane.
fn lanes_call_arms(
    model: &Model,
    kernels: &[KernelIr],
    counts: &[(String, OpCount)],
) -> Vec<TokenStream> {
    super::kernels::geometry_lanes(model)
        .into_iter()
        .filter(|&j| {
            counts
                .iter()
                .any(|(n, o)| n == &kernels[j].name && o.total() <= LANES_MAX_OPS)
        })
        .map(|j| {
            let k = &kernels[j];
            let f = format_ident!("{}_lanes", k.name);
            let in_ty = format_ident!("{}InLanes", camel(&k.name));
            let fields = input_idents(k)
                .into_iter()
                .enumerate()
                .map(|(i, id)| quote!(#id: crate::model::LaneOps::new(x[#i]),));
            let outs = output_idents(k)
                .into_iter()
                .enumerate()
                .map(|(i, id)| quote!(out[#i] = crate::model::LaneOps::to_array(o.#id);));
            quote!(#j => {
                let ps = Params::from_slice(p);
                let o = #f::<crate::model::Lanes>(&ParamsLanes::from_lanes([&ps, &ps, &ps, &ps]), &#in_ty { #(#fields)* });
                #(#outs)*
                true
            })
        })
        .collect()
}

/// `rates`' arm for mode `mi`: its accelerations kernel into `qdot` and `udot`.
fn rate_arm(
    model: &Model,
    rt: &crate::model::Runtime,
    kernels: &[KernelIr],
    mi: usize,
    m: &crate::model::Mode,
    layout: &Layout,
) -> Result<TokenStream, EmitError> {
    use crate::model::{derivative_name, velocity_name};
    let chart = &model.charts[rt.chart];
    let ak = &kernels[m.accelerations];
    let call = kernel_call(model, rt, ak, true, layout)?;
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
    Ok(quote!(#mi => { let o = #call; #(#sets)* }))
}

/// `coupling_into`'s arm for mode `mi` (its coupling kernel `ck`), and the same assignments
/// into a batch's `LaneCoupling` for its batched arm.
fn coupling_arm(
    model: &Model,
    rt: &crate::model::Runtime,
    ck: &KernelIr,
    mi: usize,
    m: &crate::model::Mode,
    (vel, acc): ([usize; 2], [usize; 2]),
    layout: &Layout,
) -> Result<(TokenStream, Vec<TokenStream>), EmitError> {
    use crate::model::{derivative_name, velocity_name};
    let chart = &model.charts[rt.chart];
    let call = kernel_call(model, rt, ck, true, layout)?;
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
    Ok((
        quote!(#mi => {
            let o = #call;
            #(#sets)*
            true
        }),
        lsets,
    ))
}

/// The batched coupling kernel's call in `batch_<mode>`: its prepared batched form for
/// robots prepared by the runtime (`Model::prepare`, per lane or interleaved), else its plain
/// batched form.
fn lanes_call(ck: &KernelIr, layout: &Layout) -> TokenStream {
    let base = camel(&ck.name);
    let lf = format_ident!("{}_lanes", ck.name);
    let plain = quote!(#lf::<L>(&pl, &input));
    // robots prepared by the runtime (`Model::prepare`): the prepared batched form
    match layout.get(&ck.name) {
        Some((off, true)) => {
            let lpf = format_ident!("{}_prepared_lanes", ck.name);
            let (prep_ty, lprep_ty) = (
                format_ident!("{}Prepared", base),
                format_ident!("{}PreparedLanes", base),
            );
            quote!(match p {
                crate::model::BatchParams::PerLane(p) if p[0].len() > Params::COUNT => {
                    let pre = [
                        #prep_ty::from_slice(&p[0][Params::COUNT + #off..]),
                        #prep_ty::from_slice(&p[1][Params::COUNT + #off..]),
                        #prep_ty::from_slice(&p[2][Params::COUNT + #off..]),
                        #prep_ty::from_slice(&p[3][Params::COUNT + #off..]),
                    ];
                    #lpf::<L>(&pl, &#lprep_ty::from_lanes([&pre[0], &pre[1], &pre[2], &pre[3]]), &input)
                }
                crate::model::BatchParams::Interleaved(v) if v.len() > crate::model::LANES * Params::COUNT => {
                    #lpf::<L>(&pl, &#lprep_ty::from_interleaved(&v[crate::model::LANES * (Params::COUNT + #off)..]), &input)
                }
                _ => #plain,
            })
        }
        _ => plain,
    }
}

/// A mode's batched coupling: its functions (`batch_<mi>` on a lane type, `batch_<mi>_wide` and
/// `batch_<mi>_wide_interleaved` compiled for AVX) and its arms of `coupling_batch` (the lanes'
/// own slices: AVX where the processor has it, else each robot through the scalar kernel) and
/// of `coupling_batch_interleaved` (the lanes' slices interleaved once by the runtime: AVX, or
/// false for the caller to fall back).
struct LanesArm {
    items: TokenStream,
    batch: TokenStream,
    interleaved: TokenStream,
}

/// [`LanesArm`] of mode `mi`, whose coupling kernel is `ck`.
fn lanes_arm(
    model: &Model,
    rt: &crate::model::Runtime,
    ck: &KernelIr,
    mi: usize,
    lsets: Vec<TokenStream>,
    layout: &Layout,
) -> Result<LanesArm, EmitError> {
    let fields = glue_input(model, rt, ck, true)?;
    // each input's lanes: a state entry's row of the batch, or a splat velocity
    let lfields = fields
        .iter()
        .map(|(id, e)| quote!(#id: crate::model::IntoLanes::into_lanes(#e),));
    let base = camel(&ck.name);
    let lin_ty = format_ident!("{}InLanes", base);
    let call = lanes_call(ck, layout);
    let f = format_ident!("batch_{}", mi);
    let fw = format_ident!("batch_{}_wide", mi);
    let fwi = format_ident!("batch_{}_wide_interleaved", mi);
    let doc = format!(
        " Mode {mi}'s batched coupling ([`crate::model::Model::coupling_batch`]) on lane type `L`."
    );
    let items = quote! {
        #[doc = #doc]
        #[inline(always)]
        #[allow(unused_variables)]
        fn #f<L: crate::model::LaneOps>(p: crate::model::BatchParams<'_>, s: &crate::model::LaneState, vel: [f64; 2], c: &mut crate::model::LaneCoupling)
        where
            f64: core::ops::Add<L, Output = L> + core::ops::Sub<L, Output = L> + core::ops::Mul<L, Output = L> + core::ops::Div<L, Output = L>,
        {
            let (q, u, ud, qdd) = (&s.q, &s.u, &s.ud, &s.qdd);
            let pl = match p {
                crate::model::BatchParams::PerLane(p) => {
                    let ps = [Params::from_slice(p[0]), Params::from_slice(p[1]), Params::from_slice(p[2]), Params::from_slice(p[3])];
                    ParamsLanes::from_lanes([&ps[0], &ps[1], &ps[2], &ps[3]])
                }
                crate::model::BatchParams::Interleaved(v) => ParamsLanes::from_interleaved(v),
            };
            let input = #lin_ty { #(#lfields)* };
            let o = #call;
            #(#lsets)*
        }
        /// [`#f`] on [`crate::model::Wide`] with each lane's slice, compiled for AVX.
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx")]
        fn #fw(p: [&[f64]; crate::model::LANES], s: &crate::model::LaneState, vel: [f64; 2], c: &mut crate::model::LaneCoupling) {
            #f::<crate::model::Wide>(crate::model::BatchParams::PerLane(p), s, vel, c)
        }
        /// [`#f`] on [`crate::model::Wide`] with the lanes' slices interleaved, compiled for AVX.
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx")]
        fn #fwi(v: &[f64], s: &crate::model::LaneState, vel: [f64; 2], c: &mut crate::model::LaneCoupling) {
            #f::<crate::model::Wide>(crate::model::BatchParams::Interleaved(v), s, vel, c)
        }
    };
    let batch = quote!(#mi => {
        // x86_64: AVX where the processor has it, else each robot through the
        // scalar kernel (one batched form to compile, not two); elsewhere the
        // portable lanes
        #[cfg(target_arch = "x86_64")]
        {
            if crate::model::lanes::wide() {
                // SAFETY: `wide()` is true only where the processor has AVX
                unsafe { #fw(p, s, vel, c) };
                return true;
            }
            crate::model::coupling_batch_scalar(self, mode, p, s, vel, c)
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            #f::<crate::model::Lanes>(crate::model::BatchParams::PerLane(p), s, vel, c);
            true
        }
    });
    let interleaved = quote!(#mi => {
        #[cfg(target_arch = "x86_64")]
        {
            if crate::model::lanes::wide() {
                // SAFETY: `wide()` is true only where the processor has AVX
                unsafe { #fwi(p, s, vel, c) };
                return true;
            }
            false
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            #f::<crate::model::Lanes>(crate::model::BatchParams::Interleaved(p), s, vel, c);
            true
        }
    });
    Ok(LanesArm {
        items,
        batch,
        interleaved,
    })
}

/// The bodies of `energy`, `residuals` and `draw` (each `None`/`false` where the model has
/// no such kernel).
fn optional_bodies(
    model: &Model,
    rt: &crate::model::Runtime,
    kernels: &[KernelIr],
) -> Result<(TokenStream, TokenStream, TokenStream), EmitError> {
    let points: Vec<String> = match rt.draw {
        Some(d) => match &model.kernels[d].kind {
            crate::model::KernelKind::Points { points } => {
                points.iter().map(|p| p.0.clone()).collect()
            }
            _ => Vec::new(),
        },
        None => Vec::new(),
    };
    let energy_body = match rt.energy {
        Some(e) => {
            let k = &kernels[e];
            let call = kernel_call(model, rt, k, false, &Layout::default())?;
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
            let call = kernel_call(model, rt, k, false, &Layout::default())?;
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
            let call = kernel_call(model, rt, k, false, &Layout::default())?;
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
    Ok((energy_body, residual_body, draw_body))
}

/// The bodies of `heading_affine` and `turn` (`None` without `[runtime.control]`).
fn control_bodies(
    model: &Model,
    rt: &crate::model::Runtime,
    kernels: &[KernelIr],
    layout: &Layout,
) -> Result<(TokenStream, TokenStream), EmitError> {
    Ok(match &rt.control {
        Some(c) => {
            let hk = &kernels[c.heading];
            let hcall = kernel_call(model, rt, hk, true, layout)?;
            let h: Vec<_> = hk
                .outputs
                .iter()
                .map(|(n, _)| format_ident!("{}", n))
                .collect();
            let (h0, h1, h2) = (&h[0], &h[1], &h[2]);
            let tk = &kernels[c.turn];
            let tcall = kernel_call(model, rt, tk, true, layout)?;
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
    })
}

/// The body of `heading_step`: the free mode's rates affine in the platform acceleration, the
/// heading's control-affine terms and the turn rate's partials from one fused kernel call.
fn step_body(
    model: &Model,
    rt: &crate::model::Runtime,
    kernels: &[KernelIr],
    layout: &Layout,
) -> Result<TokenStream, EmitError> {
    use crate::model::{derivative_name, velocity_name};
    let chart = &model.charts[rt.chart];
    // the fused heading step: the free mode's rates affine in the platform acceleration, the
    // heading's control-affine terms and the turn rate's partials from one kernel call
    Ok(match (&rt.control, rt.platform) {
        (Some(c), Some((_, acc))) if c.step.is_some() => {
            let (fk, rk) = c.step.expect("matched");
            let fk_ir = &kernels[fk];
            let call = kernel_call(model, rt, fk_ir, true, layout)?;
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
    })
}
