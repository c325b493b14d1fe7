//! A position in an MSH file that reads ASCII tokens or little-endian binary
//! values and reports errors with the line and byte offset.

use super::MshError;
use std::path::Path;

/// Reading position; `binary` selects how numbers are read.
pub(crate) struct Cursor<'a> {
    pub path: &'a Path,
    pub buf: &'a [u8],
    pub pos: usize,
    pub binary: bool,
}

impl<'a> Cursor<'a> {
    pub fn new(path: &'a Path, buf: &'a [u8]) -> Self {
        Cursor {
            path,
            buf,
            pos: 0,
            binary: false,
        }
    }

    /// An error at byte `offset` (its line is counted from the start).
    pub fn error_at(&self, offset: usize, msg: impl Into<String>) -> MshError {
        let offset = offset.min(self.buf.len());
        MshError::Parse {
            path: self.path.to_path_buf(),
            line: 1 + self.buf[..offset].iter().filter(|&&b| b == b'\n').count(),
            offset,
            msg: msg.into(),
        }
    }

    /// An error at the current position.
    pub fn error(&self, msg: impl Into<String>) -> MshError {
        self.error_at(self.pos, msg)
    }

    /// The offset of the next value (past blanks in ASCII), for errors about it.
    pub fn here(&mut self) -> usize {
        if !self.binary {
            self.skip_ws();
        }
        self.pos
    }

    pub fn at_end(&mut self) -> bool {
        self.skip_ws();
        self.pos >= self.buf.len()
    }

    fn skip_ws(&mut self) {
        while self.pos < self.buf.len() && self.buf[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
    }

    /// The next whitespace-delimited ASCII token; `field` names it in errors.
    pub fn token(&mut self, field: &str) -> Result<&'a str, MshError> {
        self.skip_ws();
        let start = self.pos;
        while self.pos < self.buf.len() && !self.buf[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        if start == self.pos {
            return Err(self.error(format!("unexpected end of file reading `{field}`")));
        }
        std::str::from_utf8(&self.buf[start..self.pos])
            .map_err(|_| self.error_at(start, format!("`{field}`: not ASCII text")))
    }

    /// The rest of the current line (after leading blanks), without its newline.
    pub fn rest_of_line(&mut self) -> Result<&'a str, MshError> {
        while self.pos < self.buf.len() && matches!(self.buf[self.pos], b' ' | b'\t') {
            self.pos += 1;
        }
        let start = self.pos;
        while self.pos < self.buf.len() && self.buf[self.pos] != b'\n' {
            self.pos += 1;
        }
        let line = std::str::from_utf8(&self.buf[start..self.pos])
            .map_err(|_| self.error_at(start, "line is not UTF-8 text"))?;
        Ok(line.trim_end_matches('\r'))
    }

    /// In a binary file, consume the end of the ASCII line that precedes
    /// binary data (exactly one newline, so data bytes are never skipped).
    pub fn start_binary_data(&mut self) -> Result<(), MshError> {
        if !self.binary {
            return Ok(());
        }
        while self.pos < self.buf.len() && matches!(self.buf[self.pos], b' ' | b'\r') {
            self.pos += 1;
        }
        if self.buf.get(self.pos) != Some(&b'\n') {
            return Err(self.error("expected a newline before binary data"));
        }
        self.pos += 1;
        Ok(())
    }

    /// Parse the next ASCII token as `T`.
    pub fn parse<T: std::str::FromStr>(&mut self, field: &str, what: &str) -> Result<T, MshError> {
        self.skip_ws();
        let start = self.pos;
        let t = self.token(field)?;
        t.parse()
            .map_err(|_| self.error_at(start, format!("`{field}`: expected {what}, found `{t}`")))
    }

    fn bytes<const N: usize>(&mut self, field: &str) -> Result<[u8; N], MshError> {
        let end = self.pos + N;
        if end > self.buf.len() {
            return Err(self.error(format!(
                "unexpected end of file reading binary `{field}` ({N} bytes)"
            )));
        }
        let b = self.buf[self.pos..end].try_into().expect("N bytes");
        self.pos = end;
        Ok(b)
    }

    /// A `size_t` (8 bytes in binary, data-size 8) or unsigned ASCII integer.
    pub fn size(&mut self, field: &str) -> Result<u64, MshError> {
        if self.binary {
            Ok(u64::from_le_bytes(self.bytes(field)?))
        } else {
            self.parse(field, "an unsigned integer")
        }
    }

    /// A `size_t` count converted to `usize`, checked against the bytes left
    /// when each item holds at least `values` numbers (at least 4 bytes each
    /// in binary, 2 in ASCII), so a corrupt count cannot trigger a huge
    /// allocation.
    pub fn count(&mut self, field: &str, values: usize) -> Result<usize, MshError> {
        let start = self.pos;
        let n = self.size(field)?;
        let min_bytes = values as u64 * if self.binary { 4 } else { 2 };
        let left = (self.buf.len() - self.pos) as u64;
        if n.saturating_mul(min_bytes) > left {
            return Err(self.error_at(
                start,
                format!("`{field}` = {n} is more than the rest of the file can hold"),
            ));
        }
        Ok(n as usize)
    }

    /// An `int` (4 bytes in binary) or signed ASCII integer.
    pub fn int(&mut self, field: &str) -> Result<i32, MshError> {
        if self.binary {
            Ok(i32::from_le_bytes(self.bytes(field)?))
        } else {
            self.parse(field, "an integer")
        }
    }

    /// A `double` (8 bytes in binary) or ASCII real.
    pub fn real(&mut self, field: &str) -> Result<f64, MshError> {
        let start = self.pos;
        let v = if self.binary {
            f64::from_le_bytes(self.bytes(field)?)
        } else {
            self.parse(field, "a real number")?
        };
        if v.is_finite() {
            Ok(v)
        } else {
            Err(self.error_at(start, format!("`{field}`: non-finite value {v}")))
        }
    }

    /// Consume the ASCII token `want` (a section marker) or fail.
    pub fn expect(&mut self, want: &str) -> Result<(), MshError> {
        self.skip_ws();
        let start = self.pos;
        let t = self.token(want)?;
        if t == want {
            Ok(())
        } else {
            Err(self.error_at(start, format!("expected `{want}`, found `{t}`")))
        }
    }

    /// Jump past `$End<name>` (an unsupported section, ASCII or binary).
    pub fn skip_section(&mut self, name: &str) -> Result<(), MshError> {
        let end = format!("$End{name}");
        let found = self.buf[self.pos..]
            .windows(end.len())
            .position(|w| w == end.as_bytes());
        match found {
            Some(i) => {
                self.pos += i + end.len();
                Ok(())
            }
            None => Err(self.error(format!("section `${name}` has no `{end}`"))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_carry_line_and_offset() {
        let p = Path::new("x.msh");
        let mut c = Cursor::new(p, b"1\n2\nabc\n");
        assert_eq!(c.size("a").unwrap(), 1);
        assert_eq!(c.size("b").unwrap(), 2);
        let e = c.size("numNodes").unwrap_err().to_string();
        assert!(
            e.contains("x.msh") && e.contains("line 3") && e.contains("byte 4"),
            "{e}"
        );
        assert!(e.contains("numNodes") && e.contains("`abc`"), "{e}");
    }

    #[test]
    fn binary_values_are_little_endian() {
        let mut b = 7u64.to_le_bytes().to_vec();
        b.extend((-3i32).to_le_bytes());
        b.extend(2.5f64.to_le_bytes());
        let mut c = Cursor::new(Path::new("b"), &b);
        c.binary = true;
        assert_eq!(c.size("s").unwrap(), 7);
        assert_eq!(c.int("i").unwrap(), -3);
        assert_eq!(c.real("r").unwrap(), 2.5);
        assert!(c.real("r").unwrap_err().to_string().contains("end of file"));
    }

    #[test]
    fn absurd_counts_are_rejected_before_allocating() {
        let mut c = Cursor::new(Path::new("c"), b"99999999999 1 2");
        let e = c.count("numNodes", 4).unwrap_err().to_string();
        assert!(e.contains("numNodes") && e.contains("99999999999"), "{e}");
    }

    #[test]
    fn missing_section_end_is_reported() {
        let mut c = Cursor::new(Path::new("d"), b"$Periodic\n1 2\n");
        c.expect("$Periodic").unwrap();
        assert!(c
            .skip_section("Periodic")
            .unwrap_err()
            .to_string()
            .contains("$EndPeriodic"));
    }
}
