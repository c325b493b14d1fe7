//! `densify mesh ...`: unit-cell meshes with gmsh, their checks and conversions.

use crate::files::create_parent_or_fail;
use crate::CliError;
use clap::{Args, Subcommand};
use densify_mesh::gmsh::{Gmsh, GmshError};
use densify_mesh::models::{self, MeshParams, ModelError};
use densify_mesh::msh::write_msh22;
use densify_mesh::quality::{self, QualityReport};
use densify_mesh::{inp, read_msh, refine, vtu, GroupDim, Level, Mesh, Model};
use std::path::{Path, PathBuf};

/// Smallest scaled Jacobian a generated mesh may have.
const MIN_SCALED_JACOBIAN: f64 = 0.1;

#[derive(Subcommand)]
pub enum MeshCmd {
    /// Mesh the eighth sphere x, y, z >= 0 (groups sym_x sym_y sym_z surface volume) with gmsh.
    ///
    /// Example: densify mesh eighth-sphere -o m.msh --level fine
    EighthSphere(GenerateArgs),
    /// Mesh the whole sphere (groups surface volume) with gmsh.
    Sphere(GenerateArgs),
    /// Print counts, groups, bounding box, scaled Jacobian and the volume and
    /// area errors against the exact (eighth) sphere when recognised.
    Info {
        /// An MSH 4.1 (ASCII or binary) or 2.2 (ASCII) file.
        file: PathBuf,
    },
    /// Convert an MSH file to VTU (ParaView) or INP (ABAQUS/CalculiX), by the
    /// output's extension.
    Convert { input: PathBuf, output: PathBuf },
    /// Refine a mesh uniformly (each TET10 into 8, each TRI6 into 4, on the
    /// mesh's quadratic geometry) into MSH 2.2 ASCII: a nested family for a
    /// convergence study. An (eighth) sphere's `surface` nodes are moved onto
    /// the sphere after each refinement. Nothing is written if the refined
    /// mesh fails the quality check.
    ///
    /// Example: densify mesh refine fem_models/meshes/eighth_sphere_default.msh -o fine2.msh
    Refine {
        input: PathBuf,
        /// Output MSH 2.2 file.
        #[arg(short, long)]
        output: PathBuf,
        /// Number of refinements, 1 to 4 (the element size halves each time).
        #[arg(long, default_value_t = 1)]
        times: usize,
    },
    /// Regenerate the committed meshes and manifest of fem_models/meshes/.
    Regenerate {
        /// Write them here instead.
        #[arg(long)]
        dir: Option<PathBuf>,
    },
}

#[derive(Args)]
pub struct GenerateArgs {
    /// Output MSH 4.1 file.
    #[arg(short, long)]
    output: PathBuf,
    /// Refinement level: coarse, default or fine.
    #[arg(long, default_value = "default", value_parser = parse_level)]
    level: Level,
    /// Sphere radius, mm.
    #[arg(long, default_value_t = 5.0)]
    radius: f64,
    /// Element size on the sphere, mm (default: the template's, proportional to R).
    #[arg(long)]
    size_surface: Option<f64>,
    /// Element size at the centre, mm (default: the template's).
    #[arg(long)]
    size_core: Option<f64>,
    /// Write binary MSH instead of ASCII.
    #[arg(long)]
    binary: bool,
}

fn parse_level(s: &str) -> Result<Level, String> {
    s.parse()
}

pub fn run(cmd: MeshCmd) -> Result<(), CliError> {
    match cmd {
        MeshCmd::EighthSphere(a) => generate(Model::EighthSphere, &a),
        MeshCmd::Sphere(a) => generate(Model::Sphere, &a),
        MeshCmd::Info { file } => info(&file),
        MeshCmd::Convert { input, output } => convert(&input, &output),
        MeshCmd::Refine {
            input,
            output,
            times,
        } => refine(&input, &output, times),
        MeshCmd::Regenerate { dir } => regenerate(dir),
    }
}

/// Gmsh missing, too old or misconfigured is bad input (exit 2); a failed
/// or timed-out run is a failed computation (exit 1).
fn gmsh_error(e: GmshError) -> CliError {
    match e {
        GmshError::NotFound(_)
        | GmshError::NotRunnable { .. }
        | GmshError::TooOld { .. }
        | GmshError::Spawn { .. } => CliError::input(e),
        GmshError::Failed { .. } | GmshError::Timeout { .. } => CliError::failed(e),
    }
}

fn model_error(e: ModelError) -> CliError {
    match e {
        ModelError::Gmsh(g) => gmsh_error(g),
        ModelError::Msh(m) => CliError::input(m),
        e @ ModelError::Io { .. } => CliError::failed(e),
    }
}

fn positive(name: &str, v: Option<f64>) -> Result<(), CliError> {
    match v {
        Some(x) if !(x > 0.0 && x.is_finite()) => {
            Err(CliError::Input(format!("--{name} = {x}: must be > 0")))
        }
        _ => Ok(()),
    }
}

fn generate(model: Model, a: &GenerateArgs) -> Result<(), CliError> {
    positive("radius", Some(a.radius))?;
    positive("size-surface", a.size_surface)?;
    positive("size-core", a.size_core)?;
    let params = MeshParams {
        radius: a.radius,
        level: a.level,
        size_surface: a.size_surface,
        size_core: a.size_core,
    };
    let gmsh = Gmsh::locate().map_err(gmsh_error)?;
    create_parent_or_fail(&a.output)?;
    let run = models::generate(&gmsh, model, &params, &a.output, a.binary).map_err(gmsh_error)?;
    let mesh = read_msh(&a.output).map_err(CliError::failed)?;
    println!(
        "{}: {} {} mesh, R = {} mm, gmsh {} in {:.2} s",
        a.output.display(),
        a.level.name(),
        model.name(),
        a.radius,
        gmsh.version(),
        run.wall.as_secs_f64()
    );
    let report = quality::check(&mesh);
    print_report(&mesh, &report);
    report
        .validate(MIN_SCALED_JACOBIAN)
        .map_err(CliError::failed)
}

fn info(file: &Path) -> Result<(), CliError> {
    let mesh = read_msh(file).map_err(CliError::input)?;
    println!("{}", file.display());
    print_report(&mesh, &quality::check(&mesh));
    Ok(())
}

/// Counts, groups, bounding box, quality and the errors against the exact
/// geometry when [`Model::recognise`] identifies it.
fn print_report(mesh: &Mesh, r: &QualityReport) {
    println!("  {} nodes, {} TET10, {} TRI6", r.nodes, r.tets, r.tris);
    for (name, g) in &mesh.groups {
        let (kind, measure) = match g.dim {
            GroupDim::Surface => (
                "TRI6",
                format!("area {:.6} mm^2", r.areas.get(name).copied().unwrap_or(0.0)),
            ),
            GroupDim::Volume => ("TET10", String::new()),
        };
        println!(
            "  group {name} (tag {}): {} {kind} {measure}",
            g.tag,
            g.elements.len()
        );
    }
    let (lo, hi) = r.bbox;
    println!(
        "  bounding box [{:.6}, {:.6}] x [{:.6}, {:.6}] x [{:.6}, {:.6}] mm",
        lo[0], hi[0], lo[1], hi[1], lo[2], hi[2]
    );
    let (sj_min, sj_max) = r.scaled_jacobian_range();
    let worst = r
        .worst_element()
        .map_or(String::new(), |e| format!(" (worst: element {e})"));
    println!(
        "  scaled Jacobian {sj_min:.4} .. {sj_max:.4}{worst}, {} inverted",
        r.inverted.len()
    );
    println!("  volume {:.6} mm^3", r.volume);
    if let Some((model, radius)) = Model::recognise(mesh) {
        let e = r.errors(model, radius);
        let planes = e
            .plane_area
            .map_or(String::new(), |p| format!(", symmetry planes {p:+.3e}"));
        println!(
            "  as {} of R = {radius:.6}: relative error volume {:+.3e}, sphere area {:+.3e}{planes}",
            model.name(),
            e.volume,
            e.sphere_area
        );
    }
}

fn convert(input: &Path, output: &Path) -> Result<(), CliError> {
    let ext = output.extension().and_then(|e| e.to_str()).unwrap_or("");
    if !matches!(ext, "vtu" | "inp") {
        let msg = format!(
            "{}: output extension `{ext}` is not vtu or inp",
            output.display()
        );
        return Err(CliError::Input(msg));
    }
    let mesh = read_msh(input).map_err(CliError::input)?;
    create_parent_or_fail(output)?;
    match ext {
        "vtu" => vtu::write_vtu(output, &mesh, &[], &[]).map_err(CliError::failed)?,
        _ => inp::write_inp(output, &mesh).map_err(CliError::failed)?,
    }
    println!(
        "{}: {} nodes, {} TET10",
        output.display(),
        mesh.nodes.len(),
        mesh.tets.len()
    );
    Ok(())
}

/// Most refinements `densify mesh refine` makes at once (each multiplies the
/// element count by 8).
const MAX_REFINEMENTS: usize = 4;

fn refine(input: &Path, output: &Path, times: usize) -> Result<(), CliError> {
    if !(1..=MAX_REFINEMENTS).contains(&times) {
        return Err(CliError::Input(format!(
            "--times = {times}: must be 1 to {MAX_REFINEMENTS} (each refinement multiplies the elements by 8)"
        )));
    }
    let mut mesh = read_msh(input).map_err(CliError::input)?;
    let sphere = sphere_radius(&mesh);
    for _ in 0..times {
        mesh = refine::refine(&mesh).map_err(CliError::input)?;
        if let Some(r) = sphere {
            refine::snap_to_sphere(&mut mesh, "surface", r).map_err(CliError::failed)?;
        }
    }
    let report = quality::check(&mesh);
    let snapped = sphere.map_or(String::new(), |r| {
        format!(", surface on the sphere of R = {r:.6}")
    });
    println!(
        "{}: {} refined {times} time(s){snapped}",
        output.display(),
        input.display()
    );
    print_report(&mesh, &report);
    report
        .validate(MIN_SCALED_JACOBIAN)
        .map_err(CliError::failed)?;
    create_parent_or_fail(output)?;
    write_msh22(output, &mesh).map_err(CliError::failed)
}

/// The radius of a mesh [`Model::recognise`] takes for an (eighth) sphere
/// whose `surface` nodes already lie on that sphere (within 1e-3 R), so that
/// refinement may move its new surface nodes onto it; `None` otherwise.
fn sphere_radius(mesh: &Mesh) -> Option<f64> {
    let (_, r) = Model::recognise(mesh)?;
    let nodes = mesh.surface_nodes("surface").ok()?;
    nodes
        .iter()
        .all(|&k| {
            let d = mesh.nodes[k].iter().map(|c| c * c).sum::<f64>().sqrt();
            (d - r).abs() <= 1e-3 * r
        })
        .then_some(r)
}

fn regenerate(dir: Option<PathBuf>) -> Result<(), CliError> {
    let gmsh = Gmsh::locate().map_err(gmsh_error)?;
    let dir = dir.unwrap_or_else(|| models::fem_models_dir().join("meshes"));
    let manifest = models::regenerate(&gmsh, &dir).map_err(model_error)?;
    println!("{}: gmsh {}", dir.display(), manifest.gmsh_version);
    for m in &manifest.meshes {
        println!(
            "  {}: {} nodes, {} TET10, {:.2} s",
            m.file, m.nodes, m.tets, m.gmsh_seconds
        );
    }
    Ok(())
}
