//! One stage of the horizon in the form the condenser consumes.
//!
//! A stage maps its decision input `δv_i` (`NV` entries) and state deviation `δx_i` to
//! - the next state deviation `δx_{i+1} = A δx_i + B δv_i + d`, with the explicit Euler
//!   structure of (20) (`crate::linearise`): the position rows of `A` are `[I, Δt I]` and those
//!   of `B` are zero, so a stage keeps `Δt` and the velocity rows only (half of `A` and `B`:
//!   6.4 KB of the MPC's static RAM in f32 for Scorpio's ten stages);
//! - `NE` equality rows `E_x δx_i + E_v δv_i + e = 0`,
//! - two cost blocks (task acceleration error, constraint force), each an affine residual
//!   `ρ = C_x δx_i + C_v δv_i + c` weighted by `L Lᵀ` (`L` lower triangular).
//!
//! Two ways to build it from a [`StageLinearisation`]:
//! - [`Stage::with_force_variables`]: `δv = δu = [δΓ; δF_c]` (`NV = NA + NC`) and the loop
//!   closure kept as `NE = NC` equalities, as the paper poses (27);
//! - [`Stage::with_force_eliminated`]: the closure rows solved for `δF_c` (the block
//!   `∂h/∂F_c = −J_c M⁻¹ J_cᵀ` is invertible), so `δv = δΓ` (`NV = NA`) and `NE = 0`. This is
//!   the same problem with half the variables and no equalities.

use crate::linearise::{AffineRows, StageLinearisation};
use crate::real::{lit, Real};
use nalgebra::{SMatrix, SVector};

/// Why a stage could not be built.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum StageError {
    /// The stage's const dimensions do not fit the chosen form (e.g. `NV ≠ NA + NC`).
    Dimensions,
    /// The linearisation's position rows are not explicit Euler's (`A`'s `[I, Δt I]`, `B`'s
    /// zeros), which is all a stage stores of them.
    NotExplicitEuler,
    /// A weight matrix is not positive definite.
    WeightNotPositiveDefinite,
    /// `∂h/∂F_c` could not be inverted (constraint Jacobian rank deficient).
    SingularClosure,
}

/// An affine residual with its weight factor: cost `‖Lᵀ (C_x δx + C_v δv + c)‖²`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CostBlock<T, const R: usize, const NX: usize, const NV: usize> {
    /// Residual at the nominal.
    pub value: SVector<T, R>,
    /// `∂ρ/∂δx`.
    pub dx: SMatrix<T, R, NX>,
    /// `∂ρ/∂δv`.
    pub dv: SMatrix<T, R, NV>,
    /// Lower Cholesky factor `L` of the weight `W = L Lᵀ`.
    pub weight_factor: SMatrix<T, R, R>,
    /// Drop the x–v cross term of the square (the paper's (32)).
    pub drop_cross_term: bool,
}

impl<T: Real, const R: usize, const NX: usize, const NV: usize> CostBlock<T, R, NX, NV> {
    /// All zeros.
    pub fn zeros() -> Self {
        Self {
            value: SVector::zeros(),
            dx: SMatrix::zeros(),
            dv: SMatrix::zeros(),
            weight_factor: SMatrix::zeros(),
            drop_cross_term: false,
        }
    }
}

/// One stage of the horizon (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stage<
    T,
    const NQ: usize,
    const NX: usize,
    const NV: usize,
    const NE: usize,
    const NT: usize,
    const NC: usize,
> {
    /// `Δt`: the position rows of `A` are `[I, Δt I]`, those of `B` zero.
    pub dt: T,
    /// Velocity rows `NQ … NX−1` of the state transition `A` (the full matrix: [`Self::a`]).
    pub a_velocity: SMatrix<T, NQ, NX>,
    /// Velocity rows of the input matrix `B` (the full matrix: [`Self::b`]).
    pub b_velocity: SMatrix<T, NQ, NV>,
    /// Affine term `d`.
    pub d: SVector<T, NX>,
    /// Equalities: `E_x`.
    pub eq_dx: SMatrix<T, NE, NX>,
    /// Equalities: `E_v`.
    pub eq_dv: SMatrix<T, NE, NV>,
    /// Equalities: `e`.
    pub eq_value: SVector<T, NE>,
    /// Task acceleration error block.
    pub task: CostBlock<T, NT, NX, NV>,
    /// Constraint-force block (`W_c` on the absolute `F_c`).
    pub force: CostBlock<T, NC, NX, NV>,
}

impl<
        T: Real,
        const NQ: usize,
        const NX: usize,
        const NV: usize,
        const NE: usize,
        const NT: usize,
        const NC: usize,
    > Stage<T, NQ, NX, NV, NE, NT, NC>
{
    /// A stage of zeros: `Δt = 0` and zero velocity rows, so `A` is `[I, 0; 0, 0]` (the
    /// identity of explicit Euler's position rows stays), `B` and everything else zero.
    pub fn zeros() -> Self {
        Self {
            dt: lit(0.0),
            a_velocity: SMatrix::zeros(),
            b_velocity: SMatrix::zeros(),
            d: SVector::zeros(),
            eq_dx: SMatrix::zeros(),
            eq_dv: SMatrix::zeros(),
            eq_value: SVector::zeros(),
            task: CostBlock::zeros(),
            force: CostBlock::zeros(),
        }
    }

    /// `δv = [δΓ; δF_c]`, loop closure as `NC` equality rows (requires `NV = NA + NC`,
    /// `NE = NC`). `force_nominal` is `F^d_c`, `force_weight` the diagonal of `W_c`.
    // Not inlined into the linearisation loop: its locals would sit in that frame, under the
    // model's derivative terms (the firmware's peak stack, `reports/firmware.md`).
    #[inline(never)]
    pub fn with_force_variables<const NA: usize>(
        &mut self,
        lin: &StageLinearisation<T, NQ, NX, NV, NC, NT>,
        force_nominal: &SVector<T, NC>,
        force_weight: T,
        drop_cross_term: bool,
    ) -> Result<(), StageError> {
        if NV != NA + NC || NE != NC || NX != 2 * NQ {
            return Err(StageError::Dimensions);
        }
        self.dt = explicit_euler_step(lin)?;
        for r in 0..NQ {
            for c in 0..NX {
                self.a_velocity[(r, c)] = lin.a[(NQ + r, c)];
            }
            for c in 0..NV {
                self.b_velocity[(r, c)] = lin.b[(NQ + r, c)];
            }
        }
        self.d = lin.defect;
        for r in 0..NE {
            for k in 0..NX {
                self.eq_dx[(r, k)] = lin.closure.dx[(r, k)];
            }
            for k in 0..NV {
                self.eq_dv[(r, k)] = lin.closure.du[(r, k)];
            }
            self.eq_value[r] = lin.closure.value[r];
        }
        set_task_block(
            &mut self.task,
            &lin.task_error,
            &lin.weight,
            drop_cross_term,
        )?;
        self.force = CostBlock::zeros();
        for r in 0..NC {
            self.force.value[r] = force_nominal[r];
            self.force.dv[(r, NA + r)] = lit(1.0);
        }
        set_diagonal_factor(&mut self.force.weight_factor, force_weight)?;
        Ok(())
    }

    /// `δv = δΓ`, with `δF_c = k + K_x δx + K_Γ δΓ` from the linearised closure (requires
    /// `NV = NA`, `NE = 0`; `NU = NA + NC` is the linearisation's input size).
    // As `with_force_variables`: not inlined.
    #[inline(never)]
    pub fn with_force_eliminated<const NU: usize>(
        &mut self,
        lin: &StageLinearisation<T, NQ, NX, NU, NC, NT>,
        force_nominal: &SVector<T, NC>,
        force_weight: T,
        drop_cross_term: bool,
    ) -> Result<(), StageError> {
        if NU != NV + NC || NE != 0 || NX != 2 * NQ {
            return Err(StageError::Dimensions);
        }
        let na = NV;
        // h + H_x δx + H_Γ δΓ + H_F δF = 0  ⇒  δF = −H_F⁻¹ (h + H_x δx + H_Γ δΓ).
        // H_F = −J_c M⁻¹ J_cᵀ is symmetric negative definite: factor −H_F.
        let mut neg_hf = SMatrix::<T, NC, NC>::zeros();
        for r in 0..NC {
            for c in 0..NC {
                neg_hf[(r, c)] =
                    -lit::<T>(0.5) * (lin.closure.du[(r, na + c)] + lin.closure.du[(c, na + r)]);
            }
        }
        let chol = neg_hf.cholesky().ok_or(StageError::SingularClosure)?;
        // δF = (−H_F)⁻¹ (h + H_x δx + H_Γ δΓ)
        let mut k = lin.closure.value;
        let mut kx = lin.closure.dx;
        let mut kg = SMatrix::<T, NC, NV>::zeros();
        for r in 0..NC {
            for c in 0..NV {
                kg[(r, c)] = lin.closure.du[(r, c)];
            }
        }
        chol.solve_mut(&mut k);
        chol.solve_mut(&mut kx);
        chol.solve_mut(&mut kg);

        // Dynamics: A' = A + B_F K_x, B' = B_Γ + B_F K_Γ, d' = d + B_F k (B_F's position
        // rows are zero, so A' and B' keep explicit Euler's position rows).
        self.dt = explicit_euler_step(lin)?;
        self.d = lin.defect;
        for r in 0..NQ {
            let row = NQ + r;
            for c in 0..NX {
                self.a_velocity[(r, c)] = lin.a[(row, c)];
            }
            for c in 0..NV {
                self.b_velocity[(r, c)] = lin.b[(row, c)];
            }
            for f in 0..NC {
                let bf = lin.b[(row, na + f)];
                for c in 0..NX {
                    self.a_velocity[(r, c)] += bf * kx[(f, c)];
                }
                for c in 0..NV {
                    self.b_velocity[(r, c)] += bf * kg[(f, c)];
                }
                self.d[row] += bf * k[f];
            }
        }

        // Task block: substitute δF in the input part. The paper form keeps its PD-only
        // state derivative (it ignores how the constrained map depends on x).
        let mut task = AffineRows::<T, NT, NX, NV>::zeros();
        task.value = lin.task_error.value;
        task.dx = lin.task_error.dx;
        for r in 0..NT {
            for c in 0..NV {
                task.du[(r, c)] = lin.task_error.du[(r, c)];
            }
            for f in 0..NC {
                let tf = lin.task_error.du[(r, na + f)];
                task.value[r] += tf * k[f];
                for c in 0..NV {
                    task.du[(r, c)] += tf * kg[(f, c)];
                }
                if !drop_cross_term {
                    for c in 0..NX {
                        task.dx[(r, c)] += tf * kx[(f, c)];
                    }
                }
            }
        }
        set_task_block(&mut self.task, &task, &lin.weight, drop_cross_term)?;

        self.force = CostBlock::zeros();
        self.force.value = force_nominal + k;
        self.force.dx = kx;
        self.force.dv = kg;
        set_diagonal_factor(&mut self.force.weight_factor, force_weight)?;
        Ok(())
    }

    /// The state transition `A` in full (`[I, Δt I]` over the velocity rows).
    pub fn a(&self) -> SMatrix<T, NX, NX> {
        let mut a = SMatrix::zeros();
        for r in 0..NQ {
            a[(r, r)] = lit(1.0);
            a[(r, NQ + r)] = self.dt;
            for c in 0..NX {
                a[(NQ + r, c)] = self.a_velocity[(r, c)];
            }
        }
        a
    }

    /// The input matrix `B` in full (zero position rows over the velocity rows).
    pub fn b(&self) -> SMatrix<T, NX, NV> {
        let mut b = SMatrix::zeros();
        for r in 0..NQ {
            for c in 0..NV {
                b[(NQ + r, c)] = self.b_velocity[(r, c)];
            }
        }
        b
    }

    /// `A δx + B δv + d`, the next state deviation.
    pub fn next_state(&self, dx: &SVector<T, NX>, dv: &[T]) -> SVector<T, NX> {
        let mut next = self.d;
        for r in 0..NQ {
            next[r] = (next[r] + dx[r]) + self.dt * dx[NQ + r];
            for c in 0..NX {
                next[NQ + r] += self.a_velocity[(r, c)] * dx[c];
            }
            for (c, v) in dv.iter().enumerate().take(NV) {
                next[NQ + r] += self.b_velocity[(r, c)] * *v;
            }
        }
        next
    }
}

/// `Δt` of a linearisation whose position rows are explicit Euler's: `A`'s `[I, Δt I]` and
/// `B`'s zeros (what [`crate::linearise::linearise_stage`] writes), else `NotExplicitEuler`.
fn explicit_euler_step<
    T: Real,
    const NQ: usize,
    const NX: usize,
    const NU: usize,
    const NC: usize,
    const NT: usize,
>(
    lin: &StageLinearisation<T, NQ, NX, NU, NC, NT>,
) -> Result<T, StageError> {
    let dt = lin.a.get((0, NQ)).copied().unwrap_or(lit(0.0));
    for r in 0..NQ.min(NX) {
        for c in 0..NX {
            let euler = if c == r {
                lit(1.0)
            } else if c == NQ + r {
                dt
            } else {
                lit(0.0)
            };
            if lin.a[(r, c)] != euler {
                return Err(StageError::NotExplicitEuler);
            }
        }
        if (0..NU).any(|c| lin.b[(r, c)] != lit(0.0)) {
            return Err(StageError::NotExplicitEuler);
        }
    }
    Ok(dt)
}

fn set_task_block<T: Real, const NT: usize, const NX: usize, const NV: usize>(
    block: &mut CostBlock<T, NT, NX, NV>,
    rows: &AffineRows<T, NT, NX, NV>,
    weight: &SMatrix<T, NT, NT>,
    drop_cross_term: bool,
) -> Result<(), StageError> {
    block.value = rows.value;
    block.dx = rows.dx;
    block.dv = rows.du;
    block.drop_cross_term = drop_cross_term;
    let chol = weight
        .cholesky()
        .ok_or(StageError::WeightNotPositiveDefinite)?;
    block.weight_factor = chol.l();
    Ok(())
}

fn set_diagonal_factor<T: Real, const R: usize>(
    factor: &mut SMatrix<T, R, R>,
    weight: T,
) -> Result<(), StageError> {
    if !crate::real::is_nonnegative(weight) {
        return Err(StageError::WeightNotPositiveDefinite);
    }
    crate::real::fill(factor, lit(0.0));
    let s = crate::real::sqrt(weight);
    for r in 0..R {
        factor[(r, r)] = s;
    }
    Ok(())
}
