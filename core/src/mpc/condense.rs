//! Condensing the horizon into one dense QCQP in the stacked input deviations (21)–(27).
//!
//! Decision vector `z = [δv_0; …; δv_{NP−1}; s]` (`NZ = NP·NV + 1`), where `s ≥ 0` is the
//! elastic slack of the hierarchy constraints. The states are eliminated by the recursion
//! `δx_i = S_i δV + σ_i` with `S_0 = 0`, `σ_0 = δx_0` and
//! `S_{i+1} = A_i S_i + B_i E_i`, `σ_{i+1} = A_i σ_i + d_i` (`E_i` selects block `i`), the
//! condensed form of (22)–(23). One `NX × NZ` sensitivity is kept at a time.
//!
//! The hierarchy (24) between consecutive priority levels `k ≫ k+1` at state `i` is made
//! convex (DESIGN §3 item 3): with `e_k ≈ a_k − G_k δV` (`a_k = r_k − J_k σ_i^q`,
//! `G_k = J_k S_i^q`, `r_k = x^d_k − f_k(q^d_i)` the nominal's residual), the concave
//! `−‖e_{k+1}‖²` is replaced by its tangent at the linearisation point `δV̄`:
//! `‖a_k − G_k δV‖² − ‖ē‖² + 2ēᵀG_{k+1}(δV − δV̄) + m ≤ s`, `ē = a_{k+1} − G_{k+1} δV̄`.
//! Since `‖·‖²` is convex its tangent is below it, so a point that satisfies this satisfies
//! the (linearised-kinematics) hierarchy: an inner approximation. In factored form
//! `½ zᵀ L Lᵀ z` with `L = √2 G_kᵀ` (rank = rows of task `k`). States whose `δq` does not
//! depend on `δV` (`δq_1` under explicit Euler) carry no constraint.

mod kernels;

use super::stage::{CostBlock, Stage};
use crate::linearise::{TaskGeometry, TaskRow, TerminalLinearisation};
use crate::real::{fill, lit, sqrt, Real};
use kernels::{
    add_cost_block, add_cost_block_pair, left_mul_columns, propagate_sensitivity, BlockColumns,
};
use nalgebra::{SMatrix, SVector};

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

/// Constant settings of the condensed QCQP.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CondenseSettings<T> {
    /// Regularisation `μ` on every input deviation (`μ ‖δv‖²`), keeps `P` definite.
    pub input_regularisation: T,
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

/// Buffers of the condenser (one sensitivity at a time, no large stack temporaries).
#[derive(Clone, Debug, PartialEq)]
pub struct CondenseWorkspace<T, const NX: usize, const NZ: usize, const NT: usize, const NC: usize>
{
    sens: SMatrix<T, NX, NZ>,
    sens_next: SMatrix<T, NX, NZ>,
    offset: SVector<T, NX>,
    offset_next: SVector<T, NX>,
    task_rows: SMatrix<T, NT, NZ>,
    force_rows: SMatrix<T, NC, NZ>,
    geometry_rows: SMatrix<T, NT, NZ>,
}

impl<T: Real, const NX: usize, const NZ: usize, const NT: usize, const NC: usize>
    CondenseWorkspace<T, NX, NZ, NT, NC>
{
    /// Zeroed buffers.
    pub fn new() -> Self {
        Self {
            sens: SMatrix::zeros(),
            sens_next: SMatrix::zeros(),
            offset: SVector::zeros(),
            offset_next: SVector::zeros(),
            task_rows: SMatrix::zeros(),
            force_rows: SMatrix::zeros(),
            geometry_rows: SMatrix::zeros(),
        }
    }

    /// Predicted state deviation after the last `condense` for input `z`: only valid for the
    /// terminal state (the workspace keeps the last sensitivity).
    pub fn terminal_state(&self, z: &SVector<T, NZ>) -> SVector<T, NX> {
        let mut x = self.offset;
        x.gemv(lit(1.0), &self.sens, z, lit(1.0));
        x
    }
}

impl<T: Real, const NX: usize, const NZ: usize, const NT: usize, const NC: usize> Default
    for CondenseWorkspace<T, NX, NZ, NT, NC>
{
    fn default() -> Self {
        Self::new()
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
    pub(crate) stages: [Stage<T, NX, NV, NE, NT, NC>; NP],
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
    pub fn stage(&self, k: usize) -> Option<&Stage<T, NX, NV, NE, NT, NC>> {
        self.stages.get(self.ring_index(k)?)
    }

    /// Stage `k`, mutable (`None` for `k ≥ NP`).
    pub fn stage_mut(&mut self, k: usize) -> Option<&mut Stage<T, NX, NV, NE, NT, NC>> {
        let at = self.ring_index(k)?;
        self.stages.get_mut(at)
    }

    /// The stages in horizon order.
    pub fn stages(&self) -> impl Iterator<Item = &Stage<T, NX, NV, NE, NT, NC>> + '_ {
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
>(
    settings: &CondenseSettings<T>,
    tasks: &[TaskRow<T>; NT],
    horizon: &Horizon<T, NQ, NX, NV, NE, NT, NC, NP>,
    point: &SVector<T, NZ>,
    ws: &mut CondenseWorkspace<T, NX, NZ, NT, NC>,
    out: &mut HorizonQcqp<T, NZ, NEQ, NG, NH, NRH, NQL>,
) -> Result<(), CondenseError> {
    if NZ != NP * NV + 1 || NEQ != NP * NE || NX != 2 * NQ || NQL != NH * NRH || NP == 0 {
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
    let slack = NP * NV;
    fill(&mut out.p, lit(0.0));
    fill(&mut out.q, lit(0.0));
    out.cost_constant = lit(0.0);
    fill(&mut out.a_t, lit(0.0));
    fill(&mut out.b, lit(0.0));
    fill(&mut out.quad_l, lit(0.0));
    fill(&mut out.quad_q, lit(0.0));
    fill(&mut out.quad_r, lit(0.0));
    out.active_hierarchy = 0;
    fill(&mut ws.sens, lit(0.0));
    fill(&mut ws.sens_next, lit(0.0));
    ws.offset = horizon.initial_deviation;

    for (i, stage) in horizon.stages().enumerate() {
        let column = i * NV;
        // Hierarchy at state i (geometry index i − 1), for i ≥ 1.
        if i >= 1 {
            if let Some(geo) = horizon.geometry.get(i - 1) {
                add_hierarchy(settings, tasks, geo, ws, point, i, column, out)?;
            }
        }
        // Equalities of stage i: E_x (S δV + σ) + E_v δv_i + e = 0.
        for r in 0..NE {
            let row = i * NE + r;
            let mut rhs = -stage.eq_value[r];
            for k in 0..NX {
                rhs -= stage.eq_dx[(r, k)] * ws.offset[k];
            }
            for c in 0..column {
                let mut v = lit::<T>(0.0);
                for k in 0..NX {
                    v += stage.eq_dx[(r, k)] * ws.sens[(k, c)];
                }
                out.a_t[(c, row)] = v;
            }
            for c in 0..NV {
                out.a_t[(column + c, row)] = stage.eq_dv[(r, c)];
            }
            out.b[row] = rhs;
        }
        // S_i is non-zero only in the columns of the inputs before it.
        let columns = BlockColumns {
            state_columns: column,
            input_column: Some(column),
        };
        add_cost_block_pair(
            (&stage.task, &mut ws.task_rows),
            (&stage.force, &mut ws.force_rows),
            &ws.sens,
            &ws.offset,
            columns,
            &mut out.p,
            &mut out.q,
            &mut out.cost_constant,
        );
        // Propagate: S ← A S + B E_i, σ ← A σ + d.
        propagate_sensitivity(
            &stage.a,
            &stage.b,
            &ws.sens,
            &mut ws.sens_next,
            column,
            column,
        );
        core::mem::swap(&mut ws.sens, &mut ws.sens_next);
        ws.offset_next = stage.d;
        ws.offset_next
            .gemv(lit(1.0), &stage.a, &ws.offset, lit(1.0));
        core::mem::swap(&mut ws.offset, &mut ws.offset_next);
        // Velocity limits on state i + 1: |q̇^d + S^v z + σ^v| ≤ v_max.
        if let (Some(limit), Some(nominal)) =
            (settings.velocity_limit, horizon.nominal_velocity.get(i))
        {
            for j in 0..NQ {
                let up = 2 * (i * NQ + j);
                let base = nominal[j] + ws.offset[NQ + j];
                for c in 0..NZ {
                    let s = ws.sens[(NQ + j, c)];
                    out.g_t[(c, up)] = s;
                    out.g_t[(c, up + 1)] = -s;
                }
                out.h[up] = limit - base;
                out.h[up + 1] = limit + base;
            }
        }
        for c in 0..NV {
            out.lower[column + c] = horizon.input_lower[i][c];
            out.upper[column + c] = horizon.input_upper[i][c];
        }
    }
    // Terminal state NP: hierarchy and terminal cost.
    add_hierarchy(
        settings,
        tasks,
        &horizon.geometry[NP - 1],
        ws,
        point,
        NP,
        slack,
        out,
    )?;
    let mut term = CostBlock::<T, NT, NX, 1>::zeros();
    term.value = horizon.terminal.value;
    term.dx = horizon.terminal.dx;
    term.weight_factor = horizon
        .terminal
        .weight
        .cholesky()
        .ok_or(CondenseError::WeightNotPositiveDefinite)?
        .l();
    add_cost_block(
        &term,
        &ws.sens,
        &ws.offset,
        BlockColumns {
            state_columns: slack,
            input_column: None,
        },
        &mut ws.task_rows,
        &mut out.p,
        &mut out.q,
        &mut out.cost_constant,
        settings.terminal_weight,
    );

    // Input regularisation and the slack.
    for c in 0..slack {
        out.p[(c, c)] += lit::<T>(2.0) * settings.input_regularisation;
    }
    match settings.hierarchy {
        HierarchyMode::Elastic { penalty } => {
            out.q[slack] = penalty;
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

#[allow(clippy::too_many_arguments)]
fn add_hierarchy<
    T: Real,
    const NQ: usize,
    const NX: usize,
    const NT: usize,
    const NC: usize,
    const NZ: usize,
    const NEQ: usize,
    const NG: usize,
    const NH: usize,
    const NRH: usize,
    const NQL: usize,
>(
    settings: &CondenseSettings<T>,
    tasks: &[TaskRow<T>; NT],
    geo: &TaskGeometry<T, NT, NQ>,
    ws: &mut CondenseWorkspace<T, NX, NZ, NT, NC>,
    point: &SVector<T, NZ>,
    state: usize,
    columns: usize,
    out: &mut HorizonQcqp<T, NZ, NEQ, NG, NH, NRH, NQL>,
) -> Result<(), CondenseError> {
    if matches!(settings.hierarchy, HierarchyMode::Off) {
        return Ok(());
    }
    // G = J S^q (NT × NZ), a = r − J σ^q; S_i (so G) is zero past its first `columns`.
    let columns = columns.min(NZ);
    left_mul_columns(&geo.jacobian, &ws.sens, columns, &mut ws.geometry_rows);
    let depends = (0..columns).any(|c| (0..NT).any(|r| ws.geometry_rows[(r, c)] != lit(0.0)));
    if !depends {
        return Ok(());
    }
    let mut a = geo.residual;
    for r in 0..NT {
        for j in 0..NQ {
            a[r] -= geo.jacobian[(r, j)] * ws.offset[j];
        }
    }
    // ē = a − G z̄
    let mut e_bar = a;
    for r in 0..NT {
        for c in 0..columns {
            e_bar[r] -= ws.geometry_rows[(r, c)] * point[c];
        }
    }
    let levels = tasks.iter().map(|t| t.level).max().unwrap_or(0);
    let two = lit::<T>(2.0);
    let root_two = sqrt(two);
    for level in 0..levels {
        let index = out.active_hierarchy;
        if index >= NH {
            return Err(CondenseError::HierarchyCapacity);
        }
        let mut constant = settings.hierarchy_margin;
        let mut rank = 0;
        for (r, task) in tasks.iter().enumerate() {
            if task.level == level {
                // ‖a_k − G_k z‖²: factor column √2 G_rᵀ, linear −2 a_r G_r, constant a_r².
                if rank >= NRH {
                    return Err(CondenseError::HierarchyCapacity);
                }
                for col in 0..columns {
                    let g = ws.geometry_rows[(r, col)];
                    out.quad_l[(col, index * NRH + rank)] = root_two * g;
                    out.quad_q[(col, index)] -= two * a[r] * g;
                }
                constant += a[r] * a[r];
                rank += 1;
            } else if task.level == level + 1 {
                // −‖ē_r‖² + 2 ē_r G_r (z − z̄)
                let mut g_dot_point = lit::<T>(0.0);
                for col in 0..columns {
                    let g = ws.geometry_rows[(r, col)];
                    out.quad_q[(col, index)] += two * e_bar[r] * g;
                    g_dot_point += g * point[col];
                }
                constant -= e_bar[r] * e_bar[r] + two * e_bar[r] * g_dot_point;
            }
        }
        if let HierarchyMode::Elastic { .. } = settings.hierarchy {
            out.quad_q[(NZ - 1, index)] = lit(-1.0);
        }
        out.quad_r[index] = constant;
        out.quad_state[index] = state;
        out.active_hierarchy += 1;
    }
    Ok(())
}
