//! Trigonometric normal form, done here because symbolica does no trigonometric simplification.
//!
//! * [`expand_angles`]: `sin`/`cos` of sums and of integer multiples are expanded
//!   (`sin(a + b) = sin a cos b + cos a sin b`, `sin(2a) = 2 sin a cos a`, `cos(-a) = cos a`),
//!   so every trigonometric atom is `sin(x)` or `cos(x)` of a single term.
//! * [`normalize`]: a rational expression in such atoms is brought to one fraction `N / D`;
//!   `N` and `D` are expanded and reduced modulo `sin(x)^2 + cos(x)^2 = 1` (every `sin(x)^n`,
//!   `n >= 2`, becomes `sin(x)^(n mod 2) (1 - cos(x)^2)^(n div 2)`), which is the unique normal
//!   form of a polynomial modulo that identity (degree at most 1 in each `sin(x)`); then common
//!   polynomial factors of `N` and `D` are cancelled. An expression that does not depend on an
//!   angle in truth therefore loses that angle syntactically (e.g. the heading `theta` in the
//!   body-frame dynamics), and removable factors (a `det` that also divides the numerator) go.
//!
//! Both steps are exact identities; `tests/` check the result numerically against the input.

use symbolica::atom::{Atom, AtomCore, AtomView};

/// The small integer `n` if `v` is one (|n| <= 16).
fn small_int(v: AtomView<'_>) -> Option<i64> {
    if !matches!(v, AtomView::Num(_)) {
        return None;
    }
    (-16i64..=16).find(|&k| v == k)
}

/// `(sin x, cos x)` with `x` expanded over sums and integer multiples.
fn sin_cos(x: &Atom) -> (Atom, Atom) {
    let v = x.as_view();
    match v {
        AtomView::Add(_) => {
            let mut terms = v.terms();
            let first = terms
                .next()
                .map(|t| t.to_owned())
                .unwrap_or_else(|| Atom::num(0));
            let rest = x - &first;
            let (sa, ca) = sin_cos(&first);
            let (sb, cb) = sin_cos(&rest);
            (&sa * &cb + &ca * &sb, &ca * &cb - &sa * &sb)
        }
        AtomView::Num(_) if v == 0i64 => (Atom::num(0), Atom::num(1)),
        AtomView::Mul(_) => {
            // An integer coefficient n: use sin(n y), cos(n y) by recursion on n.
            let coeff = v
                .children()
                .find_map(|f| small_int(f).map(|n| (n, f.to_owned())));
            match coeff {
                Some((n, c)) if n != 1 => {
                    let y = x / &c;
                    let (s1, c1) = sin_cos(&y);
                    let (sn, cn) = multiple(&s1, &c1, n.unsigned_abs());
                    if n < 0 {
                        (-sn, cn)
                    } else {
                        (sn, cn)
                    }
                }
                _ => (x.sin(), x.cos()),
            }
        }
        _ => (x.sin(), x.cos()),
    }
}

/// `(sin n y, cos n y)` from `(sin y, cos y)`.
fn multiple(s1: &Atom, c1: &Atom, n: u64) -> (Atom, Atom) {
    let (mut s, mut c) = (Atom::num(0), Atom::num(1));
    for _ in 0..n {
        let s2 = &s * c1 + &c * s1;
        let c2 = &c * c1 - &s * s1;
        s = s2;
        c = c2;
    }
    (s, c)
}

/// `sin(x)` with angle sums and multiples expanded.
pub fn sin(x: &Atom) -> Atom {
    sin_cos(x).0
}

/// `cos(x)` with angle sums and multiples expanded.
pub fn cos(x: &Atom) -> Atom {
    sin_cos(x).1
}

/// Expand `sin`/`cos` of sums everywhere in `e` (for expressions built elsewhere).
pub fn expand_angles(e: &Atom) -> Atom {
    rebuild(e, &|v| match v {
        AtomView::Fun(f) if f.get_nargs() == 1 => {
            let arg = expand_angles(&f.get(0).to_owned());
            if v == arg.sin() {
                Some(sin(&arg))
            } else if v == arg.cos() {
                Some(cos(&arg))
            } else {
                None
            }
        }
        _ => None,
    })
}

/// Rebuild `e` bottom-up, letting `f` replace a node (it sees the original node).
fn rebuild(e: &Atom, f: &dyn Fn(AtomView<'_>) -> Option<Atom>) -> Atom {
    fn go(v: AtomView<'_>, f: &dyn Fn(AtomView<'_>) -> Option<Atom>) -> Atom {
        if let Some(a) = f(v) {
            return a;
        }
        match v {
            AtomView::Add(_) => {
                let mut out = Atom::num(0);
                for t in v.children() {
                    out += go(t, f);
                }
                out
            }
            AtomView::Mul(_) => {
                let mut out = Atom::num(1);
                for t in v.children() {
                    out *= go(t, f);
                }
                out
            }
            AtomView::Pow(p) => {
                let (b, x) = p.get_base_exp();
                go(b, f).pow(go(x, f))
            }
            _ => v.to_owned(),
        }
    }
    go(e.as_view(), f)
}

/// Reduce an expanded polynomial modulo `sin(x)^2 + cos(x)^2 = 1`.
fn reduce_pythagoras(e: &Atom) -> Atom {
    let mut cur = e.expand();
    // Each pass lowers the degree in some sin(x); a few passes suffice, bounded for safety.
    for _ in 0..32 {
        let mut changed = false;
        let next = rebuild(&cur, &|v| {
            let AtomView::Pow(p) = v else { return None };
            let (b, x) = p.get_base_exp();
            let AtomView::Fun(fv) = b else { return None };
            if fv.get_nargs() != 1 {
                return None;
            }
            let arg = fv.get(0).to_owned();
            if b != arg.sin() {
                return None;
            }
            let n = small_int(x).filter(|n| *n >= 2)?;
            let one_minus_c2 = Atom::num(1) - arg.cos().pow(Atom::num(2));
            let mut out = one_minus_c2.pow(Atom::num(n / 2));
            if n % 2 == 1 {
                out *= arg.sin();
            }
            Some(out)
        });
        if next != cur {
            changed = true;
        }
        cur = next.expand();
        if !changed {
            break;
        }
    }
    cur
}

/// Numerator and denominator of a single fraction (as `together` leaves it).
fn split_fraction(e: &Atom) -> (Atom, Atom) {
    let (mut num, mut den) = (Atom::num(1), Atom::num(1));
    let mut take = |f: AtomView<'_>| {
        if let AtomView::Pow(p) = f {
            let (b, x) = p.get_base_exp();
            if let AtomView::Num(_) = x {
                let xa = x.to_owned();
                let neg = -&xa;
                if small_int(neg.as_view()).is_some_and(|k| k > 0) {
                    den = &den * b.to_owned().pow(neg);
                    return;
                }
            }
        }
        num = &num * f.to_owned();
    };
    match e.as_view() {
        AtomView::Mul(_) => {
            for f in e.as_view().children() {
                take(f);
            }
        }
        v => take(v),
    }
    (num, den)
}

/// The trigonometric normal form of `e`, see the module docs.
pub fn normalize(e: &Atom) -> Atom {
    let t = expand_angles(e).together();
    let (num, den) = split_fraction(&t);
    let num = reduce_pythagoras(&num);
    let den = reduce_pythagoras(&den);
    (num / den).cancel()
}

/// [`normalize`], then numerator and denominator grouped by monomials in the state (every
/// symbol for which `is_param` is false, and every function of one), with each monomial's
/// parameter-only coefficient factored: `sum_k factor(c_k(params)) m_k(state)`. Same value,
/// usually far fewer operations than the fully expanded form once parameters are symbols.
pub fn normalize_grouped(e: &Atom, is_param: &dyn Fn(&str) -> bool) -> Atom {
    group_normal_form(&normalize(e), is_param)
}

/// The grouping step of [`normalize_grouped`] applied to an expression already in
/// [`normalize`]'s form: `normalize_grouped(e) == group_normal_form(&normalize(e))`, without
/// computing the normal form a second time.
pub fn group_normal_form(n: &Atom, is_param: &dyn Fn(&str) -> bool) -> Atom {
    let (num, den) = split_fraction(n);
    group_by_state(&num.expand(), is_param) / group_by_state(&den.expand(), is_param)
}

fn depends_on_state(v: AtomView<'_>, is_param: &dyn Fn(&str) -> bool) -> bool {
    match v {
        AtomView::Num(_) => false,
        AtomView::Var(x) => !is_param(x.get_symbol().get_stripped_name()),
        AtomView::Fun(_) => true,
        _ => v.children().any(|c| depends_on_state(c, is_param)),
    }
}

fn group_by_state(e: &Atom, is_param: &dyn Fn(&str) -> bool) -> Atom {
    // Monomial (as printed, for a deterministic order) -> (monomial, summed coefficient).
    let mut groups: std::collections::BTreeMap<String, (Atom, Atom)> = Default::default();
    let mut add = |term: AtomView<'_>| {
        let (mut mono, mut coef) = (Atom::num(1), Atom::num(1));
        let mut split = |f: AtomView<'_>| {
            if depends_on_state(f, is_param) {
                mono = &mono * f.to_owned();
            } else {
                coef = &coef * f.to_owned();
            }
        };
        match term {
            AtomView::Mul(_) => term.children().for_each(&mut split),
            _ => split(term),
        }
        let key = format!("{mono}");
        let slot = groups
            .entry(key)
            .or_insert_with(|| (mono.clone(), Atom::num(0)));
        slot.1 = &slot.1 + coef;
    };
    match e.as_view() {
        AtomView::Add(_) => e.as_view().children().for_each(&mut add),
        v => add(v),
    }
    let mut out = Atom::num(0);
    for (_, (mono, coef)) in groups {
        out += coef.factor() * mono;
    }
    out
}

/// The symbols that occur inside a function call (the angles under `sin` and `cos`), by name.
pub fn angle_symbols(v: AtomView<'_>, inside: bool, out: &mut std::collections::BTreeSet<String>) {
    match v {
        AtomView::Num(_) => {}
        AtomView::Var(x) => {
            if inside {
                out.insert(x.get_symbol().get_stripped_name().to_string());
            }
        }
        AtomView::Fun(_) => v.children().for_each(|c| angle_symbols(c, true, out)),
        _ => v.children().for_each(|c| angle_symbols(c, inside, out)),
    }
}
