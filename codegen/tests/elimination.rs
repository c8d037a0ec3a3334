//! Claims:
//! 1. Above `derive::CRAMER_MAX` free chart accelerations the derivation solves `K udot = f`
//!    by LDL^T elimination, and the result is the dynamics: for a four-coordinate model
//!    (`fixtures/good/four_free.toml`, mass matrix with `M_{i,i+1} = e cos q_{i+1}`), the
//!    derived accelerations satisfy `M qdd + (dM/dq_k - 1/2 dM_jk/dq_i) qd qd + k q = 0`,
//!    written out by hand here, to 1e-12 relative. The bound: both sides are evaluated in
//!    f64 from O(1) quantities through O(100) operations, so roundoff stays near 1e-14;
//!    1e-12 leaves margin and fails on any wrong term (those are O(e) = 0.3).
//! 2. `solve_ldl` equals Cramer's rule on a symbolic SPD 3x3 system at random points.
//! 3. Kernels of one model share the chart solution (the derivation cache counts hits).
//!
//! Run with `--test-threads=1` (symbolica allows one thread without a licence key).

use shoal_codegen::{derive, linalg, model};
use symbolica::atom::Atom;

// the fixture's four free accelerations must exceed Cramer's limit
const _: () = assert!(4 > derive::CRAMER_MAX);

fn mass(q: &[f64; 4], e: f64) -> [[f64; 4]; 4] {
    let mut m = [[0.0; 4]; 4];
    for (i, row) in m.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    for i in 0..3 {
        let c = e * q[i + 1].cos();
        m[i][i + 1] = c;
        m[i + 1][i] = c;
    }
    m
}

/// dM_ij / dq_k.
fn dmass(q: &[f64; 4], e: f64, i: usize, j: usize, k: usize) -> f64 {
    let (a, b) = (i.min(j), i.max(j));
    if b == a + 1 && k == b {
        -e * q[b].sin()
    } else {
        0.0
    }
}

#[test]
fn four_free_accelerations_by_ldl_are_the_dynamics() {
    std::env::set_var("SYMBOLICA_HIDE_BANNER", "1");
    let m = model::load(std::path::Path::new("tests/fixtures/good/four_free.toml")).unwrap();
    let spec = &m.kernels[0];
    let ir = derive::derive_kernel(&m, spec).expect("four free accelerations derive");
    assert_eq!(
        ir.outputs.iter().filter(|o| o.0.ends_with("ddot")).count(),
        4,
        "four free accelerations"
    );
    let vars: Vec<Atom> = ir.args.iter().map(|a| m.var(&a.name)).collect();
    let mut rng = derive::Lcg(11);
    let (e, k) = (0.3, 1.0);
    for _ in 0..6 {
        let q: [f64; 4] = std::array::from_fn(|_| rng.sample() * 4.0 - 2.0);
        let qd: [f64; 4] = std::array::from_fn(|_| rng.sample() * 2.0 - 1.0);
        let x: Vec<f64> = ir
            .args
            .iter()
            .map(|a| match a.name.as_str() {
                "e" => e,
                "k" => k,
                n => {
                    let i: usize = n[1..2].parse().unwrap();
                    if n.ends_with("dot") {
                        qd[i - 1]
                    } else {
                        q[i - 1]
                    }
                }
            })
            .collect();
        let qdd = derive::eval_numeric(&ir.exprs, &vars, &x).expect("evaluates");
        let mm = mass(&q, e);
        for i in 0..4 {
            let mut r = k * q[i];
            for j in 0..4 {
                r += mm[i][j] * qdd[j];
                for kk in 0..4 {
                    r += (dmass(&q, e, i, j, kk) - 0.5 * dmass(&q, e, j, kk, i)) * qd[j] * qd[kk];
                }
            }
            let scale = 1.0 + qdd.iter().map(|v| v.abs()).fold(0.0, f64::max);
            assert!(
                r.abs() <= 1e-12 * scale,
                "equation {i}: residual {r:e} at q = {q:?}, qd = {qd:?}"
            );
        }
    }
}

#[test]
fn ldl_equals_cramer_on_a_symbolic_spd_system() {
    std::env::set_var("SYMBOLICA_HIDE_BANNER", "1");
    let ns = model::Namespace::named("shoal_test_ldl");
    let a: Vec<Atom> = (0..6).map(|i| ns.var(&format!("a{i}"))).collect();
    let f: Vec<Atom> = (0..3).map(|i| ns.var(&format!("f{i}"))).collect();
    // K = [[a0, a1, a2], [a1, a3, a4], [a2, a4, a5]]
    let k = vec![
        vec![a[0].clone(), a[1].clone(), a[2].clone()],
        vec![a[1].clone(), a[3].clone(), a[4].clone()],
        vec![a[2].clone(), a[4].clone(), a[5].clone()],
    ];
    let ldl = linalg::solve_ldl(&k, &f);
    let det = linalg::mat_det(&k);
    let cramer: Vec<Atom> = (0..3)
        .map(|l| {
            let mut ml = k.clone();
            for (row, fi) in ml.iter_mut().zip(&f) {
                row[l] = fi.clone();
            }
            linalg::mat_det(&ml) / &det
        })
        .collect();
    let vars: Vec<Atom> = a.iter().chain(&f).cloned().collect();
    let mut rng = derive::Lcg(3);
    for _ in 0..10 {
        // an SPD matrix: diagonally dominant with positive diagonal
        let off: [f64; 3] = std::array::from_fn(|_| rng.sample() - 0.5);
        let diag: [f64; 3] = std::array::from_fn(|_| 1.5 + rng.sample());
        let mut vals = vec![diag[0], off[0], off[1], diag[1], off[2], diag[2]];
        vals.extend((0..3).map(|_| rng.sample() * 2.0 - 1.0));
        let x = derive::eval_numeric(&ldl, &vars, &vals).unwrap();
        let y = derive::eval_numeric(&cramer, &vars, &vals).unwrap();
        for (u, v) in x.iter().zip(&y) {
            assert!((u - v).abs() <= 1e-13 * (1.0 + v.abs()), "{u} vs {v}");
        }
    }
}

#[test]
fn kernels_of_one_model_share_the_chart_solution() {
    std::env::set_var("SYMBOLICA_HIDE_BANNER", "1");
    let m = model::load(std::path::Path::new("../model/three_link.toml")).unwrap();
    for name in ["spring", "coupling_spring"] {
        let spec = m.kernels.iter().find(|k| k.name == name).unwrap();
        derive::derive_kernel(&m, spec).unwrap();
    }
    assert!(
        derive::cache_hits(&m) >= 1,
        "coupling_spring re-derived the solution that spring had"
    );
}
