//! shoal-codegen: model files -> symbolic derivation (symbolica) -> straight-line Rust kernels.
//!
//! The stages are pure and separate, in the manner of prost-build:
//! 1. [`model::load`] parses and validates a model file ([`model::ModelError`] names file, line,
//!    key and cause);
//! 2. [`derive::derive_kernel`] derives each requested kernel symbolically ([`derive::KernelIr`]);
//! 3. [`emit::emit_model`] lowers the expressions through symbolica's evaluator (CSE + Horner)
//!    and emits Rust with `quote!`, formatted by `prettyplease`;
//! 4. [`generate_dir`] writes the files, only when their content changed.
//!
//! symbolica is used only here, at build time. Without a licence key it allows one thread per
//! user, so run this crate's tests with `--test-threads=1`.

pub mod chain;
pub mod derive;
pub mod emit;
pub mod expr;
pub mod linalg;
pub mod model;
pub mod session;
pub mod trig;

use std::path::{Path, PathBuf};

pub use model::ModelError;

/// Everything that can stop code generation.
#[derive(Debug, thiserror::Error)]
pub enum CodegenError {
    #[error("{0}")]
    Model(#[from] ModelError),
    #[error("models `{first}` and `{second}` both say `[runtime] scenario_default = true`; at most one may")]
    TwoDefaults { first: String, second: String },
    #[error("{file}:{line}: kernel `{kernel}`: derivation failed: {error}")]
    Derive {
        file: String,
        line: usize,
        kernel: String,
        #[source]
        error: derive::DeriveError,
    },
    #[error("{file}: emitting code failed: {error}")]
    Emit {
        file: String,
        #[source]
        error: emit::EmitError,
    },
    #[error("{path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{dir}: no model files (*.toml) found")]
    NoModels { dir: String },
}

/// What one model produced.
#[derive(Debug, Clone)]
pub struct Generated {
    pub model: String,
    /// The model has a `[runtime]` section (a descriptor and a `Model` implementation).
    pub runtime: bool,
    /// Its `[runtime]` says `scenario_default = true`.
    pub scenario_default: bool,
    /// With one, its `(coordinates, runtime chart velocities)`: the runtime dispatches its
    /// batched glue on these constant sizes (`batch_sizes!` in `models.rs`).
    pub sizes: Option<(usize, usize)>,
    /// Wall time of the whole pipeline for this model \[s\] (reported, never used for a choice).
    pub seconds: f64,
    /// What the build should tell the user (kernels over the normal-form budget).
    pub notes: Vec<String>,
    pub source: String,
    pub ops: Vec<(String, emit::OpCount)>,
}

/// Generate the Rust source for one model file. `display_path` is how the file is named in the
/// generated header and in errors.
pub fn generate_file(path: &Path, display_path: &str) -> Result<Generated, CodegenError> {
    let src = std::fs::read_to_string(path).map_err(|source| CodegenError::Io {
        path: display_path.to_string(),
        source,
    })?;
    generate_str(display_path, &src)
}

/// Generate from model text.
pub fn generate_str(display_path: &str, src: &str) -> Result<Generated, CodegenError> {
    let start = std::time::Instant::now();
    let model = model::load_str(display_path, src)?;
    let mut session = session::Session::new(&model);
    if verbose() {
        eprintln!(
            "{display_path}: parsed in {:.3} s",
            start.elapsed().as_secs_f64()
        );
    }
    let mut irs = Vec::new();
    let mut notes = Vec::new();
    for spec in &model.kernels {
        let t_derive = std::time::Instant::now();
        let ir = derive::derive_kernel(&model, spec).map_err(|error| CodegenError::Derive {
            file: display_path.to_string(),
            line: spec.line,
            kernel: spec.name.clone(),
            error,
        })?;
        if verbose() {
            eprintln!(
                "{display_path}: kernel `{}` derived in {:.3} s",
                spec.name,
                t_derive.elapsed().as_secs_f64()
            );
        }
        let t0 = std::time::Instant::now();
        let ir = choose_form(&mut session, ir, budget()).map_err(|e| CodegenError::Emit {
            file: display_path.to_string(),
            error: emit::EmitError::Kernel {
                kernel: spec.name.clone(),
                error: Box::new(e),
            },
        })?;
        if std::env::var_os("SHOAL_CODEGEN_TIMING").is_some() || verbose() {
            eprintln!(
                "{display_path}: kernel `{}`: form chosen in {:.3} s",
                spec.name,
                t0.elapsed().as_secs_f64()
            );
        }
        if let Some(f) = ir
            .formula
            .iter()
            .find(|f| f.contains("exceed the normal-form budget"))
        {
            notes.push(format!("{display_path}: kernel `{}`: {}", spec.name, f));
        }
        irs.push(ir);
    }
    let (source, ops) =
        emit::emit_model(session.lowerings(), &model, &irs, display_path).map_err(|error| {
            CodegenError::Emit {
                file: display_path.to_string(),
                error,
            }
        })?;
    if verbose() {
        eprintln!(
            "{display_path}: emitted and formatted; {:.3} s in all",
            start.elapsed().as_secs_f64()
        );
    }
    Ok(Generated {
        seconds: start.elapsed().as_secs_f64(),
        notes,
        model: model.name.clone(),
        runtime: model.runtime.is_some(),
        scenario_default: model.runtime.as_ref().is_some_and(|rt| rt.scenario_default),
        sizes: model.runtime.as_ref().map(|rt| {
            (
                model.coordinates.len(),
                model.charts[rt.chart].velocities.len(),
            )
        }),
        source,
        ops,
    })
}

/// Pick the cheapest of five equivalent forms of a kernel, by operation count after the
/// evaluator's CSE and Horner: the expressions as derived (nested, structure of the
/// derivation), their trigonometric normal form ([`trig::normalize`]: one fraction, reduced
/// modulo `sin^2 + cos^2 = 1`, common factors cancelled), that form grouped by state monomials
/// with factored parameter coefficients ([`trig::normalize_grouped`]), or per output the
/// smaller (by symbolica's operation count) of the derived and either normal form. Ties go to
/// the earlier candidate, so the choice is deterministic.
fn choose_form(
    session: &mut session::Session,
    ir: derive::KernelIr,
    budget: usize,
) -> Result<derive::KernelIr, emit::EmitError> {
    use symbolica::atom::AtomCore;
    let size = |e: &symbolica::atom::Atom| {
        let c = e.count_operations();
        c.additions + c.multiplications + c.inversions + c.function_calls
    };
    let params: std::collections::HashSet<&str> = ir
        .args
        .iter()
        .filter(|a| a.group == derive::ArgGroup::Param)
        .map(|a| a.name.as_str())
        .collect();
    let is_param = |s: &str| params.contains(s);
    let ops: usize = ir.exprs.iter().map(size).sum();
    // The normal form's cost grows with the size and, much faster, with the number of angles
    // under sin and cos (each one doubles the monomials the reduction may meet).
    let mut angles = std::collections::BTreeSet::new();
    for e in &ir.exprs {
        trig::angle_symbols(e.as_view(), false, &mut angles);
    }
    let total = ops.saturating_mul(1usize << angles.len().min(40));
    if verbose() {
        eprintln!(
            "  {}: {ops} operations as derived, {} angles: cost measure {total}",
            ir.name,
            angles.len()
        );
    }
    if total > budget {
        let mut cand = ir.clone();
        cand.formula.push(format!(
            "form: as derived, with CSE (its {ops} operations times 2^{} for its angles exceed the normal-form budget of {budget}; raise SHOAL_CODEGEN_BUDGET to try the trigonometric normal form)",
            angles.len()
        ));
        return Ok(cand);
    }
    let normal: Vec<_> = ir.exprs.iter().map(|e| session.normalize(e)).collect();
    // the grouped form starts from the normal form: computed once, not twice
    let grouped: Vec<_> = normal
        .iter()
        .map(|n| trig::group_normal_form(n, &is_param))
        .collect();
    let smaller = |alt: &[symbolica::atom::Atom]| -> Vec<symbolica::atom::Atom> {
        ir.exprs
            .iter()
            .zip(alt)
            .map(|(a, b)| {
                if size(b) <= size(a) {
                    b.clone()
                } else {
                    a.clone()
                }
            })
            .collect()
    };
    let candidates = [
        ("as derived", ir.exprs.clone()),
        ("trigonometric normal form", normal.clone()),
        (
            "trigonometric normal form, grouped by state monomials",
            grouped.clone(),
        ),
        (
            "per output, the smaller of as derived and trigonometric normal form",
            smaller(&normal),
        ),
        (
            "per output, the smaller of as derived and grouped trigonometric normal form",
            smaller(&grouped),
        ),
    ];
    let mut best: Option<(usize, derive::KernelIr)> = None;
    for (label, exprs) in candidates {
        let mut cand = ir.clone();
        cand.exprs = exprs;
        let low = session.lower(&cand)?;
        let ops = low.ops.total();
        if verbose() {
            eprintln!(
                "  {}: {label}: {ops} operations, {} per call once prepared",
                ir.name,
                ops - low.prelude_ops.total()
            );
        }
        if best.as_ref().is_none_or(|(b, _)| ops < *b) {
            cand.formula
                .push(format!("form: {label} (fewest operations)"));
            best = Some((ops, cand));
        }
    }
    Ok(best.expect("five candidates").1)
}

/// Budget of the trigonometric normal form: a kernel whose cost measure, its operation count as
/// derived (before CSE, summed over its outputs) times `2^(number of angles under sin and cos)`,
/// exceeds it is emitted as derived, with CSE, without trying the normal form. Deterministic: it
/// counts operations, not seconds. `SHOAL_CODEGEN_BUDGET` overrides it.
///
/// Measured on this project's 2-core machine: every `two_link` kernel is below it (the largest,
/// `coupling_spring`, 58087 operations and 2 angles, measure 232348, goes through the form choice
/// in 1.2 s), while `three_link`'s `spring` kernel (132705 operations, 3 angles) took 96 s in the
/// form choice, its coupling kernel (498149) did not finish in minutes, and the 4-link chain's
/// `gait` kernel (88675 operations, 4 angles) had not finished after 4 minutes. As derived with
/// CSE the three-link kernels emit in 711 and 894 operations, and the whole model in under 3 s.
pub const DEFAULT_BUDGET: usize = 300_000;

fn budget() -> usize {
    std::env::var("SHOAL_CODEGEN_BUDGET")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(DEFAULT_BUDGET)
}

pub(crate) fn verbose() -> bool {
    std::env::var_os("SHOAL_CODEGEN_VERBOSE").is_some_and(|v| v != "0")
}

/// The result of [`generate_dir`].
#[derive(Debug, Clone)]
pub struct Report {
    /// Model files read (for `cargo:rerun-if-changed`).
    pub inputs: Vec<PathBuf>,
    pub models: Vec<Generated>,
}

/// Model files in a directory, sorted by name.
pub fn model_files(dir: &Path) -> Result<Vec<PathBuf>, CodegenError> {
    let rd = std::fs::read_dir(dir).map_err(|source| CodegenError::Io {
        path: dir.display().to_string(),
        source,
    })?;
    let mut files: Vec<PathBuf> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    Ok(files)
}

fn write_if_changed(path: &Path, content: &str) -> Result<(), CodegenError> {
    if std::fs::read_to_string(path).ok().as_deref() == Some(content) {
        return Ok(());
    }
    std::fs::write(path, content).map_err(|source| CodegenError::Io {
        path: path.display().to_string(),
        source,
    })
}

/// Generate every model in `model_dir` into `out_dir/<model>.rs`, plus `out_dir/models.rs`,
/// which declares one module per model.
pub fn generate_dir(model_dir: &Path, out_dir: &Path) -> Result<Report, CodegenError> {
    let files = model_files(model_dir)?;
    if files.is_empty() {
        return Err(CodegenError::NoModels {
            dir: model_dir.display().to_string(),
        });
    }
    let mut models = Vec::new();
    let mut runtime = Vec::new();
    let mut sizes: Vec<(usize, usize)> = Vec::new();
    let mut index = String::from("// @generated by shoal-codegen. Do not edit.\n");
    for f in &files {
        let display = f.display().to_string();
        let g = generate_file(f, &display)?;
        write_if_changed(&out_dir.join(format!("{}.rs", g.model)), &g.source)?;
        index.push_str(&format!(
            "#[doc = \"Kernels generated from `{display}`.\"]\n#[allow(clippy::all, clippy::pedantic, unused_parens, non_snake_case)]\npub mod {m} {{ include!(concat!(env!(\"OUT_DIR\"), \"/{m}.rs\")); }}\n",
            m = g.model
        ));
        if g.runtime {
            runtime.push(format!("&{}::MODEL", g.model));
        }
        if let Some(sz) = g.sizes {
            if !sizes.contains(&sz) {
                sizes.push(sz);
            }
        }
        models.push(g);
    }
    index.push_str(&format!(
        "/// Every model with a `[runtime]` section, for `crate::model::all`.\npub static RUNTIME_MODELS: &[&dyn crate::model::Model] = &[{}];\n",
        runtime.join(", ")
    ));
    let defaults: Vec<&Generated> = models.iter().filter(|g| g.scenario_default).collect();
    if let [a, b, ..] = defaults.as_slice() {
        return Err(CodegenError::TwoDefaults {
            first: a.model.clone(),
            second: b.model.clone(),
        });
    }
    index.push_str(&format!(
        "/// The model a scenario that names none uses (`[runtime] scenario_default = true`).\npub const DEFAULT_MODEL: Option<&str> = {};\n",
        match defaults.first() {
            Some(g) => format!("Some({:?})", g.model),
            None => "None".to_string(),
        }
    ));
    sizes.sort_unstable();
    let list: Vec<String> = sizes
        .iter()
        .map(|(q, u)| format!("({q}usize, {u}usize)"))
        .collect();
    index.push_str(&format!(
        "/// `batch_sizes!(m!(args))` is `m!(args; (nq, nu), ...)` over the `(coordinates, chart velocities)`\n/// of every model with a `[runtime]` section: the runtime's batched glue is compiled for each.\nmacro_rules! batch_sizes {{ ($m:ident!($($a:tt)*)) => {{ $m!($($a)*; {}) }}; }}\npub(crate) use batch_sizes;\n",
        list.join(", ")
    ));
    write_if_changed(&out_dir.join("models.rs"), &index)?;
    Ok(Report {
        inputs: files,
        models,
    })
}
