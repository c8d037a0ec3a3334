//! The `[runtime]` section: which chart, kernels and joint modes the runtime integrates, the
//! control roles and the two_link-style shorthand. Validated against the kernels it names.

use super::*;

/// The `draw` kernel's index, and the links and wheels between its points.
pub(super) type Drawing = (usize, Vec<(usize, usize)>, Vec<(usize, usize)>);

/// What `[runtime]`'s checks look names up in: the loader (for locations), the model's
/// coordinates, inputs, charts and kernels, and the runtime chart.
struct RtCtx<'a> {
    ld: &'a Loader<'a>,
    coordinates: &'a [String],
    inputs: &'a [Input],
    charts: &'a [Chart],
    chart: usize,
    kernels: &'a [KernelSpec],
}

impl RtCtx<'_> {
    /// A coordinate by name.
    fn coord(&self, s: &Spanned<String>, key: &str) -> Result<usize, ModelError> {
        self.coordinates
            .iter()
            .position(|q| q == s.get_ref())
            .ok_or_else(|| {
                self.ld.err(
                    s.span().start,
                    key,
                    format!(
                        "`{}` is not a coordinate ({})",
                        s.get_ref(),
                        self.coordinates.join(", ")
                    ),
                )
            })
    }

    /// A velocity of the runtime chart by name.
    fn chart_vel(&self, s: &Spanned<String>, key: &str) -> Result<usize, ModelError> {
        let ch = &self.charts[self.chart];
        ch.velocities
            .iter()
            .position(|u| u == s.get_ref())
            .ok_or_else(|| {
                self.ld.err(
                    s.span().start,
                    key,
                    format!(
                        "`{}` is not a velocity of chart `{}` ({})",
                        s.get_ref(),
                        ch.name,
                        ch.velocities.join(", ")
                    ),
                )
            })
    }

    /// A kernel by name.
    fn kernel(&self, s: &Spanned<String>, key: &str) -> Result<usize, ModelError> {
        self.kernels
            .iter()
            .position(|k| &k.name == s.get_ref())
            .ok_or_else(|| {
                self.ld.err(
                    s.span().start,
                    key,
                    format!("no kernel named `{}`", s.get_ref()),
                )
            })
    }

    /// The kernel `s` names is not of the kind `key` needs.
    fn wrong(&self, s: &Spanned<String>, key: &str, want: &str) -> ModelError {
        self.ld.err(
            s.span().start,
            key,
            format!("kernel `{}` must be {want}", s.get_ref()),
        )
    }
}

/// Validate the `[runtime]` section against the kernels it names; adds the `regularity`
/// kernel (the determinant of the runtime chart).
#[allow(clippy::too_many_arguments)]
pub(super) fn load_runtime(
    ld: &Loader,
    rt: &Spanned<RawRuntime>,
    coordinates: &[String],
    inputs: &[Input],
    charts: &[Chart],
    kernels: &mut Vec<KernelSpec>,
    drawing: Option<Drawing>,
    forces: &[Atom],
    parameters: &[Param],
) -> Result<Runtime, ModelError> {
    let r = rt.get_ref();
    let at = rt.span().start;
    let chart = charts
        .iter()
        .position(|c| &c.name == r.chart.get_ref())
        .ok_or_else(|| {
            ld.err(
                r.chart.span().start,
                "runtime.chart",
                format!("no chart named `{}`", r.chart.get_ref()),
            )
        })?;
    let cx = RtCtx {
        ld,
        coordinates,
        inputs,
        charts,
        chart,
        kernels,
    };
    let pos = r.position.get_ref();
    if pos.len() != 2 {
        return Err(ld.err(
            r.position.span().start,
            "runtime.position",
            "`position` names two coordinates, [x, y]",
        ));
    }
    let position = [
        cx.coord(&pos[0], "runtime.position")?,
        cx.coord(&pos[1], "runtime.position")?,
    ];
    let heading = match &r.heading {
        None => None,
        Some(h) => Some(cx.coord(h, "runtime.heading")?),
    };
    let platform = match &r.platform_velocity {
        None => None,
        Some(pv) => Some(cx.platform(pv)?),
    };
    if r.modes.is_empty() {
        return Err(ld.err(
            at,
            "runtime.modes",
            "at least one mode is needed (the kernels that integrate the model)",
        ));
    }
    let modes = r
        .modes
        .iter()
        .enumerate()
        .map(|(mi, m)| cx.mode(mi, m, platform))
        .collect::<Result<Vec<_>, _>>()?;
    let energy = match &r.energy {
        None => None,
        Some(e) => Some(cx.energy(e)?),
    };
    let residuals = match &r.residuals {
        None => None,
        Some(e) => Some(cx.residuals(e)?),
    };
    let control = match &r.control {
        None => None,
        Some(c) => Some(cx.control(c, heading, platform)?),
    };
    let shorthand = match &r.shorthand {
        None => None,
        Some(sh) => Some(cx.shorthand(sh, parameters)?),
    };
    kernels.push(KernelSpec {
        name: "regularity".into(),
        doc: format!(
            "Determinant of [constraints; forms of chart `{}`]: the runtime chart is regular where it is not zero.",
            charts[chart].name
        ),
        kind: KernelKind::Determinant { chart },
        set: Vec::new(),
        outputs: Vec::new(),
        keep: Vec::new(),
        line: ld.loc(at).0,
    });
    let regularity = kernels.len() - 1;
    let dissipation = dissipation(&ld.ns, parameters, forces);
    let (draw, links, wheels) = match drawing {
        Some((k, l, w)) => (Some(k), l, w),
        None => (None, Vec::new(), Vec::new()),
    };
    Ok(Runtime {
        chart,
        position,
        heading,
        platform,
        modes,
        energy,
        residuals,
        regularity,
        draw,
        links,
        wheels,
        control,
        dissipation,
        shorthand,
        scenario_default: r.scenario_default,
    })
}

/// The parameters (indices) that appear in the Lagrangian's non-conservative `forces`.
fn dissipation(ns: &Namespace, parameters: &[Param], forces: &[Atom]) -> Vec<usize> {
    parameters
        .iter()
        .enumerate()
        .filter(|(_, p)| {
            forces
                .iter()
                .any(|f| !f.derivative(ns.sym(&p.name)).is_zero())
        })
        .map(|(i, _)| i)
        .collect()
}

/// The platform's velocity and acceleration inputs.
type PlatformInputs = ([usize; 2], [usize; 2]);

impl RtCtx<'_> {
    /// `platform_velocity`: two declared inputs, each with a `derivative` (the acceleration).
    fn platform(&self, pv: &Spanned<Vec<Spanned<String>>>) -> Result<PlatformInputs, ModelError> {
        let inputs = self.inputs;
        let v = pv.get_ref();
        if v.len() != 2 {
            return Err(self.ld.err(
                pv.span().start,
                "runtime.platform_velocity",
                "`platform_velocity` names two inputs, [X velocity, Y velocity]",
            ));
        }
        let mut vel = [0usize; 2];
        let mut acc = [0usize; 2];
        for a in 0..2 {
            vel[a] = inputs
                .iter()
                .position(|i| &i.name == v[a].get_ref())
                .ok_or_else(|| {
                    self.ld.err(
                        v[a].span().start,
                        "runtime.platform_velocity",
                        format!("`{}` is not a declared input", v[a].get_ref()),
                    )
                })?;
            acc[a] = inputs[vel[a]].derivative.ok_or_else(|| {
                self.ld.err(
                    v[a].span().start,
                    "runtime.platform_velocity",
                    format!(
                        "input `{}` declares no `derivative` (the platform acceleration)",
                        v[a].get_ref()
                    ),
                )
            })?;
        }
        Ok((vel, acc))
    }

    /// `modes[mi]`: its prescribed coordinates and the kernels that integrate it.
    fn mode(
        &self,
        mi: usize,
        m: &Spanned<RawMode>,
        platform: Option<PlatformInputs>,
    ) -> Result<Mode, ModelError> {
        let cx = self;
        let mr = m.get_ref();
        let key = format!("runtime.modes[{mi}]");
        let mut prescribed = Vec::new();
        let mut bordered = Vec::new();
        for p in &mr.prescribed {
            let i = cx.coord(p, &format!("{key}.prescribed"))?;
            match cx.charts[cx.chart]
                .velocities
                .iter()
                .position(|u| *u == velocity_name(&cx.coordinates[i]))
            {
                Some(k) => prescribed.push((i, k)),
                None => bordered.push(i),
            }
        }
        let mut want_bord = bordered.clone();
        want_bord.sort();
        let sorted = |v: &[usize]| {
            let mut v = v.to_vec();
            v.sort();
            v
        };
        let mut want_pres: Vec<usize> = prescribed.iter().map(|p| p.1).collect();
        want_pres.sort();
        let ak = cx.kernel(&mr.accelerations, &format!("{key}.accelerations"))?;
        match &cx.kernels[ak].kind {
            KernelKind::Accelerations {
                chart: c,
                prescribed: kp,
                bordered: kb,
                ..
            } if *c == cx.chart && sorted(kp) == want_pres && sorted(kb) == want_bord => {}
            _ => {
                return Err(cx.wrong(
                    &mr.accelerations,
                    &format!("{key}.accelerations"),
                    &format!(
                        "an `accelerations` kernel of chart `{}` with prescribed = [{}]",
                        cx.charts[cx.chart].name,
                        want_pres
                            .iter()
                            .map(|&k| format!("\"{}\"", cx.charts[cx.chart].velocities[k]))
                            .chain(
                                want_bord
                                    .iter()
                                    .map(|&i| format!("\"{}\"", velocity_name(&cx.coordinates[i])))
                            )
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                ))
            }
        }
        if !cx.kernels[ak].keep.is_empty() {
            return Err(cx.wrong(
                &mr.accelerations,
                &format!("{key}.accelerations"),
                "a kernel with all its outputs (no `keep`)",
            ));
        }
        let coupling = match &mr.coupling {
            None => None,
            Some(cn) => {
                let ck = cx.kernel(cn, &format!("{key}.coupling"))?;
                let ok = match (&cx.kernels[ck].kind, platform) {
                    (
                        KernelKind::Coupling {
                            chart: c,
                            prescribed: kp,
                            bordered: kb,
                            momentum_of,
                            affine_in,
                            ..
                        },
                        Some((vel, acc)),
                    ) => {
                        *c == cx.chart
                            && sorted(kp) == want_pres
                            && sorted(kb) == want_bord
                            && momentum_of[..] == vel[..]
                            && affine_in[..] == acc[..]
                            && cx.kernels[ck].keep.is_empty()
                    }
                    _ => false,
                };
                if !ok {
                    return Err(cx.wrong(
                    cn,
                    &format!("{key}.coupling"),
                    "a `coupling` kernel of the runtime chart, with the mode's `prescribed`, momentum_of = runtime.platform_velocity, affine_in = their derivatives, and no `keep` (and [runtime] needs `platform_velocity`)",
                ));
                }
                Some(ck)
            }
        };
        Ok(Mode {
            prescribed,
            bordered,
            accelerations: ak,
            coupling,
        })
    }

    /// `energy`: an `expressions` kernel with `kinetic` (and optionally `potential`).
    fn energy(&self, e: &Spanned<String>) -> Result<usize, ModelError> {
        let cx = self;
        let k = cx.kernel(e, "runtime.energy")?;
        match &cx.kernels[k].kind {
            KernelKind::Expressions { exprs }
                if exprs.iter().any(|(n, _)| n == "kinetic")
                    && exprs
                        .iter()
                        .all(|(n, _)| n == "kinetic" || n == "potential") => {}
            _ => {
                return Err(cx.wrong(
                    e,
                    "runtime.energy",
                    "an `expressions` kernel with outputs `kinetic` and, optionally, `potential`",
                ))
            }
        }
        Ok(k)
    }

    /// `residuals`: a `constraints` kernel without `keep`.
    fn residuals(&self, e: &Spanned<String>) -> Result<usize, ModelError> {
        let cx = self;
        let k = cx.kernel(e, "runtime.residuals")?;
        if !matches!(cx.kernels[k].kind, KernelKind::Constraints) || !cx.kernels[k].keep.is_empty()
        {
            return Err(cx.wrong(
                e,
                "runtime.residuals",
                "a `constraints` kernel without `keep`",
            ));
        }
        Ok(k)
    }

    /// `control`: the heading laws' kernels and roles.
    fn control(
        &self,
        c: &Spanned<RawControl>,
        heading: Option<usize>,
        platform: Option<PlatformInputs>,
    ) -> Result<Control, ModelError> {
        let cx = self;
        let cr = c.get_ref();
        let h = heading.ok_or_else(|| {
            cx.ld.err(
                c.span().start,
                "runtime.control",
                "heading control needs `runtime.heading`",
            )
        })?;
        let (_, acc) = platform.ok_or_else(|| {
            cx.ld.err(
                c.span().start,
                "runtime.control",
                "heading control needs `runtime.platform_velocity` (the platform is the input)",
            )
        })?;
        let joint = cx.coord(&cr.joint, "runtime.control.joint")?;
        let jv = cx.charts[cx.chart]
            .velocities
            .iter()
            .position(|u| *u == velocity_name(&cx.coordinates[joint]))
            .ok_or_else(|| {
                cx.ld.err(
                    cr.joint.span().start,
                    "runtime.control.joint",
                    format!(
                        "`{}` must be a velocity of chart `{}`",
                        velocity_name(&cx.coordinates[joint]),
                        cx.charts[cx.chart].name
                    ),
                )
            })?;
        let speed = cx.chart_vel(&cr.speed, "runtime.control.speed")?;
        let hk = cx.kernel(&cr.heading, "runtime.control.heading")?;
        match &cx.kernels[hk].kind {
        KernelKind::ControlAffine {
            chart: c,
            target,
            affine_in,
            ..
        } if *c == cx.chart && *target == h && affine_in[..] == acc[..] => {}
        _ => {
            return Err(cx.wrong(
                &cr.heading,
                "runtime.control.heading",
                "a `control_affine` kernel of the runtime chart, target = runtime.heading, affine_in = the platform acceleration",
            ))
        }
    }
        let tk = cx.kernel(&cr.turn, "runtime.control.turn")?;
        match &cx.kernels[tk].kind {
        KernelKind::Partials { chart: c, of, wrt }
            if *c == cx.chart
                && of[..] == [h]
                && wrt[..]
                    == [
                        Wrt::Coordinate(joint),
                        Wrt::ChartVelocity(jv),
                        Wrt::ChartVelocity(speed),
                    ]
                && cx.kernels[tk].keep.is_empty() => {}
        _ => {
            return Err(cx.wrong(
                &cr.turn,
                "runtime.control.turn",
                &format!(
                    "a `partials` kernel of the runtime chart with of = [\"{}\"] and wrt = [\"{}\", \"{}\", \"{}\"]",
                    velocity_name(&cx.coordinates[h]),
                    cx.coordinates[joint],
                    cx.charts[cx.chart].velocities[jv],
                    cx.charts[cx.chart].velocities[speed]
                ),
            ))
        }
    }
        let step = match &cr.step {
            None => None,
            Some(sk) => Some(cx.step(sk, hk, tk, acc)?),
        };
        Ok(Control {
            heading: hk,
            turn: tk,
            joint,
            joint_velocity: jv,
            speed,
            step,
        })
    }

    /// `control.step`: the fused kernel of the heading kernel `hk`, the turn kernel `tk` and
    /// a coupling kernel; returns the fused kernel and that coupling kernel.
    fn step(
        &self,
        sk: &Spanned<String>,
        hk: usize,
        tk: usize,
        acc: [usize; 2],
    ) -> Result<(usize, usize), ModelError> {
        let cx = self;
        let fk = cx.kernel(sk, "runtime.control.step")?;
        let need = format!(
        "a `fused` kernel of exactly `{}`, `{}` and a `coupling` kernel of the runtime chart with no prescribed velocities and affine_in = the platform acceleration",
        cx.kernels[hk].name, cx.kernels[tk].name
    );
        let rates = match &cx.kernels[fk].kind {
            KernelKind::Fused { parts }
                if parts.len() == 3 && parts.contains(&hk) && parts.contains(&tk) =>
            {
                parts.iter().copied().find(|&p| p != hk && p != tk)
            }
            _ => None,
        };
        let ok = rates.filter(|&p| {
        matches!(&cx.kernels[p].kind, KernelKind::Coupling {
            chart: c, prescribed, bordered, affine_in, ..
        } if *c == cx.chart && prescribed.is_empty() && bordered.is_empty() && affine_in[..] == acc[..])
            && cx.kernels[p].keep.is_empty()
            && cx.kernels[p].set.is_empty()
    });
        match ok {
            Some(p) if cx.kernels[fk].keep.is_empty() && cx.kernels[fk].set.is_empty() => {
                Ok((fk, p))
            }
            _ => Err(cx.wrong(sk, "runtime.control.step", &need)),
        }
    }

    /// `shorthand`: which parameters are the links' and the spring's, and the joint.
    fn shorthand(
        &self,
        sh: &Spanned<RawShorthand>,
        parameters: &[Param],
    ) -> Result<Shorthand, ModelError> {
        let cx = self;
        let shr = sh.get_ref();
        let params_of =
            |list: &[Spanned<String>], key: &str, n: usize| -> Result<Vec<usize>, ModelError> {
                if list.len() != n {
                    return Err(cx.ld.err(
                        sh.span().start,
                        key,
                        format!("`{key}` names {n} parameters"),
                    ));
                }
                list.iter()
                    .map(|p| {
                        parameters
                            .iter()
                            .position(|q| &q.name == p.get_ref())
                            .ok_or_else(|| {
                                cx.ld.err(
                                    p.span().start,
                                    key,
                                    format!("`{}` is not a parameter", p.get_ref()),
                                )
                            })
                    })
                    .collect()
            };
        let h = params_of(&shr.head, "runtime.shorthand.head", 3)?;
        let t = params_of(&shr.tail, "runtime.shorthand.tail", 3)?;
        let sp = params_of(&shr.spring, "runtime.shorthand.spring", 2)?;
        let joint = cx.coord(&shr.joint, "runtime.shorthand.joint")?;
        let Some(joint_velocity) = cx.charts[cx.chart]
            .velocities
            .iter()
            .position(|u| *u == velocity_name(&cx.coordinates[joint]))
        else {
            return Err(cx.ld.err(
                shr.joint.span().start,
                "runtime.shorthand.joint",
                format!(
                    "`{}` must be a velocity of chart `{}`",
                    velocity_name(&cx.coordinates[joint]),
                    cx.charts[cx.chart].name
                ),
            ));
        };
        Ok(Shorthand {
            head: [h[0], h[1], h[2]],
            tail: [t[0], t[1], t[2]],
            spring: [sp[0], sp[1]],
            joint,
            joint_velocity,
        })
    }
}
