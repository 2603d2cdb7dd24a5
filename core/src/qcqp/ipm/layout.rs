//! The workspace layout of the iteration, in one place: how [`super::solve`] carves the caller's
//! buffer ([`crate::qcqp::Workspace`], `Dims::workspace_len` scalars) into the iteration's named
//! vectors ([`Vectors`]) and the dense KKT solver's buffers, and how the polish and the
//! active-set method borrow those that are free while they run ([`polish_scratch`]).

use crate::qcqp::dims::Dims;
use crate::qcqp::dims::{K_VECTORS, M_VECTORS, N_VECTORS, Q_VECTORS};
use crate::qcqp::kkt::DenseKkt;
use crate::qcqp::kkt::KKT_M_VECTORS;
#[cfg(feature = "active-set")]
use crate::qcqp::working_set;
#[cfg(feature = "active-set")]
use nalgebra::RealField;

/// The iteration's n-vectors (`x` … `tmp_n` of [`Vectors`]), the first of the workspace's
/// `N_VECTORS`.
const ITERATION_N_VECTORS: usize = 7;

/// The iteration's named vectors.
pub(super) struct Vectors<'a, T> {
    pub(super) x: &'a mut [T],
    pub(super) x1: &'a mut [T],
    pub(super) dx: &'a mut [T],
    pub(super) rx: &'a mut [T],
    pub(super) rhs_x: &'a mut [T],
    pub(super) px: &'a mut [T],
    pub(super) tmp_n: &'a mut [T],
    pub(super) z: &'a mut [T],
    pub(super) s: &'a mut [T],
    pub(super) bc: &'a mut [T],
    pub(super) rz: &'a mut [T],
    pub(super) lambda: &'a mut [T],
    pub(super) w: &'a mut [T],
    pub(super) z1: &'a mut [T],
    pub(super) dz: &'a mut [T],
    pub(super) ds: &'a mut [T],
    pub(super) d_s: &'a mut [T],
    pub(super) rhs_z: &'a mut [T],
    pub(super) tmp_a: &'a mut [T],
    pub(super) tmp_b: &'a mut [T],
    pub(super) eta: &'a mut [T],
}

pub(super) fn next<'a, T>(rest: &mut &'a mut [T], len: usize) -> &'a mut [T] {
    let whole = core::mem::take(rest);
    let (head, tail) = whole.split_at_mut(len.min(whole.len()));
    *rest = tail;
    head
}

impl<'a, T> Vectors<'a, T> {
    fn carve(d: Dims, mut nv: &'a mut [T], mut mv: &'a mut [T], eta: &'a mut [T]) -> Self {
        let (n, m) = (d.n, d.m());
        Vectors {
            x: next(&mut nv, n),
            x1: next(&mut nv, n),
            dx: next(&mut nv, n),
            rx: next(&mut nv, n),
            rhs_x: next(&mut nv, n),
            px: next(&mut nv, n),
            tmp_n: next(&mut nv, n),
            z: next(&mut mv, m),
            s: next(&mut mv, m),
            bc: next(&mut mv, m),
            rz: next(&mut mv, m),
            lambda: next(&mut mv, m),
            w: next(&mut mv, m),
            z1: next(&mut mv, m),
            dz: next(&mut mv, m),
            ds: next(&mut mv, m),
            d_s: next(&mut mv, m),
            rhs_z: next(&mut mv, m),
            tmp_a: next(&mut mv, m),
            tmp_b: next(&mut mv, m),
            eta,
        }
    }
}

#[cfg(feature = "active-set")]
/// The polish's and the active-set method's buffers: the iteration's vectors and the KKT
/// solver's, which both are free of while they run.
pub(super) fn polish_scratch<'b, T: RealField + Copy>(
    dims: Dims,
    vec: &'b mut Vectors<'_, T>,
    kkt: &'b mut DenseKkt<'_, T>,
) -> working_set::WorkingSetScratch<'b, T> {
    let (n, m) = (dims.n, dims.m());
    let (mut spare_n, mut spare_m): (&mut [T], &mut [T]) = (kkt.scratch_n, kkt.scratch_m);
    let (fixed, hv) = (next(&mut spare_n, n), next(&mut spare_n, n));
    let (corr_y, active) = (next(&mut spare_m, m), next(&mut spare_m, m));
    let (mut qvec, mut kvec): (&mut [T], &mut [T]) = (kkt.qvec, kkt.kvec);
    let lam = next(&mut qvec, dims.n_quad);
    let schur_diag = next(&mut kvec, dims.k());
    working_set::WorkingSetScratch {
        x: &mut *vec.x1,
        dx: &mut *vec.dx,
        rhs_x: &mut *vec.rhs_x,
        err_x: &mut *vec.rx,
        corr_x: &mut *vec.px,
        hv,
        fixed,
        kx_diag: kkt.kx_diag,
        active,
        nu: &mut *vec.z1,
        ry: &mut *vec.tmp_a,
        err_y: &mut *vec.dz,
        corr_y,
        z: &mut *vec.ds,
        s: &mut *vec.d_s,
        bc: &*vec.bc,
        grads: kkt.u,
        lam,
        v: kkt.v,
        schur: kkt.schur,
        schur_diag,
        newton_steps: 0,
    }
}

#[cfg(feature = "active-set")]
/// Runs `f` on the iterate `(x, z, s)` and the [`polish_scratch`] carved from the rest of
/// `vec` and `kkt` (the iterate is lent out while the scratch borrows its neighbours).
pub(super) fn with_polish_scratch<T: RealField + Copy, R>(
    dims: Dims,
    vec: &mut Vectors<'_, T>,
    kkt: &mut DenseKkt<'_, T>,
    f: impl FnOnce(&mut [T], &mut [T], &mut [T], &mut working_set::WorkingSetScratch<'_, T>) -> R,
) -> R {
    let (x, z, s) = (
        core::mem::take(&mut vec.x),
        core::mem::take(&mut vec.z),
        core::mem::take(&mut vec.s),
    );
    let out = f(x, z, s, &mut polish_scratch(dims, vec, kkt));
    vec.x = x;
    vec.z = z;
    vec.s = s;
    out
}

/// Carves the workspace buffer (`dims.workspace_len()` scalars, [`Dims`]) into the iteration's
/// vectors and the KKT solver's buffers. The order is the layout: `N_VECTORS` vectors of length
/// `n` (the iteration's [`ITERATION_N_VECTORS`], the KKT's diagonal and the rest its scratch), `M_VECTORS` of
/// length `m` (the iteration's, then the KKT's `KKT_M_VECTORS`), `K_VECTORS` of length `k`, the
/// `k × n` and `k × k` blocks of the quadratic constraints' Schur complement, `n_quad × n`
/// gradients, `Q_VECTORS` of length `n_quad` (the KKT's, then the scaling's `η`).
pub(super) fn carve_workspace<'a, T>(
    d: Dims,
    buf: &'a mut [T],
) -> (Vectors<'a, T>, DenseKkt<'a, T>) {
    let (n, m, k, nq) = (d.n, d.m(), d.k(), d.n_quad);
    let mut rest: &mut [T] = buf;
    let vectors_n = next(&mut rest, ITERATION_N_VECTORS * n);
    let kx_diag = next(&mut rest, n);
    let scratch_n = next(&mut rest, (N_VECTORS - ITERATION_N_VECTORS - 1) * n);
    let vectors_m = next(&mut rest, (M_VECTORS - KKT_M_VECTORS) * m);
    let scratch_m = next(&mut rest, KKT_M_VECTORS * m);
    let kvec = next(&mut rest, K_VECTORS * k);
    let v = next(&mut rest, k * n);
    let schur = next(&mut rest, k * k);
    let u = next(&mut rest, nq * n);
    let qvec = next(&mut rest, (Q_VECTORS - 1) * nq);
    let eta = next(&mut rest, nq);
    let kkt = DenseKkt {
        kx_diag,
        scratch_n,
        scratch_m,
        v,
        schur,
        kvec,
        u,
        qvec,
    };
    (Vectors::carve(d, vectors_n, vectors_m, eta), kkt)
}
