//! Host side of the QCQP solver: an owned problem with run-time sizes, its JSON file format,
//! and the hmpc runner (the core's one algorithm on `Vec`-backed buffers, in `f64` or `f32`).
//!
//! The Clarabel reference lives in [`crate::clarabel_ref`] and returns the same [`QcqpResult`].

#![allow(clippy::needless_range_loop)]

use hmpc_core::qcqp::{
    self, DataError, Dims, Info, ProblemRef, Settings, Start, Status, Workspace,
};
use nalgebra::{DMatrix, RealField};
use serde_json::Value;

/// One quadratic constraint `½‖Lᵀx‖² + qᵀx + r ≤ 0`, i.e. `P_i = L Lᵀ`.
#[derive(Clone, Debug, PartialEq)]
pub struct QuadConstraint {
    /// Columns of `L` (each of length `n`); the rank of `P_i`.
    pub l_cols: Vec<Vec<f64>>,
    /// Linear term.
    pub q: Vec<f64>,
    /// Constant.
    pub r: f64,
}

/// A QCQP with run-time sizes (dense, row-major):
/// minimise `½xᵀPx + qᵀx` s.t. `A x = b`, `G x ≤ h`, `lower ≤ x ≤ upper`, quadratic constraints.
#[derive(Clone, Debug, PartialEq)]
pub struct QcqpProblem {
    /// Number of variables.
    pub n: usize,
    /// `P`, `n × n` row-major, symmetric PSD.
    pub p: Vec<f64>,
    /// Linear cost.
    pub q: Vec<f64>,
    /// `A`, `n_eq × n` row-major.
    pub a: Vec<f64>,
    /// `b` (its length is `n_eq`).
    pub b: Vec<f64>,
    /// `G`, `n_ineq × n` row-major.
    pub g: Vec<f64>,
    /// `h` (its length is `n_ineq`).
    pub h: Vec<f64>,
    /// Lower bounds (`−∞` for none).
    pub lower: Vec<f64>,
    /// Upper bounds (`+∞` for none).
    pub upper: Vec<f64>,
    /// Quadratic constraints in factored form.
    pub quadratic: Vec<QuadConstraint>,
}

/// Result of a solve by either solver.
#[derive(Clone, Debug, PartialEq)]
pub struct QcqpResult {
    /// `"hmpc"` or `"clarabel"`.
    pub solver: &'static str,
    /// How the solve ended.
    pub status: Status,
    /// Primal point (solution; for infeasibility statuses whatever the solver left).
    pub x: Vec<f64>,
    /// `½xᵀPx + qᵀx` (`+∞` primal infeasible, `−∞` dual infeasible).
    pub objective: f64,
    /// Solver-reported dual objective (hmpc's active set and polish: `objective − gap`).
    pub dual_objective: f64,
    /// Solver-reported duality gap (hmpc: `|zᵀs|` for the active set and polish, else
    /// `|objective − dual objective|`; Clarabel: `|objective − dual objective|`).
    pub gap: f64,
    /// Interior-point iterations.
    pub iterations: usize,
    /// Solver-reported primal residual.
    pub primal_residual: f64,
    /// Solver-reported dual residual.
    pub dual_residual: f64,
    /// Multipliers of the quadratic constraints (empty if unavailable).
    pub quad_multipliers: Vec<f64>,
    /// hmpc only: the point is the active-set polish of the interior-point solution.
    pub polished: bool,
    /// hmpc only: the point came from the active-set method tried before the interior point.
    pub active_set: bool,
    /// hmpc only: Newton steps of the working-set method (the active set's, or the polish's).
    pub newton_steps: usize,
}

impl QcqpProblem {
    /// An unconstrained problem with `P = 0`, `q = 0` of `n` variables.
    pub fn new(n: usize) -> Self {
        QcqpProblem {
            n,
            p: vec![0.0; n * n],
            q: vec![0.0; n],
            a: Vec::new(),
            b: Vec::new(),
            g: Vec::new(),
            h: Vec::new(),
            lower: vec![f64::NEG_INFINITY; n],
            upper: vec![f64::INFINITY; n],
            quadratic: Vec::new(),
        }
    }

    /// The largest rank among the quadratic constraints.
    pub fn max_rank(&self) -> usize {
        self.quadratic
            .iter()
            .map(|c| c.l_cols.len())
            .max()
            .unwrap_or(0)
    }

    /// Dimensions for the core solver.
    pub fn dims(&self) -> Dims {
        Dims {
            n: self.n,
            n_eq: self.b.len(),
            n_ineq: self.h.len(),
            n_quad: self.quadratic.len(),
            rank: self.max_rank(),
        }
    }

    /// Adds a quadratic constraint `½xᵀPx + qᵀx + r ≤ 0` from a dense `P` (row-major), checking
    /// that it is symmetric and PSD (the error names `field`) and factoring it as `L Lᵀ`.
    pub fn push_dense_quadratic(
        &mut self,
        field: &str,
        p: &[f64],
        q: Vec<f64>,
        r: f64,
    ) -> Result<(), String> {
        let l_cols = factor_psd(field, p, self.n)?;
        self.quadratic.push(QuadConstraint { l_cols, q, r });
        Ok(())
    }

    /// `½xᵀPx + qᵀx` at `x`.
    pub fn objective(&self, x: &[f64]) -> f64 {
        let n = self.n;
        let mut value = 0.0;
        for i in 0..n {
            let px: f64 = (0..n).map(|j| self.p[i * n + j] * x[j]).sum();
            value += x[i] * (0.5 * px + self.q[i]);
        }
        value
    }

    /// Largest constraint violation at `x` (equalities, inequalities, bounds, quadratic).
    pub fn max_violation(&self, x: &[f64]) -> f64 {
        let n = self.n;
        let dot = |row: &[f64]| row.iter().zip(x).map(|(a, b)| a * b).sum::<f64>();
        let mut worst: f64 = 0.0;
        for (i, bi) in self.b.iter().enumerate() {
            worst = worst.max((dot(&self.a[i * n..(i + 1) * n]) - bi).abs());
        }
        for (i, hi) in self.h.iter().enumerate() {
            worst = worst.max(dot(&self.g[i * n..(i + 1) * n]) - hi);
        }
        for j in 0..n {
            worst = worst.max(self.lower[j] - x[j]).max(x[j] - self.upper[j]);
        }
        for c in &self.quadratic {
            let sq: f64 = c.l_cols.iter().map(|l| dot(l).powi(2)).sum();
            worst = worst.max(0.5 * sq + dot(&c.q) + c.r);
        }
        worst
    }

    /// Solves with the hmpc interior-point method in precision `T`.
    pub fn solve_hmpc<T: RealField + Copy>(
        &self,
        settings: &Settings<T>,
    ) -> Result<QcqpResult, DataError> {
        self.solve_hmpc_from(settings, Start::Cold, None, None)
    }

    /// As [`QcqpProblem::solve_hmpc`], starting from `x0` (and conic duals `z0`, layout of
    /// [`Dims`]) when `start` is a warm start.
    pub fn solve_hmpc_from<T: RealField + Copy>(
        &self,
        settings: &Settings<T>,
        start: Start,
        x0: Option<&[f64]>,
        z0: Option<&[f64]>,
    ) -> Result<QcqpResult, DataError> {
        let dims = self.dims();
        let conv = |v: &[f64]| {
            v.iter()
                .map(|x| nalgebra::convert::<f64, T>(*x))
                .collect::<Vec<T>>()
        };
        let mut p = conv(&self.p);
        let (q, a, b, g, h) = (
            conv(&self.q),
            conv(&self.a),
            conv(&self.b),
            conv(&self.g),
            conv(&self.h),
        );
        let (lower, upper) = (conv(&self.lower), conv(&self.upper));
        let rank = dims.rank;
        let mut quad_l = vec![T::zero(); dims.n_quad * rank * self.n];
        let mut quad_q = Vec::with_capacity(dims.n_quad * self.n);
        let mut quad_r = Vec::with_capacity(dims.n_quad);
        for (i, c) in self.quadratic.iter().enumerate() {
            for (k, col) in c.l_cols.iter().enumerate() {
                let start = (i * rank + k) * self.n;
                for (dst, src) in quad_l[start..start + self.n].iter_mut().zip(col) {
                    *dst = nalgebra::convert(*src);
                }
            }
            quad_q.extend(conv(&c.q));
            quad_r.push(nalgebra::convert(c.r));
        }
        let mut problem = ProblemRef {
            dims,
            p: &mut p,
            q: &q,
            a: &a,
            b: &b,
            g: &g,
            h: &h,
            lower: &lower,
            upper: &upper,
            quad_l: &quad_l,
            quad_q: &quad_q,
            quad_r: &quad_r,
        };
        // Sizes past what fits (the file format's limits keep far below) are a data error, not
        // an allocation abort.
        let len = dims.workspace_len();
        if len > 1 << 30 {
            return Err(DataError::Length {
                field: "workspace buffer",
                expected: len,
            });
        }
        let mut buffer = vec![T::zero(); len];
        let mut ws = Workspace::from_buffer(dims, &mut buffer)?;
        if let Some(x0) = x0 {
            for (dst, src) in ws.x_mut().iter_mut().zip(x0) {
                *dst = nalgebra::convert(*src);
            }
        }
        if let Some(z0) = z0 {
            for (dst, src) in ws.z_mut().iter_mut().zip(z0) {
                *dst = nalgebra::convert(*src);
            }
        }
        let info: Info<T> = qcqp::solve(&mut problem, &mut ws, settings, start)?;
        let back = |v: T| nalgebra::try_convert::<T, f64>(v).unwrap_or(f64::NAN);
        Ok(QcqpResult {
            solver: "hmpc",
            status: info.status,
            x: ws.x().iter().map(|v| back(*v)).collect(),
            objective: back(info.objective),
            dual_objective: back(info.dual_objective),
            gap: back(info.gap),
            iterations: info.iterations,
            primal_residual: back(info.primal_residual),
            dual_residual: back(info.dual_residual),
            quad_multipliers: (0..dims.n_quad)
                .map(|i| ws.quad_multiplier(i).map_or(f64::NAN, back))
                .collect(),
            polished: info.polished,
            active_set: info.active_set,
            newton_steps: info.newton_steps,
        })
    }
}

/// Factors a dense symmetric PSD matrix as `L Lᵀ` (columns `√λ_k v_k` of the nonzero
/// eigenpairs). Errors name `field`.
pub fn factor_psd(field: &str, p: &[f64], n: usize) -> Result<Vec<Vec<f64>>, String> {
    if p.len() != n * n {
        return Err(format!("{field} must be {n}×{n}"));
    }
    let scale = p.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for i in 0..n {
        for j in 0..i {
            let (u, l) = (p[i * n + j], p[j * n + i]);
            if (u - l).abs() > 1e-9 * scale.max(1.0) {
                return Err(format!(
                    "{field} is not symmetric: entry ({i},{j}) = {u} but ({j},{i}) = {l}"
                ));
            }
        }
    }
    if scale == 0.0 {
        return Ok(Vec::new());
    }
    let m = DMatrix::from_fn(n, n, |i, j| 0.5 * (p[i * n + j] + p[j * n + i]));
    let eig = m.symmetric_eigen();
    let lmax = eig.eigenvalues.iter().fold(0.0f64, |a, v| a.max(*v));
    let lmin = eig.eigenvalues.iter().fold(f64::INFINITY, |a, v| a.min(*v));
    if lmin < -1e-9 * lmax.max(scale) {
        return Err(format!(
            "{field} is not positive semidefinite: it has the eigenvalue {lmin:e}"
        ));
    }
    let mut cols = Vec::new();
    for (k, lambda) in eig.eigenvalues.iter().enumerate() {
        if *lambda > 1e-13 * lmax {
            let root = lambda.sqrt();
            cols.push(
                eig.eigenvectors
                    .column(k)
                    .iter()
                    .map(|v| v * root)
                    .collect(),
            );
        }
    }
    Ok(cols)
}

/// Reads a dense matrix field: an array of equal-length rows of numbers.
fn read_matrix(
    v: &Value,
    field: &str,
    cols: Option<usize>,
) -> Result<(usize, usize, Vec<f64>), String> {
    let rows = v
        .as_array()
        .ok_or_else(|| format!("`{field}` must be an array of rows"))?;
    let mut out = Vec::new();
    let mut width = cols;
    for (i, row) in rows.iter().enumerate() {
        let row = row
            .as_array()
            .ok_or_else(|| format!("`{field}[{i}]` must be an array of numbers"))?;
        match width {
            Some(w) if w != row.len() => {
                return Err(format!(
                    "`{field}[{i}]` has {} entries, expected {w}",
                    row.len()
                ))
            }
            _ => width = Some(row.len()),
        }
        for (j, x) in row.iter().enumerate() {
            out.push(read_number(x, &format!("{field}[{i}][{j}]"))?);
        }
    }
    Ok((rows.len(), width.unwrap_or(0), out))
}

fn read_number(v: &Value, field: &str) -> Result<f64, String> {
    let x = v
        .as_f64()
        .ok_or_else(|| format!("`{field}` must be a finite number, got {v}"))?;
    if x.is_finite() {
        Ok(x)
    } else {
        Err(format!("`{field}` must be finite"))
    }
}

fn read_vector(v: &Value, field: &str, len: Option<usize>) -> Result<Vec<f64>, String> {
    let items = v
        .as_array()
        .ok_or_else(|| format!("`{field}` must be an array of numbers"))?;
    if let Some(len) = len {
        if items.len() != len {
            return Err(format!(
                "`{field}` has {} entries, expected {len}",
                items.len()
            ));
        }
    }
    items
        .iter()
        .enumerate()
        .map(|(i, x)| read_number(x, &format!("{field}[{i}]")))
        .collect()
}

/// Bounds: numbers or `null` (no bound).
fn read_bounds(v: &Value, field: &str, n: usize, none: f64) -> Result<Vec<f64>, String> {
    let items = v
        .as_array()
        .ok_or_else(|| format!("`{field}` must be an array"))?;
    if items.len() != n {
        return Err(format!(
            "`{field}` has {} entries, expected {n}",
            items.len()
        ));
    }
    items
        .iter()
        .enumerate()
        .map(|(i, x)| {
            if x.is_null() {
                Ok(none)
            } else {
                read_number(x, &format!("{field}[{i}]"))
            }
        })
        .collect()
}

fn present<'a>(obj: &'a serde_json::Map<String, Value>, key: &str) -> Option<&'a Value> {
    obj.get(key).filter(|v| !v.is_null())
}

/// The largest problem a QCQP file may hold (checked before anything of that size is
/// allocated): the dense solver's memory grows as `n²` and `k·n`, its time as `k³`.
pub mod limits {
    /// File size, bytes.
    pub const FILE_BYTES: u64 = 16 << 20;
    /// Variables `n`.
    pub const VARIABLES: usize = 1000;
    /// Equality plus inequality rows plus quadratic constraints (the Schur complement's `k`).
    pub const ROWS: usize = 1000;
}

fn array_len(obj: &serde_json::Map<String, Value>, key: &str) -> usize {
    present(obj, key)
        .and_then(Value::as_array)
        .map_or(0, Vec::len)
}

impl QcqpProblem {
    /// Parses the JSON file format (see the README, "QCQP file format"). Errors name the field;
    /// a key given twice and a problem past [`limits`] are errors too.
    pub fn from_json(text: &str) -> Result<Self, String> {
        let root: Value = strict_json::parse(text).map_err(|e| format!("malformed JSON: {e}"))?;
        let obj = root.as_object().ok_or("the file must hold a JSON object")?;
        let n = array_len(obj, "q");
        if n > limits::VARIABLES {
            return Err(format!(
                "`q` has {n} entries: at most {} variables",
                limits::VARIABLES
            ));
        }
        let rows = array_len(obj, "A") + array_len(obj, "G") + array_len(obj, "quadratic");
        if rows > limits::ROWS {
            return Err(format!(
                "`A`, `G` and `quadratic` have {rows} rows together: at most {}",
                limits::ROWS
            ));
        }
        for key in obj.keys() {
            if !["P", "q", "A", "b", "G", "h", "lower", "upper", "quadratic"]
                .contains(&key.as_str())
            {
                return Err(format!("unknown field `{key}`"));
            }
        }
        let q = read_vector(obj.get("q").ok_or("missing field `q`")?, "q", None)?;
        let n = q.len();
        if n == 0 {
            return Err("`q` must not be empty".into());
        }
        let mut problem = QcqpProblem::new(n);
        problem.q = q;
        if let Some(p) = present(obj, "P") {
            let (rows, _, data) = read_matrix(p, "P", Some(n))?;
            if rows != n {
                return Err(format!(
                    "`P` has {rows} rows, expected {n} (the length of `q`)"
                ));
            }
            factor_psd("`P`", &data, n)?;
            problem.p = data;
        }
        let read_pair = |mk: &str, vk: &str| -> Result<(Vec<f64>, Vec<f64>), String> {
            let rows = match present(obj, mk) {
                Some(m) => {
                    let (rows, _, data) = read_matrix(m, mk, Some(n))?;
                    (rows, data)
                }
                None => (0, Vec::new()),
            };
            let rhs = match present(obj, vk) {
                Some(v) => read_vector(v, vk, Some(rows.0))?,
                None if rows.0 == 0 => Vec::new(),
                None => return Err(format!("`{mk}` is given but `{vk}` is missing")),
            };
            Ok((rows.1, rhs))
        };
        (problem.a, problem.b) = read_pair("A", "b")?;
        (problem.g, problem.h) = read_pair("G", "h")?;
        if let Some(v) = present(obj, "lower") {
            problem.lower = read_bounds(v, "lower", n, f64::NEG_INFINITY)?;
        }
        if let Some(v) = present(obj, "upper") {
            problem.upper = read_bounds(v, "upper", n, f64::INFINITY)?;
        }
        for j in 0..n {
            if problem.lower[j] > problem.upper[j] {
                return Err(format!("`lower[{j}]` is above `upper[{j}]`"));
            }
        }
        if let Some(list) = present(obj, "quadratic") {
            let list = list
                .as_array()
                .ok_or("`quadratic` must be an array of objects")?;
            for (i, c) in list.iter().enumerate() {
                let field = format!("quadratic[{i}]");
                let c = c
                    .as_object()
                    .ok_or_else(|| format!("`{field}` must be an object"))?;
                for key in c.keys() {
                    if !["P", "q", "r"].contains(&key.as_str()) {
                        return Err(format!("unknown field `{field}.{key}`"));
                    }
                }
                let p = match present(c, "P") {
                    Some(p) => {
                        let (rows, _, data) = read_matrix(p, &format!("{field}.P"), Some(n))?;
                        if rows != n {
                            return Err(format!("`{field}.P` has {rows} rows, expected {n}"));
                        }
                        data
                    }
                    None => vec![0.0; n * n],
                };
                let qi = match present(c, "q") {
                    Some(v) => read_vector(v, &format!("{field}.q"), Some(n))?,
                    None => vec![0.0; n],
                };
                let r = match present(c, "r") {
                    Some(v) => read_number(v, &format!("{field}.r"))?,
                    None => 0.0,
                };
                problem.push_dense_quadratic(&format!("`{field}.P`"), &p, qi, r)?;
            }
        }
        Ok(problem)
    }
}

pub mod random;
mod strict_json;
