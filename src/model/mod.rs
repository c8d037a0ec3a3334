//! The runtime's view of a model: a generated [`Descriptor`] (names, units, parameters, modes,
//! what to draw) and the [`Model`] trait, which every generated module implements from its
//! model file's `[runtime]` section. Everything above this layer (the system, the driver, the
//! controllers, the outputs, the figures) is written against this trait, so that a model written
//! only in `model/` runs from a scenario file.
//!
//! The one import that runs up from here: the registry ([`all`], [`DEFAULT_MODEL`],
//! `batch_sizes!`) reads `crate::generated`, the build's output, which is written against this
//! module's types. The generated modules are the models; this module is where the rest of the
//! crate finds them, so nothing else names `crate::generated`.
//!
//! Slices are passed explicitly: `p` holds the parameters in [`Descriptor::params`] order,
//! `q` the coordinates, `u` the runtime chart's velocities, `ud` the prescribed chart
//! accelerations (indexed by chart velocity; entries of free velocities are ignored), `qdd` the
//! prescribed accelerations of coordinates whose velocity is not a chart velocity (indexed by
//! coordinate; other entries are ignored).

pub mod lanes;
pub(crate) mod trig;
pub use lanes::{IntoLanes, LaneOps, Lanes, Wide, LANES};

/// `(sin x, cos x)` of an `f64` or of a batch ([`LaneOps`]): what the generated kernels call for each angle
/// (`trig::sin_cos`; the batched form is bit for bit the scalar one per lane).
#[inline(always)]
pub fn sin_cos<T: SinCos>(x: T) -> (T, T) {
    x.sin_cos_pair()
}

/// A value whose sine and cosine [`sin_cos`] takes.
pub trait SinCos: Sized {
    fn sin_cos_pair(self) -> (Self, Self);
}
impl SinCos for f64 {
    #[inline(always)]
    fn sin_cos_pair(self) -> (f64, f64) {
        trig::sin_cos(self)
    }
}

/// Most coordinates a model may have (the size of the stack buffers the runtime uses).
pub const MAX_Q: usize = 24;
/// Most chart velocities a model may have.
pub const MAX_U: usize = 24;
/// Most points a model may draw.
pub const MAX_POINTS: usize = 64;

/// A named quantity.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Quantity {
    pub name: &'static str,
    pub unit: &'static str,
    pub doc: &'static str,
}

/// A model parameter.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct ParamInfo {
    pub name: &'static str,
    pub doc: &'static str,
    pub unit: &'static str,
    pub typical: f64,
    /// The admissible range the model file declares: `min <= value <= max` (infinite where
    /// it declares none) ...
    pub min: f64,
    pub max: f64,
    /// ... and `value > 0` where it says `positive = true`.
    pub positive: bool,
}

impl ParamInfo {
    /// `Err` with the range, in the model file's terms, if `value` lies outside it (NaN does).
    pub fn check(&self, value: f64) -> Result<(), OutOfRange> {
        let ok = value >= self.min && value <= self.max && (!self.positive || value > 0.0);
        if ok {
            return Ok(());
        }
        Err(OutOfRange {
            value,
            min: self.min,
            max: self.max,
            positive: self.positive,
        })
    }
}

/// A parameter value outside the range its model file declares.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub struct OutOfRange {
    pub value: f64,
    pub min: f64,
    pub max: f64,
    pub positive: bool,
}

impl std::fmt::Display for OutOfRange {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut parts = Vec::new();
        if self.positive {
            parts.push("positive = true".to_string());
        }
        if self.min > f64::NEG_INFINITY {
            parts.push(format!("min = {}", self.min));
        }
        if self.max < f64::INFINITY {
            parts.push(format!("max = {}", self.max));
        }
        if parts.is_empty() {
            write!(f, "must be a number, got {}", self.value)
        } else {
            write!(
                f,
                "{} is outside the range the model declares ({})",
                self.value,
                parts.join(", ")
            )
        }
    }
}

/// A generated kernel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub struct KernelInfo {
    pub name: &'static str,
    pub kind: &'static str,
    pub doc: &'static str,
    /// Operations after CSE.
    pub ops: usize,
    /// Its inputs besides the parameters, in order (the state and input arguments).
    pub inputs: &'static [&'static str],
    /// Its outputs, in order.
    pub outputs: &'static [&'static str],
}

/// A joint mode: the coordinates that follow a prescribed gait.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub struct ModeInfo {
    /// Prescribed coordinates whose velocity is a chart velocity (indices into `coordinates`).
    pub coordinates: &'static [usize],
    /// Their chart velocities (indices into `velocities`).
    pub velocities: &'static [usize],
    /// Prescribed coordinates whose velocity is not a chart velocity: their acceleration is a
    /// kernel input (`qdd`), and the chart velocities are kept consistent with their rate
    /// (see `System::make_consistent`).
    pub bordered: &'static [usize],
    /// Whether this mode has a coupling kernel (a free platform needs one).
    pub coupling: bool,
}

/// What the heading controllers use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ControlInfo {
    /// Joint coordinate and its chart velocity.
    pub joint: usize,
    pub joint_velocity: usize,
    /// Forward-speed chart velocity.
    pub speed: usize,
}

/// Which parameters and coordinate the scenario shorthand `head`, `tail` and `joint` sets
/// (declared in the model file's `[runtime.shorthand]`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ShorthandInfo {
    /// Parameters (declaration-order indices): the head link's mass, length, inertia.
    pub head: [usize; 3],
    /// The tail link's mass, length, inertia.
    pub tail: [usize; 3],
    /// The joint spring's stiffness and damping.
    pub spring: [usize; 2],
    /// The joint coordinate.
    pub joint: usize,
    /// The joint's chart velocity.
    pub joint_velocity: usize,
}

/// A model's `[geometry]`: the shape coordinates, the body frame, and the kernels of gait
/// design (see `crate::geometry`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub struct GeometryInfo {
    /// Shape coordinates (indices into `coordinates`).
    pub shape: &'static [usize],
    /// The other coordinates: the group's.
    pub group: [usize; 3],
    /// The body frame as the model file writes it: origin x, origin y, heading.
    pub frame: [&'static str; 3],
    /// Kernel indices: the connection `A(r)`, the curvature (two shape variables), `Gamma(r)`
    /// and the momentum rate's coefficients (mixed systems), and the singular-set test.
    pub connection: usize,
    pub curvature: Option<usize>,
    pub gamma: Option<usize>,
    pub momentum_rate: Option<usize>,
    pub singular: usize,
    /// The body frame's origin and heading from the configuration (`x`, `y`, `heading`).
    pub frame_kernel: usize,
    /// The connection's partial derivatives by the shape: output `(i * s + j) * s + k` is
    /// `d A_ij / d r_k` (`s` shape coordinates).
    pub connection_partials: usize,
    /// A mixed system's momentum: the chart and the chart velocity whose field carries it.
    pub momentum: Option<(&'static str, &'static str)>,
}

/// Everything the runtime knows about a model, generated from its model file.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct Descriptor {
    pub name: &'static str,
    pub doc: &'static str,
    /// The model file it was generated from.
    pub source: &'static str,
    pub coordinates: &'static [Quantity],
    /// Velocities of the runtime chart (the robot's state is coordinates, then these).
    pub velocities: &'static [Quantity],
    pub chart: &'static str,
    /// In the model file's declaration order.
    pub params: &'static [ParamInfo],
    pub inputs: &'static [Quantity],
    pub kernels: &'static [KernelInfo],
    pub modes: &'static [ModeInfo],
    /// Coordinates of the reference point (paths, displacement, waypoints).
    pub position: [usize; 2],
    pub heading: Option<usize>,
    /// The model rides a translating platform (its kernels take the platform's motion).
    pub platform: bool,
    pub energy: bool,
    /// Names of the constraint residuals.
    pub constraints: &'static [&'static str],
    /// Parameters (indices) of the non-conservative forces.
    pub dissipation: &'static [usize],
    /// Points drawn, and the segments between them.
    pub points: &'static [&'static str],
    pub links: &'static [(usize, usize)],
    pub wheels: &'static [(usize, usize)],
    pub control: Option<ControlInfo>,
    /// The scenario shorthand's meaning, if the model declares one.
    pub shorthand: Option<ShorthandInfo>,
    /// Gait design's shape, body frame and kernels, if the model declares a `[geometry]`.
    pub geometry: Option<GeometryInfo>,
}

impl Descriptor {
    /// Index of a parameter by name.
    pub fn param(&self, name: &str) -> Option<usize> {
        self.params.iter().position(|p| p.name == name)
    }
    /// Index of a coordinate by name.
    pub fn coordinate(&self, name: &str) -> Option<usize> {
        self.coordinates.iter().position(|p| p.name == name)
    }
    /// Index of a chart velocity by name.
    pub fn velocity(&self, name: &str) -> Option<usize> {
        self.velocities.iter().position(|p| p.name == name)
    }
    /// Entries of one robot's state: coordinates, then chart velocities.
    pub fn dof(&self) -> usize {
        self.coordinates.len() + self.velocities.len()
    }
    /// Names of one robot's state entries.
    pub fn state_names(&self) -> impl Iterator<Item = &'static str> + '_ {
        self.coordinates
            .iter()
            .chain(self.velocities.iter())
            .map(|q| q.name)
    }
    /// Typical parameter values.
    pub fn typical(&self) -> Vec<f64> {
        self.params.iter().map(|p| p.typical).collect()
    }
    /// The mode whose prescribed coordinates are exactly `coords` (any order).
    pub fn mode_for(&self, coords: &[usize]) -> Option<usize> {
        let mut want = coords.to_vec();
        want.sort();
        self.modes.iter().position(|m| {
            let mut have = m.coordinates.to_vec();
            have.extend_from_slice(m.bordered);
            have.sort();
            have == want
        })
    }
}

/// One robot's coupling to a translating platform: its linear momentum, and its momentum rate
/// and chart accelerations as affine functions of the platform acceleration `a`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coupling {
    /// `dL/dXdot, dL/dYdot` [kg m/s].
    pub momentum: [f64; 2],
    /// Momentum rate at `a = 0` \[N\].
    pub dp0: [f64; 2],
    /// `dp_dot[i] / d a[j]` \[kg\].
    pub dp_da: [[f64; 2]; 2],
    /// `dp_dot[i] / d udot[k]` for each prescribed chart velocity `k` (zero for the free
    /// ones): the momentum rate is affine in the prescribed accelerations too, which is how
    /// actuated joints move a free platform (mixed schools).
    pub dp_dud: [[f64; 2]; MAX_U],
    /// Chart accelerations at `a = 0` (prescribed ones hold their prescribed value).
    pub udot0: [f64; MAX_U],
    /// Chart accelerations per unit platform acceleration.
    pub udot_da: [[f64; 2]; MAX_U],
    /// Reconstructed coordinate velocities.
    pub qdot: [f64; MAX_Q],
}

impl Default for Coupling {
    fn default() -> Self {
        Coupling {
            momentum: [0.0; 2],
            dp0: [0.0; 2],
            dp_da: [[0.0; 2]; 2],
            dp_dud: [[0.0; 2]; MAX_U],
            udot0: [0.0; MAX_U],
            udot_da: [[0.0; 2]; MAX_U],
            qdot: [0.0; MAX_Q],
        }
    }
}

impl Coupling {
    /// Chart acceleration `k` at platform acceleration `a`.
    pub fn udot(&self, k: usize, a: [f64; 2]) -> f64 {
        self.udot0[k] + self.udot_da[k][0] * a[0] + self.udot_da[k][1] * a[1]
    }
}

/// A batch of [`LANES`] robots' states (one model, one mode), structure of arrays: entry
/// `q[i][l]` is coordinate `i` of the robot in lane `l`, and so on, with `u`, `ud` and `qdd` as
/// the slices of [`Model::coupling_into`]. The batched kernels load each entry's lanes at once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaneState {
    pub q: [[f64; LANES]; MAX_Q],
    pub u: [[f64; LANES]; MAX_U],
    pub ud: [[f64; LANES]; MAX_U],
    pub qdd: [[f64; LANES]; MAX_Q],
}

impl Default for LaneState {
    fn default() -> Self {
        LaneState {
            q: [[0.0; LANES]; MAX_Q],
            u: [[0.0; LANES]; MAX_U],
            ud: [[0.0; LANES]; MAX_U],
            qdd: [[0.0; LANES]; MAX_Q],
        }
    }
}

impl LaneState {
    /// Lane `l` from one robot's slices (entries beyond them are left as they were).
    pub fn set_lane(&mut self, l: usize, q: &[f64], u: &[f64], ud: &[f64], qdd: &[f64]) {
        for (d, &x) in self.q.iter_mut().zip(q) {
            d[l] = x;
        }
        for (d, &x) in self.u.iter_mut().zip(u) {
            d[l] = x;
        }
        for (d, &x) in self.ud.iter_mut().zip(ud) {
            d[l] = x;
        }
        for (d, &x) in self.qdd.iter_mut().zip(qdd) {
            d[l] = x;
        }
    }
}

/// A batch's [`Coupling`]s, structure of arrays: entry `[..][l]` belongs to the robot in lane
/// `l` (the fields and their meaning are [`Coupling`]'s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaneCoupling {
    pub momentum: [[f64; LANES]; 2],
    pub dp0: [[f64; LANES]; 2],
    pub dp_da: [[[f64; LANES]; 2]; 2],
    pub dp_dud: [[[f64; LANES]; 2]; MAX_U],
    pub udot0: [[f64; LANES]; MAX_U],
    pub udot_da: [[[f64; LANES]; 2]; MAX_U],
    pub qdot: [[f64; LANES]; MAX_Q],
}

impl Default for LaneCoupling {
    fn default() -> Self {
        LaneCoupling {
            momentum: [[0.0; LANES]; 2],
            dp0: [[0.0; LANES]; 2],
            dp_da: [[[0.0; LANES]; 2]; 2],
            dp_dud: [[[0.0; LANES]; 2]; MAX_U],
            udot0: [[0.0; LANES]; MAX_U],
            udot_da: [[[0.0; LANES]; 2]; MAX_U],
            qdot: [[0.0; LANES]; MAX_Q],
        }
    }
}

impl LaneCoupling {
    /// Lane `l` as one robot's [`Coupling`].
    pub fn lane(&self, l: usize) -> Coupling {
        let mut c = Coupling::default();
        self.lane_into(l, &mut c);
        c
    }
    /// Lane `l` into `c` (every entry).
    pub fn lane_into(&self, l: usize, c: &mut Coupling) {
        for a in 0..2 {
            c.momentum[a] = self.momentum[a][l];
            c.dp0[a] = self.dp0[a][l];
            c.dp_da[a] = [self.dp_da[a][0][l], self.dp_da[a][1][l]];
        }
        for k in 0..MAX_U {
            c.dp_dud[k] = [self.dp_dud[k][0][l], self.dp_dud[k][1][l]];
            c.udot0[k] = self.udot0[k][l];
            c.udot_da[k] = [self.udot_da[k][0][l], self.udot_da[k][1][l]];
        }
        for i in 0..MAX_Q {
            c.qdot[i] = self.qdot[i][l];
        }
    }
    /// One robot's [`Coupling`] into lane `l` (every entry).
    pub fn set_lane(&mut self, l: usize, c: &Coupling) {
        for a in 0..2 {
            self.momentum[a][l] = c.momentum[a];
            self.dp0[a][l] = c.dp0[a];
            self.dp_da[a][0][l] = c.dp_da[a][0];
            self.dp_da[a][1][l] = c.dp_da[a][1];
        }
        for k in 0..MAX_U {
            self.dp_dud[k][0][l] = c.dp_dud[k][0];
            self.dp_dud[k][1][l] = c.dp_dud[k][1];
            self.udot0[k][l] = c.udot0[k];
            self.udot_da[k][0][l] = c.udot_da[k][0];
            self.udot_da[k][1][l] = c.udot_da[k][1];
        }
        for i in 0..MAX_Q {
            self.qdot[i][l] = c.qdot[i];
        }
    }
}

/// Where a batched kernel reads its lanes' parameters (or prepared slices, [`Model::prepare`]):
/// each lane's own slice, or the lanes' slices interleaved once ([`interleave`]), which the
/// kernel reads one load per value instead of gathering them from four slices on every call.
#[derive(Debug, Clone, Copy)]
pub enum BatchParams<'a> {
    /// Lane `l`'s parameters or prepared slice.
    PerLane([&'a [f64]; LANES]),
    /// [`interleave`] of the lanes' slices.
    Interleaved(&'a [f64]),
}

/// The slices `p` (one per lane, all of one length) interleaved: entry `j` of lane `l`'s slice
/// at `LANES * j + l`, what [`Model::coupling_batch_interleaved`] takes.
pub fn interleave(p: [&[f64]; LANES]) -> Vec<f64> {
    let n = p[0].len();
    assert!(
        p.iter().all(|s| s.len() == n),
        "interleave: the lanes' slices differ in length"
    );
    (0..n * LANES).map(|i| p[i % LANES][i / LANES]).collect()
}

/// [`Model::coupling_batch`] through the scalar kernel, lane by lane: the fallback of a model
/// without a batched kernel for the mode (and, on x86_64, of a processor without AVX).
pub fn coupling_batch_scalar<M: Model + ?Sized>(
    m: &M,
    mode: usize,
    p: [&[f64]; LANES],
    s: &LaneState,
    vel: [f64; 2],
    c: &mut LaneCoupling,
) -> bool {
    let mut ok = true;
    let mut one = Coupling::default();
    for (l, pl) in p.iter().enumerate() {
        let q: [f64; MAX_Q] = std::array::from_fn(|i| s.q[i][l]);
        let u: [f64; MAX_U] = std::array::from_fn(|k| s.u[k][l]);
        let ud: [f64; MAX_U] = std::array::from_fn(|k| s.ud[k][l]);
        let qdd: [f64; MAX_Q] = std::array::from_fn(|i| s.qdd[i][l]);
        ok &= m.coupling_into(mode, pl, &q, &u, &ud, &qdd, vel, &mut one);
        c.set_lane(l, &one);
    }
    ok
}

/// `thetadot` of the heading and its partials by the joint angle, the joint rate and the speed.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Turn {
    pub rate: f64,
    pub d_joint: f64,
    pub d_joint_rate: f64,
    pub d_speed: f64,
}

/// What one call of a model's fused heading-step kernel (`runtime.control.step`) gives for a
/// robot whose joints are all free, on a driven platform: the rates affine in the platform
/// acceleration `a` (`udot = udot0 + udot_da a`, `qdot`), the heading's control-affine terms
/// and the turn rate's partials. A heading law needs the second and third, and the
/// right-hand side, once the law has chosen `a`, the first: one evaluation of the shared terms
/// (each angle's sine and cosine once) instead of four kernels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeadingStep {
    /// Chart accelerations at `a = 0`.
    pub udot0: [f64; MAX_U],
    /// Chart accelerations per unit platform acceleration.
    pub udot_da: [[f64; 2]; MAX_U],
    /// Reconstructed coordinate velocities.
    pub qdot: [f64; MAX_Q],
    /// `[Phi, c_x, c_y]`, as [`Model::heading_affine`].
    pub heading: [f64; 3],
    /// As [`Model::turn`].
    pub turn: Turn,
}

impl Default for HeadingStep {
    fn default() -> Self {
        HeadingStep {
            udot0: [0.0; MAX_U],
            udot_da: [[0.0; 2]; MAX_U],
            qdot: [0.0; MAX_Q],
            heading: [0.0; 3],
            turn: Turn::default(),
        }
    }
}

/// A model the runtime can integrate, implemented by each generated module with a `[runtime]`.
pub trait Model: Send + Sync + std::fmt::Debug {
    fn descriptor(&self) -> &'static Descriptor;
    /// The prepared parameter slice of parameters `p` (declaration order): `p`, then the
    /// values of the runtime's hot kernels that depend on the parameters alone (each
    /// kernel's `<Kernel>Prepared`, computed once here). Every method below that takes `p`
    /// accepts either the parameters or this slice, with the same results bit for bit; with
    /// the prepared slice, the kernels skip their parameter-only work. Prepare again after a
    /// parameter changes (a stale slice gives the old parameters' results). The default (a
    /// model without prepared forms) is `p` itself.
    fn prepare(&self, p: &[f64]) -> Vec<f64> {
        p.to_vec()
    }
    /// Call kernel number `kernel` (an index into the descriptor's `kernels`) with the
    /// parameters `p` (declaration order), its inputs `x` and outputs `out` in the order of its
    /// [`KernelInfo`]'s `inputs` and `outputs`. Panics on a wrong index or length: use
    /// [`call_kernel`], which checks them.
    fn call_kernel(&self, kernel: usize, p: &[f64], x: &[f64], out: &mut [f64]);
    /// Kernel `kernel`'s batched form at `LANES` points with one parameter set: `x[i]` holds
    /// input `i` per lane, `out[o]` receives output `o` per lane, bit for bit what
    /// [`Model::call_kernel`] gives per lane. False (and `out` untouched) if the kernel has no
    /// batched form (the geometric kernels of a `[geometry]` have one).
    fn call_kernel_lanes(
        &self,
        kernel: usize,
        p: &[f64],
        x: &[[f64; LANES]],
        out: &mut [[f64; LANES]],
    ) -> bool {
        let _ = (kernel, p, x, out);
        false
    }
    /// Rates on a platform with velocity `vel` and acceleration `acc` (ignored by models
    /// without a platform): writes `qdot` (coordinates) and the free entries of `udot`.
    #[allow(clippy::too_many_arguments)]
    fn rates(
        &self,
        mode: usize,
        p: &[f64],
        q: &[f64],
        u: &[f64],
        ud: &[f64],
        qdd: &[f64],
        vel: [f64; 2],
        acc: [f64; 2],
        qdot: &mut [f64],
        udot: &mut [f64],
    );
    /// Coupling terms on a platform moving at `vel`; `None` if the mode has no coupling kernel.
    #[allow(clippy::too_many_arguments)]
    fn coupling(
        &self,
        mode: usize,
        p: &[f64],
        q: &[f64],
        u: &[f64],
        ud: &[f64],
        qdd: &[f64],
        vel: [f64; 2],
    ) -> Option<Coupling> {
        let mut c = Coupling::default();
        self.coupling_into(mode, p, q, u, ud, qdd, vel, &mut c)
            .then_some(c)
    }
    /// [`Model::coupling`] into a caller's `c` (reused across calls: every entry below the
    /// model's sizes is written, so nothing needs clearing); false if the mode has no
    /// coupling kernel.
    #[allow(clippy::too_many_arguments)]
    fn coupling_into(
        &self,
        mode: usize,
        p: &[f64],
        q: &[f64],
        u: &[f64],
        ud: &[f64],
        qdd: &[f64],
        vel: [f64; 2],
        c: &mut Coupling,
    ) -> bool;
    /// [`Model::coupling_into`] for a batch of [`LANES`] robots of this model in the same mode,
    /// robot `l` from `p[l]` and lane `l` of `s` into lane `l` of `c` (structure of arrays;
    /// every entry below the model's sizes is written). Models whose coupling kernel has a
    /// batched form (`<kernel>_lanes`, generated for kernels up to a size) evaluate it once for
    /// all lanes, bit for bit as the scalar kernel; the default calls the scalar one per lane.
    fn coupling_batch(
        &self,
        mode: usize,
        p: [&[f64]; LANES],
        s: &LaneState,
        vel: [f64; 2],
        c: &mut LaneCoupling,
    ) -> bool {
        coupling_batch_scalar(self, mode, p, s, vel, c)
    }
    /// [`Model::coupling_batch`] with the lanes' slices interleaved by [`interleave`]: `p` is
    /// either the lanes' parameters or their whole prepared slices ([`Model::prepare`]),
    /// interleaved; bit for bit the same results, without regathering them on every call.
    /// False (and `c` untouched) where the mode has no batched coupling kernel or the processor
    /// lacks the lanes it is compiled for: the caller then uses [`Model::coupling_batch`]. The
    /// default is false. Panics if `p` is shorter than `LANES` parameter sets, or longer than
    /// that but too short for the prepared values the mode's kernel reads.
    fn coupling_batch_interleaved(
        &self,
        mode: usize,
        p: &[f64],
        s: &LaneState,
        vel: [f64; 2],
        c: &mut LaneCoupling,
    ) -> bool {
        let _ = (mode, p, s, vel, c);
        false
    }
    /// [`Model::coupling_batch`] on one robot's slices per lane (`p[l]`, `q[l]`, ...) into one
    /// [`Coupling`] per lane.
    #[allow(clippy::too_many_arguments)]
    fn coupling_lanes(
        &self,
        mode: usize,
        p: [&[f64]; LANES],
        q: [&[f64]; LANES],
        u: [&[f64]; LANES],
        ud: [&[f64]; LANES],
        qdd: [&[f64]; LANES],
        vel: [f64; 2],
        c: &mut [Coupling; LANES],
    ) -> bool {
        let mut s = LaneState::default();
        for l in 0..LANES {
            s.set_lane(l, q[l], u[l], ud[l], qdd[l]);
        }
        let mut lc = LaneCoupling::default();
        let ok = self.coupling_batch(mode, p, &s, vel, &mut lc);
        for (l, cl) in c.iter_mut().enumerate() {
            lc.lane_into(l, cl);
        }
        ok
    }
    /// `(kinetic, potential)` energy, inertial frame.
    fn energy(&self, p: &[f64], q: &[f64], qdot: &[f64], vel: [f64; 2]) -> Option<(f64, f64)>;
    /// Constraint residuals (one per constraint) into `out`; false if the model has none.
    fn residuals(&self, p: &[f64], q: &[f64], qdot: &[f64], out: &mut [f64]) -> bool;
    /// Drawn points, `[x0, y0, x1, y1, ...]`, relative to the platform; false if none.
    fn draw(&self, p: &[f64], q: &[f64], out: &mut [f64]) -> bool;
    /// Determinant of the runtime chart (zero where it is singular).
    fn regularity(&self, p: &[f64], q: &[f64]) -> f64;
    /// Heading acceleration affine in the platform acceleration: `[Phi, c_x, c_y]`.
    fn heading_affine(&self, p: &[f64], q: &[f64], u: &[f64]) -> Option<[f64; 3]>;
    /// Heading rate and its partials (see [`Turn`]).
    fn turn(&self, p: &[f64], q: &[f64], u: &[f64]) -> Option<Turn>;
    /// The fused heading step (see [`HeadingStep`]) into `s`, for a robot whose joints are all
    /// free; false if the model has none (every entry below the model's sizes is written).
    fn heading_step(
        &self,
        p: &[f64],
        q: &[f64],
        u: &[f64],
        vel: [f64; 2],
        s: &mut HeadingStep,
    ) -> bool {
        let _ = (p, q, u, vel, s);
        false
    }
}

/// Every generated model with a `[runtime]` section.
pub fn all() -> &'static [&'static dyn Model] {
    crate::generated::RUNTIME_MODELS
}

/// The model a scenario uses when it names none: the one whose model file says
/// `[runtime] scenario_default = true` (the build allows one at most).
pub const DEFAULT_MODEL: Option<&str> = crate::generated::DEFAULT_MODEL;

/// `batch_sizes!(m!(args))`: `m!` over the `(coordinates, chart velocities)` of every model
/// (generated), for the runtime's batched glue.
pub(crate) use crate::generated::batch_sizes;

/// Why a kernel call by name was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KernelCallError {
    #[error("no model `{model}` (the models: {known})")]
    NoModel { model: String, known: String },
    #[error("model `{model}` has no kernel `{kernel}` (its kernels: {known})")]
    NoKernel {
        model: String,
        kernel: String,
        known: String,
    },
    #[error("model `{model}`: {what}")]
    Shape { model: String, what: String },
}

/// A model by name, or an error listing the models.
pub fn model_named(name: &str) -> Result<&'static dyn Model, KernelCallError> {
    find(name).ok_or_else(|| KernelCallError::NoModel {
        model: name.to_string(),
        known: all()
            .iter()
            .map(|m| m.descriptor().name)
            .collect::<Vec<_>>()
            .join(", "),
    })
}

/// Index and descriptor of kernel `kernel` of `model`.
pub fn kernel_named(
    model: &dyn Model,
    kernel: &str,
) -> Result<(usize, &'static KernelInfo), KernelCallError> {
    let d = model.descriptor();
    d.kernels
        .iter()
        .enumerate()
        .find(|(_, k)| k.name == kernel)
        .ok_or_else(|| KernelCallError::NoKernel {
            model: d.name.to_string(),
            kernel: kernel.to_string(),
            known: d
                .kernels
                .iter()
                .map(|k| k.name)
                .collect::<Vec<_>>()
                .join(", "),
        })
}

/// Call a kernel by name over `n` points at once: `inputs[i]` holds input `i` (in the order of
/// the kernel's `inputs`) at every point, or one value used at every point; returns one column
/// per output. `params` is in declaration order (missing trailing ones: not allowed).
pub fn call_kernel(
    model: &dyn Model,
    kernel: &str,
    params: &[f64],
    inputs: &[&[f64]],
) -> Result<Vec<Vec<f64>>, KernelCallError> {
    let d = model.descriptor();
    let (ki, info) = kernel_named(model, kernel)?;
    let shape = |what: String| KernelCallError::Shape {
        model: d.name.to_string(),
        what,
    };
    if params.len() != d.params.len() {
        return Err(shape(format!(
            "{} parameters given, the model has {} ({})",
            params.len(),
            d.params.len(),
            d.params
                .iter()
                .map(|p| p.name)
                .collect::<Vec<_>>()
                .join(", ")
        )));
    }
    if inputs.len() != info.inputs.len() {
        return Err(shape(format!(
            "kernel `{kernel}` takes {} inputs ({}), {} given",
            info.inputs.len(),
            info.inputs.join(", "),
            inputs.len()
        )));
    }
    // the points: the first input with other than one value sets their number
    let n = inputs
        .iter()
        .map(|c| c.len())
        .find(|&l| l != 1)
        .unwrap_or(1);
    for (name, c) in info.inputs.iter().zip(inputs) {
        if c.len() != n && c.len() != 1 {
            return Err(shape(format!(
                "kernel `{kernel}`: input `{name}` has {} values, others have {n} (give {n} or 1)",
                c.len()
            )));
        }
    }
    let mut outs = vec![Vec::with_capacity(n); info.outputs.len()];
    let mut x = vec![0.0; inputs.len()];
    let mut o = vec![0.0; info.outputs.len()];
    for j in 0..n {
        for (xi, c) in x.iter_mut().zip(inputs) {
            *xi = if c.len() == 1 { c[0] } else { c[j] };
        }
        model.call_kernel(ki, params, &x, &mut o);
        for (col, v) in outs.iter_mut().zip(&o) {
            col.push(*v);
        }
    }
    Ok(outs)
}

/// The generated model named `name`.
pub fn find(name: &str) -> Option<&'static dyn Model> {
    all().iter().copied().find(|m| m.descriptor().name == name)
}
