//! The discrete problem: DOF numbering with eliminated symmetry constraints
//! in a fill-reducing order, the sparse pattern built once, and the
//! parallel, deterministic assembly of the residual and tangent.
//!
//! # Equation order and pattern
//! The equations are numbered once, in [`Problem::new`], in the approximate
//! minimum degree order (faer's AMD) of the element-coupling graph, so the
//! `LDLᵀ` factorisation of [`crate::solve::linear`] runs with the identity
//! ordering and never permutes the matrix. Only the lower triangle
//! (row ≥ column) of the symmetric tangent is stored.
//!
//! # Algorithm ([`Problem::evaluate`])
//! 1. In parallel (rayon), compute every element's force, tangent and
//!    updated Gauss-point states from the element's nodal displacements into
//!    a workspace allocated once (no allocation per element).
//! 2. Residual: scatter the element forces serially in element order.
//!    Tangent: every stored value is the sum of its element contributions,
//!    gathered in parallel over the values through a precomputed table in
//!    element order, so the sums are bitwise reproducible for any thread
//!    count.
//! 3. Serially add the contact terms of every boundary face and plane
//!    ([`crate::contact`]); only faces with active points touch the tangent.
//!
//! Constrained DOFs (the normal displacement of symmetry-plane nodes) have
//! no equation: their entries are dropped.
//!
//! # Threads
//! Step 1 runs on the rayon pool of the calling thread. Called from a thread
//! outside any pool (a program's main thread), every evaluation is injected
//! into the global pool and waits for its sleeping workers to wake: after
//! the serial factorisation between two evaluations, that made a 2.5 ms
//! element loop take 2.1 ms on two cores instead of 1.2 ms. A program that
//! drives the solver from its main thread calls [`join_global_pool`] first.

use crate::contact::{ContactFace, FaceMatrix, FaceVector, Penalty, PlaneContact, RigidPlane};
use crate::return_map::{J2Hencky, PlasticState, ReturnError};
use crate::tet10::{ElementMatrix, ElementVector, Tet10};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::amd;
use faer::sparse::{SparseColMat, SymbolicSparseColMat, SymbolicSparseColMatRef};
use nalgebra::Vector3;
use rayon::prelude::*;
use std::sync::Mutex;

/// Marks a dropped entry in a slot table.
const NONE: usize = usize::MAX;

/// Global DOF `3·node + component` → equation number, `None` when eliminated.
#[derive(Debug, Clone)]
pub struct Dofs {
    map: Vec<Option<usize>>,
    free: usize,
}

impl Dofs {
    /// Number the DOFs of `nodes` nodes, leaving out `constrained` (global
    /// DOF indices), in DOF order.
    pub fn new(nodes: usize, constrained: &[usize]) -> Self {
        Self::tied(nodes, constrained, &[])
    }

    /// [`Self::new`] with `ties`: each `(slave, master)` pair of global DOFs
    /// shares the master's equation, i.e. the linear constraint
    /// `u_slave = u_master` is eliminated (a master–slave multipoint
    /// constraint: the slave's forces add to the master's equation, and the
    /// slave takes the master's correction). A master must be neither
    /// constrained nor a slave.
    pub fn tied(nodes: usize, constrained: &[usize], ties: &[(usize, usize)]) -> Self {
        let mut slave = vec![false; 3 * nodes];
        for &(s, _) in ties {
            slave[s] = true;
        }
        let mut fixed = vec![false; 3 * nodes];
        for &c in constrained {
            fixed[c] = true;
        }
        let mut free = 0;
        let mut map: Vec<Option<usize>> = fixed
            .iter()
            .zip(&slave)
            .map(|(&f, &s)| {
                (!f && !s).then(|| {
                    free += 1;
                    free - 1
                })
            })
            .collect();
        for &(s, m) in ties {
            map[s] = map[m];
        }
        Self { map, free }
    }

    /// Number of equations.
    pub fn free(&self) -> usize {
        self.free
    }

    /// Equation of global DOF `g`.
    pub fn equation(&self, g: usize) -> Option<usize> {
        self.map[g]
    }

    /// `u += α Δu` for `u` on the global DOFs and `Δu` on the equations.
    pub fn add_scaled(&self, u: &mut [f64], du: &[f64], alpha: f64) {
        for (ug, eq) in u.iter_mut().zip(&self.map) {
            if let Some(eq) = eq {
                *ug += alpha * du[*eq];
            }
        }
    }

    /// Renumber: equation `e` becomes `new_of_old[e]` (a permutation).
    fn renumber(&mut self, new_of_old: &[usize]) {
        for eq in self.map.iter_mut().flatten() {
            *eq = new_of_old[*eq];
        }
    }
}

/// The residual and (optionally) the tangent at one configuration.
#[derive(Debug, Clone)]
pub struct Evaluation {
    /// Residual on the equations, `f_int + f_contact`, N.
    pub residual: Vec<f64>,
    /// Tangent values (lower triangle) in the pattern's order.
    pub matrix: Option<Vec<f64>>,
    /// Internal force alone on the equations (for the convergence scale).
    pub internal_norm: f64,
    /// Updated Gauss-point states, one array per element.
    pub states: Vec<[PlasticState; 4]>,
    /// Per plane: reaction, max penetration, active points.
    pub planes: Vec<PlaneContact>,
    /// Current volume of the body, mm³.
    pub volume: f64,
}

impl Evaluation {
    /// Largest equivalent plastic strain over the Gauss points.
    pub fn max_eps_p(&self) -> f64 {
        self.states
            .iter()
            .flatten()
            .map(|s| s.eps_p)
            .fold(0.0, f64::max)
    }
}

/// Per-element results of step 1, allocated once.
struct Workspace {
    force: Vec<ElementVector>,
    stiffness: Vec<ElementMatrix>,
    states: Vec<[PlasticState; 4]>,
    volume: Vec<f64>,
    error: Vec<Option<ReturnError>>,
}

/// Mesh, material, planes and the fixed sparse pattern.
pub struct Problem {
    /// Reference node coordinates.
    pub nodes: Vec<[f64; 3]>,
    pub connectivity: Vec<[usize; 10]>,
    pub elements: Vec<Tet10>,
    pub faces: Vec<ContactFace>,
    pub planes: Vec<RigidPlane>,
    pub penalty: Penalty,
    pub model: J2Hencky,
    pub dofs: Dofs,
    pattern: SymbolicSparseColMat<usize>,
    /// Equations of each element, `3a + i` order.
    element_eqs: Vec<[Option<usize>; 30]>,
    /// Value `s` of the tangent is the sum of the element-matrix entries
    /// `gather_src[gather_ptr[s]..gather_ptr[s + 1]]` (flat index
    /// `900 e + local`, ascending).
    gather_ptr: Vec<usize>,
    gather_src: Vec<usize>,
    face_slots: Vec<Vec<usize>>,
    workspace: Mutex<Workspace>,
}

/// The equation numbering and everything that depends on it: the DOF map
/// in the fill-reducing order, the pattern, and the tables that scatter
/// elements and faces into it.
struct Numbering {
    dofs: Dofs,
    pattern: SymbolicSparseColMat<usize>,
    element_eqs: Vec<[Option<usize>; 30]>,
    gather_ptr: Vec<usize>,
    gather_src: Vec<usize>,
    face_slots: Vec<Vec<usize>>,
}

impl Numbering {
    /// Renumber `dofs` in the AMD order of the element couplings (module
    /// docs), then build the pattern and tables.
    fn new(
        mut dofs: Dofs,
        connectivity: &[[usize; 10]],
        faces: &[[usize; 6]],
    ) -> Result<Self, ProblemError> {
        let full = build_pattern(&dofs, connectivity, false);
        dofs.renumber(&amd_order(&full)?);
        let pattern = build_pattern(&dofs, connectivity, true);
        let element_eqs: Vec<[Option<usize>; 30]> = connectivity
            .iter()
            .map(|t| {
                let mut eqs = [None; 30];
                for (a, &n) in t.iter().enumerate() {
                    for i in 0..3 {
                        eqs[3 * a + i] = dofs.equation(3 * n + i);
                    }
                }
                eqs
            })
            .collect();
        let (gather_ptr, gather_src) = gather_table(&pattern, &element_eqs);
        let mut face_slots = Vec::with_capacity(faces.len());
        for (i, f) in faces.iter().enumerate() {
            let s = slots(&pattern, &dofs, f);
            if s.is_empty() {
                return Err(ProblemError::OrphanFace { face: i, nodes: *f });
            }
            face_slots.push(s);
        }
        Ok(Self {
            dofs,
            pattern,
            element_eqs,
            gather_ptr,
            gather_src,
            face_slots,
        })
    }
}

/// Make the calling thread worker 0 of rayon's global pool (module docs,
/// "Threads"), so that the parallel loops it starts run in place with it
/// taking part. Call it once, first thing in `main`; it fails if the global
/// pool already exists.
pub fn join_global_pool() -> Result<(), rayon::ThreadPoolBuildError> {
    rayon::ThreadPoolBuilder::new()
        .use_current_thread()
        .build_global()
}

/// Errors building a problem.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ProblemError {
    #[error(transparent)]
    Element(#[from] crate::tet10::ElementError),
    #[error("contact face {face} (nodes {nodes:?}) is not a face of any element")]
    OrphanFace { face: usize, nodes: [usize; 6] },
    #[error("the problem has no free degree of freedom")]
    NoEquations,
    #[error("fill-reducing ordering failed: {0}")]
    Ordering(String),
}

/// The parts a problem is made of.
pub struct ProblemSpec {
    pub nodes: Vec<[f64; 3]>,
    pub connectivity: Vec<[usize; 10]>,
    /// Contact candidates (TRI6).
    pub faces: Vec<[usize; 6]>,
    pub planes: Vec<RigidPlane>,
    pub penalty: Penalty,
    pub model: J2Hencky,
    /// Eliminated global DOFs `3·node + component`.
    pub constrained: Vec<usize>,
    /// Tied global DOFs `(slave, master)`: `u_slave = u_master`
    /// ([`Dofs::tied`]).
    pub ties: Vec<(usize, usize)>,
}

impl Problem {
    /// Reference geometry, DOF numbering, pattern and slot tables.
    pub fn new(spec: ProblemSpec) -> Result<Self, ProblemError> {
        let ProblemSpec {
            nodes,
            connectivity,
            faces,
            planes,
            penalty,
            model,
            constrained,
            ties,
        } = spec;
        let elements = connectivity
            .iter()
            .enumerate()
            .map(|(e, t)| Tet10::new(e, &t.map(|n| nodes[n])))
            .collect::<Result<Vec<_>, _>>()?;
        let dofs = Dofs::tied(nodes.len(), &constrained, &ties);
        if dofs.free() == 0 {
            return Err(ProblemError::NoEquations);
        }
        let numbering = Numbering::new(dofs, &connectivity, &faces)?;
        let faces = faces
            .iter()
            .map(|f| ContactFace::new(*f, &f.map(|n| nodes[n])))
            .collect();
        let ne = elements.len();
        let workspace = Mutex::new(Workspace {
            force: vec![ElementVector::zeros(); ne],
            stiffness: vec![ElementMatrix::zeros(); ne],
            states: vec![[PlasticState::default(); 4]; ne],
            volume: vec![0.0; ne],
            error: vec![None; ne],
        });
        let Numbering {
            dofs,
            pattern,
            element_eqs,
            gather_ptr,
            gather_src,
            face_slots,
        } = numbering;
        Ok(Self {
            nodes,
            connectivity,
            elements,
            faces,
            planes,
            penalty,
            model,
            dofs,
            pattern,
            element_eqs,
            gather_ptr,
            gather_src,
            face_slots,
            workspace,
        })
    }

    /// Add a local residual `local` over the nodes of face `face`
    /// ([`Self::faces`], `3a + i`) into `residual` on the equations and the
    /// face's local tangent `matrix` (18 × 18, column-major), if given, into
    /// the tangent's `values`.
    pub fn scatter_face(
        &self,
        face: usize,
        local: &[f64],
        residual: &mut [f64],
        matrix: Option<(&[f64], &mut [f64])>,
    ) {
        self.scatter_vector(&self.faces[face].nodes, local, residual);
        if let Some((local_matrix, values)) = matrix {
            scatter_matrix(&self.face_slots[face], local_matrix, values);
        }
    }

    /// `K x` for the symmetric tangent stored as the lower-triangle
    /// `values` of the pattern, `x` on the equations.
    pub fn tangent_times(&self, values: &[f64], x: &[f64]) -> Vec<f64> {
        let pat = self.pattern();
        let mut y = vec![0.0; x.len()];
        for c in 0..pat.ncols() {
            let range = pat.col_ptr()[c]..pat.col_ptr()[c + 1];
            let mut yc = 0.0;
            for (&r, &v) in pat.row_idx()[range.clone()].iter().zip(&values[range]) {
                y[r] += v * x[c];
                if r != c {
                    yc += v * x[r];
                }
            }
            y[c] += yc;
        }
        y
    }

    /// The position of the diagonal entry of equation `eq` in the tangent's
    /// values (the first stored row of its column).
    pub fn diagonal_slot(&self, eq: usize) -> usize {
        self.pattern.col_ptr()[eq]
    }

    /// Add `shift` to every diagonal value of the tangent `values` (the
    /// diagonal is the first stored row of each column).
    pub fn shift_diagonal(&self, values: &mut [f64], shift: f64) {
        for c in 0..self.pattern.ncols() {
            values[self.pattern.col_ptr()[c]] += shift;
        }
    }

    /// The pattern of the tangent: lower triangle (row ≥ column), rows
    /// sorted, equations in the fill-reducing order of the module docs.
    pub fn pattern(&self) -> SymbolicSparseColMatRef<'_, usize> {
        self.pattern.as_ref()
    }

    /// Both triangles of a tangent from its stored lower-triangle `values`
    /// (for solvers that need the whole matrix, e.g. LU).
    pub fn full_matrix(&self, values: &[f64]) -> Result<SparseColMat<usize, f64>, String> {
        crate::solve::linear::full_matrix(self.pattern(), values)
    }

    /// Reference volume of the body, mm³.
    pub fn reference_volume(&self) -> f64 {
        self.elements.iter().map(Tet10::reference_volume).sum()
    }

    /// Current position of node `n` under the global displacement `u`.
    pub fn position(&self, u: &[f64], n: usize) -> Vector3<f64> {
        Vector3::from(self.nodes[n]) + Vector3::new(u[3 * n], u[3 * n + 1], u[3 * n + 2])
    }

    /// Every Gauss point's [`J2Hencky::continue_flow`] by `c` (in parallel,
    /// each point on its own; on failure, the error of the first failing
    /// element in element order, whatever the threads).
    pub fn continued_states(
        &self,
        states: &[[PlasticState; 4]],
        c: f64,
    ) -> Result<Vec<[PlasticState; 4]>, ReturnError> {
        let continued: Vec<Result<[PlasticState; 4], ReturnError>> = states
            .par_iter()
            .map(|gp| {
                let mut out = *gp;
                for (o, s) in out.iter_mut().zip(gp) {
                    *o = self.model.continue_flow(s, c)?;
                }
                Ok(out)
            })
            .collect();
        continued.into_iter().collect()
    }

    /// Steps 1–3 of the module docs at the global displacement `u` (3 per
    /// node, zero on constrained DOFs) from the converged states `old`.
    pub fn evaluate(
        &self,
        u: &[f64],
        old: &[[PlasticState; 4]],
        with_tangent: bool,
    ) -> Result<Evaluation, ReturnError> {
        let mut guard = self
            .workspace
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let ws = &mut *guard;
        // Step 1.
        ws.force
            .par_iter_mut()
            .zip(ws.stiffness.par_iter_mut())
            .zip(ws.states.par_iter_mut())
            .zip(ws.volume.par_iter_mut())
            .zip(ws.error.par_iter_mut())
            .zip(self.elements.par_iter())
            .zip(self.connectivity.par_iter())
            .zip(old.par_iter())
            .for_each(|(((((((f, k), st), vol), err), el), conn), old)| {
                let ue = conn.map(|n| [u[3 * n], u[3 * n + 1], u[3 * n + 2]]);
                match el.evaluate_into(&self.model, &ue, old, f, with_tangent.then_some(k)) {
                    Ok((states, volume)) => {
                        *st = states;
                        *vol = volume;
                        *err = None;
                    }
                    Err(e) => *err = Some(e),
                }
            });
        if let Some(e) = ws.error.iter().flatten().next() {
            return Err(e.clone());
        }
        // Step 2.
        let n = self.dofs.free();
        let mut residual = vec![0.0; n];
        for (eqs, f) in self.element_eqs.iter().zip(&ws.force) {
            for (eq, v) in eqs.iter().zip(f.iter()) {
                if let Some(eq) = eq {
                    residual[*eq] += v;
                }
            }
        }
        let volume = ws.volume.iter().sum();
        let mut matrix = with_tangent.then(|| self.gather(&ws.stiffness));
        let internal_norm = norm(&residual);
        // Step 3.
        let planes = self.add_contact(u, &mut residual, matrix.as_mut());
        Ok(Evaluation {
            residual,
            matrix,
            internal_norm,
            states: ws.states.clone(),
            planes,
            volume,
        })
    }

    /// Step 2 for the tangent: every value from its contributions, in
    /// parallel over chunks of values.
    fn gather(&self, stiffness: &[ElementMatrix]) -> Vec<f64> {
        let mut values = vec![0.0; self.pattern.row_idx().len()];
        const CHUNK: usize = 4096;
        values
            .par_chunks_mut(CHUNK)
            .enumerate()
            .for_each(|(c, chunk)| {
                let base = c * CHUNK;
                for (k, v) in chunk.iter_mut().enumerate() {
                    let s = base + k;
                    let mut sum = 0.0;
                    for &src in &self.gather_src[self.gather_ptr[s]..self.gather_ptr[s + 1]] {
                        sum += stiffness[src / 900].as_slice()[src % 900];
                    }
                    *v = sum;
                }
            });
        values
    }

    /// Step 3: contact of every face with every plane.
    fn add_contact(
        &self,
        u: &[f64],
        residual: &mut [f64],
        mut matrix: Option<&mut Vec<f64>>,
    ) -> Vec<PlaneContact> {
        let mut totals = vec![PlaneContact::default(); self.planes.len()];
        let mut k = FaceMatrix::zeros();
        for (face, slot) in self.faces.iter().zip(&self.face_slots) {
            let x = face.nodes.map(|n| self.position(u, n));
            let mut f = FaceVector::zeros();
            let mut active = 0;
            let want_k = matrix.is_some();
            if want_k {
                k.fill(0.0);
            }
            for (plane, total) in self.planes.iter().zip(&mut totals) {
                let c = face.add_plane(plane, &self.penalty, &x, &mut f, want_k.then_some(&mut k));
                total.reaction += c.reaction;
                total.max_penetration = total.max_penetration.max(c.max_penetration);
                total.active_points += c.active_points;
                active += c.active_points;
            }
            if active == 0 {
                continue;
            }
            self.scatter_vector(&face.nodes, f.as_slice(), residual);
            if let Some(m) = matrix.as_deref_mut() {
                scatter_matrix(slot, k.as_slice(), m);
            }
        }
        totals
    }

    fn scatter_vector(&self, nodes: &[usize], local: &[f64], global: &mut [f64]) {
        for (a, &node) in nodes.iter().enumerate() {
            for i in 0..3 {
                if let Some(eq) = self.dofs.equation(3 * node + i) {
                    global[eq] += local[3 * a + i];
                }
            }
        }
    }
}

/// Euclidean norm.
pub fn norm(v: &[f64]) -> f64 {
    dot(v, v).sqrt()
}

/// Euclidean inner product.
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Add a local matrix (column-major, as nalgebra stores it) through its slots.
fn scatter_matrix(slot: &[usize], local: &[f64], values: &mut [f64]) {
    for (&s, &v) in slot.iter().zip(local) {
        if s != NONE {
            values[s] += v;
        }
    }
}

/// Equations of the nodes of one element or face, `3a + i` order.
fn local_equations(dofs: &Dofs, nodes: &[usize]) -> Vec<Option<usize>> {
    nodes
        .iter()
        .flat_map(|&n| (0..3).map(move |i| dofs.equation(3 * n + i)))
        .collect()
}

/// The CSC pattern of the element couplings (sorted rows): the lower
/// triangle when `lower`, else both.
fn build_pattern(
    dofs: &Dofs,
    connectivity: &[[usize; 10]],
    lower: bool,
) -> SymbolicSparseColMat<usize> {
    let mut columns: Vec<Vec<usize>> = vec![Vec::new(); dofs.free()];
    for t in connectivity {
        let eqs: Vec<usize> = local_equations(dofs, t).into_iter().flatten().collect();
        for &c in &eqs {
            columns[c].extend(eqs.iter().filter(|&&r| !lower || r >= c));
        }
    }
    let mut col_ptr = Vec::with_capacity(dofs.free() + 1);
    let mut row_idx = Vec::new();
    col_ptr.push(0);
    for mut col in columns {
        col.sort_unstable();
        col.dedup();
        row_idx.extend_from_slice(&col);
        col_ptr.push(row_idx.len());
    }
    SymbolicSparseColMat::new_checked(dofs.free(), dofs.free(), col_ptr, None, row_idx)
}

/// `new_of_old` of the approximate minimum degree order of a full pattern.
fn amd_order(full: &SymbolicSparseColMat<usize>) -> Result<Vec<usize>, ProblemError> {
    let n = full.nrows();
    let (mut fwd, mut inv) = (vec![0usize; n], vec![0usize; n]);
    let mut mem = MemBuffer::try_new(amd::order_scratch::<usize>(n, full.row_idx().len()))
        .map_err(|e| ProblemError::Ordering(format!("{e:?}")))?;
    amd::order(
        &mut fwd,
        &mut inv,
        full.as_ref(),
        amd::Control::default(),
        MemStack::new(&mut mem),
    )
    .map_err(|e| ProblemError::Ordering(format!("{e:?}")))?;
    Ok(inv)
}

/// Position in the value array of the (row, column) pair of `pattern`, if
/// stored.
fn slot_of(pattern: &SymbolicSparseColMat<usize>, r: usize, c: usize) -> Option<usize> {
    let (col_ptr, row_idx) = (pattern.col_ptr(), pattern.row_idx());
    let rows = &row_idx[col_ptr[c]..col_ptr[c + 1]];
    rows.binary_search(&r).ok().map(|k| col_ptr[c] + k)
}

/// The gather table of the module docs (step 2).
fn gather_table(
    pattern: &SymbolicSparseColMat<usize>,
    element_eqs: &[[Option<usize>; 30]],
) -> (Vec<usize>, Vec<usize>) {
    let nnz = pattern.row_idx().len();
    let mut count = vec![0usize; nnz + 1];
    let mut pairs = Vec::new();
    for (e, eqs) in element_eqs.iter().enumerate() {
        for (lc, c) in eqs.iter().enumerate() {
            for (lr, r) in eqs.iter().enumerate() {
                if let (Some(r), Some(c)) = (r, c) {
                    if r >= c {
                        let s = slot_of(pattern, *r, *c).expect("element pairs are in the pattern");
                        pairs.push((s, 900 * e + 30 * lc + lr));
                        count[s + 1] += 1;
                    }
                }
            }
        }
    }
    for s in 0..nnz {
        count[s + 1] += count[s];
    }
    let mut src = vec![0usize; pairs.len()];
    let mut next = count.clone();
    // `pairs` is in ascending element order, so each value's list is too.
    for (s, k) in pairs {
        src[next[s]] = k;
        next[s] += 1;
    }
    (count, src)
}

/// Position in the value array of every (row, column) pair of a local
/// matrix in column-major order; `NONE` where a DOF is eliminated or the
/// pair lies above the diagonal. Empty when some pair is missing from the
/// pattern.
fn slots(pattern: &SymbolicSparseColMat<usize>, dofs: &Dofs, nodes: &[usize]) -> Vec<usize> {
    let eqs = local_equations(dofs, nodes);
    let mut out = Vec::with_capacity(eqs.len() * eqs.len());
    for c in &eqs {
        for r in &eqs {
            let s = match (r, c) {
                (Some(r), Some(c)) if r >= c => match slot_of(pattern, *r, *c) {
                    Some(s) => s,
                    None => return Vec::new(),
                },
                _ => NONE,
            };
            out.push(s);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constrained_dofs_have_no_equation_and_take_no_correction() {
        // Two nodes; node 0's y and node 1's y are eliminated.
        let d = Dofs::new(2, &[1, 4]);
        assert_eq!(d.free(), 4);
        let eqs: Vec<Option<usize>> = (0..6).map(|g| d.equation(g)).collect();
        assert_eq!(eqs, [Some(0), None, Some(1), Some(2), None, Some(3)]);
        let mut u = vec![1.0; 6];
        d.add_scaled(&mut u, &[1.0, 2.0, 3.0, 4.0], 0.5);
        assert_eq!(u, [1.5, 1.0, 2.0, 2.5, 1.0, 3.0]);
        assert_eq!(dot(&[1.0, 2.0], &[3.0, 4.0]), 11.0);
        // Ties: node 1's x follows node 0's x (one equation), node 1's z
        // follows node 0's z, which is eliminated (so none).
        let t = Dofs::tied(2, &[2], &[(3, 0), (5, 2)]);
        assert_eq!(t.free(), 3);
        let eqs: Vec<Option<usize>> = (0..6).map(|g| t.equation(g)).collect();
        assert_eq!(eqs, [Some(0), Some(1), None, Some(0), Some(2), None]);
        let mut u = vec![0.0; 6];
        t.add_scaled(&mut u, &[2.0, 3.0, 4.0], 1.0);
        assert_eq!(u, [2.0, 3.0, 0.0, 2.0, 4.0, 0.0]);
        assert_eq!(norm(&[3.0, 4.0]), 5.0);
    }
}
