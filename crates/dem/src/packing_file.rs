//! The packing file: spheres (centres, radii), their box and the boundary
//! kind, as text that another run (DEM here, the MDEM later) or another
//! tool reads back bit for bit.
//!
//! # Format (`densify-packing 1`)
//! A CSV file with a commented header:
//!
//! ```text
//! # densify packing: one sphere per row, lengths in mm
//! # format = densify-packing 1
//! # boundary = walls
//! # lo = 0 0 0
//! # hi = 1.2345 1.2345 1.2345
//! # spheres = 2
//! x,y,z,radius
//! 0.31,0.42,0.5,0.19
//! 0.9,0.8,0.7,0.2
//! ```
//!
//! 1. Lines are read with surrounding whitespace removed; empty lines are
//!    skipped.
//! 2. A line starting with `#` is a comment, or a *field* when the text after
//!    the `#` reads `key = value` with `key` a word of lower-case letters,
//!    digits and `_`. The fields:
//!    - `format` (required): `densify-packing 1`;
//!    - `boundary` (required): `walls` (six rigid walls on the box faces) or
//!      `periodic` (the box is the periodic cell);
//!    - `lo`, `hi` (required): the box corners, three numbers each separated
//!      by spaces, with `lo < hi` on every axis;
//!    - `spheres` (optional, always written): the number of sphere rows, so a
//!      file cut at a line boundary is detected.
//!
//!    Any other key, or a key given twice, is an error.
//! 3. The first other line is the column header `x,y,z,radius`; every line
//!    after it is one sphere, four comma-separated numbers. Sphere `k` is the
//!    `k`-th row (from 0): the index of the sphere in `contacts.csv` and in
//!    the VTK states.
//! 4. Every number is finite; every radius is positive; every centre lies in
//!    the box: `lo ≤ x ≤ hi` with walls (a sphere may overlap a wall, as in a
//!    jammed start), `lo ≤ x < hi` in a periodic cell (write the image of the
//!    centre in the cell, [`crate::Domain::wrap`]).
//!
//! Numbers are written in Rust's shortest round-trip form (`{}`), so reading
//! a written file gives the same `f64` bits; any decimal or exponent form is
//! read. An error names the file, the line, the field (or the sphere and its
//! column) and the value.
//!
//! # Why CSV with a commented header
//! One sphere per line scales to 10⁵ spheres and is read by any CSV tool as
//! it is (`pandas.read_csv(path, comment="#")`, ParaView's CSV reader, a
//! spreadsheet), while the few box fields stay in `#` lines that those tools
//! skip. The reader is strict all the same (unknown or repeated fields, a bad
//! header, a wrong count, a sphere outside the box are errors), which is the
//! validation a TOML schema would have given.

use crate::{BoundaryKind, Domain, Packing, Vec3};
use std::fmt;
use std::path::Path;

/// The `format` field this module reads and writes.
pub const FORMAT: &str = "densify-packing 1";

/// The column header of the sphere rows.
pub const COLUMNS: &str = "x,y,z,radius";

const FIELDS: [&str; 5] = ["format", "boundary", "lo", "hi", "spheres"];
const AXES: [&str; 3] = ["x", "y", "z"];

/// A packing file that cannot be read or written: the file, the line (when
/// there is one) and what is wrong, naming the field and the value.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PackingFileError {
    pub file: String,
    pub line: Option<usize>,
    pub message: String,
}

impl fmt::Display for PackingFileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(l) => write!(f, "{}: line {l}: {}", self.file, self.message),
            None => write!(f, "{}: {}", self.file, self.message),
        }
    }
}

impl std::error::Error for PackingFileError {}

/// The text of `packing` in the format of the module docs, after checking
/// that it can be read back (rule 4; `file` names it in the error).
pub fn to_text(packing: &Packing, file: &str) -> Result<String, PackingFileError> {
    let err = |message: String| PackingFileError {
        file: file.to_string(),
        line: None,
        message,
    };
    let d = &packing.domain;
    check_box(d.lo, d.hi).map_err(|(field, m)| err(format!("box {field}: {m}")))?;
    if packing.radii.len() != packing.positions.len() {
        return Err(err(format!(
            "{} centres but {} radii",
            packing.positions.len(),
            packing.radii.len()
        )));
    }
    if packing.is_empty() {
        return Err(err("no spheres".into()));
    }
    let mut s = String::new();
    s.push_str("# densify packing: one sphere per row, lengths in mm\n");
    s.push_str(&format!(
        "# {} spheres, packing density {:.6} (sum of sphere volumes / box volume)\n",
        packing.len(),
        packing.density()
    ));
    s.push_str(&format!("# format = {FORMAT}\n"));
    s.push_str(&format!("# boundary = {}\n", d.kind));
    s.push_str(&format!("# lo = {} {} {}\n", d.lo[0], d.lo[1], d.lo[2]));
    s.push_str(&format!("# hi = {} {} {}\n", d.hi[0], d.hi[1], d.hi[2]));
    s.push_str(&format!("# spheres = {}\n", packing.len()));
    s.push_str(COLUMNS);
    s.push('\n');
    for (k, (x, &r)) in packing.positions.iter().zip(&packing.radii).enumerate() {
        check_sphere(d, *x, r).map_err(|m| err(format!("sphere {k}: {m}")))?;
        s.push_str(&format!("{},{},{},{}\n", x[0], x[1], x[2], r));
    }
    Ok(s)
}

/// Write `packing` to `path` (creating its folder).
pub fn write(path: &Path, packing: &Packing) -> Result<(), PackingFileError> {
    let file = path.display().to_string();
    let text = to_text(packing, &file)?;
    let io = |e: std::io::Error| PackingFileError {
        file: file.clone(),
        line: None,
        message: e.to_string(),
    };
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(io)?;
    }
    std::fs::write(path, text).map_err(io)
}

/// Read the packing file at `path`.
pub fn read(path: &Path) -> Result<Packing, PackingFileError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| PackingFileError {
        file: file.clone(),
        line: None,
        message: e.to_string(),
    })?;
    from_text(&text, &file)
}

/// A field line that was read: its line number and value.
type Field<'a> = Option<(usize, &'a str)>;

/// Parse the text of a packing file (`file` names it in the errors).
pub fn from_text<'a>(text: &'a str, file: &str) -> Result<Packing, PackingFileError> {
    let err = |line: Option<usize>, message: String| PackingFileError {
        file: file.to_string(),
        line,
        message,
    };
    let mut fields: [Field; 5] = [None; 5];
    let mut header: Option<usize> = None;
    let mut rows: Vec<(usize, &str)> = Vec::new();
    for (k, raw) in text.lines().enumerate() {
        let (n, line) = (k + 1, raw.trim());
        if line.is_empty() {
            continue;
        }
        if let Some(comment) = line.strip_prefix('#') {
            let Some((key, value)) = as_field(comment) else {
                continue;
            };
            let Some(slot) = FIELDS.iter().position(|&f| f == key) else {
                return Err(err(
                    Some(n),
                    format!(
                        "unknown field `{key}` = `{value}` (known: {})",
                        FIELDS.join(", ")
                    ),
                ));
            };
            if let Some((first, _)) = fields[slot] {
                return Err(err(
                    Some(n),
                    format!("field `{key}` given twice (first on line {first})"),
                ));
            }
            fields[slot] = Some((n, value));
        } else if header.is_none() {
            let columns: Vec<&str> = line.split(',').map(str::trim).collect();
            if columns.join(",") != COLUMNS {
                return Err(err(
                    Some(n),
                    format!("column header `{line}`: expected `{COLUMNS}`"),
                ));
            }
            header = Some(n);
        } else {
            rows.push((n, line));
        }
    }
    let [format, boundary, lo, hi, count] = fields;
    let required = |f: Field<'a>, name: &str, example: &str| -> Result<(usize, &'a str), _> {
        f.ok_or_else(|| {
            err(
                None,
                format!("missing field `{name}` (a line `# {name} = {example}`)"),
            )
        })
    };
    let (n, v) = required(format, "format", FORMAT)?;
    if v != FORMAT {
        return Err(err(
            Some(n),
            format!("field `format` = `{v}`: expected `{FORMAT}`"),
        ));
    }
    let (n, v) = required(boundary, "boundary", "walls")?;
    let kind: BoundaryKind = v
        .parse()
        .map_err(|e: String| err(Some(n), format!("field `boundary` = {e}")))?;
    let (n_lo, v) = required(lo, "lo", "0 0 0")?;
    let lo = triple(v).map_err(|m| err(Some(n_lo), format!("field `lo` = `{v}`: {m}")))?;
    let (n_hi, v_hi) = required(hi, "hi", "1 1 1")?;
    let hi = triple(v_hi).map_err(|m| err(Some(n_hi), format!("field `hi` = `{v_hi}`: {m}")))?;
    check_box(lo, hi)
        .map_err(|(axis, m)| err(Some(n_hi), format!("field `hi` = `{v_hi}`: {axis}: {m}")))?;
    let domain = Domain { kind, lo, hi };
    if header.is_none() {
        return Err(err(
            None,
            format!("no column header `{COLUMNS}` (and so no spheres)"),
        ));
    }
    if rows.is_empty() {
        return Err(err(None, format!("no sphere rows after `{COLUMNS}`")));
    }
    if let Some((n, v)) = count {
        let expected: usize = v.parse().map_err(|_| {
            err(
                Some(n),
                format!("field `spheres` = `{v}`: not a whole number"),
            )
        })?;
        if expected != rows.len() {
            return Err(err(
                Some(n),
                format!(
                    "field `spheres` = `{v}` but the file has {} sphere rows",
                    rows.len()
                ),
            ));
        }
    }
    let mut positions = Vec::with_capacity(rows.len());
    let mut radii = Vec::with_capacity(rows.len());
    for (k, &(n, line)) in rows.iter().enumerate() {
        let values: Vec<&str> = line.split(',').map(str::trim).collect();
        let names = ["x", "y", "z", "radius"];
        if values.len() < 4 {
            return Err(err(
                Some(n),
                format!(
                    "sphere {k}: missing `{}` (a row is {COLUMNS})",
                    names[values.len()]
                ),
            ));
        }
        if values.len() > 4 {
            return Err(err(
                Some(n),
                format!(
                    "sphere {k}: {} values `{line}`, expected 4 ({COLUMNS})",
                    values.len()
                ),
            ));
        }
        let mut v = [0.0; 4];
        for c in 0..4 {
            v[c] = number(values[c]).map_err(|m| {
                err(
                    Some(n),
                    format!("sphere {k}: {} = `{}`: {m}", names[c], values[c]),
                )
            })?;
        }
        let x = Vec3::new(v[0], v[1], v[2]);
        check_sphere(&domain, x, v[3]).map_err(|m| err(Some(n), format!("sphere {k}: {m}")))?;
        positions.push(x);
        radii.push(v[3]);
    }
    Ok(Packing {
        positions,
        radii,
        domain,
    })
}

/// `key = value` after a `#`, if the key is a field name (rule 2).
fn as_field(comment: &str) -> Option<(&str, &str)> {
    let (key, value) = comment.split_once('=')?;
    let key = key.trim();
    let word = !key.is_empty()
        && key
            .chars()
            .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_');
    word.then_some((key, value.trim()))
}

fn number(s: &str) -> Result<f64, &'static str> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err("not a finite number"),
        Err(_) => Err("not a number"),
    }
}

fn triple(s: &str) -> Result<Vec3, String> {
    let parts: Vec<&str> = s.split_whitespace().collect();
    if parts.len() != 3 {
        return Err(format!(
            "{} numbers, expected 3 separated by spaces",
            parts.len()
        ));
    }
    let mut v = Vec3::ZERO;
    for a in 0..3 {
        v[a] = number(parts[a]).map_err(|m| format!("{} = `{}`: {m}", AXES[a], parts[a]))?;
    }
    Ok(v)
}

/// Rule 2's box condition: finite corners with `lo < hi` on every axis.
fn check_box(lo: Vec3, hi: Vec3) -> Result<(), (&'static str, String)> {
    for a in 0..3 {
        if !(lo[a].is_finite() && hi[a].is_finite()) {
            return Err((
                AXES[a],
                format!("lo = {}, hi = {}: not finite", lo[a], hi[a]),
            ));
        }
        if hi[a] <= lo[a] {
            return Err((
                AXES[a],
                format!("hi = {} must exceed lo = {}", hi[a], lo[a]),
            ));
        }
    }
    Ok(())
}

/// Rule 4 for one sphere.
fn check_sphere(d: &Domain, x: Vec3, r: f64) -> Result<(), String> {
    if !(r.is_finite() && r > 0.0) {
        return Err(format!("radius = `{r}`: must be a positive number"));
    }
    for a in 0..3 {
        let v = x[a];
        if !v.is_finite() {
            return Err(format!("centre {} = {v}: not finite", AXES[a]));
        }
        let inside = if d.is_periodic() {
            d.lo[a] <= v && v < d.hi[a]
        } else {
            d.lo[a] <= v && v <= d.hi[a]
        };
        if !inside {
            let close = if d.is_periodic() { ")" } else { "]" };
            return Err(format!(
                "centre {} = {v} lies outside the box [{}, {}{close} ({} boundary)",
                AXES[a], d.lo[a], d.hi[a], d.kind
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{lattice, random_sequential, Lattice};

    fn bits(p: &Packing) -> Vec<u64> {
        let mut b: Vec<u64> = p
            .positions
            .iter()
            .flat_map(|x| x.0.map(f64::to_bits))
            .collect();
        b.extend(p.radii.iter().map(|r| r.to_bits()));
        b.extend(
            p.domain
                .lo
                .0
                .iter()
                .chain(&p.domain.hi.0)
                .map(|v| v.to_bits()),
        );
        b
    }

    #[test]
    fn write_then_read_is_bit_identical() {
        for boundary in [BoundaryKind::Walls, BoundaryKind::Periodic] {
            // Polydisperse radii and arbitrary digits; a centre on the wall,
            // and one pushed out of the periodic cell and wrapped back.
            let mut p = random_sequential(40, 0.19, 0.3, 0.2, boundary, 4).unwrap();
            p.positions[0][1] = 0.0;
            p.positions[1][0] = 1.0 / 3.0;
            if boundary == BoundaryKind::Periodic {
                p.positions[2][2] += 3.0 * p.domain.lengths()[2];
                p.wrap_into_domain();
            }
            let text = to_text(&p, "mem").unwrap();
            let q = from_text(&text, "mem").unwrap();
            assert_eq!(q.domain.kind, boundary);
            assert_eq!(bits(&p), bits(&q));
            assert_eq!(p, q);
            // And a tempdir file, its folder created on the way.
            let dir = tempfile::tempdir().unwrap();
            let path = dir.path().join("a/b/start_packing.csv");
            write(&path, &p).unwrap();
            assert_eq!(bits(&read(&path).unwrap()), bits(&p));
        }
    }

    #[test]
    fn extreme_values_round_trip() {
        let mut p = lattice(Lattice::Sc, 1.0, [2, 1, 1], BoundaryKind::Walls).unwrap();
        p.domain.lo = Vec3::new(-1e-300, -0.0, -7e20);
        p.positions[0] = Vec3::new(5e-324, 0.1 + 0.2, -6.999999999999999e20);
        p.radii[1] = f64::MIN_POSITIVE;
        let q = from_text(&to_text(&p, "mem").unwrap(), "mem").unwrap();
        assert_eq!(bits(&p), bits(&q));
        assert_eq!(q.domain.lo[1].to_bits(), (-0.0f64).to_bits());
    }

    /// A file another tool could have written: exponents, spaces, CRLF,
    /// comments anywhere and no `spheres` count.
    #[test]
    fn a_hand_written_file_is_read() {
        let text = "# from a script\r\n#format=densify-packing 1\n# boundary = periodic\n\
                    # lo = 0 0 0\n# hi = 2e0 2 2.0\n\n x , y , z , radius\n\
                    1.5, 0.5 ,1e-1, 2.5E-1\n# a note: between rows\n0,0,0,1\n";
        let p = from_text(text, "hand.csv").unwrap();
        assert_eq!(
            p.domain,
            Domain::periodic(Vec3::ZERO, Vec3::new(2.0, 2.0, 2.0))
        );
        assert_eq!(p.positions[0], Vec3::new(1.5, 0.5, 0.1));
        assert_eq!(p.radii, vec![0.25, 1.0]);
    }

    fn error(text: &str) -> String {
        from_text(text, "p.csv").unwrap_err().to_string()
    }

    const HEAD: &str =
        "# format = densify-packing 1\n# boundary = walls\n# lo = 0 0 0\n# hi = 1 1 1\n";

    #[test]
    fn errors_name_the_file_the_line_the_field_and_the_value() {
        let cases = [
            (format!("{HEAD}x,y,z,radius\n0.5,0.5,0.5\n"),
             "p.csv: line 6: sphere 0: missing `radius` (a row is x,y,z,radius)"),
            (format!("{HEAD}x,y,z,radius\n0.5,0.5,0.5,0.1\n0.5,0.5,0.5,-0.2\n"),
             "p.csv: line 7: sphere 1: radius = `-0.2`: must be a positive number"),
            (format!("{HEAD}x,y,z,radius\n0.5,1.5,0.5,0.1\n"),
             "p.csv: line 6: sphere 0: centre y = 1.5 lies outside the box [0, 1] (walls boundary)"),
            (format!("{HEAD}x,y,z,radius\n0.5,abc,0.5,0.1\n"),
             "p.csv: line 6: sphere 0: y = `abc`: not a number"),
            (format!("{HEAD}x,y,z,radius\n0.5,0.5,NaN,0.1\n"),
             "p.csv: line 6: sphere 0: z = `NaN`: not a finite number"),
            (format!("{HEAD}x,y,z,radius\n0.5,0.5,0.5,0.1,7\n"),
             "p.csv: line 6: sphere 0: 5 values `0.5,0.5,0.5,0.1,7`, expected 4 (x,y,z,radius)"),
            ("# format = densify-packing 1\n# boundary = walls\n# lo = 0 0 0\n# hi = 1 1 0\nx,y,z,radius\n".into(),
             "p.csv: line 4: field `hi` = `1 1 0`: z: hi = 0 must exceed lo = 0"),
            ("# format = densify-packing 1\n# boundary = walls\n# lo = 0 0\n# hi = 1 1 1\n".into(),
             "p.csv: line 3: field `lo` = `0 0`: 2 numbers, expected 3 separated by spaces"),
            (format!("{HEAD}# radius = 0.19\nx,y,z,radius\n"),
             "p.csv: line 5: unknown field `radius` = `0.19` (known: format, boundary, lo, hi, spheres)"),
            ("# format = densify-packing 1\n# boundary = walls\n# lo = 0 0 0\nx,y,z,radius\n".into(),
             "p.csv: missing field `hi` (a line `# hi = 1 1 1`)"),
            ("# format = densify-packing 1\n# boundary = cube\n".into(),
             "p.csv: line 2: field `boundary` = `cube`: expected walls or periodic"),
            ("# format = densify-packing 2\n".into(),
             "p.csv: line 1: field `format` = `densify-packing 2`: expected `densify-packing 1`"),
            (format!("{HEAD}# spheres = 2\nx,y,z,radius\n0.5,0.5,0.5,0.1\n"),
             "p.csv: line 5: field `spheres` = `2` but the file has 1 sphere rows"),
            (format!("{HEAD}# lo = 0 0 0\n"),
             "p.csv: line 5: field `lo` given twice (first on line 3)"),
            (format!("{HEAD}x,y,r\n"),
             "p.csv: line 5: column header `x,y,r`: expected `x,y,z,radius`"),
            (format!("{HEAD}x,y,z,radius\n"),
             "p.csv: no sphere rows after `x,y,z,radius`"),
        ];
        for (text, expected) in cases {
            assert_eq!(error(&text), expected, "{text}");
        }
    }

    #[test]
    fn a_periodic_centre_on_hi_is_refused() {
        let text = "# format = densify-packing 1\n# boundary = periodic\n# lo = 0 0 0\n\
                    # hi = 1 1 1\nx,y,z,radius\n1,0.5,0.5,0.1\n";
        assert_eq!(
            error(text),
            "p.csv: line 6: sphere 0: centre x = 1 lies outside the box [0, 1) (periodic boundary)"
        );
    }

    #[test]
    fn writing_checks_the_packing_and_names_the_sphere() {
        let mut p = lattice(Lattice::Sc, 1.0, [2, 1, 1], BoundaryKind::Periodic).unwrap();
        p.positions[1][0] = 4.5; // an image outside the cell, not wrapped
        let e = to_text(&p, "out.csv").unwrap_err().to_string();
        assert_eq!(
            e,
            "out.csv: sphere 1: centre x = 4.5 lies outside the box [0, 4) (periodic boundary)"
        );
        p.wrap_into_domain();
        assert_eq!(p.positions[1][0], 0.5);
        assert!(to_text(&p, "out.csv").is_ok());
        let e = read(Path::new("/nonexistent/p.csv")).unwrap_err();
        assert!(e.to_string().starts_with("/nonexistent/p.csv: "), "{e}");
    }
}
