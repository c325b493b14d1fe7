//! Agreement of a DEM curve with a reference curve of the same packing: the
//! paper's Fig. 12 check of the DEM law against the MDEM (docs/design.md
//! §10, "The 15-sphere MDEM against the DEM").
//!
//! # Definitions
//! A [`Curve`] is a quantity `y(ρ)` sampled at strictly increasing
//! densities (a `curve.csv` column of the DEM or the MDEM: both write
//! `rho` and `F_wall_over_K2R2` with the same definitions), read between
//! samples by linear interpolation and undefined outside them.
//!
//! * [`relative_difference`]: `d(ρ) = y(ρ) / y_ref(ρ) − 1`.
//! * [`valid_to`]: the highest density up to which `|d| ≤ w`, scanning up
//!   from `ρ_from`:
//!   1. take the reference's samples `ρ_k ≥ ρ_from` inside both curves'
//!      ranges, with `ρ_from` itself first;
//!   2. if `|d(ρ_from)| > w`, the law is valid nowhere from `ρ_from`
//!      (`None`);
//!   3. at the first sample with `|d(ρ_k)| > w`, return the density where
//!      `|d|` reaches `w` by linear interpolation of `d` between `ρ_{k−1}`
//!      and `ρ_k`;
//!   4. if no sample exceeds `w`, return the last density of step 1.

use std::fmt;

/// How far outside its first or last density a [`Curve`] is still read,
/// as its end value (densities are O(1)).
pub const END_TOLERANCE: f64 = 1e-9;

/// Why a curve cannot be built or read.
#[derive(Debug, Clone, PartialEq)]
pub struct CurveError(pub String);

impl fmt::Display for CurveError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for CurveError {}

/// A quantity sampled at strictly increasing densities.
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    rho: Vec<f64>,
    value: Vec<f64>,
}

impl Curve {
    /// The curve through `(rho[k], value[k])`: at least two samples, all
    /// finite, `rho` strictly increasing.
    pub fn new(rho: Vec<f64>, value: Vec<f64>) -> Result<Self, CurveError> {
        if rho.len() != value.len() {
            return Err(CurveError(format!(
                "{} densities for {} values",
                rho.len(),
                value.len()
            )));
        }
        if rho.len() < 2 {
            return Err(CurveError(format!(
                "{} sample(s): a curve needs two",
                rho.len()
            )));
        }
        for (k, (&r, &v)) in rho.iter().zip(&value).enumerate() {
            if !r.is_finite() || !v.is_finite() {
                return Err(CurveError(format!("sample {k}: rho {r}, value {v}")));
            }
            if k > 0 && r <= rho[k - 1] {
                return Err(CurveError(format!(
                    "sample {k}: rho {r} does not exceed the previous {}",
                    rho[k - 1]
                )));
            }
        }
        Ok(Self { rho, value })
    }

    /// The curve of column `column` against column `rho` of a CSV text
    /// with a header line (a `curve.csv`); errors name `file`, the column
    /// and the line.
    pub fn from_csv(text: &str, column: &str, file: &str) -> Result<Self, CurveError> {
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty());
        let (_, header) = lines
            .next()
            .ok_or_else(|| CurveError(format!("{file}: empty, expected a header line")))?;
        let names: Vec<&str> = header.split(',').map(str::trim).collect();
        let index = |name: &str| {
            names.iter().position(|n| *n == name).ok_or_else(|| {
                CurveError(format!(
                    "{file}: no column {name:?} in the header {header:?}"
                ))
            })
        };
        let (ir, iv) = (index("rho")?, index(column)?);
        let (mut rho, mut value) = (Vec::new(), Vec::new());
        for (number, line) in lines {
            let fields: Vec<&str> = line.split(',').map(str::trim).collect();
            let field = |i: usize, name: &str| -> Result<f64, CurveError> {
                let raw = fields.get(i).copied().unwrap_or("");
                raw.parse::<f64>().map_err(|_| {
                    CurveError(format!(
                        "{file}: line {}: column {name:?} is {raw:?}, not a number",
                        number + 1
                    ))
                })
            };
            rho.push(field(ir, "rho")?);
            value.push(field(iv, column)?);
        }
        Self::new(rho, value).map_err(|e| CurveError(format!("{file}: column {column:?}: {e}")))
    }

    /// The first and last density.
    pub fn range(&self) -> (f64, f64) {
        (self.rho[0], self.rho[self.rho.len() - 1])
    }

    /// The densities of the samples.
    pub fn densities(&self) -> &[f64] {
        &self.rho
    }

    /// `y(ρ)` by linear interpolation; `None` outside the samples. A
    /// density within [`END_TOLERANCE`] of an end reads the end's value: a
    /// run to ρ 0.95 may end at 0.9499999999999995.
    pub fn at(&self, rho: f64) -> Option<f64> {
        let (lo, hi) = self.range();
        if (lo - END_TOLERANCE..lo).contains(&rho) {
            return Some(self.value[0]);
        }
        if rho > hi && rho <= hi + END_TOLERANCE {
            return Some(self.value[self.value.len() - 1]);
        }
        if !(lo..=hi).contains(&rho) {
            return None;
        }
        let (k, t) = bracket(&self.rho, rho)?;
        Some(lerp(self.value[k], self.value[k + 1], t))
    }
}

/// The interval `[ρ_k, ρ_{k+1}]` of the nondecreasing densities `rho`
/// holding `at` and the fraction `t = (at − ρ_k) / (ρ_{k+1} − ρ_k)` of it
/// (0 on an interval of zero length); a density equal to a sample's is at
/// the start of the interval after it (`t = 0`), the last sample's at the
/// end of the last interval (`t = 1`). `None` outside the samples.
pub fn bracket(rho: &[f64], at: f64) -> Option<(usize, f64)> {
    let n = rho.len();
    if n < 2 || !(rho[0] <= at && at <= rho[n - 1]) {
        return None;
    }
    let k = rho.partition_point(|&r| r <= at).clamp(1, n - 1) - 1;
    let (r0, r1) = (rho[k], rho[k + 1]);
    Some((k, if r1 > r0 { (at - r0) / (r1 - r0) } else { 0.0 }))
}

/// `a + t (b − a)`, exactly `a` at `t = 0` and `b` at `t = 1`.
pub fn lerp(a: f64, b: f64, t: f64) -> f64 {
    if t == 1.0 {
        b
    } else {
        a + t * (b - a)
    }
}

/// `other(ρ) / reference(ρ) − 1`; `None` outside either curve or where the
/// reference is zero.
pub fn relative_difference(reference: &Curve, other: &Curve, rho: f64) -> Option<f64> {
    let r = reference.at(rho)?;
    let o = other.at(rho)?;
    (r != 0.0).then(|| o / r - 1.0)
}

/// The highest density from `from` up to which `other` stays within the
/// relative difference `within` of `reference` (module docs, steps 1–4);
/// `None` if it is outside already at `from` or `from` lies outside either
/// curve.
pub fn valid_to(reference: &Curve, other: &Curve, from: f64, within: f64) -> Option<f64> {
    let top = reference.range().1.min(other.range().1);
    let mut samples = vec![from];
    samples.extend(
        reference
            .rho
            .iter()
            .copied()
            .filter(|&r| r > from && r <= top),
    );
    let mut last = (from, relative_difference(reference, other, from)?);
    if last.1.abs() > within {
        return None;
    }
    for &rho in &samples[1..] {
        let d = relative_difference(reference, other, rho)?;
        if d.abs() > within {
            // |d| goes from ≤ w at last.0 to > w at rho: the crossing of the
            // side it leaves by.
            let target = within.copysign(d);
            let t = (target - last.1) / (d - last.1);
            return Some(last.0 + t * (rho - last.0));
        }
        last = (rho, d);
    }
    Some(last.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each density's interval and fraction: interior, at samples (the
    /// interval after, the last at its end), over a repeated density, and
    /// outside; `lerp` is exact at both ends.
    #[test]
    fn bracket_finds_the_interval_and_its_fraction() {
        let rho = [0.5, 0.6, 0.6, 0.8];
        let (k, t) = bracket(&rho, 0.55).unwrap();
        assert!(k == 0 && (t - 0.5).abs() < 1e-12, "{k} {t}");
        assert_eq!(bracket(&rho, 0.5), Some((0, 0.0)));
        assert_eq!(bracket(&rho, 0.6), Some((2, 0.0)));
        assert_eq!(bracket(&rho, 0.7).map(|(k, _)| k), Some(2));
        assert!((bracket(&rho, 0.7).unwrap().1 - 0.5).abs() < 1e-12);
        assert_eq!(bracket(&rho, 0.8), Some((2, 1.0)));
        assert_eq!(bracket(&rho, 0.4999), None);
        assert_eq!(bracket(&rho, 0.8001), None);
        assert_eq!(bracket(&rho[..1], 0.5), None);
        let (a, b) = (0.1, 0.7);
        assert_eq!(lerp(a, b, 0.0), a);
        assert_eq!(lerp(a, b, 1.0), b);
        assert!((lerp(a, b, 0.25) - 0.25).abs() < 1e-15);
    }

    fn sampled(f: impl Fn(f64) -> f64, from: f64, to: f64, n: usize) -> Curve {
        let rho: Vec<f64> = (0..n)
            .map(|k| from + (to - from) * k as f64 / (n - 1) as f64)
            .collect();
        let value = rho.iter().map(|&r| f(r)).collect();
        Curve::new(rho, value).unwrap()
    }

    #[test]
    fn interpolation_is_exact_on_a_line_and_undefined_outside() {
        let c = sampled(|r| 3.0 * r - 1.0, 0.5, 0.9, 5);
        for rho in [0.5, 0.55, 0.6, 0.73, 0.9] {
            assert!((c.at(rho).unwrap() - (3.0 * rho - 1.0)).abs() < 1e-14);
        }
        assert_eq!(c.at(0.49), None);
        assert_eq!(c.at(0.91), None);
        // A run to 0.95 that ends at 0.9499999999999995 is read at 0.95.
        let d = Curve::new(vec![0.5, 0.9499999999999995], vec![1.0, 2.0]).unwrap();
        assert_eq!(d.at(0.95), Some(2.0));
        assert_eq!(d.at(0.95 + 1e-6), None);
    }

    #[test]
    fn a_scaled_curve_differs_by_its_factor_everywhere() {
        let reference = sampled(|r| r * r, 0.5, 0.95, 10);
        let other = sampled(|r| 1.05 * r * r, 0.45, 0.97, 23);
        for rho in [0.6, 0.7, 0.8, 0.85, 0.9, 0.95] {
            let d = relative_difference(&reference, &other, rho).unwrap();
            // Chords of a parabola: the interpolation error of ρ² between
            // samples 0.05 apart is at most 0.05²/8, relative 1e-3 here.
            assert!((d - 0.05).abs() < 2e-3, "rho {rho}: {d}");
        }
        assert_eq!(valid_to(&reference, &other, 0.6, 0.1), Some(0.95));
        assert_eq!(valid_to(&reference, &other, 0.6, 0.04), None);
    }

    /// `other = reference · (1 + 2(ρ − 0.6))` leaves 10 % at ρ = 0.65, and
    /// `1 − 2(ρ − 0.6)` by the lower side at the same density; linear `d`
    /// between samples makes the crossing exact.
    #[test]
    fn valid_to_finds_the_crossing_on_either_side() {
        let reference = sampled(|r| 2.0 + r, 0.5, 0.95, 91);
        for sign in [1.0, -1.0] {
            let other = sampled(
                |r| (2.0 + r) * (1.0 + sign * 2.0 * (r - 0.6)),
                0.5,
                0.95,
                91,
            );
            let v = valid_to(&reference, &other, 0.6, 0.1).unwrap();
            assert!((v - 0.65).abs() < 1e-9, "sign {sign}: {v}");
        }
    }

    #[test]
    fn bad_samples_are_refused_naming_the_sample() {
        let e = Curve::new(vec![0.5, 0.6, 0.6], vec![1.0, 2.0, 3.0]).unwrap_err();
        assert!(e.0.contains("sample 2: rho 0.6"), "{e}");
        let e = Curve::new(vec![0.5, 0.6], vec![1.0, f64::NAN]).unwrap_err();
        assert!(e.0.contains("sample 1"), "{e}");
        assert!(Curve::new(vec![0.5], vec![1.0]).is_err());
    }

    #[test]
    fn a_csv_column_is_read_by_name_and_bad_fields_are_named() {
        let text = "rho,F_wall_over_K2R2,contacts\n0.5,1.0,3\n0.6,2.0,4\n0.7,4.0,5\n";
        let c = Curve::from_csv(text, "F_wall_over_K2R2", "curve.csv").unwrap();
        assert!((c.at(0.65).unwrap() - 3.0).abs() < 1e-12);
        let e = Curve::from_csv(text, "h_av_over_R", "curve.csv").unwrap_err();
        assert!(e.0.contains("curve.csv: no column \"h_av_over_R\""), "{e}");
        let bad = "rho,F_wall_over_K2R2\n0.5,1.0\n0.6,x\n";
        let e = Curve::from_csv(bad, "F_wall_over_K2R2", "run/curve.csv").unwrap_err();
        assert!(
            e.0.contains("run/curve.csv: line 3: column \"F_wall_over_K2R2\" is \"x\""),
            "{e}"
        );
    }
}
