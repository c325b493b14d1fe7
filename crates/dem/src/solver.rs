//! Quasi-static strain-controlled compaction, and the generation of a jammed
//! random start.
//!
//! # A load step
//! 1. **Increment.** Choose the strain increment Δε (below), scale the
//!    compressed axes of the domain by `1 − Δε` and map the sphere centres by
//!    the same affine map (the predictor).
//! 2. **Relax.** Repeat until the unbalanced-force ratio falls below the
//!    tolerance (default 1e-3) or the iteration budget is spent:
//!    - (a) refresh the Verlet candidate list if the spheres or the box moved by
//!      more than half the skin since it was built (cell list, O(N));
//!    - (b) for the Harthong law, compute the radical cells and ρ_i of every
//!      sphere, and the pair densities ρ_ij (Eq. 5, or the pair-volume or
//!      neighbourhood rule of `densify_law::form`; the neighbourhood of a
//!      sphere is the spheres it overlaps in the current positions);
//!    - (c) update every contact (Eqs. 6–7 or a total law), in parallel into an
//!      index-ordered vector, then sum the forces on the spheres and walls
//!      serially, so the result does not depend on the number of threads;
//!    - (d) the unbalanced-force ratio is the mean norm of the net sphere forces
//!      over the mean contact force (YADE's definition);
//!    - (e) move the spheres by one explicit step with Cundall's non-viscous
//!      damping, `a = (F − α sgn(v) |F|)/m` per component (α = 0.7).
//! 3. **Record** the state only if it converged; otherwise count a failure
//!    and go on; after `max_failures` consecutive failures the run stops at
//!    the furthest quasi-static state.
//!
//! # Time step and mass scaling
//! Only relaxed states are recorded, so the masses are numerical: each sphere
//! gets, at every iteration, the mass `m_i = Σ_c k_c` (the sum of the tangent
//! stiffnesses of its contacts, wall contacts counting `2 dF/dh` by the mirror
//! convention) and the time step is 1. This is the time step of the stiffest
//! contact of each sphere (ω_i Δt ≤ √2 < 2 by Gershgorin, so central
//! differences are stable however S grows as ρ → 1), i.e. per-sphere mass
//! scaling. Spheres without contacts are held still. With the incremental
//! Harthong law the relaxation path enters the history, as in any explicit
//! DEM; the lattice tests, where symmetry removes relaxation, are exact.
//!
//! # Incremental cell update (option, default off)
//! With `cell_update_tolerance = τ > 0`, step 2b recomputes only the stale
//! cells: every cell is recomputed when the domain changed (each load
//! increment) and otherwise the cells of the spheres that moved more than
//! `τ r_min` since their last snapshot, and of the spheres whose cells those
//! spheres cut; a moved sphere's snapshot is then reset. Every kept cell was
//! therefore computed with its own and its cutting neighbours' positions
//! within `2 τ r_min` of the current ones (a sphere that starts to cut a kept
//! cell by moving less than that is the one approximation). Measured with
//! τ = 1e-3: max |Δρ_i| = 6.9e-4 over the 15-sphere compaction to ρ = 0.95
//! (3.0× fewer cells) and 1.7e-4 after 200 relaxation steps of a dense
//! 864-sphere packing (4.6× fewer cells); lattices relax without motion, so
//! their curves are unchanged. Off by default since it is not exact and the
//! relaxation path (hence h_max of a random packing) depends on it.
//!
//! # Adaptive increments
//! Δε is the smallest of: the nominal step; `c_ρ max(1 − ρ_max, 0.02)/(k ρ_max)`
//! with ρ_max the larger of the packing density and (for a law that reads
//! densities) the largest cell density, k the number of compressed axes and
//! c_ρ = 0.05 (`density_step`), so that no density moves by more than 5 % of
//! its distance to 1 (S2 ∝ 1/(1 − ρ)), the floor 0.02 keeping the step
//! finite once a cell passes 0.98; and the step that lands exactly on the
//! target density.

use crate::cell_list::{CellList, Shift};
use crate::contact::{Contact, ContactLaw, Moment, Partner, Update};
use crate::voronoi::{default_range, Spheres, Tessellation, VoronoiError};
use crate::{Domain, LoadMode, Packing, PackingError, Vec3};
use rayon::prelude::*;
use std::collections::HashMap;

/// How a contact's density ρ_ij is formed from the spheres' cells: part of
/// the law's form (`densify_law::form`).
pub use densify_law::PairDensity;

/// Solver parameters (defaults in [`SolverOptions::default`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverOptions {
    /// Unbalanced-force ratio below which a state is quasi-static.
    pub tolerance: f64,
    /// Relaxation iterations allowed per load step.
    pub max_iterations: usize,
    /// Nominal strain increment.
    pub strain_step: f64,
    /// c_ρ of the adaptive increment.
    pub density_step: f64,
    /// Cundall damping coefficient α.
    pub damping: f64,
    /// Verlet skin, as a fraction of the smallest radius.
    pub skin: f64,
    pub pair_density: PairDensity,
    /// Consecutive unconverged load steps before the run stops.
    pub max_failures: usize,
    /// Incremental cell update (module docs): recompute only the radical
    /// cells of spheres that, or whose cutting neighbours, moved more than
    /// this fraction of the smallest radius since their last recomputation;
    /// 0 recomputes every cell at every evaluation (exact, the default).
    pub cell_update_tolerance: f64,
}

impl Default for SolverOptions {
    fn default() -> Self {
        SolverOptions {
            tolerance: 1e-3,
            max_iterations: 20_000,
            strain_step: 1e-3,
            density_step: 0.05,
            damping: 0.7,
            skin: 0.2,
            pair_density: PairDensity::Mean,
            max_failures: 10,
            cell_update_tolerance: 0.0,
        }
    }
}

/// Errors of a DEM run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DemError {
    #[error(transparent)]
    Voronoi(#[from] VoronoiError),
    #[error(transparent)]
    Packing(#[from] PackingError),
    #[error("{name} = {value}: {why}")]
    BadOption {
        name: &'static str,
        value: f64,
        why: &'static str,
    },
    #[error("the relaxation diverged at load step {step} (non-finite force)")]
    Diverged { step: usize },
    #[error("no jammed state within {steps} compression steps (density {rho:.4})")]
    NotJammed { steps: usize, rho: f64 },
}

/// A quasi-static state, as written to `curve.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    pub step: usize,
    /// Packing density Σ V_sphere / V_box.
    pub rho: f64,
    /// Mean compressive force on the compressed walls (N); in a periodic cell
    /// the mean normal stress on the compressed faces times their area.
    pub wall_force: f64,
    /// The same per axis.
    pub axis_force: Vec3,
    /// Largest and mean approach of the closed contacts over the mean radius,
    /// wall contacts counted by the mirror convention (h = 2δ).
    pub h_max: f64,
    pub h_av: f64,
    /// The same over sphere–sphere contacts only.
    pub h_max_pair: f64,
    pub h_av_pair: f64,
    /// Closed contacts (h > 0).
    pub contacts: usize,
    pub unbalanced: f64,
    pub iterations: usize,
    /// Capped S2 evaluations during this load step.
    pub capped: usize,
    /// Largest relative difference of the reactions of opposite walls.
    pub wall_balance: f64,
    /// |Σ forces on spheres + Σ reactions on walls| / Σ |contact forces|.
    pub newton: f64,
}

/// A contact that closed between two recorded states.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Appearance {
    pub step: usize,
    pub rho: f64,
    pub i: usize,
    pub partner: Partner,
}

/// Why a compaction ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Stop {
    /// The target density was reached.
    Reached,
    /// `max_failures` consecutive load steps did not relax; the last recorded
    /// state is the furthest quasi-static one.
    NotQuasiStatic { rho: f64 },
}

/// A strain-controlled compaction to a target density.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Compaction {
    pub mode: LoadMode,
    pub rho_max: f64,
}

/// The outcome of one relaxation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Relaxation {
    pub converged: bool,
    pub iterations: usize,
    pub unbalanced: f64,
}

/// Sums of one force evaluation (the stiffness sums stay in the buffers).
struct Evaluation {
    unbalanced: f64,
}

/// Per-evaluation buffers, reused so that a relaxation step does not allocate.
#[derive(Debug, Clone, Default)]
struct Buffers {
    /// Approach, unit normal and branch length of each contact.
    geometry: Vec<(f64, Vec3, f64)>,
    /// ρ̄_i of each sphere ([`PairDensity::Neighbourhood`]).
    neighbourhood: Vec<f64>,
    rhos: Vec<f64>,
    /// Update, unit normal and branch length (0 for walls) of each contact.
    results: Vec<(Update, Vec3, f64)>,
    stiffness: Vec<f64>,
}

/// A DEM system: packing, law, contacts with history, and derived fields.
pub struct Simulation {
    pub packing: Packing,
    pub law: ContactLaw,
    pub options: SolverOptions,
    pub contacts: Vec<Contact>,
    /// ρ_i of each sphere (updated every evaluation for the Harthong law, at
    /// every record otherwise).
    pub densities: Vec<f64>,
    pub cell_volumes: Vec<f64>,
    pub net_forces: Vec<Vec3>,
    /// Reaction of each wall along its outward normal (N).
    pub wall_reactions: [f64; 6],
    /// Compressive force per axis (periodic: from the virial).
    pub axis_force: Vec3,
    pub step: usize,
    pub appearances: Vec<Appearance>,
    velocities: Vec<Vec3>,
    voronoi_range: f64,
    verlet: (Vec<Vec3>, Vec3, f64),
    capped: usize,
    newton: f64,
    last_record_step: Option<usize>,
    cells: CellCache,
    buffers: Buffers,
}

/// State of the incremental cell update: the domain and the positions the
/// cells were last synchronised with, and each cell's cutting neighbours.
#[derive(Debug, Clone, Default)]
struct CellCache {
    domain: Option<Domain>,
    snapshot: Vec<Vec3>,
    cutters: Vec<Vec<u32>>,
    /// Cells computed since the simulation was created.
    computed: usize,
}

impl Simulation {
    /// Set up `packing` under `law`: candidates, densities, and every
    /// initially closed contact preloaded ([`Contact::preload`]).
    pub fn new(
        packing: Packing,
        law: ContactLaw,
        options: SolverOptions,
    ) -> Result<Self, DemError> {
        validate(&options)?;
        let n = packing.len();
        let voronoi_range = default_range(spheres(&packing));
        let mut sim = Simulation {
            law,
            options,
            contacts: Vec::new(),
            densities: vec![0.0; n],
            cell_volumes: vec![0.0; n],
            net_forces: vec![Vec3::ZERO; n],
            wall_reactions: [0.0; 6],
            axis_force: Vec3::ZERO,
            step: 0,
            appearances: Vec::new(),
            velocities: vec![Vec3::ZERO; n],
            voronoi_range,
            verlet: (Vec::new(), Vec3::ZERO, 0.0),
            capped: 0,
            newton: 0.0,
            last_record_step: None,
            cells: CellCache::default(),
            buffers: Buffers::default(),
            packing,
        };
        sim.rebuild_candidates();
        sim.update_densities()?;
        let at = sim.moment();
        let start: Vec<_> = sim
            .contacts
            .iter()
            .map(|c| geometry(&sim.packing, c))
            .collect();
        let mut neighbourhood = Vec::new();
        if sim.options.pair_density == PairDensity::Neighbourhood {
            sim.neighbourhood_densities(&start, &mut neighbourhood);
        }
        for (k, &(h, _, _)) in start.iter().enumerate() {
            if h >= 0.0 {
                let rho = sim.pair_rho(&sim.contacts[k], &neighbourhood);
                sim.contacts[k].preload(&law, h, rho, at);
            }
        }
        Ok(sim)
    }

    fn moment(&self) -> Moment {
        Moment {
            step: self.step,
            packing_rho: self.packing.density(),
        }
    }

    /// Step 1: one affine load increment.
    pub fn apply_strain(&mut self, mode: LoadMode, d_eps: f64) {
        let old = self.packing.domain;
        let new = old.scaled(mode.factors(d_eps));
        for p in &mut self.packing.positions {
            *p = old.map_point(&new, *p);
        }
        self.packing.domain = new;
        self.step += 1;
        self.capped = 0;
    }

    /// Step 2: relax to the tolerance or the iteration budget.
    pub fn relax(&mut self) -> Result<Relaxation, DemError> {
        let mut unbalanced = f64::INFINITY;
        for it in 0..self.options.max_iterations.max(1) {
            let ev = self.evaluate()?;
            unbalanced = ev.unbalanced;
            if !unbalanced.is_finite() {
                return Err(DemError::Diverged { step: self.step });
            }
            if unbalanced <= self.options.tolerance {
                return Ok(Relaxation {
                    converged: true,
                    iterations: it + 1,
                    unbalanced,
                });
            }
            self.integrate();
        }
        Ok(Relaxation {
            converged: false,
            iterations: self.options.max_iterations,
            unbalanced,
        })
    }

    /// One force evaluation at the current positions (steps 2a–2d, without
    /// a relaxation step): contacts advanced, densities, net forces and wall
    /// reactions updated. What another engine must reproduce from the same
    /// state (the LAMMPS plugin's equality test).
    pub fn evaluate_forces(&mut self) -> Result<(), DemError> {
        self.evaluate().map(|_| ())
    }

    /// Steps 2a–2d: one force evaluation.
    fn evaluate(&mut self) -> Result<Evaluation, DemError> {
        if self.verlet_stale() {
            self.rebuild_candidates();
        }
        if self.law.needs_density() {
            self.update_densities()?;
        }
        let at = self.moment();
        let mut buf = std::mem::take(&mut self.buffers);
        let packing = &self.packing;
        self.contacts
            .par_iter()
            .with_min_len(1024)
            .map(|c| geometry(packing, c))
            .collect_into_vec(&mut buf.geometry);
        buf.rhos.clear();
        if self.law.needs_density() {
            if self.options.pair_density == PairDensity::Neighbourhood {
                self.neighbourhood_densities(&buf.geometry, &mut buf.neighbourhood);
            }
            let nbr = &buf.neighbourhood;
            buf.rhos
                .extend(self.contacts.iter().map(|c| self.pair_rho(c, nbr)));
        } else {
            buf.rhos.resize(self.contacts.len(), 0.0);
        }
        let law = &self.law;
        self.contacts
            .par_iter_mut()
            .with_min_len(1024)
            .zip(buf.rhos.par_iter().zip(buf.geometry.par_iter()))
            .map(|(c, (&rho, &(h, n, dist)))| (c.update(law, h, rho, at), n, dist))
            .collect_into_vec(&mut buf.results);
        let ev = self.accumulate(&mut buf);
        self.buffers = buf;
        Ok(ev)
    }

    /// Serial sums of step 2c and the ratio of step 2d.
    fn accumulate(&mut self, buf: &mut Buffers) -> Evaluation {
        let n = self.packing.len();
        let lengths = self.packing.domain.lengths();
        let net = &mut self.net_forces;
        net.clear();
        net.resize(n, Vec3::ZERO);
        let stiffness = &mut buf.stiffness;
        stiffness.clear();
        stiffness.resize(n, 0.0);
        let mut walls = [0.0; 6];
        let mut virial = Vec3::ZERO;
        let (mut sum_f, mut active) = (0.0, 0usize);
        for (c, (u, normal, dist)) in self.contacts.iter().zip(&buf.results) {
            self.capped += usize::from(u.capped);
            if !c.active {
                continue;
            }
            let f = *normal * c.force;
            sum_f += c.force;
            active += 1;
            net[c.i] -= f;
            match c.partner {
                Partner::Sphere { j, .. } => {
                    net[j] += f;
                    stiffness[c.i] += u.stiffness;
                    stiffness[j] += u.stiffness;
                    // The branch vector is dist · normal.
                    for a in 0..3 {
                        virial[a] += c.force * dist * normal[a] * normal[a] / lengths[a];
                    }
                }
                Partner::Wall(w) => {
                    walls[w] += c.force;
                    stiffness[c.i] += 2.0 * u.stiffness;
                }
            }
        }
        let residual = net.iter().fold(Vec3::ZERO, |s, &f| s + f)
            + (0..6).fold(Vec3::ZERO, |s, w| s + Domain::wall_normal(w) * walls[w]);
        self.newton = if sum_f > 0.0 {
            residual.norm() / sum_f
        } else {
            0.0
        };
        self.axis_force = if self.packing.domain.is_periodic() {
            virial
        } else {
            Vec3([0, 1, 2].map(|a| 0.5 * (walls[2 * a] + walls[2 * a + 1])))
        };
        self.wall_reactions = walls;
        let mean_net = net.iter().map(|f| f.norm()).sum::<f64>() / n.max(1) as f64;
        let unbalanced = if active == 0 {
            0.0
        } else {
            mean_net / (sum_f / active as f64)
        };
        Evaluation {
            unbalanced: if mean_net == 0.0 { 0.0 } else { unbalanced },
        }
    }

    /// Step 2e: one damped explicit step with per-sphere mass scaling.
    fn integrate(&mut self) {
        let alpha = self.options.damping;
        let moving = self
            .buffers
            .stiffness
            .iter()
            .zip(&self.net_forces)
            .zip(self.velocities.iter_mut())
            .zip(self.packing.positions.iter_mut());
        for (((&m, f), v), x) in moving {
            if m <= 0.0 {
                *v = Vec3::ZERO;
                continue;
            }
            for a in 0..3 {
                let damped = f[a] - alpha * v[a].signum() * f[a].abs();
                v[a] += damped / m;
            }
            *x += *v;
        }
    }

    /// Step 2b, with the range doubled (at most three times) when a cell is
    /// not closed, and an error if it still is not. With a positive
    /// `cell_update_tolerance` only the stale cells are recomputed.
    fn update_densities(&mut self) -> Result<(), DemError> {
        let tol = self.options.cell_update_tolerance;
        let n = self.packing.len();
        let incremental = tol > 0.0
            && self.cells.domain == Some(self.packing.domain)
            && self.cells.cutters.len() == n;
        let which: Vec<usize> = if incremental {
            let threshold = tol * self.r_min();
            let moved: Vec<bool> = self
                .packing
                .positions
                .iter()
                .zip(&self.cells.snapshot)
                .map(|(p, q)| (*p - *q).norm() > threshold)
                .collect();
            let stale: Vec<usize> = (0..n)
                .filter(|&k| moved[k] || self.cells.cutters[k].iter().any(|&j| moved[j as usize]))
                .collect();
            for (k, m) in moved.iter().enumerate() {
                if *m {
                    self.cells.snapshot[k] = self.packing.positions[k];
                }
            }
            stale
        } else {
            (0..n).collect()
        };
        if which.is_empty() {
            return Ok(());
        }
        let mut tries = 0;
        let results: Vec<(f64, Vec<u32>)> = loop {
            let t = Tessellation::new(spheres(&self.packing), self.voronoi_range);
            let r = if tol > 0.0 {
                t.cells_with_cutters(&which)
            } else {
                t.volumes()
                    .map(|v| v.into_iter().map(|v| (v, Vec::new())).collect())
            };
            match r {
                Ok(v) => break v,
                Err(e) if tries >= 3 => return Err(e.into()),
                Err(_) => {
                    tries += 1;
                    self.voronoi_range *= 2.0;
                }
            }
        };
        self.cells.computed += which.len();
        if tol > 0.0 {
            if !incremental {
                self.cells.snapshot = self.packing.positions.clone();
                self.cells.cutters = vec![Vec::new(); n];
                self.cells.domain = Some(self.packing.domain);
            }
            for (&k, (_, cut)) in which.iter().zip(&results) {
                self.cells.cutters[k].clone_from(cut);
            }
        }
        for (&i, (v, _)) in which.iter().zip(&results) {
            self.densities[i] =
                4.0 / 3.0 * std::f64::consts::PI * self.packing.radii[i].powi(3) / v;
            self.cell_volumes[i] = *v;
        }
        Ok(())
    }

    /// Radical cells computed so far (all cells of every evaluation unless
    /// the incremental update is on).
    pub fn cells_computed(&self) -> usize {
        self.cells.computed
    }

    /// The exact densities ρ_i of the current positions (all cells
    /// recomputed, the incremental state untouched), for error checks.
    pub fn exact_densities(&self) -> Result<Vec<f64>, DemError> {
        let v = Tessellation::new(spheres(&self.packing), self.voronoi_range).volumes()?;
        Ok(v.iter()
            .zip(&self.packing.radii)
            .map(|(v, r)| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3) / v)
            .collect())
    }

    /// `ρ̄_i = (V_i + Σ_k V_k)/(V_ci + Σ_k V_ck)` over the spheres `k` that
    /// overlap sphere `i` by `geometry` (a sphere's overlap with its own
    /// periodic image aside), summed in contact order.
    fn neighbourhood_densities(&self, geometry: &[(f64, Vec3, f64)], out: &mut Vec<f64>) {
        let solid = |r: f64| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        let radii = &self.packing.radii;
        let mut solids: Vec<f64> = radii.iter().map(|&r| solid(r)).collect();
        let mut cells = self.cell_volumes.clone();
        for (c, &(h, _, _)) in self.contacts.iter().zip(geometry) {
            if let Partner::Sphere { j, .. } = c.partner {
                if h > 0.0 && j != c.i {
                    solids[c.i] += solid(radii[j]);
                    cells[c.i] += self.cell_volumes[j];
                    solids[j] += solid(radii[c.i]);
                    cells[j] += self.cell_volumes[c.i];
                }
            }
        }
        out.clear();
        out.extend(solids.iter().zip(&cells).map(|(s, v)| s / v));
    }

    /// ρ_ij of a contact (`densify_law::form`; ρ_i, or ρ̄_i from
    /// `neighbourhood`, for a wall).
    fn pair_rho(&self, c: &Contact, neighbourhood: &[f64]) -> f64 {
        let (rho, v, vc) = (&self.densities, &self.packing.radii, &self.cell_volumes);
        let rule = self.options.pair_density;
        match c.partner {
            Partner::Wall(_) if rule == PairDensity::Neighbourhood => neighbourhood[c.i],
            Partner::Wall(_) => rho[c.i],
            Partner::Sphere { j, .. } => match rule {
                PairDensity::Mean => 0.5 * (rho[c.i] + rho[j]),
                PairDensity::Neighbourhood => 0.5 * (neighbourhood[c.i] + neighbourhood[j]),
                PairDensity::PairVolume => {
                    let vol = |k: usize| v[k].powi(3);
                    let solid = 4.0 / 3.0 * std::f64::consts::PI * (vol(c.i) + vol(j));
                    solid / (vc[c.i] + vc[j])
                }
            },
        }
    }

    /// Step 2a: whether relative motion since the last build may exceed the skin.
    fn verlet_stale(&self) -> bool {
        let (ref_pos, ref_len, s_max) = &self.verlet;
        let moved = self
            .packing
            .positions
            .iter()
            .zip(ref_pos)
            .fold(0.0f64, |m, (p, q)| m.max((*p - *q).norm2()))
            .sqrt();
        let box_moved = (self.packing.domain.lengths() - *ref_len).max_abs() * s_max;
        2.0 * moved + box_moved > self.skin()
    }

    fn skin(&self) -> f64 {
        self.options.skin * self.r_min()
    }

    fn r_min(&self) -> f64 {
        self.packing
            .radii
            .iter()
            .fold(f64::INFINITY, |m, &r| m.min(r))
    }

    /// Rebuild the candidate list, carrying the history of surviving pairs.
    fn rebuild_candidates(&mut self) {
        let p = &self.packing;
        let skin = self.skin();
        let r_max = p.radii.iter().fold(0.0f64, |m, &r| m.max(r));
        let list = CellList::new(&p.positions, &p.domain, 2.0 * r_max + skin);
        let mut old: HashMap<(usize, Partner), Contact> = self
            .contacts
            .drain(..)
            .map(|c| ((c.i, c.partner), c))
            .collect();
        let mut contacts = Vec::with_capacity(old.len() + p.len());
        for i in 0..p.len() {
            let (x, r) = (p.positions[i], p.radii[i]);
            let mut mine: Vec<(Partner, f64)> = Vec::new();
            list.for_each_within(&p.positions, x, r + r_max + skin, |j, d, shift| {
                let ahead = j > i || (j == i && shift > [0, 0, 0]);
                if ahead && d.norm() < r + p.radii[j] + skin {
                    let radius = 2.0 * r * p.radii[j] / (r + p.radii[j]);
                    mine.push((Partner::Sphere { j, shift }, radius));
                }
            });
            if !p.domain.is_periodic() {
                for w in 0..6 {
                    if p.domain.wall_gap(w, x) < r + skin {
                        mine.push((Partner::Wall(w), r));
                    }
                }
            }
            mine.sort_by_key(|m| m.0);
            for (partner, radius) in mine {
                let c = old
                    .remove(&(i, partner))
                    .unwrap_or_else(|| Contact::new(i, partner, radius));
                contacts.push(c);
            }
        }
        self.contacts = contacts;
        let lengths = p.domain.lengths();
        let l_min = lengths.0.iter().fold(f64::INFINITY, |m, &l| m.min(l));
        let s_max = if p.domain.is_periodic() {
            ((2.0 * r_max + skin) / l_min).ceil()
        } else {
            1.0
        };
        self.verlet = (p.positions.clone(), lengths, s_max);
    }

    /// The adaptive increment (module docs).
    fn increment(&self, spec: &Compaction) -> f64 {
        let k = spec.mode.axes().len() as f64;
        let rho = self.packing.density();
        let to_target = 1.0 - (rho / spec.rho_max).powf(1.0 / k);
        let rho_loc = if self.law.needs_density() {
            self.densities.iter().fold(rho, |m, &r| m.max(r))
        } else {
            rho
        };
        let by_density = self.options.density_step * (1.0 - rho_loc).max(0.02) / (k * rho_loc);
        self.options.strain_step.min(by_density).min(to_target)
    }

    /// Steps 1–3 repeated up to `spec.rho_max`; `on_record` sees every
    /// quasi-static state (the start included).
    pub fn compact<E: From<DemError>>(
        &mut self,
        spec: &Compaction,
        mut on_record: impl FnMut(&Simulation, &Record) -> Result<(), E>,
    ) -> Result<Stop, E> {
        if !(spec.rho_max > 0.0 && spec.rho_max < 1.0) {
            return Err(DemError::BadOption {
                name: "rho_max",
                value: spec.rho_max,
                why: "must lie in (0, 1)",
            }
            .into());
        }
        let start = self.relax()?;
        if start.converged {
            let rec = self.record(start, spec.mode)?;
            on_record(self, &rec)?;
        }
        let mut failures = 0;
        while self.packing.density() < spec.rho_max * (1.0 - 1e-12) {
            let d_eps = self.increment(spec);
            self.apply_strain(spec.mode, d_eps);
            let relax = self.relax()?;
            if relax.converged {
                failures = 0;
                let rec = self.record(relax, spec.mode)?;
                on_record(self, &rec)?;
            } else {
                failures += 1;
                if failures >= self.options.max_failures {
                    return Ok(Stop::NotQuasiStatic {
                        rho: self.packing.density(),
                    });
                }
            }
        }
        Ok(Stop::Reached)
    }

    /// Step 3: the record of the current (relaxed) state, the wall force
    /// averaged over the axes `mode` compresses.
    pub fn record(&mut self, relax: Relaxation, mode: LoadMode) -> Result<Record, DemError> {
        if !self.law.needs_density() {
            self.update_densities()?;
        }
        let since = self.last_record_step;
        for c in &self.contacts {
            if c.active && since.is_none_or(|s| c.created_step > s) {
                self.appearances.push(Appearance {
                    step: c.created_step,
                    rho: c.created_rho,
                    i: c.i,
                    partner: c.partner,
                });
            }
        }
        self.last_record_step = Some(self.step);
        let r_mean = self.packing.mean_radius();
        let closed = || self.contacts.iter().filter(|c| c.active && c.h > 0.0);
        let pairs = || closed().filter(|c| matches!(c.partner, Partner::Sphere { .. }));
        let (h_max, h_av) = max_mean(closed().map(|c| c.h / r_mean));
        let (h_max_pair, h_av_pair) = max_mean(pairs().map(|c| c.h / r_mean));
        let axes = mode.axes();
        let wall_force = axes.iter().map(|&a| self.axis_force[a]).sum::<f64>() / axes.len() as f64;
        Ok(Record {
            step: self.step,
            rho: self.packing.density(),
            wall_force,
            axis_force: self.axis_force,
            h_max,
            h_av,
            h_max_pair,
            h_av_pair,
            contacts: closed().count(),
            unbalanced: relax.unbalanced,
            iterations: relax.iterations,
            capped: self.capped,
            wall_balance: self.wall_balance(),
            newton: self.newton,
        })
    }

    /// Largest relative difference between opposite wall reactions.
    fn wall_balance(&self) -> f64 {
        if self.packing.domain.is_periodic() {
            return 0.0;
        }
        (0..3)
            .map(|a| {
                let (lo, hi) = (self.wall_reactions[2 * a], self.wall_reactions[2 * a + 1]);
                if lo + hi > 0.0 {
                    (lo - hi).abs() / (0.5 * (lo + hi))
                } else {
                    0.0
                }
            })
            .fold(0.0, f64::max)
    }
}

fn max_mean(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut max, mut sum, mut n) = (0.0f64, 0.0, 0usize);
    for v in values {
        max = max.max(v);
        sum += v;
        n += 1;
    }
    (max, if n > 0 { sum / n as f64 } else { 0.0 })
}

fn spheres(p: &Packing) -> Spheres<'_> {
    Spheres {
        positions: &p.positions,
        radii: &p.radii,
        domain: &p.domain,
    }
}

/// Branch vector from sphere i to the image `shift` of sphere j.
fn branch(p: &Packing, i: usize, j: usize, shift: Shift) -> Vec3 {
    let l = p.domain.lengths();
    p.positions[j] + Vec3([0, 1, 2].map(|a| shift[a] as f64 * l[a])) - p.positions[i]
}

/// Approach h, unit normal from sphere i towards its partner, and the
/// branch length (0 for a wall).
fn geometry(p: &Packing, c: &Contact) -> (f64, Vec3, f64) {
    match c.partner {
        Partner::Sphere { j, shift } => {
            let d = branch(p, c.i, j, shift);
            let dist = d.norm();
            (p.radii[c.i] + p.radii[j] - dist, d * (1.0 / dist), dist)
        }
        Partner::Wall(w) => {
            let gap = p.domain.wall_gap(w, p.positions[c.i]);
            (2.0 * (p.radii[c.i] - gap), Domain::wall_normal(w), 0.0)
        }
    }
}

fn validate(o: &SolverOptions) -> Result<(), DemError> {
    let bad = |name, value, why| Err(DemError::BadOption { name, value, why });
    if !(o.tolerance > 0.0 && o.tolerance < 1.0) {
        return bad("tolerance", o.tolerance, "must lie in (0, 1)");
    }
    if !(o.strain_step > 0.0 && o.strain_step < 0.1) {
        return bad("strain step", o.strain_step, "must lie in (0, 0.1)");
    }
    if !(o.damping >= 0.0 && o.damping < 1.0) {
        return bad("damping", o.damping, "must lie in [0, 1)");
    }
    if !(o.skin > 0.0 && o.skin <= 1.0) {
        return bad("skin", o.skin, "must lie in (0, 1]");
    }
    if !(o.cell_update_tolerance >= 0.0 && o.cell_update_tolerance <= 0.1) {
        return bad(
            "cell update tolerance",
            o.cell_update_tolerance,
            "must lie in [0, 0.1] (a fraction of the smallest radius)",
        );
    }
    Ok(())
}

/// Parameters of the jammed-start generation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JamOptions {
    /// Target mean wall force over `k R` (linear springs of stiffness k):
    /// the mean wall overlap of the jammed start, in radii.
    pub pressure: f64,
    /// Strain increment while no force is transmitted; a tenth of it once
    /// the walls are loaded.
    pub strain_step: f64,
    pub max_steps: usize,
    /// Unbalanced-force ratio of the relaxations while jamming.
    pub tolerance: f64,
    /// Overshoot factor ≥ 1: compress until the relaxed pressure reaches
    /// `overshoot · pressure`, then expand in steps of a tenth of
    /// `strain_step`, relaxing each, and return the last relaxed state whose
    /// pressure is still ≥ `pressure` (1: stop at the first crossing).
    pub overshoot: f64,
    /// Bracket factor > 1 of the crossing (with `overshoot = 1`): a relaxed
    /// pressure above `bracket · pressure` is undone and the strain step
    /// halved, so the jammed start's pressure lies in `[pressure,
    /// bracket · pressure]` (`f64::INFINITY`: the first crossing, whatever
    /// its pressure; its overlaps are then set by `strain_step`).
    pub bracket: f64,
}

impl Default for JamOptions {
    /// A start at 1e-6 kR within a factor of 2: overlaps of about 1e-6 R,
    /// which the FE packing model (densify-fem `packing`) needs to start
    /// near equilibrium.
    fn default() -> Self {
        JamOptions {
            pressure: 1e-6,
            strain_step: 2e-3,
            max_steps: 20_000,
            tolerance: 1e-3,
            overshoot: 1.0,
            bracket: 2.0,
        }
    }
}

/// The release phase of [`jam`] with an overshoot: expand until the relaxed
/// pressure falls below `target`; the last relaxed state at or above it.
fn release(mut sim: Simulation, target: f64, options: JamOptions) -> Result<Jammed, DemError> {
    let mut last = (sim.packing.clone(), sim.step);
    for _ in 0..options.max_steps {
        sim.apply_strain(LoadMode::Hydrostatic, -options.strain_step / 10.0);
        let relax = sim.relax()?;
        let force = sim.axis_force.0.iter().sum::<f64>() / 3.0;
        if !relax.converged {
            continue;
        }
        if force < target {
            break;
        }
        last = (sim.packing.clone(), sim.step);
    }
    let (packing, steps) = last;
    Ok(Jammed::new(packing, steps))
}

/// A jammed packing and how it was reached.
#[derive(Debug, Clone, PartialEq)]
pub struct Jammed {
    /// The packing, periodic centres wrapped into the cell
    /// ([`Packing::wrap_into_domain`]), so that it is written to a packing
    /// file ([`crate::packing_file`]) exactly as it is run. Wrapping moves
    /// centres by whole cell vectors: the same physics, but rounding in the
    /// relaxation differs, and the 1e-3 relaxation tolerance lets that grow
    /// (a 10-sphere periodic compaction to ρ = 0.7 from the wrapped and from
    /// a translated start: wall forces within 8e-4 relative).
    pub packing: Packing,
    /// Start density Σ V_sphere / V_box.
    pub rho: f64,
    pub steps: usize,
}

impl Jammed {
    fn new(mut packing: Packing, steps: usize) -> Self {
        packing.wrap_into_domain();
        Jammed {
            rho: packing.density(),
            steps,
            packing,
        }
    }
}

/// Compress `packing` hydrostatically with frictionless linear springs until
/// the relaxed mean wall force reaches `pressure · k R` (module docs of
/// [`crate::packing`]); returns the jammed packing, ready for another law.
///
/// # Algorithm
/// 1. Relax; a relaxed state below the target is kept as the restart point.
/// 2. At or above the target: with an overshoot, expand back ([`release`]);
///    within `bracket · target`, done; above it, restart from the kept state
///    with half the strain step (bisection on the jamming strain).
/// 3. Otherwise compress by the strain step, back to 1.
pub fn jam(packing: Packing, options: JamOptions) -> Result<Jammed, DemError> {
    if !(options.overshoot >= 1.0 && options.overshoot.is_finite()) {
        return Err(DemError::BadOption {
            name: "jam overshoot",
            value: options.overshoot,
            why: "must be a finite number >= 1",
        });
    }
    let k = 1.0;
    let solver = SolverOptions {
        max_iterations: 5_000,
        tolerance: options.tolerance,
        ..SolverOptions::default()
    };
    if options.bracket.is_nan() || options.bracket <= 1.0 {
        return Err(DemError::BadOption {
            name: "jam bracket",
            value: options.bracket,
            why: "must be > 1",
        });
    }
    let r = packing.mean_radius();
    let law = ContactLaw::Linear { stiffness: k };
    // The last relaxed state below the target, to restart from with half the
    // step when a crossing overshoots the bracket (linear springs carry no
    // history, so a new simulation of its packing is that state).
    let mut below = (packing.clone(), 0usize);
    let mut sim = Simulation::new(packing, law, solver)?;
    let target = options.pressure * k * r;
    let mut d_eps = options.strain_step;
    for _ in 0..options.max_steps {
        let relax = sim.relax()?;
        let force = sim.axis_force.0.iter().sum::<f64>() / 3.0;
        if relax.converged && force >= options.overshoot * target {
            if options.overshoot > 1.0 {
                return release(sim, target, options);
            }
            // Bisection on the strain: 1e-12 of the step is rounding.
            if force <= options.bracket * target || d_eps < 1e-12 * options.strain_step {
                return Ok(Jammed::new(sim.packing, sim.step));
            }
            d_eps /= 2.0;
            let step = below.1;
            sim = Simulation::new(below.0.clone(), law, solver)?;
            sim.step = step;
        } else {
            if relax.converged {
                below = (sim.packing.clone(), sim.step);
            }
            if options.bracket.is_infinite() {
                d_eps = if force > 0.0 {
                    options.strain_step / 10.0
                } else {
                    options.strain_step
                };
            }
        }
        sim.apply_strain(LoadMode::Hydrostatic, d_eps);
    }
    Err(DemError::NotJammed {
        steps: options.max_steps,
        rho: sim.packing.density(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{lattice, random_sequential, BoundaryKind, Lattice};
    use densify_law::{
        integrate_path, storakers_path, CellPath, Harthong, HarthongCoefficients, StiffnessCap,
        Storakers,
    };

    const R: f64 = 0.19;

    fn harthong() -> ContactLaw {
        ContactLaw::Harthong {
            law: Harthong::new(
                HarthongCoefficients::paper(0.24),
                StiffnessCap::bulk_modulus(10_000.0, 0.435, 20.5),
            ),
            k2: 20.5,
        }
    }

    fn storakers() -> ContactLaw {
        ContactLaw::Storakers(Storakers { k2: 20.5, n2: 0.24 })
    }

    fn run(packing: Packing, law: ContactLaw, mode: LoadMode, rho_max: f64) -> (Vec<Record>, Stop) {
        let mut sim = Simulation::new(packing, law, SolverOptions::default()).unwrap();
        let mut records = vec![];
        let stop = sim
            .compact::<DemError>(&Compaction { mode, rho_max }, |_, r| {
                records.push(r.clone());
                Ok(())
            })
            .unwrap();
        (records, stop)
    }

    /// Largest relative force error of a lattice run against the law crate's
    /// path curve, with `per_contact` = wall force / contact force.
    fn lattice_error(
        kind: Lattice,
        boundary: BoundaryKind,
        mode: LoadMode,
        law: ContactLaw,
        path: CellPath,
        per_contact: f64,
        rho_max: f64,
    ) -> f64 {
        let p = lattice(kind, R, [1, 1, 1], boundary).unwrap();
        let (records, stop) = run(p, law, mode, rho_max);
        assert_eq!(stop, Stop::Reached);
        assert!((records.last().unwrap().rho - rho_max).abs() < 1e-9);
        let xs: Vec<f64> = records.iter().map(|r| r.h_max).collect();
        let reference = match law {
            ContactLaw::Harthong { law, .. } => integrate_path(&law, path, &xs, 0.999).unwrap(),
            ContactLaw::Storakers(s) => storakers_path(&s, path, &xs, 0.999).unwrap(),
            _ => unreachable!(),
        };
        let mut worst = 0.0f64;
        for (r, p) in records.iter().zip(&reference.points) {
            assert!(r.unbalanced <= 1e-3 && r.newton < 1e-12 && r.wall_balance < 1e-9);
            let dem = r.wall_force / (20.5 * R * R) / per_contact;
            assert!(
                (p.rho - r.rho).abs() < 1e-12 * r.rho,
                "{} vs {}",
                p.rho,
                r.rho
            );
            if p.force > 1e-3 {
                worst = worst.max((dem - p.force).abs() / p.force);
            }
        }
        worst
    }

    #[test]
    fn sc_lattice_reproduces_the_path_integrals() {
        use BoundaryKind::*;
        use LoadMode::*;
        for (boundary, mode, path) in [
            (Periodic, Hydrostatic, CellPath::ScHydro),
            (Walls, Hydrostatic, CellPath::ScHydro),
            (Periodic, Die, CellPath::ScDie),
            (Walls, Die, CellPath::ScDie),
        ] {
            for law in [harthong(), storakers()] {
                let e = lattice_error(Lattice::Sc, boundary, mode, law, path, 1.0, 0.95);
                eprintln!(
                    "sc {boundary} {mode} {}: max relative error {e:.2e}",
                    law.name()
                );
                assert!(e < 5e-3, "{boundary} {mode} {}: {e}", law.name());
            }
        }
    }

    #[test]
    fn bcc_lattice_reproduces_the_path_integrals() {
        // 8 contacts at (±a/2)³ in a cell of side a: F_x = 8 F (a/2)²/(|d| a) = 4F/√3.
        for law in [harthong(), storakers()] {
            let e = lattice_error(
                Lattice::Bcc,
                BoundaryKind::Periodic,
                LoadMode::Hydrostatic,
                law,
                CellPath::BccHydro,
                4.0 / 3f64.sqrt(),
                0.9,
            );
            eprintln!(
                "bcc periodic hydrostatic {}: max relative error {e:.2e}",
                law.name()
            );
            assert!(e < 5e-3, "{}: {e}", law.name());
        }
    }

    /// The wall force of an SC 2 × 2 × 2 hydrostatic compaction with the
    /// pair density `rule`.
    fn sc2_curve(boundary: BoundaryKind, rule: PairDensity) -> Vec<(f64, f64)> {
        let p = lattice(Lattice::Sc, R, [2, 2, 2], boundary).unwrap();
        let options = SolverOptions {
            pair_density: rule,
            ..SolverOptions::default()
        };
        let mut sim = Simulation::new(p, harthong(), options).unwrap();
        let mut curve = vec![];
        let spec = Compaction {
            mode: LoadMode::Hydrostatic,
            rho_max: 0.9,
        };
        sim.compact::<DemError>(&spec, |_, r| {
            curve.push((r.rho, r.wall_force.max(r.axis_force.0[0])));
            Ok(())
        })
        .unwrap();
        curve
    }

    #[test]
    fn every_pair_density_gives_the_sc_lattice_its_path_integral() {
        // On a lattice every cell is the same, so the three rules give the
        // same ρ_ij (densify_law::form) and the curve of the law crate's
        // path integral (8 spheres: 4 contacts per face, wall or periodic).
        let (kind, per_face) = (CellPath::ScHydro, 4.0);
        for boundary in [BoundaryKind::Periodic, BoundaryKind::Walls] {
            let mean = sc2_curve(boundary, PairDensity::Mean);
            for rule in [PairDensity::PairVolume, PairDensity::Neighbourhood] {
                let other = sc2_curve(boundary, rule);
                assert_eq!(mean.len(), other.len(), "{boundary} {}", rule.name());
                for (a, b) in mean.iter().zip(&other) {
                    assert!(
                        (a.0 - b.0).abs() < 1e-12 && (a.1 - b.1).abs() <= 1e-9 * a.1.abs(),
                        "{boundary} {}: {a:?} vs {b:?}",
                        rule.name()
                    );
                }
            }
            let law = match harthong() {
                ContactLaw::Harthong { law, .. } => law,
                _ => unreachable!(),
            };
            // h/R of the SC cell at ρ: side a = 2R − h, ρ = (4/3)π R³/a³.
            let xs: Vec<f64> = mean
                .iter()
                .map(|&(rho, _)| 2.0 - (4.0 / 3.0 * std::f64::consts::PI / rho).cbrt())
                .collect();
            let reference = integrate_path(&law, kind, &xs, 0.999).unwrap();
            for ((rho, f), p) in mean.iter().zip(&reference.points) {
                let dem = f / (20.5 * R * R) / per_face;
                if p.force > 1e-2 {
                    assert!(
                        (dem - p.force).abs() < 5e-3 * p.force,
                        "{boundary} rho {rho}: {dem} vs {}",
                        p.force
                    );
                }
            }
        }
    }

    #[test]
    fn the_neighbourhood_density_pools_the_cells_of_overlapping_spheres() {
        // Two overlapping spheres and a third apart in a box of walls:
        // ρ̄ of the pair is their solid over their two cells, the third
        // keeps its own ρ_i, and a wall contact of the pair reads ρ̄.
        let lo = Vec3::ZERO;
        let hi = Vec3::new(8.0 * R, 2.2 * R, 2.2 * R);
        let packing = Packing {
            positions: vec![
                Vec3::new(1.1 * R, 1.1 * R, 1.1 * R),
                Vec3::new(2.9 * R, 1.1 * R, 1.1 * R),
                Vec3::new(6.5 * R, 1.1 * R, 1.1 * R),
            ],
            radii: vec![R; 3],
            domain: Domain::walls(lo, hi),
        };
        let options = SolverOptions {
            pair_density: PairDensity::Neighbourhood,
            ..SolverOptions::default()
        };
        let sim = Simulation::new(packing.clone(), harthong(), options).unwrap();
        let geometry: Vec<_> = sim.contacts.iter().map(|c| geometry(&packing, c)).collect();
        let mut nbr = vec![];
        sim.neighbourhood_densities(&geometry, &mut nbr);
        let v = 4.0 / 3.0 * std::f64::consts::PI * R.powi(3);
        let vc = &sim.cell_volumes;
        let pair = 2.0 * v / (vc[0] + vc[1]);
        assert!((nbr[0] - pair).abs() < 1e-14 && (nbr[1] - pair).abs() < 1e-14);
        assert!((nbr[2] - v / vc[2]).abs() < 1e-14);
        assert!(sim.densities[0] != sim.densities[1], "the cells differ");
        let mut seen = (false, false);
        for c in &sim.contacts {
            let rho = sim.pair_rho(c, &nbr);
            match c.partner {
                Partner::Sphere { j, .. } => {
                    assert_eq!((c.i.min(j), c.i.max(j)), (0, 1));
                    assert!((rho - pair).abs() < 1e-14);
                    seen.0 = true;
                }
                Partner::Wall(_) if c.i == 2 => {
                    assert!((rho - v / vc[2]).abs() < 1e-14);
                    seen.1 = true;
                }
                Partner::Wall(_) => assert!((rho - pair).abs() < 1e-14),
            }
        }
        assert!(
            seen.0 && seen.1,
            "the pair and the third sphere's walls are candidates"
        );
    }

    #[test]
    fn jammed_random_start_is_dense_and_reproducible() {
        // 15 spheres in a box of about 2.4 diameters: the walls keep the
        // jammed density well below the bulk value.
        let p = random_sequential(15, R, 0.0, 0.15, BoundaryKind::Walls, 1).unwrap();
        let a = jam(p.clone(), JamOptions::default()).unwrap();
        assert!(a.rho > 0.38 && a.rho < 0.66, "{}", a.rho);
        assert_eq!(a, jam(p, JamOptions::default()).unwrap());
    }

    #[test]
    fn a_jammed_periodic_start_has_its_centres_in_the_cell() {
        let p = random_sequential(15, R, 0.2, 0.15, BoundaryKind::Periodic, 3).unwrap();
        let a = jam(p, JamOptions::default()).unwrap();
        let d = a.packing.domain;
        for x in &a.packing.positions {
            assert!((0..3).all(|k| d.lo[k] <= x[k] && x[k] < d.hi[k]), "{x:?}");
        }
        assert_eq!(a.rho, a.packing.density());
    }

    #[test]
    fn random_compaction_balances_forces_and_repeats_bit_for_bit() {
        let p = random_sequential(15, R, 0.0, 0.15, BoundaryKind::Walls, 2).unwrap();
        let start = jam(p, JamOptions::default()).unwrap().packing;
        let target = start.density() + 0.01;
        let (a, _) = run(start.clone(), harthong(), LoadMode::Hydrostatic, target);
        let (b, _) = run(start, harthong(), LoadMode::Hydrostatic, target);
        assert_eq!(a, b);
        assert!(a.len() > 5);
        for r in &a {
            assert!(r.newton < 1e-12, "{r:?}");
            assert!(r.wall_balance < 0.05, "{r:?}");
        }
    }

    #[test]
    fn bad_options_are_named() {
        let p = lattice(Lattice::Sc, R, [1, 1, 1], BoundaryKind::Periodic).unwrap();
        let o = SolverOptions {
            tolerance: 0.0,
            ..SolverOptions::default()
        };
        let e = Simulation::new(p.clone(), harthong(), o).err().unwrap();
        assert_eq!(e.to_string(), "tolerance = 0: must lie in (0, 1)");
        let mut sim = Simulation::new(p, harthong(), SolverOptions::default()).unwrap();
        let spec = Compaction {
            mode: LoadMode::Die,
            rho_max: 1.2,
        };
        let e = sim.compact::<DemError>(&spec, |_, _| Ok(())).unwrap_err();
        assert_eq!(e.to_string(), "rho_max = 1.2: must lie in (0, 1)");
    }

    /// The incremental cell update recomputes fewer cells, and every density
    /// it keeps stays within a bound of the exact one (the cells it skips
    /// moved by less than 2 tol r per neighbour; observed errors are printed).
    #[test]
    fn incremental_cells_skip_work_and_stay_close_to_exact() {
        let p = random_sequential(15, R, 0.0, 0.15, BoundaryKind::Walls, 2).unwrap();
        let start = jam(p, JamOptions::default()).unwrap().packing;
        let spec = Compaction {
            mode: LoadMode::Hydrostatic,
            rho_max: start.density() + 0.05,
        };
        let o = SolverOptions {
            cell_update_tolerance: 1e-3,
            ..SolverOptions::default()
        };
        let mut sim = Simulation::new(start.clone(), harthong(), o).unwrap();
        let mut worst = 0.0f64;
        sim.compact::<DemError>(&spec, |s, _| {
            let exact = s.exact_densities()?;
            for (a, b) in exact.iter().zip(&s.densities) {
                worst = worst.max((a - b).abs());
            }
            Ok(())
        })
        .unwrap();
        let mut exact_sim = Simulation::new(start, harthong(), SolverOptions::default()).unwrap();
        exact_sim.compact::<DemError>(&spec, |_, _| Ok(())).unwrap();
        eprintln!(
            "incremental 1e-3: {} of {} cells computed, max |drho_i| = {worst:.2e}",
            sim.cells_computed(),
            exact_sim.cells_computed()
        );
        assert!(sim.cells_computed() < exact_sim.cells_computed());
        assert!(worst < 1e-2, "{worst}");
    }

    #[test]
    fn a_bad_cell_update_tolerance_is_named() {
        let p = lattice(Lattice::Sc, R, [1, 1, 1], BoundaryKind::Periodic).unwrap();
        let o = SolverOptions {
            cell_update_tolerance: -1.0,
            ..SolverOptions::default()
        };
        let e = Simulation::new(p, harthong(), o).err().unwrap();
        assert!(
            e.to_string().starts_with("cell update tolerance = -1:"),
            "{e}"
        );
    }

    /// The overshoot-and-release protocol is reproducible, ends at or above
    /// the jamming pressure, and names a bad overshoot.
    #[test]
    fn overshoot_jamming_is_reproducible() {
        let p = random_sequential(15, R, 0.0, 0.15, BoundaryKind::Walls, 1).unwrap();
        let o = JamOptions {
            pressure: 1e-3,
            overshoot: 10.0,
            tolerance: 1e-4,
            ..JamOptions::default()
        };
        let a = jam(p.clone(), o).unwrap();
        let first = jam(p.clone(), JamOptions::default()).unwrap();
        eprintln!(
            "jammed start: first crossing {:.4}, overshoot 10 {:.4}",
            first.rho, a.rho
        );
        assert!(a.rho > 0.38 && a.rho < 0.74, "{}", a.rho);
        assert_eq!(a, jam(p.clone(), o).unwrap());
        let mut sim = Simulation::new(
            a.packing,
            ContactLaw::Linear { stiffness: 1.0 },
            SolverOptions::default(),
        )
        .unwrap();
        sim.relax().unwrap();
        let force = sim.axis_force.0.iter().sum::<f64>() / 3.0;
        assert!(force >= 0.5e-3 * p.mean_radius(), "{force}");
        let bad = JamOptions {
            overshoot: 0.5,
            ..JamOptions::default()
        };
        let e = jam(p, bad).unwrap_err();
        assert_eq!(
            e.to_string(),
            "jam overshoot = 0.5: must be a finite number >= 1"
        );
    }

    /// The bracketed crossing (the default) ends with the relaxed pressure
    /// in [pressure, 2 pressure] and overlaps of that order, where the first
    /// crossing (no bracket) overshoots by the strain step.
    #[test]
    fn bracketed_jamming_lands_on_its_pressure() {
        let p = random_sequential(15, R, 0.0, 0.15, BoundaryKind::Walls, 7).unwrap();
        let largest_overlap = |q: &Packing| {
            let mut sim = Simulation::new(
                q.clone(),
                ContactLaw::Linear { stiffness: 1.0 },
                SolverOptions::default(),
            )
            .unwrap();
            sim.relax().unwrap();
            let force = sim.axis_force.0.iter().sum::<f64>() / 3.0;
            let h = sim
                .contacts
                .iter()
                .map(|c| geometry(&sim.packing, c).0)
                .fold(0.0, f64::max);
            (force / R, h / R)
        };
        let o = JamOptions::default();
        let a = jam(p.clone(), o).unwrap();
        let (pressure, h) = largest_overlap(&a.packing);
        let unbracketed = jam(
            p,
            JamOptions {
                bracket: f64::INFINITY,
                ..o
            },
        )
        .unwrap();
        let (p_first, h_first) = largest_overlap(&unbracketed.packing);
        eprintln!(
            "bracketed: rho {:.5}, pressure {pressure:.2e}, h_max/R {h:.2e}; \
             first crossing: rho {:.5}, pressure {p_first:.2e}, h_max/R {h_first:.2e}",
            a.rho, unbracketed.rho
        );
        assert!(
            pressure >= o.pressure && pressure <= 2.0 * o.pressure,
            "{pressure}"
        );
        assert!(h < 20.0 * o.pressure, "{h}");
        assert!(h_first > 100.0 * h, "{h_first} vs {h}");
        assert!(a.rho < unbracketed.rho);
    }
}
