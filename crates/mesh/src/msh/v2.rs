//! MSH 2.2 ASCII sections.

use super::cursor::Cursor;
use super::{
    element_shape, read_physical_names, MshError, Physicals, Raw, RawElement, SUPPORTED_TYPES,
};

/// Read the sections after `$MeshFormat`'s `2.2 0 8`.
pub(super) fn read(c: &mut Cursor) -> Result<Raw, MshError> {
    c.expect("$EndMeshFormat")?;
    let mut raw = Raw::default();
    while !c.at_end() {
        let at = c.here();
        match c.token("section name")? {
            "$PhysicalNames" => read_physical_names(c, &mut raw)?,
            "$Nodes" => nodes(c, &mut raw)?,
            "$Elements" => elements(c, &mut raw)?,
            s if s.starts_with('$') => c.skip_section(&s[1..])?,
            s => {
                return Err(c.error_at(
                    at,
                    format!("expected a section such as `$Nodes`, found `{s}`"),
                ))
            }
        }
    }
    Ok(raw)
}

/// `$Nodes`: `number-of-nodes`, then `tag x y z` per line.
fn nodes(c: &mut Cursor, raw: &mut Raw) -> Result<(), MshError> {
    let n = c.count("number-of-nodes", 4)?;
    for _ in 0..n {
        let offset = c.here();
        let tag = c.size("node-number")?;
        let x = [c.real("x-coord")?, c.real("y-coord")?, c.real("z-coord")?];
        raw.nodes.push((tag, x, offset));
    }
    raw.seen_nodes = true;
    c.expect("$EndNodes")
}

/// `$Elements`: `tag type ntags tags... nodes...` per line; the first tag is
/// the physical group (0: none).
fn elements(c: &mut Cursor, raw: &mut Raw) -> Result<(), MshError> {
    let n = c.count("number-of-elements", 4)?;
    for _ in 0..n {
        let offset = c.here();
        c.size("elm-number")?;
        let etype_at = c.here();
        let etype = c.int("elm-type")?;
        let (_, nn) = element_shape(etype).ok_or_else(|| {
            c.error_at(
                etype_at,
                format!("`elm-type` = {etype} is not supported; supported: {SUPPORTED_TYPES}"),
            )
        })?;
        let ntags = c.count("number-of-tags", 1)?;
        let tags = (0..ntags)
            .map(|_| c.int("tag"))
            .collect::<Result<Vec<_>, _>>()?;
        let mut nodes = [0u64; 10];
        for slot in nodes.iter_mut().take(nn) {
            *slot = c.size("node-number")?;
        }
        raw.elements.push(RawElement {
            etype,
            offset,
            physicals: Physicals::Tag(tags.first().copied().unwrap_or(0)),
            nodes,
        });
    }
    raw.seen_elements = true;
    c.expect("$EndElements")
}
