//! A sparse symmetric indefinite LDLᵀ for pounce's KKT systems: faer's supernodal
//! factorisation with Bunch-Kaufman pivoting inside each supernode (`faer` 0.24, MIT).
//!
//! Why it exists: on the collocation KKT matrices feral's multifrontal LDLᵀ took three
//! quarters of each pounce iteration (0.195 s for the 12,567-row gait prediction, docs/gait.md),
//! and faer's supernodal kernels factor the same matrices several times faster
//! (docs/kkt-factorisation.md).
//!
//! Two decisions make a factorisation without delayed pivots safe enough here:
//! - **Ordering.** Every row whose diagonal is zero in the first matrix (the constraint rows,
//!   whose diagonal is -δc = 0, and variables that enter linearly) is moved after all of its
//!   neighbours with a nonzero diagonal, except dense ones (global variables). Its pivot has
//!   then received -J W⁻¹ Jᵀ before it is eliminated, instead of being an exact zero that
//!   pivoting confined to one supernode cannot always avoid. The result is put in a postorder
//!   of its elimination tree. The base order is AMD, reverse Cuthill-McKee or the caller's
//!   order by collocation stage (`with_stage_order`), whichever gives the smallest factor.
//!   Tried and dropped: a zero row after only one neighbour (zero pivots), and pairing each
//!   zero row with one neighbour for AMD (a matching): pivots grew to 1e22 on the gait tracking.
//! - **Inertia** is read from the signs of D's 1x1 and 2x2 blocks (Sylvester's law), which is
//!   what pounce's inertia correction needs. A zero pivot (below `ZERO_PIVOT` of the largest)
//!   is reported as singular, so pounce perturbs (δc, δw) and factors again.
//!
//! Pounce refines the unreduced Newton system itself, as IPOPT does, so no refinement here.
//! The factorisation runs sequentially: the same matrix gives the same bits whatever the
//! thread count.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::sparse::linalg::cholesky::{factorize_symbolic_cholesky, CholeskySymbolicParams, SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};
use pounce_linsol::{EMatrixFormat, ESymSolverStatus, SparseSymLinearSolverInterface};

type Index = i32;

/// A pivot whose magnitude is below this fraction of the largest pivot counts as zero. Tiny on
/// purpose: collocation KKT matrices have legitimate pivots 1e-16 of the largest (5e-10 against
/// 2.8e6 on the gait tracking, where feral's inertia agrees); an inaccurate factor shows up in
/// pounce's residual check of the unreduced system instead, which then perturbs.
const ZERO_PIVOT: f64 = 1e-30;

/// The matrix pattern in compressed lower columns, and where each of pounce's triplets goes.
struct Pattern {
    dim: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    /// Triplet k adds into `values[slot[k]]` (pounce may repeat an entry; they are summed).
    slot: Vec<usize>,
}

impl Pattern {
    fn from_triplets(dim: usize, ia: &[Index], ja: &[Index]) -> Option<Pattern> {
        // pounce emits entries of either triangle; fold them onto the lower one.
        let mut entries: Vec<(usize, usize, usize)> = Vec::with_capacity(ia.len() + dim);
        for (k, (&i, &j)) in ia.iter().zip(ja).enumerate() {
            let (i, j) = ((i - 1) as usize, (j - 1) as usize);
            if i >= dim || j >= dim {
                return None;
            }
            entries.push((i.min(j), i.max(j), k));
        }
        // The diagonal is always stored: the factorisation reads every pivot from it.
        for d in 0..dim {
            entries.push((d, d, usize::MAX));
        }
        entries.sort_unstable();
        let mut col_ptr = vec![0usize; dim + 1];
        let mut row_idx = Vec::with_capacity(entries.len());
        let mut slot = vec![0usize; ia.len()];
        let mut last: Option<(usize, usize)> = None;
        for &(col, row, k) in &entries {
            if last != Some((col, row)) {
                row_idx.push(row);
                col_ptr[col + 1] += 1;
                last = Some((col, row));
            }
            if k != usize::MAX {
                slot[k] = row_idx.len() - 1;
            }
        }
        for c in 0..dim {
            col_ptr[c + 1] += col_ptr[c];
        }
        Some(Pattern { dim, col_ptr, row_idx, slot })
    }

    fn symbolic(&self) -> SymbolicSparseColMatRef<'_, usize> {
        SymbolicSparseColMatRef::new_checked(self.dim, self.dim, &self.col_ptr, None, &self.row_idx)
    }

    /// The graph of the pattern, with each row's diagonal classed as zero or not in `values`.
    fn graph(&self, values: &[f64]) -> Graph {
        let n = self.dim;
        let mut zero_diag = vec![false; n];
        let mut neighbours: Vec<Vec<usize>> = vec![Vec::new(); n];
        for c in 0..n {
            for p in self.col_ptr[c]..self.col_ptr[c + 1] {
                let r = self.row_idx[p];
                if r == c {
                    zero_diag[c] = values[p] == 0.0;
                } else {
                    neighbours[c].push(r);
                    neighbours[r].push(c);
                }
            }
        }
        // AMD's definition of a dense row: degree above 10 sqrt(n).
        let dense_degree = (10.0 * (n as f64).sqrt()).max(16.0) as usize;
        let dense = neighbours.iter().map(|list| list.len() > dense_degree).collect();
        Graph { zero_diag, neighbours, dense }
    }

    fn amd(&self) -> Option<Vec<usize>> {
        let n = self.dim;
        let (mut fwd, mut inv) = (vec![0usize; n], vec![0usize; n]);
        let mut mem = MemBuffer::try_new(faer::sparse::linalg::amd::order_maybe_unsorted_scratch::<usize>(n, self.row_idx.len())).ok()?;
        faer::sparse::linalg::amd::order_maybe_unsorted(&mut fwd, &mut inv, self.symbolic(), Default::default(), MemStack::new(&mut mem)).ok()?;
        Some(fwd)
    }
}

/// The pattern's graph: neighbours per row, which rows have a zero diagonal, which are dense.
struct Graph {
    zero_diag: Vec<bool>,
    neighbours: Vec<Vec<usize>>,
    /// Global variables such as a free final time: every row they touch would otherwise wait
    /// for them and move to the end.
    dense: Vec<bool>,
}

impl Graph {
    fn len(&self) -> usize {
        self.zero_diag.len()
    }

    /// `base` with every zero-diagonal row moved after all its neighbours that have a nonzero
    /// diagonal and are not dense (module docs). Returns (forward, inverse).
    fn delay_zero_rows(&self, base: &[usize]) -> (Vec<usize>, Vec<usize>) {
        let n = self.len();
        let counts = |u: usize| !self.zero_diag[u] && !self.dense[u];
        let mut waiting: Vec<usize> = (0..n).map(|v| if self.zero_diag[v] { self.neighbours[v].iter().filter(|&&u| counts(u)).count() } else { 0 }).collect();
        let mut reached = vec![false; n];
        let mut order = Vec::with_capacity(n);
        for &v in base {
            if self.zero_diag[v] {
                reached[v] = true;
                if waiting[v] == 0 {
                    order.push(v);
                }
                continue;
            }
            order.push(v);
            if !counts(v) {
                continue;
            }
            for &z in &self.neighbours[v] {
                if self.zero_diag[z] {
                    waiting[z] -= 1;
                    if waiting[z] == 0 && reached[z] {
                        order.push(z);
                    }
                }
            }
        }
        let mut inv = vec![0usize; n];
        for (k, &v) in order.iter().enumerate() {
            inv[v] = k;
        }
        (order, inv)
    }

    /// The same elimination in a postorder of its elimination tree: the fill is the same, but
    /// columns with nested patterns become consecutive and so form supernodes (a custom order
    /// reaches faer's symbolic analysis as given). Each row still follows its neighbours that
    /// preceded it, since a row is an ancestor of every earlier row it is coupled to.
    fn postordered(&self, fwd: &[usize], inv: &[usize]) -> (Vec<usize>, Vec<usize>) {
        let n = self.len();
        // Elimination tree of the permuted matrix (Liu's algorithm with path compression).
        let mut parent = vec![usize::MAX; n];
        let mut ancestor = vec![usize::MAX; n];
        for j in 0..n {
            for &u in &self.neighbours[fwd[j]] {
                let mut k = inv[u];
                if k >= j {
                    continue;
                }
                while ancestor[k] != usize::MAX && ancestor[k] != j {
                    let next = ancestor[k];
                    ancestor[k] = j;
                    k = next;
                }
                if ancestor[k] == usize::MAX {
                    ancestor[k] = j;
                    parent[k] = j;
                }
            }
        }
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); n];
        let mut roots = Vec::new();
        for k in 0..n {
            match parent[k] {
                usize::MAX => roots.push(k),
                p => children[p].push(k),
            }
        }
        let mut post = Vec::with_capacity(n);
        let mut stack: Vec<(usize, usize)> = Vec::new();
        for &root in &roots {
            stack.push((root, 0));
            while let Some(&mut (v, ref mut next)) = stack.last_mut() {
                if *next < children[v].len() {
                    let child = children[v][*next];
                    *next += 1;
                    stack.push((child, 0));
                } else {
                    post.push(v);
                    stack.pop();
                }
            }
        }
        let order: Vec<usize> = post.iter().map(|&k| fwd[k]).collect();
        let mut new_inv = vec![0usize; n];
        for (k, &v) in order.iter().enumerate() {
            new_inv[v] = k;
        }
        (order, new_inv)
    }

    /// Breadth-first order from `start` over the rows not yet placed, neighbours by increasing
    /// degree; `level` records each visited row's distance (reset by the caller).
    fn breadth_first(&self, start: usize, placed: &[bool], level: &mut [usize]) -> Vec<usize> {
        let mut seen = vec![start];
        level[start] = 0;
        let mut head = 0;
        let mut next = Vec::new();
        while head < seen.len() {
            let v = seen[head];
            head += 1;
            next.clear();
            next.extend(self.neighbours[v].iter().copied().filter(|&u| !placed[u] && level[u] == usize::MAX));
            next.sort_by_key(|&u| (self.neighbours[u].len(), u));
            next.dedup();
            for &u in &next {
                level[u] = level[v] + 1;
                seen.push(u);
            }
        }
        seen
    }

    /// Reverse Cuthill-McKee over the rows that are not dense, then the dense rows: a banded
    /// order that follows the collocation stages without being told them.
    fn reverse_cuthill_mckee(&self) -> Vec<usize> {
        let n = self.len();
        let mut placed = self.dense.clone();
        let mut level = vec![usize::MAX; n];
        let mut order = Vec::with_capacity(n);
        for seed in 0..n {
            if placed[seed] {
                continue;
            }
            // A pseudo-peripheral start: twice, the least-connected row of the last level.
            let mut start = seed;
            for _ in 0..2 {
                let seen = self.breadth_first(start, &placed, &mut level);
                let last = seen.iter().map(|&v| level[v]).max().unwrap_or(0);
                start = seen.iter().copied().filter(|&v| level[v] == last).min_by_key(|&v| (self.neighbours[v].len(), v)).unwrap_or(start);
                for &v in &seen {
                    level[v] = usize::MAX;
                }
            }
            let seen = self.breadth_first(start, &placed, &mut level);
            for &v in &seen {
                placed[v] = true;
            }
            order.extend(seen);
        }
        order.reverse();
        order.extend((0..n).filter(|&v| self.dense[v]));
        order
    }
}

/// The numeric factor of the last matrix.
struct Factor {
    l_values: Vec<f64>,
    subdiag: Vec<f64>,
    pivot_fwd: Vec<usize>,
    pivot_inv: Vec<usize>,
}

/// faer's supernodal Bunch-Kaufman LDLᵀ behind pounce's linear-solver interface.
pub struct FaerLdlt {
    pattern: Option<Pattern>,
    /// pounce writes the triplet values here.
    triplet_values: Vec<f64>,
    /// The matrix in the pattern's compressed lower columns.
    values: Vec<f64>,
    symbolic: Option<SymbolicCholesky<usize>>,
    factor: Option<Factor>,
    workspace: MemBuffer,
    negative_pivots: Index,
    /// The base order the analysis chose.
    ordering: &'static str,
    /// A base order by collocation stage from the caller (`with_stage_order`).
    stage_order: Option<Vec<usize>>,
}

impl Default for FaerLdlt {
    fn default() -> Self {
        FaerLdlt { pattern: None, triplet_values: Vec::new(), values: Vec::new(), symbolic: None, factor: None, workspace: MemBuffer::new(StackReq::EMPTY), negative_pivots: 0, ordering: "", stage_order: None }
    }
}

impl FaerLdlt {
    pub fn new() -> FaerLdlt {
        FaerLdlt::default()
    }

    /// With a base order of the KKT rows by collocation stage (each stage's variables, then its
    /// constraints), tried beside AMD and reverse Cuthill-McKee; ignored if its length is not
    /// the matrix's.
    pub fn with_stage_order(order: Vec<usize>) -> FaerLdlt {
        FaerLdlt { stage_order: Some(order), ..FaerLdlt::default() }
    }

    /// The base order the first factorisation chose ("" before it).
    pub fn ordering(&self) -> &'static str {
        self.ordering
    }

    /// Stored entries of L (with the diagonal) after the first factorisation; 0 before it.
    pub fn factor_len(&self) -> usize {
        self.symbolic.as_ref().map_or(0, |s| s.len_val())
    }

    fn gather_values(&mut self) {
        let pattern = self.pattern.as_ref().expect("structure initialised");
        self.values.clear();
        self.values.resize(pattern.row_idx.len(), 0.0);
        for (k, &v) in self.triplet_values.iter().enumerate() {
            self.values[pattern.slot[k]] += v;
        }
    }

    fn analyse(&mut self) -> bool {
        let pattern = self.pattern.as_ref().expect("structure initialised");
        let n = pattern.dim;
        let graph = pattern.graph(&self.values);
        // Up to three base orders, each with the zero rows delayed; the smaller factor wins
        // (ties: the earlier). AMD suits problems whose stages couple weakly (the inverse
        // problems); the stage order, or without it the banded one, suits long chains of stages.
        let mut best: Option<(SymbolicCholesky<usize>, &'static str)> = None;
        let stages = self.stage_order.clone().filter(|order| is_permutation(order, n));
        let candidates: [(&'static str, Option<Vec<usize>>); 3] = [("AMD", pattern.amd()), ("reverse Cuthill-McKee", Some(graph.reverse_cuthill_mckee())), ("collocation stages", stages)];
        for (name, base) in candidates {
            let Some(base) = base else { continue };
            let (fwd, inv) = graph.delay_zero_rows(&base);
            let (fwd, inv) = graph.postordered(&fwd, &inv);
            let perm = faer::perm::PermRef::new_checked(&fwd, &inv, n);
            // Supernodal always: the simplicial path has no pivoting at all.
            let params = CholeskySymbolicParams { supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SUPERNODAL, ..Default::default() };
            let Ok(symbolic) = factorize_symbolic_cholesky(pattern.symbolic(), Side::Lower, SymmetricOrdering::Custom(perm), params) else { continue };
            if best.as_ref().is_none_or(|(b, _)| symbolic.len_val() < b.len_val()) {
                best = Some((symbolic, name));
            }
        }
        let Some((symbolic, name)) = best else { return false };
        let req = StackReq::any_of(&[symbolic.factorize_numeric_intranode_lblt_scratch::<f64>(Par::Seq, Default::default()), symbolic.solve_in_place_scratch::<f64>(1, Par::Seq)]);
        // Solves with several right-hand sides need more; sized again in `solve` if so.
        let Ok(workspace) = MemBuffer::try_new(req) else { return false };
        self.workspace = workspace;
        self.factor = Some(Factor { l_values: vec![0.0; symbolic.len_val()], subdiag: vec![0.0; n], pivot_fwd: vec![0; n], pivot_inv: vec![0; n] });
        self.symbolic = Some(symbolic);
        self.ordering = name;
        true
    }

    fn factorise(&mut self, check_neg_evals: bool, number_of_neg_evals: Index) -> ESymSolverStatus {
        self.gather_values();
        if self.symbolic.is_none() && !self.analyse() {
            return ESymSolverStatus::FatalError;
        }
        let pattern = self.pattern.as_ref().expect("structure initialised");
        let symbolic = self.symbolic.as_ref().expect("analysed");
        let factor = self.factor.as_mut().expect("analysed");
        if self.values.iter().any(|v| !v.is_finite()) {
            return ESymSolverStatus::FatalError;
        }
        let a = SparseColMatRef::new(pattern.symbolic(), &self.values);
        symbolic.factorize_numeric_intranode_lblt(&mut factor.l_values, &mut factor.subdiag, &mut factor.pivot_fwd, &mut factor.pivot_inv, a, Side::Lower, Par::Seq, MemStack::new(&mut self.workspace), Default::default());
        let SymbolicCholeskyRaw::Supernodal(sn) = symbolic.raw() else { return ESymSolverStatus::FatalError };
        let (negative, smallest, largest) = inertia(sn, &factor.l_values, &factor.subdiag);
        if !(largest.is_finite() && smallest.is_finite()) || smallest <= ZERO_PIVOT * largest {
            return ESymSolverStatus::Singular;
        }
        self.negative_pivots = negative as Index;
        if check_neg_evals && self.negative_pivots != number_of_neg_evals {
            return ESymSolverStatus::WrongInertia;
        }
        ESymSolverStatus::Success
    }

    fn solve(&mut self, nrhs: usize, rhs: &mut [f64]) -> ESymSolverStatus {
        let (Some(symbolic), Some(factor)) = (self.symbolic.as_ref(), self.factor.as_ref()) else { return ESymSolverStatus::FatalError };
        let n = symbolic.nrows();
        let perm = faer::perm::PermRef::new_checked(&factor.pivot_fwd, &factor.pivot_inv, n);
        let lblt = faer::sparse::linalg::cholesky::IntranodeLbltRef::new(symbolic, &factor.l_values, &factor.subdiag, perm);
        let req = symbolic.solve_in_place_scratch::<f64>(nrhs, Par::Seq);
        let mut extra;
        let stack = if req.size_bytes() > self.workspace.len() {
            extra = MemBuffer::new(req);
            MemStack::new(&mut extra)
        } else {
            MemStack::new(&mut self.workspace)
        };
        let x = MatMut::from_column_major_slice_mut(rhs, n, nrhs);
        lblt.solve_in_place_with_conj(Conj::No, x, Par::Seq, stack);
        if rhs.iter().all(|v| v.is_finite()) {
            ESymSolverStatus::Success
        } else {
            ESymSolverStatus::Singular
        }
    }
}

fn is_permutation(order: &[usize], n: usize) -> bool {
    let mut seen = vec![false; n];
    order.len() == n && order.iter().all(|&v| v < n && !std::mem::replace(&mut seen[v], true))
}

/// Negative eigenvalues of D and the smallest and largest pivot magnitude (a 2x2 block counts
/// with its eigenvalues).
fn inertia(sn: &faer::sparse::linalg::cholesky::supernodal::SymbolicSupernodalCholesky<usize>, l_values: &[f64], subdiag: &[f64]) -> (usize, f64, f64) {
    let (mut negative, mut smallest, mut largest) = (0usize, f64::INFINITY, 0.0f64);
    let mut note = |lambda: f64| {
        if lambda < 0.0 {
            negative += 1;
        }
        smallest = smallest.min(lambda.abs());
        largest = largest.max(lambda.abs());
    };
    for s in 0..sn.n_supernodes() {
        let (start, end) = (sn.supernode_begin()[s], sn.supernode_end()[s]);
        let ncols = end - start;
        let nrows = sn.nnz_per_super()[s] + ncols;
        let block = &l_values[sn.col_ptr_for_val()[s]..];
        let d = |j: usize| block[j * nrows + j];
        let mut j = 0;
        while j < ncols {
            let off = subdiag[start + j];
            if off == 0.0 {
                note(d(j));
                j += 1;
            } else {
                // Eigenvalues of [[a, b], [b, c]].
                let (a, c) = (d(j), d(j + 1));
                let mean = 0.5 * (a + c);
                let radius = (0.25 * (a - c) * (a - c) + off * off).sqrt();
                note(mean - radius);
                note(mean + radius);
                j += 2;
            }
        }
    }
    (negative, smallest, largest)
}

impl SparseSymLinearSolverInterface for FaerLdlt {
    fn initialize_structure(&mut self, dim: Index, nonzeros: Index, ia: &[Index], ja: &[Index]) -> ESymSolverStatus {
        let (Ok(dim), Ok(nonzeros)) = (usize::try_from(dim), usize::try_from(nonzeros)) else { return ESymSolverStatus::FatalError };
        if ia.len() != nonzeros || ja.len() != nonzeros {
            return ESymSolverStatus::FatalError;
        }
        let Some(pattern) = Pattern::from_triplets(dim, ia, ja) else { return ESymSolverStatus::FatalError };
        self.pattern = Some(pattern);
        self.triplet_values = vec![0.0; nonzeros];
        self.symbolic = None;
        self.factor = None;
        ESymSolverStatus::Success
    }

    fn values_array_mut(&mut self) -> &mut [f64] {
        &mut self.triplet_values
    }

    fn multi_solve(&mut self, new_matrix: bool, _ia: &[Index], _ja: &[Index], nrhs: Index, rhs_vals: &mut [f64], check_neg_evals: bool, number_of_neg_evals: Index) -> ESymSolverStatus {
        if self.pattern.is_none() {
            return ESymSolverStatus::FatalError;
        }
        if new_matrix || self.factor.is_none() {
            let status = self.factorise(check_neg_evals, number_of_neg_evals);
            if status != ESymSolverStatus::Success {
                return status;
            }
        }
        self.solve(nrhs.max(0) as usize, rhs_vals)
    }

    fn number_of_neg_evals(&self) -> Index {
        self.negative_pivots
    }

    fn increase_quality(&mut self) -> bool {
        // Bunch-Kaufman inside supernodes is the only pivoting there is.
        false
    }

    fn provides_inertia(&self) -> bool {
        true
    }

    fn singularity_certified(&self) -> bool {
        true
    }

    fn matrix_format(&self) -> EMatrixFormat {
        EMatrixFormat::TripletFormat
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Factor [[H, Jᵀ], [J, 0]] given as 1-based triplets and solve with it.
    fn factor_and_solve(dim: usize, entries: &[(i32, i32, f64)], rhs: &[f64], expected_negative: Index) -> (ESymSolverStatus, Vec<f64>, Index) {
        let mut solver = FaerLdlt::new();
        let ia: Vec<i32> = entries.iter().map(|e| e.0).collect();
        let ja: Vec<i32> = entries.iter().map(|e| e.1).collect();
        assert_eq!(solver.initialize_structure(dim as i32, ia.len() as i32, &ia, &ja), ESymSolverStatus::Success);
        for (v, e) in solver.values_array_mut().iter_mut().zip(entries) {
            *v = e.2;
        }
        let mut x = rhs.to_vec();
        let status = solver.multi_solve(true, &ia, &ja, 1, &mut x, true, expected_negative);
        (status, x, solver.number_of_neg_evals())
    }

    fn residual(dim: usize, entries: &[(i32, i32, f64)], x: &[f64], b: &[f64]) -> f64 {
        let mut r = b.to_vec();
        for &(i, j, v) in entries {
            let (i, j) = ((i - 1) as usize, (j - 1) as usize);
            r[i] -= v * x[j];
            if i != j {
                r[j] -= v * x[i];
            }
        }
        let _ = dim;
        r.iter().fold(0.0f64, |m, v| m.max(v.abs()))
    }

    #[test]
    fn a_saddle_point_system_is_solved_with_its_inertia() {
        // min x1² + 2 x2² + 3 x3² s.t. x1 + x2 + x3 = 1, x1 - x3 = 0: the constraint rows have a
        // zero diagonal, stored and repeated as pounce does (duplicates are summed).
        let entries = [(1, 1, 2.0), (2, 2, 4.0), (3, 3, 3.0), (3, 3, 3.0), (4, 4, 0.0), (5, 5, 0.0), (4, 1, 1.0), (4, 2, 1.0), (3, 4, 1.0), (5, 1, 1.0), (5, 3, -1.0)];
        let b = [0.0, 0.0, 0.0, 1.0, 0.0];
        let (status, x, negative) = factor_and_solve(5, &entries, &b, 2);
        assert_eq!(status, ESymSolverStatus::Success);
        assert_eq!(negative, 2);
        assert!(residual(5, &entries, &x, &b) < 1e-14, "{x:?}");
        assert!((x[0] + x[1] + x[2] - 1.0).abs() < 1e-14);
        assert!((x[0] - x[2]).abs() < 1e-14);
    }

    #[test]
    fn negative_curvature_is_reported_as_wrong_inertia() {
        // H = diag(1, -1) with one constraint: three eigenvalues, two negative.
        let entries = [(1, 1, 1.0), (2, 2, -1.0), (3, 3, 0.0), (3, 1, 1.0), (3, 2, 0.5)];
        let b = [1.0, 0.0, 0.0];
        let (status, _, negative) = factor_and_solve(3, &entries, &b, 1);
        assert_eq!(status, ESymSolverStatus::WrongInertia);
        assert_eq!(negative, 2);
    }

    /// A collocation-like chain: x_0..x_n with H = 1 on the diagonal, constraints
    /// c_k = x_k - x_{k+1} + t (t global: in every constraint), laid out [x | t | c].
    fn chain(n: usize) -> (usize, Vec<(i32, i32, f64)>) {
        let nx = n + 1;
        let dim = nx + 1 + n;
        let mut entries = Vec::new();
        for i in 0..=nx {
            entries.push((i as i32 + 1, i as i32 + 1, 1.0));
        }
        for k in 0..n {
            let row = (nx + 1 + k) as i32 + 1;
            entries.push((row, row, 0.0));
            entries.push((row, k as i32 + 1, 1.0));
            entries.push((row, k as i32 + 2, -1.0));
            entries.push((row, nx as i32 + 1, 0.5));
        }
        (dim, entries)
    }

    #[test]
    fn each_constraint_row_follows_its_local_variables_in_every_candidate_order() {
        // 400 constraints: the global variable's degree is above AMD's 10 sqrt(n) = 283.
        let (dim, entries) = chain(400);
        let ia: Vec<i32> = entries.iter().map(|e| e.0).collect();
        let ja: Vec<i32> = entries.iter().map(|e| e.1).collect();
        let pattern = Pattern::from_triplets(dim, &ia, &ja).unwrap();
        let mut values = vec![0.0; pattern.row_idx.len()];
        for (k, e) in entries.iter().enumerate() {
            values[pattern.slot[k]] += e.2;
        }
        let graph = pattern.graph(&values);
        assert_eq!(graph.dense.iter().filter(|&&d| d).count(), 1, "the global variable is dense");
        for base in [pattern.amd().unwrap(), graph.reverse_cuthill_mckee()] {
            let (fwd, inv) = graph.delay_zero_rows(&base);
            let (fwd, inv) = graph.postordered(&fwd, &inv);
            assert!(is_permutation(&fwd, dim));
            for (k, &v) in fwd.iter().enumerate() {
                assert_eq!(inv[v], k);
            }
            for z in (0..dim).filter(|&z| graph.zero_diag[z]) {
                for &u in graph.neighbours[z].iter().filter(|&&u| !graph.dense[u]) {
                    assert!(inv[u] < inv[z], "constraint row {z} before its variable {u}");
                }
            }
        }
        // And the factorisation of the whole chain: n constraints, n negative eigenvalues.
        let b: Vec<f64> = (0..dim).map(|i| (i % 7) as f64 - 3.0).collect();
        let (status, x, negative) = factor_and_solve(dim, &entries, &b, 400);
        assert_eq!(status, ESymSolverStatus::Success);
        assert_eq!(negative, 400);
        assert!(residual(dim, &entries, &x, &b) < 1e-12);
    }

    #[test]
    fn a_rank_deficient_jacobian_is_singular() {
        // Two identical constraint rows.
        let entries = [(1, 1, 1.0), (2, 2, 1.0), (3, 3, 0.0), (4, 4, 0.0), (3, 1, 1.0), (3, 2, 1.0), (4, 1, 1.0), (4, 2, 1.0)];
        let b = [1.0, 0.0, 0.0, 0.0];
        let (status, _, _) = factor_and_solve(4, &entries, &b, 2);
        assert_eq!(status, ESymSolverStatus::Singular);
    }
}
