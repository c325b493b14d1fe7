//! Sphere packings: the spheres, their domain, the SC/BCC/FCC lattices and
//! seeded random sequential addition (RSA). The jammed random start (RSA
//! followed by frictionless compression with a soft law) is
//! [`crate::solver::jam`], since it needs the solver.
//!
//! # Lattices
//! Lattices are built touching: SC with cube edge `a = 2R` (1 sphere per
//! cube), BCC with `a = 4R/√3` (2 per cube, the 8 nearest neighbours at 2R),
//! FCC with `a = 2√2 R` (4 per cube, 12 neighbours). With walls only SC fits,
//! since walls through a BCC or FCC lattice cut spheres.
//!
//! # RSA
//! Radii are drawn uniformly in `R(1 ± spread)` and placed largest first; the cubic box side follows
//! from the requested density; centres are drawn uniformly (at least a radius
//! from the walls) and rejected while they overlap a placed sphere, tested on a
//! uniform grid of cell `2 r_max`. A ChaCha8 generator seeded with `seed` makes
//! the packing reproducible bit for bit.

use crate::{BoundaryKind, Domain, Vec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;
use std::fmt;
use std::str::FromStr;

/// Spheres (centres, radii) in a domain.
#[derive(Debug, Clone, PartialEq)]
pub struct Packing {
    pub positions: Vec<Vec3>,
    pub radii: Vec<f64>,
    pub domain: Domain,
}

impl Packing {
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Total sphere volume.
    pub fn solid_volume(&self) -> f64 {
        self.radii.iter().map(|r| 4.0 / 3.0 * PI * r.powi(3)).sum()
    }

    /// Packing density `Σ V_sphere / V_box`.
    pub fn density(&self) -> f64 {
        self.solid_volume() / self.domain.volume()
    }

    /// Move every centre of a periodic packing to its image in `[lo, hi)`
    /// ([`Domain::wrap`]); a packing with walls is left as it is.
    pub fn wrap_into_domain(&mut self) {
        let d = self.domain;
        for x in &mut self.positions {
            *x = d.wrap(*x);
        }
    }

    /// Mean radius, the length scale of the scaled outputs.
    pub fn mean_radius(&self) -> f64 {
        self.radii.iter().sum::<f64>() / self.radii.len().max(1) as f64
    }
}

/// Cubic lattices.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Lattice {
    Sc,
    Bcc,
    Fcc,
}

impl Lattice {
    /// Sphere centres in the unit cube cell, in units of the edge a.
    fn basis(self) -> &'static [[f64; 3]] {
        match self {
            Lattice::Sc => &[[0.5, 0.5, 0.5]],
            Lattice::Bcc => &[[0.0, 0.0, 0.0], [0.5, 0.5, 0.5]],
            Lattice::Fcc => &[
                [0.0, 0.0, 0.0],
                [0.5, 0.5, 0.0],
                [0.5, 0.0, 0.5],
                [0.0, 0.5, 0.5],
            ],
        }
    }

    /// Cube edge of the touching lattice of spheres of radius `r`.
    pub fn edge(self, r: f64) -> f64 {
        match self {
            Lattice::Sc => 2.0 * r,
            Lattice::Bcc => 4.0 * r / 3f64.sqrt(),
            Lattice::Fcc => 2.0 * 2f64.sqrt() * r,
        }
    }
}

/// Errors in packing parameters.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PackingError {
    #[error("{0} lattice with walls: walls would cut spheres; use the periodic boundary")]
    LatticeWalls(&'static str),
    #[error("{name} = {value}: {why}")]
    Bad {
        name: &'static str,
        value: f64,
        why: &'static str,
    },
    #[error("random sequential addition placed {placed} of {n} spheres in {tries} tries: lower the start density")]
    Crowded {
        placed: usize,
        n: usize,
        tries: usize,
    },
}

fn positive(name: &'static str, value: f64) -> Result<(), PackingError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(PackingError::Bad {
            name,
            value,
            why: "must be a positive number",
        })
    }
}

/// A touching lattice of `cells` cube cells of spheres of radius `r`.
pub fn lattice(
    kind: Lattice,
    r: f64,
    cells: [usize; 3],
    boundary: BoundaryKind,
) -> Result<Packing, PackingError> {
    positive("radius", r)?;
    if boundary == BoundaryKind::Walls && kind != Lattice::Sc {
        return Err(PackingError::LatticeWalls(kind.name()));
    }
    let a = kind.edge(r);
    let mut positions = Vec::new();
    for k in 0..cells[2] {
        for j in 0..cells[1] {
            for i in 0..cells[0] {
                for b in kind.basis() {
                    let o = [i, j, k];
                    positions.push(Vec3([0, 1, 2].map(|d| (o[d] as f64 + b[d]) * a)));
                }
            }
        }
    }
    let hi = Vec3(cells.map(|c| c as f64 * a));
    let radii = vec![r; positions.len()];
    let domain = Domain {
        kind: boundary,
        lo: Vec3::ZERO,
        hi,
    };
    Ok(Packing {
        positions,
        radii,
        domain,
    })
}

/// Random sequential addition of `n` non-overlapping spheres (module docs).
pub fn random_sequential(
    n: usize,
    radius: f64,
    spread: f64,
    density: f64,
    boundary: BoundaryKind,
    seed: u64,
) -> Result<Packing, PackingError> {
    positive("radius", radius)?;
    if !(0.0..1.0).contains(&spread) {
        return Err(PackingError::Bad {
            name: "spread",
            value: spread,
            why: "must lie in [0, 1)",
        });
    }
    if !(density > 0.0 && density <= 0.35) {
        return Err(PackingError::Bad {
            name: "start density",
            value: density,
            why: "must lie in (0, 0.35] for random sequential addition",
        });
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut radii: Vec<f64> = (0..n)
        .map(|_| radius * (1.0 + spread * rng.gen_range(-1.0..=1.0)))
        .collect();
    radii.sort_by(|a, b| b.total_cmp(a));
    let solid: f64 = radii.iter().map(|r| 4.0 / 3.0 * PI * r.powi(3)).sum();
    let side = (solid / density).cbrt();
    let domain = Domain {
        kind: boundary,
        lo: Vec3::ZERO,
        hi: Vec3::new(side, side, side),
    };
    let positions = place(&radii, &domain, &mut rng)?;
    Ok(Packing {
        positions,
        radii,
        domain,
    })
}

/// The rejection loop of RSA on a uniform grid.
fn place(radii: &[f64], d: &Domain, rng: &mut ChaCha8Rng) -> Result<Vec<Vec3>, PackingError> {
    let r_max = radii.iter().fold(0.0f64, |m, &r| m.max(r));
    let side = d.lengths()[0];
    let dims = ((side / (2.0 * r_max)).floor() as usize).max(1);
    let cell = side / dims as f64;
    let mut grid: Vec<Vec<usize>> = vec![Vec::new(); dims * dims * dims];
    let mut positions: Vec<Vec3> = Vec::with_capacity(radii.len());
    let max_tries = 10_000 * radii.len().max(1);
    let mut tries = 0;
    for &r in radii {
        loop {
            tries += 1;
            if tries > max_tries {
                return Err(PackingError::Crowded {
                    placed: positions.len(),
                    n: radii.len(),
                    tries,
                });
            }
            let margin = if d.is_periodic() { 0.0 } else { r };
            let p = Vec3([0; 3].map(|_| rng.gen_range(margin..side - margin)));
            let c = [0, 1, 2].map(|a| ((p[a] / cell) as usize).min(dims - 1));
            if fits(
                p,
                r,
                c,
                &grid,
                &positions,
                radii,
                dims,
                side,
                d.is_periodic(),
            ) {
                grid[(c[2] * dims + c[1]) * dims + c[0]].push(positions.len());
                positions.push(p);
                break;
            }
        }
    }
    Ok(positions)
}

/// Whether a sphere (p, r) in grid cell `c` overlaps no placed sphere.
#[allow(clippy::too_many_arguments)]
fn fits(
    p: Vec3,
    r: f64,
    c: [usize; 3],
    grid: &[Vec<usize>],
    positions: &[Vec3],
    radii: &[f64],
    dims: usize,
    side: f64,
    periodic: bool,
) -> bool {
    let d = dims as i64;
    let span = |k: usize| -> Vec<i64> {
        let k = k as i64;
        let mut v: Vec<i64> = (k - 1..=k + 1)
            .filter(|&x| periodic || (0..d).contains(&x))
            .map(|x| x.rem_euclid(d))
            .collect();
        v.sort_unstable();
        v.dedup();
        v
    };
    for z in span(c[2]) {
        for y in span(c[1]) {
            for x in span(c[0]) {
                for &j in &grid[((z * d + y) * d + x) as usize] {
                    let mut delta = positions[j] - p;
                    if periodic {
                        for a in 0..3 {
                            delta[a] -= side * (delta[a] / side).round();
                        }
                    }
                    if delta.norm() < r + radii[j] {
                        return false;
                    }
                }
            }
        }
    }
    true
}

impl Lattice {
    pub fn name(self) -> &'static str {
        match self {
            Lattice::Sc => "sc",
            Lattice::Bcc => "bcc",
            Lattice::Fcc => "fcc",
        }
    }
}

impl fmt::Display for Lattice {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Lattice {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "sc" => Ok(Lattice::Sc),
            "bcc" => Ok(Lattice::Bcc),
            "fcc" => Ok(Lattice::Fcc),
            _ => Err(format!("`{s}`: expected sc, bcc or fcc")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lattice_densities_are_the_textbook_values() {
        let sc = lattice(Lattice::Sc, 1.0, [2, 2, 2], BoundaryKind::Walls).unwrap();
        assert!((sc.density() - PI / 6.0).abs() < 1e-14);
        let bcc = lattice(Lattice::Bcc, 1.0, [1, 1, 1], BoundaryKind::Periodic).unwrap();
        assert!((bcc.density() - PI * 3f64.sqrt() / 8.0).abs() < 1e-14);
        let fcc = lattice(Lattice::Fcc, 1.0, [1, 1, 1], BoundaryKind::Periodic).unwrap();
        assert!((fcc.density() - PI / (3.0 * 2f64.sqrt())).abs() < 1e-14);
    }

    #[test]
    fn bcc_with_walls_is_refused() {
        let e = lattice(Lattice::Bcc, 1.0, [1, 1, 1], BoundaryKind::Walls).unwrap_err();
        assert!(e.to_string().contains("bcc"));
    }

    #[test]
    fn rsa_is_non_overlapping_inside_and_reproducible() {
        for boundary in [BoundaryKind::Walls, BoundaryKind::Periodic] {
            let p = random_sequential(300, 1.0, 0.3, 0.25, boundary, 7).unwrap();
            assert!((p.density() - 0.25).abs() < 1e-12);
            let side = p.domain.lengths()[0];
            for i in 0..p.len() {
                if boundary == BoundaryKind::Walls {
                    for a in 0..3 {
                        let x = p.positions[i][a];
                        assert!(x >= p.radii[i] && x <= side - p.radii[i]);
                    }
                }
                for j in 0..i {
                    let mut d = p.positions[i] - p.positions[j];
                    if boundary == BoundaryKind::Periodic {
                        for a in 0..3 {
                            d[a] -= side * (d[a] / side).round();
                        }
                    }
                    assert!(d.norm() >= p.radii[i] + p.radii[j]);
                }
            }
            assert_eq!(
                p,
                random_sequential(300, 1.0, 0.3, 0.25, boundary, 7).unwrap()
            );
        }
    }

    #[test]
    fn bad_parameters_are_named() {
        let e = random_sequential(10, -1.0, 0.0, 0.3, BoundaryKind::Walls, 0).unwrap_err();
        assert!(e.to_string().starts_with("radius = -1"), "{e}");
        let e = random_sequential(10, 1.0, 0.0, 0.6, BoundaryKind::Walls, 0).unwrap_err();
        assert!(e.to_string().contains("start density = 0.6"), "{e}");
    }
}
