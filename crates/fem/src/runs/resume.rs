//! What a resumed MDEM run must share with the run of its checkpoint, and
//! what its folder's `inputs.hash` says when it does not share everything
//! (docs/design.md §10, "Checkpoints and resume").

use super::mdem::mode_name;
use super::RunsError;
use crate::packing::PackingSettings;
use densify_dem::LoadMode;
use densify_mesh::models::Level;
use std::path::Path;

/// What a resumed run must share with the run of its checkpoint
/// (`Checkpoint::model`): the start packing file's (`out/start_packing.csv`)
/// and the material file's text, the mesh level, the load mode and the
/// packing settings.
pub fn run_identity(
    out: &Path,
    material: &Path,
    mesh: Level,
    mode: LoadMode,
    settings: &PackingSettings,
) -> Result<serde_json::Value, RunsError> {
    let read = |path: &Path| std::fs::read_to_string(path).map_err(|e| RunsError::io(path, e));
    Ok(serde_json::json!({
        "start_packing": read(&out.join("start_packing.csv"))?,
        "material": read(material)?,
        "mesh": mesh.name(),
        "mode": mode_name(mode),
        "settings": settings,
    }))
}

/// The packing settings a resume may change: the rotation ties (released
/// by `free_rotations`, never put back: [`check_identity`]) and the
/// regularisations that hold the spheres' rigid-body modes while Newton
/// converges (the drag and its relaxations, the translation shift, the
/// continuation, the tangent's stabilisation), whose effect on a result is
/// what a resume with other values measures (docs/design.md §10,
/// "Checkpoints and resume").
pub const RESUMABLE_SETTINGS: [&str; 6] = [
    "free_rotations",
    "drag",
    "drag_relaxations",
    "trust_length",
    "continuation",
    "stabilisation",
];

/// A checkpoint (at `path`) resumes only the run it was written by: the
/// first field of [`run_identity`] that differs is refused
/// ([`RunsError::Resume`], naming the file and, for the packing settings,
/// the setting), except the [`RESUMABLE_SETTINGS`]. A run with free
/// rotations is not resumed tied: its state breaks the ties, which would
/// snap it to another one.
pub fn check_identity(
    path: &Path,
    saved: &serde_json::Value,
    now: &serde_json::Value,
) -> Result<(), RunsError> {
    let refuse = |field: &str| RunsError::Resume {
        path: path.to_path_buf(),
        field: field.to_string(),
    };
    for field in ["start_packing", "material", "mesh", "mode"] {
        if saved.get(field) != now.get(field) {
            return Err(refuse(field));
        }
    }
    let free =
        |v: &serde_json::Value| v["settings"]["free_rotations"] == serde_json::Value::Bool(true);
    if free(saved) && !free(now) {
        return Err(refuse("settings.free_rotations"));
    }
    let settings = |v: &serde_json::Value| -> Option<serde_json::Map<String, serde_json::Value>> {
        let mut m = v.get("settings")?.as_object()?.clone();
        m.retain(|k, _| !RESUMABLE_SETTINGS.contains(&k.as_str()));
        Some(m)
    };
    match (settings(saved), settings(now)) {
        (Some(a), Some(b)) => {
            if let Some(k) = a.keys().chain(b.keys()).find(|k| a.get(*k) != b.get(*k)) {
                return Err(refuse(&format!("settings.{k}")));
            }
            Ok(())
        }
        _ => Err(refuse("settings")),
    }
}

/// The first word of a resumed run's `inputs.hash` when its states were
/// not all computed from one set of inputs; no
/// [`super::reuse::inputs_hash`] equals it.
pub const MIXED: &str = "mixed";

/// `inputs.hash`'s line for a run resumed from a folder whose
/// `inputs.hash` held `stored`: `key` when the earlier states were computed
/// from the same inputs (the stored hash is `key`'s), else [`MIXED`] in
/// place of the hash. A resume may change the regularisations
/// ([`RESUMABLE_SETTINGS`]) and the solver settings, which the hash covers;
/// the folder's states then mix two sets of inputs, and neither the cache
/// nor a later resume may take it for a run of either.
pub fn resumed_key(stored: Option<&str>, key: &str) -> String {
    let hash = |line: &str| line.split_whitespace().next().map(str::to_owned);
    match stored.and_then(hash) {
        Some(h) if Some(h.as_str()) == key.split_whitespace().next() => key.to_owned(),
        _ => match key.split_once(' ') {
            Some((_, exe)) => format!("{MIXED} {exe}"),
            None => MIXED.to_owned(),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn identity(settings: PackingSettings) -> serde_json::Value {
        serde_json::json!({
            "start_packing": "# packing",
            "material": "name = \"lead\"",
            "mesh": "coarse",
            "mode": "hydrostatic",
            "settings": settings,
        })
    }

    /// A resume may change the regularisations, not the contact model or
    /// anything else of the run; the refusal names the file and the field.
    #[test]
    fn a_resume_may_change_the_regularisations_only() {
        let path = std::path::Path::new("run/checkpoint.json");
        let base = PackingSettings::default();
        let saved = identity(base);
        let regularised = PackingSettings {
            drag: base.drag + 1e-4,
            drag_relaxations: base.drag_relaxations + 2,
            trust_length: base.trust_length + 1e-2,
            stabilisation: 2.0 * base.stabilisation,
            ..base
        };
        assert!(check_identity(path, &saved, &identity(regularised)).is_ok());
        let continued = PackingSettings {
            continuation: 1e-2,
            ..base
        };
        assert!(check_identity(path, &saved, &identity(continued)).is_ok());
        // Released, and never tied again.
        let released = PackingSettings {
            free_rotations: true,
            ..base
        };
        assert!(check_identity(path, &saved, &identity(released)).is_ok());
        let e = check_identity(path, &identity(released), &saved)
            .unwrap_err()
            .to_string();
        assert!(e.contains("model.settings.free_rotations"), "{e}");
        let stiffer = PackingSettings {
            penalty: 2.0 * base.penalty,
            ..base
        };
        let e = check_identity(path, &saved, &identity(stiffer))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("run/checkpoint.json") && e.contains("model.settings.penalty"),
            "{e}"
        );
        let mut other_mesh = identity(base);
        other_mesh["mesh"] = "default".into();
        let e = check_identity(path, &saved, &other_mesh)
            .unwrap_err()
            .to_string();
        assert!(e.contains("model.mesh"), "{e}");
    }

    /// The same hash keeps the key; another hash, or none, marks the
    /// folder mixed and keeps the executable's digest.
    #[test]
    fn a_resume_from_other_inputs_is_marked_mixed() {
        let key = "0123456789abcdef fedcba9876543210";
        assert_eq!(resumed_key(Some("0123456789abcdef old\n"), key), key);
        assert_eq!(
            resumed_key(Some("1111111111111111 old"), key),
            "mixed fedcba9876543210"
        );
        assert_eq!(resumed_key(None, key), "mixed fedcba9876543210");
        assert_eq!(resumed_key(None, "0123456789abcdef"), MIXED);
    }
}
