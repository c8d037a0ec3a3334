//! The chain generator writes an ordinary model file, and for three links with midpoint wheels
//! and centres of mass it is the hand-written `model/three_link.toml`: the derived `spring` and
//! `coupling_gait` kernels agree at random states to roundoff (1e-9 relative; the two files
//! differ only in how the same geometry is written), and so do the modes with joint 2 and with
//! both joints prescribed (`--prescribed 2`, `--prescribed 1,2`).
//!
//! Run with `--test-threads=1` (symbolica allows one thread without a licence key).

use shoal_codegen::{chain, derive, model};
use std::collections::HashMap;

fn eval(m: &model::Model, kernel: &str, vals: &HashMap<String, f64>) -> HashMap<String, f64> {
    let spec = m.kernels.iter().find(|k| k.name == kernel).expect("kernel");
    let ir = derive::derive_kernel(m, spec).expect("derives");
    let vars: Vec<_> = ir.args.iter().map(|a| m.var(&a.name)).collect();
    let x: Vec<f64> = ir
        .args
        .iter()
        .map(|a| {
            *vals
                .get(&a.name)
                .unwrap_or_else(|| panic!("no value for {}", a.name))
        })
        .collect();
    let out = derive::eval_numeric(&ir.exprs, &vars, &x).expect("evaluates");
    ir.outputs.iter().map(|o| o.0.clone()).zip(out).collect()
}

#[test]
fn three_link_chain_is_the_three_link_model() {
    std::env::set_var("SYMBOLICA_HIDE_BANNER", "1");
    assert!(chain::model_text(1, "c").is_err());
    assert!(chain::model_text_with_modes(3, "c", &[vec![3]]).is_err());
    let text = chain::model_text_with_modes(3, "chain3", &[vec![2], vec![1, 2]]).unwrap();
    let c = model::load_str("chain3.toml", &text).expect("the generated file loads");
    let t = model::load(std::path::Path::new("../model/three_link.toml")).unwrap();
    let mut rng = derive::Lcg(7);
    for _ in 0..5 {
        let mut v = HashMap::new();
        for i in 0..3 {
            let l = 0.5 + rng.sample();
            v.insert(format!("m{i}"), 0.5 + rng.sample());
            v.insert(format!("l{i}"), l);
            v.insert(format!("J{i}"), 0.05 + rng.sample() * 0.1);
            v.insert(format!("g{i}"), l / 2.0);
            v.insert(format!("w{i}"), l / 2.0);
        }
        for j in 1..3 {
            v.insert(format!("k{j}"), rng.sample());
            v.insert(format!("c{j}"), rng.sample());
        }
        for n in [
            "x", "y", "theta", "a1", "a2", "v", "a1dot", "a1ddot", "a2ddot", "Xdot", "Ydot",
            "Xddot", "Yddot",
        ] {
            v.insert(n.to_string(), rng.sample() * 2.0 - 1.0);
        }
        // joint 2 alone and both joints prescribed: modes with a border row (a2dot is not a
        // chart velocity); the chain names them gait_2 and gait_1_2
        for (kc, kt) in [
            ("spring", "spring"),
            ("coupling_gait", "coupling_gait"),
            ("gait_2", "gait2"),
            ("coupling_gait_1_2", "coupling_wave"),
        ] {
            let a = eval(&c, kc, &v);
            let b = eval(&t, kt, &v);
            let k = kt;
            assert_eq!(a.len(), b.len());
            for (name, x) in &b {
                let y = a[name];
                assert!(
                    (x - y).abs() <= 1e-9 * (1.0 + x.abs()),
                    "{k}.{name}: three_link {x} vs chain {y}"
                );
            }
        }
    }
}
