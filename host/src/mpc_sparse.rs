//! The horizon QCQP in sparse form, with the predicted states kept as variables: the other
//! form an off-the-shelf sparse solver (Clarabel) can be given, so that the benchmark compares
//! hmpc against Clarabel's faster form (issue 5).
//!
//! Variables `w = [δv_0; …; δv_{NP−1}; s; δx_1; …; δx_{NP}]`: the condensed decision vector
//! `z` first (same order, so `w[..NZ]` is directly comparable), then the states. The dynamics
//! `δx_{i+1} = A_i δx_i + B_i δv_i + d_i` become equalities, every cost block and hierarchy
//! constraint touches only its own stage's variables, so `P`, `A` and the cone rows are
//! block-sparse. It is the same problem as [`condense`](hmpc_core::mpc::condense::condense)
//! builds (the test `mpc_sparse` checks that both give the same `z`).

use crate::clarabel_ref::{reference_settings, solve_clarabel};
use crate::qcqp::{QcqpProblem, QcqpResult, QuadConstraint};
use hmpc_core::linearise::TaskRow;
use hmpc_core::model::RobotModel;
use hmpc_core::mpc::condense::{CondenseSettings, HierarchyMode, Horizon, HorizonQcqp};
use hmpc_core::mpc::controller::{Mpc, NominalSource};
use hmpc_core::mpc::stage::CostBlock;
use nalgebra::{SMatrix, SVector};

/// Dense row-major builder with named variable offsets.
struct Builder {
    problem: QcqpProblem,
    eq_rows: Vec<(Vec<(usize, f64)>, f64)>,
    /// The objective's constant (a [`QcqpProblem`] has none).
    constant: f64,
}

/// The sparse form of a horizon QCQP: the problem in `w`, and the constant its objective
/// leaves out, so that `½wᵀPw + qᵀw + cost_constant` is the plan's cost (the condensed
/// [`HorizonQcqp::cost`] at `z = w[..NZ]` when the states are those the dynamics give).
pub struct SparseForm {
    /// The QCQP in `w = [z; δx_1; …; δx_NP]`.
    pub problem: QcqpProblem,
    /// `Σ scale ‖Lᵀ c‖²` over the cost squares, `c` a square's constant residual.
    pub cost_constant: f64,
}

impl Builder {
    fn add_p(&mut self, i: usize, j: usize, v: f64) {
        let n = self.problem.n;
        self.problem.p[i * n + j] += v;
    }

    /// Adds `scale ‖Lᵀ (Σ_k M_k y_k + c)‖²` where each `(M_k, offset_k)` maps variables at
    /// `offset_k` (or a constant vector when `offset_k` is `None`) into the residual.
    fn add_square<const R: usize>(
        &mut self,
        weight_factor: &SMatrix<f64, R, R>,
        terms: &[(&[f64], usize, Option<usize>)],
        constant: &SVector<f64, R>,
        scale: f64,
    ) {
        // Residual rows Lᵀ M over the touched variables, and the constant Lᵀ c.
        let mut cols: Vec<(usize, SVector<f64, R>)> = Vec::new();
        let mut c = *constant;
        for (matrix, width, offset) in terms {
            // `matrix` is R × width, column-major (nalgebra storage).
            for col in 0..*width {
                let m = SVector::<f64, R>::from_column_slice(&matrix[col * R..(col + 1) * R]);
                match offset {
                    Some(o) => cols.push((o + col, m)),
                    None => c += m,
                }
            }
        }
        let lt = weight_factor.transpose();
        let rows: Vec<(usize, SVector<f64, R>)> =
            cols.into_iter().map(|(j, m)| (j, lt * m)).collect();
        let c = lt * c;
        self.constant += scale * c.norm_squared();
        for (i, ri) in &rows {
            for (j, rj) in &rows {
                self.add_p(*i, *j, 2.0 * scale * ri.dot(rj));
            }
            self.problem.q[*i] += 2.0 * scale * ri.dot(&c);
        }
    }
}

/// The sparse form of the horizon `horizon` (linearisation point `point` of the hierarchy's
/// concave part, as given to `condense`). `condensed` is the condensed QCQP of the same plan;
/// only its list of constrained states is read, so both forms carry the same constraints.
#[allow(clippy::too_many_arguments)]
pub fn sparse_problem<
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
    settings: &CondenseSettings<f64>,
    tasks: &[TaskRow<f64>; NT],
    horizon: &Horizon<f64, NQ, NX, NV, NE, NT, NC, NP>,
    condensed: &HorizonQcqp<f64, NZ, NEQ, NG, NH, NRH, NQL>,
    point: &SVector<f64, NZ>,
) -> SparseForm {
    let slack = NP * NV;
    let x_at = |i: usize| NZ + (i - 1) * NX; // δx_i, i ≥ 1
    let n = NZ + NP * NX;
    let mut b = Builder {
        problem: QcqpProblem::new(n),
        eq_rows: Vec::new(),
        constant: 0.0,
    };
    // Predicted states at the linearisation point (for the hierarchy's tangent).
    let mut x_bar = vec![horizon.initial_deviation];
    for (i, stage) in horizon.stages().enumerate() {
        let v = SVector::<f64, NV>::from_fn(|c, _| point[i * NV + c]);
        x_bar.push(stage.a() * x_bar[i] + stage.b() * v + stage.d);
    }

    for (i, stage) in horizon.stages().enumerate() {
        let v_at = i * NV;
        add_block(
            &mut b,
            &stage.task,
            i,
            v_at,
            x_at,
            &horizon.initial_deviation,
        );
        add_block(
            &mut b,
            &stage.force,
            i,
            v_at,
            x_at,
            &horizon.initial_deviation,
        );
        // Dynamics: δx_{i+1} − A δx_i − B δv_i = d (δx_0 is data).
        let (a, b_in) = (stage.a(), stage.b());
        for r in 0..NX {
            let mut row = vec![(x_at(i + 1) + r, 1.0)];
            let mut rhs = stage.d[r];
            for k in 0..NX {
                if i == 0 {
                    rhs += a[(r, k)] * horizon.initial_deviation[k];
                } else {
                    row.push((x_at(i) + k, -a[(r, k)]));
                }
            }
            for c in 0..NV {
                row.push((v_at + c, -b_in[(r, c)]));
            }
            b.eq_rows.push((row, rhs));
        }
        // Stage equalities E_x δx_i + E_v δv_i + e = 0.
        for r in 0..NE {
            let mut row = Vec::new();
            let mut rhs = -stage.eq_value[r];
            for k in 0..NX {
                if i == 0 {
                    rhs -= stage.eq_dx[(r, k)] * horizon.initial_deviation[k];
                } else {
                    row.push((x_at(i) + k, stage.eq_dx[(r, k)]));
                }
            }
            for c in 0..NV {
                row.push((v_at + c, stage.eq_dv[(r, c)]));
            }
            b.eq_rows.push((row, rhs));
        }
        // Velocity limits on δx_{i+1}.
        if let (Some(limit), Some(nominal)) =
            (settings.velocity_limit, horizon.nominal_velocity.get(i))
        {
            for j in 0..NQ {
                let col = x_at(i + 1) + NQ + j;
                let mut up = vec![0.0; n];
                up[col] = 1.0;
                let mut lo = vec![0.0; n];
                lo[col] = -1.0;
                b.problem.g.extend(up);
                b.problem.h.push(limit - nominal[j]);
                b.problem.g.extend(lo);
                b.problem.h.push(limit + nominal[j]);
            }
        }
        for c in 0..NV {
            b.problem.lower[v_at + c] = horizon.input_lower[i][c];
            b.problem.upper[v_at + c] = horizon.input_upper[i][c];
        }
        // The velocity-increment cost through the states, not through B:
        // w ‖δq̇_{i+1} − (A δx_i + d)^v‖², which the dynamics make w ‖B^v δv_i‖².
        if settings.velocity_increment_weight > 0.0 {
            let ev = SMatrix::<f64, NQ, NX>::from_fn(|r, c| if c == NQ + r { 1.0 } else { 0.0 });
            let ev_a = -(ev * stage.a());
            let mut constant = -(ev * stage.d);
            let mut terms: Vec<(&[f64], usize, Option<usize>)> =
                vec![(ev.as_slice(), NX, Some(x_at(i + 1)))];
            if i == 0 {
                constant += ev_a * horizon.initial_deviation;
            } else {
                terms.push((ev_a.as_slice(), NX, Some(x_at(i))));
            }
            b.add_square(
                &SMatrix::<f64, NQ, NQ>::identity(),
                &terms,
                &constant,
                settings.velocity_increment_weight,
            );
        }
    }
    // Terminal cost on δx_NP.
    let terminal_factor = horizon
        .terminal
        .weight
        .cholesky()
        .map(|c| c.l())
        .unwrap_or_else(SMatrix::zeros);
    b.add_square(
        &terminal_factor,
        &[(horizon.terminal.dx.as_slice(), NX, Some(x_at(NP)))],
        &horizon.terminal.value,
        settings.terminal_weight,
    );
    // Hierarchy on the same states as the condensed problem.
    let active = condensed.active_hierarchy.min(NH);
    let mut constrained_states: Vec<usize> = condensed.quad_state[..active].to_vec();
    constrained_states.dedup();
    for &state in &constrained_states {
        add_hierarchy(
            &mut b,
            settings,
            tasks,
            horizon,
            state,
            x_at(state),
            &x_bar[state],
            slack,
        );
    }
    // Input regularisation and the slack, as the condensed form.
    for c in 0..slack {
        b.add_p(c, c, 2.0 * settings.input_regularisation);
    }
    match settings.hierarchy {
        HierarchyMode::Elastic { .. } => {
            // In cost units (`HierarchyMode::row_scale`), as the condensed form.
            b.problem.q[slack] = 1.0;
            b.add_p(slack, slack, settings.input_regularisation);
            b.problem.lower[slack] = 0.0;
        }
        HierarchyMode::Hard | HierarchyMode::Off => b.add_p(slack, slack, 1.0),
    }
    for (row, rhs) in std::mem::take(&mut b.eq_rows) {
        let mut dense = vec![0.0; n];
        for (j, v) in row {
            dense[j] += v;
        }
        b.problem.a.extend(dense);
        b.problem.b.push(rhs);
    }
    SparseForm {
        problem: b.problem,
        cost_constant: b.constant,
    }
}

/// A stage cost block on `(δx_i, δv_i)`; at `i = 0` the state part is a constant.
fn add_block<const R: usize, const NX: usize, const NV: usize>(
    b: &mut Builder,
    block: &CostBlock<f64, R, NX, NV>,
    i: usize,
    v_at: usize,
    x_at: impl Fn(usize) -> usize,
    initial: &SVector<f64, NX>,
) {
    let x_offset = (i >= 1).then(|| x_at(i));
    let x_constant = if i == 0 {
        block.dx * initial
    } else {
        SVector::zeros()
    };
    if block.drop_cross_term {
        // ‖Lᵀ(C_x δx + c)‖² + ‖Lᵀ C_v δv‖² + 2 cᵀ W C_v δv (the paper's (32)).
        let c = block.value + x_constant;
        // At i = 0 the state part is the constant `c` alone.
        let state: Vec<(&[f64], usize, Option<usize>)> = x_offset
            .map(|o| (block.dx.as_slice(), NX, Some(o)))
            .into_iter()
            .collect();
        b.add_square(&block.weight_factor, &state, &c, 1.0);
        b.add_square(
            &block.weight_factor,
            &[(block.dv.as_slice(), NV, Some(v_at))],
            &SVector::zeros(),
            1.0,
        );
        let w = block.weight_factor * block.weight_factor.transpose();
        let lin = block.dv.transpose() * (w * block.value);
        for col in 0..NV {
            b.problem.q[v_at + col] += 2.0 * lin[col];
        }
    } else {
        let mut terms: Vec<(&[f64], usize, Option<usize>)> =
            vec![(block.dv.as_slice(), NV, Some(v_at))];
        if let Some(o) = x_offset {
            terms.push((block.dx.as_slice(), NX, Some(o)));
        }
        b.add_square(
            &block.weight_factor,
            &terms,
            &(block.value + x_constant),
            1.0,
        );
    }
}

/// The convexified hierarchy at `state` on its `δq` (see the condenser's module docs), with
/// `e = r − J δq` and the concave part linearised at the predicted `δq̄`.
#[allow(clippy::too_many_arguments)]
fn add_hierarchy<
    const NQ: usize,
    const NX: usize,
    const NV: usize,
    const NE: usize,
    const NT: usize,
    const NC: usize,
    const NP: usize,
>(
    b: &mut Builder,
    settings: &CondenseSettings<f64>,
    tasks: &[TaskRow<f64>; NT],
    horizon: &Horizon<f64, NQ, NX, NV, NE, NT, NC, NP>,
    state: usize,
    x_offset: usize,
    x_bar: &SVector<f64, NX>,
    slack: usize,
) {
    let geo = &horizon.geometry[state - 1];
    let n = b.problem.n;
    let levels = tasks.iter().map(|t| t.level).max().unwrap_or(0);
    // The condensed form's units: every coefficient times k, the factor columns times √k.
    let k = settings.hierarchy.row_scale();
    for level in 0..levels {
        let mut l_cols = Vec::new();
        let mut q = vec![0.0; n];
        let mut r = settings.hierarchy_margin;
        for (row, task) in tasks.iter().enumerate() {
            let jac = geo.jacobian.row(row);
            if task.level == level {
                let mut col = vec![0.0; n];
                for j in 0..NQ {
                    col[x_offset + j] = (2.0 * k).sqrt() * jac[j];
                    q[x_offset + j] -= 2.0 * k * geo.residual[row] * jac[j];
                }
                l_cols.push(col);
                r += geo.residual[row] * geo.residual[row];
            } else if task.level == level + 1 {
                let mut j_dq_bar = 0.0;
                for j in 0..NQ {
                    j_dq_bar += jac[j] * x_bar[j];
                }
                let e_bar = geo.residual[row] - j_dq_bar;
                for j in 0..NQ {
                    q[x_offset + j] += 2.0 * k * e_bar * jac[j];
                }
                r -= e_bar * e_bar + 2.0 * e_bar * j_dq_bar;
            }
        }
        if let HierarchyMode::Elastic { .. } = settings.hierarchy {
            q[slack] = -1.0;
        }
        r *= k;
        b.problem.quadratic.push(QuadConstraint { l_cols, q, r });
    }
}

/// One re-plan with Clarabel on the sparse form: [`Mpc::build`] (linearise + condense, the
/// condensed QCQP only supplies which states carry hierarchy constraints), the sparse form,
/// Clarabel. Returns Clarabel's result; `z = x[..NZ]`.
#[allow(clippy::too_many_arguments)]
pub fn plan_clarabel_sparse<
    Model,
    Source,
    const NQ: usize,
    const NA: usize,
    const NC: usize,
    const NX: usize,
    const NU: usize,
    const NV: usize,
    const NE: usize,
    const NT: usize,
    const K: usize,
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
    mpc: &mut Mpc<f64, NQ, NA, NC, NX, NU, NV, NE, NT, K, NP, NZ, NEQ, NG, NH, NRH, NQL, NZP, NGR>,
    model: &Model,
    nominal: &Source,
    index: usize,
    state: &SVector<f64, NX>,
    tolerance: f64,
) -> Result<QcqpResult, String>
where
    Model: RobotModel<NQ, NA, NC>,
    Source: NominalSource<f64, NX, NU, NT>,
{
    mpc.build(model, nominal, index, state)
        .map_err(|e| format!("build: {e:?}"))?;
    let settings = mpc.settings;
    let rows = mpc.task_rows().map_err(|e| format!("tasks: {e:?}"))?;
    let sparse = sparse_problem(
        &settings.condense,
        &rows,
        mpc.horizon(),
        &mpc.qcqp,
        mpc.linearisation_point(),
    );
    solve_clarabel(&sparse.problem, reference_settings(tolerance))
}
