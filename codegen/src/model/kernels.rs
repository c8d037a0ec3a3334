//! `[[kernels]]`: one loader per kernel kind. Each kind accepts its own keys; a key of another
//! kind is an error naming the file, line and the kind's keys.

use super::*;

/// The keys each kind accepts besides `name`, `kind`, `doc`, `set` and `keep`.
const KIND_KEYS: &[(&str, &[&str])] = &[
    ("momentum", &["chart", "field"]),
    ("momentum_equation", &["chart", "field", "momentum"]),
    ("accelerations", &["chart", "route", "prescribed"]),
    (
        "coupling",
        &["chart", "route", "prescribed", "momentum_of", "affine_in"],
    ),
    (
        "control_affine",
        &["chart", "route", "target", "affine_in", "outputs"],
    ),
    ("expressions", &["expressions"]),
    ("constraints", &[]),
    ("determinant", &["chart"]),
    ("partials", &["chart", "of", "wrt"]),
    ("fused", &["of"]),
];

/// `[[kernels]]`, in file order.
pub(super) fn load_kernels(
    ld: &Loader,
    scope: &mut Scope,
    raw: Option<Vec<Spanned<RawKernel>>>,
    charts: &[Chart],
    has_appellian: bool,
) -> Result<Vec<KernelSpec>, ModelError> {
    let kernels_raw = raw.ok_or_else(|| {
        ld.err(
            0,
            "kernels",
            "missing section `kernels`; every model needs it",
        )
    })?;
    let mut kernels = Vec::new();
    let mut kernel_names = HashSet::new();
    for (ki, k) in kernels_raw.iter().enumerate() {
        let cx = KernelCx {
            ld,
            kr: k.get_ref(),
            key: format!("kernels[{ki}]"),
            at: k.span().start,
            charts,
            has_appellian,
        };
        cx.check_name(&mut kernel_names)?;
        cx.check_keys()?;
        let kind = cx.kind(scope, &kernels)?;
        let set = cx.set(scope)?;
        let kr = cx.kr;
        kernels.push(KernelSpec {
            name: kr.name.get_ref().clone(),
            doc: kr.doc.clone().unwrap_or_default(),
            kind,
            set,
            outputs: kr.outputs.iter().map(|o| o.get_ref().clone()).collect(),
            keep: kr.keep.iter().map(|o| o.get_ref().clone()).collect(),
            line: ld.loc(cx.at).0,
        });
    }
    if kernels.is_empty() {
        return Err(ld.err(0, "kernels", "no kernels requested"));
    }
    Ok(kernels)
}

/// One `[[kernels]]` entry being loaded.
struct KernelCx<'a, 'l> {
    ld: &'a Loader<'l>,
    kr: &'a RawKernel,
    key: String,
    at: usize,
    charts: &'a [Chart],
    has_appellian: bool,
}

impl KernelCx<'_, '_> {
    fn err(&self, at: usize, key: &str, msg: impl Into<String>) -> ModelError {
        self.ld.err(at, key, msg)
    }

    fn sub(&self, what: &str) -> String {
        format!("{}.{what}", self.key)
    }

    fn check_name(&self, seen: &mut HashSet<String>) -> Result<(), ModelError> {
        let name = &self.kr.name;
        if !is_ident(name.get_ref()) {
            return Err(self.err(
                name.span().start,
                &self.key,
                "kernel name must be a Rust identifier",
            ));
        }
        if let Some(why) = reserved_reason(name.get_ref()) {
            return Err(self.err(name.span().start, &self.sub("name"), why));
        }
        if name.get_ref() == "draw" || name.get_ref() == "regularity" {
            return Err(self.err(
                name.span().start,
                &self.sub("name"),
                format!(
                    "kernel name `{}` is reserved: shoal generates it from [drawing] or [runtime]",
                    name.get_ref()
                ),
            ));
        }
        if !seen.insert(name.get_ref().clone()) {
            return Err(self.err(
                name.span().start,
                &self.key,
                format!("duplicate kernel name `{}`", name.get_ref()),
            ));
        }
        Ok(())
    }

    /// Keys that do not belong to this kind are errors, not silently ignored.
    fn check_keys(&self) -> Result<(), ModelError> {
        let kr = self.kr;
        let first = |v: &[Spanned<String>]| v.first().map(|s| s.span().start);
        let present: Vec<(&str, usize)> = [
            ("chart", kr.chart.as_ref().map(|v| v.span().start)),
            ("route", kr.route.as_ref().map(|v| v.span().start)),
            ("field", kr.field.as_ref().map(|v| v.span().start)),
            ("momentum", kr.momentum.as_ref().map(|v| v.span().start)),
            ("prescribed", first(&kr.prescribed)),
            ("target", kr.target.as_ref().map(|v| v.span().start)),
            ("affine_in", first(&kr.affine_in)),
            ("momentum_of", first(&kr.momentum_of)),
            ("outputs", first(&kr.outputs)),
            (
                "expressions",
                kr.expressions.keys().next().map(|v| v.span().start),
            ),
            ("of", first(&kr.of)),
            ("wrt", first(&kr.wrt)),
        ]
        .into_iter()
        .filter_map(|(k, at)| at.map(|a| (k, a)))
        .collect();
        // An unknown kind is reported by `kind`; here it accepts every key.
        let Some((_, allowed)) = KIND_KEYS.iter().find(|(k, _)| *k == kr.kind.get_ref()) else {
            return Ok(());
        };
        if let Some((k, at)) = present.iter().find(|(k, _)| !allowed.contains(k)) {
            return Err(self.err(
                *at,
                &self.sub(k),
                format!(
                    "`{k}` does not belong to the kernel kind `{}` (its keys: name, kind, doc, set, keep{}{})",
                    kr.kind.get_ref(),
                    if allowed.is_empty() { "" } else { ", " },
                    allowed.join(", ")
                ),
            ));
        }
        Ok(())
    }

    fn kind(&self, scope: &mut Scope, earlier: &[KernelSpec]) -> Result<KernelKind, ModelError> {
        match self.kr.kind.get_ref().as_str() {
            "fused" => self.fused(earlier),
            "momentum" | "momentum_equation" => self.momentum(scope),
            "accelerations" | "coupling" => self.accelerations_or_coupling(scope),
            "control_affine" => self.control_affine(scope),
            "expressions" => self.expressions(scope),
            "constraints" => Ok(KernelKind::Constraints),
            "determinant" => Ok(KernelKind::Determinant {
                chart: self.chart()?,
            }),
            "partials" => self.partials(scope),
            other => Err(self.err(
                self.kr.kind.span().start,
                &self.sub("kind"),
                format!(
                    "unknown kernel kind `{other}` ({})",
                    KIND_KEYS
                        .iter()
                        .map(|(k, _)| *k)
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )),
        }
    }

    fn chart(&self) -> Result<usize, ModelError> {
        let c = self
            .kr
            .chart
            .as_ref()
            .ok_or_else(|| self.err(self.at, &self.key, "this kind needs `chart`"))?;
        self.charts
            .iter()
            .position(|ch| &ch.name == c.get_ref())
            .ok_or_else(|| {
                self.err(
                    c.span().start,
                    &self.sub("chart"),
                    format!("no chart named `{}`", c.get_ref()),
                )
            })
    }

    fn route(&self) -> Result<Route, ModelError> {
        match self.kr.route.as_ref().map(|r| r.get_ref().as_str()) {
            None | Some("lagrange") => Ok(Route::Lagrange),
            Some("appell") => {
                if !self.has_appellian {
                    return Err(self.err(
                        self.at,
                        &self.key,
                        "route `appell` needs an [appellian] section",
                    ));
                }
                Ok(Route::Appell)
            }
            Some(other) => Err(self.err(
                self.kr.route.as_ref().map(|r| r.span().start).unwrap_or(0),
                &self.sub("route"),
                format!("unknown route `{other}` (use \"lagrange\" or \"appell\")"),
            )),
        }
    }

    fn chart_vel(&self, c: usize, v: &Spanned<String>, what: &str) -> Result<usize, ModelError> {
        self.charts[c]
            .velocities
            .iter()
            .position(|u| u == v.get_ref())
            .ok_or_else(|| {
                self.err(
                    v.span().start,
                    &self.sub(what),
                    format!(
                        "`{}` is not a velocity of chart `{}`",
                        v.get_ref(),
                        self.charts[c].name
                    ),
                )
            })
    }

    fn input_list(
        &self,
        scope: &Scope,
        list: &[Spanned<String>],
        what: &str,
    ) -> Result<Vec<usize>, ModelError> {
        list.iter()
            .map(|s| {
                scope
                    .inputs
                    .iter()
                    .position(|i| &i.name == s.get_ref())
                    .ok_or_else(|| {
                        self.err(
                            s.span().start,
                            &self.sub(what),
                            format!("`{}` is not a declared input", s.get_ref()),
                        )
                    })
            })
            .collect()
    }

    fn momentum(&self, scope: &Scope) -> Result<KernelKind, ModelError> {
        let c = self.chart()?;
        let f = self
            .kr
            .field
            .as_ref()
            .ok_or_else(|| self.err(self.at, &self.key, "this kind needs `field`"))?;
        let field = self.chart_vel(c, f, "field")?;
        if self.kr.kind.get_ref() == "momentum" {
            return Ok(KernelKind::Momentum { chart: c, field });
        }
        let momentum = self
            .kr
            .momentum
            .as_ref()
            .map(|m| m.get_ref().clone())
            .unwrap_or_else(|| "p".into());
        if scope.kinds.contains_key(&momentum) || self.charts[c].velocities.contains(&momentum) {
            return Err(self.err(
                self.at,
                &self.sub("momentum"),
                format!("duplicate name `{momentum}`"),
            ));
        }
        Ok(KernelKind::MomentumEquation {
            chart: c,
            field,
            momentum,
        })
    }

    fn accelerations_or_coupling(&self, scope: &Scope) -> Result<KernelKind, ModelError> {
        let c = self.chart()?;
        let route = self.route()?;
        let mut prescribed = Vec::new();
        let mut bordered = Vec::new();
        let chart = &self.charts[c];
        for p in &self.kr.prescribed {
            if chart.velocities.contains(p.get_ref()) {
                let k = self.chart_vel(c, p, "prescribed")?;
                if !is_coordinate_form(&chart.forms[k], &chart.velocities[k], scope.coordinates) {
                    return Err(self.err(
                        p.span().start,
                        &self.sub("prescribed"),
                        format!("`{}` can be prescribed only if it is a coordinate velocity whose form is that coordinate's d()", p.get_ref()),
                    ));
                }
                prescribed.push(k);
            } else if let Some(i) = scope
                .coordinates
                .iter()
                .position(|q| velocity_name(q) == *p.get_ref())
            {
                // Not a chart velocity: the coordinate follows its input acceleration, held
                // there by an actuator force (the system is solved with a border row).
                bordered.push(i);
            } else {
                return Err(self.err(
                    p.span().start,
                    &self.sub("prescribed"),
                    format!(
                        "`{}` is neither a velocity of chart `{}` nor a coordinate velocity ({})",
                        p.get_ref(),
                        chart.name,
                        scope
                            .coordinates
                            .iter()
                            .map(|q| velocity_name(q))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                ));
            }
        }
        if self.kr.kind.get_ref() == "accelerations" {
            return Ok(KernelKind::Accelerations {
                chart: c,
                route,
                prescribed,
                bordered,
            });
        }
        let momentum_of = self.input_list(scope, &self.kr.momentum_of, "momentum_of")?;
        let affine_in = self.input_list(scope, &self.kr.affine_in, "affine_in")?;
        // without `momentum_of`: only the accelerations, affine in `affine_in` (what a
        // driven platform's heading law needs)
        if affine_in.is_empty() || (!momentum_of.is_empty() && affine_in.len() != momentum_of.len())
        {
            return Err(self.err(
                self.at,
                &self.key,
                "`coupling` needs a non-empty `affine_in`, and `momentum_of` (if given) of the same length",
            ));
        }
        Ok(KernelKind::Coupling {
            chart: c,
            route,
            prescribed,
            bordered,
            momentum_of,
            affine_in,
        })
    }

    fn control_affine(&self, scope: &Scope) -> Result<KernelKind, ModelError> {
        let c = self.chart()?;
        let route = self.route()?;
        let t = self
            .kr
            .target
            .as_ref()
            .ok_or_else(|| self.err(self.at, &self.key, "this kind needs `target`"))?;
        let target = scope
            .coordinates
            .iter()
            .position(|q| q == t.get_ref())
            .ok_or_else(|| {
                self.err(
                    t.span().start,
                    &self.sub("target"),
                    format!("`{}` is not a coordinate", t.get_ref()),
                )
            })?;
        let affine_in = self.input_list(scope, &self.kr.affine_in, "affine_in")?;
        if self.kr.outputs.len() != affine_in.len() + 1 {
            return Err(self.err(
                self.at,
                &self.sub("outputs"),
                format!(
                    "`outputs` must name the drift and one coefficient per `affine_in` entry ({} names)",
                    affine_in.len() + 1
                ),
            ));
        }
        Ok(KernelKind::ControlAffine {
            chart: c,
            route,
            target,
            affine_in,
        })
    }

    fn expressions(&self, scope: &mut Scope) -> Result<KernelKind, ModelError> {
        let mut exprs = Vec::new();
        for (n, e) in &self.kr.expressions {
            let ekey = format!("{}.expressions.{}", self.key, n.get_ref());
            if !is_ident(n.get_ref()) {
                return Err(self.err(n.span().start, &ekey, "output name must be an identifier"));
            }
            if let Some(why) = reserved_reason(n.get_ref()) {
                return Err(self.err(n.span().start, &ekey, why));
            }
            exprs.push((n.get_ref().clone(), self.ld.expr_in(scope, e, &ekey)?));
        }
        if exprs.is_empty() {
            return Err(self.err(
                self.at,
                &self.key,
                "`expressions` kernel has no expressions",
            ));
        }
        Ok(KernelKind::Expressions { exprs })
    }

    fn partials(&self, scope: &Scope) -> Result<KernelKind, ModelError> {
        let c = self.chart()?;
        let coordinates = scope.coordinates;
        let mut of = Vec::new();
        for o in &self.kr.of {
            let i = coordinates
                .iter()
                .position(|q| velocity_name(q) == *o.get_ref())
                .ok_or_else(|| {
                    self.err(
                        o.span().start,
                        &self.sub("of"),
                        format!(
                            "`{}` is not a coordinate velocity (one of {})",
                            o.get_ref(),
                            coordinates
                                .iter()
                                .map(|q| velocity_name(q))
                                .collect::<Vec<_>>()
                                .join(", ")
                        ),
                    )
                })?;
            of.push(i);
        }
        if of.is_empty() {
            return Err(self.err(
                self.at,
                &self.key,
                "`partials` needs `of`: the coordinate velocities to differentiate",
            ));
        }
        let mut wrt = Vec::new();
        for w in &self.kr.wrt {
            if let Some(i) = coordinates.iter().position(|q| q == w.get_ref()) {
                wrt.push(Wrt::Coordinate(i));
            } else if let Some(k) = self.charts[c]
                .velocities
                .iter()
                .position(|u| u == w.get_ref())
            {
                wrt.push(Wrt::ChartVelocity(k));
            } else {
                return Err(self.err(
                    w.span().start,
                    &self.sub("wrt"),
                    format!(
                        "`{}` is neither a coordinate nor a velocity of chart `{}`",
                        w.get_ref(),
                        self.charts[c].name
                    ),
                ));
            }
        }
        Ok(KernelKind::Partials { chart: c, of, wrt })
    }

    /// `kind = "fused"`, `of = [kernel names]`: kernels defined above it, none of them fused.
    fn fused(&self, earlier: &[KernelSpec]) -> Result<KernelKind, ModelError> {
        let mut parts = Vec::new();
        for o in &self.kr.of {
            let i = earlier
                .iter()
                .position(|k| &k.name == o.get_ref())
                .ok_or_else(|| {
                    self.err(
                        o.span().start,
                        &self.sub("of"),
                        format!(
                            "no kernel `{}` above this one (a fused kernel names kernels defined before it: {})",
                            o.get_ref(),
                            earlier.iter().map(|k| k.name.as_str()).collect::<Vec<_>>().join(", ")
                        ),
                    )
                })?;
            if matches!(earlier[i].kind, KernelKind::Fused { .. }) {
                return Err(self.err(
                    o.span().start,
                    &self.sub("of"),
                    format!("`{}` is itself fused; name its parts instead", o.get_ref()),
                ));
            }
            if parts.contains(&i) {
                return Err(self.err(
                    o.span().start,
                    &self.sub("of"),
                    format!("`{}` is named twice", o.get_ref()),
                ));
            }
            parts.push(i);
        }
        if parts.len() < 2 {
            return Err(self.err(
                self.at,
                &self.key,
                "`fused` needs `of`: at least two kernels to fuse",
            ));
        }
        Ok(KernelKind::Fused { parts })
    }

    /// `set = { input = "expression" }`: inputs replaced by expressions in this kernel.
    fn set(&self, scope: &mut Scope) -> Result<Vec<(usize, Atom)>, ModelError> {
        let mut set = Vec::new();
        for (inp, e) in &self.kr.set {
            let skey = format!("{}.set.{}", self.key, inp.get_ref());
            let i = scope
                .inputs
                .iter()
                .position(|x| &x.name == inp.get_ref())
                .ok_or_else(|| {
                    self.err(
                        inp.span().start,
                        &skey,
                        format!("`{}` is not a declared input", inp.get_ref()),
                    )
                })?;
            set.push((i, self.ld.expr_in(scope, e, &skey)?));
        }
        Ok(set)
    }
}
