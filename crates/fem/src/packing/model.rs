//! The packing as a [`PathModel`]: N deformable spheres in one [`Problem`],
//! rigid walls, frictionless sphere–sphere contact, rotation ties and the
//! stabilised translations (method in [`super`]).

use super::coupled::{CoupledSolver, CrossBlock};
use super::{PackingError, PackingSettings, Passes};
use crate::assembly::{Evaluation, Problem, ProblemSpec};
use crate::contact::surface::{
    broad_phase, contact_pass_remembering, pair_contact_remembering, ContactSurface, FaceMemory,
    SearchOptions,
};
use crate::contact::{FaceVector, Penalty, RigidPlane};
use crate::free_sphere::Pins;
use crate::return_map::{J2Hencky, PlasticState};
use crate::solve::linear::LinearSolver;
use crate::solve::newton::Equations;
use crate::solve::path::PathModel;
use densify_dem::{Domain, LoadMode, Packing};
use densify_law::Material;
use densify_mesh::Mesh;
use nalgebra::{SMatrix, Vector3};
use rayon::prelude::*;
use std::ops::Range;

/// One sphere of the packing: where its nodes, elements and faces sit in
/// the problem, and its reference geometry.
#[derive(Debug, Clone)]
pub struct Sphere {
    /// Undeformed centre, mm.
    pub centre: Vector3<f64>,
    pub radius: f64,
    /// Its nodes in the problem's node array.
    pub nodes: Range<usize>,
    /// Its elements in the problem's element array.
    pub elements: Range<usize>,
    /// Its surface faces in the problem's face array (and in the packing's
    /// face numbering of the contact candidates).
    pub faces: Range<usize>,
    /// The rotation ties' nodes (global indices, [`super`] "Rigid-body
    /// modes").
    pub pins: Pins,
    /// `∫ Nₐ dV₀` of each of its nodes (local order), mm³.
    weights: Vec<f64>,
    /// Reference volume, mm³.
    pub volume: f64,
}

impl Sphere {
    /// Current centre of mass under the global displacement `u`:
    /// `X̄ + ∫ u dV₀ / V₀` (uniform reference density).
    pub fn centre_of_mass(&self, u: &[f64]) -> Vector3<f64> {
        let mut s = Vector3::zeros();
        for (k, w) in self.nodes.clone().zip(&self.weights) {
            s += Vector3::new(u[3 * k], u[3 * k + 1], u[3 * k + 2]) * *w;
        }
        self.centre + s / self.volume
    }
}

/// A sphere–sphere contact of a converged state.
#[derive(Debug, Clone, PartialEq)]
pub struct PairContact {
    pub i: usize,
    pub j: usize,
    /// Magnitude of the resultant contact force on sphere `i`, N (the
    /// DEM's normal force; `∫ p dA₀` exceeds it where the patch is curved).
    pub force: f64,
    /// Resultant of the contact forces on sphere `i`, N.
    pub force_on_i: Vector3<f64>,
    /// The same on sphere `j`, N (`−force_on_i` by action and reaction).
    pub force_on_j: Vector3<f64>,
    /// Approach `rᵢ + rⱼ − |cᵢ − cⱼ|` of the centres of mass, mm.
    pub h: f64,
    /// Largest penetration at a quadrature point, mm.
    pub max_penetration: f64,
    pub active_points: usize,
}

/// A sphere–wall contact of a converged state.
#[derive(Debug, Clone, PartialEq)]
pub struct WallContact {
    pub sphere: usize,
    /// Wall `w = 2·axis + side` (side 0 at `lo`, 1 at `hi`), as the DEM.
    pub wall: usize,
    /// `∫ p dA₀`, N.
    pub force: f64,
    /// Mirror-convention approach `h = 2 (r − distance of the centre of mass
    /// to the wall)`, mm.
    pub h: f64,
    pub max_penetration: f64,
}

/// What a converged state of the packing records.
#[derive(Debug, Clone)]
pub struct PackingStep {
    /// The box at this load.
    pub domain: Domain,
    /// `Σ V_sphere,0 / V_box`.
    pub rho: f64,
    /// Reaction of each wall `w = 2·axis + side`, N.
    pub wall_reactions: [f64; 6],
    /// Mean reaction of the compressed walls, N.
    pub wall_force: f64,
    pub pairs: Vec<PairContact>,
    pub walls: Vec<WallContact>,
    /// Current centres of mass, mm.
    pub centres: Vec<Vector3<f64>>,
    /// Net contact force on each sphere, N.
    pub net_forces: Vec<Vector3<f64>>,
    /// Moment of the contact forces on each sphere about its centre of
    /// mass, N·mm (balanced by the rotation ties).
    pub moments: Vec<Vector3<f64>>,
    /// Largest contact force (pair or wall), N.
    pub max_contact_force: f64,
    /// Largest penetration at any contact point, mm.
    pub max_penetration: f64,
    /// Σ current / Σ reference sphere volume − 1.
    pub volume_change: f64,
}

/// The drag counts as relaxed below this fraction of the largest pair force
/// (the net-force bound every converged state is checked against).
pub const DRAG_RELAXED: f64 = 1e-6;

/// Contact of every sphere surface with every other and with the walls,
/// on the spheres of one [`Problem`] (module docs of [`super`]).
pub struct PackingModel {
    pub problem: Problem,
    pub spheres: Vec<Sphere>,
    surfaces: Vec<ContactSurface>,
    /// The start packing's box.
    pub start: Domain,
    /// The opening strain `e` of the start ([`opening_strain`]).
    pub opening: f64,
    pub mode: LoadMode,
    /// Mean radius R̄, mm.
    pub mean_radius: f64,
    /// Σ reference sphere volume, mm³.
    pub solid_volume: f64,
    settings: PackingSettings,
    penalty: Penalty,
    /// The coupled linear solves ([`super::coupled`]).
    pub linear: CoupledSolver,
    /// The largest pair force of the last evaluation, N.
    last_pair_force: f64,
    /// Drag anchors: each sphere's pin `A` displacement at the last
    /// converged state moved with the box's affine motion to the load set.
    anchors: Vec<Vector3<f64>>,
    /// Pin `A` displacements and load of the last converged state.
    converged_pins: (Vec<Vector3<f64>>, f64),
    /// The load set, `t`.
    load: f64,
    /// Re-anchorings of the drag in the current attempt.
    reanchored: usize,
    /// Each pair's master faces at the last converged state
    /// ([`PackingSettings::face_memory`]).
    face_memory: std::collections::HashMap<(usize, usize), FaceMemory>,
    /// Each pair's master faces at the last evaluation of the current
    /// attempt ([`PackingSettings::latest_face_memory`]).
    latest_faces: std::collections::HashMap<(usize, usize), FaceMemory>,
    /// The Newton trace, when asked for ([`super::trace`]).
    trace: Option<super::trace::NewtonTrace>,
}

impl PackingModel {
    /// The packing `packing` (its box and spheres) of copies of the whole
    /// sphere `mesh` (radius `mesh_radius`, centred at the origin, TRI6
    /// group `surface`), of `material`, compacted by `mode`.
    pub fn new(
        packing: &Packing,
        mesh: &Mesh,
        mesh_radius: f64,
        material: &Material,
        mode: LoadMode,
        settings: PackingSettings,
    ) -> Result<Self, PackingError> {
        Self::with_held(packing, mesh, mesh_radius, material, mode, settings, &[])
    }

    /// [`Self::new`] with the translation of sphere `s` along axis `k` held
    /// for every `(s, k)` in `held` (its pin `A`'s displacement along `k`
    /// eliminated): for a symmetric arrangement whose spheres' centres stay
    /// on its symmetry axes, e.g. two spheres stacked between two walls,
    /// whose sideways slip is an unstable equilibrium. The held force is the
    /// sphere's net contact force along `k` ([`PackingStep::net_forces`]).
    pub fn with_held(
        packing: &Packing,
        mesh: &Mesh,
        mesh_radius: f64,
        material: &Material,
        mode: LoadMode,
        settings: PackingSettings,
        held: &[(usize, usize)],
    ) -> Result<Self, PackingError> {
        settings.check()?;
        if packing.is_empty() {
            return Err(PackingError::Empty);
        }
        if packing.domain.is_periodic() {
            return Err(PackingError::Periodic);
        }
        let surface = mesh
            .surface_faces("surface")
            .map_err(|e| PackingError::Mesh(e.to_string()))?;
        let r_bar = packing.mean_radius();
        let opening = opening_strain(packing);
        let box_centre = packing.domain.centre();
        let (mut nodes, mut connectivity, mut faces) = (Vec::new(), Vec::new(), Vec::new());
        let mut ties = Vec::new();
        let mut spheres = Vec::with_capacity(packing.len());
        for (k, (c, &r)) in packing.positions.iter().zip(&packing.radii).enumerate() {
            // Opened with the box (module docs of `super`, "Start").
            let centre = Vector3::from(std::array::from_fn(|i| {
                box_centre[i] + (c[i] - box_centre[i]) * (1.0 + opening)
            }));
            let s = r / mesh_radius;
            let (n0, e0, f0) = (nodes.len(), connectivity.len(), faces.len());
            let local: Vec<[f64; 3]> = mesh.nodes.iter().map(|x| x.map(|v| s * v)).collect();
            let pins = Pins::choose(&local);
            let pins = Pins {
                a: n0 + pins.a,
                b: n0 + pins.b,
                c: n0 + pins.c,
            };
            nodes.extend(
                local
                    .iter()
                    .map(|x| [centre[0] + x[0], centre[1] + x[1], centre[2] + x[2]]),
            );
            connectivity.extend(mesh.tets.iter().map(|t| t.map(|n| n0 + n)));
            faces.extend(surface.iter().map(|f| f.map(|n| n0 + n)));
            // Rotation ties (module docs): B's y, z and C's z follow A's.
            if !settings.free_rotations {
                ties.extend([
                    (3 * pins.b + 1, 3 * pins.a + 1),
                    (3 * pins.b + 2, 3 * pins.a + 2),
                    (3 * pins.c + 2, 3 * pins.a + 2),
                ]);
            }
            spheres.push(Sphere {
                centre,
                radius: r,
                nodes: n0..nodes.len(),
                elements: e0..connectivity.len(),
                faces: f0..faces.len(),
                pins,
                weights: Vec::new(),
                volume: 0.0,
            });
            let _ = k;
        }
        let penalty = Penalty {
            stiffness: settings.penalty * material.elastic.young / r_bar,
            smoothing: settings.smoothing * r_bar,
        };
        let walls = (0..6)
            .map(|_| RigidPlane {
                normal: Vector3::zeros(),
                offset: 0.0,
            })
            .collect();
        let mut constrained = Vec::new();
        for &(s, k) in held {
            let sphere = spheres
                .get(s)
                .ok_or(PackingError::Held { sphere: s, axis: k })?;
            if k > 2 {
                return Err(PackingError::Held { sphere: s, axis: k });
            }
            constrained.push(3 * sphere.pins.a + k);
        }
        let mut problem = Problem::new(ProblemSpec {
            nodes,
            connectivity,
            faces: faces.clone(),
            planes: walls,
            penalty,
            model: J2Hencky::new(material).with_substeps(settings.substep_strain),
            constrained,
            ties,
        })
        .map_err(|e| PackingError::Mesh(e.to_string()))?;
        for s in &mut spheres {
            let mut w = vec![0.0; s.nodes.len()];
            for e in s.elements.clone() {
                let nw = problem.elements[e].node_weights();
                for (a, &n) in problem.connectivity[e].iter().enumerate() {
                    w[n - s.nodes.start] += nw[a];
                }
            }
            s.volume = w.iter().sum();
            s.weights = w;
        }
        let surfaces = spheres
            .iter()
            .map(|s| {
                ContactSurface::subdivided(
                    &faces[s.faces.clone()],
                    &problem.nodes,
                    settings.contact_subdivision,
                )
            })
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| PackingError::Mesh(e.to_string()))?;
        let mut owner = vec![0; problem.dofs.free()];
        for (k, sp) in spheres.iter().enumerate() {
            for n in sp.nodes.clone() {
                for i in 0..3 {
                    if let Some(eq) = problem.dofs.equation(3 * n + i) {
                        owner[eq] = 3 * k + i;
                    }
                }
            }
        }
        let linear = CoupledSolver::new(owner, spheres.len());
        let solid_volume = spheres.iter().map(|s| s.volume).sum();
        set_walls(&mut problem, &packing.domain);
        Ok(Self {
            problem,
            spheres,
            surfaces,
            start: packing.domain,
            opening,
            mode,
            mean_radius: r_bar,
            solid_volume,
            settings,
            penalty,
            linear,
            last_pair_force: 0.0,
            anchors: Vec::new(),
            converged_pins: (Vec::new(), 0.0),
            load: 0.0,
            reanchored: 0,
            face_memory: Default::default(),
            latest_faces: Default::default(),
            trace: None,
        })
    }

    /// Write a Newton trace of every evaluation into `out`
    /// ([`super::trace`]).
    pub fn trace_to(&mut self, out: Box<dyn std::io::Write + Send + Sync>) -> std::io::Result<()> {
        self.trace = Some(super::trace::NewtonTrace::new(out)?);
        Ok(())
    }

    /// The model's own parameters.
    pub fn settings(&self) -> &PackingSettings {
        &self.settings
    }

    /// The load at which the box is the start packing's: `e/(1 + e)`.
    pub fn closing_load(&self) -> f64 {
        self.opening / (1.0 + self.opening)
    }

    /// The box at load `t`: until [`Self::closing_load`] the start's box
    /// opened by `1 + e` closing hydrostatically (edges `(1 + e)(1 − t)`),
    /// then the start's box with the compressed axes' edges scaled by
    /// `1 − (t − t_c)` about the centre.
    pub fn domain(&self, t: f64) -> Domain {
        let tc = self.closing_load();
        if t < tc {
            let f = (1.0 + self.opening) * (1.0 - t);
            self.start.scaled(densify_dem::Vec3([f; 3]))
        } else {
            self.start.scaled(self.mode.factors(t - tc))
        }
    }

    /// Packing density at load `t`, `Σ V_sphere,0 / V_box(t)`.
    pub fn rho(&self, t: f64) -> f64 {
        self.solid_volume / self.domain(t).volume()
    }

    /// The density of the start packing's box.
    pub fn start_rho(&self) -> f64 {
        self.solid_volume / self.start.volume()
    }

    /// The load at which the density reaches `rho` (at least the start's):
    /// `t = t_c + 1 − (ρ_start/ρ)^{1/k}` with `k` compressed axes.
    pub fn load_at_rho(&self, rho: f64) -> f64 {
        let k = self.mode.axes().len() as f64;
        self.closing_load() + 1.0 - (self.start_rho() / rho).powf(1.0 / k)
    }

    /// Current node positions.
    fn positions(&self, u: &[f64]) -> Vec<Vector3<f64>> {
        (0..self.problem.nodes.len())
            .map(|n| self.problem.position(u, n))
            .collect()
    }

    fn search(&self) -> SearchOptions {
        SearchOptions {
            margin: self.settings.contact_margin * self.mean_radius,
        }
    }

    /// The sphere a node belongs to.
    fn sphere_of_node(&self, n: usize) -> usize {
        self.spheres.partition_point(|s| s.nodes.end <= n)
    }

    /// The sphere–sphere contacts at `u`: per broad-phase pair of spheres,
    /// both passes ([`pair_contact`]), in parallel over the pairs, in pair
    /// order.
    fn pair_contacts(
        &self,
        x: &[Vector3<f64>],
        tangent: bool,
    ) -> Vec<((usize, usize), crate::contact::surface::SurfaceContact)> {
        let margin = 2.0 * self.settings.contact_margin * self.mean_radius;
        let search = self.search();
        broad_phase(&self.surfaces, x, margin)
            .into_par_iter()
            .map(|(i, j)| {
                let (a, b) = (&self.surfaces[i], &self.surfaces[j]);
                let p = &self.penalty;
                let merged;
                let memory = match (
                    self.settings
                        .face_memory
                        .then(|| self.face_memory.get(&(i, j)))
                        .flatten(),
                    self.latest_faces.get(&(i, j)),
                ) {
                    (converged, None) => converged,
                    (None, Some(latest)) => Some(latest),
                    (Some(converged), Some(latest)) => {
                        let mut m = converged.clone();
                        m.extend(latest.iter().map(|(k, f)| (*k, *f)));
                        merged = m;
                        Some(&merged)
                    }
                };
                let c = match self.settings.passes {
                    Passes::Both => pair_contact_remembering(a, b, x, p, &search, tangent, memory),
                    Passes::LowerSlave => {
                        contact_pass_remembering(a, b, x, p, &search, tangent, memory)
                    }
                    Passes::HigherSlave => {
                        let mut c = contact_pass_remembering(b, a, x, p, &search, tangent, memory);
                        c.force_on_slave = -c.force_on_slave;
                        c
                    }
                };
                ((i, j), c)
            })
            .collect()
    }

    /// `μ = ‖R‖ / (ℓ R̄)` of the translation shift at the residual
    /// `residual` (0 without a trust length).
    fn translation_shift(&self, residual: &[f64]) -> f64 {
        if self.settings.trust_length > 0.0 {
            crate::assembly::norm(residual) / (self.settings.trust_length * self.mean_radius)
        } else {
            0.0
        }
    }

    /// The continuation's `μ M` on the tangent `values` with the residual
    /// `residual` (module docs of [`super`], "Rigid-body modes"): `M` puts
    /// `1/n` on each equation of a sphere's `n` nodes, so that a rigid
    /// translation `t` of a sphere meets `μ t`, with `μ = ‖R‖ / ℓ`, `ℓ =
    /// continuation · R̄`. With the contacts' stiffness positive
    /// semidefinite on the translations, no correction translates a sphere
    /// by more than `ℓ`; `μ` vanishes with the residual.
    fn add_continuation(&self, values: &mut [f64], residual: &[f64]) {
        let mu = crate::assembly::norm(residual) / (self.settings.continuation * self.mean_radius);
        for sp in &self.spheres {
            let share = mu / sp.nodes.len() as f64;
            for n in sp.nodes.clone() {
                for k in 0..3 {
                    if let Some(eq) = self.problem.dofs.equation(3 * n + k) {
                        values[self.problem.diagonal_slot(eq)] += share;
                    }
                }
            }
        }
    }

    /// The displacement of each sphere's pin `A` in `u`.
    fn pin_displacements(&self, u: &[f64]) -> Vec<Vector3<f64>> {
        self.spheres
            .iter()
            .map(|sp| {
                let a = sp.pins.a;
                Vector3::new(u[3 * a], u[3 * a + 1], u[3 * a + 2])
            })
            .collect()
    }

    /// The drag spring on each sphere's pin `A`, `drag · E · R̄`, N/mm.
    fn drag_stiffness(&self) -> f64 {
        self.settings.drag * self.problem.model.material.elastic.young * self.mean_radius
    }

    /// The drag force on each sphere at `u`, N.
    pub fn drag_forces(&self, u: &[f64]) -> Vec<Vector3<f64>> {
        let k = self.drag_stiffness();
        self.pin_displacements(u)
            .iter()
            .zip(&self.anchors)
            .map(|(at, anchor)| (at - anchor) * k)
            .collect()
    }

    /// Put the walls at the box of load `t`.
    fn place_walls(&mut self, t: f64) {
        let d = self.domain(t);
        set_walls(&mut self.problem, &d);
    }
}

/// The opening strain `e` of a start packing: 1.5 times the largest
/// relative overlap, `(rᵢ + rⱼ)/dᵢⱼ − 1` of a pair and `r/g − 1` of a sphere
/// whose centre is `g` from a wall, 0 without overlaps (below 1e-12). Scaling the centres
/// and the box by `1 + e` about the box centre opens every contact.
pub fn opening_strain(packing: &Packing) -> f64 {
    let n = packing.len();
    let mut worst: f64 = 0.0;
    for i in 0..n {
        let (ci, ri) = (packing.positions[i], packing.radii[i]);
        for j in i + 1..n {
            let cj = packing.positions[j];
            let d = (0..3).map(|k| (ci[k] - cj[k]).powi(2)).sum::<f64>().sqrt();
            worst = worst.max((ri + packing.radii[j]) / d - 1.0);
        }
        for w in 0..6 {
            let g = packing.domain.wall_gap(w, ci);
            if g > 0.0 {
                worst = worst.max(ri / g - 1.0);
            }
        }
    }
    // Touching lattices: rounding, not overlap.
    if worst < 1e-12 {
        0.0
    } else {
        1.5 * worst
    }
}

/// `max(‖f_int‖, largest wall reaction, largest pair force)` of `e`.
fn packing_force_scale(e: &Evaluation, pair_force: f64) -> f64 {
    e.planes
        .iter()
        .map(|c| c.reaction.abs())
        .fold(e.internal_norm.max(pair_force), f64::max)
}

/// Wall `w = 2·axis + side` of `domain` as a plane whose normal points out
/// of the box (towards the wall, away from the spheres).
fn set_walls(problem: &mut Problem, domain: &Domain) {
    for (w, plane) in problem.planes.iter_mut().enumerate() {
        let (axis, side) = (w / 2, w % 2);
        let mut normal = Vector3::zeros();
        if side == 0 {
            normal[axis] = -1.0;
            plane.offset = -domain.lo[axis];
        } else {
            normal[axis] = 1.0;
            plane.offset = domain.hi[axis];
        }
        plane.normal = normal;
    }
}

impl Equations for PackingModel {
    fn problem(&self) -> &Problem {
        &self.problem
    }

    /// The linear step, and with free rotations the finite rotation of each
    /// sphere's rigid part on top ([`super::rotation`]). A sphere with a
    /// held translation ([`Self::with_held`]) keeps the linear step, whose
    /// held equation the term would move.
    fn advance(&self, u: &mut [f64], extra: &mut [f64], dx: &[f64], alpha: f64) {
        if !self.settings.free_rotations {
            crate::solve::newton::advance(&self.problem, (u, extra), dx, alpha);
            return;
        }
        let x = self.positions(u);
        // The linear step `d` once, then u ← u + d (the same bits as adding
        // it in place, since `d` starts from zeros).
        let mut d = vec![0.0; u.len()];
        crate::solve::newton::advance(&self.problem, (&mut d, extra), dx, alpha);
        for (ui, di) in u.iter_mut().zip(&d) {
            *ui += di;
        }
        let dofs = &self.problem.dofs;
        for s in &self.spheres {
            let free = (3 * s.nodes.start..3 * s.nodes.end).all(|k| dofs.equation(k).is_some());
            if !free {
                continue;
            }
            let at = |v: &[f64], n: usize| Vector3::new(v[3 * n], v[3 * n + 1], v[3 * n + 2]);
            let ds: Vec<_> = s.nodes.clone().map(|n| at(&d, n)).collect();
            let terms =
                super::rotation::finite_rotation_terms(&x[s.nodes.clone()], &s.weights, &ds);
            for (n, t) in s.nodes.clone().zip(terms) {
                for i in 0..3 {
                    u[3 * n + i] += t[i];
                }
            }
        }
    }

    /// The problem's residual and tangent (elements, walls), plus every
    /// sphere–sphere contact element: its residual, its faces' self-blocks
    /// into the sphere-diagonal tangent, its cross block kept for the
    /// coupled solve ([`super::coupled`]); then the stabilisation on the
    /// diagonal.
    fn evaluate(
        &mut self,
        u: &[f64],
        _extra: &[f64],
        old: &[[PlasticState; 4]],
        tangent: bool,
    ) -> Result<Evaluation, String> {
        let mut e = self
            .problem
            .evaluate(u, old, tangent)
            .map_err(|e| e.to_string())?;
        let x = self.positions(u);
        let contacts = self.pair_contacts(&x, tangent);
        if self.settings.latest_face_memory {
            self.latest_faces = contacts
                .iter()
                .map(|(ij, c)| (*ij, c.faces.iter().copied().collect()))
                .collect();
        }
        let mut max_force: f64 = 0.0;
        let mut cross = Vec::new();
        for ((i, j), c) in &contacts {
            max_force = max_force.max(c.normal_force);
            for el in &c.elements {
                let slave_sphere = self.sphere_of_node(el.nodes[0]);
                let master_sphere = if slave_sphere == *i { *j } else { *i };
                let faces = [
                    self.spheres[slave_sphere].faces.start + el.slave_face,
                    self.spheres[master_sphere].faces.start + el.master_face,
                ];
                for (half, &face) in faces.iter().enumerate() {
                    let o = 18 * half;
                    let local = &el.residual.as_slice()[o..o + 18];
                    let block = e.matrix.as_deref_mut().map(|values| {
                        let k: SMatrix<f64, 18, 18> = el.tangent.fixed_view::<18, 18>(o, o).into();
                        (k, values)
                    });
                    match block {
                        Some((k, values)) => self.problem.scatter_face(
                            face,
                            local,
                            &mut e.residual,
                            Some((k.as_slice(), values)),
                        ),
                        None => self
                            .problem
                            .scatter_face(face, local, &mut e.residual, None),
                    }
                }
                if tangent {
                    let eqs = |face: usize| -> [Option<usize>; 18] {
                        let nodes = self.problem.faces[face].nodes;
                        std::array::from_fn(|k| {
                            self.problem.dofs.equation(3 * nodes[k / 3] + k % 3)
                        })
                    };
                    cross.push(CrossBlock {
                        slave: eqs(faces[0]),
                        master: eqs(faces[1]),
                        k: el.tangent.fixed_view::<18, 18>(0, 18).into(),
                    });
                }
            }
        }
        self.last_pair_force = max_force;
        self.linear.force_scale = packing_force_scale(&e, max_force);
        let drag = self.drag_stiffness();
        for (sp, anchor) in self.spheres.iter().zip(&self.anchors) {
            let a = sp.pins.a;
            for k in 0..3 {
                if let Some(eq) = self.problem.dofs.equation(3 * a + k) {
                    e.residual[eq] += drag * (u[3 * a + k] - anchor[k]);
                    if let Some(values) = e.matrix.as_deref_mut() {
                        values[self.problem.diagonal_slot(eq)] += drag;
                    }
                }
            }
        }
        if let Some(values) = e.matrix.as_deref_mut() {
            let shift = self.settings.stabilisation
                * self.problem.model.material.elastic.young
                * self.mean_radius;
            self.problem.shift_diagonal(values, shift);
            if self.settings.continuation > 0.0 {
                self.add_continuation(values, &e.residual);
            }
            self.linear.cross = cross;
            self.linear.pending_shift = self.translation_shift(&e.residual);
        }
        if let Some(trace) = self.trace.as_mut() {
            let active = contacts
                .iter()
                .flat_map(|(ij, c)| c.faces.iter().map(move |(key, f)| ((*ij, *key), *f)))
                .collect();
            trace.record(
                &self.problem,
                &self.spheres,
                self.mean_radius,
                self.load,
                u,
                old,
                &e,
                active,
                self.linear.iterations,
                self.linear.negative_pivots(),
                tangent,
            );
        }
        Ok(e)
    }

    /// `1e-12 F R̄` with `F` the force scale of the last evaluation
    /// ([`Equations::force_scale`]): the work of an out-of-balance force of
    /// 1e-6 F (the default force tolerance) over 1e-6 R̄. A barely held
    /// sphere (one leaving a contact, one held by the stabilisation only)
    /// converges linearly, with corrections large against its residual; the
    /// energy test relative to the first correction then fails after the
    /// residual has met its tolerance (measured on the 15-sphere start:
    /// 1.7e-12 N after 15 iterations, against a tolerance of 3.6e-10 N).
    fn energy_floor(&self) -> f64 {
        let floor = 1e-6 * self.problem.model.material.elastic.young * self.mean_radius.powi(2);
        1e-12 * self.linear.force_scale.max(floor) * self.mean_radius
    }

    /// The sphere-diagonal factor and the coarse space ([`super::coupled`]).
    fn factorize(
        &mut self,
        solver: &mut LinearSolver,
        _u: &[f64],
        _extra: &[f64],
        eval: &Evaluation,
    ) -> Result<bool, String> {
        let values = eval.matrix.as_deref().ok_or("no tangent to factorise")?;
        self.linear.factorize(&self.problem, solver, values)
    }

    /// The damping leaves the sphere translations free
    /// ([`super::coupled::CoupledSolver::set_damping`]).
    fn damping(&mut self, mu: f64, diagonal: &[f64]) {
        self.linear.set_damping(mu, diagonal);
    }

    /// GMRES on the coupled tangent ([`super::coupled`]).
    fn solve(&mut self, solver: &mut LinearSolver, b: &mut [f64]) -> Result<(), String> {
        self.linear.solve(&self.problem, solver, b)
    }

    /// `max(‖f_int‖, largest wall reaction, largest pair force,
    /// 1e-6 E R̄²)`: the floor makes Newton's force tolerance (1e-6 of this)
    /// an absolute 1e-12 E R̄² while the box closes on contacts that carry
    /// almost nothing (4e-10 N for lead at R̄ = 0.19 mm, five orders below
    /// the smallest force the curve shows), instead of a fraction of those
    /// vanishing forces, which a sphere leaving a contact through the
    /// penalty's quadratic onset only reaches linearly.
    fn force_scale(&self, e: &Evaluation) -> f64 {
        let floor = 1e-6 * self.problem.model.material.elastic.young * self.mean_radius.powi(2);
        packing_force_scale(e, self.last_pair_force).max(floor)
    }
}

impl PathModel for PackingModel {
    type Record = PackingStep;

    /// A state whose largest sphere–sphere penetration exceeds half the
    /// contact margin
    /// (`contact_margin · R̄`) is refused: a point further behind a face
    /// than the margin is not in contact with it
    /// ([`crate::contact::surface`], step 4), so deeper contact would go
    /// unseen.
    fn admissible(&self, step: &PackingStep) -> Result<(), String> {
        let margin = self.settings.contact_margin * self.mean_radius;
        match step
            .pairs
            .iter()
            .max_by(|a, b| a.max_penetration.total_cmp(&b.max_penetration))
        {
            Some(c) if c.max_penetration > 0.5 * margin => Err(format!(
                "spheres {} and {} penetrate by {:.3e} R̄, more than half the contact margin ({} R̄), beyond which contact is not seen: a softer penalty than this contact needs (a fresh run with a larger --penalty), or a point taken at the far side of a deformed surface (docs/design.md §10)",
                c.i,
                c.j,
                c.max_penetration / self.mean_radius,
                self.settings.contact_margin
            )),
            _ => Ok(()),
        }
    }

    fn set_load(&mut self, t: f64, _extra: &[f64]) {
        self.load = t;
        self.place_walls(t);
    }

    fn predicted(&mut self, u: &[f64]) {
        self.reanchored = 0;
        self.latest_faces.clear();
        // Each attempt starts its own analysis, so that a resumed path,
        // whose solver holds none, repeats the uninterrupted one.
        self.linear.forget_analysis();
        let (last, t_last) = &self.converged_pins;
        let (from, to) = (self.domain(*t_last), self.domain(self.load));
        self.anchors = self
            .spheres
            .iter()
            .enumerate()
            .map(|(i, sp)| {
                let a = sp.pins.a;
                let Some(at) = last.get(i) else {
                    return Vector3::new(u[3 * a], u[3 * a + 1], u[3 * a + 2]);
                };
                let x = self.problem.nodes[a];
                let c = densify_dem::Vec3([x[0] + at[0], x[1] + at[1], x[2] + at[2]]);
                let moved = from.map_point(&to, c);
                at + Vector3::new(moved[0] - c[0], moved[1] - c[1], moved[2] - c[2])
            })
            .collect();
    }

    /// The drag relaxes away (module docs, "Rigid-body modes"): while the
    /// largest drag force exceeds `DRAG_RELAXED` (1e-6) of the largest pair force,
    /// its anchors move to the converged state and the increment is solved
    /// again, at most `drag_relaxations` times ([`super::PackingSettings`];
    /// a floppy packing keeps its drag, `max_net_force_ratio` shows it).
    fn reanchor(&mut self, u: &[f64]) -> bool {
        if self.settings.drag == 0.0 || self.reanchored >= self.settings.drag_relaxations {
            return false;
        }
        let largest = self
            .drag_forces(u)
            .iter()
            .map(|f| f.norm())
            .fold(0.0, f64::max);
        if largest <= DRAG_RELAXED * self.last_pair_force {
            return false;
        }
        self.reanchored += 1;
        self.anchors = self.pin_displacements(u);
        true
    }

    /// The master faces of the last converged state and its pin
    /// displacements (the drag's anchors), sorted.
    fn memory(&self) -> serde_json::Value {
        let mut faces: Vec<PairFaces> = self
            .face_memory
            .iter()
            .map(|(ij, m)| {
                let mut m: Vec<_> = m.iter().map(|(k, f)| (*k, *f)).collect();
                m.sort_unstable();
                (*ij, m)
            })
            .collect();
        faces.sort_unstable_by_key(|(ij, _)| *ij);
        let memory = PackingMemory {
            faces,
            pins: self
                .converged_pins
                .0
                .iter()
                .map(|p| [p.x, p.y, p.z])
                .collect(),
            pins_load: self.converged_pins.1,
        };
        serde_json::to_value(memory).expect("plain numbers serialise")
    }

    fn restore(&mut self, memory: &serde_json::Value) -> Result<(), String> {
        let m: PackingMemory =
            serde_json::from_value(memory.clone()).map_err(|e| format!("packing memory: {e}"))?;
        let n = self.spheres.len();
        if !(m.pins.is_empty() || m.pins.len() == n)
            || m.faces.iter().any(|((i, j), _)| *i >= n || *j >= n)
        {
            return Err(format!(
                "packing memory: {} pins and pairs up to sphere {} for a packing of {n} spheres",
                m.pins.len(),
                m.faces.iter().map(|((_, j), _)| *j).max().unwrap_or(0)
            ));
        }
        self.face_memory = m
            .faces
            .into_iter()
            .map(|(ij, f)| (ij, f.into_iter().collect()))
            .collect();
        self.converged_pins = (
            m.pins
                .iter()
                .map(|p| Vector3::new(p[0], p[1], p[2]))
                .collect(),
            m.pins_load,
        );
        Ok(())
    }

    /// Every sphere translated with the affine motion of the box.
    fn first_predictor(&self, t: f64) -> Option<Vec<f64>> {
        let to = self.domain(t);
        let mut u = vec![0.0; 3 * self.problem.nodes.len()];
        for s in &self.spheres {
            let c = densify_dem::Vec3(s.centre.into());
            let moved = self.domain(0.0).map_point(&to, c);
            let d = [0, 1, 2].map(|k| moved[k] - c[k]);
            for n in s.nodes.clone() {
                u[3 * n..3 * n + 3].copy_from_slice(&d);
            }
        }
        Some(u)
    }

    fn record(&mut self, u: &[f64], _extra: &[f64], eval: &Evaluation) -> PackingStep {
        self.converged_pins = (self.pin_displacements(u), self.load);
        let x = self.positions(u);
        let centres: Vec<Vector3<f64>> = self.spheres.iter().map(|s| s.centre_of_mass(u)).collect();
        let n_spheres = self.spheres.len();
        let mut net = vec![Vector3::zeros(); n_spheres];
        let mut moments = vec![Vector3::zeros(); n_spheres];
        // The force on a node is minus the contact residual there.
        let mut add_force = |node: usize, f: Vector3<f64>, s: usize| {
            net[s] += f;
            moments[s] += (x[node] - centres[s]).cross(&f);
        };
        let mut pairs = Vec::new();
        let mut max_penetration: f64 = 0.0;
        let contacts = self.pair_contacts(&x, false);
        if self.settings.face_memory {
            self.face_memory = contacts
                .iter()
                .map(|(ij, c)| (*ij, c.faces.iter().copied().collect()))
                .collect();
        }
        self.latest_faces.clear();
        for ((i, j), c) in contacts {
            if c.active_points == 0 {
                continue;
            }
            let mut on = [Vector3::zeros(); 2];
            for el in &c.elements {
                for (a, &node) in el.nodes.iter().enumerate() {
                    let f = -Vector3::new(
                        el.residual[3 * a],
                        el.residual[3 * a + 1],
                        el.residual[3 * a + 2],
                    );
                    let s = self.sphere_of_node(node);
                    on[usize::from(s == j)] += f;
                    add_force(node, f, s);
                }
            }
            max_penetration = max_penetration.max(c.max_penetration);
            pairs.push(PairContact {
                i,
                j,
                force: on[0].norm(),
                force_on_i: on[0],
                force_on_j: on[1],
                h: self.spheres[i].radius + self.spheres[j].radius
                    - (centres[i] - centres[j]).norm(),
                max_penetration: c.max_penetration,
                active_points: c.active_points,
            });
        }
        let mut walls = Vec::new();
        for (s, sphere) in self.spheres.iter().enumerate() {
            for (w, plane) in self.problem.planes.iter().enumerate() {
                let (mut force, mut pen) = (0.0, 0.0f64);
                for f in sphere.faces.clone() {
                    let face = &self.problem.faces[f];
                    let xf = face.nodes.map(|n| x[n]);
                    let mut fv = FaceVector::zeros();
                    let c = face.add_plane(plane, &self.penalty, &xf, &mut fv, None);
                    if c.active_points == 0 {
                        continue;
                    }
                    force += c.reaction;
                    pen = pen.max(c.max_penetration);
                    for (a, &node) in face.nodes.iter().enumerate() {
                        let f = -Vector3::new(fv[3 * a], fv[3 * a + 1], fv[3 * a + 2]);
                        add_force(node, f, s);
                    }
                }
                if force > 0.0 {
                    max_penetration = max_penetration.max(pen);
                    let distance = plane.gap(&centres[s]);
                    walls.push(WallContact {
                        sphere: s,
                        wall: w,
                        force,
                        h: 2.0 * (sphere.radius - distance),
                        max_penetration: pen,
                    });
                }
            }
        }
        let mut wall_reactions = [0.0; 6];
        for (r, c) in wall_reactions.iter_mut().zip(&eval.planes) {
            *r = c.reaction;
        }
        let domain = self.problem_domain();
        let compressed: Vec<usize> = self
            .mode
            .axes()
            .iter()
            .flat_map(|&a| [2 * a, 2 * a + 1])
            .collect();
        let wall_force =
            compressed.iter().map(|&w| wall_reactions[w]).sum::<f64>() / compressed.len() as f64;
        let max_contact_force = pairs
            .iter()
            .map(|p| p.force)
            .chain(walls.iter().map(|w| w.force))
            .fold(0.0, f64::max);
        PackingStep {
            domain,
            rho: self.solid_volume / domain.volume(),
            wall_reactions,
            wall_force,
            pairs,
            walls,
            centres,
            net_forces: net,
            moments,
            max_contact_force,
            max_penetration,
            volume_change: eval.volume / self.solid_volume - 1.0,
        }
    }
}

/// A sphere pair and the master face of each of its active slave points
/// (`(pass, slave face, point) → master face`, sorted).
type PairFaces = ((usize, usize), Vec<((usize, usize, usize), usize)>);

/// [`PathModel::memory`] of a packing.
#[derive(Debug, serde::Serialize, serde::Deserialize)]
struct PackingMemory {
    /// Per sphere pair, the master face of every active slave point.
    faces: Vec<PairFaces>,
    /// Each sphere's pin `A` displacement.
    pins: Vec<[f64; 3]>,
    /// The load of that state.
    pins_load: f64,
}

impl PackingModel {
    /// The box the walls are at now.
    fn problem_domain(&self) -> Domain {
        let p = &self.problem.planes;
        let lo = densify_dem::Vec3([-p[0].offset, -p[2].offset, -p[4].offset]);
        let hi = densify_dem::Vec3([p[1].offset, p[3].offset, p[5].offset]);
        Domain::walls(lo, hi)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solve::settings::SolverSettings;
    use densify_dem::Vec3;
    use densify_mesh::models::{self, Level, MeshParams, Model, COMMITTED_RADIUS};

    /// `‖a − b‖ / ‖b‖`.
    fn relative_gap(a: &[f64], b: &[f64]) -> f64 {
        let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
        crate::assembly::norm(&d) / crate::assembly::norm(b)
    }

    /// The opening strain opens exactly the worst overlap by its factor 1.5:
    /// a pair overlapping by 1 % of the centre distance and a sphere 0.2 %
    /// into a wall; a touching lattice has none.
    #[test]
    fn opening_strain_opens_the_worst_overlap() {
        let packing = Packing {
            positions: vec![Vec3([0.0, 0.0, 0.0]), Vec3([1.98, 0.0, 0.0])],
            radii: vec![1.0, 1.0],
            domain: Domain::walls(Vec3([-0.998, -3.0, -3.0]), Vec3([5.0, 3.0, 3.0])),
        };
        let e = opening_strain(&packing);
        let pair: f64 = 2.0 / 1.98 - 1.0;
        let wall = 1.0 / 0.998 - 1.0;
        assert!((e - 1.5 * pair.max(wall)).abs() < 1e-15, "{e}");
        let sc = densify_dem::lattice(
            densify_dem::Lattice::Sc,
            1.0,
            [2, 2, 2],
            densify_dem::BoundaryKind::Walls,
        )
        .unwrap();
        assert_eq!(opening_strain(&sc), 0.0);
    }

    /// The committed coarse whole-sphere mesh.
    fn coarse_sphere() -> densify_mesh::Mesh {
        models::load(
            Model::Sphere,
            &MeshParams::new(COMMITTED_RADIUS, Level::Coarse),
        )
        .unwrap()
    }

    /// Two unit spheres stacked along z in a die box that touches them.
    fn stacked_packing() -> Packing {
        Packing {
            positions: vec![Vec3([0.0, 0.0, -1.0]), Vec3([0.0, 0.0, 1.0])],
            radii: vec![1.0, 1.0],
            domain: Domain::walls(Vec3([-1.5, -1.5, -2.0]), Vec3([1.5, 1.5, 2.0])),
        }
    }

    /// Two coarse spheres stacked in z between the walls of a die, their
    /// sideways translations held (the stack is unstable sideways).
    fn stacked_pair(settings: PackingSettings) -> PackingModel {
        let mesh = coarse_sphere();
        PackingModel::with_held(
            &stacked_packing(),
            &mesh,
            COMMITTED_RADIUS,
            &crate::testing::lead(),
            LoadMode::Die,
            settings,
            &[(0, 0), (0, 1), (1, 0), (1, 1)],
        )
        .unwrap()
    }

    /// With free rotations a Newton step turns each sphere by the finite
    /// rotation of its rigid part ([`super::super::rotation`]): the linear
    /// field of a 0.3 rad rotation about the first sphere's centre of mass
    /// (with a translation), stepped by the model, keeps every node
    /// distance to 1e-12 R, where the linear step stretches the sphere by
    /// about 0.3²/2. The second sphere, given no correction, does not move.
    #[test]
    fn a_free_sphere_turned_by_a_newton_step_is_turned_rigidly() {
        let m = stacked_pair(PackingSettings {
            free_rotations: true,
            ..PackingSettings::default()
        });
        let n = m.problem.nodes.len();
        let mut u = vec![0.0; 3 * n];
        let s0 = &m.spheres[0];
        let held = s0
            .nodes
            .clone()
            .any(|k| (0..3).any(|i| m.problem.dofs.equation(3 * k + i).is_none()));
        assert!(
            held,
            "the stacked pair holds sphere 0's sideways translation"
        );
        // The same pair without held translations.
        let free = PackingModel::new(
            &stacked_packing(),
            &coarse_sphere(),
            COMMITTED_RADIUS,
            &crate::testing::lead(),
            LoadMode::Die,
            PackingSettings {
                free_rotations: true,
                ..PackingSettings::default()
            },
        )
        .unwrap();
        assert_eq!(free.problem.dofs.free(), 3 * n, "no ties, nothing held");
        let s = &free.spheres[0];
        let c = s.centre_of_mass(&u);
        let theta = Vector3::new(0.1, -0.2, 0.25).normalize() * 0.3;
        let t = Vector3::new(0.01, 0.02, -0.03);
        let mut d = vec![0.0; 3 * n];
        for k in s.nodes.clone() {
            let v = t + theta.cross(&(free.problem.position(&u, k) - c));
            d[3 * k..3 * k + 3].copy_from_slice(v.as_slice());
        }
        let mut dx = vec![0.0; free.problem.dofs.free()];
        for (dof, v) in d.iter().enumerate() {
            dx[free.problem.dofs.equation(dof).unwrap()] = *v;
        }
        let x0 = free.positions(&u);
        let mut linear = u.clone();
        crate::solve::newton::advance(&free.problem, (&mut linear, &mut []), &dx, 1.0);
        free.advance(&mut u, &mut [], &dx, 1.0);
        let (x1, xl) = (free.positions(&u), free.positions(&linear));
        let (a, b) = (s.nodes.start, s.nodes.end - 1);
        let l0 = (x0[a] - x0[b]).norm();
        let mut worst: f64 = 0.0;
        for k in s.nodes.clone().step_by(97) {
            for j in s.nodes.clone().step_by(89) {
                let l = (x0[k] - x0[j]).norm();
                worst = worst.max(((x1[k] - x1[j]).norm() - l).abs() / s.radius);
            }
        }
        assert!(
            worst < 1e-12,
            "finite step changes a distance by {worst:e} R"
        );
        let stretch = (xl[a] - xl[b]).norm() / l0 - 1.0;
        assert!(stretch > 1e-3, "the linear step stretches: {stretch:e}");
        let other = &free.spheres[1];
        for k in other.nodes.clone() {
            assert_eq!(x1[k], x0[k]);
        }
    }

    /// Two coarse spheres of an SC 2 × 1 × 1 lattice under hydrostatic
    /// compaction to t = 0.008 with the lattice's defaults
    /// ([`PackingSettings::for_start`]), tied and with free rotations. Free,
    /// every converged state's net moment on each sphere is below 1e-6 of
    /// the largest contact force times R̄ and its net force below 1e-6 of the
    /// largest contact force (tied, the ties carry more than 1e-3 of it);
    /// the wall force at t = 0.008 differs from the tied run's by what the
    /// ties held (within 5 %).
    #[test]
    fn free_rotations_leave_no_moment() {
        let packing = densify_dem::lattice(
            densify_dem::Lattice::Sc,
            1.0,
            [2, 1, 1],
            densify_dem::BoundaryKind::Walls,
        )
        .unwrap();
        let base = PackingSettings::for_start(&packing, LoadMode::Hydrostatic);
        let run = |settings: PackingSettings| {
            let mut m = PackingModel::new(
                &packing,
                &coarse_sphere(),
                COMMITTED_RADIUS,
                &crate::testing::lead(),
                LoadMode::Hydrostatic,
                settings,
            )
            .unwrap();
            let solver = SolverSettings {
                initial_step: 0.002,
                max_step: 0.002,
                landmark_spacing: 0.002,
                ..SolverSettings::default()
            };
            let mut steps = Vec::new();
            let rho_max = m.rho(0.008);
            let out = super::super::run::compact(&mut m, rho_max, &solver, &mut |_, s, _| {
                steps.push(s.clone())
            })
            .unwrap();
            assert_eq!(out.stop, crate::solve::stepping::Stop::Completed);
            (steps, m.mean_radius)
        };
        let (tied, r_bar) = run(base);
        let (free, _) = run(PackingSettings {
            free_rotations: true,
            ..base
        });
        let moment = |s: &PackingStep| {
            s.moments.iter().map(|m| m.norm()).fold(0.0, f64::max) / (s.max_contact_force * r_bar)
        };
        let net = |s: &PackingStep| {
            s.net_forces.iter().map(|f| f.norm()).fold(0.0, f64::max) / s.max_contact_force
        };
        for (name, run) in [("tied", &tied), ("free", &free)] {
            for s in run {
                println!(
                    "{name}: rho {:.5}, wall force {:.6e}, moment ratio {:.2e}, net force ratio {:.2e}",
                    s.rho,
                    s.wall_force,
                    moment(s),
                    net(s)
                );
            }
        }
        for b in &free {
            assert!(b.max_contact_force > 0.0);
            assert!(moment(b) <= 1e-6, "moment ratio {:e}", moment(b));
            assert!(net(b) <= 1e-6, "net force ratio {:e}", net(b));
        }
        let (a, b) = (tied.last().unwrap(), free.last().unwrap());
        assert_eq!(a.rho, b.rho);
        assert!((b.wall_force / a.wall_force - 1.0).abs() < 5e-2);
        assert!(
            tied.iter().map(moment).fold(0.0, f64::max) > 1e-3,
            "the ties carry a moment"
        );
    }

    /// A state deeper in contact than half the margin is refused, with the
    /// reason: the stacked pair pressed to t = 0.008 with the default
    /// margin, then with a margin of 1.5 times its first state's largest
    /// pair penetration (so that half the margin lies below it). The path
    /// driver's handling of a refusal is tested in [`crate::solve::path`].
    #[test]
    fn a_penetration_beyond_half_the_margin_stops_the_path() {
        let solver = SolverSettings {
            initial_step: 0.004,
            max_step: 0.004,
            ..SolverSettings::default()
        };
        let run = |contact_margin: f64| {
            let mut m = stacked_pair(PackingSettings {
                contact_margin,
                ..PackingSettings::default()
            });
            let rho_max = m.rho(0.008);
            let mut deepest = Vec::new();
            let out = super::super::run::compact(&mut m, rho_max, &solver, &mut |_, s, _| {
                deepest.push(s.pairs.iter().fold(0.0f64, |a, c| a.max(c.max_penetration)))
            })
            .unwrap();
            (out.stop, deepest, m.mean_radius)
        };
        let (stop, deepest, radius) = run(PackingSettings::default().contact_margin);
        assert_eq!(stop, crate::solve::stepping::Stop::Completed);
        let first = deepest[0];
        assert!(first > 0.0, "the pair is in contact");
        let (stop, states, _) = run(1.5 * first / radius);
        match &stop {
            crate::solve::stepping::Stop::Refused { reason, .. } => {
                assert!(reason.contains("spheres 0 and 1"), "{reason}");
                assert!(reason.contains("contact margin"), "{reason}")
            }
            other => panic!("{other:?}"),
        }
        assert!(states.is_empty(), "{states:?}");
    }

    /// A path resumed from the checkpoint of a converged state (written as
    /// JSON and read back) repeats the uninterrupted path bit for bit: the
    /// stacked pair with the drag (its anchors), the latest face memory and
    /// the translation shift on, four increments straight against two, a
    /// checkpoint, and two more in a new model.
    #[test]
    fn a_resumed_path_repeats_the_uninterrupted_one_bit_for_bit() {
        use crate::solve::path::Resume;
        let settings = PackingSettings {
            drag: 1e-4,
            trust_length: 1e-3,
            latest_face_memory: true,
            ..PackingSettings::default()
        };
        let solver = SolverSettings {
            initial_step: 0.002,
            max_step: 0.004,
            ..SolverSettings::default()
        };
        let run = |m: &mut PackingModel, t_end: f64, resume: Option<Resume>| {
            let mut states = Vec::new();
            let mut last = None;
            let rho_max = m.rho(t_end);
            let out = super::super::run::compact_from(
                m,
                rho_max,
                &solver,
                &mut |r, s, st| states.push((r.t, s.wall_reactions, st.u.clone())),
                resume,
                crate::solve::path::PathHooks {
                    checkpoint: Some(&mut |r: &Resume| last = Some(r.clone())),
                    ..Default::default()
                },
            )
            .unwrap();
            assert_eq!(out.stop, crate::solve::stepping::Stop::Completed);
            (states, last.unwrap())
        };
        let (straight, _) = run(&mut stacked_pair(settings), 0.012, None);
        let (first, checkpoint) = run(&mut stacked_pair(settings), 0.006, None);
        let text = serde_json::to_string(&checkpoint).unwrap();
        let back: Resume = serde_json::from_str(&text).unwrap();
        assert_eq!(back, checkpoint, "the checkpoint survives JSON");
        let (rest, _) = run(&mut stacked_pair(settings), 0.012, Some(back));
        assert!(
            first.len() >= 2 && !rest.is_empty(),
            "{} + {}",
            first.len(),
            rest.len()
        );
        let resumed: Vec<_> = first.into_iter().chain(rest).collect();
        assert_eq!(resumed.len(), straight.len());
        assert!(straight.last().unwrap().1[5] > 0.0, "the walls are loaded");
        for (a, b) in straight.iter().zip(&resumed) {
            assert!(a == b, "the resumed path departs at t = {}", a.0);
        }
    }

    /// The converged states `(ρ, wall force, centres)` of the stacked pair
    /// with `settings`, pressed to t = 0.01 in steps a cut-back would not
    /// split (the wall force grows by 40 % an increment of 0.0025 at the
    /// end; with an exact linear solve the plain run cut that one back).
    fn pressed_stack(
        settings: PackingSettings,
        damping: f64,
    ) -> Vec<(f64, f64, Vec<Vector3<f64>>)> {
        let mut m = stacked_pair(settings);
        let solver = SolverSettings {
            initial_step: 0.00125,
            max_step: 0.00125,
            landmark_spacing: 0.00125,
            damping,
            ..SolverSettings::default()
        };
        let mut steps = Vec::new();
        let rho_max = m.rho(0.01);
        let out = super::super::run::compact(&mut m, rho_max, &solver, &mut |_, s, _| {
            steps.push((s.rho, s.wall_force, s.centres.clone()))
        })
        .unwrap();
        assert_eq!(out.stop, crate::solve::stepping::Stop::Completed);
        steps
    }

    /// The stacked pair with `settings` reaches the plain run's states:
    /// wall forces to 1e-5, centres to 1e-7 mm.
    fn assert_same_states_as_plain(settings: PackingSettings, damping: f64) {
        let plain = pressed_stack(PackingSettings::default(), 0.0);
        let other = pressed_stack(settings, damping);
        assert_eq!(plain.len(), other.len());
        assert!(plain.last().unwrap().1 > 0.0, "the spheres are loaded");
        for ((rho, f, c), (rho_s, f_s, c_s)) in plain.iter().zip(&other) {
            assert_eq!(rho, rho_s);
            assert!((f - f_s).abs() <= 1e-5 * f.abs(), "wall force {f} vs {f_s}");
            for (a, b) in c.iter().zip(c_s) {
                assert!((a - b).norm() < 1e-7, "centre {a} vs {b}");
            }
        }
    }

    /// The translation shift (`trust_length`, [`super::super::coupled`])
    /// is in the tangent only: two coarse spheres pressed head-on between
    /// two walls (their sideways translations held: the stack is unstable
    /// sideways) reach the same states with and without it, to Newton's
    /// tolerance.
    #[test]
    fn translation_shift_leaves_the_converged_states_unchanged() {
        assert_same_states_as_plain(
            PackingSettings {
                trust_length: 1e-3,
                ..PackingSettings::default()
            },
            0.0,
        );
    }

    /// The continuation's shift (`μ M` in the factor) changes the
    /// corrections, not the converged states: the stacked pair as above
    /// with `continuation` 1e-2.
    #[test]
    fn continuation_leaves_the_converged_states_unchanged() {
        assert_same_states_as_plain(
            PackingSettings {
                continuation: 1e-2,
                ..PackingSettings::default()
            },
            0.0,
        );
    }

    /// Newton's damping (`μ D_⊥` in the tangent, [`super::super::coupled`])
    /// changes the corrections, not the converged states: the stacked pair
    /// as above with `damping` 1e-2.
    #[test]
    fn damping_leaves_the_converged_states_unchanged() {
        assert_same_states_as_plain(PackingSettings::default(), 1e-2);
    }

    /// With `latest_face_memory` a slave point keeps the master face of the
    /// previous evaluation of the attempt: two coarse spheres 10 % of R into
    /// each other, evaluated once, then slid sideways by 0.3 % of R. Without
    /// the converged state's memory (none yet) some points change faces;
    /// with the latest evaluation's, none does, and their gaps stay those of
    /// the extended patches (the pair force moves by less than 1 %).
    #[test]
    fn latest_face_memory_keeps_the_faces_of_the_previous_evaluation() {
        use crate::solve::path::State;
        let mesh = coarse_sphere();
        let packing = Packing {
            positions: vec![Vec3([0.0, 0.0, -1.0]), Vec3([0.0, 0.0, 1.0])],
            radii: vec![1.0, 1.0],
            domain: Domain::walls(Vec3([-3.0, -3.0, -3.0]), Vec3([3.0, 3.0, 3.0])),
        };
        let faces_of = |c: &[((usize, usize), crate::contact::surface::SurfaceContact)]| {
            c.iter()
                .flat_map(|(ij, c)| c.faces.iter().map(move |(k, f)| ((*ij, *k), *f)))
                .collect::<std::collections::HashMap<_, _>>()
        };
        let run = |latest_face_memory: bool| {
            let settings = PackingSettings {
                latest_face_memory,
                ..PackingSettings::default()
            };
            let mut m = PackingModel::new(
                &packing,
                &mesh,
                COMMITTED_RADIUS,
                &crate::testing::lead(),
                LoadMode::Hydrostatic,
                settings,
            )
            .unwrap();
            let moved = |dx: f64, dz: f64| {
                let mut u = vec![0.0; 3 * m.problem.nodes.len()];
                for n in m.spheres[1].nodes.clone() {
                    u[3 * n] = dx;
                    u[3 * n + 2] = dz;
                }
                u
            };
            let (u1, u2) = (moved(0.0, -0.1), moved(0.003, -0.1));
            let old = State::at_rest(&m.problem).states;
            m.set_load(0.0, &[]);
            m.predicted(&u1);
            let first = faces_of(&m.pair_contacts(&m.positions(&u1), false));
            m.evaluate(&u1, &[], &old, false).unwrap();
            let second = m.pair_contacts(&m.positions(&u2), false);
            let switched = faces_of(&second)
                .iter()
                .filter(|(k, f)| first.get(k).is_some_and(|f1| f1 != *f))
                .count();
            (switched, first.len(), second[0].1.normal_force)
        };
        let (free, points, f_free) = run(false);
        let (kept, points_kept, f_kept) = run(true);
        assert_eq!(points, points_kept);
        assert!(points > 50, "{points} active points");
        assert!(
            free > 0,
            "without the latest faces some points switch ({free} of {points})"
        );
        assert_eq!(kept, 0, "with them none does");
        assert!(
            (f_kept - f_free).abs() < 1e-2 * f_free,
            "{f_kept} vs {f_free}"
        );
    }

    /// Two coarse spheres pressed into each other and a wall (die load at
    /// t = 0.02, with the drag 1e-3, whose spring is in the residual and the
    /// tangent): the model, its predictor and the evaluation there, with
    /// the tangent.
    fn pressed_pair() -> (PackingModel, Vec<f64>, Evaluation) {
        let mesh = coarse_sphere();
        let packing = Packing {
            positions: vec![Vec3([0.0, 0.0, -1.0]), Vec3([0.1, 0.05, 1.0])],
            radii: vec![1.0, 1.0],
            domain: Domain::walls(Vec3([-2.0, -2.0, -2.0]), Vec3([2.0, 2.0, 2.0])),
        };
        let mut m = PackingModel::new(
            &packing,
            &mesh,
            COMMITTED_RADIUS,
            &crate::testing::lead(),
            LoadMode::Die,
            PackingSettings {
                drag: 1e-3,
                ..PackingSettings::default()
            },
        )
        .unwrap();
        let t = 0.02;
        m.set_load(t, &[]);
        let u = m.first_predictor(t).unwrap();
        m.predicted(&u);
        let old = vec![[PlasticState::default(); 4]; m.problem.elements.len()];
        let e = m.evaluate(&u, &[], &old, true).unwrap();
        assert!(!m.linear.cross.is_empty(), "the spheres touch");
        (m, u, e)
    }

    /// With [`Preconditioner::Coupled`] the preconditioner factorises
    /// `K_D + K_X` itself: GMRES solves the unshifted tangent of two
    /// touching spheres in one iteration, the shifted one in at most
    /// `3N + 1` (the shift has rank 3N), both to the tightest tolerance;
    /// with the sphere blocks it takes more.
    #[test]
    fn the_coupled_factor_leaves_gmres_only_the_translation_shift() {
        use super::super::coupled::Preconditioner;
        let (mut m, u, e) = pressed_pair();
        let mut solver = LinearSolver::new(&m.problem).unwrap();
        // The tightest tolerance, and f64, so that the coupled factor is
        // exact.
        m.linear.force_scale = 0.0;
        m.linear.precision = crate::solve::linear::FactorPrecision::Double;
        let mut iterations = |m: &mut PackingModel, pc, shift| {
            m.linear.preconditioner = pc;
            m.linear.pending_shift = shift;
            m.factorize(&mut solver, &u, &[], &e).unwrap();
            let before = m.linear.iterations;
            let mut x = e.residual.clone();
            m.solve(&mut solver, &mut x).unwrap();
            let kx = m.linear.apply(&m.problem, &x);
            let res = relative_gap(&kx, &e.residual);
            assert!(res < 1e-9, "{pc:?}, shift {shift}: residual {res:e}");
            m.linear.iterations - before
        };
        let mu = 10.0 * m.problem.model.material.elastic.young * m.mean_radius;
        let blocks = iterations(&mut m, Preconditioner::Blocks, 0.0);
        let coupled = iterations(&mut m, Preconditioner::Coupled, 0.0);
        let coupled_shifted = iterations(&mut m, Preconditioner::Coupled, mu);
        assert_eq!(coupled, 1, "unshifted, coupled factor");
        assert!(coupled_shifted <= 7, "shifted: {coupled_shifted}");
        assert!(blocks > coupled_shifted, "blocks {blocks} iterations");
        assert_eq!(m.linear.analyses, 1, "one pattern, one analysis");
    }

    /// A factor kept from the last iterate ([`CoupledSolver::reuse`])
    /// only preconditions: after a tenth of a Newton correction of the pressed
    /// pair, the solve with the reused factor gives the fresh factor's
    /// correction to GMRES's tolerance in more iterations; a reuse limit
    /// below what the stale factor needs renews the factor within the
    /// solve, with the same correction; and a new attempt
    /// ([`CoupledSolver::forget_analysis`]) factorises whatever the limit.
    ///
    /// [`CoupledSolver::reuse`]: super::super::coupled::CoupledSolver::reuse
    /// [`CoupledSolver::forget_analysis`]: super::super::coupled::CoupledSolver::forget_analysis
    #[test]
    fn a_reused_factor_changes_the_gmres_iterations_not_the_correction() {
        let (mut m, u, e) = pressed_pair();
        let mut solver = LinearSolver::new(&m.problem).unwrap();
        m.linear.precision = crate::solve::linear::FactorPrecision::Double;
        // The correction at (u, e) with the threshold `below`, and its
        // GMRES iterations.
        let correction = |m: &mut PackingModel,
                          solver: &mut LinearSolver,
                          (u, e): (&[f64], &Evaluation),
                          below: usize| {
            m.linear.reuse = format!("{below}").parse().unwrap();
            // The tightest tolerance (the evaluation set the force scale).
            m.linear.force_scale = 0.0;
            m.factorize(solver, u, &[], e).unwrap();
            let before = m.linear.iterations;
            let mut x = e.residual.clone();
            m.solve(solver, &mut x).unwrap();
            (x, m.linear.iterations - before)
        };
        let (x, _) = correction(&mut m, &mut solver, (&u, &e), 50);
        assert_eq!(m.linear.reuses, 0, "the first factorisation of an attempt");
        let mut u2 = u.clone();
        m.problem.dofs.add_scaled(&mut u2, &x, 0.1);
        let old = vec![[PlasticState::default(); 4]; m.problem.elements.len()];
        let e2 = m.evaluate(&u2, &[], &old, true).unwrap();
        // Fresh at u2 (a limit of 0 never reuses).
        let (fresh, fresh_its) = correction(&mut m, &mut solver, (&u2, &e2), 0);
        assert_eq!(m.linear.reuses, 0);
        // Hold u's factor again, then reuse it at u2 with room.
        correction(&mut m, &mut solver, (&u, &e), 0);
        let (reused, reused_its) = correction(&mut m, &mut solver, (&u2, &e2), 50);
        assert_eq!((m.linear.reuses, m.linear.refreshes), (1, 0));
        assert!(
            reused_its > fresh_its,
            "stale factor: {reused_its} iterations, fresh {fresh_its}"
        );
        let gap = relative_gap(&reused, &fresh);
        assert!(
            gap < 1e-8,
            "reused against fresh: {gap:e} ({reused_its} vs {fresh_its} iterations)"
        );
        // Reuse it with too little room: renewed within the solve.
        correction(&mut m, &mut solver, (&u, &e), 0);
        let limit = ((reused_its - 1) / super::super::coupled::STALE_LIMIT).max(1);
        let (renewed, _) = correction(&mut m, &mut solver, (&u2, &e2), limit);
        assert_eq!((m.linear.reuses, m.linear.refreshes), (2, 1));
        assert!(relative_gap(&renewed, &fresh) < 1e-8);
        m.linear.forget_analysis();
        correction(&mut m, &mut solver, (&u2, &e2), 50);
        assert_eq!(m.linear.reuses, 2, "a new attempt factorises");
    }

    /// Two coarse spheres pressed into each other and a wall: the coupled
    /// tangent `K_D + K_X` ([`super::super::coupled`]) against central
    /// differences of the residual along a random direction, and the GMRES
    /// solve against its own operator.
    #[test]
    fn coupled_tangent_matches_finite_differences_of_the_residual() {
        let (mut m, u, e) = pressed_pair();
        let old = vec![[PlasticState::default(); 4]; m.problem.elements.len()];
        let mut solver = LinearSolver::new(&m.problem).unwrap();
        m.factorize(&mut solver, &u, &[], &e).unwrap();
        let n = m.problem.dofs.free();
        let mut rng = 12345u64;
        let d: Vec<f64> = (0..n)
            .map(|_| {
                rng = rng
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((rng >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 1e-3
            })
            .collect();
        let shifted = |s: f64| {
            let mut v = u.clone();
            m.problem.dofs.add_scaled(&mut v, &d, s);
            v
        };
        let h = 1e-4;
        let (up, um) = (shifted(h), shifted(-h));
        let rp = m.evaluate(&up, &[], &old, false).unwrap().residual;
        let rm = m.evaluate(&um, &[], &old, false).unwrap().residual;
        let fd: Vec<f64> = rp
            .iter()
            .zip(&rm)
            .map(|(a, b)| (a - b) / (2.0 * h))
            .collect();
        let mut kd = m.linear.apply(&m.problem, &d);
        // The stabilisation is in the tangent only.
        let shift =
            m.settings.stabilisation * m.problem.model.material.elastic.young * m.mean_radius;
        for (k, di) in kd.iter_mut().zip(&d) {
            *k -= shift * di;
        }
        let err = relative_gap(&kd, &fd);
        assert!(err < 1e-5, "coupled tangent vs finite differences: {err:e}");
        // Without the cross blocks the product misses the coupling.
        let cross = std::mem::take(&mut m.linear.cross);
        let kd_only = m.linear.apply(&m.problem, &d);
        m.linear.cross = cross;
        let miss = relative_gap(&kd_only, &fd);
        assert!(
            miss > 100.0 * err,
            "the cross blocks matter: {miss:e} vs {err:e}"
        );
        // The GMRES solve satisfies its operator.
        m.linear.force_scale = 0.0; // the tightest tolerance
        let mut x = e.residual.clone();
        m.solve(&mut solver, &mut x).unwrap();
        let kx = m.linear.apply(&m.problem, &x);
        let res = relative_gap(&kx, &e.residual);
        assert!(res < 1e-9, "GMRES residual {res:e}");
        // With the translation shift in the operator and the coarse space,
        // the preconditioned GMRES still solves its operator.
        let unshifted = m.linear.apply(&m.problem, &d);
        m.linear.pending_shift = 10.0 * m.problem.model.material.elastic.young * m.mean_radius;
        m.factorize(&mut solver, &u, &[], &e).unwrap();
        let shifted_kd = m.linear.apply(&m.problem, &d);
        let s_d = m.linear.shift_times(&d);
        let gap = shifted_kd
            .iter()
            .zip(&unshifted)
            .zip(&s_d)
            .map(|((a, b), s)| (a - b - s).abs())
            .fold(0.0, f64::max);
        assert!(gap < 1e-9 * crate::assembly::norm(&s_d), "K + S: {gap:e}");
        let mut x = e.residual.clone();
        m.solve(&mut solver, &mut x).unwrap();
        let kx = m.linear.apply(&m.problem, &x);
        let res = relative_gap(&kx, &e.residual);
        assert!(res < 1e-9, "GMRES residual with the shift {res:e}");
        // Out of iterations, the last iterate is taken exactly when its
        // residual is within the loosest forcing term.
        for cap in [1, 2, 4, 8] {
            m.linear.max_iterations = cap;
            m.linear.restart = cap;
            let mut x = e.residual.clone();
            let solved = m.solve(&mut solver, &mut x);
            let kx = m.linear.apply(&m.problem, &x);
            let res = relative_gap(&kx, &e.residual);
            assert_eq!(
                solved.is_ok(),
                res <= super::super::coupled::LOOSEST_FORCING,
                "{cap} iterations: residual {res:e}, {solved:?}"
            );
        }
    }
}
