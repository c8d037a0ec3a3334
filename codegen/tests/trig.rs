//! The trigonometric normal form (`shoal_codegen::trig`) and the form choice.
//!
//! Claims:
//! - `normalize` is an identity: at random points it equals its input to 1e-12 relative;
//! - it removes what is identically absent: `sin(a+b)^2 + cos(a+b)^2` becomes 1, and a heading
//!   that cancels (`sin(t - a) cos t - cos(t - a) sin t`) leaves no `t`;
//! - multiple angles expand: `sin(2 t) - 2 sin t cos t` becomes 0;
//! - `keep` selects outputs, and a name that is not an output is an error naming the kernel's
//!   line and the outputs there are.
//!
//! Run with `--test-threads=1` (symbolica allows one thread without a licence key).

use shoal_codegen::trig::{normalize, normalize_grouped};
use shoal_codegen::{generate_str, CodegenError};
use symbolica::atom::{Atom, AtomCore};
use symbolica::parse;

fn eval(e: &Atom, vals: &[(&str, f64)]) -> f64 {
    let vars: Vec<Atom> = vals.iter().map(|(n, _)| parse!(*n)).collect();
    let x: Vec<f64> = vals.iter().map(|(_, v)| *v).collect();
    shoal_codegen::derive::eval_numeric(std::slice::from_ref(e), &vars, &x).expect("evaluates")[0]
}

fn symbols(e: &Atom) -> Vec<String> {
    let mut v: Vec<String> = e
        .get_all_symbols(false)
        .into_iter()
        .map(|s| s.get_stripped_name().to_string())
        .collect();
    v.sort();
    v
}

#[test]
fn identities_collapse() {
    std::env::set_var("SYMBOLICA_HIDE_BANNER", "1");
    let one = normalize(&parse!("sin(a+b)^2 + cos(a+b)^2"));
    assert_eq!(one, Atom::num(1), "{one}");
    let zero = normalize(&parse!("sin(2*t) - 2*sin(t)*cos(t)"));
    assert_eq!(zero, Atom::num(0), "{zero}");
    let no_t = normalize(&parse!(
        "(sin(t - a)*cos(t) - cos(t - a)*sin(t))/(m*sin(a))"
    ));
    assert!(!symbols(&no_t).contains(&"t".to_string()), "{no_t}");
    assert_eq!(eval(&no_t, &[("a", 0.7), ("m", 2.0)]), -0.5);
}

#[test]
fn normal_form_is_an_identity() {
    std::env::set_var("SYMBOLICA_HIDE_BANNER", "1");
    let cases = [
        "(m*l*cos(t + a) + J*sin(a)^3)/(l + k*cos(a)^2*sin(t - 2*a))",
        "sin(t)^4*x + cos(t)^2*sin(t)^2/(1 + sin(a + t)^2) - y*cos(2*a)",
        "(x*sin(t) + y*cos(t))^3/(m + J*sin(a)^2)",
    ];
    let pts = [
        [0.3, -1.1, 0.7, 1.3, 2.0, 0.5, 1.7, 0.9],
        [2.9, 0.4, -0.2, 0.6, 1.0, 3.0, 0.2, 1.1],
        [-1.7, 2.2, 1.9, -0.8, 0.7, 1.5, 2.5, 0.3],
    ];
    let names = ["t", "a", "x", "y", "m", "l", "J", "k"];
    for c in cases {
        let e = parse!(c);
        let n = normalize(&e);
        let g = normalize_grouped(&e, &|s| ["m", "l", "J", "k"].contains(&s));
        for p in &pts {
            let vals: Vec<(&str, f64)> = names.iter().copied().zip(p.iter().copied()).collect();
            let (a, b, d) = (eval(&e, &vals), eval(&n, &vals), eval(&g, &vals));
            let tol = 1e-12 * a.abs().max(1.0);
            assert!((a - b).abs() <= tol, "{c}: {a} vs normal form {b}");
            assert!((a - d).abs() <= tol, "{c}: {a} vs grouped {d}");
        }
    }
}

const SLEIGH: &str = include_str!("fixtures/good_sleigh.toml");

#[test]
fn keep_selects_outputs_and_rejects_unknown_names() {
    std::env::set_var("SYMBOLICA_HIDE_BANNER", "1");
    let good = format!("{SLEIGH}\n[[kernels]]\nname = \"only_v\"\nkind = \"accelerations\"\nchart = \"body\"\nroute = \"lagrange\"\nkeep = [\"vdot\"]\n");
    let g = generate_str("sleigh.toml", &good).expect("keep = [vdot] is valid");
    assert!(g.source.contains("pub struct OnlyVOut"));
    let out_struct = g.source.split("pub struct OnlyVOut").nth(1).unwrap();
    let out_struct = &out_struct[..out_struct.find('}').unwrap()];
    assert!(out_struct.contains("pub vdot: f64"), "{out_struct}");
    assert!(!out_struct.contains("omegadot"), "{out_struct}");

    let bad = format!("{SLEIGH}\n[[kernels]]\nname = \"only_w\"\nkind = \"accelerations\"\nchart = \"body\"\nroute = \"lagrange\"\nkeep = [\"wdot\"]\n");
    let line = bad.lines().position(|l| l == "name = \"only_w\"").unwrap(); // [[kernels]] is one above
    let err = generate_str("sleigh.toml", &bad).expect_err("unknown output");
    let msg = err.to_string();
    assert!(matches!(err, CodegenError::Derive { .. }), "{msg}");
    assert!(msg.starts_with(&format!("sleigh.toml:{line}:")), "{msg}");
    assert!(
        msg.contains("`keep` names `wdot`") && msg.contains("vdot"),
        "{msg}"
    );
}
