//! Per-thread workspaces, as Pinocchio splits `Model` from `Data`: the model stays immutable and
//! shared, and the buffers an evaluation writes (kinematics, full-length coordinate vectors) are
//! kept per thread and per scalar type and reused, instead of being allocated on every block
//! evaluation (a Hessian evaluates each block once per input pair).
//!
//! [`with_workspace`] lends this thread's [`Workspace`] for `T`. It is taken out of the
//! thread's cache for the call and put back after, so a nested call (another scalar type, or
//! the same one from inside `f`) gets its own workspace rather than a borrow conflict.

use crate::multibody::Kinematics;
use crate::scalar::Real;
use std::any::{Any, TypeId};
use std::cell::RefCell;

/// Buffers for one block evaluation in scalar `T`; they are resized by whoever fills them.
pub struct Workspace<T> {
    pub kin: Kinematics<T>,
    /// Full-length coordinate vectors (q, qdot, qddot, zeros).
    pub q: Vec<T>,
    pub qd: Vec<T>,
    pub qdd: Vec<T>,
    pub zero: Vec<T>,
}

impl<T: Real> Workspace<T> {
    fn new() -> Self {
        Workspace { kin: Kinematics::empty(), q: vec![], qd: vec![], qdd: vec![], zero: vec![] }
    }
}

thread_local! {
    static CACHE: RefCell<Vec<(TypeId, Box<dyn Any>)>> = const { RefCell::new(Vec::new()) };
}

/// Run `f` with this thread's workspace for `T`.
pub fn with_workspace<T: Real, R>(f: impl FnOnce(&mut Workspace<T>) -> R) -> R {
    let id = TypeId::of::<T>();
    let taken = CACHE.with(|c| {
        let mut c = c.borrow_mut();
        let i = c.iter().position(|(t, _)| *t == id)?;
        Some(c.swap_remove(i).1)
    });
    let mut ws: Box<Workspace<T>> = match taken {
        Some(b) => b.downcast().expect("workspace of the type it is keyed by"),
        None => Box::new(Workspace::new()),
    };
    let r = f(&mut ws);
    CACHE.with(|c| c.borrow_mut().push((id, ws)));
    r
}

/// `v` as `n` zeros with `vals` at `idx` (a full-length vector from a block's inputs), keeping
/// its allocation.
pub fn scatter_into<T: Real>(v: &mut Vec<T>, n: usize, idx: &[usize], vals: &[T]) {
    v.clear();
    v.resize(n, T::zero());
    for (&i, &x) in idx.iter().zip(vals) {
        v[i] = x;
    }
}

/// `v` as `n` zeros, keeping its allocation.
pub fn zeros_into<T: Real>(v: &mut Vec<T>, n: usize) {
    v.clear();
    v.resize(n, T::zero());
}
