//! The simulation domain: a cuboid bounded by six rigid frictionless walls, or
//! a periodic cuboid cell, and its strain-controlled compression.
//!
//! # Walls
//! Wall `w = 2·axis + side` is the plane `x_axis = lo_axis` (side 0) or
//! `x_axis = hi_axis` (side 1); its outward normal points out of the box. A
//! sphere of radius R whose centre lies at distance `g` from a wall indents it
//! by δ = R − g. By the mirror convention of docs/design.md §2 the wall is
//! the symmetry plane between the sphere and its image, so the contact is that
//! of two equal spheres with approach h = 2δ.
//!
//! # Periodic cell
//! The cell tiles space; sphere `j` has images at `x_j + s ∘ L` for integer
//! shifts `s`. Contacts and radical cells are built through these images.
//! The solver never wraps the centres (the shift of a pair keys its contact
//! history, see [`crate::cell_list`]); [`Domain::wrap`] gives the image of a
//! point inside `[lo, hi)`, for the files written and for a canonical start.
//!
//! # Loading
//! Loading is strain-controlled. A load step of nominal strain Δε scales the
//! compressed axes about the box centre by `1 − Δε`: all three axes in
//! hydrostatic compaction, z only in die compaction. The sphere centres are
//! mapped by the same affine map (the predictor of the quasi-static step); the
//! solver then relaxes them.

use crate::Vec3;
use std::fmt;
use std::str::FromStr;

/// Walls or periodic images.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BoundaryKind {
    Walls,
    Periodic,
}

/// Which axes a load step compresses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LoadMode {
    /// All three axes.
    Hydrostatic,
    /// z only (x and y fixed).
    Die,
}

impl LoadMode {
    /// The compressed axes.
    pub fn axes(self) -> &'static [usize] {
        match self {
            LoadMode::Hydrostatic => &[0, 1, 2],
            LoadMode::Die => &[2],
        }
    }

    /// Per-axis scale factors of a load step of strain `d_eps`.
    pub fn factors(self, d_eps: f64) -> Vec3 {
        let mut f = Vec3::new(1.0, 1.0, 1.0);
        for &a in self.axes() {
            f[a] = 1.0 - d_eps;
        }
        f
    }
}

/// A cuboid domain `[lo, hi]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Domain {
    pub kind: BoundaryKind,
    pub lo: Vec3,
    pub hi: Vec3,
}

impl Domain {
    pub fn walls(lo: Vec3, hi: Vec3) -> Self {
        Domain {
            kind: BoundaryKind::Walls,
            lo,
            hi,
        }
    }

    pub fn periodic(lo: Vec3, hi: Vec3) -> Self {
        Domain {
            kind: BoundaryKind::Periodic,
            lo,
            hi,
        }
    }

    pub fn is_periodic(&self) -> bool {
        self.kind == BoundaryKind::Periodic
    }

    /// Edge lengths `hi − lo`.
    pub fn lengths(&self) -> Vec3 {
        self.hi - self.lo
    }

    pub fn volume(&self) -> f64 {
        let l = self.lengths();
        l[0] * l[1] * l[2]
    }

    pub fn centre(&self) -> Vec3 {
        (self.lo + self.hi) * 0.5
    }

    /// The domain scaled about its centre by the per-axis `factors`.
    pub fn scaled(&self, factors: Vec3) -> Domain {
        let (c, half) = (self.centre(), self.lengths() * 0.5);
        let half = half.mul_elem(factors);
        Domain {
            lo: c - half,
            hi: c + half,
            ..*self
        }
    }

    /// The image of point `p` under the affine map that takes `self` to `to`.
    pub fn map_point(&self, to: &Domain, p: Vec3) -> Vec3 {
        let (l0, l1) = (self.lengths(), to.lengths());
        let mut q = Vec3::ZERO;
        for a in 0..3 {
            q[a] = to.lo[a] + (p[a] - self.lo[a]) * (l1[a] / l0[a]);
        }
        q
    }

    /// Distance from `p` to wall `w` (0..6), positive inside the box.
    pub fn wall_gap(&self, w: usize, p: Vec3) -> f64 {
        let axis = w / 2;
        if w & 1 == 0 {
            p[axis] - self.lo[axis]
        } else {
            self.hi[axis] - p[axis]
        }
    }

    /// The periodic image of `p` in `[lo, hi)` (walls: `p` itself).
    ///
    /// Per axis `x − L ⌊(x − lo)/L⌋`; a coordinate already in `[lo, hi)` is
    /// kept bit for bit (so wrapping twice changes nothing), and a result that
    /// rounding puts on `hi` (a point just below `lo`) is brought back into
    /// `[lo, hi)`.
    pub fn wrap(&self, p: Vec3) -> Vec3 {
        if !self.is_periodic() {
            return p;
        }
        let l = self.lengths();
        let mut q = p;
        for a in 0..3 {
            let (lo, hi) = (self.lo[a], self.hi[a]);
            if lo <= p[a] && p[a] < hi {
                continue;
            }
            let mut x = p[a] - l[a] * ((p[a] - lo) / l[a]).floor();
            if x >= hi {
                x -= l[a];
            }
            q[a] = x.max(lo);
        }
        q
    }

    /// Outward unit normal of wall `w`.
    pub fn wall_normal(w: usize) -> Vec3 {
        Vec3::axis(w / 2, if w & 1 == 0 { -1.0 } else { 1.0 })
    }
}

impl fmt::Display for BoundaryKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            BoundaryKind::Walls => "walls",
            BoundaryKind::Periodic => "periodic",
        })
    }
}

impl FromStr for BoundaryKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "walls" => Ok(BoundaryKind::Walls),
            "periodic" => Ok(BoundaryKind::Periodic),
            _ => Err(format!("`{s}`: expected walls or periodic")),
        }
    }
}

impl fmt::Display for LoadMode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            LoadMode::Hydrostatic => "hydrostatic",
            LoadMode::Die => "die",
        })
    }
}

impl FromStr for LoadMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "hydrostatic" => Ok(LoadMode::Hydrostatic),
            "die" => Ok(LoadMode::Die),
            _ => Err(format!("`{s}`: expected hydrostatic or die")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_box() -> Domain {
        Domain::walls(Vec3::ZERO, Vec3::new(2.0, 2.0, 2.0))
    }

    #[test]
    fn hydrostatic_step_scales_all_axes_about_the_centre() {
        let d = unit_box().scaled(LoadMode::Hydrostatic.factors(0.1));
        assert!((d.volume() - 1.8f64.powi(3)).abs() < 1e-12);
        assert_eq!(d.centre(), Vec3::new(1.0, 1.0, 1.0));
    }

    #[test]
    fn die_step_scales_z_only() {
        let d = unit_box().scaled(LoadMode::Die.factors(0.1));
        let l = d.lengths();
        assert_eq!((l[0], l[1]), (2.0, 2.0));
        assert!((l[2] - 1.8).abs() < 1e-15);
    }

    #[test]
    fn affine_map_keeps_the_centre_and_scales_offsets() {
        let (a, b) = (unit_box(), unit_box().scaled(LoadMode::Die.factors(0.5)));
        assert_eq!(
            a.map_point(&b, Vec3::new(1.0, 1.0, 1.0)),
            Vec3::new(1.0, 1.0, 1.0)
        );
        assert_eq!(
            a.map_point(&b, Vec3::new(2.0, 0.0, 2.0)),
            Vec3::new(2.0, 0.0, 1.5)
        );
    }

    #[test]
    fn wall_gaps_and_normals() {
        let d = unit_box();
        let p = Vec3::new(0.5, 1.0, 1.9);
        assert_eq!(d.wall_gap(0, p), 0.5);
        assert!((d.wall_gap(5, p) - 0.1).abs() < 1e-15);
        assert_eq!(Domain::wall_normal(0), Vec3::new(-1.0, 0.0, 0.0));
        assert_eq!(Domain::wall_normal(5), Vec3::new(0.0, 0.0, 1.0));
    }

    #[test]
    fn wrap_gives_the_image_in_the_cell() {
        let d = Domain::periodic(Vec3::new(-1.0, 0.0, 0.0), Vec3::new(1.0, 3.0, 0.5));
        let q = d.wrap(Vec3::new(2.5, -0.5, 0.25));
        assert_eq!(q, Vec3::new(0.5, 2.5, 0.25));
        // Inside coordinates are untouched, and wrapping is idempotent.
        let inside = Vec3::new(0.1, 2.9, 1e-300);
        assert_eq!(d.wrap(inside), inside);
        assert_eq!(d.wrap(q), q);
        // Just below lo: x − lo + L rounds to L, which must not stay on hi.
        let q = d.wrap(Vec3::new(-1.0 - 2.3e-16, -1e-17, 0.0));
        for a in 0..3 {
            assert!(d.lo[a] <= q[a] && q[a] < d.hi[a], "{q:?}");
        }
        // A whole number of cells away: the same point (exact here).
        assert_eq!(
            d.wrap(Vec3::new(4.5, 9.5, -1.75)),
            Vec3::new(0.5, 0.5, 0.25)
        );
        // Walls: no images.
        let w = Domain::walls(d.lo, d.hi);
        assert_eq!(
            w.wrap(Vec3::new(2.5, -0.5, 0.25)),
            Vec3::new(2.5, -0.5, 0.25)
        );
    }

    #[test]
    fn names_parse() {
        assert_eq!("die".parse::<LoadMode>().unwrap(), LoadMode::Die);
        assert_eq!(
            "periodic".parse::<BoundaryKind>().unwrap(),
            BoundaryKind::Periodic
        );
        assert!("cube"
            .parse::<BoundaryKind>()
            .unwrap_err()
            .contains("`cube`"));
    }
}
