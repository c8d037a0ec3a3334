//! The `[runtime]` section: which chart, kernels and joint modes the runtime integrates, the
//! control roles and the two_link-style shorthand. Validated against the kernels it names.

use super::*;

/// The `draw` kernel's index, and the links and wheels between its points.
pub(super) type Drawing = (usize, Vec<(usize, usize)>, Vec<(usize, usize)>);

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
    let coord = |s: &Spanned<String>, key: &str| -> Result<usize, ModelError> {
        coordinates
            .iter()
            .position(|q| q == s.get_ref())
            .ok_or_else(|| {
                ld.err(
                    s.span().start,
                    key,
                    format!(
                        "`{}` is not a coordinate ({})",
                        s.get_ref(),
                        coordinates.join(", ")
                    ),
                )
            })
    };
    let chart_vel = |s: &Spanned<String>, key: &str| -> Result<usize, ModelError> {
        charts[chart]
            .velocities
            .iter()
            .position(|u| u == s.get_ref())
            .ok_or_else(|| {
                ld.err(
                    s.span().start,
                    key,
                    format!(
                        "`{}` is not a velocity of chart `{}` ({})",
                        s.get_ref(),
                        charts[chart].name,
                        charts[chart].velocities.join(", ")
                    ),
                )
            })
    };
    let kernel = |s: &Spanned<String>, key: &str| -> Result<usize, ModelError> {
        kernels
            .iter()
            .position(|k| &k.name == s.get_ref())
            .ok_or_else(|| {
                ld.err(
                    s.span().start,
                    key,
                    format!("no kernel named `{}`", s.get_ref()),
                )
            })
    };
    let wrong = |s: &Spanned<String>, key: &str, want: &str| {
        ld.err(
            s.span().start,
            key,
            format!("kernel `{}` must be {want}", s.get_ref()),
        )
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
        coord(&pos[0], "runtime.position")?,
        coord(&pos[1], "runtime.position")?,
    ];
    let heading = match &r.heading {
        None => None,
        Some(h) => Some(coord(h, "runtime.heading")?),
    };
    let platform = match &r.platform_velocity {
        None => None,
        Some(pv) => {
            let v = pv.get_ref();
            if v.len() != 2 {
                return Err(ld.err(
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
                        ld.err(
                            v[a].span().start,
                            "runtime.platform_velocity",
                            format!("`{}` is not a declared input", v[a].get_ref()),
                        )
                    })?;
                acc[a] = inputs[vel[a]].derivative.ok_or_else(|| {
                    ld.err(
                        v[a].span().start,
                        "runtime.platform_velocity",
                        format!(
                            "input `{}` declares no `derivative` (the platform acceleration)",
                            v[a].get_ref()
                        ),
                    )
                })?;
            }
            Some((vel, acc))
        }
    };
    if r.modes.is_empty() {
        return Err(ld.err(
            at,
            "runtime.modes",
            "at least one mode is needed (the kernels that integrate the model)",
        ));
    }
    let mut modes = Vec::new();
    for (mi, m) in r.modes.iter().enumerate() {
        let mr = m.get_ref();
        let key = format!("runtime.modes[{mi}]");
        let mut prescribed = Vec::new();
        let mut bordered = Vec::new();
        for p in &mr.prescribed {
            let i = coord(p, &format!("{key}.prescribed"))?;
            match charts[chart]
                .velocities
                .iter()
                .position(|u| *u == velocity_name(&coordinates[i]))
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
        let ak = kernel(&mr.accelerations, &format!("{key}.accelerations"))?;
        match &kernels[ak].kind {
            KernelKind::Accelerations {
                chart: c,
                prescribed: kp,
                bordered: kb,
                ..
            } if *c == chart && sorted(kp) == want_pres && sorted(kb) == want_bord => {}
            _ => {
                return Err(wrong(
                    &mr.accelerations,
                    &format!("{key}.accelerations"),
                    &format!(
                        "an `accelerations` kernel of chart `{}` with prescribed = [{}]",
                        charts[chart].name,
                        want_pres
                            .iter()
                            .map(|&k| format!("\"{}\"", charts[chart].velocities[k]))
                            .chain(
                                want_bord
                                    .iter()
                                    .map(|&i| format!("\"{}\"", velocity_name(&coordinates[i])))
                            )
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                ))
            }
        }
        if !kernels[ak].keep.is_empty() {
            return Err(wrong(
                &mr.accelerations,
                &format!("{key}.accelerations"),
                "a kernel with all its outputs (no `keep`)",
            ));
        }
        let coupling = match &mr.coupling {
            None => None,
            Some(cn) => {
                let ck = kernel(cn, &format!("{key}.coupling"))?;
                let ok = match (&kernels[ck].kind, platform) {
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
                        *c == chart
                            && sorted(kp) == want_pres
                            && sorted(kb) == want_bord
                            && momentum_of[..] == vel[..]
                            && affine_in[..] == acc[..]
                            && kernels[ck].keep.is_empty()
                    }
                    _ => false,
                };
                if !ok {
                    return Err(wrong(
                        cn,
                        &format!("{key}.coupling"),
                        "a `coupling` kernel of the runtime chart, with the mode's `prescribed`, momentum_of = runtime.platform_velocity, affine_in = their derivatives, and no `keep` (and [runtime] needs `platform_velocity`)",
                    ));
                }
                Some(ck)
            }
        };
        modes.push(Mode {
            prescribed,
            bordered,
            accelerations: ak,
            coupling,
        });
    }
    let energy = match &r.energy {
        None => None,
        Some(e) => {
            let k = kernel(e, "runtime.energy")?;
            match &kernels[k].kind {
                KernelKind::Expressions { exprs }
                    if exprs.iter().any(|(n, _)| n == "kinetic")
                        && exprs
                            .iter()
                            .all(|(n, _)| n == "kinetic" || n == "potential") => {}
                _ => return Err(wrong(
                    e,
                    "runtime.energy",
                    "an `expressions` kernel with outputs `kinetic` and, optionally, `potential`",
                )),
            }
            Some(k)
        }
    };
    let residuals = match &r.residuals {
        None => None,
        Some(e) => {
            let k = kernel(e, "runtime.residuals")?;
            if !matches!(kernels[k].kind, KernelKind::Constraints) || !kernels[k].keep.is_empty() {
                return Err(wrong(
                    e,
                    "runtime.residuals",
                    "a `constraints` kernel without `keep`",
                ));
            }
            Some(k)
        }
    };
    let control = match &r.control {
        None => None,
        Some(c) => {
            let cr = c.get_ref();
            let h = heading.ok_or_else(|| {
                ld.err(
                    c.span().start,
                    "runtime.control",
                    "heading control needs `runtime.heading`",
                )
            })?;
            let (_, acc) = platform.ok_or_else(|| {
                ld.err(
                    c.span().start,
                    "runtime.control",
                    "heading control needs `runtime.platform_velocity` (the platform is the input)",
                )
            })?;
            let joint = coord(&cr.joint, "runtime.control.joint")?;
            let jv = charts[chart]
                .velocities
                .iter()
                .position(|u| *u == velocity_name(&coordinates[joint]))
                .ok_or_else(|| {
                    ld.err(
                        cr.joint.span().start,
                        "runtime.control.joint",
                        format!(
                            "`{}` must be a velocity of chart `{}`",
                            velocity_name(&coordinates[joint]),
                            charts[chart].name
                        ),
                    )
                })?;
            let speed = chart_vel(&cr.speed, "runtime.control.speed")?;
            let hk = kernel(&cr.heading, "runtime.control.heading")?;
            match &kernels[hk].kind {
                KernelKind::ControlAffine {
                    chart: c,
                    target,
                    affine_in,
                    ..
                } if *c == chart && *target == h && affine_in[..] == acc[..] => {}
                _ => {
                    return Err(wrong(
                        &cr.heading,
                        "runtime.control.heading",
                        "a `control_affine` kernel of the runtime chart, target = runtime.heading, affine_in = the platform acceleration",
                    ))
                }
            }
            let tk = kernel(&cr.turn, "runtime.control.turn")?;
            match &kernels[tk].kind {
                KernelKind::Partials { chart: c, of, wrt }
                    if *c == chart
                        && of[..] == [h]
                        && wrt[..]
                            == [
                                Wrt::Coordinate(joint),
                                Wrt::ChartVelocity(jv),
                                Wrt::ChartVelocity(speed),
                            ]
                        && kernels[tk].keep.is_empty() => {}
                _ => {
                    return Err(wrong(
                        &cr.turn,
                        "runtime.control.turn",
                        &format!(
                            "a `partials` kernel of the runtime chart with of = [\"{}\"] and wrt = [\"{}\", \"{}\", \"{}\"]",
                            velocity_name(&coordinates[h]),
                            coordinates[joint],
                            charts[chart].velocities[jv],
                            charts[chart].velocities[speed]
                        ),
                    ))
                }
            }
            let step = match &cr.step {
                None => None,
                Some(sk) => {
                    let fk = kernel(sk, "runtime.control.step")?;
                    let need = format!(
                        "a `fused` kernel of exactly `{}`, `{}` and a `coupling` kernel of the runtime chart with no prescribed velocities and affine_in = the platform acceleration",
                        kernels[hk].name, kernels[tk].name
                    );
                    let rates = match &kernels[fk].kind {
                        KernelKind::Fused { parts }
                            if parts.len() == 3 && parts.contains(&hk) && parts.contains(&tk) =>
                        {
                            parts.iter().copied().find(|&p| p != hk && p != tk)
                        }
                        _ => None,
                    };
                    let ok = rates.filter(|&p| {
                        matches!(&kernels[p].kind, KernelKind::Coupling {
                            chart: c, prescribed, bordered, affine_in, ..
                        } if *c == chart && prescribed.is_empty() && bordered.is_empty() && affine_in[..] == acc[..])
                            && kernels[p].keep.is_empty()
                            && kernels[p].set.is_empty()
                    });
                    match ok {
                        Some(p) if kernels[fk].keep.is_empty() && kernels[fk].set.is_empty() => {
                            Some((fk, p))
                        }
                        _ => return Err(wrong(sk, "runtime.control.step", &need)),
                    }
                }
            };
            Some(Control {
                heading: hk,
                turn: tk,
                joint,
                joint_velocity: jv,
                speed,
                step,
            })
        }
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
    let dissipation = parameters
        .iter()
        .enumerate()
        .filter(|(_, p)| forces.iter().any(|f| !f.derivative(sym(&p.name)).is_zero()))
        .map(|(i, _)| i)
        .collect();
    let shorthand = match &r.shorthand {
        None => None,
        Some(sh) => {
            let shr = sh.get_ref();
            let params_of =
                |list: &[Spanned<String>], key: &str, n: usize| -> Result<Vec<usize>, ModelError> {
                    if list.len() != n {
                        return Err(ld.err(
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
                                    ld.err(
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
            let joint = coord(&shr.joint, "runtime.shorthand.joint")?;
            if !charts[chart]
                .velocities
                .contains(&velocity_name(&coordinates[joint]))
            {
                return Err(ld.err(
                    shr.joint.span().start,
                    "runtime.shorthand.joint",
                    format!(
                        "`{}` must be a velocity of chart `{}`",
                        velocity_name(&coordinates[joint]),
                        charts[chart].name
                    ),
                ));
            }
            Some(Shorthand {
                head: [h[0], h[1], h[2]],
                tail: [t[0], t[1], t[2]],
                spring: [sp[0], sp[1]],
                joint,
            })
        }
    };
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
    })
}
