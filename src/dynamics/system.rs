//! The physical system: a translating platform and N robots on it, each of any generated model.
//!
//! State layout (SI units): `[X, Y, Xdot, Ydot]` for the platform in the inertial frame, then
//! per robot its model's coordinates followed by its runtime chart's velocities (for
//! `two_link`: `[x, y, theta, alpha, alphadot, v]`), relative to the platform. The right-hand
//! side calls only generated kernels (through [`Model`]) and a 2x2 solve; a free platform costs
//! O(N) per evaluation. Prescribed coordinates hold their exact gait values.

use crate::model::{
    Coupling, Descriptor, HeadingStep, LaneCoupling, LaneOps, LaneState, Model, LANES, MAX_Q, MAX_U,
};

/// Platform state entries.
pub const PLATFORM_DOF: usize = 4;

thread_local! {
    /// Per-thread scratch of [`System::rhs_with`] on a free platform, kept between calls so
    /// that a right-hand side neither allocates nor clears it.
    static SCRATCH: std::cell::RefCell<Option<Box<FreeScratch>>> = const { std::cell::RefCell::new(None) };
}

/// Working storage of one pass over robots on a free platform ([`System::free_first_pass`]).
/// Every entry a pass reads it has written first in the same pass, so it is never cleared.
struct FreeScratch {
    /// Each state entry's rate per unit platform acceleration, in the layout of the pass's piece
    /// of the derivative (zero for coordinates).
    slopes: Vec<[f64; 2]>,
    /// One robot's state, for a robot outside a batch.
    state: RobotState,
    /// Its coupling terms.
    coupling: Coupling,
    /// A batch's states, structure of arrays.
    lane_state: LaneState,
    /// Its coupling terms.
    lane_coupling: LaneCoupling,
}

/// A caller's working storage for [`System::rhs_with_scratch`] on a free platform, kept between
/// calls (an integrator's run holds one) instead of in a per-thread slot: a right-hand side
/// neither allocates nor clears it, and does not look it up. Any system's calls may share one.
pub struct RhsScratch(Box<FreeScratch>);

impl Default for RhsScratch {
    fn default() -> Self {
        RhsScratch(FreeScratch::new())
    }
}

impl std::fmt::Debug for RhsScratch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("RhsScratch")
    }
}

/// The parallel right-hand side's scratch, one per chunk, kept between calls so that no call
/// allocates or clears its slopes (a clone starts empty).
#[derive(Default)]
struct ScratchPool(std::sync::Mutex<Vec<Box<FreeScratch>>>);

impl Clone for ScratchPool {
    fn clone(&self) -> Self {
        ScratchPool::default()
    }
}

impl std::fmt::Debug for ScratchPool {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("ScratchPool")
    }
}

impl FreeScratch {
    fn new() -> Box<FreeScratch> {
        Box::new(FreeScratch {
            slopes: Vec::new(),
            state: RobotState::empty(),
            coupling: Coupling::default(),
            lane_state: LaneState::default(),
            lane_coupling: LaneCoupling::default(),
        })
    }
}

/// [`System`]'s `batch_len` from `like_run` (for each robot, how many robots from it on, at most
/// `LANES`, have its model, mode and number of gaits): a walk from robot 0 that takes each run
/// of 2 or more as one batch and steps over the others one at a time.
fn batch_lengths(like_run: &[usize]) -> Vec<usize> {
    let mut len = vec![1; like_run.len()];
    let mut i = 0;
    while i < like_run.len() {
        let k = like_run[i].max(1);
        for (j, l) in len[i..i + k].iter_mut().enumerate() {
            *l = k - j;
        }
        i += k;
    }
    len
}

/// Which robots start a batch of the walk `batch_len` describes.
fn batch_starts(batch_len: &[usize]) -> Vec<bool> {
    let mut start = vec![false; batch_len.len()];
    let mut i = 0;
    while i < batch_len.len() {
        start[i] = true;
        i += batch_len[i];
    }
    start
}

/// What every batch of one first pass shares ([`System::batch_pass`]).
struct Batch<'a> {
    t: f64,
    y: &'a [f64],
    /// The batch's first robot.
    i: usize,
    joint: &'a [f64],
    vel: [f64; 2],
    /// The offset in `y` of the piece's first entry.
    base: usize,
}

/// A prescribed gait `offset + amplitude cos(frequency t + phase)` [rad or m, rad/s, rad], or,
/// with [`Gait::fourier`], the Fourier series `offset + sum_k (cos_k cos(k s) + sin_k sin(k s))`,
/// `s = frequency t + phase`, harmonics `k = 1..n` (and `amplitude` 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gait {
    pub amplitude: f64,
    pub frequency: f64,
    pub phase: f64,
    /// The value the gait swings about (0 for the paper's gaits).
    pub offset: f64,
    /// Fourier coefficients, if the gait is a series.
    pub fourier: Option<Fourier>,
}

/// Most harmonics a Fourier gait may have.
pub const MAX_HARMONICS: usize = 8;

/// The coefficients of a Fourier gait: harmonic `k` (1-based) has `cos[k - 1]`, `sin[k - 1]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fourier {
    pub n: usize,
    pub cos: [f64; MAX_HARMONICS],
    pub sin: [f64; MAX_HARMONICS],
}

impl Fourier {
    /// From coefficient lists (the missing ones of the shorter list are 0); `None` if there are
    /// more than [`MAX_HARMONICS`].
    pub fn new(cos: &[f64], sin: &[f64]) -> Option<Self> {
        let n = cos.len().max(sin.len());
        if n > MAX_HARMONICS {
            return None;
        }
        let mut f = Fourier {
            n,
            cos: [0.0; MAX_HARMONICS],
            sin: [0.0; MAX_HARMONICS],
        };
        f.cos[..cos.len()].copy_from_slice(cos);
        f.sin[..sin.len()].copy_from_slice(sin);
        Some(f)
    }
}

impl Gait {
    /// `offset + amplitude cos(frequency t + phase)`.
    pub fn cosine(amplitude: f64, frequency: f64, phase: f64, offset: f64) -> Self {
        Gait {
            amplitude,
            frequency,
            phase,
            offset,
            fourier: None,
        }
    }
    /// A Fourier gait (see [`Gait`]).
    pub fn series(frequency: f64, phase: f64, offset: f64, fourier: Fourier) -> Self {
        Gait {
            amplitude: 0.0,
            frequency,
            phase,
            offset,
            fourier: Some(fourier),
        }
    }
    /// `(value, rate, acceleration)` at time `t`.
    pub fn at(&self, t: f64) -> (f64, f64, f64) {
        if let Some(f) = &self.fourier {
            return self.series_at(f, t);
        }
        let (sin, cos) = crate::model::trig::sin_cos(self.phase_at(t));
        self.values_at(sin, cos)
    }
    fn series_at(&self, f: &Fourier, t: f64) -> (f64, f64, f64) {
        // sin(k s), cos(k s) by the angle-addition recurrence from one sin_cos(s)
        let (s1, c1) = crate::model::trig::sin_cos(self.phase_at(t));
        let (mut sin, mut cos) = (s1, c1);
        let (mut v, mut r, mut a) = (self.offset, 0.0, 0.0);
        for k in 0..f.n {
            let kw = (k + 1) as f64 * self.frequency;
            let (c, d) = (f.cos[k], f.sin[k]);
            v += c * cos + d * sin;
            r += kw * (d * cos - c * sin);
            a -= kw * kw * (c * cos + d * sin);
            (sin, cos) = (sin * c1 + cos * s1, cos * c1 - sin * s1);
        }
        (v, r, a)
    }
    #[inline(always)]
    fn phase_at(&self, t: f64) -> f64 {
        self.frequency * t + self.phase
    }
    #[inline(always)]
    fn values_at(&self, sin: f64, cos: f64) -> (f64, f64, f64) {
        let swing = self.amplitude * cos;
        (
            // an offset of 0 leaves the value untouched (even the sign of a zero)
            if self.offset == 0.0 {
                swing
            } else {
                self.offset + swing
            },
            -self.amplitude * self.frequency * sin,
            -self.amplitude * self.frequency * self.frequency * cos,
        )
    }
    /// [`Gait::at`] of `LANES` gaits at once, bit for bit its result per gait (one batched
    /// `sin_cos`, on AVX where [`crate::model::lanes::wide`]).
    pub fn at_lanes(g: [&Gait; LANES], t: f64) -> [(f64, f64, f64); LANES] {
        let (v, r, a) = Gait::rows_at(g, t);
        std::array::from_fn(|l| (v[l], r[l], a[l]))
    }
    /// [`Gait::at_lanes`] as three rows, `(values, rates, accelerations)`, lane by lane: what a
    /// batch's structure of arrays takes.
    pub fn rows_at(g: [&Gait; LANES], t: f64) -> ([f64; LANES], [f64; LANES], [f64; LANES]) {
        if g.iter().any(|g| g.fourier.is_some()) {
            let v: [(f64, f64, f64); LANES] = std::array::from_fn(|l| g[l].at(t));
            return (v.map(|x| x.0), v.map(|x| x.1), v.map(|x| x.2));
        }
        #[inline(always)]
        fn on<L: LaneOps>(g: [&Gait; LANES], t: f64) -> ([f64; LANES], [f64; LANES], [f64; LANES]) {
            let amp = L::new(std::array::from_fn(|l| g[l].amplitude));
            let neg_amp = L::new(std::array::from_fn(|l| -g[l].amplitude));
            let fr = L::new(std::array::from_fn(|l| g[l].frequency));
            let (sin, cos) =
                crate::model::sin_cos(L::new(std::array::from_fn(|l| g[l].phase_at(t))));
            // the operations of `values_at`, in its order, on all lanes
            let swing = (amp * cos).to_array();
            let rate = (neg_amp * fr * sin).to_array();
            let acc = (neg_amp * fr * fr * cos).to_array();
            let value = std::array::from_fn(|l| {
                if g[l].offset == 0.0 {
                    swing[l]
                } else {
                    g[l].offset + swing[l]
                }
            });
            (value, rate, acc)
        }
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx")]
        fn on_wide(g: [&Gait; LANES], t: f64) -> ([f64; LANES], [f64; LANES], [f64; LANES]) {
            on::<crate::model::Wide>(g, t)
        }
        #[cfg(target_arch = "x86_64")]
        if crate::model::lanes::wide() {
            // SAFETY: `wide()` is true only where the processor has AVX
            return unsafe { on_wide(g, t) };
        }
        on::<crate::model::Lanes>(g, t)
    }
}

/// A prescribed coordinate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prescribed {
    /// Coordinate index.
    pub coordinate: usize,
    /// Index of its velocity in the runtime chart, if it is a chart velocity. If not, the mode
    /// solves with a border row for it (see [`crate::model::ModeInfo::bordered`]).
    pub velocity: Option<usize>,
    pub gait: Gait,
}

impl Prescribed {
    /// Its gait's `(value, rate, acceleration)` into a robot state.
    #[inline(always)]
    fn set(&self, s: &mut RobotState, (a, ad, add): (f64, f64, f64)) {
        s.q[self.coordinate] = a;
        s.qdd[self.coordinate] = add;
        if let Some(k) = self.velocity {
            s.u[k] = ad;
            s.ud[k] = add;
        }
    }
}

/// Errors building a robot or a system.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SystemError {
    #[error("model `{model}` has no {what} `{name}` (it has: {have})")]
    UnknownName {
        model: &'static str,
        what: &'static str,
        name: String,
        have: String,
    },
    #[error("model `{model}` has no mode with prescribed = [{prescribed}] (its [runtime] modes: {modes})")]
    NoMode {
        model: &'static str,
        prescribed: String,
        modes: String,
    },
    #[error("model `{model}` does not ride a platform (its [runtime] has no platform_velocity), so the platform must be fixed")]
    NoPlatform { model: &'static str },
    #[error("robot {robot} (model `{model}`): a free platform needs a coupling kernel for its mode (prescribed = [{prescribed}]) in [runtime]")]
    NoCoupling {
        robot: usize,
        model: &'static str,
        prescribed: String,
    },
    #[error("{got} actuated joints; at most {max} are supported")]
    TooManyInputs { got: usize, max: usize },
    #[error("model `{model}`: parameter `{name}`: {why}")]
    ParamRange {
        model: &'static str,
        name: &'static str,
        why: crate::model::OutOfRange,
    },
    #[error("robot {robot} has {got} parameters, model `{model}` needs {want}")]
    ParamCount {
        robot: usize,
        model: &'static str,
        got: usize,
        want: usize,
    },
}

/// [`System::bordered`]'s result.
struct Bordered {
    cols: Vec<[f64; MAX_Q]>,
    /// `(coordinate, gait rate)` of each bordered coordinate.
    rows: Vec<(usize, f64)>,
    free: Vec<usize>,
}

/// One robot: a model, its parameters (declaration order), its initial state and its gaits.
#[derive(Debug, Clone)]
pub struct Robot {
    pub model: &'static dyn Model,
    /// Parameters in [`Descriptor::params`] order.
    pub params: Vec<f64>,
    /// Initial coordinates, then initial chart velocities.
    pub initial: Vec<f64>,
    pub prescribed: Vec<Prescribed>,
    /// Actuated coordinates: their acceleration is an input of the system, set by a controller
    /// (mixed schools); `(coordinate, chart velocity)`. Their angle and rate are integrated.
    pub actuated: Vec<(usize, usize)>,
    /// Index into [`Descriptor::modes`].
    pub mode: usize,
}

fn names<'a>(it: impl Iterator<Item = &'a str>) -> String {
    it.collect::<Vec<_>>().join(", ")
}

impl Robot {
    /// A robot of `model` with typical parameters, at rest at the origin, all joints free.
    pub fn new(model: &'static dyn Model) -> Result<Robot, SystemError> {
        let d = model.descriptor();
        let mut r = Robot {
            model,
            params: d.typical(),
            initial: vec![0.0; d.dof()],
            prescribed: Vec::new(),
            actuated: Vec::new(),
            mode: 0,
        };
        r.mode = r.find_mode()?;
        Ok(r)
    }

    pub fn descriptor(&self) -> &'static Descriptor {
        self.model.descriptor()
    }

    fn find_mode(&self) -> Result<usize, SystemError> {
        let d = self.descriptor();
        let coords: Vec<usize> = self
            .prescribed
            .iter()
            .map(|p| p.coordinate)
            .chain(self.actuated.iter().map(|a| a.0))
            .collect();
        d.mode_for(&coords).ok_or_else(|| SystemError::NoMode {
            model: d.name,
            prescribed: names(coords.iter().map(|&i| d.coordinates[i].name)),
            modes: d
                .modes
                .iter()
                .map(|m| {
                    format!(
                        "[{}]",
                        names(
                            m.coordinates
                                .iter()
                                .chain(m.bordered)
                                .map(|&i| d.coordinates[i].name)
                        )
                    )
                })
                .collect::<Vec<_>>()
                .join(", "),
        })
    }

    /// Set a parameter by name.
    pub fn set_param(&mut self, name: &str, value: f64) -> Result<(), SystemError> {
        let d = self.descriptor();
        let i = d.param(name).ok_or_else(|| SystemError::UnknownName {
            model: d.name,
            what: "parameter",
            name: name.to_string(),
            have: names(d.params.iter().map(|p| p.name)),
        })?;
        d.params[i]
            .check(value)
            .map_err(|why| SystemError::ParamRange {
                model: d.name,
                name: d.params[i].name,
                why,
            })?;
        self.params[i] = value;
        Ok(())
    }

    /// Every parameter inside the range its model file declares ([`crate::model::ParamInfo::check`]); the
    /// first that is not, as an error.
    pub fn check_params(&self) -> Result<(), SystemError> {
        let d = self.descriptor();
        for (p, &v) in d.params.iter().zip(&self.params) {
            p.check(v).map_err(|why| SystemError::ParamRange {
                model: d.name,
                name: p.name,
                why,
            })?;
        }
        Ok(())
    }

    /// A parameter by name.
    pub fn param(&self, name: &str) -> Option<f64> {
        self.descriptor().param(name).map(|i| self.params[i])
    }

    /// Set an initial coordinate or chart velocity by name.
    pub fn set_initial(&mut self, name: &str, value: f64) -> Result<(), SystemError> {
        let d = self.descriptor();
        let i =
            d.state_names()
                .position(|n| n == name)
                .ok_or_else(|| SystemError::UnknownName {
                    model: d.name,
                    what: "coordinate or chart velocity",
                    name: name.to_string(),
                    have: names(d.state_names()),
                })?;
        self.initial[i] = value;
        Ok(())
    }

    /// Prescribe a coordinate's gait (its initial value and rate follow the gait at t = 0).
    pub fn prescribe(&mut self, coordinate: &str, gait: Gait) -> Result<(), SystemError> {
        let d = self.descriptor();
        let i = d
            .coordinate(coordinate)
            .ok_or_else(|| SystemError::UnknownName {
                model: d.name,
                what: "coordinate",
                name: coordinate.to_string(),
                have: names(d.coordinates.iter().map(|q| q.name)),
            })?;
        let k = d.velocity(&format!("{coordinate}dot"));
        let before = self.prescribed.clone();
        self.prescribed.retain(|p| p.coordinate != i);
        self.prescribed.push(Prescribed {
            coordinate: i,
            velocity: k,
            gait,
        });
        match self.find_mode() {
            Ok(m) => self.mode = m,
            Err(e) => {
                self.prescribed = before;
                return Err(e);
            }
        }
        let (a, ad, _) = gait.at(0.0);
        self.initial[i] = a;
        if let Some(k) = k {
            self.initial[d.coordinates.len() + k] = ad;
        }
        Ok(())
    }

    /// Actuate a coordinate: its acceleration becomes an input of the system (set by a
    /// controller), its angle and rate start at `initial` and `rate` and are integrated. Its
    /// velocity must be a chart velocity, and the model needs a mode with it prescribed.
    pub fn actuate(
        &mut self,
        coordinate: &str,
        initial: f64,
        rate: f64,
    ) -> Result<(), SystemError> {
        let d = self.descriptor();
        let i = d
            .coordinate(coordinate)
            .ok_or_else(|| SystemError::UnknownName {
                model: d.name,
                what: "coordinate",
                name: coordinate.to_string(),
                have: names(d.coordinates.iter().map(|q| q.name)),
            })?;
        let vname = format!("{coordinate}dot");
        let k = d.velocity(&vname).ok_or_else(|| SystemError::UnknownName {
            model: d.name,
            what: "chart velocity (an actuated coordinate's rate must be one)",
            name: vname,
            have: names(d.velocities.iter().map(|q| q.name)),
        })?;
        let before = (self.prescribed.clone(), self.actuated.clone());
        self.prescribed.retain(|p| p.coordinate != i);
        self.actuated.retain(|a| a.0 != i);
        self.actuated.push((i, k));
        match self.find_mode() {
            Ok(m) => self.mode = m,
            Err(e) => {
                (self.prescribed, self.actuated) = before;
                return Err(e);
            }
        }
        self.initial[i] = initial;
        self.initial[d.coordinates.len() + k] = rate;
        Ok(())
    }

    /// Whether energy is conserved by this robot alone: nothing prescribed and every
    /// dissipative parameter zero.
    pub fn conservative(&self) -> bool {
        let d = self.descriptor();
        d.energy
            && self.prescribed.is_empty()
            && self.actuated.is_empty()
            && d.dissipation.iter().all(|&i| self.params[i] == 0.0)
    }
}

/// The platform.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Platform {
    /// Stationary.
    Fixed,
    /// Free to translate, mass \[kg\]; coupled to the robots by conservation of linear momentum.
    Free { mass: f64 },
    /// Its acceleration is an input (the controller's).
    Driven,
}

/// One robot's state and its fused heading step, evaluated once per right-hand side
/// ([`System::step_eval_into`]): the heading law reads it and [`System::rhs_with_step`] reuses
/// its rates.
#[derive(Debug, Clone)]
pub struct StepEval {
    /// The robot it belongs to.
    pub robot: usize,
    pub state: RobotState,
    pub step: HeadingStep,
    /// `step` came from the model's fused kernel (else only `state` is valid).
    pub fused: bool,
}

impl Default for StepEval {
    fn default() -> Self {
        StepEval {
            robot: 0,
            state: RobotState::empty(),
            step: HeadingStep::default(),
            fused: false,
        }
    }
}

/// One robot's state read from the state vector, with prescribed coordinates at their gait
/// values: coordinates `q`, chart velocities `u`, prescribed chart accelerations `ud`, and the
/// prescribed accelerations `qdd` of coordinates (by coordinate).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotState {
    q: [f64; MAX_Q],
    u: [f64; MAX_U],
    ud: [f64; MAX_U],
    qdd: [f64; MAX_Q],
    nq: usize,
    nu: usize,
}

impl RobotState {
    fn empty() -> RobotState {
        RobotState {
            q: [0.0; MAX_Q],
            u: [0.0; MAX_U],
            ud: [0.0; MAX_U],
            qdd: [0.0; MAX_Q],
            nq: 0,
            nu: 0,
        }
    }
    pub fn q(&self) -> &[f64] {
        &self.q[..self.nq]
    }
    pub fn u(&self) -> &[f64] {
        &self.u[..self.nu]
    }
    pub fn ud(&self) -> &[f64] {
        &self.ud[..self.nu]
    }
    pub fn qdd(&self) -> &[f64] {
        &self.qdd[..self.nq]
    }
    /// A copy with coordinate `i` set to `v`.
    pub fn with_q(mut self, i: usize, v: f64) -> Self {
        self.q[i] = v;
        self
    }
    /// A copy with chart velocity `k` set to `v`.
    pub fn with_u(mut self, k: usize, v: f64) -> Self {
        self.u[k] = v;
        self
    }
}

/// What a right-hand-side evaluation found besides the derivative.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlatformMotion {
    /// Platform acceleration [m/s^2].
    pub accel: [f64; 2],
}

/// Platform plus robots.
#[derive(Debug, Clone)]
pub struct System {
    pub platform: Platform,
    /// The robots. Once the system is built, change only their parameters, initial values and
    /// gaits' numbers: their models, modes and prescribed and actuated coordinates are what the
    /// system's layout and batches were built from. After changing parameters here, call
    /// [`System::prepare`] (or use [`System::set_param`]): a run refuses parameters that
    /// changed since they were prepared.
    pub robots: Vec<Robot>,
    /// Each robot's prepared parameter slice ([`Model::prepare`]: its parameters, then the
    /// parameter-only values of its model's hot kernels), computed when the system is built
    /// and by [`System::prepare`]; the right-hand side passes it to the kernels.
    prepared: Vec<Vec<f64>>,
    /// For a robot `i` that starts a batch of 2 or more (`batch_len`): the prepared slices of
    /// its batch's lanes (robots `i + min(l, batch_len[i] - 1)`), interleaved
    /// ([`crate::model::interleave`]) whenever `prepared` changes; empty for the other robots.
    interleaved: Vec<Vec<f64>>,
    offsets: Vec<usize>,
    /// Each robot's `(coordinates, chart velocities)`, from its model (the models and modes of
    /// `robots` are fixed once the system is built).
    sizes: Vec<(usize, usize)>,
    /// The batches for the batched coupling kernels, of a walk over all robots from robot 0:
    /// each batch the robots from its first on (at most `LANES`) that have its model, mode and
    /// number of gaits, if 2 or more. For robot `i`, how many robots from `i` to the end of its
    /// batch (1 for a robot outside any). A pass over robots `a..b` (a parallel chunk) batches
    /// them along the same walk, so that its batches start where the interleaved slices were
    /// made.
    batch_len: Vec<usize>,
    dim: usize,
    /// The joint inputs: `(robot, chart velocity)` of every actuated coordinate, robot by robot.
    inputs: Vec<(usize, usize)>,
    /// The actuated coordinate of each joint input.
    input_coordinates: Vec<usize>,
    /// From this many robots on, a free platform's right-hand side runs in parallel.
    parallel_min: usize,
    /// Whether a free platform's robots go through the batched coupling kernels, `LANES` at a
    /// time (bit for bit the same results; off only to measure or test the difference).
    lanes: bool,
    /// The platform's velocity at t = 0 (a driven platform that is already moving) [m/s].
    platform_velocity0: [f64; 2],
    /// The platform's position at t = 0 \[m\] (default the origin, the workspace's centre).
    platform_position0: [f64; 2],
    /// Scratch of the parallel right-hand side's chunks.
    pool: ScratchPool,
}

/// `dst[..src.len()] = src` and `zero[..src.len()] = 0`, without a call to `memcpy` or `memset`
/// for the few entries of one robot (a loop over both at once is not turned into those calls).
#[inline(always)]
fn copy_short(dst: &mut [f64], src: &[f64], zero: &mut [f64]) {
    for ((d, &x), z) in dst.iter_mut().zip(src).zip(zero.iter_mut()) {
        *d = x;
        *z = 0.0;
    }
}

/// `dst.copy_from_slice(src)` for one robot's few entries: up to 8 as copies of a fixed size
/// (moves, not a call to `memcpy`, which a loop would become).
#[inline(always)]
fn copy_few<T: Copy>(dst: &mut [T], src: &[T]) {
    #[inline(always)]
    fn fixed<const N: usize, T: Copy>(dst: &mut [T], src: &[T]) {
        dst[..N].copy_from_slice(&src[..N]);
    }
    match src.len() {
        0 => {}
        1 => fixed::<1, T>(dst, src),
        2 => fixed::<2, T>(dst, src),
        3 => fixed::<3, T>(dst, src),
        4 => fixed::<4, T>(dst, src),
        5 => fixed::<5, T>(dst, src),
        6 => fixed::<6, T>(dst, src),
        7 => fixed::<7, T>(dst, src),
        8 => fixed::<8, T>(dst, src),
        _ => dst.copy_from_slice(src),
    }
}

/// From this many robots on, a free platform's right-hand side runs on rayon's threads
/// (chunks of robots; below it two threads lose to one: `cargo bench --bench school_scaling`).
pub const PARALLEL_MIN_ROBOTS: usize = 4_000;

/// Most joint inputs (actuated coordinates) a system may have.
pub const MAX_INPUTS: usize = 32;

impl System {
    /// Build a system; panics where [`System::try_new`] fails.
    pub fn new(platform: Platform, robots: Vec<Robot>) -> System {
        System::try_new(platform, robots).unwrap_or_else(|e| panic!("{e}"))
    }

    /// Build a system, checking that each robot's model supports the platform.
    pub fn try_new(platform: Platform, robots: Vec<Robot>) -> Result<System, SystemError> {
        let mut offsets = Vec::with_capacity(robots.len());
        let mut o = PLATFORM_DOF;
        for (i, r) in robots.iter().enumerate() {
            let d = r.descriptor();
            if r.params.len() != d.params.len() {
                return Err(SystemError::ParamCount {
                    robot: i,
                    model: d.name,
                    got: r.params.len(),
                    want: d.params.len(),
                });
            }
            r.check_params()?;
            if platform != Platform::Fixed && !d.platform {
                return Err(SystemError::NoPlatform { model: d.name });
            }
            if matches!(platform, Platform::Free { .. }) && !d.modes[r.mode].coupling {
                return Err(SystemError::NoCoupling {
                    robot: i,
                    model: d.name,
                    prescribed: names(
                        d.modes[r.mode]
                            .coordinates
                            .iter()
                            .map(|&c| d.coordinates[c].name),
                    ),
                });
            }
            offsets.push(o);
            o += d.dof();
        }
        let sizes = robots
            .iter()
            .map(|r| {
                let d = r.descriptor();
                (d.coordinates.len(), d.velocities.len())
            })
            .collect();
        let like_run: Vec<usize> = (0..robots.len())
            .map(|i| {
                let a = &robots[i];
                robots[i..(i + LANES).min(robots.len())]
                    .iter()
                    .take_while(|b| {
                        std::ptr::eq(a.descriptor(), b.descriptor())
                            && a.mode == b.mode
                            && a.prescribed.len() == b.prescribed.len()
                    })
                    .count()
            })
            .collect();
        let inputs: Vec<(usize, usize)> = robots
            .iter()
            .enumerate()
            .flat_map(|(i, r)| r.actuated.iter().map(move |a| (i, a.1)))
            .collect();
        let input_coordinates = robots
            .iter()
            .flat_map(|r| r.actuated.iter().map(|a| a.0))
            .collect();
        if inputs.len() > MAX_INPUTS {
            return Err(SystemError::TooManyInputs {
                got: inputs.len(),
                max: MAX_INPUTS,
            });
        }
        let prepared = robots.iter().map(|r| r.model.prepare(&r.params)).collect();
        let mut sys = System {
            platform,
            prepared,
            interleaved: Vec::new(),
            robots,
            offsets,
            sizes,
            batch_len: batch_lengths(&like_run),
            dim: o,
            inputs,
            input_coordinates,
            parallel_min: PARALLEL_MIN_ROBOTS,
            lanes: true,
            platform_velocity0: [0.0, 0.0],
            platform_position0: [0.0, 0.0],
            pool: ScratchPool::default(),
        };
        sys.interleave();
        Ok(sys)
    }

    /// `interleaved` from `prepared` (after any change to it).
    fn interleave(&mut self) {
        let starts = batch_starts(&self.batch_len);
        self.interleaved = (0..self.robots.len())
            .map(|i| self.interleaved_at(i, starts[i]))
            .collect();
    }

    /// Robot `i`'s entry of `interleaved` (`start`: whether a batch starts there).
    fn interleaved_at(&self, i: usize, start: bool) -> Vec<f64> {
        match self.batch_len[i] {
            k if k >= 2 && start => crate::model::interleave(std::array::from_fn(|l| {
                &self.prepared[i + l.min(k - 1)][..]
            })),
            _ => Vec::new(),
        }
    }

    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The same system, with a free platform's right-hand side in parallel from `n` robots on
    /// (default [`PARALLEL_MIN_ROBOTS`]; the results are the same up to the order of the sums).
    pub fn with_parallel_min(mut self, n: usize) -> System {
        self.parallel_min = n;
        self
    }

    /// The same system, with the batched coupling kernels on or off (default on; the results
    /// are bit for bit the same).
    pub fn with_lanes(mut self, on: bool) -> System {
        self.lanes = on;
        self
    }

    /// The same system with the platform moving at `v` [m/s] at t = 0 (a fixed platform has
    /// no velocity; the setting is ignored there).
    pub fn with_platform_velocity(mut self, v: [f64; 2]) -> System {
        self.set_platform_velocity(v);
        self
    }

    /// Set the platform's velocity at t = 0 (see [`System::with_platform_velocity`]).
    pub fn set_platform_velocity(&mut self, v: [f64; 2]) {
        self.platform_velocity0 = v;
    }

    /// Set the platform's position at t = 0 \[m\] (default the origin; ignored for a fixed
    /// platform).
    pub fn set_platform_position(&mut self, x: [f64; 2]) {
        self.platform_position0 = x;
    }

    /// The joint inputs, `(robot, chart velocity)`, in the order of the `joint` argument of
    /// [`System::rhs_with`].
    pub fn inputs(&self) -> &[(usize, usize)] {
        &self.inputs
    }

    /// The actuated coordinate (index into its robot's model coordinates) of joint input `j`.
    pub fn input_coordinate(&self, j: usize) -> usize {
        self.input_coordinates[j]
    }

    /// Index of robot `i`'s first state entry.
    pub fn offset(&self, i: usize) -> usize {
        self.offsets[i]
    }

    /// Robot `i`'s model descriptor.
    pub fn descriptor(&self, i: usize) -> &'static Descriptor {
        self.robots[i].descriptor()
    }

    /// Robot `i`'s parameters.
    pub fn params(&self, i: usize) -> &[f64] {
        &self.robots[i].params
    }

    /// Robot `i`'s prepared parameter slice ([`Model::prepare`]), what the right-hand side
    /// passes to its model's kernels.
    #[inline(always)]
    pub fn prepared(&self, i: usize) -> &[f64] {
        debug_assert!(
            self.prepared[i].starts_with(&self.robots[i].params),
            "robot {i}'s parameters changed since System::prepare"
        );
        &self.prepared[i]
    }

    /// Prepare every robot's kernels again for its current parameters (after changing
    /// `robots[i].params`).
    pub fn prepare(&mut self) {
        let mut changed = false;
        for (p, r) in self.prepared.iter_mut().zip(&self.robots) {
            if !p.starts_with(&r.params) {
                *p = r.model.prepare(&r.params);
                changed = true;
            }
        }
        if changed {
            self.interleave();
        }
    }

    /// Set robot `i`'s parameter `name` (checked against its model's range, as
    /// [`Robot::set_param`]) and prepare its kernels again.
    pub fn set_param(&mut self, i: usize, name: &str, value: f64) -> Result<(), SystemError> {
        self.robots[i].set_param(name, value)?;
        self.prepared[i] = self.robots[i].model.prepare(&self.robots[i].params);
        // the batch robot i belongs to: interleaved again from its first robot
        let starts = batch_starts(&self.batch_len);
        let s = (0..=i).rev().find(|&j| starts[j]).unwrap_or(0);
        self.interleaved[s] = self.interleaved_at(s, true);
        Ok(())
    }

    /// The first robot whose parameters changed since they were prepared (see
    /// [`System::prepare`]), if any.
    pub fn stale_params(&self) -> Option<usize> {
        (0..self.robots.len()).find(|&i| !self.prepared[i].starts_with(&self.robots[i].params))
    }

    /// Names of the state entries, as in `trajectory.csv`.
    pub fn state_names(&self) -> Vec<String> {
        let mut v: Vec<String> = ["platform_x", "platform_y", "platform_vx", "platform_vy"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        for (i, r) in self.robots.iter().enumerate() {
            for f in r.descriptor().state_names() {
                v.push(format!("r{i}_{f}"));
            }
        }
        v
    }

    /// Initial state: platform at rest at the origin, robots at their initial state.
    pub fn initial_state(&self) -> Vec<f64> {
        let mut y = vec![0.0; self.dim];
        if !matches!(self.platform, Platform::Fixed) {
            y[0] = self.platform_position0[0];
            y[1] = self.platform_position0[1];
            y[2] = self.platform_velocity0[0];
            y[3] = self.platform_velocity0[1];
        }
        for (i, r) in self.robots.iter().enumerate() {
            let o = self.offsets[i];
            y[o..o + r.initial.len()].copy_from_slice(&r.initial);
        }
        y
    }

    /// Overwrite prescribed coordinates and their rates in `y` with the gait values at `t`.
    pub fn apply_prescribed(&self, t: f64, y: &mut [f64]) {
        for (i, r) in self.robots.iter().enumerate() {
            let o = self.offsets[i];
            let nq = r.descriptor().coordinates.len();
            for p in &r.prescribed {
                let (a, ad, _) = p.gait.at(t);
                y[o + p.coordinate] = a;
                if let Some(k) = p.velocity {
                    y[o + nq + k] = ad;
                }
            }
        }
    }

    /// Make the chart velocities consistent with prescribed coordinates that are not chart
    /// velocities (a mode's `bordered` coordinates): their rate `S_j(q) u` must equal the gait's
    /// rate. The free chart velocities take the smallest correction (least squares) that does
    /// it. `S` comes from the model's reconstruction (`rates` at unit chart velocities), so
    /// nothing model-specific is assumed. Call after [`System::apply_prescribed`] at `t`.
    /// Returns one message per chart velocity it changed (robot, name, old and new value), for
    /// the run's notes: a user's initial value is never changed quietly.
    pub fn make_consistent(&self, t: f64, y: &mut [f64]) -> Vec<String> {
        let mut changed = Vec::new();
        for (i, r) in self.robots.iter().enumerate() {
            let d = r.descriptor();
            let mode = &d.modes[r.mode];
            let Some(Bordered { cols, rows, free }) = self.bordered(t, y, i) else {
                continue;
            };
            let (nq, nu) = (d.coordinates.len(), d.velocities.len());
            let o = self.offsets[i];
            let s = self.robot_state(t, y, i);
            let nb = rows.len();
            let a = nalgebra::DMatrix::from_fn(nb, free.len(), |b, c| cols[free[c]][rows[b].0]);
            let resid = nalgebra::DVector::from_fn(nb, |b, _| {
                let (j, rate) = rows[b];
                rate - (0..nu).map(|k| cols[k][j] * s.u()[k]).sum::<f64>()
            });
            // least-squares correction du = A^T (A A^T)^-1 resid
            let aat = &a * a.transpose();
            if let Some(z) = aat.lu().solve(&resid) {
                let du = a.transpose() * z;
                for (c, &k) in free.iter().enumerate() {
                    let old = y[o + nq + k];
                    y[o + nq + k] += du[c];
                    if du[c].abs() > 1e-12 * old.abs().max(1.0) {
                        changed.push(format!(
                            "robot {i}: initial `{}` set from {old} to {} so that the chart velocities agree with the gait of {} (least-squares correction)",
                            d.velocities[k].name,
                            y[o + nq + k],
                            mode.bordered
                                .iter()
                                .map(|&j| format!("`{}`", d.coordinates[j].name))
                                .collect::<Vec<_>>()
                                .join(", ")
                        ));
                    }
                }
            }
        }
        changed
    }

    /// Robot `i`'s bordered prescription at `(t, y)`: the reconstruction `S` at unit chart
    /// velocities, one column per chart velocity, the bordered coordinates with their gait
    /// rates, and the chart velocities no gait sets. `None` for a mode without bordered
    /// coordinates.
    fn bordered(&self, t: f64, y: &[f64], i: usize) -> Option<Bordered> {
        let r = &self.robots[i];
        let d = r.descriptor();
        let mode = &d.modes[r.mode];
        if mode.bordered.is_empty() {
            return None;
        }
        let (nq, nu) = (d.coordinates.len(), d.velocities.len());
        let s = self.robot_state(t, y, i);
        let free: Vec<usize> = (0..nu).filter(|k| !mode.velocities.contains(k)).collect();
        // columns of S: the reconstruction at unit chart velocities
        let mut cols = vec![[0.0; MAX_Q]; nu];
        for (k, col) in cols.iter_mut().enumerate() {
            let mut e = [0.0; MAX_U];
            e[k] = 1.0;
            let mut ud = [0.0; MAX_U];
            r.model.rates(
                r.mode,
                self.prepared(i),
                s.q(),
                &e[..nu],
                &[0.0; MAX_U][..nu],
                &[0.0; MAX_Q][..nq],
                [0.0; 2],
                [0.0; 2],
                &mut col[..nq],
                &mut ud[..nu],
            );
        }
        let rows = mode
            .bordered
            .iter()
            .map(|&j| {
                let rate = r
                    .prescribed
                    .iter()
                    .find(|p| p.coordinate == j)
                    .map(|p| p.gait.at(t).1)
                    .unwrap_or(0.0);
                (j, rate)
            })
            .collect();
        Some(Bordered { cols, rows, free })
    }

    /// How far robot `i`'s prescription is from a singular shape at `(t, y)`, scale-free:
    /// the smallest singular value of `A` (the bordered coordinates' rates per free chart
    /// velocity, which the run solves for those velocities) over the largest norm of a
    /// bordered coordinate's row of `S`. 0 where the constraints do not fix the free chart
    /// velocities from the gait (the three-link snake with both joints in phase); `None` for a
    /// mode without bordered coordinates, whose chart's regularity is the model's
    /// `regularity` kernel.
    pub fn mode_regularity(&self, t: f64, y: &[f64], i: usize) -> Option<f64> {
        let Bordered { cols, rows, free } = self.bordered(t, y, i)?;
        let nu = cols.len();
        let a = nalgebra::DMatrix::from_fn(rows.len(), free.len(), |b, c| cols[free[c]][rows[b].0]);
        let scale = rows
            .iter()
            .map(|&(j, _)| (0..nu).map(|k| cols[k][j].powi(2)).sum::<f64>().sqrt())
            .fold(0.0, f64::max);
        let smin = a
            .singular_values()
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        Some(if scale > 0.0 && smin.is_finite() {
            smin / scale
        } else {
            0.0
        })
    }

    /// Robot `i`'s state; prescribed coordinates take their exact value at `t`, actuated ones
    /// an acceleration of 0 (see [`System::robot_state_with`]).
    pub fn robot_state(&self, t: f64, y: &[f64], i: usize) -> RobotState {
        self.robot_state_with(t, y, i, &[])
    }

    /// Robot `i`'s state with the joint inputs `joint` (one per [`System::inputs`] entry;
    /// missing ones are 0) as the accelerations of its actuated coordinates.
    pub fn robot_state_with(&self, t: f64, y: &[f64], i: usize, joint: &[f64]) -> RobotState {
        let mut s = RobotState::empty();
        self.robot_state_into(t, y, i, joint, &mut s);
        s
    }

    /// Robot `i`'s coordinates at `t` into `q` (its prescribed ones from their gaits), the
    /// same values as [`System::robot_state`]'s `q()` without its velocities and
    /// accelerations; returns how many there are. For checks after each step that need only
    /// the coordinates (the chart's regularity).
    pub fn robot_q_into(&self, t: f64, y: &[f64], i: usize, q: &mut [f64; MAX_Q]) -> usize {
        let (nq, _) = self.sizes[i];
        let o = self.offsets[i];
        copy_few(&mut q[..nq], &y[o..o + nq]);
        for p in &self.robots[i].prescribed {
            q[p.coordinate] = p.gait.at(t).0;
        }
        nq
    }

    /// [`System::robot_state_with`] into a caller's buffer (reused across robots: only the
    /// robot's own entries are written, and they are all written).
    pub fn robot_state_into(&self, t: f64, y: &[f64], i: usize, joint: &[f64], s: &mut RobotState) {
        self.robot_state_from_y(y, i, s);
        for p in &self.robots[i].prescribed {
            p.set(s, p.gait.at(t));
        }
        self.robot_state_inputs(i, joint, s);
    }

    /// [`System::robot_state_into`] for the batch of robots `i .. i + k` (2 to `LANES`, each
    /// with the model, mode and gaits of robot `i`, as `batch_len` says) into the lanes of `s`,
    /// the last robot repeated in lanes beyond `k` (their results are not used); their gaits'
    /// sines and cosines taken at once ([`Gait::rows_at`]): lane by lane the same states.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn lane_states_into(
        &self,
        nq: usize,
        nu: usize,
        t: f64,
        y: &[f64],
        i: usize,
        k: usize,
        joint: &[f64],
        s: &mut LaneState,
    ) {
        let last = |l: usize| i + l.min(k - 1);
        for l in 0..LANES {
            let o = self.offsets[last(l)];
            let x = &y[o..o + nq + nu];
            for (d, &v) in s.q[..nq].iter_mut().zip(&x[..nq]) {
                d[l] = v;
            }
            for (d, &v) in s.u[..nu].iter_mut().zip(&x[nq..]) {
                d[l] = v;
            }
        }
        for d in &mut s.qdd[..nq] {
            *d = [0.0; LANES];
        }
        for d in &mut s.ud[..nu] {
            *d = [0.0; LANES];
        }
        for g in 0..self.robots[i].prescribed.len() {
            let p: [&Prescribed; LANES] =
                std::array::from_fn(|l| &self.robots[last(l)].prescribed[g]);
            let (a, ad, add) = Gait::rows_at(std::array::from_fn(|l| &p[l].gait), t);
            let (c, vk) = (p[0].coordinate, p[0].velocity);
            if p.iter().all(|x| x.coordinate == c && x.velocity == vk) {
                // one row per entry (the usual case: like robots list their gaits alike)
                s.q[c] = a;
                s.qdd[c] = add;
                if let Some(vk) = vk {
                    s.u[vk] = ad;
                    s.ud[vk] = add;
                }
            } else {
                for (l, p) in p.iter().enumerate() {
                    s.q[p.coordinate][l] = a[l];
                    s.qdd[p.coordinate][l] = add[l];
                    if let Some(vk) = p.velocity {
                        s.u[vk][l] = ad[l];
                        s.ud[vk][l] = add[l];
                    }
                }
            }
        }
        if !joint.is_empty() {
            for l in 0..LANES {
                let r = last(l);
                if self.robots[r].actuated.is_empty() {
                    continue;
                }
                for (j, &(ri, kk)) in self.inputs.iter().enumerate() {
                    if ri == r {
                        s.ud[kk][l] = joint.get(j).copied().unwrap_or(0.0);
                    }
                }
            }
        }
    }

    /// Robot `i`'s coordinates and chart velocities from `y`, its prescribed accelerations 0.
    #[inline(always)]
    fn robot_state_from_y(&self, y: &[f64], i: usize, s: &mut RobotState) {
        let (nq, nu) = self.sizes[i];
        let o = self.offsets[i];
        s.nq = nq;
        s.nu = nu;
        copy_short(&mut s.q, &y[o..o + nq], &mut s.qdd);
        copy_short(&mut s.u, &y[o + nq..o + nq + nu], &mut s.ud);
    }

    /// Robot `i`'s joint inputs into its state's chart accelerations.
    #[inline(always)]
    fn robot_state_inputs(&self, i: usize, joint: &[f64], s: &mut RobotState) {
        let r = &self.robots[i];
        if !r.actuated.is_empty() && !joint.is_empty() {
            for (j, &(ri, k)) in self.inputs.iter().enumerate() {
                if ri == i {
                    s.ud[k] = joint.get(j).copied().unwrap_or(0.0);
                }
            }
        }
    }

    /// Rates of robot `i` on a platform with given velocity and acceleration: `(qdot, udot)`.
    pub fn robot_rates_given(
        &self,
        s: &RobotState,
        i: usize,
        vel: [f64; 2],
        acc: [f64; 2],
    ) -> ([f64; MAX_Q], [f64; MAX_U]) {
        let r = &self.robots[i];
        let mut qd = [0.0; MAX_Q];
        let mut ud = s.ud;
        r.model.rates(
            r.mode,
            self.prepared(i),
            s.q(),
            s.u(),
            s.ud(),
            s.qdd(),
            vel,
            acc,
            &mut qd[..s.nq],
            &mut ud[..s.nu],
        );
        (qd, ud)
    }

    /// Robot `i`'s state at `t`, `y` into `ev`, and its fused heading step where its model has
    /// one, its joints are all free and the platform is driven (`ev.fused`). A heading law
    /// reads it; [`System::rhs_with_step`] then reuses its rates instead of calling the
    /// model's accelerations kernel again.
    pub fn step_eval_into(&self, t: f64, y: &[f64], i: usize, ev: &mut StepEval) {
        self.robot_state_into(t, y, i, &[], &mut ev.state);
        ev.robot = i;
        let r = &self.robots[i];
        let mode = &r.model.descriptor().modes[r.mode];
        ev.fused = self.platform == Platform::Driven
            && mode.coordinates.is_empty()
            && mode.bordered.is_empty()
            && r.model.heading_step(
                self.prepared(i),
                ev.state.q(),
                ev.state.u(),
                self.platform_velocity(y),
                &mut ev.step,
            );
    }

    /// Coupling terms of robot `i` at platform velocity `vel`.
    pub fn coupling(&self, s: &RobotState, i: usize, vel: [f64; 2]) -> Coupling {
        let r = &self.robots[i];
        r.model
            .coupling(r.mode, self.prepared(i), s.q(), s.u(), s.ud(), s.qdd(), vel)
            .expect("System::try_new checked that a coupling kernel exists")
    }

    /// Right-hand side. `control` is the platform acceleration for a driven platform
    /// (ignored otherwise). Returns the platform acceleration used.
    pub fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64], control: [f64; 2]) -> PlatformMotion {
        self.rhs_with(t, y, dy, control, &[])
    }

    /// Right-hand side with joint inputs: `joint[j]` is the acceleration of actuated
    /// coordinate [`System::inputs`]`[j]` (missing ones are 0).
    pub fn rhs_with(
        &self,
        t: f64,
        y: &[f64],
        dy: &mut [f64],
        control: [f64; 2],
        joint: &[f64],
    ) -> PlatformMotion {
        self.rhs_with_step(t, y, dy, control, joint, None)
    }

    /// [`System::rhs_with`], reusing `step` (evaluated by [`System::step_eval_into`] at the
    /// same `t` and `y`) for its robot where it is fused: that robot's rates are
    /// `udot0 + udot_da a` and `qdot` from it, not another call of its accelerations kernel.
    pub fn rhs_with_step(
        &self,
        t: f64,
        y: &[f64],
        dy: &mut [f64],
        control: [f64; 2],
        joint: &[f64],
        step: Option<&StepEval>,
    ) -> PlatformMotion {
        self.rhs_with_scratch(t, y, dy, control, joint, step, None)
    }

    /// [`System::rhs_with_step`] with the caller's `scratch` for a free platform's robots
    /// (`None`: a per-thread one); the same results bit for bit.
    #[allow(clippy::too_many_arguments)]
    pub fn rhs_with_scratch(
        &self,
        t: f64,
        y: &[f64],
        dy: &mut [f64],
        control: [f64; 2],
        joint: &[f64],
        step: Option<&StepEval>,
        scratch: Option<&mut RhsScratch>,
    ) -> PlatformMotion {
        let vel = [y[2], y[3]];
        dy[0] = vel[0];
        dy[1] = vel[1];
        // a robot's state, made only for a robot the step does not cover
        let mut state: Option<RobotState> = None;
        let accel = match self.platform {
            Platform::Fixed | Platform::Driven => {
                let (vel, acc) = if self.platform == Platform::Fixed {
                    dy[0] = 0.0;
                    dy[1] = 0.0;
                    ([0.0; 2], [0.0; 2])
                } else {
                    (vel, control)
                };
                for i in 0..self.robots.len() {
                    let o = self.offsets[i];
                    if let Some(ev) = step.filter(|e| e.fused && e.robot == i) {
                        let (nq, nu) = self.sizes[i];
                        let (qd, ud) = dy[o..o + nq + nu].split_at_mut(nq);
                        qd.copy_from_slice(&ev.step.qdot[..nq]);
                        for ((d, u0), g) in ud.iter_mut().zip(&ev.step.udot0).zip(&ev.step.udot_da)
                        {
                            *d = u0 + g[0] * acc[0] + g[1] * acc[1];
                        }
                        continue;
                    }
                    let s = state.get_or_insert_with(RobotState::empty);
                    self.robot_state_into(t, y, i, joint, s);
                    let r = &self.robots[i];
                    let (nq, nu) = (s.nq, s.nu);
                    let (qd, ud) = dy[o..o + nq + nu].split_at_mut(nq);
                    // prescribed accelerations in place; the model writes the free ones
                    ud.copy_from_slice(&s.ud[..nu]);
                    r.model.rates(
                        r.mode,
                        self.prepared(i),
                        s.q(),
                        s.u(),
                        s.ud(),
                        s.qdd(),
                        vel,
                        acc,
                        qd,
                        ud,
                    );
                }
                acc
            }
            Platform::Free { mass } => {
                // d/dt (M V + sum_i p_i) = 0 with dp_i/dt = dp0_i + G_i A:
                // (M I + sum G_i) A = -sum dp0_i. First pass: each robot's rates at A = 0 go
                // straight into dy, its slopes in A into a scratch buffer; then A; then the
                // second pass adds slopes times A. Robots' states are contiguous in dy.
                let n = self.robots.len();
                let solve = |g: [[f64; 2]; 2], f: [f64; 2]| {
                    let det = g[0][0] * g[1][1] - g[0][1] * g[1][0];
                    [
                        (f[0] * g[1][1] - g[0][1] * f[1]) / det,
                        (g[0][0] * f[1] - g[1][0] * f[0]) / det,
                    ]
                };
                let body = &mut dy[PLATFORM_DOF..];
                if n < self.parallel_min {
                    // one chunk, the scratch the caller's or kept per thread between calls: no
                    // allocation
                    let mut one = |scratch: &mut FreeScratch| {
                        let (g, f) = self.free_first_pass(t, y, joint, vel, 0..n, body, scratch);
                        let acc = solve([[mass + g[0][0], g[0][1]], [g[1][0], mass + g[1][1]]], f);
                        System::free_second_pass(body, &scratch.slopes, acc);
                        acc
                    };
                    match scratch {
                        Some(s) => one(&mut s.0),
                        None => {
                            SCRATCH.with_borrow_mut(|s| one(s.get_or_insert_with(FreeScratch::new)))
                        }
                    }
                } else {
                    use rayon::prelude::*;
                    // chunks of robots with their disjoint pieces of dy
                    let per = n.div_ceil(4 * rayon::current_num_threads()).max(1);
                    let mut chunks = Vec::with_capacity(n.div_ceil(per));
                    let mut pool =
                        std::mem::take(&mut *self.pool.0.lock().unwrap_or_else(|e| e.into_inner()));
                    let mut rest = body;
                    let mut a = 0;
                    while a < n {
                        let b = (a + per).min(n);
                        let end = if b < n { self.offsets[b] } else { self.dim };
                        let (piece, tail) = rest.split_at_mut(end - self.offsets[a]);
                        chunks.push((a..b, piece, pool.pop().unwrap_or_else(FreeScratch::new)));
                        rest = tail;
                        a = b;
                    }
                    let (g, f) = chunks
                        .par_iter_mut()
                        .map(|(range, piece, scratch)| {
                            self.free_first_pass(t, y, joint, vel, range.clone(), piece, scratch)
                        })
                        .reduce(
                            || ([[0.0; 2]; 2], [0.0; 2]),
                            |x, z| {
                                (
                                    [
                                        [x.0[0][0] + z.0[0][0], x.0[0][1] + z.0[0][1]],
                                        [x.0[1][0] + z.0[1][0], x.0[1][1] + z.0[1][1]],
                                    ],
                                    [x.1[0] + z.1[0], x.1[1] + z.1[1]],
                                )
                            },
                        );
                    let acc = solve([[mass + g[0][0], g[0][1]], [g[1][0], mass + g[1][1]]], f);
                    chunks.par_iter_mut().for_each(|(_, piece, scratch)| {
                        System::free_second_pass(piece, &scratch.slopes, acc);
                    });
                    // back in the order they were taken, so each chunk gets its own next time
                    pool.extend(chunks.into_iter().rev().map(|c| c.2));
                    *self.pool.0.lock().unwrap_or_else(|e| e.into_inner()) = pool;
                    acc
                }
            }
        };
        dy[2] = accel[0];
        dy[3] = accel[1];
        PlatformMotion { accel }
    }

    /// First pass of the free-platform right-hand side over robots `range`, whose state
    /// derivatives start at `piece[0]`: rates at zero platform acceleration into `piece`, their
    /// slopes in it into the scratch's `slopes` (the same layout). Returns this chunk's `sum G_i` and `-sum dp0_i`.
    #[allow(clippy::too_many_arguments)]
    fn free_first_pass(
        &self,
        t: f64,
        y: &[f64],
        joint: &[f64],
        vel: [f64; 2],
        range: std::ops::Range<usize>,
        piece: &mut [f64],
        scratch: &mut FreeScratch,
    ) -> ([[f64; 2]; 2], [f64; 2]) {
        let FreeScratch {
            slopes,
            state,
            coupling,
            lane_state,
            lane_coupling,
        } = scratch;
        // every entry of the piece's length is written below (each belongs to one robot of
        // `range`); the buffer only grows
        if slopes.len() < piece.len() {
            slopes.resize(piece.len(), [0.0; 2]);
        }
        let slopes = &mut slopes[..piece.len()];
        let mut g = [[0.0; 2]; 2];
        let mut f = [0.0; 2];
        let base = self.offsets.get(range.start).copied().unwrap_or(self.dim);
        // robot i's coupling terms into the sums, its rates and slopes into the piece
        #[inline(always)]
        #[allow(clippy::too_many_arguments)]
        fn add(
            (nq, nu): (usize, usize),
            o: usize,
            c: &Coupling,
            f: &mut [f64; 2],
            g: &mut [[f64; 2]; 2],
            piece: &mut [f64],
            slopes: &mut [[f64; 2]],
        ) {
            for (a, (fa, ga)) in f.iter_mut().zip(g.iter_mut()).enumerate() {
                *fa -= c.dp0[a];
                ga[0] += c.dp_da[a][0];
                ga[1] += c.dp_da[a][1];
            }
            copy_few(&mut piece[o..o + nq], &c.qdot[..nq]);
            copy_few(&mut piece[o + nq..o + nq + nu], &c.udot0[..nu]);
            copy_few(&mut slopes[o..o + nq], &[[0.0; 2]; MAX_Q][..nq]);
            copy_few(&mut slopes[o + nq..o + nq + nu], &c.udot_da[..nu]);
        }
        let at = |i: usize| (self.sizes[i], self.offsets[i] - base);
        let mut i = range.start;
        while i < range.end {
            // 2 to LANES robots of one model in one mode: one batched kernel call (with fewer
            // than LANES, the last robot fills the other lanes, whose results are dropped: the
            // batched kernel costs less than two scalar ones)
            let k = self.batch_len[i].min(range.end - i);
            if self.lanes && k >= 2 && crate::model::lanes::batched() {
                let (nq, nu) = self.sizes[i];
                let batch = Batch {
                    t,
                    y,
                    i,
                    joint,
                    vel,
                    base,
                };
                let sums = (&mut f, &mut g);
                let out = (&mut *piece, &mut *slopes);
                let scratch = (&mut *lane_state, &mut *lane_coupling);
                let batch = &batch;
                // a generated model's sizes as constants (and k for a full batch), so that the
                // loops over a robot's entries and over the lanes unroll
                macro_rules! dispatch {
                    (; $(($q:literal, $u:literal)),*) => {
                        match (nq, nu) {
                            $(($q, $u) => match k {
                                LANES => self.batch_pass($q, $u, LANES, batch, scratch, sums, out),
                                // a school of two, or a pair left over
                                2 => self.batch_pass($q, $u, 2, batch, scratch, sums, out),
                                _ => self.batch_pass($q, $u, k, batch, scratch, sums, out),
                            },)*
                            _ => self.batch_pass(nq, nu, k, batch, scratch, sums, out),
                        }
                    };
                }
                crate::model::batch_sizes!(dispatch!());
                i += k;
            } else {
                self.robot_state_into(t, y, i, joint, state);
                let r = &self.robots[i];
                let ok = r.model.coupling_into(
                    r.mode,
                    self.prepared(i),
                    state.q(),
                    state.u(),
                    state.ud(),
                    state.qdd(),
                    vel,
                    coupling,
                );
                debug_assert!(ok, "System::try_new checked that a coupling kernel exists");
                let (n, o) = at(i);
                add(n, o, coupling, &mut f, &mut g, piece, slopes);
                i += 1;
            }
        }
        (g, f)
    }

    /// One batch of the first pass ([`System::free_first_pass`]): robots `b.i .. b.i + k` (2 to
    /// `LANES` of one model and mode, each with `nq` coordinates and `nu` chart velocities)
    /// through the batched coupling kernel, their rates and slopes into the piece and their
    /// terms into the sums, robot by robot in order (the sums of the scalar path).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn batch_pass(
        &self,
        nq: usize,
        nu: usize,
        k: usize,
        b: &Batch<'_>,
        (ls, lc): (&mut LaneState, &mut LaneCoupling),
        (f, g): (&mut [f64; 2], &mut [[f64; 2]; 2]),
        (piece, slopes): (&mut [f64], &mut [[f64; 2]]),
    ) {
        let i = b.i;
        self.lane_states_into(nq, nu, b.t, b.y, i, k, b.joint, ls);
        let r = &self.robots[i];
        // the batch's interleaved prepared slices where this batch is the one they were made
        // for (a parallel chunk's end can cut it short), else each lane's slice
        let interleaved = &self.interleaved[i];
        debug_assert!(
            (i..i + k).all(|j| self.prepared[j].starts_with(&self.robots[j].params)),
            "robots {i}..{}: parameters changed since System::prepare",
            i + k
        );
        let ok = (k == self.batch_len[i]
            && !interleaved.is_empty()
            && r.model
                .coupling_batch_interleaved(r.mode, interleaved, ls, b.vel, lc))
            || r.model.coupling_batch(
                r.mode,
                std::array::from_fn(|l| self.prepared(i + l.min(k - 1))),
                ls,
                b.vel,
                lc,
            );
        debug_assert!(ok, "System::try_new checked that a coupling kernel exists");
        let c = &*lc;
        for l in 0..k {
            let o = self.offsets[i + l] - b.base;
            for (a, (fa, ga)) in f.iter_mut().zip(g.iter_mut()).enumerate() {
                *fa -= c.dp0[a][l];
                ga[0] += c.dp_da[a][0][l];
                ga[1] += c.dp_da[a][1][l];
            }
            let (pq, pu) = piece[o..o + nq + nu].split_at_mut(nq);
            let (sq, su) = slopes[o..o + nq + nu].split_at_mut(nq);
            for ((d, sl), v) in pq.iter_mut().zip(sq).zip(&c.qdot[..nq]) {
                *d = v[l];
                *sl = [0.0; 2];
            }
            for (((d, sl), v), da) in pu
                .iter_mut()
                .zip(su)
                .zip(&c.udot0[..nu])
                .zip(&c.udot_da[..nu])
            {
                *d = v[l];
                *sl = [da[0][l], da[1][l]];
            }
        }
    }

    /// Second pass over a piece of the derivative (as [`System::free_first_pass`] left it): add
    /// each entry's slope times the platform acceleration `acc` (coordinates' slopes are 0).
    fn free_second_pass(piece: &mut [f64], slopes: &[[f64; 2]], acc: [f64; 2]) {
        #[inline(always)]
        fn pass(piece: &mut [f64], slopes: &[[f64; 2]], acc: [f64; 2]) {
            let slopes = &slopes[..piece.len()];
            // four entries at a time with the slopes' two columns apart (so that AVX takes
            // them four to an instruction), then the rest; each entry's operations as one
            let mut vs = piece.chunks_exact_mut(4);
            let mut ss = slopes.chunks_exact(4);
            for (v, sl) in (&mut vs).zip(&mut ss) {
                let sx: [f64; 4] = std::array::from_fn(|l| sl[l][0]);
                let sy: [f64; 4] = std::array::from_fn(|l| sl[l][1]);
                for l in 0..4 {
                    v[l] += sx[l] * acc[0] + sy[l] * acc[1];
                }
            }
            for (v, sl) in vs.into_remainder().iter_mut().zip(ss.remainder()) {
                *v += sl[0] * acc[0] + sl[1] * acc[1];
            }
        }
        /// [`pass`] compiled for AVX: four entries per instruction, the same operations per
        /// entry (no fused multiply-add), so the same bits.
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx")]
        fn pass_wide(piece: &mut [f64], slopes: &[[f64; 2]], acc: [f64; 2]) {
            pass(piece, slopes, acc)
        }
        #[cfg(target_arch = "x86_64")]
        if crate::model::lanes::wide() {
            // SAFETY: `wide()` is true only where the processor has AVX
            return unsafe { pass_wide(piece, slopes, acc) };
        }
        pass(piece, slopes, acc)
    }

    /// Total linear momentum of platform and robots [kg m/s] (inertial frame).
    pub fn momentum(&self, t: f64, y: &[f64]) -> [f64; 2] {
        let vel = self.platform_velocity(y);
        let m = match self.platform {
            Platform::Free { mass } => mass,
            _ => 0.0,
        };
        let mut p = [m * vel[0], m * vel[1]];
        for i in 0..self.robots.len() {
            let s = self.robot_state(t, y, i);
            let r = &self.robots[i];
            if let Some(c) =
                r.model
                    .coupling(r.mode, self.prepared(i), s.q(), s.u(), s.ud(), s.qdd(), vel)
            {
                p[0] += c.momentum[0];
                p[1] += c.momentum[1];
            }
        }
        p
    }

    /// Platform velocity as the robots feel it.
    pub fn platform_velocity(&self, y: &[f64]) -> [f64; 2] {
        match self.platform {
            Platform::Fixed => [0.0, 0.0],
            _ => [y[2], y[3]],
        }
    }

    /// Reconstructed coordinate velocities of robot `i` (they do not depend on the platform
    /// acceleration).
    pub fn robot_qdot(&self, t: f64, y: &[f64], i: usize) -> [f64; MAX_Q] {
        let s = self.robot_state(t, y, i);
        let vel = self.platform_velocity(y);
        self.robot_rates_given(&s, i, vel, [0.0; 2]).0
    }

    /// Total energy: kinetic (inertial frame) of robots and platform plus potential energy \[J\];
    /// `None` if a robot's model has no energy kernel.
    pub fn energy(&self, t: f64, y: &[f64]) -> Option<f64> {
        let vel = self.platform_velocity(y);
        let mut e = match self.platform {
            Platform::Free { mass } => 0.5 * mass * (vel[0] * vel[0] + vel[1] * vel[1]),
            _ => 0.0,
        };
        for i in 0..self.robots.len() {
            let (k, p) = self.robot_energy(t, y, i)?;
            e += k + p;
        }
        Some(e)
    }

    /// Robot `i`'s `(kinetic, potential)` energy.
    pub fn robot_energy(&self, t: f64, y: &[f64], i: usize) -> Option<(f64, f64)> {
        let vel = self.platform_velocity(y);
        let s = self.robot_state(t, y, i);
        let qd = self.robot_qdot(t, y, i);
        let r = &self.robots[i];
        r.model.energy(&r.params, s.q(), &qd[..s.nq], vel)
    }

    /// Largest constraint residual (lateral wheel velocity) over all robots.
    pub fn constraint_residual(&self, t: f64, y: &[f64]) -> f64 {
        let mut worst: f64 = 0.0;
        let mut out = [0.0; MAX_Q];
        for i in 0..self.robots.len() {
            let s = self.robot_state(t, y, i);
            let qd = self.robot_qdot(t, y, i);
            let r = &self.robots[i];
            if r.model.residuals(&r.params, s.q(), &qd[..s.nq], &mut out) {
                for v in &out[..r.descriptor().constraints.len()] {
                    worst = worst.max(v.abs());
                }
            }
        }
        worst
    }

    /// The robot whose runtime chart is closest to singular: `(robot, det)` with the smallest
    /// |det| (generated `regularity` kernel).
    pub fn regularity(&self, t: f64, y: &[f64]) -> (usize, f64) {
        let mut worst = (0, f64::INFINITY);
        for i in 0..self.robots.len() {
            let s = self.robot_state(t, y, i);
            let r = &self.robots[i];
            let det = r.model.regularity(self.prepared(i), s.q());
            let no_worse = det.abs() >= worst.1.abs();
            if !no_worse {
                worst = (i, det);
            }
        }
        worst
    }

    /// Robot `i`'s reference point (the model's `position` coordinates).
    pub fn position(&self, y: &[f64], i: usize) -> [f64; 2] {
        let d = self.descriptor(i);
        let o = self.offsets[i];
        [y[o + d.position[0]], y[o + d.position[1]]]
    }

    /// Robot `i`'s drawn points at state `y`, relative to the platform.
    pub fn points(&self, t: f64, y: &[f64], i: usize) -> Vec<(f64, f64)> {
        let s = self.robot_state(t, y, i);
        let r = &self.robots[i];
        let n = r.descriptor().points.len();
        let mut out = vec![0.0; 2 * n];
        if !r.model.draw(&r.params, s.q(), &mut out) {
            return Vec::new();
        }
        out.chunks(2).map(|c| (c[0], c[1])).collect()
    }
}

#[cfg(test)]
mod tests {
    //! Claims: a parameter outside its model file's range is refused and leaves the robot as
    //! it was; `mode_regularity` is `None` without bordered coordinates, 0 on the three-link
    //! snake's singular line `a1 = a2` (equal links) and of order 1 away from it; after
    //! `make_consistent` the bordered coordinate's rate `S_j(q) u` equals its gait's rate. The
    //! correction solves a linear system exactly (least squares with full row rank), so the
    //! residual is rounding only: we allow 1e-12 relative to the rate's scale.
    use super::*;

    fn three_link() -> &'static dyn Model {
        crate::model::find("three_link").expect("model/three_link.toml has a [runtime]")
    }

    fn gait(phase: f64) -> Gait {
        Gait {
            amplitude: 0.5,
            frequency: 1.0,
            phase,
            offset: 0.0,
            fourier: None,
        }
    }

    #[test]
    fn a_parameter_outside_its_range_is_refused() {
        let mut r = Robot::new(three_link()).unwrap();
        let before = r.param("m1").unwrap();
        let e = r.set_param("m1", -2.0).unwrap_err();
        assert!(
            matches!(e, SystemError::ParamRange { name: "m1", .. }),
            "{e}"
        );
        assert!(e.to_string().contains("positive = true"), "{e}");
        assert_eq!(r.param("m1"), Some(before));
        r.set_param("J1", 0.0).expect("an inertia may be 0");
        r.params[0] = -1.0;
        assert!(r.check_params().is_err());
    }

    #[test]
    fn mode_regularity_vanishes_on_the_snakes_singular_line() {
        let free =
            System::try_new(Platform::Fixed, vec![Robot::new(three_link()).unwrap()]).unwrap();
        let y = free.initial_state();
        assert_eq!(free.mode_regularity(0.0, &y, 0), None);
        let snake = |phase: f64| {
            let mut r = Robot::new(three_link()).unwrap();
            r.prescribe("a1", gait(0.0)).unwrap();
            r.prescribe("a2", gait(phase)).unwrap();
            System::try_new(Platform::Fixed, vec![r]).unwrap()
        };
        let s = snake(0.0);
        let reg = s.mode_regularity(0.0, &s.initial_state(), 0).unwrap();
        assert!(reg < 1e-12, "{reg}");
        let s = snake(std::f64::consts::FRAC_PI_2);
        let reg = s.mode_regularity(0.0, &s.initial_state(), 0).unwrap();
        assert!(reg > 1e-3 && reg.is_finite(), "{reg}");
    }

    #[test]
    fn make_consistent_matches_the_bordered_gait_rate() {
        let mut r = Robot::new(three_link()).unwrap();
        r.prescribe("a1", gait(0.0)).unwrap();
        r.prescribe("a2", gait(std::f64::consts::FRAC_PI_2))
            .unwrap();
        let sys = System::try_new(Platform::Fixed, vec![r]).unwrap();
        let t = 0.3;
        let mut y = sys.initial_state();
        sys.apply_prescribed(t, &mut y);
        sys.make_consistent(t, &mut y);
        let Bordered { cols, rows, .. } = sys.bordered(t, &y, 0).expect("a2 is bordered");
        let s = sys.robot_state(t, &y, 0);
        for (j, rate) in rows {
            let got: f64 = (0..cols.len()).map(|k| cols[k][j] * s.u()[k]).sum();
            assert!(
                (got - rate).abs() <= 1e-12 * rate.abs().max(1.0),
                "{got} vs {rate}"
            );
        }
    }

    /// The second pass of the free platform, four entries at a time with the rest after them,
    /// with and without AVX: each entry is `v + (sx ax + sy ay)`, the scalar formula, bit for
    /// bit, for every length up to three blocks and a remainder (signed zeros included).
    #[test]
    fn the_second_pass_is_the_scalar_formula_bit_for_bit() {
        let acc = [0.37, -1.9];
        for wide in [false, true] {
            if crate::model::lanes::set_wide(wide) != wide {
                continue;
            }
            for n in 0..=15 {
                let v0: Vec<f64> = (0..n)
                    .map(|i| {
                        if i % 5 == 0 {
                            -0.0
                        } else {
                            0.1 * i as f64 - 0.7
                        }
                    })
                    .collect();
                let slopes: Vec<[f64; 2]> = (0..n)
                    .map(|i| match i % 3 {
                        0 => [0.0, 0.0],
                        1 => [1.3 / (i as f64), -0.2],
                        _ => [-0.04 * i as f64, 2.5],
                    })
                    .collect();
                let mut got = v0.clone();
                System::free_second_pass(&mut got, &slopes, acc);
                for i in 0..n {
                    let want = v0[i] + (slopes[i][0] * acc[0] + slopes[i][1] * acc[1]);
                    assert_eq!(
                        got[i].to_bits(),
                        want.to_bits(),
                        "n = {n}, entry {i}, wide {wide}"
                    );
                }
            }
        }
        crate::model::lanes::set_wide(true);
    }

    /// A caller's scratch gives the per-thread scratch's right-hand side bit for bit, shared by
    /// systems of different sizes (its buffers only grow, and every entry read is written
    /// first in the same call).
    #[test]
    fn a_callers_scratch_gives_the_same_right_hand_side() {
        let two_link = crate::model::find("two_link").expect("the two-link robot is generated");
        let school = |n: usize| {
            let robots = (0..n)
                .map(|i| {
                    let mut r = Robot::new(two_link).unwrap();
                    r.set_initial("theta", 0.3 * i as f64).unwrap();
                    r.set_initial("alpha", 0.2 - 0.1 * i as f64).unwrap();
                    r.prescribe("alpha", gait(0.4 * i as f64)).unwrap();
                    r
                })
                .collect();
            System::try_new(Platform::Free { mass: 2.0 }, robots).unwrap()
        };
        let mut scratch = RhsScratch::default();
        for n in [5, 2, 7] {
            let sys = school(n);
            let mut y = sys.initial_state();
            sys.apply_prescribed(0.6, &mut y);
            y[2] = 0.15;
            y[3] = -0.05;
            let (mut a, mut b) = (vec![0.0; y.len()], vec![0.0; y.len()]);
            let ma = sys.rhs_with_step(0.6, &y, &mut a, [0.0; 2], &[], None);
            let mb = sys.rhs_with_scratch(0.6, &y, &mut b, [0.0; 2], &[], None, Some(&mut scratch));
            assert_eq!(
                format!("{a:?} {ma:?}"),
                format!("{b:?} {mb:?}"),
                "{n} robots"
            );
            assert!(
                a.iter().skip(4).any(|v| *v != 0.0),
                "{n} robots: a moving school"
            );
        }
    }

    /// The walk over robots takes each run of like robots as one batch (a run is at most
    /// `LANES` long and restarts after it) and steps over single robots; `batch_len` counts to
    /// the end of each batch, and only batches' first robots are starts.
    #[test]
    fn batches_follow_one_walk_from_robot_zero() {
        // like_run of: four like robots, two like ones, one alone, three like ones
        let like_run = [4, 3, 2, 1, 2, 1, 1, 3, 2, 1];
        let len = batch_lengths(&like_run);
        assert_eq!(len, [4, 3, 2, 1, 2, 1, 1, 3, 2, 1]);
        let starts: Vec<usize> = (0..len.len()).filter(|&i| batch_starts(&len)[i]).collect();
        assert_eq!(starts, [0, 4, 6, 7]);
        // a run longer than LANES is cut where like_run says
        assert_eq!(batch_lengths(&[4, 4, 3, 2, 1]), [4, 3, 2, 1, 1]);
        assert_eq!(batch_lengths(&[]), Vec::<usize>::new());
    }
}
