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
//! * [`valid_range`]: the first density interval `[ρ_in, ρ_out]` from
//!   `ρ_from` on which `|d| ≤ w`; `ρ_out` is the "valid to ρ" of the
//!   Fig. 12 check, the density where the law leaves the band for the
//!   first time once in it. Near jamming the wall forces are small and a
//!   law may start outside the band and enter it (docs/design.md §11), so
//!   the scan reports where it entered rather than finding it valid
//!   nowhere:
//!   1. take the reference's samples `ρ_k ≥ ρ_from` inside both curves'
//!      ranges, with `ρ_from` itself first;
//!   2. `ρ_in`: `ρ_from` if `|d(ρ_from)| ≤ w`, else the density where `|d|`
//!      comes down to `w` between the last sample outside and the first
//!      inside (linear interpolation of `d`); no sample inside: `None`;
//!   3. `ρ_out`: from there, at the first sample with `|d(ρ_k)| > w`, the
//!      density where `|d|` reaches `w` between `ρ_{k−1}` and `ρ_k`, by
//!      the side it leaves by;
//!   4. if no sample leaves the band, `ρ_out` is the last density of
//!      step 1.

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
            let (r, v) = (field(ir, "rho")?, field(iv, column)?);
            let at_line = |why: String| CurveError(format!("{file}: line {}: {why}", number + 1));
            if !r.is_finite() || !v.is_finite() {
                return Err(at_line(format!(
                    "rho {r}, column {column:?} {v}: not finite"
                )));
            }
            if let Some(&last) = rho.last() {
                if r <= last {
                    return Err(at_line(format!(
                        "rho {r} does not exceed the previous line's {last}"
                    )));
                }
            }
            rho.push(r);
            value.push(v);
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

/// The `curve.csv` column of the wall force `F_wall/(K2 R̄²)`.
pub const FORCE_COLUMN: &str = "F_wall_over_K2R2";
/// The `curve.csv` column of the largest approach `h_max/R`.
pub const H_MAX_COLUMN: &str = "h_max_over_R";
/// The `curve.csv` column of the mean approach `h_av/R`.
pub const H_AV_COLUMN: &str = "h_av_over_R";

/// The three curves of one `curve.csv` (DEM or MDEM) the Fig. 12 check
/// reads: the wall force (Fig. 12a), the largest and the mean approach
/// (Fig. 12b and the overlaps the paper quotes at ρ 0.85).
#[derive(Debug, Clone, PartialEq)]
pub struct CurveSet {
    pub force: Curve,
    pub h_max: Curve,
    pub h_av: Curve,
}

impl CurveSet {
    /// The columns [`FORCE_COLUMN`], [`H_MAX_COLUMN`] and [`H_AV_COLUMN`]
    /// of a `curve.csv` text ([`Curve::from_csv`]; errors name `file`).
    pub fn from_csv(text: &str, file: &str) -> Result<Self, CurveError> {
        let curve = |column| Curve::from_csv(text, column, file);
        Ok(Self {
            force: curve(FORCE_COLUMN)?,
            h_max: curve(H_MAX_COLUMN)?,
            h_av: curve(H_AV_COLUMN)?,
        })
    }

    /// `[F_wall/(K2R²), h_max/R, h_av/R]` at `rho`; `None` where a curve
    /// does not reach it.
    pub fn at(&self, rho: f64) -> Option<[f64; 3]> {
        Some([self.force.at(rho)?, self.h_max.at(rho)?, self.h_av.at(rho)?])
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

/// The first interval `[ρ_in, ρ_out]` from `from` on which `other` stays
/// within the relative difference `within` of `reference` (module docs,
/// steps 1–4); `Ok(None)` if it never comes within. The scan cannot run,
/// and says why, when `from` lies outside either curve or the reference
/// is zero at one of its densities.
pub fn valid_range(
    reference: &Curve,
    other: &Curve,
    from: f64,
    within: f64,
) -> Result<Option<(f64, f64)>, CurveError> {
    for (name, c) in [("reference", reference), ("other", other)] {
        let (lo, hi) = c.range();
        if c.at(from).is_none() {
            return Err(CurveError(format!(
                "the scan starts at rho {from}, outside the {name} curve's rho {lo:.4}–{hi:.4}"
            )));
        }
    }
    let top = reference.range().1.min(other.range().1);
    let mut samples = vec![from];
    samples.extend(
        reference
            .rho
            .iter()
            .copied()
            .filter(|&r| r > from && r <= top + END_TOLERANCE),
    );
    let d = samples
        .iter()
        .map(|&r| {
            relative_difference(reference, other, r)
                .ok_or_else(|| CurveError(format!("the reference curve is zero at rho {r}")))
        })
        .collect::<Result<Vec<f64>, _>>()?;
    // Where d, linear between samples k − 1 and k, reaches ±within by the
    // side of `toward` (the sample outside the band).
    let crossing = |k: usize, toward: f64| {
        let target = within.copysign(toward);
        let t = (target - d[k - 1]) / (d[k] - d[k - 1]);
        samples[k - 1] + t * (samples[k] - samples[k - 1])
    };
    let Some(first_in) = d.iter().position(|x| x.abs() <= within) else {
        return Ok(None);
    };
    let rho_in = if first_in == 0 {
        from
    } else {
        crossing(first_in, d[first_in - 1])
    };
    let rho_out = match (first_in + 1..d.len()).find(|&k| d[k].abs() > within) {
        Some(k) => crossing(k, d[k]),
        None => *samples.last().expect("from is a sample"),
    };
    Ok(Some((rho_in, rho_out)))
}

/// A curve against a reference ([`agreement`]): `d(ρ)` at each density
/// asked for (`None` outside either curve), the [`valid_range`] (`None`:
/// never within), and whether the law stayed within to the end of both
/// curves (to [`END_TOLERANCE`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Agreement {
    pub rel_diff: Vec<Option<f64>>,
    /// `[ρ_in, ρ_out]` of [`valid_range`].
    pub valid: Option<(f64, f64)>,
    pub to_the_end: bool,
}

impl Agreement {
    /// "Valid to ρ": where the law leaves the band (`ρ_out`).
    pub fn valid_to(&self) -> Option<f64> {
        self.valid.map(|v| v.1)
    }

    /// Where the scan found the law within the band first (`ρ_in`).
    pub fn valid_from(&self) -> Option<f64> {
        self.valid.map(|v| v.0)
    }
}

/// [`relative_difference`] at each of `at`, and [`valid_range`] from `from`
/// within `within`: the table row of one law in the Fig. 12 check.
pub fn agreement(
    reference: &Curve,
    other: &Curve,
    at: &[f64],
    from: f64,
    within: f64,
) -> Result<Agreement, CurveError> {
    let valid = valid_range(reference, other, from, within)?;
    let top = reference.range().1.min(other.range().1);
    Ok(Agreement {
        rel_diff: at
            .iter()
            .map(|&rho| relative_difference(reference, other, rho))
            .collect(),
        to_the_end: valid.is_some_and(|v| (v.1 - top).abs() <= END_TOLERANCE),
        valid,
    })
}

/// The mean, smallest and largest of `values` (over the seeds of a
/// validation); NaN for none.
pub fn mean_min_max(values: &[f64]) -> (f64, f64, f64) {
    let mean = values.iter().sum::<f64>() / values.len() as f64;
    let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if values.is_empty() {
        (f64::NAN, f64::NAN, f64::NAN)
    } else {
        (mean, lo, hi)
    }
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

    /// A curve set reads its three columns wherever they stand in the
    /// header, interpolates each, and names the file and a missing column.
    #[test]
    fn a_curve_set_reads_the_three_columns_of_a_curve_file() {
        let text = "h_av_over_R,rho,contacts,h_max_over_R,F_wall_over_K2R2\n\
                    0.1,0.6,10,0.3,2.0\n\
                    0.2,0.8,12,0.5,6.0\n";
        let set = CurveSet::from_csv(text, "run/curve.csv").unwrap();
        let v = set.at(0.7).unwrap();
        for (got, want) in v.iter().zip([4.0, 0.4, 0.15]) {
            assert!((got - want).abs() < 1e-12, "{v:?}");
        }
        assert_eq!(set.at(0.85), None);
        let e = CurveSet::from_csv("rho,F_wall_over_K2R2\n0.6,1\n0.7,2\n", "a.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("a.csv") && e.contains("h_max_over_R"), "{e}");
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
        assert_eq!(
            valid_range(&reference, &other, 0.6, 0.1),
            Ok(Some((0.6, 0.95)))
        );
        assert_eq!(valid_range(&reference, &other, 0.6, 0.04), Ok(None));
    }

    /// `other = reference · (1 + 2(ρ − 0.6))` leaves 10 % at ρ = 0.65, and
    /// `1 − 2(ρ − 0.6)` by the lower side at the same density; linear `d`
    /// between samples makes the crossing exact.
    #[test]
    fn valid_range_finds_the_crossing_on_either_side() {
        let reference = sampled(|r| 2.0 + r, 0.5, 0.95, 91);
        for sign in [1.0, -1.0] {
            let other = sampled(
                |r| (2.0 + r) * (1.0 + sign * 2.0 * (r - 0.6)),
                0.5,
                0.95,
                91,
            );
            let (a, b) = valid_range(&reference, &other, 0.6, 0.1).unwrap().unwrap();
            assert!(a == 0.6 && (b - 0.65).abs() < 1e-9, "sign {sign}: {a} {b}");
        }
    }

    /// `other = reference · (1 + 2(0.7 − ρ))` starts 20 % high at ρ 0.6,
    /// comes within 10 % at ρ 0.65, crosses 0 at 0.7 and leaves by the
    /// lower side at 0.75; one that also starts outside and never comes in
    /// is valid nowhere.
    #[test]
    fn a_law_outside_at_the_start_is_valid_from_where_it_enters() {
        let reference = sampled(|r| 2.0 + r, 0.5, 0.95, 91);
        let through = sampled(|r| (2.0 + r) * (1.0 + 2.0 * (0.7 - r)), 0.5, 0.95, 91);
        let (a, b) = valid_range(&reference, &through, 0.6, 0.1)
            .unwrap()
            .unwrap();
        assert!(
            (a - 0.65).abs() < 1e-9 && (b - 0.75).abs() < 1e-9,
            "{a} {b}"
        );
        let far = sampled(|r| 1.5 * (2.0 + r), 0.5, 0.95, 91);
        assert_eq!(valid_range(&reference, &far, 0.6, 0.1), Ok(None));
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
        let repeated = "rho,F_wall_over_K2R2\n0.5,1.0\n\n0.6,2.0\n0.6,3.0\n";
        let e = Curve::from_csv(repeated, "F_wall_over_K2R2", "c.csv").unwrap_err();
        assert!(
            e.0.contains("c.csv: line 5: rho 0.6 does not exceed the previous line's 0.6"),
            "{e}"
        );
        let nan = "rho,F_wall_over_K2R2\n0.5,1.0\n0.6,NaN\n";
        let e = Curve::from_csv(nan, "F_wall_over_K2R2", "c.csv").unwrap_err();
        assert!(
            e.0.contains("c.csv: line 3:") && e.0.contains("not finite"),
            "{e}"
        );
        let bad = "rho,F_wall_over_K2R2\n0.5,1.0\n0.6,x\n";
        let e = Curve::from_csv(bad, "F_wall_over_K2R2", "run/curve.csv").unwrap_err();
        assert!(
            e.0.contains("run/curve.csv: line 3: column \"F_wall_over_K2R2\" is \"x\""),
            "{e}"
        );
    }

    /// A law 5 % low to ρ 0.8 and then 1 % lower per 0.01: the table's
    /// differences, a crossing of −10 % at ρ 0.85, and a law that stays
    /// within to the end of both curves.
    #[test]
    fn agreement_is_the_table_row_of_a_law() {
        let rho: Vec<f64> = (0..=40).map(|k| 0.6 + 0.01 * k as f64).collect();
        let mdem = Curve::new(rho.clone(), rho.iter().map(|r| 10.0 * r).collect()).unwrap();
        let low = |r: f64| 0.95 - (r - 0.8).max(0.0);
        let dem = Curve::new(
            rho.clone(),
            rho.iter().map(|&r| 10.0 * r * low(r)).collect(),
        )
        .unwrap();
        let a = agreement(&mdem, &dem, &[0.7, 0.9, 1.5], 0.6, 0.1).unwrap();
        assert!((a.rel_diff[0].unwrap() + 0.05).abs() < 1e-12);
        assert!((a.rel_diff[1].unwrap() + 0.15).abs() < 1e-9);
        assert_eq!(a.rel_diff[2], None);
        assert!((a.valid_to().unwrap() - 0.85).abs() < 1e-9, "{:?}", a.valid);
        assert_eq!(a.valid_from(), Some(0.6));
        assert!(!a.to_the_end);
        let close = agreement(&mdem, &mdem, &[0.7], 0.6, 0.1).unwrap();
        assert_eq!(close.rel_diff, [Some(0.0)]);
        assert!(close.to_the_end && close.valid == Some((0.6, 1.0)));
    }

    /// A DEM that ends a rounding error short of the MDEM's last density
    /// (0.9499999999999995 against 0.95) still holds to the end; a scan
    /// that starts outside a curve, or meets a zero reference, says so.
    #[test]
    fn the_scan_reads_the_curves_to_their_ends_and_names_what_stops_it() {
        let rho: Vec<f64> = (0..=7).map(|k| 0.6 + 0.05 * k as f64).collect();
        let mdem = Curve::new(rho.clone(), rho.iter().map(|r| 10.0 * r).collect()).unwrap();
        let mut short = rho.clone();
        *short.last_mut().unwrap() = 0.9499999999999995;
        let dem = Curve::new(short, rho.iter().map(|r| 10.2 * r).collect()).unwrap();
        let a = agreement(&mdem, &dem, &[0.95], 0.6, 0.1).unwrap();
        assert!(a.to_the_end, "{a:?}");
        assert!((a.valid_to().unwrap() - 0.95).abs() < 1e-9, "{a:?}");
        assert!((a.rel_diff[0].unwrap() - 0.02).abs() < 1e-9);
        let e = valid_range(&mdem, &dem, 0.55, 0.1).unwrap_err().to_string();
        assert!(e.contains("rho 0.55") && e.contains("reference"), "{e}");
        let late = Curve::new(vec![0.7, 0.9], vec![7.0, 9.0]).unwrap();
        let e = valid_range(&mdem, &late, 0.6, 0.1).unwrap_err().to_string();
        assert!(e.contains("other curve's rho 0.7000"), "{e}");
        let values = (0..rho.len()).map(|k| if k == 2 { 0.0 } else { 1.0 });
        let zero = Curve::new(rho.clone(), values.collect()).unwrap();
        let e = valid_range(&zero, &dem, 0.6, 0.1).unwrap_err().to_string();
        assert!(e.contains("zero at rho 0.7"), "{e}");
    }

    #[test]
    fn mean_min_max_of_a_few_values() {
        assert_eq!(mean_min_max(&[1.0, -2.0, 4.0]), (1.0, -2.0, 4.0));
        assert!(mean_min_max(&[]).0.is_nan());
    }
}
