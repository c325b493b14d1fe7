//! A small document model for the calibration report, rendered both as
//! Markdown (images beside it) and as self-contained HTML (images embedded as
//! base64 data URIs).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// One block of the report.
#[derive(Debug, Clone, PartialEq)]
pub enum Block {
    Heading(u8, String),
    Paragraph(String),
    /// A table: header cells, then rows.
    Table(Vec<String>, Vec<Vec<String>>),
    /// A PNG, by path relative to the report's folder.
    Image {
        caption: String,
        file: PathBuf,
    },
}

/// Render the blocks as Markdown.
pub fn to_markdown(blocks: &[Block]) -> String {
    let mut s = String::new();
    for b in blocks {
        match b {
            Block::Heading(level, text) => {
                let _ = writeln!(s, "{} {text}\n", "#".repeat(*level as usize));
            }
            Block::Paragraph(text) => {
                let _ = writeln!(s, "{text}\n");
            }
            Block::Table(header, rows) => {
                let _ = writeln!(s, "| {} |", header.join(" | "));
                let _ = writeln!(s, "|{}|", vec!["---"; header.len()].join("|"));
                for r in rows {
                    let _ = writeln!(s, "| {} |", r.join(" | "));
                }
                s.push('\n');
            }
            Block::Image { caption, file } => {
                let _ = writeln!(s, "![{caption}]({})\n", file.display());
            }
        }
    }
    s
}

/// Render the blocks as one self-contained HTML page; images are read from
/// `dir` and embedded.
pub fn to_html(title: &str, blocks: &[Block], dir: &Path) -> std::io::Result<String> {
    let mut s = format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{}</title>\n\
         <style>body{{font-family:sans-serif;max-width:60em;margin:2em auto;padding:0 1em}}\
         table{{border-collapse:collapse;margin:1em 0}}td,th{{border:1px solid #bbb;padding:.25em .6em;text-align:right}}\
         th{{background:#eee}}figure{{margin:1em 0}}img{{max-width:100%}}</style></head><body>\n",
        escape(title)
    );
    for b in blocks {
        match b {
            Block::Heading(level, text) => {
                let _ = writeln!(s, "<h{level}>{}</h{level}>", escape(text));
            }
            Block::Paragraph(text) => {
                let _ = writeln!(s, "<p>{}</p>", escape(text));
            }
            Block::Table(header, rows) => {
                s += "<table><tr>";
                for h in header {
                    let _ = write!(s, "<th>{}</th>", escape(h));
                }
                s += "</tr>\n";
                for r in rows {
                    s += "<tr>";
                    for c in r {
                        let _ = write!(s, "<td>{}</td>", escape(c));
                    }
                    s += "</tr>\n";
                }
                s += "</table>\n";
            }
            Block::Image { caption, file } => {
                let bytes = std::fs::read(dir.join(file))?;
                let _ = writeln!(
                    s,
                    "<figure><img alt=\"{0}\" src=\"data:image/png;base64,{1}\"><figcaption>{0}</figcaption></figure>",
                    escape(caption),
                    base64(&bytes)
                );
            }
        }
    }
    s += "</body></html>\n";
    Ok(s)
}

fn escape(t: &str) -> String {
    t.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Standard base64 (RFC 4648 §4) with padding.
fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(ALPHABET[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc4648_test_vectors() {
        for (raw, enc) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(raw.as_bytes()), enc);
        }
    }

    #[test]
    fn markdown_and_html_carry_the_same_table() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("a.png"), [137u8, 80, 78, 71]).unwrap();
        let blocks = vec![
            Block::Heading(1, "Lead <calibration>".into()),
            Block::Table(
                vec!["coef".into(), "fit".into()],
                vec![vec!["alpha1".into(), "0.83".into()]],
            ),
            Block::Image {
                caption: "curves".into(),
                file: "a.png".into(),
            },
        ];
        let md = to_markdown(&blocks);
        assert!(md.contains("| alpha1 | 0.83 |") && md.contains("![curves](a.png)"));
        let html = to_html("t", &blocks, dir.path()).unwrap();
        assert!(html.contains("<td>alpha1</td><td>0.83</td>"));
        assert!(html.contains("Lead &lt;calibration&gt;"));
        assert!(html.contains("data:image/png;base64,iVBORw=="));
    }
}
