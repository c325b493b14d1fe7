//! MDEM of sphere packings: N whole deformable spheres in frictionless
//! contact with each other and with rigid walls, compacted by the walls
//! (Harthong et al. 2009, §5, Fig. 12: the reference the DEM is checked
//! against). Conventions, measured verification and what does not work
//! yet: docs/design.md §10.
//!
//! # Model
//! Every sphere is a copy of one reference TET10 whole-sphere mesh, scaled
//! to its radius and placed at its centre; all spheres are one [`Problem`]
//! (one node array, one equation numbering) of the unit cells' finite-strain
//! J2 material ([`crate::return_map`]). The box's walls are the rigid planes
//! of [`crate::contact::plane`], at the box of the load `t`: the compressed
//! axes' edges are `L₀(1 − t)` about the box centre (hydrostatic: all three;
//! die: z, the others fixed), the DEM's strain-controlled motion
//! ([`densify_dem::LoadMode`]). The density is `ρ = Σ V_sphere,0 / V_box`
//! and the path stops at `t = 1 − (ρ₀/ρ_max)^{1/k}` (`k` compressed axes).
//!
//! # Start
//! A jammed DEM start has overlaps (up to 1.8e-3 R for the 15-sphere
//! packing), which the FE contact turns into forces far from balance: Newton
//! does not find that equilibrium. The model therefore starts from the
//! packing opened by its opening strain `e` ([`opening_strain`]: centres and
//! box scaled by `1 + e` about the box centre, every contact open), closes
//! the box hydrostatically back to the start's in the first
//! `t_c = e/(1 + e)` of the load, where the spheres are back at the start's
//! centres under the affine predictor, and then compacts by the mode. A
//! packing without overlaps (a touching lattice) has `e = 0`.
//!
//! # Sphere–sphere contact
//! Every pair of spheres whose surfaces' boxes come within twice the contact
//! margin is a contact pair of [`crate::contact::surface`]: both passes
//! (each surface slave once, `ε/2` each), the gap of each slave quadrature
//! point to the closest point of the other sphere's quadratic surface, its
//! consistent tangent. The penalty `ε = penalty · E / R̄` and the smoothing
//! `s₀ = smoothing · R̄` are those of the plane contact. By default each
//! slave point keeps its master face of the last converged state while it
//! projects within [`crate::contact::surface::STICK_VIOLATION`] of it
//! ([`PackingSettings::face_memory`]); with
//! [`PackingSettings::latest_face_memory`] (on by default) it keeps,
//! within an attempt, the face of the previous evaluation first, so that a
//! point that entered during the attempt does not switch faces either. Each
//! face carries the 7-point rule (`contact_subdivision = k` puts it on
//! `k × k` sub-triangles).
//!
//! The tangent couples the nodes of a contact element's two faces, which
//! belong to different spheres. Those couplings stay out of the problem's
//! pattern (which keeps one block per sphere): the linear solves are GMRES
//! on the whole tangent, preconditioned by a sparse factor of the tangent
//! with the couplings (or of the sphere blocks alone) and a coarse space of
//! the sphere translations ([`coupled`]).

//! # Rigid-body modes
//! * **Rotation.** Frictionless contact transmits no moment except through
//!   the offset of the pressure centres, so a sphere's rotation is held by a
//!   statically determinate tie per sphere: with `A` the node nearest its
//!   centre, `B` the farthest along +x and `C` the farthest along +y
//!   ([`crate::free_sphere::Pins`]), `u_B,y = u_A,y`, `u_B,z = u_A,z`,
//!   `u_C,z = u_A,z` (master–slave constraints, [`crate::assembly::Dofs::tied`]).
//!   These remove the three infinitesimal rotations and no translation or
//!   deformation; their reaction is the moment of the contact forces about
//!   the centre of mass, reported per state ([`PackingStep::moments`]).
//!   With [`PackingSettings::free_rotations`] there are no ties: the
//!   rotations are held by the contacts alone (in the tangent also by the
//!   stabilisation), a converged state's moments are those of an
//!   equilibrium, and each Newton step turns every sphere by the finite
//!   rotation of the rigid part of its correction ([`rotation`]), which a
//!   linear step would stretch by `|θ|²/2`. Measured
//!   (docs/notes/packing_solver.md): from a loaded tied state (lead seed 1
//!   at ρ 0.5) it converges with moments of a few 1e-6 of max F·R̄; from a
//!   jammed start, or released early (seed 7 at ρ 0.46), it does not.
//! * **Translation** is free: a sphere's translation is its nodes'
//!   common displacement, held only by its contacts. Where contacts do not
//!   hold it (a rattler, or a sphere touching along one line), the tangent
//!   is singular; a diagonal shift `stabilisation · E · R̄` is added to the
//!   tangent only. The residual is untouched, so a converged state is the
//!   unstabilised equilibrium; the shift only changes the corrections (a
//!   free translation with zero residual takes zero correction).
//! * **Translation shift** (`trust_length > 0`; on by default,
//!   [`PackingSettings::for_start`]). A correction may
//!   not translate a sphere by more than `ℓ = trust_length · R̄`: the
//!   tangent carries `μ = ‖R‖/ℓ` on each sphere's mean translation
//!   ([`coupled`], "Translation shift"), which vanishes with the residual,
//!   so converged states are those without it. It stops the corrections of
//!   a floppy packing from throwing spheres through their neighbours
//!   (docs/notes/packing_history.md).
//! * **Continuation** (`continuation > 0`, instead of the translation
//!   shift): the tangent carries `μ M`, `M` spreading `1/n` over each
//!   equation of a sphere's `n` nodes, `μ = ‖R‖/ℓ`, `ℓ = continuation ·
//!   R̄`: the pseudo-transient continuation of Kelley & Keyes (1998) with a
//!   lumped unit mass per sphere, whose pseudo-time step grows as the
//!   residual falls. A rigid translation meets `μ t`, so no correction
//!   translates a sphere by more than `ℓ`, as under the shift; but `M` is
//!   diagonal, so it goes into the preconditioner's factor and GMRES only
//!   has that factor's f32 rounding and its reuse left. Tangent only,
//!   vanishing with the residual: converged states are those without it
//!   (test `continuation_leaves_the_converged_states_unchanged`).
//! * **Drag** (`drag > 0`; on for a jammed start,
//!   [`PackingSettings::for_start`]). Until a random packing jams on its FE
//!   surfaces (whose faces lie up to 1e-4 R inside the sphere, so the DEM's
//!   jammed network is open by that much), the spheres are floppy: every
//!   contact that closes pushes free spheres apart, and the quasi-static
//!   path crawls (15 spheres, seed 7: Δρ ≈ 1e-4 per increment, contacts
//!   coming and going). A drag `k (u_A − a)` on each sphere's pin `A`, with
//!   the anchor `a` the last converged displacement moved with the box's
//!   affine motion (a viscous drag relative to the affine flow over the
//!   increment), is a real force in the residual and the tangent: the spheres
//!   follow the box until their contacts hold them. Its reaction is the net
//!   contact force on each sphere, reported as `max_net_force_ratio`.
//!   With `drag_relaxations = m > 0` the drag relaxes away as a
//!   proximal-point iteration: after a converged solve its anchors move to
//!   that state and the increment is solved again, at most `m` times, until
//!   the drag is below 1e-6 of the largest pair force.
//!
//! # Algorithm (one increment, on the shared [`crate::solve::path`] driver)
//! 1. Walls to the box of `t_{n+1}`; predictor: the first increment moves
//!    every sphere with the box's affine map, later ones extrapolate.
//! 2. Newton ([`crate::solve::newton`]): each evaluation assembles the
//!    elements and walls ([`Problem::evaluate`]), then every sphere pair's
//!    contact elements (pairs in parallel, scattered in pair order, so the
//!    sums are reproducible), then the stabilisation; each correction is a
//!    coupled solve ([`coupled`]).
//! 3. A converged state records the wall reactions, every pair and wall
//!    contact with its approach from the centres of mass
//!    ([`Sphere::centre_of_mass`]), the net force and moment on every
//!    sphere, the largest penetration and the volume change.
//!
//! An increment that does not converge can be traced evaluation by
//! evaluation ([`trace`]: residual, net forces, the contact's and the
//! plasticity's active sets, the size of the corrections).

pub mod coupled;
mod model;
pub mod rotation;
pub mod run;
pub mod trace;

pub use model::{opening_strain, PackingModel, PackingStep, PairContact, Sphere, WallContact};

#[allow(unused_imports)]
use crate::{assembly::Problem, solve::path::PathModel};
use serde::{Deserialize, Serialize};

/// Which surfaces of a sphere pair are slaves ([`crate::contact::surface`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Passes {
    /// Both, `ε/2` each: the symmetric formulation (the default).
    #[default]
    Both,
    /// Only the lower-numbered sphere's surface, with `ε`.
    LowerSlave,
    /// Only the higher-numbered sphere's surface, with `ε`.
    HigherSlave,
}

/// The packing model's own parameters (lengths relative to the mean radius
/// R̄).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PackingSettings {
    /// Contact penalty `ε = penalty · E / R̄`, N/mm³.
    pub penalty: f64,
    /// Quadratic onset of the penalty, `s₀ = smoothing · R̄`.
    pub smoothing: f64,
    /// A master face is a candidate of a slave point within
    /// `contact_margin · R̄`, which must exceed the largest penetration: a
    /// point further behind a face is not in contact with it
    /// ([`crate::contact::surface`], step 4), and a converged state whose
    /// sphere–sphere penetration exceeds half of it is refused
    /// ([`crate::solve::path::PathModel::admissible`]).
    pub contact_margin: f64,
    /// Diagonal shift of the tangent, `stabilisation · E · R̄`, N/mm.
    pub stabilisation: f64,
    /// Trust length of the sphere translations, `ℓ = trust_length · R̄`:
    /// the tangent carries the translation shift `μ = ‖R‖ / ℓ`
    /// ([`coupled`], "Translation shift"), which vanishes with the residual
    /// (0: none).
    pub trust_length: f64,
    /// Drag on each sphere (module docs, "Rigid-body modes"), `drag · E ·
    /// R̄`, N/mm; 0: none, every converged state an equilibrium of the
    /// contacts alone.
    pub drag: f64,
    /// Re-anchorings of the drag per increment at most: after a converged
    /// solve the anchors move to it and the increment is solved again while
    /// the drag exceeds 1e-6 of the largest pair force (0: never).
    pub drag_relaxations: usize,
    /// Keep each slave point's master face of the last converged state
    /// while its projection stays within
    /// [`crate::contact::surface::STICK_VIOLATION`] of it (the default:
    /// without it the SC 2 × 2 × 2 lattice stalls at ρ ≈ 0.653, slave
    /// points switching faces at TRI6 edges from one iteration to the next;
    /// docs/notes/packing_history.md).
    pub face_memory: bool,
    /// Within an attempt at an increment, also keep each slave point's
    /// master face of the previous evaluation while its projection stays
    /// within [`crate::contact::surface::STICK_VIOLATION`] of it (before the
    /// face of the last converged state): a point that entered the contact
    /// during the attempt, which the converged state does not remember,
    /// then does not switch faces from one iteration to the next either.
    /// On by default: without it a point that entered a contact during an
    /// attempt switched master faces at every other iteration, and the
    /// residual cycled, on the 15-sphere jammed start (5e-3 to 1.2e-2 N,
    /// seed 7, t = 0.004) and on the SC 2 × 2 × 2 lattice (2e-4 to 9e-3 N
    /// at ρ ≈ 0.5 with the coupled preconditioner; docs/notes/packing_history.md).
    pub latest_face_memory: bool,
    /// Slave quadrature on `k × k` sub-triangles of each face, `7 k²`
    /// points ([`crate::contact::surface::ContactSurface::subdivided`]; 1:
    /// the 7-point rule).
    pub contact_subdivision: usize,
    /// Sub-stepped plastic updates (0: none; [`crate::return_map`]).
    pub substep_strain: f64,
    /// The slave surfaces of each pair (a single pass swaps the roles for
    /// the check that the force does not depend on them).
    pub passes: Passes,
    /// Pseudo-transient continuation of the rigid-body modes (module docs,
    /// "Rigid-body modes"), `ℓ = continuation · R̄`: the tangent (only)
    /// carries `μ M` with `M` each sphere's nodes lumped to unit total and
    /// `μ = ‖R‖ / ℓ`, which vanishes with the residual; in the factor, unlike the translation
    /// shift, which GMRES carries. 0: off. Incompatible with
    /// a translation shift (`trust_length`). Left out of the serialised settings while 0, so
    /// that the inputs' hash of a run without it is the one it had before
    /// the field existed.
    #[serde(skip_serializing_if = "is_zero")]
    pub continuation: f64,
    /// No rotation ties (module docs, "Rigid-body modes"): each sphere's
    /// rotation is held by its contacts alone, a converged state is an
    /// equilibrium of free spheres, moments included, and each Newton
    /// correction turns every sphere by the finite rotation of its rigid
    /// part ([`PackingModel`]'s `advance`). Left out of the serialised
    /// settings while false, so that the inputs' hash of a run without it
    /// is the one it had before the field existed.
    #[serde(skip_serializing_if = "is_false")]
    pub free_rotations: bool,
}

/// Whether a flag is off (serde's `skip_serializing_if`).
fn is_false(v: &bool) -> bool {
    !*v
}

/// Whether a setting is 0 (serde's `skip_serializing_if`).
fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

impl Default for PackingSettings {
    fn default() -> Self {
        Self {
            penalty: 100.0,
            smoothing: 1e-4,
            contact_margin: 0.05,
            stabilisation: 1e-8,
            trust_length: 0.0,
            drag: 0.0,
            drag_relaxations: 0,
            face_memory: true,
            latest_face_memory: true,
            contact_subdivision: 1,
            substep_strain: 0.0,
            passes: Passes::Both,
            continuation: 0.0,
            free_rotations: false,
        }
    }
}

impl PackingSettings {
    /// The settings of an MDEM run by default from `packing` under `mode`:
    /// [`Default`] (the bare model, no regularisation, which the physics
    /// tests build on) with, for every start and mode,
    /// * `trust_length = 1e-2`: without it single corrections threw the
    ///   spheres of a jammed start by up to 2 R̄ and its third increment
    ///   failed; it is in the tangent only;
    /// * `smoothing = 1e-3`: with 1e-4 points entering a contact at the full
    ///   step made Newton cycle at ρ ≈ 0.466 (seed 7), and the SC 2 × 2 × 2
    ///   lattice took longer (die to ρ 0.9: 108 states in 698 s against
    ///   ρ 0.81 after 724 s with 1e-4, docs/notes/packing_solver.md,
    ///   2026-12-25);
    ///
    /// and the drag `drag = 1e-4`, except on a touching start under
    /// hydrostatic compaction, whose sphere centres follow the box's affine
    /// motion: there the drag only holds each sphere off the centred
    /// equilibrium at first contact (one sphere in a box met five walls at
    /// its first state with it, six without), and it stays 0. A jammed
    /// packing is floppy on the FE surfaces until the box has closed its
    /// network, and without the drag its spheres crawl (Δρ ≈ 1e-4 per
    /// increment); a touching lattice under die compaction has its lateral
    /// contacts at zero gap while the axial ones load, and without the drag
    /// crawled (21 increments to t = 0.0086; docs/notes/packing_history.md).
    pub fn for_start(packing: &densify_dem::Packing, mode: densify_dem::LoadMode) -> Self {
        let affine = opening_strain(packing) == 0.0 && mode == densify_dem::LoadMode::Hydrostatic;
        Self {
            drag: if affine { 0.0 } else { 1e-4 },
            trust_length: 1e-2,
            smoothing: 1e-3,
            ..Self::default()
        }
    }

    /// These settings with the continuation `ℓ` ([`Self::continuation`]),
    /// which takes the translation shift's place (`trust_length` 0 when
    /// `ℓ > 0`).
    pub fn continued(self, continuation: f64) -> Self {
        Self {
            continuation,
            trust_length: if continuation > 0.0 {
                0.0
            } else {
                self.trust_length
            },
            ..self
        }
    }

    /// Every field positive and finite (`drag` and `substep_strain` may be 0).
    pub fn check(&self) -> Result<(), PackingError> {
        let fields = [
            ("penalty", self.penalty),
            ("smoothing", self.smoothing),
            ("contact_margin", self.contact_margin),
            ("stabilisation", self.stabilisation),
        ];
        for (name, v) in fields {
            if !(v > 0.0 && v.is_finite()) {
                return Err(PackingError::Setting {
                    field: name,
                    value: v,
                });
            }
        }
        for (name, v) in [
            ("drag", self.drag),
            ("trust_length", self.trust_length),
            ("continuation", self.continuation),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(PackingError::Setting {
                    field: name,
                    value: v,
                });
            }
        }
        if self.continuation > 0.0 && self.trust_length > 0.0 {
            return Err(PackingError::Continuation {
                trust_length: self.trust_length,
            });
        }
        if !(1..=8).contains(&self.contact_subdivision) {
            return Err(PackingError::Setting {
                field: "contact_subdivision",
                value: self.contact_subdivision as f64,
            });
        }
        if !(self.substep_strain >= 0.0 && self.substep_strain.is_finite()) {
            return Err(PackingError::Setting {
                field: "substep_strain",
                value: self.substep_strain,
            });
        }
        Ok(())
    }
}

/// Errors building a packing model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PackingError {
    #[error("the packing has no sphere")]
    Empty,
    #[error("the packing is periodic; the MDEM packing model needs walls")]
    Periodic,
    #[error("packing setting `{field}` = {value}: must be positive and finite (contact_subdivision: an integer from 1 to 8)")]
    Setting { field: &'static str, value: f64 },
    #[error("packing settings: continuation > 0 replaces the translation shift, so trust_length (= {trust_length}) must be 0")]
    Continuation { trust_length: f64 },
    #[error("held translation of sphere {sphere} along axis {axis}: no such sphere or axis")]
    Held { sphere: usize, axis: usize },
    #[error("sphere mesh: {0}")]
    Mesh(String),
    #[error("rho_max = {rho_max}: must lie in (rho at the start = {rho0:.6}, 1)")]
    RhoMax { rho_max: f64, rho0: f64 },
}

#[cfg(test)]
mod tests {
    use super::*;
    use densify_dem::{Domain, Packing, Vec3};

    /// Every start gets the shift and the smoothing, and the drag unless it
    /// is a touching lattice under hydrostatic compaction; all pass the
    /// check.
    #[test]
    fn every_start_gets_shift_and_smoothing_and_the_drag_unless_affine() {
        let jammed = Packing {
            positions: vec![Vec3([0.0, 0.0, 0.0]), Vec3([1.999, 0.0, 0.0])],
            radii: vec![1.0, 1.0],
            domain: Domain::walls(Vec3([-1.0, -1.0, -1.0]), Vec3([3.0, 1.0, 1.0])),
        };
        let s = PackingSettings::for_start(&jammed, densify_dem::LoadMode::Hydrostatic);
        assert_eq!(
            PackingSettings::for_start(&jammed, densify_dem::LoadMode::Die),
            s
        );
        assert_eq!((s.drag, s.trust_length, s.smoothing), (1e-4, 1e-2, 1e-3));
        assert_eq!(
            PackingSettings {
                drag: 0.0,
                trust_length: 0.0,
                smoothing: PackingSettings::default().smoothing,
                ..s
            },
            PackingSettings::default()
        );
        s.check().unwrap();
        let sc = densify_dem::lattice(
            densify_dem::Lattice::Sc,
            1.0,
            [2, 2, 2],
            densify_dem::BoundaryKind::Walls,
        )
        .unwrap();
        let hydro = PackingSettings::for_start(&sc, densify_dem::LoadMode::Hydrostatic);
        assert_eq!(hydro, PackingSettings { drag: 0.0, ..s });
        assert_eq!(
            PackingSettings::for_start(&sc, densify_dem::LoadMode::Die),
            s
        );
        hydro.check().unwrap();
    }

    /// The continuation takes the translation shift's place, and the check
    /// refuses both at once, naming the shift.
    #[test]
    fn the_continuation_replaces_the_translation_shift() {
        let shifted = PackingSettings {
            trust_length: 1e-2,
            ..PackingSettings::default()
        };
        let c = shifted.continued(1e-2);
        assert_eq!((c.continuation, c.trust_length), (1e-2, 0.0));
        c.check().unwrap();
        assert_eq!(shifted.continued(0.0), shifted);
        let both = PackingSettings {
            continuation: 1e-2,
            ..shifted
        };
        let e = both.check().unwrap_err().to_string();
        assert!(e.contains("trust_length (= 0.01)"), "{e}");
    }
}
