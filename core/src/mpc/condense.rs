//! Condensing the horizon into one dense QCQP in the stacked input deviations (21)–(27).
//!
//! Decision vector `z = [δv_0; …; δv_{NP−1}; s]` (`NZ = NP·NV + 1`), where `s ≥ 0` is the
//! elastic slack of the hierarchy constraints. The states are eliminated by the recursion
//! `δx_i = S_i δV + σ_i` with `S_0 = 0`, `σ_0 = δx_0` and
//! `S_{i+1} = A_i S_i + B_i E_i`, `σ_{i+1} = A_i σ_i + d_i` (`E_i` selects block `i`), the
//! condensed form of (22)–(23). One `NX × NZ` sensitivity is kept, updated in place from `S_i`
//! to `S_{i+1}`.
//!
//! The work splits by what it depends on. The matrices (`P`'s stage part, the hierarchy rows
//! `J S^q`, the equality and velocity rows) depend only on the stages, so a re-plan condenses
//! only the stages that are new and moves the rest ([`CondenseWorkspace`], which stores them
//! without their structural zeros: [`PackedLower`], [`StateRows`]). The vectors depend
//! on `δx_0`: the offsets `σ_i` run forward, and `q = Σ_i S_iᵀ h_i` runs backward as an
//! adjoint recursion that needs no `S_i` (`condense/gradient.rs`).
//!
//! The hierarchy (24) between consecutive priority levels `k ≫ k+1` at state `i` is made
//! convex (`docs/paper-notes.md`, "Hierarchy (24)–(26) made convex"): with `e_k ≈ a_k − G_k δV` (`a_k = r_k − J_k σ_i^q`,
//! `G_k = J_k S_i^q`, `r_k = x^d_k − f_k(q^d_i)` the nominal's residual), the concave
//! `−‖e_{k+1}‖²` is replaced by its tangent at the linearisation point `δV̄`:
//! `‖a_k − G_k δV‖² − ‖ē‖² + 2ēᵀG_{k+1}(δV − δV̄) + m ≤ s`, `ē = a_{k+1} − G_{k+1} δV̄`.
//! Since `‖·‖²` is convex its tangent is below it, so a point that satisfies this satisfies
//! the (linearised-kinematics) hierarchy: an inner approximation. In factored form
//! `½ zᵀ L Lᵀ z` with `L = √2 G_kᵀ` (rank = rows of task `k`). States whose `δq` does not
//! depend on `δV` (`δq_1` under explicit Euler) carry no constraint.

mod gradient;
mod kernels;
mod packed;
mod workspace;

use super::stage::{CostBlock, Stage};
use crate::linearise::{TaskGeometry, TaskRow, TerminalLinearisation};
use crate::real::{fill, lit, sqrt, Real};
use gradient::{adjoint_step, block_gradient};
use kernels::{
    add_block_hessian, add_block_hessian_pair, left_mul_columns, propagate_sensitivity,
    BlockColumns,
};
use nalgebra::{SMatrix, SVector};
pub use packed::{PackedLower, StateRows};
pub use workspace::CondenseWorkspace;

/// Why the horizon QCQP could not be assembled.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum CondenseError {
    /// The const dimensions do not match (`NZ ≠ NP·NV + 1`, `NEQ ≠ NP·NE`, `NX ≠ 2 NQ`).
    Dimensions,
    /// More hierarchy constraints than the capacity `NH`, or a task level with more rows
    /// than the factor rank `NRH`.
    HierarchyCapacity,
    /// A terminal weight was not positive definite.
    WeightNotPositiveDefinite,
}

/// How the hierarchy constraints enter the QCQP.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum HierarchyMode<T> {
    /// No hierarchy constraints (the slack is then a dead variable fixed near 0).
    Off,
    /// Hard constraints (`s` absent from them).
    Hard,
    /// Elastic: `… ≤ s`, `s ≥ 0`, with an exact penalty `penalty · s` in the cost. For a
    /// penalty above the constraints' multipliers the solution equals the hard one whenever
    /// that is feasible; when the current state already violates the hierarchy, the
    /// controller still gets a solution that violates it least.
    Elastic {
        /// Penalty weight `ρ` of the slack (cost units per m²).
        penalty: T,
    },
}

impl<T: Real> HierarchyMode<T> {
    /// The factor the hierarchy rows are multiplied by in the QCQP: `ρ` for the elastic
    /// hierarchy, 1 otherwise.
    ///
    /// Elastic rows are written in the cost's units, `ρ (‖e_k‖² + m − ‖e_{k+1}‖²) ≤ s̃` with
    /// `s̃ = ρ s ≥ 0` and the cost term `1 · s̃`: the same plan as `… ≤ s` with `ρ s` in the cost,
    /// but with the slack's bound multiplier and the rows' multipliers near the cost's scale
    /// instead of near `ρ`. In m², a row's coefficients are ~1e-5 and its multiplier ~ρ; with
    /// `ρ = 1e5` (a strong hierarchy) the f32 interior point then fails on most binding plans
    /// (`docs/paper-notes.md`, "Elastic hierarchy").
    pub fn row_scale(&self) -> T {
        match *self {
            HierarchyMode::Elastic { penalty } => penalty,
            HierarchyMode::Hard | HierarchyMode::Off => lit(1.0),
        }
    }

    /// The slack in m² (`s = s̃ / ρ`) from the QCQP's slack variable `s̃` (see
    /// [`row_scale`](Self::row_scale)).
    pub fn slack_from_qcqp(&self, qcqp_slack: T) -> T {
        qcqp_slack / self.row_scale()
    }
}

/// Constant settings of the condensed QCQP.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CondenseSettings<T> {
    /// Regularisation `μ` on every input deviation (`μ ‖δv‖²`), keeps `P` definite.
    pub input_regularisation: T,
    /// Weight `w ≥ 0` on the joint-velocity change each input deviation causes over its stage,
    /// `w Σ_i ‖B_i^v δv_i‖²` (`B^v`: the velocity rows of `B_i`). The task cost does not see
    /// the inputs that only move a redundant robot's self-motion; `μ` alone lets a plan spend
    /// torque there for nothing, and a joint of small inertia (the Panda's seventh, about the
    /// tool axis) spins up. This prices those inputs by what they do. `0` (the paper's): off.
    pub velocity_increment_weight: T,

    /// Multiplier of the terminal cost.
    pub terminal_weight: T,
    /// Hierarchy constraint handling.
    pub hierarchy: HierarchyMode<T>,
    /// Margin `m` of the hierarchy: `‖e_k‖² − ‖e_{k+1}‖² + m ≤ 0`. `0` is the weak
    /// hierarchy, `m > 0` the strong one (the paper's `ε_{k(k+1)} = −m`).
    pub hierarchy_margin: T,
    /// Joint-velocity limit `|q̇_j| ≤ v_max` on every predicted state (needs `NG = 2 NQ NP`).
    pub velocity_limit: Option<T>,
}

/// The condensed horizon QCQP in the solver's layout (row-major = column-major of the
/// transpose): minimise `½ zᵀ P z + qᵀ z` s.t. `A z = b`, `G z ≤ h`, `lower ≤ z ≤ upper`, and
/// `½‖L_iᵀ z‖² + q_iᵀ z + r_i ≤ 0` for the first `active_hierarchy` constraints.
///
/// `NQL = NH · NRH` (factor columns, constraint after constraint), `NG` general rows
/// (joint-velocity limits, `2 NQ` per state when enabled, else 0).
#[derive(Clone, Debug, PartialEq)]
pub struct HorizonQcqp<
    T,
    const NZ: usize,
    const NEQ: usize,
    const NG: usize,
    const NH: usize,
    const NRH: usize,
    const NQL: usize,
> {
    /// Hessian `P` (symmetric, full storage).
    pub p: SMatrix<T, NZ, NZ>,
    /// Linear cost `q`.
    pub q: SVector<T, NZ>,
    /// Constant of the cost (so that `½zᵀPz + qᵀz + constant` is the model's cost).
    pub cost_constant: T,
    /// `Aᵀ` (`NZ × NEQ`): its storage is `A` row-major.
    pub a_t: SMatrix<T, NZ, NEQ>,
    /// Equality right-hand side `b`.
    pub b: SVector<T, NEQ>,
    /// `Gᵀ` (`NZ × NG`): its storage is `G` row-major.
    pub g_t: SMatrix<T, NZ, NG>,
    /// Inequality right-hand side `h`.
    pub h: SVector<T, NG>,
    /// Lower bounds (`−∞` for none).
    pub lower: SVector<T, NZ>,
    /// Upper bounds (`+∞` for none).
    pub upper: SVector<T, NZ>,
    /// Factor columns: column `i·NRH + k` is column `k` of `L_i`.
    pub quad_l: SMatrix<T, NZ, NQL>,
    /// Linear terms: column `i` is `q_i`.
    pub quad_q: SMatrix<T, NZ, NH>,
    /// Constants `r_i`.
    pub quad_r: SVector<T, NH>,
    /// State index (1..=NP) each hierarchy constraint belongs to.
    pub quad_state: [usize; NH],
    /// Number of hierarchy constraints in use (a prefix of the arrays above).
    pub active_hierarchy: usize,
}

impl<
        T: Real,
        const NZ: usize,
        const NEQ: usize,
        const NG: usize,
        const NH: usize,
        const NRH: usize,
        const NQL: usize,
    > HorizonQcqp<T, NZ, NEQ, NG, NH, NRH, NQL>
{
    /// All zeros.
    pub fn zeros() -> Self {
        Self {
            p: SMatrix::zeros(),
            q: SVector::zeros(),
            cost_constant: lit(0.0),
            a_t: SMatrix::zeros(),
            b: SVector::zeros(),
            g_t: SMatrix::zeros(),
            h: SVector::zeros(),
            lower: SVector::zeros(),
            upper: SVector::zeros(),
            quad_l: SMatrix::zeros(),
            quad_q: SMatrix::zeros(),
            quad_r: SVector::zeros(),
            quad_state: [0; NH],
            active_hierarchy: 0,
        }
    }

    /// The model's cost `½zᵀPz + qᵀz + constant` at `z`.
    pub fn cost(&self, z: &SVector<T, NZ>) -> T {
        let mut pz = SVector::<T, NZ>::zeros();
        pz.gemv(lit(1.0), &self.p, z, lit(0.0));
        lit::<T>(0.5) * z.dot(&pz) + self.q.dot(z) + self.cost_constant
    }

    /// Value of hierarchy constraint `i` (`≤ 0` where it holds) at `z`, or `None` past the
    /// active ones.
    pub fn hierarchy_value(&self, i: usize, z: &SVector<T, NZ>) -> Option<T> {
        if i >= self.active_hierarchy {
            return None;
        }
        let mut quad = lit::<T>(0.0);
        for k in 0..NRH {
            let col = self.quad_l.column(i * NRH + k);
            let v = col.dot(z);
            quad += v * v;
        }
        Some(lit::<T>(0.5) * quad + self.quad_q.column(i).dot(z) + self.quad_r[i])
    }

    /// Largest hierarchy-constraint value at `z` (`None` when there are none).
    pub fn max_hierarchy_value(&self, z: &SVector<T, NZ>) -> Option<T> {
        let mut worst: Option<T> = None;
        for i in 0..self.active_hierarchy {
            if let Some(v) = self.hierarchy_value(i, z) {
                worst = Some(match worst {
                    Some(w) if w >= v => w,
                    _ => v,
                });
            }
        }
        worst
    }
}

/// The horizon's data in stage form: what [`condense`] reads.
#[derive(Clone, Debug, PartialEq)]
pub struct Horizon<
    T,
    const NQ: usize,
    const NX: usize,
    const NV: usize,
    const NE: usize,
    const NT: usize,
    const NC: usize,
    const NP: usize,
> {
    /// Stages `0 … NP−1` as a ring: stage `k` is `stages[(first + k) % NP]`, so that a
    /// re-plan advances `first` instead of moving the stages it keeps (read them with
    /// [`Horizon::stage`] or [`Horizon::stages`]).
    pub(crate) stages: [Stage<T, NQ, NX, NV, NE, NT, NC>; NP],
    /// Ring position of stage 0 (`< NP`, or 0).
    pub(crate) first: usize,
    /// Task geometry at the nominal states `x^d_1 … x^d_{NP}` (index `i − 1`).
    pub geometry: [TaskGeometry<T, NT, NQ>; NP],
    /// Terminal stage at `x^d_{NP}`.
    pub terminal: TerminalLinearisation<T, NQ, NX, NT>,
    /// Lower bound of each stage's input deviation (`−∞` for none).
    pub input_lower: [SVector<T, NV>; NP],
    /// Upper bound of each stage's input deviation (`+∞` for none).
    pub input_upper: [SVector<T, NV>; NP],
    /// Nominal joint velocities `q̇^d_1 … q̇^d_{NP}` (for velocity limits).
    pub nominal_velocity: [SVector<T, NQ>; NP],
    /// Initial state deviation `δx_0 = x̃ − x^d_0`.
    pub initial_deviation: SVector<T, NX>,
}

impl<
        T: Real,
        const NQ: usize,
        const NX: usize,
        const NV: usize,
        const NE: usize,
        const NT: usize,
        const NC: usize,
        const NP: usize,
    > Horizon<T, NQ, NX, NV, NE, NT, NC, NP>
{
    /// Where stage `k` sits in the ring (`None` for `k ≥ NP`).
    fn ring_index(&self, k: usize) -> Option<usize> {
        (k < NP).then(|| (self.first + k) % NP)
    }

    /// Stage `k` of the horizon (`None` for `k ≥ NP`).
    pub fn stage(&self, k: usize) -> Option<&Stage<T, NQ, NX, NV, NE, NT, NC>> {
        self.stages.get(self.ring_index(k)?)
    }

    /// Stage `k`, mutable (`None` for `k ≥ NP`).
    pub fn stage_mut(&mut self, k: usize) -> Option<&mut Stage<T, NQ, NX, NV, NE, NT, NC>> {
        let at = self.ring_index(k)?;
        self.stages.get_mut(at)
    }

    /// The stages in horizon order.
    pub fn stages(&self) -> impl Iterator<Item = &Stage<T, NQ, NX, NV, NE, NT, NC>> + '_ {
        let first = self.first.min(NP);
        self.stages[first..]
            .iter()
            .chain(self.stages[..first].iter())
    }

    /// Makes stage `shift` the new stage 0 (the last `shift` stages are then stale).
    pub(crate) fn advance(&mut self, shift: usize) {
        if NP > 0 {
            self.first = (self.first + shift) % NP;
        }
    }

    /// All zeros.
    pub fn zeros() -> Self {
        Self {
            stages: [Stage::zeros(); NP],
            first: 0,
            geometry: [TaskGeometry::zeros(); NP],
            terminal: TerminalLinearisation::zeros(),
            input_lower: [SVector::zeros(); NP],
            input_upper: [SVector::zeros(); NP],
            nominal_velocity: [SVector::zeros(); NP],
            initial_deviation: SVector::zeros(),
        }
    }
}

/// Builds the condensed QCQP of `horizon` (see the module docs). `point` is the
/// linearisation point `z̄` of the concave part of the hierarchy (the shifted previous
/// solution, or zero for the nominal).
///
/// `shifted = Some(s)` says that `horizon` is the one of the last successful call on `ws`
/// advanced by `s` stages ([`Horizon`]'s ring moved by `s`): its first `NP − s` stages and the
/// geometry of states `1 … NP − s − 1` are unchanged (the initial deviation, bounds and
/// nominal velocities may differ). Then only the `s` new stages are condensed (see
/// [`CondenseWorkspace`]); the result is the same. The claim is trusted, except that every
/// stage is condensed when the last call failed, `s ≥ NP`, or the ring did not move by `s`.
/// `None` condenses every stage. An edit of a kept stage or its geometry needs `None`. Returns
/// the number of stages condensed.
#[allow(clippy::too_many_arguments)]
// Not inlined into the controller's step: its locals would sit in that frame, under the
// linearisation and the solve that follow (the firmware's peak stack, `reports/firmware.md`).
#[inline(never)]
pub fn condense<
    T: Real,
    const NQ: usize,
    const NX: usize,
    const NV: usize,
    const NE: usize,
    const NT: usize,
    const NC: usize,
    const NP: usize,
    const NZ: usize,
    const NEQ: usize,
    const NG: usize,
    const NH: usize,
    const NRH: usize,
    const NQL: usize,
    const NZP: usize,
    const NGR: usize,
>(
    settings: &CondenseSettings<T>,
    tasks: &[TaskRow<T>; NT],
    horizon: &Horizon<T, NQ, NX, NV, NE, NT, NC, NP>,
    point: &SVector<T, NZ>,
    shifted: Option<usize>,
    ws: &mut CondenseWorkspace<T, NX, NZ, NT, NC, NP, NEQ, NG, NV, NZP, NGR>,
    out: &mut HorizonQcqp<T, NZ, NEQ, NG, NH, NRH, NQL>,
) -> Result<usize, CondenseError> {
    if NQL != NH * NRH {
        ws.valid = false;
        return Err(CondenseError::Dimensions);
    }
    let condensed = prepare_condense(settings, horizon, shifted, ws)?;
    // The vectors may still fail: the cache is valid only if the whole call ends well.
    ws.valid = false;
    ws.stage_hessian.unpack_lower(&mut out.p);
    out.a_t.copy_from(&ws.equality_rows);
    out.g_t.copy_from(&ws.velocity_rows);
    condense_vectors(settings, tasks, horizon, point, ws, out)?;
    ws.valid = true;
    Ok(condensed)
}

/// The part of [`condense`] that depends on the stages only: the matrices of stages not kept
/// from the last call (`shifted` as there) into `ws`'s cache. A [`condense`] of the same
/// horizon with `shifted = Some(0)` afterwards condenses no stage again: what
/// [`super::controller::Mpc::prepare`] does before a plan's state is known. Returns the number
/// of stages condensed (the others were kept); so does [`condense`]. Until the next call, the
/// workspace's offsets and [`CondenseWorkspace::terminal_state`] are still the last
/// [`condense`]'s.
#[inline(never)]
pub fn prepare_condense<
    T: Real,
    const NQ: usize,
    const NX: usize,
    const NV: usize,
    const NE: usize,
    const NT: usize,
    const NC: usize,
    const NP: usize,
    const NZ: usize,
    const NEQ: usize,
    const NG: usize,
    const NZP: usize,
    const NGR: usize,
>(
    settings: &CondenseSettings<T>,
    horizon: &Horizon<T, NQ, NX, NV, NE, NT, NC, NP>,
    shifted: Option<usize>,
    ws: &mut CondenseWorkspace<T, NX, NZ, NT, NC, NP, NEQ, NG, NV, NZP, NGR>,
) -> Result<usize, CondenseError> {
    // The cache describes the last horizon only if this call ends well: invalid until then,
    // whatever the early return.
    let cached = core::mem::replace(&mut ws.valid, false);
    if NZ != NP * NV + 1 || NEQ != NP * NE || NX != 2 * NQ || NP == 0 {
        return Err(CondenseError::Dimensions);
    }
    let velocity_rows = if settings.velocity_limit.is_some() {
        2 * NQ * NP
    } else {
        0
    };
    if NG != velocity_rows {
        return Err(CondenseError::Dimensions);
    }
    let kept = ws.keep_shifted(shifted.filter(|_| cached), horizon.first, NE, NQ);
    condense_matrices(horizon, kept, ws);
    ws.valid = true;
    ws.ring_first = horizon.first;
    Ok(NP - kept)
}

/// The state-independent part (see [`CondenseWorkspace`]) of stages `kept..NP` into `ws`,
/// which holds that of the stages before; afterwards `ws.sens = S_NP`.
fn condense_matrices<
    T: Real,
    const NQ: usize,
    const NX: usize,
    const NV: usize,
    const NE: usize,
    const NT: usize,
    const NC: usize,
    const NP: usize,
    const NZ: usize,
    const NEQ: usize,
    const NG: usize,
    const NZP: usize,
    const NGR: usize,
>(
    horizon: &Horizon<T, NQ, NX, NV, NE, NT, NC, NP>,
    kept: usize,
    ws: &mut CondenseWorkspace<T, NX, NZ, NT, NC, NP, NEQ, NG, NV, NZP, NGR>,
) {
    for (i, stage) in horizon.stages().enumerate().skip(kept) {
        let column = i * NV;
        // Hierarchy rows of state i (its geometry may be new even where S_i is not).
        if i >= 1 {
            store_hierarchy_rows(horizon, i, &ws.sens, &mut ws.hierarchy_rows);
        }
        // Equalities of stage i: the z part of E_x S δV + E_v δv_i.
        for r in 0..NE {
            let row = i * NE + r;
            for c in 0..NZ {
                let v = if c < column {
                    let mut v = lit::<T>(0.0);
                    for k in 0..NX {
                        v += stage.eq_dx[(r, k)] * ws.sens[(k, c)];
                    }
                    v
                } else if c < column + NV {
                    stage.eq_dv[(r, c - column)]
                } else {
                    lit(0.0)
                };
                if let Some(entry) = ws.equality_rows.get_mut((c, row)) {
                    *entry = v;
                }
            }
        }
        // S_i is non-zero only in the columns of the inputs before it.
        let columns = BlockColumns {
            state_columns: column,
            input_column: Some(column),
        };
        add_block_hessian_pair(
            (&stage.task, &mut ws.task_rows),
            (&stage.force, &mut ws.force_rows),
            &ws.sens,
            columns,
            &mut ws.stage_hessian,
        );
        // Propagate: S ← A S + B E_i.
        propagate_sensitivity(
            stage.dt,
            &stage.a_velocity,
            &stage.b_velocity,
            &mut ws.sens,
            column,
            column,
        );
        // Velocity rows of state i + 1: ±S^v.
        if NG > 0 {
            for j in 0..NQ {
                let up = 2 * (i * NQ + j);
                if up + 1 < NG {
                    for c in 0..NZ {
                        let s = ws.sens[(NQ + j, c)];
                        ws.velocity_rows[(c, up)] = s;
                        ws.velocity_rows[(c, up + 1)] = -s;
                    }
                }
            }
        }
    }
    store_hierarchy_rows(horizon, NP, &ws.sens, &mut ws.hierarchy_rows);
}

/// `G = J S^q` of state `state` (geometry index `state − 1`) on the columns of the inputs before
/// it, where `S` can be non-zero.
fn store_hierarchy_rows<
    T: Real,
    const NQ: usize,
    const NX: usize,
    const NV: usize,
    const NE: usize,
    const NT: usize,
    const NC: usize,
    const NP: usize,
    const NZ: usize,
    const NGR: usize,
>(
    horizon: &Horizon<T, NQ, NX, NV, NE, NT, NC, NP>,
    state: usize,
    sens: &SMatrix<T, NX, NZ>,
    rows: &mut StateRows<T, NT, NV, NP, NGR>,
) {
    if let Some(geo) = horizon.geometry.get(state.wrapping_sub(1)) {
        left_mul_columns(&geo.jacobian, sens, state * NV, rows.state_mut(state));
    }
}

/// The state-dependent part: offsets `σ_i`, `q`, the constant, the right-hand sides, the
/// hierarchy constraints at `point`, the bounds; then the terminal cost, regularisation and
/// slack. `out.p` holds the stage Hessians, `ws.sens = S_NP`.
fn condense_vectors<
    T: Real,
    const NQ: usize,
    const NX: usize,
    const NV: usize,
    const NE: usize,
    const NT: usize,
    const NC: usize,
    const NP: usize,
    const NZ: usize,
    const NEQ: usize,
    const NG: usize,
    const NH: usize,
    const NRH: usize,
    const NQL: usize,
    const NZP: usize,
    const NGR: usize,
>(
    settings: &CondenseSettings<T>,
    tasks: &[TaskRow<T>; NT],
    horizon: &Horizon<T, NQ, NX, NV, NE, NT, NC, NP>,
    point: &SVector<T, NZ>,
    ws: &mut CondenseWorkspace<T, NX, NZ, NT, NC, NP, NEQ, NG, NV, NZP, NGR>,
    out: &mut HorizonQcqp<T, NZ, NEQ, NG, NH, NRH, NQL>,
) -> Result<(), CondenseError> {
    let slack = NP * NV;
    fill(&mut out.q, lit(0.0));
    out.cost_constant = lit(0.0);
    fill(&mut out.quad_l, lit(0.0));
    fill(&mut out.quad_q, lit(0.0));
    fill(&mut out.quad_r, lit(0.0));
    out.active_hierarchy = 0;
    // Forward: σ_{i+1} = A σ_i + d, with what reads σ.
    let mut offset = horizon.initial_deviation;
    for (i, stage) in horizon.stages().enumerate() {
        if i >= 1 {
            add_hierarchy(
                settings,
                tasks,
                horizon,
                &ws.hierarchy_rows,
                &offset,
                point,
                i,
                out,
            )?;
        }
        for r in 0..NE {
            let mut rhs = -stage.eq_value[r];
            for k in 0..NX {
                rhs -= stage.eq_dx[(r, k)] * offset[k];
            }
            if let Some(b) = out.b.get_mut(i * NE + r) {
                *b = rhs;
            }
        }
        if let Some(o) = ws.offsets.get_mut(i) {
            *o = offset;
        }
        offset = stage.next_state(&offset, &[]);
        // Velocity limits on state i + 1: |q̇^d + S^v z + σ^v| ≤ v_max.
        if let (Some(limit), Some(nominal)) =
            (settings.velocity_limit, horizon.nominal_velocity.get(i))
        {
            for j in 0..NQ {
                let up = 2 * (i * NQ + j);
                let base = nominal[j] + offset[NQ + j];
                if up + 1 < NG {
                    out.h[up] = limit - base;
                    out.h[up + 1] = limit + base;
                }
            }
        }
        for c in 0..NV {
            out.lower[i * NV + c] = horizon.input_lower[i][c];
            out.upper[i * NV + c] = horizon.input_upper[i][c];
        }
    }
    ws.offset = offset;
    add_hierarchy(
        settings,
        tasks,
        horizon,
        &ws.hierarchy_rows,
        &offset,
        point,
        NP,
        out,
    )?;

    // Terminal cost on state NP, then backward over the stages: q = Σ_i S_iᵀ h_i + inputs.
    let mut term = CostBlock::<T, NT, NX, 1>::zeros();
    term.value = horizon.terminal.value;
    term.dx = horizon.terminal.dx;
    term.weight_factor = horizon
        .terminal
        .weight
        .cholesky()
        .ok_or(CondenseError::WeightNotPositiveDefinite)?
        .l();
    let terminal = block_gradient(&term, &offset, settings.terminal_weight);
    let mut constant = terminal.constant;
    let mut adjoint = terminal.state;
    for i in (0..NP).rev() {
        let (Some(stage), Some(sigma)) = (horizon.stage(i), ws.offsets.get(i)) else {
            continue;
        };
        let task = block_gradient(&stage.task, sigma, lit(1.0));
        let force = block_gradient(&stage.force, sigma, lit(1.0));
        let h = task.state + force.state;
        let input = adjoint_step(
            stage.dt,
            &stage.a_velocity,
            &stage.b_velocity,
            &h,
            &mut adjoint,
        );
        for c in 0..NV {
            out.q[i * NV + c] = input[c] + task.input[c] + force.input[c];
        }
        constant += task.constant + force.constant;
    }
    out.cost_constant = constant;
    add_block_hessian(
        &term,
        &ws.sens,
        BlockColumns {
            state_columns: slack,
            input_column: None,
        },
        &mut ws.task_rows,
        &mut out.p,
        settings.terminal_weight,
    );

    // Input regularisation and the slack.
    for c in 0..slack {
        out.p[(c, c)] += lit::<T>(2.0) * settings.input_regularisation;
    }
    if settings.velocity_increment_weight > lit(0.0) {
        let w2 = lit::<T>(2.0) * settings.velocity_increment_weight;
        for (i, stage) in horizon.stages().enumerate() {
            let column = i * NV;
            for a in 0..NV {
                for b in 0..=a {
                    let mut v = lit::<T>(0.0);
                    for j in 0..NQ {
                        v += stage.b_velocity[(j, a)] * stage.b_velocity[(j, b)];
                    }
                    out.p[(column + a, column + b)] += w2 * v;
                }
            }
        }
    }
    match settings.hierarchy {
        HierarchyMode::Elastic { .. } => {
            // The rows are in cost units (`HierarchyMode::row_scale`): the slack costs 1.
            out.q[slack] = lit(1.0);
            out.p[(slack, slack)] = settings.input_regularisation;
            out.lower[slack] = lit(0.0);
            out.upper[slack] = infinity();
        }
        HierarchyMode::Hard | HierarchyMode::Off => {
            // A dead variable: strictly convex, optimum 0, no bounds.
            out.p[(slack, slack)] = lit(1.0);
            out.lower[slack] = -infinity::<T>();
            out.upper[slack] = infinity();
        }
    }
    // The cost blocks filled the lower triangle: mirror it.
    for c in 0..NZ {
        for r in (c + 1)..NZ {
            out.p[(c, r)] = out.p[(r, c)];
        }
    }
    Ok(())
}

/// `+∞` in `T`.
pub fn infinity<T: Real>() -> T {
    lit::<T>(1.0) / lit::<T>(0.0)
}

/// The hierarchy constraints of state `state` from its rows `G = J S^q` (cached) and offset
/// `σ` (see the module docs).
#[allow(clippy::too_many_arguments)]
fn add_hierarchy<
    T: Real,
    const NQ: usize,
    const NX: usize,
    const NV: usize,
    const NE: usize,
    const NT: usize,
    const NC: usize,
    const NP: usize,
    const NZ: usize,
    const NEQ: usize,
    const NG: usize,
    const NH: usize,
    const NRH: usize,
    const NQL: usize,
    const NGR: usize,
>(
    settings: &CondenseSettings<T>,
    tasks: &[TaskRow<T>; NT],
    horizon: &Horizon<T, NQ, NX, NV, NE, NT, NC, NP>,
    rows: &StateRows<T, NT, NV, NP, NGR>,
    offset: &SVector<T, NX>,
    point: &SVector<T, NZ>,
    state: usize,
    out: &mut HorizonQcqp<T, NZ, NEQ, NG, NH, NRH, NQL>,
) -> Result<(), CondenseError> {
    if matches!(settings.hierarchy, HierarchyMode::Off) {
        return Ok(());
    }
    let Some(geo) = horizon.geometry.get(state.wrapping_sub(1)) else {
        return Ok(());
    };
    // S_i (so G) is zero past the inputs before state i: those are the columns stored.
    let block = rows.state(state);
    let columns = (block.len() / NT.max(1)).min(NZ);
    let g = |r: usize, c: usize| block.get(c * NT + r).copied().unwrap_or(lit(0.0));
    let depends = block.iter().any(|&v| v != lit(0.0));
    if !depends {
        return Ok(());
    }
    // a = r − J σ^q
    let mut a = geo.residual;
    for r in 0..NT {
        for j in 0..NQ {
            a[r] -= geo.jacobian[(r, j)] * offset[j];
        }
    }
    // ē = a − G z̄
    let mut e_bar = a;
    for r in 0..NT {
        for c in 0..columns {
            e_bar[r] -= g(r, c) * point[c];
        }
    }
    let levels = tasks.iter().map(|t| t.level).max().unwrap_or(0);
    // Every coefficient times `k` (`HierarchyMode::row_scale`), the factor columns times `√k`.
    let k = settings.hierarchy.row_scale();
    let two = lit::<T>(2.0);
    let two_k = two * k;
    let root_two_k = sqrt(two_k);
    for level in 0..levels {
        let index = out.active_hierarchy;
        if index >= NH {
            return Err(CondenseError::HierarchyCapacity);
        }
        let mut constant = settings.hierarchy_margin;
        let mut rank = 0;
        for (r, task) in tasks.iter().enumerate() {
            if task.level == level {
                // ‖a_k − G_k z‖²: factor column √2 G_rᵀ, linear −2 a_r G_r, constant a_r² (each
                // times k).
                if rank >= NRH {
                    return Err(CondenseError::HierarchyCapacity);
                }
                for col in 0..columns {
                    let gr = g(r, col);
                    out.quad_l[(col, index * NRH + rank)] = root_two_k * gr;
                    out.quad_q[(col, index)] -= two_k * a[r] * gr;
                }
                constant += a[r] * a[r];
                rank += 1;
            } else if task.level == level + 1 {
                // −‖ē_r‖² + 2 ē_r G_r (z − z̄)
                let mut g_dot_point = lit::<T>(0.0);
                for col in 0..columns {
                    let gr = g(r, col);
                    out.quad_q[(col, index)] += two_k * e_bar[r] * gr;
                    g_dot_point += gr * point[col];
                }
                constant -= e_bar[r] * e_bar[r] + two * e_bar[r] * g_dot_point;
            }
        }
        if let HierarchyMode::Elastic { .. } = settings.hierarchy {
            out.quad_q[(NZ - 1, index)] = lit(-1.0);
        }
        out.quad_r[index] = k * constant;
        out.quad_state[index] = state;
        out.active_hierarchy += 1;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::Horizon;

    /// A horizon of `NP` stages of a one-joint robot (two states, one input).
    type Ring<const NP: usize> = Horizon<f64, 1, 2, 1, 0, 1, 0, NP>;

    /// Stage `k` is ring entry `(first + k) % NP` for `k < NP` and absent from `NP` on, also
    /// after the ring has advanced past its end.
    #[test]
    fn the_ring_gives_stage_k_at_first_plus_k_and_none_past_the_horizon() {
        let mut h = Ring::<3>::zeros();
        for shift in [0, 2, 2] {
            h.advance(shift);
            for k in 0..3 {
                let at = (h.first + k) % 3;
                assert!(
                    core::ptr::eq(h.stage(k).unwrap(), &h.stages[at]),
                    "stage {k}"
                );
            }
            assert!(h.stage(3).is_none() && h.stage_mut(3).is_none() && h.stage(4).is_none());
        }
        assert_eq!(h.first, 1, "advanced by 4 in a ring of 3");
        assert_eq!(h.stages().count(), 3);
    }

    /// An empty horizon has no stage and advancing it is a no-op (no division by `NP = 0`).
    #[test]
    fn an_empty_horizon_advances_without_moving() {
        let mut h = Ring::<0>::zeros();
        h.advance(5);
        assert_eq!(h.first, 0);
        assert!(h.stage(0).is_none() && h.stages().next().is_none());
    }
}
