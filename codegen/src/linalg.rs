//! Small symbolic linear algebra and numeric checks shared by the loader and the derivation:
//! determinants by cofactors, numeric evaluation at a point, a deterministic sample generator.
//! It depends on neither `model` nor `derive`, so that those two do not depend on each other.

use symbolica::atom::{Atom, AtomCore};
use symbolica::evaluate::OptimizationSettings;

/// Determinant by cofactor expansion along the first row (zero entries skipped).
pub fn mat_det(m: &[Vec<Atom>]) -> Atom {
    let n = m.len();
    if n == 1 {
        return m[0][0].clone();
    }
    if n == 2 {
        return &m[0][0] * &m[1][1] - &m[0][1] * &m[1][0];
    }
    let mut out = Atom::num(0);
    for (j, a) in m[0].iter().enumerate() {
        if a.is_zero() {
            continue;
        }
        let minor: Vec<Vec<Atom>> = m[1..]
            .iter()
            .map(|row| {
                row.iter()
                    .enumerate()
                    .filter(|(c, _)| *c != j)
                    .map(|(_, x)| x.clone())
                    .collect()
            })
            .collect();
        let term = a * mat_det(&minor);
        out = if j % 2 == 0 { out + term } else { out - term };
    }
    out
}

/// Solve `K x = f` by Cramer's rule: `x_l = det K_l / det K`, `K_l` with column `l` replaced
/// by `f` (a closed form per unknown, for small systems).
pub fn solve_cramer(k: &[Vec<Atom>], f: &[Atom]) -> Vec<Atom> {
    let inv_det = Atom::num(1) / mat_det(k);
    (0..f.len())
        .map(|l| {
            let mut ml = k.to_vec();
            for (row, fi) in ml.iter_mut().zip(f) {
                row[l] = fi.clone();
            }
            mat_det(&ml) * &inv_det
        })
        .collect()
}

/// Solve `K x = f` for symmetric positive definite `K` by LDL^T elimination, symbolically:
/// `D_j = K_jj - sum_k L_jk^2 D_k`, `L_ij = (K_ij - sum_k L_ik L_jk D_k) / D_j`, then forward
/// and back substitution. No pivoting: every `D_j` of an SPD matrix is positive. Zero entries
/// are skipped, so the sparsity of `K` carries through.
pub fn solve_ldl(k: &[Vec<Atom>], f: &[Atom]) -> Vec<Atom> {
    let m = k.len();
    let mut l: Vec<Vec<Atom>> = vec![vec![Atom::num(0); m]; m];
    let mut d: Vec<Atom> = Vec::with_capacity(m);
    let sum = |terms: Vec<Atom>| {
        let mut s = Atom::num(0);
        for t in terms {
            s += t;
        }
        s
    };
    for j in 0..m {
        let dj = &k[j][j]
            - sum((0..j)
                .filter(|&c| !l[j][c].is_zero())
                .map(|c| &l[j][c] * &l[j][c] * &d[c])
                .collect());
        for i in j + 1..m {
            let num = &k[i][j]
                - sum((0..j)
                    .filter(|&c| !l[i][c].is_zero() && !l[j][c].is_zero())
                    .map(|c| &l[i][c] * &l[j][c] * &d[c])
                    .collect());
            l[i][j] = if num.is_zero() { num } else { num / &dj };
        }
        d.push(dj);
    }
    let mut z: Vec<Atom> = Vec::with_capacity(m);
    for i in 0..m {
        let zi = &f[i]
            - sum((0..i)
                .filter(|&c| !l[i][c].is_zero())
                .map(|c| &l[i][c] * &z[c])
                .collect());
        z.push(zi);
    }
    let mut x: Vec<Atom> = vec![Atom::num(0); m];
    for i in (0..m).rev() {
        let xi = &z[i] / &d[i]
            - sum((i + 1..m)
                .filter(|&c| !l[c][i].is_zero())
                .map(|c| &l[c][i] * &x[c])
                .collect());
        x[i] = xi;
    }
    x
}

/// Numeric evaluation at one point, for validation (not for emitted code).
pub fn eval_numeric(exprs: &[Atom], vars: &[Atom], vals: &[f64]) -> Option<Vec<f64>> {
    let ev = Atom::evaluator_multiple(exprs, vars)
        .optimization_settings(
            OptimizationSettings::default()
                .horner_iterations(0)
                .cores(1),
        )
        .build()
        .ok()?;
    let mut ev = ev.map_coeff(&|c| c.re.to_f64());
    let mut out = vec![0.0; exprs.len()];
    ev.evaluate(vals, &mut out);
    Some(out)
}

/// A small deterministic generator for sample points.
pub struct Lcg(pub u64);
impl Lcg {
    pub fn sample(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64) / ((1u64 << 53) as f64)
    }
}

/// Is the square matrix `m` (entries in `vars`) regular at some of 8 sampled points? The
/// first `n_sampled` variables are drawn from [-3, 3], the rest take `fixed`.
pub fn regular_somewhere(m: &[Vec<Atom>], vars: &[Atom], n_sampled: usize, fixed: &[f64]) -> bool {
    let det = mat_det(m);
    let mut rng = Lcg(0x5eed);
    for _ in 0..8 {
        let mut vals: Vec<f64> = (0..n_sampled).map(|_| rng.sample() * 6.0 - 3.0).collect();
        vals.extend_from_slice(fixed);
        match eval_numeric(std::slice::from_ref(&det), vars, &vals) {
            Some(v) if v[0].is_finite() && v[0].abs() > 1e-9 => return true,
            _ => {}
        }
    }
    false
}
