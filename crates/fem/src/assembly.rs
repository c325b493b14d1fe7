//! The discrete problem: DOF numbering with eliminated symmetry constraints,
//! the sparse pattern built once, and the parallel, deterministic assembly of
//! the residual and tangent.
//!
//! # Algorithm ([`Problem::evaluate`])
//! 1. In parallel (rayon), compute every element's force, tangent and
//!    updated Gauss-point states from the element's nodal displacements; the
//!    results are collected in element order.
//! 2. Serially, scatter them into the residual and into the value array of
//!    the fixed CSC pattern through precomputed slot tables, in element
//!    order, so the sums are bitwise reproducible for any thread count.
//! 3. Serially add the contact terms of every boundary face and plane
//!    ([`crate::contact`]).
//!
//! The pattern stores both triangles (so LU can take the same matrix when
//! Cholesky fails); Cholesky reads the lower one. Constrained DOFs (the
//! normal displacement of symmetry-plane nodes) have no equation: their
//! entries are dropped at scatter time.

use crate::contact::{ContactFace, FaceMatrix, FaceVector, PlaneContact, RigidPlane};
use crate::return_map::{J2Hencky, PlasticState, ReturnError};
use crate::tet10::{ElementResponse, Tet10};
use faer::sparse::{SymbolicSparseColMat, SymbolicSparseColMatRef};
use nalgebra::Vector3;
use rayon::prelude::*;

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
    /// DOF indices).
    pub fn new(nodes: usize, constrained: &[usize]) -> Self {
        let mut fixed = vec![false; 3 * nodes];
        for &c in constrained {
            fixed[c] = true;
        }
        let mut free = 0;
        let map = fixed
            .iter()
            .map(|&f| {
                (!f).then(|| {
                    free += 1;
                    free - 1
                })
            })
            .collect();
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
}

/// The residual and (optionally) the tangent at one configuration.
#[derive(Debug, Clone)]
pub struct Evaluation {
    /// Residual on the equations, `f_int + f_contact`, N.
    pub residual: Vec<f64>,
    /// Tangent values in the pattern's order.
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

/// Mesh, material, planes and the fixed sparse pattern.
pub struct Problem {
    /// Reference node coordinates.
    pub nodes: Vec<[f64; 3]>,
    pub connectivity: Vec<[usize; 10]>,
    pub elements: Vec<Tet10>,
    pub faces: Vec<ContactFace>,
    pub planes: Vec<RigidPlane>,
    /// Penalty ε, N/mm³.
    pub penalty: f64,
    pub model: J2Hencky,
    pub dofs: Dofs,
    pattern: SymbolicSparseColMat<usize>,
    element_slots: Vec<Vec<usize>>,
    face_slots: Vec<Vec<usize>>,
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
}

/// The parts a problem is made of.
pub struct ProblemSpec {
    pub nodes: Vec<[f64; 3]>,
    pub connectivity: Vec<[usize; 10]>,
    /// Contact candidates (TRI6).
    pub faces: Vec<[usize; 6]>,
    pub planes: Vec<RigidPlane>,
    pub penalty: f64,
    pub model: J2Hencky,
    /// Eliminated global DOFs `3·node + component`.
    pub constrained: Vec<usize>,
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
        } = spec;
        let elements = connectivity
            .iter()
            .enumerate()
            .map(|(e, t)| Tet10::new(e, &t.map(|n| nodes[n])))
            .collect::<Result<Vec<_>, _>>()?;
        let dofs = Dofs::new(nodes.len(), &constrained);
        if dofs.free() == 0 {
            return Err(ProblemError::NoEquations);
        }
        let pattern = build_pattern(&dofs, &connectivity);
        let element_slots = connectivity
            .iter()
            .map(|t| slots(&pattern, &dofs, t))
            .collect::<Vec<_>>();
        let mut face_slots = Vec::with_capacity(faces.len());
        for (i, f) in faces.iter().enumerate() {
            let s = slots(&pattern, &dofs, f);
            if s.is_empty() {
                return Err(ProblemError::OrphanFace { face: i, nodes: *f });
            }
            face_slots.push(s);
        }
        let faces = faces
            .iter()
            .map(|f| ContactFace::new(*f, &f.map(|n| nodes[n])))
            .collect();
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
            element_slots,
            face_slots,
        })
    }

    /// The pattern of the tangent (both triangles).
    pub fn pattern(&self) -> SymbolicSparseColMatRef<'_, usize> {
        self.pattern.as_ref()
    }

    /// Reference volume of the body, mm³.
    pub fn reference_volume(&self) -> f64 {
        self.elements.iter().map(Tet10::reference_volume).sum()
    }

    /// Current position of node `n` under the global displacement `u`.
    pub fn position(&self, u: &[f64], n: usize) -> Vector3<f64> {
        Vector3::from(self.nodes[n]) + Vector3::new(u[3 * n], u[3 * n + 1], u[3 * n + 2])
    }

    /// Steps 1–3 of the module docs at the global displacement `u` (3 per
    /// node, zero on constrained DOFs) from the converged states `old`.
    pub fn evaluate(
        &self,
        u: &[f64],
        old: &[[PlasticState; 4]],
        with_tangent: bool,
    ) -> Result<Evaluation, ReturnError> {
        let responses: Vec<ElementResponse> = self
            .elements
            .par_iter()
            .zip(self.connectivity.par_iter())
            .zip(old.par_iter())
            .map(|((el, conn), st)| {
                let ue = conn.map(|n| [u[3 * n], u[3 * n + 1], u[3 * n + 2]]);
                el.response(&self.model, &ue, st, with_tangent)
            })
            .collect::<Result<_, _>>()?;
        let n = self.dofs.free();
        let mut residual = vec![0.0; n];
        let mut matrix = with_tangent.then(|| vec![0.0; self.pattern.row_idx().len()]);
        let mut states = Vec::with_capacity(responses.len());
        let mut volume = 0.0;
        for ((r, conn), slot) in responses
            .iter()
            .zip(&self.connectivity)
            .zip(&self.element_slots)
        {
            self.scatter_vector(conn, r.force.as_slice(), &mut residual);
            if let (Some(m), Some(k)) = (matrix.as_mut(), r.stiffness.as_ref()) {
                scatter_matrix(slot, k.as_slice(), m);
            }
            states.push(r.states);
            volume += r.volume;
        }
        let internal_norm = norm(&residual);
        let planes = self.add_contact(u, &mut residual, matrix.as_mut());
        Ok(Evaluation {
            residual,
            matrix,
            internal_norm,
            states,
            planes,
            volume,
        })
    }

    /// Step 3: contact of every face with every plane.
    fn add_contact(
        &self,
        u: &[f64],
        residual: &mut [f64],
        mut matrix: Option<&mut Vec<f64>>,
    ) -> Vec<PlaneContact> {
        let mut totals = vec![PlaneContact::default(); self.planes.len()];
        for (face, slot) in self.faces.iter().zip(&self.face_slots) {
            let x = face.nodes.map(|n| self.position(u, n));
            let mut f = FaceVector::zeros();
            let mut k = matrix.is_some().then(FaceMatrix::zeros);
            for (plane, total) in self.planes.iter().zip(&mut totals) {
                let c = face.add_plane(plane, self.penalty, &x, &mut f, k.as_mut());
                total.reaction += c.reaction;
                total.max_penetration = total.max_penetration.max(c.max_penetration);
                total.active_points += c.active_points;
            }
            self.scatter_vector(&face.nodes, f.as_slice(), residual);
            if let (Some(m), Some(k)) = (matrix.as_deref_mut(), k.as_ref()) {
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
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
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

/// The CSC pattern of the element couplings (both triangles, sorted rows).
fn build_pattern(dofs: &Dofs, connectivity: &[[usize; 10]]) -> SymbolicSparseColMat<usize> {
    let mut columns: Vec<Vec<usize>> = vec![Vec::new(); dofs.free()];
    for t in connectivity {
        let eqs: Vec<usize> = local_equations(dofs, t).into_iter().flatten().collect();
        for &c in &eqs {
            columns[c].extend_from_slice(&eqs);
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

/// Position in the value array of every (row, column) pair of a local
/// matrix in column-major order; `NONE` where a DOF is eliminated. Empty
/// when some pair is missing from the pattern.
fn slots(pattern: &SymbolicSparseColMat<usize>, dofs: &Dofs, nodes: &[usize]) -> Vec<usize> {
    let eqs = local_equations(dofs, nodes);
    let (col_ptr, row_idx) = (pattern.col_ptr(), pattern.row_idx());
    let mut out = Vec::with_capacity(eqs.len() * eqs.len());
    for c in &eqs {
        for r in &eqs {
            let s = match (r, c) {
                (Some(r), Some(c)) => {
                    let rows = &row_idx[col_ptr[*c]..col_ptr[c + 1]];
                    match rows.binary_search(r) {
                        Ok(k) => col_ptr[*c] + k,
                        Err(_) => return Vec::new(),
                    }
                }
                _ => NONE,
            };
            out.push(s);
        }
    }
    out
}
